"""Predictions of the stress-only Gaussian ensemble: invariants and closed forms."""

import numpy as np
import pytest

from stresscorr.theory import (
    COMPONENTS,
    ElasticTensor,
    airy_correlator,
    airy_vector,
    angular_profiles,
    isotropic_prefactor,
    square_correlations,
    stress_correlations,
    triangular_correlations,
)
from stresscorr.theory import notation as nt

TENSORS = {
    "isotropic": ElasticTensor.isotropic(3.0, 1.2),
    "square": ElasticTensor.square(3.0, 1.5, 0.4),
    "rectangular": ElasticTensor.rectangular(C11=5.0, C22=2.0, C12=0.8, C66=0.9),
    "oblique": ElasticTensor.oblique(5.0, 2.0, 0.8, 0.9, 0.5, -0.3),
    "rotated-square": ElasticTensor.square(3.0, 1.5, 0.4).rotated(0.3),
}


@pytest.fixture
def q():
    rng = np.random.default_rng(7)
    return rng.normal(size=(2, 50))


def divergence_operator(qx: float, qy: float) -> np.ndarray:
    """B with (B s)_j = q_i sigma_ij for s = (xx, yy, xy)."""
    return np.array([[qx, 0.0, qy], [0.0, qy, qx]])


@pytest.mark.parametrize("name", TENSORS)
def test_stresses_are_transverse(name, q):
    C = stress_correlations(TENSORS[name], q[0], q[1])
    for k in range(q.shape[1]):
        B = divergence_operator(q[0, k], q[1, k])
        np.testing.assert_allclose(B @ C[k], 0.0, atol=1e-12 * np.abs(C[k]).max())


@pytest.mark.parametrize("name", TENSORS)
def test_prediction_equals_infinitely_penalised_gaussian(name, q):
    """Independent route: Gaussian over *all* stresses with energy s.S.s/2g plus a penalty
    lam |q.sigma|^2; as lam -> inf its covariance must become the Airy-ensemble result."""
    tensor = TENSORS[name]
    g = 0.37
    S = tensor.compliance("voigt")
    C = stress_correlations(tensor, q[0], q[1], g=g)
    for k in range(5):
        qx, qy = q[0, k], q[1, k]
        B = divergence_operator(qx, qy)
        lam = 1e9
        cov = np.linalg.inv(S / g + lam * B.T @ B)
        np.testing.assert_allclose(cov, C[k], rtol=1e-5, atol=1e-6 * np.abs(C[k]).max())


@pytest.mark.parametrize("name", TENSORS)
def test_mandel_route_equals_voigt_route(name, q):
    """Mandel compliance with the sqrt(2)-weighted Airy vector gives the same answer."""
    tensor = TENSORS[name]
    A = airy_vector(q[0], q[1])
    A_mandel = A * nt.MANDEL_WEIGHTS
    denom = np.einsum("ki,ij,kj->k", A_mandel, tensor.compliance("mandel"), A_mandel)
    expected = A[:, :, None] * A[:, None, :] / denom[:, None, None]
    np.testing.assert_allclose(stress_correlations(tensor, q[0], q[1]), expected, rtol=1e-12)


def test_isotropic_denominator_is_isotropic():
    theta = np.linspace(0, 2 * np.pi, 97)
    for K, mu in [(3.0, 1.2), (1.0, 5.0), (10.0, 10.0)]:
        psi = airy_correlator(ElasticTensor.isotropic(K, mu), np.cos(theta), np.sin(theta))
        np.testing.assert_allclose(psi, psi[0], rtol=1e-12)
        # <psi psi> / A_box = g Y / |q|^4 with the 2D Young's modulus Y.
        assert psi[0] == pytest.approx(4 * K * mu / (K + mu))


def test_papers_literal_pairing_is_not_isotropic():
    """The paper's Eq. (ss_corre) taken literally (Mandel tilde-E, unweighted A) is inconsistent:
    for an isotropic solid its denominator depends on the angle. Guard against that mistake."""
    tensor = ElasticTensor.isotropic(3.0, 1.2)
    theta = np.array([0.0, np.pi / 4])
    A = airy_vector(np.cos(theta), np.sin(theta))
    literal = np.einsum("ki,ij,kj->k", A, np.linalg.inv(tensor.mandel), A)
    assert abs(literal[1] / literal[0] - 1) > 0.05
    correct = np.einsum("ki,ij,kj->k", A, tensor.compliance("voigt"), A)
    assert correct[1] == pytest.approx(correct[0])


def test_isotropic_xxxx_amplitude():
    K, mu, g = 3.0, 1.2, 2.5
    theta = np.linspace(0, 2 * np.pi, 41)
    prof = angular_profiles(ElasticTensor.isotropic(K, mu), theta, g=g)
    np.testing.assert_allclose(prof["xxxx"], g * 4 * K * mu / (K + mu) * np.sin(theta) ** 4, atol=1e-12)
    assert isotropic_prefactor(K, mu, g=g) == pytest.approx(g * 4 * K * mu / (K + mu))


def test_homogeneous_of_degree_zero(q):
    tensor = TENSORS["oblique"]
    np.testing.assert_allclose(
        stress_correlations(tensor, 3.7 * q[0], 3.7 * q[1]), stress_correlations(tensor, q[0], q[1]), rtol=1e-12
    )
    np.testing.assert_allclose(
        airy_correlator(tensor, 2 * q[0], 2 * q[1]), airy_correlator(tensor, q[0], q[1]) / 16, rtol=1e-12
    )


