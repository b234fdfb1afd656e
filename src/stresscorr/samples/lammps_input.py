"""The LAMMPS input of one sample, built as pure data.

:func:`build_lammps_input` turns a :class:`~stresscorr.samples.config.SimulationConfig` and a
seed into a list of LAMMPS command strings; nothing here runs LAMMPS, so tests can read the
script. :func:`write_data_file` writes the initial configuration that the script reads.

The protocol (2D discs, periodic box, LAMMPS ``lj`` units):

1. ``read_data`` the prepared packing; masses from ``set density/disc`` (plain ``density``
   would give a sphere's mass in 2D).
2. ``pair_style granular``: JKR normal contact with viscoelastic damping, Mindlin tangential
   friction, SDS rolling resistance; ``nve/sphere disc`` + ``enforce2d``.
3. Damped preparation: ``relax_steps`` steps with ``fix viscous relax_gamma`` (freezes the
   force-balanced stress of the quenched disorder in; skipped when 0). Before it, the config's
   ``preparation`` (:data:`PREPARATIONS`) may add commands that bring the packing of the data
   file to the final density: none for ``"damped"`` (the packing is written at the final
   density), the stepwise compression of :func:`quasistatic_commands` for ``"quasistatic"``
   (the data file then holds the expanded packing of :func:`quasistatic_packing`).
4. ``velocity create`` at ``temperature`` (zero total momentum and angular momentum), then
   ``n_steps`` NVE steps. ``fix halt`` stops a run whose kinetic energy exceeds
   ``max_kinetic_energy`` per particle; ``thermo_modify lost error`` stops on lost atoms.
5. Outputs, all with ``%.17g`` floats and sorted by atom id:
   ``final.dump`` (id type diameter x y vx vy, the stress/atom virial xx yy xy, the time
   average of it when ``average_steps > 0``, the columns of the area rule, e.g. the Voronoi
   area) and ``contacts.dump`` (atom ids, signed normal force magnitude, tangential force on
   the first atom, x_i - x_j: the granular layout of :mod:`stresscorr.io.lammps_dump`) when
   ``contacts`` is true.

With ``stop_when_converged`` steps 3 and 4 are each one run of at most ``relax_steps`` /
``n_steps`` that ``fix halt ... error continue`` ends when converged (:func:`converged_relax_commands`,
:func:`converged_average_commands`; checkpoints in :data:`TRACE_FILE`); the NVE stage then records
the running time average over the whole stage (docs/simulation.md, "Stopping when converged").

What depends on the system comes from its :class:`~stresscorr.samples.systems.System`
(``boundary``, extra commands, the particle bound of ``fix halt``) and from the config's area rule
(:class:`~stresscorr.samples.systems.AreaRule`: its computes and dump columns).

The pieces :func:`setup_commands` (system, contact model, integrator, guards; from a data file or
a restart file), :func:`preparation_commands` and :func:`relax_commands` are shared with
:mod:`~stresscorr.samples.elastic`.

``compute stress/atom NULL virial`` is stress times area, tension positive, with the pair
virial split half and half between the two discs of each contact; its columns 1, 2, 4 are
xx, yy, xy.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from ..io.lammps_dump import GRANULAR_CONTACT_COLUMNS
from .config import SimulationConfig
from .lammps_text import contact_model, lammps_number
from .lattices import Packing
from .preparations import (
    PREPARATIONS,
    Preparation,
    preparation_commands,
    preparation_steps,
    quasistatic_box_steps,
    quasistatic_commands,
    quasistatic_packing,
)

__all__ = [
    "ATOM_COLUMNS",
    "CONTACT_COLUMNS",
    "CONTACTS_FILE",
    "DATA_FILE",
    "FINAL_FILE",
    "PREPARATIONS",
    "Preparation",
    "RELAX_RULES",
    "SAMPLING_RULES",
    "TRACE_COLUMNS",
    "TRACE_FILE",
    "SNAPSHOT_FILES",
    "build_lammps_input",
    "contact_model",
    "snapshot_files",
    "thermal_sampling_commands",
    "thermal_trace_commands",
    "thermostat_seed",
    "converged_average_commands",
    "converged_relax_commands",
    "lammps_number",
    "lammps_seed",
    "preparation_commands",
    "preparation_steps",
    "quasistatic_box_steps",
    "quasistatic_commands",
    "quasistatic_packing",
    "relax_commands",
    "setup_commands",
    "write_data_file",
]

DATA_FILE = "sample.data"
FINAL_FILE = "final.dump"
CONTACTS_FILE = "contacts.dump"
#: Checkpoints of a convergence-controlled run (``stop_when_converged``), one line each.
TRACE_FILE = "convergence.txt"
#: Columns of a checkpoint line of :data:`TRACE_FILE` after the stage name (``relax`` or
#: ``nve``): step within the stage, translational and rotational kinetic energy per particle,
#: largest unbalanced force over ``|P| d`` (two-step average), relative rms stress change since
#: the previous checkpoint (of the running time average in the averaged NVE stage), pressure.
TRACE_COLUMNS = ("step", "ke", "erot", "max_force", "stress_change", "pressure")
#: Snapshots of the thermal sampling (``sampling = "thermal"``): ``(atoms, contacts)`` dump
#: patterns, ``*`` the step counted from the start of the thermostat.
SNAPSHOT_FILES = ("snapshot.*.dump", "snapcontacts.*.dump")


def snapshot_files(config: SimulationConfig) -> list[tuple[int, str, str]]:
    """``(step, atoms dump, contacts dump)`` of each snapshot of a thermal sample, in order."""
    c = config
    first = c.equilibration_steps
    return [(step, SNAPSHOT_FILES[0].replace("*", str(step)), SNAPSHOT_FILES[1].replace("*", str(step)))
            for step in range(first, first + c.n_snapshots * c.snapshot_every, c.snapshot_every)]

#: Columns of ``final.dump`` that are always there, in order.
ATOM_COLUMNS = ("id", "type", "diameter", "x", "y", "vx", "vy", "sxx", "syy", "sxy")
#: Columns of ``contacts.dump``: ids, signed normal force (> 0 repulsive), tangential force on
#: atom 1, and ``x_1 - x_2`` (minimum image): the granular layout of :mod:`stresscorr.io.lammps_dump`.
CONTACT_COLUMNS = GRANULAR_CONTACT_COLUMNS


def lammps_seed(seed: int) -> int:
    """The LAMMPS random seed (in ``[1, 2**31 - 1)``) derived from a sample seed."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a non-negative integer (got {seed!r})")
    state = np.random.SeedSequence([int(seed), 0x4C4D50]).generate_state(1, dtype=np.uint32)[0]
    return int(state % (2**31 - 2)) + 1


