"""Resource pre-flight: what a run will need, against what the machine has, before any work.

``stresscorr run``, ``simulate`` and ``analyze`` call :func:`preflight` after reading the
configuration and before writing anything. Two kinds of refusal:

* **Impossible counts** (exit 2, :class:`~stresscorr.config.ConfigError`): more than
  :data:`MAX_PARTICLES` particles in one sample (LAMMPS' atom ids are 32-bit integers in the
  wheel this package installs), or more than :data:`MAX_SAMPLES` samples in one run (each is a
  file of one directory and a record of one manifest: split a larger ensemble into runs, e.g.
  job-array slices with ``simulate --samples``). No machine runs them; ``--force`` does not
  apply.
* **This machine cannot hold it** (exit 1, :class:`~stresscorr.errors.RunError`): the peak
  memory of the run above the memory available (``MemAvailable`` of ``/proc/meminfo``), or the
  files it writes above the free space of the output directory's file system. ``--force`` runs
  anyway (the estimate is a model, not a measurement of this run).

The estimate (:func:`estimate`), each term measured on the presets of this package:

* a simulated sample on disk: its ``.npz`` (``8 (d + n + 2)`` bytes per particle and frame:
  positions, stress, area, radius; with the contact list, ``8 (2 + 3d)`` more per contact,
  ``z/2 = 3`` per particle in 2D, 6 in 3D), its LAMMPS data file (about ``32 d`` bytes per
  particle) and log (20 kB); the elastic measurement, when asked, writes nine such data files;
* the analysis: ``results.h5`` (the mean and standard-error maps and the theory map,
  ``3 M^d n^2 x 8`` bytes, about half of it after compression, and the band's per-sample
  values), the figures and the report (2 MB);
* memory: one LAMMPS child per worker (150 MB, plus 2 kB per particle: measured 1.4 kB in the
  logs of the paper-size lattice), and the analysis: every frame of data held at once (the
  readers build whole frames: about 3x the size of text files), the estimator's statistics
  (``4 M^d n_corr x 8`` bytes) and finufft's fine grid (``(2 M)^d x 16 x n`` bytes).

Measured against what the runs wrote (``du`` of the run directory): see ``docs/errors.md``.
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence

from .errors import RunError
from .theory.notation import notation

__all__ = ["MAX_PARTICLES", "MAX_SAMPLES", "Estimate", "available_memory", "estimate", "preflight"]

#: LAMMPS' atom ids (``tagint``) are 32-bit in the pip wheel (``-DLAMMPS_SMALLBIG``).
MAX_PARTICLES = 2**31 - 1
#: The most samples one run (one directory, one manifest) holds.
MAX_SAMPLES = 1_000_000

_PROCESS = 150e6  # a Python + LAMMPS child process before any atom
_LAMMPS_PER_ATOM = 2e3
_TEXT_TO_MEMORY = 3.0


def _size(n: float) -> str:
    for unit, factor in (("PB", 1e15), ("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= factor:
            return f"{n / factor:.3g} {unit}"
    return f"{n:.0f} B"


@dataclass(frozen=True)
class Estimate:
    """What a run needs: peak ``memory`` and ``disk`` in bytes, and how they were made up."""

    memory: float
    disk: float
    n_particles: int
    n_samples: int
    dim: int
    how: str


def _analysis(dim: int, n_modes: int, n_samples: int, n_band: float) -> tuple[float, float]:
    """(memory, disk) of the correlations, theory, figures and report."""
    nt = notation(dim)
    n, n_corr = nt.n_components, nt.n_correlations
    grid = float(n_modes) ** dim
    maps = 3 * grid * n * n * 8  # mean, stderr, theory
    band = 2 * n_samples * n_band * n_corr * 8  # the samples' and the null's band values
    memory = 4 * grid * n_corr * 8 * 2 + maps + band + (2 * n_modes) ** dim * 16 * n
    return memory, 0.5 * maps + band + 2e6  # gzip halves the maps; figures and report about 2 MB


def estimate(config, *, n_particles: int | None = None, data_bytes: float = 0.0) -> Estimate:
    """The needs of ``config`` (a :class:`~stresscorr.config.RunConfig`): simulated samples
    from ``[simulation]``, or data files of ``data_bytes`` bytes (module docstring)."""
    a = config.analysis
    if config.run["source"] == "simulation":
        sim = config.simulation_config()
        dim = sim.space.dim
        N = int(sim.system_strategy.max_particles(sim)) if n_particles is None else int(n_particles)
        S = len(config.run["seeds"]) if config.run.get("seeds") else int(config.run["n_samples"])
        n, contacts_per = notation(dim).n_components, 3 * (dim - 1)
        stored_contacts = sim.contacts or getattr(sim, "stress", "lammps") == "contacts"
        per_frame = 8 * (dim + n + 2) + (contacts_per * 8 * (2 + 3 * dim) if stored_contacts else 0)
        frames = int(sim.n_snapshots) if sim.sampling == "thermal" else 1
        per_sample = N * (per_frame * frames + 32 * dim) + 20e3
        elastic = 9 * N * 32 * dim if config.theory["measure_elastic"] else 0.0
        workers = int(config.run["workers"])
        sample_memory = workers * (_PROCESS + _LAMMPS_PER_ATOM * N)
        band = 0.05 * N  # modes of a typical band (q a <= 1-1.5): a few per cent of the particles
        an_memory, an_disk = _analysis(dim, a["n_modes"], S * frames, band)
        memory = max(sample_memory, an_memory + 2 * 8 * (dim + n + 2) * N)
        disk = S * per_sample + elastic + an_disk
        how = (f"{S:,} sample(s) of {N:,} particles ({_size(per_sample)} each on disk, {workers} at a time), "
               f"M = {a['n_modes']} in {dim}D")
        return Estimate(memory, disk, N, S, dim, how)
    dim = int(config.data.get("dimension") or 2)
    frames_memory = _TEXT_TO_MEMORY * data_bytes
    an_memory, an_disk = _analysis(dim, a["n_modes"], 1, 0.0)
    return Estimate(frames_memory + an_memory, an_disk, 0, 0, dim,
                    f"data files of {_size(data_bytes)} (held in memory as frames), M = {a['n_modes']}")


def available_memory() -> float:
    """Bytes of memory available to a new process (``MemAvailable``; the physical memory elsewhere)."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not a POSIX system
        return float("inf")


