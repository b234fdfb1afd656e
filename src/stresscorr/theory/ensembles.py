r"""Thermal (Boltzmann) and frozen (stress-only, Edwards) stress correlations, and how they add up.

One Gaussian, two ensembles
---------------------------
Write stresses as plain Voigt vectors ``s`` (2D: ``(xx, yy, xy)``; 3D: ``(xx, yy, zz, yz,
xz, xy)``), strains as engineering vectors ``e`` (shear entries ``2 u_ij``), so that
``s = V e`` with ``V`` the Voigt stiffness and the energy density is ``e.V.e / 2 =
s.S.s / 2`` with ``S = V^-1``. In Fourier space the symmetric gradient of a displacement
``u(q)`` is ``e(q) = i B(q) u(q)`` and the divergence of a stress is ``i B(q)^T s(q)``, with
the same ``d(d+1)/2 x d`` matrix ``B`` (2D rows: ``xx: (q_x, 0)``, ``yy: (0, q_y)``,
``xy: (q_y, q_x)``; 3D rows ``xx: (q_x, 0, 0)`` ... ``yz: (0, q_z, q_y)``, ``xz: (q_z, 0, q_x)``,
``xy: (q_y, q_x, 0)``; built by :func:`gradient_operator`).

Take the local Gaussian ensemble of stresses with weight ``exp(-F/g)``,
``F = 1/(2 A) sum_q s(q)^*.S.s(q)``: at every ``q`` its covariance is the white
``<s s^dagger> / A = g V``. The stress space at ``q`` splits into two parts that are
orthogonal in the energy metric ``S``: the stresses of compatible strains, ``V B u``
(the range of ``V B``, ``d``-dimensional), and the divergence-free stresses, ``B^T s = 0``
(the rest: 1-dimensional in 2D, where they are ``A(q) psi`` with the Airy vector ``A``;
3-dimensional in 3D). Indeed ``(V B u).S.t = u.B^T t = 0`` for every divergence-free ``t``.
The covariance splits accordingly, exactly, at every ``q``:

.. math::

   g\,V \;=\; \underbrace{g\,V B\,(B^T V B)^{-1} B^T V}_{C^{\rm thermal}(q)}
        \;+\; \underbrace{g\,\bigl[V - V B\,(B^T V B)^{-1} B^T V\bigr]}_{C^{\rm frozen}(q)} .

*Frozen / stress-only (Edwards)*: the Gaussian conditioned on force balance ``B^T s = 0``
is the second term (the conditional covariance of a Gaussian). In 2D it is the Airy form
``g A A^T / (A.S.A)`` of :func:`~stresscorr.theory.predictions.stress_correlations`; in
3D it is the restriction of the Gaussian to the divergence-free stresses that
:func:`~stresscorr.theory.predictions.stress_correlations` evaluates with the projector
``P = 1 - q q^T / |q|^2``. The expression above is their dimension-free statement, and
:func:`frozen_stress_correlations` evaluates it (tests check they agree). It is
transverse, ``B^T C^frozen = 0``.

*Thermal (Boltzmann, harmonic)*: a solid at temperature ``T`` whose displacement modes
carry ``exp(-F/k_B T)`` with ``F = 1/(2A) sum_q u^*.D(q).u``, ``D = B^T V B`` the acoustic
(Christoffel) matrix, has ``<u u^dagger>/A = k_B T D^-1`` by equipartition, and its stress
``s = i V B u`` has ``<s s^dagger>/A = k_B T V B D^-1 B^T V``: the first term with
``g = k_B T``. It is the stress of compatible (displacement-gradient) strains, it is
longitudinal rather than transverse (``B^T C^thermal = k_B T B^T V != 0``), and it does
not scale with ``|q|`` either: both ensembles are homogeneous of degree 0 in ``q``.

So *thermal + frozen = g V*: the stresses a thermal solid fluctuates through and those a
frozen, force-balanced one can hold are complementary halves of one local Gaussian
(for an isotropic 2D solid at ``theta = 0``: ``C^thermal_xxxx = k_B T (K + mu)``, the
longitudinal modulus, and ``C^frozen_xxxx = 0``; in 3D along ``q_x``,
``C^thermal_xxxx = k_B T (K + 4 mu / 3)``). The ensemble changes not only the prefactor
but the whole angular shape.

Isotropic thermal solid, any dimension (a test checks it): with ``qh = q / |q|``,
``P = 1 - qh qh^T`` and the Lame ``lambda = K - 2 mu / d``, the longitudinal wave carries
``sigma = (lambda 1 + 2 mu qh qh^T) u_L |q|`` and the transverse waves
``sigma = mu (qh u_T^T + u_T qh^T) |q|``, so

.. math::

   C^{thermal}_{ijkl} = \frac{k_B T}{\lambda + 2\mu} L_{ij} L_{kl}
      + k_B T\, \mu\, (\hat q_i \hat q_k P_{jl} + \hat q_i \hat q_l P_{jk}
                        + \hat q_j \hat q_k P_{il} + \hat q_j \hat q_l P_{ik}),
   \qquad L = \lambda 1 + 2 \mu \hat q \hat q^T .

What the formulas assume (see ``docs/theory.md``): continuum elasticity (``q a << 1``),
harmonic phonons (``k_B T`` small against the contact energies), and a stiffness ``V``
that is the *phonon* stiffness: under a pre-stress ``sigma0`` (pressure ``P``) the
acoustic matrix is ``D_ik = q_j q_l (C_ijkl + sigma0_jl delta_ik)``, which differs from
the stress-strain coefficients one measures by straining the box by terms of order
``P``; the relative size is ``P / K`` (about 1% for the triangular presets).
"""

