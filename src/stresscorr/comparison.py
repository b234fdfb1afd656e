"""Theory against measurement: the fitted model, R^2 of the profiles, jackknife errors, in 2D and 3D.

:func:`compare_with_theory` fits a model (:mod:`stresscorr.theory.models`) to the band of the
measured correlations, evaluates it on the same modes, bins it like the data (on the circle
in 2D, on equal-solid-angle bins of the hemisphere in 3D: :mod:`stresscorr.reduction`) and
compares the normalised angular profiles; fitted quantities get jackknife errors over
samples. With independently measured elastic constants it also fits their prediction, where
only ``g`` is free. The result is a :class:`Comparison`; its :meth:`~Comparison.to_dict`
gives the theory keys of ``summary.json`` and :meth:`~Comparison.to_tree` the ``theory``
group of ``results.h5``. Nothing here depends on the dimension but through the reduction
table and the models.

Headline numbers and what to compare them with
----------------------------------------------
``theory_model`` is the configured model (``[theory] model``, isotropic by default) in both
dimensions, and ``theory_r2`` its R^2 per component; ``best_model`` is the AIC best of the
model selection. Beside them: ``theory_r2_stderr``, the jackknife error of each component's
R^2 over samples (leave one sample out, refit, rebin, recompute; frames of one experiment
are not independent, so their errors are optimistic); ``theory_r2_null``, the same R^2 of
the same fitted prediction against the profiles of the samples with their per-particle
stresses shuffled among the particles (:func:`stresscorr.analysis.shuffled_stresses`, seed
recorded): what the procedure gives a field without spatial structure (it destroys force
balance too, so it is a weak null for a force-balanced packing); for data with contacts
``theory_r2_null_fne``, the same model fitted to random forces on the measured contact network
made exactly balanced (:mod:`stresscorr.fne`, the force network ensemble), with
``theory_r2_excess_over_fne``, what the data have beyond force balance on their network;
``models``, every
single model of the dimension fitted alone by least squares (its parameters with jackknife
errors, R^2 and the AIC of its weighted least squares).

With an elastic tensor and ``k_B T`` (``context``) the thermal prediction has no free
parameter; ``thermal_amplitude_ratio`` is the fitted amplitude of its shape over the
predicted one (least squares with the fit's weights, jackknife error). Every applicable
model is fitted and ranked (:mod:`stresscorr.selection`), the amplitude of the best one is
fitted per ``|q|`` shell and, in 2D, ``C(r)`` computed in real space (:mod:`stresscorr.views`).
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping

import numpy as np

from .analysis import AnalysisResult
from .fitting import FitResult, FitTarget, compare_profiles, fit, predicted_at_points
from .reduction import Bins, reduction
from .resampling import jackknife_error
from .selection import ModelSelection, mode_points, select_models
from .theory.models import (MODELS, FreeThermalModel, Model, NotApplicable, ScaledModel, applicable,
                            config_choices, families, from_config)
from .theory.tensors import ElasticTensor
from .views import AmplitudeShells, RealSpace, amplitude_shells, real_space

__all__ = ["SUMMARY_KEYS", "Comparison", "FneNull", "MeasuredTensorComparison", "ModelFit", "ThermalAmplitude",
           "compare_with_theory", "fne_null", "with_band_samples"]

#: The keys :meth:`Comparison.to_dict` gives ``summary.json``.
SUMMARY_KEYS = tuple("""
    dim theory_model theory_r2 theory_r2_mean theory_r2_paper_normalisation theory_chi2_reduced
    theory_dof elastic_parameters elastic_parameters_origin measured_tensor_comparison theory_r2_stderr
    theory_r2_mean_stderr theory_r2_null theory_r2_null_mean theory_null theory_r2_null_fne
    theory_r2_null_fne_mean theory_r2_null_fne_spread theory_r2_excess_over_fne theory_null_fne theory_thermal_share
    thermal_inputs thermal_amplitude_ratio thermal_amplitude_ratio_stderr fit derived models
    angular_bins n_band_modes model_selection best_model best_family model_families
    model_selection_method model_selection_not_applicable best_model_chi2_per_point amplitude_shells
    amplitude_crossover_qa real_space time_correlations sound_speeds_measured sound_speeds_predicted dispersion
    theory_time_r2 theory_time_r2_mean theory_time_r2_stderr window_average
