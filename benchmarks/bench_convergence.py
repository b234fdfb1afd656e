"""Benchmark: convergence-controlled samples (``stop_when_converged = true``) against the fixed protocol.

Three measurements, each in one session on the same machine:

* default: the same seeds run through the whole pipeline (``run_pipeline``) with
  ``stop_when_converged = false`` and ``true``, one after the other; reports the wall-time
  ratio (sample stage and total), the change of ``theory_r2_mean``, and the shift of the fitted
  amplitude (``gY`` for the isotropic model, ``g/C_A`` for the square one) in units of the fixed
  protocol's jackknife error, plus the steps each sample used. Targets: ratio >= 3,
  ``|delta R^2 mean| <= 0.01``, amplitude within 2 sigma.
* ``--traces``: one sample per system run to the maxima with every tolerance 0 (the checks run but
  never stop it: the trajectory is the fixed protocol's), with the per-particle stress written at
  every checkpoint. Prints, per checkpoint, the kinetic energy, the largest unbalanced force, the
  relative rms change since the previous checkpoint (what the stopping rule sees) and the
  distance to the end state (what it should bound), and the step each tolerance would stop at.
* ``--overhead``: the same sample and steps with the checks on (tolerances 0) and off (fixed),
  alternating, best of ``--repeat``: the cost of the checkpoints (LAMMPS wall time in the child).

Usage::

    python benchmarks/bench_convergence.py --quick                       # 80 x 70, 4 samples, 3 systems
    python benchmarks/bench_convergence.py --systems triangular          # paper size, 6 samples
    python benchmarks/bench_convergence.py --quick --traces
    python benchmarks/bench_convergence.py --quick --overhead --systems triangular
    ... --out runs/bench_convergence --json result.json

Sizes: ``--quick`` is an 80 x 70 lattice (5,600 discs) or a 2,000-disc amorphous packing; the
paper size is the preset's (160 x 140 triangular, 100 x 100 square, 4,065 amorphous discs). Each
run uses the system's ``paper-*`` preset with ``[theory] measure_elastic = false`` (the elastic
constants do not depend on the stopping rule) and ``workers = 2``. The machine is shared: the
ratio of two runs one after the other is what it is under the load of the moment; both numbers
and the load average are printed.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import time
from pathlib import Path

import numpy as np

from stresscorr.config import load_preset, parse_config
from stresscorr.pipeline import run_pipeline
from stresscorr.samples import SimulationConfig
from stresscorr.samples.driver import prepare_sample
from stresscorr.samples.process import run_child

SYSTEMS = ("triangular", "square", "amorphous")
QUICK = {"triangular": {"n_x": 80, "n_y": 70}, "square": {"n_x": 80, "n_y": 70},
         "amorphous": {"n_particles": 2000}}
ZERO = {"relax_kinetic_tolerance": 0.0, "relax_force_tolerance": 0.0, "relax_stress_tolerance": 0.0,
        "average_tolerance": 0.0}


def _load() -> str:
    try:
        return " ".join(f"{v:.2f}" for v in os.getloadavg())
    except OSError:
        return "?"


def run_config(system: str, *, quick: bool, n_samples: int, stop: bool, workers: int = 2,
               overrides: dict | None = None, seed: int | None = None):
    """The ``paper-<system>`` preset at the benchmark's size, with the stopping rule set."""
    raw = load_preset(f"paper-{system}").to_dict()
    sim = raw["simulation"]
    if quick:
        sim.update(QUICK[system])
        raw["analysis"]["n_modes"] = 64
    sim.update(overrides or {})
    sim["stop_when_converged"] = stop
    raw["run"].update(n_samples=n_samples, workers=workers,
                      name=f"{system}-{'quick' if quick else 'paper'}-{'converged' if stop else 'fixed'}")
    if seed is not None:
        raw["run"]["seed"] = seed
    raw["theory"]["measure_elastic"] = False
    raw["data"] = {k: v for k, v in raw["data"].items() if v is not None}
    return parse_config({k: v for k, v in raw.items() if v}, source=f"bench {system}")


