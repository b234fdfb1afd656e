r"""Models of the stress correlations ``C_ab(q)`` that a fit adjusts to measured maps.

A model is an object, in the manner of ``lmfit.Model``: it knows its parameter names,
their starting values (computed from the data) and bounds, its prediction ``C_ab(q)``
(evaluated through :mod:`stresscorr.theory.predictions`, the one place where the Airy
vector is built), and the physical quantities derived from its parameters, with their
errors. :func:`stresscorr.fitting.fit_model` fits any model; every consumer (the
comparison, the figures, the report) reads the model and its
:class:`~stresscorr.fitting.FitResult`, never a model name.

Registry
--------
:data:`MODELS` maps a name to a model class and is the single source of the choices:
``[theory] model`` of the configuration and ``--model`` of ``stresscorr analyze`` offer
the classes marked ``configurable`` (:func:`config_choices`); :func:`get_model` builds
any registered model by name. Adding a model is one class with the decorator
:func:`register`::

    @register
    class Hexatic(QuarticModel):
        name = "hexatic"
        label = "hexatic"
        param_names = ("c",)
        ...

Now: ``isotropic``, ``square``, ``general`` (chosen in the configuration), ``scaled``
(the shape of a given tensor, one scale; built from a tensor, :meth:`ScaledModel.from_tensor`)
and ``noise`` (a white, q-independent term, added to a model by ``[theory] noise = true``).

Composition
-----------
Models add: ``a + b`` is a :class:`SumModel` whose prediction is the sum of the parts',
whose parameters are the parts' in order (names must not clash), and whose name is the
parts' names joined with ``+`` (``get_model("isotropic+noise")`` builds the same). A
model may have no free parameter at all (a fixed prediction); the fit then only
evaluates it. Where any part predicts nothing (NaN: ``q = 0``, or a quartic form that is
not positive), the sum predicts nothing.

Conventions: predictions have shape ``q.shape + (3, 3)`` in the plain components
``(xx, yy, xy)``; parameter vectors are float arrays in the order of ``param_names``;
derived quantities are keyed by identifiers (``gY``, ``C_B_over_C_A``), and a model's
:attr:`~Model.reported` entries give their labels in ``summary.json``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, Mapping

import numpy as np

from .notation import COMPONENTS
from .predictions import QUARTIC_COEFFICIENTS, AiryBasis, quartic_coefficients, quartic_prediction
from .tensors import ElasticTensor

__all__ = [
    "MODELS",
    "FAMILIES",
    "FitData",
    "FreeThermalModel",
    "GeneralModel",
    "IsotropicModel",
    "Model",
    "NoiseModel",
    "NotApplicable",
    "QuarticModel",
    "Reported",
    "ScaledModel",
    "SquareModel",
    "SumModel",
    "ThermalModel",
    "build_model",
    "check_config_name",
    "config_choices",
    "families",
    "family_label",
    "from_config",
    "get_model",
    "register",
]

_NAMES = tuple(COMPONENTS)
_INDEX = {name: k for k, name in enumerate(_NAMES)}


@dataclass(frozen=True, eq=False)
class FitData:
    """What starting values are computed from: the fitted modes and the measured values there.

    ``basis`` is the :class:`AiryBasis` at the ``n`` fitted wavevectors, ``values`` the
    measured ``C`` there, shape ``(n, 6)`` in the component order of
    :data:`stresscorr.theory.notation.COMPONENTS`.
    """

    basis: AiryBasis
    values: np.ndarray

    def component(self, name: str) -> np.ndarray:
        """The measured values of one component (``"xxxx"``, ``"xxyy"``...), shape ``(n,)``."""
        return self.values[:, _INDEX[name]]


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


class NotApplicable(ValueError):
    """A model that cannot be evaluated with what is known (no elastic tensor, no ``k_B T``)."""


class Model:
    """Base class: a prediction of ``C_ab(q)`` with named parameters.

    Subclasses set the class attributes and override :meth:`guess` and :meth:`predict`
    (and :meth:`derived`, :meth:`parameters_for`, :meth:`tensor_values` where they
    apply). Instances are immutable values.
    """

    #: Registry name (no ``+``); :func:`register` files the class under it.
    name: ClassVar[str] = ""
    #: How the model is called in ``summary.json`` (``theory_model``) and the figures.
    label: ClassVar[str] = ""
    #: Whether ``[theory] model`` and ``--model`` may choose it by name.
    configurable: ClassVar[bool] = False
    #: Constructor arguments :func:`get_model` passes on (e.g. ``base`` of ``scaled``).
    options: ClassVar[tuple[str, ...]] = ()
    #: The ensemble of the prediction (:data:`FAMILIES`): ``"frozen"`` (force balanced),
    #: ``"thermal"``, or None (white noise belongs to neither).
    family: ClassVar[str | None] = None
    param_names: tuple[str, ...] = ()
    reported: tuple[Reported, ...] = ()

    @property
    def parts(self) -> tuple["Model", ...]:
        """The models this one is the sum of (itself, for a single model)."""
        return (self,)

    @property
    def n_params(self) -> int:
        return len(self.param_names)

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Lower and upper bounds of the parameters (unbounded unless a model says otherwise)."""
        return np.full(self.n_params, -np.inf), np.full(self.n_params, np.inf)

    def guess(self, data: FitData) -> tuple[np.ndarray, np.ndarray]:
        """Starting values and their typical sizes (nonzero; the fit works in ``p / size``)."""
        if self.n_params:
            raise NotImplementedError(f"model {self.name!r} does not say where its fit starts")
        return np.zeros(0), np.ones(0)

    def predict(self, params: np.ndarray, basis: AiryBasis) -> np.ndarray:
        """``C_ab`` on the basis, shape ``basis.shape + (3, 3)``; NaN where it predicts nothing."""
        raise NotImplementedError

    def derived(
        self, params: Mapping[str, float], stderr: Mapping[str, float], covariance: np.ndarray
    ) -> tuple[dict[str, float], dict[str, float]]:
        """Derived quantities and their standard errors (``covariance``: of these parameters)."""
        return {}, {}

    def quartic_coefficients(self, params: np.ndarray) -> np.ndarray | None:
        """The five coefficients of ``D(q)`` if the prediction is ``A A / D``, else None."""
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

    def correlations(self, params: np.ndarray, qx: np.ndarray, qy: np.ndarray) -> np.ndarray:
        """``C_ab(q)`` at wavevectors ``(qx, qy)``: 0 where the model predicts nothing (``q = 0``)."""
        C = self.predict(np.asarray(params, dtype=float), AiryBasis.at(qx, qy))
        return np.where(np.isnan(C), 0.0, C)

    def __add__(self, other: "Model") -> "SumModel":
        if not isinstance(other, Model):
            return NotImplemented
        return SumModel((self, other))

    def __repr__(self) -> str:
        return f"<model {self.name!r}: {', '.join(self.param_names) or 'no free parameters'}>"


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
        names = [n for part in flat for n in part.param_names]
        clashes = sorted({n for n in names if names.count(n) > 1})
        if clashes:
            raise ValueError(
                f"the parts of {'+'.join(p.name for p in flat)!r} share parameter names "
                f"{', '.join(map(repr, clashes))}; a parameter belongs to one part"
            )
        self._parts = tuple(flat)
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

    def predict(self, params: np.ndarray, basis: AiryBasis) -> np.ndarray:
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


