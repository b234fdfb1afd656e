"""Bounded (non-periodic) domains of experiments, particle masks and crystalline order.

An experiment lives in a finite container: a rectangle, a disc, an annulus or a polygon.
The package holds one idea per module, and re-exports every public name here
(``from stresscorr.domains import Rectangle, select_interior``):

=================  ==========================================================================
module             what it is for
=================  ==========================================================================
``shapes``         :class:`Domain` and its shapes; ``contains``, ``area``, ``bounds`` (the
                   sample's ``origin``/``box``), distance to the walls (positive inside),
                   the direction to the nearest wall; :func:`domain_from_description`
``areas``          :func:`voronoi_areas`: per-particle areas, Voronoi cells clipped to the domain
``fit``            :func:`fit_circle`, :func:`fit_annulus`: the walls from the particles
                   flagged as touching them
``walls``          :func:`interior_mask` (away from the walls), :func:`boundary_taper`
                   (a window that follows the walls)
``order``          bond-orientational order ``psi_k`` and :func:`crystalline_mask`
``selections``     samples cut down to a selection: :func:`subset`,
                   :func:`select_interior`, :func:`select_crystalline`
=================  ==========================================================================

Each module's docstring states the conventions it owns.

Dimension
    Everything here but :func:`subset` is plane geometry and 2D only: the domains
    (rectangle, disc, annulus, polygon), the circle and annulus fits, ``psi_k`` (an angle
    in the plane) and the Voronoi areas (a square grid). A 3D experiment would need its
    own containers; :attr:`Domain.cell` is the :class:`~stresscorr.box.Box` a domain
    gives a sample either way.
"""

from .areas import voronoi_areas
from .fit import AnnulusFit, fit_annulus, fit_circle
from .order import bond_orientational_order, crystalline_mask
from .selections import select_crystalline, select_interior, subset
from .shapes import Annulus, Disc, Domain, Polygon, Rectangle, domain_from_description
from .walls import boundary_taper, interior_mask

__all__ = [
    "Annulus",
    "AnnulusFit",
    "Disc",
    "Domain",
    "Polygon",
    "Rectangle",
    "bond_orientational_order",
    "boundary_taper",
    "crystalline_mask",
    "domain_from_description",
    "fit_annulus",
    "fit_circle",
    "interior_mask",
    "select_crystalline",
    "select_interior",
    "subset",
    "voronoi_areas",
]
