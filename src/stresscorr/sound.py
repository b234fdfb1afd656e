r"""Sound from the stress: branch channels of ``C(q, t)``, their fits, and the zero-parameter comparison.

The branch channels, the fit and the continuum's reach are derived in :mod:`stresscorr.dynamics`
(module docstring); the harmonic prediction in :mod:`stresscorr.theory.dynamics`. This module
turns a measured :class:`~stresscorr.dynamics.TimeCorrelations` into the numbers of
``summary.json``: ``sound_speeds_measured`` and ``sound_speeds_predicted`` (``longitudinal``,
``transverse`` and their standard errors; 3D: ``transverse`` is the mean of the two transverse
branches), ``dispersion`` (per |q| shell), ``theory_time_r2`` per component and
``theory_time_r2_mean`` (the measured ``C(q, t)`` against the prediction with nothing fitted, over
the modes with ``|q| a <= SOUND_QA_MAX`` and each mode's first ``FIT_PERIODS`` periods of its
slowest branch), and ``window_average``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .dynamics import FIT_PERIODS, SOUND_QA_MAX, TimeCorrelations, half_space
from .resampling import jackknife_error
from .theory.dynamics import acoustic_branches, thermal_time_correlations
from .theory.ensembles import gradient_operator
from .theory.notation import notation

__all__ = ["SHELL_WIDTH", "SoundComparison", "branch_channels", "compare_in_time"]

#: Width in ``|q| a`` of the dispersion's shells (the E/B split's).
SHELL_WIDTH = 0.25
#: The most residual evaluations of one channel's fit (a clean channel converges in 10-40).
MAX_FIT_EVALUATIONS = 200


def _contraction(M: np.ndarray, dim: int) -> np.ndarray:
    """Plain-Voigt weights ``w`` with ``w . s = sigma : M`` for symmetric ``M`` ``(..., d, d)``."""
    nt = notation(dim)
    return np.stack([M[..., i, j] * (1.0 if i == j else 2.0) for i, j in nt.pairs], axis=-1)


def branch_channels(q: np.ndarray, tensor=None) -> tuple[np.ndarray, np.ndarray]:
    """``(W, longitudinal)``: per mode the dual stress weights ``W`` ``(m, d, n)`` of the ``d`` branches
    (row ``s``: ``w_s . V B e_r = delta_sr``; branch order ascending in frequency with a tensor,
    else ``(T..., L)``) and the index of the quasi-longitudinal branch.

    Without a tensor, the geometric channels of an isotropic solid: ``sigma_LT`` (one per
    transverse direction) and ``sigma_LL``; they separate the branches of every isotropic tensor.
    """
    q = np.asarray(q, dtype=float)
    m, d = q.shape
    qhat = q / np.linalg.norm(q, axis=-1, keepdims=True)
    if tensor is None:
        # transverse directions: an orthonormal basis of the plane perpendicular to qhat
        basis = np.linalg.svd(np.eye(d)[None] - qhat[:, :, None] * qhat[:, None, :])[0][:, :, : d - 1]
        W = np.empty((m, d, notation(d).n_components))
        for s in range(d - 1):
            t = basis[:, :, s]
            W[:, s] = _contraction(0.5 * (qhat[:, :, None] * t[:, None, :] + t[:, :, None] * qhat[:, None, :]), d)
        W[:, d - 1] = _contraction(qhat[:, :, None] * qhat[:, None, :], d)
        return W, np.full(m, d - 1)
    _, e = acoustic_branches(tensor, qhat, density=1.0)
    patterns = np.einsum("ij,mjk,mkl->mil", tensor.voigt, gradient_operator(qhat), e)  # (m, n, d)
    W = np.linalg.pinv(patterns)  # (m, d, n)
    longitudinal = np.argmax(np.abs(np.einsum("mi,mis->ms", qhat, e)), axis=-1)
    return W, longitudinal


def _channel(values: np.ndarray, W: np.ndarray, dim: int) -> np.ndarray:
    """``w_s^T C w_s`` of stored correlations ``(..., m, n_corr)``: ``(..., m, d)``."""
    nt = notation(dim)
    out = 0.0
    for c, (a, b) in enumerate(nt.correlation_pairs):
        factor = 1.0 if a == b else 2.0
        out = out + factor * values[..., c, None] * W[:, :, a] * W[:, :, b]
    return out


def _guess_omega(t: np.ndarray, y: np.ndarray) -> float:
    """The frequency of the largest peak of a channel's spectrum (zero-padded cosine transform)."""
    size = 16 * t.size
    spec = np.abs(np.fft.rfft(y - y.mean(), size))
    freq = 2 * np.pi * np.fft.rfftfreq(size, d=t[1] - t[0])
    k = int(np.argmax(spec[1:])) + 1
    return float(freq[k])


