"""The ensemble analysis: samples -> correlation maps, band modes, profiles, force balance, g(r).

:func:`analyze_samples` runs the estimator over an ensemble of 2D or 3D samples and returns
an :class:`AnalysisResult`, the record every later stage (theory comparison, figures,
report) reads; ``to_tree``/``from_tree`` map it to and from ``results.h5`` (one layout for
both dimensions). Samples whose stress is all zero are left out of the ensemble with a
warning (:mod:`stresscorr.screening`). What the dimension changes (which band modes are
kept, which profiles are stored) is looked up in :mod:`stresscorr.reduction`.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable

import numpy as np

from .box import Box
from .errors import InputError
from .reduction import reduction
from .conform import BOX_TOLERANCE, conform_box
from .sample import Sample
from .split import BalancedNetwork, force_split, shell_modes, shell_sums
from .screening import Screening, emit, zero_stress_reason
from .theory.notation import notation, stored_components

__all__ = ["AnalysisResult", "BOX_TOLERANCE", "NULL_SEED", "analyze_samples", "shuffled_stresses", "to_map6",
           "to_stored"]


def show_progress(progress: bool | None) -> bool:
    """Progress bars on a terminal only, unless asked for explicitly."""
    return sys.stderr.isatty() if progress is None else bool(progress)


#: The independent components of ``(..., n, n)`` maps (:func:`stresscorr.theory.notation.stored_components`);
#: ``to_map6``: its 2D name (six components in COMPONENTS order).
to_stored = to_map6 = stored_components


@dataclass
class AnalysisResult:
    """Everything measured from an ensemble of samples, on one q grid, in any dimension ``d``.

    Maps are ``(M,) * d + (n, n)`` in the plain components of ``notation(d)``; wavevectors
    ``q`` are one array ``(M,) * d + (d,)`` (``qx``, ``qy``, ``qz`` its components); the band
    modes, their per-sample values and the null's are what the comparison fits and scores
    (which modes a dimension keeps: :mod:`stresscorr.reduction`).
    """

    q: np.ndarray
    spacing: float
    box: Box
    n_particles: int
    n_samples: int
    mean: np.ndarray
    stderr: np.ndarray
    force_balance: float
    force_balance_stderr: float
    band: tuple[float, float]
    n_theta: int
    #: The band's ``C(theta)`` on the circle (2D; empty in 3D): bin centres and, per component, mean and stderr.
    theta: np.ndarray = field(default_factory=lambda: np.zeros(0))
    profile: dict[str, np.ndarray] = field(default_factory=dict)
    profile_stderr: dict[str, np.ndarray] = field(default_factory=dict)
    #: The band's planar cuts (3D; empty in 2D): label -> {"normal", "theta", "mean", "stderr"} (``(n_theta, n_corr)``).
    cuts: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    qcuts: dict[float, tuple[dict[str, np.ndarray], dict[str, np.ndarray]]] = field(default_factory=dict)
    ring_half_width: float = 0.0
    gr_r: np.ndarray = field(default_factory=lambda: np.zeros(0))
    gr_g: np.ndarray = field(default_factory=lambda: np.zeros(0))
    gr_length: float = float("nan")
    snapshot: dict[str, np.ndarray] = field(default_factory=dict)
    #: The largest entry of ``|H_ref H^-1 - 1|`` of the affine maps that put the samples on the
    #: first sample's box (:func:`stresscorr.conform.conform_box`): the relative stretch of orthogonal boxes, the
    #: strain (shear included) between the tilted cells of a sheared run.
    box_stretch: float = 0.0
    #: Flat grid indices of the band modes, and per sample the stored correlations there,
    #: ``(n_samples, n_band, n_corr)``, for the fits and their jackknife errors.
    band_modes: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    band_samples: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 6)))
    #: What the ensemble left out and counted: :meth:`stresscorr.screening.Screening.to_dict`.
    screening: dict[str, Any] = field(default_factory=lambda: Screening().to_dict())
    #: The null baseline: the samples with their per-particle stresses shuffled among the
    #: particles (:func:`shuffled_stresses`): ``seed`` and ``band_samples`` (as above); results
    #: of earlier 2D versions hold the binned ``profile`` instead. Empty when not computed. With
    #: the force-network-ensemble null (:mod:`stresscorr.fne`), its draws too: ``fne_band_samples``
    #: ``(draws, n_samples, n_band, n_corr)``, ``fne_split`` (their shell sums, as ``split``), ``fne_seed``.
    null: dict[str, Any] = field(default_factory=dict)
    #: Particles of the first sample before the ``[data]`` selections (walls, psi_6 mask);
    #: ``n_particles`` is what was analysed. Equal without a selection.
    n_particles_total: int = 0
    #: The force-balanced split per |q| shell (:mod:`stresscorr.split`): ``edges``, ``counts`` (modes per
    #: shell), per sample the shell sums of ``E`` and ``T`` (``samples``, ``(S, n_shells, 2)``) and of the
    #: random balanced fields (``ceiling``), ``seed``. Empty for results of earlier versions.
    split: dict[str, Any] = field(default_factory=dict)
    #: How the band was chosen (``summary.json`` ``q_band_rule``): given, periodic, or from the geometry.
    band_rule: dict[str, Any] = field(default_factory=dict)
    #: ``C(q, t)`` of the band modes (:class:`stresscorr.dynamics.TimeCorrelations` as its tree), with the
    #: trajectories' ``mass_density`` where known; empty unless ``[analysis] time_correlations``.
    time: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not self.n_particles_total:
            self.n_particles_total = self.n_particles
        if not isinstance(self.box, Box):
            self.box = Box(tuple(self.box))

    # ------------------------------------------------------------------ the grid
    @property
    def dim(self) -> int:
        return self.box.dim

    @property
    def names(self) -> tuple[str, ...]:
        """The stored correlation names, ``notation(d).correlation_names``."""
        return notation(self.dim).correlation_names

    @property
    def n_modes(self) -> int:
        return int(self.q.shape[0])

    @property
    def qx(self) -> np.ndarray:
        return self.q[..., 0]

    @property
    def qy(self) -> np.ndarray:
        return self.q[..., 1]

    @property
    def qz(self) -> np.ndarray:
        return self.q[..., 2]

    @property
    def tilt(self) -> tuple[float, ...]:
        """The tilt factors of the first sample's cell, ``()`` for an orthogonal box."""
        return self.box.tilt if self.box.tilted else ()

    @property
    def band_q(self) -> np.ndarray:
        """Wavevectors of the band modes, ``(n_band, d)``."""
        return self.q.reshape(-1, self.dim)[self.band_modes]

    @property
    def force_split(self):
        """The :class:`~stresscorr.split.ForceSplit` of the ensemble (None for earlier results)."""
        if not self.split:
            return None
        sp = self.split
        return force_split(sp["edges"], sp["counts"], sp["samples"], sp["ceiling"], self.band,
                           (self.null or {}).get("fne_split"))

    def band_values(self, full_map: np.ndarray) -> np.ndarray:
        """The stored correlations of a full map ``(M,) * d + (n, n)`` at the band modes, ``(n_band, n_corr)``."""
        return to_stored(full_map).reshape(-1, len(self.names))[self.band_modes]

    # ------------------------------------------------------------------ results.h5
    def to_tree(self) -> dict[str, Any]:
        names = self.names
        grid = {axis: self.q[..., k] for k, axis in enumerate(("qx", "qy", "qz")[: self.dim])}
        tree: dict[str, Any] = {
            "grid": {**grid, "spacing": self.spacing, "box": np.asarray(self.box.lengths),
                     **({"tilt": np.asarray(self.tilt)} if any(self.tilt) else {})},
            "maps": {"mean": self.mean, "stderr": self.stderr},
            "qcuts": {f"{r:g}": {n: {"mean": m[n], "stderr": e[n]} for n in names} for r, (m, e) in self.qcuts.items()},
            "qcut_values": np.array(sorted(self.qcuts)),
            "force_balance": {"ratio": self.force_balance, "stderr": self.force_balance_stderr},
            "snapshot": self.snapshot,
            "counts": {"n_particles": self.n_particles, "n_samples": self.n_samples, "n_theta": self.n_theta,
                       "dim": self.dim,
                       **({"n_particles_total": self.n_particles_total}
                          if self.n_particles_total != self.n_particles else {})},
            "band": np.asarray(self.band),
            "band_modes": self.band_modes,
            "ring_half_width": self.ring_half_width,
            "box_stretch": self.box_stretch,
            "band_samples": self.band_samples,
            "screening": json.dumps(self.screening),
        }
        if self.profile:
            tree["profiles"] = {"theta": self.theta, "band": np.asarray(self.band),
                                **{n: {"mean": self.profile[n], "stderr": self.profile_stderr[n]} for n in names}}
        if self.cuts:
            tree["cuts"] = self.cuts
        if self.split:
            tree["split"] = dict(self.split)
        if self.band_rule:
            tree["band_rule"] = json.dumps(self.band_rule)
        if self.time:
            tree["time"] = dict(self.time)
        if self.gr_r.size:
            tree["pair_distribution"] = {"r": self.gr_r, "g": self.gr_g, "length": self.gr_length}
        if self.null:
            tree["null"] = {k: v for k, v in self.null.items()
                            if k in ("seed", "band_samples", "fne_band_samples", "fne_split", "fne_seed")}
            if "profile" in self.null:  # read from an earlier version's file
                tree["null"].update({n: {"profile": self.null["profile"][n], "stderr": self.null["profile_stderr"][n]}
                                     for n in names})
        return tree

    @classmethod
    def from_tree(cls, tree: dict[str, Any]) -> "AnalysisResult":
        """The result a :meth:`to_tree` wrote, in any dimension (and the 2D files of earlier versions)."""
        grid = tree["grid"]
        axes = [a for a in ("qx", "qy", "qz") if a in grid]
        q = np.stack([np.asarray(grid[a]) for a in axes], axis=-1)
        dim = len(axes)
        names = notation(dim).correlation_names
        tilt = tuple(np.asarray(grid.get("tilt", ())).tolist())
        box = Box(tuple(np.asarray(grid["box"]).tolist()), tilt=tilt or None)
        cuts = {}
        for r in np.atleast_1d(tree.get("qcut_values", np.zeros(0))):
            node = tree["qcuts"][f"{float(r):g}"]
            cuts[float(r)] = ({n: node[n]["mean"] for n in names}, {n: node[n]["stderr"] for n in names})
        prof = tree.get("profiles")
        counts = tree["counts"]
        band = tree["band"] if "band" in tree else prof["band"]
        spacing = float(grid["spacing"])
        band_modes = tree.get("band_modes")
        if band_modes is None:  # an earlier 2D file: every mode of the band
            from .reduction import reduction

            band_modes = reduction(dim).band_modes(q, spacing, tuple(np.asarray(band).tolist()))
        gr = tree.get("pair_distribution") or {}
        return cls(
            q=q,
            spacing=spacing,
            box=box,
            n_particles=int(counts["n_particles"]),
            n_particles_total=int(counts.get("n_particles_total", counts["n_particles"])),
            n_samples=int(counts["n_samples"]),
            mean=np.asarray(tree["maps"]["mean"]),
            stderr=np.asarray(tree["maps"]["stderr"]),
            theta=np.asarray(prof["theta"]) if prof else np.zeros(0),
            profile={n: prof[n]["mean"] for n in names} if prof else {},
            profile_stderr={n: prof[n]["stderr"] for n in names} if prof else {},
            cuts={k: {n: np.asarray(a) for n, a in v.items()} for k, v in (tree.get("cuts") or {}).items()},
            qcuts=cuts,
            force_balance=float(tree["force_balance"]["ratio"]),
            force_balance_stderr=float(tree["force_balance"]["stderr"]),
            gr_r=np.asarray(gr.get("r", np.zeros(0))),
            gr_g=np.asarray(gr.get("g", np.zeros(0))),
            gr_length=float(gr.get("length", float("nan"))),
            band=tuple(np.asarray(band).tolist()),
            n_theta=int(counts["n_theta"]),
            ring_half_width=float(tree["ring_half_width"]),
            snapshot=tree.get("snapshot", {}),
            box_stretch=float(tree.get("box_stretch", 0.0)),
            band_modes=np.asarray(band_modes, dtype=np.int64),
            band_samples=np.asarray(tree.get("band_samples", np.zeros((0, 0, len(names))))),
            screening=Screening.from_dict(json.loads(tree["screening"]) if "screening" in tree else None).to_dict(),
            null=_null_from_tree(tree.get("null"), names),
            split={k: np.asarray(v) for k, v in (tree.get("split") or {}).items()},
            band_rule=json.loads(tree["band_rule"]) if "band_rule" in tree else {},
            time=dict(tree.get("time") or {}),
        )


