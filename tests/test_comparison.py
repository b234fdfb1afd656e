"""The theory comparison as a typed result: summary keys, model labels, the measured-tensor part."""

import numpy as np
import pytest

from stresscorr.analysis import analyze_samples
from stresscorr.comparison import SUMMARY_KEYS, Comparison, MeasuredTensorComparison, compare_with_theory
from stresscorr.config import parse_config
from stresscorr.theory import ElasticTensor, get_model

from synthetic import airy_samples

# The theory keys of summary.json (README, pipeline.finish_run), as earlier versions wrote them.
DOCUMENTED_KEYS = {
    "theory_model", "theory_r2", "theory_r2_mean", "theory_r2_paper_normalisation", "theory_chi2_reduced",
    "theory_dof", "elastic_parameters", "elastic_parameters_origin", "measured_tensor_comparison",
    # headline errors and baseline
    "theory_r2_stderr", "theory_r2_mean_stderr", "theory_r2_null", "theory_r2_null_mean", "theory_null", "theory_thermal_share",
    # thermal or frozen
    "thermal_inputs", "thermal_amplitude_ratio", "thermal_amplitude_ratio_stderr", "model_selection", "best_model",
    "best_family", "model_families", "model_selection_method", "model_selection_not_applicable",
    "best_model_chi2_per_point", "amplitude_shells", "amplitude_crossover_qa", "real_space",
}
SQUARE = ElasticTensor.square(2.0, 1.0, 0.3)


@pytest.fixture(scope="module")
def square_analysis():
    config = parse_config({"run": {"name": "t", "source": "data"}, "data": {"paths": ["x"]},
                           "analysis": {"n_modes": 32, "q_cuts": [0.5]}})
    return analyze_samples(airy_samples(SQUARE, L=32, n=4, seed=2), config.analysis, n_total=4, progress=False)


def test_to_dict_gives_the_documented_summary_keys(square_analysis):
    cmp = compare_with_theory(square_analysis, {"model": "square", "noise": False})
    assert isinstance(cmp, Comparison)
    d = cmp.to_dict()
    assert set(d) == set(SUMMARY_KEYS) == DOCUMENTED_KEYS
    assert d["theory_model"] == "square"
    assert list(d["elastic_parameters"]) == [
        "C_B/C_A (fitted shape)", "C_B/C_A stderr", "g/C_A (fitted amplitude)", "g/C_A stderr"]
    assert d["elastic_parameters_origin"] == "fitted to the measured maps in the band; errors: jackknife over samples"
    assert d["theory_chi2_reduced"] == cmp.fit.redchi and d["theory_dof"] == cmp.fit.dof
    assert d["measured_tensor_comparison"] is None
    # the mean R^2 has its own jackknife error, of the order of the components' (not their mean)
    errs = np.array(list(d["theory_r2_stderr"].values()))
    assert 0 < d["theory_r2_mean_stderr"] <= errs.max() + 1e-12
    assert set(cmp.to_tree()) == {"model", "coefficients", "maps", "selection", "xxxx", "yyyy", "xyxy", "xxyy", "xxxy", "yyxy"}


def test_a_model_object_and_its_config_give_the_same_comparison(square_analysis):
    by_config = compare_with_theory(square_analysis, {"model": "isotropic", "noise": True})
    by_model = compare_with_theory(square_analysis, get_model("isotropic+noise"))
    assert by_config.to_dict() == by_model.to_dict()
    d = by_model.to_dict()
    assert d["theory_model"] == "isotropic + white noise"
    assert list(d["elastic_parameters"]) == ["gY (fitted amplitude)", "gY stderr"] + [
        f"white noise {n}" for n in ("xxxx", "yyyy", "xyxy", "xxyy", "xxxy", "yyxy")]
    assert by_model.to_tree()["model"] == "isotropic"  # the elastic part, as results.h5 always had it


def test_general_model_reports_its_coefficients(square_analysis):
    d = compare_with_theory(square_analysis, {"model": "general"}).to_dict()
    assert list(d["elastic_parameters"]) == ["d40", "d31", "d22", "d13", "d04"]


def test_measured_tensor_comparison_is_typed(square_analysis):
    cmp = compare_with_theory(square_analysis, {"model": "square"}, measured_tensor=SQUARE)
    m = cmp.measured
    assert isinstance(m, MeasuredTensorComparison)
    assert m.g == pytest.approx(1.0, rel=0.2) and m.g_stderr > 0
    C_A = (2.0 + 1.0) / (4 * 2.0 * 1.0)
    C_B = 1 / 0.3 - 1 / 1.0
    assert m.implied == {"C_B/C_A from elastic constants": pytest.approx(C_B / C_A, rel=1e-12)}
    d = cmp.to_dict()["measured_tensor_comparison"]
    assert list(d) == ["g", "g_stderr", "r2", "r2_mean", "chi2_reduced", "C_B/C_A from elastic constants"]
    assert d["r2_mean"] == pytest.approx(np.mean(list(d["r2"].values())))
    # An isotropic fit has no shape ratio for the tensor to fix.
    iso = compare_with_theory(square_analysis, {"model": "isotropic"}, measured_tensor=SQUARE)
    assert list(iso.to_dict()["measured_tensor_comparison"]) == ["g", "g_stderr", "r2", "r2_mean", "chi2_reduced"]


