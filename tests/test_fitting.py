"""Fits of the quartic form D(q) recover known tensors from synthetic noisy maps."""

import numpy as np
import pytest

from stresscorr.fitting import compare_profiles, fit_model, r_squared
from stresscorr.theory import ElasticTensor, get_model, stress_correlations
from stresscorr.theory.predictions import quartic_coefficients, quartic_correlations


def fit_quartic(q, y, err, mask, *, model, noise=False, base=None):
    """A model by name (``+noise``; ``base``: the fixed shape of ``scaled``) fitted to the maps."""
    options = {} if base is None else {"base": base}
    return fit_model(get_model(model + ("+noise" if noise else ""), **options), q, y, err, mask)


def model_maps(coefficients, q, noise):
    """``A A / D`` of quartic coefficients plus a white term: the ``general+noise`` model's prediction."""
    return get_model("general+noise").correlations(np.concatenate([coefficients, noise]), q)


def grid(m=24):
    n = np.arange(-m // 2, m // 2)
    q = np.stack(np.meshgrid(2 * np.pi * n / 40.0, 2 * np.pi * n / 40.0, indexing="ij"), axis=-1)
    mask = (np.hypot(q[..., 0], q[..., 1]) <= 1.0) & (np.hypot(q[..., 0], q[..., 1]) > 0)
    return q, mask


def noisy(C, rel, seed):
    rng = np.random.default_rng(seed)
    err = rel * np.abs(C).max() * np.ones_like(C)
    return C + rng.normal(size=C.shape) * err, err


def test_the_quartic_form_of_a_tensor_predicts_its_correlations():
    t = ElasticTensor.oblique(5.0, 2.0, 0.8, 0.9, 0.5, -0.3)
    q, _ = grid()
    np.testing.assert_allclose(quartic_correlations(quartic_coefficients(t, g=2.0), q), stress_correlations(t, q, g=2.0),
                               atol=1e-12)


def test_isotropic_fit_recovers_young_modulus():
    K, mu, g = 3.0, 1.0, 0.5
    q, mask = grid()
    C = stress_correlations(ElasticTensor.isotropic(K, mu), q, g=g)
    y, err = noisy(C, 0.02, 1)
    fit = fit_quartic(q, y, err, mask, model="isotropic")
    gY = g * 4 * K * mu / (K + mu)
    assert fit.derived["gY"] == pytest.approx(gY, rel=0.01)
    assert fit.stderr["c"] > 0
    assert 0.7 < fit.redchi < 1.3  # noise model is exactly the one fitted


def test_square_fit_recovers_shape_ratio():
    K, mu_p, mu_s = 3.0, 1.5, 0.4
    C_A = (K + mu_p) / (4 * K * mu_p)
    C_B = 1 / mu_s - 1 / mu_p
    q, mask = grid()
    C = stress_correlations(ElasticTensor.square(K, mu_p, mu_s), q)
    y, err = noisy(C, 0.02, 2)
    fit = fit_quartic(q, y, err, mask, model="square")
    ratio, ratio_err = fit.derived["C_B_over_C_A"], fit.derived_stderr["C_B_over_C_A"]
    assert 0 < ratio_err < 0.1 * ratio
    assert abs(ratio - C_B / C_A) < 4 * ratio_err
    assert fit.derived["g_over_C_A"] == pytest.approx(1 / C_A, rel=0.02)
    # An isotropic model cannot describe it: much worse chi2.
    iso = fit_quartic(q, y, err, mask, model="isotropic")
    assert iso.chi2 > 5 * fit.chi2


def test_general_fit_recovers_rotated_tensor():
    t = ElasticTensor.square(3.0, 1.5, 0.4).rotated(0.4)
    q, mask = grid()
    y, err = noisy(stress_correlations(t, q), 0.01, 3)
    fit = fit_quartic(q, y, err, mask, model="general")
    want = quartic_coefficients(t)
    np.testing.assert_allclose(fit.coefficients, want, atol=0.05 * np.abs(want).max())
    assert "reduced chi2" in fit.report()


def test_bad_model_and_too_few_points():
    q, mask = grid()
    C = np.zeros(q.shape[:-1] + (3, 3))
    # 'cubic' is a 3D model now: a name unknown in every dimension names the 2D choices.
    with pytest.raises(ValueError, match="unknown model 'hexagonal'; choose one of 'isotropic', 'square', 'general'"):
        fit_quartic(q, C, C, mask, model="hexagonal")
    with pytest.raises(ValueError, match=r"^model 'cubic' applies to 3D data, not 2D$"):
        fit_quartic(q, C, C, mask, model="cubic")
    with pytest.raises(ValueError, match="need at least 3 q points"):
        fit_quartic(q, C, C, np.zeros_like(mask), model="isotropic")


def test_r_squared_values():
    y = np.array([0.0, 1.0, 2.0, 3.0])
    assert r_squared(y, y) == 1.0
    assert r_squared(y, np.full(4, y.mean())) == 0.0
    assert r_squared(y, -y) < 0
    r2 = compare_profiles({k: y for k in ("xxxx", "yyyy", "xyxy", "xxyy", "xxxy", "yyxy")}, {k: y for k in ("xxxx", "yyyy", "xyxy", "xxyy", "xxxy", "yyxy")})
    assert set(r2.values()) == {1.0}


def test_noise_term_recovers_white_background():
    """Transverse correlations plus white (unbalanced) noise: the noise model finds both."""
    q, mask = grid()
    C = stress_correlations(ElasticTensor.isotropic(2.0, 1.0), q)
    white = np.array([0.3, 0.3, 0.1, 0.1, 0.0, 0.0])  # xxxx, yyyy, xyxy, xxyy, xxxy, yyxy
    total = model_maps(quartic_coefficients(ElasticTensor.isotropic(2.0, 1.0)), q, noise=white)
    nonzero = np.any(q != 0, axis=-1)
    np.testing.assert_allclose((total - C)[nonzero][:, 0, 0], 0.3)
    np.testing.assert_allclose((total - C)[nonzero][:, 1, 0], 0.1)  # symmetric fill of xxyy
    assert np.all(total[~nonzero] == 0.0)  # q = 0 stays excluded
    y, err = noisy(total, 0.01, 4)
    fit = fit_quartic(q, y, err, mask, model="isotropic", noise=True)
    np.testing.assert_allclose(fit.noise, white, atol=0.02)
    assert fit.derived["gY"] == pytest.approx(8 / 3, rel=0.03)
    plain = fit_quartic(q, y, err, mask, model="isotropic")
    assert plain.chi2 > 3 * fit.chi2


def test_scaled_model_measures_g_for_a_known_tensor():
    """With the elastic tensor known independently, one number is left: the prefactor g."""
    t = ElasticTensor.square(3.0, 1.5, 0.4)
    q, mask = grid()
    y, err = noisy(stress_correlations(t, q, g=0.37), 0.02, 5)
    fit = fit_quartic(q, y, err, mask, model="scaled", base=quartic_coefficients(t))
    assert abs(fit.derived["g"] - 0.37) < 4 * fit.derived_stderr["g"] < 0.05
    # The wrong tensor (isotropic with the same bulk modulus) fits much worse.
    wrong = fit_quartic(q, y, err, mask, model="scaled", base=quartic_coefficients(ElasticTensor.isotropic(3.0, 1.5)))
    assert wrong.chi2 > 3 * fit.chi2
    with pytest.raises(ValueError, match="model 'scaled' needs base"):
        fit_quartic(q, y, err, mask, model="scaled")


def test_models_by_name_and_from_a_tensor_fit_alike():
    """A sum by name, the shape of a tensor given as its quartic form or as the tensor: the same fits."""
    from stresscorr.theory.models import ScaledModel, SquareModel, NoiseModel

    t = ElasticTensor.square(3.0, 1.5, 0.4)
    q, mask = grid()
    y, err = noisy(stress_correlations(t, q), 0.02, 6)
    by_name = fit_quartic(q, y, err, mask, model="square", noise=True)
    by_model = fit_model(SquareModel() + NoiseModel(), q, y, err, mask)
    assert by_name.model.name == "square+noise"
    assert by_name.params == by_model.params and by_name.derived == by_model.derived
    scaled = fit_quartic(q, y, err, mask, model="scaled", base=quartic_coefficients(t))
    assert scaled.params == fit_model(ScaledModel.from_tensor(t), q, y, err, mask).params
    np.testing.assert_array_equal(model_maps(by_name.coefficients, q, noise=by_name.noise),
                                  by_name.correlations(q))


def test_amplitude_shape_fit_on_bins_recovers_an_exact_cubic_shape():
    """3D: fit() of an amplitude x shape model to bin means (the bins as the target's operator):
    exact correlations give the tensor's shape and g C11 back, from the grid of starts and from a
    given start (the jackknife's, the full fit's shape) alike."""
    from stresscorr.fitting import FitTarget, fit
    from stresscorr.reduction import SphereReduction
    from stresscorr.theory.models import CubicModel
    from stresscorr.theory.notation import notation
    from stresscorr.theory.predictions import Basis

    rules = SphereReduction()
    grid3 = np.stack(np.meshgrid(*(2 * np.pi * np.arange(-6, 6) / 12.0,) * 3, indexing="ij"), axis=-1)
    band_q = grid3.reshape(-1, 3)[rules.band_modes(grid3, 1.0, (0.0, 2.6))]
    C = stress_correlations(ElasticTensor.cubic(5.0, 1.5, 0.6), band_q, g=1.0)
    values = np.stack([C[:, a, b] for a, b in notation(3).correlation_pairs], axis=-1)
    bins = rules.bins(band_q)
    target = FitTarget(Basis.at(band_q), values, bins.apply(values), np.ones(21), operator=bins.apply)
    full = fit(CubicModel(), target)
    np.testing.assert_allclose(full.values, [5.0, 0.3, 0.12], rtol=1e-6)
    assert full.wrss < 1e-12 * np.sum(target.y**2) and full.n_data == target.y.size
    again = fit(CubicModel(), target, start=full.values[1:])
    np.testing.assert_allclose(again.values, full.values, rtol=1e-9)