#: Seed of the permutations of :func:`shuffled_stresses` (recorded with the null maps).
NULL_SEED = 20240917
#: Seed of the random balanced fields of the ceiling (:class:`stresscorr.split.BalancedNetwork`).
CEILING_SEED = 20261222


def shuffled_stresses(sample: Sample, rng: np.random.Generator) -> Sample:
    """The sample with its per-particle stresses permuted among the particles (the null baseline).

    Positions, areas and box are kept; contacts are dropped (the null is of particle stresses).
    Every spatial correlation is destroyed, the one-point distribution kept: its ``C(q)`` is
    flat at the level of the stresses' variance.
    """
    return sample.replace(stress=np.asarray(sample.stress)[rng.permutation(sample.n_particles)], contacts=None)


def _null_from_tree(node: Any, names: tuple[str, ...]) -> dict[str, Any]:
    if not node:
        return {}
    out: dict[str, Any] = {"seed": int(node["seed"])}
    if "band_samples" in node:
        out["band_samples"] = np.asarray(node["band_samples"])
    elif names[0] in node:  # an earlier version kept the binned profile of the null
        out["profile"] = {n: np.asarray(node[n]["profile"]) for n in names}
        out["profile_stderr"] = {n: np.asarray(node[n]["stderr"]) for n in names}
    if "fne_band_samples" in node:
        out.update(fne_band_samples=np.asarray(node["fne_band_samples"]), fne_split=np.asarray(node["fne_split"]),
                   fne_seed=int(node["fne_seed"]))
    return out


