r"""Pair distribution function ``g(r)`` of a 2D or 3D sample.

.. math::  g(r) = \frac{V}{N (N - 1)} \frac{\#\{(i \ne j): r_{ij} \in [r, r + dr)\}}{v_d((r + dr)^d - r^d)},

with the shell measure of the dimension, ``v_2 = pi`` (an annulus) and ``v_3 = 4 pi / 3`` (a
spherical shell), ``V`` the area (volume), counting ordered pairs, so that an ideal gas (uniform, independent positions) has
``g = 1`` exactly in expectation. Distances are minimum-image in a periodic box (then
``r_max`` must stay below half the shorter box side). For a bounded sample ``V``
is ``sum_p a_p`` and no edge correction is made: ``g`` is biased low at large ``r`` by
about ``perimeter x r / (pi A)``.

Lengths are reported in units of a nearest-neighbour length ``d`` (the paper's
``tilde r``): by default the position of the first peak of ``g``, taken as the centre of
the highest bin of a fine histogram (bins of ``a / 200``) over ``0 < r <= 2a``,
``a = sqrt(A / N)`` - the first peak is the highest one in a dense solid - or any given
length.

Pair counting uses ``scipy.spatial.cKDTree.count_neighbors`` (``boxsize`` for the
periodic minimum image): cumulative counts at the bin edges, no pair list in memory, so
it scales to 1e6 particles. freud would do the same but is not a dependency.

A tilted (sheared) periodic cell has no ``boxsize``: the particles are counted against
themselves plus their periodic images (shifts by whole edge vectors) within ``r`` of the
cell's faces, which for ``r_max`` below half the smallest height of the cell
(:attr:`~stresscorr.box.Box.heights`) counts every pair once, at its minimum-image
distance, as ``boxsize`` does.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from ..sample import Sample
from ..validation import check_integer, check_type, require, to_float

__all__ = ["PairDistribution", "pair_distribution"]


@dataclass(frozen=True)
class PairDistribution:
    """Result of :func:`pair_distribution`.

    Attributes
    ----------
    r : (n_bins,) array
        Bin centres, in units of ``length``.
    g : (n_bins,) array
    edges : (n_bins + 1,) array
        Bin edges, in units of ``length``.
    length : float
        The unit ``d``, in the sample's length units.
    density : float
        ``N / A``.
    """

    r: np.ndarray
    g: np.ndarray
    edges: np.ndarray
    length: float
    density: float


def _tree(sample: Sample) -> cKDTree | None:
    """The pair-counting tree (``None`` for a tilted periodic cell: :func:`_tilted_counts`)."""
    cell = sample.cell
    if cell.periodic:
        if cell.tilted:
            return None
        return cKDTree(cell.relative(sample.positions, wrap=True), boxsize=np.asarray(cell.lengths))
    return cKDTree(np.asarray(sample.positions))


def _tilted_counts(sample: Sample, edges: np.ndarray) -> np.ndarray:
    """Cumulative ordered pair counts at ``edges`` in a tilted periodic cell (module docstring)."""
    cell = sample.cell
    s = np.mod(cell.fractional(sample.positions), 1.0)
    margin = float(edges[-1]) / np.asarray(cell.heights)  # in fractional units, per axis
    shifted = []
    for shift in np.array(np.meshgrid(*([-1, 0, 1],) * cell.dim, indexing="ij")).reshape(cell.dim, -1).T:
        if not shift.any():
            continue
        image = s + shift
        near = np.all((image >= -margin) & (image < 1.0 + margin), axis=1)
        shifted.append(image[near])
    images = cKDTree(cell.cartesian(np.concatenate([s] + shifted)))
    own = cKDTree(cell.cartesian(s))
    return images.count_neighbors(own, edges).astype(float)


#: The volume of a ball of radius r is ``v_d r^d``: ``(v_d, d)`` by dimension.
_BALL = {2: (np.pi, 2), 3: (4.0 * np.pi / 3.0, 3)}


def _histogram(sample: Sample, tree: cKDTree | None, edges: np.ndarray) -> np.ndarray:
    n = sample.n_particles
    area = sample.box_area if sample.periodic else float(np.sum(sample.areas))
    cumulative = _tilted_counts(sample, edges) if tree is None else tree.count_neighbors(tree, edges).astype(float)
    shell = np.diff(cumulative)
    v, power = _BALL[sample.dim]
    return shell * area / (n * (n - 1) * v * np.diff(edges**power))


def pair_distribution(
    sample: Sample, *, r_max: float = 5.0, n_bins: int = 200, unit: Any = "peak"
) -> PairDistribution:
    """``g(r)`` for ``0 <= r <= r_max`` (in units of ``unit``).

    Parameters
    ----------
    sample : Sample
    r_max : float
        Largest distance, in units of the nearest-neighbour length.
    n_bins : int
        Number of equal bins on ``[0, r_max]``.
    unit : "peak" or float
        ``"peak"``: the first peak of ``g`` (see the module docstring); a number: that
        length in the sample's units.
    """
    check_type("sample", sample, Sample, must="be a stresscorr.Sample")
    if sample.n_particles < 2:
        raise ValueError(f"g(r) needs at least 2 particles, got {sample.n_particles}")
    check_integer("n_bins", n_bins, minimum=1)
    r_max = float(r_max)
    require(np.isfinite(r_max) and r_max > 0, "r_max", r_max, must="be a finite number > 0")
    tree = _tree(sample)
    a = sample.spacing
    if isinstance(unit, str):
        if unit != "peak":
            raise ValueError(f"unit must be 'peak' or a length > 0, got {unit!r}")
        fine = np.linspace(0.0, 2.0 * a, 401)
        g_fine = _histogram(sample, tree, fine)
        k = int(np.argmax(g_fine))
        length = 0.5 * (fine[k] + fine[k + 1])
    else:
        length = to_float("unit", unit, must="be 'peak' or a length > 0", accept="any", exc=ValueError)
        require(np.isfinite(length) and length > 0, "unit", unit, must="be 'peak' or a length > 0")
    if sample.periodic and r_max * length >= 0.5 * min(sample.cell.heights):
        side = "shorter box side" if not sample.cell.tilted else "smallest height of the tilted cell"
        raise ValueError(
            f"r_max = {r_max:g} x {length:.4g} = {r_max * length:.4g} must be below half the {side} "
            f"({0.5 * min(sample.cell.heights):.4g}) for minimum-image distances"
        )
    edges = np.linspace(0.0, r_max, n_bins + 1)
    g = _histogram(sample, tree, edges * length)
    area = sample.box_area if sample.periodic else float(np.sum(sample.areas))
    return PairDistribution(
        r=0.5 * (edges[1:] + edges[:-1]), g=g, edges=edges, length=float(length), density=sample.n_particles / area
    )
