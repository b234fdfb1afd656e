"""The theory comparison as a typed result, one for 2D and 3D: summary keys, model labels, the
measured-tensor part, headline errors and the null; in 3D the bins on the sphere
(:mod:`stresscorr.reduction`) and the amplitude x shape fits on them (:func:`stresscorr.fitting.fit`)."""

import numpy as np
import pytest

from stresscorr import Sample
from stresscorr.analysis import AnalysisResult, analyze_samples
from stresscorr.comparison import SUMMARY_KEYS, Comparison, MeasuredTensorComparison, compare_with_theory
from stresscorr.config import parse_config
from stresscorr.fitting import FitTarget, compare_profiles, fit, fit_model
from stresscorr.reduction import MODES_PER_BIN, SphereReduction
from stresscorr.theory import ElasticTensor, get_model, stress_correlations
from stresscorr.theory.models import CubicModel, PoissonIsotropicModel, ScaledTensorModel
from stresscorr.theory.notation import notation
from stresscorr.theory.predictions import Basis

from synthetic import airy_samples

# The theory keys of summary.json (README, pipeline.finish_run), as earlier versions wrote them.
DOCUMENTED_KEYS = {
    "theory_model", "theory_r2", "theory_r2_mean", "theory_r2_paper_normalisation", "theory_chi2_reduced",
    "theory_dof", "elastic_parameters", "elastic_parameters_origin", "measured_tensor_comparison",
    # headline errors and baseline
    "theory_r2_stderr", "theory_r2_mean_stderr", "theory_r2_null", "theory_r2_null_mean", "theory_null", "theory_thermal_share",
    # the force-network-ensemble null (issue 25)
    "theory_r2_null_fne", "theory_r2_null_fne_mean", "theory_r2_null_fne_spread", "theory_r2_excess_over_fne", "theory_null_fne",
    # thermal or frozen
    "thermal_inputs", "thermal_amplitude_ratio", "thermal_amplitude_ratio_stderr", "model_selection", "best_model",
    "best_family", "model_families", "model_selection_method", "model_selection_not_applicable",
    "best_model_chi2_per_point", "amplitude_shells", "amplitude_crossover_qa", "real_space",
    # the same keys in 2D and 3D since the one-stack change (README, Outputs)
    "dim", "fit", "derived", "models", "angular_bins", "n_band_modes",
    # stress correlations in time (issue 26; None without [analysis] time_correlations)
    "time_correlations", "sound_speeds_measured", "sound_speeds_predicted", "dispersion", "theory_time_r2",
    "theory_time_r2_mean", "theory_time_r2_stderr", "window_average",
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


# ------------------------------------------------------------------------ synthetic frozen fields, 2D and 3D
ISO = ElasticTensor.isotropic(2.0, 1.0)
ISO_3D = ElasticTensor.isotropic(2.0, 1.0, dim=3)  # nu = (3K - 2mu) / (2 (3K + mu)) = 2/7
CUBIC = ElasticTensor.cubic(5.0, 1.5, 0.6)  # r12 = 0.3, r44 = 0.12, Zener 0.34
ANALYSIS_3D = parse_config({"analysis": {"n_modes": 12, "q_band": [0.0, 2.6], "n_theta": 12, "q_cuts": []}}).analysis


@pytest.fixture(scope="module")
def iso_analysis():
    config = parse_config({"run": {"name": "t", "source": "data"}, "data": {"paths": ["x"]},
                           "analysis": {"n_modes": 32, "q_cuts": [0.5]}})
    return analyze_samples(airy_samples(ISO, L=32, n=6, seed=5), config.analysis, n_total=6, progress=False)


def frozen_samples_3d(tensor, n_samples=10, n=12, seed=3, g=1.0):
    """Gaussian stress fields of an n^3 grid of particles (box 12^3) with C = stress_correlations(tensor, g=g).

    ``s(q) = A(q) eta(q)`` with ``eta`` the DFTs of six unit white fields and ``A`` the symmetric
    square root of ``C N / V`` (Nyquist modes and q = 0 zero): with particles exactly on the grid
    the estimator's transform is this DFT times V / N, so ``C`` is exact in expectation.
    """
    box = (12.0, 12.0, 12.0)
    k = np.fft.fftfreq(n) * n
    q = np.stack(np.meshgrid(*(2 * np.pi * k / length for length in box), indexing="ij"), axis=-1)
    nyquist = np.any(np.abs(np.stack(np.meshgrid(k, k, k, indexing="ij"), axis=-1)) == n / 2, axis=-1)
    w, U = np.linalg.eigh(stress_correlations(tensor, q, g=g) * (n**3 / np.prod(box)))
    A = np.einsum("...ik,...k,...jk->...ij", U, np.sqrt(np.clip(w, 0.0, None)), U)
    A[nyquist] = 0.0
    axes = [np.arange(n) * length / n for length in box]
    positions = np.stack([c.ravel() for c in np.meshgrid(*axes, indexing="ij")], axis=1)
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n_samples):
        eta = np.fft.fftn(rng.standard_normal((6, n, n, n)), axes=(1, 2, 3))
        sigma = np.fft.ifftn(np.einsum("...ab,b...->a...", A, eta), axes=(1, 2, 3)).real
        out.append(Sample(positions, sigma.reshape(6, -1).T, box))
    return out


