"""The per-dimension table of the estimator (correlation.geometry): its entries agree with the
notation and the mode layouts, the estimator reads every difference from it (no test of the
dimension in its code), and ``q`` is the grid as one ``(..., d)`` array."""

from __future__ import annotations

import ast
import inspect
import re

import numpy as np
import pytest

from stresscorr import Box, Sample
from stresscorr.correlation import AngularProfile, SphericalProfile, StressCorrelation, estimator, wavevectors
from stresscorr.correlation.geometry import GEOMETRIES, PLANES, Circle, Reductions, Sphere, geometry
from stresscorr.correlation.modes import mode_layout
from stresscorr.theory.notation import notation

ONE = {"nthreads": 1}
OPTIONS = Reductions.checked(
    band=(0.0, 1.0), n_theta=12, rings=(0.5, 0.8), ring_half_width=0.1, n_polar=5, n_azimuth=7, planes=PLANES
)


def test_one_geometry_per_dimension_of_the_notation():
    assert tuple(GEOMETRIES) == estimator.DIMENSIONS == (2, 3)
    assert isinstance(geometry(2), Circle) and isinstance(geometry(3), Sphere)
    for d, g in GEOMETRIES.items():
        assert g.dim == d and repr(g) == f"{type(g).__name__}(dim={d})"
        assert g.wavevector_names == ("qx", "qy", "qz")[:d]
        assert mode_layout(6, d, g.layout).kind == g.layout
    assert geometry(2).layout == "full" and geometry(3).layout == "hermitian"
    assert geometry(2).profile_type is AngularProfile and geometry(3).profile_type is SphericalProfile
    with pytest.raises(ValueError, match=re.escape("no correlation geometry for dimension 4; known: [2, 3]")):
        geometry(4)


def test_bins_of_each_dimension():
    circle, sphere = geometry(2), geometry(3)
    assert circle.bins(OPTIONS) == {"band": (12,), 0.5: (12,), 0.8: (12,)}
    assert circle.planes(OPTIONS) == () and not circle.planar
    assert sphere.bins(OPTIONS) == {"band": (5, 7), 0.5: (5, 7), 0.8: (5, 7), **{("plane", n): (12,) for n in PLANES}}
    assert sphere.planes(OPTIONS) == PLANES and sphere.planar
    assert OPTIONS.ring_range(0.05) == (0.0, 0.15000000000000002)


def _compares_the_dimension(node: ast.AST) -> bool:
    """``dim == k``, ``x.dim != k``, ``k == dim`` and the like."""
    if not isinstance(node, ast.Compare):
        return False
    names = [node.left, *node.comparators]
    named = any(isinstance(n, ast.Name) and n.id == "dim" or isinstance(n, ast.Attribute) and n.attr == "dim" for n in names)
    literal = any(isinstance(n, ast.Constant) and isinstance(n.value, int) for n in names)
    return named and literal


def test_the_estimator_holds_no_test_of_the_dimension():
    tree = ast.parse(inspect.getsource(estimator))
    found = [ast.unparse(n) for n in ast.walk(tree) if _compares_the_dimension(n)]
    assert found == []


def _sample(cell: Box, rng: np.random.Generator, n: int = 120) -> Sample:
    stress = rng.normal(size=(n, notation(cell.dim).n_components))
    return Sample(cell.cartesian(rng.uniform(0.0, 1.0, (n, cell.dim))), stress, cell)


@pytest.mark.parametrize(
    "cell",
    [Box((6.0, 5.0)), Box((6.0, 5.0), tilt=(1.5,)), Box((3.0, 4.0, 5.0)), Box((3.0, 4.0, 5.0), tilt=(0.5, -0.4, 0.3))],
    ids=["2d", "2d-tilted", "3d", "3d-tilted"],
)
def test_q_is_the_grid_as_one_array(cell):
    m = 6
    est = StressCorrelation(m, band=None, finufft_opts=ONE).compute(_sample(cell, np.random.default_rng(3)))
    q = est.q
    d = cell.dim
    assert q.shape == (m,) * d + (d,)
    components = wavevectors(cell, m)
    for k, name in enumerate(geometry(d).wavevector_names):
        np.testing.assert_array_equal(q[..., k], components[k])
        np.testing.assert_array_equal(getattr(est, name), components[k])
        np.testing.assert_array_equal(est.wavevectors[k], components[k])
    assert est.q is not est.q  # a new array each time


def test_q_needs_a_sample():
    with pytest.raises(estimator.NotComputedError, match="call compute"):
        StressCorrelation(6).q


def test_a_2d_ensemble_names_its_wavevectors():
    est = StressCorrelation(6, band=None, finufft_opts=ONE).compute(_sample(Box((6.0, 5.0)), np.random.default_rng(0)))
    with pytest.raises(ValueError, match=re.escape("a 2D ensemble has no qz: its wavevectors are (qx, qy)")):
        est.qz
    with pytest.raises(ValueError, match=re.escape("planar cuts are 3D: this ensemble is 2D (see angular_profile)")):
        est.planar_cuts()


def test_binnings_are_built_once_per_grid():
    """Two samples on one box share the binnings; a new box (after a reset) builds its own."""
    rng = np.random.default_rng(5)
    est = StressCorrelation(12, band=(0.0, 1.5), rings=(1.0,), ring_half_width=0.2, finufft_opts=ONE)
    est.compute(_sample(Box((6.0, 5.0)), rng))
    first = est._binnings[1]
    est.compute(_sample(Box((6.0, 5.0)), rng), reset=False)
    assert est._binnings[1] is first
    est.compute(_sample(Box((7.0, 5.0)), rng))
    assert est._binnings[1] is not first
    est.compute(_sample(Box((3.0, 4.0, 5.0)), rng))
    assert est.dim == 3 and set(est._binnings[1].profiles) == {"band", 1.0, *(("plane", n) for n in PLANES)}
