"""The one parser of LAMMPS text dumps: frames of ``ITEM: ATOMS`` or ``ITEM: ENTRIES``.

:func:`read_dump_frames` (and :func:`read_dump_frame` for the single frame of a
``write_dump``) turns a dump into :class:`DumpFrame` values: the timestep, the box, the
periodicity flags and a line-numbered :class:`~stresscorr.io._text.Table` of float64
columns. It knows the text, not the physics: which columns are positions or stresses is
:mod:`stresscorr.io._dump_columns`' business, what a frame becomes is the reader's
(:mod:`stresscorr.io.lammps_dump`).

Conventions owned here
    * ``ITEM: BOX BOUNDS`` has three bounds lines, always read; ``pp`` means periodic, the
      three flags are kept (:attr:`DumpFrame.flags` for x and y, :attr:`DumpFrame.z_flag`).
    * Triclinic boxes (``ITEM: BOX BOUNDS xy xz yz pp pp pp``): LAMMPS writes the *bounding
      box* of the tilted cell, ``xlo_bound xhi_bound xy``, ``ylo_bound yhi_bound xz``,
      ``zlo_bound zhi_bound yz``; the frame holds the cell, ``xlo = xlo_bound - min(0, xy,
      xz, xy + xz)``, ``xhi = xhi_bound - max(0, xy, xz, xy + xz)``, ``ylo = ylo_bound -
      min(0, yz)``, ``yhi = yhi_bound - max(0, yz)``, and the tilts :attr:`DumpFrame.tilt`
      ``(xy, xz, yz)``.
    * A timestep found twice (in one file or across files) is an error naming both places
      (:func:`unique_timesteps`).
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from ._text import MAX_MAGNITUDE, Table, existing_file, parse_rows
from .errors import DataFormatError

__all__ = ["DumpFrame", "read_dump_frame", "read_dump_frames", "unique_timesteps"]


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


def unique_timesteps(frames: Sequence[DumpFrame]) -> list[DumpFrame]:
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
