"""The main job: configuration -> samples -> correlations -> theory -> figures -> report.

Stages and what each leaves in the output directory ``DIR``:

``samples``      ``DIR/samples/sample_XXXX.npz`` (simulation: one atomic file per seed, with
                 its LAMMPS input and log; finished samples are never recomputed)
``correlations`` ``DIR/results.h5``: maps, profiles, q-cuts, g(r), force balance, theory
``figures``      ``DIR/figures/*.png`` and ``*.pdf``
``report``       ``DIR/summary.json`` and ``DIR/report.html``

Rerunning with the same ``DIR`` reuses every finished stage whose inputs did not change:
``DIR/stages.json`` records, per stage, a digest of the configuration and of the sample
files it consumed.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import platform
import sys
import time
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

import numpy as np

from .config import RunConfig
from .results import json_default
from .sample import Contacts, Sample
from .theory.notation import COMPONENTS

__all__ = ["AnalysisResult", "analyze_samples", "compare_with_theory", "run_pipeline"]

_NAMES = tuple(COMPONENTS)
_PAIRS = tuple(COMPONENTS.values())


def _log_default(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def _show_progress(progress: bool | None) -> bool:
    return sys.stderr.isatty() if progress is None else bool(progress)


def _digest(obj: Any) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()[:16]


def _write_json(path: Path, obj: Any) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(_finite_or_null(obj), indent=2, default=json_default, allow_nan=False) + "\n", encoding="utf-8")
    os.replace(tmp, path)


def _finite_or_null(obj: Any) -> Any:
    """NaN and infinities as JSON null (bare NaN is not valid JSON for strict parsers)."""
    if isinstance(obj, dict):
        return {k: _finite_or_null(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite_or_null(v) for v in obj]
    if isinstance(obj, (float, np.floating)) and not np.isfinite(obj):
        return None
    return obj


@functools.lru_cache(maxsize=1)
def versions() -> dict[str, str]:
    """Versions of the package and of the libraries that produce the numbers."""
    from importlib.metadata import PackageNotFoundError, version

    out = {"python": platform.python_version()}
    for name in ("stresscorr", "numpy", "scipy", "finufft", "lammps", "h5py", "matplotlib"):
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "not installed"
    return out


# ============================================================================ analysis
@dataclass
class AnalysisResult:
    """Everything measured from an ensemble of samples, on one q grid."""

    qx: np.ndarray
    qy: np.ndarray
    spacing: float
    box: tuple[float, float]
    n_particles: int
    n_samples: int
    mean: np.ndarray
    stderr: np.ndarray
    theta: np.ndarray
    profile: dict[str, np.ndarray]
    profile_stderr: dict[str, np.ndarray]
    qcuts: dict[float, tuple[dict[str, np.ndarray], dict[str, np.ndarray]]]
    force_balance: float
    force_balance_stderr: float
    gr_r: np.ndarray
    gr_g: np.ndarray
    gr_length: float
    band: tuple[float, float]
    n_theta: int
    ring_half_width: float
    snapshot: dict[str, np.ndarray] = field(default_factory=dict)
    box_stretch: float = 0.0
    #: Per-sample maps on the band modes, (n_samples, n_band, 6) in COMPONENTS order, for
    #: jackknife errors of fitted parameters.
    band_samples: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 6)))

    def to_tree(self) -> dict[str, Any]:
        return {
            "grid": {"qx": self.qx, "qy": self.qy, "spacing": self.spacing, "box": np.asarray(self.box)},
            "maps": {"mean": self.mean, "stderr": self.stderr},
            "profiles": {
                "theta": self.theta,
                "band": np.asarray(self.band),
                **{n: {"mean": self.profile[n], "stderr": self.profile_stderr[n]} for n in _NAMES},
            },
            "qcuts": {
                f"{r:g}": {n: {"mean": m[n], "stderr": e[n]} for n in _NAMES} for r, (m, e) in self.qcuts.items()
            },
            "qcut_values": np.array(sorted(self.qcuts)),
            "force_balance": {"ratio": self.force_balance, "stderr": self.force_balance_stderr},
            "pair_distribution": {"r": self.gr_r, "g": self.gr_g, "length": self.gr_length},
            "snapshot": self.snapshot,
            "counts": {"n_particles": self.n_particles, "n_samples": self.n_samples, "n_theta": self.n_theta},
            "ring_half_width": self.ring_half_width,
            "box_stretch": self.box_stretch,
            "band_samples": self.band_samples,
        }

    @classmethod
    def from_tree(cls, tree: dict[str, Any]) -> "AnalysisResult":
        cuts = {}
        for r in np.atleast_1d(tree["qcut_values"]):
            node = tree["qcuts"][f"{float(r):g}"]
            cuts[float(r)] = ({n: node[n]["mean"] for n in _NAMES}, {n: node[n]["stderr"] for n in _NAMES})
        prof = tree["profiles"]
        return cls(
            qx=tree["grid"]["qx"],
            qy=tree["grid"]["qy"],
            spacing=float(tree["grid"]["spacing"]),
            box=tuple(np.asarray(tree["grid"]["box"]).tolist()),
            n_particles=int(tree["counts"]["n_particles"]),
            n_samples=int(tree["counts"]["n_samples"]),
            mean=tree["maps"]["mean"],
            stderr=tree["maps"]["stderr"],
            theta=prof["theta"],
            profile={n: prof[n]["mean"] for n in _NAMES},
            profile_stderr={n: prof[n]["stderr"] for n in _NAMES},
            qcuts=cuts,
            force_balance=float(tree["force_balance"]["ratio"]),
            force_balance_stderr=float(tree["force_balance"]["stderr"]),
            gr_r=tree["pair_distribution"]["r"],
            gr_g=tree["pair_distribution"]["g"],
            gr_length=float(tree["pair_distribution"]["length"]),
            band=tuple(np.asarray(prof["band"]).tolist()),
            n_theta=int(tree["counts"]["n_theta"]),
            ring_half_width=float(tree["ring_half_width"]),
            snapshot=tree.get("snapshot", {}),
            box_stretch=float(tree.get("box_stretch", 0.0)),
            band_samples=np.asarray(tree.get("band_samples", np.zeros((0, 0, 6)))),
        )


def _window(option: str, samples_periodic: bool):
    if option == "auto":
        return None if samples_periodic else "hann"
    return None if option == "none" else option


#: Largest relative box difference between samples that is absorbed by rescaling.
BOX_TOLERANCE = 0.01


def _conform_box(sample: Sample, reference: Sample) -> tuple[Sample, float]:
    """``sample`` with its positions rescaled affinely onto the reference sample's box.

    One estimator needs one q grid. Samples prepared to a target pressure (amorphous
    packings) differ in box size by ~1e-3; stretching the positions by that much changes
    the correlations far less than their statistical error. Differences above
    :data:`BOX_TOLERANCE` are refused. Returns the sample and the relative stretch.
    """
    box = np.asarray(sample.box)
    ref = np.asarray(reference.box)
    stretch = float(np.max(np.abs(ref / box - 1.0)))
    if stretch == 0.0:
        return sample, 0.0
    if stretch > BOX_TOLERANCE:
        raise ValueError(
            f"sample box {tuple(box.tolist())} differs from the first sample's {tuple(ref.tolist())} by "
            f"{stretch:.2%} (> {BOX_TOLERANCE:.0%}): analyse samples of different boxes separately"
        )
    origin = np.asarray(sample.origin)
    positions = np.asarray(reference.origin) + (np.asarray(sample.positions) - origin) * (ref / box)
    areas = np.asarray(sample.areas) * float(np.prod(ref / box))
    contacts = sample.contacts
    if contacts is not None:
        contacts = Contacts(contacts.i, contacts.j, contacts.force, contacts.branch_i * (ref / box), contacts.branch_j * (ref / box))
    conformed = Sample(positions, sample.stress, reference.box, areas=areas, radii=sample.radii, contacts=contacts,
                       periodic=sample.periodic, origin=reference.origin, metadata=sample.metadata)
    return conformed, stretch


def analyze_samples(
    samples: Iterable[Sample],
    analysis: dict[str, Any],
    *,
    n_total: int | None = None,
    progress: bool | None = None,
) -> AnalysisResult:
    """Run the estimator, profiles, q-cuts, force balance and g(r) over ``samples``.

    ``analysis`` is the ``[analysis]`` table of a :class:`~stresscorr.config.RunConfig`.
    """
    from tqdm import tqdm

    from .correlation import StressCorrelation, pair_distribution

    est = None
    band_mask = None
    band_list: list[np.ndarray] = []
    max_stretch = 0.0
    gr_sum = None
    gr_length = None
    first = None
    count = 0
    bar = tqdm(samples, total=n_total, desc="correlations", unit="sample", disable=not _show_progress(progress), leave=False)
    for sample in bar:
        if est is None:
            first = sample
            width = analysis["q_cut_width"]
            if width == "auto":
                # Rings must hold whole modes: 0.6 grid steps either side of |q| a.
                width = 0.6 * 2 * np.pi * sample.spacing / min(sample.box)
            est = StressCorrelation(
                analysis["n_modes"],
                eps=analysis["eps"],
                mean=analysis["mean"],
                window=_window(analysis["window"], sample.periodic),
                source=analysis["source"],
                band=tuple(analysis["q_band"]),
                n_theta=analysis["n_theta"],
                rings=tuple(analysis["q_cuts"]),
                ring_half_width=width,
                # One finufft thread: bit-identical maps run to run (threaded spreading sums
                # in a varying order), and faster on small grids and shared cores.
                finufft_opts={"nthreads": 1},
            )
        sample, stretch = _conform_box(sample, first)
        max_stretch = max(max_stretch, stretch)
        est.compute(sample, reset=False)
        if band_mask is None:
            qa = np.hypot(est.qx, est.qy) * first.spacing
            band_mask = (qa > est.band[0]) & (qa <= est.band[1])
        band_list.append(_to_map6(est.last_sample_map)[band_mask])
        if gr_length is None:
            # The unit (first g(r) peak) and the range are fixed by the first sample, so that
            # every sample is histogrammed on the same r grid.
            gr_length = pair_distribution(sample, r_max=1.0, n_bins=1).length
            gr_rmax = analysis["gr_rmax"]
            if sample.periodic:
                gr_rmax = min(gr_rmax, 0.49 * min(sample.box) / gr_length)
        pd = pair_distribution(sample, r_max=gr_rmax, n_bins=250, unit=gr_length)
        if gr_sum is None:
            gr_r = pd.r
            gr_sum = np.zeros_like(pd.g)
        gr_sum = gr_sum + pd.g
        count += 1
    if est is None:
        raise ValueError("no samples to analyse")
    prof = est.angular_profile()
    cuts = {float(r): (dict(p.values), dict(p.stderr)) for r, p in est.q_cuts().items()} if est.rings else {}
    fb = est.force_balance
    snapshot = {"positions": np.asarray(first.positions)}
    if first.radii is not None:
        snapshot["radii"] = np.asarray(first.radii)
    return AnalysisResult(
        qx=est.qx,
        qy=est.qy,
        spacing=first.spacing,
        box=first.box,
        n_particles=first.n_particles,
        n_samples=est.n_samples,
        mean=est.mean,
        stderr=est.stderr,
        theta=prof.theta,
        profile=dict(prof.values),
        profile_stderr=dict(prof.stderr),
        qcuts=cuts,
        force_balance=float(fb.value),
        force_balance_stderr=float(fb.stderr),
        gr_r=gr_r,
        gr_g=gr_sum / count,
        gr_length=float(gr_length),
        band=tuple(est.band),
        n_theta=est.n_theta,
        ring_half_width=est.ring_half_width,
        snapshot=snapshot,
        box_stretch=max_stretch,
        band_samples=np.stack(band_list),
    )


# ============================================================================ theory
def _to_map6(C: np.ndarray) -> np.ndarray:
    return np.stack([C[..., a, b] for a, b in _PAIRS], axis=-1)


def _binned(map33: np.ndarray, res: AnalysisResult, qa_range: tuple[float, float]) -> dict[str, np.ndarray]:
    from .correlation import AngularBinning

    binning = AngularBinning(res.qx, res.qy, res.spacing, qa_range, res.n_theta)
    values = binning.apply(_to_map6(map33))
    return {n: values[:, k] for k, n in enumerate(_NAMES)}


def _normalised(profile: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    peak = float(np.nanmax(profile["xxxx"]))
    if not np.isfinite(peak) or peak <= 0:
        raise ValueError(f"cannot normalise the angular profile: max C_xxxx(theta) = {peak!r}")
    return {n: v / peak for n, v in profile.items()}


def compare_with_theory(res: AnalysisResult, theory: dict[str, Any], measured_tensor=None) -> dict[str, Any]:
    """Fit the configured model to the band of the measured maps; R^2 of the normalised profiles.

    The prediction is evaluated on the very q points of the measurement and binned in the
    same way, so both profiles average the same modes.
    """
    from .fitting import compare_profiles, fit_quartic, model_maps

    model = theory["model"]
    qa = np.hypot(res.qx, res.qy) * res.spacing
    lo, hi = res.band
    mask = (qa > lo) & (qa <= hi)
    stderr = res.stderr
    if not np.all(np.isfinite(stderr[mask])):
        # One sample: no scatter. Fall back to equal weights (chi2 then has no absolute meaning).
        stderr = np.ones_like(res.mean) * np.nanmax(np.abs(res.mean[mask]))
    fit = fit_quartic(res.qx, res.qy, res.mean, stderr, mask, model=model, noise=theory.get("noise", False))
    theory_map = model_maps(fit.coefficients, res.qx, res.qy, noise=fit.noise)
    theory_profile = _binned(theory_map, res, res.band)
    # Normalisation: both profiles are divided by the maximum of the *fitted* C_xxxx profile.
    # The paper divides the data by its own maximum, which is biased upwards by noise (by
    # 30% with 12 samples of 3600 particles, measured); that R^2 is reported as well.
    peak = float(np.nanmax(theory_profile["xxxx"]))
    if not np.isfinite(peak) or peak <= 0:
        raise ValueError(f"the fitted {model} model has max C_xxxx(theta) = {peak!r}; cannot normalise")
    measured_norm = {n: v / peak for n, v in res.profile.items()}
    theory_norm = {n: v / peak for n, v in theory_profile.items()}
    r2 = compare_profiles(measured_norm, theory_norm)
    r2_paper = compare_profiles(_normalised(res.profile), _normalised(theory_profile))
    def refit(mean_map):
        f = fit_quartic(res.qx, res.qy, mean_map, stderr, mask, model=model, noise=theory.get("noise", False))
        return {**f.derived, **f.params}

    jack = _jackknife(res, mask, refit)
    params: dict[str, float] = {}
    if model == "isotropic":
        params = {"gY (fitted amplitude)": fit.derived["gY"], "gY stderr": jack.get("gY", fit.derived_stderr["gY"])}
    elif model == "square":
        params = {
            "C_B/C_A (fitted shape)": fit.derived["C_B_over_C_A"],
            "C_B/C_A stderr": jack.get("C_B_over_C_A", fit.derived_stderr["C_B_over_C_A"]),
            "g/C_A (fitted amplitude)": fit.derived["g_over_C_A"],
            "g/C_A stderr": jack.get("g_over_C_A", fit.derived_stderr["g_over_C_A"]),
        }
    else:
        params = {k: v for k, v in fit.params.items() if not k.startswith("noise_")}
    if fit.noise is not None:
        params.update({f"white noise {n}": float(v) for n, v in zip(_NAMES, fit.noise)})
    measured = None
    if measured_tensor is not None:
        measured = _compare_measured_tensor(res, measured_tensor, stderr, mask)
        if model == "square" and measured_tensor is not None:
            measured["C_B/C_A from elastic constants"] = _square_shape_ratio(measured_tensor)
    return {
        "measured": measured,
        "model": model,
        "fit": fit,
        "theory_map": theory_map,
        "theory_profile": theory_profile,
        "theory_profile_normalised": theory_norm,
        "measured_profile_normalised": measured_norm,
        "measured_stderr_normalised": {n: res.profile_stderr[n] / peak for n in _NAMES},
        "r2": r2,
        "r2_mean": float(np.nanmean(list(r2.values()))),
        "r2_paper_normalisation": r2_paper,
        "stderr_method": "jackknife over samples" if jack else "least-squares covariance (no jackknife: fewer than 3 samples or no per-sample maps stored; underestimates)",
        "elastic_parameters": params,
        "chi2_reduced": fit.redchi,
        "dof": fit.dof,
    }


def _jackknife(res: AnalysisResult, mask: np.ndarray, fit: Callable[[np.ndarray], dict[str, float]]) -> dict[str, float]:
    """Jackknife standard errors (leave one sample out) of the numbers ``fit(mean_map)`` returns.

    The least-squares covariance treats every (q, component) point as independent, but
    C(q) = C(-q) and, for force-balanced stresses, all six components at one q come from
    the same |psi(q)|^2: it underestimates the errors 3.5-4x (measured on exact Airy
    fields). Resampling whole samples avoids any such assumption: on exact isotropic Airy
    fields (32 x 32 particles) the jackknife error of gY was 0.69x the observed scatter with
    8 samples and 1.6x with 20 (25-40 repetitions; the scatter of a ratio fit to exponential
    data is itself heavy-tailed). Needs >= 3 samples; returns {} otherwise.
    """
    band = res.band_samples
    n = band.shape[0]
    if n < 3 or band.shape[1] != int(mask.sum()):
        return {}
    total = band.sum(axis=0)
    values: list[dict[str, float]] = []
    for i in range(n):
        loo = (total - band[i]) / (n - 1)
        mean_map = res.mean.copy()
        for k, (a, b) in enumerate(_PAIRS):
            mean_map[..., a, b][mask] = loo[:, k]
            mean_map[..., b, a][mask] = loo[:, k]
        values.append(fit(mean_map))
    out = {}
    for key in values[0]:
        x = np.array([v[key] for v in values], dtype=float)
        out[key] = float(np.sqrt((n - 1) / n * np.sum((x - x.mean()) ** 2)))
    return out


def _square_shape_ratio(tensor) -> float:
    """``C_B / C_A`` of a tensor with square axes: ``(1/mu_s - 1/mu_p) 4 K mu_p / (K + mu_p)``."""
    v = tensor.voigt
    K = 0.25 * (v[0, 0] + v[1, 1] + 2 * v[0, 1])
    mu_p = 0.25 * (v[0, 0] + v[1, 1] - 2 * v[0, 1])
    mu_s = v[2, 2]
    return float((1 / mu_s - 1 / mu_p) * 4 * K * mu_p / (K + mu_p))


def _compare_measured_tensor(res: AnalysisResult, tensor, stderr: np.ndarray, mask: np.ndarray) -> dict[str, Any]:
    """The prediction with independently measured elastic constants: only g is fitted."""
    from .fitting import compare_profiles, fit_quartic, model_maps, theory_coefficients

    base = theory_coefficients(tensor)
    fit = fit_quartic(res.qx, res.qy, res.mean, stderr, mask, model="scaled", base=base)
    jack = _jackknife(res, mask, lambda m: fit_quartic(res.qx, res.qy, m, stderr, mask, model="scaled", base=base).derived)
    theory_profile = _binned(model_maps(fit.coefficients, res.qx, res.qy), res, res.band)
    peak = float(np.nanmax(theory_profile["xxxx"]))
    r2 = compare_profiles({n: v / peak for n, v in res.profile.items()}, {n: v / peak for n, v in theory_profile.items()})
    return {
        "g": fit.derived["g"],
        "g_stderr": jack.get("g", fit.derived_stderr["g"]),
        "r2": r2,
        "r2_mean": float(np.nanmean(list(r2.values()))),
        "chi2_reduced": fit.redchi,
    }


def measured_elastic_tensor(config: RunConfig, out_dir: Path, seed: int, log: Callable[[str], None]):
    """Elastic constants of sample ``seed`` (cached in ``DIR/elastic/elastic.json``)."""
    from .samples.elastic import measure_elastic_constants
    from .theory import ElasticTensor

    path = out_dir / "elastic" / "elastic.json"
    amplitudes = list(config.theory["elastic_amplitudes"])
    key = _digest([config.simulation, seed, amplitudes])
    try:
        cached = json.loads(path.read_text())
        if cached.get("key") == key:
            log(f"stresscorr: elastic constants up to date, reusing {path}")
            c = cached["constants"]
            return ElasticTensor.rectangular(c["C11"], c["C22"], c["C12"], c["C66"]), cached
    except (FileNotFoundError, json.JSONDecodeError, KeyError):
        pass
    log(f"stresscorr: measuring elastic constants of sample 0 (seed {seed}), {len(amplitudes)} amplitude(s)")
    result = measure_elastic_constants(config.simulation_config(), seed, out_dir / "elastic", amplitudes=amplitudes)
    constants = {"C11": result.C11, "C22": result.C22, "C12": result.C12, "C66": result.C66}
    record = {
        "key": key,
        "seed": seed,
        "amplitudes": amplitudes,
        "constants": constants,
        "bulk_modulus": result.bulk_modulus,
        "mu_p": 0.5 * (result.C11 - result.C12),
        "mu_s": result.C66,
        "linearity": result.linearity(),
        "asymmetry": {str(k): v for k, v in result.asymmetry.items()},
        "control_stress": result.control_stress,
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    _write_json(path, record)
    return ElasticTensor.rectangular(**constants), json.loads(path.read_text())


# ============================================================================ figures
FIGURES = {
    "structure": ("pair_distribution.png", "Pair distribution g(r) in units of the nearest-neighbour distance, and a snapshot of the first sample."),
    "maps": ("correlation_maps.png", "Measured C_ijkl(q_x a, q_y a), ensemble mean, normalised by the maximum of C_xxxx; pinch points at q = 0."),
    "profiles": ("angular_profiles.png", "Angular profiles over the low-|q| band (points: ensemble mean with standard errors) against elasticity theory (lines)."),
    "qcuts": ("qcuts.png", "(a) C_xyxy(q) with the rings of the cuts; (b) C_xyxy(theta) at fixed |q| a against theory (dashed)."),
    "theory_maps": ("theory_maps.png", "The fitted prediction of elasticity theory on the same q grid."),
}


def make_figures(res: AnalysisResult, cmp: dict[str, Any], fig_dir: Path, *, title: str) -> list[Path]:
    from .plotting import plot_angular_profiles, plot_correlation_maps, plot_pair_distribution, plot_qcuts, save_figure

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
    scale = float(np.nanmax(cmp["theory_map"][..., 0, 0]))
    if not cmp["r2_mean"] > 0.5:
        window = (np.abs(qx_a) <= qmax) & (np.abs(qy_a) <= qmax)
        scale = float(np.nanpercentile(maps["xxxx"][window], 99))
    fig = plot_correlation_maps(qx_a, qy_a, maps, title=f"{title}: measured ({res.n_samples} samples)", qmax=qmax, scale=scale, circles=[res.band[1]])
    written += save_figure(fig, fig_dir / "correlation_maps")
    theta_fine = np.linspace(0, 2 * np.pi, 721)
    from .fitting import model_maps

    fine = model_maps(cmp["fit"].coefficients, np.cos(theta_fine), np.sin(theta_fine), noise=cmp["fit"].noise)
    fine_prof = {n: fine[:, a, b] for n, (a, b) in COMPONENTS.items()}
    peak_binned = float(np.nanmax(cmp["theory_profile"]["xxxx"]))
    fine_norm = {n: v / peak_binned for n, v in fine_prof.items()}
    measured = {n: (cmp["measured_profile_normalised"][n], cmp["measured_stderr_normalised"][n]) for n in _NAMES}
    r2, ylabel = cmp["r2"], r"$C(\theta) / \max C^{\rm fit}_{xxxx}$"
    if not cmp["r2_mean"] > 0.5:
        # The fitted amplitude means little when the shape is wrong: show each curve
        # divided by its own maximum (the paper's normalisation) and that R^2.
        own = float(np.nanmax(res.profile["xxxx"]))
        measured = {n: (res.profile[n] / own, res.profile_stderr[n] / own) for n in _NAMES}
        r2, ylabel = cmp["r2_paper_normalisation"], r"$C(\theta) / \max C_{xxxx}$"
    fig = plot_angular_profiles(
        res.theta, measured, (theta_fine, fine_norm), r2=r2, ylabel=ylabel,
        theory_label="elasticity theory" + (" + white noise (fitted)" if cmp["fit"].noise is not None else ""),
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
    tmaps = {n: cmp["theory_map"][..., a, b] for n, (a, b) in COMPONENTS.items()}
    fig = plot_correlation_maps(qx_a, qy_a, tmaps, title=f"{title}: elasticity theory ({cmp['model']}, fitted)", qmax=qmax, scale=scale)
    written += save_figure(fig, fig_dir / "theory_maps")
    return written


# ============================================================================ driver
class _Stages:
    """Per-stage digests in ``DIR/stages.json`` (a stage is reused when its digest matches)."""

    def __init__(self, out_dir: Path):
        self.path = out_dir / "stages.json"
        try:
            self.done = json.loads(self.path.read_text())
        except (FileNotFoundError, json.JSONDecodeError):
            self.done = {}

    def fresh(self, stage: str, digest: str, outputs: Sequence[Path]) -> bool:
        return self.done.get(stage) == digest and all(p.exists() for p in outputs)

    def mark(self, stage: str, digest: str) -> None:
        self.done[stage] = digest
        _write_json(self.path, self.done)

    def unmark(self, stage: str) -> None:
        """Forget a stage before recomputing it, so that a run killed halfway never pairs
        the old digest with new (or half-written) outputs."""
        if self.done.pop(stage, None) is not None:
            _write_json(self.path, self.done)

    def key(self, stage: str) -> str:
        return self.done.get(stage, "none")


def _sample_digest(samples: Sequence[Sample]) -> str:
    h = hashlib.sha256()
    for s in samples:
        for arr in (s.positions, s.stress, s.areas, np.asarray(s.box), np.asarray(s.origin)):
            h.update(np.ascontiguousarray(arr, dtype=float).tobytes())
        h.update(b"p" if s.periodic else b"b")
    return h.hexdigest()[:16]


def _file_digest(paths: Sequence[Path]) -> list[str]:
    out = []
    for p in paths:
        h = hashlib.sha256()
        with open(p, "rb") as f:
            for chunk in iter(lambda: f.read(1 << 20), b""):
                h.update(chunk)
        out.append(h.hexdigest()[:16])
    return out


def _simulated_samples(config: RunConfig, out_dir: Path, progress: bool | None, log: Callable[[str], None]):
    from .io.npz import load_sample
    from .samples.ensemble import run_ensemble

    sim = config.simulation_config()
    seeds = config.seeds()
    result = run_ensemble(
        sim, seeds, out_dir, workers=config.run["workers"], progress=_show_progress(progress), log=log
    )
    failed = [
        {"index": f.index, "seed": f.seed, "kind": f.kind, "error": f.message, "log": f.log_path} for f in result.failed
    ]
    if not result.paths:
        first = failed[0]["error"] if failed else "no sample selected"
        raise RuntimeError(f"no finished sample to analyse ({len(failed)} failed); first error: {first}")
    return [Path(p) for p in result.paths], load_sample, failed, seeds


def load_data_frames(config: RunConfig) -> list[Sample]:
    """The frames of ``[data]``, read with the format's reader."""
    from .io.readers import load_frames

    d = config.data
    if d["format"] == "npz":
        from .io.npz import load_sample

        frames = [load_sample(p) for p in d["paths"]]
        return _select_frames(frames, d)
    options = {}
    if d["px_to_m"] is not None:
        options["px_to_m"] = d["px_to_m"]
    if d["frames"] is not None:
        options["frames"] = d["frames"]
    return _select_frames(load_frames(d["paths"], format=d["format"], **options), d)


