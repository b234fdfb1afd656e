"""Property-based tests (hypothesis): the estimator, the Sample constructor and the theory.

(a) Estimator: for random particles in a random box, ``StressCorrelation.compute`` either
    refuses the sample with ValueError/TypeError or returns a map that is finite, symmetric
    in its component indices, non-negative on the diagonal, even in ``q`` (``C(q) = C(-q)``:
    the field is real) and zero at ``q = 0``; one particle gives white noise
    ``a^2 sigma_a sigma_b / A`` at every mode; ``mean="particle"`` leaves no weight at
    ``q = 0``; the map is quadratic in the stress and invariant under translations of a
    periodic sample.
(b) Sample: random arrays (wrong shapes, NaN, inf, booleans, strings, None) for one
    argument raise only ValueError/TypeError whose message names that argument.
(c) Theory: for random positive-definite tensors the prediction is transverse and
    rotation covariant (the example-based versions are in tests/theory/).

Grid order (see :mod:`stresscorr.correlation.fourier`): ``indexing='ij'``, ``q = 0`` at
``[M//2, M//2]``; index ``i`` is mode ``n = i - M//2``, so ``-n`` is index ``2 (M//2) - i``;
for even ``M`` the mode ``-M/2`` (index 0) has no partner and is left out of the check.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from stresscorr import Sample
from stresscorr.correlation import StressCorrelation
from stresscorr.theory import ElasticTensor, stress_correlations
from stresscorr.theory import notation as nt

pytestmark = pytest.mark.fuzz

FINITE = {"allow_nan": False, "allow_infinity": False}
#: ``STRESSCORR_HYPOTHESIS_SCALE=20`` multiplies every example count, for the deep search by hand
#: (tests/conftest.py: ``STRESSCORR_HYPOTHESIS_SCALE=20 python -m pytest -m fuzz``).
SCALE = float(os.environ.get("STRESSCORR_HYPOTHESIS_SCALE", "1"))


def examples(n: int) -> int:
    return max(1, int(n * SCALE))


# ---------------------------------------------------------------- (a) the estimator
def estimator(*args, **kwargs) -> StressCorrelation:
    """One finufft thread: these grids are tiny, and thread start-up would dominate."""
    return StressCorrelation(*args, finufft_opts={"nthreads": 1}, **kwargs)


@st.composite
def samples(draw, *, max_n: int = 30, periodic=None) -> Sample:
    """A random sample: N in [1, max_n], box and origin, positions inside, stresses and areas."""
    n = draw(st.integers(1, max_n))
    box = (draw(st.floats(0.5, 50.0)), draw(st.floats(0.5, 50.0)))
    origin = (draw(st.floats(-20.0, 20.0)), draw(st.floats(-20.0, 20.0)))
    frac = draw(hnp.arrays(float, (n, 2), elements=st.floats(0.0, 1.0, exclude_max=True)))
    positions = np.asarray(origin) + frac * np.asarray(box)
    # keep rounding from pushing a particle past the upper face
    positions = np.minimum(positions, np.asarray(origin) + np.asarray(box))
    stress = draw(hnp.arrays(float, (n, 3), elements=st.floats(-1e3, 1e3, **FINITE)))
    areas = draw(st.none() | hnp.arrays(float, (n,), elements=st.floats(1e-2, 1e2)))
    is_periodic = draw(st.booleans()) if periodic is None else periodic
    return Sample(positions, stress, box, areas=areas, periodic=is_periodic, origin=origin)


def estimators():
    return st.builds(
        lambda m, mean, window, band: estimator(m, mean=mean, window=window, band=band),
        st.integers(2, 12),
        st.sampled_from(["field", "particle"]),
        st.sampled_from([None, "hann", ("tukey", 0.5)]),
        st.sampled_from([None, (0.0, 1.0), (0.5, 2.0)]),
    )


def minus_q(c: np.ndarray, m: int) -> tuple[np.ndarray, np.ndarray]:
    """``(C(q), C(-q))`` on the modes that have a partner."""
    lo = 1 if m % 2 == 0 else 0
    idx = np.arange(lo, m)
    partner = 2 * (m // 2) - idx
    return c[np.ix_(idx, idx)], c[np.ix_(partner, partner)]


def weight_scale(est: StressCorrelation, s: Sample) -> np.ndarray:
    """``W_a W_b / A``: the size of C that finufft's eps is relative to."""
    _, weights, area = est._weights(s)
    w = np.abs(weights).sum(axis=0)
    return np.outer(w, w) / area


