r"""The harmonic solid in time: acoustic branches and the thermal ``C_ab(q, t)``, any dimension.

Derivation (docs/theory.md, "Stress correlations in time")
---------------------------------------------------------
With the conventions of :mod:`stresscorr.theory.ensembles` (plain Voigt stresses ``s = V e``,
``e(q) = i B(q) u(q)``, the acoustic matrix ``D(q) = B^T V B``), a harmonic continuum of mass
density ``rho`` has the energy ``F = 1/(2A) sum_q u^* . D . u`` and the kinetic energy
``1/(2A) sum_q rho |du/dt|^2``, so every ``q`` obeys ``rho d^2u/dt^2 = -D(q) u``. Its
branches ``s = 1..d`` are the eigenvectors of ``D``: ``D e_s = rho omega_s^2 e_s`` (``e_s``
orthonormal; the polarisations), with the sound speeds ``c_s = omega_s / |q|`` that depend on
the direction of ``q`` only (``D`` is quadratic in ``q``).

In thermal equilibrium each branch amplitude ``xi_s = e_s . u`` is an independent Gaussian
with ``<|xi_s|^2> / A = k_B T / (rho omega_s^2)`` (equipartition), and its time correlation
``<xi_s(t) xi_s(0)^*> / A = k_B T / (rho omega_s^2) K_s(t)`` with ``K_s(0) = 1``. Undamped,
``K_s = cos(omega_s t)``. With a friction ``gamma`` on the velocities (Langevin:
``rho d^2u/dt^2 = -D u - gamma rho du/dt + noise``; LAMMPS' ``fix langevin`` has
``gamma = 1 / damp``), ``K`` obeys the mode's own equation for ``t > 0`` with ``K(0) = 1`` and
``K'(0) = 0`` (``<xi dxi/dt> = 0`` at equal times), so

.. math::

   K_s(t) = e^{-\gamma |t| / 2}\,\Bigl[\cos \omega'_s t + \frac{\gamma}{2 \omega'_s}
            \sin \omega'_s |t|\Bigr], \qquad \omega'_s = \sqrt{\omega_s^2 - \gamma^2 / 4},

(``cosh``/``sinh`` when overdamped, ``1 + gamma |t| / 2`` at critical damping; even in ``t``).
The stress of branch ``s`` is ``s = i V B e_s xi_s``, hence

.. math::

   C_{ab}(q, t) = k_B T \sum_s \frac{(V B e_s)_a (V B e_s)_b}{\rho\,\omega_s^2}\,K_s(t),

which at ``t = 0`` is ``k_B T V B D^{-1} B^T V``: the equal-time thermal form
(:func:`~stresscorr.theory.ensembles.thermal_stress_correlations`; a test checks it). A
frozen (force-balanced) part does not move: it adds a constant in ``t``.

Isotropic solid: ``omega_L = c_L |q|``, ``c_L^2 = (lambda + 2 mu) / rho`` (2D:
``(K + mu) / rho``), ``omega_T = c_T |q|``, ``c_T^2 = mu / rho``; the longitudinal branch carries
``sigma_LL`` and ``sigma_TT``, the transverse ones ``sigma_LT`` only (a test checks it).
"""

from __future__ import annotations

import numpy as np

from .ensembles import gradient_operator
from .predictions import _check_g, _tensor_wavevectors

__all__ = [
    "acoustic_branches",
    "oscillator_response",
    "sound_speeds",
    "thermal_time_correlations",
]


def _check_density(density: float) -> float:
    if isinstance(density, (bool, np.bool_, str, bytes)) or np.ndim(density) != 0:
        raise ValueError(f"density must be a number > 0 (mass per area in 2D, per volume in 3D), got {density!r}")
    value = float(density)
    if not np.isfinite(value) or value <= 0:
        raise ValueError(f"density must be a finite number > 0 (mass per area in 2D, per volume in 3D), got {density!r}")
    return value