""".split())

#: How the null baseline is made (``summary.json`` ``theory_null``).
NULL_METHOD = ("per-particle stresses shuffled among the particles (one permutation per sample), the same "
               "estimator, band and bins; R^2 against the same fitted prediction")


# ---------------------------------------------------------------------------- the ensemble's band
@dataclass(frozen=True, eq=False)
class _Band:
    """The band of one analysis as the comparison reads it: the reduction, the bins, the target
    of the fits, and the per-sample bins (for profiles and the jackknife)."""

    res: AnalysisResult
    rules: Any
    bins: Bins
    target: FitTarget
    per_sample: np.ndarray  # (S, n_bins, n_corr)

    @classmethod
    def of(cls, res: AnalysisResult) -> "_Band":
        rules = reduction(res.dim)
        bins = rules.bins(res.band_q, res.n_theta)
        return cls(res, rules, bins, rules.target(res, bins), bins.apply(res.band_samples))

    @property
    def names(self) -> tuple[str, ...]:
        return self.res.names

    @property
    def n_samples(self) -> int:
        return int(self.per_sample.shape[0])

    def profile(self, values_at_points: np.ndarray, target: FitTarget | None = None) -> dict[str, np.ndarray]:
        """Bin means keyed by component, of values at the target's fitted points."""
        target = self.target if target is None else target
        binned = values_at_points if target.operator is not None else self.bins.apply(values_at_points)
        return {n: binned[:, k] for k, n in enumerate(self.names)}

    def measured_profile(self) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        """The measured bins (mean over samples of the per-sample bins) and their standard errors."""
        S = self.n_samples
        mean = self.per_sample.mean(axis=0)
        err = self.per_sample.std(axis=0, ddof=1) / np.sqrt(S) if S > 1 else np.full_like(mean, np.nan)
        return ({n: mean[:, k] for k, n in enumerate(self.names)}, {n: err[:, k] for k, n in enumerate(self.names)})

    def leave_one_out(self, i: int) -> FitTarget:
        return self.rules.leave_one_out(self.target, self.res.band_samples, self.per_sample, i)


def _refit(band: _Band, model: Model, full: FitResult, target: FitTarget) -> FitResult:
    start = full.values[1:] if (band.rules.jackknife_from_fit and model.separable) else None
    return fit(model, target, start=start)


def _jackknife(band: _Band, numbers: Callable[[FitTarget], dict[str, float]]) -> dict[str, float]:
    """Jackknife standard errors (leave one sample out) of the numbers ``numbers(target)`` returns.

    The least-squares covariance treats every (q, component) point as independent, but
    C(q) = C(-q) and, for force-balanced stresses, all six components at one q come from
    the same |psi(q)|^2: it underestimates the errors 3.5-4x (measured on exact Airy
    fields). Resampling whole samples avoids any such assumption: on exact isotropic Airy
    fields (32 x 32 particles) the jackknife error of gY was 0.69x the observed scatter with
    8 samples and 1.6x with 20 (25-40 repetitions; the scatter of a ratio fit to exponential
    data is itself heavy-tailed). Needs >= 3 samples; returns {} otherwise.

    More than :data:`JACKKNIFE_BLOCKS` samples (the frames of thermal trajectories) are left out
    in that many contiguous, near-equal blocks (the delete-a-block jackknife, ``(g - 1) / g`` with
    ``g`` blocks): the cost stays bounded, and consecutive frames of one trajectory, which are
    correlated, leave together.
    """
    n = band.n_samples
    if n < 3:
        return {}
    groups = [i for i in range(n)] if n <= JACKKNIFE_BLOCKS else np.array_split(np.arange(n), JACKKNIFE_BLOCKS)
    g = len(groups)
    values = [numbers(band.leave_one_out(i)) for i in groups]
    out = {}
    for key in values[0]:
        x = np.array([v[key] for v in values], dtype=float)
        out[key] = float(jackknife_error(x))
    return out


