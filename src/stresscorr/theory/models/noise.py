"""White noise: a ``q``-independent term ``N_ab`` at every ``q != 0``, any dimension.

The correlations of stresses that are *not* force balanced (errors of solved photoelastic
forces, say): ``C = frozen + N``. One parameter per stored correlation of the dimension
(6 in 2D, 21 in 3D), named ``noise_<component>``. A tensor implies none (zeros).
"""

from __future__ import annotations

import numpy as np

from ..notation import notation
from .base import Model, Reported
from .registry import register

__all__ = ["NoiseModel"]


@register
class NoiseModel(Model):
    """A white (q-independent) term ``N_ab`` at every ``q != 0``: one parameter per stored component."""

    name = "noise"
    label = "white noise"
    options = ("dim",)
    dims = (2, 3)

    def __init__(self, dim: int = 2):
        self.dim = int(dim)
        names = notation(self.dim).correlation_names
        self.param_names = tuple(f"noise_{n}" for n in names)
        self.reported = tuple(Reported(f"noise_{n}", f"white noise {n}") for n in names)

    @classmethod
    def for_dim(cls, dim, **options):
        options.pop("dim", None)
        return cls(dim=dim)

    def guess(self, data):
        return np.zeros(self.n_params), np.full(self.n_params, np.median(np.abs(data.values)) or 1.0)

    def predict(self, params, basis):
        n = self.n_components
        N = np.empty((n, n))
        for value, (a, b) in zip(params, notation(self.dim).correlation_pairs):
            N[a, b] = N[b, a] = value
        out = np.array(np.broadcast_to(N, basis.shape + (n, n)))
        out[basis.at_zero] = np.nan
        return out

    def parameters_for(self, tensor, *, g=1.0):
        return np.zeros(self.n_params)