def test_linear_in_g(q):
    tensor = TENSORS["rectangular"]
    C1 = stress_correlations(tensor, q[0], q[1])
    np.testing.assert_allclose(stress_correlations(tensor, q[0], q[1], g=4.2), 4.2 * C1, rtol=1e-13)
    with pytest.raises(ValueError, match=r"g must be a finite number > 0, got -1\.0"):
        stress_correlations(tensor, q[0], q[1], g=-1.0)


def test_zero_wavevector_is_excluded():
    tensor = TENSORS["square"]
    C = stress_correlations(tensor, np.array([0.0, 1.0]), np.array([0.0, 0.0]))
    assert np.all(C[0] == 0.0)
    assert airy_correlator(tensor, 0.0, 0.0) == 0.0


@pytest.mark.parametrize("name", TENSORS)
def test_rotating_material_rotates_prediction(name, q):
    """C'(q) = T C(R^T q) T^T for the material rotated by phi."""
    tensor = TENSORS[name]
    phi = 0.63
    R = nt.rotation_matrix(phi)
    T = nt.stress_rotation_matrix(phi)
    q_back = R.T @ q
    expected = T @ stress_correlations(tensor, q_back[0], q_back[1]) @ T.T
    np.testing.assert_allclose(
        stress_correlations(tensor.rotated(phi), q[0], q[1]), expected, rtol=1e-10, atol=1e-12
    )


def test_isotropic_prediction_is_rotation_covariant_without_rotating_tensor(q):
    tensor = TENSORS["isotropic"]
    phi = 1.1
    R, T = nt.rotation_matrix(phi), nt.stress_rotation_matrix(phi)
    qr = R @ q
    np.testing.assert_allclose(
        stress_correlations(tensor, qr[0], qr[1]), T @ stress_correlations(tensor, q[0], q[1]) @ T.T, atol=1e-12
    )


@pytest.mark.parametrize("K,mu", [(3.0, 1.2), (1.0, 4.0)])
def test_triangular_closed_form_equals_general(K, mu):
    theta = np.linspace(0, 2 * np.pi, 73)
    general = stress_correlations(ElasticTensor.triangular(K, mu), np.cos(theta), np.sin(theta), g=1.7)
    np.testing.assert_allclose(triangular_correlations(theta, K, mu, g=1.7), general, atol=1e-12)


@pytest.mark.parametrize("K,mu_p,mu_s", [(3.0, 1.5, 0.4), (2.0, 0.3, 1.1), (1.0, 1.0, 1.0)])
def test_square_closed_form_equals_general(K, mu_p, mu_s):
    theta = np.linspace(0, 2 * np.pi, 73)
    general = stress_correlations(ElasticTensor.square(K, mu_p, mu_s), np.cos(theta), np.sin(theta))
    np.testing.assert_allclose(square_correlations(theta, K, mu_p, mu_s), general, atol=1e-12)


def test_square_closed_form_matches_papers_literal_expression_off_axis():
    """Away from the axes, the paper's Eq. (SquareCorrel), written with sin^-4 and tan^-2,
    equals the regularised form."""
    K, mu_p, mu_s = 3.0, 1.5, 0.4
    C_A = (K + mu_p) / (4 * K * mu_p)
    C_B = 1 / mu_s - 1 / mu_p
    theta = np.linspace(0.1, 1.4, 9)
    s, c, t = np.sin(theta), np.cos(theta), np.tan(theta)
    C = square_correlations(theta, K, mu_p, mu_s)
    np.testing.assert_allclose(C[:, 0, 0], 1 / (C_A * s**-4 + C_B * t**-2))
    np.testing.assert_allclose(C[:, 0, 1], 1 / (C_A * s**-2 * c**-2 + C_B))
    np.testing.assert_allclose(C[:, 0, 2], -1 / (C_A * s**-3 / c + C_B / t))
    np.testing.assert_allclose(C[:, 1, 1], 1 / (C_A * c**-4 + C_B * t**2))
    np.testing.assert_allclose(C[:, 1, 2], -1 / (C_A / s * c**-3 + C_B * t))
    np.testing.assert_allclose(C[:, 2, 2], C[:, 0, 1])


def test_square_with_equal_shear_moduli_reduces_to_isotropic():
    theta = np.linspace(0, 2 * np.pi, 25)
    np.testing.assert_allclose(square_correlations(theta, 2.0, 0.7, 0.7), triangular_correlations(theta, 2.0, 0.7))


def test_angular_profiles_keys_and_symmetry():
    prof = angular_profiles(TENSORS["oblique"], np.linspace(0, 2 * np.pi, 13))
    assert set(prof) == set(COMPONENTS)
    # C(q) = C(-q): profiles are pi-periodic.
    theta = np.linspace(0, np.pi, 7)
    a = angular_profiles(TENSORS["oblique"], theta)
    b = angular_profiles(TENSORS["oblique"], theta + np.pi)
    for name in COMPONENTS:
        np.testing.assert_allclose(a[name], b[name], atol=1e-12)


def test_bad_arguments():
    with pytest.raises(TypeError, match="tensor must be an ElasticTensor, got ndarray"):
        stress_correlations(np.eye(3), 1.0, 0.0)
    with pytest.raises(ValueError, match="must broadcast together"):
        stress_correlations(TENSORS["square"], np.zeros(3), np.zeros(4))
    with pytest.raises(ValueError, match="qx and qy must be finite"):
        stress_correlations(TENSORS["square"], np.array([np.nan]), np.array([1.0]))
