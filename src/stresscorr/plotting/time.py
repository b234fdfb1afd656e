"""Stress correlations in time: the branch channels of ``C(q, t)`` and the dispersion (:func:`plot_time_correlations`)."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure

from .style import FULL_WIDTH, _figure, _styled

__all__ = ["plot_time_correlations"]


def _stars(qa: np.ndarray, n: int) -> list[np.ndarray]:
    """The modes of the ``n`` smallest distinct ``|q| a`` (a star of the grid), lowest first."""
    rounded = np.round(qa, 6)
    return [np.flatnonzero(rounded == v) for v in np.unique(rounded)[:n]]


@_styled
def plot_time_correlations(
    t: np.ndarray,
    qa: np.ndarray,
    channels: np.ndarray,
    channels_stderr: np.ndarray,
    longitudinal: np.ndarray,
    omega: np.ndarray,
    omega_stderr: np.ndarray,
    *,
    channels_predicted: np.ndarray | None = None,
    omega_predicted: np.ndarray | None = None,
    windows: list[dict] | None = None,
    n_stars: int = 3,
    title: str | None = None,
) -> Figure:
    """(a) the longitudinal and transverse channels of ``C(q, t)`` at the lowest ``|q|`` (averaged over
    each star), divided by the prediction at ``t = 0`` (else the measurement's), with the zero-parameter
    prediction; (b) the measured branch frequencies ``omega`` per mode against ``|q| a``, with the
    predicted ones; (c) with ``windows`` (``summary.json`` ``window_average``), the band's power left after
    averaging the stress over a window ``tau``: the thermal part averages away, a frozen part stays."""
    fig = _figure(FULL_WIDTH, 3.4)
    if windows:
        ax_t, ax_w, ax_s = fig.subplots(1, 3, width_ratios=[1.6, 1, 1])
    else:
        ax_t, ax_w = fig.subplots(1, 2, width_ratios=[1.6, 1])
    d = channels.shape[-1]
    m = qa.size
    is_l = np.arange(d)[None, :] == np.asarray(longitudinal)[:, None]
    offset = 0.0
    for k, star in enumerate(_stars(qa, n_stars)):
        for kind, color, mask in (("L", f"C{k}", is_l), ("T", f"C{k}", ~is_l)):
            sel = mask[star]
            y = np.array([channels[:, j, s] for j, row in zip(star, sel) for s in np.flatnonzero(row)]).mean(0)
            e = np.array([channels_stderr[:, j, s] for j, row in zip(star, sel) for s in np.flatnonzero(row)]).mean(0)
            ref = y[0]
            p = None
            if channels_predicted is not None:
                p = np.array([channels_predicted[:, j, s] for j, row in zip(star, sel) for s in np.flatnonzero(row)]).mean(0)
                ref = p[0]
            shift = offset
            ls = "-" if kind == "L" else "--"
            marker = "o" if kind == "L" else "s"
            ax_t.errorbar(t, y / ref + shift, yerr=e / abs(ref), fmt=marker, ms=1.8, color=color, elinewidth=0.5,
                          alpha=0.8, label=f"|q|a = {qa[star[0]]:.2f}, {kind}")
            if p is not None:
                ax_t.plot(t, p / ref + shift, ls, color=color, lw=0.9)
            offset -= 2.5
    ax_t.set_xlabel("t")
    ax_t.set_ylabel("channel / prediction at t = 0 (offset)")
    ax_t.legend(fontsize=6, ncol=3, loc="upper center", bbox_to_anchor=(0.5, -0.18), frameon=False)
    ax_t.set_title("(a) C(q, t): points measured, lines predicted (no free parameter)", fontsize=7)
    for kind, marker, mask in (("longitudinal", "o", is_l), ("transverse", "s", ~is_l)):
        jj, ss = np.nonzero(mask)
        ax_w.errorbar(qa[jj], omega[jj, ss], yerr=omega_stderr[jj, ss], fmt=marker, ms=2.5,
                      color="C0" if kind == "longitudinal" else "C3", elinewidth=0.6, label=f"{kind}, measured")
        if omega_predicted is not None:
            order = np.argsort(qa[jj])
            ax_w.plot(qa[jj][order], omega_predicted[jj, ss][order], "-", lw=0.8,
                      color="C0" if kind == "longitudinal" else "C3", label=f"{kind}, predicted")
    ax_w.set_xlabel("|q| a")
    ax_w.set_ylabel(r"$\omega$ (per unit time)")
    ax_w.set_title("(b) dispersion", fontsize=7)
    ax_w.legend(fontsize=6, frameon=False, loc="lower right")
    ax_w.set_xlim(0, None)
    ax_w.set_ylim(0, None)
    if windows:
        tau = np.array([w["tau"] for w in windows])
        share = np.array([w["share"] for w in windows])
        err = np.array([w["share_stderr"] for w in windows])
        ax_s.errorbar(tau, share, yerr=err, fmt="o", ms=2.5, color="C2", elinewidth=0.6, label="measured")
        if all("predicted_share" in w for w in windows):
            ax_s.plot(tau, [w["predicted_share"] for w in windows], "-", color="0.3", lw=0.8, label="predicted")
        ax_s.set_xscale("log")
        ax_s.set_yscale("log")
        ax_s.set_xlabel(r"window $\tau$")
        ax_s.set_ylabel(r"$\mathrm{tr}\, C(q; \tau) / \mathrm{tr}\, C(q; 0)$")
        ax_s.set_title("(c) window averages", fontsize=7)
        ax_s.legend(fontsize=6, frameon=False)
    if title:
        fig.suptitle(title, fontsize=8)
    return fig
