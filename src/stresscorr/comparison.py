"""Theory against measurement: the fitted model, R^2 of the profiles, jackknife errors.

:func:`compare_with_theory` fits a model (:mod:`stresscorr.theory.models`) to the
low-|q| band of the measured maps, evaluates it on the same modes, bins it like the data
and compares the normalised angular profiles; fitted quantities get jackknife errors over
samples. With independently measured elastic constants it also fits their prediction,
where only ``g`` is free. The result is a :class:`Comparison`; its :meth:`~Comparison.to_dict`
gives the theory keys of ``summary.json`` and :meth:`~Comparison.to_tree` the ``theory``
group of ``results.h5``.

Headline numbers and what to compare them with
----------------------------------------------
``theory_r2`` is the configured model's (isotropic by default). Beside it:
``theory_r2_stderr``, the jackknife error of each component's R^2 over samples (leave one
sample out, refit, rebin, recompute; frames of one experiment are not independent, so
their errors are optimistic); ``theory_r2_null``, the same R^2 of the same fitted
prediction against the profiles of the samples with their per-particle stresses shuffled
among the particles (:func:`stresscorr.analysis.shuffled_stresses`, seed recorded): what
the procedure gives a field without spatial structure.

With an elastic tensor and ``k_B T`` (``context``) the thermal prediction has no free
parameter; ``thermal_amplitude_ratio`` is the fitted amplitude of its shape over the
predicted one (least squares with the fit's weights, jackknife error). Every applicable
model is fitted and ranked (:mod:`stresscorr.selection`), the amplitude of the best one is
fitted per ``|q|`` shell and ``C(r)`` computed in real space (:mod:`stresscorr.views`).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any, Callable, Mapping

import numpy as np

from .analysis import AnalysisResult, to_map6
from .fitting import FitResult, compare_profiles, fit_model
from .selection import ModelSelection, select_models
from .theory.models import FreeThermalModel, Model, NotApplicable, ScaledModel, families, from_config
from .theory.notation import COMPONENTS
from .theory.tensors import ElasticTensor
from .views import AmplitudeShells, RealSpace, amplitude_shells, real_space

__all__ = ["SUMMARY_KEYS", "Comparison", "MeasuredTensorComparison", "ThermalAmplitude", "compare_with_theory"]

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
    "theory_r2_stderr",
    "theory_r2_mean_stderr",
    "theory_r2_null",
    "theory_r2_null_mean",
    "theory_null",
    "theory_thermal_share",
    "thermal_inputs",
    "thermal_amplitude_ratio",
    "thermal_amplitude_ratio_stderr",
    "model_selection",
    "best_model",
    "best_family",
    "model_families",
    "model_selection_method",
    "model_selection_not_applicable",
    "best_model_chi2_per_point",
    "amplitude_shells",
    "amplitude_crossover_qa",
    "real_space",
)

#: How the null baseline is made (``summary.json`` ``theory_null``).
NULL_METHOD = ("per-particle stresses shuffled among the particles (one permutation per sample), the same "
               "estimator, band and bins; R^2 against the same fitted prediction")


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
class ThermalAmplitude:
    """The thermal shape of the tensor fitted with a free amplitude, against ``k_B T``."""

    fit: FitResult
    kT: float
    ratio: float
    ratio_stderr: float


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
    #: Jackknife error of each R^2 (NaN without a jackknife).
    r2_stderr: dict[str, float] | None = None
    #: Jackknife error of the mean R^2 over the components (NaN without a jackknife).
    r2_mean_stderr: float | None = None
    #: R^2 of the null profiles (shuffled stresses) against the same prediction; None if not computed.
    r2_null: dict[str, float] | None = None
    null_seed: int | None = None
    null_note: str = ""
    #: Share of the thermal part in the configured model's prediction (mixed models only).
    thermal_share: float | None = None
    #: Where the tensor and k_B T of the thermal models came from (``tensor``, ``kT``), or why not.
    thermal_inputs: dict[str, Any] | None = None
    thermal: ThermalAmplitude | None = None
    selection: ModelSelection | None = None
    selection_note: str = ""
    shells: AmplitudeShells | None = None
    real: RealSpace | None = None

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
            "theory_r2_stderr": self.r2_stderr,
            "theory_r2_mean_stderr": self.r2_mean_stderr,
            "theory_r2_null": self.r2_null,
            "theory_r2_null_mean": None if self.r2_null is None else float(np.nanmean(list(self.r2_null.values()))),
            "theory_null": {"method": NULL_METHOD, "seed": self.null_seed, **({"note": self.null_note} if self.null_note else {})},
            "theory_thermal_share": self.thermal_share,
            "thermal_inputs": self.thermal_inputs,
            "thermal_amplitude_ratio": None if self.thermal is None else self.thermal.ratio,
            "thermal_amplitude_ratio_stderr": None if self.thermal is None else self.thermal.ratio_stderr,
            **self._selection_dict(),
            "amplitude_shells": None if self.shells is None else self.shells.to_dict(),
            "amplitude_crossover_qa": None if self.shells is None else self.shells.crossover,
            "real_space": None if self.real is None else self.real.to_dict(),
        }

    def _selection_dict(self) -> dict[str, Any]:
        if self.selection is not None:
            return self.selection.to_dict()
        return {"model_selection": None, "best_model": None, "best_family": None, "model_families": None,
                "model_selection_method": self.selection_note or "not run", "model_selection_not_applicable": None,
                "best_model_chi2_per_point": None}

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
        if self.selection is not None:
            tree["selection"] = {"best_model": self.selection.best.name,
                                 "table": json.dumps(self.selection.to_list(), default=float)}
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
    res: AnalysisResult,
    theory: Model | Mapping[str, Any],
    measured_tensor: ElasticTensor | None = None,
    *,
    context: Mapping[str, Any] | None = None,
    selection: bool | None = None,
) -> Comparison:
    """Fit a model to the band of the measured maps; R^2 of the normalised profiles.

    ``theory`` is a model or a ``[theory]`` table (``model``, ``noise``, ``selection``). The
    prediction is evaluated on the very q points of the measurement and binned in the same
    way, so both profiles average the same modes. ``context`` holds what the thermal models
    need: ``tensor`` (an :class:`ElasticTensor`) and ``kT``, with ``tensor_origin`` and
    ``kT_origin`` saying where they came from. ``selection`` (default: the table's
    ``selection``, else true) fits and ranks every applicable model.
    """
    context = dict(context or {})
    model = theory if isinstance(theory, Model) else from_config(theory, context)
    if selection is None:
        selection = bool(theory.get("selection", True)) if isinstance(theory, Mapping) else True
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
        # R^2 as above, of the left-out ensemble against its own fit (R^2 does not depend on
        # the common normalisation).
        r2_loo = compare_profiles(_binned(mean_map, res, res.band), _binned(f.correlations(res.qx, res.qy), res, res.band))
        return {**f.derived, **f.params, **{f"r2:{n}": v for n, v in r2_loo.items()},
                "r2:mean": float(np.nanmean(list(r2_loo.values())))}

    jack = _jackknife(res, mask, refit)
    params: dict[str, float] = {}
    for r in model.reported:
        params[r.label] = fit.value(r.key)
        if r.error_label is not None:
            params[r.error_label] = jack.get(r.key, fit.error(r.key))
    r2_stderr = {n: jack.get(f"r2:{n}", float("nan")) for n in _NAMES}
    measured = None
    if measured_tensor is not None:
        measured = _compare_measured_tensor(res, measured_tensor, stderr, mask, model)

    # The null baseline: the shuffled stresses' profiles against the same prediction.
    r2_null, null_seed, null_note = None, None, ""
    if res.null:
        r2_null = compare_profiles(res.null["profile"], theory_profile)
        null_seed = int(res.null["seed"])
    else:
        null_note = ("not computed: results.h5 was written by an earlier version without the null maps "
                     "(run again into a fresh directory)")

    thermal_inputs = _thermal_inputs(context)
    thermal = _thermal_amplitude(res, context, stderr, mask)
    chosen = None
    selection_note = "" if selection else "not run ([theory] selection = false)"
    if selection:
        try:
            chosen = select_models(res.qx, res.qy, res.mean, stderr, mask, res.n_samples, context=context)
        except ValueError as exc:
            selection_note = f"not run: {exc}"
    # The views use the best model of the selection (else the configured one).
    if chosen is not None:
        view_model, view_params = chosen.best.model, np.array([chosen.best.params[n] for n in chosen.best.model.param_names])
    else:
        view_model, view_params = model, fit.values
    view_map = view_model.correlations(view_params, res.qx, res.qy)
    weights = _component_weights(stderr, mask)
    shells = amplitude_shells(res.qx, res.qy, res.spacing, res.mean, view_map, weights, model=view_model.name)
    real_maps = {"measured": res.mean, model.name: theory_map}
    if view_model.name != model.name:
        real_maps[view_model.name] = view_map
    real = real_space(res.qx, res.qy, tuple(res.box), res.spacing, real_maps, smoothing=float(res.band[1]))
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
        r2_stderr=r2_stderr,
        r2_mean_stderr=jack.get("r2:mean", float("nan")),
        r2_null=r2_null,
        null_seed=null_seed,
        null_note=null_note,
        thermal_share=_share(model, fit, res, mask),
        thermal_inputs=thermal_inputs,
        thermal=thermal,
        selection=chosen,
        selection_note=selection_note,
        shells=shells,
        real=real,
    )


def _component_weights(stderr: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """The fit's component weights ``1 / median stderr`` over the band (:func:`fit_model`)."""
    err = to_map6(stderr)[mask]
    out = np.ones(6)
    for k in range(6):
        pos = err[:, k][err[:, k] > 0]
        out[k] = 1.0 / np.median(pos) if pos.size else 1.0
    return out


