"""Checks of the readers' keyword options (bad options are ``ValueError``/``TypeError``, not file errors)."""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

from ..validation import is_integer, require, to_float

__all__ = ["check_column_names", "check_int_list", "check_positive", "check_rtol"]


def check_rtol(name: str, value: Any) -> float:
    """A finite tolerance ``>= 0``."""
    x = to_float(name, value, must="be a number >= 0")
    require(math.isfinite(x) and x >= 0, name, value, must="be a finite number >= 0")
    return x


def check_positive(name: str, value: Any) -> float:
    """A finite number ``> 0``."""
    x = to_float(name, value, must="be a number > 0")
    require(math.isfinite(x) and x > 0, name, value, must="be a finite number > 0")
    return x


def check_int_list(name: str, value: Any) -> tuple[int, ...]:
    """An iterable of integers (frame numbers, ids); a lone int or a string is refused."""
    require(not isinstance(value, (str, bytes)) and isinstance(value, Iterable), name, value,
            must="be a list of integers", exc=TypeError)
    out = []
    for v in value:
        if not is_integer(v):
            raise TypeError(f"{name} must be a list of integers, got {v!r} in {value!r}")
        out.append(int(v))
    return tuple(out)


def check_column_names(name: str, value: Any, counts: tuple[int, ...] | None) -> tuple[str, ...]:
    """A sequence of ``counts`` column names (``None``: one or more; a single string is refused:
    it is not a list of names)."""
    if isinstance(value, (str, bytes)) or not isinstance(value, Iterable):
        raise TypeError(f"{name} must be a sequence of column names, got {value!r}")
    names = tuple(value)
    if not all(isinstance(v, str) for v in names):
        raise TypeError(f"{name} must be a sequence of column names (str), got {value!r}")
    if any(not v.strip() for v in names):
        raise ValueError(f"{name} must not contain an empty name, got {names!r}")
    if counts is None:
        if not names:
            raise ValueError(f"{name} must name at least one column, got {names!r}")
    elif len(names) not in counts:
        want = " or ".join(map(str, counts))
        raise ValueError(f"{name} must name {want} columns, got {len(names)}: {names!r}")
    return names
