"""The simulated systems as strategies: one class per kind of sample, registered by name.

A :class:`System` holds everything about a sample that depends on *what* is simulated; the rest of
the package (:class:`~stresscorr.samples.config.SimulationConfig`, the packing, the LAMMPS input,
the driver) asks the system of its config and never tests the system's name:

==========================  ======================================================================
``defaults``                values of the config fields left at ``None`` (lattice size, spacing,
                            Young's modulus, polydispersity, area rule)
:meth:`System.check`        the system's own validity rules for a config
:meth:`System.build_packing`  the initial packing drawn from the sample's generator (numpy only)
:meth:`System.prepare_packing`  what a sample starts from (may run a LAMMPS preparation first)
:meth:`System.max_particles`  an upper bound of the particle count (the ``fix halt`` limit)
``boundary``, ``periodic``  LAMMPS' ``boundary`` and the sample's ``periodic`` flag
:meth:`System.commands`     LAMMPS commands of the system after the contact model (walls...)
``area_methods``            the per-particle area rules (:data:`AREA_RULES`) it allows
``stopping_rules``          with ``stop_when_converged``: the names of the rules that end the
                            relaxation and the sampling (NVE) stage, looked up in
                            :data:`~stresscorr.samples.lammps_input.RELAX_RULES` and
                            :data:`~stresscorr.samples.lammps_input.SAMPLING_RULES` (the hook for
                            walled and thermal protocols, docs/simulation.md)
==========================  ======================================================================

The per-particle area that turns LAMMPS' stress x area into a stress is an
:class:`~stresscorr.samples.areas.AreaRule` (:mod:`.areas`; re-exported here).

:data:`SYSTEMS` (name -> system, :mod:`.registry`) is the one registry: the config's choices,
defaults and error messages come from it. A new system is one subclass decorated with
:func:`register_system`, plus a preset in ``stresscorr/presets/``.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType
from typing import Any, ClassVar, TypeVar

import numpy as np

from . import walled as _walled
from .areas import AREA_RULES, AreaRule, LatticeArea, VoronoiArea
from .config import SimulationConfig
from .jamming import jam_with_lammps
from .lammps_text import contact_model
from .lattices import Packing, apply_disorder, fcc_lattice, square_lattice, triangular_lattice
from .packings import amorphous_packing
from .registry import SYSTEMS, Need

__all__ = [
    "AREA_RULES",
    "SYSTEMS",
    "Amorphous3DSystem",
    "AmorphousSystem",
    "AreaRule",
    "FccSystem",
    "LatticeArea",
    "LatticeSystem",
    "SquareSystem",
    "System",
    "TriangularSystem",
    "VoronoiArea",
    "WalledAmorphousSystem",
    "WalledSystem",
    "WalledTriangularSystem",
    "get_system",
    "register_system",
]


class System:
    """A kind of simulated sample (see the module docstring for what it decides).

    Subclasses set the class attributes and override the methods that differ; instances hold no
    state (the registry keeps one of each).
    """

    #: The ``system`` value of a config.
    name: ClassVar[str]
    #: One line for listings and error messages.
    description: ClassVar[str] = ""
    #: Values of the config fields whose declared default is ``None``.
    defaults: ClassVar[Mapping[str, Any]] = {}
    #: The area rules (:data:`AREA_RULES` names) this system allows.
    area_methods: ClassVar[tuple[str, ...]] = tuple(AREA_RULES)
    #: The dimension (2: discs in a plane; 3: spheres), which selects the config's
    #: :class:`~stresscorr.samples.space.Space`.
    dim: ClassVar[int] = 2
    #: LAMMPS ``boundary`` of the sample (x y z).
    boundary: ClassVar[str] = "p p p"
    #: Whether the sample's box is periodic (every axis of ``boundary`` in the plane is ``p``).
    periodic: ClassVar[bool] = True
    #: True for crystals on fixed lattice sites (``n_x``, ``n_y``, ``spacing`` apply).
    is_lattice: ClassVar[bool] = False
    #: Whether the NVE stage starts with ``velocity create`` at ``temperature`` (the periodic
    #: samples' protocol); a walled replica of a static experiment holds still instead.
    nve_kick: ClassVar[bool] = True
    #: ``(relaxation rule, sampling rule)`` of ``stop_when_converged``: keys of
    #: ``lammps_input.RELAX_RULES`` and ``lammps_input.SAMPLING_RULES``. Quenched samples converge
    #: a damped relaxation and a running time average; a thermal protocol needs decorrelated
    #: snapshots instead (docs/simulation.md, "Other protocols").
    stopping_rules: ClassVar[tuple[str, str]] = ("damped", "frozen-average")

    def check(self, config: SimulationConfig, need: Need) -> None:
        """Raise ``ValueError`` (through ``need``) for values this system cannot run."""

    def max_particles(self, config: SimulationConfig) -> int:
        """The number of particles, or an upper bound of it."""
        raise NotImplementedError

    def build_packing(self, config: SimulationConfig, rng: np.random.Generator) -> Packing:
        """The initial packing of a sample, drawn from ``rng`` (numpy only, no LAMMPS)."""
        raise NotImplementedError

    def prepare_packing(
        self, config: SimulationConfig, rng: np.random.Generator, workdir: Path, *, seed: int | None = None
    ) -> Packing:
        """The packing a sample starts from; ``workdir`` is the sample's folder. Default:
        :meth:`build_packing`."""
        return self.build_packing(config, rng)

    def commands(self, config: SimulationConfig) -> list[str]:
        """System-specific LAMMPS commands after the contact model and the integrator."""
        return []

    def loading_commands(self, config: SimulationConfig) -> list[str]:
        """LAMMPS commands that load the packing before its relaxation (a walled system's
        quasi-static compression); none by default."""
        return []

    def data_bounds(self, config: SimulationConfig, packing: Packing) -> tuple[tuple[float, float], tuple[float, float]]:
        """``((xlo, xhi), (ylo, yhi)[, (zlo, zhi)])`` of the LAMMPS box of the data file: the packing's box."""
        return tuple((0.0, float(v)) for v in packing.box)

    def sample_frame(self, config: SimulationConfig, bounds: np.ndarray,
                     record: dict | None = None) -> tuple[np.ndarray, tuple[float, float], dict | None]:
        """``(lower corner, box, domain description)`` of a finished sample whose LAMMPS box is
        ``bounds`` (``[[xlo, xhi], [ylo, yhi]]``; ``record``: a walled run's compression log):
        positions are given relative to the corner; periodic systems: the LAMMPS box and no domain."""
        lo = bounds[:, 0]
        box = bounds[:, 1] - lo
        return lo, tuple(float(v) for v in box), None

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


