"""LAMMPS text dumps: per-atom stresses (``dump custom``) and contacts (``dump local``).

Files: one, or one per frame
    A multi-frame dump (``dump 1 all custom 400 snap.dump ...``) and one file per frame
    (``dump 1 all custom 400 snap.*.dump ...``, LAMMPS writes the timestep for ``*``) read
    the same: the reader takes any number of files, tells atom dumps (``ITEM: NUMBER OF
    ATOMS``) from ``dump local`` files (``ITEM: NUMBER OF ENTRIES``) by their header, puts
    the frames of all the atom dumps in timestep order (not file-name order) and matches
    each with the contact frame of its timestep. A timestep found twice is an error naming
    both places. Frames may differ in particle count and box; the ensemble analysis treats
    them as it treats any samples (:func:`stresscorr.analysis.analyze_samples`: boxes
    within 1% rescaled, the sheared cells of a ``fix deform`` run within 1% strain mapped
    affinely onto the first frame's, others refused, naming the frame's file). Patterns
    (``"snap.*.dump"``) are expanded by :func:`stresscorr.io.readers.expand_paths`.
Per-atom dump (``dump custom ... id x y radius c_s[1] c_s[2] c_s[4]``)
    Columns are found by the names of the ``ITEM: ATOMS`` header. Positions from ``x y``,
    ``xu yu`` (wrapped back into a periodic box) or ``xs ys`` (scaled). Atoms are sorted
    by ``id`` (dumps list them in any order); the ids are kept in ``metadata['ids']``.
Stress
    ``compute stress/atom`` gives **stress x area** in 2D (LAMMPS calls it stress x
    volume), tension positive (minus the per-atom pressure), components ``[1] [2] [4]``
    = ``xx yy xy``. The reader divides by a per-atom area: the column named ``area``
    (e.g. ``c_vor[1]`` of ``compute voronoi/atom``, which is an area in 2D), or by
    default the box area / N (right on a lattice; approximate in a disordered packing,
    but the estimator uses ``a_p sigma_p``, the raw column, so the correlations do not
    depend on the choice). ``stress_columns`` default: ``c_<name>[1], c_<name>[2],
    c_<name>[4]`` of the one ``<name>`` that has all three (several are refused: name
    them). Several triples, or several compute names, are added: a virial split into
    pair and fix parts (``compute sp all stress/atom NULL pair``, ``compute sf all
    stress/atom NULL fix``) is ``stress_columns=["c_sp", "c_sf"]``.
Kinetic stress (``kinetic=True``, off by default)
    ``-m v_a v_b`` per atom from the ``mass vx vy`` columns, added to stress x area. Off by
    default because the contact (virial) stress of ``stress/atom NULL virial`` is the
    force-balanced field that elasticity theory describes; the kinetic part is momentum
    flux, white in ``q`` and not transverse, and ``stress/atom`` without ``virial``
    already includes it (turning this on then counts it twice).
Contacts (``dump local``): the one convention
    Every contact row becomes the force **on id1 by id2** (a vector, ``Contacts.force``), and
    branch vectors from each centre to a common contact point (``b_i - b_j = x_j - x_i``,
    minimum image). A pair listed twice (``newton off`` across processors) must repeat the
    force with the opposite sign when its ids are swapped (within ``duplicate_rtol``); the
    first copy is kept. Two column layouts of ``ITEM: ENTRIES`` exist:

    *pair layout* (:class:`LammpsDumpReader`; any LAMMPS run)
        ``compute pa all property/local patom1 patom2`` and ``compute pf all pair/local fx
        fy`` dumped together: by default the first four columns are ``id1, id2, fx, fy``,
        the force on ``id1`` by ``id2``; when the header has exactly six columns the last
        two are added to it as a tangential force ``tx, ty`` (``contact_columns`` names 4
        or 6 columns explicitly). Measured with LAMMPS 2025.7.22: for ``pair_style
        granular`` the ``fx fy`` of ``pair/local`` are the *normal* force only, and ``p1
        p2`` are the tangential force on ``id1``, so dump ``c_pa[1] c_pa[2] c_pf[1] c_pf[2]
        c_pf[3] c_pf[4]`` of ``pair/local fx fy p1 p2``. The layout has no separation, so
        the contact point is placed on the line of centres, splitting the distance in the
        ratio of the radii (needs the ``radius`` column). When the atom dump has no stress
        columns the stress is computed from these contacts.
    *granular layout* (:func:`granular_contacts`; the ``contacts.dump`` of
    :mod:`stresscorr.samples`)
        Seven columns :data:`GRANULAR_CONTACT_COLUMNS` ``id1 id2 fn ftx fty dx dy`` of
        ``property/local patom1 patom2`` and ``pair/local force p1 p2 p10 p11``: ``fn``
        the signed normal force (``> 0`` repulsive), ``ft`` the tangential force on
        ``id1``, ``d = x1 - x2`` as LAMMPS computed it. The force on ``id1`` is
        ``fn n + ft`` with ``n = d / |d|``; rows whose ``fn, ftx, fty`` are all zero
        (neighbours not touching) are not contacts. The contact point is LAMMPS' granular
        one, ``x1 - n (R1 - delta/2)`` with the overlap ``delta = R1 + R2 - |d|``.

    The two contact points agree for equal radii; for unequal radii they split a
    contact's moment differently between the two discs, never the total stress.
Modules
    :func:`read_dump_frames` (and :func:`read_dump_frame` for a single ``write_dump``
    frame) is the one parser of LAMMPS text dumps in the package
    (:mod:`stresscorr.io._dump_text`): frames of ``ITEM: ATOMS`` or ``ITEM: ENTRIES`` with
    their box, periodicity flags and a line-numbered :class:`~stresscorr.io._text.Table`
    of float64 columns. What the columns mean in each dimension (positions, stress
    components, velocities, contact columns, the measure's name) is one table keyed by
    the dimension (:mod:`stresscorr.io._dump_columns`); the contact layouts are
    :mod:`stresscorr.io._dump_contacts`. This module is the reader, written once for 2D,
    tilted 2D and 3D frames: every frame becomes a :class:`~stresscorr.box.Box` cell.
LAMMPS' own xy
    ``stress/atom`` tallies ``xy = sum r_x f_y``, *not* symmetrised: with tangential
    forces it differs from the symmetric stress of :mod:`stresscorr.stress` by half the
    contact torque on the particle (zero only in torque balance). xx and yy agree.
Box
    ``ITEM: BOX BOUNDS``; ``pp`` in x and y means periodic, ``f``/``s``/``m`` in both
    means a bounded domain; the z bounds are ignored (in 2D).
3D dumps (:class:`LammpsDumpReader`, ``dimension``)
    A dump whose header has the z column of its positions (``x y z``, ``xu yu zu``, ``xs ys
    zs``) is read in 3D: the box of the three bounds lines (triclinic ``xy xz yz`` as
    below, all three tilts kept), ``pp pp pp`` or bounded in all three, and the Voigt
    stress ``(xx, yy, zz, yz, xz, xy)`` = ``stress/atom`` columns ``[1] [2] [3] [6] [5]
    [4]`` (LAMMPS' order is ``xx yy zz xy xz yz``) divided by the per-atom volume (the
    ``volume`` column, or box volume / N), the same sign as in 2D. Contacts of the pair
    layout carry 3D force vectors (``id1 id2 fx fy fz[, tx ty tz]``). ``dimension=2``
    reads a 2D run that dumped ``z`` as before.
Triclinic (sheared) boxes
    ``ITEM: BOX BOUNDS xy xz yz pp pp pp`` (``fix deform ... xy erate``, ``change_box all
    triclinic``): :func:`read_dump_frames` takes the three numbers of each bounds line
    (LAMMPS writes the *bounding box* of the tilted cell) back to the cell
    (:mod:`stresscorr.io._dump_text` gives the arithmetic) and the tilts
    :attr:`DumpFrame.tilt` ``(xy, xz, yz)``. The sample's box is the tilted
    :class:`~stresscorr.box.Box` of lengths ``(xhi - xlo, yhi - ylo)``, origin ``(xlo,
    ylo)`` and tilt ``xy``; scaled coordinates ``xs ys`` are its fractional coordinates
    (``r = lo + H s``), wrapping and the contacts' minimum images are taken in fractional
    coordinates (``Box`` methods). A 2D reading needs ``xz = yz = 0`` (the third edge along
    z; LAMMPS' 2D boxes have them): other values are refused at the frame
    (:data:`TRICLINIC_REFUSAL`). Orthogonal dumps read as before, to the last bit.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..box import Box
from ..sample import Contacts, Sample
from ..stress import stress_from_contacts
from ..theory.notation import notation
from ._dump_columns import DUMP_DIMENSIONS, DumpDimension, reading_dimension, resolve_stress
# the column tables, importable from here as they always were
from ._dump_columns import KINETIC_COLUMNS, KINETIC_COLUMNS_3D, POSITION_COLUMNS, STRESS_COMPONENTS  # noqa: F401
from ._dump_contacts import GRANULAR_CONTACT_COLUMNS, granular_contacts, pair_contacts
from ._dump_text import DumpFrame, read_dump_frame, read_dump_frames, unique_timesteps
from ._options import check_column_names, check_rtol
from .base import FrameReader
from .errors import DataFormatError

__all__ = [
    "GRANULAR_CONTACT_COLUMNS",
    "DumpFrame",
    "LammpsDumpReader",
    "granular_contacts",
    "read_dump_frame",
    "read_dump_frames",
    "read_lammps_dump",
]

#: Why a triclinic dump is refused in 2D (``.format(xz=..., yz=...)``).
TRICLINIC_REFUSAL = (
    "a 2D reading of a triclinic box needs the tilts xz = yz = 0 (the third edge along z), got xz = {xz!r}, "
    "yz = {yz!r}: dump the 2D run itself (LAMMPS' 2D boxes tilt in xy only)"
)


@dataclass(frozen=True)
class _Atoms:
    """The atoms of one frame: sorted by id, placed in the frame's cell."""

    ids: np.ndarray
    positions: np.ndarray
    radii: np.ndarray | None
    rows: np.ndarray  # the table row of each atom
    cell: Box


