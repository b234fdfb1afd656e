r"""Theory against data: fits of the Airy-ensemble prediction and goodness of fit.

What the data can determine
---------------------------
The prediction ``C_ab(q) = A_a A_b / D(q)`` depends on the elastic tensor and ``g`` only
through the quartic form ``D(q) = A(q).S.A(q) / g``, five coefficients
``(d40, d31, d22, d13, d04)`` (:mod:`stresscorr.theory.predictions` writes them out). So a
stress-correlation measurement fixes at most these five numbers: not ``g`` and ``S``
separately, and for a square lattice not ``K``, ``mu_p``, ``mu_s`` separately, only
``C_A/g`` and ``C_B/g`` (their ratio ``C_B / C_A`` is the shape parameter, the overall
scale is ``g / C_A``). The models are
objects of :mod:`stresscorr.theory.models` (registry ``MODELS``): ``isotropic``
(``D = c |q|^4``, ``c = 1/(g Y)``), ``square`` (``D = C_A/g (q_x^4 + q_y^4) + (2 C_A +
C_B)/g q_x^2 q_y^2``, axes along the bonds), ``general`` (all five coefficients),
``scaled`` (``D = c D_0`` for a given shape, ``c = 1/g`` when ``D_0 = A.S.A``) and the
white-noise term ``noise``, added to any of them (``isotropic+noise``).
:func:`fit_model` fits any model to measured maps, :func:`fit` to any :class:`FitTarget`.

Any dimension
-------------
A fit runs on a :class:`FitTarget`: the measured values at the points fitted (the band
modes, or angular bins of them: :mod:`stresscorr.reduction` says which per dimension), one
weight per component, and the basis of the band modes on which the model is evaluated (a
linear ``operator``, the binning, takes the model's values at the modes to the points).
Models that are ``amplitude x shape`` (``separable``, the 3D amplitude-shape models of
:mod:`stresscorr.theory.models.stress_only`) are fitted by variable projection: the amplitude
in closed form, the shape parameters by ``least_squares`` within their bounds from the model's
start and a small grid of starts (or from a given start: the jackknife's leave-one-out fits
start from the full fit). Every other model is fitted as below.

Fits are weighted least squares over the ``(q, component)`` points of the low-|q| band,
with :func:`scipy.optimize.least_squares`; parameter standard errors come from the
Jacobian, scaled by the reduced chi-square. The default weighting (``"component"``) gives
every point of a component the weight ``1 / median(stderr)`` of that component: weighting
point by point with the *measured* ``1 / stderr`` is biased when there are few samples,
because ``|s(q)|^2`` is exponentially distributed and a low estimate of the mean comes with
a low estimate of its error (20% too small an amplitude with 6 samples, measured in the
tests). ``"pointwise"`` is available for large ensembles.

The models follow lmfit's design (model objects with named parameters, starting values and
bounds, sums, a result object), but the fit does not call lmfit: ``docs/selection.md``, "Why
not lmfit", says why.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Callable, Mapping

import numpy as np
from scipy.optimize import least_squares

from .theory.models import FitData, Model
from .theory.notation import notation
from .theory.predictions import Basis

__all__ = ["FitResult", "FitTarget", "compare_profiles", "fit", "fit_model", "predicted_at_points", "r_squared",
           "target_from_maps"]


def _rows(dim: int) -> tuple[np.ndarray, np.ndarray]:
    pairs = np.array(notation(dim).correlation_pairs)
    return pairs[:, 0], pairs[:, 1]


def r_squared(measured: np.ndarray, predicted: np.ndarray) -> float:
    """Coefficient of determination ``1 - SS_res / SS_tot`` (nan-aware)."""
    y = np.asarray(measured, dtype=float)
    f = np.asarray(predicted, dtype=float)
    ok = np.isfinite(y) & np.isfinite(f)
    y, f = y[ok], f[ok]
    if y.size == 0:
        return float("nan")
    ss_tot = np.sum((y - y.mean()) ** 2)
    if ss_tot == 0.0:
        return float("nan")
    return float(1.0 - np.sum((y - f) ** 2) / ss_tot)


@dataclass(frozen=True, eq=False)
class FitTarget:
    """What a fit runs on (module docstring, Any dimension).

    ``basis`` holds the ``n`` band modes (wavevectors ``(n, d)``) and ``values`` the measured
    stored correlations there ``(n, n_corr)`` (starting values are computed from them);
    ``y`` are the values fitted ``(k, n_corr)`` (``values`` itself, or the bins of them);
    ``operator`` takes the model's stored values at the modes to the fitted points (None:
    the identity); ``weights`` is one weight per component ``(n_corr,)`` (or per point,
    ``(k, n_corr)``); ``err`` the measured standard errors at the fitted points (for ``chi2``;
    None: not known).
    """

    basis: Basis
    values: np.ndarray
    y: np.ndarray
    weights: np.ndarray
    err: np.ndarray | None = None
    operator: Callable[[np.ndarray], np.ndarray] | None = None

    @property
    def dim(self) -> int:
        return self.basis.dim

    def at_points(self, model_values: np.ndarray) -> np.ndarray:
        """The model's stored values at the modes ``(n, n_corr)`` taken to the fitted points."""
        return model_values if self.operator is None else self.operator(model_values)

    def with_values(self, values: np.ndarray, y: np.ndarray, weights: np.ndarray | None = None) -> "FitTarget":
        """The same target with other measured values (a leave-one-out ensemble)."""
        return replace(self, values=values, y=y, weights=self.weights if weights is None else weights)


