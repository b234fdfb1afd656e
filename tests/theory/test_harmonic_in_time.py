"""The harmonic solid in time (stresscorr.theory.dynamics): against the equal-time form, the
isotropic branches, and a direct simulation of a thermostatted oscillator."""

import numpy as np
import pytest

from stresscorr.theory.dynamics import (
    acoustic_branches,
    oscillator_response,
    sound_speeds,
    thermal_time_correlations,
)
from stresscorr.theory.ensembles import thermal_stress_correlations
from stresscorr.theory.tensors import ElasticTensor


def _random_tensor(dim, seed):
    rng = np.random.default_rng(seed)
    n = 3 if dim == 2 else 6
    A = rng.normal(size=(n, n))
    return ElasticTensor.from_matrix(A @ A.T + n * np.eye(n), notation="voigt")


@pytest.mark.parametrize("dim", [2, 3])
def test_equal_time_limit_is_the_thermal_form(dim):
    tensor = _random_tensor(dim, 3)
    q = np.random.default_rng(4).normal(size=(7, dim))
    C = thermal_time_correlations(tensor, q, np.array([0.0, 0.3]), kT=0.7, density=1.9, damping=0.4)
    assert C.shape == (7, 2, 3 if dim == 2 else 6, 3 if dim == 2 else 6)
    expected = thermal_stress_correlations(tensor, q, kT=0.7)
    np.testing.assert_allclose(C[:, 0], expected, rtol=1e-10, atol=1e-12 * np.abs(expected).max())


@pytest.mark.parametrize("dim", [2, 3])
def test_isotropic_branches_have_the_textbook_speeds_and_stresses(dim):
    K, mu, rho = 3.0, 1.2, 0.8
    tensor = ElasticTensor.isotropic(K, mu, dim=dim)
    lam = K - 2 * mu / dim
    qhat = np.random.default_rng(5).normal(size=(5, dim))
    c, longitudinal = sound_speeds(tensor, qhat, density=rho)
    np.testing.assert_allclose(c[np.arange(5), longitudinal], np.sqrt((lam + 2 * mu) / rho), rtol=1e-12)
    transverse = np.sort(c, axis=-1)[:, :-1]
    np.testing.assert_allclose(transverse, np.sqrt(mu / rho), rtol=1e-12)
    # longitudinal branch alone: the undamped correlation is the thermal one times cos(c_L |q| t)
    q = qhat * 0.3
    t = np.linspace(0, 5, 11)
    C = thermal_time_correlations(tensor, q, t, kT=1.0, density=rho)
    nq = np.linalg.norm(q, axis=-1)
    # sigma_LT (shear in the plane of q and a transverse direction) carries only the transverse branches
    for k in range(5):
        qh = q[k] / nq[k]
        t1 = np.linalg.svd(np.eye(dim) - np.outer(qh, qh))[0][:, 0]
        M = 0.5 * (np.outer(qh, t1) + np.outer(t1, qh))
        w = np.array([M[a, b] * (1 if a == b else 2) for a, b in
                      ([(0, 0), (1, 1), (0, 1)] if dim == 2 else [(0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1)])])
        lt = np.einsum("a,tab,b->t", w, C[k], w)
        # sigma : M = mu |q| u_T1 and <|u_T1|^2> = kT / (mu |q|^2): kT mu cos(c_T |q| t), with sum M^2 = 1/2
        np.testing.assert_allclose(lt, lt[0] * np.cos(np.sqrt(mu / rho) * nq[k] * t), rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(lt[0], mu * np.sum(M * M) * 2 * 1.0, rtol=1e-9)


def test_oscillator_response_cases():
    t = np.linspace(0, 4, 9)
    # undamped, critical, overdamped: the closed forms
    np.testing.assert_allclose(oscillator_response(np.array(2.0), t)[...], np.cos(2 * t), atol=1e-14)
    np.testing.assert_allclose(oscillator_response(np.array(1.0), t, 2.0), np.exp(-t) * (1 + t), rtol=1e-12)
    g, w = 3.0, 1.0
    r = np.sqrt(g**2 / 4 - w**2)
    np.testing.assert_allclose(oscillator_response(np.array(w), t, g),
                               np.exp(-g * t / 2) * (np.cosh(r * t) + g / (2 * r) * np.sinh(r * t)), rtol=1e-12)
    # continuous through critical damping, even in t
    # (a change of omega by 1e-7 moves K by ~1e-7 t: no jump between the two sides)
    near = oscillator_response(np.array([1.0 - 1e-7, 1.0 + 1e-7]), t, 2.0)
    np.testing.assert_allclose(near, np.broadcast_to(np.exp(-t) * (1 + t), near.shape), rtol=1e-5)
    np.testing.assert_allclose(oscillator_response(np.array(1.3), -t, 0.5), oscillator_response(np.array(1.3), t, 0.5))
    with pytest.raises(ValueError, match="damping must be finite and >= 0"):
        oscillator_response(np.array(1.0), t, -1.0)


def test_damped_oscillator_against_a_direct_langevin_simulation():
    """x'' = -w^2 x - g x' + noise at temperature kT (BAOAB integrator, fixed seed): the measured
    <x(t) x(0)> over many independent oscillators matches kT / w^2 K(t) within its errors."""
    rng = np.random.default_rng(20261222)
    w, g, kT, dt = 2.0, 0.8, 0.5, 0.01
    n = 4000
    x = rng.normal(scale=np.sqrt(kT) / w, size=n)
    v = rng.normal(scale=np.sqrt(kT), size=n)
    c1 = np.exp(-g * dt)
    c2 = np.sqrt((1 - c1**2) * kT)
    lags = np.arange(0, 301, 25)
    x0 = None
    series = []
    for step in range(lags[-1] + 1):
        if step == 0:
            x0 = x.copy()
        if step in lags:
            series.append(np.mean(x * x0))
        v -= 0.5 * dt * w**2 * x
        x += 0.5 * dt * v
        v = c1 * v + c2 * rng.normal(size=n)
        x += 0.5 * dt * v
        v -= 0.5 * dt * w**2 * x
    measured = np.array(series)
    predicted = kT / w**2 * oscillator_response(np.array(w), lags * dt, g)
    # the standard error of a product mean over n independent oscillators is at most <x^2> sqrt(2 / n)
    err = kT / w**2 * np.sqrt(2.0 / n)
    assert np.all(np.abs(measured - predicted) < 4 * err), (measured, predicted)
    # and the undamped form is far off at the later lags (the test can fail)
    undamped = kT / w**2 * np.cos(w * lags * dt)
    assert np.max(np.abs(measured - undamped)) > 10 * err


def test_density_is_checked():
    tensor = ElasticTensor.isotropic(2.0, 1.0)
    with pytest.raises(ValueError, match="density must be a finite number > 0"):
        thermal_time_correlations(tensor, np.array([[0.1, 0.0]]), [0.0], kT=1.0, density=0.0)