def _fit_channel(t: np.ndarray, y: np.ndarray, omega0: float, max_nfev: int | None = None) -> np.ndarray:
    """``(A, omega, Gamma, c0)`` of ``A K(omega, Gamma; t) + c0`` fitted to ``y(t)`` (least squares)."""
    from scipy.optimize import least_squares

    scale = float(np.max(np.abs(y))) or 1.0
    target = y / scale

    def residual(p):
        # oscillator_response for one (omega, gamma): the same formula without its broadcasting
        w1 = np.sqrt(complex(p[1] ** 2 - p[2] ** 2 / 4))
        k = np.exp(-p[2] * t / 2) * (np.cos(w1 * t) + p[2] / 2 * t * np.sinc(w1 * t / np.pi))
        return p[0] * k.real + p[3] - target

    p0 = np.array([y[0] / scale if y[0] > 0 else 1.0, omega0, 0.1 * omega0, 0.0])
    lower = [0.0, 0.2 * omega0, 0.0, -np.inf]
    upper = [np.inf, 5.0 * omega0, 10.0 * omega0, np.inf]
    # a channel without signal (noise only) would otherwise wander for thousands of evaluations
    sol = least_squares(residual, np.clip(p0, np.add(lower, 1e-12), upper), bounds=(lower, upper), x_scale="jac",
                        max_nfev=max_nfev or MAX_FIT_EVALUATIONS)
    p = sol.x.copy()
    p[0] *= scale
    p[3] *= scale
    return p


@dataclass
class SoundComparison:
    """What :func:`compare_in_time` finds (the ``summary.json`` numbers in :meth:`to_summary`)."""

    qa: np.ndarray
    omega_measured: np.ndarray  # (m, d): fitted per mode and branch (NaN where not fitted)
    omega_stderr: np.ndarray
    omega_predicted: np.ndarray | None  # (m, d)
    longitudinal: np.ndarray  # (m,)
    damping_measured: np.ndarray
    speeds: dict[str, Any]
    predicted_speeds: dict[str, Any] | None
    dispersion: list[dict[str, Any]]
    r2: dict[str, float] = field(default_factory=dict)
    r2_stderr: dict[str, float] = field(default_factory=dict)
    window_average: list[dict[str, Any]] = field(default_factory=list)
    fit_times: np.ndarray | None = None  # (m,) the fit window per mode
    inputs: dict[str, Any] = field(default_factory=dict)
    lags: np.ndarray | None = None
    #: The branch channels ``w_s^T C(q, t) w_s`` ``(n_lags, m, d)``: measured, its jackknife error, predicted.
    channels: np.ndarray | None = None
    channels_stderr: np.ndarray | None = None
    channels_predicted: np.ndarray | None = None

    def to_summary(self) -> dict[str, Any]:
        out: dict[str, Any] = {"sound_speeds_measured": self.speeds, "dispersion": self.dispersion,
                               "window_average": self.window_average,
                               "time_correlations": {**self.inputs, "sound_qa_max": SOUND_QA_MAX,
                                                     "fit_periods": FIT_PERIODS}}
        if self.predicted_speeds is not None:
            out["sound_speeds_predicted"] = self.predicted_speeds
        if self.r2:
            out["theory_time_r2"] = self.r2
            out["theory_time_r2_mean"] = float(np.mean(list(self.r2.values())))
            out["theory_time_r2_stderr"] = self.r2_stderr
        return out


def _speed_summary(speed: np.ndarray, jack: np.ndarray | None, longitudinal: np.ndarray, select: np.ndarray) -> dict:
    """Mean speeds over the selected modes: longitudinal and the mean of the transverse branches."""
    d = speed.shape[-1]
    is_l = np.arange(d)[None, :] == longitudinal[:, None]

    def reduce(v):
        v = v[select]
        lm = is_l[select]
        return float(np.nanmean(v[lm])), float(np.nanmean(v[~lm]))

    lon, tra = reduce(speed)
    out = {"longitudinal": lon, "transverse": tra}
    if jack is not None:
        js = np.array([reduce(j) for j in jack])
        err = jackknife_error(js)
        out.update(longitudinal_stderr=float(err[0]), transverse_stderr=float(err[1]))
    else:
        out.update(longitudinal_stderr=0.0, transverse_stderr=0.0)
    out["n_modes"] = int(np.count_nonzero(select))
    return out