def acoustic_branches(tensor, q: np.ndarray, *, density: float) -> tuple[np.ndarray, np.ndarray]:
    """``(omega, e)``: the branch frequencies ``q.shape[:-1] + (d,)`` (ascending) and the
    polarisations ``q.shape[:-1] + (d, d)`` (column ``s`` is ``e_s``) of ``rho d^2u/dt^2 = -D(q) u``.

    ``omega`` is 0 at ``q = 0`` (with the coordinate axes as polarisations).
    """
    rho = _check_density(density)
    tensor, q = _tensor_wavevectors(tensor, q)
    B = gradient_operator(q)
    D = np.einsum("...ji,jk,...kl->...il", B, tensor.voigt, B)
    w2, e = np.linalg.eigh(D / rho)
    return np.sqrt(np.clip(w2, 0.0, None)), e


def oscillator_response(omega: np.ndarray, t: np.ndarray, damping: float | np.ndarray = 0.0) -> np.ndarray:
    """``K(t)`` of a thermal oscillator of frequency ``omega`` and velocity friction ``damping``.

    Broadcasts ``omega[..., None]`` against ``t``: shape ``omega.shape + t.shape`` (``t`` 1D).
    ``K(0) = 1``; even in ``t``; the underdamped, critical and overdamped cases are one formula
    (``omega'`` imaginary when overdamped).
    """
    omega = np.asarray(omega, dtype=float)[..., None]
    gamma = np.broadcast_to(np.asarray(damping, dtype=float), omega.shape[:-1])[..., None]
    if np.any(gamma < 0) or not np.all(np.isfinite(gamma)):
        raise ValueError(f"damping must be finite and >= 0, got {damping!r}")
    t = np.abs(np.asarray(t, dtype=float))
    w1 = np.sqrt((omega**2 - gamma**2 / 4).astype(complex))
    # sin(w1 t) / w1 without dividing by zero at critical damping (np.sinc(x) = sin(pi x) / (pi x))
    sin_over = t * np.sinc(w1 * t / np.pi)
    out = np.exp(-gamma * t / 2) * (np.cos(w1 * t) + gamma / 2 * sin_over)
    return out.real


def thermal_time_correlations(tensor, q: np.ndarray, t: np.ndarray, *, kT: float, density: float,
                              damping: float | np.ndarray = 0.0) -> np.ndarray:
    """Harmonic thermal ``C_ab(q, t)``, shape ``q.shape[:-1] + (len(t), n, n)`` (plain components).

    ``damping``: the velocity friction ``gamma`` (a number, or one per branch, ascending
    frequency order); 0 for Newtonian dynamics. Zero at ``q = 0``. Units: the estimator's
    ``<s_a(q, t) s_b(q, 0)^*> / V_box`` (:mod:`stresscorr.theory.ensembles`).
    """
    kT = _check_g(kT)
    rho = _check_density(density)
    tensor, q = _tensor_wavevectors(tensor, q)
    t = np.atleast_1d(np.asarray(t, dtype=float))
    if t.ndim != 1:
        raise ValueError(f"t must be a 1D array of times, got shape {t.shape}")
    omega, e = acoustic_branches(tensor, q, density=rho)
    V = tensor.voigt
    VBe = np.einsum("ij,...jk,...kl->...il", V, gradient_operator(q), e)  # (..., n, d)
    d = q.shape[-1]
    damping = np.broadcast_to(np.asarray(damping, dtype=float), omega.shape[:-1] + (d,)) if np.ndim(damping) else damping
    K = oscillator_response(omega, t, damping)  # (..., d, nt)
    safe = np.where(omega > 0, omega, 1.0)
    weight = np.where(omega > 0, kT / (rho * safe**2), 0.0)  # (..., d)
    return np.einsum("...as,...bs,...s,...st->...tab", VBe, VBe, weight, K)


def sound_speeds(tensor, directions: np.ndarray, *, density: float) -> tuple[np.ndarray, np.ndarray]:
    """``(c, longitudinal)`` along unit ``directions`` ``(..., d)``: the speeds of the ``d`` branches
    ``(..., d)`` (ascending) and the index of the quasi-longitudinal one (largest ``|e_s . qhat|``)."""
    directions = np.asarray(directions, dtype=float)
    norm = np.linalg.norm(directions, axis=-1, keepdims=True)
    if np.any(norm == 0):
        raise ValueError("directions must be non-zero vectors")
    qhat = directions / norm
    omega, e = acoustic_branches(tensor, qhat, density=density)
    longitudinal = np.argmax(np.abs(np.einsum("...i,...is->...s", qhat, e)), axis=-1)
    return omega, longitudinal
