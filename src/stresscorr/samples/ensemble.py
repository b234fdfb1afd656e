"""Ensembles of independent samples: seeds, resumable output, local or Dask execution.

Each sample ``k`` is a pure function of ``(config, seed_k)``. Seeds come from one base seed
through :class:`numpy.random.SeedSequence`: ``seed_k`` is the first 32-bit word of the state
of ``SeedSequence(base_seed).spawn(n)[k]`` (= ``SeedSequence(base_seed, spawn_key=(k,))``), so
the seed of sample ``k`` does not depend on how many samples are run, nor on which slice a
cluster job runs, and spawned streams are statistically independent.
(:meth:`stresscorr.config.RunConfig.seeds` derives the same seeds.)

Output layout under ``out_dir``::

    ensemble.json               config and seeds of the ensemble (checked on reruns)
    samples/sample_0007.npz     the sample (stresscorr.io.npz: atomic, with a checksum)
    samples/sample_0007/        in.lammps, sample.data, log.lammps of that sample
    samples/sample_0007.failed.json   the error of a failed sample (removed on success)

A rerun skips samples whose ``.npz`` is complete (checksum) and says so; failed samples are
reported with their seed and log path and the ensemble goes on. Samples run side by side in
``workers`` threads, each driving its own LAMMPS child process, or on an existing
``dask.distributed`` cluster (``executor="dask"``).
"""

from __future__ import annotations

import json
import os
import re
import sys
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable, Sequence

import numpy as np

from ..io.npz import load_frames, load_sample, save_frames, save_sample, verify_sample
from ..locking import SAMPLE_LOCK_AGE, SampleLock
from ..sample import Sample
from .config import SimulationConfig
from .driver import run_sample, run_sample_frames
from .errors import SimulationError
from .lammps_input import CONTACTS_FILE, FINAL_FILE, snapshot_files

__all__ = [
    "EnsembleResult",
    "FailedSample",
    "derive_seeds",
    "load_ensemble",
    "parse_selection",
    "run_ensemble",
    "run_one",
    "sample_path",
    "sample_runs",
]

_EXECUTORS = ("local", "dask")


def derive_seeds(base_seed: int, n: int) -> list[int]:
    """The seeds of samples ``0 .. n-1`` spawned from ``base_seed`` (see the module docstring)."""
    if isinstance(base_seed, bool) or not isinstance(base_seed, (int, np.integer)) or base_seed < 0:
        raise ValueError(f"base_seed must be a non-negative integer (got {base_seed!r})")
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n_samples must be an integer >= 1 (got {n!r})")
    children = np.random.SeedSequence(int(base_seed)).spawn(int(n))
    return [int(c.generate_state(1, dtype=np.uint32)[0]) for c in children]


def parse_selection(selection: str | Iterable[int] | None, n: int) -> list[int]:
    """Sample indices from ``"5-9"``, ``"0-2,7"``, ``"3"`` or an iterable (None: all ``n``).

    Ranges are inclusive, indices 0-based and must lie in ``[0, n)``.
    """
    if selection is None:
        return list(range(n))
    if isinstance(selection, str):
        indices: list[int] = []
        for part in selection.replace(" ", "").split(","):
            m = re.fullmatch(r"(\d+)(?:-(\d+))?", part)
            if not m:
                raise ValueError(f"bad sample selection {selection!r}: use e.g. '5-9' or '0-2,7'")
            lo, hi = int(m.group(1)), int(m.group(2) or m.group(1))
            if hi < lo:
                raise ValueError(f"bad sample selection {selection!r}: range {part!r} is empty")
            indices.extend(range(lo, hi + 1))
    else:
        indices = [int(k) for k in selection]
    bad = [k for k in indices if not 0 <= k < n]
    if bad:
        raise ValueError(f"sample selection {selection!r} has indices outside 0..{n - 1}: {bad[:5]}")
    return sorted(set(indices))


def sample_path(out_dir: str | Path, index: int) -> Path:
    """``out_dir/samples/sample_XXXX.npz``."""
    return Path(out_dir) / "samples" / f"sample_{index:04d}.npz"


