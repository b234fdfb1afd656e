"""Thermal and frozen stress correlations in 2D and 3D: the split of g V, limits, symmetry, covariance.

Every statement of :mod:`stresscorr.theory.ensembles` holds in any dimension, so every test
but the 2D closed forms is parametrised over ``dim`` (and the named tensors of each dimension).
"""

import numpy as np
import pytest
from theory_cases import DIMS, plain_of, random_rotations, random_wavevectors
from theory_cases import TENSORS as _TENSORS

from stresscorr.theory import ElasticTensor, stress_correlations
from stresscorr.theory import notation as nt
from stresscorr.theory.ensembles import (
    frozen_stress_correlations,
    gradient_operator,
    local_stress_covariance,
    thermal_stress_correlations,
)


TENSORS = {
    2: {
        "isotropic": ElasticTensor.isotropic(3.0, 1.2),
        "square": ElasticTensor.square(2.0, 1.0, 0.3),
        "rotated-square": ElasticTensor.square(3.0, 1.5, 0.4).rotated(0.3),
        "oblique": ElasticTensor.oblique(5.0, 4.0, 1.0, 1.5, 0.3, -0.2),
    },
    3: _TENSORS[3],
}
CASES = [(d, name) for d in DIMS for name in TENSORS[d]]
CASE_IDS = [f"{d}D-{name}" for d, name in CASES]


def wavevectors(dim):
    """200 (2D) or 150 (3D) wavevectors ``(k, d)``, magnitudes over three decades."""
    if dim == 2:
        rng = np.random.default_rng(7)
        return (rng.normal(size=(2, 200)) * rng.uniform(0.01, 10.0, size=200)).T
    return random_wavevectors(3, 150, seed=5)


def divergence(C, q):
    """B^T C: zero for a transverse (force-balanced) ensemble."""
    return np.einsum("...ji,...jk->...ik", gradient_operator(q), C)


#: Tolerances of the identities of the two ensembles (the 3D solve is less exact).
SPLIT_TOL = {2: lambda t: dict(rtol=1e-10, atol=1e-12), 3: lambda t: dict(rtol=1e-9, atol=1e-11 * np.max(t.voigt))}


@pytest.mark.parametrize("dim, name", CASES, ids=CASE_IDS)
def test_thermal_plus_frozen_is_the_white_local_covariance(dim, name):
    t = TENSORS[dim][name]
    q = wavevectors(dim)
    tol = SPLIT_TOL[dim](t)
    white = local_stress_covariance(t, g=0.7)
    for frozen in (frozen_stress_correlations, stress_correlations):  # by conditioning, by restriction
        total = thermal_stress_correlations(t, q, kT=0.7) + frozen(t, q, g=0.7)
        np.testing.assert_allclose(total, np.broadcast_to(white, total.shape), **tol)


@pytest.mark.parametrize("dim, name", CASES, ids=CASE_IDS)
def test_frozen_by_conditioning_equals_the_stress_only_prediction(dim, name):
    """Conditioning g [V - V B (B^T V B)^-1 B^T V] equals the Airy form (2D) and the projector
    restriction g Pi (Pi S Pi)^+ Pi (3D)."""
    t = TENSORS[dim][name]
    q = wavevectors(dim)
    atol = {2: 1e-9, 3: 1e-11}[dim] * np.max(t.voigt)
    np.testing.assert_allclose(frozen_stress_correlations(t, q, g=2.0), stress_correlations(t, q, g=2.0), rtol=1e-9, atol=atol)


@pytest.mark.parametrize("dim, name", CASES, ids=CASE_IDS)
def test_frozen_part_is_transverse_thermal_part_is_not(dim, name):
    t = TENSORS[dim][name]
    q = wavevectors(dim)
    scale = np.max(np.abs(t.voigt)) * np.max(np.abs(q))
    assert np.max(np.abs(divergence(frozen_stress_correlations(t, q), q))) < 1e-10 * scale
    thermal = thermal_stress_correlations(t, q, kT=0.7)
    # B^T C_thermal = kT B^T V exactly (the longitudinal part carries all the divergence).
    np.testing.assert_allclose(divergence(thermal, q), 0.7 * np.einsum("...ji,jk->...ik", gradient_operator(q), t.voigt),
                               rtol=1e-9, atol=1e-10 * scale)


