"""The one registry of models: name -> model class, for every dimension.

:data:`MODELS` maps a name to a model class (:mod:`stresscorr.theory.models.base`) and is
the single source of the choices: ``[theory] model`` of the configuration and ``--model``
of ``stresscorr analyze`` offer the classes marked ``configurable`` whose ``dims`` include
the data's dimension (:func:`config_choices`); :func:`get_model` builds any registered model
by name for a dimension. Adding a model is one class with the decorator :func:`register`::

    @register
    class Hexatic(QuarticModel):
        name = "hexatic"
        label = "hexatic"
        param_names = ("c",)
        ...

A name means one physical model in every dimension it applies to (``isotropic``: the
stress-only ensemble of an isotropic solid, whose shape has no free parameter in 2D and the
Poisson ratio in 3D); the class's :meth:`~stresscorr.theory.models.base.Model.for_dim`
builds the form of a dimension. Sums are spelled with ``+`` (``get_model("isotropic+noise")``).
"""

from __future__ import annotations

from typing import Any, Mapping

from .base import Model, SumModel

__all__ = ["MODELS", "build_model", "check_config_name", "config_choices", "from_config", "get_model", "register"]

MODELS: dict[str, type[Model]] = {}


def register(cls: type[Model]) -> type[Model]:
    """Class decorator: file a model class in :data:`MODELS` under its ``name``."""
    name = cls.__dict__.get("name")
    if not isinstance(name, str) or not name or "+" in name:
        raise ValueError(f"a model class needs a name without '+', got {name!r} for {cls.__name__}")
    if name in MODELS and MODELS[name] is not cls:
        raise ValueError(f"model name {name!r} is taken by {MODELS[name].__name__}")
    MODELS[name] = cls
    return cls


def _choices_text(dim: int | None = None) -> str:
    return ", ".join(repr(n) for n, cls in MODELS.items() if dim is None or dim in cls.dims)


def _check_dim(dim: object) -> int:
    if isinstance(dim, bool) or dim not in (2, 3):
        raise ValueError(f"dim must be 2 or 3, got {dim!r}")
    return int(dim)


def get_model(name: str, *, dim: int = 2, **options: Any) -> Model:
    """The model registered as ``name`` in ``dim`` dimensions, or the sum of the models ``"a+b"`` names.

    ``options`` go to the parts whose class lists them in ``options`` (``tensor`` for
    ``scaled``); an option no part takes is an error. A model without a form in ``dim``
    dimensions raises :class:`~stresscorr.theory.models.base.NotApplicable`.
    """
    dim = _check_dim(dim)
    if not isinstance(name, str) or not name:
        raise ValueError(f"a model name must be a non-empty string, got {name!r}; choose one of {_choices_text(dim)}")
    names = [n.strip() for n in name.split("+")]
    for n in names:
        if n not in MODELS:
            raise ValueError(
                f"unknown model {n!r}; choose one of {_choices_text(dim)} "
                "(or several joined with '+', e.g. 'isotropic+noise')"
            )
    classes = [MODELS[n] for n in names]
    unused = set(options) - {o for cls in classes for o in cls.options}
    if unused:
        raise TypeError(f"model {name!r} takes no option {', '.join(map(repr, sorted(unused)))}")
    parts = [cls.for_dim(dim, **{k: v for k, v in options.items() if k in cls.options}) for cls in classes]
    return parts[0] if len(parts) == 1 else SumModel(tuple(parts))


def config_choices(dim: int | None = None) -> tuple[str, ...]:
    """The names ``[theory] model`` and ``--model`` accept for ``dim``-dimensional data (any
    dimension when None): the configurable models, in registry order.

    Sums of them (and of ``noise``) joined with ``+`` are accepted too (``isotropic+thermal``):
    :func:`check_config_name`.
    """
    return tuple(n for n, cls in MODELS.items() if cls.configurable and (dim is None or dim in cls.dims))


def check_config_name(name: str, dim: int | None = None) -> str:
    """A ``[theory] model`` value: a configurable model, or a sum of them and ``noise``, for
    ``dim``-dimensional data (any dimension when None: the configuration is read before the data).

    Raises ``ValueError`` with the text after the key (``must be one of ...``).
    """
    choices = config_choices(dim)
    where = "" if dim is None else f" for {dim}D data"
    if not isinstance(name, str):
        raise ValueError(f"must be one of {', '.join(map(repr, choices))}{where} (got {name!r})")
    parts = [p.strip() for p in name.split("+")]
    if len(parts) == 1 and parts[0] not in choices:
        raise ValueError(f"must be one of {', '.join(map(repr, choices))}{where} (got {name!r})")
    bad = [p for p in parts if p not in choices and p != "noise"]
    if bad or len(set(parts)) != len(parts) or parts == ["noise"]:
        raise ValueError(
            f"must be one of {', '.join(map(repr, choices))}{where}, or several of them and 'noise' joined with '+' "
            f"(e.g. 'isotropic+thermal'), each once (got {name!r})"
        )
    if dim is None:  # a sum must exist in one dimension at least
        common = set.intersection(*(set(MODELS[p].dims) for p in parts))
        if not common:
            dims = ", ".join(f"{p!r} {'/'.join(f'{d}D' for d in MODELS[p].dims)}" for p in parts)
            raise ValueError(f"must join models of one dimension ({dims}) (got {name!r})")
    return "+".join(parts)


def build_model(name: str, context: Mapping[str, Any] | None = None, *, dim: int = 2) -> Model:
    """:func:`get_model` with the options of ``context`` that the parts take (others are ignored).

    ``context`` holds what a run knows (``tensor``, ``kT``); a part that needs something it
    lacks raises :class:`~stresscorr.theory.models.base.NotApplicable`.
    """
    context = dict(context or {})
    names = [n.strip() for n in name.split("+")]
    offered = {o for n in names if n in MODELS for o in MODELS[n].options}
    return get_model(name, dim=dim, **{k: v for k, v in context.items() if k in offered and v is not None})


def from_config(theory: Mapping[str, Any], context: Mapping[str, Any] | None = None, *, dim: int = 2) -> Model:
    """The model of a ``[theory]`` table: ``model``, plus ``noise`` when ``noise = true``.

    ``context`` (``tensor``, ``kT``) is passed to the parts that take it (the thermal models).
    """
    name = theory["model"]
    if theory.get("noise", False) and "noise" not in name.split("+"):
        name += "+noise"
    return build_model(name, context, dim=dim)


def applicable(name: str, dim: int) -> bool:
    """Whether every part of ``name`` has a form in ``dim`` dimensions."""
    return all(p.strip() in MODELS and dim in MODELS[p.strip()].dims for p in name.split("+"))


__all__.append("applicable")
