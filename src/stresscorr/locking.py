"""Locks on output directories and sample files: one writer at a time, stale locks taken over.

A run holds :class:`DirectoryLock` on its output directory (``DIR/.stresscorr.lock``) from
before any other work until it ends. The lock is an ``fcntl`` lock on that file, so the
kernel drops it when its holder dies, however it dies (``kill -9`` included); the file
also records the holder's pid, host and start time, which is what a refused second run
reports. A lock file whose holder is gone is taken over with a note.

Slices of one ensemble (``stresscorr simulate --samples 5-9`` on several hosts sharing
``DIR``) do not take the directory lock: each sample takes its own :class:`SampleLock`
(``DIR/samples/sample_XXXX.lock``) while it is simulated, so two slices never run the
same sample, and different samples run side by side. A sample lock is a file created with
``O_CREAT | O_EXCL`` (atomic on local file systems and on NFS), holding its owner's pid, host
and start time; it is stale, and taken over with a note, when its owner is a dead process on
this host, or when it was written on another host more than ``max_age`` seconds ago (the
owner cannot be asked there: a crashed host leaves its locks behind).
"""

from __future__ import annotations

import errno
import fcntl
import json
import os
import socket
import time
from datetime import datetime, timezone
from pathlib import Path
from typing import Callable

from .errors import InputError

__all__ = ["DirectoryLock", "LockedError", "LOCK_NAME", "SAMPLE_LOCK_AGE", "SampleLock"]

LOCK_NAME = ".stresscorr.lock"
#: Seconds an unreadable sample lock file is left alone before it is taken over.
UNREADABLE_GRACE = 60.0


class LockedError(InputError):
    """The directory (or sample) is locked by another live process (exit status 2)."""


def _holder_text(record: dict) -> str:
    parts = [f"pid {record.get('pid', '?')}"]
    if record.get("host"):
        parts.append(f"on {record['host']}")
    if record.get("started"):
        parts.append(f"since {record['started']}")
    if record.get("command"):
        parts.append(f"({record['command']})")
    return " ".join(parts)


class DirectoryLock:
    """An exclusive, non-blocking lock on ``path`` (a lock file), released on exit.

    Parameters
    ----------
    path : path-like
        The lock file (created if missing; its parent must exist).
    what : str
        What is locked, for messages (``"output directory runs/tri"``).
    command : str
        What the holder is doing, recorded in the file (``"stresscorr run"``).
    log : callable, optional
        Receives the note when a stale lock is taken over.
    """

    def __init__(self, path: str | os.PathLike, *, what: str, command: str = "",
                 log: Callable[[str], None] | None = None) -> None:
        self.path = Path(path)
        self.what = what
        self.command = command
        self.log = log
        self._fd: int | None = None
        self.taken_over: dict | None = None

    def _read(self, fd: int) -> dict:
        os.lseek(fd, 0, os.SEEK_SET)
        raw = os.read(fd, 1 << 16)
        try:
            record = json.loads(raw.decode("utf-8")) if raw.strip() else {}
        except (UnicodeDecodeError, json.JSONDecodeError):
            record = {"pid": "?", "note": "unreadable lock file"}
        return record if isinstance(record, dict) else {}

    def acquire(self) -> "DirectoryLock":
        if self._fd is not None:
            return self
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            if exc.errno not in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                os.close(fd)
                raise
            record = self._read(fd)
            os.close(fd)
            raise LockedError(
                f"{self.what} is in use by another stresscorr process ({_holder_text(record)}); "
                f"wait for it to finish or use another directory (lock file {self.path})"
            ) from None
        previous = self._read(fd)
        if previous.get("pid") not in (None, os.getpid()):
            # We hold the lock, so its previous holder is gone without releasing it.
            self.taken_over = previous
            if self.log is not None:
                self.log(f"stresscorr: taking over the lock of {self.what} left by {_holder_text(previous)}, "
                         "which is no longer running")
        record = {
            "pid": os.getpid(),
            "host": socket.gethostname(),
            "started": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "command": self.command,
            "time": time.time(),
        }
        os.ftruncate(fd, 0)
        os.lseek(fd, 0, os.SEEK_SET)
        os.write(fd, (json.dumps(record) + "\n").encode())
        os.fsync(fd)
        self._fd = fd
        return self

    def release(self) -> None:
        if self._fd is None:
            return
        try:
            os.ftruncate(self._fd, 0)  # an empty file: released cleanly
            fcntl.flock(self._fd, fcntl.LOCK_UN)
        finally:
            os.close(self._fd)
            self._fd = None

    @property
    def held(self) -> bool:
        return self._fd is not None

    def __enter__(self) -> "DirectoryLock":
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


