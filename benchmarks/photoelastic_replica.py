"""Calibration: the photoelastic replica in silico with exact and with solver-like contact forces.

What the tool says about real photoelastic data depends on how wrong the forces are. The
``experiment-amorphous`` replica (walled, compressed, frictional discs) has exact contact forces;
this script analyses them as data (``[data] format = "npz"``, the data path: triage, the E/B split
with the geometry's ceiling and band, the force-network-ensemble null), then the same frames with
the forces of a documented error model, each raw and after ``[data] balance = "huber"``:

Error model (per contact, independently; ``--error``, ``--outliers``, ``--flips`` change it)
    * the normal force ``fn (1 + e xi_n)`` and the tangential force ``ft + e |fn| xi_t``
      (``xi`` standard Gaussian, ``e = 0.2``): a solver fitting each contact's fringe pattern,
      whose error scales with the force it fits;
    * 1 % outliers: the force vector times 10 (a failed fit);
    * 3 % of the tangential forces with their sign flipped (the sense of friction is the least
      constrained part of a photoelastic fit).
    The stress is recomputed from the forces with the frames' own areas.

Printed per condition: the particles and frames analysed, the band (from the geometry), ``E/T``
over the band against the ceiling, ``theory_r2_mean`` with its jackknife error, the excess over
the force-network null with its error, ``gY`` with its jackknife error and the best family; then
the checks of issue 25: after Huber, ``gY`` within 2 sigma of the clean forces' ``gY`` and the
excess within 2 sigma of the clean one; raw, ``E/T`` measurably below the clean value.

Usage::

    python benchmarks/photoelastic_replica.py --out runs/replica             # 4 samples, ~10 min on 2 cores
    python benchmarks/photoelastic_replica.py --out runs/replica --samples 8 --json replica.json

The replica's samples are simulated once into ``OUT/samples`` (LAMMPS; resumable) and reused.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from stresscorr.config import load_preset, parse_config
from stresscorr.io.npz import load_frames, save_sample
from stresscorr.pipeline import run_pipeline
from stresscorr.sample import Contacts
from stresscorr.stress import stress_from_contacts


def simulate(out: Path, n_samples: int) -> list[Path]:
    """The replica's samples (``stresscorr simulate`` of the preset, resumable)."""
    from stresscorr.pipeline import _simulated_samples

    cfg = load_preset("experiment-amorphous")
    cfg = parse_config({**cfg.to_dict(), "run": {**cfg.run, "n_samples": n_samples}}, source="experiment-amorphous")
    paths, _, failed, _ = _simulated_samples(cfg, out, None, lambda m: print(m, file=sys.stderr))
    if failed:
        print(f"{len(failed)} sample(s) failed: {failed[0]['error']}", file=sys.stderr)
    return sorted(paths)


def with_solver_errors(frame, rng: np.random.Generator, *, error: float, outliers: float, flips: float):
    """The frame with the error model's forces (module docstring), the stress recomputed."""
    c = frame.contacts
    branch = c.branch_i - np.where((c.j >= 0)[:, None], c.branch_j, 0.0)
    n = branch / np.linalg.norm(branch, axis=1, keepdims=True)
    t = np.column_stack([-n[:, 1], n[:, 0]])
    fn = -np.einsum("ij,ij->i", c.force, n)
    ft = np.einsum("ij,ij->i", c.force, t)
    m = len(c)
    fn_new = fn * (1.0 + error * rng.normal(size=m))
    ft_new = ft + error * np.abs(fn) * rng.normal(size=m)
    flip = rng.random(m) < flips
    ft_new[flip] *= -1.0
    force = -fn_new[:, None] * n + ft_new[:, None] * t
    force[rng.random(m) < outliers] *= 10.0
    noisy = Contacts(c.i, c.j, force, c.branch_i, c.branch_j)
    return frame.replace(contacts=noisy, stress=stress_from_contacts(frame.n_particles, noisy, frame.areas))


def analyse(paths: list[Path], out: Path, balance: str) -> dict:
    preset = load_preset("experiment-amorphous")
    table = {
        "run": {"source": "data", "name": out.name},
        "data": {"format": "npz", "paths": [str(p) for p in paths], "balance": balance,
                 "exclude_walls": preset.data["exclude_walls"], "wall_margin": preset.data["wall_margin"]},
        # the preset's estimator, the data path's default band (from the geometry)
        "analysis": {**{k: v for k, v in preset.analysis.items() if k != "q_band"}, "q_band": "auto"},
        "theory": {"model": "isotropic"},
    }
    return run_pipeline(parse_config(table, source=str(out)), out, progress=False, log=lambda m: None)


