"""Contacts listed once or twice in a file: find the copies, check they agree, keep one."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from .errors import DataFormatError

__all__ = ["dedupe_contacts"]


def dedupe_contacts(
    i: np.ndarray,
    j: np.ndarray,
    values: np.ndarray,
    lines: np.ndarray,
    path: str,
    *,
    ids: np.ndarray,
    value_names: Sequence[str],
    reversed_sign: float,
    rtol: float = 1e-6,
    hint: str = "",
) -> tuple[np.ndarray, int]:
    """Mask of the rows to keep (the first copy of each contact) and the number of pairs.

    Parameters
    ----------
    i, j : ndarray of int
        0-based particle indices of each row; ``j = -1`` is a wall.
    values : ndarray, shape (M, k)
        The numbers a copy must repeat: a copy listed as ``(j, i)`` must carry
        ``reversed_sign * values`` (+1 for PeGS ``(ft, fn)``, whose contact frame is
        symmetric; -1 for a force vector on the first particle), one listed again as
        ``(i, j)`` the same values. Wall contacts (``j = -1``) are all kept. Copies agree within ``rtol`` (relative to the
        larger of the two, plus ``1e-12`` of the largest value in the frame).
    lines : ndarray of int
        Line of each row, for the error.
    ids : ndarray
        Particle ids of the file (index -> id), for the error message.

    Raises
    ------
    DataFormatError
        At the second copy of a contact whose copies disagree, or the third copy.
    """
    m = len(i)
    keep = np.zeros(m, dtype=bool)
    if m == 0:
        return keep, 0
    lo = np.where(j < 0, i, np.minimum(i, j))
    # wall rows are never merged: a particle may touch two walls (a corner)
    hi = np.where(j < 0, -1 - np.arange(m), np.maximum(i, j))
    _, first, inverse, counts = np.unique(
        np.column_stack([lo, hi]), axis=0, return_index=True, return_inverse=True, return_counts=True
    )
    inverse = np.asarray(inverse).ravel()
    keep[first] = True

    def who(row: int) -> str:
        a = ids[i[row]]
        b = "the wall" if j[row] < 0 else f"particle {ids[j[row]]}"
        return f"particle {a} and {b}"

    if counts.max() > 2:
        g = int(np.argmax(counts > 2))
        rows = np.flatnonzero(inverse == g)
        raise DataFormatError(
            path, int(lines[rows[2]]),
            f"the contact between {who(rows[0])} is listed {int(counts[g])} times "
            f"(lines {', '.join(str(int(lines[r])) for r in rows)}); expected once or twice",
        )
    dup = np.flatnonzero(counts == 2)
    if dup.size:
        order = np.argsort(inverse, kind="stable")
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
        r1 = order[starts[dup]]
        r2 = order[starts[dup] + 1]
        sign = np.where(i[r1] == i[r2], 1.0, reversed_sign)
        v1 = values[r1]
        v2 = sign[:, None] * values[r2]
        scale = float(np.abs(values).max())
        bad = np.abs(v1 - v2) > rtol * np.maximum(np.abs(v1), np.abs(v2)) + 1e-12 * scale
        if np.any(bad):
            k = int(np.argmax(bad.any(axis=1)))
            a, b = int(r1[k]), int(r2[k])
            detail = ", ".join(
                f"{name} {float(values[a, c])!r} vs {float(values[b, c])!r}" for c, name in enumerate(value_names)
            )
            raise DataFormatError(
                path, int(lines[b]),
                f"the contact between {who(a)} is listed twice with different values "
                f"(line {int(lines[a])} and this line: {detail}){hint}",
            )
    return keep, int(dup.size)