def _choices_text() -> str:
    return ", ".join(map(repr, MODELS))


def get_model(name: str, **options: Any) -> Model:
    """The model registered as ``name``, or the sum of the models ``"a+b"`` names.

    ``options`` go to the parts whose class lists them in ``options`` (``base`` for
    ``scaled``); an option no part takes is an error.
    """
    if not isinstance(name, str) or not name:
        raise ValueError(f"a model name must be a non-empty string, got {name!r}; choose one of {_choices_text()}")
    names = [n.strip() for n in name.split("+")]
    for n in names:
        if n not in MODELS:
            raise ValueError(
                f"unknown model {n!r}; choose one of {_choices_text()} "
                "(or several joined with '+', e.g. 'isotropic+noise')"
            )
    classes = [MODELS[n] for n in names]
    unused = set(options) - {o for cls in classes for o in cls.options}
    if unused:
        raise TypeError(f"model {name!r} takes no option {', '.join(map(repr, sorted(unused)))}")
    parts = [cls(**{k: v for k, v in options.items() if k in cls.options}) for cls in classes]
    return parts[0] if len(parts) == 1 else SumModel(tuple(parts))


def config_choices() -> tuple[str, ...]:
    """The names ``[theory] model`` and ``--model`` accept: the configurable models, in registry order.

    Sums of them (and of ``noise``) joined with ``+`` are accepted too (``isotropic+thermal``):
    :func:`check_config_name`.
    """
    return tuple(n for n, cls in MODELS.items() if cls.configurable)


