"""Maps over the q plane of a 2D measurement: the six panels ``C_ijkl(q_x a, q_y a)``.

:func:`plot_correlation_maps` draws the six components in the paper's panel order on one colour
scale (:mod:`.components`). A map is drawn on the grid it comes from (:func:`_draw_map`): an
image, one pixel per mode, for an orthogonal grid (``q_x`` constant along axis 1, ``q_y`` along
axis 0); a quadrilateral mesh at the grid's own wavevectors for the sheared grid of a tilted
cell. The image helpers (:func:`_as_image`, :func:`_extent`: rows follow the vertical
coordinate, columns the horizontal one, pixels centred on the grid points) also draw the map of
the q-cuts figure and the real-space panels.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure

from .components import _LABEL, PANEL_ORDER, SIGNED
from .style import FULL_WIDTH, _figure, _styled

__all__ = ["plot_correlation_maps"]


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