@pytest.mark.parametrize("dim, name", CASES, ids=CASE_IDS)
def test_thermal_part_is_the_stress_of_compatible_strains(dim, name):
    """C_thermal S is the S-orthogonal projector (of rank d) onto {V B u}: it maps V B u to itself
    and annihilates every divergence-free stress (P X P, P = 1 - q q / q^2; the Airy stress in 2D)."""
    t = TENSORS[dim][name]
    q = wavevectors(dim)
    S = t.compliance("voigt")
    P = thermal_stress_correlations(t, q, kT=1.0) @ S
    rng = np.random.default_rng(1)
    u = rng.normal(size=q.shape[:-1] + (dim,))
    compatible = np.einsum("ij,...jk,...k->...i", t.voigt, gradient_operator(q), u)
    np.testing.assert_allclose(np.einsum("...ij,...j->...i", P, compatible), compatible, rtol=1e-9, atol=1e-12)
    proj = np.eye(dim) - q[:, :, None] * q[:, None, :] / np.sum(q * q, axis=-1)[:, None, None]
    X = rng.normal(size=q.shape[:-1] + (dim, dim))
    free = plain_of(proj @ (X + np.swapaxes(X, -1, -2)) @ proj)
    assert np.max(np.abs(np.einsum("...ij,...j->...i", P, free))) < 1e-9 * np.max(np.abs(free))
    if dim == 2:  # P X P is the Airy stress (q_y^2, q_x^2, -q_x q_y) psi
        airy = np.stack([q[:, 1] ** 2, q[:, 0] ** 2, -q[:, 0] * q[:, 1]], axis=-1)
        assert np.max(np.abs(np.einsum("...ij,...j->...i", P, airy))) < 1e-9 * np.max(np.abs(airy))
    np.testing.assert_allclose(P @ P, P, atol=1e-9)
    np.testing.assert_allclose(np.trace(P, axis1=-2, axis2=-1), dim, rtol=1e-10)


@pytest.mark.parametrize("dim, name", CASES, ids=CASE_IDS)
def test_homogeneous_of_degree_zero_and_linear_in_kT(dim, name):
    t = TENSORS[dim][name]
    q = wavevectors(dim)
    a = thermal_stress_correlations(t, q, kT=1.0)
    np.testing.assert_allclose(thermal_stress_correlations(t, 3.7 * q, kT=1.0), a, rtol=1e-10, atol=1e-12 * np.max(t.voigt))
    np.testing.assert_allclose(thermal_stress_correlations(t, q, kT=2.5), 2.5 * a, rtol=1e-12)


@pytest.mark.parametrize("dim, name", CASES, ids=CASE_IDS)
def test_rotation_covariance(dim, name):
    """C_{R E}(R q) = T(R) C_E(q) T(R)^T for random rotations."""
    t = TENSORS[dim][name]
    q = wavevectors(dim)
    atol = {2: 1e-12, 3: 1e-11}[dim]
    for R in random_rotations(dim, 3, seed=5):
        T = nt.stress_transformation(R)
        expected = T @ thermal_stress_correlations(t, q, kT=1.0) @ T.T
        np.testing.assert_allclose(thermal_stress_correlations(t.rotated(R), q @ R.T, kT=1.0), expected, rtol=1e-9, atol=atol)