@dataclass(frozen=True)
class FailedSample:
    """A sample whose simulation failed: index, seed, error kind and message, log path."""

    index: int
    seed: int
    kind: str
    message: str
    log_path: str | None


@dataclass
class EnsembleResult:
    """What :func:`run_ensemble` did.

    Attributes
    ----------
    out_dir : Path
    paths : list of Path
        Finished sample files of the selection (run now or before), in index order.
    completed, skipped : list of int
        Indices run now (by this process, pid :attr:`pid`), and indices found finished and skipped.
    busy : list of int
        Indices another process was computing (their locks held): not run here, not finished yet.
    failed : list of FailedSample
    wall_s : float
    """

    out_dir: Path
    paths: list[Path] = field(default_factory=list)
    completed: list[int] = field(default_factory=list)
    skipped: list[int] = field(default_factory=list)
    failed: list[FailedSample] = field(default_factory=list)
    wall_s: float = 0.0
    busy: list[int] = field(default_factory=list)
    pid: int = field(default_factory=os.getpid)

    @property
    def ok(self) -> bool:
        """True if no sample failed."""
        return not self.failed

    def samples(self) -> list[Sample]:
        """Load the finished samples (every frame of a thermal sample, in order)."""
        return [frame for p in self.paths for frame in load_frames(p)]

    def summary(self) -> str:
        """One line: counts and failed seeds with their logs."""
        text = (f"{len(self.completed)} run" + (f" by pid {self.pid} ({_ranges(sorted(self.completed))})" if self.busy else "")
                + f", {len(self.skipped)} skipped (already finished), "
                + (f"{len(self.busy)} left to other processes ({_ranges(sorted(self.busy))}), " if self.busy else "")
                + f"{len(self.failed)} failed in {self.wall_s:.1f} s -> {self.out_dir}")
        for f in self.failed:
            text += f"\n  failed sample {f.index} (seed {f.seed}): {f.message}"
        return text


def run_one(config: SimulationConfig, seed: int, index: int, out_dir: str, timeout: float | None = None,
            keep_dumps: bool = False, lock_age: float = SAMPLE_LOCK_AGE) -> dict:
    """Simulate and save sample ``index`` (the unit of work sent to an executor).

    Its arguments pickle (the frozen config included) and it returns plain data, so it runs on
    Dask workers as well as in threads. The sample is simulated under its
    :class:`~stresscorr.locking.SampleLock`: a sample that another process (on any host sharing
    ``out_dir``) is computing is not run (``{"busy": True, "holder": ...}``), one it finished
    meanwhile is not run again (``{"ok": True, "already": True}``); a stale lock (``lock_age``)
    is taken over. Never raises for a failed sample (a
    :class:`SimulationError`, or any other error, kind ``"error"``): returns
    ``{"index", "seed", "ok": False, "kind", "message", "log_path"}`` instead.

    Raises
    ------
    TypeError
        If ``config`` is not a :class:`SimulationConfig` (a programming error, not a failed sample).
    """
    if not isinstance(config, SimulationConfig):
        raise TypeError(f"config must be a SimulationConfig (got {type(config).__name__})")
    path = sample_path(out_dir, index)
    notes: list[str] = []
    lock = SampleLock(path.with_suffix(".lock"), command=f"stresscorr sample {index}", max_age=lock_age,
                      log=notes.append)
    if not lock.acquire():  # another process (any host sharing the directory) is computing it
        return {"index": index, "seed": seed, "ok": False, "busy": True, "holder": lock.holder_text, "notes": notes}
    try:
        if verify_sample(path):  # finished by another process between our check and our lock
            return {"index": index, "seed": seed, "ok": True, "already": True, "notes": notes}
        record = _run_locked(config, seed, index, path, timeout, keep_dumps)
        record["notes"] = notes
        record["pid"] = os.getpid()
        return record
    finally:
        lock.release()