def thermostat_seed(seed: int) -> int:
    """The ``fix langevin`` seed of a sample (its Marsaglia generator takes ``[1, 900000000]``)."""
    return lammps_seed(seed) % 900_000_000 + 1


def write_data_file(packing: Packing, path: str | Path, *, density: float = 1.0,
                    bounds: tuple[tuple[float, float], tuple[float, float]] | None = None) -> Path:
    """Write ``packing`` as a LAMMPS ``atom_style sphere`` data file (2D, z = 0).

    One atom type; per-atom diameter and density (LAMMPS turns that into a sphere mass; the
    input resets it with ``set density/disc``). ``bounds`` (``((xlo, xhi), (ylo, yhi))``) is the
    LAMMPS box, by default ``[0, Lx] x [0, Ly]`` of the packing (a walled system's is larger:
    :meth:`~stresscorr.samples.systems.System.data_bounds`). Returns the path written.
    """
    path = Path(path)
    if packing.dim == 3:
        return _write_data_file_3d(packing, path, density=density, bounds=bounds)
    lx, ly = (float(v) for v in packing.box)
    (xlo, xhi), (ylo, yhi) = bounds if bounds is not None else ((0.0, lx), (0.0, ly))
    lines = [
        "LAMMPS data file written by stresscorr",
        "",
        f"{packing.n_particles} atoms",
        "1 atom types",
        "",
        f"{lammps_number(float(xlo))} {lammps_number(float(xhi))} xlo xhi",
        f"{lammps_number(float(ylo))} {lammps_number(float(yhi))} ylo yhi",
        "-0.5 0.5 zlo zhi",
        "",
        "Atoms # sphere",
        "",
    ]
    rho = lammps_number(density)
    for k, ((x, y), d) in enumerate(zip(packing.positions.tolist(), packing.diameters.tolist())):
        lines.append(f"{k + 1} 1 {d!r} {rho} {x!r} {y!r} 0.0")
    path.write_text("\n".join(lines) + "\n")
    return path


