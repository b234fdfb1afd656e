"""Run one sample through LAMMPS in a child process and read it back as a :class:`Sample`.

:func:`run_sample` is a pure function of ``(config, seed)`` (plus where to put the files):

1. draw the packing from ``numpy.random.default_rng(SeedSequence(seed))``
   (:func:`~stresscorr.samples.packings.build_packing`), check the box, write ``sample.data``
   and ``in.lammps`` (:mod:`~stresscorr.samples.lammps_input`) into ``workdir``;
2. run ``python .../stresscorr/samples/runner.py workdir`` in a child process (under ``mpiexec -n
   n_mpi`` when ``n_mpi > 1``), so that a LAMMPS crash cannot take the caller down;
3. read ``final.dump`` and ``contacts.dump``.

Per-particle stress ``sigma_p = S_p / a_p``: ``S_p`` is LAMMPS' ``stress/atom NULL virial``
(stress x area, tension positive, contact part only: no kinetic term), time-averaged over the
last ``average_steps`` when asked; ``a_p`` is the lattice cell area or the radical Voronoi area.
Contacts: force on ``i`` by ``j`` is ``f_n n + f_t`` with ``n = (x_i - x_j)/|x_i - x_j|``
(``f_n > 0`` repulsive); branch vectors point from each centre to the contact point
``x_i - n (R_i - delta/2)``, ``delta = R_i + R_j - r`` (LAMMPS' granular contact point).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from ..sample import Contacts, Sample
from .config import SimulationConfig
from .errors import SimulationError
from .lammps_input import (
    CONTACTS_FILE,
    DATA_FILE,
    FINAL_FILE,
    build_lammps_input,
    lammps_seed,
    write_data_file,
)
from .lattices import Packing
from .packings import build_packing
from . import runner
from .runner import INPUT_FILE, LOG_FILE, STATUS_FILE

__all__ = ["check_packing", "prepare_sample", "read_contacts", "read_final", "run_child", "run_sample", "sample_rng"]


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
    lx, ly = packing.box
    dmax = float(packing.diameters.max())
    if min(lx, ly) < 2 * dmax:
        raise SimulationError(
            f"box {lx:g} x {ly:g} is smaller than two disc diameters ({2 * dmax:g})",
            seed=seed, kind="impossible box",
        )
    phi = packing.area_fraction()
    if phi > 1.2:
        raise SimulationError(
            f"area fraction {phi:.3f} > 1.2: the discs overlap too much for a contact model "
            f"(spacing {config.spacing!r} too small?)", seed=seed, kind="impossible box",
        )


def prepare_sample(config: SimulationConfig, seed: int, workdir: str | Path) -> Packing:
    """Write ``sample.data`` and ``in.lammps`` of sample ``seed`` into ``workdir``."""
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    if config.system == "amorphous" and config.jamming_engine == "lammps":
        from .jamming import jam_with_lammps  # imports this module

        packing = jam_with_lammps(config, sample_rng(seed), workdir / "jamming", seed=seed)
    else:
        packing = build_packing(config, sample_rng(seed))
    check_packing(packing, config, seed)
    write_data_file(packing, workdir / DATA_FILE, density=config.density)
    (workdir / INPUT_FILE).write_text("\n".join(build_lammps_input(config, seed)) + "\n")
    return packing


def _classify(message: str) -> str:
    low = message.lower()
    if "lost atoms" in low:
        return "lost atoms"
    if "halt" in low:  # fix halt: kinetic energy above max_kinetic_energy
        return "unstable"
    if "unrecognized" in low or ("unknown" in low and "style" in low) or "not enabled" in low:
        return "missing feature"
    return "lammps error"


def run_child(config: SimulationConfig, seed: int | None, workdir: Path, timeout: float | None) -> dict:
    """Run ``workdir/in.lammps`` in a child process; return its status or raise SimulationError."""
    # run runner.py as a script: importing the package would cost ~0.3 s of start-up per sample
    cmd = [sys.executable, str(Path(runner.__file__).resolve()), str(workdir)]
    if config.n_mpi > 1:
        mpiexec = shutil.which("mpiexec", path=str(Path(sys.prefix) / "bin")) or shutil.which("mpiexec")
        if mpiexec is None:
            raise SimulationError(f"n_mpi = {config.n_mpi} needs mpiexec, which is not installed",
                                  seed=seed, kind="missing feature")
        cmd = [mpiexec, "-n", str(config.n_mpi)] + cmd
    status_file = workdir / STATUS_FILE
    status_file.unlink(missing_ok=True)
    env = dict(os.environ, OMP_NUM_THREADS="1")
    with open(workdir / "runner.out", "w") as out:
        try:
            proc = subprocess.run(cmd, stdout=out, stderr=subprocess.STDOUT, env=env,
                                  timeout=timeout, check=False)
        except subprocess.TimeoutExpired:
            raise SimulationError(f"timed out after {timeout} s", seed=seed,
                                  log_path=workdir / LOG_FILE, kind="crashed") from None
    if not status_file.exists():
        tail = (workdir / "runner.out").read_text()[-500:].strip()
        raise SimulationError(
            f"the LAMMPS process exited with code {proc.returncode} without a status"
            + (f": {tail}" if tail else ""), seed=seed, log_path=workdir / LOG_FILE, kind="crashed",
        )
    status = json.loads(status_file.read_text())
    if not status.get("ok"):
        msg = status.get("error", "unknown error")
        raise SimulationError(msg, seed=seed, log_path=workdir / LOG_FILE, kind=_classify(msg))
    return status


def _read_dump(path: Path) -> tuple[list[str], np.ndarray, np.ndarray]:
    """Column names, data rows and box bounds (3, 2) of a LAMMPS text dump."""
    with open(path) as fh:
        lines = [next(fh) for _ in range(9)]
        names = lines[8].split()[2:]
        bounds = np.array([[float(v) for v in lines[k].split()[:2]] for k in (5, 6, 7)])
        data = np.loadtxt(fh, ndmin=2)
    if data.size == 0:
        data = np.zeros((0, len(names)))
    if data.shape[1] != len(names):
        raise ValueError(f"{path}: {data.shape[1]} columns, header names {len(names)}")
    return names, data, bounds


def read_final(path: str | Path, config: SimulationConfig, cell_area: float | None) -> dict:
    """Positions, diameters, stress (per area) and areas from ``final.dump``.

    Raises
    ------
    SimulationError
        ``kind="bad output"`` for a missing column or non-finite values.
    """
    path = Path(path)
    names, data, bounds = _read_dump(path)
    col = {n: k for k, n in enumerate(names)}
    needed = ["id", "x", "y", "diameter", "c_stress[1]", "c_stress[2]", "c_stress[4]"]
    if config.average_steps > 0:
        needed += ["f_avgstress[1]", "f_avgstress[2]", "f_avgstress[3]"]
    if config.area_method == "voronoi":
        needed.append("c_vor[1]")
    for need in needed:
        if need not in col:
            raise SimulationError(f"{path}: column {need!r} missing", kind="bad output")
    if config.average_steps > 0:
        virial = data[:, [col["f_avgstress[1]"], col["f_avgstress[2]"], col["f_avgstress[3]"]]]
    else:
        virial = data[:, [col["c_stress[1]"], col["c_stress[2]"], col["c_stress[4]"]]]
    if config.area_method == "voronoi":
        areas = data[:, col["c_vor[1]"]]
    else:
        areas = np.full(len(data), float(cell_area))
    if not (np.all(np.isfinite(virial)) and np.all(areas > 0)):
        raise SimulationError(f"{path}: non-finite stress or non-positive area", kind="bad output")
    box = bounds[:2, 1] - bounds[:2, 0]
    positions = np.mod(data[:, [col["x"], col["y"]]] - bounds[:2, 0], box)
    return {
        "ids": data[:, col["id"]].astype(np.int64),
        "positions": positions,
        "diameters": data[:, col["diameter"]],
        "stress": virial / areas[:, None],
        "virial": virial,
        "areas": areas,
        "box": (float(box[0]), float(box[1])),
    }


def read_contacts(path: str | Path, ids: np.ndarray, diameters: np.ndarray) -> Contacts:
    """The contact list from ``contacts.dump`` (pairs with a non-zero force, each once)."""
    names, data, _ = _read_dump(Path(path))
    index = np.full(int(ids.max()) + 1, -1, dtype=np.int64)
    index[ids] = np.arange(len(ids))
    if len(data):
        touching = np.any(data[:, 2:5] != 0.0, axis=1)
        data = data[touching]
        i, j = index[data[:, 0].astype(np.int64)], index[data[:, 1].astype(np.int64)]
        # with several MPI ranks a pair may be listed twice: keep its first row
        key = np.minimum(i, j) * len(ids) + np.maximum(i, j)
        _, first = np.unique(key, return_index=True)
        first.sort()
        data, i, j = data[first], i[first], j[first]
    else:
        i = j = np.zeros(0, dtype=np.int64)
    delta = data[:, 5:7] if len(data) else np.zeros((0, 2))
    r = np.sqrt(np.sum(delta**2, axis=1))
    n = delta / r[:, None] if len(data) else delta
    force = data[:, 2:3] * n + data[:, 3:5] if len(data) else np.zeros((0, 2))
    ri, rj = 0.5 * diameters[i], 0.5 * diameters[j]
    half_overlap = 0.5 * (ri + rj - r)
    branch_i = -n * (ri - half_overlap)[:, None]
    branch_j = n * (rj - half_overlap)[:, None]
    return Contacts(i, j, force, branch_i, branch_j)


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
        ``stresscorr_version``, ``lammps_version`` (e.g. 20250722), ``workdir``.

    Raises
    ------
    SimulationError
        With ``seed``, ``log_path`` and ``kind`` (lost atoms, unstable, impossible box,
        missing feature, crashed, bad output, lammps error).
    """
    if not isinstance(config, SimulationConfig):
        raise TypeError(f"config must be a SimulationConfig (got {type(config).__name__})")
    from .. import __version__

    workdir = Path(workdir).resolve()
    t0 = time.perf_counter()
    packing = prepare_sample(config, seed, workdir)
    status = run_child(config, seed, workdir, timeout)
    try:
        final = read_final(workdir / FINAL_FILE, config, packing.cell_area)
    except (OSError, ValueError) as exc:
        raise SimulationError(str(exc), seed=seed, log_path=workdir / LOG_FILE, kind="bad output") from exc
    except SimulationError as exc:
        raise SimulationError(str(exc), seed=seed, log_path=workdir / LOG_FILE, kind="bad output") from None
    if len(final["ids"]) != packing.n_particles:
        raise SimulationError(
            f"{packing.n_particles - len(final['ids'])} atoms lost", seed=seed,
            log_path=workdir / LOG_FILE, kind="lost atoms",
        )
    contacts = None
    if config.contacts:
        contacts = read_contacts(workdir / CONTACTS_FILE, final["ids"], final["diameters"])
    mean = np.average(final["stress"], axis=0, weights=final["areas"])
    n_steps = config.n_steps + config.relax_steps
    metadata = {
        "seed": int(seed),
        "lammps_seed": lammps_seed(seed),
        "system": config.system,
        "config": config.to_dict(),
        "pressure": float(-(mean[0] + mean[1]) / 2),
        "stress_source": (
            f"time average over the last {config.average_steps} steps"
            if config.average_steps else "instantaneous, last step"
        ),
        "lammps_wall_s": float(status["wall_s"]),
        "wall_s": time.perf_counter() - t0,
        "n_atom_steps": int(packing.n_particles * n_steps),
        "stresscorr_version": __version__,
        "lammps_version": status.get("lammps_version"),
        "workdir": str(workdir),
    }
    return Sample(
        final["positions"], final["stress"], final["box"], areas=final["areas"],
        radii=0.5 * final["diameters"], contacts=contacts, periodic=True, metadata=metadata,
    )
