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

``jamming_protocol = "quench"`` (:func:`quench_input`) avoids every minimisation near jamming, where
FIRE slows down critically (most of the stepwise protocol's time): the random start is quenched at
once to :data:`QUENCH_FRACTION` (well above jamming), decompressed by :data:`QUENCH_DECOMPRESSION`,
and decompressed again to :data:`QUENCH_APPROACH` above the linear extrapolation of ``P(phi)`` to
zero; ``phi_J`` is the zero of the line through the last two (harmonic discs: ``P`` is linear in
``phi - phi_J`` above jamming). Then the same ``extra_compression`` and final FIRE. A fast quench
jams denser than the quasi-static compression (docs/simulation.md, "The jamming preparation's
cost": phi_J 0.843-0.845 against 0.841-0.843 for 2,000 discs); it is another preparation, not the
same one faster.

The run happens in ``workdir`` (its own ``in.lammps``, ``jam.data``, ``log.lammps``) in a child
process, like a sample.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..io.errors import DataFormatError
from ..io.lammps_dump import read_dump_frame
from .config import SimulationConfig
from .errors import SimulationError
from .lammps_text import lammps_number as num
from .lattices import Packing
from .packings import random_bidisperse
from .process import run_child
from .runner import INPUT_FILE, LOG_FILE

__all__ = ["harmonic_pair_commands", "jam_with_lammps", "jamming_input", "quench_input",
           "write_atomic_data"]

JAM_DATA = "jam.data"
#: Volume fraction of the random start of spheres (below random close packing, 0.64, as the
#: discs' 0.80 is below their 0.84).
START_FRACTION_3D = 0.55
JAMMED_DUMP = "jammed.dump"
#: The quench protocol's first packing fraction, by dimension (jamming of the bidisperse discs:
#: 0.84; of the spheres: 0.646): far enough above jamming for FIRE to converge fast.
QUENCH_FRACTION = {2: 0.87, 3: 0.675}
#: The quench protocol's first decompression (in the packing fraction), and how far above the
#: line's estimate of phi_J the last packing sits (both still jammed, P ~ 1e-3).
QUENCH_DECOMPRESSION = 0.015
QUENCH_APPROACH = 0.004
#: The quench protocol's FIRE timestep (LAMMPS' largest step is 10x it): 0.05 takes 35-45% less
#: time than the stepwise protocol's 0.02 on 4,065 discs; 0.075 and 0.1 are 6-8x slower (FIRE
#: keeps resetting its step).
QUENCH_TIMESTEP = 0.05
#: Further tries, each quenching ``QUENCH_DECOMPRESSION`` denser, when a decompressed packing is
#: not jammed (its pressure not above ``jamming_pressure``).
QUENCH_TRIES = 3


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
    final, minimize = _minimize_commands(f_tol, step_tol, max_iter)
    p_jam, p_max = num(jamming_pressure), num(2 * jamming_pressure)
    axes = "xy" if dim == 2 else "xyz"

    def scale(factor: str) -> str:
        return "change_box all " + " ".join(f"{a} scale {factor}" for a in axes) + " remap"

    root = "sqrt(v_phi/(v_phi+v_step))" if dim == 2 else "(v_phi/(v_phi+v_step))^(1.0/3.0)"
    return [
        "# stresscorr amorphous preparation: frictionless FIRE, stepwise compression to jamming",
        *_fire_setup(disc_area, small, large, dim, 0.02),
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


def _minimize_commands(f_tol: float, step_tol: float | None, max_iter: int) -> tuple[str, str]:
    """The ``minimize`` commands of both protocols: the last one (to ``f_tol``), and the steps'
    before it (to ``step_tol``, looser; the last one's when ``None``)."""
    final = f"minimize 0.0 {num(f_tol)} {num(max_iter)} {num(10 * max_iter)}"
    steps = final if step_tol is None else f"minimize 0.0 {num(step_tol)} {num(max_iter)} {num(10 * max_iter)}"
    return final, steps


def _fire_setup(disc_area: float, small: float, large: float, dim: int, timestep: float) -> list[str]:
    """The frictionless system both protocols minimise: the data file, harmonic pairs, FIRE, the
    pressure ``v_P`` and the packing fraction ``v_phi``."""
    return [
        "units lj",
        f"dimension {dim}",
        "boundary p p p",
        "atom_style atomic",
        f"read_data {JAM_DATA}",
        *harmonic_pair_commands(small, large),
        *(["fix e2d all enforce2d"] if dim == 2 else []),
        f"timestep {num(timestep)}",
        "min_style fire",
        "thermo 100000",
        "thermo_style custom step pe press",
        "variable P equal press",
        f"variable phi equal {num(disc_area)}/({'lx*ly' if dim == 2 else 'lx*ly*lz'})",
    ]


def quench_input(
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
    """LAMMPS commands of the quench protocol (module docstring), arguments as
    :func:`jamming_input`. Prints ``quench:`` (the three packings), ``jammed: phi phi_J P 0`` and
    ``compressed beyond jamming:``; a packing that stays unjammed after :data:`QUENCH_TRIES`
    denser quenches prints ``quench failed`` and writes no dump."""
    final, minimize = _minimize_commands(f_tol, step_tol, max_iter)
    p_jam = num(jamming_pressure)
    axes = "xy" if dim == 2 else "xyz"

    def scale_to(target: str) -> str:  # change_box to the packing fraction v_<target>
        factor = f"$(sqrt(v_phi/v_{target}))" if dim == 2 else f"$((v_phi/v_{target})^(1.0/3.0))"
        return "change_box all " + " ".join(f"{a} scale {factor}" for a in axes) + " remap"

    target = (1.0 - extra_compression) ** dim  # phi grows as the length shrinks
    return [
        "# stresscorr amorphous preparation: frictionless FIRE, quench above jamming, phi_J from P(phi)",
        *_fire_setup(disc_area, small, large, dim, QUENCH_TIMESTEP),
        f"variable qa equal {num(QUENCH_FRACTION[dim])}",
        "variable tries equal 0",
        "label quench",
        scale_to("qa"),
        minimize,
        "variable fa equal $(v_phi)",
        "variable Pa equal $(v_P)",
        f"variable qb equal $(v_fa-{num(QUENCH_DECOMPRESSION)})",
        scale_to("qb"),
        minimize,
        "variable fb equal $(v_phi)",
        "variable Pb equal $(v_P)",
        f'if "${{Pb}} <= {p_jam}" then "jump SELF unjammed"',
        # the line through (fa, Pa), (fb, Pb) crosses zero at phil; the last packing sits just above
        f"variable qc equal $(v_fb-v_Pb*(v_fa-v_fb)/(v_Pa-v_Pb)+{num(QUENCH_APPROACH)})",
        scale_to("qc"),
        minimize,
        "variable fc equal $(v_phi)",
        "variable Pc equal $(v_P)",
        f'if "${{Pc}} <= {p_jam}" then "jump SELF unjammed"',
        'print "quench: phi ${fa} P ${Pa} phi ${fb} P ${Pb} phi ${fc} P ${Pc}"',
        "variable phij equal $(v_fc-v_Pc*(v_fb-v_fc)/(v_Pb-v_Pc))",
        'print "jammed: phi ${phij} P 0"',
        f"variable qf equal $(v_phij/{num(target)})",
        scale_to("qf"),
        final,
        'print "compressed beyond jamming: phi $(v_phi) P $(v_P)"',
        f"write_dump all custom {JAMMED_DUMP} id type {' '.join(axes)} modify sort id format float %.17g",
        "jump SELF done",
        "label unjammed",
        'print "unjammed: phi $(v_phi) P $(v_P) after quenching at ${qa}"',
        "variable tries equal $(v_tries+1)",
        f'if "${{tries}} >= {QUENCH_TRIES}" then "jump SELF failed"',
        f"variable qa equal $(v_qa+{num(QUENCH_DECOMPRESSION)})",
        "jump SELF quench",
        "label failed",
        'print "quench failed: not jammed after ${tries} quenches (last at ${qa})"',
        "label done",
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
    protocol = quench_input if config.jamming_protocol == "quench" else jamming_input
    cmds = protocol(disc_area, small, large, jamming_pressure=config.jamming_pressure,
                    extra_compression=config.extra_compression, dim=dim,
                    step_tol=config.jamming_step_tolerance)
    (workdir / INPUT_FILE).write_text("\n".join(cmds) + "\n")
    run_child(config.replace(n_mpi=1), seed, workdir, timeout)
    log = workdir / LOG_FILE
    failed = [ln for ln in (log.read_text().splitlines() if log.exists() else []) if ln.startswith("quench failed")]
    if failed:
        raise SimulationError(f"the jamming quench did not jam the packing: {failed[0][len('quench failed: '):]}; "
                              "the start is too dilute for jamming_protocol = 'quench' (use 'stepwise')",
                              seed=seed, log_path=log, kind="unstable")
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
