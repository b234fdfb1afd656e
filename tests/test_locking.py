"""Directory locks: a second holder is refused with the first one's pid; dead holders are taken over."""

import json
import os
import signal
import subprocess
import sys

import pytest

from stresscorr.errors import InputError
from stresscorr.locking import DirectoryLock, LockedError

HOLD = """
import sys, time
from stresscorr.locking import DirectoryLock
lock = DirectoryLock(sys.argv[1], what="output directory X", command="test holder").acquire()
print("held", flush=True)
time.sleep(60)
"""


def _holder(path):
    proc = subprocess.Popen([sys.executable, "-c", HOLD, str(path)], stdout=subprocess.PIPE, text=True)
    with proc.stdout:
        assert proc.stdout.readline().strip() == "held"
    return proc


def test_second_holder_is_refused_naming_the_first(tmp_path):
    path = tmp_path / "lock"
    proc = _holder(path)
    try:
        with pytest.raises(LockedError, match=rf"output directory X is in use by another stresscorr process \(pid {proc.pid} on .*test holder"):
            DirectoryLock(path, what="output directory X").acquire()
    finally:
        proc.kill()
        proc.wait()
    assert issubclass(LockedError, InputError) and LockedError.exit_status == 2


def test_lock_of_a_killed_holder_is_taken_over_with_a_note(tmp_path):
    path = tmp_path / "lock"
    proc = _holder(path)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    notes = []
    lock = DirectoryLock(path, what="output directory X", log=notes.append).acquire()
    try:
        assert lock.taken_over["pid"] == proc.pid
        assert len(notes) == 1 and f"left by pid {proc.pid}" in notes[0] and "no longer running" in notes[0]
        assert json.loads(path.read_text())["pid"] == os.getpid()
    finally:
        lock.release()


def test_clean_release_leaves_nothing_to_take_over(tmp_path):
    path = tmp_path / "lock"
    with DirectoryLock(path, what="d") as lock:
        assert lock.held
        with pytest.raises(LockedError):  # another open file description, same process
            DirectoryLock(path, what="d").acquire()
    assert path.read_text() == ""
    notes = []
    with DirectoryLock(path, what="d", log=notes.append) as again:
        assert again.taken_over is None and notes == []
