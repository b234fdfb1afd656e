"""The main job: configuration -> samples -> correlations -> theory -> figures -> report.

Stages and what each leaves in the output directory ``DIR``:

``samples``      ``DIR/samples/sample_XXXX.npz`` (simulation: one atomic file per seed, with
                 its LAMMPS input and log; finished samples are never recomputed)
``correlations`` ``DIR/results.h5``: maps, profiles, q-cuts, g(r), force balance, theory
``figures``      ``DIR/figures/*.png`` and ``*.pdf``
``report``       ``DIR/summary.json`` and ``DIR/report.html``

Rerunning with the same ``DIR`` reuses every finished stage whose inputs did not change:
``DIR/stages.json`` records, per stage, a digest of the configuration and of the sample
files it consumed.
"""

from __future__ import annotations

import errno
import hashlib
import json
import sys
import time
from contextlib import contextmanager
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Callable, Sequence

import numpy as np

from .analysis import AnalysisResult, analyze_samples, show_progress
from .comparison import compare_with_theory
from .config import RunConfig
from .elastic_cache import copy_label, load_elastic, measured_elastic_tensor
from .errors import InputError, RunError
from .figures import FIGURES, make_figures
from .locking import LOCK_NAME, DirectoryLock
from .results import digest, versions, write_json
from .sample import Sample
from .screening import Screening, screen_tensile
from .theory.notation import COMPONENTS

__all__ = ["AnalysisResult", "analyze_samples", "compare_with_theory", "run_pipeline"]

_NAMES = tuple(COMPONENTS)


