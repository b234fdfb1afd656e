r"""Model selection: which ensemble (frozen or thermal) the measured correlations belong to, in 2D and 3D.

Every applicable model of the dimension is fitted to the same band (first by the weighted
least squares of :mod:`stresscorr.fitting`, then by maximum likelihood from there) and the
models are ranked by ``AIC = chi2 + 2 k_eff`` (BIC is reported too), ``chi2 = -2 log L``
against the saturated model of a Gaussian field: per mode (one of each ``q, -q``) and stored
component, the Gamma (Whittle) likelihood of the n-sample mean for a diagonal component,

.. math::  \chi^2_{aa} = 2 n \sum_q \bigl[\hat C/C - \log(\hat C/C) - 1\bigr],

and a Gaussian with the model's own variance ``(C_aa C_bb + C_ab^2)/(2n)`` for the others.
Modes with a zero wavevector component are left out for every model (force-balanced models
predict exact zeros there). The components of one mode are correlated and the sum treats
them as independent (a composite likelihood), so the penalty is ``k_eff = tr(J H^-1)``
(:func:`effective_parameters`), and white noise is fitted as a covariance ``N = L L^T``.
Why this likelihood and not the measured errors or the full Wishart one, and what it costs,
measured on synthetic fields: ``docs/selection.md``, "The likelihood, and why". The selection
is to be read first as a choice of *family* (:attr:`ModelSelection.families`); frames of one
experiment are not independent samples, which the likelihood assumes.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any, Mapping, Sequence

import numpy as np
from scipy.optimize import minimize

from .fitting import FitResult, FitTarget, fit
from .reduction import one_of_each_pair
from .theory.models import MODELS, FitData, Model, NoiseModel, NotApplicable, build_model, families, family_label
from .theory.notation import notation
from .theory.predictions import Basis

__all__ = [
    "LIKELIHOOD",
    "ModePoints",
    "ModelSelection",
    "SelectionEntry",
    "candidate_names",
    "deviance",
    "effective_parameters",
    "fit_likelihood",
    "mode_points",
    "select_models",
]



@lru_cache(maxsize=None)
def _pairs(dim: int) -> tuple[np.ndarray, np.ndarray]:
    """The stored components' ``(row, column)`` and which are diagonal, of ``dim`` dimensions."""
    pairs = np.array(notation(dim).correlation_pairs)
    return pairs, pairs[:, 0] == pairs[:, 1]


@lru_cache(maxsize=None)
def _off_diagonal(dim: int) -> tuple[np.ndarray, np.ndarray]:
    """For each off-diagonal stored component ``ab``, the stored indices of ``aa`` and ``bb``."""
    pairs, diag = _pairs(dim)
    diag_index = {a: k for k, (a, b) in enumerate(pairs.tolist()) if a == b}
    return (np.array([diag_index[a] for a in pairs[~diag, 0]]), np.array([diag_index[b] for b in pairs[~diag, 1]]))


def likelihood_text(dim: int = 2) -> str:
    """How :attr:`ModelSelection.method` names the likelihood of ``dim``-dimensional data."""
    nt = notation(dim)
    diagonal = [f"C_{n}" for n, (a, b) in zip(nt.correlation_names, nt.correlation_pairs) if a == b]
    zeros = [f"q_{c} = 0" for c in "xyz"[:dim]]
    where = {2: "axes", 3: "planes"}[dim]  # where a wavevector component is zero
    return ("per-component Gaussian-field likelihood with the model's own variance: Gamma (Whittle) for "
            f"{', '.join(diagonal)}, Gaussian with variance (C_aa C_bb + C_ab^2)/2n for the others; each "
            f"q/-q pair once, the {where} {', '.join(zeros[:-1])} and {zeros[-1]} left out; chi2 = -2 log L against "
            "the saturated model")


#: How :attr:`ModelSelection.method` names the likelihood (2D).
LIKELIHOOD = likelihood_text(2)


@dataclass(frozen=True, eq=False)
class ModePoints:
    """The modes the likelihood uses: one of each ``q, -q`` pair of the band, no wavevector
    component zero (where force-balanced models predict exact zeros: ``q_x s_xx = 0`` on the
    ``q_x`` axis in 2D; a rank-one misfit ``C_xyxy = 0`` where ``n_x n_y = 0`` in 3D).

    ``values`` are the measured means there, shape ``(k, n_corr)`` in the stored order, from
    ``n`` samples.
    """

    basis: Basis
    values: np.ndarray
    n: int

    @property
    def n_points(self) -> int:
        return int(self.values.size)

    @property
    def n_components(self) -> int:
        return int(self.values.shape[1])