def compare_in_time(tc: TimeCorrelations, *, tensor=None, kT: float | None = None, density: float | None = None,
                    damping: float = 0.0, frozen: np.ndarray | None = None,
                    inputs: dict[str, Any] | None = None) -> SoundComparison:
    """Sound speeds, dispersion, the time R^2 against the harmonic prediction and the window averages.

    With a ``tensor`` and ``density`` the prediction's frequencies set the fit windows and the
    channels; with ``kT`` too, the zero-parameter ``C(q, t)`` (plus ``frozen``, stored correlations
    ``(m, n_corr)`` that do not move, if given) is scored. Without them only the measured numbers.
    """
    d = tc.dim
    nt = notation(d)
    q = tc.q
    qa = tc.qa
    t = tc.lags
    mean = tc.mean
    jack = tc.jackknife()
    W, longitudinal = branch_channels(q, tensor)
    predicted = tensor is not None and density is not None
    omega_pred = None
    if predicted:
        omega_pred, _ = acoustic_branches(tensor, q, density=density)
        # the channel order of branch_channels with a tensor is the ascending order of omega_pred
    ch = _channel(mean, W, d)  # (n_lags, m, d)
    ch_jack = _channel(jack, W, d)  # (nb, n_lags, m, d)
    m = q.shape[0]
    omega = np.full((m, d), np.nan)
    gamma = np.full((m, d), np.nan)
    omega_jack = np.full((tc.n_blocks, m, d), np.nan)
    fit_times = np.zeros(m)
    for j in range(m):
        for s in range(d):
            y = ch[:, j, s]
            w0 = omega_pred[j, s] if predicted else _guess_omega(t, y)
            if not np.isfinite(w0) or w0 <= 0:
                continue
            slowest = np.min(omega_pred[j]) if predicted else w0
            window = t <= FIT_PERIODS * 2 * np.pi / slowest
            if np.count_nonzero(window) < 8:
                window = np.arange(t.size) < min(t.size, 8)
            fit_times[j] = t[window][-1]
            p = _fit_channel(t[window], y[window], w0)
            omega[j, s], gamma[j, s] = p[1], p[2]
            for b in range(tc.n_blocks):
                # from the full fit's frequency: a leave-one-block-out channel is close to the full one
                omega_jack[b, j, s] = _fit_channel(t[window], ch_jack[b, window, j, s], p[1], MAX_FIT_EVALUATIONS // 4)[1]
    norm = np.linalg.norm(q, axis=-1)[:, None]
    speed = omega / norm
    sound = qa <= SOUND_QA_MAX
    if not np.any(sound):
        sound = qa <= np.min(qa)  # the lowest modes the grid has
    speeds = _speed_summary(speed, omega_jack / norm[None], longitudinal, sound)
    speeds["qa_max"] = float(np.max(qa[sound]))
    pred_speeds = None
    if predicted:
        pred_speeds = _speed_summary(omega_pred / norm, None, longitudinal, sound)
        pred_speeds["qa_max"] = speeds["qa_max"]
    # dispersion per shell
    edges = np.arange(0.0, np.max(qa) + SHELL_WIDTH, SHELL_WIDTH)
    dispersion = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        sel = (qa > lo) & (qa <= hi)
        if not np.any(sel):
            continue
        row = {"qa_low": float(lo), "qa_high": float(hi), **_speed_summary(speed, omega_jack / norm[None], longitudinal, sel)}
        if predicted:
            p = _speed_summary(omega_pred / norm, None, longitudinal, sel)
            row.update(predicted_longitudinal=p["longitudinal"], predicted_transverse=p["transverse"])
        dispersion.append(row)
    # the zero-parameter C(q, t)
    r2, r2_err = {}, {}
    if predicted and kT is not None:
        pred = thermal_time_correlations(tensor, q, t, kT=kT, density=density, damping=damping)  # (m, nt, n, n)
        ia, ib = np.array(nt.correlation_pairs).T
        pred = np.moveaxis(pred[..., ia, ib], 1, 0)  # (n_lags, m, n_corr)
        if frozen is not None:
            pred = pred + frozen[None]
        mask = (t[:, None] <= fit_times[None, :]) & sound[None, :]

        def scores(values):
            out = []
            for c in range(len(nt.correlation_names)):
                y, f = values[..., c][mask], pred[..., c][mask]
                ss = np.sum((y - y.mean()) ** 2)
                out.append(1.0 - np.sum((y - f) ** 2) / ss if ss > 0 else np.nan)
            return np.array(out)

        full = scores(mean)
        err = jackknife_error(np.array([scores(j) for j in jack]))
        r2 = {n: float(v) for n, v in zip(nt.correlation_names, full)}
        r2_err = {n: float(v) for n, v in zip(nt.correlation_names, err)}
    # window averages: the share of the band's trace left after averaging over tau
    trace_idx = [c for c, (a, b) in enumerate(nt.correlation_pairs) if a == b]
    windows = []
    n = 1
    while n <= t.size:
        def share(values, n=n):
            return float(np.sum(tc.window_average(n, values)[:, trace_idx]) / np.sum(values[0][:, trace_idx]))

        row = {"tau": float(n * tc.dt), "n_frames": n, "share": share(mean),
               "share_stderr": float(jackknife_error(np.array([share(j) for j in jack])))}
        if predicted and kT is not None:
            row["predicted_share"] = share(pred)
        windows.append(row)
        n *= 2
    return SoundComparison(qa=qa, omega_measured=omega, omega_stderr=jackknife_error(omega_jack),
                           omega_predicted=omega_pred, longitudinal=longitudinal, damping_measured=gamma,
                           speeds=speeds, predicted_speeds=pred_speeds, dispersion=dispersion, r2=r2,
                           r2_stderr=r2_err, window_average=windows, fit_times=fit_times, inputs=dict(inputs or {}),
                           lags=t, channels=ch, channels_stderr=jackknife_error(ch_jack),
                           channels_predicted=None if not (predicted and kT is not None) else _channel(pred, W, d))
