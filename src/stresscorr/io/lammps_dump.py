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
Parser
    :func:`read_dump_frames` (and :func:`read_dump_frame` for a single ``write_dump``
    frame) is the one parser of LAMMPS text dumps in the package: frames of
    ``ITEM: ATOMS`` or ``ITEM: ENTRIES`` with their box, periodicity flags and a
    line-numbered :class:`~stresscorr.io._text.Table` of float64 columns.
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
    (``xlo_bound xhi_bound xy``, ``ylo_bound yhi_bound xz``, ``zlo_bound zhi_bound yz``:
    LAMMPS writes the *bounding box* of the tilted cell) back to the cell,
    ``xlo = xlo_bound - min(0, xy, xz, xy + xz)``, ``xhi = xhi_bound - max(0, xy, xz, xy +
    xz)``, ``ylo = ylo_bound - min(0, yz)``, ``yhi = yhi_bound - max(0, yz)``, and the tilts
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
import re
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from ..box import Box
from ..sample import Contacts, Sample
from ..stress import stress_from_contacts
from ._contacts import dedupe_contacts
from ._options import check_column_names, check_rtol
from ._text import MAX_MAGNITUDE, Table, existing_file, parse_rows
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

#: Columns the kinetic stress ``-m v_a v_b`` needs (``kinetic=True``).
KINETIC_COLUMNS = ("mass", "vx", "vy")
#: The same in 3D.
KINETIC_COLUMNS_3D = ("mass", "vx", "vy", "vz")

#: Why a triclinic dump is refused in 2D (``.format(xz=..., yz=...)``).
TRICLINIC_REFUSAL = (
    "a 2D reading of a triclinic box needs the tilts xz = yz = 0 (the third edge along z), got xz = {xz!r}, "
    "yz = {yz!r}: dump the 2D run itself (LAMMPS' 2D boxes tilt in xy only)"
)

#: Columns of the granular contact layout (module docstring), in order.
GRANULAR_CONTACT_COLUMNS = ("id1", "id2", "fn", "ftx", "fty", "dx", "dy")


@dataclass(frozen=True)
class DumpFrame:
    """One frame of a LAMMPS text dump, as :func:`read_dump_frames` parsed it."""

    timestep: int
    bounds: np.ndarray  # (2, 2): x lo hi, y lo hi
    flags: tuple[str, str]
    table: Table
    line: int  # line of "ITEM: TIMESTEP"
    item: str = "ATOMS"  # "ATOMS" (dump custom) or "ENTRIES" (dump local)
    tilt: tuple[float, float, float] = (0.0, 0.0, 0.0)  # xy, xz, yz of a triclinic box (bounds: the cell's)
    z_bounds: tuple[float, float] = (-0.5, 0.5)  # zlo zhi (the cell's; only a 3D reading uses them)
    z_flag: str = "pp"  # the third periodicity flag

    @property
    def path(self) -> str:
        return self.table.path


