"""ElasticTensor: constructors, notation round trips, validation, rotation."""

import numpy as np
import pytest

from stresscorr.theory import ElasticTensor
from stresscorr.theory import notation as nt


def random_tensor(rng: np.random.Generator) -> ElasticTensor:
    """A random positive-definite oblique tensor."""
    B = rng.normal(size=(3, 3))
    return ElasticTensor(B @ B.T + 0.5 * np.eye(3))


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)


def test_isotropic_voigt_and_mandel_entries():
    t = ElasticTensor.isotropic(3.0, 2.0)
    np.testing.assert_allclose(t.voigt, [[5, 1, 0], [1, 5, 0], [0, 0, 2]])
    # The paper's tilde-E (Mandel): shear entry 2 mu.
    np.testing.assert_allclose(t.mandel, [[5, 1, 0], [1, 5, 0], [0, 0, 4]])
    assert t.bulk_modulus == pytest.approx(3.0)
    assert t.shear_modulus == pytest.approx(2.0)
    assert t.is_isotropic


def test_isotropic_tensor_is_lame_form():
    K, mu = 3.0, 2.0
    lam = K - mu
    d = np.eye(2)
    expected = lam * np.einsum("ij,kl->ijkl", d, d) + mu * (
        np.einsum("ik,jl->ijkl", d, d) + np.einsum("il,jk->ijkl", d, d)
    )
    np.testing.assert_allclose(ElasticTensor.isotropic(K, mu).tensor, expected)
    assert ElasticTensor.from_lame(lam, mu) == ElasticTensor.isotropic(K, mu)


def test_free_energy_of_square_lattice_matches_paper_form(rng):
    """f = K/2 (uxx+uyy)^2 + mu_p/2 (uxx-uyy)^2 + 2 mu_s uxy^2 = 1/2 u:E:u."""
    K, mu_p, mu_s = 4.0, 1.5, 0.7
    t = ElasticTensor.square(K, mu_p, mu_s)
    for _ in range(5):
        a = rng.normal(size=(2, 2))
        u = 0.5 * (a + a.T)
        f_tensor = 0.5 * np.einsum("ij,ijkl,kl->", u, t.tensor, u)
        f_paper = (
            K / 2 * (u[0, 0] + u[1, 1]) ** 2
            + mu_p / 2 * (u[0, 0] - u[1, 1]) ** 2
            + 2 * mu_s * u[0, 1] ** 2
        )
        assert f_tensor == pytest.approx(f_paper)
        # Voigt acts on engineering strain, Mandel on sqrt(2)-weighted strain.
        e_voigt = np.array([u[0, 0], u[1, 1], 2 * u[0, 1]])
        e_mandel = np.array([u[0, 0], u[1, 1], np.sqrt(2) * u[0, 1]])
        assert 0.5 * e_voigt @ t.voigt @ e_voigt == pytest.approx(f_paper)
        assert 0.5 * e_mandel @ t.mandel @ e_mandel == pytest.approx(f_paper)


def test_compliance_quadratic_form_is_energy(rng):
    t = random_tensor(rng)
    a = rng.normal(size=(2, 2))
    sigma = 0.5 * (a + a.T)
    u = np.einsum("ijkl,kl->ij", t.compliance("tensor"), sigma)
    np.testing.assert_allclose(np.einsum("ijkl,kl->ij", t.tensor, u), sigma, atol=1e-12)
    s_plain = np.array([sigma[0, 0], sigma[1, 1], sigma[0, 1]])
    s_mandel = s_plain * nt.MANDEL_WEIGHTS
    two_f = np.einsum("ij,ij->", sigma, u)
    assert s_plain @ t.compliance("voigt") @ s_plain == pytest.approx(two_f)
    assert s_mandel @ t.compliance("mandel") @ s_mandel == pytest.approx(two_f)


@pytest.mark.parametrize("notation", ["mandel", "voigt", "tensor"])
def test_notation_round_trip(rng, notation):
    t = random_tensor(rng)
    back = ElasticTensor.from_matrix(t.to(notation), notation=notation)
    np.testing.assert_allclose(back.mandel, t.mandel, rtol=1e-14)


def test_notation_functions_invert_each_other(rng):
    B = rng.normal(size=(3, 3))
    v = B + B.T
    np.testing.assert_allclose(nt.mandel_to_voigt(nt.voigt_to_mandel(v)), v)
    np.testing.assert_allclose(nt.tensor_to_voigt(nt.voigt_to_tensor(v)), v)
    np.testing.assert_allclose(nt.mandel_to_tensor(nt.tensor_to_mandel(nt.voigt_to_tensor(v))), nt.voigt_to_tensor(v))


def test_orthotropic_and_oblique_constructors():
    t = ElasticTensor.rectangular(C11=5.0, C22=3.0, C12=1.0, C66=1.2)
    np.testing.assert_allclose(t.voigt, [[5, 1, 0], [1, 3, 0], [0, 0, 1.2]])
    o = ElasticTensor.oblique(5.0, 3.0, 1.0, 1.2, 0.3, -0.2)
    assert o.voigt[0, 2] == pytest.approx(0.3) and o.voigt[2, 1] == pytest.approx(-0.2)
    with pytest.raises(ValueError, match="only for tensors of square or higher symmetry"):
        _ = t.bulk_modulus


