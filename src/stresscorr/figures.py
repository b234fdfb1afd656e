"""The figures of a run, one registry for every dimension: what each draws and what it needs.

:data:`FIGURES` names each figure, its file, its caption and what it needs of the analysis
and its comparison (:func:`available`: a pair distribution, the band's profile on the circle,
planar cuts, q-cuts, the maps of the q plane or slices through the q volume, bins on the
sphere, ``C(r)``, convergence traces); :func:`make_figures` draws those whose needs are met,
and the report shows them in this order. Which grid figures and which view of the bins a
dimension has is in :mod:`stresscorr.reduction`; nothing here tests the dimension.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from .analysis import AnalysisResult, to_stored
from .comparison import Comparison
from .reduction import reduction

__all__ = ["FIGURES", "Figure", "available", "expected_figures", "make_figures"]


@dataclass(frozen=True)
class Figure:
    """A figure of the registry: its file in ``DIR/figures``, its caption and what it needs."""

    file: str
    caption: str
    needs: str
    draw: Callable[["_Context"], Any]

    @property
    def stem(self) -> str:
        return Path(self.file).stem


@dataclass(frozen=True, eq=False)
class _Context:
    res: AnalysisResult
    cmp: Comparison
    title: str
    convergence: Sequence[Mapping]
    tolerances: Mapping[str, float] | None

    @property
    def qa(self) -> np.ndarray:
        return self.res.q * self.res.spacing

    @property
    def qmax(self) -> float:
        return min(3.0, float(np.max(np.abs(self.qa[..., 0]))))

    def plane_maps(self, full_map: np.ndarray) -> dict[str, np.ndarray]:
        return {n: v for n, v in zip(self.res.names, np.moveaxis(to_stored(full_map), -1, 0))}

    def scale(self) -> float:
        # One colour scale for data and theory: the fitted theory's maximum of C_xxxx (noise in
        # single modes would otherwise set the scale and wash the pinch points out). When the
        # theory does not describe the data (R^2 < 0.5), the data's own 99th percentile sets it.
        scale = float(np.nanmax(self.cmp.theory_map[..., 0, 0]))
        if not self.cmp.r2_mean > 0.5:
            qa, qmax = self.qa, self.qmax
            window = np.all(np.abs(qa) <= qmax, axis=-1)
            scale = float(np.nanpercentile(to_stored(self.res.mean)[..., 0][window], 99))
        return scale

    def model_label(self) -> str:
        cmp = self.cmp
        if any(getattr(p, "family", None) == "thermal" for p in cmp.model.parts):
            return f"{cmp.model.label} (no free parameter)" if cmp.model.n_params == 0 else f"{cmp.model.label} (fitted)"
        return "elasticity theory" + "".join(f" + {part.label} (fitted)" for part in cmp.model.parts[1:])


def _structure(c: _Context):
    from .plotting import plot_pair_distribution

    res = c.res
    positions, radii = res.snapshot.get("positions"), res.snapshot.get("radii")
    if positions is not None:
        positions, radii = reduction(res.dim).snapshot(np.asarray(positions), None if radii is None else np.asarray(radii),
                                                        res.spacing)
    return plot_pair_distribution(res.gr_r, res.gr_g, positions=positions, radii=radii,
                                  title=f"{c.title}: structure", snapshot_size=20 * res.spacing)


def _maps(c: _Context):
    from .plotting import plot_correlation_maps

    res = c.res
    return plot_correlation_maps(c.qa[..., 0], c.qa[..., 1], c.plane_maps(res.mean),
                                 title=f"{c.title}: measured ({res.n_samples} samples)", qmax=c.qmax, scale=c.scale(),
                                 circles=[res.band[1]])


def _theory_maps(c: _Context):
    from .plotting import plot_correlation_maps

    return plot_correlation_maps(c.qa[..., 0], c.qa[..., 1], c.plane_maps(c.cmp.theory_map),
                                 title=f"{c.title}: elasticity theory ({c.cmp.model.label}, fitted)", qmax=c.qmax,
                                 scale=c.scale())


def _fine_profile(c: _Context) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    theta_fine = np.linspace(0, 2 * np.pi, 721)
    fine = to_stored(c.cmp.fit.correlations(np.stack([np.cos(theta_fine), np.sin(theta_fine)], axis=-1)))
    return theta_fine, {n: fine[:, k] for k, n in enumerate(c.res.names)}


def _profiles(c: _Context):
    from .plotting import plot_angular_profiles

    res, cmp = c.res, c.cmp
    theta_fine, fine_prof = _fine_profile(c)
    peak_binned = float(np.nanmax(cmp.theory_profile["xxxx"]))
    fine_norm = {n: v / peak_binned for n, v in fine_prof.items()}
    # The headline normalisation and R^2 (summary.json theory_r2, the CLI's), whatever the fit's
    # quality, with its jackknife error and the null baseline.
    measured = {n: (cmp.measured_profile_normalised[n], cmp.measured_stderr_normalised[n]) for n in res.names}
    return plot_angular_profiles(
        res.theta, measured, (theta_fine, fine_norm), r2=cmp.r2, ylabel=r"$C(\theta) / \max C^{\rm fit}_{xxxx}$",
        r2_stderr=cmp.r2_stderr, r2_null=cmp.r2_null, theory_label=c.model_label(),
        title=f"{c.title}: {res.band[0]:g} < |q|a <= {res.band[1]:g}, {res.n_samples} samples",
    )


def _qcuts(c: _Context):
    from .plotting import plot_qcuts

    res = c.res
    cuts = {}
    for r, (m, e) in sorted(res.qcuts.items()):
        peak = float(np.nanmax(m["xyxy"]))
        cuts[r] = (m["xyxy"] / peak, e["xyxy"] / peak)
    theta_fine, fine_prof = _fine_profile(c)
    th = fine_prof["xyxy"] / float(np.nanmax(fine_prof["xyxy"]))
    return plot_qcuts(res.theta, cuts, component="xyxy", theory=(theta_fine, th),
                      map_data=(c.qa[..., 0], c.qa[..., 1], c.plane_maps(res.mean)["xyxy"]), qmax=c.qmax, title=c.title)


def _slices(c: _Context):
    from .plotting import plot_q_slices

    res = c.res
    return plot_q_slices(res.qx, res.qy, res.qz, to_stored(res.mean), to_stored(c.cmp.theory_map), spacing=res.spacing,
                         labels=("measured", "theory"),
                         title=f"{c.title}: slices through q space (theory: {c.cmp.model.label})")


def _sphere(c: _Context):
    from .plotting import plot_sphere_maps

    res, cmp = c.res, c.cmp
    rules = reduction(res.dim)
    measured, predicted = {}, {}
    for n in res.names:
        edges, theta, phi, measured[n] = rules.full_sphere(cmp.bins, cmp.measured_profile[n])
        predicted[n] = rules.full_sphere(cmp.bins, cmp.theory_profile[n])[3]
    return plot_sphere_maps(theta, phi, measured, predicted, theta_edges=edges, labels=("measured", "theory"),
                            title=f"{c.title}: band {res.band[0]:g} < |q| a <= {res.band[1]:g} on the sphere "
                                  f"(theory: {cmp.model.label})")


def _planar_cuts(c: _Context):
    from .correlation.geometry import longest_edge
    from .correlation.profiles import PlanarBinning
    from .plotting import plot_planar_cuts

    res = c.res
    q = tuple(np.moveaxis(res.q, -1, 0))
    theory = to_stored(c.cmp.theory_map)
    half_width = 0.5 * 2.0 * np.pi / longest_edge(res.box)
    cuts, theory_cuts, stderr, psi = {}, {}, {}, None
    for name, cut in res.cuts.items():
        binning = PlanarBinning(q, res.spacing, res.band, len(cut["theta"]), cut["normal"], half_width)
        th = binning.apply_map(theory)
        psi = cut["theta"]
        cuts[name] = {n: cut["mean"][:, k] for k, n in enumerate(res.names)}
        stderr[name] = {n: cut["stderr"][:, k] for k, n in enumerate(res.names)}
        theory_cuts[name] = {n: th[:, k] for k, n in enumerate(res.names)}
    return plot_planar_cuts(psi, cuts, theory_cuts, stderr=stderr,
                            title=f"{c.title}: planar cuts of the band (theory: {c.cmp.model.label})")


def _amplitude_shells(c: _Context):
    from .plotting import plot_amplitude_shells

    sh = c.cmp.shells
    return plot_amplitude_shells(sh.low, sh.high, sh.amplitude, sh.stderr, band=c.res.band, crossover=sh.crossover,
                                 crossover_stderr=sh.crossover_stderr, model_label=sh.model,
                                 title=f"{c.title}: {c.res.n_samples} samples")


def _force_split(c: _Context):
    from .plotting import plot_force_split
    from .split import model_ratios

    fs = c.res.force_split
    keep = fs.counts > 0
    predicted = {name: r[keep] for name, r in model_ratios(c.cmp, c.res.q, c.res.spacing, fs.ceiling).items()}
    return plot_force_split(fs.edges[:-1][keep], fs.edges[1:][keep], fs.E[keep], fs.B[keep], fs.ratio[keep],
                            fs.ratio_stderr[keep], fs.ceiling[keep], band=c.res.band, predicted=predicted,
                            fne=None if fs.fne is None else fs.fne[keep],
                            title=f"{c.title}: force-balanced share per |q| shell, {c.res.n_samples} samples")


def _real_space(c: _Context):
    from .plotting import plot_real_space

    rs = c.cmp.real
    return plot_real_space(rs.x, rs.y, rs.maps, r=rs.r, rms=rs.rms, exponents=rs.exponent, pattern_r2=rs.pattern_r2,
                           r_window=min(10.0, rs.r_range[1]), r_range=rs.r_range, title=f"{c.title}: real space")


def _time_correlations(c: _Context):
    from .plotting import plot_time_correlations

    so = c.cmp.sound
    return plot_time_correlations(so.lags, so.qa, so.channels, so.channels_stderr, so.longitudinal, so.omega_measured,
                                  so.omega_stderr, channels_predicted=so.channels_predicted,
                                  omega_predicted=so.omega_predicted, windows=so.window_average,
                                  title=f"{c.title}: stress correlations in time")


def _convergence(c: _Context):
    from .plotting import plot_convergence

    return plot_convergence(c.convergence, tolerances=c.tolerances,
                            title=f"{c.title}: convergence of the {len(c.convergence)} samples")


FIGURES: dict[str, Figure] = {
    "structure": Figure("pair_distribution.png", "Pair distribution g(r) in units of the nearest-neighbour distance, and a snapshot of the first sample (in 3D a slab one spacing thick through its middle, seen along z).",
                        "pair distribution", _structure),
    "maps": Figure("correlation_maps.png", "Measured C_ijkl(q_x a, q_y a), ensemble mean, normalised by the maximum of C_xxxx; pinch points at q = 0.",
                   "maps", _maps),
    "slices": Figure("slices.png", "Slices through q space (q_z = 0 and the (110) plane) of six components, measured (top) and the fitted model (bottom), in units of q a.",
                     "slices", _slices),
    "profiles": Figure("angular_profiles.png", "Angular profiles over the low-|q| band (points: ensemble mean with standard errors) against elasticity theory (lines).",
                       "circle profiles", _profiles),
    "sphere": Figure("sphere.png", "The band's angular bins on the sphere (Mollweide projection; the lower hemisphere is the mirror q -> -q of the measured upper one), measured and the fitted model.",
                     "sphere", _sphere),
    "planar_cuts": Figure("profiles.png", "The band on three planar cuts, (001), (110) and (111): C against the angle psi in the plane, measured (points, standard errors) and the fitted model binned on the same modes (lines).",
                          "planar cuts", _planar_cuts),
    "qcuts": Figure("qcuts.png", "(a) C_xyxy(q) with the rings of the cuts; (b) C_xyxy(theta) at fixed |q| a against theory (dashed).",
                    "q-cuts", _qcuts),
    "theory_maps": Figure("theory_maps.png", "The fitted prediction of elasticity theory on the same q grid.", "theory_maps", _theory_maps),
    "amplitude_shells": Figure("amplitude_shells.png", "Amplitude of the best model of the selection fitted in shells of |q| a, relative to its fit over the band (1); errors from the scatter of the modes in a shell. An elastic solid is flat in |q|; a screened one falls off below a crossover (dashed, when there is one).",
                               "shells", _amplitude_shells),
    "force_split": Figure("force_split.png", "(a) The force-balanced (E) and unbalanced (B) power per mode in shells of |q| a (Mandel components: E = tr(Pi C), Pi the projector onto the stresses with q_i sigma_ij = 0); (b) their ratio E/T with jackknife errors, against the ceiling: the E/T of random, exactly balanced central forces on the Delaunay network of the same particles (balanced on every particle off the network's boundary) through the same estimator (window, mask), the E/T of the force-network-ensemble null when the data have contacts (random forces on the measured network, exactly balanced on its interior particles), and the configured and the best model's predictions (the balanced parts' power times the ceiling).",
                          "force split", _force_split),
    "real_space": Figure("real_space.png", "Real-space correlations C_ijkl(r) = (1/A) sum_q F(q) C(q) exp(i q.r) of the measured maps and of the fitted predictions on the same grid, both smoothed by the same Gaussian F = exp(-(|q|a)^2/2s^2), s the top of the band; shown as r^2 C(r) (the angular pattern); below, the angular rms against r with the fitted decay exponents (-2 for correlations homogeneous of degree 0 in q).",
                         "real space", _real_space),
    "time_correlations": Figure("time_correlations.png", "(a) The longitudinal (points o, solid lines) and transverse (squares, dashed) channels of C(q, t) at the three lowest |q| of the grid (each averaged over its star of modes; offset for clarity), divided by the prediction at t = 0: measured with jackknife errors over blocks of time origins, and the harmonic solid's C(q, t) from the measured tensor, the density, k_B T and the thermostat's friction (nothing fitted). (b) Each mode's branch frequencies fitted to its channels (points), against the prediction (lines): the dispersion. (c) The band's stress power left after averaging the stress over a window tau (summary.json window_average), measured and predicted: a thermal stress averages away, a frozen one stays.",
                                "time correlations", _time_correlations),
    "convergence": Figure("convergence.png", "Convergence of each sample (stop_when_converged): (a) relative rms change of the per-particle stress between checkpoints (of its running time average in the NVE stage, dashed), (b) kinetic energy per particle, against the step; dotted: where the relaxation stopped; horizontal dashes: the tolerances.",
                          "convergence traces", _convergence),
}


def available(res: AnalysisResult, cmp: Comparison, convergence: Sequence[Mapping] = ()) -> set[str]:
    """What a run has for its figures (the ``needs`` of :data:`FIGURES`)."""
    rules = reduction(res.dim)
    have = set(rules.grid_figures)
    if rules.bins_figure:
        have.add(rules.bins_figure)
    if res.gr_r.size:
        have.add("pair distribution")
    if res.profile:
        have.add("circle profiles")
        if res.qcuts:
            have.add("q-cuts")
    if res.cuts:
        have.add("planar cuts")
    if cmp.shells is not None and cmp.shells.amplitude.size:
        have.add("shells")
    if cmp.real is not None:
        have.add("real space")
    if res.split:
        have.add("force split")
    if getattr(cmp, "sound", None) is not None:
        have.add("time correlations")
    if convergence:
        have.add("convergence traces")
    return have


def expected_figures(res: AnalysisResult, cmp: Comparison, fig_dir: Path, convergence: Sequence[Mapping] = ()) -> list[Path]:
    """The PNG files :func:`make_figures` writes for this run."""
    have = available(res, cmp, convergence)
    return [fig_dir / f.file for f in FIGURES.values() if f.needs in have]


def make_figures(res: AnalysisResult, cmp: Comparison, fig_dir: Path, *, title: str,
                 convergence: Sequence[Mapping] = (), tolerances: Mapping[str, float] | None = None,
                 save: Callable[[Any, Path], list[Path]] | None = None) -> list[Path]:
    """Draw the figures of :data:`FIGURES` this run has (:func:`available`); ``convergence`` are
    the samples' convergence traces (``metadata["convergence"]``), ``tolerances`` the
    simulation's tolerance keys. ``save(figure, fig_dir / stem)`` receives each figure
    (default :func:`stresscorr.plotting.save_figure`, PNG and PDF; :mod:`stresscorr.api` keeps
    them instead, writing nothing)."""
    from .plotting import save_figure

    if save is None:
        fig_dir.mkdir(parents=True, exist_ok=True)
        save = save_figure
    context = _Context(res, cmp, title, convergence, tolerances)
    have = available(res, cmp, convergence)
    written: list[Path] = []
    for figure in FIGURES.values():
        if figure.needs in have:
            written += save(figure.draw(context), fig_dir / figure.stem)
    return written
