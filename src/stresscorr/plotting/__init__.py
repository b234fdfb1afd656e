"""Figures in the style of the paper's panels, of a 2D or a 3D measurement, one module per kind of figure.

Every function builds a :class:`matplotlib.figure.Figure` without pyplot (no global state, no
display needed) from plain arrays and returns it; :func:`save_figure` writes PNG and PDF.

:mod:`.style`
    the shared look (font sizes, figure width) and :func:`save_figure`
:mod:`.components`
    component names, panel order, labels and the colour conventions of every figure
:mod:`.maps`
    the six maps over the q plane of a 2D measurement (:func:`plot_correlation_maps`)
:mod:`.slices`
    images of ``C_ab(q)`` on planes through ``q = 0`` of a 3D measurement (:func:`plot_q_slices`)
:mod:`.sphere`
    ``C(theta, phi)`` on the sphere of directions, equal-area projection (:func:`plot_sphere_maps`)
:mod:`.profiles`
    profiles along directions: :func:`plot_angular_profiles`, :func:`plot_qcuts`,
    :func:`plot_planar_cuts`
:mod:`.structure`
    ``g(r)`` and snapshots: :func:`plot_pair_distribution`, :func:`plot_pair_distributions`
:mod:`.theory`
    the prediction alone: :func:`plot_theory`
:mod:`.diagnostics`
    checks of a run: :func:`plot_convergence`, :func:`plot_amplitude_shells`
:mod:`.real_space`
    ``C(r)`` and its decay: :func:`plot_real_space`
:mod:`.time`
    ``C(q, t)`` and the dispersion: :func:`plot_time_correlations`
"""

from .components import DEFAULT_COMPONENTS, PANEL_ORDER, SIGNED
from .diagnostics import plot_amplitude_shells, plot_convergence, plot_force_split
from .maps import plot_correlation_maps
from .profiles import plot_angular_profiles, plot_planar_cuts, plot_qcuts
from .real_space import plot_real_space
from .slices import plot_q_slices
from .sphere import plot_sphere_maps
from .structure import plot_pair_distribution, plot_pair_distributions
from .style import FULL_WIDTH, save_figure
from .theory import plot_theory
from .time import plot_time_correlations

__all__ = [
    "DEFAULT_COMPONENTS",
    "PANEL_ORDER",
    "plot_amplitude_shells",
    "plot_angular_profiles",
    "plot_convergence",
    "plot_force_split",
    "plot_correlation_maps",
    "plot_pair_distribution",
    "plot_pair_distributions",
    "plot_planar_cuts",
    "plot_q_slices",
    "plot_qcuts",
    "plot_real_space",
    "plot_sphere_maps",
    "plot_theory",
    "plot_time_correlations",
    "save_figure",
]
