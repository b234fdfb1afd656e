"""Line-numbered parsing of numeric text tables (shared by the text readers).

Every value keeps the 1-based line it came from, so that any later check (unknown id,
mismatched duplicate, NaN) can raise :class:`~stresscorr.io.errors.DataFormatError`
naming the file and the line.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import DataFileNotFoundError, DataFormatError

__all__ = ["MAX_MAGNITUDE", "Table", "existing_file", "parse_rows", "read_table"]

#: Largest magnitude a number in a data file may have. No measured or simulated quantity
#: comes near it; a larger one is a corrupt field, and refusing it here keeps every
#: product the readers form (areas, virials, box areas) far from float64 overflow.
MAX_MAGNITUDE = 1e100


def existing_file(path: str | os.PathLike) -> Path:
    """``Path(path)``, or :class:`DataFileNotFoundError` if it is not a readable file."""
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"a file path must be a str or os.PathLike, got {type(path).__name__}")
    p = Path(path)
    if not p.exists():
        raise DataFileNotFoundError(p)
    if not p.is_file():
        raise DataFileNotFoundError(p, "not a regular file")
    return p


@dataclass(frozen=True)
class Table:
    """Numeric columns of a text file, with the line number of every row."""

    path: str
    names: tuple[str, ...]
    values: np.ndarray
    lines: np.ndarray

    def __len__(self) -> int:
        return int(self.values.shape[0])

    def column(self, name: str) -> np.ndarray:
        return self.values[:, self.names.index(name)]

    def has(self, name: str) -> bool:
        return name in self.names

    def int_column(self, name: str) -> np.ndarray:
        """A column that must hold integers (ids, frames)."""
        col = self.column(name)
        bad = col != np.round(col)
        if np.any(bad):
            k = int(np.argmax(bad))
            raise DataFormatError(self.path, int(self.lines[k]), f"{name} must be an integer, got {float(col[k])!r}")
        # beyond 2**53 a float no longer holds every integer (and beyond 2**63 int64 overflows)
        huge = np.abs(col) > 2.0**53
        if np.any(huge):
            k = int(np.argmax(huge))
            raise DataFormatError(
                self.path, int(self.lines[k]), f"{name} must be an integer of magnitude <= 2**53, got {float(col[k])!r}"
            )
        return col.astype(np.int64)

    def flag_column(self, name: str, allowed: dict[int, str], what: str) -> np.ndarray:
        """An integer column whose values must be among ``allowed`` (value -> meaning); ``what``
        names it in the message (``"edge flag"``)."""
        col = self.int_column(name)
        bad = ~np.isin(col, list(allowed))
        if np.any(bad):
            k = int(np.argmax(bad))
            meanings = ", ".join(f"{v} ({m})" for v, m in allowed.items())
            raise DataFormatError(self.path, int(self.lines[k]), f"{what} must be one of {meanings}, got {int(col[k])}")
        return col

    def error(self, row: int, message: str) -> DataFormatError:
        """An error located at ``row`` of this table."""
        return DataFormatError(self.path, int(self.lines[row]), message)

    def select(self, mask: np.ndarray) -> "Table":
        return Table(self.path, self.names, self.values[mask], self.lines[mask])


def parse_rows(
    path: str,
    numbered_lines: Iterable[tuple[int, str]],
    names: Sequence[str],
    *,
    delimiter: str | None = ",",
) -> Table:
    """Parse ``(line number, text)`` pairs into a :class:`Table` of ``len(names)`` floats.

    ``delimiter=None`` splits on whitespace. Every field must be a finite number of
    magnitude at most :data:`MAX_MAGNITUDE`.
    """
    n = len(names)
    rows: list[list[float]] = []
    lines: list[int] = []
    for lineno, text in numbered_lines:
        fields = text.split(delimiter)
        if len(fields) != n:
            raise DataFormatError(
                path, lineno, f"expected {n} fields ({', '.join(names)}), got {len(fields)}: {text.strip()!r}"
            )
        row = []
        for k, token in enumerate(fields):
            try:
                value = float(token)
            except ValueError:
                raise DataFormatError(
                    path, lineno, f"field {k + 1} ({names[k]}) is not a number: {token.strip()!r}"
                ) from None
            if not math.isfinite(value):
                raise DataFormatError(path, lineno, f"field {k + 1} ({names[k]}) is not finite: {token.strip()!r}")
            if abs(value) > MAX_MAGNITUDE:
                raise DataFormatError(
                    path, lineno, f"field {k + 1} ({names[k]}) is out of range: {token.strip()!r} (|value| > {MAX_MAGNITUDE:g})"
                )
            row.append(value)
        rows.append(row)
        lines.append(lineno)
    values = np.array(rows, dtype=float).reshape(len(rows), n)
    return Table(path, tuple(names), values, np.array(lines, dtype=np.int64))


def _content_lines(p: Path, comments: str) -> Iterable[tuple[int, str]]:
    with p.open("r", encoding="utf-8-sig", errors="replace") as fh:  # -sig: a byte-order mark is not data
        for lineno, text in enumerate(fh, start=1):
            stripped = text.strip()
            if stripped and not stripped.startswith(comments):
                yield lineno, stripped


def read_table(
    path: str | os.PathLike,
    names: Sequence[str] | None = None,
    *,
    delimiter: str | None = ",",
    comments: str = "#",
) -> tuple[Table, dict[str, str]]:
    """Read a numeric table; blank lines and ``comments`` lines are skipped.

    Parameters
    ----------
    names : sequence of str, optional
        Column names of a file without header. ``None``: the first content line is a
        header of column names.
    delimiter : str or None
        Field separator; ``None`` for whitespace; ``"auto"``: a comma if the first
        content line has one, else whitespace.

    Returns
    -------
    table : Table
    metadata : dict
        ``key = value`` pairs from comment lines (``# key = value``).
    """
    p = existing_file(path)
    metadata: dict[str, str] = {}
    with p.open("r", encoding="utf-8-sig", errors="replace") as fh:
        for text in fh:
            s = text.strip()
            if s.startswith(comments) and "=" in s:
                key, _, value = s[len(comments):].partition("=")
                metadata[key.strip()] = value.strip()
    content = _content_lines(p, comments)
    if delimiter == "auto":
        first = next(_content_lines(p, comments), (0, ""))
        delimiter = "," if "," in first[1] else None
    if names is None:
        first = next(content, None)
        if first is None:
            raise DataFormatError(p, None, "the file is empty (no header line)")
        header = tuple(h.strip() for h in first[1].split(delimiter))
        if len(set(header)) != len(header) or any(not h for h in header):
            raise DataFormatError(p, first[0], f"bad header (empty or repeated column names): {first[1]!r}")
        names = header
    return parse_rows(str(p), content, tuple(names), delimiter=delimiter), metadata


def group_rows(frames: np.ndarray) -> dict[int, np.ndarray]:
    """Row indices of each frame label, in file order within a frame."""
    order = np.argsort(frames, kind="stable")
    labels, starts = np.unique(frames[order], return_index=True)
    ends = np.r_[starts[1:], len(order)]
    return {int(f): order[s:e] for f, s, e in zip(labels, starts, ends)}
