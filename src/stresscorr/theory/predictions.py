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
the quartic monomials are built: :class:`AiryBasis` holds both at a set of wavevectors,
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

import numpy as np

from .notation import COMPONENTS, notation, real_array
from .tensors import ElasticTensor, _check_positive, _Stiffness
from .tensors3d import ElasticTensor3D

__all__ = [
    "QUARTIC_COEFFICIENTS",
    "AiryBasis",
    "airy_correlator",
    "airy_vector",
    "angular_profiles",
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


def _wavevectors(qx: np.ndarray, qy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    qx = real_array(qx, "qx")
    qy = real_array(qy, "qy")
    try:
        qx, qy = np.broadcast_arrays(qx, qy)
    except ValueError as exc:
        raise ValueError(f"qx and qy must broadcast together, got shapes {qx.shape} and {qy.shape}") from exc
    for name, q in (("qx", qx), ("qy", qy)):
        if not np.all(np.isfinite(q)):
            bad = tuple(int(k) for k in np.argwhere(~np.isfinite(q))[0])
            where = f"{name}[{', '.join(map(str, bad))}]" if bad else name
            raise ValueError(f"qx and qy must be finite; {where} = {float(q[bad])!r}")
    return qx, qy


def airy_vector(qx: np.ndarray, qy: np.ndarray) -> np.ndarray:
    """Plain Airy vector ``A(q) = (q_y^2, q_x^2, -q_x q_y)``, shape ``qx.shape + (3,)``."""
    qx, qy = _wavevectors(qx, qy)
    return np.stack([qy * qy, qx * qx, -qx * qy], axis=-1)


#: Names of the coefficients of ``D(q)``, in the order of :func:`quartic_coefficients`.
QUARTIC_COEFFICIENTS = ("d40", "d31", "d22", "d13", "d04")


def _quartic_monomials(qx: np.ndarray, qy: np.ndarray) -> np.ndarray:
    return np.stack([qx**4, qx**3 * qy, qx**2 * qy**2, qx * qy**3, qy**4], axis=-1)


@dataclass(frozen=True, eq=False)
class AiryBasis:
    """The Airy vector at a set of wavevectors, and what every prediction is built from.

    Build it with :meth:`at`. ``products[..., a, b] = A_a A_b`` (the transverse basis:
    every force-balanced correlation is a multiple of it) and ``monomials`` the five
    monomials of ``D(q)`` in the order of :data:`QUARTIC_COEFFICIENTS`; both are computed
    once, so that a fit evaluates its model many times at the same points cheaply.
    """

    qx: np.ndarray
    qy: np.ndarray
    products: np.ndarray
    monomials: np.ndarray

    @classmethod
    def at(cls, qx: np.ndarray, qy: np.ndarray) -> "AiryBasis":
        """The basis at wavevectors ``(qx, qy)`` (broadcastable arrays, any units)."""
        qx, qy = _wavevectors(qx, qy)
        A = airy_vector(qx, qy)
        return cls(qx, qy, A[..., :, None] * A[..., None, :], _quartic_monomials(qx, qy))

    @property
    def shape(self) -> tuple[int, ...]:
        """Shape of the wavevector arrays (predictions have ``shape + (3, 3)``)."""
        return self.qx.shape

    @property
    def at_zero(self) -> np.ndarray:
        """True at ``q = 0``, the mean stress, where no model predicts anything."""
        return (self.qx == 0) & (self.qy == 0)


def quartic_coefficients(tensor: ElasticTensor, *, g: float = 1.0) -> np.ndarray:
    """Coefficients ``(d40, d31, d22, d13, d04)`` of ``D(q) = A.S.A / g`` for a tensor."""
    if not isinstance(tensor, ElasticTensor):
        raise TypeError(f"tensor must be an ElasticTensor, got {type(tensor).__name__}")
    S = tensor.compliance("voigt") / _check_g(g)
    return np.array([S[1, 1], -2 * S[1, 2], 2 * S[0, 1] + S[2, 2], -2 * S[0, 2], S[0, 0]])


def quartic_prediction(coefficients: np.ndarray, basis: AiryBasis) -> np.ndarray:
    """``A_a A_b / D(q)`` on a basis, NaN where ``D(q) <= 0`` (q = 0, or not a positive form).

    NaN marks "no prediction here": a fit penalises it, :func:`quartic_correlations`
    writes 0 there. Shape ``basis.shape + (3, 3)``.
    """
    D = basis.monomials @ np.asarray(coefficients, dtype=float)
    D = np.where(D > 0, D, np.nan)
    return basis.products / D[..., None, None]


def quartic_correlations(coefficients: np.ndarray, qx: np.ndarray, qy: np.ndarray) -> np.ndarray:
    """``C_ab(q) = A_a A_b / D(q)`` for quartic coefficients ``(d40, d31, d22, d13, d04)``.

    Equal to :func:`stress_correlations` for ``quartic_coefficients(tensor, g=g)``;
    0 at ``q = 0`` and wherever ``D(q) <= 0``. Shape ``broadcast(qx, qy).shape + (3, 3)``.
    """
    C = quartic_prediction(coefficients, AiryBasis.at(qx, qy))
    return np.where(np.isnan(C), 0.0, C)


def _airy_quadratic_form(tensor: ElasticTensor, A: np.ndarray) -> np.ndarray:
    S = tensor.compliance("voigt")
    return np.einsum("...i,ij,...j->...", A, S, A)


def airy_correlator(tensor: ElasticTensor, qx: np.ndarray, qy: np.ndarray, *, g: float = 1.0) -> np.ndarray:
    """Airy-potential correlator ``<|psi(q)|^2> / A_box = g / (A.S.A)``; 0 at ``q = 0``.

    Scales as ``|q|^-4``; for an isotropic solid it equals ``g Y / |q|^4``.
    """
    g = _check_g(g)
    A = airy_vector(qx, qy)
    denom = _airy_quadratic_form(tensor, A)
    out = np.zeros(denom.shape)
    nonzero = denom > 0.0
    out[nonzero] = g / denom[nonzero]
    return out


def stress_correlations(
    tensor: ElasticTensor | ElasticTensor3D,
    qx: np.ndarray,
    qy: np.ndarray,
    qz: np.ndarray | None = None,
    *,
    g: float = 1.0,
) -> np.ndarray:
    """Predicted stress-only correlations ``C_ab(q)``, plain components, for a 2D or 3D tensor.

    2D: ``C_ab = g A_a A_b / (A.S.A)`` (the Airy form), components ``(xx, yy, xy)``.
    3D: the Gaussian restricted to divergence-free stresses (module docstring,
    :func:`transverse_stress_correlations`), components in the Voigt order
    ``(xx, yy, zz, yz, xz, xy)``.

    Parameters
    ----------
    tensor : ElasticTensor or ElasticTensor3D
        The solid's stiffness; its dimension decides how many wavevector components it takes.
    qx, qy : array_like
        Wavevector components (any broadcastable shapes, any units).
    qz : array_like, optional
        The third component, for (and only for) a 3D tensor.
    g : float, keyword-only
        Ensemble prefactor: ``k_B T`` or the Edwards angoricity (stress units x area in 2D,
        x volume in 3D).

    Returns
    -------
    ndarray, shape ``broadcast(qx, qy[, qz]).shape + (n, n)``
        ``n = 3`` in 2D, 6 in 3D. Symmetric in the last two axes; zero at ``q = 0``.
        Normalised as ``<s_a(q) s_b(q)^*> / V_box`` with ``s(q) = sum_p v_p sigma_p
        e^{-i q.r_p}`` (``v_p`` the particle's area or volume).
    """
    g = _check_g(g)
    if isinstance(tensor, ElasticTensor3D):
        if qz is None:
            raise TypeError("a 3D tensor needs three wavevector components: stress_correlations(tensor, qx, qy, qz)")
        return transverse_stress_correlations(tensor, qx, qy, qz, g=g)
    if not isinstance(tensor, ElasticTensor):
        raise TypeError(f"tensor must be an ElasticTensor, got {type(tensor).__name__}")
    if qz is not None:
        raise TypeError("a 2D tensor takes two wavevector components (qx, qy), got qz as well")
    A = airy_vector(qx, qy)
    denom = _airy_quadratic_form(tensor, A)
    scale = np.zeros(denom.shape)
    nonzero = denom > 0.0
    scale[nonzero] = g / denom[nonzero]
    # A_a A_b first: exactly symmetric in (a, b) (scale * A_a * A_b would round differently)
    return scale[..., None, None] * (A[..., :, None] * A[..., None, :])


_AXIS_NAMES = ("qx", "qy", "qz")


def _wavevector_components(q: tuple) -> tuple[np.ndarray, ...]:
    """``(qx, qy[, qz])`` as broadcast, finite float arrays (the messages of :func:`_wavevectors` in 2D)."""
    names = _AXIS_NAMES[: len(q)]
    listed = " and ".join(names) if len(names) == 2 else f"{', '.join(names[:-1])} and {names[-1]}"
    q = tuple(real_array(c, name) for c, name in zip(q, names))
    try:
        q = tuple(np.broadcast_arrays(*q))
    except ValueError as exc:
        shapes = [str(c.shape) for c in q]
        shown = " and ".join(shapes) if len(shapes) == 2 else f"{', '.join(shapes[:-1])} and {shapes[-1]}"
        raise ValueError(f"{listed} must broadcast together, got shapes {shown}") from exc
    for name, c in zip(names, q):
        if not np.all(np.isfinite(c)):
            bad = tuple(int(k) for k in np.argwhere(~np.isfinite(c))[0])
            where = f"{name}[{', '.join(map(str, bad))}]" if bad else name
            raise ValueError(f"{listed} must be finite; {where} = {float(c[bad])!r}")
    return q


def _components(qx, qy, qz) -> tuple:
    return (qx, qy) if qz is None else (qx, qy, qz)


def transverse_projector(qx: np.ndarray, qy: np.ndarray, qz: np.ndarray | None = None) -> np.ndarray:
    """``P(q) = 1 - q q^T / |q|^2``, shape ``broadcast(q).shape + (d, d)``; 0 at ``q = 0`` (by convention).

    ``P X P`` is divergence free (``q_i (P X P)_ij = 0``) for every symmetric ``X``.
    """
    q = _wavevector_components(_components(qx, qy, qz))
    vec = np.stack(q, axis=-1)
    q2 = np.sum(vec * vec, axis=-1)
    out = np.zeros(q2.shape + (len(q), len(q)))
    ok = q2 > 0
    out[ok] = np.eye(len(q)) - vec[ok][:, :, None] * vec[ok][:, None, :] / q2[ok][:, None, None]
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


def _check_tensor(tensor: object) -> _Stiffness:
    if not isinstance(tensor, (ElasticTensor, ElasticTensor3D)):
        raise TypeError(f"tensor must be an ElasticTensor or ElasticTensor3D, got {type(tensor).__name__}")
    return tensor


def transverse_stress_correlations(
    tensor: ElasticTensor | ElasticTensor3D,
    qx: np.ndarray,
    qy: np.ndarray,
    qz: np.ndarray | None = None,
    *,
    g: float = 1.0,
) -> np.ndarray:
    """The stress-only Gaussian restricted to divergence-free stresses, any dimension.

    ``C = g W^-1 Pi (Pi S Pi + c (1 - Pi))^-1 Pi W^-1`` (module docstring) in the plain
    components of the tensor's dimension, shape ``broadcast(q).shape + (n, n)``; 0 at
    ``q = 0``. For a 2D tensor it equals the Airy form of :func:`stress_correlations`
    (to rounding); for a 3D tensor :func:`stress_correlations` is this function.
    """
    g = _check_g(g)
    tensor = _check_tensor(tensor)
    q = _components(qx, qy, qz)
    if len(q) != tensor.dim:
        raise TypeError(f"a {tensor.dim}D tensor takes {tensor.dim} wavevector components, got {len(q)}")
    dim = tensor.dim
    w = notation(dim).mandel_weights
    # Pi in the orthonormal (Mandel) basis: W T(P) W^-1, symmetric since P is
    Pi = w[:, None] * _stress_operator(transverse_projector(*q), dim) / w[None, :]
    Pi = 0.5 * (Pi + np.swapaxes(Pi, -1, -2))
    S = tensor.compliance("mandel")
    c = float(np.trace(S)) / S.shape[0]
    eye = np.eye(S.shape[0])
    Q = np.einsum("...ij,jk,...kl->...il", Pi, S, Pi) + c * (eye - Pi)
    C = g * np.einsum("...ij,...jk->...ik", Pi, np.linalg.solve(Q, Pi))
    C = 0.5 * (C + np.swapaxes(C, -1, -2))  # symmetric to the last bit
    return C / (w[:, None] * w[None, :])


def isotropic_stress_correlations(
    K: float, mu: float, qx: np.ndarray, qy: np.ndarray, qz: np.ndarray | None = None, *, g: float = 1.0
) -> np.ndarray:
    """Closed form for an isotropic solid in ``d = 2`` or 3 dimensions (module docstring).

    ``C_ijkl = 2 g mu [(P_ik P_jl + P_il P_jk) / 2 + lambda / (lambda + 2 mu) P_ij P_kl]``,
    ``lambda = K - 2 mu / d``, ``P = 1 - q q^T / |q|^2``; plain components of the notation of
    ``d`` dimensions, shape ``broadcast(q).shape + (n, n)``; 0 at ``q = 0``. ``K`` and ``mu``
    are the moduli of that dimension (area moduli in 2D).
    """
    g = _check_g(g)
    K = _check_positive("K", K)
    mu = _check_positive("mu", mu)
    q = _components(qx, qy, qz)
    dim = len(q)
    lam = K - 2.0 * mu / dim
    P = transverse_projector(*q)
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
    C = stress_correlations(tensor, np.cos(theta), np.sin(theta), g=g)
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


def misfit_stress(tensor: ElasticTensor | ElasticTensor3D, qx: np.ndarray, qy: np.ndarray,
                  qz: np.ndarray | None = None) -> np.ndarray:
    """``s(n) = K(n) : 1``, the stress of a unit dilation centre at wavevector ``q`` (module docstring,
    Frozen misfit), plain components of the tensor's dimension, shape ``broadcast(q).shape + (n,)``;
    0 at ``q = 0``. Transverse, ``n_i s_ij = 0``."""
    tensor = _check_tensor(tensor)
    q = _components(qx, qy, qz)
    if len(q) != tensor.dim:
        raise TypeError(f"a {tensor.dim}D tensor takes {tensor.dim} wavevector components, got {len(q)}")
    q = _wavevector_components(q)
    dim = tensor.dim
    vec = np.stack(q, axis=-1)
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


def misfit_stress_correlations(tensor: ElasticTensor | ElasticTensor3D, qx: np.ndarray, qy: np.ndarray,
                               qz: np.ndarray | None = None, *, g: float = 1.0) -> np.ndarray:
    """Correlations of the frozen stress of random dilation centres, ``C_ab = g s_a(n) s_b(n)``
    (module docstring, Frozen misfit): plain components, shape ``broadcast(q).shape + (n, n)``, 0 at
    ``q = 0``; ``g`` the variance of the dilational eigenstrain times the volume (area in 2D)."""
    g = _check_g(g)
    s = misfit_stress(tensor, qx, qy, qz)
    return g * s[..., :, None] * s[..., None, :]