def _bounds(fr: DumpFrame, layout: DumpDimension) -> np.ndarray:
    """``(d, 2)``: lo and hi of each axis of the frame's cell (the z bounds in 3D only)."""
    return np.vstack([fr.bounds, fr.z_bounds])[: layout.dim]


def _alternatives(column_sets: Sequence[Sequence[str]]) -> str:
    """``x y, xu yu or xs ys``."""
    words = [" ".join(cols) for cols in column_sets]
    return ", ".join(words[:-1]) + " or " + words[-1]


def _check_frame(fr: DumpFrame, area: str | None, kinetic: bool, layout: DumpDimension) -> None:
    """Refuse a frame the reading cannot use, at its ``ITEM: TIMESTEP`` line (columns, box, periodicity)."""
    t, name = fr.table, fr.path
    if not t.has("id"):
        raise DataFormatError(name, fr.line, f"timestep {fr.timestep}: no 'id' column in {list(t.names)}")
    if not any(all(t.has(c) for c in cols) for cols in layout.positions):
        raise DataFormatError(
            name, fr.line, f"timestep {fr.timestep}: no {_alternatives(layout.positions)} columns in {list(t.names)}"
        )
    if len(t) == 0:
        raise DataFormatError(name, fr.line, f"timestep {fr.timestep}: no atoms")
    if area is not None and not t.has(area):
        raise DataFormatError(name, fr.line, f"timestep {fr.timestep}: no {layout.measure} column {area!r} in {list(t.names)}")
    if kinetic:
        missing = [c for c in layout.kinetic_columns if not t.has(c)]
        if missing:
            velocities = " ".join(layout.velocities)
            raise DataFormatError(
                name, fr.line, f"timestep {fr.timestep}: the kinetic stress{layout.qualifier} needs the columns "
                f"{velocities} mass (dump custom ... {velocities} mass); no {' '.join(missing)} in {list(t.names)}",
            )
    if any(v != 0.0 for v in fr.tilt[layout.n_tilts:]):  # a 2D box tilts in xy only
        raise DataFormatError(name, fr.line, f"timestep {fr.timestep}: " + TRICLINIC_REFUSAL.format(xz=fr.tilt[1], yz=fr.tilt[2]))
    flags = (*fr.flags, fr.z_flag)[: layout.dim]
    if len({f == "pp" for f in flags}) != 1:
        raise DataFormatError(name, fr.line, f"mixed periodicity {flags} is not supported{layout.periodicity_note}")
    bounds = _bounds(fr, layout)
    if np.any(bounds[:, 1] <= bounds[:, 0]):
        raise DataFormatError(name, fr.line, f"empty box {bounds.tolist()}")
    measure = 1.0
    for length in bounds[:, 1] - bounds[:, 0]:  # Python floats: an overflow is inf, an underflow 0
        measure *= float(length)
    if not (measure >= np.finfo(float).tiny and np.isfinite(measure)):
        raise DataFormatError(name, fr.line, f"box {bounds.tolist()} has no usable float64 {layout.unusable_measure}")