@pytest.fixture(scope="module")
def iso_analysis_3d():
    return analyze_samples(frozen_samples_3d(ISO_3D, seed=5), ANALYSIS_3D, progress=False)


@pytest.fixture(scope="module")
def cubic_result():
    return analyze_samples(frozen_samples_3d(CUBIC), ANALYSIS_3D, progress=False)


@pytest.fixture(scope="module")
def iso_comparison(iso_analysis):
    return compare_with_theory(iso_analysis, {"model": "isotropic"})


@pytest.fixture(scope="module", params=[2, 3], ids=["2D", "3D"])
def frozen(request):
    """An isotropic frozen field of each dimension and its comparison with the configured
    ``isotropic`` model, the selection included (in 3D about a minute: 21 components)."""
    if request.param == 2:
        return request.getfixturevalue("iso_analysis"), request.getfixturevalue("iso_comparison")
    res = request.getfixturevalue("iso_analysis_3d")
    return res, compare_with_theory(res, {"model": "isotropic"})


# ------------------------------------------------------------------------ one comparison for both dimensions
def test_isotropic_frozen_field_fits_and_the_null_does_not(frozen):
    res, cmp = frozen
    d = cmp.to_dict()
    assert list(d["theory_r2"]) == list(res.names)
    assert list(d["theory_r2_stderr"]) == list(d["theory_r2"])
    assert all(np.isfinite(e) and e > 0 for e in d["theory_r2_stderr"].values())
    # Shuffled stresses have no structure: far below the measured R^2.
    assert list(d["theory_r2_null"]) == list(d["theory_r2"])
    assert all(v < 0 for v in d["theory_r2_null"].values()) and min(d["theory_r2"].values()) > 0.6
    assert d["theory_r2_mean"] > 0.8 and d["theory_r2_null_mean"] < 0.0
    assert d["theory_null"]["seed"] == res.null["seed"]
    # The best model of the selection is a frozen one.
    assert d["best_family"] == "frozen" and cmp.selection.best.family == "frozen"


def test_summary_keys_in_both_dimensions(frozen):
    res, cmp = frozen
    d = cmp.to_dict()
    assert set(d) == set(SUMMARY_KEYS) == DOCUMENTED_KEYS
    assert d["dim"] == res.dim
    # theory_model is the configured model's label in both dimensions (3D: the Poisson ratio free)
    assert d["theory_model"] == {2: "isotropic", 3: "isotropic (nu free)"}[res.dim]
    assert len(d["theory_r2"]) == {2: 6, 3: 21}[res.dim] and ("xxyz" in d["theory_r2"]) == (res.dim == 3)
    assert list(d["fit"]) == list(cmp.model.param_names) and all(set(v) == {"value", "stderr"} for v in d["fit"].values())
    assert set(d["derived"]) == set(cmp.fit.derived)
    assert "isotropic" in d["models"] and all(set(m) >= {"label", "aic", "params", "theory_r2_mean", "stderr"}
                                              for m in d["models"].values())
    assert set(d["angular_bins"]) >= ({"n_theta"} if res.dim == 2 else {"n_polar", "n_azimuth"}) | {"modes_per_bin", "rule"}
    assert d["n_band_modes"] == res.band_modes.size
    assert [e["model"] for e in d["model_selection"]][0] == d["best_model"] == cmp.selection.best.name
    assert d["best_family"] == cmp.selection.best.family


