"""Thermal and frozen stress correlations: the split of g V, limits, symmetry, covariance."""

import numpy as np
import pytest

from stresscorr.theory import ElasticTensor, stress_correlations
from stresscorr.theory import notation as nt
from stresscorr.theory.ensembles import (
    frozen_stress_correlations,
    gradient_operator,
    local_stress_covariance,
    thermal_stress_correlations,
)

TENSORS = {
    "isotropic": ElasticTensor.isotropic(3.0, 1.2),
    "square": ElasticTensor.square(2.0, 1.0, 0.3),
    "rotated-square": ElasticTensor.square(3.0, 1.5, 0.4).rotated(0.3),
    "oblique": ElasticTensor.oblique(5.0, 4.0, 1.0, 1.5, 0.3, -0.2),
}


@pytest.fixture
def q():
    rng = np.random.default_rng(7)
    return rng.normal(size=(2, 200)) * rng.uniform(0.01, 10.0, size=200)


def divergence(C, qx, qy):
    """B^T C: zero for a transverse (force-balanced) ensemble."""
    return np.einsum("...ji,...jk->...ik", gradient_operator(qx, qy), C)


@pytest.mark.parametrize("name", TENSORS)
def test_thermal_plus_frozen_is_the_white_local_covariance(name, q):
    t = TENSORS[name]
    total = thermal_stress_correlations(t, *q, kT=0.7) + frozen_stress_correlations(t, *q, g=0.7)
    np.testing.assert_allclose(total, np.broadcast_to(local_stress_covariance(t, g=0.7), total.shape), rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("name", TENSORS)
def test_frozen_by_conditioning_equals_the_airy_form(name, q):
    t = TENSORS[name]
    np.testing.assert_allclose(frozen_stress_correlations(t, *q, g=2.0), stress_correlations(t, *q, g=2.0), rtol=1e-9, atol=1e-9 * np.max(t.voigt))


@pytest.mark.parametrize("name", TENSORS)
def test_frozen_part_is_transverse_thermal_part_is_not(name, q):
    t = TENSORS[name]
    scale = np.max(np.abs(t.voigt)) * np.max(np.abs(q))
    assert np.max(np.abs(divergence(frozen_stress_correlations(t, *q), *q))) < 1e-10 * scale
    thermal = thermal_stress_correlations(t, *q, kT=1.0)
    # B^T C_thermal = kT B^T V exactly (the longitudinal part carries all the divergence).
    np.testing.assert_allclose(divergence(thermal, *q), np.einsum("...ji,jk->...ik", gradient_operator(*q), t.voigt), rtol=1e-9, atol=1e-10 * scale)


@pytest.mark.parametrize("name", TENSORS)
def test_thermal_part_is_the_stress_of_compatible_strains(name, q):
    """C_thermal S is the S-orthogonal projector onto {V B u}: it maps V B u to itself
    and annihilates every divergence-free stress."""
    t = TENSORS[name]
    S = t.compliance("voigt")
    P = thermal_stress_correlations(t, *q, kT=1.0) @ S
    rng = np.random.default_rng(1)
    u = rng.normal(size=q.shape[1:] + (2,))
    compatible = np.einsum("ij,...jk,...k->...i", t.voigt, gradient_operator(*q), u)
    np.testing.assert_allclose(np.einsum("...ij,...j->...i", P, compatible), compatible, rtol=1e-9, atol=1e-12)
    airy = np.stack([q[1] ** 2, q[0] ** 2, -q[0] * q[1]], axis=-1)
    assert np.max(np.abs(np.einsum("...ij,...j->...i", P, airy))) < 1e-9 * np.max(np.abs(airy))
    np.testing.assert_allclose(P @ P, P, atol=1e-9)


def test_isotropic_closed_forms():
    K, mu, kT = 3.0, 1.2, 0.01
    t = TENSORS["isotropic"]
    theta = np.linspace(0, 2 * np.pi, 73)
    C = thermal_stress_correlations(t, np.cos(theta), np.sin(theta), kT=kT)
    Y = 4 * K * mu / (K + mu)
    s, c = np.sin(theta), np.cos(theta)
    np.testing.assert_allclose(C[:, 0, 0], kT * ((K + mu) - Y * s**4), rtol=1e-10)
    np.testing.assert_allclose(C[:, 1, 1], kT * ((K + mu) - Y * c**4), rtol=1e-10)
    np.testing.assert_allclose(C[:, 2, 2], kT * (mu - Y * s**2 * c**2), rtol=1e-10, atol=1e-14)
    # Along q_x: a longitudinal wave, sigma_xx = (K + mu) u_xx, sigma_yy = (K - mu) u_xx.
    np.testing.assert_allclose(C[0], kT * np.array([[K + mu, K - mu, 0], [K - mu, (K - mu) ** 2 / (K + mu), 0], [0, 0, mu]]), rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("name", TENSORS)
def test_homogeneous_of_degree_zero_and_linear_in_kT(name, q):
    t = TENSORS[name]
    a = thermal_stress_correlations(t, *q, kT=1.0)
    np.testing.assert_allclose(thermal_stress_correlations(t, *(3.7 * q), kT=1.0), a, rtol=1e-10, atol=1e-12 * np.max(t.voigt))
    np.testing.assert_allclose(thermal_stress_correlations(t, *q, kT=2.5), 2.5 * a, rtol=1e-12)


@pytest.mark.parametrize("name", TENSORS)
def test_rotation_covariance(name, q):
    t = TENSORS[name]
    phi = 0.7
    R, T = nt.rotation_matrix(phi), nt.stress_rotation_matrix(phi)
    back = R.T @ q
    expected = T @ thermal_stress_correlations(t, back[0], back[1], kT=1.0) @ T.T
    np.testing.assert_allclose(thermal_stress_correlations(t.rotated(phi), q[0], q[1], kT=1.0), expected, rtol=1e-9, atol=1e-12)


def test_zero_at_q_zero_and_bad_input():
    t = TENSORS["isotropic"]
    assert np.all(thermal_stress_correlations(t, 0.0, 0.0, kT=1.0) == 0.0)
    assert np.all(frozen_stress_correlations(t, 0.0, 0.0) == 0.0)
    with pytest.raises(ValueError, match="g must be a finite number > 0"):
        thermal_stress_correlations(t, 1.0, 0.0, kT=-1.0)
    with pytest.raises(TypeError, match="tensor must be an ElasticTensor"):
        thermal_stress_correlations(np.eye(3), 1.0, 0.0, kT=1.0)
