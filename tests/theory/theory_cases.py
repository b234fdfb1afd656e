"""Tensors, rotations and wavevectors of either dimension, shared by the theory tests.

The named tensors of each dimension (``TENSORS[d]``) and the ``(dim, name)`` cases of a test
that holds in both dimensions (``CASES``); random positive-definite tensors, random proper
rotations and random wavevectors ``(..., d)``; the plain components of symmetric tensors and
back, written out here independently of the package.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from stresscorr.theory import ElasticTensor
from stresscorr.theory import notation as nt

DIMS = (2, 3)


def random_tensor(rng: np.random.Generator, dim: int) -> ElasticTensor:
    """A random positive-definite tensor of ``dim`` dimensions (oblique in 2D, triclinic in 3D)."""
    n = nt.notation(dim).n_components
    B = rng.normal(size=(n, n))
    return ElasticTensor(B @ B.T + 0.5 * np.eye(n))


def random_rotations(dim: int, n: int, seed: int) -> np.ndarray:
    """``n`` random proper rotation matrices ``(n, dim, dim)``."""
    if dim == 3:
        return Rotation.random(n, random_state=seed).as_matrix()
    angles = np.random.default_rng(seed).uniform(-np.pi, np.pi, n)
    return np.array([nt.rotation_matrix(a) for a in angles])


def random_wavevectors(dim: int, n: int, seed: int, spread: bool = True) -> np.ndarray:
    """``n`` random wavevectors ``(n, dim)``; ``spread``: magnitudes over three decades."""
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(n, dim))
    return q * rng.uniform(0.01, 10.0, size=(n, 1)) if spread else q


def plain_of(sigma: np.ndarray) -> np.ndarray:
    """Plain components of symmetric ``(..., d, d)`` tensors, in the package's order."""
    d = sigma.shape[-1]
    return np.stack([sigma[..., i, j] for i, j in nt.notation(d).pairs], axis=-1)


def matrix_of(plain: np.ndarray, dim: int) -> np.ndarray:
    """The symmetric ``(..., d, d)`` tensors of plain components ``(..., n)``."""
    out = np.zeros(plain.shape[:-1] + (dim, dim))
    for k, (i, j) in enumerate(nt.notation(dim).pairs):
        out[..., i, j] = out[..., j, i] = plain[..., k]
    return out


def divergence(C: np.ndarray, q: np.ndarray) -> np.ndarray:
    """``q_i C_(ij),b``: the divergence of every column of correlation matrices ``(..., n, n)`` at ``q``
    ``(..., d)``, shape ``(..., d, n)``; zero for a transverse (force-balanced) ensemble.

    Built from the components' index pairs, not from the package's gradient operator.
    """
    d = q.shape[-1]
    columns = matrix_of(np.swapaxes(C, -1, -2), d)  # (..., n, d, d): column b as a tensor
    return np.einsum("...i,...bij->...jb", q, columns)


def divergence_matrix(q: np.ndarray) -> np.ndarray:
    """The ``d x n`` matrix ``D`` with ``(D s)_j = q_i sigma_ij`` for plain components ``s`` at one ``q``
    (2D: ``[[q_x, 0, q_y], [0, q_y, q_x]]``)."""
    d = q.shape[-1]
    pairs = nt.notation(d).pairs
    D = np.zeros((d, len(pairs)))
    for a, (i, k) in enumerate(pairs):
        D[k, a] += q[i]
        if i != k:
            D[i, a] += q[k]
    return D


TENSORS = {
    2: {
        "isotropic": ElasticTensor.isotropic(3.0, 1.2),
        "square": ElasticTensor.square(3.0, 1.5, 0.4),
        "rectangular": ElasticTensor.rectangular(C11=5.0, C22=2.0, C12=0.8, C66=0.9),
        "oblique": ElasticTensor.oblique(5.0, 2.0, 0.8, 0.9, 0.5, -0.3),
        "rotated-square": ElasticTensor.square(3.0, 1.5, 0.4).rotated(0.3),
    },
    3: {
        "isotropic": ElasticTensor.isotropic(2.5, 1.1, dim=3),
        "cubic": ElasticTensor.cubic(5.0, 1.5, 0.6),  # Zener ratio 0.34
        "rotated-cubic": ElasticTensor.cubic(5.0, 3.0, 2.4).rotated(nt.axis_rotation([1.0, 2.0, 3.0], 0.8)),
        "triclinic": random_tensor(np.random.default_rng(11), 3),
    },
}

#: ``(dim, name)`` of every named tensor, for the tests that hold in both dimensions.
CASES = [(d, name) for d in DIMS for name in TENSORS[d]]
CASE_IDS = [f"{d}D-{name}" for d, name in CASES]