def test_headline_r2_unchanged_and_its_errors_and_null(iso_analysis, iso_comparison):
    cmp = iso_comparison
    # The headline fit and R^2 are those without the selection (numbers of earlier versions).
    plain = compare_with_theory(iso_analysis, {"model": "isotropic", "selection": False})
    assert cmp.r2 == plain.r2 and cmp.elastic_parameters == plain.elastic_parameters
    assert plain.selection is None and plain.to_dict()["model_selection_method"] == "not run ([theory] selection = false)"
    d = cmp.to_dict()
    assert all(0 < e < 0.2 for e in d["theory_r2_stderr"].values())  # (in 3D those of xxyy, xxzz are ~0.23)
    # Without a tensor and k_B T the thermal models are left out, and say why.
    assert d["thermal_amplitude_ratio"] is None
    assert set(d["model_selection_not_applicable"]) >= {"thermal", "thermal_free", "scaled", "isotropic+thermal"}
    assert "needs an elastic tensor" in d["model_selection_not_applicable"]["thermal"]


def _theta_bins(values, q, n_theta):
    """Bin means of ``values`` (``(k, n_corr)`` at wavevectors ``q`` ``(k, 2)``) in ``n_theta`` equal bins
    of ``theta = atan2(q_y, q_x)`` over ``[0, 2 pi)`` (the estimator's profile)."""
    theta = np.mod(np.arctan2(q[:, 1], q[:, 0]), 2 * np.pi)
    index = np.minimum((theta / (2 * np.pi) * n_theta).astype(int), n_theta - 1)
    counts = np.bincount(index, minlength=n_theta)
    with np.errstate(invalid="ignore"):  # empty bins are NaN, left out of R^2
        return np.stack([np.bincount(index, weights=v, minlength=n_theta) / counts for v in values.T], axis=-1)


def _sphere_target(res, keep=None):
    """The 3D fit target by hand: the bins' mean over the samples ``keep`` (default all), each
    component weighted by 1 / (the rms over the bins of the bins' standard errors)."""
    keep = np.arange(res.n_samples) if keep is None else np.asarray(keep)
    bins = SphereReduction().bins(res.band_q)
    per_sample = bins.apply(res.band_samples[keep])
    err = per_sample.std(axis=0, ddof=1) / np.sqrt(len(keep))
    weights = 1.0 / np.sqrt(np.mean(err**2, axis=0))
    return FitTarget(Basis.at(res.band_q), res.band_samples[keep].mean(axis=0), per_sample.mean(axis=0), weights, err,
                     operator=bins.apply)


@pytest.mark.parametrize("dim", [2, 3], ids=["2D", "3D"])
def test_jackknife_r2_error_is_the_leave_one_out_scatter(dim, request):
    """theory_r2_stderr is sqrt((n-1)/n sum (R^2_i - mean)^2) over refits without sample i."""
    res = request.getfixturevalue("iso_analysis" if dim == 2 else "iso_analysis_3d")
    cmp = compare_with_theory(res, {"model": "isotropic", "selection": False})
    pairs = notation(dim).correlation_pairs
    n = res.n_samples
    values = []
    for i in range(n):
        keep = [k for k in range(n) if k != i]
        if dim == 2:
            # Every band mode fitted, with the weights of the full ensemble (its stderr maps);
            # R^2 of the profiles C(theta) of the left-out maps and of their fit.
            qa = np.hypot(res.qx, res.qy) * res.spacing
            mask = (qa > res.band[0]) & (qa <= res.band[1])
            loo = res.band_samples[keep].mean(axis=0)
            mean = res.mean.copy()
            for k, (a, b) in enumerate(pairs):
                mean[..., a, b][mask] = loo[:, k]
                mean[..., b, a][mask] = loo[:, k]
            f = fit_model(cmp.model, res.q, mean, res.stderr, mask)
            C = f.correlations(res.q)[mask]
            predicted = np.stack([C[:, a, b] for a, b in pairs], axis=-1)
            measured, predicted = _theta_bins(loo, res.q[mask], res.n_theta), _theta_bins(predicted, res.q[mask], res.n_theta)
        else:
            # The bins fitted, weighted by the samples kept, from the full fit's shape; R^2 over the bins.
            target = _sphere_target(res, keep)
            f = fit(cmp.model, target, start=cmp.fit.values[1:])
            C = f.correlations(res.band_q)
            measured, predicted = target.y, target.operator(np.stack([C[:, a, b] for a, b in pairs], axis=-1))
        r2 = compare_profiles(dict(zip(res.names, measured.T)), dict(zip(res.names, predicted.T)))
        values.append(r2["xxxx"])
    values = np.array(values)
    # Both sets of refits stop where least_squares' own tests (ftol = xtol = 1e-8, its defaults)
    # are met, from starting points that may differ (in 2D by the round-off of the left-out means,
    # from which the start is computed; in 3D both start from the full fit's shape), so each
    # leave-one-out R^2 is known to ~1e-8 and the
    # scatter's error (~1e-2 here) to ~1e-6 relative; 1e-5 leaves a margin for other machines
    # and libraries.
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