#: The most leave-out fits of a jackknife: beyond, blocks of consecutive samples (:func:`_jackknife`).
JACKKNIFE_BLOCKS = 100


def _r2_numbers(band: _Band, f: FitResult, target: FitTarget) -> dict[str, float]:
    """R^2 per component (``r2:<name>``) and their mean (``r2:mean``) of a fit against its own target."""
    r2 = compare_profiles(band.profile(target.y, target), band.profile(predicted_at_points(f, target), target))
    return {**{f"r2:{n}": v for n, v in r2.items()}, "r2:mean": float(np.nanmean(list(r2.values())))}


# ---------------------------------------------------------------------------- results
@dataclass(frozen=True, eq=False)
class ModelFit:
    """One model fitted alone to the band by least squares (summary.json ``models``)."""

    fit: FitResult
    r2: dict[str, float]
    predicted: dict[str, np.ndarray]  # the prediction binned like the data
    jackknife: dict[str, float]

    @property
    def aic(self) -> float:
        """``wrss + 2 k``: the Akaike criterion of the weighted least squares."""
        return float(self.fit.wrss + 2 * self.fit.model.n_params)

    def at_bounds(self) -> list[str]:
        lo, hi = self.fit.model.bounds
        out = []
        for name, v, a, b in zip(self.fit.model.param_names, self.fit.values, lo, hi):
            if np.isfinite(a) and np.isfinite(b):
                if min(v - a, b - v) <= 1e-3 * (b - a):
                    out.append(name)
            elif (np.isfinite(a) and v <= a) or (np.isfinite(b) and v >= b):
                out.append(name)
        return out

    def to_dict(self) -> dict[str, Any]:
        f = self.fit
        return {"label": f.model.label, "aic": self.aic, "chi2": f.wrss, "n_data": f.n_data, "params": dict(f.params),
                "theory_r2_mean": float(np.nanmean(list(self.r2.values()))), "at_bounds": self.at_bounds(),
                "stderr": dict(self.jackknife)}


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
    measured_profile: dict[str, np.ndarray]
    measured_profile_normalised: dict[str, np.ndarray]
    measured_stderr_normalised: dict[str, np.ndarray]
    r2: dict[str, float]
    r2_mean: float
    r2_paper_normalisation: dict[str, float]
    jackknife: bool
    elastic_parameters: dict[str, float]
    bins: Bins
    n_band_modes: int
    fit_jackknife: dict[str, float] = field(default_factory=dict)
    models: dict[str, ModelFit] = field(default_factory=dict)
    measured: MeasuredTensorComparison | None = None
    #: Jackknife error of each R^2 (NaN without a jackknife).
    r2_stderr: dict[str, float] | None = None
    #: Jackknife error of the mean R^2 over the components (NaN without a jackknife).
    r2_mean_stderr: float | None = None
    #: R^2 of the null profiles (shuffled stresses) against the same prediction; None if not computed.
    r2_null: dict[str, float] | None = None
    #: The force-network-ensemble null (:func:`fne_null`); None without contacts.
    fne: "FneNull | None" = None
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
    #: ``C(q, t)`` against the harmonic solid in time (:mod:`stresscorr.sound`); None without time correlations.
    sound: Any = None

    @property
    def dim(self) -> int:
        return self.model.dim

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
        jk = self.fit_jackknife
        return {
            "dim": self.dim,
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
            **_fne_dict(self.fne, self.r2_mean, self.r2_mean_stderr),
            "theory_thermal_share": self.thermal_share,
            "thermal_inputs": self.thermal_inputs,
            "thermal_amplitude_ratio": None if self.thermal is None else self.thermal.ratio,
            "thermal_amplitude_ratio_stderr": None if self.thermal is None else self.thermal.ratio_stderr,
            "fit": {k: {"value": v, "stderr": jk.get(k)} for k, v in self.fit.params.items()},
            "derived": {k: {"value": v, "stderr": jk.get(k)} for k, v in self.fit.derived.items()},
            "models": {name: m.to_dict() for name, m in self.models.items()},
            "angular_bins": reduction(self.dim).describe(self.bins),
            "n_band_modes": self.n_band_modes,
            **self._selection_dict(),
            "amplitude_shells": None if self.shells is None else self.shells.to_dict(),
            "amplitude_crossover_qa": None if self.shells is None else self.shells.crossover,
            "real_space": None if self.real is None else self.real.to_dict(),
            **_sound_dict(self.sound),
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
        the configured ``[theory] model`` there), ``coefficients`` the fitted 2D quartic form.
        """
        tree: dict[str, Any] = {"model": self.model.parts[0].name}
        if self.fit.coefficients is not None:
            tree["coefficients"] = self.fit.coefficients
        tree["maps"] = self.theory_map
        tree.update({n: {"profile": v} for n, v in self.theory_profile.items()})
        if self.selection is not None:
            tree["selection"] = {"best_model": self.selection.best.name,
                                 "table": json.dumps(self.selection.to_list(), default=float)}
        return tree


def _normalised(profile: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    peak = float(np.nanmax(profile["xxxx"]))
    if not np.isfinite(peak) or peak <= 0:
        raise ValueError(f"cannot normalise the angular profile: max C_xxxx(theta) = {peak!r}")
    return {n: v / peak for n, v in profile.items()}


def check_model_for(name: str, dim: int) -> None:
    """Refuse a configured model without a form in ``dim`` dimensions (``InputError`` naming it)."""
    if not applicable(name, dim):
        from .errors import InputError

        raise InputError(f"[theory] model = {name!r} does not apply to {dim}D data; choose one of "
                         f"{', '.join(map(repr, config_choices(dim)))}")


def compare_with_theory(
    res: AnalysisResult,
    theory: Model | Mapping[str, Any],
    measured_tensor: ElasticTensor | None = None,
    *,
    context: Mapping[str, Any] | None = None,
    selection: bool | None = None,
) -> Comparison:
    """Fit a model to the band of the measured correlations; R^2 of the normalised profiles.

    ``theory`` is a model or a ``[theory]`` table (``model``, ``noise``, ``selection``). The
    prediction is evaluated on the very modes of the measurement and binned in the same
    way, so both profiles average the same modes. ``context`` holds what the thermal models
    need: ``tensor`` (an :class:`ElasticTensor`) and ``kT``, with ``tensor_origin`` and
    ``kT_origin`` saying where they came from. ``selection`` (default: the table's
    ``selection``, else true) fits and ranks every applicable model.
    """
    context = dict(context or {})
    dim = res.dim
    if isinstance(theory, Model):
        model = theory
    else:
        check_model_for(theory["model"], dim)
        model = from_config(theory, context, dim=dim)
    if selection is None:
        selection = bool(theory.get("selection", True)) if isinstance(theory, Mapping) else True
    band = _Band.of(res)
    target = band.target
    the_fit = fit(model, target)
    theory_map = the_fit.correlations(res.q)
    theory_profile = band.profile(predicted_at_points(the_fit, target))
    measured_profile, measured_stderr = band.measured_profile()
    # Normalisation: both profiles are divided by the maximum of the *fitted* C_xxxx profile.
    # The paper divides the data by its own maximum, which is biased upwards by noise (by
    # 30% with 12 samples of 3600 particles, measured); that R^2 is reported as well.
    peak = float(np.nanmax(theory_profile["xxxx"]))
    if not np.isfinite(peak) or peak <= 0:
        raise ValueError(f"the fitted {model.name} model has max C_xxxx(theta) = {peak!r}; cannot normalise")
    measured_norm = {n: v / peak for n, v in measured_profile.items()}
    theory_norm = {n: v / peak for n, v in theory_profile.items()}
    r2 = compare_profiles(measured_norm, theory_norm)
    r2_paper = compare_profiles(_normalised(measured_profile), _normalised(theory_profile))

    def numbers(t: FitTarget) -> dict[str, float]:
        f = _refit(band, model, the_fit, t)
        return {**f.derived, **f.params, **_r2_numbers(band, f, t)}

    jack = _jackknife(band, numbers)
    params: dict[str, float] = {}
    for r in model.reported:
        params[r.label] = the_fit.value(r.key)
        if r.error_label is not None:
            params[r.error_label] = jack.get(r.key, the_fit.error(r.key))
    r2_stderr = {n: jack.get(f"r2:{n}", float("nan")) for n in res.names}
    measured = None
    if measured_tensor is not None:
        measured = _compare_measured_tensor(band, measured_tensor, model)

    # The null baseline: the shuffled stresses' profiles against the same prediction.
    r2_null, null_seed, null_note = None, None, ""
    null_profile = _null_profile(band)
    if null_profile is not None:
        r2_null = compare_profiles(null_profile, theory_profile)
        null_seed = int(res.null["seed"])
    else:
        null_note = ("not computed: results.h5 was written by an earlier version without the null maps "
                     "(run again into a fresh directory)")

    fne = fne_null(res, model)
    thermal_inputs = _thermal_inputs(context)
    thermal = _thermal_amplitude(band, context)
    chosen = None
    selection_note = "" if selection else "not run ([theory] selection = false)"
    if selection:
        try:
            points = mode_points(res.band_q, res.band_values(res.mean), res.n_samples)
            chosen = select_models(target, points, context=context)
        except ValueError as exc:
            selection_note = f"not run: {exc}"
    # The views use the best model of the selection (else the configured one).
    if chosen is not None:
        view_model, view_params = chosen.best.model, np.array([chosen.best.params[n] for n in chosen.best.model.param_names])
    else:
        view_model, view_params = model, the_fit.values
    view_map = view_model.correlations(view_params, res.q)
    shells = amplitude_shells(res.q, res.spacing, res.mean, view_map, _component_weights(band),
                              model=view_model.name, tol=band.rules.pair_tolerance(res))
    real = None
    if band.rules.real_space:
        real_maps = {"measured": res.mean, model.name: theory_map}
        if view_model.name != model.name:
            real_maps[view_model.name] = view_map
        real = real_space(res.q, res.box.lengths, res.spacing, real_maps, smoothing=float(res.band[1]))
    return Comparison(
        model=model,
        fit=the_fit,
        theory_map=theory_map,
        theory_profile=theory_profile,
        theory_profile_normalised=theory_norm,
        measured_profile=measured_profile,
        measured_profile_normalised=measured_norm,
        measured_stderr_normalised={n: measured_stderr[n] / peak for n in res.names},
        r2=r2,
        r2_mean=float(np.nanmean(list(r2.values()))),
        r2_paper_normalisation=r2_paper,
        jackknife=bool(jack),
        elastic_parameters=params,
        bins=band.bins,
        n_band_modes=int(res.band_modes.size),
        fit_jackknife=jack,
        models=_single_models(band, context),
        measured=measured,
        r2_stderr=r2_stderr,
        r2_mean_stderr=jack.get("r2:mean", float("nan")),
        r2_null=r2_null,
        null_seed=null_seed,
        null_note=null_note,
        fne=fne,
        thermal_share=_share(model, the_fit, band),
        thermal_inputs=thermal_inputs,
        thermal=thermal,
        selection=chosen,
        selection_note=selection_note,
        shells=shells,
        real=real,
        sound=_sound(res, context),
    )


def _sound(res: AnalysisResult, context: Mapping[str, Any]):
    """The time correlations against the harmonic solid in time (None without them)."""
    if not res.time:
        return None
    from .dynamics import TimeCorrelations
    from .sound import compare_in_time

    tc = TimeCorrelations.from_tree(res.time)
    density, density_origin = context.get("density"), context.get("density_origin")
    if density is None and "mass_density" in res.time:
        density, density_origin = float(res.time["mass_density"]), "the particles' masses over the box"
    inputs = {"density": density, "density_origin": density_origin or "none: [theory] density",
              "damping": float(context.get("damping", 0.0)),
              "damping_origin": context.get("damping_origin", "none (Newtonian dynamics)"),
              "kT": context.get("kT"), "tensor": "thermal_inputs" if context.get("tensor") is not None else None}
    return compare_in_time(tc, tensor=context.get("tensor"), kT=context.get("kT"), density=density,
                           damping=float(context.get("damping", 0.0)), inputs=inputs)


_SOUND_KEYS = ("sound_speeds_measured", "sound_speeds_predicted", "dispersion", "theory_time_r2", "theory_time_r2_mean",
               "theory_time_r2_stderr", "window_average")


def _sound_dict(sound) -> dict[str, Any]:
    out: dict[str, Any] = {k: None for k in _SOUND_KEYS}
    out["time_correlations"] = None
    if sound is not None:
        out.update(sound.to_summary())
    return out


@dataclass(frozen=True)
class FneNull:
    """The configured model fitted to each force-network-ensemble draw as to the data: R^2 per
    component and draw (:mod:`stresscorr.fne`)."""

    r2: list[dict[str, float]]
    seed: int

    @property
    def mean(self) -> dict[str, float]:
        """Per component, the mean over draws."""
        return {n: float(np.mean([d[n] for d in self.r2])) for n in self.r2[0]}

    @property
    def draw_means(self) -> np.ndarray:
        """The mean over components of each draw."""
        return np.array([np.nanmean(list(d.values())) for d in self.r2])


def with_band_samples(res: AnalysisResult, band_samples: np.ndarray) -> AnalysisResult:
    """``res`` with other per-sample band values ``(S, n_band, n_corr)`` and the mean and standard
    error maps at the band modes made of them: what a fit reads of an ensemble."""
    from .theory.notation import notation

    S = band_samples.shape[0]
    mean_v = band_samples.mean(axis=0)
    err_v = band_samples.std(axis=0, ddof=1) / np.sqrt(S) if S > 1 else np.full_like(mean_v, np.nan)
    n = notation(res.dim).n_components
    mean, stderr = np.array(res.mean, dtype=float), np.array(res.stderr, dtype=float)
    flat_m, flat_s = mean.reshape(-1, n, n), stderr.reshape(-1, n, n)
    for k, (a, b) in enumerate(notation(res.dim).correlation_pairs):
        flat_m[res.band_modes, a, b] = flat_m[res.band_modes, b, a] = mean_v[:, k]
        flat_s[res.band_modes, a, b] = flat_s[res.band_modes, b, a] = err_v[:, k]
    return dataclasses.replace(res, band_samples=np.asarray(band_samples), mean=mean, stderr=stderr)


def fne_null(res: AnalysisResult, model: Model) -> FneNull | None:
    """The configured model fitted to every force-network-ensemble draw's band, R^2 against its
    own fit as for the data (None when the analysis has no draws)."""
    draws = res.null.get("fne_band_samples") if res.null else None
    if draws is None:
        return None
    out = []
    for k in range(draws.shape[0]):
        band = _Band.of(with_band_samples(res, draws[k]))
        r2 = _r2_numbers(band, fit(model, band.target), band.target)
        out.append({n: r2[f"r2:{n}"] for n in res.names})
    return FneNull(out, int(res.null["fne_seed"]))


def _fne_dict(fne: FneNull | None, r2_mean: float, r2_mean_stderr: float) -> dict[str, Any]:
    """``summary.json``'s force-network-ensemble keys: the null per component and its mean, the
    spread of the draws' means, and the data's excess with the error of a difference of one
    draw-like realisation and the data (``sqrt(stderr_data^2 + spread^2)``)."""
    if fne is None:
        return {"theory_r2_null_fne": None, "theory_r2_null_fne_mean": None, "theory_r2_null_fne_spread": None,
                "theory_r2_excess_over_fne": None, "theory_null_fne": None}
    from .fne import FNE_METHOD

    means = fne.draw_means
    spread = float(np.std(means, ddof=1)) if means.size > 1 else float("nan")
    mean = float(np.mean(means))
    err = float(np.sqrt((r2_mean_stderr if np.isfinite(r2_mean_stderr) else 0.0) ** 2 + spread**2))
    return {"theory_r2_null_fne": fne.mean, "theory_r2_null_fne_mean": mean, "theory_r2_null_fne_spread": spread,
            "theory_r2_excess_over_fne": {"value": float(r2_mean - mean), "stderr": err},
            "theory_null_fne": {"method": FNE_METHOD, "draws": len(fne.r2), "seed": fne.seed}}


def _null_profile(band: _Band) -> dict[str, np.ndarray] | None:
    null = band.res.null
    if not null:
        return None
    if "band_samples" in null:
        binned = band.bins.apply(null["band_samples"]).mean(axis=0)
        return {n: binned[:, k] for k, n in enumerate(band.names)}
    return dict(null["profile"])  # an earlier version's binned null


def _single_models(band: _Band, context: Mapping[str, Any]) -> dict[str, ModelFit]:
    """Every single frozen or thermal model of the dimension, fitted alone, with R^2 and jackknife errors."""
    dim = band.res.dim
    out: dict[str, ModelFit] = {}
    for name, cls in MODELS.items():
        if dim not in cls.dims or cls.family is None:
            continue
        try:
            model = cls.for_dim(dim, **{k: v for k, v in context.items() if k in cls.options and v is not None})
        except NotApplicable:
            continue
        f = fit(model, band.target)
        r2 = compare_profiles(band.profile(band.target.y), band.profile(predicted_at_points(f, band.target)))

        def numbers(t: FitTarget, model=model, f=f) -> dict[str, float]:
            fi = _refit(band, model, f, t)
            shape = {n: fi.params[n] for n in getattr(model, "shape_names", ())}
            return {**fi.params, "r2_mean": _r2_numbers(band, fi, t)["r2:mean"],
                    **(model.shape_derived(np.array(list(shape.values()))) if model.separable else fi.derived)}

        out[name] = ModelFit(f, r2, band.profile(predicted_at_points(f, band.target)), _jackknife(band, numbers))
    return out


def _component_weights(band: _Band) -> np.ndarray:
    """The fit's component weights (one per stored component)."""
    w = np.asarray(band.target.weights, dtype=float)
    return w.reshape(-1, w.shape[-1])[0]  # per point (the modes' broadcast) or per component


