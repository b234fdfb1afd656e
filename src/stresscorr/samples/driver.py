"""Run one sample through LAMMPS in a child process and read it back as a :class:`Sample`.

:func:`run_sample` is a pure function of ``(config, seed)`` (plus where to put the files):

1. let the config's system (:class:`~stresscorr.samples.systems.System`) prepare the packing
   from ``numpy.random.default_rng(SeedSequence(seed))`` (a disordered lattice, or a jammed
   packing), check the box, write ``sample.data`` and ``in.lammps``
   (:mod:`~stresscorr.samples.lammps_input`) into ``workdir``;
2. run ``python .../stresscorr/samples/runner.py workdir`` in a child process
   (:func:`~stresscorr.samples.process.run_child`), so that a LAMMPS crash cannot take the
   caller down;
3. read ``final.dump`` and ``contacts.dump`` with the package's one LAMMPS dump parser,
   :mod:`stresscorr.io.lammps_dump` (contacts in its granular layout).

Per-particle stress ``sigma_p = S_p / a_p``: ``S_p`` is LAMMPS' ``stress/atom NULL virial``
(stress x area, tension positive, contact part only: no kinetic term), time-averaged over the
last ``average_steps`` when asked; ``a_p`` comes from the config's area rule
(:class:`~stresscorr.samples.systems.AreaRule`: the lattice cell area or the radical Voronoi area).
Contacts: force on ``i`` by ``j`` is ``f_n n + f_t`` with ``n = (x_i - x_j)/|x_i - x_j|``
(``f_n > 0`` repulsive); branch vectors point from each centre to the contact point
``x_i - n (R_i - delta/2)``, ``delta = R_i + R_j - r`` (LAMMPS' granular contact point; see
:func:`stresscorr.io.lammps_dump.granular_contacts`).
"""

from __future__ import annotations

import time
import warnings
from pathlib import Path

import numpy as np

from .._version import __version__
from ..io.errors import DataFormatError
from ..io.lammps_dump import granular_contacts, read_dump_frame
from ..sample import Contacts, Sample
from .config import SimulationConfig
from .convergence import read_trace, steps_used
from .errors import SimulationError, SimulationWarning
from .lammps_input import (
    CONTACTS_FILE,
    DATA_FILE,
    FINAL_FILE,
    TRACE_FILE,
    build_lammps_input,
    lammps_seed,
    snapshot_files,
    write_data_file,
)
from .lattices import Packing
from .preparations import PREPARATIONS, preparation_steps
from .process import run_child
from .runner import INPUT_FILE, LOG_FILE
from .walled import COMPRESSION_FILE, read_compression

__all__ = ["check_packing", "prepare_sample", "read_contacts", "read_final", "run_sample", "run_sample_frames",
           "sample_rng"]


