"""The views that decide: amplitude per |q| shell (crossover of a screened solid), C(r) in real space,
the null baseline of the analysis, and the [theory] keys of the thermal models."""

import numpy as np
import pytest

from stresscorr.analysis import AnalysisResult, NULL_SEED, analyze_samples, shuffled_stresses
from stresscorr.config import ConfigError, given_tensor, parse_config
from stresscorr.reduction import reduction
from stresscorr.theory import ElasticTensor, stress_correlations
from stresscorr.theory.ensembles import thermal_stress_correlations
from stresscorr.views import amplitude_shells, real_space

from synthetic import airy_samples

ISO = ElasticTensor.isotropic(2.0, 1.0)


def grid(M=64, L=64.0):
    n = np.arange(M) - M // 2
    q = 2 * np.pi * n / L
    return np.stack(np.meshgrid(q, q, indexing="ij"), axis=-1)


@pytest.mark.parametrize("qc", [None, 0.6])
def test_shells_are_flat_for_an_elastic_solid_and_show_the_crossover_of_a_screened_one(qc):
    q = grid()
    C = stress_correlations(ISO, q)
    q2 = np.sum(q**2, axis=-1)
    screen = 1.0 if qc is None else q2 / (q2 + qc**2)
    noise = 1 + 0.05 * np.random.default_rng(1).normal(size=q.shape[:-1])
    mean = C * (screen * noise)[..., None, None]
    shells = amplitude_shells(q, 1.0, mean, C, np.ones(6), model="isotropic", width=0.25, qa_max=3.0)
    assert shells.centres[0] == pytest.approx(0.125) and np.all(shells.n_modes >= 4)
    if qc is None:
        np.testing.assert_allclose(shells.amplitude, 1.0, atol=0.05)
        assert shells.crossover is None
    else:
        assert shells.crossover == pytest.approx(qc, rel=0.1)
        assert shells.amplitude[0] < 0.3 and shells.amplitude[-1] > 0.9
    d = shells.to_dict()
    assert d["model"] == "isotropic" and d["crossover_qa"] == shells.crossover
    assert set(d["shells"][0]) == {"qa_low", "qa_high", "amplitude", "stderr", "n_modes"}


def test_real_space_decays_as_r_to_the_minus_two_and_thermal_mirrors_frozen():
    q = grid(M=96, L=96.0)
    frozen = stress_correlations(ISO, q, g=1.0)
    thermal = thermal_stress_correlations(ISO, q, kT=1.0)
    rs = real_space(q, (96.0, 96.0), 1.0, {"frozen": frozen, "thermal": thermal}, smoothing=1.0)
    assert rs.exponent["frozen"] == pytest.approx(-2.0, abs=0.15)
    # C_thermal = kT V - C_frozen(kT): away from r = 0 the patterns are opposite.
    R = np.hypot(*np.meshgrid(rs.x, rs.y, indexing="ij"))
    far = R >= 3
    for comp in ("xxxx", "xyxy", "xxxy"):
        a, b = rs.maps["frozen"][comp][far], rs.maps["thermal"][comp][far]
        assert np.corrcoef(a, b)[0, 1] < -0.99
    assert rs.to_dict()["r_range_a"] == [3.0, 24.0]


