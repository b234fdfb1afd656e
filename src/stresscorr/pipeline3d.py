"""The main job's stages after the samples, for 3D samples: correlations, theory, figures, report.

:func:`stresscorr.pipeline.run_pipeline` hands its samples here when they are 3D (a 3D system, or
data files whose reader gives 3D frames); the samples stage, the lock, the stage records
(``DIR/stages.json``) and the resumption rules are the 2D pipeline's. What differs:

``correlations``  ``DIR/results.h5``: the band modes of every sample and of its shuffled null,
                  the mean map on three planes of the grid, the force balance
                  (:class:`~stresscorr.analysis3d.Analysis3DResult`)
``theory``        the 3D models fitted on equal-solid-angle bins of the band, the best by AIC,
                  jackknife errors, the null (:mod:`stresscorr.comparison3d`)
``figures``       slices through q space, maps on the sphere, profiles on planar cuts
                  (:mod:`stresscorr.plotting3d`)
``report``        ``DIR/summary.json`` (``theory_r2`` with the 21 components ``xxxx`` ...
                  ``xzxy``, ``theory_r2_mean``, its jackknife error, the null, the fits) and
                  ``DIR/report.html``
"""

from __future__ import annotations

import html
import time
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

import numpy as np

from .analysis3d import NAMES, Analysis3DResult, analyze_samples_3d
from .comparison3d import Comparison3D, compare_3d
from .results import digest, read_tree, versions, write_json, write_tree
from .screening import Screening

__all__ = ["FIGURES_3D", "run_3d_stages"]

#: The 3D figures: key -> (png name, caption).
FIGURES_3D = {
    "slices": ("slices.png", "Slices through q space (q_z = 0 and the (110) plane) of six components, "
                             "measured (top) and the best model (bottom), in units of q a."),
    "sphere": ("sphere.png", "The band's angular bins on the sphere (Mollweide projection; the lower "
                             "hemisphere is the mirror q -> -q of the measured upper one), measured and best model."),
    "profiles": ("profiles.png", "The band on three planar cuts, (001), (110) and (111): C against the angle psi in "
                                 "the plane, measured (points, standard errors) and the best model binned on the same "
                                 "modes (lines)."),
}


def _theory_on_grid(res: Analysis3DResult, cmp: Comparison3D) -> np.ndarray:
    """The best fit on the grid of ``res``, ``(M, M, M, 21)`` (0 at ``q = 0``)."""
    fit = cmp.fits[cmp.best]
    flat = res.q_grid.reshape(3, -1).T
    values = np.zeros((flat.shape[0], len(NAMES)))
    nonzero = np.sum(flat * flat, axis=1) > 0
    values[nonzero] = fit.params[0] * fit.model.unit_prediction(flat[nonzero], fit.params[1:])
    return values.reshape(res.grid_mean.shape)


