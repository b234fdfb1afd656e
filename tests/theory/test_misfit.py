"""The frozen-misfit prediction (random dilation centres): closed forms, transversality, covariance."""

from __future__ import annotations

import numpy as np
import pytest

from stresscorr.theory import ElasticTensor, ElasticTensor3D
from stresscorr.theory.predictions import (
    airy_vector,
    misfit_stress,
    misfit_stress_correlations,
    stress_correlations,
    transverse_projector,
)

VOIGT3 = [(0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1)]


def _matrix(s):
    S = np.zeros(s.shape[:-1] + (3, 3))
    for k, (i, j) in enumerate(VOIGT3):
        S[..., i, j] = s[..., k]
        S[..., j, i] = s[..., k]
    return S


def _direct_misfit_stress(C4, n):
    """Independent slow solution: solve the 3 x 3 force balance for u, then sigma = C:(e - 1)."""
    out = []
    for v in n:
        v = v / np.linalg.norm(v)
        A = np.einsum("j,ijkl,l->ik", v, C4, v)
        rhs = np.einsum("j,ijkl,kl->i", v, C4, np.eye(3))
        w = np.linalg.solve(A, rhs)  # e = sym(v w)
        e = 0.5 * (np.outer(w, v) + np.outer(v, w))
        out.append(np.einsum("ijkl,kl->ij", C4, np.eye(3) - e))
    return np.array(out)


def test_isotropic_3d_is_p_p_whatever_the_poisson_ratio():
    rng = np.random.default_rng(0)
    q = rng.standard_normal((50, 3))
    P = transverse_projector(*q.T)
    for K, mu in ((2.0, 1.0), (10.0, 1.0), (1.0, 1.4)):
        lam = K - 2 * mu / 3
        s = misfit_stress(ElasticTensor3D.isotropic(K, mu), *q.T)
        np.testing.assert_allclose(_matrix(s), 2 * mu * (3 * lam + 2 * mu) / (lam + 2 * mu) * P, atol=1e-12)


def test_2d_is_the_airy_vector_over_a_s_a():
    rng = np.random.default_rng(1)
    q = rng.standard_normal((40, 2))
    n = q / np.linalg.norm(q, axis=1)[:, None]
    for t in (ElasticTensor.isotropic(2.0, 1.0), ElasticTensor.square(3.0, 1.0, 0.2)):
        s = misfit_stress(t, *q.T)
        A = airy_vector(*n.T)
        asa = np.einsum("ai,ij,aj->a", A, t.compliance("voigt"), A)
        np.testing.assert_allclose(s, A / asa[:, None], atol=1e-12)
        C = misfit_stress_correlations(t, *q.T, g=2.0)
        if t.is_isotropic:  # = the stress-only (Airy) form up to a constant for an isotropic solid
            ratio = C / stress_correlations(t, *q.T)
            ok = np.abs(stress_correlations(t, *q.T)) > 1e-9
            np.testing.assert_allclose(ratio[ok], ratio[ok][0], rtol=1e-9)


def test_cubic_against_the_direct_solution_transverse_and_rank_one():
    t = ElasticTensor3D.cubic(5.0, 1.5, 0.6)
    rng = np.random.default_rng(2)
    q = rng.standard_normal((30, 3)) * 3.0
    s = misfit_stress(t, *q.T)
    np.testing.assert_allclose(_matrix(s), _direct_misfit_stress(t.tensor, q), rtol=1e-10, atol=1e-10)
    assert np.max(np.abs(np.einsum("ai,aij->aj", q, _matrix(s)))) < 1e-10  # divergence free
    C = misfit_stress_correlations(t, *q.T, g=0.7)
    assert np.all(np.linalg.matrix_rank(C, tol=1e-9) == 1)
    np.testing.assert_allclose(misfit_stress(t, *(2.5 * q).T), s, rtol=1e-12)  # direction only
    assert np.all(misfit_stress(t, 0.0, 0.0, 0.0) == 0.0)


def test_rotation_covariance():
    from scipy.spatial.transform import Rotation

    t = ElasticTensor3D.cubic(5.0, 1.5, 0.6)
    rng = np.random.default_rng(3)
    q = rng.standard_normal((20, 3))
    for R in Rotation.random(3, random_state=4).as_matrix():
        s_rot = _matrix(misfit_stress(t.rotated(R), *(q @ R.T).T))
        s = _matrix(misfit_stress(t, *q.T))
        np.testing.assert_allclose(s_rot, np.einsum("ik,akl,jl->aij", R, s, R), atol=1e-10)


def test_refuses_the_wrong_number_of_components():
    with pytest.raises(TypeError, match="3 wavevector components"):
        misfit_stress(ElasticTensor3D.isotropic(1.0, 1.0), 1.0, 0.0)