def _share(model: Model, fit: FitResult, res: AnalysisResult, mask: np.ndarray) -> float | None:
    """Thermal share of a mixed model's prediction over the band (trace of C), else None."""
    if families(model) != ("frozen", "thermal"):
        return None
    total = thermal = 0.0
    for part, p in model.split(fit.values):
        C = part.correlations(p, res.qx[mask], res.qy[mask])
        trace = float(np.sum(C[..., 0, 0] + C[..., 1, 1] + C[..., 2, 2]))
        total += trace
        thermal += trace if getattr(part, "family", None) == "thermal" else 0.0
    return thermal / total if total > 0 else None


def _thermal_inputs(context: Mapping[str, Any]) -> dict[str, Any]:
    tensor, kT = context.get("tensor"), context.get("kT")
    return {
        "kT": kT,
        "kT_origin": context.get("kT_origin") if kT is not None else "none: [simulation] temperature or [theory] kT",
        "tensor_voigt": None if tensor is None else np.asarray(tensor.voigt).tolist(),
        "tensor_origin": context.get("tensor_origin") if tensor is not None else
        "none: [theory] measure_elastic = true or [theory] elastic_constants",
    }


def _thermal_amplitude(res: AnalysisResult, context: Mapping[str, Any], stderr: np.ndarray, mask: np.ndarray) -> ThermalAmplitude | None:
    """The free amplitude of the thermal shape over the predicted one (None without tensor or kT)."""
    if context.get("tensor") is None or context.get("kT") is None:
        return None
    try:
        model = FreeThermalModel(context["tensor"], context["kT"])
    except NotApplicable:
        return None
    fit = fit_model(model, res.qx, res.qy, res.mean, stderr, mask)
    jack = _jackknife(res, mask, lambda m: fit_model(model, res.qx, res.qy, m, stderr, mask).derived)
    ratio = fit.derived["thermal_amplitude_ratio"]
    return ThermalAmplitude(fit, float(context["kT"]), ratio, jack.get("thermal_amplitude_ratio", fit.derived_stderr["thermal_amplitude_ratio"]))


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
