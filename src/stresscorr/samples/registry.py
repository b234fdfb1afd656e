"""The registries of the strategies a config names: its ``system`` and its ``preparation``.

:data:`SYSTEMS` (name -> system) and :data:`PREPARATIONS` (name -> preparation protocol) are filled,
in registration order, by the modules that define the strategies when they are imported:
:mod:`.systems` (``@register_system``) and :mod:`.preparations` (its table). The package's
``__init__`` imports both, so both are full before any config can be built.

:class:`~stresscorr.samples.config.SimulationConfig` looks its system and its preparation up here
by name and imports no strategy: every strategy takes the config as its argument, so the
strategies stand above the config and the registries below it. What the config asks of an entry is
written down here as a protocol (:class:`SystemRules`, :class:`PreparationRules`); the classes that
fill the registries (:class:`~stresscorr.samples.systems.System`,
:class:`~stresscorr.samples.preparations.Preparation`) have all of it and more.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any, Protocol

__all__ = ["PREPARATIONS", "SYSTEMS", "Need", "PreparationRules", "SystemRules"]

#: ``need(ok, key, rule)``: raise ``ValueError("<key> must be <rule> (got <value>)")`` unless ok.
Need = Callable[[bool, str, str], None]


class SystemRules(Protocol):
    """What a config reads of the system it names (:class:`~stresscorr.samples.systems.System`)."""

    #: The ``system`` value.
    name: str
    #: 2 (discs) or 3 (spheres): selects the config's :class:`~stresscorr.samples.space.Space`.
    dim: int
    #: Crystals on fixed lattice sites.
    is_lattice: bool
    #: Values of the config fields whose declared default is ``None``.
    defaults: Mapping[str, Any]
    #: The area rules (:data:`~stresscorr.samples.areas.AREA_RULES` names) the system allows.
    area_methods: tuple[str, ...]

    def check(self, config: Any, need: Need) -> None:
        """Raise ``ValueError`` (through ``need``) for values the system cannot run."""


class PreparationRules(Protocol):
    """What a config reads of the preparation it names (:class:`~stresscorr.samples.preparations.Preparation`)."""

    #: ``check(config, need)``: raise ``ValueError`` for configs the protocol cannot run.
    check: Callable[[Any, Need], None]


#: System name -> system; filled by :func:`stresscorr.samples.systems.register_system`.
SYSTEMS: dict[str, SystemRules] = {}

#: Preparation name -> protocol; filled by :mod:`stresscorr.samples.preparations`.
PREPARATIONS: dict[str, PreparationRules] = {}