class LatticeSystem(System):
    """Discs on the fixed sites of a periodic crystal, with quenched disorder
    (:func:`~stresscorr.samples.lattices.apply_disorder`: polydispersity, vacancies)."""

    is_lattice = True

    def perfect_lattice(self, n_x: int, n_y: int, spacing: float, diameter: float) -> Packing:
        """The perfect lattice of ``n_x * n_y`` sites (nearest-neighbour distance ``spacing``)."""
        raise NotImplementedError

    def check_shape(self, config: SimulationConfig, need: Need) -> None:
        """Extra conditions on ``n_x``, ``n_y`` of this lattice."""

    def check(self, config: SimulationConfig, need: Need) -> None:
        need(config.n_x >= 2, "n_x", ">= 2")
        need(config.n_y >= 2, "n_y", ">= 2")
        self.check_shape(config, need)
        need(0.5 < config.spacing <= 1.5, "spacing", "in (0.5, 1.5] (units of the diameter)")
        if config.area_method == "lattice" and config.vacancy_fraction > 0:
            raise ValueError(
                "area_method 'lattice' cannot be used with vacancies "
                f"(vacancy_fraction = {config.vacancy_fraction!r}); use 'voronoi'"
            )

    def max_particles(self, config: SimulationConfig) -> int:
        return config.n_x * config.n_y  # the sites: an upper bound with vacancies

    def build_packing(self, config: SimulationConfig, rng: np.random.Generator) -> Packing:
        perfect = self.perfect_lattice(config.n_x, config.n_y, config.spacing * config.diameter, config.diameter)
        return apply_disorder(
            perfect, rng, polydispersity=config.polydispersity, vacancy_fraction=config.vacancy_fraction
        )


_SystemT = TypeVar("_SystemT", bound=type[System])


