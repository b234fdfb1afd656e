"""The data model: one configuration of particles with per-particle stresses.

Conventions owned here
    * Stress is **tension positive** (the mechanics sign; LAMMPS' ``stress/atom`` sign),
      in the stress units of the dimension (2D: force per length; 3D: force per area),
      *not* stress x area (or x volume).
    * Components are the plain ones of :mod:`stresscorr.theory.notation`, which keys the
      order on the dimension: ``(xx, yy, xy)`` in 2D, the Voigt order
      ``(xx, yy, zz, yz, xz, xy)`` in 3D.
    * The geometry is a :class:`~stresscorr.box.Box`: lengths ``(Lx, Ly)`` or
      ``(Lx, Ly, Lz)``, lower corner ``origin`` (default the zero vector), ``periodic``,
      and for a sheared (triclinic) cell its tilt (given as a tilted ``Box``);
      positions lie in the cell, ``[origin, origin + box)`` when orthogonal.
      ``periodic=True`` (default) means a periodic box; ``periodic=False`` a bounded
      domain (an experiment), for which the box is the bounding box used to define the
      Fourier grid. Lees-Edwards data (images shifted rather than the cell tilted) are
      mapped onto the equivalent tilted cell by :func:`lees_edwards`.
    * ``areas`` (2D) or ``volumes`` (3D; the same field under its 3D name) are the
      per-particle measures, with ``sum ~`` the box's area or volume in a dense periodic
      packing (Voronoi cells); the default is ``box volume / N``.
    * The dimension of a sample is the dimension of its box; the shapes of positions
      ``(N, d)``, stresses ``(N, n)`` (``n`` components of the notation) and contact
      vectors ``(M, d)`` follow from it. :data:`DIMENSIONS` lists those the package
      analyses.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .box import Box, box_lengths
from .theory.notation import notation
from .validation import check_flag, check_type, float_array, index_array, require_all

__all__ = ["DIMENSIONS", "Contacts", "Sample", "lees_edwards"]

#: The dimensions of the samples the package analyses (the theory and the estimator take
#: both; the readers, the pipeline and the figures are 2D for now).
DIMENSIONS: tuple[int, ...] = (2, 3)


class _FromBox:
    """Default of ``Sample.origin`` and ``Sample.periodic``: the box's, or ``(0, ..., 0)`` and ``True``."""

    def __repr__(self) -> str:
        return "<from box>"


_FROM_BOX: Any = _FromBox()


def _readonly(arr: np.ndarray) -> np.ndarray:
    arr = np.array(arr, copy=True)
    arr.flags.writeable = False
    return arr


def _dimension(value: Any) -> int:
    """The dimension a box value asks for: its ``dim``, its number of lengths, else the first of :data:`DIMENSIONS`.

    A value of an unsupported length falls back to the default, so that the box check
    names the shape it expected (``box must have shape (2,), got (4,)``).
    """
    if isinstance(value, Box):
        return value.dim
    try:
        shape = np.shape(value)
    except ValueError:  # ragged
        shape = ()
    return shape[0] if len(shape) == 1 and shape[0] in DIMENSIONS else DIMENSIONS[0]


def _vector_dimension(value: Any) -> int:
    """The dimension of an ``(M, d)`` array of vectors, else the first of :data:`DIMENSIONS`."""
    try:
        shape = np.shape(value)
    except ValueError:
        shape = ()
    return shape[1] if len(shape) == 2 and shape[1] in DIMENSIONS else DIMENSIONS[0]


