"""Predictions of the stress-only Gaussian ensemble, 2D and 3D: invariants and closed forms.

What holds in every dimension (transverse, symmetric, homogeneous of degree 0, linear in
``g``, zero at ``q = 0``, rotation covariant, the infinitely penalised Gaussian, the
isotropic closed form in ``P``, the refusals of bad wavevectors) is one test parametrised
over ``dim``; the Airy vector and the paper's closed forms are 2D, the plane-stress limit 3D.
"""

import re

import numpy as np
import pytest
from theory_cases import (
    CASE_IDS,
    CASES,
    DIMS,
    TENSORS,
    divergence,
    divergence_matrix,
    random_rotations,
)

from stresscorr.theory import (
    COMPONENTS,
    ElasticTensor,
    airy_correlator,
    airy_vector,
    angular_profiles,
    isotropic_prefactor,
    isotropic_stress_correlations,
    square_correlations,
    stress_correlations,
    transverse_projector,
    transverse_stress_correlations,
    triangular_correlations,
)
from stresscorr.theory import notation as nt
from stresscorr.theory.ensembles import frozen_stress_correlations, gradient_operator, thermal_stress_correlations

#: The 2D tensors of the 2D tests.
TENSORS_2D = TENSORS[2]
#: The tensor of lowest symmetry of each dimension.
GENERAL = {2: TENSORS[2]["oblique"], 3: TENSORS[3]["triclinic"]}


def wavevectors(dim):
    """The wavevectors of the tests: 50 normal in 2D, 150 over three decades of |q| in 3D, ``(k, d)``."""
    if dim == 2:
        return np.random.default_rng(7).normal(size=(2, 50)).T
    rng = np.random.default_rng(5)
    return (rng.normal(size=(3, 150)) * rng.uniform(0.01, 10.0, size=150)).T


@pytest.fixture
def q():
    return wavevectors(2)


def angles(theta):
    """Unit wavevectors ``(cos theta, sin theta)``, shape ``theta.shape + (2,)``."""
    return np.stack([np.cos(theta), np.sin(theta)], axis=-1)


# --------------------------------------------------------------------- any dimension
@pytest.mark.parametrize("dim, name", CASES, ids=CASE_IDS)
def test_stresses_are_transverse_positive_and_of_rank_n_minus_d(dim, name):
    t = TENSORS[dim][name]
    q = wavevectors(dim)
    C = stress_correlations(t, q)
    assert C.shape == (q.shape[0],) + (nt.notation(dim).n_components,) * 2
    for k in range(q.shape[0]):
        np.testing.assert_allclose(divergence_matrix(q[k]) @ C[k], 0.0, atol=1e-12 * np.abs(C[k]).max())
    scale = np.max(np.abs(t.voigt)) * np.max(np.abs(q))
    assert np.max(np.abs(divergence(C, q))) < 1e-12 * scale
    # plain components: positive semi-definite of rank n - d (1 in 2D, 3 in 3D)
    ev = np.linalg.eigvalsh(C)
    assert np.all(ev[:, :dim] < 1e-12 * ev[:, dim:].max()) and np.all(ev[:, dim:] > 0)


@pytest.mark.parametrize("dim, name", CASES, ids=CASE_IDS)
def test_prediction_equals_infinitely_penalised_gaussian(dim, name):
    """Independent route: Gaussian over *all* stresses with energy s.S.s/2g plus a penalty
    lam |q.sigma|^2; as lam -> inf its covariance must become the stress-only result."""
    tensor = TENSORS[dim][name]
    q = wavevectors(dim)
    g = 0.37
    S = tensor.compliance("voigt")
    C = stress_correlations(tensor, q, g=g)
    for k in range(5):
        B = divergence_matrix(q[k])
        lam = 1e9 / np.sum(q[k] ** 2)  # the penalty of a unit |q|, at every |q|
        cov = np.linalg.inv(S / g + lam * B.T @ B)
        np.testing.assert_allclose(cov, C[k], rtol=1e-5, atol=1e-6 * np.abs(C[k]).max())


