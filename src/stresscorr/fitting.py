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
:func:`fit_model` fits any model; :func:`fit_quartic` is the same by name.

Fits are weighted least squares over the ``(q, component)`` points of the low-|q| band,
with :func:`scipy.optimize.least_squares`; parameter standard errors come from the
Jacobian, scaled by the reduced chi-square. The default weighting (``"component"``) gives
every point of a component the weight ``1 / median(stderr)`` of that component: weighting
point by point with the *measured* ``1 / stderr`` is biased when there are few samples,
because ``|s(q)|^2`` is exponentially distributed and a low estimate of the mean comes with
a low estimate of its error (20% too small an amplitude with 6 samples, measured in the
tests). ``"pointwise"`` is available for large ensembles.

Why not ``lmfit``
-----------------
The models follow lmfit's design (a model object with named parameters, starting values
and bounds, ``a + b`` for sums, a result object with values, errors, chi-square and a
report), but the fit does not call lmfit, because it would not remove code here and would
change the numbers. The least-squares call itself is one line; what surrounds it is
specific to this measurement and would stay: parameters fitted in units of their starting
size (``p = x * size``, which lmfit would see as parameters in scaled units), the
covariance rescaled to physical units and by the fit's reduced chi-square, chi-square
against the point-by-point errors with structural zeros left out, and jackknife errors over
samples (:mod:`stresscorr.comparison`). And lmfit's ``Minimizer.least_squares`` passes
its own ``max_nfev`` (``2 x 2000 (n + 1)`` instead of scipy's ``100 n``), evaluates the
residual once more at the end and computes its own covariance: not the same call, so not
the same numbers to the last bit, which the results of earlier runs are held to. It would
also add a dependency (with asteval, uncertainties, dill) for ~20 lines of bookkeeping.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import numpy as np
from scipy.optimize import least_squares

from .theory.models import FitData, Model, get_model
from .theory.notation import COMPONENTS
from .theory.predictions import AiryBasis, quartic_coefficients, quartic_correlations

__all__ = ["FitResult", "compare_profiles", "fit_model", "fit_quartic", "model_maps", "r_squared", "theory_coefficients"]

_ROWS = np.array(list(COMPONENTS.values()))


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


def model_maps(coefficients: np.ndarray, qx: np.ndarray, qy: np.ndarray, noise: np.ndarray | None = None) -> np.ndarray:
    """``A_a A_b / D(q)`` for quartic coefficients ``(d40, d31, d22, d13, d04)``; 0 at q = 0.

    ``noise`` (six values in the order xxxx, yyyy, xyxy, xxyy, xxxy, yyxy) adds a constant
    term at every ``q != 0``. The ``general`` (``+noise``) model evaluated at these values.
    """
    if noise is None:
        return quartic_correlations(coefficients, qx, qy)
    model = get_model("general+noise")
    return model.correlations(np.concatenate([np.asarray(coefficients, dtype=float), np.asarray(noise, dtype=float)]), qx, qy)


def theory_coefficients(tensor, g: float = 1.0) -> np.ndarray:
    """Quartic coefficients ``(d40, d31, d22, d13, d04)`` of ``D = A.S.A / g`` for a tensor."""
    return quartic_coefficients(tensor, g=g)


@dataclass
class FitResult:
    """Outcome of :func:`fit_model` (values, errors, goodness of fit), like lmfit's ``ModelResult``.

    ``chi2`` is ``sum ((model - mean) / stderr)^2`` over the fitted points with the measured
    standard errors, ``dof`` the number of those points minus the parameters. With few
    samples ``chi2 / dof`` exceeds 1 even for a perfect model, because ``|s(q)|^2`` is
    exponentially distributed and its estimated error is correlated with its estimated
    mean: measured on exact synthetic Airy fields, 2.3 for 12 samples and 1.14 for 40.
    Modes ``q`` and ``-q`` carry the same information and are both counted.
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

    @property
    def values(self) -> np.ndarray:
        """The fitted parameters as a vector, in the order of ``model.param_names``."""
        return np.array([self.params[n] for n in self.model.param_names], dtype=float)

    @property
    def coefficients(self) -> np.ndarray | None:
        """The fitted quartic form ``(d40, d31, d22, d13, d04)`` (None if the model has none)."""
        return self.model.quartic_coefficients(self.values)

    @property
    def noise(self) -> np.ndarray | None:
        """The fitted white-noise term (xxxx, yyyy, xyxy, xxyy, xxxy, yyxy), or None."""
        names = [f"noise_{n}" for n in COMPONENTS]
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

    def correlations(self, qx: np.ndarray, qy: np.ndarray) -> np.ndarray:
        """The fitted prediction ``C_ab(q)``, shape ``broadcast(qx, qy).shape + (3, 3)``; 0 at q = 0."""
        return self.model.correlations(self.values, qx, qy)

    def report(self) -> str:
        lines = [f"model {self.model.name}: chi2 = {self.chi2:.4g}, dof = {self.dof}, reduced chi2 = {self.redchi:.4g}"]
        for k, v in self.params.items():
            lines.append(f"  {k} = {v:.6g} +/- {self.stderr[k]:.2g}")
        for k, v in self.derived.items():
            err = self.derived_stderr.get(k, float("nan"))
            lines.append(f"  {k} = {v:.6g} +/- {err:.2g}")
        return "\n".join(lines)


def fit_quartic(
    qx: np.ndarray,
    qy: np.ndarray,
    mean: np.ndarray,
    stderr: np.ndarray,
    mask: np.ndarray,
    *,
    model: str = "isotropic",
    weighting: str = "component",
    noise: bool = False,
    base: np.ndarray | None = None,
) -> FitResult:
    """:func:`fit_model` for a model given by name: ``model`` (``+noise`` when ``noise``).

    ``base`` is the fixed shape ``D_0`` (5 quartic coefficients) of the ``"scaled"`` model.
    """
    options = {} if base is None else {"base": base}
    return fit_model(get_model(model + ("+noise" if noise else ""), **options), qx, qy, mean, stderr, mask,
                     weighting=weighting)


def fit_model(
    model: Model,
    qx: np.ndarray,
    qy: np.ndarray,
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
    qx, qy : ndarray, shape (M, M)
    mean, stderr : ndarray, shape (M, M, 3, 3)
        Measured ensemble mean and standard error.
    mask : ndarray of bool, shape (M, M)
        The q points to fit (e.g. the low-|q| band; q = 0 is always left out).
    weighting : {"component", "pointwise"}
        ``1 / median stderr`` per component (default, unbiased) or ``1 / stderr`` per point.
    """
    if not isinstance(model, Model):
        raise TypeError(f"model must be a stresscorr.theory.models.Model, got {type(model).__name__}")
    mask = np.asarray(mask, dtype=bool) & ((np.asarray(qx) != 0) | (np.asarray(qy) != 0))
    if mask.sum() < 3:
        raise ValueError(f"need at least 3 q points to fit, got {int(mask.sum())}")
    y = mean[mask][:, _ROWS[:, 0], _ROWS[:, 1]]
    err = stderr[mask][:, _ROWS[:, 0], _ROWS[:, 1]]
    if weighting not in ("component", "pointwise"):
        raise ValueError(f"unknown weighting {weighting!r}; choose 'component' or 'pointwise'")
    positive = err[err > 0]
    floor = np.median(positive) * 1e-3 if positive.size else 1.0
    if weighting == "pointwise":
        w = 1.0 / np.maximum(err, floor)
    else:
        per_component = np.array([np.median(err[:, k][err[:, k] > 0]) if np.any(err[:, k] > 0) else floor for k in range(err.shape[1])])
        w = np.broadcast_to(1.0 / np.maximum(per_component, floor), err.shape)
    basis = AiryBasis.at(np.asarray(qx)[mask], np.asarray(qy)[mask])
    p0, scale = model.guess(FitData(basis, y))

    def predict(p):
        return model.predict(p, basis)[:, _ROWS[:, 0], _ROWS[:, 1]]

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
    # Goodness of fit against the measured point-by-point errors (see FitResult.chi2).
    with np.errstate(divide="ignore", invalid="ignore"):
        pull = (predict(p) - y) / err
    # Structural zeros (e.g. sigma_xx = 0 exactly on the q_y = 0 axis of an Airy field) have
    # a round-off stderr; they carry no information and are left out of chi2.
    tiny = 1e-6 * np.array([np.median(err[:, k][err[:, k] > 0]) if np.any(err[:, k] > 0) else 0.0 for k in range(err.shape[1])])
    ok = np.isfinite(pull) & (err > tiny)
    chi2 = float(np.sum(pull[ok] ** 2))
    dof = int(ok.sum() - p.size)
    params = dict(zip(model.param_names, map(float, p)))
    errors = dict(zip(model.param_names, map(float, perr)))
    derived, derived_err = model.derived(params, errors, cov)
    return FitResult(
        model=model,
        params=params,
        stderr=errors,
        chi2=chi2,
        dof=dof,
        derived=derived,
        derived_stderr=derived_err,
        covariance=cov,
        success=success,
        message=message,
    )


def compare_profiles(measured: Mapping[str, np.ndarray], predicted: Mapping[str, np.ndarray]) -> dict[str, float]:
    """R^2 per component between two sets of profiles keyed by component name."""
    return {name: r_squared(measured[name], predicted[name]) for name in COMPONENTS}