def test_young_poisson_round_trip():
    K, mu = 3.0, 1.0
    Y = 4 * K * mu / (K + mu)
    nu = (K - mu) / (K + mu)
    t = ElasticTensor.from_young(Y, nu)
    assert t.bulk_modulus == pytest.approx(K)
    assert t.shear_modulus == pytest.approx(mu)
    # Uniaxial stress test of a 2D sheet: u_xx = sigma/Y, u_yy = -nu sigma/Y.
    u = t.compliance("voigt") @ np.array([1.0, 0.0, 0.0])
    assert u[0] == pytest.approx(1 / Y)
    assert u[1] == pytest.approx(-nu / Y)


def test_rotation_of_isotropic_is_identity():
    t = ElasticTensor.isotropic(2.0, 0.7)
    np.testing.assert_allclose(t.rotated(0.37).mandel, t.mandel, atol=1e-12)


def test_rotation_by_quarter_turn_swaps_axes():
    t = ElasticTensor.rectangular(C11=5.0, C22=3.0, C12=1.0, C66=1.2)
    r = t.rotated(np.pi / 2)
    np.testing.assert_allclose(r.voigt, [[3, 1, 0], [1, 5, 0], [0, 0, 1.2]], atol=1e-12)


def test_rotation_matches_mandel_orthogonal_map(rng):
    """Independent route: in Mandel form a rotation is an orthogonal 3x3 matrix."""
    t = random_tensor(rng)
    angle = 0.81
    T = nt.stress_rotation_matrix(angle)
    W = np.diag(nt.MANDEL_WEIGHTS)
    Q = W @ T @ np.linalg.inv(W)
    np.testing.assert_allclose(Q @ Q.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(t.rotated(angle).mandel, Q @ t.mandel @ Q.T, atol=1e-12)
    np.testing.assert_allclose(t.rotated(angle).rotated(-angle).mandel, t.mandel, atol=1e-12)


def test_square_lattice_rotated_by_45_degrees_exchanges_shear_moduli():
    """A 45 degree rotation maps pure shear onto simple shear: mu_p <-> mu_s."""
    t = ElasticTensor.square(4.0, 1.5, 0.6)
    r = t.rotated(np.pi / 4)
    assert r.bulk_modulus == pytest.approx(4.0)
    mu_p, mu_s = r.shear_moduli
    assert mu_p == pytest.approx(0.6)
    assert mu_s == pytest.approx(1.5)


def test_stress_rotation_matrix_rotates_tensors(rng):
    a = rng.normal(size=(2, 2))
    sigma = a + a.T
    R = nt.rotation_matrix(0.4)
    rotated = R @ sigma @ R.T
    s = np.array([sigma[0, 0], sigma[1, 1], sigma[0, 1]])
    np.testing.assert_allclose(
        nt.stress_rotation_matrix(0.4) @ s, [rotated[0, 0], rotated[1, 1], rotated[0, 1]]
    )


def test_tensor_is_immutable():
    t = ElasticTensor.isotropic(1.0, 1.0)
    with pytest.raises(ValueError, match="read-only"):
        t.mandel[0, 0] = 5.0
    with pytest.raises(AttributeError):
        t.mandel = np.eye(3)  # type: ignore[misc]


def test_caller_matrix_is_not_aliased():
    m = np.diag([1.0, 2.0, 3.0])
    t = ElasticTensor.from_matrix(m)
    m[0, 0] = 100.0
    assert t.mandel[0, 0] == 1.0


# --------------------------------------------------------------------- validation
def test_non_positive_definite_rejected():
    with pytest.raises(ValueError, match="not positive definite"):
        ElasticTensor.from_matrix([[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]], notation="voigt")


def test_negative_modulus_rejected():
    with pytest.raises(ValueError, match=r"mu must be a finite number > 0, got -1\.0"):
        ElasticTensor.isotropic(1.0, -1.0)
    with pytest.raises(ValueError, match="mu_s must be a finite number > 0"):
        ElasticTensor.square(1.0, 1.0, 0.0)


def test_non_symmetric_rejected():
    with pytest.raises(ValueError, match="not symmetric"):
        ElasticTensor.from_matrix([[2.0, 0.5, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 1.0]])
    t = ElasticTensor.isotropic(1.0, 1.0).tensor
    t[0, 1, 0, 0] += 0.3  # breaks the minor symmetry only
    with pytest.raises(ValueError, match="minor symmetry"):
        ElasticTensor.from_matrix(t, notation="tensor")


def test_nan_and_shape_rejected():
    with pytest.raises(ValueError, match="non-finite"):
        ElasticTensor.from_matrix(np.full((3, 3), np.nan))
    with pytest.raises(ValueError, match=r"shape \(3, 3\)"):
        ElasticTensor.from_matrix(np.eye(2))
    with pytest.raises(ValueError, match=r"unknown notation 'kelvin'; choose one of 'mandel', 'voigt', 'tensor'"):
        ElasticTensor.from_matrix(np.eye(3), notation="kelvin")


def test_poisson_ratio_out_of_range():
    with pytest.raises(ValueError, match=r"Poisson ratio must lie in \(-1, 1\), got 1.0"):
        ElasticTensor.from_young(1.0, 1.0)