def sample_rng(seed: int) -> np.random.Generator:
    """The numpy generator of a sample: ``default_rng(SeedSequence(seed))``."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer (got {seed!r})")
    return np.random.default_rng(np.random.SeedSequence(int(seed)))


def check_packing(packing: Packing, config: SimulationConfig, seed: int | None = None) -> None:
    """Reject boxes LAMMPS cannot run: too small for the discs, or discs overlapping too much.

    Raises
    ------
    SimulationError
        ``kind="impossible box"``, with the offending numbers.
    """
    dmax = float(packing.diameters.max())
    measure = "area" if packing.dim == 2 else "volume"
    if min(packing.box) < 2 * dmax:
        raise SimulationError(
            f"box {' x '.join(f'{v:g}' for v in packing.box)} is smaller than two particle diameters ({2 * dmax:g})",
            seed=seed, kind="impossible box",
        )
    phi = packing.packing_fraction()
    if phi > 1.2:
        raise SimulationError(
            f"{measure} fraction {phi:.3f} > 1.2: the particles overlap too much for a contact model "
            f"(spacing {config.spacing!r} too small?)", seed=seed, kind="impossible box",
        )


def prepare_sample(config: SimulationConfig, seed: int, workdir: str | Path) -> Packing:
    """Write ``sample.data`` and ``in.lammps`` of sample ``seed`` into ``workdir``.

    Returns the packing at the final density; the data file holds the preparation's initial
    packing (:data:`~stresscorr.samples.preparations.PREPARATIONS`: the same for ``"damped"``,
    expanded for ``"quasistatic"``)."""
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    packing = config.system_strategy.prepare_packing(config, sample_rng(seed), workdir, seed=seed)
    check_packing(packing, config, seed)
    # the data file holds what the preparation protocol starts from (expanded for quasistatic);
    # the sample keeps the packing at the final density (its box and cell area); a walled
    # system's LAMMPS box is wider than its walls
    initial = PREPARATIONS[config.preparation].initial_packing(config, packing)
    write_data_file(initial, workdir / DATA_FILE, density=config.density,
                    bounds=config.system_strategy.data_bounds(config, initial))
    (workdir / INPUT_FILE).write_text("\n".join(build_lammps_input(config, seed)) + "\n")
    return packing


def read_final(path: str | Path, config: SimulationConfig, cell_area: float | None,
               record: dict | None = None) -> dict:
    """Positions, diameters, stress (per area) and areas from ``final.dump``.

    ``cell_area`` is the lattice cell area of the packing (``None`` off a lattice), for the
    ``"lattice"`` area rule.

    Raises
    ------
    SimulationError
        ``kind="bad output"`` for an unreadable file, a missing column or non-finite values.
    """
    path = Path(path)
    try:
        frame = read_dump_frame(path, "ATOMS")
    except DataFormatError as exc:  # a missing file is a DataFileNotFoundError
        raise SimulationError(str(exc), kind="bad output") from exc
    t = frame.table
    space = config.space
    if config.average_steps > 0:
        stress_columns = list(space.per_atom("f_avgstress"))
    else:
        stress_columns = list(space.stress_columns)
    area = config.area_rule
    needed = ["id", *space.axes, "diameter", *space.stress_columns]
    needed += [c for c in stress_columns if c not in needed] + list(area.dump_columns)
    for need in needed:
        if not t.has(need):
            raise SimulationError(f"{path}: column {need!r} missing", kind="bad output")
    # column subsets by fancy indexing (Fortran-ordered arrays, as the package always had them:
    # the order of the float sums downstream, e.g. the mean pressure, depends on it)
    virial = t.values[:, [t.names.index(c) for c in stress_columns]]
    areas = area.areas(len(t), {c: t.column(c) for c in area.dump_columns}, cell_area=cell_area)
    if not (np.all(np.isfinite(virial)) and np.all(areas > 0)):
        raise SimulationError(f"{path}: non-finite stress or non-positive area", kind="bad output")
    # the system's frame: the periodic box, or a walled system's final walls (and their domain)
    bounds = frame.bounds if space.dim == 2 else np.vstack([frame.bounds, [frame.z_bounds]])
    lo, box, domain = config.system_strategy.sample_frame(config, bounds, record)
    positions = t.values[:, [t.names.index(axis) for axis in space.axes]] - lo
    if config.system_strategy.periodic:
        positions = np.mod(positions, box)
    return {
        "domain": domain,
        "ids": t.int_column("id"),
        "positions": positions,
        "diameters": t.column("diameter"),
        "stress": virial / areas[:, None],
        "virial": virial,
        "areas": areas,
        "box": tuple(float(v) for v in box),
    }


def read_contacts(path: str | Path, ids: np.ndarray, diameters: np.ndarray) -> Contacts:
    """The contact list from ``contacts.dump`` (pairs with a non-zero force, each once).

    ``ids`` and ``diameters`` are those of ``final.dump``, in its order; the convention is the
    granular layout of :mod:`stresscorr.io.lammps_dump` (:func:`~stresscorr.io.lammps_dump.granular_contacts`).

    Raises
    ------
    SimulationError
        ``kind="bad output"`` for an unreadable file or inconsistent contacts.
    """
    try:
        return granular_contacts(read_dump_frame(path, "ENTRIES"), ids, 0.5 * np.asarray(diameters))
    except DataFormatError as exc:
        raise SimulationError(str(exc), kind="bad output") from exc


class _Run:
    """One LAMMPS run of sample ``seed`` (written, run in a child process) and what both
    :func:`run_sample` and :func:`run_sample_frames` read back from it, each failure a
    :class:`SimulationError` with the seed and the log."""

    def __init__(self, config: SimulationConfig, seed: int, workdir: str | Path, timeout: float | None) -> None:
        self.config, self.seed = config, seed
        self.workdir = Path(workdir).resolve()
        self.t0 = time.perf_counter()
        self.packing = prepare_sample(config, seed, self.workdir)
        self.status = run_child(config, seed, self.workdir, timeout)
        self.log_path = self.workdir / LOG_FILE

    def bad_output(self, exc: Exception) -> SimulationError:
        message = exc.message if isinstance(exc, SimulationError) else str(exc)
        return SimulationError(message, seed=self.seed, log_path=self.log_path, kind="bad output")

    def read_frame(self, atoms_file: str, contacts_file: str, *, record: dict | None = None,
                   lost: str = "") -> tuple[dict, Contacts | None]:
        """:func:`read_final` of ``atoms_file`` (every atom there) and, with ``contacts``, its contacts."""
        c, packing = self.config, self.packing
        try:
            final = read_final(self.workdir / atoms_file, c, packing.cell_area, record)
        except (OSError, ValueError, SimulationError) as exc:
            raise self.bad_output(exc) from exc
        if len(final["ids"]) != packing.n_particles:
            raise SimulationError(f"{packing.n_particles - len(final['ids'])} atoms lost{lost}", seed=self.seed,
                                  log_path=self.log_path, kind="lost atoms")
        contacts = None
        if c.contacts:
            try:
                contacts = read_contacts(self.workdir / contacts_file, final["ids"], final["diameters"])
            except (OSError, ValueError, SimulationError) as exc:
                raise self.bad_output(exc) from exc
        return final, contacts

    def trace(self) -> dict | None:
        """The convergence trace (``stop_when_converged``), else None."""
        if not self.config.stop_when_converged:
            return None
        try:
            return read_trace(self.workdir / TRACE_FILE, self.config)
        except ValueError as exc:
            raise self.bad_output(exc) from exc


def run_sample(
    config: SimulationConfig,
    seed: int,
    workdir: str | Path,
    *,
    timeout: float | None = None,
) -> Sample:
    """Simulate sample ``seed`` of ``config`` in ``workdir`` and return it.

    Parameters
    ----------
    config : SimulationConfig
    seed : int
        Sample seed (>= 0); the whole sample is a function of ``(config, seed)``.
    workdir : path
        Directory for the data file, the input, the LAMMPS log and the dumps (created).
    timeout : float, optional
        Seconds after which the child process is killed.

    Returns
    -------
    Sample
        Positions, per-particle stress (tension positive, force per length), areas, radii,
        contacts (when ``config.contacts``), and metadata: ``seed``, ``lammps_seed``,
        ``system``, ``config`` (dict), ``pressure`` (``-(sxx + syy)/2`` of the area-weighted
        mean stress), ``stress_source``, ``wall_s``, ``lammps_wall_s``, ``n_atom_steps``,
        ``stresscorr_version``, ``lammps_version`` (e.g. 20250722), ``workdir``,
        ``preparation_steps`` (the steps of the ``preparation`` protocol before the relaxation:
        0 for ``"damped"``), ``relax_steps_used`` and ``n_steps_used`` (the steps the two stages
        ran: the fixed counts, or where a convergence-controlled run stopped) and, with
        ``stop_when_converged``, ``convergence`` (:func:`~stresscorr.samples.convergence.read_trace`:
        per stage the steps, whether the rule held, the checkpoints).

    Raises
    ------
    SimulationError
        With ``seed``, ``log_path`` and ``kind`` (lost atoms, unstable, impossible box,
        missing feature, crashed, bad output, lammps error).
    """
    if not isinstance(config, SimulationConfig):
        raise TypeError(f"config must be a SimulationConfig (got {type(config).__name__})")
    if config.sampling == "thermal":
        raise ValueError("sampling = 'thermal' gives several frames per seed: use run_sample_frames")

    run = _Run(config, seed, workdir, timeout)
    workdir, t0, packing, status = run.workdir, run.t0, run.packing, run.status
    record = None
    compression = workdir / COMPRESSION_FILE
    if not config.system_strategy.periodic and compression.is_file():
        try:
            record = read_compression(compression)
        except (OSError, ValueError) as exc:
            raise run.bad_output(exc) from exc
    final, contacts = run.read_frame(FINAL_FILE, CONTACTS_FILE, record=record)
    trace = run.trace()
    relax_used, nve_used = steps_used(config, trace)
    prep_used = preparation_steps(config)
    if config.stress == "contacts":
        final["stress"] = _contact_stress(final, contacts)
    mean = np.average(final["stress"], axis=0, weights=final["areas"])
    n_steps = prep_used + relax_used + nve_used
    if config.stress == "contacts":
        source = "instantaneous, last step, symmetric stress from the contacts"
    elif not config.average_steps:
        source = "instantaneous, last step"
    elif config.stop_when_converged:
        source = f"time average over the whole NVE stage ({nve_used} steps, converged)"
    else:
        source = f"time average over the last {config.average_steps} steps"
    metadata = {
        "seed": int(seed),
        "lammps_seed": lammps_seed(seed),
        "system": config.system,
        "config": config.to_dict(),
        "pressure": float(-(mean[0] + mean[1]) / 2) if config.space.dim == 2 else float(-np.sum(mean[:3]) / 3),
        "stress_source": source,
        "lammps_wall_s": float(status["wall_s"]),
        "wall_s": time.perf_counter() - t0,
        "n_atom_steps": int(packing.n_particles * n_steps),
        "stresscorr_version": __version__,
        "lammps_version": status.get("lammps_version"),
        "workdir": str(workdir),
        "relax_steps_used": int(relax_used),
        "n_steps_used": int(nve_used),
        "preparation_steps": int(prep_used),
    }
    if trace is not None:
        metadata["convergence"] = trace
    if final["domain"] is not None:
        metadata["domain"] = final["domain"]
    if record is not None:
        metadata["compression"] = record
        onset = config.compression_onset_pressure
        closing = [p for k, p in zip(record["k"], record["wall_pressure"]) if k == 0]
        if onset > 0 and (not closing or closing[-1] < onset):
            warnings.warn(f"sample seed {seed}: the closing walls did not reach the onset pressure {onset:g} "
                          f"within 10% of the side ({compression}); the compression starts from a loose packing",
                          SimulationWarning, stacklevel=2)
    return Sample(
        final["positions"], final["stress"], final["box"], areas=final["areas"],
        radii=0.5 * final["diameters"], contacts=contacts, periodic=config.system_strategy.periodic,
        metadata=metadata,
    )


def _contact_stress(final: dict, contacts: Contacts | None) -> np.ndarray:
    """The symmetric per-particle stress from the contact list (``stress = "contacts"``)."""
    from ..stress import stress_from_contacts

    return stress_from_contacts(len(final["ids"]), contacts, final["areas"])


def run_sample_frames(
    config: SimulationConfig,
    seed: int,
    workdir: str | Path,
    *,
    timeout: float | None = None,
) -> list[Sample]:
    """The frames of sample ``seed``: ``[run_sample(...)]`` for ``sampling = "final"``; for
    ``sampling = "thermal"`` one LAMMPS run whose ``n_snapshots`` snapshots are the frames.

    Each thermal frame is a :class:`Sample` with the metadata of :func:`run_sample` (``wall_s``,
    ``n_atom_steps`` ... of the whole run, ``n_steps_used`` the thermostatted steps) plus
    ``frame`` (0-based), ``n_frames``, ``step`` (steps since the thermostat started) and
    ``decorrelation`` (:func:`~stresscorr.samples.thermal.snapshot_decorrelation` of the seed's
    frames; a :class:`~stresscorr.samples.thermal.SnapshotCorrelationWarning` when too close).
    The stress is LAMMPS' virial over the area, or with ``stress = "contacts"`` the symmetric
    stress from the contact list.
    """
    if not isinstance(config, SimulationConfig):
        raise TypeError(f"config must be a SimulationConfig (got {type(config).__name__})")
    if config.sampling != "thermal":
        return [run_sample(config, seed, workdir, timeout=timeout)]
    from .thermal import snapshot_decorrelation

    run = _Run(config, seed, workdir, timeout)
    workdir, t0, packing, status = run.workdir, run.t0, run.packing, run.status
    trace = run.trace()
    relax_used = steps_used(config, trace)[0]
    nve_used = config.equilibration_steps + (config.n_snapshots - 1) * config.snapshot_every
    raw = []
    for step, atoms_file, contacts_file in snapshot_files(config):
        final, contacts = run.read_frame(atoms_file, contacts_file, lost=f" (snapshot at step {step})")
        if config.stress == "contacts":
            final["stress"] = _contact_stress(final, contacts)
        raw.append((step, final, contacts))
    source = ("instantaneous snapshot of the thermostatted run, "
              + ("symmetric stress from the contacts" if config.stress == "contacts" else "LAMMPS stress/atom virial"))
    base = {
        "seed": int(seed),
        "lammps_seed": lammps_seed(seed),
        "system": config.system,
        "config": config.to_dict(),
        "stress_source": source,
        "lammps_wall_s": float(status["wall_s"]),
        "wall_s": time.perf_counter() - t0,
        "n_atom_steps": int(packing.n_particles * (preparation_steps(config) + relax_used + nve_used)),
        "stresscorr_version": __version__,
        "lammps_version": status.get("lammps_version"),
        "workdir": str(workdir),
        "relax_steps_used": int(relax_used),
        "n_steps_used": int(nve_used),
    }
    if trace is not None:
        base["convergence"] = trace
    frames = []
    for k, (step, final, contacts) in enumerate(raw):
        mean = np.average(final["stress"], axis=0, weights=final["areas"])
        meta = dict(base, pressure=float(-(mean[0] + mean[1]) / 2), frame=k, n_frames=len(raw), step=int(step))
        frames.append(Sample(
            final["positions"], final["stress"], final["box"], areas=final["areas"],
            radii=0.5 * final["diameters"], contacts=contacts, periodic=config.system_strategy.periodic,
            metadata=meta,
        ))
    decorrelation = snapshot_decorrelation(frames)
    decorrelation["snapshot_every"] = config.snapshot_every
    return [f.replace(metadata=dict(f.metadata, decorrelation=decorrelation)) for f in frames]
