"""Numbers as LAMMPS reads them, for every input script and data file the package writes.

``repr`` of a Python float is the shortest text that reads back to the same float64, so a value
survives the trip into LAMMPS bit for bit; numpy scalars are converted first, because their
``repr`` (``np.float64(0.1)``) is not a number to LAMMPS' ``read_data`` or to an input command.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["lammps_number"]


def lammps_number(value: float | int) -> str:
    """A number as LAMMPS reads it: plain Python text, full precision, never ``np.float64(...)``."""
    if isinstance(value, (bool, np.bool_)):
        raise TypeError(f"expected a number, got a boolean ({value!r})")
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"cannot write a non-finite number ({value!r}) into a LAMMPS input")
    return repr(value)
