"""3D theory: ElasticTensor3D, the restriction to divergence-free stresses, its closed form, the thermal part.

Every prediction is computed at least two independent ways: the projector restriction
(``stress_correlations``), the Gaussian conditioning (``frozen_stress_correlations``) and,
for an isotropic solid, the closed form in ``P = 1 - q q / q^2``; the same machinery gives
the 2D (Airy) result.
"""

from __future__ import annotations

import pickle
import re

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from stresscorr.theory import (
    ElasticTensor,
    ElasticTensor3D,
    isotropic_stress_correlations,
    stress_correlations,
    transverse_projector,
    transverse_stress_correlations,
)
from stresscorr.theory import notation as nt
from stresscorr.theory.ensembles import (
    frozen_stress_correlations,
    gradient_operator,
    local_stress_covariance,
    thermal_stress_correlations,
)

K, MU = 2.5, 1.1


def random_tensor3d(rng: np.random.Generator) -> ElasticTensor3D:
    """A random positive-definite triclinic tensor (21 independent constants)."""
    B = rng.normal(size=(6, 6))
    return ElasticTensor3D(B @ B.T + 0.5 * np.eye(6))


def random_rotations(n: int, seed: int) -> np.ndarray:
    return Rotation.random(n, random_state=seed).as_matrix()


TENSORS = {
    "isotropic": ElasticTensor3D.isotropic(K, MU),
    "cubic": ElasticTensor3D.cubic(5.0, 1.5, 0.6),  # Zener ratio 0.34
    "rotated-cubic": ElasticTensor3D.cubic(5.0, 3.0, 2.4).rotated(nt.axis_rotation([1.0, 2.0, 3.0], 0.8)),
    "triclinic": random_tensor3d(np.random.default_rng(11)),
}


@pytest.fixture
def q():
    rng = np.random.default_rng(5)
    return rng.normal(size=(3, 150)) * rng.uniform(0.01, 10.0, size=150)


def divergence(C, *q):
    """B^T C: zero for a transverse (force-balanced) ensemble."""
    return np.einsum("...ji,...jk->...ik", gradient_operator(*q), C)


def plain_of(sigma):
    """Plain Voigt vector (xx, yy, zz, yz, xz, xy) of symmetric 3x3 tensors (..., 3, 3)."""
    return np.stack([sigma[..., i, j] for i, j in nt.notation(3).pairs], axis=-1)


# ---------------------------------------------------------------------------- tensors
def test_isotropic_voigt_mandel_and_lame_form():
    t = ElasticTensor3D.isotropic(K, MU)
    lam = K - 2 * MU / 3
    d = np.eye(3)
    expected = lam * np.einsum("ij,kl->ijkl", d, d) + MU * (np.einsum("ik,jl->ijkl", d, d) + np.einsum("il,jk->ijkl", d, d))
    np.testing.assert_allclose(t.tensor, expected, rtol=1e-14)
    np.testing.assert_allclose(np.diag(t.voigt), [lam + 2 * MU] * 3 + [MU] * 3, rtol=1e-14)
    np.testing.assert_allclose(np.diag(t.mandel)[3:], [2 * MU] * 3, rtol=1e-14)
    assert t.dim == 3 and t.is_isotropic and t.is_cubic
    assert t.bulk_modulus == pytest.approx(K) and t.shear_modulus == pytest.approx(MU)
    assert ElasticTensor3D.from_lame(lam, MU) == t
    E, nu = 9 * K * MU / (3 * K + MU), (3 * K - 2 * MU) / (2 * (3 * K + MU))
    np.testing.assert_allclose(ElasticTensor3D.from_young(E, nu).mandel, t.mandel, rtol=1e-13)


def test_cubic_constants_energy_and_symmetry(rng=np.random.default_rng(3)):
    C11, C12, C44 = 5.0, 1.5, 0.6
    t = ElasticTensor3D.cubic(C11, C12, C44)
    assert t.cubic_constants == (C11, C12, C44) and t.is_cubic and not t.is_isotropic
    assert t.bulk_modulus == pytest.approx((C11 + 2 * C12) / 3)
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


