"""The figures of a run: g(r) with a snapshot, measured and theory maps, profiles, q-cuts,
the amplitude per |q| shell and the real-space correlations.

:data:`FIGURES` names each figure file and its caption (the report reads it);
:func:`make_figures` draws them all from an analysis and its theory comparison.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from .analysis import AnalysisResult
from .comparison import Comparison
from .theory.notation import COMPONENTS

__all__ = ["FIGURES", "make_figures"]

_NAMES = tuple(COMPONENTS)


FIGURES = {
    "structure": ("pair_distribution.png", "Pair distribution g(r) in units of the nearest-neighbour distance, and a snapshot of the first sample."),
    "maps": ("correlation_maps.png", "Measured C_ijkl(q_x a, q_y a), ensemble mean, normalised by the maximum of C_xxxx; pinch points at q = 0."),
    "profiles": ("angular_profiles.png", "Angular profiles over the low-|q| band (points: ensemble mean with standard errors) against elasticity theory (lines)."),
    "qcuts": ("qcuts.png", "(a) C_xyxy(q) with the rings of the cuts; (b) C_xyxy(theta) at fixed |q| a against theory (dashed)."),
    "theory_maps": ("theory_maps.png", "The fitted prediction of elasticity theory on the same q grid."),
    "amplitude_shells": ("amplitude_shells.png", "Amplitude of the best model of the selection fitted in shells of |q| a, relative to its fit over the band (1); errors from the scatter of the modes in a shell. An elastic solid is flat in |q|; a screened one falls off below a crossover (dashed, when there is one)."),
    "real_space": ("real_space.png", "Real-space correlations C_ijkl(r) = (1/A) sum_q F(q) C(q) exp(i q.r) of the measured maps and of the fitted predictions on the same grid, both smoothed by the same Gaussian F = exp(-(|q|a)^2/2s^2), s the top of the band; shown as r^2 C(r) (the angular pattern); below, the angular rms against r with the fitted decay exponents (-2 for correlations homogeneous of degree 0 in q)."),
    "convergence": ("convergence.png", "Convergence of each sample (stop_when_converged): (a) relative rms change of the per-particle stress between checkpoints (of its running time average in the NVE stage, dashed), (b) kinetic energy per particle, against the step; dotted: where the relaxation stopped; horizontal dashes: the tolerances."),
}


def make_figures(res: AnalysisResult, cmp: Comparison, fig_dir: Path, *, title: str,
                 convergence: Sequence[Mapping] = (), tolerances: Mapping[str, float] | None = None,
                 save: Callable[[Any, Path], list[Path]] | None = None) -> list[Path]:
    """Draw the figures of :data:`FIGURES`; ``convergence`` are the samples' convergence traces
    (``metadata["convergence"]``; no convergence figure without them), ``tolerances`` the
    simulation's tolerance keys. ``save(figure, fig_dir / stem)`` receives each figure
    (default :func:`stresscorr.plotting.save_figure`, PNG and PDF; :mod:`stresscorr.api` keeps
    them instead, writing nothing)."""
    from .plotting import (plot_amplitude_shells, plot_angular_profiles, plot_convergence, plot_correlation_maps,
                           plot_pair_distribution, plot_qcuts, plot_real_space, save_figure)

    if save is not None:
        save_figure = save
    else:
        fig_dir.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    qx_a, qy_a = res.qx * res.spacing, res.qy * res.spacing
    qmax = min(3.0, float(np.max(np.abs(qx_a))))
    maps = {n: res.mean[..., a, b] for n, (a, b) in COMPONENTS.items()}
    fig = plot_pair_distribution(
        res.gr_r, res.gr_g, positions=res.snapshot.get("positions"), radii=res.snapshot.get("radii"),
        title=f"{title}: structure", snapshot_size=20 * res.spacing,
    )
    written += save_figure(fig, fig_dir / "pair_distribution")
    # One colour scale for data and theory: the fitted theory's maximum of C_xxxx (noise in
    # single modes would otherwise set the scale and wash the pinch points out).
    # When the theory does not describe the data (R^2 < 0.5), the data's own 99th percentile
    # sets the scale instead.
    scale = float(np.nanmax(cmp.theory_map[..., 0, 0]))
    if not cmp.r2_mean > 0.5:
        window = (np.abs(qx_a) <= qmax) & (np.abs(qy_a) <= qmax)
        scale = float(np.nanpercentile(maps["xxxx"][window], 99))
    fig = plot_correlation_maps(qx_a, qy_a, maps, title=f"{title}: measured ({res.n_samples} samples)", qmax=qmax, scale=scale, circles=[res.band[1]])
    written += save_figure(fig, fig_dir / "correlation_maps")
    theta_fine = np.linspace(0, 2 * np.pi, 721)
    fine = cmp.fit.correlations(np.cos(theta_fine), np.sin(theta_fine))
    fine_prof = {n: fine[:, a, b] for n, (a, b) in COMPONENTS.items()}
    peak_binned = float(np.nanmax(cmp.theory_profile["xxxx"]))
    fine_norm = {n: v / peak_binned for n, v in fine_prof.items()}
    # The headline normalisation and R^2 (summary.json theory_r2, the CLI's), whatever the fit's
    # quality, with its jackknife error and the null baseline.
    measured = {n: (cmp.measured_profile_normalised[n], cmp.measured_stderr_normalised[n]) for n in _NAMES}
    r2, ylabel = cmp.r2, r"$C(\theta) / \max C^{\rm fit}_{xxxx}$"
    fig = plot_angular_profiles(
        res.theta, measured, (theta_fine, fine_norm), r2=r2, ylabel=ylabel, r2_stderr=cmp.r2_stderr, r2_null=cmp.r2_null,
        theory_label=(f"{cmp.model.label} (no free parameter)" if cmp.model.n_params == 0 else f"{cmp.model.label} (fitted)")
        if any(getattr(p, "family", None) == "thermal" for p in cmp.model.parts)
        else "elasticity theory" + "".join(f" + {part.label} (fitted)" for part in cmp.model.parts[1:]),
        title=f"{title}: {res.band[0]:g} < |q|a <= {res.band[1]:g}, {res.n_samples} samples",
    )
    written += save_figure(fig, fig_dir / "angular_profiles")
    if res.qcuts:
        cuts = {}
        for r, (m, e) in sorted(res.qcuts.items()):
            peak = float(np.nanmax(m["xyxy"]))
            cuts[r] = (m["xyxy"] / peak, e["xyxy"] / peak)
        th = fine_prof["xyxy"] / float(np.nanmax(fine_prof["xyxy"]))
        fig = plot_qcuts(res.theta, cuts, component="xyxy", theory=(theta_fine, th), map_data=(qx_a, qy_a, maps["xyxy"]), qmax=qmax, title=title)
        written += save_figure(fig, fig_dir / "qcuts")
    tmaps = {n: cmp.theory_map[..., a, b] for n, (a, b) in COMPONENTS.items()}
    fig = plot_correlation_maps(qx_a, qy_a, tmaps, title=f"{title}: elasticity theory ({cmp.model.label}, fitted)", qmax=qmax, scale=scale)
    written += save_figure(fig, fig_dir / "theory_maps")
    sh = cmp.shells
    fig = plot_amplitude_shells(sh.low, sh.high, sh.amplitude, sh.stderr, band=res.band, crossover=sh.crossover,
                                crossover_stderr=sh.crossover_stderr, model_label=sh.model,
                                title=f"{title}: {res.n_samples} samples")
    written += save_figure(fig, fig_dir / "amplitude_shells")
    rs = cmp.real
    fig = plot_real_space(rs.x, rs.y, rs.maps, r=rs.r, rms=rs.rms, exponents=rs.exponent, pattern_r2=rs.pattern_r2,
                          r_window=min(10.0, rs.r_range[1]), r_range=rs.r_range, title=f"{title}: real space")
    written += save_figure(fig, fig_dir / "real_space")
    if convergence:
        fig = plot_convergence(convergence, tolerances=tolerances, title=f"{title}: convergence of the {len(convergence)} samples")
        written += save_figure(fig, fig_dir / "convergence")
    return written