def read_dump_frames(path: str | os.PathLike, item: str | None = "ATOMS") -> Iterator[DumpFrame]:
    """Frames of a LAMMPS text dump; ``item`` is ``"ATOMS"`` (``dump custom``), ``"ENTRIES"``
    (``dump local``) or ``None``: whichever the first frame's ``ITEM: NUMBER OF ...`` line
    says (every frame of the file must then say the same; :attr:`DumpFrame.item`).

    Raises
    ------
    DataFileNotFoundError
        If there is no such file.
    DataFormatError
        At the line of the first problem (header, box, row count, a field that is not a
        finite number).
    """
    if item not in ("ATOMS", "ENTRIES", None):
        raise ValueError(f"item must be 'ATOMS' or 'ENTRIES' (got {item!r})")
    p = existing_file(path)
    name = str(p)
    with p.open("r", encoding="utf-8-sig", errors="replace") as fh:
        lines = enumerate(fh, start=1)

        def expect(what: str) -> tuple[int, str]:
            for lineno, text in lines:
                if text.strip():
                    return lineno, text.strip()
            raise DataFormatError(name, None, f"file ends where {what} was expected (truncated file?)")

        def number(what: str, cast=int) -> tuple[int, float]:
            lineno, text = expect(what)
            try:
                return lineno, cast(text)
            except ValueError:
                raise DataFormatError(name, lineno, f"{what} is not a number: {text!r}") from None

        first = True
        while True:
            head = None
            for lineno, text in lines:
                if text.strip():
                    head = (lineno, text.strip())
                    break
            if head is None:
                if first:
                    raise DataFormatError(name, None, "the file is empty")
                return
            first = False
            if head[1] != "ITEM: TIMESTEP":
                raise DataFormatError(name, head[0], f"expected 'ITEM: TIMESTEP', got {head[1]!r}")
            _, timestep = number("the timestep")
            if item is None:  # told by the first frame: an atom dump or a dump local
                lineno, text = expect("ITEM: NUMBER OF ATOMS or ITEM: NUMBER OF ENTRIES")
                if text not in ("ITEM: NUMBER OF ATOMS", "ITEM: NUMBER OF ENTRIES"):
                    raise DataFormatError(
                        name, lineno, f"expected 'ITEM: NUMBER OF ATOMS' (dump custom) or 'ITEM: NUMBER OF ENTRIES' "
                        f"(dump local), got {text!r}",
                    )
                item = "ATOMS" if text.endswith("ATOMS") else "ENTRIES"
            else:
                lineno, text = expect(f"ITEM: NUMBER OF {item}")
            count_item = f"NUMBER OF {item}"
            if text != f"ITEM: {count_item}":
                raise DataFormatError(name, lineno, f"expected 'ITEM: {count_item}', got {text!r}")
            _, count = number(f"the {count_item.lower()}")
            if count < 0:
                raise DataFormatError(name, lineno + 1, f"negative {count_item.lower()}: {count}")
            lineno, text = expect("ITEM: BOX BOUNDS")
            if not text.startswith("ITEM: BOX BOUNDS"):
                raise DataFormatError(name, lineno, f"expected 'ITEM: BOX BOUNDS', got {text!r}")
            words = text.split()[3:]
            triclinic = words[:3] == ["xy", "xz", "yz"]
            if triclinic:
                words = words[3:]
            elif any(w in ("xy", "xz", "yz") for w in words):
                raise DataFormatError(name, lineno, f"expected 'ITEM: BOX BOUNDS xy xz yz ...' for a triclinic box, got {text!r}")
            flags = tuple(words[:2]) if len(words) >= 2 else ("pp", "pp")
            z_flag = words[2] if len(words) >= 3 else "pp"
            bounds = np.zeros((3, 2))
            tilts = np.zeros(3)
            width = 3 if triclinic else 2
            for axis in range(3):
                ln, row = expect("box bounds")
                try:
                    vals = [float(v) for v in row.split()]
                except ValueError:
                    raise DataFormatError(name, ln, f"box bounds are not numbers: {row!r}") from None
                if len(vals) != width or not np.all(np.isfinite(vals)) or max(map(abs, vals)) > MAX_MAGNITUDE:
                    what = "two finite box bounds" if width == 2 else "two finite box bounds and a tilt factor"
                    raise DataFormatError(name, ln, f"expected {what} (|value| <= {MAX_MAGNITUDE:g}), got {row!r}")
                bounds[axis] = vals[:2]
                if triclinic:
                    tilts[axis] = vals[2]
            if triclinic:  # LAMMPS writes the bounding box of the tilted cell: back to the cell
                xy, xz, yz = tilts
                bounds[0] -= (min(0.0, xy, xz, xy + xz), max(0.0, xy, xz, xy + xz))
                bounds[1] -= (min(0.0, yz), max(0.0, yz))
            lineno, text = expect(f"ITEM: {item}")
            if not text.startswith(f"ITEM: {item}"):
                raise DataFormatError(name, lineno, f"expected 'ITEM: {item} ...', got {text!r}")
            columns = tuple(text.split()[2:])
            if not columns or len(set(columns)) != len(columns):
                raise DataFormatError(name, lineno, f"bad column header {text!r}")
            rows = []
            for _ in range(count):
                nxt = next(lines, None)
                if nxt is None or nxt[1].strip().startswith("ITEM:"):
                    at = lineno if nxt is None else nxt[0]
                    raise DataFormatError(
                        name, at, f"timestep {timestep}: expected {count} rows, found {len(rows)} (truncated file?)"
                    )
                rows.append((nxt[0], nxt[1].strip()))
            table = parse_rows(name, rows, columns, delimiter=None)
            yield DumpFrame(int(timestep), bounds[:2].copy(), flags, table, head[0], item,
                            tuple(float(v) for v in tilts), (float(bounds[2, 0]), float(bounds[2, 1])), z_flag)


def _unique_timesteps(frames: Sequence[DumpFrame]) -> list[DumpFrame]:
    """The frames (of one file or several), or an error at the second frame of a repeated
    timestep (which one is meant?), naming both places."""
    seen: dict[int, DumpFrame] = {}
    for fr in frames:
        first = seen.get(fr.timestep)
        if first is not None:
            where = f"line {first.line}" if first.path == fr.path else f"line {first.line} of {first.path}"
            raise DataFormatError(
                fr.path, fr.line, f"timestep {fr.timestep} appears twice (first at {where}); "
                "a restarted run re-dumps a timestep: keep one copy",
            )
        seen[fr.timestep] = fr
    return list(frames)