def _share(model: Model, the_fit: FitResult, band: _Band) -> float | None:
    """Thermal share of a mixed model's prediction over the band (trace of C), else None."""
    if families(model) != ("frozen", "thermal"):
        return None
    total = thermal = 0.0
    n = model.n_components
    for part, p in model.split(the_fit.values):
        C = part.correlations(p, band.res.band_q)
        trace = float(np.sum(np.sum([C[..., a, a] for a in range(n)], axis=0)))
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


def _thermal_amplitude(band: _Band, context: Mapping[str, Any]) -> ThermalAmplitude | None:
    """The free amplitude of the thermal shape over the predicted one (None without tensor or kT)."""
    if context.get("tensor") is None or context.get("kT") is None:
        return None
    try:
        model = FreeThermalModel.for_dim(band.res.dim, tensor=context["tensor"], kT=context["kT"])
    except NotApplicable:
        return None
    the_fit = fit(model, band.target)
    jack = _jackknife(band, lambda t: fit(model, t).derived)
    ratio = the_fit.derived["thermal_amplitude_ratio"]
    return ThermalAmplitude(the_fit, float(context["kT"]), ratio,
                            jack.get("thermal_amplitude_ratio", the_fit.derived_stderr["thermal_amplitude_ratio"]))


def _compare_measured_tensor(band: _Band, tensor: ElasticTensor, model: Model) -> MeasuredTensorComparison:
    """The prediction with independently measured elastic constants: only g is fitted."""
    scaled = ScaledModel.from_tensor(tensor)
    the_fit = fit(scaled, band.target)
    jack = _jackknife(band, lambda t: {"g": _refit(band, scaled, the_fit, t).value("g")})
    theory_profile = band.profile(predicted_at_points(the_fit, band.target))
    measured, _ = band.measured_profile()
    peak = float(np.nanmax(theory_profile["xxxx"]))
    r2 = compare_profiles({n: v / peak for n, v in measured.items()}, {n: v / peak for n, v in theory_profile.items()})
    values = model.tensor_values(tensor)
    implied = {r.tensor_label: values[r.key] for r in model.reported if r.tensor_label is not None}
    return MeasuredTensorComparison(
        tensor=tensor,
        fit=the_fit,
        g=the_fit.value("g"),
        g_stderr=jack.get("g", the_fit.error("g")),
        r2=r2,
        r2_mean=float(np.nanmean(list(r2.values()))),
        implied=implied,
    )
