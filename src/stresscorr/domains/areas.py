"""Per-particle areas of a bounded sample: the Voronoi cells of the particles, clipped to the domain."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import cKDTree

from ._plane import as_points, positive_number
from .shapes import Domain, check_domain

__all__ = ["voronoi_areas"]


def voronoi_areas(positions: ArrayLike, domain: Domain, *, resolution: float | None = None) -> np.ndarray:
    """Areas of the Voronoi cells of the particles, clipped to ``domain``, on a grid.

    The domain is covered by a square grid of spacing ``resolution`` (default
    ``sqrt(area / N) / 12``, about 144 grid points per particle); each grid point inside
    the domain is given to its nearest particle centre (``cKDTree``). The relative error
    of a cell is about ``(perimeter x resolution / 2) / cell area``, a few percent at the
    default; the sum equals the grid estimate of the domain area. A particle that gets no
    grid point (a tiny cell, or a centre outside the domain) is given one grid cell, so
    every area is > 0.
    """
    check_domain(domain)
    p = as_points(positions)
    if len(p) == 0:
        raise ValueError("voronoi_areas needs at least one particle")
    h = float(np.sqrt(domain.area / len(p)) / 12) if resolution is None else positive_number("resolution", resolution)
    xmin, ymin, xmax, ymax = domain.bounds
    nx = int(np.ceil((xmax - xmin) / h))
    ny = int(np.ceil((ymax - ymin) / h))
    if nx * ny > 50_000_000:
        raise ValueError(f"resolution {h:g} needs {nx * ny:,} grid points; use a coarser resolution")
    xs = xmin + (np.arange(nx) + 0.5) * h
    tree = cKDTree(p)
    counts = np.zeros(len(p))
    for ys in np.array_split(ymin + (np.arange(ny) + 0.5) * h, max(1, nx * ny // 2_000_000)):
        grid = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
        grid = grid[domain.contains(grid)]
        if len(grid):
            counts += np.bincount(tree.query(grid)[1], minlength=len(p))
    return np.maximum(counts, 1.0) * h * h
