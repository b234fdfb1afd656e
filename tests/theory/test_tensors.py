"""ElasticTensor in 2D and 3D: constructors, notation round trips, validation, rotation, value semantics.

What holds in both dimensions is one test parametrised over ``dim``; the constructors and
moduli of one dimension (the square lattice, the 2D angle, the cubic solid) have their own.
"""

import pickle
import re

import numpy as np
import pytest
from theory_cases import DIMS, TENSORS, plain_of, random_rotations

from stresscorr.theory import ElasticTensor
from stresscorr.theory import notation as nt

K3, MU3 = 2.5, 1.1  # the 3D isotropic solid of the 3D tests


def random_tensor(rng: np.random.Generator) -> ElasticTensor:
    """A random positive-definite oblique tensor."""
    B = rng.normal(size=(3, 3))
    return ElasticTensor(B @ B.T + 0.5 * np.eye(3))


# --------------------------------------------------------------------- any dimension
@pytest.mark.parametrize("dim", DIMS)
def test_isotropic_tensor_is_lame_form(dim):
    K, mu = 3.0, 2.0
    lam = K - 2 * mu / dim
    d = np.eye(dim)
    expected = lam * np.einsum("ij,kl->ijkl", d, d) + mu * (
        np.einsum("ik,jl->ijkl", d, d) + np.einsum("il,jk->ijkl", d, d)
    )
    np.testing.assert_allclose(ElasticTensor.isotropic(K, mu, dim=dim).tensor, expected, rtol=1e-14)
    assert ElasticTensor.from_lame(lam, mu, dim=dim) == ElasticTensor.isotropic(K, mu, dim=dim)


@pytest.mark.parametrize("dim", DIMS)
def test_compliance_quadratic_form_is_energy(dim, random_tensor, rng):
    t = random_tensor
    a = rng.normal(size=(dim, dim))
    sigma = 0.5 * (a + a.T)
    u = np.einsum("ijkl,kl->ij", t.compliance("tensor"), sigma)
    np.testing.assert_allclose(np.einsum("ijkl,kl->ij", t.tensor, u), sigma, atol=1e-12)
    s_plain = plain_of(sigma)
    s_mandel = s_plain * nt.notation(dim).mandel_weights
    two_f = np.einsum("ij,ij->", sigma, u)
    assert s_plain @ t.compliance("voigt") @ s_plain == pytest.approx(two_f)
    assert s_mandel @ t.compliance("mandel") @ s_mandel == pytest.approx(two_f)
    np.testing.assert_allclose(np.linalg.inv(t.compliance("voigt")), t.voigt, rtol=1e-10)
    np.testing.assert_allclose(t.compliance("mandel"), np.linalg.inv(t.mandel), rtol=1e-12)


@pytest.mark.parametrize("notation", ["mandel", "voigt", "tensor"])
@pytest.mark.parametrize("dim", DIMS)
def test_notation_round_trip(dim, random_tensor, notation):
    t = random_tensor
    back = ElasticTensor.from_matrix(t.to(notation), notation=notation)
    assert back.dim == dim
    tol = {2: dict(rtol=1e-14), 3: dict(rtol=1e-13, atol=1e-14)}[dim]
    np.testing.assert_allclose(back.mandel, t.mandel, **tol)


def test_the_size_of_the_matrix_is_the_dimension():
    """One class: a 3x3 (or (2, 2, 2, 2)) matrix is a 2D tensor, a 6x6 (or (3, 3, 3, 3)) a 3D one."""
    assert ElasticTensor(np.eye(3)).dim == 2 and ElasticTensor(np.eye(6)).dim == 3
    for notation in ("mandel", "voigt"):
        assert ElasticTensor.from_matrix(np.eye(3), notation=notation).dim == 2
        assert ElasticTensor.from_matrix(np.eye(6), notation=notation).dim == 3
    assert ElasticTensor.from_matrix(ElasticTensor.isotropic(1.0, 1.0, dim=3).tensor, notation="tensor").dim == 3
    # a matrix of neither size gets the 2D text (it names what was expected)
    with pytest.raises(ValueError, match=re.escape("Mandel matrix must have shape (3, 3), got (5, 5)")):
        ElasticTensor(np.eye(5))
    with pytest.raises(ValueError, match=re.escape("a 'voigt' matrix must have shape (3, 3), got (5, 5)")):
        ElasticTensor.from_matrix(np.eye(5), notation="voigt")
    with pytest.raises(ValueError, match=re.escape("a 'tensor' must have shape (2, 2, 2, 2), got (3, 3, 3, 2)")):
        ElasticTensor.from_matrix(np.ones((3, 3, 3, 2)), notation="tensor")
    with pytest.raises(ValueError, match=re.escape("dim must be 2 or 3, got 4")):
        ElasticTensor.isotropic(1.0, 1.0, dim=4)