def _window(option: str, samples_periodic: bool):
    if option == "auto":
        return None if samples_periodic else "hann"
    return None if option == "none" else option


#: The band of ``[analysis] q_band = "auto"`` for periodic samples (the continuum's low-|q| band).
PERIODIC_BAND = (0.0, 1.0)


def _band(analysis: dict[str, Any], sample: Sample) -> tuple[tuple[float, float], dict[str, Any]]:
    """The band and how it was chosen: given, :data:`PERIODIC_BAND` for a periodic sample, or for a
    bounded one from its geometry (:func:`stresscorr.split.geometry_band`)."""
    given = analysis["q_band"]
    if given != "auto":
        return tuple(float(v) for v in given), {"rule": "given ([analysis] q_band)", "band": list(given)}
    if sample.periodic:
        return PERIODIC_BAND, {"rule": "periodic sample: the low-|q| band of continuum elasticity", "band": list(PERIODIC_BAND)}
    from .split import geometry_band

    options = dict(eps=analysis["eps"], mean=analysis["mean"], window=_window(analysis["window"], sample.periodic),
                   finufft_opts={"nthreads": 1})
    return geometry_band(sample, analysis, options)


def _qcut_width(analysis: dict[str, Any], sample: Sample) -> float:
    width = analysis["q_cut_width"]
    if width == "auto":
        # Rings must hold whole modes: 0.6 grid steps either side of |q| a.
        width = 0.6 * 2 * np.pi * sample.spacing / min(sample.cell.heights)
    return width


