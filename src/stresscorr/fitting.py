r"""Theory against data: fits of the Airy-ensemble prediction and goodness of fit.

What the data can determine
---------------------------
The prediction ``C_ab(q) = A_a A_b / D(q)`` depends on the elastic tensor and ``g`` only
through the quartic form ``D(q) = A(q).S.A(q) / g`` (``S`` the Voigt compliance). A
quartic form in ``(q_x, q_y)`` has five coefficients,

.. math::  D(q) = d_{40} q_x^4 + d_{31} q_x^3 q_y + d_{22} q_x^2 q_y^2 + d_{13} q_x q_y^3 + d_{04} q_y^4,

with ``d_40 = S_22/g``, ``d_04 = S_11/g``, ``d_22 = (2 S_12 + S_66)/g``,
``d_31 = -2 S_26/g``, ``d_13 = -2 S_16/g``. So a stress-correlation measurement fixes at
most these five numbers: not ``g`` and ``S`` separately, and for a square lattice not
``K``, ``mu_p``, ``mu_s`` separately, only ``C_A/g`` and ``C_B/g`` (their ratio
``C_B / C_A`` is the shape parameter, the overall scale is ``g / C_A``). The models:

``"isotropic"``  ``D = c |q|^4``: one parameter, ``c = 1/(g Y)``; the shape is parameter-free.
``"square"``     ``D = C_A/g (q_x^4 + q_y^4) + (2 C_A + C_B)/g q_x^2 q_y^2`` (axes along the bonds).
``"general"``    all five coefficients (any symmetry, any orientation).
``"scaled"``     ``D = c D_0(q)`` for a given shape ``D_0`` (``base``, e.g. from independently
                 measured elastic constants, :func:`theory_coefficients`): one parameter,
                 ``c = 1/g`` when ``D_0 = A.S.A``.

Fits are weighted least squares over the ``(q, component)`` points of the low-|q| band,
with :func:`scipy.optimize.least_squares`; parameter standard errors come from the
Jacobian, scaled by the reduced chi-square. The default weighting (``"component"``) gives
every point of a component the weight ``1 / median(stderr)`` of that component: weighting
point by point with the *measured* ``1 / stderr`` is biased when there are few samples,
because ``|s(q)|^2`` is exponentially distributed and a low estimate of the mean comes with
a low estimate of its error (20% too small an amplitude with 6 samples, measured in the
tests). ``"pointwise"`` is available for large ensembles.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping

import numpy as np
from scipy.optimize import least_squares

from .theory.notation import COMPONENTS

__all__ = ["FitResult", "fit_quartic", "model_maps", "r_squared"]

_MONOMIALS = ("d40", "d31", "d22", "d13", "d04")
MODELS = ("isotropic", "square", "general", "scaled")


def r_squared(measured: np.ndarray, predicted: np.ndarray) -> float:
    """Coefficient of determination ``1 - SS_res / SS_tot`` (nan-aware)."""
    y = np.asarray(measured, dtype=float)
    f = np.asarray(predicted, dtype=float)
    ok = np.isfinite(y) & np.isfinite(f)
    y, f = y[ok], f[ok]
    ss_tot = np.sum((y - y.mean()) ** 2)
    if ss_tot == 0.0:
        return float("nan")
    return float(1.0 - np.sum((y - f) ** 2) / ss_tot)


def _quartic_terms(qx: np.ndarray, qy: np.ndarray) -> np.ndarray:
    return np.stack([qx**4, qx**3 * qy, qx**2 * qy**2, qx * qy**3, qy**4], axis=-1)


def _coefficients(model: str, p: np.ndarray, base: np.ndarray | None = None) -> np.ndarray:
    if model == "scaled":
        return p[0] * base
    if model == "isotropic":
        c = p[0]
        return np.array([c, 0.0, 2 * c, 0.0, c])
    if model == "square":
        a, b = p
        return np.array([a, 0.0, b, 0.0, a])
    return np.asarray(p, dtype=float)


def model_maps(coefficients: np.ndarray, qx: np.ndarray, qy: np.ndarray, noise: np.ndarray | None = None) -> np.ndarray:
    """``A_a A_b / D(q)`` for quartic coefficients ``(d40, d31, d22, d13, d04)``; 0 at q = 0.

    ``noise`` (six values in the order xxxx, yyyy, xyxy, xxyy, xxxy, yyxy) adds a constant
    term at every ``q != 0``.
    """
    qx = np.asarray(qx, dtype=float)
    qy = np.asarray(qy, dtype=float)
    A = np.stack([qy * qy, qx * qx, -qx * qy], axis=-1)
    D = _quartic_terms(qx, qy) @ np.asarray(coefficients, dtype=float)
    inv = np.zeros(D.shape)
    ok = D > 0
    inv[ok] = 1.0 / D[ok]
    out = inv[..., None, None] * A[..., :, None] * A[..., None, :]
    if noise is not None:
        for value, (a, b) in zip(noise, COMPONENTS.values()):
            out[..., a, b] += np.where(ok, value, 0.0)
            if a != b:
                out[..., b, a] += np.where(ok, value, 0.0)
    return out


@dataclass
class FitResult:
    """Outcome of :func:`fit_quartic` (values, errors, goodness of fit).

    ``chi2`` is ``sum ((model - mean) / stderr)^2`` over the fitted points with the measured
    standard errors, ``dof`` the number of those points minus the parameters. With few
    samples ``chi2 / dof`` exceeds 1 even for a perfect model, because ``|s(q)|^2`` is
    exponentially distributed and its estimated error is correlated with its estimated
    mean: measured on exact synthetic Airy fields, 2.3 for 12 samples and 1.14 for 40.
    Modes ``q`` and ``-q`` carry the same information and are both counted.
    """

    model: str
    params: dict[str, float]
    stderr: dict[str, float]
    coefficients: np.ndarray
    chi2: float
    dof: int
    derived: dict[str, float] = field(default_factory=dict)
    derived_stderr: dict[str, float] = field(default_factory=dict)
    covariance: np.ndarray | None = None
    noise: np.ndarray | None = None
    success: bool = True
    message: str = ""

    @property
    def redchi(self) -> float:
        return self.chi2 / self.dof if self.dof > 0 else float("nan")

    def report(self) -> str:
        lines = [f"model {self.model}: chi2 = {self.chi2:.4g}, dof = {self.dof}, reduced chi2 = {self.redchi:.4g}"]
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
    """Fit the Airy-ensemble prediction to measured maps inside ``mask``.

    Parameters
    ----------
    qx, qy : ndarray, shape (M, M)
    mean, stderr : ndarray, shape (M, M, 3, 3)
        Measured ensemble mean and standard error.
    mask : ndarray of bool, shape (M, M)
        The q points to fit (e.g. the low-|q| band, q != 0).
    model : {"isotropic", "square", "general", "scaled"}
    weighting : {"component", "pointwise"}
        ``1 / median stderr`` per component (default, unbiased) or ``1 / stderr`` per point.
    noise : bool
        Also fit a constant (white, q-independent) term ``N_ab`` per component: the
        correlations of stresses that are *not* force balanced (e.g. errors of solved
        photoelastic forces), ``C = A A / D + N``. Six more parameters.
    base : array of 5, optional
        The fixed shape ``D_0`` of the ``"scaled"`` model.
    """
    if model not in MODELS:
        raise ValueError(f"unknown model {model!r}; choose one of {', '.join(map(repr, MODELS))}")
    if model == "scaled":
        base = np.asarray(base, dtype=float) if base is not None else None
        if base is None or base.shape != (5,):
            raise ValueError("model 'scaled' needs base = the 5 quartic coefficients of the fixed shape")
    mask = np.asarray(mask, dtype=bool) & ((np.asarray(qx) != 0) | (np.asarray(qy) != 0))
    if mask.sum() < 3:
        raise ValueError(f"need at least 3 q points to fit, got {int(mask.sum())}")
    rows = np.array([COMPONENTS[n] for n in COMPONENTS])
    y = mean[mask][:, rows[:, 0], rows[:, 1]]
    err = stderr[mask][:, rows[:, 0], rows[:, 1]]
    if weighting not in ("component", "pointwise"):
        raise ValueError(f"unknown weighting {weighting!r}; choose 'component' or 'pointwise'")
    positive = err[err > 0]
    floor = np.median(positive) * 1e-3 if positive.size else 1.0
    if weighting == "pointwise":
        w = 1.0 / np.maximum(err, floor)
    else:
        per_component = np.array([np.median(err[:, k][err[:, k] > 0]) if np.any(err[:, k] > 0) else floor for k in range(err.shape[1])])
        w = np.broadcast_to(1.0 / np.maximum(per_component, floor), err.shape)
    q_x = np.asarray(qx)[mask]
    q_y = np.asarray(qy)[mask]
    terms = _quartic_terms(q_x, q_y)
    A = np.stack([q_y * q_y, q_x * q_x, -q_x * q_y], axis=-1)
    AA = (A[:, :, None] * A[:, None, :])[:, rows[:, 0], rows[:, 1]]

    # Start from the isotropic amplitude: C_xxxx + C_yyyy + 2 C_xxyy = |q|^4 / D = 1/c.
    trace = y[:, 0] + y[:, 1] + 2 * y[:, 3]
    amp = float(np.mean(trace))
    c0 = 1.0 / amp if amp > 0 else 1.0 / np.abs(y).max()
    if model == "scaled":
        # D_0 at the band points sets the scale: c0 makes the model's trace match the data's.
        d0 = terms @ base
        c0 = float(np.mean(((q_x**2 + q_y**2) ** 2 / d0))) / amp if amp > 0 else 1.0
    p0 = {"isotropic": [c0], "square": [c0, 2 * c0], "general": [c0, 0.0, 2 * c0, 0.0, c0], "scaled": [c0]}[model]
    n_quartic = len(p0)
    scale = np.array(p0, dtype=float)
    scale[scale == 0] = c0
    if noise:
        p0 = list(p0) + [0.0] * 6
        scale = np.concatenate([scale, np.full(6, np.median(np.abs(y)) or 1.0)])

    def predict(p):
        d = terms @ _coefficients(model, p[:n_quartic], base)
        d = np.where(d > 0, d, np.nan)
        out = AA / d[:, None]
        return out + p[n_quartic:] if noise else out

    def residuals(p_scaled):
        r = (predict(p_scaled * scale) - y) * w
        return np.where(np.isfinite(r), r, 1e6).ravel()

    sol = least_squares(residuals, np.array(p0) / scale, method="trf", x_scale="jac")
    p = sol.x * scale
    dof = int(y.size - p.size)
    chi2_fit = float(np.sum(sol.fun**2))
    try:
        cov = np.linalg.inv(sol.jac.T @ sol.jac) * (chi2_fit / dof if dof > 0 else 1.0)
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
    names = {"isotropic": ["c"], "square": ["a", "b"], "general": list(_MONOMIALS), "scaled": ["c"]}[model]
    if noise:
        names = names + [f"noise_{n}" for n in COMPONENTS]
    params = dict(zip(names, map(float, p)))
    errors = dict(zip(names, map(float, perr)))
    derived: dict[str, float] = {}
    derived_err: dict[str, float] = {}
    if model in ("isotropic", "scaled"):
        key = "gY" if model == "isotropic" else "g"
        derived[key] = 1.0 / params["c"]
        derived_err[key] = errors["c"] / params["c"] ** 2
    elif model == "square":
        a, b = params["a"], params["b"]
        derived["g_over_C_A"] = 1.0 / a
        derived_err["g_over_C_A"] = errors["a"] / a**2
        derived["C_B_over_C_A"] = b / a - 2.0
        grad = np.array([-b / a**2, 1.0 / a])
        derived_err["C_B_over_C_A"] = float(np.sqrt(grad @ cov[:2, :2] @ grad))
    return FitResult(
        model=model,
        params=params,
        stderr=errors,
        coefficients=_coefficients(model, p[:n_quartic], base),
        noise=p[n_quartic:] if noise else None,
        chi2=chi2,
        dof=dof,
        derived=derived,
        derived_stderr=derived_err,
        covariance=cov,
        success=bool(sol.success),
        message=str(sol.message),
    )


def theory_coefficients(tensor, g: float = 1.0) -> np.ndarray:
    """Quartic coefficients ``(d40, d31, d22, d13, d04)`` of ``D = A.S.A / g`` for a tensor."""
    S = tensor.compliance("voigt") / g
    return np.array([S[1, 1], -2 * S[1, 2], 2 * S[0, 1] + S[2, 2], -2 * S[0, 2], S[0, 0]])


def compare_profiles(measured: Mapping[str, np.ndarray], predicted: Mapping[str, np.ndarray]) -> dict[str, float]:
    """R^2 per component between two sets of profiles keyed by component name."""
    return {name: r_squared(measured[name], predicted[name]) for name in COMPONENTS}