def mode_points(q: np.ndarray, values: np.ndarray, n: int) -> ModePoints:
    """:class:`ModePoints` of band modes ``q`` ``(k, d)`` with measured stored means ``values``
    ``(k, n_corr)``: the modes of each pair with the first non-zero component from the last
    positive and no component zero."""
    q = np.asarray(q, dtype=float)
    keep = one_of_each_pair(q) & np.all(q != 0, axis=-1)
    if keep.sum() < 2:
        raise ValueError(f"need at least 2 modes off the axes for the likelihood, got {int(keep.sum())}")
    return ModePoints(Basis.at(q[keep]), np.asarray(values)[keep], int(n))


def deviance(C: np.ndarray, points: ModePoints) -> float:
    """``-2 log L`` of predicted ``C`` (shape ``(k, n, n)``) against the saturated model.

    Infinite where the prediction is not a covariance the likelihood can take (NaN, or a
    diagonal entry <= 0).
    """
    pairs, diag = _pairs(points.basis.dim)
    c6 = C[:, pairs[:, 0], pairs[:, 1]]
    if not np.all(np.isfinite(c6)) or np.any(c6[:, diag] <= 0):
        return float("inf")
    with np.errstate(all="ignore"):  # a structural zero of the data is an infinite term, not a warning
        value = float(_terms(c6, points).sum())
    return value if np.isfinite(value) else float("inf")


def _terms(c6: np.ndarray, points: ModePoints) -> np.ndarray:
    n = points.n
    y = points.values
    _, diag = _pairs(points.basis.dim)
    ia, ib = _off_diagonal(points.basis.dim)
    tiny = np.finfo(float).tiny
    x = np.maximum(y[:, diag], tiny) / c6[:, diag]
    diag_terms = 2.0 * n * (x - np.log(x) - 1.0)
    ca = c6[:, ia]
    cb = c6[:, ib]
    ya = np.maximum(y[:, ia], tiny)
    yb = np.maximum(y[:, ib], tiny)
    V = 0.5 * (ca * cb + c6[:, ~diag] ** 2)
    Vsat = 0.5 * (ya * yb + y[:, ~diag] ** 2)
    off = n * (y[:, ~diag] - c6[:, ~diag]) ** 2 / V + np.log(V / Vsat)
    return np.concatenate([diag_terms, off], axis=1)


class _Coordinates:
    """The coordinates the likelihood fit works in: a model's parameters in units of their
    starting sizes, except white noise, written as ``N = L L^T`` (its Cholesky entries, six in 2D), so
    that every noise term the fit tries is a covariance (positive semi-definite).

    Without that, ``thermal + noise`` with ``N = -k_B T V`` is ``-C_frozen`` (thermal +
    frozen = ``k_B T V``), and a negative noise term would let one family imitate the other.
    """

    def __init__(self, model: Model, points: ModePoints, start: np.ndarray):
        self.model = model
        self.noise = np.zeros(model.n_params, dtype=bool)
        self.n = model.n_components
        self.block = notation(model.dim).n_correlations
        self.pairs = notation(model.dim).correlation_pairs
        self.tril = np.tril_indices(self.n)  # row by row: l11, l21, l22, l31, ...
        offset = 0
        for part, p in model.split(np.zeros(model.n_params)):
            if isinstance(part, NoiseModel):
                self.noise[offset:offset + self.block] = True
            offset += p.size
        _, sizes = model.guess(FitData(points.basis, points.values))
        self.scale = np.where(np.abs(start) > 0, np.abs(start), np.abs(sizes))
        # Noise in units of the typical measured value (its guess size).
        self.noise_scale = float(np.median(np.abs(sizes[self.noise]))) if self.noise.any() else 1.0
        lower, upper = model.bounds
        self.lower = np.where(self.noise, -np.inf, lower / self.scale)
        self.upper = np.where(self.noise, np.inf, upper / self.scale)

    def params(self, z: np.ndarray) -> np.ndarray:
        p = z * self.scale
        if self.noise.any():
            idx = np.flatnonzero(self.noise).reshape(-1, self.block)
            for block in idx:
                L = np.zeros((self.n, self.n))
                L[self.tril] = z[block]
                L = L * np.sqrt(self.noise_scale)
                N = L @ L.T
                p[block] = [N[a, b] for a, b in self.pairs]
        return p

    def coordinates(self, p: np.ndarray) -> np.ndarray:
        z = np.asarray(p, dtype=float) / self.scale
        if self.noise.any():
            for block in np.flatnonzero(self.noise).reshape(-1, self.block):
                n = p[block] / self.noise_scale
                N = np.empty((self.n, self.n))
                for value, (a, b) in zip(n, self.pairs):
                    N[a, b] = N[b, a] = value
                w, v = np.linalg.eigh(N)
                N = (v * np.maximum(w, 1e-6 * max(1.0, w.max()))) @ v.T  # nearest covariance
                L = np.linalg.cholesky(N)
                z[block] = L[self.tril]
        return np.clip(z, self.lower, self.upper)

    def at_bound(self, z: np.ndarray) -> np.ndarray:
        return (z <= self.lower + 1e-9) | (z >= self.upper - 1e-9)


