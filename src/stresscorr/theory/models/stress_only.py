r"""The stress-only (frozen, force-balanced) ensemble: ``C = g [P S P]^+`` on the transverse stresses.

2D: every force-balanced correlation is ``A A^T / D(q)`` with the Airy vector ``A`` and the
quartic form ``D = A.S.A / g`` (:mod:`stresscorr.theory.predictions`), so the models are
parametrised quartic forms (:class:`QuarticModel`):

================  ====================================================================
``isotropic``     ``D = c |q|^4``: ``c = 1/(g Y)``; the shape is parameter-free
``square``        ``D = a (q_x^4 + q_y^4) + b q_x^2 q_y^2`` (axes along the bonds)
``general``       all five coefficients (any symmetry, any orientation)
``scaled``        ``D = c D_0`` for the fixed shape ``D_0 = A.S.A`` of a given tensor, ``c = 1/g``
================  ====================================================================

3D: the stress-only ensemble restricted to divergence-free stresses predicts
``C(q) = g [P S P]^+`` on the three-dimensional space of transverse stresses at ``q``.
Scaling the stiffness by ``s`` scales the prediction by ``s``, so a measurement fixes the
**shape** of the tensor (its ratios) and one amplitude ``g C11``, not ``g`` and the tensor
separately; the prediction is linear in the amplitude (``separable``):

================  =============================  ===============================================
``isotropic``     ``g_C11``, ``nu``              isotropic, Poisson ratio ``nu`` in (-1, 1/2)
``cubic``         ``g_C11``, ``r12``, ``r44``    ``cubic(1, r12, r44)``, ``r12 = C12/C11`` in
                                                 (-1/2, 1), ``r44 = C44/C11 > 0``
``scaled``        ``g``                          a given tensor (its own scale): one amplitude
================  =============================  ===============================================

The names mean the same in both dimensions (``isotropic``: the ensemble of an isotropic
solid; ``scaled``: the shape of a given tensor with one free scale); their parameters differ
because the 2D Airy ensemble of an isotropic solid does not depend on its Poisson ratio.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from ..notation import notation
from ..predictions import QUARTIC_COEFFICIENTS, Basis, quartic_coefficients, quartic_prediction, stress_correlations
from ..tensors import ElasticTensor
from .base import FitData, Model, NotApplicable, Reported
from .registry import register

__all__ = ["AmplitudeShapeModel", "CubicModel", "GeneralModel", "IsotropicModel", "PoissonIsotropicModel",
           "QuarticModel", "ScaledModel", "ScaledTensorModel", "SquareModel"]


# --------------------------------------------------------------------------- 2D: quartic forms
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
    """A 2D force-balanced prediction ``C = A A / D(q)`` with a parametrised quartic form ``D``."""

    family = "frozen"
    dim = 2

    def quartic_coefficients(self, params: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def predict(self, params: np.ndarray, basis: Basis) -> np.ndarray:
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
    """The stress-only ensemble of an isotropic solid. 2D: ``D = c |q|^4``, one parameter
    ``c = 1/(g Y)`` (the shape is parameter-free); 3D: :class:`PoissonIsotropicModel`."""

    name = "isotropic"
    label = "isotropic"
    configurable = True
    dims = (2, 3)
    param_names = ("c",)
    reported = (Reported("gY", "gY (fitted amplitude)", "gY stderr"),)

    @classmethod
    def for_dim(cls, dim, **options):
        return PoissonIsotropicModel(**options) if dim == 3 else super().for_dim(dim, **options)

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
    """The stress-only shape of a given tensor with one free scale. 2D: ``D = c D_0(q)`` for a
    fixed shape ``D_0`` (``base``), ``c = 1/g`` when ``D_0 = A.S.A`` of independently measured
    elastic constants (:meth:`from_tensor`); 3D: :class:`ScaledTensorModel`."""

    name = "scaled"
    label = "scaled"
    options = ("base", "tensor")
    dims = (2, 3)
    param_names = ("c",)
    reported = (Reported("g", "g (fitted prefactor)", "g stderr"),)

    @classmethod
    def for_dim(cls, dim, **options):
        if dim == 3:
            if options.get("base") is not None:
                raise NotApplicable("model 'scaled' in 3D takes the tensor, not base (a 2D quartic form)")
            return ScaledTensorModel(options.get("tensor"))
        return super().for_dim(dim, **options)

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
    def from_tensor(cls, tensor: ElasticTensor) -> Model:
        """The shape of ``tensor`` with one scale, in the tensor's dimension (2D: ``D_0 = A.S.A``,
        so that the fitted ``1/c`` is ``g``; 3D: :class:`ScaledTensorModel`)."""
        return cls.for_dim(tensor.dim, tensor=tensor)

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


# --------------------------------------------------------------------------- 3D: amplitude x shape
class AmplitudeShapeModel(Model):
    """``C = amplitude x shape(q; shape parameters)``: the amplitude first and linear (``separable``).

    Subclasses set ``amplitude_name``, ``shape_names``, ``shape_bounds`` (open bounds) and
    ``shape_start`` and override :meth:`tensor` (the tensor of the shape parameters, ``C11 = 1``)
    or :meth:`unit` (the prediction at amplitude 1).
    """

    family = "frozen"
    dim = 3
    separable = True
    amplitude_name: ClassVar[str] = "g_C11"
    shape_names: ClassVar[tuple[str, ...]] = ()
    shape_bounds: ClassVar[tuple[tuple[float, float], ...]] = ()
    shape_start: ClassVar[tuple[float, ...]] = ()

    @property
    def param_names(self) -> tuple[str, ...]:  # type: ignore[override]
        return (self.amplitude_name,) + self.shape_names

    @property
    def reported(self) -> tuple[Reported, ...]:  # type: ignore[override]
        return tuple(Reported(n, n, f"{n} stderr") for n in self.param_names)

    @property
    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        lo = [-np.inf] + [b[0] for b in self.shape_bounds]
        hi = [np.inf] + [b[1] for b in self.shape_bounds]
        return np.array(lo, dtype=float), np.array(hi, dtype=float)

    def tensor(self, shape: np.ndarray) -> ElasticTensor:
        """The tensor of the shape parameters, scaled to ``C11 = 1``."""
        raise NotImplementedError

    def unit(self, shape: np.ndarray, basis: Basis) -> np.ndarray:
        """The prediction at amplitude 1, ``basis.shape + (6, 6)``."""
        return stress_correlations(self.tensor(np.asarray(shape, dtype=float)), basis.q)

    def _cached_unit(self, shape: np.ndarray, basis: Basis) -> np.ndarray:
        """:meth:`unit`, remembered for the last few shapes on a basis: a fit that varies the other
        parameters of a sum (white noise, a thermal amplitude) evaluates the same shape many times."""
        key = (id(basis), shape.tobytes())
        cache = self.__dict__.setdefault("_units", {})
        hit = cache.get(key)
        if hit is not None and hit[0] is basis:
            return hit[1]
        unit = self.unit(shape, basis)
        if len(cache) >= 8:
            cache.pop(next(iter(cache)))
        cache[key] = (basis, unit)
        return unit

    def predict(self, params: np.ndarray, basis: Basis) -> np.ndarray:
        params = np.asarray(params, dtype=float)
        out = params[0] * self._cached_unit(params[1:], basis)
        out[basis.at_zero] = np.nan
        return out

    def guess(self, data: FitData) -> tuple[np.ndarray, np.ndarray]:
        """The shape's start, and the amplitude that matches the trace of the diagonal components."""
        shape = np.array(self.shape_start, dtype=float)
        unit = self.unit(shape, data.basis)
        pairs = notation(self.dim).correlation_pairs
        model_trace = np.sum([unit[..., a, a] for a, b in pairs if a == b], axis=0)
        amp = float(np.mean(data.diagonal_trace()) / np.mean(model_trace))
        amp = amp if np.isfinite(amp) and amp > 0 else 1.0
        start = np.concatenate([[amp], shape])
        return start, np.where(start != 0, np.abs(start), 1.0)

    def shape_derived(self, shape: np.ndarray) -> dict[str, float]:
        """Physical quantities of the shape parameters (the Zener ratio ``2 C44 / (C11 - C12)``)."""
        t = self.tensor(np.asarray(shape, dtype=float)).voigt
        return {"zener_ratio": float(2.0 * t[3, 3] / (t[0, 0] - t[0, 1]))}

    def derived(self, params, stderr, covariance):
        shape = np.array([params[n] for n in self.shape_names], dtype=float)
        values = self.shape_derived(shape)
        return values, {k: float("nan") for k in values}


