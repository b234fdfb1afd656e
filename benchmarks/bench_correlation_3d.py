"""Benchmark of the 3D stress-correlation estimator (issue "Three dimensions").

Prints, measured in one run:
* speed at N = 1e5 particles, M = 64 modes per axis: the estimator's time per sample
  (``StressCorrelation.compute(reset=False)``: weights, finufft type 1 in 3D, the 21
  correlation products on the stored half grid, streaming statistics, spherical profile,
  three planar cuts, force balance) against a bare ``finufft.nufft3d1`` call on the same
  data (6 transforms, same eps, same threads), and their ratio (target <= 2x);
* memory at N = 1e6, M = 128: the peak resident set ``VmHWM`` from /proc of a fresh
  subprocess that builds one sample and computes it (the whole process: interpreter,
  libraries, the sample's arrays, finufft's fine grid and the statistics; target <= 2 GB),
  next to its RSS just before the compute, tracemalloc's peak of the Python/numpy
  allocations during the compute, the VmHWM after a second sample of the same ensemble
  (the statistics are then resident during the transform), and the VmHWM of a fresh
  subprocess that makes only the bare finufft call on the same data (what the transform
  alone costs).

Usage: ``python benchmarks/bench_correlation_3d.py [--quick] [--samples 2] [--threads T]``
(``--quick``: one sample, and the memory runs at N = 1e5, M = 64).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time

import finufft
import numpy as np

from stresscorr import Sample
from stresscorr.correlation import StressCorrelation

EPS = 1e-9


def make_samples(n: int, count: int, seed: int = 0) -> list[Sample]:
    rng = np.random.default_rng(seed)
    side = n ** (1 / 3)  # a = 1
    return [Sample(rng.uniform(0, side, (n, 3)), rng.standard_normal((n, 6)), (side,) * 3) for _ in range(count)]


def time_estimator(samples: list[Sample], m: int, opts: dict) -> float:
    est = StressCorrelation(m, eps=EPS, finufft_opts=opts, band=(0.0, 1.0))
    est.compute(samples[0])  # warm-up: plan creation, binnings of the grid
    t0 = time.perf_counter()
    for s in samples:
        est.compute(s, reset=False)
    return (time.perf_counter() - t0) / len(samples)


def prepared(s: Sample) -> tuple:
    coords = [2 * np.pi * np.asarray(s.positions[:, k]) / s.box[k] for k in range(3)]
    c = np.ascontiguousarray((s.volumes[:, None] * s.stress).T, dtype=complex)
    return (*coords, c)


def time_bare_finufft(samples: list[Sample], m: int, opts: dict) -> float:
    data = [prepared(s) for s in samples]
    finufft.nufft3d1(*data[0], (m, m, m), eps=EPS, isign=-1, **opts)
    t0 = time.perf_counter()
    for args in data:
        finufft.nufft3d1(*args, (m, m, m), eps=EPS, isign=-1, **opts)
    return (time.perf_counter() - t0) / len(data)


MEMORY_CHILD = r"""
import json, sys, tracemalloc
import numpy as np
from stresscorr import Sample
n, m, bare = int(sys.argv[1]), int(sys.argv[2]), sys.argv[4] == "bare"
opts = json.loads(sys.argv[3])
rng = np.random.default_rng(0)
side = n ** (1 / 3)
s = Sample(rng.uniform(0, side, (n, 3)), rng.standard_normal((n, 6)), (side,) * 3)
def status_mb(key):
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(key):
                return int(line.split()[1]) / 1024
before = status_mb("VmRSS")
tracemalloc.start()
if bare:
    import finufft
    coords = [2 * np.pi * np.asarray(s.positions[:, k]) / side for k in range(3)]
    c = np.ascontiguousarray((s.volumes[:, None] * s.stress).T, dtype=complex)
    f = finufft.nufft3d1(*coords, c, (m, m, m), eps=1e-9, isign=-1, **opts)
else:
    from stresscorr.correlation import StressCorrelation
    est = StressCorrelation(m, eps=1e-9, finufft_opts=opts)
    est.compute(s)
    stats_mb = (est._map._mean.nbytes + est._map._m2.nbytes) / 2**20
_, peak = tracemalloc.get_traced_memory()
tracemalloc.stop()
out = {"rss_before_mb": before, "hwm_mb": status_mb("VmHWM"), "tracemalloc_peak_mb": peak / 2**20}
if not bare:
    out["statistics_mb"] = stats_mb
    if sys.argv[5] == "twice":  # the steady state of an ensemble: statistics resident during the transform
        est.compute(s, reset=False)
        out["hwm_two_samples_mb"] = status_mb("VmHWM")
print(json.dumps(out))
"""


def measure_memory(n: int, m: int, opts: dict, bare: bool = False, twice: bool = False) -> dict:
    out = subprocess.run(
        [sys.executable, "-c", MEMORY_CHILD, str(n), str(m), json.dumps(opts), "bare" if bare else "estimator",
         "twice" if twice else "once"],
        check=True, capture_output=True, text=True,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="one sample; memory at N = 1e5, M = 64")
    parser.add_argument("--samples", type=int, default=2)
    parser.add_argument("--threads", type=int, default=0, help="finufft nthreads (0: finufft's default)")
    args = parser.parse_args()
    opts = {"nthreads": args.threads} if args.threads else {}
    count = 1 if args.quick else args.samples
    print(f"finufft {finufft.__version__}, eps = {EPS:g}, threads = {args.threads or 'default'}, samples = {count}")

    n, m = 100_000, 64
    samples = make_samples(n, count)
    t_est = time_estimator(samples, m, opts)
    t_bare = time_bare_finufft(samples, m, opts)
    print(f"\nspeed at N = {n:,d}, M = {m}: estimator {t_est:.3f} s/sample, bare finufft.nufft3d1 {t_bare:.3f} s, "
          f"ratio {t_est / t_bare:.2f}x (target <= 2x)")

    n_mem, m_mem = (100_000, 64) if args.quick else (1_000_000, 128)
    mem = measure_memory(n_mem, m_mem, opts, twice=not args.quick)
    bare = measure_memory(n_mem, m_mem, opts, bare=True)
    print(
        f"\npeak memory at N = {n_mem:,d}, M = {m_mem} (fresh subprocess, one sample): VmHWM = {mem['hwm_mb']:.0f} MB "
        f"(target <= 2048 MB; RSS before the compute, with the sample loaded: {mem['rss_before_mb']:.0f} MB; "
        f"tracemalloc peak during compute: {mem['tracemalloc_peak_mb']:.0f} MB; statistics (mean + M2): "
        f"{mem['statistics_mb']:.0f} MB)\n"
        + (f"after a second sample (reset=False, statistics resident during its transform): VmHWM = "
           f"{mem['hwm_two_samples_mb']:.0f} MB\n" if "hwm_two_samples_mb" in mem else "")
        + f"bare finufft.nufft3d1 on the same data in a fresh subprocess: VmHWM = {bare['hwm_mb']:.0f} MB"
    )


if __name__ == "__main__":
    main()