def _run_locked(config: SimulationConfig, seed: int, index: int, path: Path, timeout: float | None,
                keep_dumps: bool) -> dict:
    """:func:`run_one` of a sample whose lock this process holds."""
    workdir = path.with_suffix("")
    failed = path.with_name(path.stem + ".failed.json")
    try:
        if config.sampling == "thermal":  # the seed's snapshots, frames of one file
            frames = run_sample_frames(config, seed, workdir, timeout=timeout)
            frames = [f.replace(metadata=dict(f.metadata, index=index)) for f in frames]
            save_frames(frames, path)
            sample = frames[0]
        else:
            sample = run_sample(config, seed, workdir, timeout=timeout)
            sample = sample.replace(metadata=dict(sample.metadata, index=index))
            save_sample(sample, path)
    except Exception as exc:  # a failed sample must not stop the ensemble
        if isinstance(exc, SimulationError):
            kind, log_path = exc.kind, exc.log_path
        else:
            kind, log_path = "error", workdir / "log.lammps"
        message = str(exc) if isinstance(exc, SimulationError) else f"{type(exc).__name__}: {exc}"
        record = {"index": index, "seed": seed, "ok": False, "kind": kind, "message": message,
                  "log_path": None if log_path is None else str(log_path)}
        failed.parent.mkdir(parents=True, exist_ok=True)
        tmp = failed.with_name(failed.name + f".tmp-{os.getpid()}")
        tmp.write_text(json.dumps(record, indent=1))
        os.replace(tmp, failed)
        return record
    failed.unlink(missing_ok=True)
    if not keep_dumps:
        for name in (FINAL_FILE, CONTACTS_FILE):
            (workdir / name).unlink(missing_ok=True)
        if config.sampling == "thermal":
            for _, atoms, contacts in snapshot_files(config):
                (workdir / atoms).unlink(missing_ok=True)
                (workdir / contacts).unlink(missing_ok=True)
    return {"index": index, "seed": seed, "ok": True, "path": str(path),
            "wall_s": sample.metadata["wall_s"]}


def _write_manifest(out_dir: Path, config: SimulationConfig, seeds: list[int], base_seed: int | None) -> None:
    manifest = {"config": config.to_dict(), "seeds": seeds, "base_seed": base_seed}
    path = out_dir / "ensemble.json"
    if path.exists():
        old = json.loads(path.read_text())
        old_config = old.get("config", {})
        try:
            # A manifest written before a key was added holds no value for it: the key's
            # default is what that ensemble ran with.
            old_config = SimulationConfig.from_dict(old_config).to_dict()
        except (TypeError, ValueError):
            pass  # a key that no longer exists: compare as written
        if old_config != manifest["config"]:
            diff = sorted(k for k in manifest["config"] if old_config.get(k) != manifest["config"][k])
            raise ValueError(
                f"{out_dir} holds an ensemble with another config (differs in: {', '.join(diff)}); "
                "use a new out_dir or delete the old one"
            )
        old_seeds = old.get("seeds", [])
        short, long_ = sorted((old_seeds, seeds), key=len)
        if long_[: len(short)] != short:
            raise ValueError(f"{out_dir} holds an ensemble with other seeds; use a new out_dir")
        if len(seeds) <= len(old_seeds):
            return
        manifest["seeds"] = seeds  # the ensemble grows: samples 0..n_old-1 keep their seeds
    out_dir.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f"ensemble.json.tmp-{os.getpid()}")
    tmp.write_text(json.dumps(manifest, indent=1))
    os.replace(tmp, path)