def _cell(fr: DumpFrame, layout: DumpDimension) -> Box:
    """The frame's cell: the bounds of its ``layout.dim`` axes, its tilts, ``pp`` or bounded."""
    bounds = _bounds(fr, layout)
    lo = bounds[:, 0]
    return Box(tuple(float(v) for v in bounds[:, 1] - lo), origin=tuple(float(v) for v in lo),
               periodic=fr.flags[0] == "pp", tilt=fr.tilt[: layout.n_tilts])


def _in_rectangle(fr: DumpFrame, ids: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The positions of an orthogonal 2D frame in its box, wrapped when periodic, else refused outside it.

    The arithmetic of the bounds themselves (``lo + mod(x - lo, L)``, a tolerance about ``lo``
    and ``hi``) and closed intervals in the message, as 2D dumps were always read: the
    :class:`~stresscorr.box.Box` methods that :func:`_in_cell` uses can differ from it in the
    last bit at the faces, and name half-open intervals.
    """
    lo, hi = fr.bounds[:, 0], fr.bounds[:, 1]
    length = hi - lo
    if fr.flags[0] == "pp":
        x = lo + np.mod(x - lo, length)
        return np.where(x >= hi, lo, x)  # mod can round up to exactly L
    tol = 1e-9 * length
    outside = ~np.all((x >= lo - tol) & (x <= hi + tol), axis=1)
    if np.any(outside):
        k = int(np.argmax(outside))
        raise fr.table.error(
            k,
            f"atom id {int(ids[k])} at {tuple(x[k].tolist())} lies outside the box "
            f"[{lo[0]:g}, {hi[0]:g}] x [{lo[1]:g}, {hi[1]:g}] of timestep {fr.timestep}",
        )
    return x


def _in_cell(fr: DumpFrame, ids: np.ndarray, cell: Box, x: np.ndarray) -> np.ndarray:
    """The positions of a frame in ``cell`` (2D tilted or 3D): wrapped when periodic, else refused outside it."""
    if cell.periodic:
        return cell.wrap(x)
    outside = ~cell.contains(x)
    if np.any(outside):
        k = int(np.argmax(outside))
        raise fr.table.error(
            k, f"atom id {int(ids[k])} at {tuple(x[k].tolist())} lies outside the box {cell.extent_text()} "
            f"of timestep {fr.timestep}",
        )
    return x


def _atoms_of(fr: DumpFrame, layout: DumpDimension) -> _Atoms:
    """The atoms of a frame, sorted by id (a repeated id is refused), in (wrapped into) its cell."""
    t = fr.table
    ids = t.int_column("id")
    order = np.argsort(ids, kind="stable")
    rep = np.flatnonzero(np.diff(ids[order]) == 0)
    if rep.size:
        raise t.error(int(order[rep[0] + 1]), f"atom id {int(ids[order[rep[0]]])} appears twice at timestep {fr.timestep}")
    cell = _cell(fr, layout)
    wrapped, unwrapped, scaled = layout.positions
    if all(t.has(c) for c in wrapped):
        x = np.column_stack([t.column(c) for c in wrapped])
    elif all(t.has(c) for c in unwrapped):
        x = np.column_stack([t.column(c) for c in unwrapped])
    else:  # scaled coordinates are the fractional coordinates of the cell (tilted or not)
        x = cell.cartesian(np.column_stack([t.column(c) for c in scaled]))
    x = _in_rectangle(fr, ids, x) if cell.dim == 2 and not cell.tilted else _in_cell(fr, ids, cell, x)
    radii = None
    if t.has("radius"):
        bad = ~(t.column("radius") > 0)
        if np.any(bad):
            k = int(np.argmax(bad))
            raise t.error(k, f"radius must be > 0, got {float(t.column('radius')[k])!r}")
        radii = t.column("radius")[order]
    return _Atoms(ids[order], x[order], radii, order, cell)


class LammpsDumpReader(FrameReader):
    """Frames of LAMMPS text dumps: one file or one per frame, with contact dumps or without.

    Parameters
    ----------
    *paths : str or os.PathLike
        ``dump custom`` files (``ITEM: ATOMS``: ``id``, positions, per-atom stress x area)
        and, optionally, ``dump local`` files (``ITEM: ENTRIES``: ``id1 id2 fx fy[, tx, ty]``
        per contact), in any order and any number: each file is told apart by its header,
        and the frames of all the atom dumps are one ensemble, ordered by timestep (not by
        file name: ``snap.1000.dump`` comes after ``snap.200.dump``). Contact frames are
        matched to atom frames by timestep; when there are contact dumps, every atom frame
        needs its contact frame. A timestep found twice (in one file or in two) is an error.
    stress_columns : sequence of str, optional
        The xx, yy, xy stress x area columns: three column names, or several triples that
        are added (a virial split into parts, e.g. ``compute sp all stress/atom NULL pair``
        and ``compute sf all stress/atom NULL fix``); a compute's name (``"c_sp"``) stands
        for its columns ``c_sp[1] c_sp[2] c_sp[4]``, so ``["c_sp", "c_sf"]`` adds the two
        parts. Default: the one compute of the header with ``[1] [2] [4]`` (several are
        refused: which to use, or to add, is the user's choice).
    area : str, optional
        Name of a per-atom area column (``c_vor[1]`` of ``compute vor all voronoi/atom``,
        the Voronoi cell's area in 2D); default box area / N.
    contact_columns : sequence of 4 or 6 str, optional
        Names of the id1, id2, fx, fy [, tx, ty] columns of the local dumps (default:
        the first four, or all six when the header has exactly six).
    duplicate_rtol : float
        Tolerance for the two copies of a contact to agree.
    kinetic : bool
        Add the kinetic stress ``-m v_a v_b`` (needs the ``vx vy mass`` columns). Off by
        default: ``compute stress/atom NULL virial``, the compute to dump, is the contact
        (virial) stress, the force-balanced field the theory describes; the kinetic part
        is momentum flux, white in ``q`` and not transverse, of order ``k_B T`` per particle
        area, and a ``stress/atom`` compute *without* ``virial`` already contains it
        (turning this on would count it twice).
    volume : str, optional
        The 3D name of ``area``: a per-atom volume column (``c_vor[1]`` of ``voronoi/atom`` in
        3D); default box volume / N. Give ``area`` or ``volume``, not both.
    dimension : {None, 2, 3}
        ``None`` (default): a dump is 3D when its header has the z column of its positions
        (``x y z``, ``xu yu zu`` or ``xs ys zs``), else 2D (every frame must agree). ``2``
        reads a 2D run that dumped ``z`` as 2D (the z column and bounds ignored, as before);
        ``3`` requires the z columns.

    3D dumps
        Positions ``x y z`` (``xu yu zu``, ``xs ys zs``), the three bounds lines (triclinic
        ``xy xz yz`` too: the :class:`~stresscorr.box.Box` with ``tilt=(xy, xz, yz)``),
        ``pp pp pp`` or all three bounded. The stress x volume of ``compute stress/atom``
        has LAMMPS' components ``[1]..[6] = xx yy zz xy xz yz``; the sample's Voigt stress
        ``(xx, yy, zz, yz, xz, xy)`` is ``[1] [2] [3] [6] [5] [4]`` divided by the volume
        (same sign as in 2D: ``stress/atom`` is tension positive). A compute name stands for
        those six columns; explicit ``stress_columns`` name six columns per part *in the
        package's Voigt order*. ``kinetic`` needs ``mass vx vy vz``. Contacts: the pair
        layout with 3D force vectors, ``id1 id2 fx fy fz[, tx ty tz]`` (5 or 8 columns;
        the default takes the first five, or all eight when the header has exactly eight);
        the contact point on the line of centres as in 2D.
    """

    format_name = "lammps-dump"
    n_paths = (1, None)
    path_usage = "atom dump(s)[, local contact dump(s)]: one file, or one per frame"

    def __init__(
        self,
        *paths: str | os.PathLike,
        stress_columns: Sequence[str] | None = None,
        area: str | None = None,
        contact_columns: Sequence[str] | None = None,
        duplicate_rtol: float = 1e-6,
        kinetic: bool = False,
        volume: str | None = None,
        dimension: int | None = None,
    ) -> None:
        duplicate_rtol = check_rtol("duplicate_rtol", duplicate_rtol)
        if stress_columns is not None:
            stress_columns = check_column_names("stress_columns", stress_columns, None)
        if contact_columns is not None:
            contact_columns = check_column_names("contact_columns", contact_columns, None)  # counts: once the dimension is known
        if area is not None and not isinstance(area, str):
            raise TypeError(f"area must be the name of a per-atom area column, got {area!r}")
        if volume is not None:
            if not isinstance(volume, str):
                raise TypeError(f"volume must be the name of a per-atom volume column, got {volume!r}")
            if area is not None:
                raise ValueError(f"give area or volume, not both (got area={area!r}, volume={volume!r}): they name the one per-atom measure column")
            area = volume
        if dimension is not None and (isinstance(dimension, bool) or dimension not in (2, 3)):
            raise ValueError(f"dimension must be None, 2 or 3, got {dimension!r}")
        if not isinstance(kinetic, (bool, np.bool_)):
            raise TypeError(f"kinetic must be True or False, got {kinetic!r}")
        if not paths:
            raise ValueError(f"format {self.format_name!r} takes at least 1 file ({self.path_usage}), got none")
        seen: dict[str, str] = {}
        for path in paths:
            key = os.path.realpath(os.fspath(path))
            if key in seen:
                raise ValueError(f"the file {os.fspath(path)} is given twice (as {seen[key]!r} and {os.fspath(path)!r})")
            seen[key] = os.fspath(path)
        atom_frames: list[DumpFrame] = []
        local_frames: list[DumpFrame] = []
        for path in paths:
            frames = list(read_dump_frames(path, None))
            (atom_frames if frames[0].item == "ATOMS" else local_frames).extend(frames)
        if not atom_frames:
            raise DataFormatError(
                os.fspath(paths[0]), None,
                f"no atom dump (ITEM: ATOMS) among the {len(paths)} file(s): they are all dump local (ITEM: ENTRIES) files",
            )
        # frames of one ensemble in timestep order, whichever file holds them
        self._frames_data = sorted(unique_timesteps(atom_frames), key=lambda fr: fr.timestep)
        self._local_frames = {fr.timestep: fr for fr in unique_timesteps(local_frames)}
        self.files = list(dict.fromkeys(fr.path for fr in atom_frames)) + list(dict.fromkeys(fr.path for fr in local_frames))
        first = self._frames_data[0]
        self._layout = DUMP_DIMENSIONS[reading_dimension(self._frames_data, dimension)]
        for fr in self._frames_data:
            _check_frame(fr, area, kinetic, self._layout)
        if contact_columns is not None:
            check_column_names("contact_columns", contact_columns, self._layout.contact_counts)
        self._area = area
        self._kinetic = bool(kinetic)
        self._stress_columns = resolve_stress(stress_columns, first, has_contacts=bool(local_frames), dim=self._layout.dim)
        needed = [c for triple in self._stress_columns for c in triple]
        for fr in self._frames_data:
            missing = [c for c in needed if not fr.table.has(c)]
            if missing:
                raise DataFormatError(fr.path, fr.line, f"timestep {fr.timestep}: no stress column(s) {missing} in {list(fr.table.names)}")
        self._atoms = [_atoms_of(fr, self._layout) for fr in self._frames_data]
        self._contacts: list[Contacts | None] = [None] * len(self._frames_data)
        self._frame_local: list[str | None] = [None] * len(self._frames_data)
        if local_frames:
            self._read_local(contact_columns, duplicate_rtol)

    @property
    def frames(self) -> tuple[int, ...]:
        return tuple(fr.timestep for fr in self._frames_data)

    def _frame_file(self, index: int) -> str:
        return self._frames_data[index].path

    def _read_local(self, columns: Sequence[str] | None, rtol: float) -> None:
        local = self._local_frames
        local_files = list(dict.fromkeys(lf.path for lf in local.values()))
        for k, fr in enumerate(self._frames_data):
            if fr.timestep not in local:
                where = local_files[0] if len(local_files) == 1 else f"the {len(local_files)} dump local files"
                raise DataFormatError(where, None, f"no contact entries for timestep {fr.timestep} of {fr.path}")
            lf = local[fr.timestep]
            self._frame_local[k] = lf.path
            atoms = self._atoms[k]
            self._contacts[k] = pair_contacts(lf, fr, atoms.ids, atoms.positions, atoms.radii, atoms.cell,
                                              columns=columns, rtol=rtol)

    def _build(self, index: int) -> Sample:
        fr = self._frames_data[index]
        atoms = self._atoms[index]
        layout = self._layout
        rows = atoms.rows
        n = len(atoms.ids)
        if self._area is not None:
            areas = fr.table.column(self._area)[rows]
            if np.any(areas <= 0):
                k = int(np.argmax(areas <= 0))
                raise fr.table.error(int(rows[k]), f"{layout.measure} column {self._area!r} must be > 0, got {float(areas[k])!r}")
        else:
            areas = np.full(n, atoms.cell.volume / n)
        contacts = self._contacts[index]
        if self._stress_columns:
            parts = [np.column_stack([fr.table.column(c)[rows] for c in triple]) for triple in self._stress_columns]
            moment = parts[0]
            with np.errstate(over="ignore"):
                for part in parts[1:]:  # a virial split into parts (pair, fix, ...)
                    moment = moment + part
        else:
            moment = stress_from_contacts(n, contacts, 1.0)
        if self._kinetic:  # -m v_a v_b, the components in the package's order
            m = fr.table.column("mass")[rows]
            v = [fr.table.column(c)[rows] for c in layout.velocities]
            with np.errstate(over="ignore"):
                moment = moment - m[:, None] * np.column_stack([v[a] * v[b] for a, b in notation(layout.dim).pairs])
        with np.errstate(over="ignore"):
            stress = moment / areas[:, None]
        bad = ~np.all(np.isfinite(stress), axis=1)
        if np.any(bad):
            k = int(np.argmax(bad))
            what = layout.measure
            raise fr.table.error(
                int(rows[k]), f"stress x {what} / {what} overflows float64 ({what} {float(areas[k])!r}): a corrupt {what}?"
            )
        files = [fr.path] + ([self._frame_local[index]] if self._frame_local[index] else [])
        columns = [c for triple in self._stress_columns for c in triple]
        return Sample(
            atoms.positions, stress, atoms.cell, **{f"{layout.measure}s": areas}, radii=atoms.radii, contacts=contacts,
            metadata={"format": self.format_name, "frame": fr.timestep, "timestep": fr.timestep,
                      "files": files, "ids": atoms.ids.tolist(),
                      "stress_columns": columns or None, "kinetic": self._kinetic},
        )


def read_lammps_dump(*paths: str | os.PathLike | None, **options) -> list[Sample]:
    """Read every frame of LAMMPS dumps (atom dumps and dump local files, as
    :class:`LammpsDumpReader`); ``None`` among ``paths`` is skipped (no contact file)."""
    return list(LammpsDumpReader(*(p for p in paths if p is not None), **options))
