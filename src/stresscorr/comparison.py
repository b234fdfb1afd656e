"""Theory against measurement: the fitted model, R^2 of the profiles, jackknife errors.

:func:`compare_with_theory` fits the configured model to the low-|q| band of the
measured maps, evaluates it on the same modes, bins it like the data and compares the
normalised angular profiles; fitted parameters get jackknife errors over samples.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

from .analysis import AnalysisResult, to_map6
from .theory.notation import COMPONENTS

__all__ = ["compare_with_theory"]

_NAMES = tuple(COMPONENTS)
_PAIRS = tuple(COMPONENTS.values())


def _binned(map33: np.ndarray, res: AnalysisResult, qa_range: tuple[float, float]) -> dict[str, np.ndarray]:
    from .correlation import AngularBinning

    binning = AngularBinning(res.qx, res.qy, res.spacing, qa_range, res.n_theta)
    values = binning.apply(to_map6(map33))
    return {n: values[:, k] for k, n in enumerate(_NAMES)}


def _normalised(profile: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    peak = float(np.nanmax(profile["xxxx"]))
    if not np.isfinite(peak) or peak <= 0:
        raise ValueError(f"cannot normalise the angular profile: max C_xxxx(theta) = {peak!r}")
    return {n: v / peak for n, v in profile.items()}


def compare_with_theory(res: AnalysisResult, theory: dict[str, Any], measured_tensor=None) -> dict[str, Any]:
    """Fit the configured model to the band of the measured maps; R^2 of the normalised profiles.

    The prediction is evaluated on the very q points of the measurement and binned in the
    same way, so both profiles average the same modes.
    """
    from .fitting import compare_profiles, fit_quartic, model_maps

    model = theory["model"]
    qa = np.hypot(res.qx, res.qy) * res.spacing
    lo, hi = res.band
    mask = (qa > lo) & (qa <= hi)
    stderr = res.stderr
    if not np.all(np.isfinite(stderr[mask])):
        # One sample: no scatter. Fall back to equal weights (chi2 then has no absolute meaning).
        stderr = np.ones_like(res.mean) * np.nanmax(np.abs(res.mean[mask]))
    fit = fit_quartic(res.qx, res.qy, res.mean, stderr, mask, model=model, noise=theory.get("noise", False))
    theory_map = model_maps(fit.coefficients, res.qx, res.qy, noise=fit.noise)
    theory_profile = _binned(theory_map, res, res.band)
    # Normalisation: both profiles are divided by the maximum of the *fitted* C_xxxx profile.
    # The paper divides the data by its own maximum, which is biased upwards by noise (by
    # 30% with 12 samples of 3600 particles, measured); that R^2 is reported as well.
    peak = float(np.nanmax(theory_profile["xxxx"]))
    if not np.isfinite(peak) or peak <= 0:
        raise ValueError(f"the fitted {model} model has max C_xxxx(theta) = {peak!r}; cannot normalise")
    measured_norm = {n: v / peak for n, v in res.profile.items()}
    theory_norm = {n: v / peak for n, v in theory_profile.items()}
    r2 = compare_profiles(measured_norm, theory_norm)
    r2_paper = compare_profiles(_normalised(res.profile), _normalised(theory_profile))
    def refit(mean_map):
        f = fit_quartic(res.qx, res.qy, mean_map, stderr, mask, model=model, noise=theory.get("noise", False))
        return {**f.derived, **f.params}

    jack = _jackknife(res, mask, refit)
    params: dict[str, float] = {}
    if model == "isotropic":
        params = {"gY (fitted amplitude)": fit.derived["gY"], "gY stderr": jack.get("gY", fit.derived_stderr["gY"])}
    elif model == "square":
        params = {
            "C_B/C_A (fitted shape)": fit.derived["C_B_over_C_A"],
            "C_B/C_A stderr": jack.get("C_B_over_C_A", fit.derived_stderr["C_B_over_C_A"]),
            "g/C_A (fitted amplitude)": fit.derived["g_over_C_A"],
            "g/C_A stderr": jack.get("g_over_C_A", fit.derived_stderr["g_over_C_A"]),
        }
    else:
        params = {k: v for k, v in fit.params.items() if not k.startswith("noise_")}
    if fit.noise is not None:
        params.update({f"white noise {n}": float(v) for n, v in zip(_NAMES, fit.noise)})
    measured = None
    if measured_tensor is not None:
        measured = _compare_measured_tensor(res, measured_tensor, stderr, mask)
        if model == "square" and measured_tensor is not None:
            measured["C_B/C_A from elastic constants"] = _square_shape_ratio(measured_tensor)
    return {
        "measured": measured,
        "model": model,
        "fit": fit,
        "theory_map": theory_map,
        "theory_profile": theory_profile,
        "theory_profile_normalised": theory_norm,
        "measured_profile_normalised": measured_norm,
        "measured_stderr_normalised": {n: res.profile_stderr[n] / peak for n in _NAMES},
        "r2": r2,
        "r2_mean": float(np.nanmean(list(r2.values()))),
        "r2_paper_normalisation": r2_paper,
        "stderr_method": "jackknife over samples" if jack else "least-squares covariance (no jackknife: fewer than 3 samples or no per-sample maps stored; underestimates)",
        "elastic_parameters": params,
        "chi2_reduced": fit.redchi,
        "dof": fit.dof,
    }


def _jackknife(res: AnalysisResult, mask: np.ndarray, fit: Callable[[np.ndarray], dict[str, float]]) -> dict[str, float]:
    """Jackknife standard errors (leave one sample out) of the numbers ``fit(mean_map)`` returns.

    The least-squares covariance treats every (q, component) point as independent, but
    C(q) = C(-q) and, for force-balanced stresses, all six components at one q come from
    the same |psi(q)|^2: it underestimates the errors 3.5-4x (measured on exact Airy
    fields). Resampling whole samples avoids any such assumption: on exact isotropic Airy
    fields (32 x 32 particles) the jackknife error of gY was 0.69x the observed scatter with
    8 samples and 1.6x with 20 (25-40 repetitions; the scatter of a ratio fit to exponential
    data is itself heavy-tailed). Needs >= 3 samples; returns {} otherwise.
    """
    band = res.band_samples
    n = band.shape[0]
    if n < 3 or band.shape[1] != int(mask.sum()):
        return {}
    total = band.sum(axis=0)
    values: list[dict[str, float]] = []
    for i in range(n):
        loo = (total - band[i]) / (n - 1)
        mean_map = res.mean.copy()
        for k, (a, b) in enumerate(_PAIRS):
            mean_map[..., a, b][mask] = loo[:, k]
            mean_map[..., b, a][mask] = loo[:, k]
        values.append(fit(mean_map))
    out = {}
    for key in values[0]:
        x = np.array([v[key] for v in values], dtype=float)
        out[key] = float(np.sqrt((n - 1) / n * np.sum((x - x.mean()) ** 2)))
    return out


def _square_shape_ratio(tensor) -> float:
    """``C_B / C_A`` of a tensor with square axes: ``(1/mu_s - 1/mu_p) 4 K mu_p / (K + mu_p)``."""
    v = tensor.voigt
    K = 0.25 * (v[0, 0] + v[1, 1] + 2 * v[0, 1])
    mu_p = 0.25 * (v[0, 0] + v[1, 1] - 2 * v[0, 1])
    mu_s = v[2, 2]
    return float((1 / mu_s - 1 / mu_p) * 4 * K * mu_p / (K + mu_p))


def _compare_measured_tensor(res: AnalysisResult, tensor, stderr: np.ndarray, mask: np.ndarray) -> dict[str, Any]:
    """The prediction with independently measured elastic constants: only g is fitted."""
    from .fitting import compare_profiles, fit_quartic, model_maps, theory_coefficients

    base = theory_coefficients(tensor)
    fit = fit_quartic(res.qx, res.qy, res.mean, stderr, mask, model="scaled", base=base)
    jack = _jackknife(res, mask, lambda m: fit_quartic(res.qx, res.qy, m, stderr, mask, model="scaled", base=base).derived)
    theory_profile = _binned(model_maps(fit.coefficients, res.qx, res.qy), res, res.band)
    peak = float(np.nanmax(theory_profile["xxxx"]))
    r2 = compare_profiles({n: v / peak for n, v in res.profile.items()}, {n: v / peak for n, v in theory_profile.items()})
    return {
        "g": fit.derived["g"],
        "g_stderr": jack.get("g", fit.derived_stderr["g"]),
        "r2": r2,
        "r2_mean": float(np.nanmean(list(r2.values()))),
        "chi2_reduced": fit.redchi,
    }