@settings(max_examples=examples(60), deadline=None)
@given(est=estimators(), s=samples())
def test_estimator_map_invariants(est, s):
    try:
        est.compute(s)
    except (ValueError, TypeError):
        return  # refused (e.g. grid too coarse for the band): allowed, with a message
    m = est.n_modes
    c = est.mean
    assert c.shape == (m, m, 3, 3)
    assert np.all(np.isfinite(c))
    np.testing.assert_array_equal(c, np.swapaxes(c, -1, -2))
    assert np.all(np.diagonal(c, axis1=-2, axis2=-1) >= 0)
    np.testing.assert_array_equal(c[m // 2, m // 2], 0.0)
    plus, minus = minus_q(c, m)
    np.testing.assert_allclose(plus, minus, rtol=0, atol=1e-7 * weight_scale(est, s).max() + 1e-300)
    assert np.all(np.isnan(est.stderr))  # one sample: no error bar


@settings(max_examples=examples(40), deadline=None)
@given(s=samples(max_n=1, periodic=True), m=st.integers(2, 10))
def test_one_particle_is_white_noise(s, m):
    """``|F(q)|^2 = a^2 sigma_a sigma_b`` at every mode: C flat at ``a^2 sigma sigma^T / A``."""
    c = estimator(m, band=None).compute(s).mean
    a, sigma = s.areas[0], s.stress[0]
    flat = a * a * np.outer(sigma, sigma) / s.box_area
    mask = np.ones((m, m), bool)
    mask[m // 2, m // 2] = False
    np.testing.assert_allclose(c[mask], np.broadcast_to(flat, c[mask].shape), rtol=1e-6, atol=1e-9 * np.abs(flat).max() + 1e-300)


@settings(max_examples=examples(40), deadline=None)
@given(s=samples(), m=st.integers(2, 10), window=st.sampled_from([None, "hann"]))
def test_zero_mode_is_the_total_weight(s, m, window):
    """``F(0) = sum_p w_p a_p sigma_p`` with ``mean="field"`` and 0 with ``mean="particle"``."""
    c = m // 2
    field = estimator(m, window=window, band=None)
    particle = estimator(m, window=window, mean="particle", band=None)
    try:
        f_field = field.fourier_stress(s)[:, c, c]
        f_particle = particle.fourier_stress(s)[:, c, c]
    except ValueError:
        assume(False)  # e.g. a window that is zero at every particle
    _, weights, _ = field._weights(s)
    scale = np.abs(weights).sum(axis=0)
    np.testing.assert_allclose(f_field, weights.sum(axis=0), rtol=0, atol=1e-8 * scale.max() + 1e-300)
    np.testing.assert_allclose(f_particle, 0.0, atol=1e-8 * scale.max() + 1e-300)


@settings(max_examples=examples(30), deadline=None)
@given(s=samples(periodic=True), m=st.integers(2, 10), factor=st.floats(-10.0, 10.0), shift=st.tuples(st.floats(-1, 1), st.floats(-1, 1)))
def test_quadratic_in_stress_and_translation_invariant(s, m, factor, shift):
    est = estimator(m, band=None)
    c = est.compute(s).mean
    scale = weight_scale(est, s).max()
    scaled = Sample(s.positions, factor * s.stress, s.box, areas=s.areas, origin=s.origin)
    np.testing.assert_allclose(
        estimator(m, band=None).compute(scaled).mean, factor**2 * c, rtol=1e-6, atol=1e-7 * factor**2 * scale + 1e-300
    )
    lo, box = np.asarray(s.origin), np.asarray(s.box)
    moved = lo + np.mod(s.positions - lo + np.asarray(shift) * box, box)
    moved = np.where(moved >= lo + box, lo, moved)
    translated = Sample(moved, s.stress, s.box, areas=s.areas, origin=s.origin)
    np.testing.assert_allclose(estimator(m, band=None).compute(translated).mean, c, rtol=0, atol=1e-7 * scale + 1e-300)


# ---------------------------------------------------------------- (b) the Sample constructor
def bad_values():
    """Anything: arrays of random shape and dtype (NaN, inf, negative...), scalars, None, strings."""
    shapes = hnp.array_shapes(min_dims=0, max_dims=3, min_side=0, max_side=4)
    return st.one_of(
        hnp.arrays(float, shapes, elements=st.floats(allow_nan=True, allow_infinity=True)),
        hnp.arrays(np.int64, shapes, elements=st.integers(-5, 5)),
        hnp.arrays(bool, shapes),
        hnp.arrays(complex, st.just((3, 2))),
        st.none(),
        st.text(max_size=3),
        st.floats(),
        st.lists(st.lists(st.floats(), max_size=3), max_size=3),
    )


VALID = {
    "positions": np.array([[0.5, 0.5], [1.5, 1.0], [0.1, 1.9]]),
    "stress": np.array([[1.0, 2.0, 0.5], [-1.0, 0.0, 0.1], [0.3, 0.3, 0.3]]),
    "box": (2.0, 2.0),
    "areas": np.array([1.0, 1.5, 1.5]),
    "radii": np.array([0.2, 0.3, 0.25]),
    "origin": (0.0, 0.0),
}


@settings(max_examples=examples(150), deadline=None)
@given(name=st.sampled_from(sorted(VALID)), value=bad_values())
# Found by the search (CI, 2026-12-15): a 3D box for 2D positions was refused by a message
# that named the positions only, not the box whose three lengths set the dimension.
@example(name="box", value=np.array([1.0, 1.0, 1.0]))
def test_sample_rejects_bad_arrays_by_name(name, value):
    kwargs = dict(VALID)
    kwargs[name] = value
    try:
        s = Sample(kwargs.pop("positions"), kwargs.pop("stress"), kwargs.pop("box"), **kwargs)
    except (ValueError, TypeError) as err:
        # the message names the argument (the 'box' and 'origin' of a particle outside the box)
        assert name in str(err), f"{name}: {err}"
        return
    # accepted: then the value was valid and is stored as given
    if value is None:
        assert name in ("areas", "radii")  # the optional arrays
        return
    stored = getattr(s, name)
    np.testing.assert_array_equal(np.asarray(stored, dtype=float), np.asarray(value, dtype=float))


@settings(max_examples=examples(40), deadline=None)
@given(periodic=st.none() | st.text(max_size=2) | st.integers() | st.floats(), metadata=st.none() | st.lists(st.integers(), max_size=2))
def test_sample_rejects_non_bool_periodic_and_non_dict_metadata(periodic, metadata):
    with pytest.raises(TypeError, match="periodic must be True or False"):
        Sample(VALID["positions"], VALID["stress"], VALID["box"], periodic=periodic)
    with pytest.raises(TypeError, match="metadata must be a dict"):
        Sample(VALID["positions"], VALID["stress"], VALID["box"], metadata=metadata)


# ---------------------------------------------------------------- (c) theory
@st.composite
def pd_tensors(draw) -> ElasticTensor:
    """A random positive-definite Mandel matrix ``B B^T + d I`` (condition number <~ 1e3)."""
    b = draw(hnp.arrays(float, (3, 3), elements=st.floats(-2.0, 2.0)))
    d = draw(st.floats(0.05, 2.0))
    return ElasticTensor(b @ b.T + d * np.eye(3))


def wavevectors():
    return hnp.arrays(float, (2, 8), elements=st.floats(-10.0, 10.0)).filter(
        lambda q: np.all(np.hypot(q[0], q[1]) > 1e-3)
    )


@settings(max_examples=examples(60), deadline=None)
@given(tensor=pd_tensors(), q=wavevectors(), g=st.floats(1e-3, 1e3))
def test_prediction_is_transverse(tensor, q, g):
    C = stress_correlations(tensor, q.T, g=g)
    for k in range(q.shape[1]):
        qx, qy = q[0, k], q[1, k]
        divergence = np.array([[qx, 0.0, qy], [0.0, qy, qx]])  # (B s)_j = q_i sigma_ij, s = (xx, yy, xy)
        scale = np.abs(C[k]).max() * np.hypot(qx, qy)
        np.testing.assert_allclose(divergence @ C[k], 0.0, atol=1e-10 * scale)
    np.testing.assert_allclose(C, np.swapaxes(C, -1, -2), rtol=0, atol=0)
    assert np.all(np.diagonal(C, axis1=-2, axis2=-1) >= 0)


@settings(max_examples=examples(60), deadline=None)
@given(tensor=pd_tensors(), q=wavevectors(), phi=st.floats(-np.pi, np.pi))
def test_prediction_is_rotation_covariant(tensor, q, phi):
    """``C'(q) = T C(R^T q) T^T`` for the material rotated by ``phi``."""
    R, T = nt.rotation_matrix(phi), nt.stress_rotation_matrix(phi)
    q_back = R.T @ q
    expected = T @ stress_correlations(tensor, q_back.T) @ T.T
    got = stress_correlations(tensor.rotated(phi), q.T)
    np.testing.assert_allclose(got, expected, rtol=1e-8, atol=1e-9 * np.abs(expected).max())
