"""The prediction of elasticity theory alone, without a measurement (``stresscorr theory``).

:func:`plot_theory` draws, for one 2D elastic tensor, the six angular profiles and the six maps
over the q plane (:func:`stresscorr.plotting.plot_correlation_maps`), all normalised by the
maximum of the predicted ``C_xxxx``.
"""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from .components import _LABEL, PANEL_ORDER
from .maps import plot_correlation_maps
from .style import _PI_TICKS, FULL_WIDTH, _figure, _styled

__all__ = ["plot_theory"]


@_styled
def plot_theory(tensor, *, g: float = 1.0, qmax: float = 1.0, n_grid: int = 101, title: str | None = None) -> Figure:
    """The six predicted angular profiles (top) and the six 2D maps (bottom)."""
    from ..theory import angular_profiles, stress_correlations
    from ..theory.notation import COMPONENTS

    theta = np.linspace(0, 2 * np.pi, 361)
    profiles = angular_profiles(tensor, theta, g=g)
    q = np.linspace(-qmax, qmax, n_grid)
    qx, qy = np.meshgrid(q, q, indexing="xy")
    C = stress_correlations(tensor, np.stack([qx, qy], axis=-1), g=g)
    peak = profiles["xxxx"].max()
    fig = _figure(FULL_WIDTH, 6.4)
    sub_top, sub_bottom = fig.subfigures(2, 1, height_ratios=[1, 1.15])
    ax_p = sub_top.subplots(2, 3, sharex=True, sharey=True)
    for ax, name in zip(ax_p.flat, PANEL_ORDER):
        ax.plot(theta, profiles[name] / peak, color="C3", lw=1.2)
        ax.axhline(0, color="0.7", lw=0.5)
        ax.set_title(_LABEL[name])
        ax.set_xlim(0, 2 * np.pi)
        ax.set_xticks(*_PI_TICKS)
    for ax in ax_p[1]:
        ax.set_xlabel(r"$\theta$")
    for ax in ax_p[:, 0]:
        ax.set_ylabel(r"$C / \max C_{xxxx}$")
    maps = {name: np.where((qx == 0) & (qy == 0), np.nan, C[..., i, j]) for name, (i, j) in COMPONENTS.items()}
    plot_correlation_maps(qx, qy, maps, scale=peak, xlabel=r"$q_x$", ylabel=r"$q_y$", figure=sub_bottom)
    if title:
        fig.suptitle(title)
    return fig