@dataclass(frozen=True, eq=False)
class Contacts:
    """Contact forces of one configuration.

    Parameters
    ----------
    i, j : array_like of int, shape (M,)
        Particle indices (0-based, into the sample's arrays) of each contact, listed
        once. ``j = -1`` marks a contact of particle ``i`` with a wall.
    force : array_like, shape (M, 2)
        Force exerted **on particle i by j** (on j it is ``-force``). Its number of
        columns is the dimension of the contacts (:attr:`dim`).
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
        i = index_array("contacts.i", self.i)
        j = index_array("contacts.j", self.j)
        if j.shape != i.shape:
            raise ValueError(f"contacts.i and contacts.j must have equal lengths, got {i.shape[0]} and {j.shape[0]}")
        m = i.shape[0]
        dim = _vector_dimension(self.force)
        for name in ("force", "branch_i", "branch_j"):
            object.__setattr__(self, name, _readonly(float_array(f"contacts.{name}", getattr(self, name), (m, dim))))
        require_all(i >= 0, "contact indices i", i, must="be >= 0", label="contacts.i")
        require_all(j >= -1, "contact indices j", j, must="be >= -1 (-1 = wall)", label="contacts.j")
        same = i == j
        if np.any(same):
            k = int(np.argmax(same))
            raise ValueError(f"contact {k} joins particle {int(i[k])} to itself (contacts.i[{k}] == contacts.j[{k}])")
        object.__setattr__(self, "i", _readonly(i))
        object.__setattr__(self, "j", _readonly(j))

    def __len__(self) -> int:
        return int(self.i.shape[0])

    @property
    def dim(self) -> int:
        """The dimension of the force and branch vectors."""
        return int(self.force.shape[1])


@dataclass(frozen=True, eq=False)
class Sample:
    """One configuration: positions and per-particle stresses in a box.

    Parameters
    ----------
    positions : array_like, shape (N, 2) or (N, 3)
        ``(N, d)`` for a box of dimension ``d``.
    stress : array_like, shape (N, 3) or (N, 6)
        Per-particle stress, plain components ``(xx, yy, xy)`` in 2D and
        ``(xx, yy, zz, yz, xz, xy)`` in 3D, tension positive, in stress units.
    box : (float, float), (float, float, float) or Box
        ``(Lx, Ly)`` or ``(Lx, Ly, Lz)``, all > 0; or a :class:`~stresscorr.box.Box`,
        which carries the origin and the periodicity too (then ``origin`` and
        ``periodic`` may be left out, and if given must agree with it), and the tilt of a
        sheared cell (``Box(lengths, tilt=xy)``; the only way to give one).
    areas : array_like, shape (N,), optional
        Per-particle areas (> 0; volumes in 3D); default ``box volume / N``.
    radii : array_like, shape (N,), optional
        Particle radii (> 0).
    contacts : Contacts, optional
        Contact forces, for bond-resolved stresses and checks.
    periodic : bool
        Periodic box (default) or bounded domain.
    origin : (float, float) or (float, float, float)
        Lower corner of the box (default the zero vector).
    metadata : dict
        Free-form provenance (seed, file, frame ...).
    volumes : array_like, shape (N,), optional
        The per-particle measure under its 3D name: give ``areas`` or ``volumes``, not
        both; either way ``sample.areas`` and ``sample.volumes`` are the same array.

    Attributes
    ----------
    box : tuple of float
        The box *lengths* ``(Lx, Ly)``, whatever was given (a tuple or a Box), so that
        code reading ``sample.box``, ``sample.origin`` and ``sample.periodic`` sees what
        it always saw. (For a tilted cell, the diagonal of its edge matrix: the tilt is
        ``sample.cell.tilt``.)
    cell : Box
        The box as one value (lengths, origin, periodic): what the estimator, the
        Fourier adapter and the domains take. ``sample.cell.lengths == sample.box``.
    dim : int
        The dimension, ``cell.dim``.
    volumes : ndarray
        The same array as ``areas`` (the per-particle measure of the dimension).
    """

    positions: np.ndarray
    stress: np.ndarray
    box: tuple[float, float]
    areas: np.ndarray | None = None
    radii: np.ndarray | None = None
    contacts: Contacts | None = None
    periodic: bool = _FROM_BOX
    origin: tuple[float, float] = _FROM_BOX
    metadata: dict = field(default_factory=dict)
    volumes: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        dim = _dimension(self.box)
        if dim not in DIMENSIONS:
            raise ValueError(
                f"a Sample is {' or '.join(f'{d}D' for d in DIMENSIONS)}: got a {dim}D box {self.box!r}"
            )
        # The box first: its number of lengths sets the shapes asked of positions and stress.
        lengths = None if isinstance(self.box, Box) else box_lengths(self.box, dim)
        # the box sets the dimension: a mismatch names both (a 3D box with 2D positions)
        positions = float_array("positions", self.positions, (None, dim), f" (the box {self.box!r} is {dim}D)")
        n = positions.shape[0]
        if n == 0:
            raise ValueError("a sample needs at least one particle (positions is empty)")
        per_particle = f" (N = {n} particles in positions)"
        stress = float_array("stress", self.stress, (n, notation(dim).n_components), per_particle)
        if isinstance(self.box, Box):
            cell = self.box
            for name in ("periodic", "origin"):
                given = getattr(self, name)
                if given is not _FROM_BOX and not _same(given, getattr(cell, name)):
                    raise ValueError(
                        f"{name} = {given!r} disagrees with the box given, {cell!r}; give the {name} in the Box only"
                    )
            check_type("metadata", self.metadata, dict, must="be a dict")
        else:
            periodic = True if self.periodic is _FROM_BOX else check_flag("periodic", self.periodic)
            check_type("metadata", self.metadata, dict, must="be a dict")
            origin = (0.0,) * dim if self.origin is _FROM_BOX else float_array("origin", self.origin, (dim,))
            cell = Box(lengths, origin=origin, periodic=periodic)
        inside = cell.contains(positions)
        if not np.all(inside):
            k = int(np.argmax(~inside))
            raise ValueError(
                f"positions of {int((~inside).sum())} particle(s) lie outside the box "
                f"{cell.extent_text()} (origin + box); first: index {k} at {tuple(positions[k].tolist())}"
                + ("; wrap periodic coordinates into the box first" if cell.periodic else "")
            )
        given, name = self.areas, "areas"
        if self.volumes is not None:
            if self.areas is not None and self.volumes is not self.areas:
                raise ValueError(
                    "give areas or volumes, not both: they are the same per-particle measure (volumes is its 3D name)"
                )
            given, name = self.volumes, "volumes"
        if given is None:
            areas = np.full(n, cell.volume / n)
        else:
            areas = float_array(name, given, (n,), per_particle)
            require_all(areas > 0, name, areas, must="be > 0")
            with np.errstate(over="ignore"):
                total = float(np.sum(areas))
            if not np.isfinite(total):
                raise ValueError(f"{name} are too large for float64: their sum overflows (largest {float(areas.max())!r})")
        radii = None
        if self.radii is not None:
            radii = float_array("radii", self.radii, (n,), per_particle)
            require_all(radii > 0, "radii", radii, must="be > 0")
            radii = _readonly(radii)
        if self.contacts is not None:
            c = check_type("contacts", self.contacts, Contacts, must="be a Contacts instance")
            if c.dim != dim:
                raise ValueError(f"the contacts hold {c.dim}D vectors but the box is {dim}D")
            too_big = (c.i >= n) | (c.j >= n)
            if np.any(too_big):
                k = int(np.argmax(too_big))
                raise ValueError(
                    f"contact {k} ({int(c.i[k])}, {int(c.j[k])}) refers to a particle index >= N = {n} "
                    "(indices are 0-based, into the sample's arrays)"
                )
        object.__setattr__(self, "positions", _readonly(positions))
        object.__setattr__(self, "stress", _readonly(stress))
        object.__setattr__(self, "box", cell.lengths)
        object.__setattr__(self, "origin", cell.origin)
        areas = _readonly(areas)
        object.__setattr__(self, "areas", areas)
        object.__setattr__(self, "volumes", areas)
        object.__setattr__(self, "radii", radii)
        object.__setattr__(self, "periodic", cell.periodic)
        object.__setattr__(self, "metadata", dict(self.metadata))
        object.__setattr__(self, "_cell", cell)

    @property
    def cell(self) -> Box:
        """The box as a :class:`~stresscorr.box.Box` (lengths ``box``, ``origin``, ``periodic``)."""
        return self._cell

    @property
    def dim(self) -> int:
        """The dimension of the sample (of its box)."""
        return self._cell.dim

    @property
    def n_particles(self) -> int:
        return int(self.positions.shape[0])

    @property
    def box_area(self) -> float:
        """The area of the box, ``Lx Ly`` (its volume, ``cell.volume``, in any dimension)."""
        return self._cell.volume

    @property
    def spacing(self) -> float:
        """Mean interparticle spacing ``a``: ``sqrt(A_box / N)`` in a periodic box.

        In a bounded domain the bounding box is not the occupied area, so ``a`` is
        ``sqrt(sum(areas) / N)``, the root of the mean particle area. (In ``d``
        dimensions, the ``d``-th root of the volume per particle.)
        """
        if self.periodic:
            return _root(self.box_area / self.n_particles, self.dim)
        return _root(np.sum(self.areas) / self.n_particles, self.dim)

    def mean_stress(self) -> np.ndarray:
        """Area-weighted mean stress ``sum a_p sigma_p / sum a_p``."""
        return np.average(self.stress, axis=0, weights=self.areas)

    def replace(self, **changes: Any) -> "Sample":
        """A copy with some fields changed (validated again); every other field is kept.

        The one way to derive a sample from another: rebuilding one field by field
        silently drops the fields one forgets (``periodic``, ``origin``...). A
        :class:`~stresscorr.box.Box` given as ``box`` brings its own origin and
        periodicity (unless these are changed too). A tilted cell is kept as it is (its
        tilt with it) unless ``box`` is given: lengths give an orthogonal box.
        """
        if "box" not in changes and self._cell.tilted:
            # sample.box holds the lengths only: rebuild the tilted cell, with any new origin or periodicity
            cell = self._cell
            changes["box"] = Box(cell.lengths, origin=changes.pop("origin", cell.origin),
                                 periodic=changes.pop("periodic", cell.periodic), tilt=cell.tilt)
        if isinstance(changes.get("box"), Box):
            changes.setdefault("origin", _FROM_BOX)
            changes.setdefault("periodic", _FROM_BOX)
        if "areas" in changes or "volumes" in changes:  # one measure, two names: the one given wins
            changes.setdefault("areas", None)
            changes.setdefault("volumes", None)
        return dataclasses.replace(self, **changes)

    def select(self, keep: np.ndarray, *, reason: str = "") -> "Sample":
        """A new sample with only the particles where ``keep`` (boolean, shape ``(N,)``) is true.

        Contacts are kept (re-indexed) when both of their particles are kept (wall
        contacts when their particle is), and per-particle lists in the metadata (any
        list of length N other than ``files``, e.g. ``ids``, ``edge_flags``) are filtered
        too; ``metadata["selections"]`` records ``reason`` and the counts. Stresses are
        not recomputed: a kept particle keeps the stress of all its contacts. Box, origin
        and periodicity are kept. (:func:`stresscorr.domains.subset` is the same as a
        function.)
        """
        keep = np.asarray(keep)
        if keep.dtype != bool or keep.shape != (self.n_particles,):
            raise ValueError(f"keep must be a boolean array of shape ({self.n_particles},), got {keep.dtype} {keep.shape}")
        if not keep.any():
            raise ValueError(f"the selection ({reason or 'keep'}) removes every particle")
        n = self.n_particles
        contacts = None
        if self.contacts is not None:
            c = self.contacts
            new_index = np.cumsum(keep) - 1
            ok = keep[c.i] & ((c.j < 0) | keep[np.maximum(c.j, 0)])
            j = np.where(c.j[ok] < 0, -1, new_index[np.maximum(c.j[ok], 0)])
            contacts = Contacts(new_index[c.i[ok]], j, c.force[ok], c.branch_i[ok], c.branch_j[ok])
        metadata = {}
        for key, value in self.metadata.items():
            if isinstance(value, (list, np.ndarray)) and len(value) == n and key != "files":
                value = [v for v, k in zip(value, keep) if k] if isinstance(value, list) else np.asarray(value)[keep]
            metadata[key] = value
        metadata["selections"] = list(self.metadata.get("selections", [])) + [
            {"reason": reason, "kept": int(keep.sum()), "of": n}
        ]
        return Sample(
            self.positions[keep], self.stress[keep], self.cell, areas=self.areas[keep],
            radii=None if self.radii is None else self.radii[keep], contacts=contacts, metadata=metadata,
        )


def lees_edwards(sample: Sample, offset: float) -> Sample:
    """``sample`` under Lees-Edwards boundaries of wall offset ``offset``, as the same sample on the tilted cell.

    Lees-Edwards data keep an orthogonal periodic box and shift the images instead: a particle
    seen across ``y = Ly`` sits ``offset`` further along x (``offset = gamma_dot t Ly``, the
    displacement of the upper image; flow along x, gradient along y). Those images are the
    lattice of the cell ``a = (Lx, 0)``, ``b = (offset, Ly)``, so the sample *is* a sample of
    that tilted cell (:meth:`Box.lees_edwards <stresscorr.box.Box.lees_edwards>`: tilt
    ``xy = offset`` reduced into ``[-Lx/2, Lx/2)``). The positions are wrapped into it (whole
    edge vectors: the same particles), stresses, areas, radii and contacts are kept (branch
    vectors are minimum-image separations, the same in both descriptions), and
    ``metadata["lees_edwards_offset"]`` records the offset. The correlations of the result
    are those of the Lees-Edwards system: its modes are the reciprocal lattice of the
    tilted cell, the wavevectors for which ``exp(-i q.r)`` is periodic under the shifted images.

    Raises
    ------
    ValueError
        If the sample is not periodic or its box is already tilted.
    """
    if not isinstance(sample, Sample):
        raise TypeError(f"sample must be a stresscorr.Sample, got {type(sample).__name__}")
    cell = sample.cell
    if not cell.periodic:
        raise ValueError("Lees-Edwards boundaries are periodic: this sample's box is not (periodic=False)")
    if cell.tilted:
        raise ValueError(f"this sample's box is already tilted ({cell.extent_text()}): Lees-Edwards data have an orthogonal box")
    tilted = Box.lees_edwards(cell.lengths, offset, origin=cell.origin)
    metadata = dict(sample.metadata, lees_edwards_offset=float(offset))
    return sample.replace(positions=tilted.wrap(sample.positions), box=tilted, metadata=metadata)


def _same(given: Any, value: Any) -> bool:
    """``given`` (an origin or a periodic flag as a user wrote it) equals the box's ``value``."""
    if isinstance(value, tuple):
        try:
            return np.shape(given) == (len(value),) and tuple(float(v) for v in given) == value
        except (TypeError, ValueError):
            return False
    return isinstance(given, (bool, np.bool_)) and bool(given) == value


def _root(volume_per_particle: float, dim: int) -> float:
    """``a = (V / N)^(1/d)`` as a float (``sqrt`` in 2D)."""
    if dim == 2:
        return float(np.sqrt(volume_per_particle))
    return float(volume_per_particle ** (1.0 / dim))
