r"""Maps on the sphere of directions of a 3D measurement (:func:`plot_sphere_maps`).

A spherical profile ``C(theta, phi)`` (the modes of a shell binned by polar angle
``theta`` from ``+q_z`` and azimuth ``phi`` from ``+q_x`` towards ``+q_y``) in an
equal-area Mollweide (or Hammer) projection: latitude ``pi/2 - theta`` (north pole =
``+q_z``), longitude ``phi - pi`` (so ``phi = 0``, ``+q_x``, is the left and right edge,
``phi = pi``, ``-q_x``, the centre line). The bins are drawn as quadrilaterals on their
edges (no interpolation); the tick labels give ``theta`` and ``phi``. One column per
component; the measurement on top, the theory below.

Components and colour scales: :mod:`.components`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure

from .components import (DEFAULT_COMPONENTS, _LABEL, _colorbar, _colour_kwargs, _component, _components, _limits,
                         _row_labels, _signed)
from .style import FULL_WIDTH, _figure, _styled

__all__ = ["plot_sphere_maps"]


def _edges(centres: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Bin edges of (sorted) centres: the midpoints, the ends extrapolated and clipped to ``[lo, hi]``."""
    c = np.asarray(centres, float)
    if c.ndim != 1 or c.size < 1 or not np.all(np.isfinite(c)):
        raise ValueError(f"bin centres must be a finite 1D array, got shape {np.shape(centres)}")
    if c.size == 1:
        return np.array([lo, hi])
    if np.any(np.diff(c) <= 0):
        raise ValueError("bin centres must increase")
    mid = 0.5 * (c[1:] + c[:-1])
    return np.clip(np.concatenate([[c[0] - (mid[0] - c[0])], mid, [c[-1] + (c[-1] - mid[-1])]]), lo, hi)


@_styled
def plot_sphere_maps(
    theta: np.ndarray,
    phi: np.ndarray,
    values: Mapping[str, np.ndarray],
    theory: Mapping[str, np.ndarray] | None = None,
    *,
    components: Sequence[str] = DEFAULT_COMPONENTS,
    projection: str = "mollweide",
    labels: Sequence[str] = ("measured", "theory"),
    title: str | None = None,
    theta_edges: np.ndarray | None = None,
) -> Figure:
    """Maps of ``C(theta, phi)`` on the sphere, equal-area projection (module docstring).

    Parameters
    ----------
    theta : (n_polar,) array
        Polar bin centres in ``[0, pi]`` (from ``+q_z``): ``SphericalProfile.theta``.
    phi : (n_azimuth,) array
        Azimuthal bin centres in ``[0, 2 pi)`` (from ``+q_x`` towards ``+q_y``).
    values, theory : mapping name -> (n_polar, n_azimuth) array
        ``SphericalProfile.values`` and the theory on the same bins (optional, the lower row).
        NaN (an empty bin) is blank.
    components : sequence of str
        One column each.
    projection : {"mollweide", "hammer"}
    labels : (str, str)
        Names of the two rows.
    theta_edges : (n_polar + 1,) array, optional
        The polar bin edges (default: midpoints of the centres), e.g. of equal-solid-angle bins.
    """
    if projection not in ("mollweide", "hammer"):
        raise ValueError(f"projection must be 'mollweide' or 'hammer', got {projection!r}")
    theta = np.asarray(theta, float)
    phi = np.asarray(phi, float)
    shape = (theta.size, phi.size)
    names = _components(components)
    lat_edges = np.pi / 2 - (_edges(theta, 0.0, np.pi) if theta_edges is None else np.asarray(theta_edges, float))  # decreasing with theta: north pole = +q_z
    lon_edges = _edges(phi, 0.0, 2 * np.pi) - np.pi
    LON, LAT = np.meshgrid(lon_edges, lat_edges)  # (n_polar + 1, n_azimuth + 1): rows theta, columns phi
    rows = {"measured": values} if theory is None else {"measured": values, "theory": theory}
    data = {kind: {n: _component(src, n, shape) for n in names} for kind, src in rows.items()}
    ref_arrays = {n: [data["theory" if theory is not None else "measured"][n]] for n in names}
    limits = _limits(names, ref_arrays)
    signed = _signed(names, ref_arrays, limits)
    row_label = dict(zip(rows, _row_labels(labels, len(rows))))

    n_cols = len(names)
    width = min(FULL_WIDTH, 1.75 * n_cols + 0.6) if n_cols <= 4 else min(1.55 * n_cols + 0.4, 12.0)
    panel = (width - 0.4) / n_cols
    fig = _figure(width, len(rows) * panel * 0.62 + 0.75 + (0.2 if title else 0.0))
    axes = np.empty((len(rows), n_cols), dtype=object)
    for r in range(len(rows)):
        for j in range(n_cols):
            axes[r, j] = fig.add_subplot(len(rows), n_cols, r * n_cols + j + 1, projection=projection)
    mappables = {}
    lon_ticks = np.radians([-90, 0, 90])
    lat_ticks = np.radians([-60, -30, 0, 30, 60])
    for r, kind in enumerate(rows):
        for j, name in enumerate(names):
            ax = axes[r, j]
            mappables[name] = ax.pcolormesh(LON, LAT, np.ma.masked_invalid(data[kind][name]), shading="flat",
                                            rasterized=True, **_colour_kwargs(signed[name], limits[name]))
            ax.set_xticks(lon_ticks)
            ax.set_yticks(lat_ticks)
            ax.grid(True, color="0.6", lw=0.3, alpha=0.7)
            ax.set_xticklabels([r"$\frac{\pi}{2}$", r"$\pi$", r"$\frac{3\pi}{2}$"], fontsize=6, color="0.3")
            if j == 0:
                ax.set_yticklabels(["150°", "120°", "90°", "60°", "30°"], fontsize=5)
                ax.set_ylabel(row_label[kind] + "\n" + r"$\theta$", fontsize=7,
                              fontweight="bold" if kind == "measured" else "normal")
            else:
                ax.set_yticklabels([])
            if r == 0:
                ax.set_title(_LABEL[name], pad=4)
    for j, name in enumerate(names):
        _colorbar(fig, mappables[name], list(axes[:, j]))
    fig.suptitle(title if title else (
        rf"$C(\theta, \phi)$, {projection.capitalize()} projection: north pole $+q_z$, "
        r"$\phi = 0$ ($+q_x$) at the edges, $\phi = \pi$ at the centre"))
    return fig