@dataclass
class FitResult:
    """Outcome of :func:`fit` (values, errors, goodness of fit), like lmfit's ``ModelResult``.

    ``chi2`` is ``sum ((model - mean) / stderr)^2`` over the fitted points with the measured
    standard errors, ``dof`` the number of those points minus the parameters. With few
    samples ``chi2 / dof`` exceeds 1 even for a perfect model, because ``|s(q)|^2`` is
    exponentially distributed and its estimated error is correlated with its estimated
    mean: measured on exact synthetic Airy fields, 2.3 for 12 samples and 1.14 for 40.
    In 2D the fitted points are the band modes and ``q`` and ``-q`` carry the same
    information and are both counted. ``wrss`` is the weighted sum of squared residuals the
    fit minimised over ``n_data`` values (the least-squares ``chi^2`` with the component
    weights).
    """

    model: Model
    params: dict[str, float]
    stderr: dict[str, float]
    chi2: float
    dof: int
    derived: dict[str, float] = field(default_factory=dict)
    derived_stderr: dict[str, float] = field(default_factory=dict)
    covariance: np.ndarray | None = None
    success: bool = True
    message: str = ""
    wrss: float = float("nan")
    n_data: int = 0

    @property
    def values(self) -> np.ndarray:
        """The fitted parameters as a vector, in the order of ``model.param_names``."""
        return np.array([self.params[n] for n in self.model.param_names], dtype=float)

    @property
    def coefficients(self) -> np.ndarray | None:
        """The fitted 2D quartic form ``(d40, d31, d22, d13, d04)`` (None if the model has none)."""
        return self.model.quartic_coefficients(self.values)

    @property
    def noise(self) -> np.ndarray | None:
        """The fitted white-noise term (its parameters in the stored order), or None."""
        names = [f"noise_{n}" for n in notation(self.model.dim).correlation_names]
        if not all(n in self.params for n in names):
            return None
        return np.array([self.params[n] for n in names])

    @property
    def redchi(self) -> float:
        return self.chi2 / self.dof if self.dof > 0 else float("nan")

    def value(self, key: str) -> float:
        """A derived quantity or a parameter, by name."""
        return self.derived[key] if key in self.derived else self.params[key]

    def error(self, key: str) -> float:
        """The least-squares standard error of :meth:`value`."""
        return self.derived_stderr[key] if key in self.derived else self.stderr[key]

    def correlations(self, q: np.ndarray) -> np.ndarray:
        """The fitted prediction ``C_ab(q)``, shape ``q.shape[:-1] + (n, n)``; 0 at q = 0."""
        return self.model.correlations(self.values, q)

    def report(self) -> str:
        lines = [f"model {self.model.name}: chi2 = {self.chi2:.4g}, dof = {self.dof}, reduced chi2 = {self.redchi:.4g}"]
        for k, v in self.params.items():
            lines.append(f"  {k} = {v:.6g} +/- {self.stderr[k]:.2g}")
        for k, v in self.derived.items():
            err = self.derived_stderr.get(k, float("nan"))
            lines.append(f"  {k} = {v:.6g} +/- {err:.2g}")
        return "\n".join(lines)


