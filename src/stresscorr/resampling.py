"""The jackknife standard error, written once for every estimate the package resamples.

``sqrt((n - 1) / n * sum_i (x_i - mean x)^2)`` over ``n`` leave-one-out (or leave-one-block-out,
for near-equal blocks) estimates ``x_i``: the fits of :mod:`stresscorr.comparison`, the E/T of
:mod:`stresscorr.split`, the time correlations and sound speeds of :mod:`stresscorr.dynamics`.
"""

from __future__ import annotations

import numpy as np

__all__ = ["jackknife_error"]


def jackknife_error(leave_one_out: np.ndarray) -> np.ndarray:
    """The jackknife standard error over the first axis of the leave-one-out estimates (NaN for fewer
    than 2)."""
    x = np.asarray(leave_one_out, dtype=float)
    n = x.shape[0]
    if n < 2:
        return np.full(x.shape[1:], np.nan)
    return np.sqrt((n - 1) / n * np.sum((x - x.mean(axis=0)) ** 2, axis=0))