@pytest.mark.parametrize("dim", DIMS)
def test_isotropic_thermal_closed_form(dim):
    """kT/(lam + 2 mu) L_ij L_kl + kT mu (qh_i qh_k P_jl + ...), L = lam 1 + 2 mu qh qh (any dimension)."""
    K, mu, kT = 2.5, 1.1, 0.3
    q = np.random.default_rng(12).normal(size=(dim, 80)).T
    t = ElasticTensor.isotropic(K, mu, dim=dim)
    C = thermal_stress_correlations(t, q, kT=kT)
    lam = K - 2 * mu / dim
    qh = q / np.linalg.norm(q, axis=1)[:, None]
    P = np.eye(dim) - qh[:, :, None] * qh[:, None, :]
    L = lam * np.eye(dim) + 2 * mu * qh[:, :, None] * qh[:, None, :]
    full = kT / (lam + 2 * mu) * np.einsum("nij,nkl->nijkl", L, L) + kT * mu * (
        np.einsum("ni,nk,njl->nijkl", qh, qh, P)
        + np.einsum("ni,nl,njk->nijkl", qh, qh, P)
        + np.einsum("nj,nk,nil->nijkl", qh, qh, P)
        + np.einsum("nj,nl,nik->nijkl", qh, qh, P)
    )
    pairs = nt.notation(dim).pairs
    for a, (i, j) in enumerate(pairs):
        for b, (k, l) in enumerate(pairs):
            np.testing.assert_allclose(C[:, a, b], full[:, i, j, k, l], rtol=1e-10, atol=1e-13)
    # along q_x: a longitudinal wave, C_xxxx = kT (lam + 2 mu): kT (K + mu) in 2D, kT (K + 4 mu / 3) in 3D
    along_x = np.eye(dim)[0]
    assert thermal_stress_correlations(t, along_x, kT=kT)[0, 0] == pytest.approx(kT * {2: K + mu, 3: K + 4 * mu / 3}[dim])


@pytest.mark.parametrize("dim", DIMS)
def test_gradient_operator_rows(dim):
    rows = {
        2: [[1, 0], [0, 2], [2, 1]],
        3: [[1, 0, 0], [0, 2, 0], [0, 0, 3], [0, 3, 2], [3, 0, 1], [2, 1, 0]],
    }
    np.testing.assert_array_equal(gradient_operator(np.arange(1.0, dim + 1)), rows[dim])
    # e = i B u is the engineering strain of u exp(i q.r); i B^T s the divergence
    rng = np.random.default_rng(4)
    q, u = rng.normal(size=dim), rng.normal(size=dim)
    grad = np.outer(q, u)  # d_i u_j -> i q_i u_j
    strain = 0.5 * (grad + grad.T)
    engineering = np.where([i == j for i, j in nt.notation(dim).pairs], 1.0, 2.0)
    np.testing.assert_allclose(gradient_operator(q) @ u, plain_of(strain) * engineering, rtol=1e-14)
    a = rng.normal(size=(dim, dim))
    s = a + a.T
    np.testing.assert_allclose(gradient_operator(q).T @ plain_of(s), s @ q, rtol=1e-13)


def test_isotropic_closed_forms():
    K, mu, kT = 3.0, 1.2, 0.01
    t = TENSORS[2]["isotropic"]
    theta = np.linspace(0, 2 * np.pi, 73)
    C = thermal_stress_correlations(t, np.stack([np.cos(theta), np.sin(theta)], axis=-1), kT=kT)
    Y = 4 * K * mu / (K + mu)
    s, c = np.sin(theta), np.cos(theta)
    np.testing.assert_allclose(C[:, 0, 0], kT * ((K + mu) - Y * s**4), rtol=1e-10)
    np.testing.assert_allclose(C[:, 1, 1], kT * ((K + mu) - Y * c**4), rtol=1e-10)
    np.testing.assert_allclose(C[:, 2, 2], kT * (mu - Y * s**2 * c**2), rtol=1e-10, atol=1e-14)
    # Along q_x: a longitudinal wave, sigma_xx = (K + mu) u_xx, sigma_yy = (K - mu) u_xx.
    np.testing.assert_allclose(C[0], kT * np.array([[K + mu, K - mu, 0], [K - mu, (K - mu) ** 2 / (K + mu), 0], [0, 0, mu]]), rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("dim", DIMS)
def test_zero_at_q_zero_and_bad_input(dim):
    t = TENSORS[dim]["isotropic"]
    zero = np.zeros(dim)
    assert np.all(thermal_stress_correlations(t, zero, kT=1.0) == 0.0)
    assert np.all(frozen_stress_correlations(t, zero) == 0.0)
    with pytest.raises(ValueError, match="g must be a finite number > 0"):
        thermal_stress_correlations(t, np.eye(dim)[0], kT=-1.0)
    with pytest.raises(TypeError, match="tensor must be an ElasticTensor"):
        thermal_stress_correlations(np.eye(nt.notation(dim).n_components), np.eye(dim)[0], kT=1.0)