def _write_data_file_3d(packing: Packing, path: Path, *, density: float, bounds=None) -> Path:
    """:func:`write_data_file` of a 3D packing (spheres; ``bounds`` three ``(lo, hi)``)."""
    if bounds is None:
        bounds = tuple((0.0, float(v)) for v in packing.box)
    lines = ["LAMMPS data file written by stresscorr", "", f"{packing.n_particles} atoms", "1 atom types", ""]
    for (lo, hi), axis in zip(bounds, "xyz"):
        lines.append(f"{lammps_number(float(lo))} {lammps_number(float(hi))} {axis}lo {axis}hi")
    lines += ["", "Atoms # sphere", ""]
    rho = lammps_number(density)
    for k, ((x, y, z), d) in enumerate(zip(packing.positions.tolist(), packing.diameters.tolist())):
        lines.append(f"{k + 1} 1 {d!r} {rho} {x!r} {y!r} {z!r}")
    path.write_text("\n".join(lines) + "\n")
    return path


def build_lammps_input(
    config: SimulationConfig,
    seed: int,
    *,
    data_file: str = DATA_FILE,
    final_file: str = FINAL_FILE,
    contacts_file: str = CONTACTS_FILE,
    trace_file: str = TRACE_FILE,
) -> list[str]:
    """The LAMMPS commands of one sample (see the module docstring for the protocol).

    Parameters
    ----------
    config : SimulationConfig
    seed : int
        The sample seed; the velocity seed is :func:`lammps_seed` of it.
    data_file, final_file, contacts_file, trace_file : str
        File names, relative to the directory LAMMPS runs in (``trace_file``: the checkpoints
        of a convergence-controlled run, :data:`TRACE_COLUMNS`).

    Returns
    -------
    list of str
        One command per entry, with every parameter substituted as plain text.
    """
    if not isinstance(config, SimulationConfig):
        raise TypeError(f"config must be a SimulationConfig (got {type(config).__name__})")
    c = config
    cmds = [f"# stresscorr sample: {c.system}, seed {int(seed)}"]
    cmds += setup_commands(c, data_file=data_file)
    cmds += preparation_commands(c)
    if c.sampling == "thermal":
        if c.stop_when_converged:
            relax_rule, sampling_rule = _stopping_rules(c)
            cmds += relax_rule(c, trace_file=trace_file)
        else:
            sampling_rule = None
            cmds += relax_commands(c)
        return cmds + thermal_sampling_commands(c, seed, trace_file=trace_file, rule=sampling_rule)
    loading = c.system_strategy.loading_commands(c)
    if loading:  # the relaxation counts its steps from 0
        cmds += loading + ["reset_timestep 0"]
    if c.stop_when_converged:
        relax_rule, sampling_rule = _stopping_rules(c)
        cmds += relax_rule(c, trace_file=trace_file)
    else:
        cmds += relax_commands(c)
    if c.system_strategy.nve_kick:
        cmds.append(f"velocity all create {lammps_number(c.temperature)} {lammps_seed(seed)} "
                    "dist gaussian mom yes rot yes")
    cmds.append("reset_timestep 0")
    columns = _atom_columns(c)
    averaged = " " + " ".join(c.space.per_atom("f_avgstress"))
    if c.stop_when_converged:
        # the running time average is the store/state fix 'avgstress' (same dump columns)
        cmds += sampling_rule(c, trace_file=trace_file, first=c.relax_steps == 0)
        if c.average_steps > 0:
            columns += averaged
    elif c.average_steps > 0:
        n_repeat = c.average_steps // c.average_every
        cmds.append(
            f"fix avgstress all ave/atom {lammps_number(c.average_every)} {lammps_number(n_repeat)} "
            f"{lammps_number(c.n_steps)} " + " ".join(c.space.stress_columns)
        )
        columns += averaged
    area = c.area_rule
    cmds += list(area.commands)
    columns += "".join(f" {name}" for name in area.dump_columns)
    if c.contacts:
        cmds += [
            "compute cpair all property/local patom1 patom2",
            "compute cforce all pair/local force p1 p2 p10 p11",
        ]
    cmds.append(f"run {lammps_number(c.n_steps)}")
    if c.stop_when_converged:
        cmds.append(_stage_end("nve", trace_file))
    cmds.append(f"write_dump all custom {final_file} {columns} modify sort id format float %.17g")
    if c.contacts:
        cmds.append(
            f"write_dump all local {contacts_file} c_cpair[1] c_cpair[2] c_cforce[1] "
            "c_cforce[2] c_cforce[3] c_cforce[4] c_cforce[5] modify format float %.17g"
        )
    return cmds