def _n(dim):
    return nt.notation(dim).n_components


def _broken_minor_symmetry(dim):
    t = ElasticTensor.isotropic(1.0, 1.0, dim=dim).tensor
    t[0, 1, 0, 0] += 0.3  # breaks the minor symmetry only
    return t


#: (id, call of dim, exception, message of dim): the same refusals in both dimensions.
VALIDATION = [
    ("non-finite", lambda d: ElasticTensor(np.diag([1.0] * (_n(d) - 1) + [np.nan])), ValueError,
     lambda d: "elastic tensor has non-finite entries"),
    ("all NaN", lambda d: ElasticTensor.from_matrix(np.full((_n(d),) * 2, np.nan)), ValueError,
     lambda d: "non-finite"),
    ("not symmetric", lambda d: ElasticTensor(np.eye(_n(d)) + np.triu(np.ones((_n(d),) * 2), 1)), ValueError,
     lambda d: "elastic tensor is not symmetric"),
    ("not positive definite", lambda d: ElasticTensor(np.diag([1.0] * (_n(d) - 1) + [-1.0])), ValueError,
     lambda d: "elastic tensor is not positive definite"),
    ("K < 0", lambda d: ElasticTensor.isotropic(-1.0, 1.0, dim=d), ValueError,
     lambda d: "K must be a finite number > 0, got -1.0"),
    ("mu < 0", lambda d: ElasticTensor.isotropic(1.0, -1.0, dim=d), ValueError,
     lambda d: "mu must be a finite number > 0, got -1.0"),
    ("Poisson ratio", lambda d: ElasticTensor.from_young(1.0, {2: 1.0, 3: 0.5}[d], dim=d), ValueError,
     lambda d: {2: "a 2D Poisson ratio must lie in (-1, 1), got 1.0", 3: "a 3D Poisson ratio must lie in (-1, 1/2), got 0.5"}[d]),
    ("Lame", lambda d: ElasticTensor.from_lame(-1.0, 1.0, dim=d), ValueError,
     lambda d: {2: "Lame constants need lam + mu > 0", 3: "Lame constants need lam + 2 mu / 3 > 0"}[d]),
    ("unknown notation", lambda d: ElasticTensor.from_matrix(np.eye(_n(d)), notation="kelvin"), ValueError,
     lambda d: "unknown notation 'kelvin'; choose one of 'mandel', 'voigt', 'tensor'"),
    ("tensor minor symmetry", lambda d: ElasticTensor.from_matrix(_broken_minor_symmetry(d), notation="tensor"), ValueError,
     lambda d: "minor symmetry"),
    ("tensor of no symmetry", lambda d: ElasticTensor.from_matrix(np.arange(float(d**4)).reshape((d,) * 4), notation="tensor"),
     ValueError, lambda d: "elastic tensor is not symmetric (minor symmetry"),
    ("bulk modulus", lambda d: ElasticTensor.oblique(5.0, 3.0, 1.0, 1.2, 0.3, -0.2).bulk_modulus if d == 2
     else TENSORS[3]["triclinic"].bulk_modulus, ValueError,
     lambda d: "the bulk modulus is defined here only for tensors of "
               + {2: "square", 3: "cubic"}[d] + " or higher symmetry in this frame"),
]


@pytest.mark.parametrize("case, call, exc, message", VALIDATION, ids=[c[0] for c in VALIDATION])
@pytest.mark.parametrize("dim", DIMS)
def test_validation_in_every_dimension(dim, case, call, exc, message):
    with pytest.raises(exc, match=re.escape(message(dim))):
        call(dim)


@pytest.mark.parametrize("dim", DIMS)
def test_value_semantics(dim):
    make = {2: lambda: ElasticTensor.rectangular(5.0, 5.0, 1.5, 0.6), 3: lambda: ElasticTensor.cubic(5.0, 1.5, 0.6)}[dim]
    t = make()
    assert t.dim == dim
    assert t == make() and hash(t) == hash(make())
    assert pickle.loads(pickle.dumps(t)) == t
    other = ElasticTensor.isotropic(1.0, 1.0, dim=5 - dim)  # the other dimension
    assert t != other and other != t
    prefix = {2: "ElasticTensor(voigt=[[5. , 1.5, 0. ]", 3: "ElasticTensor(voigt=[[5. , 1.5, 1.5, 0. , 0. , 0. ]"}[dim]
    assert repr(t).startswith(prefix)
    with pytest.raises(ValueError, match="read-only"):
        t.mandel[0, 0] = 5.0
    with pytest.raises(AttributeError):
        t.mandel = np.eye(_n(dim))  # type: ignore[misc]