def _select_frames(frames: list[Sample], d: dict[str, Any]) -> list[Sample]:
    """Apply the ``[data]`` selections (walls of bounded samples, psi_6 crystalline regions)."""
    if d["exclude_walls"] or d["crystal_threshold"] is not None:
        from .domains import select_crystalline, select_interior

        out = []
        for frame in frames:
            if d["exclude_walls"] and not frame.periodic:
                frame = select_interior(frame, margin=d["wall_margin"] * frame.spacing)
            if d["crystal_threshold"] is not None:
                frame = select_crystalline(frame, threshold=d["crystal_threshold"])
            out.append(frame)
        frames = out
    return frames


def run_pipeline(
    config: RunConfig,
    out_dir: str | Path,
    *,
    progress: bool | None = None,
    log: Callable[[str], None] = _log_default,
    samples: Sequence[Sample] | None = None,
) -> dict[str, Any]:
    """Run every stage; return the summary (also written to ``DIR/summary.json``).

    ``samples`` bypasses the sample stage (analyse these samples instead).
    """
    from .results import read_tree, write_tree

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    stages = _Stages(out_dir)
    timings: dict[str, float] = {}
    failed: list[dict] = []
    seeds: list[int] = []

    t0 = time.perf_counter()
    elastic_seed = None
    if samples is not None:
        sample_list = list(samples)
        inputs_digest = _sample_digest(sample_list)
        sample_iter, n_total = sample_list, len(sample_list)
    elif config.run["source"] == "simulation":
        paths, loader, failed, seeds = _simulated_samples(config, out_dir, progress, log)
        inputs_digest = _digest(_file_digest(paths))
        sample_iter, n_total = (loader(p) for p in paths), len(paths)
        elastic_seed = seeds[int(paths[0].stem.split("_")[-1])]  # the first *finished* sample
        if failed:
            log(f"stresscorr: {len(failed)} of {len(seeds)} samples failed (see summary.json); analysing {len(paths)}")
    else:
        # Frames are read only if the correlations must be computed (reading and the psi_6
        # selection can take longer than the check).
        paths = [Path(p) for p in config.data["paths"]]
        if not all(path.is_file() for path in paths):
            load_data_frames(config)  # the reader's own error: wrong number of files, missing file
        inputs_digest = _digest([config.data, _file_digest(paths)])

        def frames():
            yield from load_data_frames(config)

        sample_iter, n_total = frames(), None
    timings["samples"] = time.perf_counter() - t0
    if config.run["source"] == "simulation" and samples is None:
        system = config.simulation_config().system
    else:
        system = config.run["name"]

    results_path = out_dir / "results.h5"
    digest = _digest([config.analysis, inputs_digest, versions()["stresscorr"]])
    t0 = time.perf_counter()
    if stages.fresh("correlations", digest, [results_path]):
        log(f"stresscorr: correlations up to date, reusing {results_path}")
        res = AnalysisResult.from_tree(read_tree(results_path))
    else:
        stages.unmark("correlations")
        res = analyze_samples(sample_iter, config.analysis, n_total=n_total, progress=progress)
        # Saved before anything else can fail: the maps are the expensive part.
        write_tree(results_path, res.to_tree(), attrs=_provenance(config, seeds, system))
        stages.mark("correlations", digest)
    timings["correlations"] = time.perf_counter() - t0

    elastic = None
    if config.theory["measure_elastic"] and elastic_seed is not None:
        t0 = time.perf_counter()
        elastic = measured_elastic_tensor(config, out_dir, elastic_seed, log)
        timings["elastic"] = time.perf_counter() - t0
    return finish_run(config, out_dir, res, seeds=seeds, failed=failed, timings=timings, log=log,
                      system=system, elastic=elastic)


