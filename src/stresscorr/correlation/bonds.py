r"""Bond-resolved stress: each contact's stress spread uniformly along its bond.

The per-particle stress puts the whole stress of particle ``p``,
``a_p sigma_p = sum_c sym(b_pc (x) f_pc)`` (branch vector ``b_pc`` from the centre to
the contact point, force ``f_pc`` on ``p``; tension positive), at the centre ``r_p``.
Here instead each term ``b (x) f`` is spread uniformly along the segment
``r_p -> r_p + b``; a contact between ``i`` and ``j`` is thus the two-segment path
``r_i ->`` contact point ``-> r_j``. A segment from ``r_0`` along ``d`` with weight ``W``
transforms to

.. math::  W \int_0^1 dt\, e^{-i q.(r_0 + t d)}
           = W\, e^{-i q.r_0} \frac{1 - e^{-i q.d}}{i\, q.d},

so ``q_k (d_k f_l) \int ... = -i f_l (e^{-i q.r_0} - e^{-i q.(r_0 + d)})``: the sum over the
two segments of a contact telescopes to ``-i f_l (e^{-i q.r_i} - e^{-i q.r_j})``, and the
sum over contacts gives ``-i sum_p e^{-i q.r_p} F^net_p``. **For a force-balanced
packing the bond-resolved stress is exactly transverse, ``q_k sigma_kl(q) = 0``, at every
``q``** - not only as ``q -> 0`` like the per-particle stress.

Limits
    * The identity contracts ``q`` with the *branch* index. For central forces
      (``f`` parallel to ``b``) every segment weight is symmetric and transversality holds
      for the symmetric stress used everywhere. With tangential (frictional) forces the
      segment weights are symmetrised here; the antisymmetric part, whose sum per particle
      vanishes only by torque balance, leaves a non-transverse remainder of relative size
      ``O(q b)``.
    * Wall contacts (``j = -1``) have one segment; the wall force is external, so the
      field is not transverse there.
    * The particles' own ``stress`` array is not used: the weights come from the contacts
      (``sum`` of the weights is the virial ``sum_p a_p sigma_p``).

Numerics
    The segment integral is evaluated by ``K``-node Gauss-Legendre quadrature, i.e. each
    segment becomes ``K`` weighted points for the NUFFT. ``K`` is the smallest number of
    nodes whose error bound ``kappa^{2K} (K!)^4 / ((2K + 1) ((2K)!)^3)`` with
    ``kappa = max |q| max |d|`` is below ``eps / 10``; :func:`bond_transform_direct` is the
    exact formula, used by the tests.
"""

from __future__ import annotations

from math import lgamma, log

import numpy as np

from ..sample import Contacts, Sample
from ..theory.notation import notation, symmetric_part
from ..validation import require

__all__ = ["bond_points", "bond_segments", "bond_transform_direct", "quadrature_nodes"]

_MAX_NODES = 64


def bond_segments(sample: Sample) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Segments of the bond-resolved stress: ``(start (S, 2), vector (S, 2), weight (S, 3))``.

    Weights are ``sym(b (x) f)`` in ``(xx, yy, xy)``, tension positive, in stress x area.
    (``(S, d)`` vectors and ``(S, n)`` weights for a ``d``-dimensional sample.)
    """
    contacts = sample.contacts
    if not isinstance(contacts, Contacts):
        raise ValueError("bond-resolved stress needs sample.contacts (got None)")
    f = np.asarray(contacts.force)
    inner = contacts.j >= 0
    starts = [sample.positions[contacts.i], sample.positions[contacts.j[inner]]]
    vectors = [np.asarray(contacts.branch_i), np.asarray(contacts.branch_j)[inner]]
    forces = [f, -f[inner]]
    start = np.concatenate(starts)
    d = np.concatenate(vectors)
    fo = np.concatenate(forces)
    return start, d, symmetric_part(d, fo)


def _log_error_bound(kappa: float, k: int) -> float:
    # log of kappa^{2K} (K!)^4 / ((2K + 1) ((2K)!)^3), the Gauss-Legendre bound on [0, 1]
    return 2 * k * log(kappa) + 4 * lgamma(k + 1) - log(2 * k + 1) - 3 * lgamma(2 * k + 1)


def quadrature_nodes(kappa: float, eps: float) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights on ``[0, 1]`` integrating ``exp(-i kappa t)`` to ``eps / 10``."""
    kappa = float(kappa)
    require(np.isfinite(kappa) and kappa >= 0, "kappa", kappa, must="be finite and >= 0")
    target = log(eps / 10.0)
    k = 1
    if kappa > 0:
        while k < _MAX_NODES and _log_error_bound(kappa, k) > target:
            k += 1
        if _log_error_bound(kappa, k) > target:
            raise ValueError(
                f"bond segments too long for the grid: |q|max |d|max = {kappa:.3g} needs more than "
                f"{_MAX_NODES} quadrature nodes (check the branch vectors or use fewer modes)"
            )
    x, w = np.polynomial.legendre.leggauss(k)
    return 0.5 * (x + 1.0), 0.5 * w


def bond_points(sample: Sample, q_max: float, eps: float) -> tuple[np.ndarray, np.ndarray]:
    """Quadrature points ``(P, 2)`` and weights ``(P, 3)`` whose point transform is the bond stress.

    Accurate to about ``eps`` (relative to the weights) for ``|q| <= q_max``.
    """
    start, d, weight = bond_segments(sample)
    length = _lengths(d)
    kappa = float(q_max) * (float(length.max()) if length.size else 0.0)
    t, w = quadrature_nodes(kappa, eps)
    points = (start[:, None, :] + t[None, :, None] * d[:, None, :]).reshape(-1, sample.dim)
    weights = (weight[:, None, :] * w[None, :, None]).reshape(-1, weight.shape[1])
    return points, weights


def _lengths(d: np.ndarray) -> np.ndarray:
    """``|d|`` of each row (``hypot`` in 2D)."""
    if d.shape[1] == 2:
        return np.hypot(d[:, 0], d[:, 1])
    return np.sqrt(np.sum(d * d, axis=1))


def bond_transform_direct(sample: Sample, *q: np.ndarray) -> np.ndarray:
    """Exact bond-resolved transform (slow, numpy) at the wavevectors ``qx, qy``, shape ``(3,) + qx.shape``."""
    start, d, weight = bond_segments(sample)
    if len(q) != sample.dim:
        raise TypeError(f"bond_transform_direct needs {sample.dim} wavevector components (qx, qy), got {len(q)}")
    q = tuple(np.asarray(c, dtype=float) for c in q)
    shape = q[0].shape
    q = np.stack([c.ravel() for c in q], axis=1)
    n = notation(sample.dim).n_components
    out = np.empty((n, q.shape[0]), dtype=complex)
    for s in range(0, q.shape[0], 64):
        qs = q[s : s + 64]
        kappa = qs @ d.T
        # int_0^1 exp(-i kappa t) dt = exp(-i kappa / 2) sinc(kappa / 2 pi), numpy's sinc
        segment = np.exp(-1j * (qs @ start.T + kappa / 2.0)) * np.sinc(kappa / (2.0 * np.pi))
        out[:, s : s + 64] = (segment @ weight).T
    return out.reshape((n,) + shape)