def _amplitude(summary: dict) -> tuple[str, float, float]:
    params = summary["elastic_parameters"]
    (label,) = [k for k in params if k.endswith("(fitted amplitude)")]
    name = label.removesuffix(" (fitted amplitude)")
    return name, float(params[label]), float(params[f"{name} stderr"])


def _samples(out_dir: Path) -> tuple[list[tuple[int, int]], float, float]:
    """(relax, NVE) steps used per sample, and the summed LAMMPS time of the samples (inside the
    child) and their preparation time (packing, jamming, files), from the sample files' headers."""
    steps, md, prep = [], 0.0, 0.0
    for path in sorted((out_dir / "samples").glob("sample_*.npz")):
        with np.load(path) as npz:
            meta = json.loads(str(npz["header"]))["metadata"]
        steps.append((meta.get("relax_steps_used"), meta.get("n_steps_used")))
        md += meta["lammps_wall_s"]
        prep += meta["wall_s"] - meta["lammps_wall_s"]
    return steps, md, prep


def compare(system: str, *, quick: bool, n_samples: int, out: Path, overrides: dict | None = None,
            fresh: bool = True) -> dict:
    """Run the fixed and the converged protocol on the same seeds; return the comparison."""
    rows = {}
    for stop in (False, True):
        config = run_config(system, quick=quick, n_samples=n_samples, stop=stop, overrides=overrides)
        run_dir = out / config.run["name"]
        if fresh and run_dir.exists():
            shutil.rmtree(run_dir)
        load = _load()
        t0 = time.perf_counter()
        summary = run_pipeline(config, run_dir, progress=False, log=lambda m: None)
        wall = time.perf_counter() - t0
        name, amp, err = _amplitude(summary)
        steps, md, prep = _samples(run_dir)
        rows[stop] = {"wall_s": wall, "samples_s": summary["timings"]["samples"], "load": load,
                      "md_s": md, "preparation_s": prep,
                      "r2_mean": summary["theory_r2_mean"], "amplitude": amp, "stderr": err,
                      "amplitude_name": name, "force_balance": summary["force_balance_ratio"],
                      "steps": steps, "n_samples": summary["n_samples"]}
        print(f"  {system} {'converged' if stop else 'fixed    '}: {wall:7.1f} s (samples {rows[stop]['samples_s']:.1f} s, "
              f"LAMMPS MD {md:.1f} s, preparation {prep:.1f} s summed over samples; "
              f"load {load}), R2 {rows[stop]['r2_mean']:.4f}, {name} {amp:.6g} +- {err:.3g}, "
              f"force balance {rows[stop]['force_balance']:.3g}, steps {rows[stop]['steps']}", flush=True)
    fixed, conv = rows[False], rows[True]
    result = {
        "system": system, "size": "quick" if quick else "paper", "n_samples": n_samples,
        "fixed": fixed, "converged": conv,
        "ratio_samples": fixed["samples_s"] / conv["samples_s"],
        "ratio_total": fixed["wall_s"] / conv["wall_s"],
        # load-independent: the atom-steps the two protocols ran (same particles)
        "ratio_steps": sum(map(sum, fixed["steps"])) / sum(map(sum, conv["steps"])),
        "ratio_md": fixed["md_s"] / conv["md_s"],
        "delta_r2_mean": conv["r2_mean"] - fixed["r2_mean"],
        "amplitude_shift_sigma": (conv["amplitude"] - fixed["amplitude"]) / fixed["stderr"],
    }
    ok = (result["ratio_samples"] >= 3 and abs(result["delta_r2_mean"]) <= 0.01
          and abs(result["amplitude_shift_sigma"]) <= 2)
    result["targets_met"] = ok
    print(f"  {system}: {result['ratio_samples']:.2f}x faster (samples; total {result['ratio_total']:.2f}x, "
          f"LAMMPS MD {result['ratio_md']:.2f}x, steps {result['ratio_steps']:.2f}x), "
          f"delta R2 {result['delta_r2_mean']:+.4f}, {fixed['amplitude_name']} shift "
          f"{result['amplitude_shift_sigma']:+.2f} sigma -> {'targets met' if ok else 'TARGETS MISSED'}", flush=True)
    return result