def fit_likelihood(model: Model, points: ModePoints, start: np.ndarray) -> tuple[np.ndarray, float, bool]:
    """Maximum-likelihood parameters from ``start`` (a least-squares fit): ``(params, chi2, success)``."""
    start = np.asarray(start, dtype=float)
    if model.n_params == 0:
        return start, deviance(model.predict(start, points.basis), points), True
    coords = _Coordinates(model, points, start)
    z = coords.coordinates(start)
    first = deviance(model.predict(coords.params(z), points.basis), points)
    if not np.isfinite(first):
        # The least-squares fit predicts an impossible covariance somewhere: start from the
        # model's own guess instead.
        guess, _ = model.guess(FitData(points.basis, points.values))
        z = coords.coordinates(np.clip(guess, *model.bounds))
        first = deviance(model.predict(coords.params(z), points.basis), points)
    penalty = (abs(first) if np.isfinite(first) else 1e12) * 1e3 + 1e12

    def objective(x):
        value = deviance(model.predict(coords.params(x), points.basis), points)
        return value if np.isfinite(value) else penalty

    best = objective(z)
    bounds = list(zip(np.where(np.isfinite(coords.lower), coords.lower, None),
                      np.where(np.isfinite(coords.upper), coords.upper, None)))
    for _ in range(4):  # restarts: L-BFGS-B stops early on the steep walls of a bad start
        sol = minimize(objective, z, method="L-BFGS-B", bounds=bounds, options={"maxiter": 3000, "ftol": 1e-14, "gtol": 1e-10})
        if not sol.fun < best - 1e-10 * max(1.0, abs(best)):
            break
        z, best = sol.x, float(sol.fun)
    return coords.params(z), best, bool(np.isfinite(best) and best < penalty)


# Components per mode (6 in 2D, 21 in 3D) are the most that one number of information can be
# counted in the composite likelihood (all six 2D components of a frozen mode are multiples of
# |psi(q)|^2): effective_parameters keeps its estimate below that many times m.


