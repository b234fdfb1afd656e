"""The paper's experiments in silico against their periodic counterparts: what the walls, the
window and the psi_6 mask cost in R^2 and in error bars; and the paper's g(r) figure.

Runs (each resumable: an existing run directory is reused, stage by stage):

* ``AE``  ``experiment-amorphous`` (walled, compressed, interior domain, Hann window);
* ``TLE`` ``experiment-triangular`` (walled crystal in a shell, interior, psi_6 mask, window);
* ``AS``  the periodic amorphous counterpart: ``paper-amorphous`` with the AE's disc count and samples;
* ``TLS`` the periodic triangular counterpart: ``paper-triangular`` at the TLE crystal's size
  (48 x 60 = 2,880 discs) and samples;
* ``SLS`` ``paper-square`` at 40 x 40, 2 samples (for the g(r) figure only).

The cost is decomposed by re-analysing the same samples:

* ``periodic``: the periodic run as it is (no window, its own band);
* ``periodic, replica's band``: the same with the replica's band and mean subtraction;
* ``+ window``: the periodic samples seen as bounded data, through the replica's analysed square
  (a centred square of the replica's interior size, or the whole box if smaller; Hann window, the
  replica's band and mean): what the finite domain and its window cost;
* ``replica, no mask`` (TLE only): the walled samples without the psi_6 mask;
* ``replica``: the preset as it runs (walls, compression, interior, window, mask).

Each row: ``theory_r2_mean`` and its jackknife error, the median relative error bar of the
angular profiles in the band (``stderr / |mean|`` of C_xxxx(theta)), and the particles analysed.
``python benchmarks/experiments_in_silico.py --out runs/experiments`` (about 30 minutes on 2 cores).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

import numpy as np

from stresscorr.analysis import analyze_samples
from stresscorr.comparison import compare_with_theory
from stresscorr.config import RunConfig, load_preset, parse_config
from stresscorr.domains import Rectangle, select_crystalline, select_interior
from stresscorr.io.npz import load_frames
from stresscorr.pipeline import run_pipeline
from stresscorr.plotting import plot_pair_distributions, save_figure
from stresscorr.results import read_tree

RUNS = {
    "AE": ("experiment-amorphous", {}),
    "TLE": ("experiment-triangular", {}),
    "AS": ("paper-amorphous", {"run": {"n_samples": 4}, "simulation": {"n_particles": 4065},
                               "theory": {"measure_elastic": False}}),
    "TLS": ("paper-triangular", {"run": {"n_samples": 4}, "simulation": {"n_x": 48, "n_y": 60},
                                 "theory": {"measure_elastic": False}}),
    "SLS": ("paper-square", {"run": {"n_samples": 2}, "simulation": {"n_x": 40, "n_y": 40},
                             "theory": {"measure_elastic": False}}),
}


def config_of(label: str) -> RunConfig:
    preset, changes = RUNS[label]
    raw = load_preset(preset).to_dict()
    for table, values in changes.items():
        raw[table].update(values)
    raw["run"]["name"] = f"{label} ({preset})"
    return parse_config(raw, source=f"experiments_in_silico: {label}")


def ensure_run(label: str, out: Path) -> Path:
    work = out / label
    if not (work / "summary.json").is_file():
        print(f"running {label} -> {work}", flush=True)
        run_pipeline(config_of(label), work, progress=False, log=lambda m: None)
    return work


def samples_of(work: Path) -> list:
    return [frame for path in sorted((work / "samples").glob("sample_*.npz")) for frame in load_frames(path)]


def score(samples: list, config: RunConfig) -> dict:
    res = analyze_samples(samples, config.analysis)
    cmp = compare_with_theory(res, config.theory)
    prof, err = res.profile["xxxx"], res.profile_stderr["xxxx"]
    return {
        "r2_mean": cmp.r2_mean, "r2_mean_stderr": cmp.r2_mean_stderr,
        "relative_error_bar": float(np.median(err / np.abs(prof))),
        "n_particles_analysed": res.n_particles, "n_samples": res.n_samples,
    }


def interior_square(frame, side: float):
    """A periodic sample seen as bounded data: the centred square of ``side`` (Hann window)."""
    lx, ly = frame.box
    x0, y0 = 0.5 * (lx - side), 0.5 * (ly - side)
    bounded = frame.replace(periodic=False, contacts=None)
    return select_interior(bounded, domain=Rectangle(x0, y0, x0 + side, y0 + side), exclude_flagged=False)


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="runs/experiments")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    print(f"experiments_in_silico: load {os.getloadavg()[0]:.1f}", flush=True)
    works = {label: ensure_run(label, out) for label in RUNS}
    rows = {}
    for replica, periodic in (("AE", "AS"), ("TLE", "TLS")):
        rep_cfg = config_of(replica)
        rep_samples = samples_of(works[replica])
        selected = []
        for frame in rep_samples:
            f = select_interior(frame, margin=rep_cfg.data["wall_margin"] * frame.spacing)
            selected.append(f)
        side = float(np.mean([np.ptp(f.positions, axis=0).min() for f in selected]))
        per_cfg = config_of(periodic)
        per_samples = samples_of(works[periodic])
        # the replica's estimator settings (band above the window's lobe, mean per particle)
        band_cfg = parse_config({**per_cfg.to_dict(), "analysis": {
            **per_cfg.analysis, "q_band": rep_cfg.analysis["q_band"], "mean": rep_cfg.analysis["mean"]}})
        window_cfg = parse_config({**band_cfg.to_dict(), "analysis": {**band_cfg.analysis, "window": "hann"}})
        side = min(side, *per_samples[0].box)
        rows[f"{periodic} periodic"] = score(per_samples, per_cfg)
        rows[f"{periodic} periodic, replica's band"] = score(per_samples, band_cfg)
        rows[f"{periodic} + window ({side:.1f} square)"] = score([interior_square(f, side) for f in per_samples], window_cfg)
        if rep_cfg.data["crystal_threshold"] is not None:
            rows[f"{replica} replica, no mask"] = score(selected, rep_cfg)
            selected = [select_crystalline(f, threshold=rep_cfg.data["crystal_threshold"]) for f in selected]
        rows[f"{replica} replica"] = score(selected, rep_cfg)
    print(f"{'analysis':40s} {'R^2 mean':>16s} {'rel. error bar':>15s} {'particles':>10s} {'samples':>8s}")
    for name, r in rows.items():
        print(f"{name:40s} {r['r2_mean']:8.3f} +- {r['r2_mean_stderr']:.3f} {r['relative_error_bar']:15.3f} "
              f"{r['n_particles_analysed']:10d} {r['n_samples']:8d}")
    panels = {}
    for label in ("TLS", "SLS", "AE", "TLE"):
        panels[label] = _Result(read_tree(works[label] / "results.h5"))
    fig = plot_pair_distributions(panels, snapshot_size=14.0)
    path = save_figure(fig, out / "gr_four_systems", formats=("png",))
    print(f"g(r) figure: {path}")
    (out / "experiments.json").write_text(json.dumps(rows, indent=2))
    return rows


class _Result:
    """g(r) and snapshot of a results.h5 tree (what plot_pair_distributions reads)."""

    def __init__(self, tree: dict):
        self.gr_r = tree["pair_distribution"]["r"]
        self.gr_g = tree["pair_distribution"]["g"]
        self.snapshot = tree["snapshot"]


if __name__ == "__main__":
    sys.exit(0 if main() else 1)
