"""The amorphous preparation run by LAMMPS' FIRE (fast; the numpy version is the reference).

Same protocol as :func:`stresscorr.samples.packings.amorphous_packing`, from the same random start
(:func:`~stresscorr.samples.packings.random_bidisperse`), but minimised in LAMMPS:
``pair_style harmonic/cut`` with ``K = 1/2`` (LAMMPS' ``E = K (r_c - r)^2``, so the force is the
overlap, as in :func:`~stresscorr.samples.packings.harmonic_forces`), ``r_c`` the sum of the radii,
``min_style fire`` to a force 2-norm of ``1e-10``. The compression loop is a LAMMPS script
(``label`` / ``jump`` / ``if``): steps of 0.01 in area fraction; on overshoot (pressure above twice
``jamming_pressure``) the box is expanded back, re-minimised, and the step halved; jammed when the
pressure exceeds ``jamming_pressure``; then the extra compression in length and a final FIRE. About
10x faster than numpy (400 discs: 2.5 s).

The run happens in ``workdir`` (its own ``in.lammps``, ``jam.data``, ``log.lammps``) in a child
process, like a sample.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..io.errors import DataFormatError
from ..io.lammps_dump import read_dump_frame
from .errors import SimulationError
from .lammps_text import lammps_number as num
from .lattices import Packing
from .packings import random_bidisperse
from .process import run_child
from .runner import INPUT_FILE, LOG_FILE

if TYPE_CHECKING:
    from .config import SimulationConfig

__all__ = ["harmonic_pair_commands", "jam_with_lammps", "jamming_input", "write_atomic_data"]

JAM_DATA = "jam.data"
#: Volume fraction of the random start of spheres (below random close packing, 0.64, as the
#: discs' 0.80 is below their 0.84).
START_FRACTION_3D = 0.55
JAMMED_DUMP = "jammed.dump"


def jamming_input(
    disc_area: float,
    small: float,
    large: float,
    *,
    jamming_pressure: float,
    extra_compression: float,
    f_tol: float = 1e-10,
    max_iter: int = 100_000,
    dim: int = 2,
    step_tol: float | None = None,
) -> list[str]:
    """LAMMPS commands of the jamming protocol for discs of diameters ``small`` (type 1) and
    ``large`` (type 2) with total disc area ``disc_area`` (``dim = 3``: spheres, ``disc_area`` their
    total volume; the same loop on the volume fraction, every axis scaled)."""
    final = f"minimize 0.0 {num(f_tol)} {num(max_iter)} {num(10 * max_iter)}"
    # the compression steps' minimisations (``step_tol``: looser than the last one's ``f_tol``)
    minimize = final if step_tol is None else f"minimize 0.0 {num(step_tol)} {num(max_iter)} {num(10 * max_iter)}"
    p_jam, p_max = num(jamming_pressure), num(2 * jamming_pressure)
    axes = "xy" if dim == 2 else "xyz"

    def scale(factor: str) -> str:
        return "change_box all " + " ".join(f"{a} scale {factor}" for a in axes) + " remap"

    root = "sqrt(v_phi/(v_phi+v_step))" if dim == 2 else "(v_phi/(v_phi+v_step))^(1.0/3.0)"
    return [
        "# stresscorr amorphous preparation: frictionless FIRE, stepwise compression to jamming",
        "units lj",
        f"dimension {dim}",
        "boundary p p p",
        "atom_style atomic",
        f"read_data {JAM_DATA}",
        *harmonic_pair_commands(small, large),
        *(["fix e2d all enforce2d"] if dim == 2 else []),
        "timestep 0.02",
        "min_style fire",
        "thermo 100000",
        "thermo_style custom step pe press",
        "variable P equal press",
        f"variable phi equal {num(disc_area)}/({'lx*ly' if dim == 2 else 'lx*ly*lz'})",
        "variable step equal 0.01",
        minimize,
        "label compress",
        f"variable sc equal $({root})",
        scale("${sc}"),
        minimize,
        'print "compressed: phi $(v_phi) P $(v_P) step ${step}"',
        f'if "$(v_P) > {p_max} && ${{step}} > 1e-6" then '
        f'"variable back equal $(1.0/v_sc)" "{scale("${back}")}" '
        f'"{minimize}" "variable step equal $(v_step/2.0)" "jump SELF compress"',
        f'if "$(v_P) > {p_jam}" then "jump SELF jammed"',
        "jump SELF compress",
        "label jammed",
        'print "jammed: phi $(v_phi) P $(v_P)"',
        scale(num(1.0 - extra_compression)),
        final,
        'print "compressed beyond jamming: phi $(v_phi) P $(v_P)"',
        f"write_dump all custom {JAMMED_DUMP} id type {' '.join(axes)} modify sort id format float %.17g",
    ]


def harmonic_pair_commands(small: float, large: float) -> list[str]:
    """``pair_style harmonic/cut`` between discs of diameters ``small`` (type 1) and ``large``
    (type 2), ``K = 1/2`` (the force is the overlap), cutoffs the sums of the radii; neighbour list."""
    return [
        "pair_style harmonic/cut",
        f"pair_coeff 1 1 0.5 {num(small)}",
        f"pair_coeff 1 2 0.5 {num(0.5 * (small + large))}",
        f"pair_coeff 2 2 0.5 {num(large)}",
        f"neighbor {num(0.3 * small)} bin",
        "neigh_modify delay 0 every 1 check yes",
    ]


def write_atomic_data(positions: np.ndarray, types: np.ndarray, bounds: tuple[tuple[float, float], tuple[float, float]],
                      path: Path, *, what: str) -> None:
    """A two-type ``atom_style atomic`` data file (unit masses) of a frictionless preparation;
    ``bounds`` is ``((xlo, xhi), (ylo, yhi))``, ``what`` names the preparation in its title."""
    if len(bounds) == 3:  # spheres: the z bounds and coordinates given
        lines = [f"LAMMPS data file written by stresscorr ({what})", "", f"{len(positions)} atoms", "2 atom types", ""]
        lines += [f"{num(lo)} {num(hi)} {a}lo {a}hi" for (lo, hi), a in zip(bounds, "xyz")]
        lines += ["", "Masses", "", "1 1.0", "2 1.0", "", "Atoms # atomic", ""]
        for k, ((x, y, z), t) in enumerate(zip(np.asarray(positions).tolist(), np.asarray(types).tolist())):
            lines.append(f"{k + 1} {t} {x!r} {y!r} {z!r}")
        path.write_text("\n".join(lines) + "\n")
        return
    (xlo, xhi), (ylo, yhi) = bounds
    lines = [
        f"LAMMPS data file written by stresscorr ({what})", "",
        f"{len(positions)} atoms", "2 atom types", "",
        f"{num(xlo)} {num(xhi)} xlo xhi", f"{num(ylo)} {num(yhi)} ylo yhi", "-0.5 0.5 zlo zhi", "",
        "Masses", "", "1 1.0", "2 1.0", "", "Atoms # atomic", "",
    ]
    for k, ((x, y), t) in enumerate(zip(np.asarray(positions).tolist(), np.asarray(types).tolist())):
        lines.append(f"{k + 1} {t} {x!r} {y!r} 0.0")
    path.write_text("\n".join(lines) + "\n")


def jam_with_lammps(
    config: SimulationConfig,
    rng: np.random.Generator,
    workdir: str | Path,
    *,
    seed: int | None = None,
    timeout: float | None = None,
) -> Packing:
    """Jam the amorphous packing of ``config`` with LAMMPS (see the module docstring).

    Raises
    ------
    SimulationError
        If the LAMMPS run fails (seed and log path attached).
    """
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    dim = config.space.dim
    start = random_bidisperse(config.n_particles, rng, diameter=config.diameter,
                              size_ratio=config.size_ratio, small_fraction=config.small_fraction,
                              **({} if dim == 2 else {"area_fraction": START_FRACTION_3D, "dim": 3}))
    small, large = config.diameter, config.diameter * config.size_ratio
    if dim == 2:
        disc_area = float(np.pi / 4 * np.sum(start.diameters**2))
    else:
        disc_area = float(np.pi / 6 * np.sum(start.diameters**3))
    write_atomic_data(start.positions, np.where(start.diameters == small, 1, 2), tuple((0.0, v) for v in start.box),
                      workdir / JAM_DATA, what="amorphous preparation")
    cmds = jamming_input(disc_area, small, large, jamming_pressure=config.jamming_pressure,
                         extra_compression=config.extra_compression, dim=dim,
                         step_tol=config.jamming_step_tolerance)
    (workdir / INPUT_FILE).write_text("\n".join(cmds) + "\n")
    run_child(config.replace(n_mpi=1), seed, workdir, timeout)
    try:
        frame = read_dump_frame(workdir / JAMMED_DUMP, "ATOMS")
        t = frame.table
        axes = config.space.axes
        missing = [c for c in ("type", *axes) if not t.has(c)]
        if missing:
            raise DataFormatError(t.path, frame.line, f"no column(s) {missing} in {list(t.names)}")
    except DataFormatError as exc:  # a missing file is a DataFileNotFoundError, also caught
        raise SimulationError(f"cannot read {workdir / JAMMED_DUMP}: {exc}", seed=seed,
                              log_path=workdir / LOG_FILE, kind="bad output") from exc
    bounds = frame.bounds if dim == 2 else np.vstack([frame.bounds, [frame.z_bounds]])
    lo = bounds[:, 0]
    box = bounds[:, 1] - lo
    positions = np.mod(np.column_stack([t.column(a) for a in axes]) - lo, box)
    diameters = np.where(t.column("type") == 1, small, large)
    return Packing(positions, diameters, tuple(float(v) for v in box), None)