def read_dump_frame(path: str | os.PathLike, item: str = "ATOMS") -> DumpFrame:
    """The single frame of a dump written by ``write_dump`` (:func:`read_dump_frames`).

    Raises
    ------
    DataFormatError
        As :func:`read_dump_frames`, or at the second frame if there is more than one.
    """
    frames = read_dump_frames(path, item)
    try:
        first = next(frames)
        second = next(frames, None)
    finally:
        frames.close()
    if second is not None:
        raise DataFormatError(str(path), second.line, f"expected one frame, found a second (timestep {second.timestep})")
    return first


def granular_contacts(
    entries: DumpFrame,
    ids: np.ndarray,
    radii: np.ndarray,
    *,
    duplicate_rtol: float = 1e-6,
) -> Contacts:
    """The contacts of a ``dump local`` frame in the granular layout (module docstring).

    Parameters
    ----------
    entries : DumpFrame
        The ``ITEM: ENTRIES`` frame, columns :data:`GRANULAR_CONTACT_COLUMNS` by position.
    ids : ndarray of int, shape (N,)
        The atom id of each particle index of the sample.
    radii : ndarray, shape (N,)
        Radius of each particle index.
    duplicate_rtol : float
        Tolerance for the two copies of a contact to agree.

    Returns
    -------
    Contacts
        Each touching pair once, in the order of its first row; indices into ``ids``.

    Raises
    ------
    DataFormatError
        At the row of an unknown atom id, a self-contact, coincident centres, or copies of a
        contact that disagree.
    """
    rtol = check_rtol("duplicate_rtol", duplicate_rtol)
    t = entries.table
    if len(t.names) != len(GRANULAR_CONTACT_COLUMNS):
        raise DataFormatError(
            t.path, entries.line,
            f"expected the {len(GRANULAR_CONTACT_COLUMNS)} columns {' '.join(GRANULAR_CONTACT_COLUMNS)} of the "
            f"granular contact layout, got {len(t.names)}: {list(t.names)}",
        )
    ids = np.asarray(ids, dtype=np.int64)
    t = t.select(np.any(t.values[:, 2:5] != 0.0, axis=1))  # zero force: neighbours, not a contact
    pair_ids = np.column_stack([t.int_column(t.names[0]), t.int_column(t.names[1])])
    order = np.argsort(ids, kind="stable")
    look = np.searchsorted(ids[order], pair_ids)
    found = look < len(ids)
    found[found] = ids[order[look[found]]] == pair_ids[found]
    if not np.all(found):
        row, col = np.argwhere(~found)[0]
        raise t.error(int(row), f"contact refers to atom id {int(pair_ids[row, col])}, which is not in the atom dump")
    index = order[look]
    i, j = index[:, 0], index[:, 1]
    if np.any(i == j):
        raise t.error(int(np.argmax(i == j)), "an atom in contact with itself")
    values = t.values
    delta = values[:, 5:7]
    r = np.sqrt(np.sum(delta**2, axis=1))
    if np.any(r == 0):
        raise t.error(int(np.argmax(r == 0)), "the two centres of this contact coincide (dx = dy = 0)")
    n = delta / r[:, None]
    force = values[:, 2:3] * n + values[:, 3:5]
    keep, _ = dedupe_contacts(i, j, force, t.lines, t.path, ids=ids, value_names=("fx", "fy"),
                              reversed_sign=-1.0, rtol=rtol)
    i, j, force, n, r = i[keep], j[keep], force[keep], n[keep], r[keep]
    ri, rj = radii[i], radii[j]
    half_overlap = 0.5 * (ri + rj - r)
    branch_i = -n * (ri - half_overlap)[:, None]
    branch_j = n * (rj - half_overlap)[:, None]
    return Contacts(i, j, force, branch_i, branch_j)


#: The ``compute stress/atom`` components of each dimension, in the package's order:
#: 2D ``(xx, yy, xy)`` = ``[1] [2] [4]``; 3D Voigt ``(xx, yy, zz, yz, xz, xy)`` = ``[1] [2] [3] [6] [5] [4]``
#: (LAMMPS' order is ``xx yy zz xy xz yz``).
STRESS_COMPONENTS: dict[int, tuple[int, ...]] = {2: (1, 2, 4), 3: (1, 2, 3, 6, 5, 4)}

#: The position columns a dump may give, per dimension (wrapped, unwrapped, scaled).
POSITION_COLUMNS: dict[int, tuple[tuple[str, ...], ...]] = {
    2: (("x", "y"), ("xu", "yu"), ("xs", "ys")),
    3: (("x", "y", "z"), ("xu", "yu", "zu"), ("xs", "ys", "zs")),
}


