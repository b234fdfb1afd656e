"""RunningStats: streaming mean/stderr equal numpy's; merging equals one accumulation."""

import pickle

import numpy as np
import pytest

from stresscorr import Sample
from stresscorr.correlation import RunningStats, StressCorrelation


def test_running_stats_equal_numpy():
    rng = np.random.default_rng(0)
    data = rng.normal(3.0, 2.0, size=(7, 4, 5))
    st = RunningStats((4, 5))
    assert np.all(np.isnan(st.mean))
    for x in data:
        st.push(x)
    np.testing.assert_allclose(st.mean, data.mean(axis=0), rtol=1e-13)
    np.testing.assert_allclose(st.variance, data.var(axis=0, ddof=1), rtol=1e-12)
    np.testing.assert_allclose(st.stderr, data.std(axis=0, ddof=1) / np.sqrt(7), rtol=1e-12)


@pytest.mark.parametrize("split", [0, 1, 3, 6])
def test_merge_equals_one_accumulation(split):
    rng = np.random.default_rng(split)
    data = rng.normal(1e3, 1.0, size=(6, 3))  # large mean: checks the stable update
    a, b, full = RunningStats((3,)), RunningStats((3,)), RunningStats((3,))
    for k, x in enumerate(data):
        (a if k < split else b).push(x)
        full.push(x)
    a.merge(b)
    assert a.n == 6
    np.testing.assert_allclose(a.mean, full.mean, rtol=1e-14)
    np.testing.assert_allclose(a.variance, full.variance, rtol=1e-9)


def test_one_sample_has_nan_errors_and_bad_shapes_are_refused():
    st = RunningStats((2,))
    st.push(np.array([1.0, 2.0]))
    assert np.all(np.isnan(st.stderr))
    with pytest.raises(ValueError, match=r"expected an array of shape \(2,\), got \(3,\)"):
        st.push(np.zeros(3))
    with pytest.raises(ValueError, match=r"cannot merge statistics of shape \(3,\) into shape \(2,\)"):
        st.merge(RunningStats((3,)))
    with pytest.raises(TypeError, match="can only merge another RunningStats, got list"):
        st.merge([])


def test_estimator_pickles_for_other_processes():
    rng = np.random.default_rng(1)
    s = Sample(rng.uniform(0, 5, (200, 2)), rng.normal(size=(200, 3)), (5.0, 5.0))
    est = StressCorrelation(12, band=None).compute(s)
    clone = pickle.loads(pickle.dumps(est))
    np.testing.assert_array_equal(clone.mean, est.mean)
    clone.compute(s, reset=False)  # the finufft plan is rebuilt after unpickling
    est.merge(clone)
    assert est.n_samples == 3
