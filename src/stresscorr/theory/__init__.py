"""Elasticity theory of stress-stress correlations in 2D solids.

See :mod:`stresscorr.theory.predictions` for the derivation and the conventions, and
:mod:`stresscorr.theory.notation` for the Voigt / Mandel factors.
"""

from .notation import COMPONENT_LABELS, COMPONENTS
from .predictions import (
    airy_correlator,
    airy_vector,
    angular_profiles,
    isotropic_prefactor,
    square_correlations,
    stress_correlations,
    triangular_correlations,
)
from .tensors import ElasticTensor

__all__ = [
    "COMPONENTS",
    "COMPONENT_LABELS",
    "ElasticTensor",
    "airy_correlator",
    "airy_vector",
    "angular_profiles",
    "isotropic_prefactor",
    "square_correlations",
    "stress_correlations",
    "triangular_correlations",
]