def setup_commands(
    config: SimulationConfig,
    *,
    data_file: str = DATA_FILE,
    triclinic: bool = False,
    restart: str | None = None,
) -> list[str]:
    """System, contact model, integrator, ``stress`` compute, thermo and the ``fix halt`` guard.

    With ``restart``, the particles (and the granular contact history, which LAMMPS keeps in
    restart files) come from that restart file instead of ``data_file``; the pair style is
    specified again, as LAMMPS requires for ``granular``.
    """
    c = config
    d = c.diameter
    if restart is not None:
        cmds: list[str] = ["units lj", c.space.dimension_command, "atom_style sphere", "comm_modify vel yes",
                           "newton off", f"read_restart {restart}"]
    else:
        cmds = [
            "units lj",
            c.space.dimension_command,
            f"boundary {c.system_strategy.boundary}",
            "atom_style sphere",
            "comm_modify vel yes",
            "newton off",
            f"read_data {data_file}",
        ]
        if triclinic:
            cmds.append("change_box all triclinic")
        cmds.append(f"set group all {c.space.density_keyword} {lammps_number(c.density)}")
    cmds += [
        f"neighbor {lammps_number(c.neighbor_skin * d)} bin",
        "neigh_modify delay 0 every 1 check yes",
        "pair_style granular",
        f"pair_coeff * * {contact_model(c)}",
        *c.space.integrator,
        *c.system_strategy.commands(c),
        f"timestep {lammps_number(c.timestep)}",
        "compute stress all stress/atom NULL virial",
        "variable ekin equal ke",
        f"thermo_style custom step atoms ke press {c.space.thermo_pressure}",
        "thermo_modify lost error norm no flush yes",
        f"thermo {lammps_number(c.thermo_every)}",
    ]
    halt = f"fix halt all halt {lammps_number(min(c.thermo_every, 100))} v_ekin > "
    ke_limit = c.max_kinetic_energy * c.system_strategy.max_particles(c)
    cmds.append(halt + f"{lammps_number(ke_limit)} error hard message yes")
    return cmds


def relax_commands(config: SimulationConfig) -> list[str]:
    """The damped preparation (``fix viscous``), empty when ``relax_steps`` is 0."""
    if config.relax_steps == 0:
        return []
    return [
        f"fix relax all viscous {lammps_number(config.relax_gamma)}",
        f"run {lammps_number(config.relax_steps)}",
        "unfix relax",
    ]



# ------------------------------------------------------------------ convergence-controlled stages
#: Suffixes of the checkpoint's per-component mean variables (``<tag>m<suffix>``).
_MEAN_SUFFIXES = ("x", "y", "z", "4", "5", "6")


