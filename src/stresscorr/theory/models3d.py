r"""Models of the 3D stress correlations that a fit adjusts to measured band modes.

The stress-only ensemble restricted to divergence-free stresses (:func:`stresscorr.theory.stress_correlations`
in 3D, docs/theory.md) predicts ``C(q) = g [P S P]^+`` in Mandel form on the three-dimensional
space of transverse stresses at ``q`` (``S`` the compliance). Scaling the stiffness by ``s``
scales the prediction by ``s``, so a measurement fixes the **shape** of the tensor (its ratios)
and one amplitude ``g C11`` (stress^2 x volume), not ``g`` and the tensor separately. The models:

================  =============================  ===============================================
name              parameters                     tensor (C11 = 1)
================  =============================  ===============================================
``isotropic``     ``g_C11``, ``nu``              isotropic, Poisson ratio ``nu`` in (-1, 1/2)
``cubic``         ``g_C11``, ``r12``, ``r44``    ``cubic(1, r12, r44)``, ``r12 = C12/C11`` in
                                                 (-1/2, 1), ``r44 = C44/C11 > 0``
``scaled``        ``g``                          a given tensor (its own scale): one amplitude
================  =============================  ===============================================

Each model knows its parameters, their bounds and starting values, its prediction at wavevectors
``q`` (``(n, 3)``) in the 21 stored components (storage order of ``notation(3)``), and its
derived quantities (the Zener ratio ``A = 2 C44 / (C11 - C12)``, 1 for an isotropic solid).
Because the prediction is linear in the amplitude, the fit (:mod:`stresscorr.comparison3d`)
solves for it in closed form and searches the shape parameters only.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .notation import notation
from .predictions import misfit_stress, misfit_stress_correlations, stress_correlations
from .tensors3d import ElasticTensor3D

__all__ = ["MODELS_3D", "CubicModel3D", "IsotropicModel3D", "MisfitCubicModel3D", "MisfitIsotropicModel3D", "Model3D",
           "ScaledMisfitModel3D", "ScaledModel3D", "get_model_3d"]

_PAIRS = notation(3).correlation_pairs
_ROWS = np.array([i for i, _ in _PAIRS])
_COLS = np.array([j for _, j in _PAIRS])


def stored(C: np.ndarray) -> np.ndarray:
    """``(..., 6, 6)`` correlations as their 21 stored components ``(..., 21)``."""
    return C[..., _ROWS, _COLS]


class Model3D:
    """A 3D model: ``amplitude x shape(shape parameters)`` (module docstring)."""

    name: ClassVar[str]
    label: ClassVar[str]
    #: Name of the amplitude parameter and of the shape parameters.
    amplitude_name: ClassVar[str] = "g_C11"
    shape_names: ClassVar[tuple[str, ...]] = ()
    #: ``(lower, upper)`` of each shape parameter (open bounds).
    shape_bounds: ClassVar[tuple[tuple[float, float], ...]] = ()
    #: Starting values of the shape parameters.
    shape_start: ClassVar[tuple[float, ...]] = ()

    @property
    def param_names(self) -> tuple[str, ...]:
        return (self.amplitude_name,) + self.shape_names

    @property
    def n_params(self) -> int:
        return 1 + len(self.shape_names)

    def tensor(self, shape: np.ndarray) -> ElasticTensor3D:
        """The tensor of the shape parameters, scaled to ``C11 = 1``."""
        raise NotImplementedError

    def unit_prediction(self, q: np.ndarray, shape: np.ndarray) -> np.ndarray:
        """The prediction at amplitude 1, ``(n, 21)``, at wavevectors ``q`` ``(n, 3)``."""
        q = np.asarray(q, dtype=float)
        return stored(stress_correlations(self.tensor(np.asarray(shape, dtype=float)), q[:, 0], q[:, 1], q[:, 2]))

    def derived(self, shape: np.ndarray) -> dict[str, float]:
        """Physical quantities of the shape parameters (the Zener ratio)."""
        t = self.tensor(np.asarray(shape, dtype=float)).voigt
        return {"zener_ratio": float(2.0 * t[3, 3] / (t[0, 0] - t[0, 1]))}


class IsotropicModel3D(Model3D):
    name = "isotropic"
    label = "isotropic (nu free)"
    shape_names = ("nu",)
    shape_bounds = ((-0.999, 0.499),)
    shape_start = (0.25,)

    def tensor(self, shape: np.ndarray) -> ElasticTensor3D:
        nu = float(shape[0])
        r12 = nu / (1.0 - nu)
        return ElasticTensor3D.cubic(1.0, r12, 0.5 * (1.0 - r12))


class CubicModel3D(Model3D):
    name = "cubic"
    label = "cubic (C12/C11, C44/C11 free)"
    shape_names = ("r12", "r44")
    shape_bounds = ((-0.499, 0.999), (1e-3, 10.0))
    shape_start = (0.33, 0.33)

    def tensor(self, shape: np.ndarray) -> ElasticTensor3D:
        return ElasticTensor3D.cubic(1.0, float(shape[0]), float(shape[1]))


@dataclass(frozen=True)
class ScaledModel3D(Model3D):
    """The stress-only shape of a given (measured) tensor; the amplitude is ``g`` itself."""

    given: ElasticTensor3D
    name: ClassVar[str] = "scaled"
    label: ClassVar[str] = "stress-only, measured tensor, one scale"
    amplitude_name: ClassVar[str] = "g"

    def tensor(self, shape: np.ndarray) -> ElasticTensor3D:
        return self.given

    def derived(self, shape: np.ndarray) -> dict[str, float]:
        return {}


@dataclass(frozen=True)
class ScaledMisfitModel3D(ScaledModel3D):
    """The misfit shape of a given (measured) tensor: ``C = v s(n) s(n)^T``, ``v`` the variance of the
    dilational eigenstrain times the volume (strain^2 x volume)."""

    name: ClassVar[str] = "misfit-scaled"
    label: ClassVar[str] = "misfit, measured tensor, one scale"
    amplitude_name: ClassVar[str] = "misfit_variance"

    def unit_prediction(self, q: np.ndarray, shape: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        return stored(misfit_stress_correlations(self.given, q[:, 0], q[:, 1], q[:, 2]))


class MisfitIsotropicModel3D(Model3D):
    """Random dilation centres in an isotropic solid: ``C = amplitude P_ij P_kl`` (no shape parameter)."""

    name = "misfit-isotropic"
    label = "misfit (dilation centres), isotropic"
    amplitude_name = "amplitude"

    def tensor(self, shape: np.ndarray) -> ElasticTensor3D:
        return ElasticTensor3D.cubic(1.0, 1.0 / 3.0, 1.0 / 3.0)  # any isotropic tensor: the shape is P P

    def unit_prediction(self, q: np.ndarray, shape: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        s = misfit_stress(self.tensor(shape), q[:, 0], q[:, 1], q[:, 2])
        s = s / np.max(np.abs(s[:, :3]), axis=1, keepdims=True).clip(1e-300)  # = P: P_xx at n = z is 1
        return stored(s[:, :, None] * s[:, None, :])

    def derived(self, shape: np.ndarray) -> dict[str, float]:
        return {}


class MisfitCubicModel3D(Model3D):
    """Random dilation centres in a cubic solid: ``C = amplitude s(n) s(n)^T``, ``s = K(n):1`` of
    ``cubic(1, r12, r44)``."""

    name = "misfit-cubic"
    label = "misfit (dilation centres), cubic"
    amplitude_name = "amplitude"
    shape_names = ("r12", "r44")
    shape_bounds = ((-0.499, 0.999), (1e-3, 10.0))
    shape_start = (0.33, 0.33)

    def tensor(self, shape: np.ndarray) -> ElasticTensor3D:
        return ElasticTensor3D.cubic(1.0, float(shape[0]), float(shape[1]))

    def unit_prediction(self, q: np.ndarray, shape: np.ndarray) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        return stored(misfit_stress_correlations(self.tensor(shape), q[:, 0], q[:, 1], q[:, 2]))


#: The free-shape 3D models by name (``[theory] models_3d`` chooses among them).
MODELS_3D: dict[str, type[Model3D]] = {m.name: m for m in (IsotropicModel3D, CubicModel3D, MisfitIsotropicModel3D,
                                                             MisfitCubicModel3D)}


def get_model_3d(name: str) -> Model3D:
    if name not in MODELS_3D:
        raise ValueError(f"unknown 3D model {name!r}; choose one of {', '.join(MODELS_3D)}")
    return MODELS_3D[name]()