def _free_disk(path: Path) -> float:
    path = Path(path).resolve()
    while not path.exists():
        path = path.parent
    return float(shutil.disk_usage(path).free)


def preflight(config, out_dir: str | Path, *, force: bool = False, data_paths: Sequence[str] = (),
              log: Callable[[str], None] | None = None) -> Estimate:
    """Refuse, before any work, a run no machine could hold or this one cannot (module docstring)."""
    from .config import ConfigError

    if config.run["source"] == "simulation":
        sim = config.simulation_config()
        N = int(sim.system_strategy.max_particles(sim))
        S = len(config.run["seeds"]) if config.run.get("seeds") else int(config.run["n_samples"])
        if N > MAX_PARTICLES:
            need = estimate(config, n_particles=N)
            raise ConfigError(f"{config.source}: [simulation] makes {N:.3g} particles per sample, more than LAMMPS' "
                              f"32-bit atom ids hold ({MAX_PARTICLES:,}; about {_size(need.memory)} of memory and "
                              f"{_size(need.disk)} of disk): no machine runs this")
        if S > MAX_SAMPLES:
            need = estimate(config)
            raise ConfigError(f"{config.source}: [run] n_samples = {S:,} is more than one run holds ({MAX_SAMPLES:,}; "
                              f"about {_size(need.disk)} of samples on disk): split the ensemble into runs, e.g. "
                              "job-array slices of simulate --samples")
        need = estimate(config)
    else:
        sizes = 0.0
        for p in data_paths:
            try:
                sizes += os.path.getsize(p)
            except OSError:
                pass  # the reader names a missing file
        need = estimate(config, data_bytes=sizes)
    if force:
        return need
    memory, disk = available_memory(), _free_disk(Path(out_dir))
    if need.memory > memory:
        raise RunError(f"{config.source}: the run needs about {_size(need.memory)} of memory ({need.how}); this machine "
                       f"has {_size(memory)} available: use fewer workers, a smaller n_modes or system, or --force")
    if need.disk > disk:
        raise RunError(f"{config.source}: the run writes about {_size(need.disk)} ({need.how}); {out_dir} has "
                       f"{_size(disk)} free: free some space, write elsewhere, or --force")
    return need
