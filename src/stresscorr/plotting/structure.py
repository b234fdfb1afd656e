"""The structure of the samples: the pair distribution ``g(r~)`` and snapshots of the particles.

``r~ = r / r_nn``, the distance in units of the nearest-neighbour distance. A snapshot draws the
particles as discs to scale when their radii are known (the large discs of a bidisperse packing
in a second colour), as points otherwise.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np
from matplotlib.figure import Figure

from .style import FULL_WIDTH, _figure, _styled

__all__ = ["plot_pair_distribution", "plot_pair_distributions"]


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