def run_ensemble(
    config: SimulationConfig,
    seeds: int | Sequence[int],
    out_dir: str | Path,
    *,
    base_seed: int = 0,
    select: str | Iterable[int] | None = None,
    workers: int = 1,
    executor: str = "local",
    scheduler_address: str | None = None,
    client: Any = None,
    progress: bool = True,
    timeout: float | None = None,
    keep_dumps: bool = False,
    log: Callable[[str], None] | None = None,
    lock_age: float = SAMPLE_LOCK_AGE,
) -> EnsembleResult:
    """Simulate an ensemble of independent samples into ``out_dir``, resumably.

    Parameters
    ----------
    config : SimulationConfig
    seeds : int or sequence of int
        The number of samples (seeds derived from ``base_seed``, :func:`derive_seeds`) or the
        explicit seeds (sample ``k`` gets ``seeds[k]``).
    out_dir : path
    base_seed : int
        Base of the derived seeds (ignored with explicit seeds).
    select : str or iterable of int, optional
        Run only these sample indices (``"5-9"``: a slice for a cluster job array).
    workers : int
        Samples run side by side (local executor). Each uses ``config.n_mpi`` cores.
    executor : {"local", "dask"}
    scheduler_address : str, optional
        Address of an existing ``dask.distributed`` scheduler (``executor="dask"``).
    client : dask.distributed.Client, optional
        An existing client instead of ``scheduler_address``.
    progress : bool
        Progress bar with ETA (tqdm); shown only when stderr is a terminal.
    timeout : float, optional
        Seconds per sample before its LAMMPS process is killed.
    keep_dumps : bool
        Keep the LAMMPS dumps beside each sample (the ``.npz`` holds everything in them).
    log : callable, optional
        Receives the messages (skips, failures, summary); default: print to stderr.
    lock_age : float
        Seconds after which a sample lock written on another host is stale
        (:class:`~stresscorr.locking.SampleLock`).

    Returns
    -------
    EnsembleResult
    """
    if not isinstance(config, SimulationConfig):
        raise TypeError(f"config must be a SimulationConfig (got {type(config).__name__})")
    if executor not in _EXECUTORS:
        raise ValueError(f"executor must be one of {list(_EXECUTORS)} (got {executor!r})")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be an integer >= 1 (got {workers!r})")
    if executor == "dask" and client is None and scheduler_address is None:
        raise ValueError("executor 'dask' needs scheduler_address (e.g. 'tcp://host:8786') or client")
    if isinstance(seeds, (int, np.integer)) and not isinstance(seeds, bool):
        seed_list, base = derive_seeds(base_seed, int(seeds)), int(base_seed)
    else:
        seed_list, base = [int(s) for s in seeds], None
        if not seed_list or any(s < 0 for s in seed_list):
            raise ValueError(f"seeds must be a non-empty list of non-negative integers (got {seeds!r})")
    say = log or (lambda msg: print(msg, file=sys.stderr))
    out_dir = Path(out_dir).resolve()
    _write_manifest(out_dir, config, seed_list, base)
    indices = parse_selection(select, len(seed_list))

    t0 = time.perf_counter()
    result = EnsembleResult(out_dir)
    todo = []
    for k in indices:
        if verify_sample(sample_path(out_dir, k)):
            result.skipped.append(k)
        else:
            todo.append(k)
    if result.skipped:
        say(f"skipping {len(result.skipped)} finished sample(s): {_ranges(result.skipped)}")

    args = [(config, seed_list[k], k, str(out_dir), timeout, keep_dumps, lock_age) for k in todo]
    bar = _progress_bar(len(todo), progress)
    try:
        for record in _execute(args, executor, workers, scheduler_address, client):
            for note in record.get("notes", ()):
                (bar.write if bar is not None else say)(note)
            if record.get("busy"):
                result.busy.append(record["index"])
                (bar.write if bar is not None else say)(
                    f"sample {record['index']} is being computed by {record['holder']}: skipped")
            elif record.get("already"):
                result.skipped.append(record["index"])
            elif record["ok"]:
                result.completed.append(record["index"])
            else:
                failure = FailedSample(record["index"], record["seed"], record["kind"],
                                       record["message"], record["log_path"])
                result.failed.append(failure)
                (bar.write if bar is not None else say)(
                    f"sample {failure.index} (seed {failure.seed}) failed: {failure.message}"
                )
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    result.completed.sort()
    result.failed.sort(key=lambda f: f.index)
    result.paths = [sample_path(out_dir, k) for k in indices
                    if k in set(result.completed) | set(result.skipped)]
    result.wall_s = time.perf_counter() - t0
    say(result.summary())
    return result


