"""Benchmark of the stress-correlation estimator (issue 3).

Prints, for N = 22,400 particles and M = 128, 256 modes, over ``--samples`` samples:
* the estimator's time per sample (``StressCorrelation.compute(reset=False)``: transform,
  map, streaming statistics, angular profile and force balance);
* a bare ``finufft.nufft2d1`` call on the same data (3 transforms, same eps), and the
  estimator's overhead over it (target <= 2x);
* the speedup over a plain numpy direct sum, timed on a subset of modes in the same run and
  extrapolated linearly to all M^2 modes (target >= 1000x);
then a scaling series in N, and the peak memory at N = 1e6, M = 512 (target <= 300 MB),
measured in a fresh subprocess as its peak resident set ``VmHWM`` from /proc (the whole
process: interpreter, libraries, the sample's own arrays and finufft's C allocations; not
``ru_maxrss``, which Linux carries over from the parent through fork + exec) next to the same
subprocess's RSS just before the compute, and tracemalloc's peak of the Python/numpy
allocations during the compute.

Usage: ``python benchmarks/bench_correlation.py [--quick] [--samples 20] [--threads T]``.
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
from stresscorr.correlation import StressCorrelation, direct_sum, wavevectors

EPS = 1e-9


def make_samples(n: int, count: int, seed: int = 0) -> list[Sample]:
    rng = np.random.default_rng(seed)
    side = np.sqrt(n)  # a = 1
    return [
        Sample(rng.uniform(0, side, (n, 2)), rng.standard_normal((n, 3)), (side, side)) for _ in range(count)
    ]


def time_estimator(samples: list[Sample], m: int, opts: dict, band: tuple[float, float] = (0.0, 1.0)) -> float:
    est = StressCorrelation(m, eps=EPS, finufft_opts=opts, band=band)
    est.compute(samples[0])  # warm-up: plan creation
    t0 = time.perf_counter()
    for s in samples:
        est.compute(s, reset=False)
    return (time.perf_counter() - t0) / len(samples)


def time_bare_finufft(samples: list[Sample], m: int, opts: dict) -> float:
    prepared = []
    for s in samples:
        x = 2 * np.pi * np.asarray(s.positions[:, 0]) / s.box[0]
        y = 2 * np.pi * np.asarray(s.positions[:, 1]) / s.box[1]
        c = np.ascontiguousarray((s.areas[:, None] * s.stress).T, dtype=complex)
        prepared.append((x, y, c))
    finufft.nufft2d1(*prepared[0], (m, m), eps=EPS, isign=-1, **opts)
    t0 = time.perf_counter()
    for x, y, c in prepared:
        finufft.nufft2d1(x, y, c, (m, m), eps=EPS, isign=-1, **opts)
    return (time.perf_counter() - t0) / len(prepared)


def time_direct(sample: Sample, m: int, n_modes_timed: int) -> float:
    qx, qy = wavevectors(sample.box, m)
    rng = np.random.default_rng(1)
    pick = rng.choice(m * m, n_modes_timed, replace=False)
    w = sample.areas[:, None] * sample.stress
    t0 = time.perf_counter()
    direct_sum(sample.positions, w, qx.ravel()[pick], qy.ravel()[pick])
    return (time.perf_counter() - t0) * (m * m) / n_modes_timed


MEMORY_CHILD = r"""
import json, resource, sys, tracemalloc
import numpy as np
from stresscorr import Sample
from stresscorr.correlation import StressCorrelation
n, m = int(sys.argv[1]), int(sys.argv[2])
opts = json.loads(sys.argv[3])
rng = np.random.default_rng(0)
side = np.sqrt(n)
s = Sample(rng.uniform(0, side, (n, 2)), rng.standard_normal((n, 3)), (side, side))
def status_mb(key):
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(key):
                return int(line.split()[1]) / 1024
before = status_mb("VmRSS")
tracemalloc.start()
est = StressCorrelation(m, eps=1e-9, finufft_opts=opts)
est.compute(s)
est.compute(s, reset=False)
_, peak = tracemalloc.get_traced_memory()
tracemalloc.stop()
print(json.dumps({"rss_before_mb": before, "hwm_mb": status_mb("VmHWM"),
                  "maxrss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                  "tracemalloc_peak_mb": peak / 2**20}))
"""


def measure_memory(n: int, m: int, opts: dict) -> dict:
    out = subprocess.run(
        [sys.executable, "-c", MEMORY_CHILD, str(n), str(m), json.dumps(opts)],
        check=True, capture_output=True, text=True,
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="few samples, small scaling series, small memory run")
    parser.add_argument("--samples", type=int, default=20)
    parser.add_argument("--threads", type=int, default=0, help="finufft nthreads (0: finufft's default)")
    args = parser.parse_args()
    opts = {"nthreads": args.threads} if args.threads else {}
    count = 3 if args.quick else args.samples
    print(f"finufft {finufft.__version__}, eps = {EPS:g}, threads = {args.threads or 'default'}, samples = {count}")

    n = 22_400
    samples = make_samples(n, count)
    print(f"\nN = {n}")
    print(f"{'M':>5} {'estimator':>12} {'bare finufft':>13} {'overhead':>9} {'direct (extrap.)':>17} {'speedup':>9}")
    for m in (128, 256):
        t_est = time_estimator(samples, m, opts)
        t_bare = time_bare_finufft(samples, m, opts)
        t_direct = time_direct(samples[0], m, 64 if args.quick else 256)
        print(
            f"{m:5d} {t_est * 1e3:10.2f}ms {t_bare * 1e3:11.2f}ms {t_est / t_bare:8.2f}x "
            f"{t_direct:15.2f}s {t_direct / t_est:8.0f}x"
        )
    print("(direct sum timed on a random subset of modes and scaled by M^2 / subset)")

    print("\nscaling in N (M = 256; profile band 0 < qa <= 0.5, which M = 256 covers up to N = 1e6)")
    series = (10_000, 100_000) if args.quick else (10_000, 31_623, 100_000, 316_228, 1_000_000)
    for n in series:
        ss = make_samples(n, 2 if n > 300_000 else 3, seed=n)
        t = time_estimator(ss, 256, opts, band=(0.0, 0.5))
        print(f"  N = {n:>9,d}: {t * 1e3:9.2f} ms/sample, {t / n * 1e9:7.1f} ns/particle")

    n_mem, m_mem = (100_000, 256) if args.quick else (1_000_000, 512)
    mem = measure_memory(n_mem, m_mem, opts)
    print(
        f"\npeak memory at N = {n_mem:,d}, M = {m_mem} (fresh subprocess): VmHWM = {mem['hwm_mb']:.0f} MB "
        f"(RSS before the compute, with the sample loaded: {mem['rss_before_mb']:.0f} MB; "
        f"tracemalloc peak during compute: {mem['tracemalloc_peak_mb']:.0f} MB)"
    )


if __name__ == "__main__":
    main()
