r"""The frozen misfit: the stress of random dilation centres, ``C = v s(n) s(n)^T``.

A quenched solid whose particles do not fit their sites holds the stress of a random
dilational eigenstrain; one stress function per mode (rank one), ``s(n) = K(n) : 1``
(:func:`stresscorr.theory.predictions.misfit_stress`). In 3D it puts the fluctuations on one
direction of the three-dimensional transverse space, where the stress-only ensemble spreads
them over all of it (docs/theory.md); in 2D, for an isotropic solid, it is the Airy form of
the stress-only ensemble, so the models here are the 3D ones:

=====================  ==================================  =========================================
``misfit-isotropic``   ``amplitude``                       ``C = amplitude P_ij P_kl`` (``P`` the
                                                           transverse projector: any Poisson ratio)
``misfit-cubic``       ``amplitude``, ``r12``, ``r44``     ``s(n)`` of ``cubic(1, r12, r44)``
``misfit-scaled``      ``misfit_variance``                 ``s(n)`` of a given tensor; the amplitude
                                                           is the variance of the dilational
                                                           eigenstrain times the volume
=====================  ==================================  =========================================
"""

from __future__ import annotations

import numpy as np

from ..predictions import Basis, misfit_stress, misfit_stress_correlations
from ..tensors import ElasticTensor
from .base import NotApplicable
from .registry import register
from .stress_only import AmplitudeShapeModel

__all__ = ["MisfitCubicModel", "MisfitIsotropicModel", "MisfitScaledModel"]


@register
class MisfitIsotropicModel(AmplitudeShapeModel):
    """Random dilation centres in an isotropic solid: ``C = amplitude P_ij P_kl`` (no shape parameter)."""

    name = "misfit-isotropic"
    label = "misfit (dilation centres), isotropic"
    configurable = True
    dims = (3,)
    amplitude_name = "amplitude"

    def tensor(self, shape: np.ndarray) -> ElasticTensor:
        return ElasticTensor.cubic(1.0, 1.0 / 3.0, 1.0 / 3.0)  # any isotropic tensor: the shape is P P

    def unit(self, shape: np.ndarray, basis: Basis) -> np.ndarray:
        s = misfit_stress(self.tensor(shape), basis.q)  # c P(n), one constant c for every direction
        s = s / misfit_stress(self.tensor(shape), np.array([0.0, 0.0, 1.0]))[0]  # = P: P_xx at n = z is 1
        return s[..., :, None] * s[..., None, :]

    def shape_derived(self, shape: np.ndarray) -> dict[str, float]:
        return {}


@register
class MisfitCubicModel(AmplitudeShapeModel):
    """Random dilation centres in a cubic solid: ``C = amplitude s(n) s(n)^T``, ``s = K(n):1`` of
    ``cubic(1, r12, r44)``."""

    name = "misfit-cubic"
    label = "misfit (dilation centres), cubic"
    configurable = True
    dims = (3,)
    amplitude_name = "amplitude"
    shape_names = ("r12", "r44")
    shape_bounds = ((-0.499, 0.999), (1e-3, 10.0))
    shape_start = (0.33, 0.33)

    def tensor(self, shape: np.ndarray) -> ElasticTensor:
        return ElasticTensor.cubic(1.0, float(shape[0]), float(shape[1]))

    def unit(self, shape: np.ndarray, basis: Basis) -> np.ndarray:
        return misfit_stress_correlations(self.tensor(shape), basis.q)


@register
class MisfitScaledModel(AmplitudeShapeModel):
    """The misfit shape of a given (measured) tensor: ``C = v s(n) s(n)^T``, ``v`` the variance of the
    dilational eigenstrain times the volume (strain^2 x volume)."""

    name = "misfit-scaled"
    label = "misfit, measured tensor, one scale"
    dims = (3,)
    options = ("tensor",)
    amplitude_name = "misfit_variance"

    def __init__(self, tensor: ElasticTensor | None = None):
        if not isinstance(tensor, ElasticTensor) or tensor.dim != 3:
            raise NotApplicable(f"model {self.name!r} needs a 3D elastic tensor "
                                "([theory] measure_elastic = true or [theory] elastic_constants)")
        self.given = tensor

    def tensor(self, shape: np.ndarray) -> ElasticTensor:
        return self.given

    def unit(self, shape: np.ndarray, basis: Basis) -> np.ndarray:
        return misfit_stress_correlations(self.given, basis.q)

    def shape_derived(self, shape: np.ndarray) -> dict[str, float]:
        return {}