def analyze_samples(
    samples: Iterable[Sample],
    analysis: dict[str, Any],
    *,
    n_total: int | None = None,
    progress: bool | None = None,
    log: Callable[[str], None] | None = None,
    screening: Screening | None = None,
) -> AnalysisResult:
    """Run the estimator, profiles, q-cuts, force balance and g(r) over ``samples`` (2D or 3D).

    ``analysis`` is the ``[analysis]`` table of a :class:`~stresscorr.config.RunConfig`.
    A sample whose stress is all zero (a frame without contacts) is left out, with one
    warning naming every such sample: to ``log`` if given (the pipeline's), else a
    :class:`~stresscorr.screening.DataWarning`. ``screening`` (a record of the data's
    screening so far) receives the exclusions; the result's ``screening`` holds it.

    Raises
    ------
    InputError
        If every sample has all-zero stress (nothing to analyse).
    ValueError
        If there is no sample at all, the samples differ in dimension, or their boxes differ
        by more than :data:`BOX_TOLERANCE`.
    """
    from tqdm import tqdm

    from .correlation import StressCorrelation

    est = None
    band_list: list[np.ndarray] = []
    null_list: list[np.ndarray] = []
    split_list: list[np.ndarray] = []
    ceiling_list: list[np.ndarray] = []
    fne_list: list[np.ndarray | None] = []  # per sample (draws, n_band, n_corr) and (draws, n_shells, 2)
    max_stretch = 0.0
    gr = _PairDistributionSum(analysis["gr_rmax"])
    first = None
    first_position = 0
    count = 0
    screening = Screening() if screening is None else screening
    n_excluded = 0
    bar = tqdm(samples, total=n_total, desc="correlations", unit="sample", disable=not show_progress(progress), leave=False)
    for position, sample in enumerate(bar):
        reason = zero_stress_reason(sample)
        if reason is not None:
            # Averaged in, a sample without stress scales every C(q) down (screening docstring).
            screening.exclude(sample, position, reason)
            n_excluded += 1
            continue
        if est is None:
            first, first_position = sample, position
            rules = reduction(sample.dim)
            band, band_rule = _band(analysis, sample)
            est = StressCorrelation(
                analysis["n_modes"],
                eps=analysis["eps"],
                mean=analysis["mean"],
                window=_window(analysis["window"], sample.periodic),
                source=analysis["source"],
                band=band,
                n_theta=analysis["n_theta"],
                rings=tuple(analysis["q_cuts"]),
                ring_half_width=_qcut_width(analysis, sample),
                # One finufft thread: bit-identical maps run to run (threaded spreading sums
                # in a varying order), and faster on small grids and shared cores.
                finufft_opts={"nthreads": 1},
            )
            # The null baseline: the same estimator (band, bins, window) on stresses shuffled
            # among the particles; no rings, no planar cuts (the null is scored on the band).
            null_est = StressCorrelation(est.n_modes, eps=est.eps, mean=est.mean_mode, window=est.window,
                                         band=est.band, n_theta=est.n_theta, planes=(), finufft_opts={"nthreads": 1})
            null_rng = np.random.default_rng(NULL_SEED)
            # The geometry's ceiling of the force-balanced share (stresscorr.split): the same
            # estimator on random, exactly balanced fields at the particles.
            ceiling_est = StressCorrelation(est.n_modes, eps=est.eps, mean=est.mean_mode, window=est.window,
                                            band=est.band, n_theta=est.n_theta, planes=(), finufft_opts={"nthreads": 1})
            ceiling_rng = np.random.default_rng(CEILING_SEED)
            # The force-network-ensemble null (stresscorr.fne): its draws' stresses ride on the frames.
            fne_est = StressCorrelation(est.n_modes, eps=est.eps, mean=est.mean_mode, window=est.window,
                                        band=est.band, n_theta=est.n_theta, planes=(), finufft_opts={"nthreads": 1})
        sample, stretch = conform_box(sample, first, position, first_position)
        max_stretch = max(max_stretch, stretch)
        est.compute(sample, reset=False)
        null_est.compute(shuffled_stresses(sample, null_rng), reset=False)
        if not band_list:
            grid_q = est.q
            modes = rules.band_modes(grid_q, first.spacing, est.band)
            if modes.size == 0:
                raise ValueError(f"no grid mode in the band q a in {est.band} (n_modes = {est.n_modes})")
            shell_idx, shell_of, shell_edges = shell_modes(grid_q, first.spacing)
            shell_q = grid_q.reshape(-1, first.dim)[shell_idx]
        band_list.append(est.correlations_at(modes, of="last"))
        null_list.append(null_est.correlations_at(modes, of="last"))
        n_shells = shell_edges.size - 1
        split_list.append(shell_sums(est.correlations_at(shell_idx, of="last"), shell_q, shell_of, n_shells))
        ceiling_est.compute(BalancedNetwork(sample).draw(ceiling_rng), reset=False)
        ceiling_list.append(shell_sums(ceiling_est.correlations_at(shell_idx, of="last"), shell_q, shell_of, n_shells))
        fne_list.append(_fne_values(fne_est, sample, modes, shell_idx, shell_q, shell_of, n_shells))
        gr.add(sample)
        count += 1
    if n_excluded:
        if est is None:
            raise InputError(f"no sample left to analyse: {screening.exclusions_text(n_excluded)}")
        emit(screening.exclusions_text(count + n_excluded, " and are left out of the averages"), log)
    if est is None:
        raise ValueError("no samples to analyse")
    names = notation(first.dim).correlation_names
    theta, profile, profile_stderr, cuts = np.zeros(0), {}, {}, {}
    if rules.stores == "profiles":
        prof = est.angular_profile()
        theta, profile, profile_stderr = prof.theta, dict(prof.values), dict(prof.stderr)
    else:
        for normal, prof in est.planar_cuts().items():
            label = "(" + "".join(str(int(round(v))) for v in normal) + ")"
            cuts[label] = {"normal": np.asarray(normal, dtype=float), "theta": prof.theta,
                           "mean": np.stack([prof.values[n] for n in names], -1),
                           "stderr": np.stack([prof.stderr[n] for n in names], -1)}
    qcuts = {float(r): (dict(p.values), dict(p.stderr)) for r, p in est.q_cuts().items()} if est.rings else {}
    fb = est.force_balance
    snapshot = {"positions": np.asarray(first.positions)}
    if first.radii is not None:
        snapshot["radii"] = np.asarray(first.radii)
    return AnalysisResult(
        q=grid_q,
        spacing=first.spacing,
        box=first.cell,
        n_particles=first.n_particles,
        n_particles_total=int(first.metadata.get("selections", [{"of": first.n_particles}])[0]["of"]),
        n_samples=est.n_samples,
        mean=est.mean,
        stderr=est.stderr,
        theta=theta,
        profile=profile,
        profile_stderr=profile_stderr,
        cuts=cuts,
        qcuts=qcuts,
        force_balance=float(fb.value),
        force_balance_stderr=float(fb.stderr),
        gr_r=gr.r,
        gr_g=gr.total / count,
        gr_length=float(gr.length),
        band=tuple(est.band),
        n_theta=est.n_theta,
        ring_half_width=est.ring_half_width,
        snapshot=snapshot,
        box_stretch=max_stretch,
        band_modes=modes,
        band_samples=np.stack(band_list),
        screening=screening.to_dict(),
        null={"seed": NULL_SEED, "band_samples": np.stack(null_list), **_fne_null(fne_list)},
        band_rule=band_rule,
        split={"edges": shell_edges, "counts": np.bincount(shell_of, minlength=shell_edges.size - 1),
               "samples": np.stack(split_list), "ceiling": np.stack(ceiling_list), "seed": CEILING_SEED},
    )