def test_null_maps_are_the_shuffled_stresses_and_round_trip():
    config = parse_config({"run": {"name": "t", "source": "data"}, "data": {"paths": ["x"]},
                           "analysis": {"n_modes": 32, "q_cuts": [0.5]}})
    samples = airy_samples(ISO, L=32, n=3, seed=4)
    res = analyze_samples(samples, config.analysis, n_total=3, progress=False)
    # The null keeps the band modes of every sample (what the comparison bins and scores).
    assert res.null["seed"] == NULL_SEED and res.null["band_samples"].shape == res.band_samples.shape
    # The same permutations, by hand: the null is that ensemble's band.
    rng = np.random.default_rng(NULL_SEED)
    again = analyze_samples([shuffled_stresses(s, rng) for s in samples], config.analysis, n_total=3, progress=False)
    np.testing.assert_allclose(res.null["band_samples"], again.band_samples, rtol=1e-10,
                               atol=1e-14 * np.abs(again.band_samples).max())
    # A shuffled field is white: flat in angle, unlike the measured profile.
    flat = reduction(2).bins(res.band_q, res.n_theta).apply(res.null["band_samples"]).mean(axis=0)[:, 0]
    assert np.nanstd(flat) / np.nanmean(flat) < 0.5 < np.nanstd(res.profile["xxxx"]) / np.nanmean(res.profile["xxxx"])
    back = AnalysisResult.from_tree(res.to_tree())
    np.testing.assert_array_equal(back.null["band_samples"], res.null["band_samples"])
    assert back.null["seed"] == NULL_SEED and set(back.null) == set(res.null) == {"seed", "band_samples"}
    tree = res.to_tree()
    del tree["null"]  # results of earlier versions
    assert AnalysisResult.from_tree(tree).null == {}


def test_theory_keys_of_the_thermal_models():
    c = parse_config({"theory": {"model": "isotropic+thermal", "kT": 0.002,
                                 "elastic_constants": {"C11": 3, "C22": 3, "C12": 1, "C66": 1}}})
    assert c.theory["model"] == "isotropic+thermal" and c.theory["kT"] == 0.002 and c.theory["selection"] is True
    assert given_tensor(c.theory) == ISO
    assert given_tensor(parse_config({}).theory) is None
    # A simulation has its temperature; the tensor may be measured.
    assert parse_config({"theory": {"model": "thermal", "measure_elastic": True}}).theory["model"] == "thermal"


@pytest.mark.parametrize("theory, source, message", [
    ({"model": "thermal"}, "simulation", r"\[theory\] model = 'thermal' needs an elastic tensor: set \[theory\] elastic_constants"),
    ({"model": "thermal", "elastic_constants": {"C11": 3, "C22": 3, "C12": 1, "C66": 1}}, "data",
     r"\[theory\] model = 'thermal' needs k_B T: set \[theory\] kT"),
    ({"model": "thermal", "measure_elastic": True, "kT": 1.0}, "data", r"needs an elastic tensor"),
    ({"elastic_constants": {"C11": 3}}, "simulation", r"\[theory\] elastic_constants must give C22, C12, C66"),
    ({"elastic_constants": {"C11": 1, "C22": 1, "C12": 3, "C66": 1}}, "simulation", r"must be a valid elastic tensor"),
    ({"elastic_constants": {"C11": 3, "C22": 3, "C12": 1, "C66": 1, "C13": 0}}, "simulation", r"unknown: C13"),
    ({"kT": 0}, "simulation", r"\[theory\] kT must be > 0"),
    # ('cubic' is a 3D model now: isotropic+cubic is a valid 3D sum; an unknown part is refused)
    ({"model": "isotropic+hexagonal"}, "simulation", r"joined with '\+'"),
    ({"model": "square+cubic"}, "simulation", r"must join models of one dimension \('square' 2D, 'cubic' 3D\)"),
])
def test_theory_keys_refused_before_any_work(theory, source, message):
    raw = {"theory": theory}
    if source == "data":
        raw.update(run={"source": "data"}, data={"paths": ["x"]})
    with pytest.raises(ConfigError, match=r"^runs.toml: .*" + message):
        parse_config(raw, source="runs.toml")


def test_views_of_a_tiny_box_neither_fail_nor_warn():
    """A 10 x 10 sample: the real-space annulus shrinks with the box, shells may be few (warnings are errors here)."""
    q = grid(M=16, L=10.0)
    C = stress_correlations(ISO, q)
    rs = real_space(q, (10.0, 10.0), 1.0, {"measured": C, "isotropic": C})
    assert rs.r_range == (1.25, 2.5)
    assert all(v == pytest.approx(1.0) for v in rs.pattern_r2["isotropic"].values())
    shells = amplitude_shells(q, 1.0, C, C, np.ones(6), model="isotropic")
    assert shells.crossover is None and np.all(np.abs(shells.amplitude - 1) < 1e-9)