def run_3d_stages(
    config, out_dir: Path, stages, sample_iter: Iterable, *, n_total: int | None, inputs_digest: str,
    seeds: Sequence[int], failed: Sequence[dict], timings: dict[str, float], system: str,
    progress: bool | None, log: Callable[[str], None], screening: Screening, elastic_seed: int | None = None,
) -> dict[str, Any]:
    """The 3D stages (module docstring); returns the summary."""
    from .pipeline import _provenance

    results_path = out_dir / "results.h5"
    corr_digest = digest([config.analysis, inputs_digest, versions()["stresscorr"], "3d"])
    t0 = time.perf_counter()
    res = None
    if stages.fresh("correlations", corr_digest, [results_path]):
        log(f"stresscorr: correlations up to date, reusing {results_path}")
        res = Analysis3DResult.from_tree(read_tree(results_path)["analysis3d"])
    if res is None:
        stages.unmark("correlations")
        res = analyze_samples_3d(sample_iter, config.analysis, n_total=n_total, progress=progress, log=log,
                                 screening=screening)
        write_tree(results_path, {"analysis3d": res.to_tree()}, attrs=_provenance(config, seeds, system))
        stages.mark("correlations", corr_digest, [results_path])
    timings["correlations"] = time.perf_counter() - t0

    elastic = None
    if config.theory["measure_elastic"] and elastic_seed is not None:
        from .elastic_cache import measured_elastic_tensor

        t0 = time.perf_counter()
        elastic = measured_elastic_tensor(config, out_dir, elastic_seed, log)
        timings["elastic"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    cmp = compare_3d(res, tensor=None if elastic is None else elastic[0])
    timings["theory"] = time.perf_counter() - t0

    from .samples.ensemble import sample_runs

    runs = sample_runs(out_dir, seeds) if seeds and config.run["source"] == "simulation" else []
    for r in runs:
        r.pop("convergence", None)

    t0 = time.perf_counter()
    fig_dir = out_dir / "figures"
    fig_digest = digest([stages.key("correlations"), "3d-figures", cmp.best, None if elastic is None else elastic[1]["key"]])
    expected = [fig_dir / name for name, _ in FIGURES_3D.values()]
    if not stages.fresh("figures", fig_digest, expected):
        stages.unmark("figures")
        written = make_figures_3d(res, cmp, fig_dir, title=config.run["name"])
        stages.mark("figures", fig_digest, written)
    else:
        log("stresscorr: figures up to date")
    timings["figures"] = time.perf_counter() - t0

    summary = {
        "system": system,
        "name": config.run["name"],
        "n_particles": res.n_particles,
        "n_particles_analysed": res.n_particles,
        "n_samples": res.n_samples,
        "n_failed": len(failed),
        "failed_samples": list(failed),
        **Screening.from_dict(res.screening).to_dict(),
        "force_balance_ratio": res.force_balance,
        "force_balance_stderr": res.force_balance_stderr,
        "force_balance_reference": 1.0 / 3.0,
        **cmp.summary(),
        "elastic_constants_measured": None if elastic is None else {
            k: elastic[1][k] for k in ("voigt", "cubic", "asymmetry", "linearity", "seed", "amplitudes",
                                         "simulation_overrides", "n_particles") if k in elastic[1]},
        "q_band": list(res.band),
        "n_band_modes": int(res.band_q.shape[0]),
        "spacing": res.spacing,
        "box": list(res.box),
        "stresscorr_version": versions()["stresscorr"],
        "versions": dict(versions()),
        "config": config.to_dict(),
        "seeds": list(seeds),
        "sample_steps": runs,
        "timings": timings,
        "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
    }
    t0 = time.perf_counter()
    write_report_3d(out_dir, summary)
    timings["report"] = time.perf_counter() - t0
    write_json(out_dir / "summary.json", summary)
    return summary


def make_figures_3d(res: Analysis3DResult, cmp: Comparison3D, fig_dir: Path, *, title: str) -> list[Path]:
    """Draw :data:`FIGURES_3D` into ``fig_dir``; returns the PNG paths."""
    from . import plotting
    from .correlation.estimator import _longest_edge
    from .correlation.profiles import PlanarBinning
    from .box import Box

    fig_dir.mkdir(parents=True, exist_ok=True)
    theory = _theory_on_grid(res, cmp)
    label = "theory"
    model = cmp.fits[cmp.best].model.label
    paths = []

    def save(fig, stem):
        return [p for p in plotting.save_figure(fig, fig_dir / stem, formats=("png",)) if p.suffix == ".png"]

    qx, qy, qz = res.q_grid
    fig = plotting.plot_q_slices(qx, qy, qz, res.grid_mean, theory, spacing=res.spacing,
                                 labels=("measured", label), title=f"{title}: slices through q space (theory: {model})")
    paths += save(fig, "slices")
    measured, predicted = {}, {}
    for k, n in enumerate(NAMES):
        edges, theta, phi, measured[n] = cmp.bins.full_sphere(cmp.binned[:, k])
        predicted[n] = cmp.bins.full_sphere(cmp.fits[cmp.best].predicted[:, k])[3]
    fig = plotting.plot_sphere_maps(theta, phi, measured, predicted, theta_edges=edges, labels=("measured", label),
                                    title=f"{title}: band {res.band[0]:g} < |q| a <= {res.band[1]:g} on the sphere (theory: {model})")
    paths += save(fig, "sphere")
    # the theory on the planar cuts: the best fit binned on the same modes as the measurement
    q = tuple(res.q_grid)
    half_width = 0.5 * 2.0 * np.pi / _longest_edge(Box(res.box))
    cuts, theory_cuts, stderr, psi = {}, {}, {}, None
    for name, cut in res.cuts.items():
        binning = PlanarBinning(q, res.spacing, res.band, len(cut["psi"]), cut["normal"], half_width)
        th = binning.apply_map(theory)
        psi = cut["psi"]
        cuts[name] = {n: cut["mean"][:, k] for k, n in enumerate(NAMES)}
        stderr[name] = {n: cut["stderr"][:, k] for k, n in enumerate(NAMES)}
        theory_cuts[name] = {n: th[:, k] for k, n in enumerate(NAMES)}
    if cuts:
        fig = plotting.plot_planar_cuts(psi, cuts, theory_cuts, stderr=stderr, title=f"{title}: planar cuts of the band (theory: {model})")
        paths += save(fig, "profiles")
    return paths


def _fmt(entry: dict | None, digits: int = 3) -> str:
    if not entry or entry.get("value") is None:
        return "-"
    v, e = entry["value"], entry.get("stderr")
    return f"{v:.{digits}g}" + (f" &plusmn; {e:.2g}" if e is not None and np.isfinite(e) else "")


def write_report_3d(run_dir: Path, s: dict[str, Any]) -> Path:
    """``run_dir/report.html`` of a 3D run: the scores, the fits, the figures."""
    from .report import _CSS

    esc = html.escape
    parts = [f"<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'><title>stresscorr report: {esc(str(s['system']))}"
             f"</title><style>{_CSS}</style></head><body>",
             f"<h1>Stress-stress correlations in 3D: {esc(str(s['system']))}</h1>",
             f"<p class='small'>stresscorr {esc(str(s['stresscorr_version']))} &middot; {s['n_particles']} particles "
             f"&middot; {s['n_samples']} samples" + (f" ({s['n_failed']} failed)" if s.get("n_failed") else "")
             + f" &middot; {esc(str(s['created']))}</p>",
             "<h2>Agreement with elasticity theory</h2>"]
    r2e = s.get("theory_r2_mean_stderr")
    bins = s["angular_bins"]
    parts.append(
        f"<p>Best model (lowest AIC): <b>{esc(s['models'][s['theory_model']]['label'])}</b>. Mean R&sup2; over the 21 "
        f"components: <b>{s['theory_r2_mean']:.3f}</b>" + (f" &plusmn; {r2e:.3f}" if r2e is not None else "")
        + f" (null, shuffled stresses: {s['theory_r2_null_mean']:.3g}). Band {s['q_band'][0]:g} &lt; |q| a &le; "
        f"{s['q_band'][1]:g}: {s['n_band_modes']} independent modes in {bins['n_polar']} x {bins['n_azimuth']} "
        f"equal-solid-angle bins ({bins['modes_per_bin']:.1f} modes per bin). Force-balance ratio "
        f"{s['force_balance_ratio']:.2g} (0 transverse, 1/3 white noise).</p>")
    parts.append("<table><tr><th>model</th><th>AIC</th><th>mean R&sup2;</th><th>parameters</th></tr>")
    for name, m in s["models"].items():
        params = ", ".join(f"{k} = {v:.4g}" + (f" &plusmn; {m['stderr'][k]:.2g}" if k in m.get("stderr", {}) else "")
                           + (" (at its bound)" if k in m.get("at_bounds", ()) else "") for k, v in m["params"].items())
        parts.append(f"<tr><td>{esc(m['label'])}</td><td>{m['aic']:.1f}</td><td>{m['theory_r2_mean']:.3f}</td>"
                     f"<td>{params}</td></tr>")
    parts.append("</table>")
    parts.append("<p>R&sup2; of the best model, per component:</p><table>")
    for k in range(0, len(NAMES), 7):
        row = NAMES[k:k + 7]
        parts.append("<tr>" + "".join(f"<th>{n}</th>" for n in row) + "</tr><tr>"
                     + "".join(f"<td>{s['theory_r2'][n]:.3f}</td>" for n in row) + "</tr>")
    parts.append("</table>")
    for key, (name, caption) in FIGURES_3D.items():
        parts.append(f"<figure><img src='figures/{name}' alt='{esc(key)}' style='max-width:100%'>"
                     f"<figcaption>{esc(caption)}</figcaption></figure>")
    parts.append("</body></html>")
    path = run_dir / "report.html"
    path.write_text("\n".join(parts), encoding="utf-8")
    return path
