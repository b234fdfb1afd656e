"""The correlations in real space: the patterns ``r^2 C_ijkl(r)`` and the decay of ``C(r)`` with ``r``.

A correlation homogeneous of degree 0 in ``q`` decays as ``r^-2``, which leaves ``r^2 C(r)``
unchanged with ``r``: the panels show that angular pattern, the log-log plot below the decay
(with an ``r^-2`` guide).
"""

from __future__ import annotations

from typing import Mapping

import numpy as np
from matplotlib.figure import Figure

from .components import _LABEL, PANEL_ORDER
from .maps import _as_image, _extent
from .style import FULL_WIDTH, _compact, _figure, _styled

__all__ = ["plot_real_space"]


@_styled
def plot_real_space(
    x: np.ndarray,
    y: np.ndarray,
    maps: Mapping[str, Mapping[str, np.ndarray]],
    *,
    r: np.ndarray | None = None,
    rms: Mapping[str, np.ndarray] | None = None,
    exponents: Mapping[str, float] | None = None,
    pattern_r2: Mapping[str, Mapping[str, float]] | None = None,
    r_window: float = 10.0,
    r_range: tuple[float, float] | None = None,
    title: str | None = None,
) -> Figure:
    """Real-space correlations ``C_ijkl(r)``: one row of six panels per map, and their decay.

    ``maps`` is ``row label -> component -> C(r)`` on the grid ``x, y`` (units of ``a``, axes
    ``indexing='ij'``); each panel shows ``r^2 C(r)`` (the angular pattern, which a ``r^-2``
    decay leaves unchanged with ``r``) normalised by the row's largest value, within
    ``|x|, |y| <= r_window``. Below, the angular rms of ``C`` against ``r`` on log axes with the
    fitted exponents.
    """
    rows = list(maps)
    fig = _figure(FULL_WIDTH, 1.25 * len(rows) + 2.6)
    top, bottom = fig.subfigures(2, 1, height_ratios=[1.25 * len(rows), 2.4])
    axes = np.atleast_2d(top.subplots(len(rows), 6))
    X, Y = np.meshgrid(x, y, indexing="ij")
    R2 = X**2 + Y**2
    win = (np.abs(X) <= r_window) & (np.abs(Y) <= r_window) & (R2 >= 1.0)
    extent = _extent(X, Y)
    for i, row in enumerate(rows):
        scaled = {c: R2 * np.asarray(maps[row][c]) for c in PANEL_ORDER}
        peak = max(float(np.nanmax(np.abs(v[win]))) for v in scaled.values()) or 1.0
        for j, comp in enumerate(PANEL_ORDER):
            ax = axes[i, j]
            data = np.where(R2 >= 1.0, scaled[comp] / peak, np.nan)
            ax.imshow(_as_image(X, Y, data), origin="lower", extent=extent, cmap="RdBu_r", vmin=-1, vmax=1,
                      interpolation="nearest")
            ax.set_xlim(-r_window, r_window)
            ax.set_ylim(-r_window, r_window)
            ax.set_xticks([])
            ax.set_yticks([])
            if i == 0:
                ax.set_title(_LABEL[comp])
            if pattern_r2 is not None and row in pattern_r2:
                ax.text(0.03, 0.04, f"{_compact(pattern_r2[row][comp])}", transform=ax.transAxes, fontsize=5.5,
                        bbox=dict(facecolor="white", edgecolor="none", alpha=0.7, pad=0.5))
        axes[i, 0].set_ylabel(row, fontsize=7)
    top.suptitle(r"$r^2\,C_{ijkl}(r)$ / max per row, $|x|, |y| \leq$" + f" {r_window:g} a"
                 + (" (numbers: R$^2$ of the pattern against the first row)" if pattern_r2 else ""), fontsize=8)
    ax = bottom.subplots(1, 1)
    if r is not None and rms is not None:
        for k, (name, values) in enumerate(rms.items()):
            label = name + (f": exponent {exponents[name]:.2f}" if exponents and name in exponents else "")
            ax.loglog(r, values, marker="o" if k == 0 else None, ms=3, lw=1.0 if k == 0 else 1.2,
                      ls="none" if k == 0 else "-", color=f"C{k}", label=label)
        ref = np.asarray(r, float)
        first = np.asarray(next(iter(rms.values())), float)
        if np.isfinite(first[0]):
            ax.loglog(ref, first[0] * (ref / ref[0]) ** -2.0, color="0.6", lw=0.7, ls=":", label=r"$r^{-2}$")
        ax.set_xlabel(r"$r / a$")
        ax.set_ylabel(r"rms over angle of $C_{ijkl}(r)$")
        if r_range is not None:
            ax.set_title(f"decay, {r_range[0]:g} a <= r <= {r_range[1]:.3g} a", fontsize=8)
        ax.legend(frameon=False, fontsize=6.5)
    if title:
        fig.suptitle(title)
    return fig
