"""Preparation protocols: how a sample reaches its final density before the damped relaxation.

:data:`PREPARATIONS` (name -> :class:`Preparation`) is the one registry: the ``[simulation]
preparation`` choices of :class:`~stresscorr.samples.config.SimulationConfig`, the LAMMPS commands
that :func:`~stresscorr.samples.lammps_input.build_lammps_input` (and the elastic measurement)
place after the setup and before the damped relaxation, and the packing the data file holds
(:func:`~stresscorr.samples.driver.prepare_sample`). A new protocol is one entry here.

* ``"damped"``: no commands; the data file holds the packing at the final density.
* ``"quasistatic"`` (lattices): the data file holds the lattice expanded affinely by
  ``quasistatic_start / spacing`` (touching neighbours by default); ``quasistatic_steps``
  ``change_box ... remap`` compressions in equal strain increments down to exactly the final box,
  each followed by ``quasistatic_relax_steps`` steps of ``fix viscous relax_gamma``.

Everything here is pure data (no LAMMPS); the config is only read. The table lives in
:mod:`~stresscorr.samples.registry` (the same dict), where :mod:`~stresscorr.samples.config`
takes its choices from without importing this module.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

from . import registry as _registry
from .config import SimulationConfig
from .lammps_text import lammps_number
from .lattices import Packing

__all__ = [
    "PREPARATIONS",
    "Preparation",
    "preparation_commands",
    "preparation_steps",
    "quasistatic_box_steps",
    "quasistatic_commands",
    "quasistatic_packing",
]


def _final_box(config: SimulationConfig) -> tuple[float, float]:
    """The box of the sample at its final density (that of the damped protocol's data file):
    the perfect lattice's, computed as :meth:`LatticeSystem.build_packing` does."""
    system = config.system_strategy
    if not system.is_lattice:
        raise ValueError(f"preparation = 'quasistatic' needs a lattice system (got system = {config.system!r})")
    perfect = system.perfect_lattice(config.n_x, config.n_y, config.spacing * config.diameter, config.diameter)
    return perfect.box


def quasistatic_box_steps(config: SimulationConfig) -> list[tuple[float, float]]:
    """The boxes ``(Lx, Ly)`` after each of the ``quasistatic_steps`` compression steps.

    Equal (engineering) strain increments from the expanded box ``L_f quasistatic_start /
    spacing`` (touching neighbours by default) to the final box ``L_f``; the last entry is ``L_f``
    itself (the same floats as the damped protocol's box).
    """
    final = _final_box(config)
    start = tuple(v * config.quasistatic_start / config.spacing for v in final)
    n = config.quasistatic_steps
    boxes = [tuple(s + (f - s) * k / n for s, f in zip(start, final)) for k in range(1, n)]
    return boxes + [tuple(final)]


def quasistatic_packing(config: SimulationConfig, packing: Packing) -> Packing:
    """The packing the quasistatic data file holds: ``packing`` (at the final density) expanded
    affinely by ``quasistatic_start / spacing``; by default (``quasistatic_start = 1``) nearest
    neighbours of mean diameter just touch (zero overlap: no pressure, apart from the adhesive
    JKR contacts and the size disorder). The cell area stays the final one (it is the area the
    final stress is divided by)."""
    _final_box(config)  # refuses non-lattice systems
    scale = config.quasistatic_start / config.spacing
    box = (packing.box[0] * scale, packing.box[1] * scale)
    return dataclasses.replace(packing, positions=packing.positions * scale, box=box)


def quasistatic_commands(config: SimulationConfig) -> list[str]:
    """The stepwise compression of ``preparation = "quasistatic"`` (before the damped relaxation).

    ``fix viscous relax_gamma`` throughout; ``quasistatic_steps`` times ``change_box all x final
    0 Lx y final 0 Ly remap units box`` (:func:`quasistatic_box_steps`) followed by ``run
    quasistatic_relax_steps``; then ``reset_timestep 0``, so that the relaxation that follows
    (and its checkpoints with ``stop_when_converged``) counts its steps as in the damped protocol.

    ``remap`` moves the particles affinely without velocities: on a lattice compressed
    isotropically the affine displacement of each nearest-neighbour pair is along its bond, so only
    normal overlaps change and the Mindlin tangential history (integrated from relative
    velocities) misses nothing (docs/simulation.md, "Preparation protocols").
    """
    c = config
    cmds = [f"fix qsrelax all viscous {lammps_number(c.relax_gamma)}"]
    for lx, ly in quasistatic_box_steps(c):
        cmds += [
            f"change_box all x final 0.0 {lammps_number(lx)} y final 0.0 {lammps_number(ly)} remap units box",
            f"run {lammps_number(c.quasistatic_relax_steps)}",
        ]
    # the damped relaxation counts its steps (and checkpoints) from 0, as in the damped protocol
    return cmds + ["unfix qsrelax", "reset_timestep 0"]


def _no_check(config: SimulationConfig, need: Callable[[bool, str, str], None]) -> None:
    return None


def _lattice_only(config: SimulationConfig, need: Callable[[bool, str, str], None]) -> None:
    if config.system_strategy.dim != 2:
        raise ValueError(f"preparation = 'quasistatic' is built for the 2D lattices (got the {config.system_strategy.dim}D "
                         f"system {config.system!r}); use preparation = 'damped'")
    if config.system_strategy.is_lattice:
        need(config.quasistatic_start > config.spacing, "quasistatic_start",
             f"> spacing = {config.spacing!r} with preparation = 'quasistatic' (it starts expanded)")
    else:
        raise ValueError(
            f"preparation = 'quasistatic' needs a periodic lattice system (got system = {config.system!r}): the "
            "amorphous packing is prepared by its own stepwise compression to jamming (jamming_engine), "
            "the walled systems by their walls' (wall_compression); use preparation = 'damped'"
        )


@dataclass(frozen=True)
class Preparation:
    """A way of bringing the packing to its final density before the damped relaxation.

    Attributes
    ----------
    name : str
        The ``[simulation] preparation`` value.
    commands : callable
        ``commands(config) -> list[str]``: LAMMPS commands after :func:`setup_commands` and before
        the damped relaxation (:func:`relax_commands` or the relaxation rule).
    initial_packing : callable
        ``initial_packing(config, packing) -> Packing``: what the data file holds, from the
        packing at the final density (which stays the sample's: box, cell area).
    check : callable
        ``check(config, need)``: raise ``ValueError`` for configs the protocol cannot run.
    """

    name: str
    commands: Callable[[SimulationConfig], list[str]]
    initial_packing: Callable[[SimulationConfig, Packing], Packing]
    check: Callable[..., None] = _no_check


#: The preparation protocols by ``[simulation] preparation`` name (the config's choices; the
#: registry's dict). A new protocol is one entry here.
PREPARATIONS: dict[str, Preparation] = _registry.PREPARATIONS
PREPARATIONS.update({
    "damped": Preparation("damped", lambda config: [], lambda config, packing: packing),
    "quasistatic": Preparation("quasistatic", quasistatic_commands, quasistatic_packing, _lattice_only),
})


def preparation_commands(config: SimulationConfig) -> list[str]:
    """The commands of the config's ``preparation`` (:data:`PREPARATIONS`; none for ``"damped"``)."""
    return PREPARATIONS[config.preparation].commands(config)


def preparation_steps(config: SimulationConfig) -> int:
    """The MD steps the ``preparation`` commands run (0 for ``"damped"``)."""
    return sum(int(c.split()[1]) for c in preparation_commands(config) if c.startswith("run "))
