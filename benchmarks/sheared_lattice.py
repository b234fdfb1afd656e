"""A sheared LAMMPS run of the 1%-polydisperse triangular lattice, analysed as a user would.

For each seed the package's own LAMMPS input of the lattice (:mod:`stresscorr.samples`: the
packing, the damped relaxation, the NVE stage with the time-averaged stress) is run twice:

* **unsheared**: the input as it is;
* **sheared**: after the relaxation, ``change_box all triclinic`` and ``fix deform 1 all deform
  1 xy erate RATE remap v`` shear the cell to ``--strain`` (simple shear, ``xy = strain ly``)
  under the same ``fix viscous`` damping, then ``relax_steps`` more damped steps, then the same
  NVE stage.

Both write their final frame as a LAMMPS dump (its timestep then set to the seed: the frames of one
analysis need distinct timesteps), and both sets are analysed by the command a user types,
``stresscorr analyze 'DIR/*.dump' --format lammps-dump --stress-columns ...`` (the time-averaged
stress ``f_avgstress``: what the package's own samples use). The sheared dumps are triclinic
(``ITEM: BOX BOUNDS xy xz yz``). The script then compares the two ``results.h5``: the
normalised angular profiles (R^2 of sheared against unsheared, per component, and against the
isotropic theory from each ``summary.json``), the force balance and the shear stress.

    python benchmarks/sheared_lattice.py --out /tmp/sheared --seeds 8 --strain 0.01

Needs the LAMMPS Python module (``pip install 'lammps[mpi]'``); about a minute per run of a 40 x 40
lattice on one core. Not part of the tests.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from stresscorr.samples.config import SimulationConfig
from stresscorr.samples.driver import prepare_sample
from stresscorr.samples.lammps_input import FINAL_FILE, lammps_number, relax_commands
from stresscorr.samples.runner import INPUT_FILE

STRESS = ["f_avgstress[1]", "f_avgstress[2]", "f_avgstress[3]"]
COMPONENTS = ("xxxx", "yyyy", "xyxy", "xxyy", "xxxy", "yyxy")


def config(n: int) -> SimulationConfig:
    """The paper's triangular-lattice protocol (presets/paper-triangular.toml) on an n x n lattice."""
    return SimulationConfig(system="triangular", n_x=n, n_y=n, polydispersity=0.01, stop_when_converged=True,
                            relax_steps=10000, n_steps=10000, average_steps=2000, contacts=False)


def shear_commands(c: SimulationConfig, strain: float, steps: int) -> list[str]:
    """Simple shear of the relaxed lattice to ``strain`` (engineering, xy / ly), damped, then relaxed."""
    rate = strain / (steps * c.timestep)
    return [
        "change_box all triclinic",
        f"fix shear all deform 1 xy erate {lammps_number(rate)} remap v",
        f"fix shearvisc all viscous {lammps_number(c.relax_gamma)}",
        f"run {steps}",
        "unfix shear",
        "unfix shearvisc",
        *relax_commands(c),
    ]


def write_input(c: SimulationConfig, seed: int, workdir: Path, strain: float, shear_steps: int) -> None:
    prepare_sample(c, seed, workdir)
    cmds = (workdir / INPUT_FILE).read_text().splitlines()
    velocity = next(k for k, line in enumerate(cmds) if line.startswith("velocity all create"))
    if strain:
        cmds[velocity:velocity] = shear_commands(c, strain, shear_steps)
    dump = next(k for k, line in enumerate(cmds) if line.startswith("write_dump all custom"))
    cmds[dump] = cmds[dump].replace(FINAL_FILE, f"../frame_{seed:03d}.dump")
    (workdir / INPUT_FILE).write_text("\n".join(cmds) + "\n")


def run_lammps(workdir: Path) -> dict:
    runner = Path(__import__("stresscorr.samples.runner", fromlist=["x"]).__file__)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, str(runner), str(workdir)], check=False)
    status = json.loads((workdir / "status.json").read_text())
    status["wall_s"] = time.perf_counter() - t0
    if not status.get("ok"):
        raise RuntimeError(f"{workdir}: {status}")
    # every run ends on its own step count: label the frame by its seed instead (the frames of one
    # analysis need distinct timesteps; LAMMPS refuses reset_timestep under fix ave/atom)
    seed = int(workdir.name.split("_")[-1])
    frame = workdir.parent / f"frame_{seed:03d}.dump"
    lines = frame.read_text().splitlines(keepends=True)
    assert lines[0].strip() == "ITEM: TIMESTEP"
    lines[1] = f"{seed}\n"
    frame.write_text("".join(lines))
    return status