def _components_text(dim: int) -> str:
    return ", ".join(f"[{k}]" for k in sorted(STRESS_COMPONENTS[dim]))


def _stress_computes(columns: Sequence[str], dim: int = 2) -> list[str]:
    """The ``c_<name>`` of every compute whose components (``[1] [2] [4]`` in 2D, ``[1]`` to ``[6]``
    in 3D) are all among ``columns``."""
    out = []
    for col in columns:
        m = re.fullmatch(r"(c_\w+)\[1\]", col)
        if m and all(f"{m.group(1)}[{k}]" in columns for k in STRESS_COMPONENTS[dim]):
            out.append(m.group(1))
    return out


def _triple(compute: str, dim: int = 2) -> tuple[str, ...]:
    """The stress columns of a compute in the package's component order (:data:`STRESS_COMPONENTS`)."""
    return tuple(f"{compute}[{k}]" for k in STRESS_COMPONENTS[dim])


def _resolve_stress(
    spec: Sequence[str] | None, fr: DumpFrame, *, has_contacts: bool, dim: int = 2
) -> tuple[tuple[str, ...], ...]:
    """The stress x area (x volume in 3D) columns, as groups in the package's component order
    (``(xx, yy, xy)`` triples in 2D, Voigt sixes in 3D) to add, from ``stress_columns`` (or
    detected) against the header of ``fr``; ``()``: none (the stress comes from contacts)."""
    cols = fr.table.names
    size = len(STRESS_COMPONENTS[dim])
    if spec is None:
        computes = _stress_computes(cols, dim)
        if len(computes) > 1:
            raise DataFormatError(
                fr.path, fr.line,
                f"{len(computes)} per-atom stress computes in the header ({', '.join(computes)}): name the ones to "
                f"use, e.g. stress_columns = {[computes[0]]!r} for one, or {computes[:2]!r} to add them (a virial "
                "split into pair and fix parts)",
            )
        if computes:
            return (_triple(computes[0], dim),)
        if not has_contacts:
            raise DataFormatError(
                fr.path, fr.line,
                f"no per-atom stress columns (c_<name>{_components_text(dim)}) in {list(cols)} and no dump local "
                "contact file: pass stress_columns=... or a dump local file",
            )
        return ()
    groups: list[tuple[str, ...]] = []
    pending: list[str] = []
    for entry in spec:
        if entry in cols or entry.endswith("]") or pending:
            pending.append(entry)  # a column (a missing one is reported with the others below)
            if len(pending) == size:
                groups.append(tuple(pending))
                pending = []
        elif all(c in cols for c in _triple(entry, dim)):
            groups.append(_triple(entry, dim))
        else:
            raise DataFormatError(
                fr.path, fr.line,
                f"stress_columns entry {entry!r} is neither a column nor a compute with columns "
                f"{entry}{_components_text(dim)} in {list(cols)}",
            )
    if pending:
        if dim == 2:
            raise ValueError(
                f"stress_columns must name columns in threes (xx, yy, xy of each part) or computes, got {list(spec)!r}"
            )
        raise ValueError(
            "stress_columns of a 3D dump must name columns in sixes (xx, yy, zz, yz, xz, xy of each part, the "
            f"package's Voigt order: c_s[1] c_s[2] c_s[3] c_s[6] c_s[5] c_s[4]) or computes, got {list(spec)!r}"
        )
    return tuple(groups)


