"""Fixtures of the theory tests: a seeded generator and a random tensor of the test's dimension.

A test parametrised with ``dim`` (``pytest.mark.parametrize("dim", DIMS)``) that asks for
``random_tensor`` gets a random positive-definite tensor of that dimension.
"""

import numpy as np
import pytest
from theory_cases import random_tensor as _random_tensor


@pytest.fixture
def rng():
    return np.random.default_rng(20261213)


@pytest.fixture
def random_tensor(dim, rng):
    """A random positive-definite tensor of ``dim`` dimensions (oblique in 2D, triclinic in 3D)."""
    return _random_tensor(rng, dim)
