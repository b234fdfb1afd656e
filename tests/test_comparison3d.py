"""The 3D comparison: bins on the sphere, the fit of the tensor's shape, model choice, jackknife, null."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent / "correlation"))
from corr_helpers import field_sample_3d, theory_amplitude_3d  # noqa: E402

from stresscorr import Sample  # noqa: E402
from stresscorr.analysis3d import Analysis3DResult, analyze_samples_3d, band_modes  # noqa: E402
from stresscorr.comparison3d import MODES_PER_BIN, compare_3d, sphere_bins  # noqa: E402
from stresscorr.theory import ElasticTensor3D  # noqa: E402

ANALYSIS = {"n_modes": 12, "eps": 1e-9, "mean": "field", "q_band": [0.0, 2.6], "n_theta": 12,
            "window": "auto", "source": "particles"}


def _ensemble(tensor, n_samples=10, n=12, seed=3, g=1.0):
    box = (12.0, 12.0, 12.0)
    A = theory_amplitude_3d(tensor, n, box, g)
    rng = np.random.default_rng(seed)
    return [field_sample_3d(A, n, box, rng) for _ in range(n_samples)]


@pytest.fixture(scope="module")
def cubic_result():
    tensor = ElasticTensor3D.cubic(5.0, 1.5, 0.6)  # r12 = 0.3, r44 = 0.12, Zener 0.34
    return analyze_samples_3d(_ensemble(tensor), ANALYSIS, progress=False)


def test_band_modes_hold_one_of_each_pair():
    rng = np.random.default_rng(0)
    q = np.meshgrid(*(np.arange(-4, 4) * 0.5,) * 3, indexing="ij")
    modes = band_modes(q, 1.0, (0.0, 1.6))
    vec = np.stack([c.reshape(-1)[modes] for c in q], 1)
    keys = {tuple(np.round(v, 9)) for v in vec}
    assert not any(tuple(np.round(-v, 9)) in keys for v in vec)  # never both q and -q
    full = [v for v in np.stack([c.ravel() for c in q], 1) if 0 < np.linalg.norm(v) <= 1.6]
    assert 2 * len(modes) == len(full)  # and one of every pair inside the band (it is symmetric)
    del rng


def test_bins_have_equal_solid_angle_and_the_mode_rule():
    rng = np.random.default_rng(1)
    v = rng.standard_normal((200_000, 3))
    v[:, 2] = np.abs(v[:, 2])
    bins = sphere_bins(v, n_polar=3)
    assert bins.n_azimuth == 12
    share = bins.counts / bins.counts.sum()
    np.testing.assert_allclose(share, 1 / 36, rtol=0.05)  # isotropic directions fill equal-area bins equally
    auto = sphere_bins(v[:1000])
    assert 4 * auto.n_polar**2 <= 1000 / MODES_PER_BIN < 4 * (auto.n_polar + 1) ** 2


def test_cubic_shape_recovered_and_preferred(cubic_result):
    cmp = compare_3d(cubic_result)
    fit = cmp.fits["cubic"]
    r12, r44 = fit.params[1:]
    jk = cmp.jackknife["cubic"]
    assert abs(r12 - 0.3) < 4 * jk["r12"] and abs(r44 - 0.12) < 4 * jk["r44"]
    assert jk["r44"] < 0.05
    assert cmp.best == "cubic" and cmp.fits["isotropic"].aic > fit.aic + 10
    s = cmp.summary()
    assert len(s["theory_r2"]) == 21 and "xxyz" in s["theory_r2"]
    assert s["theory_r2_mean"] > 0.8
    assert s["theory_r2_null_mean"] < 0.0  # the shuffled stresses are flat: the pattern is gone
    # the amplitude g C11 = 1 x 5 within its error
    assert abs(fit.params[0] - 5.0) < 4 * jk["g_C11"]


def test_isotropic_field_gives_isotropic_shape_and_poisson_ratio():
    K, mu = 2.0, 1.0  # nu = (3K - 2mu) / (2 (3K + mu)) = 2/7
    res = analyze_samples_3d(_ensemble(ElasticTensor3D.isotropic(K, mu), seed=5), ANALYSIS, progress=False)
    cmp = compare_3d(res)
    nu = cmp.fits["isotropic"].params[1]
    assert abs(nu - 2 / 7) < 4 * cmp.jackknife["isotropic"]["nu"]
    zener = cmp.fits["cubic"].model.derived(cmp.fits["cubic"].params[1:])["zener_ratio"]
    assert abs(zener - 1.0) < 4 * cmp.jackknife["cubic"]["zener_ratio"]


def test_given_tensor_scaled_model_gives_g(cubic_result):
    tensor = ElasticTensor3D.cubic(5.0, 1.5, 0.6)
    cmp = compare_3d(cubic_result, tensor=tensor)
    g = cmp.fits["scaled"].params[0]
    assert abs(g - 1.0) < 4 * cmp.jackknife["scaled"]["g"]


def test_result_round_trip_and_3d_only(cubic_result, tmp_path):
    from stresscorr.results import read_tree, write_tree

    write_tree(tmp_path / "r.h5", {"analysis3d": cubic_result.to_tree()})
    back = Analysis3DResult.from_tree(read_tree(tmp_path / "r.h5")["analysis3d"])
    np.testing.assert_array_equal(back.band_values, cubic_result.band_values)
    np.testing.assert_array_equal(back.grid_mean, cubic_result.grid_mean)
    assert back.cuts.keys() == cubic_result.cuts.keys() == {"(001)", "(110)", "(111)"} and back.band == cubic_result.band
    flat = Sample(np.random.default_rng(0).uniform(0, 5, (50, 2)), np.ones((50, 3)), (5.0, 5.0))
    with pytest.raises(ValueError, match="2D"):
        analyze_samples_3d([flat], ANALYSIS, progress=False)
