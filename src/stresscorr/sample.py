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

from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["Contacts", "Sample"]


def _readonly(arr: np.ndarray) -> np.ndarray:
    arr = np.array(arr, copy=True)
    arr.flags.writeable = False
    return arr


def _float_array(name: str, value: Any, shape: tuple[int | None, ...]) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be an array of numbers, got {type(value).__name__}") from exc
    if arr.ndim != len(shape) or any(s is not None and s != n for s, n in zip(shape, arr.shape)):
        want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
        raise ValueError(f"{name} must have shape {want}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise ValueError(f"{name} contains a non-finite value ({arr[tuple(bad)]!r} at index {tuple(int(b) for b in bad)})")
    return arr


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
        i = np.asarray(self.i)
        j = np.asarray(self.j)
        if i.ndim != 1 or j.shape != i.shape:
            raise ValueError(f"contact indices i and j must be 1D of equal length, got {i.shape} and {j.shape}")
        if i.size and not (np.issubdtype(i.dtype, np.integer) and np.issubdtype(j.dtype, np.integer)):
            raise TypeError("contact indices i and j must be integers")
        m = i.shape[0]
        for name in ("force", "branch_i", "branch_j"):
            object.__setattr__(self, name, _readonly(_float_array(f"contacts.{name}", getattr(self, name), (m, 2))))
        if m and i.min() < 0:
            raise ValueError(f"contact index i must be >= 0, got {int(i.min())}")
        if m and j.min() < -1:
            raise ValueError(f"contact index j must be >= -1 (-1 = wall), got {int(j.min())}")
        object.__setattr__(self, "i", _readonly(i.astype(np.int64)))
        object.__setattr__(self, "j", _readonly(j.astype(np.int64)))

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
        stress = _float_array("stress", self.stress, (n, 3))
        box = _float_array("box", self.box, (2,))
        if np.any(box <= 0):
            raise ValueError(f"box lengths must be > 0, got {tuple(box.tolist())}")
        origin = _float_array("origin", self.origin, (2,))
        rel = positions - origin
        # A particle exactly on the upper face of a periodic box is the image of one on
        # the lower face; allow a rounding tolerance rather than rejecting it.
        tol = 1e-9 * box
        outside = np.any((rel < -tol) | (rel > box + tol), axis=1)
        if np.any(outside):
            k = int(np.argmax(outside))
            raise ValueError(
                f"{int(outside.sum())} particle(s) lie outside the box "
                f"[{origin[0]:g}, {origin[0] + box[0]:g}) x [{origin[1]:g}, {origin[1] + box[1]:g}); "
                f"first: index {k} at {tuple(positions[k].tolist())}"
                + ("; wrap periodic coordinates into the box first" if self.periodic else "")
            )
        if self.areas is None:
            areas = np.full(n, box[0] * box[1] / n)
        else:
            areas = _float_array("areas", self.areas, (n,))
            if np.any(areas <= 0):
                k = int(np.argmax(areas <= 0))
                raise ValueError(f"areas must be > 0; areas[{k}] = {areas[k]!r}")
        radii = None
        if self.radii is not None:
            radii = _float_array("radii", self.radii, (n,))
            if np.any(radii <= 0):
                k = int(np.argmax(radii <= 0))
                raise ValueError(f"radii must be > 0; radii[{k}] = {radii[k]!r}")
            radii = _readonly(radii)
        if self.contacts is not None:
            if not isinstance(self.contacts, Contacts):
                raise TypeError(f"contacts must be a Contacts instance, got {type(self.contacts).__name__}")
            if len(self.contacts) and (self.contacts.i.max() >= n or self.contacts.j.max() >= n):
                raise ValueError(f"a contact refers to a particle index >= N = {n}")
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

    def select(self, keep: np.ndarray, *, reason: str = "") -> "Sample":
        """A new sample with only the particles where ``keep`` is true.

        Contacts among kept particles are kept (re-indexed) and per-particle metadata
        lists are filtered; see :func:`stresscorr.domains.subset`.
        """
        from .domains import subset

        return subset(self, keep, reason=reason)