def _frame_dimension(fr: DumpFrame) -> int:
    """3 when the header has the z column of one of its x y position pairs (``z``, ``zu``, ``zs``), else 2."""
    t = fr.table
    for cols in POSITION_COLUMNS[3]:
        if all(t.has(c) for c in cols):
            return 3
    return 2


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
        self._frames_data = sorted(_unique_timesteps(atom_frames), key=lambda fr: fr.timestep)
        self._local_frames = {fr.timestep: fr for fr in _unique_timesteps(local_frames)}
        self.files = list(dict.fromkeys(fr.path for fr in atom_frames)) + list(dict.fromkeys(fr.path for fr in local_frames))
        first = self._frames_data[0]
        self._dim = self._dimension_of(self._frames_data, dimension)
        for fr in self._frames_data:
            if self._dim == 3:
                self._check_frame_3d(fr, area, kinetic)
            else:
                self._check_frame(fr, area, kinetic)
        if contact_columns is not None:
            check_column_names("contact_columns", contact_columns, (4, 6) if self._dim == 2 else (5, 8))
        self._area = area
        self._kinetic = bool(kinetic)
        self._stress_columns = _resolve_stress(stress_columns, first, has_contacts=bool(local_frames), dim=self._dim)
        needed = [c for triple in self._stress_columns for c in triple]
        for fr in self._frames_data:
            missing = [c for c in needed if not fr.table.has(c)]
            if missing:
                raise DataFormatError(fr.path, fr.line, f"timestep {fr.timestep}: no stress column(s) {missing} in {list(fr.table.names)}")
        atoms_of = self._atoms_3d if self._dim == 3 else self._atoms_of
        self._atoms = [atoms_of(fr) for fr in self._frames_data]
        self._contacts: list[Contacts | None] = [None] * len(self._frames_data)
        self._frame_local: list[str | None] = [None] * len(self._frames_data)
        if local_frames:
            self._read_local(contact_columns, duplicate_rtol)

    @staticmethod
    def _dimension_of(frames: Sequence[DumpFrame], dimension: int | None) -> int:
        """The dimension of the reading: ``dimension``, or that of the first frame's header
        (:func:`_frame_dimension`), which every frame must share."""
        if dimension == 2:
            return 2
        dims = [_frame_dimension(fr) for fr in frames]
        if dimension == 3:
            for fr, d in zip(frames, dims):
                if d != 3:
                    raise DataFormatError(
                        fr.path, fr.line, f"timestep {fr.timestep}: dimension=3 needs x y z, xu yu zu or xs ys zs "
                        f"columns; got {list(fr.table.names)}",
                    )
            return 3
        for fr, d in zip(frames, dims):
            if d != dims[0]:
                first = frames[0]
                raise DataFormatError(
                    fr.path, fr.line, f"timestep {fr.timestep} is {d}D (its positions are {list(fr.table.names)}) but "
                    f"timestep {first.timestep} of {first.path} is {dims[0]}D: one reading is 2D or 3D "
                    "(dimension=2 reads a 2D run that dumped z as 2D)",
                )
        return dims[0]

    @staticmethod
    def _check_frame_3d(fr: DumpFrame, area: str | None, kinetic: bool) -> None:
        """:meth:`_check_frame` of a 3D frame."""
        t, name = fr.table, fr.path
        if not t.has("id"):
            raise DataFormatError(name, fr.line, f"timestep {fr.timestep}: no 'id' column in {list(t.names)}")
        if len(t) == 0:
            raise DataFormatError(name, fr.line, f"timestep {fr.timestep}: no atoms")
        if area is not None and not t.has(area):
            raise DataFormatError(name, fr.line, f"timestep {fr.timestep}: no volume column {area!r} in {list(t.names)}")
        if kinetic:
            missing = [c for c in KINETIC_COLUMNS_3D if not t.has(c)]
            if missing:
                raise DataFormatError(
                    name, fr.line, f"timestep {fr.timestep}: the kinetic stress of a 3D dump needs the columns vx vy vz "
                    f"mass (dump custom ... vx vy vz mass); no {' '.join(missing)} in {list(t.names)}",
                )
        flags = (*fr.flags, fr.z_flag)
        periodic = [f == "pp" for f in flags]
        if len(set(periodic)) != 1:
            raise DataFormatError(name, fr.line, f"mixed periodicity {flags} is not supported (pp pp pp, or bounded in all three)")
        bounds = np.vstack([fr.bounds, fr.z_bounds])
        if np.any(bounds[:, 1] <= bounds[:, 0]):
            raise DataFormatError(name, fr.line, f"empty box {bounds.tolist()}")
        lx, ly, lz = (float(v) for v in bounds[:, 1] - bounds[:, 0])
        if not (lx * ly * lz >= np.finfo(float).tiny and np.isfinite(lx * ly * lz)):
            raise DataFormatError(name, fr.line, f"box {bounds.tolist()} has no usable float64 volume")

    @staticmethod
    def _check_frame(fr: DumpFrame, area: str | None, kinetic: bool) -> None:
        t, name = fr.table, fr.path
        if not t.has("id"):
            raise DataFormatError(name, fr.line, f"timestep {fr.timestep}: no 'id' column in {list(t.names)}")
        if not any(all(t.has(c) for c in pair) for pair in (("x", "y"), ("xu", "yu"), ("xs", "ys"))):
            raise DataFormatError(name, fr.line, f"timestep {fr.timestep}: no x y, xu yu or xs ys columns in {list(t.names)}")
        if len(t) == 0:
            raise DataFormatError(name, fr.line, f"timestep {fr.timestep}: no atoms")
        if area is not None and not t.has(area):
            raise DataFormatError(name, fr.line, f"timestep {fr.timestep}: no area column {area!r} in {list(t.names)}")
        if kinetic:
            missing = [c for c in KINETIC_COLUMNS if not t.has(c)]
            if missing:
                raise DataFormatError(
                    name, fr.line, f"timestep {fr.timestep}: the kinetic stress needs the columns vx vy mass "
                    f"(dump custom ... vx vy mass); no {' '.join(missing)} in {list(t.names)}",
                )
        if fr.tilt[1] != 0.0 or fr.tilt[2] != 0.0:
            raise DataFormatError(name, fr.line, f"timestep {fr.timestep}: " + TRICLINIC_REFUSAL.format(xz=fr.tilt[1], yz=fr.tilt[2]))
        periodic = [f == "pp" for f in fr.flags]
        if periodic[0] != periodic[1]:
            raise DataFormatError(name, fr.line, f"mixed periodicity {fr.flags} is not supported")
        if np.any(fr.bounds[:, 1] <= fr.bounds[:, 0]):
            raise DataFormatError(name, fr.line, f"empty box {fr.bounds.tolist()}")
        lx, ly = (float(v) for v in fr.bounds[:, 1] - fr.bounds[:, 0])
        if not lx * ly >= np.finfo(float).tiny:
            raise DataFormatError(name, fr.line, f"box {fr.bounds.tolist()} has no usable float64 area (underflow)")

    @property
    def frames(self) -> tuple[int, ...]:
        return tuple(fr.timestep for fr in self._frames_data)

    def _frame_file(self, index: int) -> str:
        return self._frames_data[index].path

    def _atoms_of(self, fr: DumpFrame) -> dict:
        t = fr.table
        ids = t.int_column("id")
        order = np.argsort(ids, kind="stable")
        rep = np.flatnonzero(np.diff(ids[order]) == 0)
        if rep.size:
            raise t.error(int(order[rep[0] + 1]), f"atom id {int(ids[order[rep[0]]])} appears twice at timestep {fr.timestep}")
        lo, hi = fr.bounds[:, 0], fr.bounds[:, 1]
        length = hi - lo
        if fr.tilt[0] != 0.0:
            return self._tilted_atoms_of(fr, ids, order)
        if t.has("x") and t.has("y"):
            xy = np.column_stack([t.column("x"), t.column("y")])
        elif t.has("xu") and t.has("yu"):
            xy = np.column_stack([t.column("xu"), t.column("yu")])
        else:
            xy = lo + np.column_stack([t.column("xs"), t.column("ys")]) * length
        periodic = fr.flags[0] == "pp"
        if periodic:
            xy = lo + np.mod(xy - lo, length)
            xy = np.where(xy >= hi, lo, xy)  # mod can round up to exactly L
        else:
            tol = 1e-9 * length
            outside = ~np.all((xy >= lo - tol) & (xy <= hi + tol), axis=1)
            if np.any(outside):
                k = int(np.argmax(outside))
                raise t.error(
                    k,
                    f"atom id {int(ids[k])} at {tuple(xy[k].tolist())} lies outside the box "
                    f"[{lo[0]:g}, {hi[0]:g}] x [{lo[1]:g}, {hi[1]:g}] of timestep {fr.timestep}",
                )
        radii = None
        if t.has("radius"):
            bad = ~(t.column("radius") > 0)
            if np.any(bad):
                k = int(np.argmax(bad))
                raise t.error(k, f"radius must be > 0, got {float(t.column('radius')[k])!r}")
            radii = t.column("radius")[order]
        return {"ids": ids[order], "xy": xy[order], "radii": radii, "rows": order, "periodic": periodic,
                "origin": (float(lo[0]), float(lo[1])), "box": (float(length[0]), float(length[1]))}

    @staticmethod
    def _radii(t: Table, order: np.ndarray) -> np.ndarray | None:
        if not t.has("radius"):
            return None
        bad = ~(t.column("radius") > 0)
        if np.any(bad):
            k = int(np.argmax(bad))
            raise t.error(k, f"radius must be > 0, got {float(t.column('radius')[k])!r}")
        return t.column("radius")[order]

    def _tilted_atoms_of(self, fr: DumpFrame, ids: np.ndarray, order: np.ndarray) -> dict:
        """:meth:`_atoms_of` of a triclinic frame: positions in (and wrapped into) the tilted cell."""
        t = fr.table
        lo = fr.bounds[:, 0]
        length = fr.bounds[:, 1] - lo
        periodic = fr.flags[0] == "pp"
        cell = Box((float(length[0]), float(length[1])), origin=(float(lo[0]), float(lo[1])), periodic=periodic,
                   tilt=(fr.tilt[0],))
        if t.has("x") and t.has("y"):
            xy = np.column_stack([t.column("x"), t.column("y")])
        elif t.has("xu") and t.has("yu"):
            xy = np.column_stack([t.column("xu"), t.column("yu")])
        else:  # scaled coordinates of a triclinic box are its fractional coordinates
            xy = cell.cartesian(np.column_stack([t.column("xs"), t.column("ys")]))
        return self._in_cell(fr, ids, order, cell, xy)

    def _in_cell(self, fr: DumpFrame, ids: np.ndarray, order: np.ndarray, cell: Box, xy: np.ndarray) -> dict:
        """The atoms of a frame in ``cell`` (2D tilted or 3D): wrapped when periodic, else refused
        outside it, sorted by id."""
        t = fr.table
        if cell.periodic:
            xy = cell.wrap(xy)
        else:
            outside = ~cell.contains(xy)
            if np.any(outside):
                k = int(np.argmax(outside))
                raise t.error(
                    k, f"atom id {int(ids[k])} at {tuple(xy[k].tolist())} lies outside the box {cell.extent_text()} "
                    f"of timestep {fr.timestep}",
                )
        return {"ids": ids[order], "xy": xy[order], "radii": self._radii(t, order), "rows": order,
                "periodic": cell.periodic, "origin": cell.origin, "box": cell.lengths, "cell": cell}

    def _atoms_3d(self, fr: DumpFrame) -> dict:
        """:meth:`_atoms_of` of a 3D frame: positions in (wrapped into) the cell, orthogonal or triclinic."""
        t = fr.table
        ids = t.int_column("id")
        order = np.argsort(ids, kind="stable")
        rep = np.flatnonzero(np.diff(ids[order]) == 0)
        if rep.size:
            raise t.error(int(order[rep[0] + 1]), f"atom id {int(ids[order[rep[0]]])} appears twice at timestep {fr.timestep}")
        lo = np.array([fr.bounds[0, 0], fr.bounds[1, 0], fr.z_bounds[0]])
        hi = np.array([fr.bounds[0, 1], fr.bounds[1, 1], fr.z_bounds[1]])
        periodic = fr.flags[0] == "pp"
        cell = Box(tuple(float(v) for v in hi - lo), origin=tuple(float(v) for v in lo), periodic=periodic,
                   tilt=fr.tilt)
        wrapped, unwrapped, scaled = POSITION_COLUMNS[3]
        if all(t.has(c) for c in wrapped):
            xyz = np.column_stack([t.column(c) for c in wrapped])
        elif all(t.has(c) for c in unwrapped):
            xyz = np.column_stack([t.column(c) for c in unwrapped])
        else:  # scaled coordinates are the fractional coordinates of the cell (tilted or not)
            xyz = cell.cartesian(np.column_stack([t.column(c) for c in scaled]))
        return self._in_cell(fr, ids, order, cell, xyz)

    def _read_local(self, columns: Sequence[str] | None, rtol: float) -> None:
        local = self._local_frames
        local_files = list(dict.fromkeys(lf.path for lf in local.values()))
        for k, fr in enumerate(self._frames_data):
            if fr.timestep not in local:
                where = local_files[0] if len(local_files) == 1 else f"the {len(local_files)} dump local files"
                raise DataFormatError(where, None, f"no contact entries for timestep {fr.timestep} of {fr.path}")
            lf = local[fr.timestep]
            self._frame_local[k] = lf.path
            t = lf.table
            name = lf.path
            d = self._dim
            short, full = (4, 6) if d == 2 else (5, 8)
            if columns is not None:
                names = tuple(columns)
            else:
                names = t.names if len(t.names) == full else t.names[:short]
            if len(names) not in (short, full) or any(not t.has(c) for c in names):
                what = "id1, id2, fx, fy[, tx, ty]" if d == 2 else "id1, id2, fx, fy, fz[, tx, ty, tz] of a 3D dump"
                raise DataFormatError(
                    name, lf.line, f"contact columns {names} ({what}) not all in {list(t.names)}"
                )
            atoms = self._atoms[k]
            ids = atoms["ids"]
            pair_ids = np.column_stack([t.int_column(names[0]), t.int_column(names[1])])
            look = np.minimum(np.searchsorted(ids, pair_ids), len(ids) - 1)
            bad = ids[look] != pair_ids
            if np.any(bad):
                row, col = np.argwhere(bad)[0]
                raise t.error(int(row), f"contact refers to atom id {int(pair_ids[row, col])}, which is not at timestep {fr.timestep}")
            i, j = look[:, 0], look[:, 1]
            if np.any(i == j):
                raise t.error(int(np.argmax(i == j)), "an atom in contact with itself")
            force = np.column_stack([t.column(c) for c in names[2:2 + d]])
            if len(names) == full:
                force = force + np.column_stack([t.column(c) for c in names[2 + d:2 + 2 * d]])
            keep, _ = dedupe_contacts(i, j, force, t.lines, name, ids=ids, value_names=("fx", "fy", "fz")[:d],
                                      reversed_sign=-1.0, rtol=rtol)
            rows = np.flatnonzero(keep)
            i, j, force = i[keep], j[keep], force[keep]
            if atoms["radii"] is None:
                raise DataFormatError(fr.path, fr.line, "contacts need a 'radius' column to place the contact points")
            x = atoms["xy"]
            d = x[j] - x[i]
            if "cell" in atoms:  # a tilted cell: images in fractional coordinates
                d = atoms["cell"].minimum_image(d)
            elif atoms["periodic"]:
                box = np.asarray(atoms["box"])
                d -= box * np.round(d / box)
            coincident = np.all(d == 0, axis=1)
            if np.any(coincident):
                k = int(np.argmax(coincident))
                raise t.error(
                    int(rows[k]),
                    f"atoms {int(ids[i[k]])} and {int(ids[j[k]])} of this contact are at the same position "
                    f"{tuple(x[i[k]].tolist())} at timestep {fr.timestep}: no contact point",
                )
            r = atoms["radii"]
            b_i = (r[i] / (r[i] + r[j]))[:, None] * d
            self._contacts[k] = Contacts(i, j, force, b_i, b_i - d)

    def _build(self, index: int) -> Sample:
        fr = self._frames_data[index]
        atoms = self._atoms[index]
        n = len(atoms["ids"])
        box = atoms["box"]
        if self._area is not None:
            areas = fr.table.column(self._area)[atoms["rows"]]
            if np.any(areas <= 0):
                k = int(np.argmax(areas <= 0))
                what = "volume" if self._dim == 3 else "area"
                raise fr.table.error(int(atoms["rows"][k]), f"{what} column {self._area!r} must be > 0, got {float(areas[k])!r}")
        elif self._dim == 3:
            areas = np.full(n, atoms["cell"].volume / n)
        else:
            areas = np.full(n, box[0] * box[1] / n)
        contacts = self._contacts[index]
        rows = atoms["rows"]
        if self._stress_columns:
            parts = [np.column_stack([fr.table.column(c)[rows] for c in triple]) for triple in self._stress_columns]
            moment = parts[0]
            with np.errstate(over="ignore"):
                for part in parts[1:]:  # a virial split into parts (pair, fix, ...)
                    moment = moment + part
        else:
            moment = stress_from_contacts(n, contacts, 1.0)
        if self._kinetic and self._dim == 3:
            m, vx, vy, vz = (fr.table.column(c)[rows] for c in KINETIC_COLUMNS_3D)
            with np.errstate(over="ignore"):
                moment = moment - m[:, None] * np.column_stack([vx * vx, vy * vy, vz * vz, vy * vz, vx * vz, vx * vy])
        elif self._kinetic:
            m, vx, vy = (fr.table.column(c)[rows] for c in KINETIC_COLUMNS)
            with np.errstate(over="ignore"):
                moment = moment - m[:, None] * np.column_stack([vx * vx, vy * vy, vx * vy])
        with np.errstate(over="ignore"):
            stress = moment / areas[:, None]
        bad = ~np.all(np.isfinite(stress), axis=1)
        if np.any(bad):
            k = int(np.argmax(bad))
            raise fr.table.error(
                int(rows[k]), f"stress x area / area overflows float64 (area {float(areas[k])!r}): a corrupt area?"
                if self._dim == 2 else
                f"stress x volume / volume overflows float64 (volume {float(areas[k])!r}): a corrupt volume?"
            )
        cell = atoms["cell"] if "cell" in atoms else Box(box, origin=atoms["origin"], periodic=atoms["periodic"])
        files = [fr.path] + ([self._frame_local[index]] if self._frame_local[index] else [])
        columns = [c for triple in self._stress_columns for c in triple]
        measure = {"volumes": areas} if self._dim == 3 else {"areas": areas}
        return Sample(
            atoms["xy"], stress, cell, **measure, radii=atoms["radii"], contacts=contacts,
            metadata={"format": self.format_name, "frame": fr.timestep, "timestep": fr.timestep,
                      "files": files, "ids": atoms["ids"].tolist(),
                      "stress_columns": columns or None, "kinetic": self._kinetic},
        )


def read_lammps_dump(*paths: str | os.PathLike | None, **options) -> list[Sample]:
    """Read every frame of LAMMPS dumps (atom dumps and dump local files, as
    :class:`LammpsDumpReader`); ``None`` among ``paths`` is skipped (no contact file)."""
    return list(LammpsDumpReader(*(p for p in paths if p is not None), **options))