def effective_parameters(model: Model, points: ModePoints, params: np.ndarray) -> float:
    r"""``tr(J H^-1)``: the number of parameters a composite likelihood's AIC charges.

    ``H`` is the Hessian of ``-log L`` at the fit and ``J = sum_q g_q g_q^T`` the scatter of
    the per-mode scores ``g_q`` (modes are independent; the components of one mode are not).
    For an exact likelihood of a right model ``J = H`` and this is ``k``; here it also
    counts the correlations between the components that the composite likelihood ignores
    (Takeuchi; Varin & Vidoni, Biometrika 92, 519, 2005). Numerical derivatives in the
    fit's coordinates (:class:`_Coordinates`); parameters at a bound are not counted, and
    directions the data do not determine (a frozen amplitude run off to zero) add nothing to
    the trace. The value is kept between ``m`` and ``c m`` (``m`` the parameters not at a
    bound, ``c`` the components per mode: 6 in 2D, 21 in 3D): below ``m`` a model would pay less
    than the plain AIC for parameters the data do not need, and an estimate above ``c m`` (every
    component counting the same number) is a badly wrong model's score scatter, not what its
    AIC should charge.
    """
    k = model.n_params
    if k == 0:
        return 0.0
    params = np.asarray(params, dtype=float)
    coords = _Coordinates(model, points, params)
    z0 = coords.coordinates(params)
    free = np.flatnonzero(~coords.at_bound(z0))
    if free.size == 0:
        return 0.0
    h = 1e-4 * np.maximum(1.0, np.abs(z0))

    pairs, diag = _pairs(points.basis.dim)

    def per_mode(z):
        C = model.predict(coords.params(z), points.basis)
        c6 = C[:, pairs[:, 0], pairs[:, 1]]
        if not np.all(np.isfinite(c6)) or np.any(c6[:, diag] <= 0):
            return None
        with np.errstate(all="ignore"):
            d = _terms(c6, points).sum(axis=1)
        return d if np.all(np.isfinite(d)) else None

    def shifted(steps):
        z = z0.copy()
        for j, a in steps:
            z[j] += a * h[j]
        return per_mode(z)

    m = free.size
    grads = np.empty((points.values.shape[0], m))
    hess = np.empty((m, m))
    centre = per_mode(z0)
    if centre is None:
        return float(m)
    for a, j in enumerate(free):
        up, down = shifted([(j, 1)]), shifted([(j, -1)])
        if up is None and down is None:
            return float(m)
        if up is None or down is None:  # one-sided at the edge of what the model predicts
            grads[:, a] = (up - centre) / h[j] if up is not None else (centre - down) / h[j]
        else:
            grads[:, a] = (up - down) / (2 * h[j])
    for a, j in enumerate(free):
        for b, i in enumerate(free[: a + 1]):
            vals = [shifted([(i, s1), (j, s2)]) for s1, s2 in ((1, 1), (1, -1), (-1, 1), (-1, -1))]
            if any(v is None for v in vals):
                return float(m)
            hess[a, b] = hess[b, a] = (vals[0].sum() - vals[1].sum() - vals[2].sum() + vals[3].sum()) / (4 * h[i] * h[j])
    # In deviance units (d = -2 log L): J = G^T G / 4, H = hess / 2, so tr(J H^-1) = tr(hess^-1 G^T G) / 2.
    w, v = np.linalg.eigh(0.5 * (hess + hess.T))
    keep = w > 1e-8 * max(w.max(), 0.0)
    if not keep.any():
        return float(m)
    inv = (v[:, keep] / w[keep]) @ v[:, keep].T
    value = 0.5 * float(np.trace(inv @ (grads.T @ grads)))
    if not np.isfinite(value):
        return float(m)
    return float(np.clip(value, m, points.n_components * m))


@dataclass(frozen=True)
class SelectionEntry:
    """One model of the selection: its least-squares and likelihood fits and criteria."""

    model: Model
    params: dict[str, float]
    chi2: float
    n_points: int
    effective_params: float
    aic: float
    bic: float
    thermal_share: float | None
    success: bool
    least_squares: FitResult = field(repr=False, compare=False)

    @property
    def name(self) -> str:
        return self.model.name

    @property
    def n_params(self) -> int:
        return self.model.n_params

    @property
    def family(self) -> str:
        return family_label(self.model)

    def to_dict(self, best_aic: float) -> dict[str, Any]:
        return {
            "model": self.name,
            "family": self.family,
            "n_params": self.n_params,
            "effective_n_params": self.effective_params,
            "chi2": self.chi2,
            "chi2_per_point": self.chi2 / self.n_points,
            "aic": self.aic,
            "delta_aic": self.aic - best_aic,
            "bic": self.bic,
            "thermal_share": self.thermal_share,
        }


