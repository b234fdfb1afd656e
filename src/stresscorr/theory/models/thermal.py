r"""The thermal (Boltzmann, harmonic) ensemble: ``C = k_B T V B (B^T V B)^-1 B^T V``, any dimension.

The stress correlations of a harmonic solid at temperature ``T``
(:func:`stresscorr.theory.ensembles.thermal_stress_correlations`): fixed by the (phonon)
stiffness and ``k_B T`` with no free parameter (``thermal``), or with its amplitude free
(``thermal_free``). Both need a tensor, whose dimension is the model's.
"""

from __future__ import annotations

import numpy as np

from ..notation import notation
from ..predictions import Basis
from ..tensors import ElasticTensor
from .base import FitData, Model, NotApplicable, Reported
from .registry import register

__all__ = ["FreeThermalModel", "ThermalModel"]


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
    dims = (2, 3)

    @classmethod
    def for_dim(cls, dim, **options):
        model = super().for_dim(dim, **options)
        if model.dim != dim:
            raise NotApplicable(f"model {cls.name!r} for {dim}D data needs a {dim}D tensor, got a {model.dim}D one")
        return model

    @property
    def dim(self) -> int:  # type: ignore[override]
        return self.tensor.dim

    def _shape(self, basis: Basis) -> np.ndarray:
        from ..ensembles import thermal_stress_correlations

        cached = self.__dict__.get("_cache")
        if cached is not None and cached[0] is basis:
            return cached[1]
        shape = thermal_stress_correlations(self.tensor, basis.q, kT=1.0)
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

    def guess(self, data: FitData):
        trace = data.diagonal_trace()
        shape = self._shape(data.basis)
        model_trace = np.sum([shape[..., a, a] for a in range(notation(self.dim).n_components)], axis=0)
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
