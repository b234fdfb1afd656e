"""Distance to the walls as a particle mask or a window: :func:`interior_mask`, :func:`boundary_taper`.

Both read :meth:`~stresscorr.domains.shapes.Domain.distance_to_boundary` (positive
inside): the mask keeps the particles at least a margin (plus their radius) from every
wall, the taper weights points smoothly from 0 on the walls to 1 a width inside.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..validation import require
from ._plane import as_points, positive_number
from .shapes import Domain, check_domain

__all__ = ["boundary_taper", "interior_mask"]


def interior_mask(
    positions: ArrayLike,
    domain: Domain,
    *,
    margin: float = 0.0,
    radii: ArrayLike | None = None,
    edge_flags: ArrayLike | None = None,
) -> np.ndarray:
    """Particles inside ``domain`` and away from its walls.

    Keeps particle ``p`` if its centre is inside, its distance to the boundary minus its
    radius (if ``radii`` given) is at least ``margin``, and its edge flag (if given) is 0.
    """
    check_domain(domain)
    p = as_points(positions)
    require(np.isfinite(margin) and margin >= 0, "margin", margin, must="be finite and >= 0")
    gap = domain.distance_to_boundary(p)
    if radii is not None:
        r = np.asarray(radii, dtype=float)
        if r.shape != (len(p),):
            raise ValueError(f"radii must have shape ({len(p)},), got {r.shape}")
        gap = gap - r
    keep = domain.contains(p) & (gap >= margin)
    if edge_flags is not None:
        flags = np.asarray(edge_flags)
        if flags.shape != (len(p),):
            raise ValueError(f"edge_flags must have shape ({len(p)},), got {flags.shape}")
        keep &= flags == 0
    return keep


def boundary_taper(points: ArrayLike, domain: Domain, width: float) -> np.ndarray:
    """A window that follows the domain: ``w = sin^2(pi d / (2 width))`` for a distance
    ``0 <= d < width`` from the nearest wall, 1 deeper inside, 0 outside.

    Unlike a taper over the bounding rectangle, it vanishes smoothly on the real walls
    (e.g. both rings of an annulus), so the sharp domain edge does not leak into every
    Fourier mode; the price is the data lost within ``width`` of the walls. Its
    transform, hence the leakage, is set by the domain shape: a taper width of a few
    grid wavelengths ``2 pi / |q|`` suppresses the edge sidelobes at that ``|q|``.
    """
    check_domain(domain)
    w = positive_number("width", width)
    d = domain.distance_to_boundary(as_points(points))
    return np.where(d <= 0, 0.0, np.where(d >= w, 1.0, np.sin(0.5 * np.pi * np.clip(d, 0, w) / w) ** 2))