def _fne_values(est, sample: Sample, modes, shell_idx, shell_q, shell_of, n_shells) -> tuple | None:
    """The band values and shell sums of each force-network-ensemble draw of ``sample``
    (``metadata["fne_stress"]``, :mod:`stresscorr.fne`), or None without them."""
    stress = sample.metadata.get("fne_stress")
    if stress is None or len(stress) != sample.n_particles:
        return None
    band, shells = [], []
    for k in range(stress.shape[1]):
        est.compute(sample.replace(stress=stress[:, k], contacts=None, metadata={}))
        band.append(est.correlations_at(modes, of="last"))
        shells.append(shell_sums(est.correlations_at(shell_idx, of="last"), shell_q, shell_of, n_shells))
    return np.stack(band), np.stack(shells)


def _fne_null(values: list) -> dict[str, Any]:
    """``null`` entries of the force-network-ensemble draws: ``fne_band_samples`` ``(draws, S,
    n_band, n_corr)`` and ``fne_split`` ``(draws, S, n_shells, 2)``; none unless every sample has them."""
    if not values or any(v is None for v in values):
        return {}
    from .fne import FNE_SEED

    return {"fne_band_samples": np.stack([v[0] for v in values], axis=1),
            "fne_split": np.stack([v[1] for v in values], axis=1), "fne_seed": FNE_SEED}


class _PairDistributionSum:
    """The sum of the samples' g(r) on one r grid: the unit (the first g(r) peak) and the range are
    fixed by the first sample, so that every sample is histogrammed on the same grid."""

    def __init__(self, r_max: float):
        self.r_max = r_max
        self.length: float | None = None
        self.r = self.total = None

    def add(self, sample: Sample) -> None:
        from .correlation import pair_distribution

        if self.length is None:
            self.length = pair_distribution(sample, r_max=1.0, n_bins=1).length
            if sample.periodic:
                self.r_max = min(self.r_max, 0.49 * min(sample.cell.heights) / self.length)
        pd = pair_distribution(sample, r_max=self.r_max, n_bins=250, unit=self.length)
        if self.total is None:
            self.r, self.total = pd.r, np.zeros_like(pd.g)
        self.total = self.total + pd.g