def register_system(cls: _SystemT) -> _SystemT:
    """Class decorator: register one instance of ``cls`` under ``cls.name`` in :data:`SYSTEMS`.

    Raises
    ------
    TypeError
        If ``cls`` is not a :class:`System` subclass.
    ValueError
        If the name is taken, or the area rules are unknown or the default one not allowed.
    """
    if not (isinstance(cls, type) and issubclass(cls, System)):
        raise TypeError(f"a system must be a subclass of System (got {cls!r})")
    name = getattr(cls, "name", None)
    if not isinstance(name, str) or not name:
        raise ValueError(f"{cls.__name__}.name must be a non-empty string (got {name!r})")
    if name in SYSTEMS:
        raise ValueError(f"system {name!r} is already registered ({type(SYSTEMS[name]).__name__})")
    unknown = [m for m in cls.area_methods if m not in AREA_RULES]
    if unknown or not cls.area_methods:
        raise ValueError(f"{cls.__name__}.area_methods must be some of {list(AREA_RULES)} (got {list(cls.area_methods)})")
    default_area = cls.defaults.get("area_method", cls.area_methods[0])
    if default_area not in cls.area_methods:
        raise ValueError(f"{cls.__name__}: default area_method {default_area!r} is not in {list(cls.area_methods)}")
    SYSTEMS[name] = cls()
    return cls


def get_system(name: str) -> System:
    """The registered system called ``name``.

    Raises
    ------
    ValueError
        For an unknown name, listing the registered ones.
    """
    try:
        return SYSTEMS[name]
    except (KeyError, TypeError):
        raise ValueError(f"system must be one of {sorted(SYSTEMS)} (got {name!r})") from None


@register_system
class TriangularSystem(LatticeSystem):
    """Periodic triangular crystal (6 neighbours), compressed: spacing 0.97 d, E = 1e5."""

    name = "triangular"
    description = "periodic triangular lattice with quenched size disorder"
    defaults = MappingProxyType({
        "n_x": 160, "n_y": 140, "spacing": 0.97, "young_modulus": 1e5,
        "polydispersity": 0.01, "area_method": "lattice",
    })

    def perfect_lattice(self, n_x: int, n_y: int, spacing: float, diameter: float) -> Packing:
        return triangular_lattice(n_x, n_y, spacing, diameter)

    def check_shape(self, config: SimulationConfig, need: Need) -> None:
        need(config.n_y % 2 == 0, "n_y", "even for a periodic triangular lattice")


@register_system
class SquareSystem(LatticeSystem):
    """Periodic square crystal (4 neighbours; stands by friction and rolling resistance):
    spacing 0.98 d, E = 1e6."""

    name = "square"
    description = "periodic square lattice with quenched size disorder"
    defaults = MappingProxyType({
        "n_x": 100, "n_y": 100, "spacing": 0.98, "young_modulus": 1e6,
        "polydispersity": 0.01, "area_method": "lattice",
    })

    def perfect_lattice(self, n_x: int, n_y: int, spacing: float, diameter: float) -> Packing:
        return square_lattice(n_x, n_y, spacing, diameter)


@register_system
class FccSystem(LatticeSystem):
    """Periodic face-centred cubic crystal of spheres (12 neighbours) in 3D: ``n_x n_y n_z`` cubic
    cells of 4 sites, spacing 0.97 d, E = 1e5, the 2D systems' contact model
    (:mod:`stresscorr.samples.space`: ``nve/sphere``, the six stress/atom components)."""

    name = "fcc"
    description = "periodic fcc lattice of spheres (3D) with quenched size disorder"
    dim = 3
    defaults = MappingProxyType({
        "n_x": 10, "n_y": 10, "n_z": 10, "spacing": 0.97, "young_modulus": 1e5,
        "polydispersity": 0.01, "area_method": "lattice",
    })
    area_methods = ("lattice",)

    def perfect_lattice(self, n_x: int, n_y: int, spacing: float, diameter: float, n_z: int = 1) -> Packing:
        return fcc_lattice(n_x, n_y, n_z, spacing, diameter)

    def check_shape(self, config: SimulationConfig, need: Need) -> None:
        need(config.n_z >= 2, "n_z", ">= 2 (cubic cells along z)")
        need(not config.contacts, "contacts",
             "false for a 3D system (the stress is LAMMPS' stress/atom; contact dumps are read in 2D only)")
        need(config.stress == "lammps", "stress", "'lammps' for a 3D system")

    def max_particles(self, config: SimulationConfig) -> int:
        return 4 * config.n_x * config.n_y * config.n_z

    def build_packing(self, config: SimulationConfig, rng: np.random.Generator) -> Packing:
        perfect = fcc_lattice(config.n_x, config.n_y, config.n_z, config.spacing * config.diameter, config.diameter)
        return apply_disorder(
            perfect, rng, polydispersity=config.polydispersity, vacancy_fraction=config.vacancy_fraction
        )