def _checkpoint_commands(c: SimulationConfig, tag: str, stress: tuple[str, ...], prev: tuple[str, ...]) -> list[str]:
    """Variables of one stage's checkpoint (prefix ``tag``): kinetic energies per particle, the
    largest unbalanced force over ``|P| d``, the relative rms change ``rms(s - prev) /
    rms(s - mean s)`` of the per-particle quantity ``stress`` (atom-style references, one per
    stress component of the dimension) since ``prev``, and the virial pressure. Everything is
    evaluated in the run (on checkpoint steps), so nothing needs to be current between runs."""
    m = lammps_number(c.converge_every)
    space = c.space
    means = [f"v_{tag}m{_MEAN_SUFFIXES[k]}" for k in range(len(stress))]
    force_sq = "+".join(f"f_{tag}f2[{k + 1}]^2" for k in range(space.dim))
    normal = "+".join(means[k] for k in space.normal)
    if space.dim == 2:
        pressure = f"-0.5*({normal})*atoms/({space.measure})"
    else:
        pressure = f"-({normal})/{space.dim}*atoms/({space.measure})"
    return [
        # forces averaged over two consecutive steps: the contact model carries a period-2
        # oscillation of forces and torques (rolling resistance) that does not move the discs
        f"fix {tag}f2 all ave/atom 1 2 {m} {' '.join(space.forces)}",
        f"variable {tag}fm atom sqrt({force_sq})",
        f"compute {tag}fmax all reduce max v_{tag}fm",
        f"compute {tag}mean all reduce ave {' '.join(stress)}",
        *(f"variable {tag}m{_MEAN_SUFFIXES[k]} equal c_{tag}mean[{k + 1}]" for k in range(len(stress))),
        f"variable {tag}dsq atom " + "+".join(f"({s}-{p})^2" for s, p in zip(stress, prev)),
        f"variable {tag}ssq atom " + "+".join(f"({s}-{mv})^2" for s, mv in zip(stress, means)),
        f"compute {tag}sums all reduce sum v_{tag}dsq v_{tag}ssq",
        f"compute {tag}erot all erotate/sphere",
        f"variable {tag}step equal step",
        f"variable {tag}ke equal ke/atoms",
        f"variable {tag}erot equal c_{tag}erot/atoms",
        # virial pressure of the stage's stress (stress x measure summed over the box measure)
        f"variable {tag}p equal {pressure}",
        f"variable {tag}force equal c_{tag}fmax/(abs(v_{tag}p)*{lammps_number(c.diameter)}+1e-300)",
        f"variable {tag}change equal sqrt(c_{tag}sums[1]/(c_{tag}sums[2]+1e-300))",
    ]


def _trace_fix(tag: str, c: SimulationConfig, trace_file: str, first: bool) -> str:
    fields = " ".join(f"${{{tag}{name}}}" for name in ("step", "ke", "erot", "force", "change", "p"))
    mode = f"file {trace_file}" if first else f"append {trace_file}"
    stage = "relax" if tag == "r" else "nve"
    title = " ".join(("# stage",) + TRACE_COLUMNS)
    return (f'fix {tag}trace all print {lammps_number(c.converge_every)} "{stage} {fields}" {mode} '
            f'screen no title "{title}"')


def _stage_end(stage: str, trace_file: str) -> str:
    """A trace line with the step the stage ended on (the steps it used)."""
    return f'print "# {stage} end $(step)" append {trace_file} screen no'


def converged_relax_commands(config: SimulationConfig, *, trace_file: str = TRACE_FILE) -> list[str]:
    """The damped preparation, stopped when converged (empty when ``relax_steps`` is 0).

    One ``run relax_steps`` (a maximum) with ``fix viscous``; every ``converge_every`` steps
    ``fix print`` appends a checkpoint line to ``trace_file`` and ``fix halt ... error continue``
    ends the run when the kinetic energy per particle, the largest unbalanced force and the
    relative rms stress change since the previous checkpoint (``fix store/state``, updated after
    the check) are all below their tolerances. One run, no chunks: a new ``run`` re-does the
    setup, which kicks a granular packing (docs/simulation.md), so up to the step it stops on the
    trajectory is bit-identical to the fixed protocol's.
    """
    c = config
    if c.relax_steps == 0:
        return []
    m = lammps_number(c.converge_every)
    cmds = [f"fix relax all viscous {lammps_number(c.relax_gamma)}"]
    stress = c.space.stress_columns
    cmds += _checkpoint_commands(c, "r", stress, c.space.per_atom("f_rprev"))
    cmds += [
        f"variable rdone equal (v_rke<{lammps_number(c.relax_kinetic_tolerance)})"
        f"&&(v_rforce<{lammps_number(c.relax_force_tolerance)})"
        f"&&(v_rchange<{lammps_number(c.relax_stress_tolerance)})&&(step>0)",
        # end-of-step order: the trace and the check see the previous checkpoint's stress,
        # store/state then keeps this one
        _trace_fix("r", c, trace_file, first=True),
        f"fix rhalt all halt {m} v_rdone == 1 error continue message yes",
        f"fix rprev all store/state {m} {' '.join(stress)}",
        f"run {lammps_number(c.relax_steps)}",
        _stage_end("relax", trace_file),
        "unfix rhalt",
        "unfix rtrace",
        "unfix rprev",
        "unfix rf2",
        "unfix relax",
    ]
    return cmds