@pytest.mark.parametrize("dim", DIMS)
def test_shape_symmetry_zero_homogeneity_and_g(dim):
    t = GENERAL[dim]
    n = nt.notation(dim).n_components
    q = wavevectors(dim).reshape(10, -1, dim)
    C = stress_correlations(t, q, g=1.7)
    assert C.shape == q.shape[:-1] + (n, n)
    np.testing.assert_array_equal(C, np.swapaxes(C, -1, -2))
    homogeneous = {2: dict(rtol=1e-12), 3: dict(rtol=1e-10, atol=1e-13)}[dim]
    np.testing.assert_allclose(stress_correlations(t, 3.7 * q, g=1.7), C, **homogeneous)
    np.testing.assert_allclose(stress_correlations(t, q, g=1.7 * 4.2), 4.2 * C, rtol=1e-13)
    # q = 0, the mean stress, is not predicted; the other modes of the same call are
    at_zero = np.zeros((2, dim))
    at_zero[1, 0] = 1.0
    C0 = stress_correlations(t, at_zero)
    assert np.all(C0[0] == 0.0) and np.any(C0[1] != 0.0)
    assert np.all(stress_correlations(t, np.zeros(dim)) == 0.0)
    # any leading shape: a (5, 4, 3) grid of wavevectors
    grid = np.stack(np.meshgrid(*(np.arange(1.0, 6.0), np.arange(4.0), np.arange(3.0))[:dim], indexing="ij"), axis=-1)
    assert stress_correlations(t, grid).shape == grid.shape[:-1] + (n, n)


@pytest.mark.parametrize("dim, name", CASES, ids=CASE_IDS)
def test_rotation_covariance(dim, name):
    """C_{R E}(R q) = T(R) C_E(q) T(R)^T for random rotations."""
    t = TENSORS[dim][name]
    q = wavevectors(dim)
    for R in random_rotations(dim, 4, seed=21):
        T = nt.stress_transformation(R)
        expected = T @ stress_correlations(t, q, g=1.0) @ T.T
        np.testing.assert_allclose(stress_correlations(t.rotated(R), q @ R.T, g=1.0), expected,
                                   rtol=1e-9, atol=1e-11 * np.max(t.voigt))


@pytest.mark.parametrize("dim", DIMS)
def test_isotropic_prediction_is_rotation_covariant_without_rotating_tensor(dim):
    tensor = TENSORS[dim]["isotropic"]
    q = wavevectors(dim)
    for R in random_rotations(dim, 3, seed=11):
        T = nt.stress_transformation(R)
        np.testing.assert_allclose(
            stress_correlations(tensor, q @ R.T), T @ stress_correlations(tensor, q) @ T.T, atol=1e-12
        )


@pytest.mark.parametrize("dim", DIMS)
def test_isotropic_closed_form_in_p(dim):
    """2 g mu [P_ik P_jl sym + lam/(lam + 2 mu) P_ij P_kl], lam = K - 2 mu / d: the general prediction,
    the closed form of the package and the formula written out here agree."""
    K, mu = {2: (3.0, 1.2), 3: (2.5, 1.1)}[dim]
    q = np.random.default_rng(9).normal(size=(dim, 100)).T
    general = stress_correlations(ElasticTensor.isotropic(K, mu, dim=dim), q, g=0.8)
    closed = isotropic_stress_correlations(K, mu, q, g=0.8)
    np.testing.assert_allclose(closed, general, rtol=1e-11, atol=1e-13)
    P = transverse_projector(q)
    np.testing.assert_allclose(P, np.eye(dim) - q[:, :, None] * q[:, None, :] / np.sum(q * q, axis=1)[:, None, None], atol=1e-15)
    lam = K - 2 * mu / dim
    full = 2 * 0.8 * mu * (
        0.5 * (np.einsum("nik,njl->nijkl", P, P) + np.einsum("nil,njk->nijkl", P, P))
        + lam / (lam + 2 * mu) * np.einsum("nij,nkl->nijkl", P, P)
    )
    pairs = nt.notation(dim).pairs
    for a, (i, j) in enumerate(pairs):
        for b, (k, l) in enumerate(pairs):
            np.testing.assert_allclose(general[:, a, b], full[:, i, j, k, l], rtol=1e-11, atol=1e-13)