def target_from_maps(
    q: np.ndarray, mean: np.ndarray, stderr: np.ndarray, mask: np.ndarray, *, weighting: str = "component"
) -> FitTarget:
    """The :class:`FitTarget` of the modes in ``mask`` of measured maps (the fit of every mode).

    ``weighting``: ``1 / median stderr`` per component (``"component"``, default, unbiased) or
    ``1 / stderr`` per point (``"pointwise"``).
    """
    q = np.asarray(q, dtype=float)
    dim = q.shape[-1]
    rows, cols = _rows(dim)
    mask = np.asarray(mask, dtype=bool) & np.any(q != 0, axis=-1)
    if mask.sum() < 3:
        raise ValueError(f"need at least 3 q points to fit, got {int(mask.sum())}")
    y = mean[mask][:, rows, cols]
    err = stderr[mask][:, rows, cols]
    if weighting not in ("component", "pointwise"):
        raise ValueError(f"unknown weighting {weighting!r}; choose 'component' or 'pointwise'")
    positive = err[err > 0]
    floor = np.median(positive) * 1e-3 if positive.size else 1.0
    if weighting == "pointwise":
        w = 1.0 / np.maximum(err, floor)
    else:
        per_component = np.array([np.median(err[:, k][err[:, k] > 0]) if np.any(err[:, k] > 0) else floor for k in range(err.shape[1])])
        w = np.broadcast_to(1.0 / np.maximum(per_component, floor), err.shape)
    return FitTarget(Basis.at(q[mask]), y, y, w, err)


def fit_model(
    model: Model,
    q: np.ndarray,
    mean: np.ndarray,
    stderr: np.ndarray,
    mask: np.ndarray,
    *,
    weighting: str = "component",
) -> FitResult:
    """Fit a model of :mod:`stresscorr.theory.models` to measured maps inside ``mask``.

    Parameters
    ----------
    model : Model
        E.g. ``get_model("isotropic")``, ``get_model("square+noise")``,
        ``ScaledModel.from_tensor(tensor)``. A model without free parameters is evaluated.
    q : ndarray, shape (M,) * d + (d,)
    mean, stderr : ndarray, shape (M,) * d + (n, n)
        Measured ensemble mean and standard error.
    mask : ndarray of bool, shape (M,) * d
        The q points to fit (e.g. the low-|q| band; q = 0 is always left out).
    weighting : {"component", "pointwise"}
        ``1 / median stderr`` per component (default, unbiased) or ``1 / stderr`` per point.
    """
    if not isinstance(model, Model):
        raise TypeError(f"model must be a stresscorr.theory.models.Model, got {type(model).__name__}")
    return fit(model, target_from_maps(q, mean, stderr, mask, weighting=weighting))


def fit(model: Model, target: FitTarget, *, start: np.ndarray | None = None) -> FitResult:
    """Fit ``model`` to ``target`` (module docstring); ``start``: the shape parameters of a
    separable model to search from (else its start and a grid of starts)."""
    if not isinstance(model, Model):
        raise TypeError(f"model must be a stresscorr.theory.models.Model, got {type(model).__name__}")
    if model.separable:
        return _fit_separable(model, target, start)
    return _fit_least_squares(model, target)


def _fit_least_squares(model: Model, target: FitTarget) -> FitResult:
    basis, y, err, w = target.basis, target.y, target.err, target.weights
    rows, cols = _rows(basis.dim)
    p0, scale = model.guess(FitData(basis, target.values))

    def predict(p):
        return target.at_points(model.predict(p, basis)[:, rows, cols])

    def residuals(p_scaled):
        r = (predict(p_scaled * scale) - y) * w
        return np.where(np.isfinite(r), r, 1e6).ravel()

    if model.n_params:
        # The fit works in units of the starting sizes; bounds follow (a negative size flips
        # them), and a start outside them is moved onto the nearest one.
        lower, upper = (b / scale for b in model.bounds)
        lower, upper = np.minimum(lower, upper), np.maximum(lower, upper)
        sol = least_squares(residuals, np.clip(p0 / scale, lower, upper), method="trf", x_scale="jac",
                            bounds=(lower, upper))
        p, fun, jac, success, message = sol.x * scale, sol.fun, sol.jac, bool(sol.success), str(sol.message)
    else:
        p, fun, jac, success, message = np.zeros(0), residuals(np.zeros(0)), np.zeros((y.size, 0)), True, "no free parameters"
    dof = int(y.size - p.size)
    chi2_fit = float(np.sum(fun**2))
    try:
        cov = np.linalg.inv(jac.T @ jac) * (chi2_fit / dof if dof > 0 else 1.0)
        cov = cov * np.outer(scale, scale)
        perr = np.sqrt(np.diag(cov))
    except np.linalg.LinAlgError:
        cov = np.full((p.size, p.size), np.nan)
        perr = np.full(p.size, np.nan)
    chi2, dof = _chi2(predict(p), y, err, p.size)
    return _result(model, p, perr, cov, chi2, dof, success, message, chi2_fit, int(fun.size))