def row(label: str, s: dict) -> dict:
    eb = s["eb"]
    ex = s["theory_r2_excess_over_fne"]
    gy = s["elastic_parameters"]
    return {"condition": label, "frames": s["n_samples"], "particles": s["n_particles_analysed"], "band": s["q_band"],
            "E_over_T": eb["E_over_T_mean"], "ceiling": eb["E_over_T_ceiling_mean"],
            "r2_mean": s["theory_r2_mean"], "r2_stderr": s["theory_r2_mean_stderr"],
            "fne_r2": s["theory_r2_null_fne_mean"], "excess": ex["value"], "excess_stderr": ex["stderr"],
            "gY": gy["gY (fitted amplitude)"], "gY_stderr": gy["gY stderr"], "best_family": s["best_family"],
            "E_over_T_stderr": float(np.sqrt(np.mean([sh["E_over_T_stderr"] ** 2 for sh in eb["shells"]
                                                       if s["q_band"][0] < 0.5 * (sh["qa_low"] + sh["qa_high"]) <= s["q_band"][1]])))}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--samples", type=int, default=4)
    ap.add_argument("--error", type=float, default=0.2)
    ap.add_argument("--outliers", type=float, default=0.01)
    ap.add_argument("--flips", type=float, default=0.03)
    ap.add_argument("--seed", type=int, default=20261225)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    clean = simulate(out / "simulation", args.samples)
    print(f"{len(clean)} replica samples ({time.perf_counter() - t0:.0f} s)")
    rng = np.random.default_rng(args.seed)
    noisy_dir = out / "noisy"
    noisy_dir.mkdir(exist_ok=True)
    noisy = []
    for p in clean:
        frame = load_frames(p)[0]
        noisy.append(save_sample(with_solver_errors(frame, rng, error=args.error, outliers=args.outliers,
                                                    flips=args.flips), noisy_dir / p.name))
    rows = []
    for label, paths, balance in (("clean, raw", clean, "none"), ("clean, huber", clean, "huber"),
                                  ("errors, raw", noisy, "none"), ("errors, huber", noisy, "huber")):
        t = time.perf_counter()
        s = analyse(paths, out / label.replace(", ", "-"), balance)
        rows.append({**row(label, s), "seconds": time.perf_counter() - t})
    print(f"\nerror model: {args.error:g} Gaussian per contact (fn relative, ft relative to |fn|), "
          f"{args.outliers:.0%} outliers x10, {args.flips:.0%} ft sign flips; seed {args.seed}")
    print(f"{'condition':15s} {'band':>12s} {'E/T':>13s} {'ceiling':>8s} {'R^2 mean':>15s} {'FNE R^2':>8s} "
          f"{'excess':>15s} {'gY':>21s} {'best':>8s} {'s':>5s}")
    for r in rows:
        print(f"{r['condition']:15s} {r['band'][0]:5.2f}-{r['band'][1]:<5.2f} {r['E_over_T']:6.3f}+-{r['E_over_T_stderr']:.3f} "
              f"{r['ceiling']:8.3f} {r['r2_mean']:7.3f}+-{r['r2_stderr']:.3f} {r['fne_r2']:8.3f} "
              f"{r['excess']:7.3f}+-{r['excess_stderr']:.3f} {r['gY']:10.4g}+-{r['gY_stderr']:.2g} "
              f"{r['best_family']:>8s} {r['seconds']:5.0f}")
    by = {r["condition"]: r for r in rows}
    c, h, raw = by["clean, raw"], by["errors, huber"], by["errors, raw"]
    z_gy = (h["gY"] - c["gY"]) / np.hypot(h["gY_stderr"], c["gY_stderr"])
    z_ex = (h["excess"] - c["excess"]) / np.hypot(h["excess_stderr"], c["excess_stderr"])
    z_et = (c["E_over_T"] - raw["E_over_T"]) / np.hypot(c["E_over_T_stderr"], raw["E_over_T_stderr"])
    checks = {"gY after huber within 2 sigma of clean": (abs(z_gy) <= 2, z_gy),
              "FNE excess after huber within 2 sigma of clean": (abs(z_ex) <= 2, z_ex),
              "raw E/T with errors measurably below clean (> 2 sigma)": (z_et > 2, z_et)}
    print()
    for name, (ok, z) in checks.items():
        print(f"{'PASS' if ok else 'FAIL'}  {name}: z = {z:+.2f}")
    if args.json:
        args.json.write_text(json.dumps({"rows": rows, "checks": {k: {"pass": bool(v[0]), "z": float(v[1])}
                                                                  for k, v in checks.items()}}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
