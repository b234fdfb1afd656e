"""The stage records of a run directory: digests, checksums, and the directory's lock.

A run is a sequence of stages (samples, correlations, theory, figures, report); each records
in ``DIR/stages.json`` a digest of its inputs and the SHA-256 of each file it wrote
(:class:`Stages`). A stage is reused only when its digest matches *and* every file it
recorded is still there with the same checksum. :func:`locked` holds the lock of ``DIR``
(:mod:`stresscorr.locking`) for a command and turns a full disk or an unwritable directory
into one :class:`~stresscorr.errors.RunError` that says what was kept. :func:`provenance`
is what every result file records of the run that wrote it.
"""

from __future__ import annotations

import errno
import hashlib
import json
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from .errors import RunError
from .locking import LOCK_NAME, DirectoryLock
from .results import versions, write_json
from .sample import Sample

__all__ = ["Stages", "file_digest", "locked", "provenance", "sample_digest"]


class Stages:
    """Per-stage records in ``DIR/stages.json``: the digest of the stage's inputs and the
    SHA-256 of each file it wrote.

    A stage is reused only when its digest matches *and* every file it recorded is still
    there with the same checksum: a file truncated or corrupted by a crash (or by hand) makes
    the stage run again. A truncated ``stages.json`` is read as empty (every stage reruns;
    finished samples are verified separately and kept). When a later stage rewrites a file
    that an earlier one recorded (the theory group added to ``results.h5``), the earlier
    stage's checksum follows, because the rewrite keeps that stage's content.
    """

    def __init__(self, out_dir: Path):
        self.dir = out_dir
        self.path = out_dir / "stages.json"
        try:
            raw = json.loads(self.path.read_text(encoding="utf-8"))
        except (FileNotFoundError, json.JSONDecodeError, UnicodeDecodeError):
            raw = {}
        # Records of older versions (a bare digest string) carry no checksums: not reused.
        self.done = {k: v for k, v in raw.items() if isinstance(v, dict) and "digest" in v} if isinstance(raw, dict) else {}

    def _name(self, path: Path) -> str:
        return Path(path).resolve().relative_to(self.dir.resolve()).as_posix()

    def fresh(self, stage: str, digest: str, outputs: Sequence[Path]) -> bool:
        record = self.done.get(stage)
        if record is None or record["digest"] != digest or not all(p.exists() for p in outputs):
            return False
        for name, sha in record.get("files", {}).items():
            path = self.dir / name
            if not path.is_file() or file_digest([path])[0] != sha:
                return False
        return True

    def mark(self, stage: str, digest: str, outputs: Sequence[Path] = ()) -> None:
        files = {self._name(p): file_digest([p])[0] for p in outputs}
        for record in self.done.values():
            for name in files.keys() & record.get("files", {}).keys():
                record["files"][name] = files[name]
        self.done[stage] = {"digest": digest, "files": files}
        write_json(self.path, self.done)

    def unmark(self, stage: str) -> None:
        """Forget a stage before recomputing it, so that a run killed halfway never pairs
        the old digest with new (or half-written) outputs."""
        if self.done.pop(stage, None) is not None:
            write_json(self.path, self.done)

    def key(self, stage: str) -> str:
        record = self.done.get(stage)
        return record["digest"] if record else "none"


def sample_digest(samples: Sequence[Sample]) -> str:
    """A digest of samples given in memory (positions, stresses, areas, box, origin, periodicity)."""
    h = hashlib.sha256()
    for s in samples:
        for arr in (s.positions, s.stress, s.areas, np.asarray(s.box), np.asarray(s.origin)):
            h.update(np.ascontiguousarray(arr, dtype=float).tobytes())
        h.update(b"p" if s.periodic else b"b")
    return h.hexdigest()[:16]


def file_digest(paths: Sequence[Path]) -> list[str]:
    """The first 16 hex digits of each file's SHA-256."""
    out = []
    for p in paths:
        h = hashlib.sha256()
        with open(p, "rb") as f:
            for chunk in iter(lambda: f.read(1 << 20), b""):
                h.update(chunk)
        out.append(h.hexdigest()[:16])
    return out


@contextmanager
def locked(out_dir: Path, command: str, log: Callable[[str], None]):
    """Create ``out_dir``, hold its lock, and turn a full disk or an unwritable directory into
    one :class:`RunError` that says what was kept."""
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        lock = DirectoryLock(out_dir / LOCK_NAME, what=f"output directory {out_dir}", command=command, log=log)
        lock.acquire()
    except PermissionError as exc:
        raise RunError(f"cannot write to the output directory {out_dir}: {exc.strerror or exc}") from exc
    try:
        yield lock
    except OSError as exc:
        if exc.errno in (errno.ENOSPC, errno.EDQUOT):
            raise RunError(f"{out_dir}: no space left on the device while writing {exc.filename or 'a result'}; "
                           "finished samples and stages are kept, free some space and rerun the same command") from exc
        if exc.errno in (errno.EACCES, errno.EROFS):
            raise RunError(f"cannot write to {exc.filename or out_dir}: {exc.strerror}") from exc
        raise
    finally:
        lock.release()


def provenance(config, seeds: Sequence[int], system: str) -> dict[str, Any]:
    """The attributes of ``results.h5``: package version, the full configuration, seeds, system."""
    return {"stresscorr_version": versions()["stresscorr"], "config": config.to_dict(), "seeds": list(seeds),
            "system": system}
