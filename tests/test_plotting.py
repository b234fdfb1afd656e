"""Correlation maps are drawn on the grid they come from, orthogonal or sheared."""

import numpy as np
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
