"""Synthetic samples with known correlations, shared by the correlation tests."""

from __future__ import annotations

import numpy as np
from scipy.linalg import null_space

from stresscorr import Contacts, Sample
from stresscorr.theory import ElasticTensor
from stresscorr.theory.notation import notation
from stresscorr.theory.predictions import airy_vector


def grid_positions(n: int, box: tuple[float, float]) -> np.ndarray:
    """``n x n`` grid points ``(Lx i / n, Ly j / n)``, flattened in ``indexing='ij'`` order."""
    x, y = np.meshgrid(np.arange(n) * box[0] / n, np.arange(n) * box[1] / n, indexing="ij")
    return np.stack([x.ravel(), y.ravel()], axis=1)


def fft_wavevectors(n: int, box: tuple[float, float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """qx, qy in numpy's FFT order and a mask of the Nyquist modes (for even n)."""
    k = np.fft.fftfreq(n) * n
    qx, qy = np.meshgrid(2 * np.pi * k / box[0], 2 * np.pi * k / box[1], indexing="ij")
    kx, ky = np.meshgrid(k, k, indexing="ij")
    nyquist = (np.abs(kx) == n / 2) | (np.abs(ky) == n / 2)
    return qx, qy, nyquist


def field_sample(amplitude_vector: np.ndarray, n: int, box: tuple[float, float], rng: np.random.Generator) -> Sample:
    """Gaussian field on the grid: s(q) = vector(q) * eta(q), eta the DFT of unit white noise.

    ``amplitude_vector`` is ``(n, n, 3)`` in FFT order, even in q; the Nyquist modes must be 0.
    With particles exactly on the grid and areas A/N the estimator's transform is this DFT
    times A/N, so ``C_ab(q) = (A / N) v_a v_b`` exactly in expectation.
    """
    eta = np.fft.fft2(rng.standard_normal((n, n)))
    s_hat = amplitude_vector * eta[..., None]
    sigma = np.fft.ifft2(s_hat, axes=(0, 1)).real
    return Sample(grid_positions(n, box), sigma.reshape(-1, 3), box)


def transverse_amplitude(tensor: ElasticTensor, n: int, box: tuple[float, float], g: float = 1.0) -> np.ndarray:
    """Airy amplitude so that the grid field has C = theory.stress_correlations(tensor, g=g)."""
    qx, qy, nyq = fft_wavevectors(n, box)
    A = airy_vector(np.stack([qx, qy], axis=-1))
    denom = np.einsum("...i,ij,...j->...", A, tensor.compliance("voigt"), A)
    h = np.zeros(denom.shape)
    ok = (denom > 0) & ~nyq
    area = box[0] * box[1]
    # C = (A/N) v v^T  ->  v = A h with h^2 = g N / (A_box denom)
    h[ok] = np.sqrt(g * n * n / (area * denom[ok]))
    return A * h[..., None]


def longitudinal_amplitude(n: int, box: tuple[float, float]) -> np.ndarray:
    """``s = q q / |q|^2`` (pure longitudinal), unit amplitude."""
    qx, qy, nyq = fft_wavevectors(n, box)
    q2 = qx * qx + qy * qy
    v = np.stack([qx * qx, qy * qy, qx * qy], axis=-1)
    v[q2 > 0] /= q2[q2 > 0][:, None]
    v[nyq] = 0.0
    return v


def force_balanced_network(nx: int, ny: int, rng: np.random.Generator, *, jitter: float = 0.08) -> Sample:
    """Perturbed periodic triangular spring network carrying a random self-stress.

    Central forces t_c n_c along every nearest-neighbour bond, with tensions drawn at random
    from the null space of the equilibrium matrix: every particle's net force is zero.
    Contact points at a random fraction of each bond.
    """
    box = (float(nx), ny * np.sqrt(3) / 2)
    ii, jj = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    base = np.stack([ii + 0.5 * (jj % 2), jj * np.sqrt(3) / 2], axis=-1).reshape(-1, 2)
    pos = np.mod(base + rng.uniform(-jitter, jitter, base.shape), box)
    idx = (ii * ny + jj).ravel()
    odd = jj % 2
    up = (jj + 1) % ny
    neighbours = [((ii + 1) % nx, jj), ((ii - 1 + odd) % nx, up), ((ii + odd) % nx, up)]
    i_list = [idx] * 3
    j_list = [(ni * ny + nj).ravel() for ni, nj in neighbours]
    ci = np.concatenate(i_list)
    cj = np.concatenate(j_list)
    L = np.asarray(box)
    rij = pos[cj] - pos[ci]
    rij -= L * np.round(rij / L)
    length = np.linalg.norm(rij, axis=1)
    nvec = rij / length[:, None]
    n_part, n_bond = pos.shape[0], ci.size
    B = np.zeros((2 * n_part, n_bond))
    for c in range(n_bond):
        B[2 * ci[c] : 2 * ci[c] + 2, c] += nvec[c]
        B[2 * cj[c] : 2 * cj[c] + 2, c] -= nvec[c]
    basis = null_space(B)
    tension = basis @ rng.standard_normal(basis.shape[1])
    force = tension[:, None] * nvec  # on i by j: a tension pulls i towards j
    lam = rng.uniform(0.3, 0.7, n_bond)
    contacts = Contacts(ci, cj, force, lam[:, None] * rij, -(1 - lam)[:, None] * rij)
    virial = np.zeros((n_part, 3))
    for end, b, f in ((ci, contacts.branch_i, force), (cj, contacts.branch_j, -force)):
        w = np.stack([b[:, 0] * f[:, 0], b[:, 1] * f[:, 1], 0.5 * (b[:, 0] * f[:, 1] + b[:, 1] * f[:, 0])], axis=1)
        np.add.at(virial, end, w)
    area = box[0] * box[1] / n_part
    return Sample(pos, virial / area, box, contacts=contacts)


# ---------------------------------------------------------------------------- 3D
def grid_positions_3d(n: int, box: tuple[float, float, float]) -> np.ndarray:
    """``n^3`` grid points ``(Lx i / n, Ly j / n, Lz k / n)``, flattened in ``indexing='ij'`` order."""
    axes = [np.arange(n) * length / n for length in box]
    return np.stack([c.ravel() for c in np.meshgrid(*axes, indexing="ij")], axis=1)


def fft_wavevectors_3d(n: int, box: tuple[float, float, float]) -> tuple[tuple[np.ndarray, ...], np.ndarray]:
    """``(qx, qy, qz)`` in numpy's FFT order, each ``(n, n, n)``, and a mask of the Nyquist modes (even n)."""
    k = np.fft.fftfreq(n) * n
    q = tuple(np.meshgrid(*(2 * np.pi * k / length for length in box), indexing="ij"))
    ks = np.meshgrid(k, k, k, indexing="ij")
    nyquist = np.zeros((n, n, n), dtype=bool)
    for kk in ks:
        nyquist |= np.abs(kk) == n / 2
    return q, nyquist


def field_sample_3d(amplitude: np.ndarray, n: int, box: tuple[float, float, float], rng: np.random.Generator) -> Sample:
    """Gaussian 3D field on the grid: ``s(q) = A(q) eta(q)``, ``eta`` the DFTs of six unit white fields.

    ``amplitude`` is ``(n, n, n, 6, 6)`` in FFT order, real and even in q, zero at the Nyquist
    modes and at q = 0. With particles exactly on the grid and volumes V/N the estimator's
    transform is this DFT times V/N, so ``C(q) = (V / N) A A^T`` exactly in expectation.
    """
    eta = np.fft.fftn(rng.standard_normal((6, n, n, n)), axes=(1, 2, 3))
    s_hat = np.einsum("...ab,b...->a...", amplitude, eta)
    sigma = np.fft.ifftn(s_hat, axes=(1, 2, 3)).real
    return Sample(grid_positions_3d(n, box), sigma.reshape(6, -1).T, box)


def symmetric_sqrt(C: np.ndarray) -> np.ndarray:
    """The symmetric positive square root of positive semi-definite matrices ``(..., k, k)``."""
    w, U = np.linalg.eigh(C)
    return np.einsum("...ik,...k,...jk->...ij", U, np.sqrt(np.clip(w, 0.0, None)), U)


def theory_amplitude_3d(tensor, n: int, box: tuple[float, float, float], g: float = 1.0) -> np.ndarray:
    """Amplitude whose grid field has ``C = theory.stress_correlations(tensor, g=g)`` (Nyquist modes 0)."""
    from stresscorr.theory import stress_correlations

    q, nyq = fft_wavevectors_3d(n, box)
    C = stress_correlations(tensor, np.stack(q, axis=-1), g=g)
    volume = float(np.prod(box))
    A = symmetric_sqrt(C * (n**3 / volume))
    A[nyq] = 0.0
    return A


LEVI_CIVITA = np.zeros((3, 3, 3))
for _i, _j, _k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
    LEVI_CIVITA[_i, _j, _k], LEVI_CIVITA[_i, _k, _j] = 1.0, -1.0


def beltrami_amplitude(n: int, box: tuple[float, float, float]) -> np.ndarray:
    """``G(q) / |q|^2`` with ``G`` Beltrami's operator ``sigma_ij = -eps_ikl eps_jmn q_k q_m Phi_ln``.

    Plain Voigt components both sides (``Phi`` given by its six plain components), FFT order,
    Nyquist modes and q = 0 zero. Built from the Levi-Civita symbol alone: divergence free
    for every ``Phi`` (``q_i eps_ikl q_k = 0``), independently of the theory module.
    """
    q, nyq = fft_wavevectors_3d(n, box)
    vec = np.stack(q, axis=-1)
    pairs = ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))
    # Phi_ln from its plain components: both (l, n) and (n, l) carry the component
    unit = np.zeros((6, 3, 3))
    for b, (l, m) in enumerate(pairs):
        unit[b, l, m] = unit[b, m, l] = 1.0
    sigma = -np.einsum("ikl,jmn,...k,...m,bln->...bij", LEVI_CIVITA, LEVI_CIVITA, vec, vec, unit)
    G = np.stack([sigma[..., i, j] for i, j in pairs], axis=-2)  # (..., 6 out, 6 in)
    q2 = np.sum(vec * vec, axis=-1)
    G[q2 > 0] /= q2[q2 > 0][:, None, None]
    G[nyq] = 0.0
    return G


