"""Checks of the readers' keyword options (bad options are ``ValueError``/``TypeError``, not file errors)."""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np

__all__ = ["check_column_names", "check_int_list", "check_positive", "check_rtol"]


def _is_real(value: Any) -> bool:
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))


def check_rtol(name: str, value: Any) -> float:
    """A finite tolerance ``>= 0``."""
    if not _is_real(value):
        raise TypeError(f"{name} must be a number >= 0, got {value!r}")
    if not (math.isfinite(value) and value >= 0):
        raise ValueError(f"{name} must be a finite number >= 0, got {value!r}")
    return float(value)


def check_positive(name: str, value: Any) -> float:
    """A finite number ``> 0``."""
    if not _is_real(value):
        raise TypeError(f"{name} must be a number > 0, got {value!r}")
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return float(value)


def check_int_list(name: str, value: Any) -> tuple[int, ...]:
    """An iterable of integers (frame numbers, ids); a lone int or a string is refused."""
    if isinstance(value, (str, bytes)) or not isinstance(value, Iterable):
        raise TypeError(f"{name} must be a list of integers, got {value!r}")
    out = []
    for v in value:
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)):
            raise TypeError(f"{name} must be a list of integers, got {v!r} in {value!r}")
        out.append(int(v))
    return tuple(out)


def check_column_names(name: str, value: Any, counts: tuple[int, ...]) -> tuple[str, ...]:
    """A sequence of ``counts`` column names (a single string is refused: it is not a list of names)."""
    if isinstance(value, (str, bytes)) or not isinstance(value, Iterable):
        raise TypeError(f"{name} must be a sequence of column names, got {value!r}")
    names = tuple(value)
    if not all(isinstance(v, str) for v in names):
        raise TypeError(f"{name} must be a sequence of column names (str), got {value!r}")
    if len(names) not in counts:
        want = " or ".join(map(str, counts))
        raise ValueError(f"{name} must name {want} columns, got {len(names)}: {names!r}")
    return names
