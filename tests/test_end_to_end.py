"""End to end with LAMMPS: a tiny run, and runs killed mid-ensemble that resume losing nothing."""

import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from stresscorr.results import read_tree

pytestmark = pytest.mark.lammps

TINY = """
[run]
name = "tiny"
n_samples = {n}
seed = 7
workers = 1

[simulation]
system = "triangular"
n_x = 12
n_y = 12
relax_steps = 300
n_steps = 200
thermo_every = 100

[analysis]
n_modes = 24
q_band = [0.0, 1.6]
n_theta = 12
q_cuts = [1.0]
gr_rmax = 2.5
"""


def write_config(tmp_path, n=3):
    path = tmp_path / "tiny.toml"
    path.write_text(TINY.format(n=n))
    return path


def cli(*args):
    return [sys.executable, "-m", "stresscorr.cli", *args]


def sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_tiny_run_end_to_end(tmp_path):
    cfg = write_config(tmp_path)
    out = tmp_path / "run"
    proc = subprocess.run(cli("run", str(cfg), "--out", str(out)), capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["system"] == "triangular" and summary["n_particles"] == 144 and summary["n_samples"] == 3
    assert set(summary["theory_r2"]) == {"xxxx", "yyyy", "xyxy", "xxyy", "xxxy", "yyxy"}
    assert np.isfinite(summary["force_balance_ratio"]) and 0 <= summary["force_balance_ratio"] <= 1
    assert summary["versions"]["lammps"] != "not installed" and len(summary["seeds"]) == 3
    for name in ("pair_distribution", "correlation_maps", "angular_profiles", "qcuts", "theory_maps"):
        assert (out / "figures" / f"{name}.png").exists()
    assert "R<sup>2</sup>" in (out / "report.html").read_text()
    # The LAMMPS input is kept beside each sample.
    assert (out / "samples" / "sample_0000" / "in.lammps").exists()
    # Rerun: nothing recomputed.
    again = subprocess.run(cli("run", str(cfg), "--out", str(out)), capture_output=True, text=True, timeout=600)
    assert again.returncode == 0
    assert "skipping 3 finished sample(s)" in again.stderr and "reusing" in again.stderr


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM])
def test_killed_run_resumes_without_recomputing(tmp_path, sig):
    n = 4
    cfg = write_config(tmp_path, n=n)
    out = tmp_path / "killed"
    proc = subprocess.Popen(cli("run", str(cfg), "--out", str(out)), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    first = out / "samples" / "sample_0000.npz"
    deadline = time.monotonic() + 300
    while not first.exists() and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    os.killpg(proc.pid, sig)
    proc.wait(timeout=60)
    finished = sorted((out / "samples").glob("sample_*.npz"))
    assert 1 <= len(finished) < n, "the run must be killed mid-ensemble"
    before = {p.name: (sha(p), p.stat().st_mtime_ns) for p in finished}

    resumed = subprocess.run(cli("run", str(cfg), "--out", str(out)), capture_output=True, text=True, timeout=600)
    assert resumed.returncode == 0, resumed.stderr
    assert f"skipping {len(finished)} finished sample(s)" in resumed.stderr
    for name, (digest, mtime) in before.items():
        p = out / "samples" / name
        assert sha(p) == digest and p.stat().st_mtime_ns == mtime
    assert not list(out.rglob("*.tmp")), "no half-written file may remain"

    fresh = tmp_path / "fresh"
    subprocess.run(cli("run", str(cfg), "--out", str(fresh)), capture_output=True, text=True, timeout=600, check=True)
    for k in range(n):
        name = f"sample_{k:04d}.npz"
        with np.load(out / "samples" / name) as a, np.load(fresh / "samples" / name) as b:
            np.testing.assert_array_equal(a["stress"], b["stress"])
    # Same seeds, same machine: bit-identical samples and maps (the pipeline runs finufft
    # on one thread, whose summation order is fixed).
    ra, rb = read_tree(out / "results.h5"), read_tree(fresh / "results.h5")
    np.testing.assert_array_equal(ra["maps"]["mean"], rb["maps"]["mean"])
    np.testing.assert_array_equal(ra["maps"]["stderr"], rb["maps"]["stderr"])


def test_failed_simulation_is_reported_with_its_log(tmp_path):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(TINY.format(n=2).replace("thermo_every = 100", "thermo_every = 100\ntimestep = 0.5"))
    out = tmp_path / "bad"
    proc = subprocess.run(cli("run", str(cfg), "--out", str(out)), capture_output=True, text=True, timeout=600)
    assert proc.returncode == 1  # a run-time failure that stops the job, not bad input
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith("stresscorr: error: no finished sample to analyse (2 failed); first error:")
    assert "log.lammps" in proc.stderr
    failed = sorted((out / "samples").glob("*.failed.json"))
    assert len(failed) == 2
    # No result is produced from nothing.
    assert not (out / "results.h5").exists()


def test_measured_elastic_constants_fix_everything_but_g(tmp_path):
    cfg = tmp_path / "el.toml"
    cfg.write_text(TINY.format(n=2) + '\n[theory]\nmodel = "isotropic"\nmeasure_elastic = true\n')
    out = tmp_path / "el"
    proc = subprocess.run(cli("run", str(cfg), "--out", str(out)), capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    s = json.loads((out / "summary.json").read_text())
    c = s["elastic_constants_measured"]["constants"]
    # A triangular lattice is elastically isotropic: C11 = C22 and C66 = (C11 - C12) / 2.
    assert c["C11"] == pytest.approx(c["C22"], rel=0.02)
    assert c["C66"] == pytest.approx((c["C11"] - c["C12"]) / 2, rel=0.05)
    m = s["measured_tensor_comparison"]
    assert m["g"] > 0 and np.isfinite(m["g_stderr"])
    assert set(m["r2"]) == set(s["theory_r2"])
    assert "Independently measured elastic constants" in (out / "report.html").read_text()
    again = subprocess.run(cli("run", str(cfg), "--out", str(out)), capture_output=True, text=True, timeout=600)
    assert "elastic constants up to date" in again.stderr


def test_simulate_slices_then_analyze_npz(tmp_path):
    cfg = write_config(tmp_path, n=3)
    out = tmp_path / "sim"
    for part in ("0-1", "2"):
        proc = subprocess.run(cli("simulate", str(cfg), "--out", str(out), "--samples", part),
                              capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, proc.stderr
    files = sorted((out / "samples").glob("sample_*.npz"))
    assert [f.name for f in files] == ["sample_0000.npz", "sample_0001.npz", "sample_0002.npz"]
    ana = tmp_path / "ana"
    proc = subprocess.run(cli("analyze", *map(str, files), "--format", "npz", "--config", str(cfg), "--out", str(ana)),
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert json.loads((ana / "summary.json").read_text())["n_samples"] == 3