def converged_average_commands(config: SimulationConfig, *, trace_file: str = TRACE_FILE,
                               first: bool = False) -> list[str]:
    """Checkpoints of the NVE stage (before its ``run n_steps``, a maximum) and, when
    ``average_steps > 0``, its running time average of the stress and the stop rule.

    The average covers the whole NVE stage: ``fix ave/atom`` gives block averages of
    ``converge_every`` steps (sampled every ``average_every``), and ``fix store/state``
    ``avgstress`` keeps their running mean (it reads its own previous value). ``fix halt`` stops
    the run at the first checkpoint from ``2 converge_every`` on where the running average changed
    by less than ``average_tolerance`` (relative rms): the rule, not ``average_steps``, sets the
    length of the average (``average_steps > 0`` only turns it on). With
    ``average_steps = 0`` (the final instantaneous stress) the stage is only traced and runs
    ``n_steps``: a snapshot has no converged average (see docs/simulation.md for the thermal
    protocol's rule).
    """
    c = config
    m = lammps_number(c.converge_every)
    stress = c.space.stress_columns
    if c.average_steps == 0:
        cmds = _checkpoint_commands(c, "a", stress, c.space.per_atom("f_aprev"))
        return cmds + [_trace_fix("a", c, trace_file, first),
                       f"fix aprev all store/state {m} {' '.join(stress)}"]
    n_repeat = c.converge_every // c.average_every
    min_steps = 2 * c.converge_every  # two blocks: the first comparison of two averages
    # the running-mean variables: axx ayy axy in 2D, a1 ... a6 in 3D
    running = ("v_axx", "v_ayy", "v_axy") if c.space.dim == 2 else tuple(f"v_a{k + 1}" for k in range(len(stress)))
    cmds = [
        f"fix blk all ave/atom {lammps_number(c.average_every)} {lammps_number(n_repeat)} {m} "
        + " ".join(stress),
        f"variable nblk equal round(step/{m})+(step==0)",
        *(f"variable {v[2:]} atom f_avgstress[{k + 1}]+(f_blk[{k + 1}]-f_avgstress[{k + 1}])/v_nblk"
          for k, v in enumerate(running)),
    ]
    cmds += _checkpoint_commands(c, "a", running, c.space.per_atom("f_avgstress"))
    cmds += [
        f"variable adone equal (v_achange<{lammps_number(c.average_tolerance)})"
        f"&&(step>={lammps_number(min_steps)})",
        _trace_fix("a", c, trace_file, first),
        f"fix ahalt all halt {m} v_adone == 1 error continue message yes",
        # after the check: the running mean including this block
        f"fix avgstress all store/state {m} {' '.join(running)}",
    ]
    return cmds


# ------------------------------------------------------------------ thermal sampling
def _atom_columns(c: SimulationConfig) -> str:
    """The dump columns of every particle: id, type, diameter, position, velocity, stress/atom."""
    s = c.space
    return " ".join(("id type diameter",) + s.axes + s.velocities + s.stress_columns)


def _thermal_columns(c: SimulationConfig) -> str:
    columns = _atom_columns(c)
    return columns + "".join(f" {name}" for name in c.area_rule.dump_columns)


