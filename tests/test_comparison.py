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
    assert set(cmp.to_tree()) == {"model", "coefficients", "maps", "xxxx", "yyyy", "xyxy", "xxyy", "xxxy", "yyxy"}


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
