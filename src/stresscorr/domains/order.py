"""Bond-orientational order ``psi_k`` and the crystalline mask it gives.

Conventions owned here
    * ``psi_k(p) = (1/n_p) sum_q exp(i k theta_pq)`` over the ``n_p`` neighbours ``q`` of
      ``p``, ``theta_pq`` the angle of ``x_q - x_p`` to the x axis; ``|psi_6| = 1`` in a
      perfect triangular lattice. An angle in the plane: 2D only.
    * Neighbours: the Delaunay triangulation (bounded samples), or the pairs closer than
      a cutoff (minimum images in a periodic :class:`~stresscorr.box.Box`).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import Delaunay, cKDTree

from ..box import Box
from ..validation import check_integer, require
from ._plane import as_points, positive_number

__all__ = ["bond_orientational_order", "crystalline_mask"]


def _periodic_cell(box: Any) -> Box | None:
    """``box`` (lengths or a periodic :class:`~stresscorr.box.Box`) as a periodic Box, or None."""
    if box is None:
        return None
    if isinstance(box, Box):
        if not box.periodic:
            raise ValueError(f"box must be a periodic box (for minimum images), got {box!r}; leave it out for a bounded sample")
        return box
    return Box(box, periodic=True)


def _neighbour_pairs(p: np.ndarray, cutoff: float | None, box: Any) -> tuple[np.ndarray, np.ndarray]:
    """Neighbour pairs (both directions) and their separation vectors ``x_q - x_p``."""
    cell = _periodic_cell(box)
    if cutoff is None:
        if box is not None:
            raise ValueError("Delaunay neighbours are for bounded domains; give a cutoff for a periodic box")
        if len(p) < 3:
            raise ValueError(f"Delaunay neighbours need at least 3 points, got {len(p)}")
        tri = Delaunay(p)
        s = tri.simplices
        edges = np.concatenate([s[:, [0, 1]], s[:, [1, 2]], s[:, [2, 0]]])
        edges = np.unique(np.sort(edges, axis=1), axis=0)
        d = p[edges[:, 1]] - p[edges[:, 0]]
    else:
        cutoff = positive_number("cutoff", cutoff)
        if box is None:
            edges = cKDTree(p).query_pairs(cutoff, output_type="ndarray")
            d = p[edges[:, 1]] - p[edges[:, 0]]
        else:
            b = np.asarray(cell.lengths)
            edges = cKDTree(np.mod(p, b), boxsize=b).query_pairs(cutoff, output_type="ndarray")
            d = cell.minimum_image(p[edges[:, 1]] - p[edges[:, 0]])
    both = np.concatenate([edges, edges[:, ::-1]])
    return both, np.concatenate([d, -d])


def bond_orientational_order(
    positions: ArrayLike,
    *,
    k: int = 6,
    cutoff: float | None = None,
    box: tuple[float, float] | Box | None = None,
) -> np.ndarray:
    """Local bond-orientational order ``psi_k`` of every particle, complex, shape (N,) (2D only).

    Parameters
    ----------
    positions : array_like, shape (N, 2)
    k : int
        Symmetry (6 for a triangular lattice, 4 for a square one).
    cutoff : float, optional
        Neighbours closer than ``cutoff`` (scipy ``cKDTree``). Default: the Delaunay
        triangulation (parameter free; hull particles then get spurious neighbours, so
        exclude the boundary).
    box : (float, float) or Box, optional
        Periodic box (minimum image; the origin does not matter); needs ``cutoff``.

    Returns
    -------
    ndarray of complex
        ``psi_k``; 0 for a particle without neighbours.
    """
    check_integer("k", k, minimum=1, must="be a positive integer")
    p = as_points(positions)
    pairs, d = _neighbour_pairs(p, cutoff, box)
    phase = np.exp(1j * k * np.arctan2(d[:, 1], d[:, 0]))
    total = np.zeros(len(p), dtype=complex)
    count = np.zeros(len(p))
    np.add.at(total, pairs[:, 0], phase)
    np.add.at(count, pairs[:, 0], 1.0)
    return np.where(count > 0, total / np.maximum(count, 1.0), 0.0)


def crystalline_mask(
    positions: ArrayLike,
    *,
    threshold: float = 0.7,
    k: int = 6,
    cutoff: float | None = None,
    box: tuple[float, float] | Box | None = None,
) -> np.ndarray:
    """Particles in well-crystallised regions: ``|psi_k| >= threshold``.

    The paper analyses only the well-crystallised regions of its triangular-lattice
    experiment; it gives no threshold. ``|psi_6|`` is 1 in a perfect triangular lattice
    and about ``1/sqrt(n_neighbours) ~ 0.4`` in a random gas (Delaunay neighbours), so
    the default 0.7 separates the two; state the value used with any result.
    """
    require(0 <= threshold <= 1, "threshold", threshold, must="be in [0, 1]")
    return np.abs(bond_orientational_order(positions, k=k, cutoff=cutoff, box=box)) >= threshold