@register_system
class AmorphousSystem(System):
    """Jammed bidisperse packing (:mod:`~stresscorr.samples.packings`), prepared frictionless by
    LAMMPS' FIRE (:mod:`~stresscorr.samples.jamming`, ``jamming_engine="lammps"``) or by numpy."""

    name = "amorphous"
    description = "jammed bidisperse amorphous packing (Voronoi areas)"
    defaults = MappingProxyType({
        "n_x": 0, "n_y": 0, "spacing": 0.0, "young_modulus": 1e5,
        "polydispersity": 0.0, "area_method": "voronoi",
    })
    area_methods = ("voronoi",)

    def check(self, config: SimulationConfig, need: Need) -> None:
        need(config.n_particles >= 4, "n_particles", ">= 4")
        need(config.area_method == "voronoi", "area_method", "'voronoi' for an amorphous packing")

    def max_particles(self, config: SimulationConfig) -> int:
        return config.n_particles

    def build_packing(self, config: SimulationConfig, rng: np.random.Generator) -> Packing:
        return amorphous_packing(
            config.n_particles,
            rng,
            diameter=config.diameter,
            size_ratio=config.size_ratio,
            small_fraction=config.small_fraction,
            jamming_pressure=config.jamming_pressure,
            extra_compression=config.extra_compression,
        )

    def prepare_packing(
        self, config: SimulationConfig, rng: np.random.Generator, workdir: Path, *, seed: int | None = None
    ) -> Packing:
        if config.jamming_engine == "lammps":
            return jam_with_lammps(config, rng, Path(workdir) / "jamming", seed=seed)
        return self.build_packing(config, rng)


@register_system
class Amorphous3DSystem(AmorphousSystem):
    """Jammed bidisperse packing of spheres in 3D (the 2D protocol on the volume fraction: LAMMPS'
    FIRE from a random start at 0.55, compressed to jamming, then ``extra_compression`` in length);
    radical Voronoi volumes."""

    name = "amorphous-3d"
    description = "jammed bidisperse amorphous packing of spheres (3D, Voronoi volumes)"
    dim = 3

    def check(self, config: SimulationConfig, need: Need) -> None:
        super().check(config, need)
        need(config.jamming_engine == "lammps", "jamming_engine", "'lammps' for a 3D packing (the numpy FIRE is 2D)")
        need(not config.contacts, "contacts",
             "false for a 3D system (the stress is LAMMPS' stress/atom; contact dumps are read in 2D only)")
        need(config.stress == "lammps", "stress", "'lammps' for a 3D system")


class WalledSystem(System):
    """Discs in a square box between four frictional walls that compress it quasi-statically
    (:mod:`~stresscorr.samples.walled`): the replicas of the paper's photoelastic experiments.
    Non-periodic; non-adhesive Hertz contacts by default; Voronoi areas; no thermal kick."""

    boundary = "f f p"
    periodic = False
    nve_kick = False
    area_methods = ("voronoi",)

    def check(self, config: SimulationConfig, need: Need) -> None:
        need(config.box_side > 0, "box_side", f"> 0 for the walled system {self.name!r}")
        need(config.area_method == "voronoi", "area_method", "'voronoi' for a walled system")
        need(config.n_mpi == 1, "n_mpi", "1 for a walled system (one wall fix per plane region)")
        need(config.wall_compression > 0 or config.compression_onset_pressure == 0, "wall_compression",
             "> 0 with compression_onset_pressure > 0 (the closing phase moves the walls by compression steps)")
        need(config.sampling == "final", "sampling",
             "'final' for a walled system (the thermal sampling has no wall compression)")

    def commands(self, config: SimulationConfig) -> list[str]:
        return _walled.wall_commands(config, contact_model(config)) + _walled.snapshot_setup(config)

    def loading_commands(self, config: SimulationConfig) -> list[str]:
        return _walled.compression_commands(config)

    def data_bounds(self, config: SimulationConfig, packing: Packing) -> tuple[tuple[float, float], tuple[float, float]]:
        m = _walled.BOX_MARGIN * config.diameter
        side = config.box_side * config.diameter
        return (-m, side + m), (-m, side + m)

    def sample_frame(self, config: SimulationConfig, bounds: np.ndarray,
                     record: dict | None = None) -> tuple[np.ndarray, tuple[float, float], dict | None]:
        lo, hi = _walled.final_walls(config, record)
        side = hi - lo
        domain = {"kind": "rectangle", "bounds": [0.0, 0.0, side, side]}
        return np.array([lo, lo]), (side, side), domain


