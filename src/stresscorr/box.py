"""The box of a sample as a value: :class:`Box` (edge lengths, tilts, origin, periodicity).

Every signature that needs the geometry of a sample takes one ``Box`` rather than
``(Lx, Ly)`` and an origin side by side, and the dimension of a problem is the number of
the box's lengths (``box.dim``), not an assumption of the code that reads it.

Conventions owned here
    * A box is the (half-open) cell ``origin + H s``, ``s`` in ``[0, 1)^d``, of the edge
      matrix ``H`` whose *columns* are the edge vectors, in LAMMPS' convention:
      ``a = (lx, 0[, 0])``, ``b = (xy, ly[, 0])`` and in 3D ``c = (xz, yz, lz)``. ``lengths``
      are ``(lx, ly[, lz])``, the diagonal of ``H``; ``tilt`` the tilt factors ``(xy,)`` in
      2D and ``(xy, xz, yz)`` in 3D (LAMMPS' order), default zero: an orthogonal box, the
      cell ``[origin, origin + lengths)``. Lengths are finite and > 0, tilts finite, and the
      area (volume) ``det H = lx ly [lz]`` is a usable float64 number.
    * ``periodic=True``: a periodic simulation cell, in which positions are defined modulo
      the edge vectors (the lattice ``H n``, ``n`` integer) and differences are taken as
      minimum images. ``periodic=False``: the bounding box of a bounded sample (an
      experiment), which only defines the Fourier grid and the taper of a window;
      particles outside it are an error.
    * Fractional coordinates are ``s = H^-1 (r - origin)`` (``(r - origin) / lengths`` for
      an orthogonal box); wrapping maps ``s`` into ``[0, 1)`` per axis. Containment allows
      a rounding tolerance of ``1e-9`` in ``s`` beyond both faces (of each length, for an
      orthogonal box; a particle exactly on the upper face of a periodic box is the image
      of one on the lower face).
    * Minimum images round the fractional coordinates of a separation, ``d - H round(H^-1
      d)``: for a separation shorter than half the smallest height of the cell
      (:attr:`Box.heights`, the distances between opposite faces) this is *the* shortest
      image, whatever the tilt; longer separations get the image in the fractional cell
      ``[-1/2, 1/2)^d``, as in LAMMPS.
    * The reciprocal lattice: ``q = 2 pi H^-T n`` (:attr:`Box.reciprocal`), the wavevectors
      for which ``exp(-i q . r)`` is periodic in the cell (:mod:`stresscorr.correlation.fourier`).

Sheared cells
    LAMMPS' ``fix deform ... xy erate`` tilts the cell: a ``Box`` with ``tilt=(xy,)``.
    Lees-Edwards boundaries (an orthogonal box whose image across ``y = ly`` is shifted by
    the wall offset ``dx = gamma_dot t ly`` in x) are the same lattice of images as the
    tilted cell with ``xy = dx`` (mod ``lx``): :meth:`Box.lees_edwards` builds that cell, and
    :func:`stresscorr.sample.lees_edwards` maps a sample onto it (docs/estimator.md,
    "Sheared cells").

An orthogonal box (``tilt`` zero) takes the same code path as before tilts existed: its
geometry is the same to the last bit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .validation import check_flag, float_array, shape_text

__all__ = ["DIMENSIONS", "TILTS", "Box", "box_lengths", "box_tilt"]

#: The dimensions a box may have.
DIMENSIONS: tuple[int, ...] = (2, 3)

#: The tilt factors of each dimension, in LAMMPS' order.
TILTS: dict[int, tuple[str, ...]] = {2: ("xy",), 3: ("xy", "xz", "yz")}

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


def box_tilt(value: Any, dim: int, *, name: str = "tilt") -> tuple[float, ...]:
    """``value`` as the tilt factors of a ``dim``-dimensional box (:data:`TILTS`), finite numbers.

    ``None`` is zero (an orthogonal box); in 2D a single number is ``xy``.
    """
    n = len(TILTS[dim])
    if value is None:
        return (0.0,) * n
    if dim == 2 and np.ndim(value) == 0:
        value = (value,)
    tilt = float_array(name, value, (n,), f" ({', '.join(TILTS[dim])} of a {dim}D box)")
    return tuple(float(v) for v in tilt)


def _product(lengths: Any) -> float:
    # Python floats, in axis order: overflow gives inf and underflow 0 rather than a warning
    out = float(lengths[0])
    for v in lengths[1:]:
        out *= float(v)
    return out


def _measure_name(dim: int) -> str:
    return "area" if dim == 2 else "volume"


@dataclass(frozen=True, repr=False)
class Box:
    """A periodic cell or a bounding box: edge ``lengths``, ``tilt``, lower corner ``origin``, ``periodic`` or not.

    Parameters
    ----------
    lengths : sequence of float
        ``(lx, ly)`` or ``(lx, ly, lz)``, finite and > 0; the dimension is their number.
    origin : sequence of float, optional
        Lower corner, one coordinate per axis; default the zero vector.
    periodic : bool
        A periodic box (default) or the bounding box of a bounded sample.
    tilt : float or sequence of float, optional
        The tilt factors, ``xy`` (2D) or ``(xy, xz, yz)`` (3D), LAMMPS' convention (module
        docstring); default zero, an orthogonal box.

    Attributes are stored as tuples of Python floats, so boxes compare and hash by value.
    See the module docstring for the conventions.
    """

    lengths: tuple[float, ...]
    origin: tuple[float, ...] | None = None
    periodic: bool = True
    tilt: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        lengths = box_lengths(self.lengths)
        periodic = check_flag("periodic", self.periodic)
        dim = len(lengths)
        if self.origin is None:
            origin = (0.0,) * dim
        else:
            origin = tuple(float(v) for v in float_array("origin", self.origin, (dim,)))
        tilt = box_tilt(self.tilt, dim)
        object.__setattr__(self, "lengths", lengths)
        object.__setattr__(self, "origin", origin)
        object.__setattr__(self, "periodic", periodic)
        object.__setattr__(self, "tilt", tuple(0.0 if v == 0 else v for v in tilt))  # no -0.0

    def __repr__(self) -> str:
        text = f"Box(lengths={self.lengths!r}, origin={self.origin!r}, periodic={self.periodic!r}"
        return text + (f", tilt={self.tilt!r})" if self.tilted else ")")

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_matrix(cls, matrix: Any, origin: Any = None, periodic: bool = True) -> "Box":
        """The box of an edge matrix ``H`` (columns = edge vectors) in LAMMPS' form (upper triangular).

        A cell in another orientation must be rotated first (``a`` along x, ``b`` in the xy
        plane): the stresses would have to be rotated with it.
        """
        h = np.asarray(matrix, dtype=float)
        if h.ndim != 2 or h.shape[0] != h.shape[1] or h.shape[0] not in DIMENSIONS:
            raise ValueError(f"an edge matrix must be (2, 2) or (3, 3), got shape {h.shape}")
        if np.any(np.tril(h, -1) != 0):
            raise ValueError(
                f"the edge matrix {h.tolist()} is not in LAMMPS' form (columns a = (lx, 0, 0), b = (xy, ly, 0), "
                "c = (xz, yz, lz)): rotate the cell (and the stresses) so that a lies along x and b in the xy plane"
            )
        tilt = (h[0, 1],) if h.shape[0] == 2 else (h[0, 1], h[0, 2], h[1, 2])
        return cls(tuple(np.diag(h)), origin=origin, periodic=periodic, tilt=tilt)

    @classmethod
    def lees_edwards(cls, lengths: Any, offset: float, origin: Any = None) -> "Box":
        """The tilted periodic cell equivalent to Lees-Edwards boundaries of wall offset ``offset``.

        Lees-Edwards images of an orthogonal box ``lengths`` sit at ``r + (i lx + j dx, j ly)``
        (flow along x, gradient along y, ``dx = gamma_dot t ly``): the lattice of the cell
        ``a = (lx, 0)``, ``b = (dx, ly)``. Whole ``lx`` of ``dx`` change no image, so the tilt
        is ``xy = dx`` reduced into ``[-lx/2, lx/2)`` (the best-conditioned cell; LAMMPS'
        limit). In 3D the images across ``y = ly`` are shifted the same way (``xz = yz = 0``).
        Positions in the orthogonal box are valid representatives of the tilted cell's
        lattice: :func:`stresscorr.sample.lees_edwards` wraps them into it.
        """
        lengths = box_lengths(lengths)
        dx = float(np.asarray(offset, dtype=float))
        if not np.isfinite(dx):
            raise ValueError(f"the Lees-Edwards offset must be a finite number, got {offset!r}")
        lx = lengths[0]
        xy = dx - lx * np.floor(dx / lx + 0.5)
        if xy >= 0.5 * lx:  # rounding at the upper end
            xy -= lx
        tilt = (xy,) if len(lengths) == 2 else (xy, 0.0, 0.0)
        return cls(lengths, origin=origin, periodic=True, tilt=tilt)

    # ------------------------------------------------------------------ measures
    @property
    def dim(self) -> int:
        """The dimension: the number of lengths."""
        return len(self.lengths)

    @property
    def tilted(self) -> bool:
        """Whether any tilt factor is non-zero (a triclinic cell)."""
        return any(v != 0.0 for v in self.tilt)

    @property
    def volume(self) -> float:
        """The area (2D) or volume: ``det H``, the product of the lengths whatever the tilt, as a Python float."""
        return _product(self.lengths)

    @property
    def area(self) -> float:
        """The area of a 2D box (:attr:`volume` under its 2D name)."""
        if self.dim != 2:
            raise ValueError(f"a {self.dim}D box has a volume, not an area; use Box.volume")
        return self.volume

    @property
    def upper(self) -> tuple[float, ...]:
        """``origin + lengths``: the upper corner of an orthogonal box (LAMMPS' ``xhi, yhi[, zhi]`` of a tilted one)."""
        return tuple(o + length for o, length in zip(self.origin, self.lengths))

    @property
    def matrix(self) -> np.ndarray:
        """The edge matrix ``H``, ``(d, d)``: its columns are the edge vectors (upper triangular)."""
        h = np.diag(np.asarray(self.lengths))
        if self.tilted:
            h[0, 1] = self.tilt[0]
            if self.dim == 3:
                h[0, 2], h[1, 2] = self.tilt[1], self.tilt[2]
        return h

    @property
    def edges(self) -> np.ndarray:
        """The edge vectors as the rows of a ``(d, d)`` array (``H^T``; ``diag(lengths)`` when orthogonal)."""
        if not self.tilted:
            return np.diag(np.asarray(self.lengths))
        return self.matrix.T

    @property
    def edge_lengths(self) -> tuple[float, ...]:
        """``|a|, |b|[, |c|]``: the lengths of the edge vectors (``lengths`` when orthogonal)."""
        if not self.tilted:
            return self.lengths
        return tuple(float(v) for v in np.sqrt(np.sum(self.matrix**2, axis=0)))

    @property
    def heights(self) -> tuple[float, ...]:
        """The distances between opposite faces, ``1 / |row k of H^-1|`` (``lengths`` when orthogonal).

        Half the smallest is the largest separation whose minimum image is unique.
        """
        if not self.tilted:
            return self.lengths
        return tuple(float(v) for v in 1.0 / np.sqrt(np.sum(self.inverse**2, axis=1)))

    @property
    def inverse(self) -> np.ndarray:
        """``H^-1`` (upper triangular), ``(d, d)``."""
        if not self.tilted:
            return np.diag(1.0 / np.asarray(self.lengths))
        lx, ly = self.lengths[:2]
        xy = self.tilt[0]
        if self.dim == 2:
            return np.array([[1.0 / lx, -xy / (lx * ly)], [0.0, 1.0 / ly]])
        lz = self.lengths[2]
        _, xz, yz = self.tilt
        return np.array([
            [1.0 / lx, -xy / (lx * ly), (xy * yz - ly * xz) / (lx * ly * lz)],
            [0.0, 1.0 / ly, -yz / (ly * lz)],
            [0.0, 0.0, 1.0 / lz],
        ])

    @property
    def reciprocal(self) -> np.ndarray:
        """``B = 2 pi H^-T``, ``(d, d)``: its columns are the reciprocal vectors, ``a_i . b_j = 2 pi delta_ij``.

        The grid mode ``n`` (integers) is the wavevector ``q = B n``.
        """
        return 2.0 * np.pi * self.inverse.T

    # ------------------------------------------------------------------ coordinates
    def relative(self, points: Any, *, wrap: bool = False) -> np.ndarray:
        """``points - origin``, shape ``(N, d)``; ``wrap`` maps them into the cell (``[0, L)`` per axis if orthogonal).

        Wrapping is exact for the periodic images of the points: ``mod`` that rounds up
        to exactly ``L`` (exactly 1 in fractional coordinates) is set to 0.
        """
        rel = np.asarray(points, dtype=float) - np.asarray(self.origin)
        if wrap:
            if self.tilted:
                s = self._to_fractional(rel)
                s = np.mod(s, 1.0)
                s[s >= 1.0] = 0.0
                return self._to_cartesian(s)
            length = np.asarray(self.lengths)
            rel = np.mod(rel, length)
            rel[rel >= length] = 0.0
        return rel

    def fractional(self, points: Any) -> np.ndarray:
        """Fractional coordinates ``H^-1 (r - origin)`` (``(r - origin) / lengths`` when orthogonal; not wrapped)."""
        if self.tilted:
            return self._to_fractional(self.relative(points))
        return self.relative(points) / np.asarray(self.lengths)

    def cartesian(self, fractional: Any) -> np.ndarray:
        """Positions ``origin + H s`` of fractional coordinates ``s`` (the inverse of :meth:`fractional`)."""
        s = np.asarray(fractional, dtype=float)
        if self.tilted:
            return np.asarray(self.origin) + self._to_cartesian(s)
        return np.asarray(self.origin) + s * np.asarray(self.lengths)

    def _to_fractional(self, rel: np.ndarray) -> np.ndarray:
        """``H^-1 rel`` by back substitution (rows of ``rel`` are vectors)."""
        s = np.empty(rel.shape)
        lx, ly = self.lengths[:2]
        xy = self.tilt[0]
        if self.dim == 3:
            _, xz, yz = self.tilt
            s[..., 2] = rel[..., 2] / self.lengths[2]
            s[..., 1] = (rel[..., 1] - yz * s[..., 2]) / ly
            s[..., 0] = (rel[..., 0] - xy * s[..., 1] - xz * s[..., 2]) / lx
        else:
            s[..., 1] = rel[..., 1] / ly
            s[..., 0] = (rel[..., 0] - xy * s[..., 1]) / lx
        return s

    def _to_cartesian(self, s: np.ndarray) -> np.ndarray:
        """``H s`` (rows of ``s`` are fractional vectors)."""
        out = s * np.asarray(self.lengths)
        out[..., 0] += self.tilt[0] * s[..., 1]
        if self.dim == 3:
            out[..., 0] += self.tilt[1] * s[..., 2]
            out[..., 1] += self.tilt[2] * s[..., 2]
        return out

    def wrap(self, points: Any) -> np.ndarray:
        """``points`` moved by whole edge vectors into the cell (``[origin, origin + lengths)`` if orthogonal)."""
        return np.asarray(self.origin) + self.relative(points, wrap=True)

    def minimum_image(self, separations: Any) -> np.ndarray:
        """Separation vectors ``d`` as their minimum images ``d - H round(H^-1 d)`` (unchanged if not periodic).

        Orthogonal: ``d - L round(d / L)``. See the module docstring for the images of a tilted cell.
        """
        d = np.asarray(separations, dtype=float)
        if not self.periodic:
            return d
        if self.tilted:
            s = self._to_fractional(d)
            return self._to_cartesian(s - np.round(s))
        length = np.asarray(self.lengths)
        return d - length * np.round(d / length)

    def contains(self, points: Any, *, rtol: float = CONTAINS_RTOL) -> np.ndarray:
        """Boolean mask ``(N,)``: the points in the closed cell up to ``rtol`` of each edge (module docstring)."""
        if self.tilted:
            with np.errstate(over="ignore", invalid="ignore"):
                s = self._to_fractional(np.asarray(points, dtype=float) - np.asarray(self.origin))
            return np.all((s >= -rtol) & (s <= 1.0 + rtol), axis=-1)  # NaN is outside
        length = np.asarray(self.lengths)
        with np.errstate(over="ignore"):  # |x - x0| beyond float64 is simply outside
            rel = np.asarray(points, dtype=float) - np.asarray(self.origin)
        tol = rtol * length
        return np.all((rel >= -tol) & (rel <= length + tol), axis=-1)  # NaN is outside

    def extent_text(self) -> str:
        """``[0, 1) x [0, 2)``: the box as intervals, for messages (with the tilt of a tilted cell)."""
        text = " x ".join(f"[{o:g}, {float(o) + float(length):g})" for o, length in zip(self.origin, self.lengths))
        if self.tilted:
            text += " tilted by " + ", ".join(f"{n} = {v:g}" for n, v in zip(TILTS[self.dim], self.tilt))
        return text