def _provenance(config: RunConfig, seeds: Sequence[int], system: str) -> dict[str, Any]:
    return {"stresscorr_version": versions()["stresscorr"], "config": config.to_dict(), "seeds": list(seeds),
            "system": system}


def finish_run(
    config: RunConfig,
    out_dir: str | Path,
    res: AnalysisResult,
    *,
    seeds: Sequence[int] = (),
    failed: Sequence[dict] = (),
    timings: dict[str, float] | None = None,
    log: Callable[[str], None] = _log_default,
    system: str | None = None,
    force_figures: bool = False,
    elastic: tuple | None = None,
) -> dict[str, Any]:
    """Theory comparison, figures, ``summary.json`` and ``report.html`` for an analysis
    already saved in ``DIR/results.h5``."""
    from .results import write_tree

    out_dir = Path(out_dir)
    stages = _Stages(out_dir)
    timings = dict(timings or {})
    results_path = out_dir / "results.h5"
    seeds = list(seeds)
    failed = list(failed)
    system = system or config.run["name"]
    t0 = time.perf_counter()
    cmp = compare_with_theory(res, config.theory, measured_tensor=None if elastic is None else elastic[0])
    timings["theory"] = time.perf_counter() - t0
    theory_digest = _digest([stages.key("correlations"), config.theory, None if elastic is None else elastic[1].get("key")])
    if not stages.fresh("theory", theory_digest, [results_path]):
        stages.unmark("theory")
        tree = res.to_tree()
        tree["theory"] = {
            "model": cmp["model"],
            "coefficients": cmp["fit"].coefficients,
            "maps": cmp["theory_map"],
            **{n: {"profile": cmp["theory_profile"][n]} for n in _NAMES},
        }
        write_tree(results_path, tree, attrs=_provenance(config, seeds, system))
        stages.mark("theory", theory_digest)

    t0 = time.perf_counter()
    fig_dir = out_dir / "figures"
    fig_digest = _digest([theory_digest, config.run["name"]])
    fig_paths = [fig_dir / name for name, _ in FIGURES.values()]
    title = config.run["name"]
    if force_figures or not stages.fresh("figures", fig_digest, [p for p in fig_paths if p.name != "qcuts.png" or res.qcuts]):
        stages.unmark("figures")
        make_figures(res, cmp, fig_dir, title=title)
        stages.mark("figures", fig_digest)
    else:
        log("stresscorr: figures up to date")
    timings["figures"] = time.perf_counter() - t0

    summary = {
        "system": system,
        "name": config.run["name"],
        "n_particles": res.n_particles,
        "n_samples": res.n_samples,
        "n_failed": len(failed),
        "failed_samples": failed,
        "force_balance_ratio": res.force_balance,
        "force_balance_stderr": res.force_balance_stderr,
        "force_balance_reference": 0.5,
        "theory_model": cmp["model"] + (" + white noise" if cmp["fit"].noise is not None else ""),
        "theory_r2": cmp["r2"],
        "theory_r2_mean": cmp["r2_mean"],
        "theory_r2_paper_normalisation": cmp["r2_paper_normalisation"],
        "theory_chi2_reduced": cmp["chi2_reduced"],
        "theory_dof": cmp["dof"],
        "elastic_parameters": cmp["elastic_parameters"],
        "elastic_parameters_origin": "fitted to the measured maps in the band; errors: " + cmp["stderr_method"],
        "elastic_constants_measured": None if elastic is None else {
            k: elastic[1][k] for k in ("constants", "bulk_modulus", "mu_p", "mu_s", "linearity", "seed", "amplitudes")
        },
        "measured_tensor_comparison": cmp["measured"],
        "q_band": list(res.band),
        "spacing": res.spacing,
        "box": list(res.box),
        "box_stretch_max": res.box_stretch,
        "stresscorr_version": versions()["stresscorr"],
        "versions": dict(versions()),
        "config": config.to_dict(),
        "seeds": seeds,
        "timings": timings,
        "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
    }
    from .report import write_report

    t0 = time.perf_counter()
    write_report(out_dir, summary, FIGURES)
    timings["report"] = time.perf_counter() - t0
    _write_json(out_dir / "summary.json", summary)
    return summary