@pytest.mark.parametrize("dim", DIMS)
def test_caller_matrix_is_not_aliased(dim):
    m = np.diag(np.arange(1.0, _n(dim) + 1))
    t = ElasticTensor.from_matrix(m)
    m[0, 0] = 100.0
    assert t.mandel[0, 0] == 1.0


@pytest.mark.parametrize("dim", DIMS)
def test_rotations_compose_invert_and_leave_isotropy_invariant(dim, random_tensor):
    t = random_tensor
    R1, R2 = random_rotations(dim, 2, seed=4)
    np.testing.assert_allclose(t.rotated(R1).rotated(R2).mandel, t.rotated(R2 @ R1).mandel, rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(t.rotated(R1).rotated(R1.T).mandel, t.mandel, atol=1e-12)
    iso = ElasticTensor.isotropic(K3, MU3, dim=dim)
    np.testing.assert_allclose(iso.rotated(R1).mandel, iso.mandel, atol=1e-13)
    # in the orthonormal (Mandel) basis a rotation is an orthogonal n x n matrix
    W = np.diag(nt.notation(dim).mandel_weights)
    Q = W @ nt.stress_transformation(R1) @ np.linalg.inv(W)
    np.testing.assert_allclose(Q @ Q.T, np.eye(_n(dim)), atol=1e-12)
    np.testing.assert_allclose(t.rotated(R1).mandel, Q @ t.mandel @ Q.T, atol=1e-12)


def test_a_2d_rotation_by_an_angle_is_the_rotation_by_its_matrix(rng):
    t = random_tensor(rng)
    for angle in (0.81, -2.3):
        np.testing.assert_allclose(t.rotated(angle).mandel, t.rotated(nt.rotation_matrix(angle)).mandel, atol=1e-13)
    with pytest.raises(ValueError, match=re.escape("rotation matrix R must have shape (3, 3), got ()")):
        ElasticTensor.isotropic(1.0, 1.0, dim=3).rotated(0.3)  # an angle turns a 2D tensor only


@pytest.mark.parametrize(
    "R, message",
    [
        (lambda d: np.eye(5 - d), lambda d: f"rotation matrix R must have shape ({d}, {d}), got ({5 - d}, {5 - d})"),
        (lambda d: 2 * np.eye(d), lambda d: "R must be a rotation matrix: R R^T differs from the identity by 3"),
        (lambda d: np.diag([1.0] * (d - 1) + [-1.0]), lambda d: "R must be a proper rotation (det R = +1), got det R = -1: a reflection"),
        (lambda d: np.full((d, d), np.nan), lambda d: "rotation matrix R has non-finite entries"),
    ],
    ids=["other dimension", "not orthogonal", "reflection", "NaN"],
)
@pytest.mark.parametrize("dim", DIMS)
def test_rotated_refuses_what_is_not_a_rotation(dim, R, message):
    with pytest.raises(ValueError, match=re.escape(message(dim))):
        ElasticTensor.isotropic(1.0, 1.0, dim=dim).rotated(R(dim))


# --------------------------------------------------------------------- 2D
def test_isotropic_voigt_and_mandel_entries():
    t = ElasticTensor.isotropic(3.0, 2.0)
    np.testing.assert_allclose(t.voigt, [[5, 1, 0], [1, 5, 0], [0, 0, 2]])
    # The paper's tilde-E (Mandel): shear entry 2 mu.
    np.testing.assert_allclose(t.mandel, [[5, 1, 0], [1, 5, 0], [0, 0, 4]])
    assert t.bulk_modulus == pytest.approx(3.0)
    assert t.shear_modulus == pytest.approx(2.0)
    assert t.is_isotropic
    assert t.dim == 2 and not t.is_cubic
    with pytest.raises(ValueError, match=re.escape("cubic constants are defined only for 3D tensors of cubic or higher symmetry")):
        t.cubic_constants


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


def test_non_positive_definite_rejected():
    with pytest.raises(ValueError, match="not positive definite"):
        ElasticTensor.from_matrix([[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]], notation="voigt")


def test_square_moduli_rejected():
    with pytest.raises(ValueError, match="mu_s must be a finite number > 0"):
        ElasticTensor.square(1.0, 1.0, 0.0)


def test_non_symmetric_voigt_matrix_rejected():
    with pytest.raises(ValueError, match="not symmetric"):
        ElasticTensor.from_matrix([[2.0, 0.5, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 1.0]])


def test_2d_shape_rejected():
    with pytest.raises(ValueError, match=r"shape \(3, 3\)"):
        ElasticTensor.from_matrix(np.eye(2))


# --------------------------------------------------------------------- 3D
def test_isotropic_3d_entries_moduli_and_young():
    t = ElasticTensor.isotropic(K3, MU3, dim=3)
    lam = K3 - 2 * MU3 / 3
    np.testing.assert_allclose(np.diag(t.voigt), [lam + 2 * MU3] * 3 + [MU3] * 3, rtol=1e-14)
    np.testing.assert_allclose(np.diag(t.mandel)[3:], [2 * MU3] * 3, rtol=1e-14)
    assert t.dim == 3 and t.is_isotropic and t.is_cubic
    assert t.bulk_modulus == pytest.approx(K3) and t.shear_modulus == pytest.approx(MU3)
    E, nu = 9 * K3 * MU3 / (3 * K3 + MU3), (3 * K3 - 2 * MU3) / (2 * (3 * K3 + MU3))
    np.testing.assert_allclose(ElasticTensor.from_young(E, nu, dim=3).mandel, t.mandel, rtol=1e-13)


def test_cubic_constants_energy_and_symmetry(rng=np.random.default_rng(3)):
    C11, C12, C44 = 5.0, 1.5, 0.6
    t = ElasticTensor.cubic(C11, C12, C44)
    assert t.cubic_constants == (C11, C12, C44) and t.is_cubic and not t.is_isotropic
    assert t.bulk_modulus == pytest.approx((C11 + 2 * C12) / 3)
    assert t.shear_moduli == pytest.approx(((C11 - C12) / 2, C44))
    with pytest.raises(ValueError, match="the shear modulus is defined only for an isotropic tensor"):
        t.shear_modulus
    a = rng.normal(size=(3, 3))
    u = 0.5 * (a + a.T)
    f = (
        C11 / 2 * (u[0, 0] ** 2 + u[1, 1] ** 2 + u[2, 2] ** 2)
        + C12 * (u[0, 0] * u[1, 1] + u[1, 1] * u[2, 2] + u[2, 2] * u[0, 0])
        + 2 * C44 * (u[1, 2] ** 2 + u[0, 2] ** 2 + u[0, 1] ** 2)
    )
    engineering = np.array([u[0, 0], u[1, 1], u[2, 2], 2 * u[1, 2], 2 * u[0, 2], 2 * u[0, 1]])
    assert 0.5 * np.einsum("ij,ijkl,kl->", u, t.tensor, u) == pytest.approx(f)
    assert 0.5 * engineering @ t.voigt @ engineering == pytest.approx(f)
    # the 24 rotations of the cube leave it unchanged; a generic rotation does not
    for axis in np.eye(3):
        np.testing.assert_allclose(t.rotated(nt.axis_rotation(axis, np.pi / 2)).mandel, t.mandel, atol=1e-13)
    turned = t.rotated(nt.axis_rotation([0, 0, 1], np.pi / 4))
    assert not turned.is_cubic
    # along [110] the cubic C11' = (C11 + C12)/2 + C44
    assert turned.voigt[0, 0] == pytest.approx((C11 + C12) / 2 + C44)
    with pytest.raises(ValueError, match=re.escape("cubic constants are defined only for 3D tensors of cubic or higher symmetry")):
        turned.cubic_constants


@pytest.mark.parametrize(
    "call, exc, message",
    [
        (lambda: ElasticTensor.cubic(1.0, 2.0, 1.0), ValueError, "elastic tensor is not positive definite"),
        (lambda: ElasticTensor.cubic(1.0, -0.6, 1.0), ValueError, "elastic tensor is not positive definite"),
        (lambda: ElasticTensor.cubic(5.0, "1", 1.0), TypeError, "C12 must be a real number"),
    ],
    ids=["C12 > C11", "C11 + 2 C12 < 0", "C12 text"],
)
def test_cubic_constants_refused(call, exc, message):
    with pytest.raises(exc, match=re.escape(message)):
        call()