def test_from_matrix_round_trips_and_agrees_between_notations():
    t = random_tensor3d(np.random.default_rng(1))
    for notation in ("mandel", "voigt", "tensor"):
        again = ElasticTensor3D.from_matrix(t.to(notation), notation=notation)
        np.testing.assert_allclose(again.mandel, t.mandel, rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(np.linalg.inv(t.compliance("voigt")), t.voigt, rtol=1e-10)
    np.testing.assert_allclose(t.compliance("mandel"), np.linalg.inv(t.mandel), rtol=1e-12)
    # u_ij = S_ijkl sigma_kl inverts sigma_ij = E_ijkl u_kl
    a = np.random.default_rng(2).normal(size=(3, 3))
    u = a + a.T
    sigma = np.einsum("ijkl,kl->ij", t.tensor, u)
    np.testing.assert_allclose(np.einsum("ijkl,kl->ij", t.compliance("tensor"), sigma), u, rtol=1e-9, atol=1e-12)


def test_value_semantics():
    t = ElasticTensor3D.cubic(5.0, 1.5, 0.6)
    assert t == ElasticTensor3D.cubic(5.0, 1.5, 0.6) and hash(t) == hash(ElasticTensor3D.cubic(5.0, 1.5, 0.6))
    assert pickle.loads(pickle.dumps(t)) == t
    assert t != ElasticTensor.isotropic(1.0, 1.0) and ElasticTensor.isotropic(1.0, 1.0) != t
    assert repr(t).startswith("ElasticTensor3D(voigt=[[5. , 1.5, 1.5, 0. , 0. , 0. ]")
    with pytest.raises(ValueError, match="read-only"):
        t.mandel[0, 0] = 1.0


@pytest.mark.parametrize(
    "call, exc, message",
    [
        (lambda: ElasticTensor3D(np.eye(3)), ValueError, r"Mandel matrix must have shape (6, 6), got (3, 3)"),
        (lambda: ElasticTensor3D(np.diag([1, 1, 1, 1, 1, np.nan])), ValueError, "elastic tensor has non-finite entries"),
        (lambda: ElasticTensor3D(np.eye(6) + np.triu(np.ones((6, 6)), 1)), ValueError, "elastic tensor is not symmetric"),
        (lambda: ElasticTensor3D(np.diag([1, 1, 1, 1, 1, -1.0])), ValueError, "elastic tensor is not positive definite"),
        (lambda: ElasticTensor3D.cubic(1.0, 2.0, 1.0), ValueError, "elastic tensor is not positive definite"),
        (lambda: ElasticTensor3D.cubic(1.0, -0.6, 1.0), ValueError, "elastic tensor is not positive definite"),
        (lambda: ElasticTensor3D.isotropic(-1.0, 1.0), ValueError, "K must be a finite number > 0, got -1.0"),
        (lambda: ElasticTensor3D.from_young(1.0, 0.5), ValueError, "a 3D Poisson ratio must lie in (-1, 1/2), got 0.5"),
        (lambda: ElasticTensor3D.from_lame(-1.0, 1.0), ValueError, "Lame constants need lam + 2 mu / 3 > 0"),
        (lambda: ElasticTensor3D.from_matrix(np.eye(6), notation="engineering"), ValueError,
         "unknown notation 'engineering'; choose one of 'mandel', 'voigt', 'tensor'"),
        (lambda: ElasticTensor3D.from_matrix(np.eye(3), notation="voigt"), ValueError,
         "a 'voigt' matrix must have shape (6, 6), got (3, 3)"),
        (lambda: ElasticTensor3D.from_matrix(np.ones((2, 2, 2, 2)), notation="tensor"), ValueError,
         "a 'tensor' must have shape (3, 3, 3, 3), got (2, 2, 2, 2)"),
        (lambda: ElasticTensor3D.from_matrix(np.arange(81.0).reshape(3, 3, 3, 3), notation="tensor"), ValueError,
         "elastic tensor is not symmetric (minor symmetry"),
        (lambda: ElasticTensor3D.cubic(5.0, "1", 1.0), TypeError, "C12 must be a real number"),
    ],
)
def test_validation_as_in_2d(call, exc, message):
    with pytest.raises(exc, match=re.escape(message)):
        call()


@pytest.mark.parametrize(
    "R, message",
    [
        (np.eye(2), r"rotation matrix R must have shape (3, 3), got (2, 2)"),
        (2 * np.eye(3), "R must be a rotation matrix: R R^T differs from the identity by 3"),
        (np.diag([1.0, 1.0, -1.0]), "R must be a proper rotation (det R = +1), got det R = -1: a reflection"),
        (np.full((3, 3), np.nan), "rotation matrix R has non-finite entries"),
    ],
)
def test_rotated_refuses_what_is_not_a_rotation(R, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        ElasticTensor3D.isotropic(1.0, 1.0).rotated(R)


def test_rotations_compose_and_isotropy_is_invariant():
    t = TENSORS["triclinic"]
    R1, R2 = random_rotations(2, seed=4)
    np.testing.assert_allclose(t.rotated(R1).rotated(R2).mandel, t.rotated(R2 @ R1).mandel, rtol=1e-11, atol=1e-12)
    iso = TENSORS["isotropic"]
    np.testing.assert_allclose(iso.rotated(R1).mandel, iso.mandel, atol=1e-13)


def test_axis_rotation_and_stress_transformation():
    R = nt.axis_rotation([1.0, 1.0, 1.0], 2 * np.pi / 3)  # cyclic x -> y -> z
    np.testing.assert_allclose(R, [[0, 0, 1], [1, 0, 0], [0, 1, 0]], atol=1e-15)
    for R in random_rotations(5, seed=8):
        a = np.random.default_rng(0).normal(size=(3, 3))
        sigma = a + a.T
        np.testing.assert_allclose(nt.stress_transformation(R) @ plain_of(sigma), plain_of(R @ sigma @ R.T), rtol=1e-12, atol=1e-14)
    for phi in (0.3, -2.0):
        np.testing.assert_allclose(nt.stress_transformation(nt.rotation_matrix(phi)), nt.stress_rotation_matrix(phi), atol=1e-15)
    with pytest.raises(ValueError, match=r"axis must be a finite non-zero 3-vector, got \[0.0, 0.0, 0.0\]"):
        nt.axis_rotation([0, 0, 0], 1.0)
    with pytest.raises(ValueError, match=r"rotation matrix must have shape \(2, 2\) or \(3, 3\), got \(4, 4\)"):
        nt.stress_transformation(np.eye(4))


# ---------------------------------------------------------------------------- frozen (stress-only) ensemble
def test_shape_symmetry_zero_and_homogeneity(q):
    t = TENSORS["triclinic"]
    qx, qy, qz = (c.reshape(10, 15) for c in q)
    C = stress_correlations(t, qx, qy, qz, g=1.7)
    assert C.shape == (10, 15, 6, 6)
    np.testing.assert_array_equal(C, np.swapaxes(C, -1, -2))
    np.testing.assert_allclose(stress_correlations(t, 3.3 * qx, 3.3 * qy, 3.3 * qz, g=1.7), C, rtol=1e-10, atol=1e-13)
    np.testing.assert_allclose(stress_correlations(t, qx, qy, qz, g=3.4), 2 * C, rtol=1e-13)
    assert np.all(stress_correlations(t, 0.0, 0.0, 0.0) == 0.0)
    # broadcasting: a (5, 1, 1) x (1, 4, 1) x (1, 1, 3) grid
    g = stress_correlations(t, np.ones((5, 1, 1)), np.arange(4.0)[None, :, None], np.arange(3.0)[None, None, :])
    assert g.shape == (5, 4, 3, 6, 6)


@pytest.mark.parametrize("name", TENSORS)
def test_transverse_rank_three_and_positive(name, q):
    t = TENSORS[name]
    C = stress_correlations(t, *q)
    scale = np.max(np.abs(t.voigt)) * np.max(np.abs(q))
    assert np.max(np.abs(divergence(C, *q))) < 1e-12 * scale
    ev = np.linalg.eigvalsh(C)  # plain components: positive semi-definite of rank 6 - 3 = 3
    assert np.all(ev[:, :3] < 1e-12 * ev[:, 3:].max()) and np.all(ev[:, 3:] > 0)


@pytest.mark.parametrize("name", TENSORS)
def test_restriction_equals_conditioning(name, q):
    """Projector restriction g Pi (Pi S Pi)^+ Pi and conditioning g [V - V B (B^T V B)^-1 B^T V] agree."""
    t = TENSORS[name]
    np.testing.assert_allclose(
        stress_correlations(t, *q, g=2.0), frozen_stress_correlations(t, *q, g=2.0), rtol=1e-9, atol=1e-11 * np.max(t.voigt)
    )


def test_isotropic_closed_form_in_p():
    rng = np.random.default_rng(9)
    q = rng.normal(size=(3, 100))
    general = stress_correlations(TENSORS["isotropic"], *q, g=0.8)
    closed = isotropic_stress_correlations(K, MU, *q, g=0.8)
    np.testing.assert_allclose(closed, general, rtol=1e-11, atol=1e-13)
    # written out in P, straight from the formula: 2 g mu [P_ik P_jl sym + lam/(lam + 2 mu) P_ij P_kl]
    P = transverse_projector(*q)
    lam = K - 2 * MU / 3
    full = 2 * 0.8 * MU * (
        0.5 * (np.einsum("nik,njl->nijkl", P, P) + np.einsum("nil,njk->nijkl", P, P))
        + lam / (lam + 2 * MU) * np.einsum("nij,nkl->nijkl", P, P)
    )
    pairs = nt.notation(3).pairs
    for a, (i, j) in enumerate(pairs):
        for b, (k, l) in enumerate(pairs):
            np.testing.assert_allclose(general[:, a, b], full[:, i, j, k, l], rtol=1e-11, atol=1e-13)


def test_isotropic_along_an_axis_is_plane_stress():
    E, nu = 9 * K * MU / (3 * K + MU), (3 * K - 2 * MU) / (2 * (3 * K + MU))
    C = stress_correlations(TENSORS["isotropic"], 0.0, 0.0, 2.0, g=1.0)
    expected = np.zeros((6, 6))
    expected[:2, :2] = E / (1 - nu**2) * np.array([[1, nu], [nu, 1]])
    expected[5, 5] = MU
    np.testing.assert_allclose(C, expected, rtol=1e-13, atol=1e-15)
    assert np.all(C[2] == 0) and np.all(C[3] == 0) and np.all(C[4] == 0)  # exact zeros: no z index


@pytest.mark.parametrize("name", TENSORS)
def test_rotation_covariance(name, q):
    """C_{R E}(R q) = T(R) C_E(q) T(R)^T for random rotations."""
    t = TENSORS[name]
    for R in random_rotations(4, seed=21):
        T = nt.stress_transformation(R)
        expected = T @ stress_correlations(t, *q, g=1.0) @ T.T
        Rq = R @ q
        np.testing.assert_allclose(stress_correlations(t.rotated(R), *Rq, g=1.0), expected, rtol=1e-9, atol=1e-11 * np.max(t.voigt))


@pytest.mark.parametrize(
    "tensor",
    [ElasticTensor.isotropic(3.0, 1.2), ElasticTensor.square(2.0, 1.0, 0.3).rotated(0.4), ElasticTensor.oblique(5, 4, 1, 1.5, 0.3, -0.2)],
)
def test_the_same_machinery_gives_the_2d_airy_form(tensor):
    rng = np.random.default_rng(2)
    q = rng.normal(size=(2, 120))
    airy = stress_correlations(tensor, *q, g=1.5)
    np.testing.assert_allclose(transverse_stress_correlations(tensor, *q, g=1.5), airy, rtol=1e-10, atol=1e-12 * np.max(tensor.voigt))
    if tensor.is_isotropic:
        np.testing.assert_allclose(isotropic_stress_correlations(3.0, 1.2, *q, g=1.5), airy, rtol=1e-11, atol=1e-13)


def test_wavevector_and_tensor_errors():
    t3, t2 = TENSORS["isotropic"], ElasticTensor.isotropic(1.0, 1.0)
    with pytest.raises(TypeError, match=re.escape("a 3D tensor needs three wavevector components: stress_correlations(tensor, qx, qy, qz)")):
        stress_correlations(t3, 1.0, 0.0)
    with pytest.raises(TypeError, match=re.escape("a 2D tensor takes two wavevector components (qx, qy), got qz as well")):
        stress_correlations(t2, 1.0, 0.0, 0.0)
    with pytest.raises(TypeError, match="tensor must be an ElasticTensor, got ndarray"):
        stress_correlations(np.eye(6), 1.0, 0.0, 0.0)
    with pytest.raises(ValueError, match=re.escape("qx, qy and qz must broadcast together, got shapes (2,), (3,) and (1,)")):
        stress_correlations(t3, np.ones(2), np.ones(3), np.ones(1))
    with pytest.raises(ValueError, match=re.escape("qx, qy and qz must be finite; qz[1] = nan")):
        stress_correlations(t3, np.ones(2), np.ones(2), np.array([1.0, np.nan]))
    with pytest.raises(TypeError, match="a 3D tensor takes 3 wavevector components, got 2"):
        frozen_stress_correlations(t3, 1.0, 0.0)
    with pytest.raises(TypeError, match="a 2D tensor takes 2 wavevector components, got 3"):
        thermal_stress_correlations(t2, 1.0, 0.0, 0.0, kT=1.0)
    # the 2D messages of the dimension-free check are those of the 2D functions
    for bad in ((np.ones(2), np.ones(3)), (np.ones(2), np.array([1.0, np.inf]))):
        with pytest.raises(ValueError) as airy:
            stress_correlations(t2, *bad)
        with pytest.raises(ValueError) as general:
            gradient_operator(*bad)
        assert str(airy.value) == str(general.value)


# ---------------------------------------------------------------------------- thermal ensemble
def test_gradient_operator_rows():
    B = gradient_operator(1.0, 2.0, 3.0)
    np.testing.assert_array_equal(B, [[1, 0, 0], [0, 2, 0], [0, 0, 3], [0, 3, 2], [3, 0, 1], [2, 1, 0]])
    # e = i B u is the engineering strain of u exp(i q.r); i B^T s the divergence
    rng = np.random.default_rng(4)
    q, u = rng.normal(size=3), rng.normal(size=3)
    grad = np.outer(q, u)  # d_i u_j -> i q_i u_j
    strain = 0.5 * (grad + grad.T)
    np.testing.assert_allclose(gradient_operator(*q) @ u, plain_of(strain) * [1, 1, 1, 2, 2, 2], rtol=1e-14)
    a = rng.normal(size=(3, 3))
    s = a + a.T
    np.testing.assert_allclose(gradient_operator(*q).T @ plain_of(s), s @ q, rtol=1e-13)


def test_isotropic_thermal_closed_form():
    kT = 0.3
    rng = np.random.default_rng(12)
    q = rng.normal(size=(3, 80))
    C = thermal_stress_correlations(TENSORS["isotropic"], *q, kT=kT)
    lam = K - 2 * MU / 3
    qh = q.T / np.linalg.norm(q, axis=0)[:, None]
    P = np.eye(3) - qh[:, :, None] * qh[:, None, :]
    L = lam * np.eye(3) + 2 * MU * qh[:, :, None] * qh[:, None, :]
    full = kT / (lam + 2 * MU) * np.einsum("nij,nkl->nijkl", L, L) + kT * MU * (
        np.einsum("ni,nk,njl->nijkl", qh, qh, P)
        + np.einsum("ni,nl,njk->nijkl", qh, qh, P)
        + np.einsum("nj,nk,nil->nijkl", qh, qh, P)
        + np.einsum("nj,nl,nik->nijkl", qh, qh, P)
    )
    pairs = nt.notation(3).pairs
    for a, (i, j) in enumerate(pairs):
        for b, (k, l) in enumerate(pairs):
            np.testing.assert_allclose(C[:, a, b], full[:, i, j, k, l], rtol=1e-10, atol=1e-13)
    # along q_x: a longitudinal wave, C_xxxx = kT (K + 4 mu / 3)
    assert thermal_stress_correlations(TENSORS["isotropic"], 1.0, 0.0, 0.0, kT=kT)[0, 0] == pytest.approx(kT * (K + 4 * MU / 3))


@pytest.mark.parametrize("name", TENSORS)
def test_thermal_plus_frozen_is_g_v_and_thermal_is_longitudinal(name, q):
    t = TENSORS[name]
    thermal = thermal_stress_correlations(t, *q, kT=0.7)
    total = thermal + stress_correlations(t, *q, g=0.7)
    np.testing.assert_allclose(total, np.broadcast_to(local_stress_covariance(t, g=0.7), total.shape), rtol=1e-9, atol=1e-11 * np.max(t.voigt))
    scale = np.max(np.abs(t.voigt)) * np.max(np.abs(q))
    B = gradient_operator(*q)
    np.testing.assert_allclose(divergence(thermal, *q), 0.7 * np.einsum("...ji,jk->...ik", B, t.voigt), rtol=1e-9, atol=1e-10 * scale)
    # C_thermal S is a projector of rank 3 (the compatible stresses V B u)
    Pr = thermal / 0.7 @ t.compliance("voigt")
    np.testing.assert_allclose(Pr @ Pr, Pr, atol=1e-9)
    np.testing.assert_allclose(np.trace(Pr, axis1=-2, axis2=-1), 3.0, rtol=1e-10)


def test_thermal_rotation_covariance(q):
    t = TENSORS["cubic"]
    for R in random_rotations(3, seed=5):
        T = nt.stress_transformation(R)
        expected = T @ thermal_stress_correlations(t, *q, kT=1.0) @ T.T
        np.testing.assert_allclose(thermal_stress_correlations(t.rotated(R), *(R @ q), kT=1.0), expected, rtol=1e-9, atol=1e-11)