# ------------------------------------------------------------------ --traces
def _snapshot_input(lines: list[str], every: int) -> list[str]:
    """The input with the per-particle stress written at every checkpoint (measurement only)."""
    out = []
    for line in lines:
        if line.startswith("fix rprev "):
            out += [f"dump rsnap all custom {every} snap_relax.*.dump id c_stress[1] c_stress[2] c_stress[4]",
                    "dump_modify rsnap sort id format float %.17g"]
        if line.startswith("fix avgstress all store/state"):
            out += [f"dump asnap all custom {every} snap_nve.*.dump id f_blk[1] f_blk[2] f_blk[3]",
                    "dump_modify asnap sort id format float %.17g"]
        if line.startswith("unfix rhalt"):
            out.append("undump rsnap")
        out.append(line)
    return out


def _read_snap(path: Path) -> np.ndarray:
    rows = path.read_text().splitlines()
    start = rows.index(next(r for r in rows if r.startswith("ITEM: ATOMS"))) + 1
    return np.loadtxt(rows[start:])[:, 1:]


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.sum((a - b) ** 2) / np.sum((b - b.mean(0)) ** 2)))


def traces(system: str, *, quick: bool, out: Path, every: int, seed: int = 2026) -> dict:
    """Full-length run with checks and snapshots; decay of each checkpoint quantity."""
    config = run_config(system, quick=quick, n_samples=1, stop=True,
                        overrides={**ZERO, "converge_every": every}).simulation_config()
    work = out / f"traces-{system}-{'quick' if quick else 'paper'}"
    shutil.rmtree(work, ignore_errors=True)
    prepare_sample(config, seed, work)
    path = work / "in.lammps"
    path.write_text("\n".join(_snapshot_input(path.read_text().splitlines(), every)) + "\n")
    t0 = time.perf_counter()
    run_child(config, seed, work, None)
    wall = time.perf_counter() - t0
    from stresscorr.samples.convergence import read_trace

    trace = read_trace(work / "convergence.txt", config)
    result = {"system": system, "n_particles": config.system_strategy.max_particles(config),
              "converge_every": every, "wall_s": wall, "stages": {}}
    for stage, prefix in (("relax", "snap_relax"), ("nve", "snap_nve")):
        cp = trace[stage]["checkpoints"]
        steps = cp["step"]
        snaps = {s: _read_snap(work / f"{prefix}.{s}.dump") for s in steps}
        if stage == "nve":  # running mean of the block averages = the recorded average
            running, total = {}, 0.0
            for k, s in enumerate(steps[1:], 1):
                total = total + snaps[s]
                running[s] = total / k
            snaps = running
        end = snaps[steps[-1]]
        distance = [_rel(snaps[s], end) if s in snaps else float("nan") for s in steps]
        result["stages"][stage] = {**{k: list(v) for k, v in cp.items()}, "distance_to_end": distance}
        print(f"\n{system} {stage} (every {every} steps; distance = rms(s - s_end) / rms(s_end - mean)):")
        print(f"  {'step':>6} {'ke':>10} {'erot':>10} {'max_force':>10} {'change':>10} {'distance':>10} {'pressure':>10}")
        for k, s in enumerate(steps):
            print(f"  {s:6d} {cp['ke'][k]:10.3g} {cp['erot'][k]:10.3g} {cp['max_force'][k]:10.3g} "
                  f"{cp['stress_change'][k]:10.3g} {distance[k]:10.3g} {cp['pressure'][k]:10.6g}")
    shutil.rmtree(work / "snaps", ignore_errors=True)
    for snap in work.glob("snap_*.dump"):
        snap.unlink()
    return result


