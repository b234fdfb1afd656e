"""Decorrelation of the snapshots of a thermal sample (``sampling = "thermal"``).

The thermal prediction is an ensemble average over independent Boltzmann configurations; the
snapshots of one seed are ``snapshot_every`` steps apart, and the slowest modes, those at the
lowest ``|q|``, may not have forgotten the previous snapshot. :func:`snapshot_decorrelation`
measures it: the Fourier modes of the stress (times area),
``s(q) = sum_p a_p sigma_p exp(-i q.x_p)``, on the reciprocal-lattice vectors of the box with
``0 < |q| a <= q_max`` (``a`` the mean spacing), the time mean of each mode removed (a frozen
part, e.g. of a disordered lattice, does not decorrelate and is not what is measured), and the
lag-1 correlation coefficient over all these modes and the three components,

    rho = Re sum_t sum_q conj(ds_t) ds_{t+1} / sqrt(sum_t |ds_t|^2 sum_t |ds_{t+1}|^2).

Threshold (:data:`DECORRELATION_THRESHOLD` = 0.3): for Gaussian modes with lag-1 correlation
``rho`` the estimates ``|s|^2`` of consecutive snapshots correlate by ``rho^2``; for an AR(1)
sequence the variance of the mean of ``|s|^2`` over ``n`` snapshots is larger than for independent
ones by ``(1 + rho^2) / (1 - rho^2)``: 1.2 at ``rho = 0.3``, i.e. standard errors (the jackknife
over frames treats them as independent) understated by under 10%. Above it the snapshots are too
close: raise ``snapshot_every``.
"""

from __future__ import annotations

import warnings
from typing import Any, Sequence

import numpy as np

from ..sample import Sample

__all__ = ["DECORRELATION_THRESHOLD", "SnapshotCorrelationWarning", "low_q_modes", "snapshot_decorrelation"]

#: Lag-1 correlation of the low-|q| stress modes above which snapshots count as too close.
DECORRELATION_THRESHOLD = 0.3
#: Largest ``|q| a`` of the modes measured.
Q_MAX = 1.0


class SnapshotCorrelationWarning(UserWarning):
    """Consecutive thermal snapshots are correlated above :data:`DECORRELATION_THRESHOLD`."""


def _wavevectors(box: Sequence[float], spacing: float, q_max: float) -> np.ndarray:
    """The reciprocal-lattice vectors ``(M, d)`` of the box with ``0 < |q| a <= q_max``, one of each pair
    ``(q, -q)`` (``s(-q) = conj s(q)`` for a real field): the last non-zero mode number positive."""
    lengths = np.asarray(box, dtype=float)
    d = lengths.size
    n = np.floor(q_max * lengths / (2 * np.pi * spacing)).astype(int)
    k = np.stack(np.meshgrid(*[np.arange(-m, m + 1) for m in n], indexing="ij"), -1).reshape(-1, d)
    keep = np.zeros(k.shape[0], dtype=bool)
    undecided = np.ones(k.shape[0], dtype=bool)
    for axis in range(d - 1, -1, -1):
        keep |= undecided & (k[:, axis] > 0)
        undecided &= k[:, axis] == 0
    q = 2 * np.pi * k[keep] / lengths
    return q[np.linalg.norm(q, axis=1) * spacing <= q_max]


def low_q_modes(sample: Sample, q: np.ndarray) -> np.ndarray:
    """``s(q)`` of the stress times area (volume) at the wavevectors ``q`` ``(M, d)``: shape ``(M, n)``."""
    phase = np.exp(-1j * (sample.positions @ q.T))  # (N, M)
    weighted = sample.stress * np.asarray(sample.areas)[:, None]
    return phase.T @ weighted


def snapshot_decorrelation(frames: Sequence[Sample], *, q_max: float = Q_MAX,
                           threshold: float = DECORRELATION_THRESHOLD, warn: bool = True) -> dict[str, Any]:
    """The lag-1 correlation of the low-|q| stress modes between consecutive snapshots.

    Returns
    -------
    dict
        ``lag1`` (rho, None for fewer than 3 frames), ``n_modes``, ``q_max`` (units of
        ``1/a``), ``threshold``, ``too_close`` (rho > threshold). Warns
        (:class:`SnapshotCorrelationWarning`) when too close and ``warn``.
    """
    out: dict[str, Any] = {"lag1": None, "n_modes": 0, "q_max": float(q_max), "threshold": float(threshold),
                           "too_close": False}
    if len(frames) < 3:
        return out
    spacing = frames[0].spacing
    q = _wavevectors(frames[0].box, spacing, q_max)
    if len(q) == 0:
        return out
    s = np.stack([low_q_modes(f, q) for f in frames])  # (T, M, n)
    ds = s - s.mean(axis=0)
    a, b = ds[:-1], ds[1:]
    rho = float(np.real(np.sum(np.conj(a) * b)) / np.sqrt(np.sum(np.abs(a) ** 2) * np.sum(np.abs(b) ** 2)))
    out.update(lag1=rho, n_modes=int(len(q)), too_close=bool(rho > threshold))
    if warn and rho > threshold:
        warnings.warn(
            f"consecutive thermal snapshots are correlated: lag-1 correlation {rho:.2f} of the low-|q| "
            f"stress modes > {threshold} (standard errors understated); raise snapshot_every",
            SnapshotCorrelationWarning, stacklevel=2)
    return out