# ------------------------------------------------------------------------ headline errors, null, thermal
ISO = ElasticTensor.isotropic(2.0, 1.0)


@pytest.fixture(scope="module")
def iso_analysis():
    config = parse_config({"run": {"name": "t", "source": "data"}, "data": {"paths": ["x"]},
                           "analysis": {"n_modes": 32, "q_cuts": [0.5]}})
    return analyze_samples(airy_samples(ISO, L=32, n=6, seed=5), config.analysis, n_total=6, progress=False)


def test_headline_r2_unchanged_and_its_errors_and_null(iso_analysis):
    cmp = compare_with_theory(iso_analysis, {"model": "isotropic"})
    # The headline fit and R^2 are those without the selection (numbers of earlier versions).
    plain = compare_with_theory(iso_analysis, {"model": "isotropic", "selection": False})
    assert cmp.r2 == plain.r2 and cmp.elastic_parameters == plain.elastic_parameters
    assert plain.selection is None and plain.to_dict()["model_selection_method"] == "not run ([theory] selection = false)"
    d = cmp.to_dict()
    assert list(d["theory_r2_stderr"]) == list(d["theory_r2"])
    assert all(0 < e < 0.2 for e in d["theory_r2_stderr"].values())
    # Shuffled stresses have no structure: far below the measured R^2.
    assert list(d["theory_r2_null"]) == list(d["theory_r2"])
    assert all(v < 0 for v in d["theory_r2_null"].values()) and min(d["theory_r2"].values()) > 0.6
    assert d["theory_null"]["seed"] == iso_analysis.null["seed"]
    # Without a tensor and k_B T the thermal models are left out, and say why.
    assert d["thermal_amplitude_ratio"] is None
    assert set(d["model_selection_not_applicable"]) >= {"thermal", "thermal_free", "scaled", "isotropic+thermal"}
    assert "needs an elastic tensor" in d["model_selection_not_applicable"]["thermal"]
    assert d["best_family"] == "frozen"


def test_jackknife_r2_error_is_the_leave_one_out_scatter(iso_analysis):
    """theory_r2_stderr is sqrt((n-1)/n sum (R^2_i - mean)^2) over refits without sample i."""
    from stresscorr.comparison import _binned
    from stresscorr.fitting import compare_profiles, fit_model

    res = iso_analysis
    cmp = compare_with_theory(res, {"model": "isotropic", "selection": False})
    qa = np.hypot(res.qx, res.qy) * res.spacing
    mask = (qa > res.band[0]) & (qa <= res.band[1])
    n = res.n_samples
    values = []
    for i in range(n):
        keep = [k for k in range(n) if k != i]
        loo = res.band_samples[keep].mean(axis=0)
        mean = res.mean.copy()
        for k, (a, b) in enumerate([(0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2)]):
            mean[..., a, b][mask] = loo[:, k]
            mean[..., b, a][mask] = loo[:, k]
        f = fit_model(cmp.model, res.qx, res.qy, mean, res.stderr, mask)
        values.append(compare_profiles(_binned(mean, res, res.band), _binned(f.correlations(res.qx, res.qy), res, res.band))["xxxx"])
    values = np.array(values)
    # Both sets of refits stop where least_squares' own tests (ftol = xtol = 1e-8, its defaults)
    # are met, from different starting points (the comparison starts from the full fit), so each
    # leave-one-out R^2 is known to ~1e-8 and the scatter's error (~1e-2 here) to ~1e-6 relative;
    # 1e-5 leaves a margin for other machines and libraries.
    assert cmp.r2_stderr["xxxx"] == pytest.approx(np.sqrt((n - 1) / n * np.sum((values - values.mean()) ** 2)), rel=1e-5)


def test_thermal_amplitude_and_selection_with_a_tensor(iso_analysis):
    context = {"tensor": ISO, "kT": 1.0, "tensor_origin": "given", "kT_origin": "given"}
    cmp = compare_with_theory(iso_analysis, {"model": "isotropic"}, context=context)
    d = cmp.to_dict()
    # A frozen field: the thermal shape fits badly, and the thermal family is far behind.
    assert d["best_family"] == "frozen"
    assert d["model_families"]["thermal"]["delta_aic"] > 100
    entry = next(e for e in d["model_selection"] if e["model"] == "thermal")
    assert entry["n_params"] == 0 and entry["effective_n_params"] == 0
    assert d["thermal_inputs"]["kT"] == 1.0 and d["thermal_inputs"]["tensor_origin"] == "given"
    assert d["thermal_amplitude_ratio"] is not None and d["thermal_amplitude_ratio_stderr"] > 0
    assert [e["delta_aic"] for e in d["model_selection"]][0] == 0.0
    assert d["model_selection"] == sorted(d["model_selection"], key=lambda e: e["aic"])


def test_thermal_headline_model_needs_no_fit(iso_analysis):
    context = {"tensor": ISO, "kT": 1.0}
    cmp = compare_with_theory(iso_analysis, {"model": "thermal", "selection": False}, context=context)
    assert cmp.fit.params == {} and cmp.elastic_parameters == {}
    assert cmp.to_dict()["theory_model"] == "thermal"
    mixed = compare_with_theory(iso_analysis, {"model": "isotropic+thermal", "selection": False}, context={"tensor": ISO, "kT": 0.05})
    assert 0 < mixed.thermal_share < 0.2  # g Y = 8/3 frozen against k_B T = 0.05 thermal
