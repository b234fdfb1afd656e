r"""Stress-stress correlations of the stress-only (Airy) Gaussian ensemble.

Derivation (the conventions used everywhere in the package)
-----------------------------------------------------------
In 2D a force-balanced stress field is written with the Airy potential,
``sigma_ij = eps_ia eps_jb d_a d_b psi``; in Fourier space, for the plain stress
vector ``s = (sigma_xx, sigma_yy, sigma_xy)``,

.. math::  s(q) = A(q)\,\psi(q), \qquad A(q) = (q_y^2,\; q_x^2,\; -q_x q_y),

which is transverse, ``q_i sigma_ij(q) = 0``, for any ``psi``. The stress-only
elastic energy is ``F = 1/2 \int d^2r\, s^T S s`` with ``S`` the **Voigt compliance**
(the inverse of the Voigt stiffness whose shear entry is ``mu``; see
:mod:`stresscorr.theory.notation`). With the Fourier convention of the estimator,
``F(q) = \int d^2r\, f(r) e^{-i q.r}`` on a periodic box of area ``A_box``,
``F = (1 / 2 A_box) sum_q (A.S.A) |psi(q)|^2``. Weighting configurations by
``exp(-F / g)`` (``g = k_B T`` in a thermal ensemble, the angoricity in the Edwards
stress ensemble) gives

.. math::

   \langle|\psi(q)|^2\rangle / A_{box} = \frac{g}{A(q)^T S A(q)}, \qquad
   C_{ab}(q) = \langle s_a(q) s_b(-q)\rangle / A_{box}
            = g\,\frac{A_a(q) A_b(q)}{A(q)^T S A(q)}.

``C`` is homogeneous of degree zero in ``q``: it depends only on the direction
``theta`` of ``q`` and is singular (a pinch point) at ``q = 0``. The ``q = 0`` mode is
the mean stress, outside the fluctuation ensemble; the functions here return 0 there.

Isotropic solid (and the triangular lattice): ``A^T S A = (K + mu)/(4 K mu) |q|^4``,
so ``<|psi|^2>/A_box = g\,Y/|q|^4`` with the 2D Young's modulus ``Y = 4 K mu/(K + mu)``
and ``C_xxxx = g Y sin^4(theta)``. The paper writes the prefactor as
``K_2D = (K + mu)/(4 K mu)``, i.e. ``1/Y``: its Eq. (correlator) has it inverted (and
its Eq. (ss_corre) pairs the Mandel tilde-E with the unweighted Airy vector, which
would not even give an isotropic denominator). The *shape* of its Eqs.
(isotropicCorrel) and (SquareCorrel) is right; the square-lattice form carries its
prefactor correctly (``1/C_A = 4 K mu_p/(K + mu_p)``). Tests check all of this.

The quartic form (what a measurement can determine)
---------------------------------------------------
``C`` depends on the tensor and ``g`` only through ``D(q) = A.S.A / g``, a quartic form
with five coefficients,

.. math::  D(q) = d_{40} q_x^4 + d_{31} q_x^3 q_y + d_{22} q_x^2 q_y^2 + d_{13} q_x q_y^3 + d_{04} q_y^4,

``d_40 = S_22/g``, ``d_31 = -2 S_26/g``, ``d_22 = (2 S_12 + S_66)/g``, ``d_13 = -2 S_16/g``,
``d_04 = S_11/g`` (:func:`quartic_coefficients`), and ``C = A A^T / D``
(:func:`quartic_correlations`). This module is the one place where the Airy vector and
the quartic monomials are built: :class:`Basis` holds both at a set of wavevectors,
and every model of :mod:`stresscorr.theory.models` evaluates its prediction on one.

Three dimensions: the restriction to divergence-free stresses
-------------------------------------------------------------
In 3D the force-balanced stresses at a wavevector ``q != 0``, ``q_i sigma_ij(q) = 0``, are
the symmetric tensors of the plane perpendicular to ``q``: ``sigma = P X P`` with
``P = 1 - q q^T / |q|^2`` and any symmetric ``X``, a 3-dimensional space (6 components less
3 conditions), against 1 in 2D. So there is no single scalar Airy function: Beltrami's
stress function ``Phi`` (``sigma = curl curl^T Phi``, six functions with a 3-dimensional
gauge freedom) plays its part, and any three of its components (Maxwell's, Morera's)
degenerate on some directions of ``q``: the transverse stresses form a non-trivial bundle
over the sphere of directions, with no smooth basis. The prediction is therefore written
without a basis. In the orthonormal (Mandel) components, ``Pi(q)``, the matrix of
``X -> P X P``, is the orthogonal projector onto the transverse stresses, and the Gaussian
``exp(-s.S.s / 2g)`` restricted to its range has the covariance

.. math::  C^{Mandel}(q) = g\, \Pi\, (\Pi S \Pi + c\,(1 - \Pi))^{-1}\, \Pi ,

the inverse of the restricted energy on the range of ``Pi`` (the term ``c (1 - Pi)``, with
``c`` any positive number, here the mean eigenvalue of ``S``, only makes the matrix
invertible on the complement and drops out). It is the conditional covariance
``g [V - V B (B^T V B)^-1 B^T V]`` of :mod:`stresscorr.theory.ensembles` written on the
other side (tests check the two agree), transverse by construction, homogeneous of
degree 0 in ``q`` and 0 at ``q = 0``. :func:`transverse_stress_correlations` evaluates it in
any dimension (in 2D it is the Airy form above, which tests check); for a 3D tensor
:func:`stress_correlations` returns it in the plain Voigt components
``(xx, yy, zz, yz, xz, xy)``.

Isotropic solid, any dimension: restricted to the plane perpendicular to ``q`` the
compliance acts on ``tau = P sigma P`` as ``(tau - lambda / (d lambda + 2 mu) tr(tau) 1) / 2 mu``
(from ``u = (sigma - lambda / (d lambda + 2 mu) tr(sigma) 1) / 2 mu``), and inverting that
on symmetric tensors of the ``(d - 1)``-dimensional plane gives
(:func:`isotropic_stress_correlations`)

.. math::

   C_{ijkl}(q) = 2 g \mu \Bigl[\tfrac12 (P_{ik} P_{jl} + P_{il} P_{jk})
                 + \frac{\lambda}{\lambda + 2\mu} P_{ij} P_{kl}\Bigr],
   \qquad \lambda = K - 2 \mu / d .

In 3D, for ``q`` along ``z``, this is the plane-stress covariance: ``C_xxxx = g E / (1 - nu^2)``,
``C_xxyy = g E nu / (1 - nu^2)``, ``C_xyxy = g mu``, every component with a ``z`` index 0.
In 2D ``P = t t^T`` (``t`` the unit vector perpendicular to ``q``) and it reduces to
``g Y P_ij P_kl``, ``Y = 4 K mu / (K + mu)``: the Airy form.
Frozen misfit: random dilation centres (any dimension)
------------------------------------------------------
A quenched solid whose particles do not fit their sites (a polydisperse crystal) holds the
stress of a random **eigenstrain** ``e*(r)``: with total strain ``e = sym(grad u)`` the stress
is ``sigma = C:(e - e*)``, and force balance ``q_j sigma_ij(q) = 0`` fixes ``u(q)`` for each
``e*(q)``: ``(q C q)_ik u_k = -i q_j C_ijkl e*_kl``, so that

.. math::  \sigma(q) = -K(n) : e^*(q), \qquad
           K(n) = C - C : N(n) : C, \quad N_{klmn} = \mathrm{sym}_{kl}\mathrm{sym}_{mn}\,
           n_l\,(n C n)^{-1}_{km}\, n_n ,

``n = q / |q|`` (transverse by construction: ``n . K = 0``; it depends on the direction only).
For a dilational misfit, ``e*_kl = delta_kl xi(r)`` with ``xi`` white of variance ``v``, the
stress is ``sigma(q) = -s(n) xi(q)`` with ``s(n) = K(n) : 1`` (the stress of one dilation
centre), and (:func:`misfit_stress_correlations`)

.. math::  C_{ab}(q) = g\, s_a(n)\, s_b(n),

``g = v`` (strain^2 x volume). One stress function per mode, in every dimension: rank one. For an
isotropic solid ``s(n) = 2 mu (3 lambda + 2 mu) / (lambda + 2 mu) P(n)`` in 3D (``P`` the
transverse projector), so ``C ∝ P_ij P_kl`` whatever the Poisson ratio; in 2D
``s = Y A(q) / |q|^2`` (``A`` the Airy vector, ``Y = 4 K mu / (K + mu)``; in general
``s = A / (A.S.A)`` for ``|q| = 1``), and ``C ∝ A A^T / (A.S.A)^2``, the Airy form for an isotropic solid (where ``A.S.A``
is constant on the circle) but not for an anisotropic one. In 3D the stress-only ensemble
above spreads the fluctuations over the whole 3-dimensional transverse space, the misfit model
puts them on one direction of it: the two are told apart by the data (issue 14 measurements,
docs/theory.md).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .notation import COMPONENTS, notation
from .tensors import ElasticTensor, _check_positive
from ..validation import real_array

__all__ = [
    "QUARTIC_COEFFICIENTS",
    "Basis",
    "airy_correlator",
    "airy_vector",
    "angular_profiles",
    "balanced_projector",
    "isotropic_prefactor",
    "isotropic_stress_correlations",
    "misfit_stress",
    "misfit_stress_correlations",
    "quartic_coefficients",
    "quartic_correlations",
    "quartic_prediction",
    "square_correlations",
    "stress_correlations",
    "transverse_projector",
    "transverse_stress_correlations",
    "triangular_correlations",
    "wavevectors",
]


def _check_g(g: float) -> float:
    if isinstance(g, (bool, np.bool_, str, bytes)) or np.ndim(g) != 0:
        raise TypeError(f"the ensemble prefactor g must be a real number, got {g!r}")
    try:
        g = float(g)
    except (TypeError, ValueError):
        raise TypeError(f"the ensemble prefactor g must be a real number, got {g!r}") from None
    if not np.isfinite(g) or g <= 0.0:
        raise ValueError(f"the ensemble prefactor g must be a finite number > 0, got {g!r}")
    return g


def wavevectors(q: np.ndarray, dim: int | None = None) -> np.ndarray:
    """``q`` as a finite float array of shape ``(..., d)``, ``d`` = 2 or 3 (``dim`` if given).

    The one check of the wavevectors every function here takes: the last axis holds the
    Cartesian components ``(q_x, q_y[, q_z])``.
    """
    q = real_array(q, "q")
    if q.ndim == 0 or q.shape[-1] not in (2, 3) or (dim is not None and q.shape[-1] != dim):
        want = f"(..., {dim})" if dim is not None else "(..., 2) or (..., 3)"
        raise ValueError(f"q must have shape {want} (the last axis the Cartesian components), got {q.shape}")
    if not np.all(np.isfinite(q)):
        bad = tuple(int(k) for k in np.argwhere(~np.isfinite(q))[0])
        raise ValueError(f"q must be finite; q[{', '.join(map(str, bad))}] = {float(q[bad])!r}")
    return q


def _tensor_wavevectors(tensor: object, q: np.ndarray) -> tuple[ElasticTensor, np.ndarray]:
    tensor = _check_tensor(tensor)
    q = real_array(q, "q")
    if q.ndim == 0 or q.shape[-1] != tensor.dim:
        raise ValueError(f"a {tensor.dim}D tensor takes wavevectors q of shape (..., {tensor.dim}), got {q.shape}")
    return tensor, wavevectors(q, tensor.dim)


def airy_vector(q: np.ndarray) -> np.ndarray:
    """Plain Airy vector ``A(q) = (q_y^2, q_x^2, -q_x q_y)`` of 2D wavevectors ``q`` ``(..., 2)``: ``(..., 3)``."""
    q = wavevectors(q, 2)
    qx, qy = q[..., 0], q[..., 1]
    return np.stack([qy * qy, qx * qx, -qx * qy], axis=-1)


#: Names of the coefficients of ``D(q)``, in the order of :func:`quartic_coefficients`.
QUARTIC_COEFFICIENTS = ("d40", "d31", "d22", "d13", "d04")


def _quartic_monomials(qx: np.ndarray, qy: np.ndarray) -> np.ndarray:
    return np.stack([qx**4, qx**3 * qy, qx**2 * qy**2, qx * qy**3, qy**4], axis=-1)


@dataclass(frozen=True, eq=False)
class Basis:
    """Wavevectors ``q`` ``(..., d)`` and what the predictions of a model are built from there.

    Build it with :meth:`at`. In 2D: ``products[..., a, b] = A_a A_b`` (the Airy vector's outer
    product: every force-balanced correlation is a multiple of it) and ``monomials``, the five
    monomials of ``D(q)`` in the order of :data:`QUARTIC_COEFFICIENTS`. Both are computed once
    (on first use), so that a fit evaluates its model many times at the same points cheaply.
    """

    q: np.ndarray

    @classmethod
    def at(cls, q: np.ndarray) -> "Basis":
        """The basis at wavevectors ``q`` (``(..., d)``, any units)."""
        return cls(wavevectors(q))

    @property
    def dim(self) -> int:
        return int(self.q.shape[-1])

    @property
    def shape(self) -> tuple[int, ...]:
        """Shape of the set of wavevectors (predictions have ``shape + (n, n)``)."""
        return self.q.shape[:-1]

    @property
    def qx(self) -> np.ndarray:
        return self.q[..., 0]

    @property
    def qy(self) -> np.ndarray:
        return self.q[..., 1]

    @cached_property
    def at_zero(self) -> np.ndarray:
        """True at ``q = 0``, the mean stress, where no model predicts anything."""
        return np.all(self.q == 0, axis=-1)

    @cached_property
    def products(self) -> np.ndarray:
        """``A_a A_b`` of the 2D Airy vector, ``shape + (3, 3)``."""
        A = airy_vector(self.q)
        return A[..., :, None] * A[..., None, :]

    @cached_property
    def monomials(self) -> np.ndarray:
        """The five monomials of the 2D quartic form ``D(q)``, ``shape + (5,)``."""
        q = wavevectors(self.q, 2)
        return _quartic_monomials(q[..., 0], q[..., 1])


class AiryBasis(Basis):  # TEMPORARY shim during the one-stack change (removed with models.py)
    @classmethod
    def at(cls, qx, qy=None):
        if qy is None:
            return Basis.at(qx)
        qx, qy = np.broadcast_arrays(np.asarray(qx, dtype=float), np.asarray(qy, dtype=float))
        return Basis.at(np.stack([qx, qy], axis=-1))


def quartic_coefficients(tensor: ElasticTensor, *, g: float = 1.0) -> np.ndarray:
    """Coefficients ``(d40, d31, d22, d13, d04)`` of ``D(q) = A.S.A / g`` for a 2D tensor."""
    if not isinstance(tensor, ElasticTensor):
        raise TypeError(f"tensor must be an ElasticTensor, got {type(tensor).__name__}")
    if tensor.dim != 2:
        raise ValueError(f"the quartic form D(q) = A.S.A is of a 2D tensor, got a {tensor.dim}D one")
    S = tensor.compliance("voigt") / _check_g(g)
    return np.array([S[1, 1], -2 * S[1, 2], 2 * S[0, 1] + S[2, 2], -2 * S[0, 2], S[0, 0]])


def quartic_prediction(coefficients: np.ndarray, basis: Basis) -> np.ndarray:
    """``A_a A_b / D(q)`` on a 2D basis, NaN where ``D(q) <= 0`` (q = 0, or not a positive form).

    NaN marks "no prediction here": a fit penalises it, :func:`quartic_correlations`
    writes 0 there. Shape ``basis.shape + (3, 3)``.
    """
    D = basis.monomials @ np.asarray(coefficients, dtype=float)
    D = np.where(D > 0, D, np.nan)
    return basis.products / D[..., None, None]


def quartic_correlations(coefficients: np.ndarray, q: np.ndarray) -> np.ndarray:
    """``C_ab(q) = A_a A_b / D(q)`` for quartic coefficients ``(d40, d31, d22, d13, d04)``.

    Equal to :func:`stress_correlations` for ``quartic_coefficients(tensor, g=g)``;
    0 at ``q = 0`` and wherever ``D(q) <= 0``. Shape ``q.shape[:-1] + (3, 3)``.
    """
    C = quartic_prediction(coefficients, Basis.at(q))
    return np.where(np.isnan(C), 0.0, C)


def _airy_quadratic_form(tensor: ElasticTensor, A: np.ndarray) -> np.ndarray:
    S = tensor.compliance("voigt")
    return np.einsum("...i,ij,...j->...", A, S, A)


def airy_correlator(tensor: ElasticTensor, q: np.ndarray, *, g: float = 1.0) -> np.ndarray:
    """Airy-potential correlator ``<|psi(q)|^2> / A_box = g / (A.S.A)`` of a 2D tensor; 0 at ``q = 0``.

    Scales as ``|q|^-4``; for an isotropic solid it equals ``g Y / |q|^4``.
    """
    g = _check_g(g)
    tensor, q = _tensor_wavevectors(tensor, q)
    A = airy_vector(q)
    denom = _airy_quadratic_form(tensor, A)
    out = np.zeros(denom.shape)
    nonzero = denom > 0.0
    out[nonzero] = g / denom[nonzero]
    return out


def stress_correlations(tensor: ElasticTensor, q: np.ndarray, *, g: float = 1.0) -> np.ndarray:
    """Predicted stress-only correlations ``C_ab(q)``, plain components, for a 2D or 3D tensor.

    2D: ``C_ab = g A_a A_b / (A.S.A)`` (the Airy form), components ``(xx, yy, xy)``.
    3D: the Gaussian restricted to divergence-free stresses (module docstring,
    :func:`transverse_stress_correlations`), components in the Voigt order
    ``(xx, yy, zz, yz, xz, xy)``.

    Parameters
    ----------
    tensor : ElasticTensor
        The solid's stiffness; its dimension ``d`` is that of the wavevectors.
    q : array_like, shape (..., d)
        Wavevectors, the last axis their Cartesian components (any units).
    g : float, keyword-only
        Ensemble prefactor: ``k_B T`` or the Edwards angoricity (stress units x area in 2D,
        x volume in 3D).

    Returns
    -------
    ndarray, shape ``q.shape[:-1] + (n, n)``
        ``n = 3`` in 2D, 6 in 3D. Symmetric in the last two axes; zero at ``q = 0``.
        Normalised as ``<s_a(q) s_b(q)^*> / V_box`` with ``s(q) = sum_p v_p sigma_p
        e^{-i q.r_p}`` (``v_p`` the particle's area or volume).
    """
    g = _check_g(g)
    tensor, q = _tensor_wavevectors(tensor, q)
    if tensor.dim == 3:
        return transverse_stress_correlations(tensor, q, g=g)
    A = airy_vector(q)
    denom = _airy_quadratic_form(tensor, A)
    scale = np.zeros(denom.shape)
    nonzero = denom > 0.0
    scale[nonzero] = g / denom[nonzero]
    # A_a A_b first: exactly symmetric in (a, b) (scale * A_a * A_b would round differently)
    return scale[..., None, None] * (A[..., :, None] * A[..., None, :])


def transverse_projector(q: np.ndarray) -> np.ndarray:
    """``P(q) = 1 - q q^T / |q|^2``, shape ``q.shape[:-1] + (d, d)``; 0 at ``q = 0`` (by convention).

    ``P X P`` is divergence free (``q_i (P X P)_ij = 0``) for every symmetric ``X``.
    """
    vec = wavevectors(q)
    d = vec.shape[-1]
    q2 = np.sum(vec * vec, axis=-1)
    out = np.zeros(q2.shape + (d, d))
    ok = q2 > 0
    out[ok] = np.eye(d) - vec[ok][:, :, None] * vec[ok][:, None, :] / q2[ok][:, None, None]
    return out


def _stress_operator(P: np.ndarray, dim: int) -> np.ndarray:
    """Plain-component matrix ``(..., n, n)`` of ``sigma -> P sigma P^T`` (``stress_transformation`` for arrays)."""
    nt = notation(dim)
    n = nt.n_components
    out = np.empty(P.shape[:-2] + (n, n))
    for a, (i, j) in enumerate(nt.pairs):
        for b, (k, l) in enumerate(nt.pairs):
            out[..., a, b] = P[..., i, k] * P[..., j, l] + (P[..., i, l] * P[..., j, k] if k != l else 0.0)
    return out


def balanced_projector(q: np.ndarray) -> np.ndarray:
    """``Pi(q)``: the orthogonal projector, in the Mandel (orthonormal) components, onto the
    force-balanced stresses at ``q`` (``q_i sigma_ij(q) = 0``), shape ``q.shape[:-1] + (n, n)``; 0 at
    ``q = 0``. The matrix of ``X -> P X P`` (``P = 1 - q q^T / |q|^2``), ``W T(P) W^-1``: rank 1 in 2D,
    where it is ``a a^T`` with ``a`` the Airy vector in Mandel components, ``(q_y^2, q_x^2, -sqrt(2) q_x
    q_y) / |q|^2``; rank 3 in 3D (module docstring). The one place the force-balanced subspace is built.
    """
    vec = wavevectors(q)
    dim = vec.shape[-1]
    w = notation(dim).mandel_weights
    # W T(P) W^-1, symmetric since P is
    Pi = w[:, None] * _stress_operator(transverse_projector(vec), dim) / w[None, :]
    return 0.5 * (Pi + np.swapaxes(Pi, -1, -2))


def _check_tensor(tensor: object) -> ElasticTensor:
    if not isinstance(tensor, ElasticTensor):
        raise TypeError(f"tensor must be an ElasticTensor, got {type(tensor).__name__}")
    return tensor


def transverse_stress_correlations(tensor: ElasticTensor, q: np.ndarray, *, g: float = 1.0) -> np.ndarray:
    """The stress-only Gaussian restricted to divergence-free stresses, any dimension.

    ``C = g W^-1 Pi (Pi S Pi + c (1 - Pi))^-1 Pi W^-1`` (module docstring) in the plain
    components of the tensor's dimension, shape ``q.shape[:-1] + (n, n)``; 0 at
    ``q = 0``. For a 2D tensor it equals the Airy form of :func:`stress_correlations`
    (to rounding); for a 3D tensor :func:`stress_correlations` is this function.
    """
    g = _check_g(g)
    tensor, q = _tensor_wavevectors(tensor, q)
    w = notation(tensor.dim).mandel_weights
    Pi = balanced_projector(q)
    S = tensor.compliance("mandel")
    c = float(np.trace(S)) / S.shape[0]
    eye = np.eye(S.shape[0])
    Q = np.einsum("...ij,jk,...kl->...il", Pi, S, Pi) + c * (eye - Pi)
    C = g * np.einsum("...ij,...jk->...ik", Pi, np.linalg.solve(Q, Pi))
    C = 0.5 * (C + np.swapaxes(C, -1, -2))  # symmetric to the last bit
    return C / (w[:, None] * w[None, :])


def isotropic_stress_correlations(K: float, mu: float, q: np.ndarray, *, g: float = 1.0) -> np.ndarray:
    """Closed form for an isotropic solid in ``d = 2`` or 3 dimensions (module docstring).

    ``C_ijkl = 2 g mu [(P_ik P_jl + P_il P_jk) / 2 + lambda / (lambda + 2 mu) P_ij P_kl]``,
    ``lambda = K - 2 mu / d``, ``P = 1 - q q^T / |q|^2``; plain components of the notation of
    ``d = q.shape[-1]`` dimensions, shape ``q.shape[:-1] + (n, n)``; 0 at ``q = 0``. ``K`` and
    ``mu`` are the moduli of that dimension (area moduli in 2D).
    """
    g = _check_g(g)
    K = _check_positive("K", K)
    mu = _check_positive("mu", mu)
    P = transverse_projector(q)
    dim = P.shape[-1]
    lam = K - 2.0 * mu / dim
    nt = notation(dim)
    n = nt.n_components
    out = np.empty(P.shape[:-2] + (n, n))
    for a, (i, j) in enumerate(nt.pairs):
        for b, (k, l) in enumerate(nt.pairs):
            out[..., a, b] = 0.5 * (P[..., i, k] * P[..., j, l] + P[..., i, l] * P[..., j, k]) + (
                lam / (lam + 2.0 * mu)
            ) * P[..., i, j] * P[..., k, l]
    return 2.0 * g * mu * out


def angular_profiles(tensor: ElasticTensor, theta: np.ndarray, *, g: float = 1.0) -> dict[str, np.ndarray]:
    """The six components ``C(theta)`` on the unit circle, keyed ``xxxx, yyyy, xyxy, xxyy, xxxy, yyxy``.

    ``theta`` is the angle of ``q`` from the ``q_x`` axis (counter-clockwise).
    """
    theta = np.asarray(theta, dtype=float)
    C = stress_correlations(tensor, np.stack([np.cos(theta), np.sin(theta)], axis=-1), g=g)
    return {name: C[..., i, j] for name, (i, j) in COMPONENTS.items()}


def isotropic_prefactor(K: float, mu: float, *, g: float = 1.0) -> float:
    """Amplitude ``g Y = 4 g K mu / (K + mu)`` of ``C_xxxx = g Y sin^4(theta)`` (isotropic solid)."""
    g = _check_g(g)
    K = _check_positive("K", K)
    mu = _check_positive("mu", mu)
    return 4.0 * g * K * mu / (K + mu)


def _matrix_from_entries(xxxx, yyyy, xyxy, xxyy, xxxy, yyxy) -> np.ndarray:
    return np.stack(
        [
            np.stack([xxxx, xxyy, xxxy], axis=-1),
            np.stack([xxyy, yyyy, yyxy], axis=-1),
            np.stack([xxxy, yyxy, xyxy], axis=-1),
        ],
        axis=-2,
    )


def triangular_correlations(theta: np.ndarray, K: float, mu: float, *, g: float = 1.0) -> np.ndarray:
    """Closed form for an isotropic solid / triangular lattice (paper's Eq. isotropicCorrel).

    ``C = g (K mu / (K + mu)) M(theta)`` with
    ``M = [[4 s^4, sin^2 2t, -4 s^3 c], [., 4 c^4, -4 s c^3], [., ., sin^2 2t]]``.
    The prefactor ``K mu / (K + mu) = Y / 4`` is the inverse of the paper's
    ``4 K_2D``; see the module docstring. Returns shape ``theta.shape + (3, 3)``.
    """
    amplitude = isotropic_prefactor(K, mu, g=g) / 4.0
    theta = np.asarray(theta, dtype=float)
    s, c = np.sin(theta), np.cos(theta)
    sin2sq = np.sin(2.0 * theta) ** 2
    return amplitude * _matrix_from_entries(
        4 * s**4, 4 * c**4, sin2sq, sin2sq, -4 * s**3 * c, -4 * s * c**3
    )


def square_correlations(
    theta: np.ndarray, K: float, mu_p: float, mu_s: float, *, g: float = 1.0
) -> np.ndarray:
    """Closed form for a square lattice (paper's Eq. SquareCorrel, axes along the bonds).

    With ``C_A = (K + mu_p) / (4 K mu_p)`` and ``C_B = 1/mu_s - 1/mu_p``,
    ``C_xxxx = g / (C_A sin^-4 + C_B tan^-2)`` etc.; written here with numerator and
    denominator multiplied through so that the axes (``sin`` or ``cos`` = 0) are regular:
    ``C_xxxx = g s^4 / (C_A + C_B s^2 c^2)``. Returns shape ``theta.shape + (3, 3)``.
    """
    g = _check_g(g)
    K = _check_positive("K", K)
    mu_p = _check_positive("mu_p", mu_p)
    mu_s = _check_positive("mu_s", mu_s)
    C_A = (K + mu_p) / (4.0 * K * mu_p)
    C_B = 1.0 / mu_s - 1.0 / mu_p
    theta = np.asarray(theta, dtype=float)
    s, c = np.sin(theta), np.cos(theta)
    d = g / (C_A + C_B * s * s * c * c)
    return _matrix_from_entries(
        d * s**4, d * c**4, d * s * s * c * c, d * s * s * c * c, -d * s**3 * c, -d * s * c**3
    )


def misfit_stress(tensor: ElasticTensor, q: np.ndarray) -> np.ndarray:
    """``s(n) = K(n) : 1``, the stress of a unit dilation centre at wavevector ``q`` (module docstring,
    Frozen misfit), plain components of the tensor's dimension, shape ``q.shape[:-1] + (n,)``;
    0 at ``q = 0``. Transverse, ``n_i s_ij = 0``."""
    tensor, vec = _tensor_wavevectors(tensor, q)
    dim = tensor.dim
    q2 = np.sum(vec * vec, axis=-1)
    ok = q2 > 0
    n = np.zeros_like(vec)
    n[ok] = vec[ok] / np.sqrt(q2[ok])[:, None]
    C = tensor.tensor
    CI = np.einsum("ijkk->ij", C)  # C : 1
    A = np.einsum("...j,ijkl,...l->...ik", n, C, n)
    A[~ok] = np.eye(dim)
    b = np.linalg.solve(A, np.einsum("...j,ij->...i", n, CI)[..., None])[..., 0]  # (nCn)^-1 (n . C:1)
    strain = 0.5 * (b[..., :, None] * n[..., None, :] + n[..., :, None] * b[..., None, :])
    sigma = CI - np.einsum("ijkl,...kl->...ij", C, strain)  # K : 1 = C:1 - C:(N:C:1)
    out = np.stack([sigma[..., i, j] for i, j in notation(dim).pairs], axis=-1)
    out[~ok] = 0.0
    return out


def misfit_stress_correlations(tensor: ElasticTensor, q: np.ndarray, *, g: float = 1.0) -> np.ndarray:
    """Correlations of the frozen stress of random dilation centres, ``C_ab = g s_a(n) s_b(n)``
    (module docstring, Frozen misfit): plain components, shape ``q.shape[:-1] + (n, n)``, 0 at
    ``q = 0``; ``g`` the variance of the dilational eigenstrain times the volume (area in 2D)."""
    g = _check_g(g)
    s = misfit_stress(tensor, q)
    return g * s[..., :, None] * s[..., None, :]
