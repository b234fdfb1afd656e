"""Streaming, mergeable ensemble statistics (Welford / Chan et al.).

A :class:`RunningStats` holds the count, mean and sum of squared deviations of a stream
of equally shaped arrays, so that the maps of every sample need not be kept. Two
accumulators built on disjoint sets of samples (other processes, other machines) merge
into the statistics of the union with :meth:`RunningStats.merge`, exactly up to
rounding (Chan, Golub & LeVeque 1979).

Conventions
    ``variance`` is the unbiased sample variance (``ddof = 1``); ``stderr`` is the
    standard error of the mean, ``sqrt(variance / n)``. Both are NaN while ``n < 2``.
Memory
    The state is two float64 arrays of the pushed shape (mean and sum of squared
    deviations). :meth:`RunningStats.push` updates them in blocks of :data:`BLOCK`
    elements, so a push of a large map (a 3D grid) adds two block-sized temporaries, not
    two copies of the map; the result is the same to the last bit (element-wise updates).
"""

from __future__ import annotations

import numpy as np

__all__ = ["BLOCK", "RunningStats"]

#: Elements updated together by :meth:`RunningStats.push` (8 MB of float64 per temporary).
BLOCK = 1 << 20


class RunningStats:
    """Running mean and variance of arrays of a fixed shape.

    Parameters
    ----------
    shape : tuple of int
        Shape of every pushed array.
    """

    def __init__(self, shape: tuple[int, ...]) -> None:
        self.shape = tuple(int(s) for s in shape)
        self.n = 0
        self._mean = np.zeros(self.shape)
        self._m2 = np.zeros(self.shape)

    def push(self, x: np.ndarray) -> None:
        """Add one sample (copied; the caller's array is not kept)."""
        x = np.asarray(x, dtype=float)
        if x.shape != self.shape:
            raise ValueError(f"expected an array of shape {self.shape}, got {x.shape}")
        self.n += 1
        flat_x = x.reshape(-1)
        mean, m2 = self._mean.reshape(-1), self._m2.reshape(-1)  # views: the state is C-contiguous
        for start in range(0, flat_x.size, BLOCK):
            block = slice(start, start + BLOCK)
            xb = flat_x[block]
            delta = xb - mean[block]
            mean[block] += delta / self.n
            # m2 += delta * (x - new mean), with one temporary less
            xb = xb - mean[block]
            xb *= delta
            m2[block] += xb

    def select(self, key: object) -> tuple[np.ndarray, np.ndarray]:
        """``(mean[key], stderr[key])`` computed for the selected entries only (e.g. one column of a map)."""
        if self.n == 0:
            shape = np.empty(self.shape)[key].shape
            return np.full(shape, np.nan), np.full(shape, np.nan)
        mean = np.array(self._mean[key], copy=True)
        if self.n < 2:
            return mean, np.full(mean.shape, np.nan)
        return mean, np.sqrt((self._m2[key] / (self.n - 1)) / max(self.n, 1))

    def merge(self, other: "RunningStats") -> None:
        """Fold ``other``'s samples into this accumulator (``other`` is unchanged)."""
        if not isinstance(other, RunningStats):
            raise TypeError(f"can only merge another RunningStats, got {type(other).__name__}")
        if other.shape != self.shape:
            raise ValueError(f"cannot merge statistics of shape {other.shape} into shape {self.shape}")
        if other.n == 0:
            return
        if self.n == 0:
            self.n, self._mean, self._m2 = other.n, other._mean.copy(), other._m2.copy()
            return
        n = self.n + other.n
        delta = other._mean - self._mean
        self._mean = self._mean + delta * (other.n / n)
        self._m2 = self._m2 + other._m2 + delta * delta * (self.n * other.n / n)
        self.n = n

    def copy(self) -> "RunningStats":
        new = RunningStats(self.shape)
        new.n, new._mean, new._m2 = self.n, self._mean.copy(), self._m2.copy()
        return new

    @property
    def mean(self) -> np.ndarray:
        """Mean of the pushed samples (a copy); NaN before any push."""
        return self._mean.copy() if self.n else np.full(self.shape, np.nan)

    @property
    def variance(self) -> np.ndarray:
        """Unbiased sample variance; NaN while fewer than 2 samples."""
        if self.n < 2:
            return np.full(self.shape, np.nan)
        return self._m2 / (self.n - 1)

    @property
    def stderr(self) -> np.ndarray:
        """Standard error of the mean, ``sqrt(variance / n)``; NaN while ``n < 2``."""
        return np.sqrt(self.variance / max(self.n, 1))
