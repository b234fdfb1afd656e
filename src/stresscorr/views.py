r"""Views that decide between ensembles: the amplitude per ``|q|`` shell, and ``C_ijkl(r)``.

Amplitude per shell
-------------------
Both ensembles predict correlations homogeneous of degree 0 in ``q``: the amplitude of an
elastic solid's ``C(q)`` is the same at every ``|q|``. A *screened* solid (stresses that
relax beyond a length ``xi``) falls off below a crossover ``q_c ~ 1/xi``; a lattice's
dispersion lowers a thermal amplitude at large ``q a``. :func:`amplitude_shells` fits one
scale factor of a fixed prediction (shape and band amplitude from the band fit) in each
shell ``lo < |q| a <= hi``: 1 means the band's amplitude. Each mode ``q`` (one of each
``q, -q`` pair) gives its own estimate ``r_q = sum_c w_c^2 f_c y_c / sum_c w_c^2 f_c^2``
(components ``c`` weighted as in the fit); the shell's is their weighted mean and its
error the scatter of the ``r_q`` (modes are independent, the components of one mode are
not, which this accounts for without a model of their correlations). The crossover is
the ``q_c`` of ``A(q) = A_inf q^2 / (q^2 + q_c^2)`` fitted to the shells, reported when it is
more than two standard errors above zero and inside the shells' range.

Real space
----------
``C_ab(r) = (1/A) sum_q F(q) C_ab(q) exp(i q.r)``, on the grid of ``r`` dual to the ``q``
grid (spacing ``L / M``), from the measured and from the predicted maps alike (the
prediction evaluated on every mode of the grid), both smoothed by the same Gaussian
``F = exp(-(|q| a)^2 / 2 s^2)`` with ``s`` the top of the band: without it the statistical
noise of every mode up to the grid's edge, and the lattice scale, swamp ``C(r)`` beyond a
few spacings. The filter is smooth and isotropic, so it keeps what the pinch point at
``q = 0`` makes at large ``r``: a ``C(q)`` homogeneous of degree 0 gives ``C(r) ~ r^-2``
with an angular pattern. :func:`real_space` reports the decay exponent of the angular rms
``|C(r)|`` (all six components, ``3 a <= r <= L/4``) and the R^2 of the measured against the
predicted pattern there. For an isotropic solid
``C_thermal = k_B T V - C_frozen(k_B T)``: at ``r != 0`` the two ensembles' patterns are
mirror images (opposite signs).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .analysis import to_stored
from .fitting import r_squared
from .reduction import one_of_each_pair, wavenumber
from .theory.notation import notation

__all__ = ["AmplitudeShells", "RealSpace", "amplitude_shells", "real_space"]


@dataclass(frozen=True)
class AmplitudeShells:
    """Fitted amplitude (relative to the band's) in shells of ``|q| a``."""

    model: str
    low: np.ndarray
    high: np.ndarray
    amplitude: np.ndarray
    stderr: np.ndarray
    n_modes: np.ndarray
    crossover: float | None
    crossover_stderr: float | None

    @property
    def centres(self) -> np.ndarray:
        return 0.5 * (self.low + self.high)

    def to_dict(self) -> dict[str, Any]:
        return {
            "model": self.model,
            "shells": [
                {"qa_low": float(lo), "qa_high": float(hi), "amplitude": float(a), "stderr": float(e), "n_modes": int(n)}
                for lo, hi, a, e, n in zip(self.low, self.high, self.amplitude, self.stderr, self.n_modes)
            ],
            "crossover_qa": self.crossover,
            "crossover_qa_stderr": self.crossover_stderr,
        }


def amplitude_shells(
    q: np.ndarray,
    spacing: float,
    mean: np.ndarray,
    predicted: np.ndarray,
    weights: np.ndarray,
    *,
    model: str,
    width: float = 0.25,
    qa_max: float = 3.0,
    min_modes: int = 4,
    tol: float = 0.0,
) -> AmplitudeShells:
    """Scale factor of ``predicted`` against ``mean`` (both ``(M,) * d + (n, n)`` on the grid ``q``)
    per ``|q| a`` shell.

    ``weights`` are the component weights of the fit (one per stored component). Shells run
    from 0 in steps of ``width`` up to ``qa_max`` or the largest ``|q| a`` the grid holds in
    every direction; shells with fewer than ``min_modes`` modes are left out. ``tol``: how far
    from 0 a wavevector component counts as zero when one of each pair ``q, -q`` is taken.
    """
    q = np.asarray(q, dtype=float)
    qa = wavenumber(q) * spacing
    reach = min(float(np.max(np.abs(q[..., k]))) for k in range(q.shape[-1])) * spacing
    top = min(qa_max, reach)
    edges = np.arange(0.0, top + 1e-9, width)
    half = one_of_each_pair(q, tol)
    y = to_stored(mean)
    f = to_stored(predicted)
    w2 = np.asarray(weights, dtype=float) ** 2
    num = np.sum(w2 * f * y, axis=-1)
    den = np.sum(w2 * f * f, axis=-1)
    low, high, amp, err, count = [], [], [], [], []
    for lo, hi in zip(edges[:-1], edges[1:]):
        m = half & (qa > lo) & (qa <= hi) & (den > 0)
        n = int(m.sum())
        if n < min_modes:
            continue
        W = den[m]
        r = num[m] / W
        A = float(np.sum(W * r) / np.sum(W))
        e = float(np.sqrt(np.sum(W**2 * (r - A) ** 2) * n / (n - 1)) / np.sum(W))
        low.append(lo)
        high.append(hi)
        amp.append(A)
        err.append(e)
        count.append(n)
    low_a, high_a, amp_a, err_a = (np.array(v, dtype=float) for v in (low, high, amp, err))
    qc, qc_err = _crossover(0.5 * (low_a + high_a), amp_a, err_a)
    return AmplitudeShells(model, low_a, high_a, amp_a, err_a, np.array(count, dtype=int), qc, qc_err)


def _crossover(q: np.ndarray, amp: np.ndarray, err: np.ndarray) -> tuple[float | None, float | None]:
    """``q_c`` of ``A_inf q^2 / (q^2 + q_c^2)`` when it is significant and inside the shells."""
    import warnings

    from scipy.optimize import OptimizeWarning, curve_fit

    ok = np.isfinite(amp) & np.isfinite(err) & (err > 0)
    if ok.sum() < 3:
        return None, None
    q, amp, err = q[ok], amp[ok], err[ok]

    def screened(x, a_inf, qc2):
        return a_inf * x**2 / (x**2 + qc2)

    try:
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            # An undetermined covariance (no fall-off at all) is an infinite error: no crossover.
            warnings.simplefilter("ignore", OptimizeWarning)
            popt, pcov = curve_fit(screened, q, amp, p0=[float(np.max(amp)), float(q[0] ** 2)], sigma=err,
                                   absolute_sigma=False, bounds=([0, 0], [np.inf, np.inf]), maxfev=10000)
    except (RuntimeError, ValueError):
        return None, None
    qc2, qc2_err = float(popt[1]), float(np.sqrt(pcov[1, 1])) if np.isfinite(pcov[1, 1]) else float("inf")
    if qc2 <= 0:
        return None, None
    qc = float(np.sqrt(qc2))
    qc_err = qc2_err / (2 * qc)
    if not (np.isfinite(qc_err) and qc > 2 * qc_err and q[0] <= qc <= q[-1]):
        return None, None
    return qc, qc_err


@dataclass(frozen=True)
class RealSpace:
    """``C_ab(r)`` of measured and predicted maps on the ``r`` grid (``x``, ``y`` in units of ``a``)."""

    x: np.ndarray
    y: np.ndarray
    maps: dict[str, dict[str, np.ndarray]]
    r: np.ndarray
    rms: dict[str, np.ndarray]
    exponent: dict[str, float]
    r_range: tuple[float, float]
    pattern_r2: dict[str, dict[str, float]]
    smoothing: float = 1.0

    def to_dict(self) -> dict[str, Any]:
        return {
            "smoothing_qa": self.smoothing,
            "decay_exponent": dict(self.exponent),
            "r_range_a": list(self.r_range),
            "pattern_r2": {k: dict(v) for k, v in self.pattern_r2.items()},
        }


def _to_real(full_map: np.ndarray, box: tuple[float, ...], filt: np.ndarray) -> np.ndarray:
    """``(1/V) sum_q F C(q) e^{i q.r}`` for maps on the estimator's centred grid -> ``(M,) * d + (n_corr,)``, centred."""
    stored = to_stored(full_map) * filt[..., None]
    M = stored.shape[0]
    d = len(box)
    volume = float(np.prod(box))
    out = np.empty_like(stored)
    axes = tuple(range(d))
    for k in range(stored.shape[-1]):
        # Centred q grid (n = -M/2 .. M/2-1) -> FFT order, inverse transform, back to centred r.
        spectrum = np.fft.ifftshift(stored[..., k], axes=axes)
        out[..., k] = np.fft.fftshift(np.fft.ifftn(spectrum, axes=axes).real, axes=axes) * (M**d) / volume
    return out


def real_space(
    q: np.ndarray,
    box: tuple[float, ...],
    spacing: float,
    maps: dict[str, np.ndarray],
    *,
    smoothing: float = 1.0,
    r_min: float = 3.0,
) -> RealSpace:
    """``C_ab(r)`` of each map (``name -> (M,) * d + (n, n)`` on the grid ``q``; the first is
    the measurement), smoothed by ``exp(-(|q| a)^2 / 2 smoothing^2)``.

    The decay exponent of each is the slope of ``log rms(r)`` against ``log r`` over
    ``r_min a <= r <= L/4`` (``rms``: over the angle and the components); the pattern R^2
    compares every other map with the first over the same annulus, component by component.
    ``x``, ``y`` of the result are the first two axes of the ``r`` grid.
    """
    q = np.asarray(q, dtype=float)
    d = q.shape[-1]
    names_c = notation(d).correlation_names
    names = list(maps)
    M = next(iter(maps.values())).shape[0]
    filt = np.exp(-0.5 * (wavenumber(q) * spacing / smoothing) ** 2)
    n = np.arange(M) - M // 2
    axes = [n * L / M / spacing for L in box]
    R = wavenumber(np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1))
    real = {name: _to_real(m, tuple(box), filt) for name, m in maps.items()}
    r_max = 0.25 * min(box) / spacing
    r_min = min(r_min, 0.5 * r_max)  # a small box: the annulus shrinks with it
    annulus = (R >= r_min) & (R <= r_max)
    edges = np.linspace(r_min, r_max, 13)
    centres = 0.5 * (edges[:-1] + edges[1:])
    rms: dict[str, np.ndarray] = {}
    exponent: dict[str, float] = {}
    for name, c in real.items():
        sq = np.sum(c**2, axis=-1)
        prof = np.array([np.sqrt(np.mean(sq[(R >= lo) & (R < hi)])) if np.any((R >= lo) & (R < hi)) else np.nan
                         for lo, hi in zip(edges[:-1], edges[1:])])
        rms[name] = prof
        ok = np.isfinite(prof) & (prof > 0)
        exponent[name] = float(np.polyfit(np.log(centres[ok]), np.log(prof[ok]), 1)[0]) if ok.sum() >= 3 else float("nan")
    first = names[0]
    pattern = {other: {comp: r_squared(real[first][..., k][annulus], real[other][..., k][annulus])
                       for k, comp in enumerate(names_c)} for other in names[1:]}
    out_maps = {name: {comp: c[..., k] for k, comp in enumerate(names_c)} for name, c in real.items()}
    return RealSpace(axes[0], axes[1], out_maps, centres, rms, exponent, (float(r_min), float(r_max)), pattern, float(smoothing))
