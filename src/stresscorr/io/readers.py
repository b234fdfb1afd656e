"""One entry point for every particle-data format: ``load_frames(paths, format=...)``.

========================  =======================================  =========================
format                    paths                                    reader
========================  =======================================  =========================
``"pegs"``                ``(particle_positions, Adjacency_list)``  :class:`~.pegs.PegsReader`
``"generic"``             ``(particles.csv[, contacts.csv])``       :class:`~.generic.GenericReader`
``"lammps-dump"``         ``(snap.*.dump[, contacts.*.dump])``      :class:`~.lammps_dump.LammpsDumpReader`
``"npz"``                 ``(sample_0000.npz, ...)``                :class:`~.npz.NpzReader`
``"gsd"``                 ``(trajectory.gsd)``                      :class:`~.gsd.GsdReader`
``"extxyz"``              ``(frames.xyz)``                          :class:`~.extxyz.ExtxyzReader`
========================  =======================================  =========================

``"gsd"`` (HOOMD-blue) and ``"extxyz"`` (ASE) need optional packages, ``gsd`` and ``ase``
(``pip install stresscorr[formats]``); they are registered either way, and reading one
without its package raises :class:`~stresscorr.io._optional.MissingDependencyError` (an
:class:`ImportError`) saying what to install.

A path that is not a file and holds a shell wildcard (``*``, ``?``, ``[...]``) stands for
the files it matches (:func:`expand_paths`), so a quoted pattern (``'snap.*.dump'``) works
as the shell's own expansion does, on every system and beyond the shell's length limit.

The readers register themselves in :data:`~stresscorr.io.base.FORMATS` when their
modules are imported; the imports below fix the order in which messages list them.
"""

from __future__ import annotations

import glob
import os
import re
from collections.abc import Sequence

from ..sample import Sample
from . import pegs, generic, lammps_dump, npz, gsd, extxyz  # noqa: F401  (registers the readers, in this order)
from .base import FORMATS, FrameReader
from .errors import DataFileNotFoundError

__all__ = ["FORMATS", "expand_paths", "load_frames", "open_frames", "option_refusal"]

_WILDCARD = re.compile(r"[*?\[]")


def expand_paths(paths: str | os.PathLike | Sequence[str | os.PathLike]) -> list[str | os.PathLike]:
    """``paths`` with each pattern replaced by the files it matches, sorted by name.

    A path is a pattern when it holds ``*``, ``?`` or ``[`` and is not itself an existing
    file (a file name with brackets is read as it is). Other paths are kept as given.

    Raises
    ------
    DataFileNotFoundError
        If a pattern matches no file.
    """
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    out: list[str | os.PathLike] = []
    for path in paths:
        if not isinstance(path, (str, os.PathLike)):
            out.append(path)  # the caller's type check reports it
            continue
        text = os.fspath(path)
        if _WILDCARD.search(text) and not os.path.isfile(text):
            matches = sorted(m for m in glob.glob(text) if os.path.isfile(m))
            if not matches:
                raise DataFileNotFoundError(text, "no file matches this pattern")
            out.extend(matches)
        else:
            out.append(path)
    return out


def open_frames(
    paths: str | os.PathLike | Sequence[str | os.PathLike], format: str, **options
) -> FrameReader:
    """A reader (sequence of :class:`~stresscorr.Sample`) for ``paths`` in ``format``.

    ``options`` go to the reader (e.g. ``px_to_m=2.7e-4`` for ``"pegs"``); an option the
    format does not take is refused before any file is read. Patterns among ``paths`` are
    expanded first (:func:`expand_paths`).
    """
    if not isinstance(format, str) or format not in FORMATS:
        raise ValueError(f"unknown format {format!r}; valid formats: {', '.join(repr(f) for f in FORMATS)}")
    reader = FORMATS[format]
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]
    if not isinstance(paths, Sequence) or not all(isinstance(p, (str, os.PathLike)) for p in paths):
        raise TypeError(f"paths must be a file path or a sequence of file paths (str or os.PathLike), got {paths!r}")
    paths = expand_paths(paths)
    lo, hi = reader.n_paths
    if not (lo <= len(paths) and (hi is None or len(paths) <= hi)):
        want = f"{lo}" if lo == hi else (f"at least {lo}" if hi is None else f"{lo} or {hi}")
        raise ValueError(
            f"format {format!r} takes {want} file(s) ({reader.path_usage}), "
            f"got {len(paths)}: {[os.fspath(p) for p in paths]}"
        )
    for name in options:
        refusal = option_refusal(format, name)
        if refusal:
            raise ValueError(refusal)
    return reader(*paths, **options)


def option_refusal(format: str, option: str) -> str | None:
    """Why ``format`` refuses ``option`` (``None`` if it takes it): the one wording of the
    refusal, which the configuration and the command line quote after their own key or flag.

    >>> option_refusal("generic", "px_to_m")
    "format 'generic' does not take the option 'px_to_m' (its options are stress, duplicate_rtol)"
    """
    if not isinstance(format, str) or format not in FORMATS:
        raise ValueError(f"unknown format {format!r}; valid formats: {', '.join(repr(f) for f in FORMATS)}")
    allowed = FORMATS[format].option_names()
    if option in allowed:
        return None
    takes = f"its options are {', '.join(allowed)}" if allowed else "it takes no options"
    return f"format {format!r} does not take the option {option!r} ({takes})"


def load_frames(
    paths: str | os.PathLike | Sequence[str | os.PathLike], format: str, **options
) -> list[Sample]:
    """Every frame of ``paths`` read as ``format`` (see :data:`FORMATS`)."""
    return list(open_frames(paths, format, **options))
