"""The main job, for 2D and 3D samples alike: configuration -> samples -> correlations -> theory -> figures -> report.

Stages and what each leaves in the output directory ``DIR``:

``samples``      ``DIR/samples/sample_XXXX.npz`` (simulation: one atomic file per seed, with
                 its LAMMPS input and log; finished samples are never recomputed)
``correlations`` ``DIR/results.h5``: maps, profiles, q-cuts, g(r), force balance, theory
``figures``      ``DIR/figures/*.png`` and ``*.pdf``
``report``       ``DIR/summary.json`` and ``DIR/report.html``

Rerunning with the same ``DIR`` reuses every finished stage whose inputs did not change:
``DIR/stages.json`` records, per stage, a digest of the configuration and of the sample
files it consumed (:mod:`stresscorr.stages`). The summary is put together in
:mod:`stresscorr.summary`, the figures in :mod:`stresscorr.figures`, the report in
:mod:`stresscorr.report`; what the dimension changes, in :mod:`stresscorr.reduction`.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path
from typing import Any, Callable, Sequence

from .analysis import AnalysisResult, analyze_samples, show_progress
from .comparison import compare_with_theory
from .config import RunConfig, check_for_dimension
from .elastic_cache import copy_label, load_elastic, measured_elastic_tensor
from .errors import InputError, RunError
from .figures import FIGURES, expected_figures, make_figures
from .results import digest, read_tree, versions, write_json, write_tree
from .sample import Sample
from .quality import screen_broken_frames
from .screening import Screening, screen_tensile
from .stages import Stages, file_digest, locked, provenance, sample_digest
from .summary import build_summary, snapshot_decorrelation

__all__ = ["AnalysisResult", "analyze_samples", "compare_with_theory", "finish_run", "report_from_directory",
           "run_pipeline"]


def _log_default(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


_NOT_SIMULATED = ("{source}: [theory] measure_elastic needs simulated samples (the strains are applied to the "
                  "sample's periodic box); these samples are data: set measure_elastic = false")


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
    """The frames of ``[data]`` as :func:`read_data_frames` gives them, with the draws of the
    force-network-ensemble null (:func:`_with_fne`), then selected (``[data]`` exclude_walls,
    crystal_threshold)."""
    return _select_frames(list(_with_fne(read_data_frames(config, log=log, screening=screening), config)), config.data)


def _with_fne(frames, config: RunConfig):
    """The frames with the stresses of ``[analysis] fne_draws`` draws of the force-network-ensemble
    null (frames with contacts; :func:`stresscorr.fne.with_fne`), computed on whole frames."""
    from .fne import with_fne

    return with_fne(frames, config.analysis["fne_draws"], torque=bool(config.data.get("balance_torque", False)))


def read_data_frames(
    config: RunConfig, *, log: Callable[[str], None] | None = None, screening: Screening | None = None
) -> list[Sample]:
    """The frames of ``[data]``, every particle of them, read with the format's reader,
    triaged (:func:`stresscorr.quality.screen_broken_frames`: broken frames refused or left
    out, ``[data] bad_frames``; the record to ``screening.data_quality``), their tensile
    contacts screened (``[data] tensile``, :func:`stresscorr.screening.screen_tensile`:
    warnings to ``log``, counts to ``screening``), then their contact forces balanced
    (``[data] balance``, :func:`stresscorr.balance.balance_frames`: the record to
    ``screening.balance``)."""
    from .config import READER_OPTIONS
    from .io.readers import load_frames

    d = config.data
    options = {key: d[key] for key in READER_OPTIONS if d.get(key) is not None}
    frames = load_frames(d["paths"], format=d["format"], **options)
    # the triage before anything else changes the frames: broken frames refused or skipped ([data] bad_frames)
    frames = screen_broken_frames(frames, d["bad_frames"], log=log, record=screening)
    frames = screen_tensile(frames, d["tensile"], log=log, record=screening, where=f"{config.source}: [data] tensile")
    if d.get("balance", "none") != "none":
        from .balance import balance_frames

        frames, record = balance_frames(frames, d["balance"], torque=d.get("balance_torque", False), log=log,
                                        where=f"{config.source}: [data] balance")
        if screening is not None:
            screening.balance = record
    return frames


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
    with locked(out_dir, "stresscorr run", log):
        return _run_stages(config, out_dir, progress=progress, log=log, samples=samples)


def _run_stages(
    config: RunConfig,
    out_dir: Path,
    *,
    progress: bool | None,
    log: Callable[[str], None],
    samples: Sequence[Sample] | None,
) -> dict[str, Any]:
    stages = Stages(out_dir)
    timings: dict[str, float] = {}
    failed: list[dict] = []
    seeds: list[int] = []
    screening = Screening()  # frames left out, tensile contacts (stresscorr.screening)

    t0 = time.perf_counter()
    elastic_seed = None
    if samples is not None:
        sample_list = list(samples)
        inputs_digest = sample_digest(sample_list)
        sample_iter, n_total = sample_list, len(sample_list)
        frames_again = lambda: iter(sample_list)  # noqa: E731
    elif config.run["source"] == "simulation":
        paths, loader, failed, seeds = _simulated_samples(config, out_dir, progress, log)
        inputs_digest = digest(file_digest(paths))
        from .io.npz import count_frames

        # every frame of every seed (a thermal sample's snapshots): the jackknife runs over frames,
        # each frame's metadata says its seed and frame number
        sample_iter, n_total = (frame for p in paths for frame in loader(p)), sum(count_frames(p) for p in paths)
        frames_again = lambda: (frame for p in paths for frame in loader(p))  # noqa: E731
        if not config.simulation_config().system_strategy.periodic:
            # a walled sample is analysed like bounded data: the [data] selections (walls, psi_6)
            sample_iter = (_select_frames([frame], config.data)[0] for frame in _with_fne(sample_iter, config))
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
        inputs_digest = digest([config.data, file_digest(paths)])

        def frames():
            yield from load_data_frames(config, log=log, screening=screening)

        sample_iter, n_total = frames(), None
        frames_again = lambda: load_data_frames(config, log=lambda message: None)  # noqa: E731
    timings["samples"] = time.perf_counter() - t0
    if config.run["source"] == "simulation" and samples is None:
        system = config.simulation_config().system
    else:
        system = config.run["name"]

    dim, sample_iter = _dimension(config, sample_iter, samples)
    check_for_dimension(config, dim)
    if config.theory["measure_elastic"] and elastic_seed is None:
        raise InputError(_NOT_SIMULATED.format(source=config.source))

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
        write_tree(results_path, res.to_tree(), attrs=provenance(config, seeds, system))
        if config.analysis["time_correlations"]:
            res.time = _time_correlations(config, res, frames_again(), log)
            write_tree(results_path, res.to_tree(), attrs=provenance(config, seeds, system))
        stages.mark("correlations", corr_digest, [results_path])
    timings["correlations"] = time.perf_counter() - t0

    elastic = None
    if config.theory["measure_elastic"]:
        t0 = time.perf_counter()
        elastic = measured_elastic_tensor(config, out_dir, elastic_seed, log)
        timings["elastic"] = time.perf_counter() - t0
    return finish_run(config, out_dir, res, seeds=seeds, failed=failed, timings=timings, log=log,
                      system=system, elastic=elastic)


def _time_correlations(config: RunConfig, res, frames, log: Callable[[str], None]) -> dict[str, Any]:
    """``C(q, t)`` of the band modes over each trajectory (:mod:`stresscorr.dynamics`), frame times
    from the steps times the simulation's (or ``[data]``) timestep."""
    from .dynamics import time_correlations_of, trajectories

    t0 = time.perf_counter()
    if config.run["source"] == "simulation":
        sim = config.simulation_config()
        timestep, material = sim.timestep, sim.density
    else:
        timestep, material = config.data.get("timestep"), None
    tree = time_correlations_of(trajectories(frames), config.analysis, res, timestep=timestep, material_density=material)
    log(f"stresscorr: C(q, t) of {tree['q'].shape[0]} modes over {len(tree['n_frames'])} trajectories "
        f"({int(sum(tree['n_frames']))} frames, {tree['lags'].size} lags) in {time.perf_counter() - t0:.1f} s")
    return tree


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
    # The time correlations' prediction (stresscorr.sound): mass density and velocity friction.
    if config.theory.get("density") is not None:
        context.update(density=float(config.theory["density"]), density_origin="[theory] density")
    damping = config.theory.get("damping", "auto")
    if damping != "auto":
        context.update(damping=float(damping), damping_origin="[theory] damping")
    elif config.run["source"] == "simulation" and getattr(config.simulation_config(), "sampling", "") == "thermal":
        sim = config.simulation_config()
        origin = "the thermostat: 1 / [simulation] thermostat_damp"
        if sim.normal_damping or sim.tangential_damping or sim.rolling_damping:
            origin += " (the contacts' own damping, normal/tangential/rolling_damping > 0, is not in the prediction)"
        context.update(damping=1.0 / float(sim.thermostat_damp), damping_origin=origin)
    return context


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
    already saved in ``DIR/results.h5`` (2D or 3D)."""
    out_dir = Path(out_dir)
    stages = Stages(out_dir)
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
        write_tree(results_path, tree, attrs=provenance(config, seeds, system))
        stages.mark("theory", theory_digest, [results_path])

    # How each simulated sample ran (steps used, convergence traces), from its file's header.
    from .samples.ensemble import sample_runs

    runs = sample_runs(out_dir, seeds) if seeds and config.run["source"] == "simulation" else []
    traces = [r.pop("convergence") for r in runs if "convergence" in r]
    snapshots = snapshot_decorrelation(runs, log)

    t0 = time.perf_counter()
    fig_dir = out_dir / "figures"
    fig_digest = digest([theory_digest, config.run["name"], len(traces)])
    if force_figures or not stages.fresh("figures", fig_digest, expected_figures(res, cmp, fig_dir, traces)):
        stages.unmark("figures")
        written = make_figures(res, cmp, fig_dir, title=config.run["name"], convergence=traces,
                               tolerances=config.simulation_config().to_dict() if traces else None)
        stages.mark("figures", fig_digest, written)
    else:
        log("stresscorr: figures up to date")
    timings["figures"] = time.perf_counter() - t0

    summary = build_summary(config, res, cmp, system=system, seeds=seeds, failed=failed, runs=runs,
                            snapshots=snapshots, timings=timings, elastic=elastic)
    from .report import write_report

    t0 = time.perf_counter()
    write_report(out_dir, summary, {k: (f.file, f.caption) for k, f in FIGURES.items()}, comparison=cmp)
    timings["report"] = time.perf_counter() - t0
    write_json(out_dir / "summary.json", summary)
    return summary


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
    with locked(out_dir, "stresscorr report", log):
        return _report(out_dir, path, log)


def _report(out_dir: Path, path: Path, log: Callable[[str], None]) -> dict[str, Any]:
    from .config import parse_config

    tree = read_tree(path)
    try:
        config = parse_config(_known_keys(tree["config"], log), source=str(path))
        res = AnalysisResult.from_tree(tree)
    except KeyError as exc:
        if "analysis3d" in tree:
            raise ValueError(f"{path}: a 3D result of an earlier version (its 'analysis3d' layout); run the "
                             "analysis again into a fresh directory") from None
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