def analyze(frames_dir: Path, out: Path, n_modes: int) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    (out.parent / "analysis.toml").write_text(f"[analysis]\nn_modes = {n_modes}\n")
    cmd = [sys.executable, "-m", "stresscorr.cli", "analyze", str(frames_dir / "*.dump"), "--format", "lammps-dump",
           "--stress-columns", ",".join(STRESS), "--out", str(out), "--config", str(out.parent / "analysis.toml")]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)}\n{proc.stdout}\n{proc.stderr}")
    return json.loads((out / "summary.json").read_text())


def r_squared(measured: np.ndarray, reference: np.ndarray) -> float:
    ok = np.isfinite(measured) & np.isfinite(reference)
    res = np.sum((measured[ok] - reference[ok]) ** 2)
    tot = np.sum((reference[ok] - reference[ok].mean()) ** 2)
    return float(1.0 - res / tot)


def compare(root: Path) -> dict:
    from stresscorr.analysis import AnalysisResult
    from stresscorr.results import read_tree

    res = {k: AnalysisResult.from_tree(read_tree(root / k / "results.h5")) for k in ("unsheared", "sheared")}
    norm = {}
    for k, r in res.items():
        peak = float(np.nanmax(r.profile["xxxx"]))
        norm[k] = {n: r.profile[n] / peak for n in COMPONENTS}
    out = {
        "box": {k: list(r.box) for k, r in res.items()},
        "tilt": {k: list(r.tilt) for k, r in res.items()},
        "n_samples": {k: r.n_samples for k, r in res.items()},
        "box_stretch": {k: r.box_stretch for k, r in res.items()},
        "force_balance": {k: [r.force_balance, r.force_balance_stderr] for k, r in res.items()},
        "r2_sheared_vs_unsheared": {n: r_squared(norm["sheared"][n], norm["unsheared"][n]) for n in COMPONENTS},
        "profile_peak_xxxx": {k: float(np.nanmax(r.profile["xxxx"])) for k, r in res.items()},
        # the largest difference of the normalised profiles, in units of their standard error
        "max_profile_difference_over_stderr": {},
    }
    for n in COMPONENTS:
        a, b = res["sheared"], res["unsheared"]
        pa, pb = a.profile[n] / np.nanmax(a.profile["xxxx"]), b.profile[n] / np.nanmax(b.profile["xxxx"])
        ea, eb = a.profile_stderr[n] / np.nanmax(a.profile["xxxx"]), b.profile_stderr[n] / np.nanmax(b.profile["xxxx"])
        out["max_profile_difference_over_stderr"][n] = float(np.nanmax(np.abs(pa - pb) / np.hypot(ea, eb)))
    out["profiles_normalised"] = {k: {n: v.tolist() for n, v in p.items()} for k, p in norm.items()}
    out["theta"] = res["unsheared"].theta.tolist()
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--n", type=int, default=40, help="lattice n x n (default 40)")
    p.add_argument("--seeds", type=int, default=8)
    p.add_argument("--strain", type=float, default=0.01)
    p.add_argument("--shear-steps", type=int, default=5000)
    p.add_argument("--n-modes", type=int, default=64)
    p.add_argument("--workers", type=int, default=2)
    args = p.parse_args(argv)
    c = config(args.n)
    root = args.out
    jobs = []
    for kind, strain in (("unsheared", 0.0), ("sheared", args.strain)):
        for seed in range(1, args.seeds + 1):
            work = root / f"{kind}_frames" / f"seed_{seed:03d}"
            if not (root / f"{kind}_frames" / f"frame_{seed:03d}.dump").exists():
                write_input(c, seed, work, strain, args.shear_steps)
                jobs.append(work)
    t0 = time.perf_counter()
    with ThreadPoolExecutor(args.workers) as pool:
        statuses = list(pool.map(run_lammps, jobs))
    lammps_s = time.perf_counter() - t0
    summaries = {}
    for kind in ("unsheared", "sheared"):
        frames = root / f"{kind}_frames"
        summaries[kind] = analyze(frames, root / kind, args.n_modes)
    out = compare(root)
    out["theory_r2"] = {k: s.get("theory_r2") for k, s in summaries.items()}
    out["theory_r2_mean"] = {k: s.get("theory_r2_mean") for k, s in summaries.items()}
    out["strain"] = args.strain
    out["lammps_wall_s"] = lammps_s
    out["lammps_runs"] = len(statuses)
    (root / "comparison.json").write_text(json.dumps(out, indent=1))
    brief = {k: v for k, v in out.items() if k not in ("profiles_normalised", "theta")}
    print(json.dumps(brief, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