@register_system
class WalledAmorphousSystem(WalledSystem):
    """The amorphous experiment (AE): 2,710 small and 1,355 large discs (ratio 1.4) in a square box
    of 71.1 small diameters, near jamming, compressed by the walls by 1.69%."""

    name = "walled-amorphous"
    description = "bidisperse discs between four walls, compressed quasi-statically (the AE replica)"
    defaults = MappingProxyType({
        "n_x": 0, "n_y": 0, "spacing": 0.0, "young_modulus": 1e5,
        "polydispersity": 0.0, "area_method": "voronoi", "normal_model": "hertz",
        "box_side": 71.1, "wall_compression": 0.0169,
    })

    def check(self, config: SimulationConfig, need: Need) -> None:
        super().check(config, need)
        need(config.n_particles >= 4, "n_particles", ">= 4")
        phi = np.pi / 4 * config.n_particles * (config.small_fraction + (1 - config.small_fraction)
                                                * config.size_ratio**2) / config.box_side**2
        need(phi < 0.9, "box_side", f"large enough for {config.n_particles} discs (area fraction {phi:.3f} >= 0.9)")

    def max_particles(self, config: SimulationConfig) -> int:
        return config.n_particles

    def build_packing(self, config: SimulationConfig, rng: np.random.Generator) -> Packing:
        """The random start (overlapping discs); a sample starts from its FIRE relaxation."""
        return _walled.walled_random_start(config, rng)

    def prepare_packing(
        self, config: SimulationConfig, rng: np.random.Generator, workdir: Path, *, seed: int | None = None
    ) -> Packing:
        return _walled.walled_bidisperse(config, rng, Path(workdir) / "jamming", seed=seed)


@register_system
class WalledTriangularSystem(WalledSystem):
    """The crystal experiment (TLE): a triangular crystal of ``n_x * n_y`` (48 x 60 = 2,880) discs,
    1% polydisperse, in a shell of large discs (ratio 1.4) out to the walls of a 69.3-diameter box,
    from rest (touching mean diameters) compressed by 1.04%."""

    name = "walled-triangular"
    description = "triangular crystal in a shell of large discs between four walls (the TLE replica)"
    defaults = MappingProxyType({
        "n_x": 48, "n_y": 60, "spacing": 1.0, "young_modulus": 1e5,
        "polydispersity": 0.01, "area_method": "voronoi", "normal_model": "hertz",
        "box_side": 69.3, "wall_compression": 0.0104, "compression_onset_pressure": 1.0,
    })

    def check(self, config: SimulationConfig, need: Need) -> None:
        super().check(config, need)
        need(config.n_x >= 2, "n_x", ">= 2")
        need(config.n_y >= 2 and config.n_y % 2 == 0, "n_y", "even and >= 2")
        need(0.5 < config.spacing <= 1.5, "spacing", "in (0.5, 1.5] (units of the diameter)")
        width, height = config.n_x * config.spacing, config.n_y * config.spacing * np.sqrt(3) / 2
        need(max(width, height) + 4 * config.size_ratio <= config.box_side, "box_side",
             f">= {max(width, height) + 4 * config.size_ratio:g}: the {config.n_x} x {config.n_y} crystal "
             f"({width:g} x {height:g} diameters) and two layers of large discs on each side")

    def max_particles(self, config: SimulationConfig) -> int:
        big = config.size_ratio * config.diameter
        shell = _walled.SHELL_FRACTION * (config.box_side * config.diameter) ** 2 / (np.pi / 4 * big**2)
        return config.n_x * config.n_y + int(np.ceil(shell))

    def build_packing(self, config: SimulationConfig, rng: np.random.Generator) -> Packing:
        """The random start (the shell's discs overlap); a sample starts from its FIRE relaxation."""
        return _walled.shelled_crystal(config, rng)

    def prepare_packing(
        self, config: SimulationConfig, rng: np.random.Generator, workdir: Path, *, seed: int | None = None
    ) -> Packing:
        return _walled.shelled_crystal_relaxed(config, rng, Path(workdir) / "jamming", seed=seed)