def _execute(args: list[tuple], executor: str, workers: int, address: str | None, client: Any):
    """Yield the records of :func:`run_one` as the samples finish."""
    if not args:
        return
    if executor == "dask":
        from dask.distributed import Client
        from dask.distributed import as_completed as dask_completed

        own = client is None
        client = Client(address) if own else client
        try:
            futures = [client.submit(run_one, *a, pure=False, key=f"stresscorr-sample-{a[2]}-{a[1]}")
                       for a in args]
            for fut in dask_completed(futures):
                yield fut.result()
        finally:
            if own:
                client.close()
        return
    if workers == 1:
        for a in args:
            yield run_one(*a)
        return
    with ThreadPoolExecutor(max_workers=workers) as pool:
        futures = [pool.submit(run_one, *a) for a in args]
        for fut in as_completed(futures):
            yield fut.result()


def _progress_bar(total: int, progress: bool):
    if not progress or total == 0 or not sys.stderr.isatty():
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc="samples", unit="sample", file=sys.stderr)


def _ranges(indices: list[int]) -> str:
    """``[0, 1, 2, 5]`` -> ``"0-2,5"``."""
    parts, start = [], None
    for a, b in zip(indices, indices[1:] + [None]):
        start = a if start is None else start
        if b != a + 1:
            parts.append(f"{start}" if start == a else f"{start}-{a}")
            start = None
    return ",".join(parts)


def load_ensemble(out_dir: str | Path, select: str | Iterable[int] | None = None) -> list[Sample]:
    """Load the finished samples of an ensemble directory (in index order)."""
    out_dir = Path(out_dir)
    manifest = out_dir / "ensemble.json"
    if not manifest.exists():
        raise FileNotFoundError(f"{manifest}: no such file (not an ensemble directory?)")
    n = len(json.loads(manifest.read_text())["seeds"])
    return [frame for k in parse_selection(select, n) if sample_path(out_dir, k).exists()
            for frame in load_frames(sample_path(out_dir, k))]


def sample_runs(out_dir: str | Path, seeds: Sequence[int] | None = None) -> list[dict[str, Any]]:
    """How each finished sample of ``out_dir`` was run: the steps its stages used.

    Reads only the JSON header of each ``samples/sample_XXXX.npz`` (no arrays). One record per
    sample, in index order, whose seed is in ``seeds`` (all when None): ``index``, ``seed``,
    ``relax_steps_used``, ``n_steps_used`` (the fixed counts for samples written before these
    keys existed), ``relax_converged`` and ``nve_converged`` (None for the fixed protocol), and
    ``convergence``, the checkpoint trace of a convergence-controlled sample
    (:func:`~stresscorr.samples.convergence.read_trace`; absent otherwise), and for a thermal
    sample ``n_frames`` and ``decorrelation`` (:func:`~stresscorr.samples.thermal.snapshot_decorrelation`).
    Unreadable files are skipped.
    """
    wanted = None if seeds is None else {int(s) for s in seeds}
    records = []
    for path in sorted((Path(out_dir) / "samples").glob("sample_*.npz")):
        try:
            with np.load(path, allow_pickle=False) as npz:  # stresscorr.io.npz: a JSON 'header'
                meta = json.loads(str(npz["header"]))["metadata"]
        except (OSError, ValueError, KeyError, TypeError):
            continue
        if wanted is not None and meta.get("seed") not in wanted:
            continue
        config = meta.get("config", {})
        trace = meta.get("convergence")
        record = {
            "index": meta.get("index", int(path.stem.split("_")[-1])),
            "seed": meta.get("seed"),
            "relax_steps_used": meta.get("relax_steps_used", config.get("relax_steps")),
            "n_steps_used": meta.get("n_steps_used", config.get("n_steps")),
            "relax_converged": None if trace is None or "relax" not in trace else trace["relax"]["converged"],
            "nve_converged": None if trace is None else trace["nve"]["converged"],
        }
        if "decorrelation" in meta:  # a thermal sample: its snapshots and how close they are
            record["n_frames"] = meta.get("n_frames")
            record["decorrelation"] = meta["decorrelation"]
        if trace is not None:
            record["convergence"] = trace
        records.append(record)
    return records
