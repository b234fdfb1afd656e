"""Theory against measurement: the fitted model, R^2 of the profiles, jackknife errors.

:func:`compare_with_theory` fits a model (:mod:`stresscorr.theory.models`) to the
low-|q| band of the measured maps, evaluates it on the same modes, bins it like the data
and compares the normalised angular profiles; fitted quantities get jackknife errors over
samples. With independently measured elastic constants it also fits their prediction,
where only ``g`` is free. The result is a :class:`Comparison`; its :meth:`~Comparison.to_dict`
gives the theory keys of ``summary.json`` and :meth:`~Comparison.to_tree` the ``theory``
group of ``results.h5``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Mapping

import numpy as np

from .analysis import AnalysisResult, to_map6
from .fitting import FitResult, compare_profiles, fit_model
from .theory.models import Model, ScaledModel, from_config
from .theory.notation import COMPONENTS
from .theory.tensors import ElasticTensor

__all__ = ["SUMMARY_KEYS", "Comparison", "MeasuredTensorComparison", "compare_with_theory"]

_NAMES = tuple(COMPONENTS)
_PAIRS = tuple(COMPONENTS.values())

#: The keys :meth:`Comparison.to_dict` gives ``summary.json``.
SUMMARY_KEYS = (
    "theory_model",
    "theory_r2",
    "theory_r2_mean",
    "theory_r2_paper_normalisation",
    "theory_chi2_reduced",
    "theory_dof",
    "elastic_parameters",
    "elastic_parameters_origin",
    "measured_tensor_comparison",
)


@dataclass(frozen=True, eq=False)
class MeasuredTensorComparison:
    """The prediction of independently measured elastic constants: only ``g`` is fitted.

    ``implied`` holds the quantities of the compared model that the tensor fixes by
    itself, under their ``summary.json`` labels (the square lattice's ``C_B/C_A``).
    """

    tensor: ElasticTensor
    fit: FitResult
    g: float
    g_stderr: float
    r2: dict[str, float]
    r2_mean: float
    implied: dict[str, float]

    @property
    def chi2_reduced(self) -> float:
        return self.fit.redchi

    def to_dict(self) -> dict[str, Any]:
        """``summary.json``'s ``measured_tensor_comparison``."""
        return {"g": self.g, "g_stderr": self.g_stderr, "r2": self.r2, "r2_mean": self.r2_mean,
                "chi2_reduced": self.chi2_reduced, **self.implied}


@dataclass(frozen=True, eq=False)
class Comparison:
    """A fitted model against the measured maps and profiles.

    Profiles are keyed by component; ``*_normalised`` ones are divided by the maximum of
    the fitted theory's binned ``C_xxxx`` profile (README, Conventions). ``elastic_parameters``
    are the model's reported numbers under their ``summary.json`` labels, with jackknife
    errors when ``jackknife`` is true (else least-squares errors).
    """

    model: Model
    fit: FitResult
    theory_map: np.ndarray
    theory_profile: dict[str, np.ndarray]
    theory_profile_normalised: dict[str, np.ndarray]
    measured_profile_normalised: dict[str, np.ndarray]
    measured_stderr_normalised: dict[str, np.ndarray]
    r2: dict[str, float]
    r2_mean: float
    r2_paper_normalisation: dict[str, float]
    jackknife: bool
    elastic_parameters: dict[str, float]
    measured: MeasuredTensorComparison | None = None

    @property
    def chi2_reduced(self) -> float:
        return self.fit.redchi

    @property
    def dof(self) -> int:
        return self.fit.dof

    @property
    def stderr_method(self) -> str:
        if self.jackknife:
            return "jackknife over samples"
        return "least-squares covariance (no jackknife: fewer than 3 samples or no per-sample maps stored; underestimates)"

    @property
    def elastic_parameters_origin(self) -> str:
        return "fitted to the measured maps in the band; errors: " + self.stderr_method

    def to_dict(self) -> dict[str, Any]:
        """The theory keys of ``summary.json`` (:data:`SUMMARY_KEYS`)."""
        return {
            "theory_model": self.model.label,
            "theory_r2": self.r2,
            "theory_r2_mean": self.r2_mean,
            "theory_r2_paper_normalisation": self.r2_paper_normalisation,
            "theory_chi2_reduced": self.chi2_reduced,
            "theory_dof": self.dof,
            "elastic_parameters": self.elastic_parameters,
            "elastic_parameters_origin": self.elastic_parameters_origin,
            "measured_tensor_comparison": None if self.measured is None else self.measured.to_dict(),
        }

    def to_tree(self) -> dict[str, Any]:
        """The ``theory`` group of ``results.h5``.

        ``model`` is the name of the first part (the elastic model; earlier versions wrote
        the configured ``[theory] model`` there), ``coefficients`` the fitted quartic form.
        """
        tree: dict[str, Any] = {"model": self.model.parts[0].name}
        if self.fit.coefficients is not None:
            tree["coefficients"] = self.fit.coefficients
        tree["maps"] = self.theory_map
        tree.update({n: {"profile": self.theory_profile[n]} for n in _NAMES})
        return tree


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


def compare_with_theory(
    res: AnalysisResult, theory: Model | Mapping[str, Any], measured_tensor: ElasticTensor | None = None
) -> Comparison:
    """Fit a model to the band of the measured maps; R^2 of the normalised profiles.

    ``theory`` is a model or a ``[theory]`` table (``model``, ``noise``). The prediction
    is evaluated on the very q points of the measurement and binned in the same way, so
    both profiles average the same modes.
    """
    model = theory if isinstance(theory, Model) else from_config(theory)
    qa = np.hypot(res.qx, res.qy) * res.spacing
    lo, hi = res.band
    mask = (qa > lo) & (qa <= hi)
    stderr = res.stderr
    if not np.all(np.isfinite(stderr[mask])):
        # One sample: no scatter. Fall back to equal weights (chi2 then has no absolute meaning).
        stderr = np.ones_like(res.mean) * np.nanmax(np.abs(res.mean[mask]))
    fit = fit_model(model, res.qx, res.qy, res.mean, stderr, mask)
    theory_map = fit.correlations(res.qx, res.qy)
    theory_profile = _binned(theory_map, res, res.band)
    # Normalisation: both profiles are divided by the maximum of the *fitted* C_xxxx profile.
    # The paper divides the data by its own maximum, which is biased upwards by noise (by
    # 30% with 12 samples of 3600 particles, measured); that R^2 is reported as well.
    peak = float(np.nanmax(theory_profile["xxxx"]))
    if not np.isfinite(peak) or peak <= 0:
        raise ValueError(f"the fitted {model.name} model has max C_xxxx(theta) = {peak!r}; cannot normalise")
    measured_norm = {n: v / peak for n, v in res.profile.items()}
    theory_norm = {n: v / peak for n, v in theory_profile.items()}
    r2 = compare_profiles(measured_norm, theory_norm)
    r2_paper = compare_profiles(_normalised(res.profile), _normalised(theory_profile))

    def refit(mean_map):
        f = fit_model(model, res.qx, res.qy, mean_map, stderr, mask)
        return {**f.derived, **f.params}

    jack = _jackknife(res, mask, refit)
    params: dict[str, float] = {}
    for r in model.reported:
        params[r.label] = fit.value(r.key)
        if r.error_label is not None:
            params[r.error_label] = jack.get(r.key, fit.error(r.key))
    measured = None
    if measured_tensor is not None:
        measured = _compare_measured_tensor(res, measured_tensor, stderr, mask, model)
    return Comparison(
        model=model,
        fit=fit,
        theory_map=theory_map,
        theory_profile=theory_profile,
        theory_profile_normalised=theory_norm,
        measured_profile_normalised=measured_norm,
        measured_stderr_normalised={n: res.profile_stderr[n] / peak for n in _NAMES},
        r2=r2,
        r2_mean=float(np.nanmean(list(r2.values()))),
        r2_paper_normalisation=r2_paper,
        jackknife=bool(jack),
        elastic_parameters=params,
        measured=measured,
    )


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


def _compare_measured_tensor(
    res: AnalysisResult, tensor: ElasticTensor, stderr: np.ndarray, mask: np.ndarray, model: Model
) -> MeasuredTensorComparison:
    """The prediction with independently measured elastic constants: only g is fitted."""
    scaled = ScaledModel.from_tensor(tensor)
    fit = fit_model(scaled, res.qx, res.qy, res.mean, stderr, mask)
    jack = _jackknife(res, mask, lambda m: fit_model(scaled, res.qx, res.qy, m, stderr, mask).derived)
    theory_profile = _binned(fit.correlations(res.qx, res.qy), res, res.band)
    peak = float(np.nanmax(theory_profile["xxxx"]))
    r2 = compare_profiles({n: v / peak for n, v in res.profile.items()}, {n: v / peak for n, v in theory_profile.items()})
    values = model.tensor_values(tensor)
    implied = {r.tensor_label: values[r.key] for r in model.reported if r.tensor_label is not None}
    return MeasuredTensorComparison(
        tensor=tensor,
        fit=fit,
        g=fit.derived["g"],
        g_stderr=jack.get("g", fit.derived_stderr["g"]),
        r2=r2,
        r2_mean=float(np.nanmean(list(r2.values()))),
        implied=implied,
    )
