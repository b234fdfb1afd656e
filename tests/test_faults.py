"""Faults: killed parents leave no child behind, concurrent runs on one directory are refused."""

import errno
import json
import os
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from stresscorr.results import read_tree
from test_end_to_end import cli, write_config

pytestmark = pytest.mark.lammps


def _processes_mentioning(text: str) -> list[int]:
    """Pids of live processes whose command line contains ``text`` (Linux /proc)."""
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
            state = (entry / "stat").read_text().split(")")[-1].split()[0]
        except OSError:
            continue
        if text in cmdline and state != "Z":
            pids.append(int(entry.name))
    return pids


def _wait_for(predicate, timeout: float) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.05)
    return predicate()


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="needs /proc to list processes")
@pytest.mark.parametrize("n_mpi", [1, 2])
def test_no_lammps_child_outlives_a_killed_run(tmp_path, n_mpi):
    """Also under mpiexec, where the LAMMPS ranks are grandchildren of the run."""
    cfg = write_config(tmp_path, n=2)
    text = cfg.read_text().replace("relax_steps = 300", f"relax_steps = 200000\nn_mpi = {n_mpi}")
    cfg.write_text(text)  # long enough to be killed mid-sample
    out = tmp_path / "run"
    proc = subprocess.Popen(cli("run", str(cfg), "--out", str(out)), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    marker = str(out / "samples")
    try:
        assert _wait_for(lambda: _processes_mentioning(marker), 60), "no LAMMPS child started"
        os.kill(proc.pid, signal.SIGKILL)  # the parent only, not its process group
        proc.wait()
        assert _wait_for(lambda: not _processes_mentioning(marker), 1.0), \
            f"children still running a second after SIGKILL of the run: {_processes_mentioning(marker)}"
    finally:
        for pid in _processes_mentioning(marker):
            os.kill(pid, signal.SIGKILL)


# ------------------------------------------------------------------ directory lock, corrupt files, full disk
from stresscorr.config import parse_config  # noqa: E402
from stresscorr.errors import RunError  # noqa: E402
from stresscorr.locking import LOCK_NAME, DirectoryLock  # noqa: E402
from stresscorr.pipeline import run_pipeline  # noqa: E402
from stresscorr.theory import ElasticTensor  # noqa: E402

from synthetic import airy_samples  # noqa: E402


def _config():
    return parse_config({"run": {"name": "synthetic", "source": "data"}, "data": {"paths": ["x"]},
                         "analysis": {"n_modes": 32, "q_cuts": [1.0]}, "theory": {}})


@pytest.fixture(scope="module")
def samples():
    return airy_samples(ElasticTensor.isotropic(2.0, 1.0), n=3)


def _quiet(message):
    pass


def test_a_second_run_on_a_locked_directory_is_refused_at_once(tmp_path, samples):
    with DirectoryLock(tmp_path / LOCK_NAME, what=f"output directory {tmp_path}", command="stresscorr run"):
        t0 = time.monotonic()
        with pytest.raises(Exception, match=rf"output directory {tmp_path} is in use by another stresscorr process \(pid {os.getpid()}") as info:
            run_pipeline(_config(), tmp_path, samples=samples, progress=False, log=_quiet)
        assert time.monotonic() - t0 < 1.0 and info.value.exit_status == 2
        assert not (tmp_path / "results.h5").exists()
    run_pipeline(_config(), tmp_path, samples=samples, progress=False, log=_quiet)  # free again
    assert (tmp_path / "results.h5").exists()


def test_concurrent_cli_run_is_refused_while_the_first_completes(tmp_path):
    cfg = write_config(tmp_path, n=2)
    out = tmp_path / "run"
    first = subprocess.Popen(cli("run", str(cfg), "--out", str(out)), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert _wait_for(lambda: (out / LOCK_NAME).exists() and (out / LOCK_NAME).read_text().strip(), 60)
        second = subprocess.run(cli("run", str(cfg), "--out", str(out)), capture_output=True, text=True, timeout=60)
        assert second.returncode == 2
        lines = second.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"stresscorr: error: output directory {out} is in use")
        assert f"pid {first.pid}" in lines[0]
        stdout, stderr = first.communicate(timeout=600)
        assert first.returncode == 0, stderr
        assert json.loads((out / "summary.json").read_text())["n_samples"] == 2
    finally:
        if first.poll() is None:
            first.kill()
            first.communicate()


@pytest.mark.parametrize("victim", ["results.h5", "stages.json"])
def test_truncated_results_or_stages_are_recomputed(tmp_path, samples, victim):
    run_pipeline(_config(), tmp_path, samples=samples, progress=False, log=_quiet)
    before = read_tree(tmp_path / "results.h5")["maps"]["mean"]
    path = tmp_path / victim
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])  # a crash in the middle of a write
    messages = []
    run_pipeline(_config(), tmp_path, samples=samples, progress=False, log=messages.append)
    assert not any("correlations up to date" in m for m in messages)
    np.testing.assert_array_equal(read_tree(tmp_path / "results.h5")["maps"]["mean"], before)


