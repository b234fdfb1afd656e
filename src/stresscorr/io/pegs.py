"""PeGS-style photoelastic data: ``particle_positions`` and ``Adjacency_list`` text files.

Format (CSV, or whitespace separated; no header; ``#`` comment lines and blank lines
are skipped)
    ``particle_positions``: ``frame, id, x, y, r, edge`` -- positions and radii in
    pixels; ``edge`` is -1 for a particle touching the inner ring (or wall), 1 the outer
    ring, 0 interior.
    ``Adjacency_list``: ``frame, id1, id2, ft, fn`` -- tangential and normal contact
    force in the solver's units (kept as they are).

Conventions chosen here (see also :mod:`stresscorr.stress`)
    * Forces: ``fn > 0`` is repulsive; the force on ``id1`` is ``-fn n + ft t`` with
      ``n`` the unit vector from ``id1`` to ``id2`` and ``t = z x n``. This frame is
      symmetric under ``id1 <-> id2``, so the two copies of a contact must carry the
      same ``(ft, fn)``; both copies are checked (relative tolerance ``duplicate_rtol``)
      and one is kept; copies that disagree raise :class:`DataFormatError` at the
      second copy (an error rather than a warning: they would mean a different
      tangential convention or a corrupted file, and silently averaging them would bias
      the stresses). Contacts listed only once are kept as they are.
    * Wall contacts: rows whose ``id1`` or ``id2`` is in ``wall_ids`` (none by default;
      the annulus data list no wall contacts). The normal points from the particle to
      the nearest wall of the domain. Wall rows are never merged as copies (a particle
      may touch two walls), so a file must list each wall contact once.
    * Contact point: on the line of centres, splitting the centre distance in the ratio
      of the radii (``contact_point="ratio"``): measured radii of these data are ~10%
      small (touching centres are 1.107 (r_i + r_j) apart), and the ratio keeps one
      contact point per contact.
    * Domain: ``domain="auto"`` fits an annulus to the edge flags when both rings are
      flagged (:func:`stresscorr.domains.fit_annulus`, all frames read pooled: the rings
      do not move) and keeps it if it is plausible: centre inside the particles'
      bounding box, rms residuals below the mean flagged radius, 95% of the centres
      within one radius of the annulus (flags -1/1 on two walls of a box fail this);
      else it takes the bounding rectangle of the discs. ``metadata["domain_choice"]`` says which. The sample ``origin`` /
      ``box`` are the domain's bounding rectangle, enlarged if needed to contain every
      particle centre of every frame read; all frames share it (one Fourier grid).
    * Areas: ``areas="scaled-disc"`` (default) shares the domain area among the
      particles in proportion to ``r^2`` (:func:`stresscorr.stress.scaled_disc_areas`);
      ``"disc"`` uses ``pi r^2``; ``"voronoi"`` the Voronoi cells clipped to the domain
      (:func:`stresscorr.domains.voronoi_areas`, on a grid, ~0.1 s per frame of 1,800
      particles). The correlation estimator transforms ``a_p sigma_p``, which does not
      depend on this choice; only its normalisation ``sum a_p w_p^2`` does.
    * Units: lengths times ``px_to_m`` (default 1: pixels);
      :data:`RIGIDLIBRARY_PX_TO_M` = 2.7e-4 m/px for the RigidLibrary annulus data.
      Stress is force / length in (force unit of the file) / (length unit).
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from ..box import Box
from ..domains import Domain, Rectangle, fit_annulus, voronoi_areas
from ..sample import Sample
from ..validation import check_choice
from ..stress import contacts_from_forces, normal_tangential, scaled_disc_areas, stress_from_contacts
from ._contacts import dedupe_contacts
from ._options import check_int_list, check_positive, check_rtol
from ._text import group_rows, read_table
from .base import FrameReader
from .errors import DataFormatError

__all__ = ["POSITION_COLUMNS", "ADJACENCY_COLUMNS", "RIGIDLIBRARY_PX_TO_M", "PegsReader", "read_pegs", "write_adjacency"]

POSITION_COLUMNS = ("frame", "id", "x", "y", "r", "edge")
#: The edge flags of the format and what each means.
EDGE_FLAGS = {-1: "inner ring or wall", 0: "interior", 1: "outer ring"}
ADJACENCY_COLUMNS = ("frame", "id1", "id2", "ft", "fn")
RIGIDLIBRARY_PX_TO_M = 2.7e-4
_DOMAINS = ("auto", "annulus", "bounding-box")
_AREAS = ("scaled-disc", "disc", "voronoi")
_CONTACT_POINTS = ("ratio", "radius")


class PegsReader(FrameReader):
    """Frames of a PeGS-style experiment as :class:`~stresscorr.Sample` (``periodic=False``).

    Parameters
    ----------
    positions_path, adjacency_path : str or os.PathLike
        The ``particle_positions`` and ``Adjacency_list`` files.
    px_to_m : float
        Length conversion applied to positions, radii and the domain.
    frames : iterable of int, optional
        Frame numbers to read (default: every frame of the positions file).
    domain : {"auto", "annulus", "bounding-box"} or Domain
        The container (module docstring). A :class:`~stresscorr.domains.Domain`
        instance is in the file's units (pixels).
    areas : {"scaled-disc", "disc", "voronoi"}
    contact_point : {"ratio", "radius"}
        See :func:`stresscorr.stress.contacts_from_forces`.
    wall_ids : iterable of int
        Ids that stand for a wall in the adjacency list.
    duplicate_rtol : float
        Relative tolerance for the two copies of a contact to agree.

    Notes
    -----
    Each sample's ``metadata`` is JSON-serialisable: ``format``, ``frame``, ``files``,
    ``px_to_m``, ``ids`` and ``edge_flags`` (lists, in particle order), ``domain``
    (:meth:`Domain.describe`, in the output units; rebuild it with
    :func:`stresscorr.domains.domain_from_description`), ``annulus_fit`` (pixels, or
    None), ``domain_choice`` (what ``domain="auto"`` chose and why), ``n_contacts``,
    ``n_wall_contacts``, ``n_listed_twice`` (contacts merged from two rows), ``n_repeated_same_order``
    (of these, the ones whose two rows list the same order ``id1, id2``), ``areas``, ``contact_point``.
    """

    format_name = "pegs"
    n_paths = (2, 2)
    path_usage = "particle_positions, Adjacency_list"

    def __init__(
        self,
        positions_path: str | os.PathLike,
        adjacency_path: str | os.PathLike,
        *,
        px_to_m: float = 1.0,
        frames: Iterable[int] | None = None,
        domain: str | Domain = "auto",
        areas: str = "scaled-disc",
        contact_point: str = "ratio",
        wall_ids: Iterable[int] = (),
        duplicate_rtol: float = 1e-6,
    ) -> None:
        px_to_m = check_positive("px_to_m", px_to_m)
        if not isinstance(domain, (Domain, str)) or (isinstance(domain, str) and domain not in _DOMAINS):
            raise ValueError(f"domain must be a Domain or one of {_DOMAINS}, got {domain!r}")
        check_choice("areas", areas, _AREAS, must=f"be one of {_AREAS}")
        check_choice("contact_point", contact_point, _CONTACT_POINTS, must=f"be one of {_CONTACT_POINTS}")
        duplicate_rtol = check_rtol("duplicate_rtol", duplicate_rtol)
        wall_ids = check_int_list("wall_ids", wall_ids)
        frame_list = None if frames is None else check_int_list("frames", frames)
        self.px_to_m = float(px_to_m)
        self.areas = areas
        self.contact_point = contact_point
        self.wall_ids = frozenset(int(w) for w in wall_ids)
        self.duplicate_rtol = float(duplicate_rtol)

        pos, _ = read_table(positions_path, POSITION_COLUMNS, delimiter="auto")
        adj, _ = read_table(adjacency_path, ADJACENCY_COLUMNS, delimiter="auto")
        self.files = (pos.path, adj.path)
        if len(pos) == 0:
            raise DataFormatError(pos.path, None, "no particle rows")
        self._pos_frame = pos.int_column("frame")
        self._pos_ids = pos.int_column("id")
        self._edge = pos.flag_column("edge", EDGE_FLAGS, "edge flag")
        radius = pos.column("r")
        if np.any(radius <= 0):
            raise pos.error(int(np.argmax(radius <= 0)), f"radius must be > 0, got {float(radius[np.argmax(radius <= 0)])!r}")
        self._pos = pos
        self._adj = adj
        self._adj_frame = adj.int_column("frame")
        self._adj_ids = np.column_stack([adj.int_column("id1"), adj.int_column("id2")])

        by_frame = group_rows(self._pos_frame)
        contacts_by_frame = group_rows(self._adj_frame)
        missing = sorted(set(contacts_by_frame) - set(by_frame))
        if missing:
            row = int(contacts_by_frame[missing[0]][0])
            raise adj.error(row, f"frame {missing[0]} has contacts but no particles in {pos.path}")
        available = tuple(sorted(by_frame))
        if frames is None:
            chosen = available
        else:
            chosen = frame_list
            if not chosen:
                raise ValueError(f"frames selects no frame (got {frames!r}); use None for all frames")
            unknown = [f for f in chosen if f not in by_frame]
            if unknown:
                raise ValueError(
                    f"frame(s) {unknown} not in {pos.path}; available: {available[0]}..{available[-1]} "
                    f"({len(available)} frames)"
                )
        self._frames = chosen
        self._rows = {f: by_frame[f] for f in chosen}
        self._contact_rows = {f: contacts_by_frame.get(f, np.zeros(0, dtype=np.int64)) for f in chosen}
        for f in chosen:
            self._check_unique_ids(f)

        all_rows = np.concatenate([self._rows[f] for f in chosen])
        xy = np.column_stack([pos.column("x"), pos.column("y")])
        self.annulus_fit = None
        flags = self._edge[all_rows]
        self.domain_choice = "given" if isinstance(domain, Domain) else domain
        if isinstance(domain, Domain):
            dom_px = domain
        elif domain == "annulus" or (domain == "auto" and (flags == -1).sum() >= 3 and (flags == 1).sum() >= 3):
            self.annulus_fit = fit_annulus(xy[all_rows], radius[all_rows], flags)
            self.domain_choice = "annulus fitted to the edge flags"
            if domain == "auto":
                problem = self._annulus_problem(xy[all_rows], radius[all_rows], flags)
                if problem:
                    # flags -1/1 that are not two rings (e.g. two walls of a box): no annulus
                    self.domain_choice = f"bounding-box (annulus fit rejected: {problem})"
                    self.annulus_fit = None
            if self.annulus_fit is not None:
                dom_px = self.annulus_fit.annulus
        if self.annulus_fit is None and not isinstance(domain, Domain):
            lo = (xy[all_rows] - radius[all_rows, None]).min(axis=0)
            hi = (xy[all_rows] + radius[all_rows, None]).max(axis=0)
            dom_px = Rectangle(lo[0], lo[1], hi[0], hi[1])
            if self.domain_choice in ("auto", "bounding-box"):
                self.domain_choice = "bounding-box"
        b = dom_px.bounds
        lo = np.minimum([b[0], b[1]], xy[all_rows].min(axis=0))
        hi = np.maximum([b[2], b[3]], xy[all_rows].max(axis=0))
        self.domain = dom_px.scaled(self.px_to_m)
        self.origin = (float(lo[0] * self.px_to_m), float(lo[1] * self.px_to_m))
        self.box = (float((hi[0] - lo[0]) * self.px_to_m), float((hi[1] - lo[1]) * self.px_to_m))
        try:
            #: The (non-periodic) :class:`~stresscorr.box.Box` of every frame.
            self.cell = Box(self.box, origin=self.origin, periodic=False)
        except ValueError as exc:
            raise DataFormatError(pos.path, None, f"the box of the frames read: {exc}") from None
        self._domain_px = dom_px
        # validate every selected frame's contacts now, so that a bad file fails at once
        self._contacts = {f: self._frame_contacts(f) for f in chosen}

    @property
    def frames(self) -> tuple[int, ...]:
        return self._frames

    def _annulus_problem(self, xy: np.ndarray, radius: np.ndarray, flags: np.ndarray) -> str:
        """Why the fitted annulus is not the container ("" if it is)."""
        fit = self.annulus_fit
        scale = float(np.mean(radius[flags != 0]))
        lo, hi = xy.min(axis=0), xy.max(axis=0)
        if not np.all((np.asarray(fit.centre) > lo) & (np.asarray(fit.centre) < hi)):
            return f"centre {tuple(round(c, 1) for c in fit.centre)} outside the particles' bounding box"
        if not 0 < fit.inner_radius < fit.outer_radius:
            return f"wall radii {fit.inner_radius:.3g}, {fit.outer_radius:.3g} px not ordered"
        if max(fit.inner_rms, fit.outer_rms) > scale:
            return f"rms {max(fit.inner_rms, fit.outer_rms):.3g} px > mean flagged radius {scale:.3g} px"
        inside = float(np.mean(fit.annulus.distance_to_boundary(xy) > -scale))
        if inside < 0.95:
            return f"only {inside:.0%} of the centres within a radius of the annulus"
        return ""

    def _check_unique_ids(self, frame: int) -> None:
        rows = self._rows[frame]
        ids = self._pos_ids[rows]
        order = np.argsort(ids, kind="stable")
        repeated = np.flatnonzero(np.diff(ids[order]) == 0)
        if repeated.size:
            row = int(rows[order[repeated[0] + 1]])
            raise self._pos.error(row, f"particle id {int(ids[order[repeated[0]]])} appears twice in frame {frame}")

    def _frame_contacts(self, frame: int) -> dict:
        rows = self._rows[frame]
        ids = self._pos_ids[rows]
        order = np.argsort(ids)
        sorted_ids = ids[order]
        crow = self._contact_rows[frame]
        pair_ids = self._adj_ids[crow]
        is_wall = np.isin(pair_ids, list(self.wall_ids)) if self.wall_ids else np.zeros(pair_ids.shape, bool)
        both_walls = is_wall.all(axis=1)
        if np.any(both_walls):
            raise self._adj.error(int(crow[np.argmax(both_walls)]), "a contact between two wall ids")
        # a wall listed first: swap (the contact frame is symmetric, the numbers stay)
        swap = is_wall[:, 0]
        pair_ids = np.where(swap[:, None], pair_ids[:, ::-1], pair_ids)
        wall = is_wall.any(axis=1)
        index = np.full(pair_ids.shape, -1, dtype=np.int64)
        for col in (0, 1):
            valid = ~wall if col == 1 else np.ones(len(crow), bool)
            look = np.searchsorted(sorted_ids, pair_ids[:, col])
            look = np.minimum(look, len(sorted_ids) - 1)
            found = sorted_ids[look] == pair_ids[:, col]
            bad = valid & ~found
            if np.any(bad):
                k = int(np.argmax(bad))
                raise self._adj.error(
                    int(crow[k]),
                    f"contact refers to particle id {int(pair_ids[k, col])}, which is not in frame {frame} "
                    f"of {self._pos.path}",
                )
            index[valid, col] = order[look[valid]]
        same = (index[:, 0] == index[:, 1]) & ~wall
        if np.any(same):
            raise self._adj.error(int(crow[np.argmax(same)]), f"particle {int(pair_ids[np.argmax(same), 0])} in contact with itself")
        xy = np.column_stack([self._pos.column("x"), self._pos.column("y")])[rows]
        pair = ~wall
        coincident = np.zeros(len(crow), bool)
        coincident[pair] = np.all(xy[index[pair, 0]] == xy[index[pair, 1]], axis=1)
        if np.any(coincident):
            k = int(np.argmax(coincident))
            raise self._adj.error(
                int(crow[k]),
                f"particles {int(pair_ids[k, 0])} and {int(pair_ids[k, 1])} of this contact are at the same position "
                f"{tuple(xy[index[k, 0]].tolist())} in frame {frame} of {self._pos.path}: no contact direction",
            )
        ft = self._adj.column("ft")[crow]
        fn = self._adj.column("fn")[crow]
        keep, n_twice = dedupe_contacts(
            index[:, 0], index[:, 1], np.column_stack([ft, fn]), self._adj.lines[crow], self._adj.path,
            ids=ids, value_names=("ft", "fn"), reversed_sign=1.0, rtol=self.duplicate_rtol,
            hint="; stresscorr expects both copies to list the same ft and fn "
            "(the frame n = id1 -> id2, t = z x n is symmetric under id1 <-> id2)",
        )
        # copies listed in the same order (i, j) twice, not as (i, j) and (j, i): for the triage (stresscorr.quality)
        _, ordered = np.unique(index[~wall], axis=0, return_counts=True)
        return {"i": index[keep, 0], "j": index[keep, 1], "ft": ft[keep], "fn": fn[keep], "n_twice": n_twice,
                "n_same_order": int(np.sum(ordered > 1))}

    def _build(self, index: int) -> Sample:
        frame = self._frames[index]
        rows = self._rows[frame]
        s = self.px_to_m
        x_px = np.column_stack([self._pos.column("x")[rows], self._pos.column("y")[rows]])
        positions = x_px * s
        radii = self._pos.column("r")[rows] * s
        c = self._contacts[frame]
        wall = c["j"] < 0
        wall_normals = np.zeros((len(c["i"]), 2))
        if np.any(wall):
            wall_normals[wall] = self._domain_px.boundary_normal(x_px[c["i"][wall]])
        contacts = contacts_from_forces(
            c["i"], c["j"], c["fn"], c["ft"], positions, radii,
            contact_point=self.contact_point, wall_normals=wall_normals,
        )
        if self.areas == "scaled-disc":
            areas = scaled_disc_areas(radii, self.domain.area)
        elif self.areas == "voronoi":
            areas = voronoi_areas(positions, self.domain)
        else:
            areas = np.pi * radii**2
        stress = stress_from_contacts(len(rows), contacts, areas)
        metadata = {
            "format": self.format_name,
            "frame": int(frame),
            "files": list(self.files),
            "px_to_m": s,
            "ids": self._pos_ids[rows].tolist(),
            "edge_flags": self._edge[rows].tolist(),
            "domain": self.domain.describe(),
            "annulus_fit": None if self.annulus_fit is None else self.annulus_fit.describe(),
            "domain_choice": self.domain_choice,
            "n_contacts": int(len(contacts)),
            "n_wall_contacts": int(wall.sum()),
            "n_listed_twice": int(c["n_twice"]),
            "n_repeated_same_order": c["n_same_order"],
            "areas": self.areas,
            "contact_point": self.contact_point,
        }
        return Sample(positions, stress, self.cell, areas=areas, radii=radii, contacts=contacts, metadata=metadata)


def read_pegs(
    positions_path: str | os.PathLike,
    adjacency_path: str | os.PathLike,
    **options,
) -> list[Sample]:
    """Read every (selected) frame of a PeGS-style experiment; options as :class:`PegsReader`."""
    return list(PegsReader(positions_path, adjacency_path, **options))


def write_adjacency(path: str | os.PathLike, frames: Sample | Sequence[Sample], *, wall_id: int | None = None) -> Path:
    """Write the contacts of PeGS frames back as an ``Adjacency_list``: ``frame, id1, id2, ft, fn``.

    The frames' own labels (``metadata["frame"]``) and particle ids (``metadata["ids"]``),
    each contact once (the reader takes a contact listed once or twice), ``ft, fn`` in the
    format's frame (module docstring: ``n`` from ``id1`` to ``id2`` along the line of
    centres, ``t = z x n``, the force on ``id1`` is ``-fn n + ft t``) with 17 significant
    digits, so that :class:`PegsReader` of the same ``particle_positions`` file and this
    file gives the frames' forces back to rounding. What it is for: contact forces changed
    by the analysis (:mod:`stresscorr.balance`) exported in the input's format. Wall
    contacts (``j = -1``) are written with ``id2 = wall_id`` (then read them with
    ``wall_ids=[wall_id]``). The file is written whole or not at all.

    Raises
    ------
    ValueError
        For a frame that is not a whole PeGS frame (another format, a selection of its
        particles, no contacts attribute) or wall contacts without ``wall_id``.
    """
    from ..results import atomic_write

    if isinstance(frames, Sample):
        frames = [frames]
    frames = list(frames)
    if not frames or not all(isinstance(f, Sample) for f in frames):
        raise TypeError("frames must be a Sample or a non-empty sequence of Sample")
    g = "{:.17g}".format
    lines = ["# Adjacency_list written by stresscorr: frame, id1, id2, ft, fn (each contact once; "
             "n from id1 to id2, t = z x n, force on id1 = -fn n + ft t)"]
    for k, frame in enumerate(frames):
        md = frame.metadata
        label = md.get("frame", k)
        if md.get("format") != "pegs" or "ids" not in md or "frame" not in md:
            raise ValueError(f"frame {label} (position {k}) is not a frame read by the PeGS reader "
                             f"(format {md.get('format')!r}): its ids and frame label are unknown")
        if md.get("selections"):
            raise ValueError(f"frame {label} is a selection of the particles read "
                             f"({md['selections'][-1].get('reason')}): the contacts of the particles left out are "
                             "lost; export the frames before the [data] selections")
        c = frame.contacts
        if c is None or len(c) == 0:
            continue
        ids = np.asarray(md["ids"])
        wall = c.j < 0
        if wall.any() and wall_id is None:
            raise ValueError(f"frame {label} has {int(wall.sum())} wall contact(s): give wall_id, the id that stands "
                             "for a wall in the file (read it back with wall_ids=[wall_id])")
        # the reader's normal: the line of centres (the branch vector at a wall)
        normal = np.where(wall[:, None], c.branch_i, frame.positions[np.maximum(c.j, 0)] - frame.positions[c.i])
        fn, ft = normal_tangential(c.force, normal)
        id2 = np.where(wall, -1 if wall_id is None else int(wall_id), ids[np.maximum(c.j, 0)])
        for m in range(len(c)):
            lines.append(f"{int(label)},{int(ids[c.i[m]])},{int(id2[m])},{g(ft[m])},{g(fn[m])}")
    return atomic_write(path, ("\n".join(lines) + "\n").encode())
