"""Models of the stress correlations ``C_ab(q)`` that a fit adjusts to measured maps, in 2D and 3D.

One protocol (:mod:`.base`: :class:`Model`, sums, families), one registry (:mod:`.registry`:
:data:`MODELS`, :func:`get_model`, :func:`config_choices`), and the models by ensemble:
:mod:`.stress_only` (the frozen, force-balanced stress-only ensemble: ``isotropic``, ``square``,
``general``, ``cubic``, ``scaled``), :mod:`.misfit` (the frozen stress of random dilation
centres: ``misfit-isotropic``, ``misfit-cubic``, ``misfit-scaled``), :mod:`.thermal`
(``thermal``, ``thermal_free``) and :mod:`.noise` (``noise``). Each model declares the
dimensions it applies to (``dims``).
"""

from .base import FAMILIES, FitData, Model, NotApplicable, Reported, SumModel, families, family_label
from .registry import MODELS, applicable, build_model, check_config_name, config_choices, from_config, get_model, register
from .stress_only import (AmplitudeShapeModel, CubicModel, GeneralModel, IsotropicModel, PoissonIsotropicModel,
                          QuarticModel, ScaledModel, ScaledTensorModel, SquareModel)
from .misfit import MisfitCubicModel, MisfitIsotropicModel, MisfitScaledModel
from .noise import NoiseModel
from .thermal import FreeThermalModel, ThermalModel

__all__ = [
    "FAMILIES",
    "MODELS",
    "AmplitudeShapeModel",
    "CubicModel",
    "FitData",
    "FreeThermalModel",
    "GeneralModel",
    "IsotropicModel",
    "MisfitCubicModel",
    "MisfitIsotropicModel",
    "MisfitScaledModel",
    "Model",
    "NoiseModel",
    "NotApplicable",
    "PoissonIsotropicModel",
    "QuarticModel",
    "Reported",
    "ScaledModel",
    "ScaledTensorModel",
    "SquareModel",
    "SumModel",
    "ThermalModel",
    "applicable",
    "build_model",
    "check_config_name",
    "config_choices",
    "families",
    "family_label",
    "from_config",
    "get_model",
    "register",
]
