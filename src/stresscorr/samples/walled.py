"""Walled samples: a square box bounded by four moving granular walls, compressed quasi-statically.

The in-silico replicas of the paper's photoelastic experiments (section "Experimental details"):
discs in a square box of side ``box_side`` between four frictional walls that move in, in
``compression_steps`` equal steps, to a final compression ``wall_compression`` of the side.

Conventions owned here
    * Walls: LAMMPS ``fix wall/gran/region`` on four ``plane`` regions (``xlo``, ``xhi``, ``ylo``,
      ``yhi``) that move by an equal-style variable (displacement from the start, ``units box``),
      with the particles' own contact model (:func:`~stresscorr.samples.lammps_input.contact_model`).
      At the start the walls stand at ``0`` and ``box_side`` in both directions; the LAMMPS box is
      ``box_side`` plus a margin of :data:`BOX_MARGIN` diameters on each side, non-periodic in x
      and y (``boundary f f p``). ``fix ... contacts`` gives each wall's force on every disc; their
      sums are the boundary load the experiment controls.
    * A compression step: the walls move in by ``box_side * wall_compression / (2 K)`` each, at
      constant speed over ``compression_ramp_steps``, under ``fix viscous relax_gamma``; then the
      packing relaxes with the walls held until the kinetic energy per particle is below
      ``relax_kinetic_tolerance`` and the largest (two-step-averaged) force below
      ``compression_force_tolerance |P| d`` (``fix halt``; at most ``compression_relax_steps``).
      The final state then gets the system's full relaxation (``relax_force_tolerance``...). One
      ``run`` per step. :data:`COMPRESSION_FILE` gets one line per step (:data:`COMPRESSION_COLUMNS`).
    * The final walls stand at ``c = box_side * wall_compression / 2`` and ``box_side - c``; a
      sample's positions are given relative to the final lower-left wall corner, its box is the
      final wall square and its ``metadata["domain"]`` that rectangle (what
      :func:`stresscorr.domains.select_interior` keeps particles away from).

Packings (numpy and a LAMMPS child, before the granular run):
    * :func:`walled_bidisperse`: the amorphous replica (AE). ``n_particles`` discs, a fraction
      ``small_fraction`` of diameter ``d`` and the rest ``size_ratio d``, at random positions in
      the box, relaxed frictionless by LAMMPS' FIRE (harmonic overlaps with each other and with
      the walls, ``fix wall/harmonic``) at the fixed side ``box_side``: near jamming when the area
      fraction is close to jamming (the paper's 71.1 d for 4,065 discs: 0.834).
    * :func:`shelled_crystal_relaxed`: the crystal replica (TLE). A triangular crystal of
      ``n_x * n_y`` discs (spacing ``spacing d``, polydispersity as the periodic lattices) at the
      centre, in a disordered shell of large discs (``size_ratio d``) out to the walls: random
      positions at area fraction :data:`SHELL_FRACTION`, relaxed by the same FIRE with the
      crystal held fixed. The shell is disordered (its ``|psi_6|`` spreads over [0, 1] while the
      crystal's is above 0.9: the psi_6 mask of the analysis keeps the crystal) and meets the
      crystal along irregular grain boundaries. Touching mean diameters with 1% polydispersity
      leave half of the crystal's bonds overlapping, so the packing at rest is at a small pressure
      (P ~ 3 against ~40 after the compression; docs/simulation.md), not zero. The walls' closing
      phase (``compression_onset_pressure``) takes a looser packing to its jamming onset first.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..io.errors import DataFormatError
from ..io.lammps_dump import read_dump_frame
from .config import SimulationConfig
from .errors import SimulationError
from .lammps_text import lammps_number as num
from .jamming import harmonic_pair_commands, write_atomic_data
from .lattices import Packing, apply_disorder, triangular_lattice
from .packings import random_bidisperse
from .process import run_child
from .runner import INPUT_FILE, LOG_FILE

__all__ = [
    "BOX_MARGIN",
    "COMPRESSION_COLUMNS",
    "COMPRESSION_FILE",
    "WALLS",
    "compression_commands",
    "final_walls",
    "read_compression",
    "SHELL_FRACTION",
    "fire_between_walls",
    "shelled_crystal",
    "shelled_crystal_relaxed",
    "wall_commands",
    "walled_bidisperse",
    "walled_random_start",
]

#: Margin of the LAMMPS box beyond the initial walls, in diameters.
BOX_MARGIN = 1.0
#: The four walls: name, plane point factor (x, y) in units of the side, normal, moving axis.
WALLS = (
    ("wxlo", (0.0, 0.0), (1, 0), "x", +1),
    ("wxhi", (1.0, 0.0), (-1, 0), "x", -1),
    ("wylo", (0.0, 0.0), (0, 1), "y", +1),
    ("wyhi", (0.0, 1.0), (0, -1), "y", -1),
)
#: One line per compression step.
COMPRESSION_FILE = "compression.txt"
#: Columns of :data:`COMPRESSION_FILE`: step number, compression reached (relative to the side
#: at the zero of compression: ``box_side``, or the side where the closing phase ended), timesteps of the step, kinetic energy per particle and largest force over
#: ``|P| d`` at its end, the virial pressure of the discs, each wall's total force on the discs
#: along its normal (positive = pushing in), and the wall pressure (mean normal wall force over
#: the wall length, force per length), how far each wall has moved in, and the pressure of the
#: boundary virial of all wall forces (normal and tangential, at the disc centres), which equals
#: the discs' virial pressure in a static packing (frictional walls carry load in shear, so the
#: normal wall pressure alone is larger). Rows ``k = 0`` are the
#: passes of the closing phase (``compression_onset_pressure > 0``: the first with the walls at
#: rest, then one compression step each); the last of them is compression 0 by definition.
COMPRESSION_COLUMNS = ("k", "compression", "steps", "ke", "max_force", "pressure",
                       "f_xlo", "f_xhi", "f_ylo", "f_yhi", "wall_pressure", "wall_shift", "boundary_pressure")


def final_walls(config: SimulationConfig, record: dict[str, list[float]] | None = None) -> tuple[float, float]:
    """``(lo, hi)`` of the final walls along x and y (LAMMPS coordinates): from the compression
    log ``record`` (:func:`read_compression`: the walls' last displacement), or, without one, where
    a compression without a closing phase puts them."""
    side = config.box_side * config.diameter
    if record is not None and record["wall_shift"]:
        shift = record["wall_shift"][-1]
    elif config.compression_onset_pressure > 0:
        raise ValueError("with compression_onset_pressure > 0 the final walls depend on the closing phase: "
                         "they need the compression log (compression.txt)")
    else:
        shift = 0.5 * side * config.wall_compression
    return shift, side - shift


def wall_commands(config: SimulationConfig, model: str) -> list[str]:
    """The four moving walls (regions and ``fix wall/gran/region``), at rest until compressed.

    ``model`` is the contact model string of ``pair_coeff`` (after ``* *``).
    """
    side = config.box_side * config.diameter
    cmds = ["variable wu equal 0.0", "variable wlo equal v_wu", "variable whi equal -v_wu"]
    for name, (fx, fy), (nx, ny), axis, sign in WALLS:
        move = ("v_wlo" if sign > 0 else "v_whi")
        moves = f"{move} NULL NULL" if axis == "x" else f"NULL {move} NULL"
        cmds.append(f"region {name} plane {num(fx * side)} {num(fy * side)} 0 {nx} {ny} 0 side in "
                    f"move {moves} units box")
    for name, *_ in WALLS:
        cmds.append(f"fix {name} all wall/gran/region granular {model} region {name} contacts")
    return cmds


def compression_commands(config: SimulationConfig, *, compression_file: str = COMPRESSION_FILE) -> list[str]:
    """The quasi-static compression (module docstring): with ``compression_onset_pressure > 0``
    first a closing phase (a relaxation with the walls at rest, then one compression step per
    pass, each relaxed, until the relaxed normal wall pressure exceeds it: the packing's zero of
    compression), then ``compression_steps`` runs, each moving the walls one step and relaxing.
    Empty without compression."""
    c = config
    if c.wall_compression == 0 and c.compression_onset_pressure == 0:
        return []
    side = c.box_side * c.diameter
    k_steps = c.compression_steps
    ramp = c.compression_ramp_steps
    every = max(2, (c.converge_every // 5) // 2 * 2)  # even: the two-step force average
    # a multiple of the check interval: the computes the log reads after a run are current only
    # on a step the halt check evaluated them
    run_steps = -(-(ramp + c.compression_relax_steps) // every) * every
    title = " ".join(("#",) + COMPRESSION_COLUMNS)
    row = ("$(step-v_s0) $(v_cke) $(v_cforce) $(v_cp) $(v_cfxlo) $(v_cfxhi) $(v_cfylo) $(v_cfyhi) "
           "$(v_cpw) $(v_wu) $(v_cpb)")
    cmds = [
        f"fix cvisc all viscous {num(c.relax_gamma)}",
        f"fix cf2 all ave/atom 1 2 {every} fx fy",
        "variable cfm atom sqrt(f_cf2[1]^2+f_cf2[2]^2)",
        "compute cfmax all reduce max v_cfm",
        "compute cmean all reduce ave c_stress[1] c_stress[2]",
        # the discs' virial pressure over the area inside the walls
        f"variable cside equal {num(side)}-2*v_wu",
        "variable cp equal -0.5*(c_cmean[1]+c_cmean[2])*atoms/(v_cside*v_cside)",
        f"variable cforce equal c_cfmax/(abs(v_cp)*{num(c.diameter)}+1e-300)",
        "variable cke equal ke/atoms",
        "compute cwall all reduce sum f_wxlo[2] f_wxhi[2] f_wylo[3] f_wyhi[3]",
        "variable cfxlo equal c_cwall[1]",
        "variable cfxhi equal -c_cwall[2]",
        "variable cfylo equal c_cwall[3]",
        "variable cfyhi equal -c_cwall[4]",
        "variable cpw equal (v_cfxlo+v_cfxhi+v_cfylo+v_cfyhi)/(4*v_cside)",
        # the boundary virial of all wall forces, normal and tangential, at the disc centres:
        # in a static packing it is minus the contact virial, so cpb equals cp (the check that the
        # walls' load is all there)
        "variable cbx atom x*(f_wxlo[2]+f_wxhi[2]+f_wylo[2]+f_wyhi[2])",
        "variable cby atom y*(f_wxlo[3]+f_wxhi[3]+f_wylo[3]+f_wyhi[3])",
        "compute cbv all reduce sum v_cbx v_cby",
        "variable cpb equal -0.5*(c_cbv[1]+c_cbv[2])/(v_cside*v_cside)",
        f'print "{title}" file {compression_file} screen no',
    ]
    if c.compression_onset_pressure > 0:
        # closing: first a relaxation with the walls where they are, then steps of the
        # compression's size, each relaxed like one, until the relaxed packing's normal wall
        # pressure exceeds the onset (a LAMMPS loop: the count is not known ahead). Every pass
        # is a row k = 0 of the log; the last one is the zero of compression.
        dclose = 0.5 * side * c.wall_compression / k_steps
        max_shift = 0.5 * side * 0.2
        cmds += [
            "variable uon equal 0.0",
            "variable dc equal 0.0",
            "label close",
            "variable s0 equal $(step)",
            f"variable wu equal v_uon+v_dc*((step-v_s0)/{num(ramp)}*(step-v_s0<{num(ramp)})"
            f"+(step-v_s0>={num(ramp)}))",
            f"variable cdone equal (step-v_s0>={num(ramp)})&&(v_cke<{num(c.relax_kinetic_tolerance)})"
            f"&&(v_cforce<{num(c.compression_force_tolerance)})",
            f"fix chalt all halt {every} v_cdone == 1 error continue message no",
            f"run {num(run_steps)}",
            "unfix chalt",
            f'print "0 0.0 {row}" append {compression_file} screen no',
            "variable uon equal $(v_wu)",
            f"variable dc equal {num(dclose)}",
            f'if "$(v_cpw) < {num(c.compression_onset_pressure)} && $(v_uon) < {num(max_shift)}" '
            'then "jump SELF close"',
        ]
    else:
        cmds.append("variable uon equal 0.0")
    # one step of wall displacement: the compression of the side at the onset over the steps
    cmds.append(f"variable du equal $(0.5*({num(side)}-2*v_uon)*{num(c.wall_compression)}/{k_steps})")
    snapshot = c.compression_snapshot_every
    for k in range(1, k_steps + 1):
        cmds += [
            "variable s0 equal $(step)",
            # min(elapsed / ramp, 1) (LAMMPS' min() is a reduction, not of two numbers)
            f"variable wu equal v_uon+{k - 1}*v_du+v_du*((step-v_s0)/{num(ramp)}*(step-v_s0<{num(ramp)})"
            f"+(step-v_s0>={num(ramp)}))",
            f"variable cdone equal (step-v_s0>={num(ramp)})&&(v_cke<{num(c.relax_kinetic_tolerance)})"
            f"&&(v_cforce<{num(c.compression_force_tolerance)})",
            f"fix chalt all halt {every} v_cdone == 1 error continue message no",
            f"run {num(run_steps)}",
            "unfix chalt",
            f'print "{k} {num(k * c.wall_compression / k_steps)} {row}" append {compression_file} screen no',
        ]
        if snapshot and (k % snapshot == 0 or k == k_steps):
            cmds += _snapshot_commands(c, k)
    # the walls stay where the last step left them
    cmds += [f"variable wu equal v_uon+{k_steps}*v_du", "unfix cvisc", "unfix cf2"]
    return cmds


def _snapshot_commands(c: SimulationConfig, k: int) -> list[str]:
    cmds = [f"write_dump all custom compress.{k}.dump id type diameter x y c_stress[1] c_stress[2] c_stress[4] "
            "modify sort id format float %.17g"]
    if c.contacts:
        cmds.append(f"write_dump all local compress_contacts.{k}.dump c_ccpair[1] c_ccpair[2] c_ccforce[1] "
                    "c_ccforce[2] c_ccforce[3] c_ccforce[4] c_ccforce[5] modify format float %.17g")
    return cmds


def snapshot_setup(c: SimulationConfig) -> list[str]:
    """The contact computes of the compression snapshots (before the compression's first run)."""
    if not (c.compression_snapshot_every and c.contacts and c.wall_compression):
        return []
    return ["compute ccpair all property/local patom1 patom2",
            "compute ccforce all pair/local force p1 p2 p10 p11"]


# ---------------------------------------------------------------------------------- packings
def _inside(positions: np.ndarray, radii: np.ndarray, side: float) -> np.ndarray:
    return np.all((positions >= radii[:, None]) & (positions <= side - radii[:, None]), axis=1)


#: Area fraction of the TLE replica's shell of large discs at its random start (before FIRE
#: removes the overlaps; the closing walls then bring it to its jamming onset).
SHELL_FRACTION = 0.80


def shelled_crystal(config: SimulationConfig, rng: np.random.Generator) -> Packing:
    """The random start of the TLE replica (numpy only): the crystal at the centre and the large
    discs at uniform random positions in the shell, each clear of the walls and of the crystal's
    extent, at area fraction :data:`SHELL_FRACTION` of the shell (overlapping each other; a sample
    starts from :func:`shelled_crystal_relaxed`).

    Raises
    ------
    ValueError
        If the crystal does not fit in the box.
    """
    c = config
    d = c.diameter
    side = c.box_side * d
    crystal = apply_disorder(triangular_lattice(c.n_x, c.n_y, c.spacing * d, d), rng,
                             polydispersity=c.polydispersity)
    width, height = crystal.box
    big = c.size_ratio * d
    if width + 4 * big > side or height + 4 * big > side:
        raise ValueError(f"box_side {c.box_side:g} is too small for a {c.n_x} x {c.n_y} crystal "
                         f"({width:g} x {height:g} diameters) and two layers of large discs")
    offset = 0.5 * (side - np.array([width, height]))
    inner = crystal.positions + offset
    r_in = 0.5 * crystal.diameters
    lo = (inner - r_in[:, None]).min(axis=0)
    hi = (inner + r_in[:, None]).max(axis=0)
    r_big = 0.5 * big
    shell_area = side * side - float(np.prod(hi - lo))
    n_big = int(round(SHELL_FRACTION * shell_area / (np.pi * r_big**2)))
    shell = np.empty((0, 2))
    while len(shell) < n_big:  # rejection sampling: clear of the walls and of the crystal's extent
        trial = rng.uniform(r_big, side - r_big, (2 * n_big, 2))
        ok = np.any((trial < lo - r_big) | (trial > hi + r_big), axis=1)
        shell = np.vstack([shell, trial[ok]])
    shell = shell[:n_big]
    positions = np.vstack([inner, shell])
    diameters = np.concatenate([crystal.diameters, np.full(n_big, big)])
    return Packing(positions, diameters, (side, side), None)


def shelled_crystal_relaxed(
    config: SimulationConfig,
    rng: np.random.Generator,
    workdir: str | Path,
    *,
    seed: int | None = None,
    timeout: float | None = None,
) -> Packing:
    """The TLE replica's packing: :func:`shelled_crystal` with the shell's overlaps removed by
    :func:`fire_between_walls`, the crystal held fixed (zero pressure but for its polydispersity)."""
    start = shelled_crystal(config, rng)
    frozen = np.zeros(start.n_particles, bool)
    frozen[: config.n_x * config.n_y] = True
    return fire_between_walls(config, start, workdir, frozen=frozen, seed=seed, timeout=timeout)


def walled_random_start(config: SimulationConfig, rng: np.random.Generator) -> Packing:
    """The random start of :func:`walled_bidisperse` (numpy only): the bidisperse discs of
    :func:`~stresscorr.samples.packings.random_bidisperse` at uniform positions inside the walls,
    each clear of them (overlapping each other)."""
    c = config
    side = c.box_side * c.diameter
    start = random_bidisperse(c.n_particles, rng, diameter=c.diameter, size_ratio=c.size_ratio,
                              small_fraction=c.small_fraction)
    # random_bidisperse draws a periodic box at area fraction 0.8: place the same discs inside the
    # walls instead
    radii = 0.5 * start.diameters
    positions = radii[:, None] + rng.uniform(0.0, 1.0, (len(radii), 2)) * (side - 2 * radii[:, None])
    return Packing(positions, start.diameters, (side, side), None)


def walled_bidisperse(
    config: SimulationConfig,
    rng: np.random.Generator,
    workdir: str | Path,
    *,
    seed: int | None = None,
    timeout: float | None = None,
) -> Packing:
    """The AE replica's packing (module docstring): random bidisperse discs relaxed frictionless by
    LAMMPS' FIRE between fixed harmonic walls at ``0`` and ``box_side``.

    Raises
    ------
    SimulationError
        If the LAMMPS run fails or its output cannot be read.
    """
    return fire_between_walls(config, walled_random_start(config, rng), workdir, seed=seed, timeout=timeout)


def fire_between_walls(
    config: SimulationConfig,
    start: Packing,
    workdir: str | Path,
    *,
    frozen: np.ndarray | None = None,
    seed: int | None = None,
    timeout: float | None = None,
) -> Packing:
    """Remove the overlaps of ``start`` (discs of two sizes, ``diameter`` and larger) by LAMMPS'
    FIRE: frictionless harmonic repulsion ``(k/2) delta^2`` between the discs and with fixed walls
    at ``0`` and ``box_side`` (``fix wall/harmonic``, one per size), to a force norm of 1e-6.
    Discs where ``frozen`` is true do not move (``fix setforce 0``; the crystal of the TLE
    replica). Pair cutoffs use the two nominal diameters; the returned packing keeps the
    diameters of ``start``.

    Raises
    ------
    SimulationError
        If the LAMMPS run fails or its output cannot be read.
    """
    c = config
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    side = c.box_side * c.diameter
    small, large = c.diameter, c.diameter * c.size_ratio
    types = np.where(start.diameters < 0.5 * (small + large), 1, 2)
    margin = BOX_MARGIN * c.diameter
    write_atomic_data(start.positions, types, ((-margin, side + margin), (-margin, side + margin)),
                      workdir / "jam.data", what="walled preparation")
    # to a force norm of 1e-6 (overlaps ~1e-6 d, nothing against the contacts' forces that
    # follow); an unjammed packing near jamming (AE at 71.1 d) relaxes slowly: 29,000-92,000
    # iterations (docs/simulation.md)
    minimize = "minimize 0.0 1e-6 100000 1000000"
    # each wall stands a distance h behind its face with the cutoff grown by h: the same force
    # (the overlap with the face), but a disc pushed a little past the face is not an error
    h = 0.5 * c.diameter
    walls = []
    for group, radius in (("small", 0.5 * small), ("large", 0.5 * large)):
        rc = num(radius + h)
        walls.append(
            f"fix w{group} {group} wall/harmonic xlo {num(-h)} 0.5 0.0 {rc} "
            f"xhi {num(side + h)} 0.5 0.0 {rc} ylo {num(-h)} 0.5 0.0 {rc} "
            f"yhi {num(side + h)} 0.5 0.0 {rc}"
        )
    freeze = []
    if frozen is not None and np.any(frozen):
        ids = " ".join(str(k + 1) for k in np.flatnonzero(frozen))
        freeze = [f"group frozen id {ids}", "fix freeze frozen setforce 0.0 0.0 0.0"]
    cmds = [
        "# stresscorr walled preparation: frictionless FIRE between fixed walls",
        "units lj", "dimension 2", "boundary f f p", "atom_style atomic", "read_data jam.data",
        "group small type 1", "group large type 2",
        *harmonic_pair_commands(small, large),
        *walls,
        "fix_modify wsmall energy yes", "fix_modify wlarge energy yes",
        *freeze,
        "fix e2d all enforce2d", "timestep 0.02", "min_style fire",
        "thermo 10000", "thermo_style custom step pe press", "thermo_modify lost error",
        minimize,
        'print "relaxed: pe $(pe) press $(press)"',
        "write_dump all custom jammed.dump id type x y modify sort id format float %.17g",
    ]
    (workdir / INPUT_FILE).write_text("\n".join(cmds) + "\n")
    run_child(c.replace(n_mpi=1), seed, workdir, timeout)
    _check_minimisation(workdir / LOG_FILE, seed)
    try:
        frame = read_dump_frame(workdir / "jammed.dump", "ATOMS")
        t = frame.table
        missing = [name for name in ("id", "x", "y") if not t.has(name)]
        if missing:
            raise DataFormatError(t.path, frame.line, f"no column(s) {missing} in {list(t.names)}")
    except DataFormatError as exc:
        raise SimulationError(f"cannot read {workdir / 'jammed.dump'}: {exc}", seed=seed,
                              log_path=workdir / LOG_FILE, kind="bad output") from exc
    if len(t) != start.n_particles:
        raise SimulationError(f"{start.n_particles - len(t)} discs lost in the walled preparation", seed=seed,
                              log_path=workdir / LOG_FILE, kind="lost atoms")
    order = np.argsort(t.int_column("id"))
    relaxed = np.column_stack([t.column("x"), t.column("y")])[order]
    return Packing(relaxed, start.diameters.copy(), (side, side), None)


def _check_minimisation(log: Path, seed: int | None) -> None:
    """Warn when LAMMPS' FIRE stopped on its iteration limit, not on the force tolerance."""
    import warnings

    from .errors import SimulationWarning

    try:
        text = log.read_text()
    except OSError:
        return
    for line in text.splitlines():
        if line.strip().startswith("Stopping criterion ="):
            criterion = line.split("=", 1)[1].strip()
            if criterion != "force tolerance":
                warnings.warn(f"sample seed {seed}: the walled FIRE preparation stopped on '{criterion}', not on "
                              f"its force tolerance ({log}); the packing starts with overlaps left",
                              SimulationWarning, stacklevel=3)


def read_compression(path: str | Path) -> dict[str, list[float]]:
    """The compression log (:data:`COMPRESSION_FILE`) as ``{column: values}``, one value per step.

    Raises
    ------
    ValueError
        For a line that is not a row of :data:`COMPRESSION_COLUMNS`.
    """
    path = Path(path)
    out: dict[str, list[float]] = {name: [] for name in COMPRESSION_COLUMNS}
    for number, line in enumerate(path.read_text().splitlines(), 1):
        words = line.split()
        if not words or words[0] == "#":
            continue
        try:
            values = [float(w) for w in words]
        except ValueError:
            values = []
        if len(values) != len(COMPRESSION_COLUMNS):
            raise ValueError(f"{path}:{number}: not a row of {COMPRESSION_COLUMNS}: {line!r}")
        for name, value in zip(COMPRESSION_COLUMNS, values):
            out[name].append(value)
    return out
