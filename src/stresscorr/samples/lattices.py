"""Periodic crystals of discs, perfect or with quenched disorder.

Conventions owned here
    * A :class:`Packing` is the initial state handed to LAMMPS: positions in ``[0, L)``,
      diameters, a periodic box ``(Lx, Ly)`` with its corner at the origin, and the per-site
      cell area for lattices (``None`` for amorphous packings).
    * Triangular lattice: rows along x with nearest-neighbour distance ``a``, row spacing
      ``a sqrt(3)/2``, odd rows shifted by ``a/2``; box ``n_x a`` by ``n_y a sqrt(3)/2``
      (``n_y`` even, so the lattice is periodic). Cell area ``a^2 sqrt(3)/2``. Sites are offset by
      ``(a/4, h/2)`` (triangular, ``h`` the row spacing) or ``(a/2, a/2)`` (square) from the box
      corner, so that none lies on a box face.
    * Square lattice: box ``n_x a`` by ``n_y a``, cell area ``a^2``.
    * Disorder is quenched on fixed sites: diameters ``d (1 + p xi)`` with ``xi`` standard
      normal clipped at +-3 (so ``p`` is the relative standard deviation up to the clipping),
      and a random set of ``round(f n_sites)`` empty sites (vacancies).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

__all__ = ["Packing", "apply_disorder", "fcc_lattice", "square_lattice", "triangular_lattice"]


@dataclass(frozen=True, eq=False)
class Packing:
    """Initial particle configuration in a periodic box.

    Parameters
    ----------
    positions : ndarray, shape (N, d)
    diameters : ndarray, shape (N,)
    box : d floats
    cell_area : float or None
        Area (2D) or volume (3D) per lattice site (lattices), ``None`` for amorphous packings.
    """

    positions: np.ndarray
    diameters: np.ndarray
    box: tuple[float, ...]
    cell_area: float | None = None

    @property
    def n_particles(self) -> int:
        return int(self.positions.shape[0])

    @property
    def dim(self) -> int:
        return len(self.box)

    def area_fraction(self) -> float:
        """Sum of disc areas over the box area (2D)."""
        return float(np.pi / 4 * np.sum(self.diameters**2) / (self.box[0] * self.box[1]))

    def packing_fraction(self) -> float:
        """Area fraction of discs (2D), volume fraction of spheres (3D)."""
        if self.dim == 2:
            return self.area_fraction()
        return float(np.pi / 6 * np.sum(self.diameters**3) / float(np.prod(self.box)))


def _check_lattice_args(n_x: int, n_y: int, spacing: float) -> None:
    for name, n in (("n_x", n_x), ("n_y", n_y)):
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
            raise TypeError(f"{name} must be an integer (got {n!r})")
        if n < 1:
            raise ValueError(f"{name} must be >= 1 (got {n!r})")
    if not (np.isfinite(spacing) and spacing > 0):
        raise ValueError(f"spacing must be a finite number > 0 (got {spacing!r})")


def triangular_lattice(n_x: int, n_y: int, spacing: float = 1.0, diameter: float = 1.0) -> Packing:
    """A perfect periodic triangular lattice of ``n_x * n_y`` equal discs.

    Parameters
    ----------
    n_x, n_y : int
        Sites per row and number of rows; ``n_y`` must be even.
    spacing : float
        Nearest-neighbour distance ``a``.
    diameter : float
        Disc diameter.
    """
    _check_lattice_args(n_x, n_y, spacing)
    if n_y % 2:
        raise ValueError(f"n_y must be even for a periodic triangular lattice (got {n_y})")
    a = float(spacing)
    h = a * np.sqrt(3.0) / 2.0
    ix, iy = np.meshgrid(np.arange(n_x), np.arange(n_y), indexing="xy")
    x = (ix + 0.5 * (iy % 2) + 0.25) * a
    y = (iy + 0.5) * h
    pos = np.column_stack([x.ravel(), y.ravel()])
    return Packing(pos, np.full(len(pos), float(diameter)), (float(n_x * a), float(n_y * h)), float(a * h))


def square_lattice(n_x: int, n_y: int, spacing: float = 1.0, diameter: float = 1.0) -> Packing:
    """A perfect periodic square lattice of ``n_x * n_y`` equal discs (spacing ``a``)."""
    _check_lattice_args(n_x, n_y, spacing)
    a = float(spacing)
    ix, iy = np.meshgrid(np.arange(n_x), np.arange(n_y), indexing="xy")
    pos = np.column_stack([(ix.ravel() + 0.5) * a, (iy.ravel() + 0.5) * a])
    return Packing(pos, np.full(len(pos), float(diameter)), (float(n_x * a), float(n_y * a)), float(a * a))


def fcc_lattice(n_x: int, n_y: int, n_z: int, spacing: float = 1.0, diameter: float = 1.0) -> Packing:
    """A perfect periodic face-centred cubic lattice of ``4 n_x n_y n_z`` equal spheres.

    ``n_x, n_y, n_z`` cubic cells of side ``b = sqrt(2) a`` (``a`` = ``spacing``, the
    nearest-neighbour distance), sites at ``(0,0,0), (1/2,1/2,0), (1/2,0,1/2), (0,1/2,1/2) b``
    offset by ``b/4`` from the box corner (none on a face). Volume per site ``b^3 / 4 = a^3 / sqrt 2``.
    """
    _check_lattice_args(n_x, n_y, spacing)
    _check_lattice_args(n_z, 1, spacing)
    b = float(spacing) * np.sqrt(2.0)
    basis = np.array([[0.0, 0.0, 0.0], [0.5, 0.5, 0.0], [0.5, 0.0, 0.5], [0.0, 0.5, 0.5]])
    ix, iy, iz = np.meshgrid(np.arange(n_x), np.arange(n_y), np.arange(n_z), indexing="ij")
    cells = np.column_stack([ix.ravel(), iy.ravel(), iz.ravel()]).astype(float)
    pos = ((cells[:, None, :] + basis[None, :, :]).reshape(-1, 3) + 0.25) * b
    return Packing(pos, np.full(len(pos), float(diameter)), (float(n_x * b), float(n_y * b), float(n_z * b)), float(b**3 / 4.0))


def apply_disorder(
    packing: Packing,
    rng: np.random.Generator,
    *,
    polydispersity: float = 0.0,
    vacancy_fraction: float = 0.0,
) -> Packing:
    """Quenched disorder on fixed sites: random diameters and vacancies.

    Parameters
    ----------
    packing : Packing
        A perfect lattice (not modified).
    rng : numpy.random.Generator
        Source of randomness (the sample's seed).
    polydispersity : float
        Relative standard deviation ``p`` of the diameters, ``0 <= p < 0.3``; the normal
        deviate is clipped at +-3 so no diameter becomes negative.
    vacancy_fraction : float
        Fraction of sites removed, ``0 <= f < 0.5``.

    Returns
    -------
    Packing
        The same box and cell area; sites in their original order with vacancies removed.
    """
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator (got {type(rng).__name__})")
    if not 0 <= polydispersity < 0.3:
        raise ValueError(f"polydispersity must be in [0, 0.3) (got {polydispersity!r})")
    if not 0 <= vacancy_fraction < 0.5:
        raise ValueError(f"vacancy_fraction must be in [0, 0.5) (got {vacancy_fraction!r})")
    n = packing.n_particles
    # Always draw both streams so the diameters of a seed do not depend on the vacancies.
    xi = np.clip(rng.standard_normal(n), -3.0, 3.0)
    order = rng.permutation(n)
    diameters = packing.diameters * (1.0 + polydispersity * xi)
    keep = np.ones(n, dtype=bool)
    keep[order[: int(round(vacancy_fraction * n))]] = False
    return dataclasses.replace(packing, positions=packing.positions[keep].copy(), diameters=diameters[keep])