class PoissonIsotropicModel(AmplitudeShapeModel):
    """``isotropic`` in 3D: the stress-only ensemble of an isotropic solid, Poisson ratio ``nu`` free."""

    name = "isotropic"
    label = "isotropic (nu free)"
    dims = (3,)  # this form's; the registered name's are IsotropicModel.dims
    shape_names = ("nu",)
    shape_bounds = ((-0.999, 0.499),)
    shape_start = (0.25,)

    def tensor(self, shape: np.ndarray) -> ElasticTensor:
        nu = float(shape[0])
        r12 = nu / (1.0 - nu)
        return ElasticTensor.cubic(1.0, r12, 0.5 * (1.0 - r12))


@register
class CubicModel(AmplitudeShapeModel):
    """The stress-only ensemble of a cubic solid (axes along the cube edges), ``C12/C11`` and
    ``C44/C11`` free."""

    name = "cubic"
    label = "cubic (C12/C11, C44/C11 free)"
    configurable = True
    dims = (3,)
    shape_names = ("r12", "r44")
    shape_bounds = ((-0.499, 0.999), (1e-3, 10.0))
    shape_start = (0.33, 0.33)

    def tensor(self, shape: np.ndarray) -> ElasticTensor:
        return ElasticTensor.cubic(1.0, float(shape[0]), float(shape[1]))


class ScaledTensorModel(AmplitudeShapeModel):
    """``scaled`` in 3D: the stress-only shape of a given (measured) tensor; the amplitude is ``g`` itself."""

    name = "scaled"
    label = "stress-only, measured tensor, one scale"
    dims = (3,)  # this form's; the registered name's are ScaledModel.dims
    options = ("tensor",)
    amplitude_name = "g"

    def __init__(self, tensor: ElasticTensor | None = None):
        if not isinstance(tensor, ElasticTensor) or tensor.dim != 3:
            raise NotApplicable(f"model {self.name!r} in 3D needs a 3D elastic tensor "
                                "([theory] measure_elastic = true or [theory] elastic_constants)")
        self.given = tensor

    def tensor(self, shape: np.ndarray) -> ElasticTensor:
        return self.given

    def shape_derived(self, shape: np.ndarray) -> dict[str, float]:
        return {}