# ------------------------------------------------------------------ --overhead
def overhead(system: str, *, quick: bool, out: Path, repeat: int, seed: int = 2026,
             overrides: dict | None = None) -> dict:
    """LAMMPS wall time of the same run with the checkpoints (tolerances 0) and without."""
    base = run_config(system, quick=quick, n_samples=1, stop=False, overrides=overrides).simulation_config()
    cases = {"fixed": base, "checked": base.replace(stop_when_converged=True, **ZERO)}
    import resource

    times: dict[str, list[float]] = {k: [] for k in cases}
    cpu: dict[str, list[float]] = {k: [] for k in cases}
    for r in range(repeat):
        for name, config in cases.items():
            work = out / f"overhead-{system}-{name}"
            shutil.rmtree(work, ignore_errors=True)
            prepare_sample(config, seed, work)
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            times[name].append(float(run_child(config, seed, work, None)["wall_s"]))
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpu[name].append((after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime))
            print(f"  {system} {name} run {r + 1}: {times[name][-1]:.2f} s wall, {cpu[name][-1]:.2f} s CPU "
                  f"(load {_load()})", flush=True)
    best = {k: min(v) for k, v in times.items()}
    best_cpu = {k: min(v) for k, v in cpu.items()}
    result = {"system": system, "times": times, "cpu": cpu, "best": best, "best_cpu": best_cpu,
              "overhead": best["checked"] / best["fixed"] - 1,
              "overhead_cpu": best_cpu["checked"] / best_cpu["fixed"] - 1,
              "steps": base.relax_steps + base.n_steps, "converge_every": cases["checked"].converge_every}
    print(f"  {system}: checkpoints every {result['converge_every']} steps cost "
          f"{100 * result['overhead_cpu']:+.1f}% CPU, {100 * result['overhead']:+.1f}% wall (best of {repeat}: "
          f"{best_cpu['checked']:.2f} s vs {best_cpu['fixed']:.2f} s CPU)")
    return result


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="80 x 70 lattices, 2000-disc amorphous packing")
    ap.add_argument("--systems", default=",".join(SYSTEMS), help="comma-separated (default: all three)")
    ap.add_argument("--samples", type=int, default=None, help="samples per protocol (4 quick, 6 paper)")
    ap.add_argument("--traces", action="store_true", help="full-length traces with snapshots instead")
    ap.add_argument("--every", type=int, default=250, help="checkpoint interval of --traces")
    ap.add_argument("--overhead", action="store_true", help="cost of the checkpoints instead")
    ap.add_argument("--repeat", type=int, default=3, help="--overhead: alternating repetitions")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override a [simulation] key of both protocols (e.g. average_tolerance=3e-3, relax_steps=3000)")
    ap.add_argument("--out", default="runs/bench_convergence", help="work directory")
    ap.add_argument("--json", default=None, help="write the results here")
    args = ap.parse_args(argv)
    systems = [s.strip() for s in args.systems.split(",") if s.strip()]
    bad = [s for s in systems if s not in SYSTEMS]
    if bad:
        ap.error(f"unknown system(s) {bad}; choose from {list(SYSTEMS)}")
    overrides = {}
    for item in args.set:
        key, _, value = item.partition("=")
        try:  # numbers, true/false, quoted strings; a bare word is a string (normal_model=hertz)
            overrides[key] = json.loads(value)
        except json.JSONDecodeError:
            overrides[key] = value
    out = Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    print(f"bench_convergence: {'quick' if args.quick else 'paper'} size, systems {systems}, load {_load()}, "
          f"{os.cpu_count()} cpus", flush=True)
    results = []
    for system in systems:
        if args.traces:
            results.append(traces(system, quick=args.quick, out=out, every=args.every))
        elif args.overhead:
            results.append(overhead(system, quick=args.quick, out=out, repeat=args.repeat, overrides=overrides))
        else:
            n = args.samples or (4 if args.quick else 6)
            results.append(compare(system, quick=args.quick, n_samples=n, out=out, overrides=overrides))
    record = {"argv": sys.argv[1:] if argv is None else list(argv), "results": results,
              "defaults": {k: getattr(SimulationConfig(), k) for k in
                           ("converge_every", "relax_kinetic_tolerance", "relax_force_tolerance",
                            "relax_stress_tolerance", "average_tolerance")}}
    if args.json:
        Path(args.json).write_text(json.dumps(record, indent=1))
    return record


if __name__ == "__main__":
    main()
