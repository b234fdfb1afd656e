"""Argument checks shared by the domain modules: points of the plane, positive numbers.

Every function of :mod:`stresscorr.domains` takes points as an ``(N, 2)`` array (a single
point ``(2,)`` is one row) and lengths as finite numbers ``> 0``; these are the checks,
with the messages they have always given.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..validation import require, to_float

__all__ = ["as_number", "as_points", "positive_number"]


def as_points(points: ArrayLike) -> np.ndarray:
    """``points`` as a float ``(N, 2)`` array (one point ``(2,)`` becomes one row)."""
    p = np.asarray(points, dtype=float)
    if p.ndim == 1 and p.shape == (2,):
        p = p[None, :]
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"points must have shape (N, 2), got {p.shape}")
    return p


def as_number(name: str, value: Any) -> float:
    """A real number (``bool`` and complex refused)."""
    return to_float(name, value, must="be a number", accept="real")


def positive_number(name: str, value: Any) -> float:
    """A finite number ``> 0`` (a length, a factor, a width)."""
    v = as_number(name, value)
    require(v > 0 and np.isfinite(v), name, value, must="be finite and > 0")
    return v
