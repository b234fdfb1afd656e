"""One entry point for every particle-data format: ``load_frames(paths, format=...)``.

========================  =======================================  =========================
format                    paths                                    reader
========================  =======================================  =========================
``"pegs"``                ``(particle_positions, Adjacency_list)``  :class:`~.pegs.PegsReader`
``"generic"``             ``(particles.csv[, contacts.csv])``       :class:`~.generic.GenericReader`
``"lammps-dump"``         ``(dump.atoms[, dump.local])``            :class:`~.lammps_dump.LammpsDumpReader`
========================  =======================================  =========================
"""

from __future__ import annotations

import os
from collections.abc import Sequence

from ..sample import Sample
from .base import FrameReader
from .generic import GenericReader
from .lammps_dump import LammpsDumpReader
from .pegs import PegsReader

__all__ = ["FORMATS", "load_frames", "open_frames"]

FORMATS: dict[str, type[FrameReader]] = {
    "pegs": PegsReader,
    "generic": GenericReader,
    "lammps-dump": LammpsDumpReader,
}
_N_PATHS = {"pegs": (2, 2), "generic": (1, 2), "lammps-dump": (1, 2)}
_USAGE = {
    "pegs": "particle_positions, Adjacency_list",
    "generic": "particles.csv[, contacts.csv]",
    "lammps-dump": "atom dump[, local contact dump]",
}


def open_frames(
    paths: str | os.PathLike | Sequence[str | os.PathLike], format: str, **options
) -> FrameReader:
    """A reader (sequence of :class:`~stresscorr.Sample`) for ``paths`` in ``format``.

    ``options`` go to the reader (e.g. ``px_to_m=2.7e-4`` for ``"pegs"``).
    """
    if not isinstance(format, str) or format not in FORMATS:
        raise ValueError(f"unknown format {format!r}; valid formats: {', '.join(repr(f) for f in FORMATS)}")
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    if not isinstance(paths, Sequence) or not all(isinstance(p, (str, os.PathLike)) for p in paths):
        raise TypeError(f"paths must be a file path or a sequence of file paths (str or os.PathLike), got {paths!r}")
    paths = list(paths)
    lo, hi = _N_PATHS[format]
    if not lo <= len(paths) <= hi:
        want = f"{lo}" if lo == hi else f"{lo} or {hi}"
        raise ValueError(
            f"format {format!r} takes {want} file(s) ({_USAGE[format]}), "
            f"got {len(paths)}: {[os.fspath(p) for p in paths]}"
        )
    return FORMATS[format](*paths, **options)


def load_frames(
    paths: str | os.PathLike | Sequence[str | os.PathLike], format: str, **options
) -> list[Sample]:
    """Every frame of ``paths`` read as ``format`` ("pegs", "generic", "lammps-dump")."""
    return list(open_frames(paths, format, **options))
