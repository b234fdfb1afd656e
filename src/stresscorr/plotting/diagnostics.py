"""Checks of a run, drawn: did the samples converge, and is the fitted amplitude flat in ``|q|``.

:func:`plot_convergence`
    The convergence trace of each simulated sample against its tolerances.
:func:`plot_amplitude_shells`
    The amplitude fitted in shells of ``|q| a``, relative to the band's: flat at 1 for an
    elastic solid, falling off below a crossover for a screened one.
:func:`plot_force_split`
    The force-balanced (``E``) and unbalanced (``B``) power per shell, and ``E/T`` against the
    geometry's ceiling (:mod:`stresscorr.split`).
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure

from .style import FULL_WIDTH, _figure, _styled

__all__ = ["plot_amplitude_shells", "plot_convergence", "plot_force_split"]


@_styled
def plot_convergence(
    traces: Sequence[Mapping],
    *,
    tolerances: Mapping[str, float] | None = None,
    labels: Sequence[str] | None = None,
    title: str | None = None,
) -> Figure:
    """Convergence of each sample: (a) relative rms stress change between checkpoints, (b)
    kinetic energy per particle, against the step counted from the start of the relaxation.

    ``traces`` are the samples' ``metadata["convergence"]``
    (:func:`stresscorr.samples.convergence.read_trace`): per stage (``relax``, ``nve``) the
    ``steps`` used and the ``checkpoints``. The NVE stage starts where the relaxation stopped
    (its change is that of the running time average when the stress is averaged); a dotted
    vertical line marks each sample's switch. ``tolerances`` (``relax_stress_tolerance``,
    ``average_tolerance``, ``relax_kinetic_tolerance``) are drawn as dashed horizontal lines.
    """
    fig = _figure(FULL_WIDTH, 2.7)
    ax_s, ax_k = fig.subplots(1, 2)
    tolerances = dict(tolerances or {})
    for k, trace in enumerate(traces):
        color = f"C{k % 10}"
        offset = 0
        label = labels[k] if labels is not None else f"sample {k}"
        for stage, marker in (("relax", "o"), ("nve", "s")):
            if stage not in trace:
                continue
            cp = trace[stage]["checkpoints"]
            step = offset + np.asarray(cp["step"], float)
            change = np.asarray(cp["stress_change"], float)
            ke = np.asarray(cp["ke"], float)
            keep = np.isfinite(change) & (change > 0)
            ax_s.plot(step[keep], change[keep], marker=marker, ms=2.2, lw=0.8, color=color,
                      ls="-" if stage == "relax" else "--", label=label if stage == "relax" or "relax" not in trace else None)
            pos = ke > 0
            ax_k.plot(step[pos], ke[pos], marker=marker, ms=2.2, lw=0.8, color=color,
                      ls="-" if stage == "relax" else "--")
            if stage == "relax":
                offset += int(trace[stage]["steps"])
                for ax in (ax_s, ax_k):
                    ax.axvline(offset, color=color, lw=0.5, ls=":")
    for key, text in (("relax_stress_tolerance", "relaxation tolerance"), ("average_tolerance", "average tolerance")):
        if tolerances.get(key):
            ax_s.axhline(tolerances[key], color="0.4", lw=0.7, ls=(0, (4, 2)) if key.startswith("relax") else (0, (1, 1.5)))
            left = key.startswith("relax")  # the relaxation's on the left, the average's on the right
            ax_s.annotate(text, (0.01 if left else 0.99, tolerances[key]), xycoords=("axes fraction", "data"),
                          ha="left" if left else "right", va="top" if left else "bottom", fontsize=6, color="0.3")
    if tolerances.get("relax_kinetic_tolerance"):
        ax_k.axhline(tolerances["relax_kinetic_tolerance"], color="0.4", lw=0.7, ls=(0, (4, 2)))
    for ax in (ax_s, ax_k):
        ax.set_yscale("log")
        ax.set_xlabel("step (relaxation, then NVE: dashed)")
    ax_s.set_ylabel(r"rms $\Delta\sigma$ / rms $\delta\sigma$ between checkpoints")
    ax_k.set_ylabel("kinetic energy per particle")
    ax_s.set_title("(a) stress change")
    ax_k.set_title("(b) kinetic energy")
    if 0 < len(traces) <= 10:
        ax_s.legend(frameon=False, ncols=2)
    if title:
        fig.suptitle(title)
    return fig


@_styled
def plot_amplitude_shells(
    low: np.ndarray,
    high: np.ndarray,
    amplitude: np.ndarray,
    stderr: np.ndarray,
    *,
    band: tuple[float, float] | None = None,
    crossover: float | None = None,
    crossover_stderr: float | None = None,
    model_label: str = "",
    title: str | None = None,
) -> Figure:
    """Fitted amplitude (relative to the band's) per ``|q| a`` shell, with errors.

    Flat at 1 for an elastic solid (both ensembles are homogeneous of degree 0 in ``q``);
    a screened solid falls off below a crossover ``q_c`` (drawn when there is one).
    """
    fig = _figure(FULL_WIDTH * 0.62, 2.8)
    ax = fig.subplots(1, 1)
    low, high = np.asarray(low, float), np.asarray(high, float)
    centres = 0.5 * (low + high)
    if band is not None:
        ax.axvspan(band[0], band[1], color="0.92", lw=0, zorder=0, label="fitted band")
    ax.axhline(1.0, color="0.5", lw=0.7, ls=":", zorder=1)
    if centres.size:
        ax.errorbar(centres, amplitude, yerr=stderr, xerr=0.5 * (high - low), fmt="o", ms=3, color="C0",
                    elinewidth=0.8, capsize=1.5, label="shell amplitude / band amplitude", zorder=3)
        amp = np.asarray(amplitude, float)
        top = float(np.nanmax(amp + np.asarray(stderr)))
        positive = amp[amp > 0]
        if top > 3.0 and positive.size and np.all(amp > 0):
            # An amplitude far from the band's (a background at low q, a fall-off): log scale,
            # so that no shell is off the plot.
            ax.set_yscale("log")
            ax.set_ylim(0.7 * float(positive.min()), 1.5 * top)
        else:
            ax.set_ylim(min(0.0, 1.1 * float(np.nanmin(amp))), max(1.3, 1.1 * top))
        ax.set_xlim(0, float(high.max()))
    else:
        ax.text(0.5, 0.5, "no shell with enough modes", transform=ax.transAxes, ha="center")
    if crossover is not None:
        q = np.linspace(max(1e-3, 0.01 * float(high.max())), float(high.max()), 200)
        ax.axvline(crossover, color="C3", lw=0.8, ls="--",
                   label=rf"crossover $q_c a = {crossover:.2f}" + (rf" \pm {crossover_stderr:.2f}$" if crossover_stderr else "$"))
        ax.plot(q, q**2 / (q**2 + crossover**2), color="C3", lw=0.8, alpha=0.6)
    ax.set_xlabel(r"$|q| a$")
    ax.set_ylabel("amplitude (band fit = 1)")
    ax.set_title(f"amplitude per |q| shell{': ' + model_label if model_label else ''}")
    ax.legend(frameon=True, framealpha=0.8, edgecolor="none", loc="best")
    if title:
        fig.suptitle(title)
    return fig


@_styled
def plot_force_split(
    low: np.ndarray,
    high: np.ndarray,
    E: np.ndarray,
    B: np.ndarray,
    ratio: np.ndarray,
    ratio_stderr: np.ndarray,
    ceiling: np.ndarray,
    *,
    band: tuple[float, float] | None = None,
    predicted: Mapping[str, np.ndarray] | None = None,
    fne: np.ndarray | None = None,
    title: str | None = None,
) -> Figure:
    """(a) ``E`` and ``B`` per mode in shells of ``|q| a``; (b) ``E/T`` with its errors against the
    ceiling of an exactly balanced field in the same geometry and, if given, the force-network
    ensemble's ``E/T`` (``fne``) and models' predictions."""
    fig = _figure(FULL_WIDTH, 3.4)
    ax1, ax2 = fig.subplots(1, 2)
    low, high = np.asarray(low, float), np.asarray(high, float)
    centres = 0.5 * (low + high)
    for ax in (ax1, ax2):
        if band is not None:
            ax.axvspan(band[0], band[1], color="0.92", lw=0, zorder=0, label="fitted band")
        ax.set_xlim(0, float(high.max()) if high.size else 1.0)
        ax.set_xlabel(r"$|q| a$")
    positive = np.concatenate([np.asarray(E, float)[np.asarray(E) > 0], np.asarray(B, float)[np.asarray(B) > 0]])
    ax1.step(centres, E, where="mid", color="C0", label="E: force balanced")
    ax1.step(centres, B, where="mid", color="C3", label="B: unbalanced")
    if positive.size:
        ax1.set_yscale("log")
    ax1.set_ylabel("power per mode")
    ax1.set_title("(a) the split per shell")
    ax1.legend(frameon=True, framealpha=0.8, edgecolor="none", loc="best")
    ax2.axhline(1.0, color="0.5", lw=0.7, ls=":")
    ax2.step(centres, ceiling, where="mid", color="k", lw=1.0, ls="--", label="ceiling (balanced forces, same geometry)")
    if fne is not None:
        ax2.step(centres, fne, where="mid", color="0.45", lw=1.0, ls="-.", label="balanced forces on the measured network")
    ax2.errorbar(centres, ratio, yerr=ratio_stderr, xerr=0.5 * (high - low), fmt="o", ms=3, color="C0",
                 elinewidth=0.8, capsize=1.5, label="measured E/T")
    for k, (name, values) in enumerate((predicted or {}).items()):
        ax2.step(centres, values, where="mid", color=f"C{k + 1}", lw=0.9, alpha=0.8, label=f"{name} (predicted)")
    ax2.set_ylim(0.0, 1.05)
    ax2.set_ylabel("E / T")
    ax2.set_title("(b) force-balanced share")
    # below the panel: the data can lie anywhere in (0, 1)
    ax2.legend(frameon=False, loc="upper center", bbox_to_anchor=(0.5, -0.2), ncol=2, fontsize="small")
    if title:
        fig.suptitle(title)
    return fig
