"""Profiles along the directions of ``q``: measured points with error bars against theory lines.

:func:`plot_angular_profiles`
    The six components of a 2D measurement against the angle ``theta`` of ``q`` over the
    fitted band, one panel each, with the goodness of fit.
:func:`plot_qcuts`
    The paper's Fig. cuts: one component's map with the rings of the cuts, and ``C(theta)`` at
    each fixed ``|q| a``.
:func:`plot_planar_cuts`
    Planar cuts ``C(psi)``: one panel per component, one colour per cut plane, the
    measurement as points with error bars and the theory as lines of the same colour;
    ``psi`` is the angle in the plane from ``u`` towards ``v`` (the axes of a plane: :mod:`.slices`).

Components, panel order and labels: :mod:`.components`.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure

from .components import DEFAULT_COMPONENTS, _LABEL, PANEL_ORDER, _component, _components
from .maps import _draw_map
from .style import _PI_TICKS, FULL_WIDTH, _compact, _figure, _styled

__all__ = ["plot_angular_profiles", "plot_planar_cuts", "plot_qcuts"]


@_styled
def plot_angular_profiles(
    theta: np.ndarray | None = None,
    measured: Mapping[str, tuple[np.ndarray, np.ndarray]] | None = None,
    theory: tuple[np.ndarray, Mapping[str, np.ndarray]] | None = None,
    *,
    title: str | None = None,
    ylabel: str = r"$C(\theta) / \max C_{xxxx}$",
    r2: Mapping[str, float] | None = None,
    theory_label: str = "elasticity theory",
    r2_stderr: Mapping[str, float] | None = None,
    r2_null: Mapping[str, float] | None = None,
) -> Figure:
    """Six angular profiles: measured points with error bars and theory lines.

    ``measured`` maps component names to ``(mean, stderr)`` on ``theta``;
    ``theory`` is ``(theta_fine, {name: values})``; ``r2`` optional goodness of fit per
    component, printed in each panel, with its error ``r2_stderr`` and the null baseline
    ``r2_null`` (shuffled stresses) when given.
    """
    fig = _figure(FULL_WIDTH, 4.2)
    axes = fig.subplots(2, 3, sharex=True)
    for ax, name in zip(axes.flat, PANEL_ORDER):
        if theory is not None:
            t_fine, values = theory
            ax.plot(t_fine, values[name], color="C3", lw=1.2, label=theory_label, zorder=3)
        if measured is not None and theta is not None:
            mean, err = measured[name]
            ax.errorbar(theta, mean, yerr=err, fmt="o", ms=2.5, color="C0", elinewidth=0.8, capsize=1.5, label="data", zorder=2)
        ax.set_title(_LABEL[name])
        ax.axhline(0.0, color="0.7", lw=0.5, zorder=0)
        ax.set_xlim(0, 2 * np.pi)
        ax.set_xticks(*_PI_TICKS)
        if r2 is not None and name in r2:
            text = rf"$R^2 = {r2[name]:.3f}$"
            if r2_stderr is not None and np.isfinite(r2_stderr.get(name, np.nan)):
                text = rf"$R^2 = {r2[name]:.3f} \pm {r2_stderr[name]:.3f}$"
            if r2_null is not None and name in r2_null:
                text += "\n" + rf"null ${_compact(r2_null[name])}$"
            ax.text(0.97, 0.95, text, transform=ax.transAxes, ha="right", va="top", fontsize=6.5, linespacing=1.3,
                    bbox=dict(facecolor="white", edgecolor="none", alpha=0.7, pad=1.0))
    for ax in axes[1]:
        ax.set_xlabel(r"$\theta$")
    for ax in axes[:, 0]:
        ax.set_ylabel(ylabel)
    handles, labels = axes[0, 0].get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="outside lower center", ncols=len(handles), frameon=False)
    if title:
        fig.suptitle(title)
    return fig


@_styled
def plot_qcuts(
    theta: np.ndarray,
    cuts: Mapping[float, tuple[np.ndarray, np.ndarray]],
    *,
    component: str = "xyxy",
    theory: tuple[np.ndarray, np.ndarray] | None = None,
    map_data: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    qmax: float | None = None,
    title: str | None = None,
) -> Figure:
    """The paper's Fig. cuts: (a) the map with the rings, (b) C(theta) at fixed |q| a.

    ``cuts`` maps ``|q| a`` to ``(mean, stderr)`` on ``theta``; ``theory`` is
    ``(theta_fine, values)``; ``map_data`` is ``(qx_a, qy_a, C)``.
    """
    fig = _figure(FULL_WIDTH, 3.0)
    if map_data is not None:
        ax_map, ax = fig.subplots(1, 2, width_ratios=[1, 1.5])
        qx_a, qy_a, data = map_data
        window = np.ones(qx_a.shape, bool) if qmax is None else (np.abs(qx_a) <= qmax) & (np.abs(qy_a) <= qmax)
        vmax = np.nanmax(data[window])
        im = _draw_map(ax_map, qx_a, qy_a, data / vmax, cmap="magma", vmin=0, vmax=1)
        t = np.linspace(0, 2 * np.pi, 200)
        for k, r in enumerate(cuts):
            ax_map.plot(r * np.cos(t), r * np.sin(t), color=f"C{k}", lw=1.0, ls="--")
        if qmax is not None:
            ax_map.set_xlim(-qmax, qmax)
            ax_map.set_ylim(-qmax, qmax)
        ax_map.set_xlabel(r"$q_x a$")
        ax_map.set_ylabel(r"$q_y a$")
        ax_map.set_title(rf"(a) $C_{{{component}}} / \max$")
        fig.colorbar(im, ax=ax_map, shrink=0.8)
    else:
        ax = fig.subplots(1, 1)
    for k, (r, (mean, err)) in enumerate(cuts.items()):
        ax.plot(theta, mean, color=f"C{k}", lw=1.0, marker="o", ms=2, label=rf"$|q|a = {r:g}$")
        ax.fill_between(theta, mean - err, mean + err, color=f"C{k}", alpha=0.25, lw=0)
    if theory is not None:
        ax.plot(theory[0], theory[1], "k--", lw=1.2, label="theory")
    ax.set_xlim(0, 2 * np.pi)
    ax.set_xticks(*_PI_TICKS)
    ax.set_xlabel(r"$\theta$")
    ax.set_ylabel(rf"$C_{{{component}}}(\theta)$ / max")
    ax.set_title("(b) cuts at fixed $|q|a$")
    ax.legend(frameon=False, ncols=2)
    if title:
        fig.suptitle(title)
    return fig


@_styled
def plot_planar_cuts(
    psi: np.ndarray,
    cuts: Mapping[str, Mapping[str, np.ndarray]],
    theory_cuts: Mapping[str, Mapping[str, np.ndarray]] | None = None,
    *,
    stderr: Mapping[str, Mapping[str, np.ndarray]] | None = None,
    components: Sequence[str] = DEFAULT_COMPONENTS,
    theory_psi: np.ndarray | None = None,
    ylabel: str = r"$C(\psi)$",
    title: str | None = None,
) -> Figure:
    """Profiles ``C(psi)`` along planar cuts: points with error bars, theory lines (module docstring).

    Parameters
    ----------
    psi : (n_theta,) array
        Angle in the plane (from ``u`` towards ``v``, :func:`~stresscorr.correlation.profiles.plane_axes`).
    cuts : mapping cut name -> (mapping component -> (n_theta,) array)
        E.g. ``{"(001)": profile.values, "(110)": ...}``; one colour per cut.
    theory_cuts : same structure, optional
        Drawn as lines, on ``theory_psi`` when given (a finer grid), else on ``psi``.
    stderr : same structure as ``cuts``, optional
        Error bars.
    components : sequence of str
        One panel each (three per row).
    """
    psi = np.asarray(psi, float)
    names = _components(components)
    if not cuts:
        raise ValueError("cuts must hold at least one cut")
    t_psi = psi if theory_psi is None else np.asarray(theory_psi, float)
    n_cols = min(3, len(names))
    n_rows = -(-len(names) // n_cols)
    fig = _figure(FULL_WIDTH, 1.9 * n_rows + 0.6 + (0.2 if title else 0.0))
    axes = np.atleast_2d(fig.subplots(n_rows, n_cols, sharex=True, squeeze=False))
    for ax, name in zip(axes.flat, names):
        for k, (cut, comps) in enumerate(cuts.items()):
            colour = f"C{k % 10}"
            y = _component(comps, name, psi.shape)
            err = None if stderr is None or cut not in stderr else _component(stderr[cut], name, psi.shape)
            ax.errorbar(psi, y, yerr=err, fmt="o", ms=2.5, color=colour, elinewidth=0.8, capsize=1.5, zorder=3)
            if theory_cuts is not None and cut in theory_cuts:
                ax.plot(t_psi, _component(theory_cuts[cut], name, t_psi.shape), color=colour, lw=1.1, alpha=0.85,
                        zorder=2)
        ax.axhline(0.0, color="0.7", lw=0.5, zorder=0)
        ax.set_title(_LABEL[name])
        ax.set_xlim(0, 2 * np.pi)
        ax.set_xticks(*_PI_TICKS)
        ax.yaxis.get_major_formatter().set_powerlimits((-2, 3))
    for ax in axes.flat[len(names):]:
        ax.set_visible(False)
    for j in range(n_cols):
        col = [axes[i, j] for i in range(n_rows) if i * n_cols + j < len(names)]
        col[-1].set_xlabel(r"$\psi$ (angle in the cut plane)")
        col[-1].xaxis.set_tick_params(labelbottom=True)
    for ax in axes[:, 0]:
        ax.set_ylabel(ylabel)
    from matplotlib.lines import Line2D

    has_theory = theory_cuts is not None
    handles = [Line2D([], [], color=f"C{k % 10}", marker="o", ms=3, lw=1.1 if has_theory and cut in theory_cuts else 0)
               for k, cut in enumerate(cuts)]
    legend_labels = [f"cut {cut}" for cut in cuts]
    caption = "points: measured" + (r" ($\pm$ s.e.)" if stderr is not None else "") + ("; lines: theory" if has_theory else "")
    handles.append(Line2D([], [], lw=0))
    legend_labels.append(caption)
    fig.legend(handles, legend_labels, loc="outside lower center", ncols=len(handles), frameon=False)
    if title:
        fig.suptitle(title)
    return fig