def test_a_full_disk_is_one_clear_error_and_a_rerun_finishes(tmp_path, samples, monkeypatch):
    import stresscorr.pipeline as pipeline

    real = pipeline.write_tree  # the pipeline's own name for stresscorr.results.write_tree

    def full(path, *args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device", str(path))

    monkeypatch.setattr(pipeline, "write_tree", full)
    with pytest.raises(RunError, match=r"no space left on the device while writing .*results.h5; finished samples and stages are kept"):
        run_pipeline(_config(), tmp_path, samples=samples, progress=False, log=_quiet)
    assert not (tmp_path / "results.h5").exists()
    assert not list(tmp_path.glob(".*.tmp"))
    monkeypatch.setattr(pipeline, "write_tree", real)
    summary = run_pipeline(_config(), tmp_path, samples=samples, progress=False, log=_quiet)
    assert summary["n_samples"] == 3


def test_an_unwritable_output_directory_is_a_run_error(tmp_path, samples, monkeypatch):
    import stresscorr.locking as locking

    def denied(self):  # what os.open raises in a directory without write permission
        raise PermissionError(errno.EACCES, "Permission denied", str(self.path))

    monkeypatch.setattr(locking.DirectoryLock, "acquire", denied)
    with pytest.raises(RunError, match=r"^cannot write to the output directory .*/out: Permission denied$"):
        run_pipeline(_config(), tmp_path / "out", samples=samples, progress=False, log=_quiet)


# ------------------------------------------------------------------ a child killed mid-sample
@pytest.mark.skipif(not Path("/proc").is_dir(), reason="needs /proc to list processes")
def test_a_child_killed_mid_sample_fails_that_sample_only_and_a_rerun_redoes_it(tmp_path):
    """kill -9 of one sample's LAMMPS child (what the OOM killer does): the sample is recorded failed with
    its seed and log, the ensemble goes on, the run exits 0, and a rerun redoes just that sample."""
    cfg = write_config(tmp_path, n=2)
    cfg.write_text(cfg.read_text().replace("relax_steps = 300", "relax_steps = 20000"))  # seconds: time to kill it
    out = tmp_path / "run"
    proc = subprocess.Popen(cli("run", str(cfg), "--out", str(out)), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    victim = str(out / "samples" / "sample_0000")  # the runner's command line names its sample directory
    try:
        assert _wait_for(lambda: _processes_mentioning(victim), 120), "sample 0 never started"
        for pid in _processes_mentioning(victim):
            os.kill(pid, signal.SIGKILL)
        stdout, stderr = proc.communicate(timeout=600)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    assert proc.returncode == 0, stderr
    assert "1 of 2 samples failed (see summary.json); analysing 1" in stderr
    assert "1 failed" in stdout
    summary = json.loads((out / "summary.json").read_text())
    assert summary["n_samples"] == 1 and summary["n_failed"] == 1
    (failed,) = summary["failed_samples"]
    assert failed["index"] == 0 and failed["seed"] == summary["seeds"][0] and failed["kind"] == "crashed"
    assert "exited with code -9" in failed["error"]
    assert failed["log"].endswith("sample_0000/log.lammps")
    assert not (out / "samples" / "sample_0000.npz").exists() and (out / "samples" / "sample_0001.npz").exists()

    rerun = subprocess.run(cli("run", str(cfg), "--out", str(out)), capture_output=True, text=True, timeout=600)
    assert rerun.returncode == 0, rerun.stderr
    assert "skipping 1 finished sample(s)" in rerun.stderr
    again = json.loads((out / "summary.json").read_text())
    assert again["n_samples"] == 2 and again["n_failed"] == 0 and again["failed_samples"] == []
    assert (out / "samples" / "sample_0000.npz").exists()


# ------------------------------------------------------------------ samples without stress in a run
def test_a_run_leaves_out_samples_without_stress_and_says_so(tmp_path, samples):
    zero = samples[1].replace(stress=np.zeros_like(samples[1].stress), metadata={"index": 1, "seed": 11})
    messages = []
    summary = run_pipeline(_config(), tmp_path, samples=[samples[0], zero, samples[2]], progress=False, log=messages.append)
    assert "stresscorr: warning: 1 of 3 samples has all-zero stress and is left out of the averages: sample 1 (seed 11)" in messages
    assert summary["n_samples"] == 2 and summary["n_excluded"] == 1
    assert summary["excluded_samples"] == [{"label": "sample 1 (seed 11)", "reason": "all-zero stress"}]
    assert summary["tensile"] is None  # given samples: not screened for tensile contacts
    # reused correlations keep the record (results.h5), and so does 'stresscorr report'
    messages.clear()
    again = run_pipeline(_config(), tmp_path, samples=[samples[0], zero, samples[2]], progress=False, log=messages.append)
    assert any("correlations up to date" in m for m in messages)
    assert again["excluded_samples"] == summary["excluded_samples"]
    from stresscorr.pipeline import report_from_directory

    assert report_from_directory(tmp_path, log=_quiet)["excluded_samples"] == summary["excluded_samples"]
