"""Elasticity theory of stress-stress correlations in 2D and 3D solids.

See :mod:`stresscorr.theory.predictions` for the derivation and the conventions (the one
place where the Airy vector is built, and the 3D restriction to divergence-free stresses),
:mod:`stresscorr.theory.ensembles` for the thermal and frozen ensembles in any dimension,
:mod:`stresscorr.theory.models` for the models a fit adjusts (registry ``MODELS``), and
:mod:`stresscorr.theory.notation` for the Voigt / Mandel factors.
"""

from .models import MODELS, Model, get_model
from .notation import COMPONENT_LABELS, COMPONENTS
from .predictions import (
    Basis,
    airy_correlator,
    airy_vector,
    angular_profiles,
    isotropic_prefactor,
    isotropic_stress_correlations,
    quartic_coefficients,
    quartic_correlations,
    square_correlations,
    stress_correlations,
    transverse_projector,
    transverse_stress_correlations,
    triangular_correlations,
)
from .tensors import ElasticTensor

__all__ = [
    "COMPONENTS",
    "COMPONENT_LABELS",
    "MODELS",
    "Basis",
    "ElasticTensor",
    "Model",
    "airy_correlator",
    "airy_vector",
    "angular_profiles",
    "get_model",
    "isotropic_prefactor",
    "isotropic_stress_correlations",
    "quartic_coefficients",
    "quartic_correlations",
    "square_correlations",
    "stress_correlations",
    "transverse_projector",
    "transverse_stress_correlations",
    "triangular_correlations",
]
