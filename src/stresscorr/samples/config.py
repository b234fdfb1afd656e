"""Typed, validated parameters of one simulated sample.

Every number that goes into a LAMMPS run lives in :class:`SimulationConfig`. A sample is a pure
function of ``(config, seed)``: two runs with the same pair give the same particles and the same
input script.

Units are LAMMPS ``lj`` reduced units: lengths in units of the mean disc diameter ``d``
(``diameter``, default 1), mass from the areal density (default 1), so a disc of diameter ``d``
has mass ``pi d^2 / 4``. Stresses are force per length (2D).

Defaults reproduce the paper (Bai et al.): JKR normal contact with ``E = 1e5`` (triangular and
amorphous) or ``1e6`` (square), ``nu = 0.3``, surface energy 50, viscoelastic normal damping
``eta_n = 0.1``, Mindlin tangential friction 0.5, SDS rolling resistance (k = 1e3, gamma = 1e3,
mu = 0.1), initial temperature 0.001, NVE with ``dt = 0.001`` for 10,000 steps. Parameters the
paper does not state are exposed and documented here:

* ``tangential_damping`` (LAMMPS' Mindlin damping factor, 1.0),
* the quenched disorder (``polydispersity`` 1% for the crystals, ``vacancy_fraction``) and the
  damped preparation (``relax_steps`` of ``fix viscous`` with ``relax_gamma``) that freezes a
  force-balanced stress field in (see docs/simulation.md: without it a perfect lattice shows only
  thermal sound waves),
* the lattice ``spacing``, chosen below the diameter so that the adhesive JKR contacts are under
  compression (0.97 d for the triangular lattice, 0.98 d for the square lattice),
* how the final density is reached (``preparation``): all at once (``"damped"``, the default) or
  by ``quasistatic_steps`` small compressions of the box from touching neighbours, each followed
  by ``quasistatic_relax_steps`` damped steps (``"quasistatic"``; docs/simulation.md,
  "Preparation protocols").

The config names its system and its preparation; both are looked up by name in
:mod:`~stresscorr.samples.registry`, and this module imports no strategy: the strategies take the
config as their argument, so they stand above it.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import registry as _registry
from .areas import AREA_RULES, AreaRule
from .registry import SystemRules
from .space import Space, get_space

__all__ = ["NORMAL_MODELS", "SAMPLINGS", "STRESS_SOURCES", "SYSTEMS", "SimulationConfig", "preparation_choices"]

#: ``[simulation] sampling``: one final configuration per seed, or thermal (Langevin) snapshots.
SAMPLINGS = ("final", "thermal")
#: ``[simulation] stress``: LAMMPS' stress/atom virial, or the symmetric stress from the contacts.
STRESS_SOURCES = ("lammps", "contacts")
#: ``[simulation] normal_model``: adhesive JKR, or Hertz without adhesion (``hertz/material``).
NORMAL_MODELS = ("jkr", "hertz")
#: ``[simulation] jamming_protocol``: the amorphous preparations of :mod:`stresscorr.samples.jamming`.
JAMMING_PROTOCOLS = ("stepwise", "quench")
#: Values of the ``None``-defaulted fields that a system's ``defaults`` may leave out: adhesive
#: contacts and no walls, as in the periodic systems.
_FALLBACKS = {"n_z": 0, "normal_model": "jkr", "box_side": 0.0, "wall_compression": 0.0, "compression_onset_pressure": 0.0}


def preparation_choices() -> tuple[str, ...]:
    """``[simulation] preparation``: the names of the registry
    :data:`stresscorr.samples.preparations.PREPARATIONS` (live: a protocol registered later shows
    up)."""
    return tuple(_registry.PREPARATIONS)

class _SystemDefaults(Mapping):
    """Read-only view ``name -> {field: default}`` of the registered systems (live: a system
    registered later shows up)."""

    def __getitem__(self, name: str) -> dict[str, Any]:
        return dict(_registry.SYSTEMS[name].defaults)

    def __iter__(self) -> Iterator[str]:
        return iter(_registry.SYSTEMS)

    def __len__(self) -> int:
        return len(_registry.SYSTEMS)

    def __repr__(self) -> str:
        return repr(dict(self))


#: The kinds of sample and their system-dependent defaults, derived from the registry
#: :data:`stresscorr.samples.systems.SYSTEMS` (name -> :class:`~stresscorr.samples.systems.System`).
SYSTEMS: Mapping[str, dict[str, Any]] = _SystemDefaults()


def _fmt(value: Any) -> str:
    """The value as the user wrote it (an integral float shows without '.0')."""
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
        return str(int(value))
    return repr(value)


@dataclass(frozen=True)
class SimulationConfig:
    """All parameters of one simulated sample (frozen, validated on construction).

    Parameters set to ``None`` take the system's default (``defaults`` of its
    :class:`~stresscorr.samples.systems.System`); the resolved value is stored, so ``to_dict()``
    always shows what was run. The system's rules (:meth:`System.check`) validate the rest.

    Parameters
    ----------
    system : str
        A registered system (:data:`stresscorr.samples.systems.SYSTEMS`): ``"triangular"``,
        ``"square"``, ``"amorphous"``.
    n_x, n_y : int
        Lattice sites per row and number of rows (crystals). A periodic triangular lattice needs
        an even ``n_y``. Paper: 160 x 140 = 22,400 (triangular), 100 x 100 (square).
    n_z : int
        3D lattices: cubic cells along z (``n_x``, ``n_y``, ``n_z`` count cubic cells of the fcc
        lattice, 4 sites each); 0 for the 2D systems.
    n_particles : int
        Number of discs of the amorphous packing (paper's experiment: 2710 + 1355 = 4065).
    diameter : float
        Mean disc diameter ``d`` (the length unit).
    spacing : float
        Nearest-neighbour lattice distance in units of ``d``; < 1 compresses the lattice.
    polydispersity : float
        Relative standard deviation of the disc diameters on fixed lattice sites (Gaussian,
        clipped at 3 sigma). 0 gives a perfect lattice.
    vacancy_fraction : float
        Fraction of lattice sites left empty, chosen at random, in ``[0, 0.5)``.
    size_ratio, small_fraction : float
        Amorphous packing: large/small diameter ratio (1.4) and number fraction of small discs
        (2/3, i.e. 2:1 small:large).
    jamming_pressure : float
        Amorphous preparation: the frictionless packing counts as jammed when its harmonic
        pressure exceeds this (in units of the harmonic stiffness).
    extra_compression : float
        Amorphous preparation: relative compression in length beyond jamming. The paper's
        (experimental, non-adhesive) packing was compressed 1.7%; with the adhesive JKR contacts
        that leaves the packing under net tension (P = -49 measured), so the default is 3.5%
        (P = +100, like the compressed lattices).
    jamming_step_tolerance : float
        Amorphous preparation (LAMMPS): FIRE's force tolerance (2-norm of the force vector) of the
        compression steps before the last minimisation; the last one, after ``extra_compression``,
        always goes to 1e-10. The default, 1e-10, is the original protocol (bit-identical
        samples); a step only has to tell whether the pressure exceeds ``jamming_pressure``, for
        which a residual force per particle far below ``jamming_pressure d`` is enough
        (docs/simulation.md, "The jamming preparation's cost"): 1e-6 is five orders below it.
    jamming_engine : {"lammps", "numpy"}
        Amorphous preparation by LAMMPS' FIRE (fast, default) or by the numpy reference FIRE.
    jamming_protocol : {"stepwise", "quench"}
        Amorphous preparation (LAMMPS): ``"stepwise"`` (default, the original protocol):
        quasi-static compression from area fraction 0.80 in steps halved on overshoot until the
        pressure lies in ``[jamming_pressure, 2 jamming_pressure]``; ``"quench"``: the random
        start quenched at once well above jamming, ``phi_J`` from the zero of ``P(phi)`` on two
        decompressed packings (``stresscorr.samples.jamming``), about 14x faster; a quench
        jams 0.0016 denser (phi_J 0.844 against 0.842 for the discs): another preparation.
    density : float
        Areal mass density of the discs.
    young_modulus, poisson_ratio, surface_energy : float
        JKR normal contact ``E``, ``nu`` and surface energy ``gamma``.
    normal_damping : float
        Viscoelastic damping prefactor ``eta_n0`` (``eta_n = eta_n0 a m_eff``).
    tangential_damping : float
        Mindlin tangential damping factor (not given in the paper).
    friction : float
        Mindlin (Coulomb) friction coefficient.
    rolling_stiffness, rolling_damping, rolling_friction : float
        SDS rolling resistance ``k_roll``, ``gamma_roll``, ``mu_roll``.
    normal_model : {"jkr", "hertz"}
        Normal contact of ``pair_style granular`` (and of the walls): ``"jkr"`` (adhesive, with
        ``surface_energy``; the periodic systems) or ``"hertz"`` (``hertz/material``: the same
        ``E``, ``nu`` and damping without adhesion; the walled replicas of the photoelastic
        experiments, whose discs are not adhesive). The system sets the default.
    box_side : float
        Walled systems: side of the square box between the walls at the start, in units of
        ``diameter`` (0 for the periodic systems, whose box follows from the packing).
    wall_compression : float
        Walled systems: final isotropic compression by the walls, relative to ``box_side``
        (each wall moves in by ``box_side * wall_compression / 2``).
    compression_steps : int
        Walled systems: the compression is this many equal steps of wall displacement.
    compression_ramp_steps : int
        Timesteps over which the walls move (at constant speed) in one compression step.
    compression_relax_steps : int
        Most timesteps of damped relaxation (``fix viscous relax_gamma``) after a compression
        step; it ends earlier, at the first of its checkpoints (every ``converge_every``/5 steps)
        where the kinetic energy per particle is below ``relax_kinetic_tolerance`` and the
        largest two-step-averaged force below ``compression_force_tolerance |P| d``.
    compression_onset_pressure : float
        Walled systems: when > 0, the compression starts with a closing phase: a relaxation with
        the walls at rest, then steps of one compression step each, every one relaxed like a
        compression step, until the relaxed packing's mean normal wall pressure exceeds this (or
        the walls have moved 10% of the side in). That is the packing's zero of compression, and
        ``wall_compression`` is relative to the side there. 0: the compression starts at
        ``box_side``.
    compression_force_tolerance : float
        The force tolerance of the relaxation after each compression (and closing) step, in
        units of ``|P| d`` (looser than ``relax_force_tolerance``, which the final state meets).
    compression_snapshot_every : int
        Walled systems: also write the atoms and contacts (``compress.<k>.dump``,
        ``compress_contacts.<k>.dump``) after every k-th compression step (0: only the final state).
    temperature : float
        Initial temperature of the NVE run (velocities drawn from the seed).
    timestep : float
    n_steps : int
        NVE steps after the preparation.
    relax_steps : int
        Damped preparation steps with ``fix viscous`` before the NVE run (0 = none).
    relax_gamma : float
        Viscous damping coefficient of the preparation (force ``-gamma v``).
    average_steps : int
        Time-average the per-particle stress over the last ``average_steps`` steps (0 = the
        final instantaneous stress). With ``stop_when_converged`` any value > 0 averages over the
        whole NVE stage, whose length the convergence rule sets.
    average_every : int
        Sampling interval of the time average (must divide ``average_steps``).
    area_method : {"lattice", "voronoi"}
        Per-particle area rule (:data:`~stresscorr.samples.areas.AREA_RULES`): lattice cell
        area, or Voronoi cell area (LAMMPS VORONOI package); the system says which it allows.
    contacts : bool
        Also record the contact list (pairs, branch vectors, forces).
    neighbor_skin : float
        Neighbour-list skin in units of ``d``.
    thermo_every : int
        Thermo output interval (steps).
    max_kinetic_energy : float
        Kinetic energy per particle above which the run is stopped as unstable.
    n_mpi : int
        MPI ranks for one sample (``mpiexec`` from the mpich wheel); 1 runs without mpiexec.
    stop_when_converged : bool
        Convergence-controlled stages (docs/simulation.md, "Stopping when converged"): the
        damped relaxation stops at the first checkpoint where the kinetic energy per particle,
        the largest unbalanced force and the relative rms stress change since the previous
        checkpoint are all below their tolerances; the NVE stage stops when the running time
        average of the stress has converged in the same sense. ``relax_steps`` and ``n_steps``
        are then maxima. False (default) is the fixed protocol, bit-identical to earlier versions.
    converge_every : int
        Steps between two checkpoints (both stages). A multiple of ``average_every`` and even:
        the granular contact model carries a period-2 force oscillation (docs/simulation.md)
        that checkpoints an odd number of steps apart would see as a change.
    relax_kinetic_tolerance : float
        Relaxation: kinetic energy (translational) per particle below which it may stop.
    relax_force_tolerance : float
        Relaxation: largest unbalanced force (two-step average, see docs) in units of the
        force scale ``|P| d`` (``P`` the virial pressure, ``d`` the diameter).
    relax_stress_tolerance : float
        Relaxation: relative rms change of the per-particle stress between two checkpoints,
        ``rms(S - S_prev) / rms(S - mean S)``.
    average_tolerance : float
        NVE stage (``average_steps > 0``): the same relative rms change, of the running time
        average of the stress between two checkpoints. The average covers the whole NVE stage,
        which stops no earlier than ``2 converge_every`` steps: with ``stop_when_converged`` the
        rule sets the length of the average and ``average_steps > 0`` only turns it on.
    sampling : {"final", "thermal"}
        ``"final"`` (default): one configuration per seed, at the end of the NVE run (the
        protocol above, bit-identical to earlier versions). ``"thermal"``: the Boltzmann ensemble
        (docs/simulation.md, "Thermal sampling"): after the damped relaxation, ``fix langevin``
        at ``temperature`` on translations and rotations (``omega yes``), ``equilibration_steps``
        steps, then ``n_snapshots`` snapshots ``snapshot_every`` steps apart in one run; the
        sample of a seed is then these frames (``n_steps`` and ``velocity create`` are unused,
        ``average_steps`` must be 0: the thermal prediction is for the instantaneous stress).
    stress : {"lammps", "contacts"}
        ``"lammps"`` (default): LAMMPS' ``stress/atom`` virial, whose xy entry is the
        unsymmetrised ``sum r_x f_y`` (tangential forces add an antisymmetric part);
        ``"contacts"``: the symmetric stress rebuilt from the contact list
        (:func:`stresscorr.stress.stress_from_contacts`; needs ``contacts``, ``average_steps = 0``).
    thermostat_damp : float
        Langevin damping time (LAMMPS ``damp``, time units) of the thermal sampling.
    equilibration_steps : int
        Thermostatted steps before the first snapshot.
    n_snapshots : int
        Snapshots per seed (thermal sampling).
    snapshot_every : int
        Steps between two snapshots; check the measured decorrelation (sample metadata
        ``decorrelation``, a warning above :data:`stresscorr.samples.thermal.DECORRELATION_THRESHOLD`).
    preparation : {"damped", "quasistatic"}
        How the final density is reached (:data:`stresscorr.samples.preparations.PREPARATIONS`;
        docs/simulation.md, "Preparation protocols"). ``"damped"`` (default): the packing starts
        at the final density and relaxes (the protocol above, bit-identical to earlier versions).
        ``"quasistatic"`` (lattices only): the packing starts expanded affinely (box and
        positions times ``quasistatic_start / spacing``; by default nearest neighbours just
        touch), and ``change_box ... remap`` compresses it to the final box in
        ``quasistatic_steps`` equal strain increments, each followed by
        ``quasistatic_relax_steps`` steps of ``fix viscous relax_gamma``; then the damped
        relaxation and the NVE stage as with ``"damped"``.
    quasistatic_steps : int
        Compression steps of the quasistatic preparation (>= 1).
    quasistatic_relax_steps : int
        Damped steps after each compression step (>= 1).
    quasistatic_start : float
        Nearest-neighbour distance of the expanded lattice the quasistatic preparation starts
        from, in units of ``d``: 1 (default) is touching neighbours; between ``spacing`` and 1 it
        starts partly compressed (all contacts closed when the disorder is small enough).
    """

    system: str = "triangular"
    n_x: int | None = None
    n_y: int | None = None
    n_z: int | None = None
    n_particles: int = 4065
    diameter: float = 1.0
    spacing: float | None = None
    polydispersity: float | None = None
    vacancy_fraction: float = 0.0
    size_ratio: float = 1.4
    small_fraction: float = 2.0 / 3.0
    jamming_pressure: float = 1e-4
    extra_compression: float = 0.035
    jamming_step_tolerance: float = 1e-10
    jamming_engine: str = "lammps"
    jamming_protocol: str = "stepwise"
    density: float = 1.0
    young_modulus: float | None = None
    poisson_ratio: float = 0.3
    surface_energy: float = 50.0
    normal_damping: float = 0.1
    tangential_damping: float = 1.0
    friction: float = 0.5
    rolling_stiffness: float = 1e3
    rolling_damping: float = 1e3
    rolling_friction: float = 0.1
    normal_model: str | None = None
    box_side: float | None = None
    wall_compression: float | None = None
    compression_steps: int = 10
    compression_ramp_steps: int = 200
    compression_relax_steps: int = 1500
    compression_force_tolerance: float = 1e-2
    compression_snapshot_every: int = 0
    compression_onset_pressure: float | None = None
    temperature: float = 0.001
    timestep: float = 0.001
    n_steps: int = 10000
    relax_steps: int = 10000
    relax_gamma: float = 10.0
    average_steps: int = 0
    average_every: int = 10
    area_method: str | None = None
    contacts: bool = True
    neighbor_skin: float = 0.1
    thermo_every: int = 1000
    max_kinetic_energy: float = 1.0
    n_mpi: int = 1
    stop_when_converged: bool = False
    converge_every: int = 500
    relax_kinetic_tolerance: float = 1e-6
    relax_force_tolerance: float = 3e-3
    relax_stress_tolerance: float = 2e-3
    average_tolerance: float = 1e-3
    sampling: str = "final"
    stress: str = "lammps"
    thermostat_damp: float = 0.05
    equilibration_steps: int = 6000
    n_snapshots: int = 40
    snapshot_every: int = 300
    preparation: str = "damped"
    quasistatic_steps: int = 20
    quasistatic_relax_steps: int = 500
    quasistatic_start: float = 1.0

    def __post_init__(self) -> None:
        if not isinstance(self.system, str) or self.system not in _registry.SYSTEMS:
            raise ValueError(f"system must be one of {sorted(_registry.SYSTEMS)} (got {_fmt(self.system)})")
        for key, default in self.system_strategy.defaults.items():
            if getattr(self, key) is None:
                object.__setattr__(self, key, default)
        for key, fallback in _FALLBACKS.items():  # what a system that does not say gets
            if getattr(self, key) is None:
                object.__setattr__(self, key, fallback)
        fields = {f.name: f for f in dataclasses.fields(self)}
        for name, f in fields.items():
            value = getattr(self, name)
            kind = f.type if isinstance(f.type, str) else f.type.__name__
            if kind.startswith("int"):
                if isinstance(value, np.integer):
                    value = int(value)
                    object.__setattr__(self, name, value)
                if isinstance(value, bool) or not isinstance(value, int):
                    if isinstance(value, float) and value.is_integer() and abs(value) <= 2**53:
                        object.__setattr__(self, name, int(value))
                    else:
                        raise TypeError(f"{name} must be an integer (got {_fmt(value)})")
            elif kind.startswith("float"):
                if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
                    raise TypeError(f"{name} must be a number (got {_fmt(value)})")
                value = float(value)
                if not math.isfinite(value):
                    raise ValueError(f"{name} must be finite (got {_fmt(value)})")
                object.__setattr__(self, name, float(value))
            elif kind == "bool":
                if not isinstance(value, (bool, np.bool_)):
                    raise TypeError(f"{name} must be true or false (got {_fmt(value)})")
                object.__setattr__(self, name, bool(value))
        self._check_ranges()

    def _check_ranges(self) -> None:
        def need(ok: bool, key: str, rule: str) -> None:
            if not ok:
                raise ValueError(f"{key} must be {rule} (got {_fmt(getattr(self, key))})")

        for key in ("diameter", "density", "young_modulus", "temperature", "timestep",
                    "size_ratio", "max_kinetic_energy", "thermo_every", "average_every",
                    "n_mpi", "n_steps"):
            need(getattr(self, key) > 0, key, "> 0")
        for key in ("surface_energy", "normal_damping", "tangential_damping", "friction",
                    "rolling_stiffness", "rolling_damping", "rolling_friction", "relax_steps",
                    "relax_gamma", "average_steps", "extra_compression", "neighbor_skin",
                    "polydispersity", "jamming_pressure"):
            need(getattr(self, key) >= 0, key, ">= 0")
        need(self.jamming_step_tolerance > 0, "jamming_step_tolerance", "> 0")
        need(-1.0 < self.poisson_ratio < 0.5, "poisson_ratio", "in (-1, 0.5)")
        need(self.polydispersity < 0.3, "polydispersity", "< 0.3 (a relative standard deviation)")
        need(0 <= self.vacancy_fraction < 0.5, "vacancy_fraction", "in [0, 0.5)")
        need(0 < self.small_fraction < 1, "small_fraction", "in (0, 1)")
        need(self.size_ratio >= 1, "size_ratio", ">= 1 (large / small diameter)")
        need(self.extra_compression < 0.2, "extra_compression", "< 0.2")
        need(self.average_steps <= self.n_steps, "average_steps", f"<= n_steps = {self.n_steps}")
        need(self.average_steps % self.average_every == 0, "average_steps",
             f"a multiple of average_every = {self.average_every}")
        need(self.converge_every > 0 and self.converge_every % 2 == 0, "converge_every", "even and > 0")
        for key in ("relax_kinetic_tolerance", "relax_force_tolerance", "relax_stress_tolerance",
                    "average_tolerance"):
            need(getattr(self, key) >= 0, key, ">= 0")
        if self.stop_when_converged and self.average_steps > 0:
            need(self.converge_every % self.average_every == 0, "converge_every",
                 f"a multiple of average_every = {self.average_every} with stop_when_converged")
            need(self.n_steps % self.converge_every == 0, "n_steps",
                 f"a multiple of converge_every = {self.converge_every} with stop_when_converged")
        need(self.area_method in AREA_RULES, "area_method", f"one of {list(AREA_RULES)}")
        need(self.jamming_engine in ("lammps", "numpy"), "jamming_engine", "one of ['lammps', 'numpy']")
        need(self.jamming_protocol in JAMMING_PROTOCOLS, "jamming_protocol", f"one of {list(JAMMING_PROTOCOLS)}")
        need(self.jamming_protocol == "stepwise" or self.jamming_engine == "lammps", "jamming_protocol",
             "'stepwise' with jamming_engine = 'numpy' (the quench is a LAMMPS script)")
        need(self.sampling in SAMPLINGS, "sampling", f"one of {list(SAMPLINGS)}")
        need(self.stress in STRESS_SOURCES, "stress", f"one of {list(STRESS_SOURCES)}")
        need(self.thermostat_damp > 0, "thermostat_damp", "> 0")
        need(self.equilibration_steps >= 0, "equilibration_steps", ">= 0")
        need(self.n_snapshots >= 1, "n_snapshots", ">= 1")
        need(self.snapshot_every >= 1, "snapshot_every", ">= 1")
        need(self.normal_model in NORMAL_MODELS, "normal_model", f"one of {list(NORMAL_MODELS)}")
        for key in ("box_side", "wall_compression", "compression_snapshot_every", "compression_onset_pressure",
                    "compression_force_tolerance"):
            need(getattr(self, key) >= 0, key, ">= 0")
        need(self.wall_compression < 0.2, "wall_compression", "< 0.2 (a relative compression of the box side)")
        for key in ("compression_steps", "compression_ramp_steps", "compression_relax_steps"):
            need(getattr(self, key) >= 1, key, ">= 1")
        preparations = preparation_choices()
        need(isinstance(self.preparation, str) and self.preparation in preparations, "preparation",
             f"one of {list(preparations)}")
        need(self.quasistatic_steps >= 1, "quasistatic_steps", ">= 1")
        need(self.quasistatic_relax_steps >= 1, "quasistatic_relax_steps", ">= 1")
        need(0 < self.quasistatic_start <= 1.5, "quasistatic_start", "in (0, 1.5] (units of the diameter)")
        if self.stress == "contacts":
            need(self.contacts, "contacts", "true with stress = 'contacts' (the stress is rebuilt from them)")
            need(self.average_steps == 0, "average_steps",
                 "0 with stress = 'contacts' (the contact list is one instant)")
        if self.sampling == "thermal":
            need(self.equilibration_steps % self.snapshot_every == 0, "equilibration_steps",
                 f"a multiple of snapshot_every = {self.snapshot_every} (the first snapshot is a dump step)")
            need(self.average_steps == 0, "average_steps",
                 "0 with sampling = 'thermal' (the snapshots are instantaneous stresses)")
        system = self.system_strategy
        if system.dim == 2:
            need(self.n_z == 0, "n_z", f"0 for the 2D {system.name} system")
        system.check(self, need)
        need(self.area_method in system.area_methods, "area_method",
             f"one of {list(system.area_methods)} for the {system.name} system")
        _registry.PREPARATIONS[self.preparation].check(self, need)

    # ------------------------------------------------------------------ dict round trip
    @classmethod
    def allowed_keys(cls) -> tuple[str, ...]:
        """The keys :meth:`from_dict` accepts, in declaration order."""
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> "SimulationConfig":
        """Build a config from a mapping (e.g. the ``[simulation]`` table of a TOML file).

        Raises
        ------
        TypeError
            If ``d`` is not a mapping.
        ValueError
            For an unknown key (named, with the allowed keys listed) or a bad value.
        """
        if not isinstance(d, Mapping):
            raise TypeError(f"simulation config must be a mapping (got {type(d).__name__})")
        allowed = cls.allowed_keys()
        unknown = [k for k in d if k not in allowed]
        if unknown:
            raise ValueError(
                f"unknown simulation key(s) {', '.join(map(repr, unknown))}; "
                f"allowed keys: {', '.join(allowed)}"
            )
        return cls(**dict(d))

    def to_dict(self) -> dict[str, Any]:
        """All parameters (resolved defaults included) as plain Python values."""
        return dataclasses.asdict(self)

    def replace(self, **changes: Any) -> "SimulationConfig":
        """A copy with some parameters changed (system defaults re-resolved if system changes)."""
        d = self.to_dict()
        if "system" in changes and changes["system"] != self.system:
            new = _registry.SYSTEMS.get(changes["system"]) if isinstance(changes["system"], str) else None
            for key in {**self.system_strategy.defaults, **(new.defaults if new else {})}:
                d[key] = None
        unknown = [k for k in changes if k not in d]
        if unknown:
            raise ValueError(f"unknown simulation key(s) {', '.join(map(repr, unknown))}")
        d.update(changes)
        return type(self)(**d)

    @property
    def system_strategy(self) -> SystemRules:
        """The registered :class:`~stresscorr.samples.systems.System` of ``system``."""
        return _registry.SYSTEMS[self.system]

    @property
    def space(self) -> Space:
        """The :class:`~stresscorr.samples.space.Space` of the system's dimension (LAMMPS' 2D/3D text)."""
        return get_space(self.system_strategy.dim)

    @property
    def area_rule(self) -> AreaRule:
        """The :class:`~stresscorr.samples.areas.AreaRule` of ``area_method``."""
        return AREA_RULES[self.area_method]

    @property
    def is_lattice(self) -> bool:
        """True for the crystals on fixed lattice sites (triangular, square)."""
        return self.system_strategy.is_lattice