def _load_elastic(out_dir: Path):
    """The elastic constants cached by an earlier run, or None."""
    from .theory import ElasticTensor

    try:
        record = json.loads((out_dir / "elastic" / "elastic.json").read_text())
        c = record["constants"]
        return ElasticTensor.rectangular(c["C11"], c["C22"], c["C12"], c["C66"]), record
    except (FileNotFoundError, json.JSONDecodeError, KeyError):
        return None


def _known_keys(raw: dict[str, Any], log: Callable[[str], None]) -> dict[str, Any]:
    """A stored configuration without the keys this version no longer knows (said in the log)."""
    from .config import SCHEMA
    from .samples.config import SimulationConfig

    allowed = {table: set(keys) for table, keys in SCHEMA.items()}
    allowed["simulation"] = set(SimulationConfig.allowed_keys())
    out = {}
    for table, values in raw.items():
        if table not in allowed or not isinstance(values, dict):
            log(f"stresscorr: ignoring [{table}] of the stored configuration (unknown to this version)")
            continue
        dropped = sorted(set(values) - allowed[table])
        if dropped:
            log(f"stresscorr: ignoring [{table}] {', '.join(dropped)} of the stored configuration (unknown to this version)")
        out[table] = {k: v for k, v in values.items() if k in allowed[table]}
    return out


def report_from_directory(out_dir: str | Path, *, log: Callable[[str], None] = _log_default) -> dict[str, Any]:
    """Redo the theory comparison, figures and report of a finished run from ``DIR/results.h5``."""
    from .config import parse_config
    from .results import read_tree

    out_dir = Path(out_dir)
    path = out_dir / "results.h5"
    if not path.exists():
        raise FileNotFoundError(f"{path}: no results; run 'stresscorr run' or 'stresscorr analyze' first")
    tree = read_tree(path)
    try:
        config = parse_config(_known_keys(tree["config"], log), source=str(path))
        res = AnalysisResult.from_tree(tree)
    except KeyError as exc:
        raise ValueError(f"{path}: not a stresscorr result file (missing {exc})") from None
    previous = {}
    try:
        previous = json.loads((out_dir / "summary.json").read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        pass
    elastic = _load_elastic(out_dir) if config.theory["measure_elastic"] else None
    return finish_run(config, out_dir, res, seeds=tree.get("seeds", []), failed=previous.get("failed_samples", []),
                      timings=previous.get("timings"), log=log, force_figures=True,
                      system=tree.get("system"), elastic=elastic)