def check_config_name(name: str) -> str:
    """A ``[theory] model`` value: a configurable model, or a sum of them and ``noise``.

    Raises ``ValueError`` with the text after the key (``must be one of ...``).
    """
    choices = config_choices()
    if not isinstance(name, str):
        raise ValueError(f"must be one of {', '.join(map(repr, choices))} (got {name!r})")
    parts = [p.strip() for p in name.split("+")]
    if len(parts) == 1 and parts[0] not in choices:
        raise ValueError(f"must be one of {', '.join(map(repr, choices))} (got {name!r})")
    bad = [p for p in parts if p not in choices and p != "noise"]
    if bad or len(set(parts)) != len(parts) or parts == ["noise"]:
        raise ValueError(
            f"must be one of {', '.join(map(repr, choices))}, or several of them and 'noise' joined with '+' "
            f"(e.g. 'isotropic+thermal'), each once (got {name!r})"
        )
    return "+".join(parts)


def build_model(name: str, context: Mapping[str, Any] | None = None) -> Model:
    """:func:`get_model` with the options of ``context`` that the parts take (others are ignored).

    ``context`` holds what a run knows (``tensor``, ``kT``); a part that needs something it
    lacks raises :class:`NotApplicable`.
    """
    context = dict(context or {})
    names = [n.strip() for n in name.split("+")]
    offered = {o for n in names if n in MODELS for o in MODELS[n].options}
    return get_model(name, **{k: v for k, v in context.items() if k in offered and v is not None})


def from_config(theory: Mapping[str, Any], context: Mapping[str, Any] | None = None) -> Model:
    """The model of a ``[theory]`` table: ``model``, plus ``noise`` when ``noise = true``.

    ``context`` (``tensor``, ``kT``) is passed to the parts that take it (the thermal models).
    """
    name = theory["model"]
    if theory.get("noise", False) and "noise" not in name.split("+"):
        name += "+noise"
    return build_model(name, context)


# --------------------------------------------------------------------------- quartic models
def _isotropic_start(data: FitData) -> float:
    # C_xxxx + C_yyyy + 2 C_xxyy = |q|^4 / D, which is 1/c for an isotropic D = c |q|^4.
    trace = data.component("xxxx") + data.component("yyyy") + 2 * data.component("xxyy")
    amp = float(np.mean(trace))
    return 1.0 / amp if amp > 0 else 1.0 / np.abs(data.values).max()


def _sizes(values: list[float], typical: float) -> np.ndarray:
    sizes = np.array(values, dtype=float)
    sizes[sizes == 0] = typical
    return sizes


def _close(a: np.ndarray, b: np.ndarray, rtol: float = 1e-9) -> bool:
    return bool(np.all(np.abs(a - b) <= rtol * np.max(np.abs(b))))