# ------------------------------------------------------------------------ 3D: the sphere's bins (stresscorr.reduction)
def test_band_modes_hold_one_of_each_pair():
    q = np.stack(np.meshgrid(*(np.arange(-4, 4) * 0.5,) * 3, indexing="ij"), axis=-1)
    modes = SphereReduction().band_modes(q, 1.0, (0.0, 1.6))
    vec = q.reshape(-1, 3)[modes]
    keys = {tuple(np.round(v, 9)) for v in vec}
    assert not any(tuple(np.round(-v, 9)) in keys for v in vec)  # never both q and -q
    full = [v for v in q.reshape(-1, 3) if 0 < np.linalg.norm(v) <= 1.6]
    assert 2 * len(modes) == len(full)  # and one of every pair inside the band (it is symmetric)


def test_bins_have_equal_solid_angle_and_the_mode_rule():
    rng = np.random.default_rng(1)
    v = rng.standard_normal((200_000, 3))
    v[:, 2] = np.abs(v[:, 2])
    bins = SphereReduction().bins(v, n_polar=3)
    assert bins.shape == (3, 12) and bins.n_bins == 36  # n_azimuth = 4 n_polar
    share = bins.counts / bins.counts.sum()
    np.testing.assert_allclose(share, 1 / 36, rtol=0.05)  # isotropic directions fill equal-area bins equally
    auto = SphereReduction().bins(v[:1000])
    n_polar = auto.shape[0]
    assert 4 * n_polar**2 <= 1000 / MODES_PER_BIN < 4 * (n_polar + 1) ** 2


def test_full_sphere_mirrors_the_upper_hemisphere():
    """The lower hemisphere is the upper one at -q (C(-q) = C(q)): theta -> pi - theta, phi -> phi + pi."""
    rng = np.random.default_rng(2)
    v = rng.standard_normal((5000, 3))
    v[:, 2] = np.abs(v[:, 2])
    rules = SphereReduction()
    bins = rules.bins(v, n_polar=3)
    values = np.arange(bins.n_bins, dtype=float)
    edges, theta, phi, grid = rules.full_sphere(bins, values)
    assert grid.shape == (6, 12) and edges.shape == (7,) and theta.shape == (6,) and phi.shape == (12,)
    np.testing.assert_allclose(np.cos(edges), np.linspace(1, -1, 7), atol=1e-15)  # equal solid angle
    np.testing.assert_array_equal(grid[:3], values.reshape(3, 12))
    for p in range(3):
        for a in range(12):
            assert grid[5 - p, (a + 6) % 12] == grid[p, a]
    # a direction and its opposite fall in mirrored cells
    n = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    up = rules.bins(n[None], n_polar=3).index[0]
    t, f = np.arccos(-n[2]), np.mod(np.arctan2(-n[1], -n[0]), 2 * np.pi)
    cell = (np.searchsorted(edges, t) - 1, int(f / (2 * np.pi) * 12))
    assert grid[cell] == values[up]


# ------------------------------------------------------------------------ 3D: amplitude x shape fits on the bins
def _fit_with_jackknife(model, res):
    """:func:`stresscorr.fitting.fit` of ``model`` to the bins, and the jackknife errors of its
    parameters and derived quantities: leave one sample out, refit from the full fit's shape."""
    full = fit(model, _sphere_target(res))
    S = res.n_samples
    rows = []
    for i in range(S):
        fi = fit(model, _sphere_target(res, [k for k in range(S) if k != i]), start=full.values[1:])
        rows.append({**fi.params, **model.shape_derived(fi.values[1:])})
    jk = {k: float(np.sqrt((S - 1) / S * np.sum((np.array([r[k] for r in rows]) - np.mean([r[k] for r in rows])) ** 2)))
          for k in rows[0]}
    return full, jk