@pytest.mark.parametrize("dim", DIMS)
def test_bad_arguments(dim):
    t = TENSORS[dim]["isotropic"]
    other = 5 - dim
    with pytest.raises(TypeError, match="tensor must be an ElasticTensor, got ndarray"):
        stress_correlations(np.eye(nt.notation(dim).n_components), np.ones(dim))
    # wavevectors of the other dimension: the tensor's dimension says what it takes
    for function in (stress_correlations, transverse_stress_correlations, frozen_stress_correlations):
        with pytest.raises(ValueError, match=re.escape(f"a {dim}D tensor takes wavevectors q of shape (..., {dim}), got (5, {other})")):
            function(t, np.ones((5, other)))
    with pytest.raises(ValueError, match=re.escape(f"a {dim}D tensor takes wavevectors q of shape (..., {dim}), got (2, {other})")):
        thermal_stress_correlations(t, np.ones((2, other)), kT=1.0)
    # wavevectors of neither dimension
    with pytest.raises(ValueError, match=re.escape("q must have shape (..., 2) or (..., 3) (the last axis the Cartesian components), got (2, 4)")):
        transverse_projector(np.ones((2, 4)))
    with pytest.raises(ValueError, match=re.escape(f"a {dim}D tensor takes wavevectors q of shape (..., {dim}), got (2, 4)")):
        stress_correlations(t, np.ones((2, 4)))
    with pytest.raises(ValueError, match=r"g must be a finite number > 0, got -1\.0"):
        stress_correlations(t, np.ones(dim), g=-1.0)
    # the one check of the wavevectors: every function words a bad q the same way
    nan = np.ones((2, dim))
    nan[1, 0] = np.nan
    bad = {
        "NaN": (nan, ValueError, r"^q must be finite; q\[1, 0\] = nan$"),
        "inf": (np.array([[1.0] * dim, [1.0] * (dim - 1) + [np.inf]]), ValueError, rf"^q must be finite; q\[1, {dim - 1}\] = inf$"),
        "complex": (np.ones(dim) * 1j, TypeError, r"^q must be an array of real numbers, got dtype complex128$"),
    }
    calls = (
        lambda v: stress_correlations(t, v),
        lambda v: transverse_stress_correlations(t, v),
        lambda v: frozen_stress_correlations(t, v),
        lambda v: thermal_stress_correlations(t, v, kT=1.0),
        gradient_operator,
        transverse_projector,
    )
    for value, exc, message in bad.values():
        for call in calls:
            with pytest.raises(exc, match=message):
                call(value)


# --------------------------------------------------------------------- 2D: the Airy form
@pytest.mark.parametrize("name", TENSORS_2D)
def test_mandel_route_equals_voigt_route(name, q):
    """Mandel compliance with the sqrt(2)-weighted Airy vector gives the same answer."""
    tensor = TENSORS_2D[name]
    A = airy_vector(q)
    A_mandel = A * nt.MANDEL_WEIGHTS
    denom = np.einsum("ki,ij,kj->k", A_mandel, tensor.compliance("mandel"), A_mandel)
    expected = A[:, :, None] * A[:, None, :] / denom[:, None, None]
    np.testing.assert_allclose(stress_correlations(tensor, q), expected, rtol=1e-12)


def test_isotropic_denominator_is_isotropic():
    theta = np.linspace(0, 2 * np.pi, 97)
    for K, mu in [(3.0, 1.2), (1.0, 5.0), (10.0, 10.0)]:
        psi = airy_correlator(ElasticTensor.isotropic(K, mu), angles(theta))
        np.testing.assert_allclose(psi, psi[0], rtol=1e-12)
        # <psi psi> / A_box = g Y / |q|^4 with the 2D Young's modulus Y.
        assert psi[0] == pytest.approx(4 * K * mu / (K + mu))


def test_papers_literal_pairing_is_not_isotropic():
    """The paper's Eq. (ss_corre) taken literally (Mandel tilde-E, unweighted A) is inconsistent:
    for an isotropic solid its denominator depends on the angle. Guard against that mistake."""
    tensor = ElasticTensor.isotropic(3.0, 1.2)
    theta = np.array([0.0, np.pi / 4])
    A = airy_vector(angles(theta))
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


def test_airy_correlator_scales_as_q_to_the_minus_four_and_is_zero_at_q_zero(q):
    tensor = TENSORS_2D["oblique"]
    np.testing.assert_allclose(airy_correlator(tensor, 2 * q), airy_correlator(tensor, q) / 16, rtol=1e-12)
    assert airy_correlator(TENSORS_2D["square"], np.zeros(2)) == 0.0