class QuarticModel(Model):
    """A force-balanced prediction ``C = A A / D(q)`` with a parametrised quartic form ``D``."""

    family = "frozen"

    def quartic_coefficients(self, params: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def predict(self, params: np.ndarray, basis: AiryBasis) -> np.ndarray:
        return quartic_prediction(self.quartic_coefficients(params), basis)

    def parameters_for(self, tensor: ElasticTensor, *, g: float = 1.0) -> np.ndarray:
        d = quartic_coefficients(tensor, g=g)
        p = self._invert(d)
        if not _close(self.quartic_coefficients(p), d):
            raise ValueError(
                f"the quartic form {np.array2string(d, precision=4)} of this tensor is not of the "
                f"{self.name!r} model's form"
            )
        return p

    def _invert(self, d: np.ndarray) -> np.ndarray:
        raise NotImplementedError


@register
class IsotropicModel(QuarticModel):
    """``D = c |q|^4``: one parameter ``c = 1/(g Y)``; the shape is parameter-free."""

    name = "isotropic"
    label = "isotropic"
    configurable = True
    param_names = ("c",)
    reported = (Reported("gY", "gY (fitted amplitude)", "gY stderr"),)

    def guess(self, data):
        c0 = _isotropic_start(data)
        return np.array([c0]), _sizes([c0], c0)

    def quartic_coefficients(self, params):
        c = params[0]
        return np.array([c, 0.0, 2 * c, 0.0, c])

    def _invert(self, d):
        return np.array([d[0]])

    def derived(self, params, stderr, covariance):
        c = params["c"]
        return {"gY": 1.0 / c}, {"gY": stderr["c"] / c**2}


@register
class SquareModel(QuarticModel):
    """``D = a (q_x^4 + q_y^4) + b q_x^2 q_y^2`` (axes along the bonds).

    ``a = C_A / g`` and ``b = (2 C_A + C_B) / g``; derived: the shape ratio
    ``C_B / C_A = b/a - 2`` and the scale ``g / C_A = 1/a``.
    """

    name = "square"
    label = "square"
    configurable = True
    param_names = ("a", "b")
    reported = (
        Reported("C_B_over_C_A", "C_B/C_A (fitted shape)", "C_B/C_A stderr",
                 tensor_label="C_B/C_A from elastic constants"),
        Reported("g_over_C_A", "g/C_A (fitted amplitude)", "g/C_A stderr"),
    )

    def guess(self, data):
        c0 = _isotropic_start(data)
        return np.array([c0, 2 * c0]), _sizes([c0, 2 * c0], c0)

    def quartic_coefficients(self, params):
        a, b = params
        return np.array([a, 0.0, b, 0.0, a])

    def _invert(self, d):
        return np.array([d[0], d[2]])

    def derived(self, params, stderr, covariance):
        a, b = params["a"], params["b"]
        grad = np.array([-b / a**2, 1.0 / a])
        values = {"g_over_C_A": 1.0 / a, "C_B_over_C_A": b / a - 2.0}
        errors = {"g_over_C_A": stderr["a"] / a**2, "C_B_over_C_A": float(np.sqrt(grad @ covariance @ grad))}
        return values, errors

    def tensor_values(self, tensor):
        """``C_B / C_A = (1/mu_s - 1/mu_p) 4 K mu_p / (K + mu_p)`` of a tensor with square axes."""
        v = tensor.voigt
        K = 0.25 * (v[0, 0] + v[1, 1] + 2 * v[0, 1])
        mu_p = 0.25 * (v[0, 0] + v[1, 1] - 2 * v[0, 1])
        mu_s = v[2, 2]
        return {"C_B_over_C_A": float((1 / mu_s - 1 / mu_p) * 4 * K * mu_p / (K + mu_p))}


@register
class GeneralModel(QuarticModel):
    """All five coefficients of ``D`` (any symmetry, any orientation)."""

    name = "general"
    label = "general"
    configurable = True
    param_names = QUARTIC_COEFFICIENTS
    reported = tuple(Reported(n, n) for n in QUARTIC_COEFFICIENTS)

    def guess(self, data):
        c0 = _isotropic_start(data)
        start = [c0, 0.0, 2 * c0, 0.0, c0]
        return np.array(start), _sizes(start, c0)

    def quartic_coefficients(self, params):
        return np.asarray(params, dtype=float)

    def _invert(self, d):
        return np.array(d, dtype=float)


@register
class ScaledModel(QuarticModel):
    """``D = c D_0(q)`` for a fixed shape ``D_0`` (``base``): one parameter, ``c = 1/g``
    when ``D_0 = A.S.A`` of independently measured elastic constants (:meth:`from_tensor`)."""

    name = "scaled"
    label = "scaled"
    options = ("base", "tensor")
    param_names = ("c",)
    reported = (Reported("g", "g (fitted prefactor)", "g stderr"),)

    def __init__(self, base: np.ndarray | None = None, tensor: ElasticTensor | None = None):
        if base is None and tensor is not None:
            base = quartic_coefficients(tensor)  # the shape of the tensor (``from_tensor``)
        base = np.array(base, dtype=float) if base is not None else None  # a copy: frozen below
        if base is None or base.shape != (5,):
            raise NotApplicable("model 'scaled' needs base = the 5 quartic coefficients of the fixed shape "
                                "(or the tensor whose shape it is)")
        base.flags.writeable = False
        self.base = base

    @classmethod
    def from_tensor(cls, tensor: ElasticTensor) -> "ScaledModel":
        """The shape of ``tensor`` (``D_0 = A.S.A``, so that the fitted ``1/c`` is ``g``)."""
        return cls(quartic_coefficients(tensor))

    def guess(self, data):
        # D_0 at the band points sets the scale: c0 makes the model's trace match the data's.
        trace = data.component("xxxx") + data.component("yyyy") + 2 * data.component("xxyy")
        amp = float(np.mean(trace))
        q_x, q_y = data.basis.qx, data.basis.qy
        d0 = data.basis.monomials @ self.base
        c0 = float(np.mean(((q_x**2 + q_y**2) ** 2 / d0))) / amp if amp > 0 else 1.0
        return np.array([c0]), _sizes([c0], c0)

    def quartic_coefficients(self, params):
        return params[0] * self.base

    def _invert(self, d):
        return np.array([float(d @ self.base) / float(self.base @ self.base)])

    def derived(self, params, stderr, covariance):
        c = params["c"]
        return {"g": 1.0 / c}, {"g": stderr["c"] / c**2}


# --------------------------------------------------------------------------- other terms
@register
class NoiseModel(Model):
    """A white (q-independent) term ``N_ab`` at every ``q != 0``: six parameters.

    The correlations of stresses that are *not* force balanced (errors of solved
    photoelastic forces, say): ``C = A A / D + N``. A tensor implies none (zeros).
    """

    name = "noise"
    label = "white noise"
    param_names = tuple(f"noise_{n}" for n in _NAMES)
    reported = tuple(Reported(f"noise_{n}", f"white noise {n}") for n in _NAMES)

    def guess(self, data):
        return np.zeros(6), np.full(6, np.median(np.abs(data.values)) or 1.0)

    def predict(self, params, basis):
        N = np.empty((3, 3))
        for value, (a, b) in zip(params, COMPONENTS.values()):
            N[a, b] = N[b, a] = value
        out = np.array(np.broadcast_to(N, basis.shape + (3, 3)))
        out[basis.at_zero] = np.nan
        return out

    def parameters_for(self, tensor, *, g=1.0):
        return np.zeros(6)


# --------------------------------------------------------------------------- thermal models
def _thermal_inputs(name: str, tensor: ElasticTensor | None, kT: float | None, *, need_kT: bool) -> tuple[ElasticTensor, float | None]:
    missing = []
    if tensor is None:
        missing.append("an elastic tensor ([theory] measure_elastic = true or [theory] elastic_constants)")
    elif not isinstance(tensor, ElasticTensor):
        raise TypeError(f"model {name!r}: tensor must be an ElasticTensor, got {type(tensor).__name__}")
    if kT is not None:
        if isinstance(kT, (bool, np.bool_, str, bytes)) or np.ndim(kT) != 0 or not np.isfinite(float(kT)) or float(kT) <= 0:
            raise ValueError(f"model {name!r}: kT must be a finite number > 0, got {kT!r}")
        kT = float(kT)
    elif need_kT:
        missing.append("k_B T ([simulation] temperature or [theory] kT)")
    if missing:
        raise NotApplicable(f"model {name!r} needs {' and '.join(missing)}")
    return tensor, kT


class _ThermalShape(Model):
    """Shared by the thermal models: the harmonic shape ``V B (B^T V B)^-1 B^T V`` of a tensor.

    The shape is computed once per basis (a fit evaluates the model many times on one).
    """

    family = "thermal"
    options = ("tensor", "kT")

    def _shape(self, basis: AiryBasis) -> np.ndarray:
        from .ensembles import thermal_stress_correlations

        cached = self.__dict__.get("_cache")
        if cached is not None and cached[0] is basis:
            return cached[1]
        shape = thermal_stress_correlations(self.tensor, basis.qx, basis.qy, kT=1.0)
        shape[basis.at_zero] = np.nan
        self.__dict__["_cache"] = (basis, shape)
        return shape


@register
class ThermalModel(_ThermalShape):
    """Harmonic thermal stresses, ``C = k_B T V B (B^T V B)^-1 B^T V``: no free parameter.

    ``k_B T`` and the (phonon) stiffness are given (:mod:`stresscorr.theory.ensembles`): the
    prediction is absolute. Built without them it raises :class:`NotApplicable`.
    """

    name = "thermal"
    label = "thermal"
    configurable = True
    param_names = ()

    def __init__(self, tensor: ElasticTensor | None = None, kT: float | None = None):
        self.tensor, self.kT = _thermal_inputs(self.name, tensor, kT, need_kT=True)

    def predict(self, params, basis):
        return self.kT * self._shape(basis)

    def parameters_for(self, tensor, *, g=1.0):
        return np.zeros(0)


@register
class FreeThermalModel(_ThermalShape):
    """The thermal shape of a given tensor with a free amplitude ``kT_fit`` (bounded below by 0).

    ``kT_fit / k_B T`` (when ``k_B T`` is known) is the ``thermal_amplitude_ratio``: 1 for a
    harmonic solid in equilibrium at the thermostat's temperature.
    """

    name = "thermal_free"
    label = "thermal (free amplitude)"
    configurable = True
    param_names = ("kT_fit",)

    def __init__(self, tensor: ElasticTensor | None = None, kT: float | None = None):
        self.tensor, self.kT = _thermal_inputs(self.name, tensor, kT, need_kT=False)
        reported = [Reported("kT_fit", "k_B T (fitted thermal amplitude)", "k_B T (fitted) stderr")]
        if self.kT is not None:
            reported.append(Reported("thermal_amplitude_ratio", "thermal amplitude / k_B T", "thermal amplitude / k_B T stderr"))
        self.reported = tuple(reported)

    @property
    def bounds(self):
        return np.zeros(1), np.full(1, np.inf)

    def guess(self, data):
        trace = data.component("xxxx") + data.component("yyyy") + data.component("xyxy")
        shape = self._shape(data.basis)
        model_trace = shape[..., 0, 0] + shape[..., 1, 1] + shape[..., 2, 2]
        amp = float(np.nanmean(trace) / np.nanmean(model_trace))
        amp = amp if np.isfinite(amp) and amp > 0 else (self.kT or 1.0)
        return np.array([amp]), np.array([amp])

    def predict(self, params, basis):
        return params[0] * self._shape(basis)

    def derived(self, params, stderr, covariance):
        if self.kT is None:
            return {}, {}
        return ({"thermal_amplitude_ratio": params["kT_fit"] / self.kT},
                {"thermal_amplitude_ratio": stderr["kT_fit"] / self.kT})

    def parameters_for(self, tensor, *, g=1.0):
        return np.array([g])


# --------------------------------------------------------------------------- families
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
