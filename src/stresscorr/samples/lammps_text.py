"""Text as LAMMPS reads it, for every input script and data file the package writes: numbers, and
the granular contact model (shared by ``pair_coeff`` and the walls; here, below the config and the
systems, so that both can use it without an import cycle).

``repr`` of a Python float is the shortest text that reads back to the same float64, so a value
survives the trip into LAMMPS bit for bit; numpy scalars are converted first, because their
``repr`` (``np.float64(0.1)``) is not a number to LAMMPS' ``read_data`` or to an input command.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["contact_model", "lammps_number"]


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


def contact_model(config) -> str:
    """The granular contact model of ``pair_coeff * *`` (and of the walls): the normal model
    (``jkr E eta nu gamma``, or ``hertz/material E eta nu`` without adhesion) with viscoelastic
    damping, Mindlin friction and SDS rolling resistance."""
    c = config
    n = lammps_number
    if c.normal_model == "hertz":
        normal = f"hertz/material {n(c.young_modulus)} {n(c.normal_damping)} {n(c.poisson_ratio)}"
    else:
        normal = f"jkr {n(c.young_modulus)} {n(c.normal_damping)} {n(c.poisson_ratio)} {n(c.surface_energy)}"
    return (
        f"{normal} damping viscoelastic "
        f"tangential mindlin NULL {n(c.tangential_damping)} {n(c.friction)} "
        f"rolling sds {n(c.rolling_stiffness)} {n(c.rolling_damping)} {n(c.rolling_friction)}"
    )
