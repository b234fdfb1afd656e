"""The per-particle area rules: how the stress x area of LAMMPS becomes a stress.

LAMMPS' ``compute stress/atom`` gives ``S_p = sigma_p a_p``, a stress times the particle's area
(a volume in 3D); the rule named by ``area_method`` supplies ``a_p``:

* ``"lattice"`` (:class:`LatticeArea`): the cell area of the perfect lattice, the same for every
  disc; exact on a lattice without vacancies;
* ``"voronoi"`` (:class:`VoronoiArea`): the radical (radius-weighted) Voronoi cell of
  ``compute voronoi/atom``, an area in 2D.

Each rule carries the LAMMPS commands and the ``final.dump`` columns it needs. :data:`AREA_RULES`
(name -> rule) is the one table: the config's ``area_method`` choices and the systems'
``area_methods`` are its names. The rules know nothing of the config (a leaf module).
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import ClassVar

import numpy as np

__all__ = ["AREA_RULES", "AreaRule", "LatticeArea", "VoronoiArea"]


class AreaRule:
    """How the per-particle area ``a_p`` of ``sigma_p = S_p / a_p`` is obtained."""

    #: The ``area_method`` value that selects the rule.
    name: ClassVar[str]
    #: LAMMPS commands the rule needs before the last ``run`` (computes used by the dump).
    commands: ClassVar[tuple[str, ...]] = ()
    #: Columns the rule adds to ``final.dump``.
    dump_columns: ClassVar[tuple[str, ...]] = ()

    def areas(self, n_particles: int, columns: Mapping[str, np.ndarray], *, cell_area: float | None) -> np.ndarray:
        """The areas, shape ``(n_particles,)``, from the rule's dump ``columns`` (name -> values)
        or from the lattice ``cell_area`` of the packing (``None`` off a lattice)."""
        raise NotImplementedError

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


class LatticeArea(AreaRule):
    """The cell area of the perfect lattice (``Packing.cell_area``), the same for every disc."""

    name = "lattice"

    def areas(self, n_particles: int, columns: Mapping[str, np.ndarray], *, cell_area: float | None) -> np.ndarray:
        if cell_area is None:
            raise ValueError("area_method 'lattice' needs a packing with a lattice cell area")
        return np.full(n_particles, float(cell_area))


class VoronoiArea(AreaRule):
    """The radical (radius-weighted) Voronoi cell of each disc, from ``compute voronoi/atom``."""

    name = "voronoi"
    commands = ("variable rad atom radius", "compute vor all voronoi/atom radius v_rad")
    dump_columns = ("c_vor[1]",)

    def areas(self, n_particles: int, columns: Mapping[str, np.ndarray], *, cell_area: float | None) -> np.ndarray:
        return columns["c_vor[1]"]


#: The area rules by ``area_method`` name.
AREA_RULES: Mapping[str, AreaRule] = MappingProxyType({r.name: r for r in (LatticeArea(), VoronoiArea())})