def thermal_sampling_commands(config: SimulationConfig, seed: int, *, trace_file: str = TRACE_FILE,
                              rule: Callable[..., list[str]] | None = None) -> list[str]:
    """The thermostatted stage of ``sampling = "thermal"`` (after the relaxation).

    ``fix langevin T T thermostat_damp seed omega yes`` (translations and rotations; the
    ``nve/sphere`` integrator stays), ``run equilibration_steps``, then one run of
    ``(n_snapshots - 1) snapshot_every`` steps with ``dump custom`` / ``dump local`` every
    ``snapshot_every`` steps (:data:`SNAPSHOT_FILES`, ``*`` = step since the thermostat started;
    the first snapshot is written at the setup of that run, which is why ``equilibration_steps``
    is a multiple of ``snapshot_every``). No ``velocity create``: the thermostat brings a lattice
    at rest into the Boltzmann ensemble (a ``velocity create`` start is not one: docs/theory.md,
    "The perfect lattice control started from rest"). ``rule`` (``stop_when_converged``): the
    sampling rule whose commands precede the stage's first run (:data:`SAMPLING_RULES`
    ``"thermal-snapshots"``: traced like an NVE stage, not stopped).
    """
    c = config
    cmds = [
        "reset_timestep 0",
        f"fix thermostat all langevin {lammps_number(c.temperature)} {lammps_number(c.temperature)} "
        f"{lammps_number(c.thermostat_damp)} {thermostat_seed(seed)} omega yes",
    ]
    cmds += list(c.area_rule.commands)
    if c.contacts:
        cmds += [
            "compute cpair all property/local patom1 patom2",
            "compute cforce all pair/local force p1 p2 p10 p11",
        ]
    if rule is not None:
        cmds += rule(c, trace_file=trace_file, first=c.relax_steps == 0)
    if c.equilibration_steps > 0:
        cmds.append(f"run {lammps_number(c.equilibration_steps)}")
    every = lammps_number(c.snapshot_every)
    cmds += [
        f"dump snap all custom {every} {SNAPSHOT_FILES[0]} {_thermal_columns(c)}",
        "dump_modify snap sort id format float %.17g",
    ]
    if c.contacts:
        cmds += [
            f"dump snapc all local {every} {SNAPSHOT_FILES[1]} c_cpair[1] c_cpair[2] c_cforce[1] "
            "c_cforce[2] c_cforce[3] c_cforce[4] c_cforce[5]",
            "dump_modify snapc format float %.17g",
        ]
    cmds.append(f"run {lammps_number((c.n_snapshots - 1) * c.snapshot_every)}")
    if rule is not None:
        cmds.append(_stage_end("nve", trace_file))
    return cmds


def thermal_trace_commands(config: SimulationConfig, *, trace_file: str = TRACE_FILE, first: bool = False) -> list[str]:
    """The sampling rule ``"thermal-snapshots"``: checkpoints of the thermostatted stage (kinetic
    energies, force, stress change, pressure in :data:`TRACE_FILE`), no stop.

    A thermal ensemble needs decorrelated snapshots, not a converged average (the instantaneous
    stress never converges): the stage runs its fixed schedule, and the decorrelation of
    consecutive snapshots is measured afterwards (:mod:`stresscorr.samples.thermal`, a warning
    when too close). The trace shows whether the kinetic energy reached ``k_B T`` per degree of
    freedom before the first snapshot.
    """
    return converged_average_commands(config.replace(average_steps=0, sampling="final"),
                                      trace_file=trace_file, first=first)


#: Stopping rules of the relaxation, by name: ``rule(config, *, trace_file) -> commands`` (empty
#: when ``relax_steps`` is 0). A system names its rule in ``System.stopping_rules``.
RELAX_RULES: dict[str, Callable[..., list[str]]] = {"damped": converged_relax_commands}
#: Stopping rules of the sampling (NVE) stage, by name: ``rule(config, *, trace_file, first) ->
#: commands`` placed before its ``run n_steps``; ``first`` when no relaxation wrote the trace
#: before. ``"frozen-average"``: converge the running time average of a quenched sample. A thermal
#: protocol adds its rule here (decorrelated snapshots; docs/simulation.md, "Other protocols").
#: Contract: write the stage's checkpoints to ``trace_file`` (:data:`TRACE_COLUMNS`, stage ``nve``);
#: with ``average_steps > 0`` leave the recorded stress in the per-atom fix ``avgstress`` (three
#: columns, current at the last step), which the dump writes and the driver reads.
SAMPLING_RULES: dict[str, Callable[..., list[str]]] = {"frozen-average": converged_average_commands,
                                                      "thermal-snapshots": thermal_trace_commands}
#: The sampling rule of ``sampling = "thermal"``, whatever the system's ``stopping_rules`` say.
THERMAL_SAMPLING_RULE = "thermal-snapshots"


def _stopping_rules(c: SimulationConfig) -> tuple[Callable[..., list[str]], Callable[..., list[str]]]:
    relax, sampling = c.system_strategy.stopping_rules
    if c.sampling == "thermal":
        sampling = THERMAL_SAMPLING_RULE
    if relax not in RELAX_RULES or sampling not in SAMPLING_RULES:
        raise ValueError(
            f"system {c.system!r} names stopping rules {(relax, sampling)}; known: relaxation "
            f"{sorted(RELAX_RULES)}, sampling {sorted(SAMPLING_RULES)}"
        )
    return RELAX_RULES[relax], SAMPLING_RULES[sampling]