#: Age (seconds) beyond which a sample lock written on another host is stale: a day, far above
#: the time one sample takes (minutes; the paper-size lattice about a minute on 2 cores).
SAMPLE_LOCK_AGE = 24 * 3600.0


def _alive(pid: object) -> bool:
    if not isinstance(pid, int) or pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # alive, another user's
        return True
    return True


class SampleLock:
    """An exclusive lock on one sample of an ensemble, for any number of processes on any hosts
    sharing the directory (module docstring). ``acquire()`` returns True when this process holds
    it, False when a live owner does (:attr:`holder` says who); a stale lock is taken over.
    """

    def __init__(self, path: str | os.PathLike, *, command: str = "", max_age: float = SAMPLE_LOCK_AGE,
                 log: Callable[[str], None] | None = None) -> None:
        self.path = Path(path)
        self.command = command
        self.max_age = float(max_age)
        self.log = log
        self.holder: dict = {}
        self.held = False

    def _record(self) -> dict:
        return {"pid": os.getpid(), "host": socket.gethostname(), "time": time.time(),
                "started": datetime.now(timezone.utc).isoformat(timespec="seconds"), "command": self.command}

    def _create(self) -> bool:
        """Create the lock file whole: the record is written to a file of this process's own and
        hard-linked to the lock's name (``link`` fails if the name exists, atomically, NFS
        included), so no other process ever reads a lock file half written. Where the file
        system has no hard links, ``O_CREAT | O_EXCL`` and a write (then a lock file younger
        than :data:`UNREADABLE_GRACE` that cannot be read is taken for one being written)."""
        data = (json.dumps(self._record()) + "\n").encode()
        own = self.path.with_name(f".{self.path.name}.{socket.gethostname()}.{os.getpid()}")
        try:
            fd = os.open(own, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
            try:
                os.write(fd, data)
                os.fsync(fd)
            finally:
                os.close(fd)
            try:
                os.link(own, self.path)
                return True
            except FileExistsError:
                return False
            except OSError as exc:
                if exc.errno not in (errno.EPERM, errno.ENOTSUP, errno.EOPNOTSUPP, errno.EXDEV, errno.EMLINK):
                    raise
        finally:
            own.unlink(missing_ok=True)
        try:
            fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        except FileExistsError:
            return False
        try:
            os.write(fd, data)
            os.fsync(fd)
        finally:
            os.close(fd)
        return True

    def _stale(self, record: dict) -> str | None:
        """Why the lock of ``record`` is stale, or None when its owner may be alive."""
        if not record:
            try:
                age = time.time() - self.path.stat().st_mtime
            except FileNotFoundError:
                return None
            # (only where hard links are missing can a lock file be seen before its record)
            return "an unreadable lock file" if age > UNREADABLE_GRACE else None
        if record.get("host") == socket.gethostname():
            return None if _alive(record.get("pid")) else "a process that is no longer running"
        age = time.time() - float(record.get("time") or 0.0)
        return f"a lock written {age / 3600:.1f} h ago on another host" if age > self.max_age else None

    def acquire(self) -> bool:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        for _ in range(3):  # a race with another taker: try again
            if self._create():
                self.held = True
                return True
            try:
                record = json.loads(self.path.read_text(encoding="utf-8") or "{}")
            except FileNotFoundError:
                continue  # released meanwhile
            except (UnicodeDecodeError, json.JSONDecodeError):
                record = {}
            why = self._stale(record if isinstance(record, dict) else {})
            if why is None:
                self.holder = record
                return False
            if self.log is not None:
                self.log(f"stresscorr: taking over the lock of {self.path.name} left by "
                         f"{_holder_text(record) if record else 'an unknown process'} ({why})")
            self.path.unlink(missing_ok=True)
        self.holder = {"note": "lock contended"}
        return False

    def release(self) -> None:
        if self.held:
            self.path.unlink(missing_ok=True)
            self.held = False

    @property
    def holder_text(self) -> str:
        return _holder_text(self.holder) if self.holder else "another process"