def _chi2(predicted: np.ndarray, y: np.ndarray, err: np.ndarray | None, n_params: int) -> tuple[float, int]:
    """Goodness of fit against the measured point-by-point errors (see :attr:`FitResult.chi2`)."""
    if err is None:
        return float("nan"), int(y.size - n_params)
    with np.errstate(divide="ignore", invalid="ignore"):
        pull = (predicted - y) / err
    # Structural zeros (e.g. sigma_xx = 0 exactly on the q_y = 0 axis of an Airy field) have
    # a round-off stderr; they carry no information and are left out of chi2.
    tiny = 1e-6 * np.array([np.median(err[:, k][err[:, k] > 0]) if np.any(err[:, k] > 0) else 0.0 for k in range(err.shape[1])])
    ok = np.isfinite(pull) & (err > tiny)
    return float(np.sum(pull[ok] ** 2)), int(ok.sum() - n_params)


def _result(model, p, perr, cov, chi2, dof, success, message, wrss, n_data) -> FitResult:
    params = dict(zip(model.param_names, map(float, p)))
    errors = dict(zip(model.param_names, map(float, perr)))
    derived, derived_err = model.derived(params, errors, cov)
    return FitResult(model=model, params=params, stderr=errors, chi2=chi2, dof=dof, derived=derived,
                     derived_stderr=derived_err, covariance=cov, success=success, message=message, wrss=wrss,
                     n_data=n_data)


def _fit_separable(model: Model, target: FitTarget, start: np.ndarray | None) -> FitResult:
    """Variable projection: the amplitude in closed form, the shape by least squares (module docstring)."""
    basis, y_all = target.basis, target.y
    rows, cols = _rows(basis.dim)
    ok = np.all(np.isfinite(y_all), axis=1)
    w = np.asarray(target.weights, dtype=float)

    def unit_at_points(shape: np.ndarray) -> np.ndarray:
        return target.at_points(model.unit(shape, basis)[:, rows, cols])

    def evaluate(shape: np.ndarray) -> tuple[float, np.ndarray]:
        unit = unit_at_points(shape)[ok]
        x, y = unit * w, y_all[ok] * w
        amp = float(np.sum(x * y) / np.sum(x * x))
        return amp, (y - amp * x).ravel()

    lo_all, hi_all = model.bounds
    lo, hi = lo_all[1:], hi_all[1:]
    success, message = True, "amplitude in closed form"
    if lo.size:
        if start is not None:
            starts = [np.clip(np.asarray(start, dtype=float), lo + 1e-9 * (hi - lo), hi - 1e-9 * (hi - lo))]
        else:
            starts = [np.array(model.shape_start, dtype=float)]
            grid = [np.linspace(l + 0.15 * (h - l), h - 0.15 * (h - l), 3) for l, h in zip(lo, np.minimum(hi, 2.0))]
            starts += [np.array(p) for p in np.stack(np.meshgrid(*grid, indexing="ij"), -1).reshape(-1, len(lo))]
        best = None
        for x0 in starts:
            sol = least_squares(lambda s: evaluate(s)[1], x0, bounds=(lo, hi), x_scale="jac")
            if best is None or sol.cost < best.cost:
                best = sol
        shape, success, message = best.x, bool(best.success), str(best.message)
    else:
        shape = np.zeros(0)
    amp, resid = evaluate(shape)
    p = np.concatenate([[amp], shape])
    predicted = amp * unit_at_points(shape)
    chi2, dof = _chi2(predicted, y_all, target.err, p.size)
    nan = np.full(p.size, np.nan)
    return _result(model, p, nan, np.full((p.size, p.size), np.nan), chi2, dof, success, message,
                   float(np.sum(resid**2)), int(resid.size))


def predicted_at_points(fit_result: FitResult, target: FitTarget) -> np.ndarray:
    """The fitted model's stored values at the target's fitted points ``(k, n_corr)``."""
    rows, cols = _rows(target.dim)
    model_values = fit_result.model.predict(fit_result.values, target.basis)[:, rows, cols]
    return target.at_points(model_values)


def compare_profiles(measured: Mapping[str, np.ndarray], predicted: Mapping[str, np.ndarray]) -> dict[str, float]:
    """R^2 per component between two sets of profiles keyed by component name."""
    return {name: r_squared(measured[name], predicted[name]) for name in measured}