def test_cubic_shape_recovered_and_preferred(cubic_result):
    fit_, jk = _fit_with_jackknife(CubicModel(), cubic_result)
    r12, r44 = fit_.params["r12"], fit_.params["r44"]
    assert abs(r12 - 0.3) < 4 * jk["r12"] and abs(r44 - 0.12) < 4 * jk["r44"]
    assert jk["r44"] < 0.05
    # the amplitude g C11 = 1 x 5 within its error
    assert abs(fit_.params["g_C11"] - 5.0) < 4 * jk["g_C11"]
    # Variable projection: the amplitude is the weighted least-squares one of the fitted shape.
    target = _sphere_target(cubic_result)
    unit = CubicModel().unit(fit_.values[1:], target.basis)
    x = target.operator(np.stack([unit[:, a, b] for a, b in notation(3).correlation_pairs], axis=-1)) * target.weights
    assert fit_.params["g_C11"] == pytest.approx(np.sum(x * target.y * target.weights) / np.sum(x * x), rel=1e-12)
    # The comparison makes the same fits and errors, and prefers cubic by the least-squares AIC.
    cmp = compare_with_theory(cubic_result, {"model": "cubic", "selection": False})
    assert cmp.models["cubic"].fit.params == fit_.params
    assert cmp.models["cubic"].jackknife["r12"] == pytest.approx(jk["r12"], rel=1e-9)
    assert min(cmp.models, key=lambda m: cmp.models[m].aic) == "cubic"
    assert cmp.models["isotropic"].aic > cmp.models["cubic"].aic + 10
    s = cmp.to_dict()
    assert len(s["theory_r2"]) == 21 and "xxyz" in s["theory_r2"]
    assert s["theory_r2_mean"] > 0.8
    assert s["theory_r2_null_mean"] < 0.0  # the shuffled stresses are flat: the pattern is gone


def test_isotropic_field_gives_isotropic_shape_and_poisson_ratio(iso_analysis_3d):
    res = iso_analysis_3d
    iso, jk_iso = _fit_with_jackknife(PoissonIsotropicModel(), res)
    assert abs(iso.params["nu"] - 2 / 7) < 4 * jk_iso["nu"]
    cubic, jk_cubic = _fit_with_jackknife(CubicModel(), res)
    zener = cubic.derived["zener_ratio"]
    assert zener == CubicModel().shape_derived(cubic.values[1:])["zener_ratio"]
    assert abs(zener - 1.0) < 4 * jk_cubic["zener_ratio"]


def test_given_tensor_scaled_model_gives_g(cubic_result):
    scaled, jk = _fit_with_jackknife(ScaledTensorModel(CUBIC), cubic_result)
    assert abs(scaled.params["g"] - 1.0) < 4 * jk["g"]
    # the comparison's scaled model is this one (the tensor from the context)
    cmp = compare_with_theory(cubic_result, {"model": "cubic", "selection": False}, context={"tensor": CUBIC})
    assert cmp.models["scaled"].fit.params == scaled.params


def test_result_round_trip_and_one_dimension_per_analysis(cubic_result, tmp_path):
    from stresscorr.results import read_tree, write_tree

    write_tree(tmp_path / "r.h5", {"analysis": cubic_result.to_tree()})
    back = AnalysisResult.from_tree(read_tree(tmp_path / "r.h5")["analysis"])
    np.testing.assert_array_equal(back.band_samples, cubic_result.band_samples)
    np.testing.assert_array_equal(back.mean, cubic_result.mean)
    assert back.cuts.keys() == cubic_result.cuts.keys() == {"(001)", "(110)", "(111)"} and back.band == cubic_result.band
    flat = Sample(np.random.default_rng(0).uniform(0, 5, (50, 2)), np.ones((50, 3)), (5.0, 5.0))
    three = frozen_samples_3d(CUBIC, n_samples=1)
    with pytest.raises(ValueError, match="has 2 dimensions, the first sample .* 3: one analysis takes samples of one dimension"):
        analyze_samples(three + [flat], ANALYSIS_3D, progress=False)
