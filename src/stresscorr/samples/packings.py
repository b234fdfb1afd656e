"""Amorphous packings (numpy reference protocol), and :func:`build_packing` for any config.

Amorphous protocol (frictionless, numpy, before LAMMPS):

1. ``N`` discs, a fraction ``small_fraction`` (2/3) of diameter ``d`` and the rest of
   ``size_ratio * d`` (1.4 d), at random positions in a periodic square box at area fraction
   0.80.
2. Frictionless harmonic repulsion ``U = (k/2) delta^2`` (``k = 1``, ``delta`` the overlap),
   relaxed with FIRE (Bitzek et al. 2006) to a maximum force of ``1e-10 k d``.
3. Stepwise affine compression, each step followed by FIRE, with the step halved whenever the
   packing overshoots, until the pressure lies between ``jamming_pressure`` and twice it
   (jamming; area fraction near 0.84).
4. A further affine compression by ``extra_compression`` in length (paper's experiment:
   1.7%; default 3.5%, which puts the adhesive JKR packing under compression) and a last
   FIRE relaxation. The full (frictional, adhesive) contact model takes over in LAMMPS.

The pressure here is the harmonic virial pressure ``P = sum_contacts f r / (2 A)`` in units of
``k`` (force per length for ``k d = 1``).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from .config import SimulationConfig
from .lattices import Packing

__all__ = ["amorphous_packing", "build_packing", "fire_minimize", "harmonic_forces", "random_bidisperse"]


def build_packing(config: SimulationConfig, rng: np.random.Generator) -> Packing:
    """The initial packing of a sample described by ``config``, drawn from ``rng``.

    The system of the config builds it (:meth:`stresscorr.samples.systems.System.build_packing`):
    a disordered lattice, or the numpy amorphous protocol of this module.
    """
    return config.system_strategy.build_packing(config, rng)


def _pairs(positions: np.ndarray, cutoff: float, box: np.ndarray) -> np.ndarray:
    tree = cKDTree(np.mod(positions, box), boxsize=box)
    return tree.query_pairs(cutoff, output_type="ndarray")


def harmonic_forces(
    positions: np.ndarray,
    diameters: np.ndarray,
    box: tuple[float, float],
    pairs: np.ndarray | None = None,
) -> tuple[np.ndarray, float]:
    """Forces of the harmonic repulsion ``(k=1)`` in a periodic box, and the pressure.

    Parameters
    ----------
    positions, diameters, box
        The packing.
    pairs : ndarray, shape (M, 2), optional
        Candidate pairs (a Verlet list containing every overlapping pair); default: all pairs
        closer than the largest diameter.

    Returns
    -------
    forces : ndarray, shape (N, 2)
    pressure : float
        ``sum f_c r_c / (2 A)`` over overlapping pairs (positive when compressed).
    """
    box_arr = np.asarray(box, dtype=float)
    if pairs is None:
        pairs = _pairs(positions, float(diameters.max()), box_arr)
    forces = np.zeros_like(positions)
    if len(pairs) == 0:
        return forces, 0.0
    i, j = pairs[:, 0], pairs[:, 1]
    delta = positions[i] - positions[j]
    delta -= box_arr * np.round(delta / box_arr)
    r = np.sqrt(np.einsum("ij,ij->i", delta, delta))
    overlap = 0.5 * (diameters[i] + diameters[j]) - r
    touching = overlap > 0
    i, j, delta, r, overlap = i[touching], j[touching], delta[touching], r[touching], overlap[touching]
    f = (overlap / r)[:, None] * delta  # on i, repulsive
    n = len(positions)
    forces[:, 0] = np.bincount(i, f[:, 0], n) - np.bincount(j, f[:, 0], n)
    forces[:, 1] = np.bincount(i, f[:, 1], n) - np.bincount(j, f[:, 1], n)
    pressure = float(np.sum(overlap * r) / (2.0 * box_arr[0] * box_arr[1]))
    return forces, pressure


def fire_minimize(
    positions: np.ndarray,
    diameters: np.ndarray,
    box: tuple[float, float],
    *,
    f_tol: float = 1e-10,
    max_steps: int = 100_000,
    skin: float = 0.3,
) -> tuple[np.ndarray, float]:
    """FIRE energy minimisation of the harmonic packing (unit masses, Verlet list).

    The pair list holds pairs closer than ``max(diameter) + skin`` and is rebuilt when a disc
    has moved ``skin / 2`` since the last build, so no overlap is missed.

    Returns the relaxed positions (wrapped into the box) and the final pressure.
    """
    box_arr = np.asarray(box, dtype=float)
    x = positions.copy()
    v = np.zeros_like(x)
    dt, dt_max, alpha, n_pos = 0.05, 0.2, 0.1, 0
    cutoff = float(diameters.max()) + skin
    pairs, x_built = _pairs(x, cutoff, box_arr), x.copy()
    f, pressure = harmonic_forces(x, diameters, box, pairs)
    for _ in range(max_steps):
        if np.max(np.abs(f)) < f_tol:
            break
        power = float(np.sum(f * v))
        if power > 0:
            fnorm = np.sqrt(np.sum(f * f))
            v = (1 - alpha) * v + alpha * np.sqrt(np.sum(v * v)) * f / fnorm
            n_pos += 1
            if n_pos > 5:
                dt, alpha = min(1.1 * dt, dt_max), 0.99 * alpha
        else:
            v[:] = 0.0
            dt, alpha, n_pos = 0.5 * dt, 0.1, 0
        v += dt * f
        x += dt * v
        if np.max(np.sum((x - x_built) ** 2, axis=1)) > (0.5 * skin) ** 2:
            pairs, x_built = _pairs(x, cutoff, box_arr), x.copy()
        f, pressure = harmonic_forces(x, diameters, box, pairs)
    return np.mod(x, box_arr), pressure


def random_bidisperse(
    n_particles: int,
    rng: np.random.Generator,
    *,
    diameter: float = 1.0,
    size_ratio: float = 1.4,
    small_fraction: float = 2.0 / 3.0,
    area_fraction: float = 0.80,
    dim: int = 2,
) -> Packing:
    """The random start of the amorphous preparation: bidisperse discs, uniform positions.

    ``round(small_fraction N)`` discs of ``diameter``, the rest ``size_ratio * diameter``, in a
    periodic square box at ``area_fraction`` (overlaps allowed). ``dim = 3``: spheres in a cube at
    that volume fraction (the same draws: diameters first, then the positions).
    """
    if isinstance(n_particles, bool) or not isinstance(n_particles, (int, np.integer)) or n_particles < 4:
        raise ValueError(f"n_particles must be an integer >= 4 (got {n_particles!r})")
    n_small = int(round(small_fraction * n_particles))
    diameters = np.full(n_particles, float(diameter) * size_ratio)
    diameters[rng.permutation(n_particles)[:n_small]] = diameter
    if dim == 3:
        length = float(np.cbrt(np.pi / 6 * np.sum(diameters**3) / area_fraction))
        positions = rng.uniform(0.0, length, size=(n_particles, 3))
        return Packing(positions, diameters, (length, length, length), None)
    length = float(np.sqrt(np.pi / 4 * np.sum(diameters**2) / area_fraction))
    positions = rng.uniform(0.0, length, size=(n_particles, 2))
    return Packing(positions, diameters, (length, length), None)


def amorphous_packing(
    n_particles: int,
    rng: np.random.Generator,
    *,
    diameter: float = 1.0,
    size_ratio: float = 1.4,
    small_fraction: float = 2.0 / 3.0,
    jamming_pressure: float = 1e-4,
    extra_compression: float = 0.035,
    start_fraction: float = 0.80,
) -> Packing:
    """A jammed bidisperse packing, compressed beyond jamming (see the module docstring)."""
    if not 0 < jamming_pressure:
        raise ValueError(f"jamming_pressure must be > 0 (got {jamming_pressure!r})")
    start = random_bidisperse(n_particles, rng, diameter=diameter, size_ratio=size_ratio,
                              small_fraction=small_fraction, area_fraction=start_fraction)
    x, diameters, length = start.positions, start.diameters, start.box[0]
    disc_area = np.pi / 4 * np.sum(diameters**2)
    x, pressure = fire_minimize(x, diameters, (length, length))
    step = 0.01  # in area fraction
    while True:
        phi = disc_area / length**2
        trial = np.sqrt(disc_area / (phi + step))
        y, p = fire_minimize(x * trial / length, diameters, (trial, trial))
        if p > 2 * jamming_pressure and step > 1e-6:
            step /= 2  # overshot: retry a smaller step from the last unjammed state
            continue
        x, length, pressure = y, trial, p
        if p > jamming_pressure:
            break
    scale = 1.0 - extra_compression
    x, pressure = fire_minimize(x * scale, diameters, (length * scale, length * scale))
    return Packing(x, diameters, (float(length * scale), float(length * scale)), None)
