"""Faults: killed parents leave no child behind, concurrent runs on one directory are refused."""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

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