@dataclass(frozen=True)
class ModelSelection:
    """Every applicable model, best (lowest AIC) first, and what was left out and why."""

    entries: tuple[SelectionEntry, ...]
    not_applicable: dict[str, str]
    n_points: int
    n_samples: int
    method: str = LIKELIHOOD
    n_components: int = 6

    @property
    def best(self) -> SelectionEntry:
        return self.entries[0]

    @property
    def families(self) -> dict[str, dict[str, Any]]:
        """The best model of each family (``frozen``, ``thermal``, ``frozen+thermal``) and its ΔAIC."""
        out: dict[str, dict[str, Any]] = {}
        for e in self.entries:
            if e.family != "none" and e.family not in out:
                out[e.family] = {"model": e.name, "delta_aic": e.aic - self.best.aic}
        return out

    def entry(self, name: str) -> SelectionEntry:
        for e in self.entries:
            if e.name == name:
                return e
        raise KeyError(name)

    def to_list(self) -> list[dict[str, Any]]:
        return [e.to_dict(self.best.aic) for e in self.entries]

    def to_dict(self) -> dict[str, Any]:
        """``summary.json``'s ``model_selection`` keys."""
        best = self.best
        return {
            "model_selection": self.to_list(),
            "best_model": best.name,
            "best_family": best.family,
            "model_families": self.families,
            "model_selection_method": (
                f"{self.method}; {self.n_points} points ({self.n_points // self.n_components} modes) from {self.n_samples} "
                f"samples, treated as independent; AIC = chi2 + 2 effective_n_params (tr J H^-1, between n_params and "
                f"{self.n_components} n_params)"
            ),
            "model_selection_not_applicable": dict(self.not_applicable),
            "best_model_chi2_per_point": best.chi2 / best.n_points,
        }


def _frozen_models(dim: int) -> list[str]:
    """The frozen (force-balanced) models of ``dim`` dimensions, in registry order (2D: isotropic,
    square, general, scaled; 3D: the stress-only and misfit models). ``scaled`` needs a tensor."""
    return [n for n, cls in MODELS.items() if cls.family == "frozen" and dim in cls.dims]


#: Thermal models; both need a tensor, ``thermal`` also ``k_B T``.
THERMAL_MODELS = ("thermal", "thermal_free")


def candidate_names(dim: int = 2) -> list[str]:
    """The models of the selection: each frozen model alone, + thermal, each with or without
    white noise; the thermal ones alone and + noise; noise alone (the unbalanced baseline)."""
    names = []
    for f in _frozen_models(dim):
        names += [f, f + "+noise", f + "+thermal", f + "+thermal+noise"]
    for t in THERMAL_MODELS:
        names += [t, t + "+noise"]
    names.append("noise")
    return names


def _thermal_share(model: Model, params: np.ndarray, basis: Basis) -> float | None:
    fams = families(model)
    if fams != ("frozen", "thermal"):
        return None
    total = 0.0
    thermal = 0.0
    n = model.n_components
    for part, p in model.split(params):
        C = part.predict(p, basis)
        trace = float(np.nansum(np.sum([C[..., a, a] for a in range(n)], axis=0)))
        total += trace
        if getattr(part, "family", None) == "thermal":
            thermal += trace
    return thermal / total if total > 0 else None


def select_models(
    target: FitTarget,
    points: ModePoints,
    *,
    context: Mapping[str, Any] | None = None,
    names: Sequence[str] | None = None,
) -> ModelSelection:
    """Fit every applicable model of ``names`` (default :func:`candidate_names` of the dimension)
    and rank them by AIC.

    ``target`` is the headline fit's (the least-squares step uses the same points and weights),
    ``points`` the modes of the likelihood (:func:`mode_points`); ``context`` holds ``tensor`` and
    ``kT`` for the models that need them. A model that cannot be built
    (:class:`~stresscorr.theory.models.NotApplicable`) is left out, with the reason in
    :attr:`ModelSelection.not_applicable`.
    """
    dim = target.dim
    entries = []
    skipped: dict[str, str] = {}
    for name in names or candidate_names(dim):
        try:
            model = build_model(name, context, dim=dim)
        except NotApplicable as exc:
            skipped[name] = str(exc)
            continue
        ls = fit(model, target)
        params, chi2, ok = fit_likelihood(model, points, ls.values)
        k = effective_parameters(model, points, params)
        entries.append(SelectionEntry(
            model=model,
            params=dict(zip(model.param_names, map(float, params))),
            chi2=chi2,
            n_points=points.n_points,
            effective_params=k,
            aic=chi2 + 2 * k,
            bic=chi2 + k * np.log(points.n_points),
            thermal_share=_thermal_share(model, params, points.basis),
            success=ok,
            least_squares=ls,
        ))
    if not entries:
        raise ValueError("no model of the selection is applicable: " + "; ".join(skipped.values()))
    entries.sort(key=lambda e: (e.aic, e.n_params))
    return ModelSelection(tuple(entries), skipped, points.n_points, int(points.n), likelihood_text(dim),
                          n_components=points.n_components)
