"""Per-sample locks: two ``stresscorr simulate`` slices over one ensemble run each sample once.

:class:`stresscorr.locking.SampleLock` on its own (held, busy, stale on this host, stale and
fresh on another host), then two CLI processes started together over the same six samples.
"""

import json
import os
import re
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from stresscorr.locking import SampleLock


def _write_lock(path: Path, **record) -> None:
    path.write_text(json.dumps({"pid": 1, "host": socket.gethostname(), "time": time.time(), **record}))


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_a_free_lock_is_taken_and_released(tmp_path):
    lock = SampleLock(tmp_path / "sample_0000.lock")
    assert lock.acquire() and lock.held
    record = json.loads(lock.path.read_text())
    assert record["pid"] == os.getpid() and record["host"] == socket.gethostname()
    other = SampleLock(lock.path)
    assert not other.acquire() and not other.held
    assert f"pid {os.getpid()}" in other.holder_text
    lock.release()
    assert not lock.path.exists()
    assert other.acquire()


def test_a_lock_of_a_dead_process_on_this_host_is_taken_over(tmp_path):
    path = tmp_path / "sample_0001.lock"
    _write_lock(path, pid=_dead_pid())
    notes = []
    lock = SampleLock(path, log=notes.append)
    assert lock.acquire()
    assert json.loads(path.read_text())["pid"] == os.getpid()
    assert len(notes) == 1 and "no longer running" in notes[0] and "sample_0001.lock" in notes[0]


def test_an_unreadable_lock_is_left_alone_while_young(tmp_path):
    # a lock file seen before its record (possible only where hard links are missing) is
    # one being written: taken over only when older than UNREADABLE_GRACE (a CI run took over
    # a half-written lock and ran a sample twice before the record was written whole)
    from stresscorr.locking import UNREADABLE_GRACE

    path = tmp_path / "sample_0005.lock"
    path.write_text("")
    lock = SampleLock(path)
    assert not lock.acquire() and path.read_text() == ""
    old = time.time() - UNREADABLE_GRACE - 5
    os.utime(path, (old, old))
    notes = []
    lock = SampleLock(path, log=notes.append)
    assert lock.acquire() and json.loads(path.read_text())["pid"] == os.getpid()
    assert len(notes) == 1 and "unreadable lock file" in notes[0]
    # the lock is created whole: no file of this process's own is left beside it
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sample_0005.lock"]


def test_a_live_process_on_this_host_keeps_its_lock(tmp_path):
    path = tmp_path / "sample_0002.lock"
    _write_lock(path, pid=os.getppid())  # our parent: alive
    lock = SampleLock(path)
    assert not lock.acquire()
    assert lock.holder["pid"] == os.getppid()


def test_another_host_keeps_its_lock_until_it_is_older_than_max_age(tmp_path):
    path = tmp_path / "sample_0003.lock"
    _write_lock(path, host="elsewhere.invalid", time=time.time() - 600.0)
    assert not SampleLock(path, max_age=3600.0).acquire()
    notes = []
    lock = SampleLock(path, max_age=60.0, log=notes.append)
    assert lock.acquire()
    assert "another host" in notes[0]


TOML = """
[run]
name = "two"
n_samples = 6
seed = 7
[simulation]
system = "triangular"
n_x = 10
n_y = 10
relax_steps = 200
n_steps = 200
average_steps = 100
"""


@pytest.mark.lammps
def test_two_simulate_processes_compute_each_sample_once(tmp_path):
    pytest.importorskip("lammps")
    config = tmp_path / "two.toml"
    config.write_text(TOML)
    out = tmp_path / "run"
    exe = Path(sys.executable).with_name("stresscorr")
    command = [str(exe), "simulate", str(config), "--out", str(out), "--samples", "0-5"]
    procs = [subprocess.Popen(command, stderr=subprocess.PIPE, text=True) for _ in range(2)]
    logs = [p.communicate(timeout=600)[1] for p in procs]
    assert [p.returncode for p in procs] == [0, 0], logs
    ran = []
    for log in logs:
        summary = [line for line in log.splitlines() if " run" in line and "skipped" in line][-1]
        m = re.match(r"(\d+) run(?: by pid (\d+) \(([\d,-]*)\))?", summary)
        assert m, summary
        count = int(m.group(1))
        indices = _expand(m.group(3)) if m.group(3) else (list(range(6)) if count == 6 else [])
        assert len(indices) == count
        ran.append(indices)
    # every sample computed by exactly one of the two processes, and finished
    assert sorted(ran[0] + ran[1]) == list(range(6)), logs
    assert all((out / "samples" / f"sample_{k:04d}.npz").is_file() for k in range(6))
    assert not list((out / "samples").glob("*.lock"))


def _expand(ranges: str) -> list[int]:
    out = []
    for part in ranges.split(","):
        lo, _, hi = part.partition("-")
        out += list(range(int(lo), int(hi or lo) + 1))
    return out
