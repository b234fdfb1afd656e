r"""What the analysis and the comparison do differently by dimension: one table, keyed by ``d``.

Above the estimator every stage is written once; what a dimension changes is looked up in
:data:`REDUCTIONS` (as :mod:`stresscorr.samples.space` does for LAMMPS and
:func:`stresscorr.theory.notation.notation` for the components):

=====================  ==========================================  ==========================================
                       2D (:class:`CircleReduction`)               3D (:class:`SphereReduction`)
=====================  ==========================================  ==========================================
band modes kept        every mode of the band (both of ``q, -q``)  one of each pair ``q, -q``
angular bins           ``n_theta`` bins of ``theta`` on the circle  equal-solid-angle bins of the upper
                                                                   hemisphere, at least
                                                                   :data:`MODES_PER_BIN` modes each
fit points             the band modes                              the bins
component weights      ``1 / median`` of the modes' standard       ``1 /`` rms over the bins of the bins'
                       errors                                      standard errors across samples
leave-one-out fits     from the model's start, full-ensemble       from the full fit, weights of the
                       weights                                     samples kept
stored profiles        the band's ``C(theta)`` (``profiles``)      planar cuts (001), (110), (111) (``cuts``)
force balance: white   ``R = 1/2``                                 ``R = 1/3``
=====================  ==========================================  ==========================================

Why they differ. A 3D band holds ``N x^3 / (6 pi^2)`` modes (``q a <= x``) against
``N x^2 / (4 pi)`` in 2D and each 3D mode carries 21 components: the 3D fit runs on bin
means, whose noise is ``1/sqrt(m S)`` of one mode's with ``m`` modes per bin, and counts
each pair once. The 2D choices are those the published 2D numbers were measured with
(the fit of every band mode, each pair counted twice: the ``chi^2`` of
:class:`~stresscorr.fitting.FitResult` says so); moving 2D onto the 3D rules changes the
fits at the optimiser's tolerance, and was not done in the change that made this table.

Bins on the sphere, chosen from the statistics
    ``n_polar`` bins of ``cos theta`` over ``[0, 1]`` and ``n_azimuth = 4 n_polar`` bins of
    ``phi`` (roughly square at the equator). ``n_polar`` is the largest number that leaves at
    least :data:`MODES_PER_BIN` independent modes per bin on average (``4 n_polar^2 <= n_band
    / MODES_PER_BIN``, at least 2): a bin mean of ``m`` modes and ``S`` samples has a relative
    noise of about ``1 / sqrt(m S)`` on a diagonal component, so 8 modes keep it near
    ``1/sqrt(8 S)`` while the bins still resolve the angular pattern (which varies on the
    scale of a radian).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .fitting import FitTarget, target_from_maps
from .theory.notation import notation
from .theory.predictions import Basis

__all__ = ["MODES_PER_BIN", "REDUCTIONS", "Bins", "CircleReduction", "SphereReduction", "one_of_each_pair",
           "reduction", "wavenumber"]

#: Fewest independent band modes per angular bin on the sphere, on average (module docstring).
MODES_PER_BIN = 8


def wavenumber(q: np.ndarray) -> np.ndarray:
    """``|q|`` of wavevectors ``(..., d)`` (``hypot`` of the components: the estimator's own)."""
    return np.hypot.reduce(np.asarray(q, dtype=float), axis=-1)


def one_of_each_pair(q: np.ndarray, tol: float = 0.0) -> np.ndarray:
    """True for one of each pair ``q, -q`` (``C(-q) = C(q)``): the first component from the last
    that is not zero (beyond ``tol``) is positive."""
    q = np.asarray(q, dtype=float)
    keep = np.zeros(q.shape[:-1], dtype=bool)
    zero_so_far = np.ones(q.shape[:-1], dtype=bool)
    for k in range(q.shape[-1] - 1, -1, -1):
        c = q[..., k]
        keep |= zero_so_far & (c > tol)
        zero_so_far &= np.abs(c) <= tol
    return keep


@dataclass(frozen=True)
class Bins:
    """Angular bins of the band modes: a linear map from mode values to bin means.

    ``index`` is the bin of each band mode, ``shape`` the shape of the bins (``(n_theta,)`` on
    the circle, ``(n_polar, n_azimuth)`` on the hemisphere); ``n_bins`` and ``counts`` (modes per
    bin) follow.
    """

    n_bins: int = field(init=False)
    counts: np.ndarray = field(init=False)

    index: np.ndarray
    shape: tuple[int, ...]

    def __post_init__(self) -> None:
        n = int(np.prod(self.shape))
        object.__setattr__(self, "n_bins", n)
        object.__setattr__(self, "counts", np.bincount(self.index, minlength=n))

    def apply(self, values: np.ndarray) -> np.ndarray:
        """Bin means of ``values`` ``(..., n_band, n_corr)``: ``(..., n_bins, n_corr)``; NaN in empty bins."""
        values = np.asarray(values, dtype=float)
        lead = values.shape[:-2]
        flat = values.reshape((-1,) + values.shape[-2:])
        n, index = self.n_bins, self.index
        out = np.empty((flat.shape[0], n, flat.shape[-1]))
        for k in range(flat.shape[0]):
            for c in range(flat.shape[-1]):
                out[k, :, c] = np.bincount(index, weights=flat[k, :, c], minlength=n)
        with np.errstate(invalid="ignore", divide="ignore"):
            out = out / self.counts[None, :, None]
        return out.reshape(lead + (n, flat.shape[-1]))


class CircleReduction:
    """The 2D rules (module docstring)."""

    dim = 2
    #: ``R`` of white noise (and of a pressure field) on a symmetric band.
    force_balance_white = 0.5
    #: The profiles ``results.h5`` keeps: the band's ``C(theta)``.
    stores = "profiles"

    def band_modes(self, q: np.ndarray, spacing: float, band: tuple[float, float]) -> np.ndarray:
        """Flat grid indices of every mode with ``qa_min < |q| a <= qa_max``."""
        qa = wavenumber(q) * spacing
        return np.flatnonzero((qa > band[0]) & (qa <= band[1]))

    def bins(self, band_q: np.ndarray, n_theta: int) -> Bins:
        """``n_theta`` equal bins of ``theta = atan2(q_y, q_x)`` over ``[0, 2 pi)`` (those of the estimator)."""
        theta = np.mod(np.arctan2(band_q[:, 1], band_q[:, 0]), 2.0 * np.pi)
        index = np.minimum((theta / (2.0 * np.pi) * n_theta).astype(np.int64), n_theta - 1)
        return Bins(index, (int(n_theta),))

    def target(self, res, bins: Bins):
        """Every band mode fitted, weights from the maps' standard errors (:func:`~stresscorr.fitting.fit_model`'s)."""
        mask = np.zeros(res.q.shape[:-1], dtype=bool)
        mask.flat[res.band_modes] = True
        stderr = res.stderr
        if not np.all(np.isfinite(stderr[mask])):
            # One sample: no scatter. Fall back to equal weights (chi2 then has no absolute meaning).
            stderr = np.ones_like(res.mean) * np.nanmax(np.abs(res.mean[mask]))
        return target_from_maps(res.q, res.mean, stderr, mask)

    def leave_one_out(self, target, band_samples: np.ndarray, per_sample: np.ndarray, i):
        """The target without sample ``i`` (or the samples of an index array): the full ensemble's weights."""
        n = band_samples.shape[0]
        left = np.atleast_1d(i)
        loo = (band_samples.sum(axis=0) - band_samples[left].sum(axis=0)) / (n - left.size)
        return target.with_values(loo, loo)

    #: Leave-one-out fits start from the model's own start.
    jackknife_from_fit = False
    #: ``C(r)`` of the maps is a view of this dimension (:func:`stresscorr.views.real_space`).
    real_space = True

    def pair_tolerance(self, res) -> float:
        """How far from 0 a wavevector component of the grid counts as zero (exact zeros in 2D)."""
        return 0.0

    #: The figures of the correlations on the q grid: maps of the q plane.
    grid_figures = ("maps", "theory_maps")
    #: How the angular bins are drawn: as profiles C(theta) (the circle's own profile is the data's).
    bins_figure = None

    def snapshot(self, positions: np.ndarray, radii: np.ndarray | None, spacing: float):
        """What the snapshot of the structure figure draws: the sample itself, ``(positions, radii)``."""
        return positions, radii

    def describe(self, bins: Bins) -> dict[str, Any]:
        """``summary.json``'s ``angular_bins``."""
        counts = bins.counts
        return {"n_theta": bins.shape[0], "modes_per_bin": float(np.mean(counts)), "empty_bins": int(np.sum(counts == 0)),
                "rule": "equal bins of theta = atan2(q_y, q_x) over [0, 2 pi), [analysis] n_theta"}


class SphereReduction:
    """The 3D rules (module docstring)."""

    dim = 3
    force_balance_white = 1.0 / 3.0
    stores = "cuts"

    def band_modes(self, q: np.ndarray, spacing: float, band: tuple[float, float]) -> np.ndarray:
        """Flat grid indices of the modes with ``qa_min < |q| a <= qa_max``, one of each pair ``(q, -q)``
        (the first in lexicographic order of the integer mode from ``q_z``)."""
        q = np.asarray(q, dtype=float)
        qa = np.sqrt(np.sum(q * q, axis=-1)) * spacing
        inside = (qa > band[0]) & (qa <= band[1])
        tol = 1e-12 * float(np.max(np.abs(qa))) / spacing
        return np.flatnonzero(inside & one_of_each_pair(q, tol))

    def bins(self, band_q: np.ndarray, n_theta: int | None = None, n_polar: int | None = None) -> Bins:
        """Equal-solid-angle bins of the upper hemisphere with at least :data:`MODES_PER_BIN` modes
        each on average (module docstring); ``n_theta`` does not apply."""
        q = np.asarray(band_q, dtype=float)
        n_band = q.shape[0]
        if n_polar is None:
            n_polar = max(2, int(np.floor(np.sqrt(n_band / (4.0 * MODES_PER_BIN)))))
        n_azimuth = 4 * n_polar
        norm = np.sqrt(np.sum(q * q, axis=1))
        cos_t = np.clip(np.abs(q[:, 2]) / norm, 0.0, 1.0)  # |.|: a rim mode's partner is the same direction
        phi = np.mod(np.arctan2(q[:, 1], q[:, 0]), 2.0 * np.pi)
        ip = np.minimum(((1.0 - cos_t) * n_polar).astype(np.int64), n_polar - 1)
        ia = np.minimum((phi / (2.0 * np.pi) * n_azimuth).astype(np.int64), n_azimuth - 1)
        return Bins(ip * n_azimuth + ia, (n_polar, n_azimuth))

    def weights(self, per_sample: np.ndarray) -> np.ndarray:
        """Per component rms over the bins of the standard error across samples (1 for one sample)."""
        S = per_sample.shape[0]
        if S < 2:
            return np.ones(per_sample.shape[-1])
        se = np.nanstd(per_sample, axis=0, ddof=1) / np.sqrt(S)
        w = np.sqrt(np.nanmean(se**2, axis=0))
        return 1.0 / np.where(w > 0, w, 1.0)

    def target(self, res, bins: Bins):
        """The bins fitted: their mean over samples, weights from their scatter."""
        per_sample = bins.apply(res.band_samples)  # (S, n_bins, n_corr)
        S = per_sample.shape[0]
        y = per_sample.mean(axis=0)
        err = per_sample.std(axis=0, ddof=1) / np.sqrt(S) if S > 1 else None
        return FitTarget(Basis.at(res.band_q), res.band_samples.mean(axis=0), y, self.weights(per_sample), err,
                         operator=bins.apply)

    def leave_one_out(self, target, band_samples: np.ndarray, per_sample: np.ndarray, i):
        """The target without sample ``i`` (or the samples of an index array), weighted by the samples kept."""
        keep = ~np.isin(np.arange(per_sample.shape[0]), np.atleast_1d(i))
        kept = per_sample[keep]
        return target.with_values(band_samples[keep].mean(axis=0), kept.mean(axis=0), self.weights(kept))

    #: Leave-one-out fits of separable models start from the full fit.
    jackknife_from_fit = True
    real_space = False

    def pair_tolerance(self, res) -> float:
        return 1e-12 * float(np.max(wavenumber(res.q)))

    grid_figures = ("slices",)
    bins_figure = "sphere"

    def snapshot(self, positions: np.ndarray, radii: np.ndarray | None, spacing: float):
        """A slab one spacing thick through the middle of the sample, seen along z: the discs are the
        spheres' cross-sections with the mid-plane (``sqrt(r^2 - dz^2)``; points without radii).
        The mid-plane passes through the particle nearest the middle: half-way between two layers
        of a crystal (an even number of layers) it would cut no sphere and leave the slab empty."""
        z = positions[:, 2]
        middle = 0.5 * (float(np.min(z)) + float(np.max(z)))
        mid = float(z[np.argmin(np.abs(z - middle))])
        dz = z - mid
        keep = np.abs(dz) < 0.5 * spacing
        if radii is None:
            return positions[keep, :2], None
        keep &= np.abs(dz) < radii
        return positions[keep, :2], np.sqrt(radii[keep] ** 2 - dz[keep] ** 2)

    def full_sphere(self, bins: Bins, values: np.ndarray):
        """``(theta_edges, theta, phi, grid)`` of bin values ``(n_bins,)`` on the whole sphere: the lower
        hemisphere is the mirror ``q -> -q`` of the upper one (``C(-q) = C(q)``); ``grid`` is
        ``(2 n_polar, n_azimuth)``."""
        n_polar, n_azimuth = bins.shape
        upper = np.asarray(values, dtype=float).reshape(n_polar, n_azimuth)
        lower = np.roll(upper[::-1], n_azimuth // 2, axis=1)  # (pi - theta, phi + pi)
        edges = np.arccos(np.linspace(1.0, -1.0, 2 * n_polar + 1))
        theta = np.arccos(0.5 * (np.cos(edges[:-1]) + np.cos(edges[1:])))
        phi = (np.arange(n_azimuth) + 0.5) * (2.0 * np.pi / n_azimuth)
        return edges, theta, phi, np.concatenate([upper, lower])

    def describe(self, bins: Bins) -> dict[str, Any]:
        counts = bins.counts
        return {"n_polar": bins.shape[0], "n_azimuth": bins.shape[1], "modes_per_bin": float(np.mean(counts)),
                "empty_bins": int(np.sum(counts == 0)),
                "rule": f"equal solid angle, at least {MODES_PER_BIN} modes per bin on average"}


#: The reductions by dimension.
REDUCTIONS: dict[int, Any] = {2: CircleReduction(), 3: SphereReduction()}


def reduction(dim: int):
    """The reduction of ``dim`` dimensions (``ValueError`` for another)."""
    if dim not in REDUCTIONS:
        raise ValueError(f"no analysis of {dim}D samples: the package analyses 2D and 3D samples")
    return REDUCTIONS[dim]


def stored_names(dim: int) -> tuple[str, ...]:
    """The stored correlation names of ``dim`` dimensions (``notation(d).correlation_names``)."""
    return notation(dim).correlation_names

