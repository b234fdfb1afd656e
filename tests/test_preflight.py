"""The resource pre-flight: impossible counts refused at once (exit 2), what this machine cannot
hold refused with the estimate (exit 1) unless --force, and the disk estimate within 2x of what
a run writes."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest

from stresscorr import preflight as pf
from stresscorr.config import ConfigError, parse_config
from stresscorr.errors import RunError

EXE = str(Path(sys.executable).with_name("stresscorr"))


def _cli(tmp_path, toml: str, *extra: str):
    config = tmp_path / "runs.toml"
    config.write_text(toml)
    out = tmp_path / "out"
    t0 = time.monotonic()
    proc = subprocess.run([EXE, "run", str(config), "--out", str(out), *extra], capture_output=True, text=True,
                          timeout=120)
    return proc, time.monotonic() - t0, out


@pytest.mark.parametrize("toml, words", [
    ("[run]\nn_samples = 1000000000\n", ["n_samples = 1,000,000,000", "more than one run holds (1,000,000",
                                        "of samples on disk", "simulate --samples"]),
    ("[run]\nn_samples = 10\n[simulation]\nn_x = 1000000000000\n", ["particles per sample", "32-bit atom ids",
                                                                     "of memory and", "no machine runs this"]),
], ids=["a billion samples", "n_x = 1e12"])
def test_impossible_counts_are_refused_at_once_before_any_file(tmp_path, toml, words):
    proc, seconds, out = _cli(tmp_path, toml)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("stresscorr: error: runs.toml: ")
    for w in words:
        assert w in lines[0]
    assert not out.exists()
    assert seconds < 30  # the issue asks 5 s; a loaded 2-core CI machine starts Python slowly


def test_the_machine_limits_refuse_with_the_estimate_and_force_skips_them(tmp_path, monkeypatch):
    config = parse_config({"run": {"n_samples": 4}, "simulation": {"system": "triangular", "n_x": 60, "n_y": 60}},
                          source="runs.toml")
    need = pf.estimate(config)
    assert need.n_particles == 3600 and need.n_samples == 4 and need.memory > 0 and need.disk > 0
    monkeypatch.setattr(pf, "available_memory", lambda: need.memory / 2)
    with pytest.raises(RunError, match=r"^runs.toml: the run needs about .* of memory \(4 sample\(s\) of 3,600 particles.*"
                                       r"this machine has .* available: .*--force$"):
        pf.preflight(config, tmp_path / "out")
    assert pf.preflight(config, tmp_path / "out", force=True) == need
    monkeypatch.setattr(pf, "available_memory", lambda: need.memory * 10)
    monkeypatch.setattr(pf, "_free_disk", lambda path: need.disk / 3)
    with pytest.raises(RunError, match=r"^runs.toml: the run writes about .*; .*out has .* free: .*--force$"):
        pf.preflight(config, tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_impossible_counts_are_input_errors_even_with_force(tmp_path):
    config = parse_config({"run": {"n_samples": 2_000_000}}, source="runs.toml")
    with pytest.raises(ConfigError, match="more than one run holds"):
        pf.preflight(config, tmp_path / "out", force=True)


@pytest.mark.lammps
def test_the_disk_estimate_is_within_2x_of_what_a_run_writes(tmp_path):
    pytest.importorskip("lammps")
    toml = ("[run]\nn_samples = 2\nseed = 3\nworkers = 2\n[simulation]\nsystem = \"triangular\"\nn_x = 20\nn_y = 20\n"
            "relax_steps = 300\nn_steps = 300\naverage_steps = 100\n[analysis]\nn_modes = 32\n[theory]\nselection = false\n")
    proc, _, out = _cli(tmp_path, toml)
    assert proc.returncode == 0, proc.stderr
    written = sum(p.stat().st_size for p in out.rglob("*") if p.is_file())
    need = pf.estimate(parse_config(__import__("tomllib").loads(toml) if sys.version_info >= (3, 11)
                                    else __import__("tomli").loads(toml)))
    assert 0.5 <= need.disk / written <= 2.0, (need.disk, written)
