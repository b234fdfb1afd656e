"""How a dimension reads in LAMMPS: the one place where the 2D/3D difference of the simulations lives.

A :class:`Space` is keyed by the dimension (:data:`SPACES`); a system names its ``dim`` and every
input script, data file and dump reader of :mod:`stresscorr.samples` asks the config's space
(``config.space``) instead of assuming discs in a plane:

=====================  ==================================  =========================================
field                  2D (discs)                          3D (spheres)
=====================  ==================================  =========================================
``dimension``          ``dimension 2``                     ``dimension 3``
``integrator``         ``nve/sphere disc`` + ``enforce2d``  ``nve/sphere``
``density_keyword``    ``density/disc`` (mass pi d^2/4)     ``density`` (mass pi d^3/6)
``axes``               ``x y``                             ``x y z``
``stress_columns``     ``c_stress[1] [2] [4]``             ``c_stress[1] [2] [3] [6] [5] [4]``
                       (xx yy xy)                          (xx yy zz yz xz xy, the Voigt order)
``measure``            ``lx*ly``                           ``lx*ly*lz``
=====================  ==================================  =========================================

``compute stress/atom`` orders its six columns ``xx yy zz xy xz yz``; the package's 3D order is the
Voigt one ``(xx, yy, zz, yz, xz, xy)`` (:mod:`stresscorr.theory.notation`), hence the column
permutation ``[1, 2, 3, 6, 5, 4]``. In 2D its columns 1, 2, 4 are xx, yy, xy.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Mapping

__all__ = ["SPACES", "Space", "get_space"]


@dataclass(frozen=True)
class Space:
    """LAMMPS' view of one dimension (module docstring)."""

    dim: int
    #: ``fix`` commands of the integrator (after ``pair_coeff``).
    integrator: tuple[str, ...]
    #: The keyword of ``set group all <keyword> rho``.
    density_keyword: str
    #: Position, velocity and force columns.
    axes: tuple[str, ...]
    velocities: tuple[str, ...]
    forces: tuple[str, ...]
    #: ``compute stress`` columns in the package's component order.
    stress_columns: tuple[str, ...]
    #: Indices of the normal components among :attr:`stress_columns`.
    normal: tuple[int, ...]
    #: The box measure as a LAMMPS expression.
    measure: str
    #: thermo columns of the pressure tensor.
    thermo_pressure: str

    @property
    def n_components(self) -> int:
        return len(self.stress_columns)

    @property
    def dimension_command(self) -> str:
        return f"dimension {self.dim}"

    def per_atom(self, prefix: str) -> tuple[str, ...]:
        """``prefix[1] ... prefix[n]``: the columns of a per-atom fix of the stress (same order)."""
        return tuple(f"{prefix}[{k + 1}]" for k in range(self.n_components))


SPACES: Mapping[int, Space] = MappingProxyType({
    2: Space(
        dim=2,
        integrator=("fix integ all nve/sphere disc", "fix e2d all enforce2d"),
        density_keyword="density/disc",
        axes=("x", "y"),
        velocities=("vx", "vy"),
        forces=("fx", "fy"),
        stress_columns=("c_stress[1]", "c_stress[2]", "c_stress[4]"),
        normal=(0, 1),
        measure="lx*ly",
        thermo_pressure="pxx pyy pxy",
    ),
    3: Space(
        dim=3,
        integrator=("fix integ all nve/sphere",),
        density_keyword="density",
        axes=("x", "y", "z"),
        velocities=("vx", "vy", "vz"),
        forces=("fx", "fy", "fz"),
        stress_columns=("c_stress[1]", "c_stress[2]", "c_stress[3]", "c_stress[6]", "c_stress[5]", "c_stress[4]"),
        normal=(0, 1, 2),
        measure="lx*ly*lz",
        thermo_pressure="pxx pyy pzz pyz pxz pxy",
    ),
})


def get_space(dim: int) -> Space:
    """The :class:`Space` of dimension ``dim`` (2 or 3)."""
    if dim not in SPACES:
        raise ValueError(f"no LAMMPS space for dimension {dim!r}; known: {sorted(SPACES)}")
    return SPACES[dim]
