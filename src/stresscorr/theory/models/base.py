r"""The model protocol: a prediction of ``C_ab(q)`` with named parameters, and sums of models.

A model is an object, in the manner of ``lmfit.Model``: it knows its parameter names,
their starting values (computed from the data) and bounds, its prediction ``C_ab(q)``
(evaluated through :mod:`stresscorr.theory.predictions`, the one place where the Airy
vector and the divergence-free projector are built), and the physical quantities derived
from its parameters, with their errors. :mod:`stresscorr.fitting` fits any model; every
consumer (the comparison, the selection, the figures, the report) reads the model and its
:class:`~stresscorr.fitting.FitResult`, never a model name.

Conventions, the same in every dimension ``d``: a model is evaluated on a
:class:`~stresscorr.theory.predictions.Basis` (wavevectors ``q`` of shape ``(..., d)``); its
predictions have shape ``basis.shape + (n, n)`` in the plain stress components of ``d``
dimensions (``(xx, yy, xy)``, ``n = 3``; ``(xx, yy, zz, yz, xz, xy)``, ``n = 6``); measured
values handed to :meth:`Model.guess` are the stored correlations of
:func:`stresscorr.theory.notation.notation` ``(d).correlation_names`` (6 in 2D, 21 in 3D);
parameter vectors are float arrays in the order of ``param_names``; derived quantities are
keyed by identifiers (``gY``, ``C_B_over_C_A``, ``zener_ratio``) and a model's
:attr:`~Model.reported` entries give their labels in ``summary.json``.

A model says where it applies: ``dim`` is the dimension of an instance, and the class
attribute ``dims`` lists the dimensions its registered name has a form in
(:meth:`Model.for_dim` builds that form; :mod:`stresscorr.theory.models.registry`).

Models add: ``a + b`` is a :class:`SumModel` whose prediction is the sum of the parts',
whose parameters are the parts' in order (names must not clash), and whose name is the
parts' names joined with ``+``. A model may have no free parameter at all (a fixed
prediction). Where any part predicts nothing (NaN: ``q = 0``, or a quartic form that is not
positive), the sum predicts nothing.

A model whose prediction is ``amplitude x shape(other parameters)`` declares it
(``separable = True``, the amplitude first): a fit may then solve for the amplitude in
closed form and search the shape parameters only (:mod:`stresscorr.fitting`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, Mapping

import numpy as np

from ...errors import InputError
from ..notation import notation
from ..predictions import Basis
from ..tensors import ElasticTensor

__all__ = ["FAMILIES", "FitData", "Model", "NotApplicable", "Reported", "SumModel", "families", "family_label"]


@dataclass(frozen=True, eq=False)
class FitData:
    """What starting values are computed from: the fitted modes and the measured values there.

    ``basis`` is the :class:`~stresscorr.theory.predictions.Basis` at the ``n`` fitted
    wavevectors, ``values`` the measured ``C`` there, shape ``(n, n_corr)`` in the stored
    component order of ``notation(d)``.
    """

    basis: Basis
    values: np.ndarray

    def component(self, name: str) -> np.ndarray:
        """The measured values of one component (``"xxxx"``, ``"xxyy"``...), shape ``(n,)``."""
        return self.values[:, notation(self.basis.dim).correlation_names.index(name)]

    def diagonal_trace(self) -> np.ndarray:
        """``sum_a C_aa`` over the plain components (``C_xxxx + C_yyyy + C_xyxy`` in 2D), ``(n,)``."""
        pairs = notation(self.basis.dim).correlation_pairs
        return np.sum([self.values[:, k] for k, (a, b) in enumerate(pairs) if a == b], axis=0)


@dataclass(frozen=True)
class Reported:
    """A number of a model that goes into ``summary.json``.

    ``key`` names a derived quantity or a parameter; ``label`` is its key in
    ``elastic_parameters``, ``error_label`` (if any) that of its standard error, and
    ``tensor_label`` (if any) the key under which the measured-tensor comparison reports
    the value an elastic tensor implies (:meth:`Model.tensor_values`).
    """

    key: str
    label: str
    error_label: str | None = None
    tensor_label: str | None = None


class NotApplicable(InputError):
    """A model that cannot be evaluated with what is known (no elastic tensor, no ``k_B T``,
    another dimension)."""


class Model:
    """Base class: a prediction of ``C_ab(q)`` with named parameters.

    Subclasses set the class attributes and override :meth:`guess` and :meth:`predict`
    (and :meth:`derived`, :meth:`parameters_for`, :meth:`tensor_values` where they
    apply). Instances are immutable values.
    """

    #: Registry name (no ``+``); :func:`~stresscorr.theory.models.registry.register` files the class under it.
    name: ClassVar[str] = ""
    #: How the model is called in ``summary.json`` and the figures.
    label: ClassVar[str] = ""
    #: Whether ``[theory] model`` and ``--model`` may choose it by name.
    configurable: ClassVar[bool] = False
    #: Constructor arguments the registry passes on (e.g. ``tensor`` of ``scaled``).
    options: ClassVar[tuple[str, ...]] = ()
    #: The ensemble of the prediction (:data:`FAMILIES`): ``"frozen"`` (force balanced),
    #: ``"thermal"``, or None (white noise belongs to neither).
    family: ClassVar[str | None] = None
    #: The dimensions the registered name has a form in (:meth:`for_dim`).
    dims: ClassVar[tuple[int, ...]] = (2,)
    #: The dimension of this form (instances of multi-dimensional classes set their own).
    dim: int = 2
    #: ``prediction = params[0] x shape(params[1:])``: the first parameter is a linear amplitude.
    separable: ClassVar[bool] = False
    param_names: tuple[str, ...] = ()
    reported: tuple[Reported, ...] = ()

    @classmethod
    def for_dim(cls, dim: int, **options: Any) -> "Model":
        """This model's form in ``dim`` dimensions, built with ``options``.

        Raises :class:`NotApplicable` where the model has no form in that dimension.
        """
        if dim not in cls.dims:
            raise NotApplicable(f"model {cls.name!r} applies to {_dims_text(cls.dims)} data, not {dim}D")
        return cls(**options)

    @property
    def parts(self) -> tuple["Model", ...]:
        """The models this one is the sum of (itself, for a single model)."""
        return (self,)

    @property
    def n_params(self) -> int:
        return len(self.param_names)

    @property
    def n_components(self) -> int:
        """Plain stress components of the model's dimension (3 in 2D, 6 in 3D)."""
        return notation(self.dim).n_components

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds of the parameters (unbounded unless a model says otherwise)."""
        return np.full(self.n_params, -np.inf), np.full(self.n_params, np.inf)

    def guess(self, data: FitData) -> tuple[np.ndarray, np.ndarray]:
        """Starting values and their typical sizes (nonzero; the fit works in ``p / size``)."""
        if self.n_params:
            raise NotImplementedError(f"model {self.name!r} does not say where its fit starts")
        return np.zeros(0), np.ones(0)

    def predict(self, params: np.ndarray, basis: Basis) -> np.ndarray:
        """``C_ab`` on the basis, shape ``basis.shape + (n, n)``; NaN where it predicts nothing."""
        raise NotImplementedError

    def derived(
        self, params: Mapping[str, float], stderr: Mapping[str, float], covariance: np.ndarray
    ) -> tuple[dict[str, float], dict[str, float]]:
        """Derived quantities and their standard errors (``covariance``: of these parameters)."""
        return {}, {}

    def quartic_coefficients(self, params: np.ndarray) -> np.ndarray | None:
        """The five coefficients of ``D(q)`` if the prediction is the 2D ``A A / D``, else None."""
        return None

    def parameters_for(self, tensor: ElasticTensor, *, g: float = 1.0) -> np.ndarray:
        """The parameters whose prediction is that of ``tensor`` and ``g``.

        Raises ``ValueError`` when the tensor lacks the model's symmetry.
        """
        raise NotImplementedError(f"model {self.name!r} has no parameters for an elastic tensor")

    def tensor_values(self, tensor: ElasticTensor) -> dict[str, float]:
        """Derived quantities that an elastic tensor fixes by itself (without ``g``)."""
        return {}

    def split(self, params: np.ndarray) -> list[tuple["Model", np.ndarray]]:
        """Each part with its own parameters (in the order of :attr:`parts`)."""
        return [(self, np.asarray(params, dtype=float))]

    def correlations(self, params: np.ndarray, q: np.ndarray) -> np.ndarray:
        """``C_ab(q)`` at wavevectors ``q`` ``(..., d)``: 0 where the model predicts nothing (``q = 0``)."""
        C = self.predict(np.asarray(params, dtype=float), Basis.at(q))
        return np.where(np.isnan(C), 0.0, C)

    def __add__(self, other: "Model") -> "SumModel":
        if not isinstance(other, Model):
            return NotImplemented
        return SumModel((self, other))

    def __repr__(self) -> str:
        return f"<model {self.name!r} ({self.dim}D): {', '.join(self.param_names) or 'no free parameters'}>"


def _dims_text(dims: tuple[int, ...]) -> str:
    return " and ".join(f"{d}D" for d in dims)


class SumModel(Model):
    """The sum of models: parameters in the order of the parts, predictions added."""

    def __init__(self, parts: tuple[Model, ...]):
        flat: list[Model] = []
        for part in parts:
            if not isinstance(part, Model):
                raise TypeError(f"a sum of models takes models, got {type(part).__name__}")
            flat.extend(part.parts)
        if len(flat) < 2:
            raise ValueError("a sum of models needs at least two parts")
        dims = sorted({p.dim for p in flat})
        if len(dims) > 1:
            raise ValueError(f"the parts of {'+'.join(p.name for p in flat)!r} are of different dimensions "
                             f"({', '.join(f'{d}D' for d in dims)})")
        names = [n for part in flat for n in part.param_names]
        clashes = sorted({n for n in names if names.count(n) > 1})
        if clashes:
            raise ValueError(
                f"the parts of {'+'.join(p.name for p in flat)!r} share parameter names "
                f"{', '.join(map(repr, clashes))}; a parameter belongs to one part"
            )
        self._parts = tuple(flat)
        self.dim = dims[0]
        self.param_names = tuple(names)
        self.reported = tuple(r for part in flat for r in part.reported)
        stops = np.cumsum([0] + [p.n_params for p in flat])
        self._slices = tuple(slice(int(a), int(b)) for a, b in zip(stops[:-1], stops[1:]))

    @property
    def name(self) -> str:  # type: ignore[override]
        return "+".join(p.name for p in self._parts)

    @property
    def label(self) -> str:  # type: ignore[override]
        return " + ".join(p.label for p in self._parts)

    @property
    def parts(self) -> tuple[Model, ...]:
        return self._parts

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lows, highs = zip(*(p.bounds for p in self._parts))
        return np.concatenate(lows), np.concatenate(highs)

    def guess(self, data: FitData) -> tuple[np.ndarray, np.ndarray]:
        values, sizes = zip(*(p.guess(data) for p in self._parts))
        return np.concatenate(values), np.concatenate(sizes)

    def predict(self, params: np.ndarray, basis: Basis) -> np.ndarray:
        total = None
        for part, sl in zip(self._parts, self._slices):
            C = part.predict(params[sl], basis)
            total = C if total is None else total + C
        return total

    def derived(self, params, stderr, covariance):
        values: dict[str, float] = {}
        errors: dict[str, float] = {}
        for part, sl in zip(self._parts, self._slices):
            own = part.param_names
            v, e = part.derived(
                {n: params[n] for n in own}, {n: stderr[n] for n in own}, covariance[sl, sl]
            )
            values.update(v)
            errors.update(e)
        return values, errors

    def split(self, params: np.ndarray) -> list[tuple[Model, np.ndarray]]:
        """Each part with its own parameters (in the order of :attr:`parts`)."""
        params = np.asarray(params, dtype=float)
        return [(part, params[sl]) for part, sl in zip(self._parts, self._slices)]

    def quartic_coefficients(self, params: np.ndarray) -> np.ndarray | None:
        found = [c for part, sl in zip(self._parts, self._slices)
                 if (c := part.quartic_coefficients(params[sl])) is not None]
        return found[0] if len(found) == 1 else None

    def parameters_for(self, tensor: ElasticTensor, *, g: float = 1.0) -> np.ndarray:
        return np.concatenate([p.parameters_for(tensor, g=g) for p in self._parts])

    def tensor_values(self, tensor: ElasticTensor) -> dict[str, float]:
        out: dict[str, float] = {}
        for part in self._parts:
            out.update(part.tensor_values(tensor))
        return out


#: The ensembles a model's parts belong to: ``frozen`` (force balanced, Edwards), ``thermal``
#: (Boltzmann, harmonic); white noise belongs to neither.
FAMILIES = ("frozen", "thermal")


def families(model: Model) -> tuple[str, ...]:
    """The ensembles the parts of ``model`` belong to, in :data:`FAMILIES` order (``()`` for noise)."""
    found = {getattr(part, "family", None) for part in model.parts}
    return tuple(f for f in FAMILIES if f in found)


def family_label(model: Model) -> str:
    """``"frozen"``, ``"thermal"``, ``"frozen+thermal"``, or ``"none"`` (white noise only)."""
    return "+".join(families(model)) or "none"