from __future__ import annotations

import numpy as np

from .notation import notation
from .predictions import _check_g, _tensor_wavevectors, wavevectors
from .tensors import ElasticTensor

__all__ = [
    "frozen_stress_correlations",
    "gradient_operator",
    "local_stress_covariance",
    "thermal_stress_correlations",
]

def gradient_operator(q: np.ndarray) -> np.ndarray:
    """``B(q)``, shape ``q.shape[:-1] + (n, d)``: engineering strain ``e = i B u``, divergence ``i B^T s``.

    Rows in the plain component order of the dimension, ``(xx, yy, xy)`` in 2D and
    ``(xx, yy, zz, yz, xz, xy)`` in 3D; columns ``(u_x, u_y[, u_z])``. Row ``(i, i)`` has
    ``q_i`` in column ``i``; row ``(i, j)``, ``i < j``, has ``q_j`` in column ``i`` and ``q_i``
    in column ``j`` (``2 u_ij = i (q_i u_j + q_j u_i)``).
    """
    q = wavevectors(q)
    d = q.shape[-1]
    nt = notation(d)
    out = np.zeros(q.shape[:-1] + (nt.n_components, d))
    for a, (i, j) in enumerate(nt.pairs):
        out[..., a, i] = q[..., j]
        out[..., a, j] = q[..., i]
    return out


def _thermal_projection(V: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``V B (B^T V B)^-1 B^T V`` at every q (zero where B vanishes, i.e. q = 0)."""
    VB = np.einsum("ij,...jk->...ik", V, B)
    D = np.einsum("...ji,...jk->...ik", B, VB)  # B^T V B, the acoustic (Christoffel) matrix
    out = np.zeros(B.shape[:-2] + V.shape)
    scale = np.max(np.abs(D), axis=(-2, -1)) if D.size else np.zeros(B.shape[:-2])
    ok = scale > 0
    if np.any(ok):
        X = np.linalg.solve(D[ok], np.swapaxes(VB[ok], -1, -2))  # D^-1 B^T V
        P = np.einsum("...ij,...jk->...ik", VB[ok], X)
        out[ok] = 0.5 * (P + np.swapaxes(P, -1, -2))  # symmetric to the last bit
    return out


def thermal_stress_correlations(tensor: ElasticTensor, q: np.ndarray, *, kT: float) -> np.ndarray:
    """Harmonic thermal ``C_ab(q) = k_B T [V B (B^T V B)^-1 B^T V]_ab``, shape ``q.shape[:-1] + (n, n)``.

    The stress correlations of an elastic solid at temperature ``T`` (equipartition of
    its displacement modes), in the plain components of the tensor's dimension
    (``(xx, yy, xy)``; 3D: ``(xx, yy, zz, yz, xz, xy)``; ``q`` of shape ``(..., d)``) and the
    estimator's normalisation ``<s_a(q) s_b(q)^*> / V_box``; zero at ``q = 0``. ``tensor`` is
    the phonon stiffness (module docstring).
    """
    kT = _check_g(kT)
    tensor, q = _tensor_wavevectors(tensor, q)
    return kT * _thermal_projection(tensor.voigt, gradient_operator(q))


def frozen_stress_correlations(tensor: ElasticTensor, q: np.ndarray, *, g: float = 1.0) -> np.ndarray:
    """Stress-only (force-balanced) ``C = g [V - V B (B^T V B)^-1 B^T V]``, by conditioning.

    Equal to :func:`~stresscorr.theory.predictions.stress_correlations` (the Airy form in
    2D, the restriction to divergence-free stresses in 3D) up to rounding; this form
    needs no Airy function and holds in any dimension. Zero at ``q = 0`` (the mean stress
    is not a fluctuation).
    """
    g = _check_g(g)
    tensor, q = _tensor_wavevectors(tensor, q)
    V = tensor.voigt
    B = gradient_operator(q)
    out = g * (V - _thermal_projection(V, B))
    at_zero = ~np.any(B != 0, axis=(-2, -1))
    out[at_zero] = 0.0
    return out


def local_stress_covariance(tensor: ElasticTensor, *, g: float = 1.0) -> np.ndarray:
    """``g V``: the white covariance that the thermal and frozen parts add up to at every q."""
    if not isinstance(tensor, ElasticTensor):
        raise TypeError(f"tensor must be an ElasticTensor, got {type(tensor).__name__}")
    return _check_g(g) * tensor.voigt
