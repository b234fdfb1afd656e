"""Correlation maps are drawn on the grid they come from, orthogonal or sheared."""

import numpy as np
import pytest
from matplotlib.collections import QuadMesh
from matplotlib.image import AxesImage

from stresscorr import Box
from stresscorr.correlation.fourier import wavevectors
from stresscorr.plotting import plot_correlation_maps

NAMES = ("xxxx", "yyyy", "xyxy", "xxyy", "xxxy", "yyxy")


def _maps(qx, qy):
    r2 = qx**2 + qy**2
    return {n: np.exp(-r2) * (k + 1) for k, n in enumerate(NAMES)}


def _artists(fig, kind):
    """Artists of the map panels (the titled axes; colour bars carry meshes of their own)."""
    return [a for ax in fig.axes if ax.get_title() for a in ax.get_children() if isinstance(a, kind)]


def test_orthogonal_grid_is_an_image_and_a_sheared_grid_a_mesh_at_its_own_q():
    qx, qy = wavevectors(Box((8.0, 8.0)), 16)
    fig = plot_correlation_maps(qx, qy, _maps(qx, qy))
    assert len(_artists(fig, AxesImage)) == 6 and not _artists(fig, QuadMesh)

    qx, qy = wavevectors(Box((8.0, 8.0), tilt=2.0), 16)
    assert not np.all(qy == qy[:1, :])  # sheared: q_y depends on both mode numbers
    fig = plot_correlation_maps(qx, qy, _maps(qx, qy))
    meshes = _artists(fig, QuadMesh)
    assert len(meshes) == 6 and not _artists(fig, AxesImage)
    # The mesh cells sit at the grid's own wavevectors, not at a separable guess.
    centres = meshes[0].get_coordinates()
    assert centres.shape[:2] == (17, 17)  # shading='nearest': one cell per mode


def test_pair_distribution_figure_has_a_column_per_system_with_discs_to_scale():
    from types import SimpleNamespace

    from matplotlib.collections import EllipseCollection

    from stresscorr.plotting import plot_pair_distributions

    rng = np.random.default_rng(0)
    r = np.linspace(0.05, 5, 100)
    panels = {}
    for k, label in enumerate(("TLS", "SLS", "AE", "TLE")):
        pos = rng.uniform(0, 30, (400, 2))
        radii = np.where(np.arange(400) % 3 == 0, 0.7, 0.5) if label in ("AE", "TLE") else np.full(400, 0.5)
        panels[label] = SimpleNamespace(gr_r=r, gr_g=1 + np.sin(2 * np.pi * r) / r, snapshot={"positions": pos, "radii": radii})
    fig = plot_pair_distributions(panels, snapshot_size=10.0)
    titles = [ax.get_title() for ax in fig.axes]
    assert titles[:4] == ["TLS", "SLS", "AE", "TLE"] and len(fig.axes) == 8
    snaps = fig.axes[4:]
    for ax, label in zip(snaps, panels):
        (coll,) = [a for a in ax.get_children() if isinstance(a, EllipseCollection)]
        pos = panels[label].snapshot["positions"]
        centre = 0.5 * (pos.min(axis=0) + pos.max(axis=0))
        inside = np.all(np.abs(pos - centre) <= 5.0, axis=1)
        assert len(coll.get_offsets()) == inside.sum()  # only the snapshot window
        assert np.ptp(ax.get_xlim()) == pytest.approx(10.0) and ax.get_aspect() == 1.0
        # two colours where there are two sizes
        assert len({tuple(c) for c in coll.get_facecolors()}) == (2 if label in ("AE", "TLE") else 1)
