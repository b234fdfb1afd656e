"""stresscorr's generic CSV format for particle and contact data (reader and writer).

Two CSV files, each with one header line of column names (any order, extra columns
ignored), ``#`` comment lines, and ``# key = value`` metadata lines anywhere.

Particles file
    required columns ``id, x, y``; optional ``frame`` (default 0), ``radius``, ``area``,
    ``sxx, syy, sxy`` (per-particle stress, tension positive, force / length).
    Metadata: ``# box = Lx Ly``, ``# origin = x0 y0`` (default 0 0), ``# periodic =
    true|false`` (default false). Without a box, the box is the bounding rectangle of the
    discs (centres if no radii) of all frames, and the data are not periodic.
Contacts file (optional)
    required ``id1, id2, fn, ft``; optional ``frame`` and either the contact point
    ``cx, cy`` or the branch vector ``bx, by`` (contact point minus the centre of
    ``id1``). ``id2 = -1`` is a wall; a wall contact needs ``cx, cy`` or ``bx, by``.
    Without them the contact point is on the line of centres, splitting the centre
    distance in the ratio of the radii. The force on ``id1`` is ``-fn n + ft t`` with
    ``n`` the unit vector from ``id1`` to ``id2`` (to the contact point for a wall) and
    ``t = z x n``; ``fn > 0`` repulsive (:mod:`stresscorr.stress`). A contact may be
    listed twice (``id1, id2`` and ``id2, id1``) with the same ``fn, ft``.

Stress: the ``sxx, syy, sxy`` columns when present (``stress="auto"``), else
:func:`stresscorr.stress.stress_from_contacts`. Areas: the ``area`` column, else the box
area shared in proportion to ``r^2`` when radii are given, else box area / N.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..box import Box
from ..sample import Contacts, Sample
from ..stress import normal_tangential, scaled_disc_areas, stress_from_contacts
from ._contacts import dedupe_contacts
from ..validation import check_choice
from ._options import check_rtol
from ._text import MAX_MAGNITUDE, Table, group_rows, read_table
from .base import FrameReader
from .errors import DataFormatError

__all__ = ["GenericReader", "read_generic", "write_generic"]

_STRESS = ("auto", "file", "contacts")


def _require(table: Table, names: Sequence[str]) -> None:
    missing = [n for n in names if not table.has(n)]
    if missing:
        raise DataFormatError(table.path, None, f"missing column(s) {missing}; the header has {list(table.names)}")


def _floats(path: str, key: str, value: str, n: int) -> np.ndarray:
    try:
        out = np.array([float(v) for v in value.replace(",", " ").split()])
    except ValueError:
        out = np.zeros(0)
    if out.shape != (n,) or not np.all(np.isfinite(out)):
        raise DataFormatError(path, None, f"metadata '{key}' must be {n} finite numbers, got {value!r}")
    if np.any(np.abs(out) > MAX_MAGNITUDE):
        raise DataFormatError(path, None, f"metadata '{key}' is out of range (|value| > {MAX_MAGNITUDE:g}): {value!r}")
    return out


class GenericReader(FrameReader):
    """Frames of the generic CSV format (module docstring) as :class:`~stresscorr.Sample`.

    Parameters
    ----------
    particles_path : str or os.PathLike
    contacts_path : str or os.PathLike, optional
    stress : {"auto", "file", "contacts"}
        Where the per-particle stress comes from.
    duplicate_rtol : float
        Tolerance for the two copies of a contact to agree.
    """

    format_name = "generic"
    n_paths = (1, 2)
    path_usage = "particles.csv[, contacts.csv]"

    def __init__(
        self,
        particles_path: str | os.PathLike,
        contacts_path: str | os.PathLike | None = None,
        *,
        stress: str = "auto",
        duplicate_rtol: float = 1e-6,
    ) -> None:
        check_choice("stress", stress, _STRESS, must=f"be one of {_STRESS}")
        duplicate_rtol = check_rtol("duplicate_rtol", duplicate_rtol)
        part, meta = read_table(particles_path, None, delimiter=",")
        _require(part, ("id", "x", "y"))
        self._part = part
        has_stress = all(part.has(c) for c in ("sxx", "syy", "sxy"))
        if stress == "file" and not has_stress:
            raise DataFormatError(part.path, None, "stress='file' needs the columns sxx, syy, sxy")
        if stress in ("contacts",) and contacts_path is None:
            raise ValueError("stress='contacts' needs a contacts file")
        if stress == "auto" and not has_stress and contacts_path is None:
            raise DataFormatError(part.path, None, "no sxx, syy, sxy columns and no contacts file: no stress to read")
        self._stress_from = "file" if (stress == "file" or (stress == "auto" and has_stress)) else "contacts"
        if len(part) == 0:
            raise DataFormatError(part.path, None, "no particle rows")
        self._frame = part.int_column("frame") if part.has("frame") else np.zeros(len(part), dtype=np.int64)
        self._ids = part.int_column("id")
        self._xy = np.column_stack([part.column("x"), part.column("y")])
        self._radii = part.column("radius") if part.has("radius") else None
        for name in ("radius", "area"):
            if part.has(name) and np.any(part.column(name) <= 0):
                k = int(np.argmax(part.column(name) <= 0))
                raise part.error(k, f"{name} must be > 0, got {float(part.column(name)[k])!r}")
        periodic = meta.get("periodic", "false").strip().lower()
        if periodic not in ("true", "false"):
            raise DataFormatError(part.path, None, f"metadata 'periodic' must be true or false, got {periodic!r}")
        self.periodic = periodic == "true"
        if "box" in meta:
            self.box = tuple(float(v) for v in _floats(part.path, "box", meta["box"], 2))
            if min(self.box) <= 0:
                raise DataFormatError(part.path, None, f"metadata 'box' must be > 0, got {meta['box']!r}")
            self.origin = tuple(float(v) for v in _floats(part.path, "origin", meta.get("origin", "0 0"), 2))
        else:
            if self.periodic:
                raise DataFormatError(part.path, None, "periodic = true needs '# box = Lx Ly'")
            reach = self._radii[:, None] if self._radii is not None else 0.0
            with np.errstate(over="ignore", invalid="ignore"):
                lo = (self._xy - reach).min(axis=0)
                hi = (self._xy + reach).max(axis=0)
                self.origin, self.box = (float(lo[0]), float(lo[1])), (float(hi[0] - lo[0]), float(hi[1] - lo[1]))
            if not (np.all(np.isfinite(self.box)) and min(self.box) > 0):
                raise DataFormatError(
                    part.path, None,
                    f"the bounding rectangle of the particles, {self.box[0]!r} x {self.box[1]!r}, is not a box "
                    "(zero width or height, or overflow); give '# box = Lx Ly'",
                )
        try:
            #: The :class:`~stresscorr.box.Box` of every frame.
            self.cell = Box(self.box, origin=self.origin, periodic=self.periodic)
        except ValueError as exc:
            raise DataFormatError(part.path, None, str(exc)) from None
        self._check_inside(part, meta)
        self.files = [part.path]
        self._rows = group_rows(self._frame)
        for f, rows in self._rows.items():
            ids = self._ids[rows]
            order = np.argsort(ids, kind="stable")
            rep = np.flatnonzero(np.diff(ids[order]) == 0)
            if rep.size:
                raise part.error(int(rows[order[rep[0] + 1]]), f"particle id {int(ids[order[rep[0]]])} appears twice in frame {f}")
        self._frames = tuple(sorted(self._rows))
        self._contacts: dict[int, Contacts] = {}
        if contacts_path is not None:
            self._read_contacts(contacts_path, duplicate_rtol)

    @property
    def frames(self) -> tuple[int, ...]:
        return self._frames

    def _check_inside(self, part: Table, meta: dict[str, str]) -> None:
        """Every centre inside the box (what :class:`~stresscorr.Sample` requires), or an error at its line."""
        with np.errstate(over="ignore", invalid="ignore"):
            outside = ~self.cell.contains(self._xy)
        if np.any(outside):
            k = int(np.argmax(outside))
            source = f"'# box = {meta['box']}', '# origin = {meta.get('origin', '0 0')}'" if "box" in meta else "the bounding rectangle"
            raise part.error(
                k,
                f"particle id {int(self._ids[k])} at {tuple(self._xy[k].tolist())} lies outside the box "
                f"{self.cell.extent_text()} of {source}"
                + ("; wrap periodic coordinates into the box" if self.periodic else ""),
            )

    def _read_contacts(self, path: str | os.PathLike, rtol: float) -> None:
        con, _ = read_table(path, None, delimiter=",")
        _require(con, ("id1", "id2", "fn", "ft"))
        self.files.append(con.path)
        point = con.has("cx") and con.has("cy")
        branch = con.has("bx") and con.has("by")
        if point and branch:
            raise DataFormatError(con.path, None, "give either the contact point (cx, cy) or the branch (bx, by), not both")
        frame = con.int_column("frame") if con.has("frame") else np.zeros(len(con), dtype=np.int64)
        id1, id2 = con.int_column("id1"), con.int_column("id2")
        groups = group_rows(frame)
        missing = sorted(set(groups) - set(self._rows))
        if missing:
            raise con.error(int(groups[missing[0]][0]), f"frame {missing[0]} has contacts but no particles")
        cell = self.cell
        for f, rows in self._rows.items():
            crow = groups.get(f, np.zeros(0, dtype=np.int64))
            ids = self._ids[rows]
            order = np.argsort(ids)
            sids = ids[order]
            index = np.full((len(crow), 2), -1, dtype=np.int64)
            wall = id2[crow] == -1
            for col, src in ((0, id1), (1, id2)):
                want = src[crow]
                valid = np.ones(len(crow), bool) if col == 0 else ~wall
                look = np.minimum(np.searchsorted(sids, want), len(sids) - 1)
                bad = valid & (sids[look] != want)
                if np.any(bad):
                    k = int(np.argmax(bad))
                    raise con.error(int(crow[k]), f"contact refers to particle id {int(want[k])}, which is not in frame {f}")
                index[valid, col] = order[look[valid]]
            same = (index[:, 0] == index[:, 1]) & ~wall
            if np.any(same):
                raise con.error(int(crow[np.argmax(same)]), "a particle in contact with itself")
            fn, ft = con.column("fn")[crow], con.column("ft")[crow]
            keep, _ = dedupe_contacts(
                index[:, 0], index[:, 1], np.column_stack([fn, ft]), con.lines[crow], con.path,
                ids=ids, value_names=("fn", "ft"), reversed_sign=1.0, rtol=rtol,
            )
            crow, index, fn, ft, wall = crow[keep], index[keep], fn[keep], ft[keep], wall[keep]
            x = self._xy[rows]
            i, j = index[:, 0], index[:, 1]
            d = cell.minimum_image(np.where(wall[:, None], 0.0, x[np.maximum(j, 0)] - x[i]))
            if point or branch:
                if point:
                    b_i = cell.minimum_image(np.column_stack([con.column("cx")[crow], con.column("cy")[crow]]) - x[i])
                else:
                    b_i = np.column_stack([con.column("bx")[crow], con.column("by")[crow]])
                normal = np.where(wall[:, None], b_i, d)
                b_j = b_i - d
            else:
                if np.any(wall):
                    raise con.error(int(crow[np.argmax(wall)]), "a wall contact (id2 = -1) needs cx, cy or bx, by")
                if self._radii is None:
                    raise DataFormatError(con.path, None, "contacts without cx, cy or bx, by need a radius column in the particles file")
                r = self._radii[rows]
                share = (r[i] / (r[i] + r[j]))[:, None]
                b_i = share * d
                b_j = b_i - d
                normal = d
            length = np.hypot(normal[:, 0], normal[:, 1])
            if np.any(length == 0):
                raise con.error(int(crow[np.argmax(length == 0)]), "zero-length contact normal (coincident centres or branch)")
            n = normal / length[:, None]
            t = np.column_stack([-n[:, 1], n[:, 0]])
            force = -fn[:, None] * n + ft[:, None] * t
            self._contacts[f] = Contacts(i, j, force, b_i, np.where(wall[:, None], 0.0, b_j))

    def _build(self, index: int) -> Sample:
        f = self._frames[index]
        rows = self._rows[f]
        p = self._part
        n = len(rows)
        radii = None if self._radii is None else self._radii[rows]
        box_area = self.cell.volume
        if p.has("area"):
            areas = p.column("area")[rows]
        elif radii is not None and not self.periodic:
            areas = scaled_disc_areas(radii, box_area)
        else:
            areas = np.full(n, box_area / n)
        contacts = self._contacts.get(f)
        if contacts is None and self.files[1:]:
            contacts = Contacts(np.zeros(0, int), np.zeros(0, int), np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2)))
        if self._stress_from == "file":
            stress = np.column_stack([p.column(c)[rows] for c in ("sxx", "syy", "sxy")])
        else:
            stress = stress_from_contacts(n, contacts, areas)
        return Sample(
            self._xy[rows], stress, self.cell, areas=areas, radii=radii, contacts=contacts,
            metadata={"format": self.format_name, "frame": f, "files": list(self.files),
                      "ids": self._ids[rows].tolist(), "stress_from": self._stress_from},
        )


def read_generic(particles_path: str | os.PathLike, contacts_path: str | os.PathLike | None = None, **options) -> list[Sample]:
    """Read every frame of the generic format; options as :class:`GenericReader`."""
    return list(GenericReader(particles_path, contacts_path, **options))


def write_generic(
    samples: Sample | Sequence[Sample],
    particles_path: str | os.PathLike,
    contacts_path: str | os.PathLike | None = None,
) -> None:
    """Write samples in the generic format (one frame per sample; ``metadata['frame']``
    or the position in the list is the frame label; ``metadata['ids']`` or 1..N the ids).

    All samples must share the box, origin and periodicity. Values are written with 17
    significant digits, so a read-back reproduces them to the last bit of the text.
    Contacts are written with their contact point ``cx, cy`` (centre of ``id1`` plus
    ``branch_i``) and ``fn, ft`` in the frame of :mod:`stresscorr.stress`.
    """
    if isinstance(samples, Sample):
        samples = [samples]
    samples = list(samples)
    if not samples or not all(isinstance(s, Sample) for s in samples):
        raise TypeError("samples must be a Sample or a non-empty sequence of Sample")
    first = samples[0]
    for s in samples[1:]:
        if s.cell != first.cell:
            raise ValueError("all samples written to one file must share box, origin and periodic")
    has_radii = all(s.radii is not None for s in samples)
    header = ["frame", "id", "x", "y"] + (["radius"] if has_radii else []) + ["area", "sxx", "syy", "sxy"]
    g = "{:.17g}".format
    part_lines = [
        "# format = stresscorr-generic-1",
        f"# box = {g(first.box[0])} {g(first.box[1])}",
        f"# origin = {g(first.origin[0])} {g(first.origin[1])}",
        f"# periodic = {'true' if first.periodic else 'false'}",
        ",".join(header),
    ]
    con_lines = ["# format = stresscorr-generic-1", "frame,id1,id2,cx,cy,fn,ft"]
    for k, s in enumerate(samples):
        frame = int(s.metadata.get("frame", k))
        ids = np.asarray(s.metadata.get("ids", np.arange(1, s.n_particles + 1)))
        if ids.shape != (s.n_particles,):
            raise ValueError(f"sample {k}: metadata['ids'] has shape {ids.shape}, expected ({s.n_particles},)")
        for p in range(s.n_particles):
            row = [str(frame), str(int(ids[p])), g(s.positions[p, 0]), g(s.positions[p, 1])]
            if has_radii:
                row.append(g(s.radii[p]))
            row += [g(s.areas[p])] + [g(v) for v in s.stress[p]]
            part_lines.append(",".join(row))
        c = s.contacts
        if contacts_path is None or c is None or len(c) == 0:
            continue
        wall = c.j < 0
        d = s.cell.minimum_image(s.positions[np.maximum(c.j, 0)] - s.positions[c.i])
        normal = np.where(wall[:, None], c.branch_i, d)
        fn, ft = normal_tangential(c.force, normal)
        point = s.positions[c.i] + c.branch_i
        for m in range(len(c)):
            id2 = -1 if wall[m] else int(ids[c.j[m]])
            con_lines.append(",".join([str(frame), str(int(ids[c.i[m]])), str(id2), g(point[m, 0]), g(point[m, 1]), g(fn[m]), g(ft[m])]))
    Path(particles_path).write_text("\n".join(part_lines) + "\n")
    if contacts_path is not None:
        Path(contacts_path).write_text("\n".join(con_lines) + "\n")