def _log_default(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


class _Stages:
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
            if not path.is_file() or _file_digest([path])[0] != sha:
                return False
        return True

    def mark(self, stage: str, digest: str, outputs: Sequence[Path] = ()) -> None:
        files = {self._name(p): _file_digest([p])[0] for p in outputs}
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


def _sample_digest(samples: Sequence[Sample]) -> str:
    h = hashlib.sha256()
    for s in samples:
        for arr in (s.positions, s.stress, s.areas, np.asarray(s.box), np.asarray(s.origin)):
            h.update(np.ascontiguousarray(arr, dtype=float).tobytes())
        h.update(b"p" if s.periodic else b"b")
    return h.hexdigest()[:16]


def _file_digest(paths: Sequence[Path]) -> list[str]:
    out = []
    for p in paths:
        h = hashlib.sha256()
        with open(p, "rb") as f:
            for chunk in iter(lambda: f.read(1 << 20), b""):
                h.update(chunk)
        out.append(h.hexdigest()[:16])
    return out


_ELASTIC_3D = ("{source}: [theory] measure_elastic needs simulated samples (the strains are applied to the "
               "sample's periodic box); these 3D samples are data: set measure_elastic = false")


def _simulated_samples(config: RunConfig, out_dir: Path, progress: bool | None, log: Callable[[str], None]):
    from .io.npz import load_frames
    from .samples.ensemble import run_ensemble

    sim = config.simulation_config()
    if not sim.system_strategy.periodic:
        if config.theory["measure_elastic"]:
            raise InputError(f"{config.source}: [theory] measure_elastic needs a periodic system (the small strains "
                             f"are applied to the periodic box); the walled system {sim.system!r} has walls")
        if not config.data["exclude_walls"]:
            log(f"stresscorr: warning: [data] exclude_walls = false for the walled system {sim.system!r}: the discs "
                "at the walls miss their wall contacts in the stress and their Voronoi cells reach the LAMMPS box")
    seeds = config.seeds()
    result = run_ensemble(
        sim, seeds, out_dir, workers=config.run["workers"], progress=show_progress(progress), log=log
    )
    failed = [
        {"index": f.index, "seed": f.seed, "kind": f.kind, "error": f.message, "log": f.log_path} for f in result.failed
    ]
    if not result.paths:
        first = failed[0]["error"] if failed else "no sample selected"
        raise RunError(f"no finished sample to analyse ({len(failed)} failed); first error: {first}")
    # load_frames: every frame of a sample file (the snapshots of a thermal sample; one otherwise)
    return [Path(p) for p in result.paths], load_frames, failed, seeds


def load_data_frames(
    config: RunConfig, *, log: Callable[[str], None] | None = None, screening: Screening | None = None
) -> list[Sample]:
    """The frames of ``[data]``, read with the format's reader, their tensile contacts
    screened (``[data] tensile``, :func:`stresscorr.screening.screen_tensile`: warnings to
    ``log``, counts to ``screening``), then selected."""
    from .config import READER_OPTIONS
    from .io.readers import load_frames

    d = config.data
    options = {key: d[key] for key in READER_OPTIONS if d.get(key) is not None}
    frames = load_frames(d["paths"], format=d["format"], **options)
    frames = screen_tensile(frames, d["tensile"], log=log, record=screening, where=f"{config.source}: [data] tensile")
    return _select_frames(frames, d)


#: The ``[data]`` keys of the selections, which apply to walled simulations too.
SELECTION_KEYS = ("exclude_walls", "wall_margin", "crystal_threshold")


def _select_frames(frames: list[Sample], d: dict[str, Any]) -> list[Sample]:
    """Apply the ``[data]`` selections (walls of bounded samples, psi_6 crystalline regions)."""
    if d["exclude_walls"] or d["crystal_threshold"] is not None:
        from .domains import select_crystalline, select_interior

        out = []
        for frame in frames:
            if d["exclude_walls"] and not frame.periodic:
                frame = select_interior(frame, margin=d["wall_margin"] * frame.spacing)
            if d["crystal_threshold"] is not None:
                frame = select_crystalline(frame, threshold=d["crystal_threshold"])
            out.append(frame)
        frames = out
    return frames


def run_pipeline(
    config: RunConfig,
    out_dir: str | Path,
    *,
    progress: bool | None = None,
    log: Callable[[str], None] = _log_default,
    samples: Sequence[Sample] | None = None,
) -> dict[str, Any]:
    """Run every stage; return the summary (also written to ``DIR/summary.json``).

    ``samples`` bypasses the sample stage (analyse these samples instead). The run holds the
    lock of ``DIR`` (:mod:`stresscorr.locking`) from before any other work to its end: a
    second run on the same ``DIR`` is refused at once.
    """
    out_dir = Path(out_dir)
    with _locked(out_dir, "stresscorr run", log):
        return _run_stages(config, out_dir, progress=progress, log=log, samples=samples)


@contextmanager
def _locked(out_dir: Path, command: str, log: Callable[[str], None]):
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


def _run_stages(
    config: RunConfig,
    out_dir: Path,
    *,
    progress: bool | None,
    log: Callable[[str], None],
    samples: Sequence[Sample] | None,
) -> dict[str, Any]:
    from .results import read_tree, write_tree

    stages = _Stages(out_dir)
    timings: dict[str, float] = {}
    failed: list[dict] = []
    seeds: list[int] = []
    screening = Screening()  # frames left out, tensile contacts (stresscorr.screening)

    t0 = time.perf_counter()
    elastic_seed = None
    if samples is not None:
        sample_list = list(samples)
        inputs_digest = _sample_digest(sample_list)
        sample_iter, n_total = sample_list, len(sample_list)
    elif config.run["source"] == "simulation":
        paths, loader, failed, seeds = _simulated_samples(config, out_dir, progress, log)
        inputs_digest = digest(_file_digest(paths))
        from .io.npz import count_frames

        # every frame of every seed (a thermal sample's snapshots): the jackknife runs over frames,
        # each frame's metadata says its seed and frame number
        sample_iter, n_total = (frame for p in paths for frame in loader(p)), sum(count_frames(p) for p in paths)
        if not config.simulation_config().system_strategy.periodic:
            # a walled sample is analysed like bounded data: the [data] selections (walls, psi_6)
            sample_iter = (_select_frames([frame], config.data)[0] for frame in sample_iter)
            inputs_digest = digest([inputs_digest, {k: config.data[k] for k in SELECTION_KEYS}])
        elastic_seed = seeds[int(paths[0].stem.split("_")[-1])]  # the first *finished* sample
        if failed:
            log(f"stresscorr: {len(failed)} of {len(seeds)} samples failed (see summary.json); analysing {len(paths)}")
    else:
        # Frames are read only if the correlations must be computed (reading and the psi_6
        # selection can take longer than the check).
        from .io.readers import expand_paths

        paths = [Path(p) for p in expand_paths(config.data["paths"])]  # patterns: the files they match now
        if not all(path.is_file() for path in paths):
            load_data_frames(config)  # the reader's own error: wrong number of files, missing file
        inputs_digest = digest([config.data, _file_digest(paths)])

        def frames():
            yield from load_data_frames(config, log=log, screening=screening)

        sample_iter, n_total = frames(), None
    timings["samples"] = time.perf_counter() - t0
    if config.run["source"] == "simulation" and samples is None:
        system = config.simulation_config().system
    else:
        system = config.run["name"]

    dim, sample_iter = _dimension(config, sample_iter, samples)
    if dim == 3:
        from .pipeline3d import run_3d_stages

        if config.theory["measure_elastic"] and elastic_seed is None:
            raise InputError(_ELASTIC_3D.format(source=config.source))
        return run_3d_stages(config, out_dir, stages, sample_iter, n_total=n_total, inputs_digest=inputs_digest,
                             seeds=seeds, failed=failed, timings=timings, system=system, progress=progress,
                             log=log, screening=screening, elastic_seed=elastic_seed)

    results_path = out_dir / "results.h5"
    corr_digest = digest([config.analysis, inputs_digest, versions()["stresscorr"]])
    t0 = time.perf_counter()
    res = None
    if stages.fresh("correlations", corr_digest, [results_path]):
        log(f"stresscorr: correlations up to date, reusing {results_path}")
        res = AnalysisResult.from_tree(read_tree(results_path))
    if res is None:
        stages.unmark("correlations")
        res = analyze_samples(sample_iter, config.analysis, n_total=n_total, progress=progress, log=log,
                              screening=screening)
        # Saved before anything else can fail: the maps are the expensive part.
        write_tree(results_path, res.to_tree(), attrs=_provenance(config, seeds, system))
        stages.mark("correlations", corr_digest, [results_path])
    timings["correlations"] = time.perf_counter() - t0

    elastic = None
    if config.theory["measure_elastic"] and elastic_seed is not None:
        t0 = time.perf_counter()
        elastic = measured_elastic_tensor(config, out_dir, elastic_seed, log)
        timings["elastic"] = time.perf_counter() - t0
    return finish_run(config, out_dir, res, seeds=seeds, failed=failed, timings=timings, log=log,
                      system=system, elastic=elastic)


def _dimension(config: RunConfig, sample_iter, samples) -> tuple[int, Any]:
    """The dimension of the run's samples and the sample iterator (the first frame peeked at
    for data files, put back in front)."""
    import itertools

    if samples is None and config.run["source"] == "simulation":
        return config.simulation_config().space.dim, sample_iter
    iterator = iter(sample_iter)
    try:
        first = next(iterator)
    except StopIteration:
        return 2, iter(())
    return first.dim, itertools.chain([first], iterator)


def theory_context(config: RunConfig, elastic: tuple | None) -> dict[str, Any]:
    """What the thermal models need: the tensor (given, else measured) and k_B T, with their origins."""
    from .config import given_tensor

    context: dict[str, Any] = {}
    tensor = given_tensor(config.theory)
    if tensor is not None:
        context.update(tensor=tensor, tensor_origin="[theory] elastic_constants")
    elif elastic is not None:
        over = elastic[1].get("simulation_overrides")
        copy = f" on a copy with {copy_label(over)}" if over else ""
        context.update(tensor=elastic[0], tensor_origin=f"measured on sample seed {elastic[1].get('seed')}{copy} "
                       "(elastic/elastic.json)")
    if config.theory.get("kT") is not None:
        context.update(kT=float(config.theory["kT"]), kT_origin="[theory] kT")
    elif config.run["source"] == "simulation":
        sim = config.simulation_config()
        origin = "[simulation] temperature"
        if getattr(sim, "average_steps", 0):
            origin += (f" (the stresses are time averages over average_steps = {sim.average_steps}: the thermal "
                       "prediction is for instantaneous stresses and overestimates their thermal part)")
        context.update(kT=float(sim.temperature), kT_origin=origin)
    return context


def _provenance(config: RunConfig, seeds: Sequence[int], system: str) -> dict[str, Any]:
    return {"stresscorr_version": versions()["stresscorr"], "config": config.to_dict(), "seeds": list(seeds),
            "system": system}


def finish_run(
    config: RunConfig,
    out_dir: str | Path,
    res: AnalysisResult,
    *,
    seeds: Sequence[int] = (),
    failed: Sequence[dict] = (),
    timings: dict[str, float] | None = None,
    log: Callable[[str], None] = _log_default,
    system: str | None = None,
    force_figures: bool = False,
    elastic: tuple | None = None,
) -> dict[str, Any]:
    """Theory comparison, figures, ``summary.json`` and ``report.html`` for an analysis
    already saved in ``DIR/results.h5``."""
    from .results import write_tree

    out_dir = Path(out_dir)
    stages = _Stages(out_dir)
    timings = dict(timings or {})
    results_path = out_dir / "results.h5"
    seeds = list(seeds)
    failed = list(failed)
    system = system or config.run["name"]
    t0 = time.perf_counter()
    cmp = compare_with_theory(res, config.theory, measured_tensor=None if elastic is None else elastic[0],
                              context=theory_context(config, elastic))
    timings["theory"] = time.perf_counter() - t0
    theory_digest = digest([stages.key("correlations"), config.theory, None if elastic is None else elastic[1].get("key")])
    if not stages.fresh("theory", theory_digest, [results_path]):
        stages.unmark("theory")
        tree = res.to_tree()
        tree["theory"] = cmp.to_tree()
        write_tree(results_path, tree, attrs=_provenance(config, seeds, system))
        stages.mark("theory", theory_digest, [results_path])

    # How each simulated sample ran (steps used, convergence traces), from its file's header.
    from .samples.ensemble import sample_runs

    runs = sample_runs(out_dir, seeds) if seeds and config.run["source"] == "simulation" else []
    traces = [r.pop("convergence") for r in runs if "convergence" in r]
    snapshots = _snapshot_decorrelation(runs, log)

    t0 = time.perf_counter()
    fig_dir = out_dir / "figures"
    fig_digest = digest([theory_digest, config.run["name"], len(traces)])
    fig_paths = [fig_dir / name for name, _ in FIGURES.values()]
    title = config.run["name"]
    expected = [p for p in fig_paths if (p.name != "qcuts.png" or res.qcuts) and (p.name != "convergence.png" or traces)]
    if force_figures or not stages.fresh("figures", fig_digest, expected):
        stages.unmark("figures")
        written = make_figures(res, cmp, fig_dir, title=title, convergence=traces,
                               tolerances=config.simulation_config().to_dict() if traces else None)
        stages.mark("figures", fig_digest, written)
    else:
        log("stresscorr: figures up to date")
    timings["figures"] = time.perf_counter() - t0

    theory = cmp.to_dict()
    summary = {
        "system": system,
        "name": config.run["name"],
        "n_particles": res.n_particles_total,
        "n_particles_analysed": res.n_particles,
        "n_samples": res.n_samples,
        "n_failed": len(failed),
        "failed_samples": failed,
        **Screening.from_dict(res.screening).to_dict(),  # n_excluded, excluded_samples, tensile...
        "force_balance_ratio": res.force_balance,
        "force_balance_stderr": res.force_balance_stderr,
        "force_balance_reference": 0.5,
        **{k: v for k, v in theory.items() if k != "measured_tensor_comparison"},
        "elastic_constants_measured": None if elastic is None else {
            k: elastic[1].get(k) for k in ("constants", "bulk_modulus", "mu_p", "mu_s", "linearity", "seed", "amplitudes",
                                           "simulation_overrides", "n_particles")
        },
        "measured_tensor_comparison": theory["measured_tensor_comparison"],
        "q_band": list(res.band),
        "spacing": res.spacing,
        "box": list(res.box),
        "box_stretch_max": res.box_stretch,
        "stresscorr_version": versions()["stresscorr"],
        "versions": dict(versions()),
        "config": config.to_dict(),
        "seeds": seeds,
        "sample_steps": runs,
        "snapshot_decorrelation": snapshots,
        "timings": timings,
        "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
    }
    from .report import write_report

    t0 = time.perf_counter()
    write_report(out_dir, summary, FIGURES, comparison=cmp)
    timings["report"] = time.perf_counter() - t0
    write_json(out_dir / "summary.json", summary)
    return summary


def _snapshot_decorrelation(runs: Sequence[dict], log: Callable[[str], None]) -> dict[str, Any] | None:
    """The lag-1 correlation of consecutive thermal snapshots over the samples (None without
    thermal samples), logged as a warning when above the threshold
    (:mod:`stresscorr.samples.thermal`)."""
    found = [(r["seed"], r["decorrelation"]) for r in runs if r.get("decorrelation")]
    if not found:
        return None
    lags = [d["lag1"] for _, d in found if d.get("lag1") is not None]
    out = {
        "lag1_per_sample": {str(seed): d.get("lag1") for seed, d in found},
        "lag1_max": max(lags) if lags else None,
        "threshold": found[0][1].get("threshold"),
        "snapshot_every": found[0][1].get("snapshot_every"),
        "n_frames": sum(int(r.get("n_frames") or 1) for r in runs if r.get("decorrelation")),
        "too_close": any(d.get("too_close") for _, d in found),
    }
    if out["too_close"]:
        log(f"stresscorr: warning: consecutive thermal snapshots are correlated (lag-1 correlation of the "
            f"low-|q| stress modes up to {out['lag1_max']:.2f} > {out['threshold']}): the error bars are "
            "understated; raise [simulation] snapshot_every")
    return out


def _known_keys(raw: dict[str, Any], log: Callable[[str], None]) -> dict[str, Any]:
    """A stored configuration without the keys this version no longer knows (said in the log)."""
    from .config import SCHEMA
    from .samples.config import SimulationConfig

    allowed = {table: set(keys) for table, keys in SCHEMA.items()}
    allowed["simulation"] = set(SimulationConfig.allowed_keys())
    out = {}
    for table, values in raw.items():
        if table not in allowed or not isinstance(values, dict):
            log(f"stresscorr: ignoring [{table}] of the stored configuration (unknown to this version)")
            continue
        dropped = sorted(set(values) - allowed[table])
        if dropped:
            log(f"stresscorr: ignoring [{table}] {', '.join(dropped)} of the stored configuration (unknown to this version)")
        out[table] = {k: v for k, v in values.items() if k in allowed[table]}
    return out


def report_from_directory(out_dir: str | Path, *, log: Callable[[str], None] = _log_default) -> dict[str, Any]:
    """Redo the theory comparison, figures and report of a finished run from ``DIR/results.h5``."""
    out_dir = Path(out_dir)
    path = out_dir / "results.h5"
    if not path.exists():
        raise FileNotFoundError(f"{path}: no results; run 'stresscorr run' or 'stresscorr analyze' first")
    with _locked(out_dir, "stresscorr report", log):
        return _report(out_dir, path, log)


def _report(out_dir: Path, path: Path, log: Callable[[str], None]) -> dict[str, Any]:
    from .config import parse_config
    from .results import read_tree

    tree = read_tree(path)
    try:
        config = parse_config(_known_keys(tree["config"], log), source=str(path))
        res = AnalysisResult.from_tree(tree)
    except KeyError as exc:
        raise ValueError(f"{path}: not a stresscorr result file (missing {exc})") from None
    previous = {}
    try:
        previous = json.loads((out_dir / "summary.json").read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        pass
    elastic = load_elastic(out_dir) if config.theory["measure_elastic"] else None
    return finish_run(config, out_dir, res, seeds=tree.get("seeds", []), failed=previous.get("failed_samples", []),
                      timings=previous.get("timings"), log=log, force_figures=True,
                      system=tree.get("system"), elastic=elastic)
