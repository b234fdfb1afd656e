"""The box of a sample as a value: :class:`Box` (edge lengths, origin, periodicity).

Every signature that needs the geometry of a sample takes one ``Box`` rather than
``(Lx, Ly)`` and an origin side by side, and the dimension of a problem is the number of
the box's lengths (``box.dim``), not an assumption of the code that reads it.

Conventions owned here
    * A box is the (half-open) cell ``[origin, origin + lengths)``: one edge length per
      axis, in the order ``x, y[, z]``; ``origin`` is its lower corner (default the zero
      vector). Lengths are finite and > 0, and their product (the area in 2D, the volume
      in 3D) is a usable float64 number.
    * ``periodic=True``: a periodic simulation box, in which positions are defined modulo
      the lengths and differences are taken as minimum images. ``periodic=False``: the
      bounding box of a bounded sample (an experiment), which only defines the Fourier
      grid and the taper of a window; particles outside it are an error.
    * Containment allows a rounding tolerance of ``1e-9`` of each length beyond both
      faces (a particle exactly on the upper face of a periodic box is the image of one
      on the lower face).
    * Fractional coordinates are ``s = (r - origin) / lengths``; wrapping maps ``s`` into
      ``[0, 1)`` per axis.

Room for a triclinic cell
    The box is orthogonal. A triclinic (tilted) cell adds one field, the tilts (LAMMPS'
    ``xy[, xz, yz]``), whose default zero keeps every orthogonal box as it is; only the
    methods that turn lengths into geometry change: :attr:`Box.edges` (the edge vectors,
    now ``diag(lengths)``), :meth:`Box.fractional` / :meth:`Box.relative`,
    :meth:`Box.minimum_image`, :meth:`Box.contains` and :attr:`Box.volume`, plus the
    wavevectors of :mod:`stresscorr.correlation.fourier` (the reciprocal lattice of the
    edges). Nothing else reads ``lengths`` as an orthogonal cell.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .validation import check_flag, float_array, shape_text

__all__ = ["DIMENSIONS", "Box", "box_lengths"]

#: The dimensions a box may have.
DIMENSIONS: tuple[int, ...] = (2, 3)

#: Relative tolerance of :meth:`Box.contains` beyond each face.
CONTAINS_RTOL = 1e-9

_AXES = "xyz"


def box_lengths(value: Any, dim: int | None = None, *, name: str = "box") -> tuple[float, ...]:
    """``value`` as box lengths: ``dim`` numbers (any of :data:`DIMENSIONS` if ``None``), finite, > 0.

    Their product must be a usable float64 number (no overflow, no underflow). Messages
    name ``name``: ``box lengths must be > 0, got (-1.0, 1.0)``.
    """
    if dim is None:
        try:
            shape = np.shape(value)
        except ValueError:  # a ragged sequence
            shape = None
        if shape is None or len(shape) != 1 or shape[0] not in DIMENSIONS:
            shapes = " or ".join(shape_text((d,)) for d in DIMENSIONS)
            raise ValueError(f"{name} must have shape {shapes}, got {'a ragged sequence' if shape is None else shape}")
        dim = shape[0]
    lengths = float_array(name, value, (dim,))
    if np.any(lengths <= 0):
        raise ValueError(f"{name} lengths must be > 0, got {tuple(lengths.tolist())}")
    measure = _product(lengths)
    if not (np.isfinite(measure) and measure >= np.finfo(float).tiny):
        raise ValueError(
            f"{name} {_measure_name(dim)} {' * '.join('L' + a for a in _AXES[:dim])} = {measure!r} of {name} "
            f"{tuple(lengths.tolist())} is not a usable float64 {_measure_name(dim)}; rescale the lengths"
        )
    return tuple(float(v) for v in lengths)


def _product(lengths: Any) -> float:
    # Python floats, in axis order: overflow gives inf and underflow 0 rather than a warning
    out = float(lengths[0])
    for v in lengths[1:]:
        out *= float(v)
    return out


def _measure_name(dim: int) -> str:
    return "area" if dim == 2 else "volume"


@dataclass(frozen=True)
class Box:
    """An orthogonal box: edge ``lengths``, lower corner ``origin``, ``periodic`` or not.

    Parameters
    ----------
    lengths : sequence of float
        ``(Lx, Ly)`` or ``(Lx, Ly, Lz)``, finite and > 0; the dimension is their number.
    origin : sequence of float, optional
        Lower corner, one coordinate per axis; default the zero vector.
    periodic : bool
        A periodic box (default) or the bounding box of a bounded sample.

    Attributes are stored as tuples of Python floats, so boxes compare and hash by value.
    See the module docstring for the conventions and the room left for a triclinic cell.
    """

    lengths: tuple[float, ...]
    origin: tuple[float, ...] | None = None
    periodic: bool = True

    def __post_init__(self) -> None:
        lengths = box_lengths(self.lengths)
        periodic = check_flag("periodic", self.periodic)
        dim = len(lengths)
        if self.origin is None:
            origin = (0.0,) * dim
        else:
            origin = tuple(float(v) for v in float_array("origin", self.origin, (dim,)))
        object.__setattr__(self, "lengths", lengths)
        object.__setattr__(self, "origin", origin)
        object.__setattr__(self, "periodic", periodic)

    # ------------------------------------------------------------------ measures
    @property
    def dim(self) -> int:
        """The dimension: the number of lengths."""
        return len(self.lengths)

    @property
    def volume(self) -> float:
        """The product of the lengths (the area in 2D), as a Python float."""
        return _product(self.lengths)

    @property
    def area(self) -> float:
        """The area of a 2D box (:attr:`volume` under its 2D name)."""
        if self.dim != 2:
            raise ValueError(f"a {self.dim}D box has a volume, not an area; use Box.volume")
        return self.volume

    @property
    def upper(self) -> tuple[float, ...]:
        """The upper corner ``origin + lengths``."""
        return tuple(o + length for o, length in zip(self.origin, self.lengths))

    @property
    def edges(self) -> np.ndarray:
        """The edge vectors as the rows of a ``(d, d)`` array (``diag(lengths)``: orthogonal)."""
        return np.diag(np.asarray(self.lengths))

    # ------------------------------------------------------------------ coordinates
    def relative(self, points: Any, *, wrap: bool = False) -> np.ndarray:
        """``points - origin``, shape ``(N, d)``; ``wrap`` maps them into ``[0, L)`` per axis.

        Wrapping is exact for the periodic images of the points: ``mod`` that rounds up
        to exactly ``L`` is set to 0.
        """
        rel = np.asarray(points, dtype=float) - np.asarray(self.origin)
        if wrap:
            length = np.asarray(self.lengths)
            rel = np.mod(rel, length)
            rel[rel >= length] = 0.0
        return rel

    def fractional(self, points: Any) -> np.ndarray:
        """Fractional coordinates ``(r - origin) / lengths`` (not wrapped)."""
        return self.relative(points) / np.asarray(self.lengths)

    def wrap(self, points: Any) -> np.ndarray:
        """``points`` moved by whole box lengths into ``[origin, origin + lengths)``."""
        return np.asarray(self.origin) + self.relative(points, wrap=True)

    def minimum_image(self, separations: Any) -> np.ndarray:
        """Separation vectors ``d`` as their minimum images ``d - L round(d / L)`` (unchanged if not periodic)."""
        d = np.asarray(separations, dtype=float)
        if not self.periodic:
            return d
        length = np.asarray(self.lengths)
        return d - length * np.round(d / length)

    def contains(self, points: Any, *, rtol: float = CONTAINS_RTOL) -> np.ndarray:
        """Boolean mask ``(N,)``: the points in ``[origin, origin + lengths]`` up to ``rtol`` of each length."""
        length = np.asarray(self.lengths)
        with np.errstate(over="ignore"):  # |x - x0| beyond float64 is simply outside
            rel = np.asarray(points, dtype=float) - np.asarray(self.origin)
        tol = rtol * length
        return np.all((rel >= -tol) & (rel <= length + tol), axis=-1)  # NaN is outside

    def extent_text(self) -> str:
        """``[0, 1) x [0, 2)``: the box as intervals, for messages."""
        return " x ".join(f"[{o:g}, {float(o) + float(length):g})" for o, length in zip(self.origin, self.lengths))
