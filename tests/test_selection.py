"""Model selection on synthetic Gaussian fields of known ensemble, at the presets' sizes.

Frozen (Airy) and thermal fields of a 60 x 60 lattice (the demo and thermal-triangular
presets' 3,600 particles; 4 samples as in the demo, 8 for the thermal runs): the selection
must put the true family first and every model of the other family more than 10 AIC units
behind, and the likelihood must be the Gamma/Gaussian one it says.
"""

import numpy as np
import pytest
from scipy.special import digamma

from stresscorr.analysis import analyze_samples, to_map6
from stresscorr.config import parse_config
from stresscorr.fitting import target_from_maps
from stresscorr.selection import _frozen_models, candidate_names, deviance, mode_points, select_models
from stresscorr.theory import ElasticTensor, get_model
from stresscorr.theory.ensembles import thermal_stress_correlations

from synthetic import airy_samples, thermal_samples

#: The frozen models the 2D selection tries (isotropic, square, general, scaled; scaled needs a tensor).
FROZEN_MODELS = tuple(_frozen_models(2))
TENSOR = ElasticTensor.isotropic(2.0, 1.0)
CONFIG = parse_config({"run": {"name": "t", "source": "data"}, "data": {"paths": ["x"]},
                       "analysis": {"n_modes": 64, "q_cuts": []}})


def analysed(samples):
    return analyze_samples(samples, CONFIG.analysis, n_total=len(samples), progress=False)


def band(res):
    qa = np.hypot(res.qx, res.qy) * res.spacing
    return (qa > res.band[0]) & (qa <= res.band[1])


def selected(res, **options):
    """:func:`select_models` on the band of ``res`` (the headline fit's target and weights)."""
    mask = band(res)
    target = target_from_maps(res.q, res.mean, res.stderr, mask)
    return select_models(target, mode_points(res.q[mask], to_map6(res.mean)[mask], res.n_samples), **options)


@pytest.fixture(scope="module")
def frozen():
    res = analysed(airy_samples(TENSOR, L=60, n=4, g=1.0, seed=11))
    return res, selected(res, context={"tensor": TENSOR, "kT": 1.0})


@pytest.fixture(scope="module")
def thermal():
    res = analysed(thermal_samples(TENSOR, L=60, n=8, kT=1.0, seed=12))
    return res, selected(res, context={"tensor": TENSOR, "kT": 1.0})


def test_thermal_fields_have_the_thermal_correlations(thermal):
    res, _ = thermal
    m = band(res)
    C = thermal_stress_correlations(TENSOR, res.q[m], kT=1.0)
    for a, b in ((0, 0), (1, 1), (2, 2)):
        assert np.mean(res.mean[m][:, a, b]) / np.mean(C[:, a, b]) == pytest.approx(1.0, abs=0.1)  # ~3% statistical error


def test_frozen_fields_select_the_frozen_family(frozen):
    _, sel = frozen
    assert sel.best.family == "frozen"
    thermal_only = [e for e in sel.entries if e.family == "thermal"]
    assert {e.name for e in thermal_only} == {"thermal", "thermal+noise", "thermal_free", "thermal_free+noise"}
    assert min(e.aic for e in thermal_only) - sel.best.aic > 10
    # Measured margin at this size: thousands of AIC units (4,221 to 4,372 over 10 seeds).
    assert sel.families["thermal"]["delta_aic"] > 1000
    # The true model is near the top (within the frozen family the composite likelihood is
    # less sharp: over 10 seeds isotropic was first 6 times, within 12 AIC 9 times).
    assert sel.entry("isotropic").aic - sel.best.aic < 40


def test_thermal_fields_select_the_thermal_family(thermal):
    _, sel = thermal
    assert "thermal" in sel.best.family
    frozen_only = [e for e in sel.entries if e.family == "frozen"]
    assert len(frozen_only) == 2 * len(FROZEN_MODELS)  # each frozen model with and without noise
    assert min(e.aic for e in frozen_only) - sel.best.aic > 10
    assert sel.families["frozen"]["delta_aic"] > 500
    entry = sel.entry("thermal")
    assert entry.n_params == 0 and entry.effective_params == 0.0
    # The zero-parameter prediction is close to the best: a right model costs nothing.
    assert entry.aic - sel.best.aic < 20
    assert entry.chi2 / entry.n_points < 1.5
    d = sel.to_dict()
    assert d["best_model"] == sel.best.name and d["model_selection"][0]["delta_aic"] == 0.0
    assert set(d["model_selection"][0]) >= {"model", "n_params", "chi2", "aic", "delta_aic"}


def test_candidates_and_what_is_not_applicable():
    names = candidate_names()
    assert names[:4] == ["isotropic", "isotropic+noise", "isotropic+thermal", "isotropic+thermal+noise"]
    assert {"thermal", "thermal+noise", "thermal_free", "noise"} <= set(names)
    res = analysed(airy_samples(TENSOR, L=32, n=3, seed=1))
    sel = selected(res)
    assert all("thermal" not in e.name and e.name != "scaled" for e in sel.entries)
    assert "needs an elastic tensor" in sel.not_applicable["thermal"]
    assert "needs base" in sel.not_applicable["scaled"]


def test_gamma_deviance_is_the_whittle_likelihood():
    """Diagonal components: the n-sample mean of exponential numbers is Gamma(n, C/n), and the
    expected deviance per point is 2n E[x - 1 - log x] = 2n (log n - psi(n))."""
    from stresscorr.selection import _terms

    rng = np.random.default_rng(3)
    q = np.stack(np.meshgrid(np.linspace(-1, 1, 21), np.linspace(-1, 1, 21), indexing="ij"), axis=-1)
    qx, qy = q[..., 0], q[..., 1]
    mask = np.hypot(qx, qy) <= 1
    n = 5
    model = get_model("noise")
    N = np.array([1.0, 2.0, 0.5, 0.0, 0.0, 0.0])
    C = model.correlations(N, q)
    k = int((mask & (qy > 0) & (qx != 0)).sum())
    assert mode_points(q[mask], to_map6(C)[mask], n).n_points == 6 * k  # one of each q, -q pair, off the axes
    diag = []
    for _ in range(200):
        mean = C.copy()
        for a in range(3):
            mean[..., a, a] = C[..., a, a] * rng.gamma(n, 1.0 / n, size=qx.shape)
        p = mode_points(q[mask], to_map6(mean)[mask], n)
        c6 = model.predict(N, p.basis)[:, [0, 1, 2, 0, 0, 1], [0, 1, 2, 1, 2, 2]]
        diag.append(_terms(c6, p)[:, :3].sum())
    assert np.mean(diag) == pytest.approx(3 * k * 2 * n * (np.log(n) - digamma(n)), rel=0.03)


def test_impossible_covariances_are_infinitely_unlikely():
    q = np.stack([np.array([[0.3, 0.5]]), np.array([[0.4, 0.2]])], axis=-1)
    mask = np.ones(q.shape[:-1], dtype=bool)
    C = get_model("noise").correlations(np.array([1.0, 1.0, 1.0, 0.0, 0.0, 0.0]), q)
    pts = mode_points(q[mask], to_map6(C)[mask], 4)
    bad = C[0].copy()
    bad[:, 0, 0] = -1.0
    assert deviance(bad, pts) == float("inf")
    assert deviance(C[0], pts) == pytest.approx(0.0, abs=1e-9)  # the saturated model: data = prediction