@pytest.mark.parametrize("name", TENSORS_2D)
def test_rotating_material_by_an_angle_rotates_prediction(name, q):
    """C'(q) = T C(R^T q) T^T for the material rotated by phi."""
    tensor = TENSORS_2D[name]
    phi = 0.63
    R = nt.rotation_matrix(phi)
    T = nt.stress_rotation_matrix(phi)
    q_back = q @ R  # rows R^T q
    expected = T @ stress_correlations(tensor, q_back) @ T.T
    np.testing.assert_allclose(
        stress_correlations(tensor.rotated(phi), q), expected, rtol=1e-10, atol=1e-12
    )


@pytest.mark.parametrize("K,mu", [(3.0, 1.2), (1.0, 4.0)])
def test_triangular_closed_form_equals_general(K, mu):
    theta = np.linspace(0, 2 * np.pi, 73)
    general = stress_correlations(ElasticTensor.triangular(K, mu), angles(theta), g=1.7)
    np.testing.assert_allclose(triangular_correlations(theta, K, mu, g=1.7), general, atol=1e-12)


@pytest.mark.parametrize("K,mu_p,mu_s", [(3.0, 1.5, 0.4), (2.0, 0.3, 1.1), (1.0, 1.0, 1.0)])
def test_square_closed_form_equals_general(K, mu_p, mu_s):
    theta = np.linspace(0, 2 * np.pi, 73)
    general = stress_correlations(ElasticTensor.square(K, mu_p, mu_s), angles(theta))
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
    prof = angular_profiles(TENSORS_2D["oblique"], np.linspace(0, 2 * np.pi, 13))
    assert set(prof) == set(COMPONENTS)
    # C(q) = C(-q): profiles are pi-periodic.
    theta = np.linspace(0, np.pi, 7)
    a = angular_profiles(TENSORS_2D["oblique"], theta)
    b = angular_profiles(TENSORS_2D["oblique"], theta + np.pi)
    for name in COMPONENTS:
        np.testing.assert_allclose(a[name], b[name], atol=1e-12)


@pytest.mark.parametrize(
    "tensor",
    [ElasticTensor.isotropic(3.0, 1.2), ElasticTensor.square(2.0, 1.0, 0.3).rotated(0.4), ElasticTensor.oblique(5, 4, 1, 1.5, 0.3, -0.2)],
    ids=["isotropic", "rotated-square", "oblique"],
)
def test_the_same_machinery_gives_the_2d_airy_form(tensor):
    q = np.random.default_rng(2).normal(size=(2, 120)).T
    airy = stress_correlations(tensor, q, g=1.5)
    np.testing.assert_allclose(transverse_stress_correlations(tensor, q, g=1.5), airy, rtol=1e-10, atol=1e-12 * np.max(tensor.voigt))
    if tensor.is_isotropic:
        np.testing.assert_allclose(isotropic_stress_correlations(3.0, 1.2, q, g=1.5), airy, rtol=1e-11, atol=1e-13)


def test_the_airy_vector_takes_2d_wavevectors():
    np.testing.assert_array_equal(airy_vector(np.array([[1.0, 2.0]])), [[4.0, 1.0, -2.0]])
    with pytest.raises(ValueError, match=re.escape("q must have shape (..., 2) (the last axis the Cartesian components), got (3,)")):
        airy_vector(np.ones(3))


# --------------------------------------------------------------------- 3D
def test_isotropic_along_an_axis_is_plane_stress():
    K, MU = 2.5, 1.1
    E, nu = 9 * K * MU / (3 * K + MU), (3 * K - 2 * MU) / (2 * (3 * K + MU))
    C = stress_correlations(TENSORS[3]["isotropic"], np.array([0.0, 0.0, 2.0]), g=1.0)
    expected = np.zeros((6, 6))
    expected[:2, :2] = E / (1 - nu**2) * np.array([[1, nu], [nu, 1]])
    expected[5, 5] = MU
    np.testing.assert_allclose(C, expected, rtol=1e-13, atol=1e-15)
    assert np.all(C[2] == 0) and np.all(C[3] == 0) and np.all(C[4] == 0)  # exact zeros: no z index
