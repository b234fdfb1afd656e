r"""Measured 3D correlations against the models of :mod:`stresscorr.theory.models3d`.

Bins on the sphere, chosen from the statistics
    The band modes (one of each pair ``q, -q``, so the upper hemisphere) are binned in equal
    solid angle: ``n_polar`` bins of ``cos theta`` over ``[0, 1]`` and ``n_azimuth = 4 n_polar``
    bins of ``phi`` (roughly square at the equator). ``n_polar`` is the largest number that leaves
    at least :data:`MODES_PER_BIN` independent modes per bin on average
    (``4 n_polar^2 <= n_band / MODES_PER_BIN``, at least 2): a bin mean of ``m`` modes and ``S``
    samples has a relative noise of about ``1 / sqrt(m S)`` on a diagonal component, so 8 modes
    keep it near 1/sqrt(8 S) while the bins still resolve the angular pattern (which varies on the
    scale of a radian). In 3D a band ``q a <= x`` holds ``N x^3 / (6 pi^2)`` modes (half of them
    independent) against ``N x^2 / (4 pi)`` in 2D, which is why a 3D measurement needs a wider
    band or more particles than a 2D one for the same bin statistics.

Fit
    Weighted least squares over bins and the 21 components, each component weighted by the rms
    over bins of its standard error across samples (one weight per component: per-bin weights
    from a few samples are too noisy). The prediction is linear in the amplitude, which is solved
    for in closed form; the shape parameters are searched by ``scipy.optimize.least_squares``
    within their bounds, from the model's start and a small grid of starts (the jackknife's
    leave-one-out fits start from the full fit).

Scores
    Per component ``R^2 = 1 - sum_b (m_b - t_b)^2 / sum_b (m_b - mean_b m)^2`` over the bins, and
    their mean; jackknife errors over samples (leave one out, refit); the null baseline (the
    shuffled-stress null of the same samples, binned the same way) scored against the same fitted
    prediction; ``chi^2`` and ``AIC = chi^2 + 2 k`` for the choice of a model.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np
from scipy.optimize import least_squares

from .analysis3d import NAMES, Analysis3DResult
from .theory.models3d import MODELS_3D, Model3D, ScaledMisfitModel3D, ScaledModel3D
from .theory.tensors3d import ElasticTensor3D

__all__ = ["MODES_PER_BIN", "Comparison3D", "Fit3D", "SphereBins", "compare_3d", "fit_3d", "sphere_bins"]

#: Fewest independent band modes per angular bin, on average (module docstring).
MODES_PER_BIN = 8


@dataclass(frozen=True)
class SphereBins:
    """Equal-solid-angle bins of the upper hemisphere (module docstring)."""

    n_polar: int
    n_azimuth: int
    index: np.ndarray  # bin of each band mode
    counts: np.ndarray  # modes per bin, (n_polar * n_azimuth,)

    @property
    def n_bins(self) -> int:
        return self.n_polar * self.n_azimuth

    def apply(self, values: np.ndarray) -> np.ndarray:
        """Bin means of ``values`` ``(..., n_band, 21)``: ``(..., n_bins, 21)``; NaN in empty bins."""
        values = np.asarray(values, dtype=float)
        lead = values.shape[:-2]
        flat = values.reshape((-1,) + values.shape[-2:])
        out = np.empty((flat.shape[0], self.n_bins, flat.shape[-1]))
        for k in range(flat.shape[0]):
            for c in range(flat.shape[-1]):
                out[k, :, c] = np.bincount(self.index, weights=flat[k, :, c], minlength=self.n_bins)
        with np.errstate(invalid="ignore", divide="ignore"):
            out = out / self.counts[None, :, None]
        return out.reshape(lead + (self.n_bins, flat.shape[-1]))

    def full_sphere(self, values: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(theta_edges, theta, phi, grid)`` of bin values ``(n_bins,)`` on the whole sphere:
        the lower hemisphere is the mirror ``q -> -q`` of the upper one (``C(-q) = C(q)``):
        ``grid`` is ``(2 n_polar, n_azimuth)``."""
        upper = np.asarray(values, dtype=float).reshape(self.n_polar, self.n_azimuth)
        lower = np.roll(upper[::-1], self.n_azimuth // 2, axis=1)  # (pi - theta, phi + pi)
        edges = np.arccos(np.linspace(1.0, -1.0, 2 * self.n_polar + 1))
        theta = np.arccos(0.5 * (np.cos(edges[:-1]) + np.cos(edges[1:])))
        phi = (np.arange(self.n_azimuth) + 0.5) * (2.0 * np.pi / self.n_azimuth)
        return edges, theta, phi, np.concatenate([upper, lower])


def sphere_bins(band_q: np.ndarray, n_polar: int | None = None) -> SphereBins:
    """The bins of :data:`MODES_PER_BIN` (or ``n_polar`` given) for the band modes ``band_q``
    ``(n_band, 3)``, all in the upper hemisphere or on its rim (module docstring)."""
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
    index = ip * n_azimuth + ia
    return SphereBins(n_polar, n_azimuth, index, np.bincount(index, minlength=n_polar * n_azimuth))


def _r2(measured: np.ndarray, predicted: np.ndarray) -> np.ndarray:
    """Per component R^2 over the bins (rows with NaN left out), ``(21,)``."""
    ok = np.all(np.isfinite(measured), axis=1) & np.all(np.isfinite(predicted), axis=1)
    m, t = measured[ok], predicted[ok]
    ss_res = np.sum((m - t) ** 2, axis=0)
    ss_tot = np.sum((m - m.mean(axis=0)) ** 2, axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return 1.0 - ss_res / ss_tot


@dataclass
class Fit3D:
    """One model fitted to binned means."""

    model: Model3D
    params: np.ndarray  # amplitude, shape...
    chi2: float
    n_data: int
    predicted: np.ndarray  # (n_bins, 21)
    r2: np.ndarray  # (21,)

    @property
    def aic(self) -> float:
        return float(self.chi2 + 2 * self.model.n_params)

    @property
    def values(self) -> dict[str, float]:
        return dict(zip(self.model.param_names, (float(v) for v in self.params)))


def fit_3d(model: Model3D, binned: np.ndarray, weights: np.ndarray, bins: SphereBins, band_q: np.ndarray,
           start: np.ndarray | None = None) -> Fit3D:
    """Fit ``model`` to the bin means ``binned`` ``(n_bins, 21)`` (module docstring, Fit);
    ``weights`` ``(21,)`` are the components' error scales. ``start`` (shape parameters): search
    from there only (the jackknife starts from the full fit), else from the model's start and a
    small grid of starts."""
    ok = np.all(np.isfinite(binned), axis=1)
    w = 1.0 / np.asarray(weights, dtype=float)

    def evaluate(shape: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        unit = bins.apply(model.unit_prediction(band_q, shape))[ok]
        x, y = unit * w, binned[ok] * w
        amp = float(np.sum(x * y) / np.sum(x * x))
        return amp, (y - amp * x).ravel(), unit

    if model.shape_names:
        lo = np.array([b[0] for b in model.shape_bounds])
        hi = np.array([b[1] for b in model.shape_bounds])
        if start is not None:
            starts = [np.clip(np.asarray(start, dtype=float), lo + 1e-9 * (hi - lo), hi - 1e-9 * (hi - lo))]
        else:
            starts = [np.array(model.shape_start)]
            grid = [np.linspace(l + 0.15 * (h - l), h - 0.15 * (h - l), 3) for l, h in zip(lo, np.minimum(hi, 2.0))]
            starts += [np.array(p) for p in np.stack(np.meshgrid(*grid, indexing="ij"), -1).reshape(-1, len(lo))]
        best = None
        for x0 in starts:
            sol = least_squares(lambda s: evaluate(s)[1], x0, bounds=(lo, hi), x_scale="jac")
            if best is None or sol.cost < best.cost:
                best = sol
        shape = best.x
    else:
        shape = np.zeros(0)
    amp, resid, _ = evaluate(shape)
    predicted = amp * bins.apply(model.unit_prediction(band_q, shape))
    return Fit3D(model, np.concatenate([[amp], shape]), float(np.sum(resid**2)), int(resid.size),
                 predicted, _r2(binned, predicted))


@dataclass
class Comparison3D:
    """Every 3D model against one measurement, the best by AIC, with jackknife errors and the null."""

    bins: SphereBins
    fits: dict[str, Fit3D]
    best: str
    jackknife: dict[str, dict[str, float]]  # model -> name -> stderr (params, r2_mean, derived)
    r2_null: np.ndarray  # (21,) of the best model against the null
    binned: np.ndarray
    binned_stderr: np.ndarray
    n_samples: int
    extra: dict[str, Any] = field(default_factory=dict)

    def summary(self) -> dict[str, Any]:
        """The ``summary.json`` keys of a 3D run."""
        best = self.fits[self.best]
        jk = self.jackknife.get(self.best, {})
        out: dict[str, Any] = {
            "dim": 3,
            "theory_model": self.best,
            "theory_r2": {n: float(v) for n, v in zip(NAMES, best.r2)},
            "theory_r2_mean": float(np.nanmean(best.r2)),
            "theory_r2_mean_stderr": jk.get("r2_mean"),
            "theory_r2_null": {n: float(v) for n, v in zip(NAMES, self.r2_null)},
            "theory_r2_null_mean": float(np.nanmean(self.r2_null)),
            "theory_null": {"method": "stresses shuffled among the particles of each sample, binned the same way, "
                                      "scored against the same fitted prediction"},
            "fit": {k: {"value": v, "stderr": jk.get(k)} for k, v in best.values.items()},
            "derived": {k: {"value": v, "stderr": jk.get(k)} for k, v in best.model.derived(best.params[1:]).items()},
            "models": {
                name: {"label": f.model.label, "aic": f.aic, "chi2": f.chi2, "n_data": f.n_data,
                       "params": f.values, "theory_r2_mean": float(np.nanmean(f.r2)),
                       "at_bounds": [n for n, v, (lo, hi) in zip(f.model.shape_names, f.params[1:], f.model.shape_bounds)
                                     if min(v - lo, hi - v) <= 1e-3 * (hi - lo)],
                       "stderr": self.jackknife.get(name, {})}
                for name, f in self.fits.items()
            },
            "angular_bins": {"n_polar": self.bins.n_polar, "n_azimuth": self.bins.n_azimuth,
                             "modes_per_bin": float(np.mean(self.bins.counts)),
                             "empty_bins": int(np.sum(self.bins.counts == 0)),
                             "rule": f"equal solid angle, at least {MODES_PER_BIN} modes per bin on average"},
        }
        out.update(self.extra)
        return out


def _weights(per_sample_binned: np.ndarray) -> np.ndarray:
    """Per component error scale: rms over bins of the standard error across samples (1 for one sample)."""
    S = per_sample_binned.shape[0]
    if S < 2:
        return np.ones(per_sample_binned.shape[-1])
    se = np.nanstd(per_sample_binned, axis=0, ddof=1) / np.sqrt(S)
    w = np.sqrt(np.nanmean(se**2, axis=0))
    return np.where(w > 0, w, 1.0)


def compare_3d(res: Analysis3DResult, *, models: Sequence[str] = tuple(MODELS_3D),
               tensor: ElasticTensor3D | None = None, n_polar: int | None = None,
               jackknife: bool = True) -> Comparison3D:
    """Fit every model (and, with ``tensor``, its one-scale shape ``scaled``) to ``res``; the best
    has the lowest AIC."""
    bins = sphere_bins(res.band_q, n_polar)
    per_sample = bins.apply(res.band_values)  # (S, n_bins, 21)
    S = per_sample.shape[0]
    binned = per_sample.mean(axis=0)
    stderr = per_sample.std(axis=0, ddof=1) / np.sqrt(S) if S > 1 else np.full_like(binned, np.nan)
    weights = _weights(per_sample)
    chosen: list[Model3D] = [MODELS_3D[m]() for m in models]
    if tensor is not None:
        chosen += [ScaledModel3D(tensor), ScaledMisfitModel3D(tensor)]
    fits = {m.name: fit_3d(m, binned, weights, bins, res.band_q) for m in chosen}
    best = min(fits, key=lambda k: fits[k].aic)
    jk: dict[str, dict[str, float]] = {}
    if jackknife and S > 2:
        for name, f in fits.items():
            rows = []
            for i in range(S):
                keep = np.arange(S) != i
                fi = fit_3d(f.model, per_sample[keep].mean(axis=0), _weights(per_sample[keep]), bins, res.band_q,
                            start=f.params[1:])
                row = {**fi.values, "r2_mean": float(np.nanmean(fi.r2)), **f.model.derived(fi.params[1:])}
                rows.append(row)
            jk[name] = {k: float(np.sqrt((S - 1) / S * np.sum((np.array([r[k] for r in rows]) - np.mean([r[k] for r in rows])) ** 2)))
                        for k in rows[0]}
    null_binned = bins.apply(res.null_values).mean(axis=0)
    r2_null = _r2(null_binned, fits[best].predicted)
    return Comparison3D(bins, fits, best, jk, r2_null, binned, stderr, S)
