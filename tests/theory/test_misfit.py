"""The frozen-misfit prediction (random dilation centres), 2D and 3D: closed forms, transversality, covariance.

The stress of a dilation centre, its transversality, rank one, direction dependence only and
rotation covariance hold in every dimension: one test parametrised over ``dim``.
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from theory_cases import DIMS, matrix_of, random_rotations

from stresscorr.theory import ElasticTensor
from stresscorr.theory.predictions import (
    airy_vector,
    misfit_stress,
    misfit_stress_correlations,
    stress_correlations,
    transverse_projector,
)

#: A cubic solid (Zener ratio 0.34) and a square lattice: anisotropic in their dimension.
ANISOTROPIC = {2: ElasticTensor.square(3.0, 1.0, 0.2), 3: ElasticTensor.cubic(5.0, 1.5, 0.6)}


def _direct_misfit_stress(C4, n):
    """Independent slow solution: solve the d x d force balance for u, then sigma = C:(e - 1)."""
    d = C4.shape[0]
    out = []
    for v in n:
        v = v / np.linalg.norm(v)
        A = np.einsum("j,ijkl,l->ik", v, C4, v)
        rhs = np.einsum("j,ijkl,kl->i", v, C4, np.eye(d))
        w = np.linalg.solve(A, rhs)  # e = sym(v w)
        e = 0.5 * (np.outer(w, v) + np.outer(v, w))
        out.append(np.einsum("ijkl,kl->ij", C4, np.eye(d) - e))
    return np.array(out)


@pytest.mark.parametrize("dim", DIMS)
def test_isotropic_is_p_whatever_the_poisson_ratio(dim):
    """s(n) = 2 mu (d lam + 2 mu) / (lam + 2 mu) P(n): 2 mu (3 lam + 2 mu) / (lam + 2 mu) P in 3D,
    Y P = Y A / |q|^2 in 2D (Y = 4 K mu / (K + mu))."""
    rng = np.random.default_rng(0)
    q = rng.standard_normal((50, dim))
    P = transverse_projector(q)
    for K, mu in ((2.0, 1.0), (10.0, 1.0), (1.0, 1.4)):
        lam = K - 2 * mu / dim
        s = misfit_stress(ElasticTensor.isotropic(K, mu, dim=dim), q)
        np.testing.assert_allclose(matrix_of(s, dim), 2 * mu * (dim * lam + 2 * mu) / (lam + 2 * mu) * P, atol=1e-12)


def test_2d_is_the_airy_vector_over_a_s_a():
    rng = np.random.default_rng(1)
    q = rng.standard_normal((40, 2))
    n = q / np.linalg.norm(q, axis=1)[:, None]
    for t in (ElasticTensor.isotropic(2.0, 1.0), ElasticTensor.square(3.0, 1.0, 0.2)):
        s = misfit_stress(t, q)
        A = airy_vector(n)
        asa = np.einsum("ai,ij,aj->a", A, t.compliance("voigt"), A)
        np.testing.assert_allclose(s, A / asa[:, None], atol=1e-12)
        C = misfit_stress_correlations(t, q, g=2.0)
        if t.is_isotropic:  # = the stress-only (Airy) form up to a constant for an isotropic solid
            ratio = C / stress_correlations(t, q)
            ok = np.abs(stress_correlations(t, q)) > 1e-9
            np.testing.assert_allclose(ratio[ok], ratio[ok][0], rtol=1e-9)


@pytest.mark.parametrize("dim", DIMS)
def test_anisotropic_against_the_direct_solution_transverse_and_rank_one(dim):
    t = ANISOTROPIC[dim]
    rng = np.random.default_rng(2)
    q = rng.standard_normal((30, dim)) * 3.0
    s = misfit_stress(t, q)
    np.testing.assert_allclose(matrix_of(s, dim), _direct_misfit_stress(t.tensor, q), rtol=1e-10, atol=1e-10)
    assert np.max(np.abs(np.einsum("ai,aij->aj", q, matrix_of(s, dim)))) < 1e-10  # divergence free
    C = misfit_stress_correlations(t, q, g=0.7)
    assert np.all(np.linalg.matrix_rank(C, tol=1e-9) == 1)
    np.testing.assert_allclose(C, 0.7 * s[:, :, None] * s[:, None, :], rtol=1e-14)
    np.testing.assert_allclose(misfit_stress(t, 2.5 * q), s, rtol=1e-12)  # direction only
    assert np.all(misfit_stress(t, np.zeros(dim)) == 0.0)
    assert np.all(misfit_stress_correlations(t, np.zeros((1, dim))) == 0.0)


@pytest.mark.parametrize("dim", DIMS)
def test_rotation_covariance(dim):
    t = ANISOTROPIC[dim]
    rng = np.random.default_rng(3)
    q = rng.standard_normal((20, dim))
    for R in random_rotations(dim, 3, seed=4):
        s_rot = matrix_of(misfit_stress(t.rotated(R), q @ R.T), dim)
        s = matrix_of(misfit_stress(t, q), dim)
        np.testing.assert_allclose(s_rot, np.einsum("ik,akl,jl->aij", R, s, R), atol=1e-10)


@pytest.mark.parametrize("dim", DIMS)
def test_refuses_wavevectors_of_the_other_dimension(dim):
    other = 5 - dim
    message = f"a {dim}D tensor takes wavevectors q of shape (..., {dim}), got ({other},)"
    for call in (misfit_stress, misfit_stress_correlations):
        with pytest.raises(ValueError, match=re.escape(message)):
            call(ElasticTensor.isotropic(1.0, 1.0, dim=dim), np.ones(other))
