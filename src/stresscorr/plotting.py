"""Figures in the style of the paper's panels.

All functions build a :class:`matplotlib.figure.Figure` without pyplot (no global state,
no display needed) and return it; :func:`save_figure` writes PNG and PDF.

Colour conventions: maps are normalised by the maximum of ``C_xxxx`` (as in the paper);
the non-negative diagonal components (xxxx, yyyy, xyxy) use a sequential map from 0, the
components that can change sign (xxyy, xxxy, yyxy) a diverging map centred on 0; all six
share one limit so the panels can be compared by eye.
"""

from __future__ import annotations

import os

from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure

__all__ = [
    "PANEL_ORDER",
    "plot_amplitude_shells",
    "plot_angular_profiles",
    "plot_convergence",
    "plot_correlation_maps",
    "plot_pair_distribution",
    "plot_pair_distributions",
    "plot_qcuts",
    "plot_real_space",
    "plot_theory",
    "save_figure",
]

#: The paper's panel order (two rows of three).
PANEL_ORDER: tuple[str, ...] = ("xxxx", "xxyy", "xxxy", "yyyy", "yyxy", "xyxy")
SIGNED = frozenset({"xxyy", "xxxy", "yyxy"})
_LABEL = {name: rf"$C_{{{name}}}$" for name in PANEL_ORDER}

# Width of a two-column figure in inches (APS: 7.0 in); fonts readable at that size.
FULL_WIDTH = 7.0
_RC = {"font.size": 8, "axes.labelsize": 8, "axes.titlesize": 9, "legend.fontsize": 7}


def _figure(width: float, height: float) -> Figure:
    return Figure(figsize=(width, height), layout="constrained")


def _styled(function):
    """Run a plotting function under the package's font sizes (rcParams are read when the
    artists are created, so the context must cover the whole function)."""
    import functools

    @functools.wraps(function)
    def wrapper(*args, **kwargs):
        import matplotlib as mpl

        with mpl.rc_context(_RC):
            return function(*args, **kwargs)

    return wrapper


