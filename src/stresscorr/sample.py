"""The data model: one configuration of particles with per-particle stresses.

Conventions owned here
    * Stress is **tension positive** (the mechanics sign; LAMMPS' ``stress/atom`` sign),
      in stress units of a 2D solid (force per length), *not* stress x area.
    * Components are ordered ``(xx, yy, xy)``.
    * A box is ``(Lx, Ly)`` with its lower-left corner at ``origin`` (default (0, 0));
      positions lie in ``[origin, origin + box)``. ``periodic=True`` (default) means a
      periodic box; ``periodic=False`` a bounded domain (an experiment), for which the
      box is the bounding rectangle used to define the Fourier grid.
    * ``areas`` are per-particle areas with ``sum(areas) ~ box area`` in a dense
      periodic packing (Voronoi cells); the default is ``box area / N``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["Contacts", "Sample"]


def _readonly(arr: np.ndarray) -> np.ndarray:
    arr = np.array(arr, copy=True)
    arr.flags.writeable = False
    return arr


def _shape_text(shape: tuple[int | str | None, ...]) -> str:
    """``(N, 2)``, ``(3,)``: a shape as Python writes it, ``None`` shown as ``N``."""
    dims = ["N" if s is None else str(s) for s in shape]
    return "(" + ", ".join(dims) + ("," if len(dims) == 1 else "") + ")"


def _where(name: str, index: np.ndarray) -> str:
    return f"{name}[{', '.join(str(int(k)) for k in index)}]"


def _float_array(name: str, value: Any, shape: tuple[int | None, ...], why: str = "") -> np.ndarray:
    """``value`` as a float64 array of ``shape`` (``None``: any length), all finite.

    Raises ``TypeError`` for what is not an array of real numbers (None, strings,
    booleans, complex numbers, ragged lists) and ``ValueError`` for a wrong shape or a
    NaN/inf, naming ``name`` and the bad value; ``why`` explains the expected shape.
    """
    if value is None:
        raise TypeError(f"{name} must be an array of numbers of shape {_shape_text(shape)}, got None")
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged nested lists
        raise TypeError(f"{name} must be a rectangular array of numbers, got a ragged {type(value).__name__}") from exc
    dtype = raw.dtype
    if dtype.kind == "b":
        raise TypeError(f"{name} must hold numbers, got booleans")
    if dtype.kind == "c":
        raise TypeError(f"{name} must hold real numbers, got complex values (dtype {dtype})")
    if dtype.kind == "O":  # e.g. a list mixing Python and numpy numbers
        try:
            raw = raw.astype(float)
        except (TypeError, ValueError):
            raw = None
    elif dtype.kind not in "iuf":  # strings, dates, bytes
        raw = None
    if raw is None:
        raise TypeError(f"{name} must be an array of numbers, got {type(value).__name__} of dtype {dtype}")
    arr = np.asarray(raw, dtype=float)
    if arr.ndim != len(shape) or any(s is not None and s != n for s, n in zip(shape, arr.shape)):
        raise ValueError(f"{name} must have shape {_shape_text(shape)}{why}, got {arr.shape}")
    finite = np.isfinite(arr)
    if not np.all(finite):
        bad = np.argwhere(~finite)[0]
        raise ValueError(f"{name} contains a non-finite value: {_where(name, bad)} = {float(arr[tuple(bad)])!r}")
    return arr


def _index_array(name: str, value: Any) -> np.ndarray:
    """A 1D array of integers (contact indices); floats, booleans, None are a TypeError."""
    if value is None:
        raise TypeError(f"{name} must be a 1D array of integers, got None")
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be a 1D array of integers, got a ragged {type(value).__name__}") from exc
    if arr.ndim != 1:
        raise ValueError(f"{name} must be 1D, got shape {arr.shape}")
    if arr.size and (arr.dtype.kind not in "iu"):
        raise TypeError(f"{name} must hold integers (particle indices), got dtype {arr.dtype}")
    if arr.dtype.kind == "u" and arr.size and arr.max() > np.iinfo(np.int64).max:
        raise ValueError(f"{name} holds an index too large for int64: {int(arr.max())}")
    return arr.astype(np.int64)


@dataclass(frozen=True, eq=False)
class Contacts:
    """Contact forces of one configuration.

    Parameters
    ----------
    i, j : array_like of int, shape (M,)
        Particle indices (0-based, into the sample's arrays) of each contact, listed
        once. ``j = -1`` marks a contact of particle ``i`` with a wall.
    force : array_like, shape (M, 2)
        Force exerted **on particle i by j** (on j it is ``-force``).
    branch_i, branch_j : array_like, shape (M, 2)
        Contact point minus the centre of ``i`` (resp. ``j``), minimum-image in a
        periodic box. ``branch_j`` is ignored for wall contacts.
    """

    i: np.ndarray
    j: np.ndarray
    force: np.ndarray
    branch_i: np.ndarray
    branch_j: np.ndarray

    def __post_init__(self) -> None:
        i = _index_array("contacts.i", self.i)
        j = _index_array("contacts.j", self.j)
        if j.shape != i.shape:
            raise ValueError(f"contacts.i and contacts.j must have equal lengths, got {i.shape[0]} and {j.shape[0]}")
        m = i.shape[0]
        for name in ("force", "branch_i", "branch_j"):
            object.__setattr__(self, name, _readonly(_float_array(f"contacts.{name}", getattr(self, name), (m, 2))))
        if m and i.min() < 0:
            k = int(np.argmax(i < 0))
            raise ValueError(f"contact indices i must be >= 0; contacts.i[{k}] = {int(i[k])}")
        if m and j.min() < -1:
            k = int(np.argmax(j < -1))
            raise ValueError(f"contact indices j must be >= -1 (-1 = wall); contacts.j[{k}] = {int(j[k])}")
        same = i == j
        if np.any(same):
            k = int(np.argmax(same))
            raise ValueError(f"contact {k} joins particle {int(i[k])} to itself (contacts.i[{k}] == contacts.j[{k}])")
        object.__setattr__(self, "i", _readonly(i))
        object.__setattr__(self, "j", _readonly(j))

    def __len__(self) -> int:
        return int(self.i.shape[0])


@dataclass(frozen=True, eq=False)
class Sample:
    """One configuration: positions and per-particle stresses in a box.

    Parameters
    ----------
    positions : array_like, shape (N, 2)
    stress : array_like, shape (N, 3)
        Per-particle stress ``(xx, yy, xy)``, tension positive, in stress units.
    box : (float, float)
        ``(Lx, Ly)``, both > 0.
    areas : array_like, shape (N,), optional
        Per-particle areas (> 0); default ``Lx Ly / N``.
    radii : array_like, shape (N,), optional
        Particle radii (> 0).
    contacts : Contacts, optional
        Contact forces, for bond-resolved stresses and checks.
    periodic : bool
        Periodic box (default) or bounded domain.
    origin : (float, float)
        Lower-left corner of the box.
    metadata : dict
        Free-form provenance (seed, file, frame ...).
    """

    positions: np.ndarray
    stress: np.ndarray
    box: tuple[float, float]
    areas: np.ndarray | None = None
    radii: np.ndarray | None = None
    contacts: Contacts | None = None
    periodic: bool = True
    origin: tuple[float, float] = (0.0, 0.0)
    metadata: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        positions = _float_array("positions", self.positions, (None, 2))
        n = positions.shape[0]
        if n == 0:
            raise ValueError("a sample needs at least one particle (positions is empty)")
        per_particle = f" (N = {n} particles in positions)"
        stress = _float_array("stress", self.stress, (n, 3), per_particle)
        box = _float_array("box", self.box, (2,))
        if np.any(box <= 0):
            raise ValueError(f"box lengths must be > 0, got {tuple(box.tolist())}")
        box_area = float(box[0]) * float(box[1])  # Python floats: overflow gives inf, underflow 0
        if not (np.isfinite(box_area) and box_area >= np.finfo(float).tiny):
            raise ValueError(f"box area Lx * Ly = {box_area!r} of box {tuple(box.tolist())} is not a usable float64 area; rescale the lengths")
        if not isinstance(self.periodic, (bool, np.bool_)):
            raise TypeError(f"periodic must be True or False, got {self.periodic!r}")
        if not isinstance(self.metadata, dict):
            raise TypeError(f"metadata must be a dict, got {type(self.metadata).__name__}")
        origin = _float_array("origin", self.origin, (2,))
        with np.errstate(over="ignore"):  # |x - x0| beyond float64 is simply outside
            rel = positions - origin
        # A particle exactly on the upper face of a periodic box is the image of one on
        # the lower face; allow a rounding tolerance rather than rejecting it.
        tol = 1e-9 * box
        outside = np.any((rel < -tol) | (rel > box + tol), axis=1)
        if np.any(outside):
            k = int(np.argmax(outside))
            raise ValueError(
                f"positions of {int(outside.sum())} particle(s) lie outside the box "
                f"[{origin[0]:g}, {float(origin[0]) + float(box[0]):g}) x "
                f"[{origin[1]:g}, {float(origin[1]) + float(box[1]):g}) (origin + box); "
                f"first: index {k} at {tuple(positions[k].tolist())}"
                + ("; wrap periodic coordinates into the box first" if self.periodic else "")
            )
        if self.areas is None:
            areas = np.full(n, box_area / n)
        else:
            areas = _float_array("areas", self.areas, (n,), per_particle)
            if np.any(areas <= 0):
                k = int(np.argmax(areas <= 0))
                raise ValueError(f"areas must be > 0; areas[{k}] = {float(areas[k])!r}")
            with np.errstate(over="ignore"):
                total = float(np.sum(areas))
            if not np.isfinite(total):
                raise ValueError(f"areas are too large for float64: their sum overflows (largest {float(areas.max())!r})")
        radii = None
        if self.radii is not None:
            radii = _float_array("radii", self.radii, (n,), per_particle)
            if np.any(radii <= 0):
                k = int(np.argmax(radii <= 0))
                raise ValueError(f"radii must be > 0; radii[{k}] = {float(radii[k])!r}")
            radii = _readonly(radii)
        if self.contacts is not None:
            if not isinstance(self.contacts, Contacts):
                raise TypeError(f"contacts must be a Contacts instance, got {type(self.contacts).__name__}")
            c = self.contacts
            too_big = (c.i >= n) | (c.j >= n)
            if np.any(too_big):
                k = int(np.argmax(too_big))
                raise ValueError(
                    f"contact {k} ({int(c.i[k])}, {int(c.j[k])}) refers to a particle index >= N = {n} "
                    "(indices are 0-based, into the sample's arrays)"
                )
        object.__setattr__(self, "positions", _readonly(positions))
        object.__setattr__(self, "stress", _readonly(stress))
        object.__setattr__(self, "box", (float(box[0]), float(box[1])))
        object.__setattr__(self, "origin", (float(origin[0]), float(origin[1])))
        object.__setattr__(self, "areas", _readonly(areas))
        object.__setattr__(self, "radii", radii)
        object.__setattr__(self, "periodic", bool(self.periodic))
        object.__setattr__(self, "metadata", dict(self.metadata))

    @property
    def n_particles(self) -> int:
        return int(self.positions.shape[0])

    @property
    def box_area(self) -> float:
        return self.box[0] * self.box[1]

    @property
    def spacing(self) -> float:
        """Mean interparticle spacing ``a``: ``sqrt(A_box / N)`` in a periodic box.

        In a bounded domain the bounding box is not the occupied area, so ``a`` is
        ``sqrt(sum(areas) / N)``, the root of the mean particle area.
        """
        if self.periodic:
            return float(np.sqrt(self.box_area / self.n_particles))
        return float(np.sqrt(np.sum(self.areas) / self.n_particles))

    def mean_stress(self) -> np.ndarray:
        """Area-weighted mean stress ``sum a_p sigma_p / sum a_p``."""
        return np.average(self.stress, axis=0, weights=self.areas)

    def replace(self, **changes: Any) -> "Sample":
        """A copy with some fields changed (validated again); every other field is kept.

        The one way to derive a sample from another: rebuilding one field by field
        silently drops the fields one forgets (``periodic``, ``origin``...).
        """
        return dataclasses.replace(self, **changes)

    def select(self, keep: np.ndarray, *, reason: str = "") -> "Sample":
        """A new sample with only the particles where ``keep`` is true.

        Contacts among kept particles are kept (re-indexed) and per-particle metadata
        lists are filtered; see :func:`stresscorr.domains.subset`.
        """
        from .domains import subset

        return subset(self, keep, reason=reason)