def stored_order(C: np.ndarray) -> np.ndarray:
    """A ``(..., n, n)`` map in the storage order ``(..., n_corr)`` of its dimension (6 in 2D, 21 in 3D)."""
    nt = notation(2 if C.shape[-1] == 3 else 3)
    return np.stack([C[..., a, b] for a, b in nt.correlation_pairs], axis=-1)


def nyquist_mask(m: int, dim: int = 3) -> np.ndarray:
    """Estimator-grid modes with a component -M/2 (even M): zero in the synthetic fields."""
    mask = np.zeros((m,) * dim, dtype=bool)
    if m % 2 == 0:
        for axis in range(dim):
            index = [slice(None)] * dim
            index[axis] = 0
            mask[tuple(index)] = True
    return mask


def white_sample(rng: np.random.Generator, n: int = 400, box: tuple[float, ...] = (6.0, 7.0, 8.0), cov_root=None) -> Sample:
    """``n`` particles at uniform random positions with white stresses ``root @ xi`` (unit ``xi``),
    in a box of ``len(box)`` dimensions."""
    k = notation(len(box)).n_components
    pos = rng.uniform(0.0, 1.0, (n, len(box))) * box
    root = np.eye(k) if cov_root is None else cov_root
    return Sample(pos, rng.standard_normal((n, k)) @ root.T, box)