def save_figure(fig: Figure, path_stem: str | Path, *, formats: Sequence[str] = ("png", "pdf"), dpi: int = 200) -> list[Path]:
    """Write ``fig`` as ``path_stem.png`` and ``path_stem.pdf``; return the paths."""
    stem = Path(path_stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    out = []
    for fmt in formats:
        path = stem.with_suffix("." + fmt)
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")  # unique: never shared between processes
        try:
            fig.savefig(tmp, dpi=dpi, format=fmt)
            tmp.replace(path)
        finally:
            tmp.unlink(missing_ok=True)
        out.append(path)
    return out


@_styled
def plot_correlation_maps(
    qx_a: np.ndarray,
    qy_a: np.ndarray,
    maps: Mapping[str, np.ndarray],
    *,
    title: str | None = None,
    qmax: float | None = None,
    scale: float | None = None,
    circles: Sequence[float] = (),
    xlabel: str = r"$q_x a$",
    ylabel: str = r"$q_y a$",
    figure=None,
) -> Figure:
    """Six 2D maps ``C_ijkl(q_x a, q_y a)`` in the paper's panel order.

    Parameters
    ----------
    qx_a, qy_a : ndarray
        Dimensionless wavevectors ``q a`` on a regular grid (any axis order).
    maps : mapping of component name to array of the same shape
    qmax : float, optional
        Half-width of the plotted window in ``q a``.
    scale : float, optional
        Every map is divided by it (default: ``max C_xxxx`` in the window). Pass the
        maximum of a fitted theory for noisy data, so that noise does not set the scale.
    circles : sequence of float
        Radii ``|q| a`` to outline (e.g. the band or the q-cuts).
    figure : Figure or SubFigure, optional
        Draw into it instead of a new figure.
    """
    qx_a = np.asarray(qx_a)
    qy_a = np.asarray(qy_a)
    window = np.ones(qx_a.shape, dtype=bool)
    if qmax is not None:
        window = (np.abs(qx_a) <= qmax) & (np.abs(qy_a) <= qmax)
    if scale is None:
        scale = float(np.nanmax(np.asarray(maps["xxxx"])[window]))
    if not np.isfinite(scale) or scale <= 0:
        scale = 1.0
    fig = figure if figure is not None else _figure(FULL_WIDTH, 4.6)
    axes = fig.subplots(2, 4, width_ratios=[1, 1, 1, 0.06])
    images = {}
    panels = axes[:, :3]
    for ax, name in zip(panels.flat, PANEL_ORDER):
        data = np.asarray(maps[name]) / scale
        kwargs = dict(cmap="RdBu_r", vmin=-1.0, vmax=1.0) if name in SIGNED else dict(cmap="magma", vmin=0.0, vmax=1.0)
        images[name] = _draw_map(ax, qx_a, qy_a, data, **kwargs)
        ax.set_title(_LABEL[name])
        t = np.linspace(0, 2 * np.pi, 200)
        for r in circles:
            ax.plot(r * np.cos(t), r * np.sin(t), color="k" if name in SIGNED else "w", lw=0.6, ls="--")
        if qmax is not None:
            ax.set_xlim(-qmax, qmax)
            ax.set_ylim(-qmax, qmax)
        ax.set_aspect("equal")
    for ax in panels[0]:
        ax.set_xticklabels([])
    for ax in panels[:, 1:].flat:
        ax.set_yticklabels([])
    for ax in panels[1]:
        ax.set_xlabel(xlabel)
    for ax in panels[:, 0]:
        ax.set_ylabel(ylabel)
    fig.colorbar(images["xxxx"], cax=axes[0, 3], label="xxxx, yyyy, xyxy")
    fig.colorbar(images["xxyy"], cax=axes[1, 3], label="xxyy, xxxy, yyxy")
    if title:
        fig.suptitle(title)
    return fig


def _extent(qx: np.ndarray, qy: np.ndarray) -> tuple[float, float, float, float]:
    xs = np.unique(qx)
    ys = np.unique(qy)
    dx = xs[1] - xs[0] if xs.size > 1 else 1.0
    dy = ys[1] - ys[0] if ys.size > 1 else 1.0
    return (xs[0] - dx / 2, xs[-1] + dx / 2, ys[0] - dy / 2, ys[-1] + dy / 2)


def _separable(qx: np.ndarray, qy: np.ndarray) -> bool:
    """True for an orthogonal grid (q_x constant along axis 1, q_y along axis 0)."""
    qx, qy = np.asarray(qx), np.asarray(qy)
    return qx.ndim == 2 and bool(np.all(qx == qx[:, :1]) and np.all(qy == qy[:1, :]))


def _draw_map(ax, qx: np.ndarray, qy: np.ndarray, data: np.ndarray, **kwargs):
    """A map on the q grid: an image for an orthogonal grid, a quadrilateral mesh for the
    sheared grid of a tilted cell (q = 2 pi H^-T n is not separable there)."""
    if _separable(qx, qy):
        return ax.imshow(_as_image(qx, qy, data), origin="lower", extent=_extent(qx, qy), interpolation="nearest", **kwargs)
    ax.set_aspect("equal")
    return ax.pcolormesh(qx, qy, np.asarray(data), shading="nearest", **kwargs)


def _as_image(qx: np.ndarray, qy: np.ndarray, data: np.ndarray) -> np.ndarray:
    """Arrange ``data`` so that rows follow q_y and columns q_x (imshow's layout)."""
    xs = np.unique(qx)
    ys = np.unique(qy)
    image = np.full((ys.size, xs.size), np.nan)
    ix = np.searchsorted(xs, qx.ravel())
    iy = np.searchsorted(ys, qy.ravel())
    image[iy, ix] = data.ravel()
    return image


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
        ax.set_xticks(np.linspace(0, 2 * np.pi, 5), ["0", r"$\pi/2$", r"$\pi$", r"$3\pi/2$", r"$2\pi$"])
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
    ax.set_xticks(np.linspace(0, 2 * np.pi, 5), ["0", r"$\pi/2$", r"$\pi$", r"$3\pi/2$", r"$2\pi$"])
    ax.set_xlabel(r"$\theta$")
    ax.set_ylabel(rf"$C_{{{component}}}(\theta)$ / max")
    ax.set_title("(b) cuts at fixed $|q|a$")
    ax.legend(frameon=False, ncols=2)
    if title:
        fig.suptitle(title)
    return fig


@_styled
def plot_pair_distribution(
    r: np.ndarray,
    g: np.ndarray,
    *,
    positions: np.ndarray | None = None,
    radii: np.ndarray | None = None,
    title: str | None = None,
    snapshot_size: float | None = None,
) -> Figure:
    """g(r~) against r~ = r / nearest-neighbour distance, with a snapshot of the structure."""
    from matplotlib.collections import EllipseCollection

    fig = _figure(FULL_WIDTH, 2.8)
    if positions is not None:
        ax, ax_snap = fig.subplots(1, 2, width_ratios=[1.6, 1])
    else:
        ax = fig.subplots(1, 1)
        ax_snap = None
    ax.plot(r, g, color="C0", lw=1.0)
    ax.axhline(1.0, color="0.6", lw=0.6, ls=":")
    ax.set_xlabel(r"$\tilde r = r / r_{nn}$")
    ax.set_ylabel(r"$g(\tilde r)$")
    ax.set_xlim(0, float(np.max(r)))
    ax.set_ylim(bottom=0)
    if ax_snap is not None:
        pos = np.asarray(positions)
        lo = pos.min(axis=0)
        if snapshot_size is not None:
            sel = np.all(pos - lo <= snapshot_size, axis=1)
        else:
            sel = np.ones(len(pos), bool)
        p = pos[sel]
        if radii is not None:
            d = 2 * np.asarray(radii)[sel]
            coll = EllipseCollection(d, d, np.zeros_like(d), units="x", offsets=p, offset_transform=ax_snap.transData, facecolors="C0", edgecolors="k", linewidths=0.2, alpha=0.8)
            ax_snap.add_collection(coll)
        else:
            ax_snap.plot(p[:, 0], p[:, 1], ".", ms=1)
        pad = float(np.max(radii)) if radii is not None else 0.02 * float(np.ptp(p[:, 0]) or 1.0)
        ax_snap.set_xlim(p[:, 0].min() - pad, p[:, 0].max() + pad)
        ax_snap.set_ylim(p[:, 1].min() - pad, p[:, 1].max() + pad)
        ax_snap.set_aspect("equal")
        ax_snap.set_xticks([])
        ax_snap.set_yticks([])
        ax_snap.set_title("snapshot")
    if title:
        fig.suptitle(title)
    return fig


@_styled
def plot_pair_distributions(
    panels: Mapping[str, Any],
    *,
    snapshot_size: float = 14.0,
    title: str | None = None,
) -> Figure:
    """The paper's g(r) figure: one column per system (e.g. TLS, SLS, AE, TLE), g(r~) on top and
    a ``snapshot_size`` x ``snapshot_size`` corner of its structure below (discs to scale; the
    large discs of a bidisperse packing in a second colour).

    ``panels`` maps a label to anything with ``gr_r``, ``gr_g`` and ``snapshot`` (``positions``,
    optional ``radii``): an :class:`~stresscorr.analysis.AnalysisResult`.
    """
    from matplotlib.collections import EllipseCollection

    labels = list(panels)
    if not labels:
        raise ValueError("plot_pair_distributions needs at least one panel")
    n = len(labels)
    fig = _figure(FULL_WIDTH, FULL_WIDTH / max(n, 2) * 1.9 + 0.5)  # a g(r) panel over a square snapshot
    axes = fig.subplots(2, n, squeeze=False, height_ratios=[1, 1])
    for k, label in enumerate(labels):
        res = panels[label]
        ax, ax_snap = axes[0, k], axes[1, k]
        ax.plot(res.gr_r, res.gr_g, color="C0", lw=0.9)
        ax.axhline(1.0, color="0.6", lw=0.6, ls=":")
        ax.set_xlim(0, float(np.max(res.gr_r)))
        ax.set_ylim(bottom=0)
        ax.set_title(label)
        ax.set_xlabel(r"$\tilde r$")
        if k == 0:
            ax.set_ylabel(r"$g(\tilde r)$")
        snap = res.snapshot
        pos = np.asarray(snap["positions"])
        centre = 0.5 * (pos.min(axis=0) + pos.max(axis=0))
        sel = np.all(np.abs(pos - centre) <= 0.5 * snapshot_size, axis=1)
        p = pos[sel]
        if snap.get("radii") is not None:
            d = 2 * np.asarray(snap["radii"])[sel]
            colours = np.where(d > 1.2 * np.median(d), "C1", "C0")
            ax_snap.add_collection(EllipseCollection(
                d, d, np.zeros_like(d), units="x", offsets=p, offset_transform=ax_snap.transData,
                facecolors=colours, edgecolors="k", linewidths=0.2))
        else:
            ax_snap.plot(p[:, 0], p[:, 1], ".", ms=2)
        ax_snap.set_xlim(centre[0] - 0.5 * snapshot_size, centre[0] + 0.5 * snapshot_size)
        ax_snap.set_ylim(centre[1] - 0.5 * snapshot_size, centre[1] + 0.5 * snapshot_size)
        ax_snap.set_aspect("equal")
        ax_snap.set_xticks([])
        ax_snap.set_yticks([])
    if title:
        fig.suptitle(title)
    return fig


@_styled
def plot_theory(tensor, *, g: float = 1.0, qmax: float = 1.0, n_grid: int = 101, title: str | None = None) -> Figure:
    """The six predicted angular profiles (top) and the six 2D maps (bottom)."""
    from .theory import angular_profiles, stress_correlations
    from .theory.notation import COMPONENTS

    theta = np.linspace(0, 2 * np.pi, 361)
    profiles = angular_profiles(tensor, theta, g=g)
    q = np.linspace(-qmax, qmax, n_grid)
    qx, qy = np.meshgrid(q, q, indexing="xy")
    C = stress_correlations(tensor, qx, qy, g=g)
    peak = profiles["xxxx"].max()
    fig = _figure(FULL_WIDTH, 6.4)
    sub_top, sub_bottom = fig.subfigures(2, 1, height_ratios=[1, 1.15])
    ax_p = sub_top.subplots(2, 3, sharex=True, sharey=True)
    for ax, name in zip(ax_p.flat, PANEL_ORDER):
        ax.plot(theta, profiles[name] / peak, color="C3", lw=1.2)
        ax.axhline(0, color="0.7", lw=0.5)
        ax.set_title(_LABEL[name])
        ax.set_xlim(0, 2 * np.pi)
        ax.set_xticks(np.linspace(0, 2 * np.pi, 5), ["0", r"$\pi/2$", r"$\pi$", r"$3\pi/2$", r"$2\pi$"])
    for ax in ax_p[1]:
        ax.set_xlabel(r"$\theta$")
    for ax in ax_p[:, 0]:
        ax.set_ylabel(r"$C / \max C_{xxxx}$")
    maps = {name: np.where((qx == 0) & (qy == 0), np.nan, C[..., i, j]) for name, (i, j) in COMPONENTS.items()}
    plot_correlation_maps(qx, qy, maps, scale=peak, xlabel=r"$q_x$", ylabel=r"$q_y$", figure=sub_bottom)
    if title:
        fig.suptitle(title)
    return fig


@_styled
def plot_convergence(
    traces: Sequence[Mapping],
    *,
    tolerances: Mapping[str, float] | None = None,
    labels: Sequence[str] | None = None,
    title: str | None = None,
) -> Figure:
    """Convergence of each sample: (a) relative rms stress change between checkpoints, (b)
    kinetic energy per particle, against the step counted from the start of the relaxation.

    ``traces`` are the samples' ``metadata["convergence"]``
    (:func:`stresscorr.samples.convergence.read_trace`): per stage (``relax``, ``nve``) the
    ``steps`` used and the ``checkpoints``. The NVE stage starts where the relaxation stopped
    (its change is that of the running time average when the stress is averaged); a dotted
    vertical line marks each sample's switch. ``tolerances`` (``relax_stress_tolerance``,
    ``average_tolerance``, ``relax_kinetic_tolerance``) are drawn as dashed horizontal lines.
    """
    fig = _figure(FULL_WIDTH, 2.7)
    ax_s, ax_k = fig.subplots(1, 2)
    tolerances = dict(tolerances or {})
    for k, trace in enumerate(traces):
        color = f"C{k % 10}"
        offset = 0
        label = labels[k] if labels is not None else f"sample {k}"
        for stage, marker in (("relax", "o"), ("nve", "s")):
            if stage not in trace:
                continue
            cp = trace[stage]["checkpoints"]
            step = offset + np.asarray(cp["step"], float)
            change = np.asarray(cp["stress_change"], float)
            ke = np.asarray(cp["ke"], float)
            keep = np.isfinite(change) & (change > 0)
            ax_s.plot(step[keep], change[keep], marker=marker, ms=2.2, lw=0.8, color=color,
                      ls="-" if stage == "relax" else "--", label=label if stage == "relax" or "relax" not in trace else None)
            pos = ke > 0
            ax_k.plot(step[pos], ke[pos], marker=marker, ms=2.2, lw=0.8, color=color,
                      ls="-" if stage == "relax" else "--")
            if stage == "relax":
                offset += int(trace[stage]["steps"])
                for ax in (ax_s, ax_k):
                    ax.axvline(offset, color=color, lw=0.5, ls=":")
    for key, text in (("relax_stress_tolerance", "relaxation tolerance"), ("average_tolerance", "average tolerance")):
        if tolerances.get(key):
            ax_s.axhline(tolerances[key], color="0.4", lw=0.7, ls=(0, (4, 2)) if key.startswith("relax") else (0, (1, 1.5)))
            left = key.startswith("relax")  # the relaxation's on the left, the average's on the right
            ax_s.annotate(text, (0.01 if left else 0.99, tolerances[key]), xycoords=("axes fraction", "data"),
                          ha="left" if left else "right", va="top" if left else "bottom", fontsize=6, color="0.3")
    if tolerances.get("relax_kinetic_tolerance"):
        ax_k.axhline(tolerances["relax_kinetic_tolerance"], color="0.4", lw=0.7, ls=(0, (4, 2)))
    for ax in (ax_s, ax_k):
        ax.set_yscale("log")
        ax.set_xlabel("step (relaxation, then NVE: dashed)")
    ax_s.set_ylabel(r"rms $\Delta\sigma$ / rms $\delta\sigma$ between checkpoints")
    ax_k.set_ylabel("kinetic energy per particle")
    ax_s.set_title("(a) stress change")
    ax_k.set_title("(b) kinetic energy")
    if 0 < len(traces) <= 10:
        ax_s.legend(frameon=False, ncols=2)
    if title:
        fig.suptitle(title)
    return fig


def _compact(value: float) -> str:
    """A number for a panel label: 3 decimals near 1, fewer for large magnitudes."""
    if not np.isfinite(value):
        return "n/a"
    return f"{value:.3f}" if abs(value) < 10 else f"{value:.3g}"


@_styled
def plot_amplitude_shells(
    low: np.ndarray,
    high: np.ndarray,
    amplitude: np.ndarray,
    stderr: np.ndarray,
    *,
    band: tuple[float, float] | None = None,
    crossover: float | None = None,
    crossover_stderr: float | None = None,
    model_label: str = "",
    title: str | None = None,
) -> Figure:
    """Fitted amplitude (relative to the band's) per ``|q| a`` shell, with errors.

    Flat at 1 for an elastic solid (both ensembles are homogeneous of degree 0 in ``q``);
    a screened solid falls off below a crossover ``q_c`` (drawn when there is one).
    """
    fig = _figure(FULL_WIDTH * 0.62, 2.8)
    ax = fig.subplots(1, 1)
    low, high = np.asarray(low, float), np.asarray(high, float)
    centres = 0.5 * (low + high)
    if band is not None:
        ax.axvspan(band[0], band[1], color="0.92", lw=0, zorder=0, label="fitted band")
    ax.axhline(1.0, color="0.5", lw=0.7, ls=":", zorder=1)
    if centres.size:
        ax.errorbar(centres, amplitude, yerr=stderr, xerr=0.5 * (high - low), fmt="o", ms=3, color="C0",
                    elinewidth=0.8, capsize=1.5, label="shell amplitude / band amplitude", zorder=3)
        amp = np.asarray(amplitude, float)
        top = float(np.nanmax(amp + np.asarray(stderr)))
        positive = amp[amp > 0]
        if top > 3.0 and positive.size and np.all(amp > 0):
            # An amplitude far from the band's (a background at low q, a fall-off): log scale,
            # so that no shell is off the plot.
            ax.set_yscale("log")
            ax.set_ylim(0.7 * float(positive.min()), 1.5 * top)
        else:
            ax.set_ylim(min(0.0, 1.1 * float(np.nanmin(amp))), max(1.3, 1.1 * top))
        ax.set_xlim(0, float(high.max()))
    else:
        ax.text(0.5, 0.5, "no shell with enough modes", transform=ax.transAxes, ha="center")
    if crossover is not None:
        q = np.linspace(max(1e-3, 0.01 * float(high.max())), float(high.max()), 200)
        ax.axvline(crossover, color="C3", lw=0.8, ls="--",
                   label=rf"crossover $q_c a = {crossover:.2f}" + (rf" \pm {crossover_stderr:.2f}$" if crossover_stderr else "$"))
        ax.plot(q, q**2 / (q**2 + crossover**2), color="C3", lw=0.8, alpha=0.6)
    ax.set_xlabel(r"$|q| a$")
    ax.set_ylabel("amplitude (band fit = 1)")
    ax.set_title(f"amplitude per |q| shell{': ' + model_label if model_label else ''}")
    ax.legend(frameon=True, framealpha=0.8, edgecolor="none", loc="best")
    if title:
        fig.suptitle(title)
    return fig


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
