"""Benchmark: the package's run of a sample against the same LAMMPS input run bare.

Measures, in one session on the same machine:

* ``run_sample`` (packing, input, child LAMMPS process, reading the dumps back into a Sample)
  against ``lmp -in in.lammps`` on the identical input and data file (the wheel's ``lmp``
  executable), best of ``--repeat`` alternating runs: the package's overhead (target <= 5%);
* atom-steps per second of the bare run (relaxation + NVE steps, contacts and dumps included);
* the speedup of two samples side by side (``run_ensemble(workers=2)``) over the same two one
  after another (``workers=1``).

Usage::

    python benchmarks/bench_simulation.py --quick        # ~1 min: 40 x 40 lattice
    python benchmarks/bench_simulation.py                # 80 x 80 lattice, longer runs
    python benchmarks/bench_simulation.py --json out.json

The machine is shared: read the numbers as best-of-N, and rerun before trusting a small overhead.
"outside LAMMPS" (package time minus the LAMMPS time measured inside the child) is the part of the
overhead that does not depend on how busy the cores are.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from stresscorr.samples import SimulationConfig, run_ensemble, run_sample
from stresscorr.samples.lammps_input import DATA_FILE
from stresscorr.samples.runner import INPUT_FILE


def _lmp_executable() -> str:
    exe = Path(sys.prefix) / "bin" / "lmp"
    found = str(exe) if exe.exists() else shutil.which("lmp")
    if not found:
        raise SystemExit("no 'lmp' executable found (pip install 'lammps[mpi]' provides one)")
    return found


def _time_bare(lmp: str, src: Path, dst: Path) -> float:
    dst.mkdir(parents=True, exist_ok=True)
    for name in (INPUT_FILE, DATA_FILE):
        shutil.copy(src / name, dst / name)
    t0 = time.perf_counter()
    subprocess.run([lmp, "-in", INPUT_FILE, "-log", "log.lammps", "-screen", "none", "-nocite"],
                   cwd=dst, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small lattice, short runs")
    ap.add_argument("--repeat", type=int, default=None, help="alternating repetitions (best of)")
    ap.add_argument("--json", type=Path, default=None, help="write the results here")
    args = ap.parse_args(argv)

    if args.quick:
        config = SimulationConfig(n_x=40, n_y=40, relax_steps=1000, n_steps=2000, average_steps=500)
        repeat = args.repeat or 2
    else:
        config = SimulationConfig(n_x=80, n_y=80, relax_steps=2000, n_steps=5000, average_steps=1000)
        repeat = args.repeat or 3
    n_atoms = config.n_x * config.n_y
    atom_steps = n_atoms * (config.relax_steps + config.n_steps)
    lmp = _lmp_executable()
    results: dict = {"n_atoms": n_atoms, "steps": config.relax_steps + config.n_steps,
                     "config": config.to_dict()}
    with tempfile.TemporaryDirectory(prefix="bench_sim_") as tmp:
        tmp = Path(tmp)
        package, bare, inner = [], [], []
        for k in range(repeat):
            t0 = time.perf_counter()
            sample = run_sample(config, 1, tmp / f"pkg{k}")
            package.append(time.perf_counter() - t0)
            inner.append(sample.metadata["lammps_wall_s"])
            bare.append(_time_bare(lmp, tmp / f"pkg{k}", tmp / f"bare{k}"))
            print(f"  rep {k}: package {package[-1]:.2f} s, bare lmp {bare[-1]:.2f} s", flush=True)
        t_pkg, t_bare = min(package), min(bare)
        outside = [p - i for p, i in zip(package, inner)]
        results.update(
            package_s=package, bare_s=bare, lammps_in_child_s=inner,
            overhead=t_pkg / t_bare - 1.0,
            median_pair_overhead=float(sorted(p / b - 1.0 for p, b in zip(package, bare))[len(bare) // 2]),
            outside_lammps_s=outside,
            atom_steps_per_s=atom_steps / t_bare,
        )
        quiet = dict(progress=False, log=lambda msg: None)
        t0 = time.perf_counter()
        run_ensemble(config, 2, tmp / "seq", workers=1, **quiet)
        t_seq = time.perf_counter() - t0
        t0 = time.perf_counter()
        run_ensemble(config, 2, tmp / "par", workers=2, **quiet)
        t_par = time.perf_counter() - t0
        results.update(two_sequential_s=t_seq, two_side_by_side_s=t_par, side_by_side_speedup=t_seq / t_par)

    print(f"{n_atoms} disks x {results['steps']} steps (relaxation + NVE), best of {repeat}:")
    print(f"  package run_sample : {t_pkg:7.2f} s")
    print(f"  bare lmp -in       : {t_bare:7.2f} s   ({results['atom_steps_per_s'] / 1e6:.2f} M atom-steps/s)")
    print(f"  overhead           : {100 * results['overhead']:+6.1f} %   (target <= 5 %; "
          f"median of pairs {100 * results['median_pair_overhead']:+.1f} %)")
    print(f"  outside LAMMPS     : {min(results['outside_lammps_s']):7.2f} s   (packing, files, child start, "
          "reading the dumps: insensitive to the load on the cores)")
    print(f"  2 samples: sequential {t_seq:.2f} s, side by side {t_par:.2f} s, "
          f"speedup {results['side_by_side_speedup']:.2f}x")
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))
    return results


if __name__ == "__main__":
    main()
