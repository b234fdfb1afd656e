"""Models of C_ab(q): predictions equal the tensor theory, registry, composition, one Airy vector."""

import re
from pathlib import Path

import numpy as np
import pytest

from stresscorr.cli import main
from stresscorr.fitting import fit_model
from stresscorr.theory import MODELS, ElasticTensor, Model, get_model, quartic_coefficients, stress_correlations
from stresscorr.theory.models import (
    NoiseModel,
    QuarticModel,
    ScaledModel,
    SquareModel,
    SumModel,
    config_choices,
    from_config,
    register,
)

ISOTROPIC = ElasticTensor.isotropic(2.0, 1.0)
SQUARE = ElasticTensor.square(3.0, 1.5, 0.4).rotated(0.0)
OBLIQUE = ElasticTensor.oblique(5.0, 2.0, 0.8, 0.9, 0.5, -0.3)

# Every registered frozen model with a tensor of its symmetry. A model that is not an elastic
# prediction by itself (noise) is checked as a sum with one that is.
CASES = {
    "isotropic": (lambda: get_model("isotropic"), ISOTROPIC),
    "square": (lambda: get_model("square"), SQUARE),
    "general": (lambda: get_model("general"), OBLIQUE),
    "scaled": (lambda: ScaledModel.from_tensor(OBLIQUE), OBLIQUE),
    "noise": (lambda: get_model("isotropic+noise"), ISOTROPIC),
}
# The thermal models: built from a tensor (and k_B T); their prediction is the ensembles module's.
THERMAL_CASES = {
    "thermal": (lambda t: get_model("thermal", tensor=t, kT=0.7)),
    "thermal_free": (lambda t: get_model("thermal_free", tensor=t, kT=0.3)),
}


def wavevectors(n=40, seed=7):
    q = np.random.default_rng(seed).normal(size=(2, n))
    return np.concatenate([q[0], [0.0, 1.0, 0.0]]), np.concatenate([q[1], [0.0, 0.0, 1.0]])


def test_every_registered_model_has_a_case():
    assert set(CASES) | set(THERMAL_CASES) == set(MODELS), "a new model needs its case here"


@pytest.mark.parametrize("name", CASES)
def test_prediction_equals_tensor_theory(name):
    build, tensor = CASES[name]
    model = build()
    qx, qy = wavevectors()
    g = 0.7
    C = model.correlations(model.parameters_for(tensor, g=g), qx, qy)
    want = stress_correlations(tensor, qx, qy, g=g)
    assert C.shape == qx.shape + (3, 3)
    np.testing.assert_allclose(C, want, rtol=1e-12, atol=1e-13 * np.abs(want).max())
    assert np.all(C[(qx == 0) & (qy == 0)] == 0.0)  # q = 0, the mean stress, is not predicted


@pytest.mark.parametrize("name", CASES)
def test_prediction_is_transverse(name):
    build, tensor = CASES[name]
    model = build()
    qx, qy = wavevectors()
    C = model.correlations(model.parameters_for(tensor), qx, qy)
    # q_i sigma_ij = 0 for s = (xx, yy, xy): q_x s_xx + q_y s_xy = 0 and q_x s_xy + q_y s_yy = 0.
    scale = np.abs(C).max()
    np.testing.assert_allclose(qx[:, None] * C[:, 0, :] + qy[:, None] * C[:, 2, :], 0.0, atol=1e-13 * scale)
    np.testing.assert_allclose(qx[:, None] * C[:, 2, :] + qy[:, None] * C[:, 1, :], 0.0, atol=1e-13 * scale)


def test_white_noise_is_flat_and_not_transverse():
    qx, qy = wavevectors()
    values = np.array([0.3, 0.2, 0.1, 0.05, -0.02, 0.01])  # xxxx, yyyy, xyxy, xxyy, xxxy, yyxy
    C = NoiseModel().correlations(values, qx, qy)
    nonzero = (qx != 0) | (qy != 0)
    np.testing.assert_array_equal(C[nonzero][:, 0, 0], 0.3)
    np.testing.assert_array_equal(C[nonzero][:, 1, 0], 0.05)
    np.testing.assert_array_equal(C[nonzero][:, 0, 1], 0.05)
    assert np.all(C[~nonzero] == 0.0)


def test_parameters_for_refuses_a_tensor_of_lower_symmetry():
    with pytest.raises(ValueError, match="not of the 'isotropic' model's form"):
        get_model("isotropic").parameters_for(SQUARE)
    with pytest.raises(ValueError, match="not of the 'square' model's form"):
        get_model("square").parameters_for(SQUARE.rotated(0.3))


def test_derived_quantities_of_the_square_model():
    K, mu_p, mu_s, g = 3.0, 1.5, 0.4, 0.7
    C_A = (K + mu_p) / (4 * K * mu_p)
    C_B = 1 / mu_s - 1 / mu_p
    model = SquareModel()
    p = model.parameters_for(SQUARE, g=g)
    params = dict(zip(model.param_names, p))
    derived, errors = model.derived(params, {n: 0.0 for n in params}, np.zeros((2, 2)))
    assert derived["C_B_over_C_A"] == pytest.approx(C_B / C_A, rel=1e-12)
    assert derived["g_over_C_A"] == pytest.approx(g / C_A, rel=1e-12)
    assert errors == {"g_over_C_A": 0.0, "C_B_over_C_A": 0.0}
    # What the tensor fixes by itself (no g) is the shape ratio, computed from the moduli.
    assert model.tensor_values(SQUARE)["C_B_over_C_A"] == pytest.approx(C_B / C_A, rel=1e-12)
    iso = get_model("isotropic")
    p_iso = iso.parameters_for(ISOTROPIC, g=g)
    derived, _ = iso.derived({"c": p_iso[0]}, {"c": 0.0}, np.zeros((1, 1)))
    assert derived["gY"] == pytest.approx(g * 4 * 2.0 * 1.0 / 3.0, rel=1e-12)


# ------------------------------------------------------------------------ registry
def test_registry_names_and_config_choices():
    assert list(MODELS) == ["isotropic", "square", "general", "scaled", "noise", "thermal", "thermal_free"]
    # scaled needs a tensor (given by the comparison), noise is a flag
    assert config_choices() == ("isotropic", "square", "general", "thermal", "thermal_free")
    for name, cls in MODELS.items():
        assert cls.name == name and issubclass(cls, Model)


def test_unknown_model_names_the_valid_choices():
    choices = "'isotropic', 'square', 'general', 'scaled', 'noise', 'thermal', 'thermal_free'"
    with pytest.raises(ValueError, match=re.escape(f"unknown model 'cubic'; choose one of {choices} (or several joined with '+'")):
        get_model("cubic")
    with pytest.raises(ValueError, match=re.escape(f"unknown model 'cubic'; choose one of {choices}")):
        get_model("isotropic+cubic")
    with pytest.raises(ValueError, match="choose one of"):
        get_model("")
    with pytest.raises(TypeError, match="model 'isotropic' takes no option 'base'"):
        get_model("isotropic", base=np.ones(5))
    with pytest.raises(ValueError, match="model 'scaled' needs base"):
        get_model("scaled")


def test_cli_model_choices_are_the_config_choices(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["analyze", "a.npz", "--format", "npz", "--out", "x", "--model", "scaled"]) == 2
    err = capsys.readouterr().err
    assert "argument --model: invalid choice: 'scaled' (choose from" in err
    assert all(repr(n) in err or n in err for n in config_choices())


def test_register_adds_one_class_and_refuses_clashes():
    class Hexatic(QuarticModel):
        name = "hexatic-test"
        label = "hexatic"
        param_names = ("c",)

        def guess(self, data):
            return np.ones(1), np.ones(1)

        def quartic_coefficients(self, params):
            c = params[0]
            return np.array([c, 0.0, 2 * c, 0.0, c])

    try:
        assert register(Hexatic) is Hexatic
        assert isinstance(get_model("hexatic-test+noise").parts[0], Hexatic)
        with pytest.raises(ValueError, match="model name 'hexatic-test' is taken by Hexatic"):
            register(type("Other", (Hexatic,), {"name": "hexatic-test"}))
    finally:
        MODELS.pop("hexatic-test", None)
    with pytest.raises(ValueError, match=re.escape("a model class needs a name without '+'")):
        register(type("Bad", (Hexatic,), {"name": "a+b"}))


# ------------------------------------------------------------------------ composition
@pytest.mark.parametrize(
    "name, n_params, label",
    [
        ("isotropic+noise", 7, "isotropic + white noise"),
        ("square+noise", 8, "square + white noise"),
        ("general+noise", 11, "general + white noise"),
    ],
)
def test_composite_name_and_parameters(name, n_params, label):
    model = get_model(name)
    assert isinstance(model, SumModel)
    assert model.name == name and model.label == label
    assert model.n_params == n_params == len(set(model.param_names))
    assert model.param_names[-6:] == tuple(f"noise_{n}" for n in ("xxxx", "yyyy", "xyxy", "xxyy", "xxxy", "yyxy"))
    assert (get_model(name.split("+")[0]) + NoiseModel()).name == name
    assert len(model.bounds[0]) == n_params


def test_sums_flatten_and_refuse_shared_parameters():
    nested = (get_model("isotropic") + get_model("noise")) + get_model("general")
    assert nested.name == "isotropic+noise+general" and len(nested.parts) == 3
    with pytest.raises(ValueError, match="share parameter names 'noise_xxxx', .*a parameter belongs to one part"):
        get_model("noise+noise")
    with pytest.raises(ValueError, match="share parameter names 'c'"):
        get_model("isotropic") + ScaledModel.from_tensor(ISOTROPIC)
    scaled = get_model("scaled+noise", base=quartic_coefficients(OBLIQUE))
    assert scaled.n_params == 7 and scaled.name == "scaled+noise"


def test_from_config_adds_noise():
    assert from_config({"model": "square", "noise": False}).name == "square"
    assert from_config({"model": "square", "noise": True}).name == "square+noise"


def test_sum_predicts_nothing_where_a_part_predicts_nothing():
    qx, qy = np.array([0.0, 1.0]), np.array([0.0, 0.5])
    model = get_model("general+noise")
    # D = -q_x^4 is negative off the q_y axis: no prediction there, noise included.
    C = model.correlations(np.array([-1.0, 0, 0, 0, 0, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5]), qx, qy)
    np.testing.assert_array_equal(C, 0.0)


class Fixed(QuarticModel):
    """A prediction without free parameters (as a thermal model with known T would be)."""

    name = "fixed-test"
    label = "fixed"

    def __init__(self, tensor, g):
        self.coefficients = quartic_coefficients(tensor, g=g)

    def quartic_coefficients(self, params):
        return self.coefficients


def grid(m=24):
    n = np.arange(-m // 2, m // 2)
    qx, qy = np.meshgrid(2 * np.pi * n / 40.0, 2 * np.pi * n / 40.0, indexing="ij")
    return qx, qy, (np.hypot(qx, qy) <= 1.0) & (np.hypot(qx, qy) > 0)


def test_a_model_without_parameters_is_evaluated_and_composes():
    qx, qy, mask = grid()
    fixed = Fixed(SQUARE, 0.5)
    white = np.array([0.3, 0.3, 0.1, 0.1, 0.0, 0.0])
    exact = (fixed + NoiseModel()).correlations(white, qx, qy)
    err = 0.01 * np.abs(exact).max() * np.ones_like(exact)
    y = exact + np.random.default_rng(4).normal(size=exact.shape) * err
    alone = fit_model(fixed, qx, qy, y, err, mask)
    assert alone.params == {} and alone.message == "no free parameters"
    assert alone.dof == 6 * int(mask.sum())  # every (q, component) point, no parameter
    assert alone.covariance.shape == (0, 0)
    both = fit_model(fixed + NoiseModel(), qx, qy, y, err, mask)
    assert both.model.name == "fixed-test+noise" and both.model.n_params == 6
    np.testing.assert_allclose(both.noise, white, atol=0.02)
    assert alone.chi2 > 3 * both.chi2
    np.testing.assert_array_equal(both.coefficients, fixed.coefficients)


def test_bounds_are_honoured():
    class Bounded(type(get_model("isotropic"))):
        @property
        def bounds(self):
            return np.array([0.5]), np.array([np.inf])

    qx, qy, mask = grid()
    C = stress_correlations(ISOTROPIC, qx, qy)  # c = 1/Y = 0.375
    fit = fit_model(Bounded(), qx, qy, C, 0.01 * np.ones_like(C), mask)
    assert fit.params["c"] == pytest.approx(0.5, rel=1e-6)
    free = fit_model(get_model("isotropic"), qx, qy, C, 0.01 * np.ones_like(C), mask)
    assert free.params["c"] == pytest.approx(0.375, rel=1e-9)


# ------------------------------------------------------------------------ one Airy vector
SOURCE = Path(__file__).resolve().parents[2] / "src" / "stresscorr"
# (q_y^2, q_x^2, ...) written out, in any spelling: qy * qy, qy**2, q_y * q_y, q[1] ** 2 ...
_Q = r"(?:q_?[xy]|q\[[01]\]|q\[\.\.\., *[01]\])"
AIRY = re.compile(rf"{_Q}\s*(?:\*\*\s*2|\*\s*{_Q})\s*,\s*{_Q}\s*(?:\*\*\s*2|\*\s*{_Q})")
QUARTIC = re.compile(rf"{_Q}\s*\*\*\s*4\s*,\s*{_Q}\s*\*\*\s*3")


def test_airy_vector_is_built_only_in_theory_predictions():
    assert AIRY.search("A = np.stack([qy * qy, qx * qx, -qx * qy], axis=-1)")
    assert AIRY.search("np.stack([q_y**2, q_x**2, -q_x * q_y])")
    assert QUARTIC.search("np.stack([qx**4, qx**3 * qy, qx**2 * qy**2])")
    offenders = []
    for path in sorted(SOURCE.rglob("*.py")):
        if path == SOURCE / "theory" / "predictions.py":
            continue
        text = path.read_text()
        for pattern in (AIRY, QUARTIC):
            for m in pattern.finditer(text):
                offenders.append(f"{path.relative_to(SOURCE)}:{text[:m.start()].count(chr(10)) + 1}: {m.group(0)}")
    assert not offenders, "build the Airy vector with stresscorr.theory.predictions:\n" + "\n".join(offenders)


# ------------------------------------------------------------------------ thermal models
from stresscorr.theory.ensembles import frozen_stress_correlations, thermal_stress_correlations  # noqa: E402
from stresscorr.theory.models import (  # noqa: E402
    FreeThermalModel,
    NotApplicable,
    ThermalModel,
    build_model,
    check_config_name,
    families,
    family_label,
)


@pytest.mark.parametrize("name", THERMAL_CASES)
@pytest.mark.parametrize("tensor", [ISOTROPIC, SQUARE.rotated(0.4), OBLIQUE], ids=["isotropic", "square", "oblique"])
def test_thermal_prediction_equals_the_ensembles_module(name, tensor):
    model = THERMAL_CASES[name](tensor)
    qx, qy = wavevectors()
    kT = model.kT if name == "thermal" else 0.45
    p = model.parameters_for(tensor, g=kT) if name == "thermal_free" else np.zeros(0)
    C = model.correlations(p, qx, qy)
    want = thermal_stress_correlations(tensor, qx, qy, kT=kT)
    np.testing.assert_allclose(C, want, rtol=1e-12, atol=1e-13 * np.abs(want).max())
    assert np.all(C[(qx == 0) & (qy == 0)] == 0.0)
    # Longitudinal, not transverse: B^T C = kT B^T V.
    div = qx[:, None] * C[:, 0, :] + qy[:, None] * C[:, 2, :]
    assert np.abs(div).max() > 0.1 * np.abs(C).max()


def test_thermal_model_has_no_free_parameter_and_knows_its_inputs():
    model = get_model("thermal", tensor=ISOTROPIC, kT=0.2)
    assert isinstance(model, ThermalModel) and model.n_params == 0 and model.param_names == ()
    assert model.family == "thermal" and families(model) == ("thermal",)
    free = get_model("thermal_free", tensor=ISOTROPIC, kT=0.2)
    assert isinstance(free, FreeThermalModel) and free.param_names == ("kT_fit",)
    assert free.bounds[0][0] == 0.0  # a negative thermal amplitude would be -C_thermal: no ensemble
    derived, errors = free.derived({"kT_fit": 0.3}, {"kT_fit": 0.02}, np.zeros((1, 1)))
    assert derived == {"thermal_amplitude_ratio": pytest.approx(1.5)} and errors == {"thermal_amplitude_ratio": pytest.approx(0.1)}
    assert [r.label for r in free.reported] == [
        "k_B T (fitted thermal amplitude)", "thermal amplitude / k_B T"]
    # Without k_B T the free model still has a shape (the tensor's), and no ratio.
    assert [r.key for r in get_model("thermal_free", tensor=ISOTROPIC).reported] == ["kT_fit"]


def test_thermal_models_without_their_inputs_are_not_applicable():
    with pytest.raises(NotApplicable, match=re.escape("model 'thermal' needs an elastic tensor")):
        get_model("thermal")
    with pytest.raises(NotApplicable, match=re.escape("model 'thermal' needs k_B T ([simulation] temperature or [theory] kT)")):
        get_model("thermal", tensor=ISOTROPIC)
    with pytest.raises(NotApplicable, match="model 'thermal_free' needs an elastic tensor"):
        build_model("isotropic+thermal_free", {"kT": 1.0})
    with pytest.raises(ValueError, match="kT must be a finite number > 0"):
        get_model("thermal", tensor=ISOTROPIC, kT=-1.0)
    with pytest.raises(TypeError, match="tensor must be an ElasticTensor"):
        get_model("thermal", tensor=np.eye(3), kT=1.0)
    assert issubclass(NotApplicable, ValueError)


def test_frozen_plus_thermal_is_the_white_local_covariance():
    """isotropic+thermal at g = kT is g V at every q != 0 (docs/theory.md: one Gaussian, split in two)."""
    g = 0.6
    model = build_model("isotropic+thermal", {"tensor": ISOTROPIC, "kT": g})
    assert model.name == "isotropic+thermal" and model.n_params == 1  # the thermal part is fixed
    assert family_label(model) == "frozen+thermal"
    qx, qy = wavevectors()
    C = model.correlations(get_model("isotropic").parameters_for(ISOTROPIC, g=g), qx, qy)
    ok = (qx != 0) | (qy != 0)
    np.testing.assert_allclose(C[ok], np.broadcast_to(g * ISOTROPIC.voigt, C[ok].shape), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(get_model("isotropic").correlations(get_model("isotropic").parameters_for(ISOTROPIC, g=g), qx, qy),
                               frozen_stress_correlations(ISOTROPIC, qx, qy, g=g), rtol=1e-9, atol=1e-12)


def test_families_of_sums_and_split():
    context = {"tensor": SQUARE, "kT": 1.0}
    assert family_label(build_model("noise")) == "none"
    assert family_label(build_model("square+noise", context)) == "frozen"
    assert family_label(build_model("thermal+noise", context)) == "thermal"
    assert family_label(build_model("scaled+thermal+noise", context)) == "frozen+thermal"
    model = build_model("square+thermal+noise", context)
    parts = model.split(np.arange(8.0))
    assert [p.name for p, _ in parts] == ["square", "thermal", "noise"]
    assert [v.tolist() for _, v in parts] == [[0.0, 1.0], [], [2.0, 3.0, 4.0, 5.0, 6.0, 7.0]]
    # build_model passes each part only the options it takes; scaled takes the tensor's shape.
    np.testing.assert_array_equal(build_model("scaled", context).base, quartic_coefficients(SQUARE))


@pytest.mark.parametrize("name, ok", [
    ("isotropic", "isotropic"), ("isotropic+thermal", "isotropic+thermal"), (" thermal + noise", "thermal+noise"),
    ("square+thermal+noise", "square+thermal+noise"),
])
def test_config_names_accept_sums(name, ok):
    assert check_config_name(name) == ok


@pytest.mark.parametrize("name, message", [
    ("cubic", "must be one of 'isotropic', 'square', 'general', 'thermal', 'thermal_free' (got 'cubic')"),
    ("noise", "must be one of"),
    ("scaled", "must be one of"),
    ("isotropic+cubic", "or several of them and 'noise' joined with '+'"),
    ("thermal+thermal", "each once"),
])
def test_config_names_refuse_unknown_parts(name, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        check_config_name(name)
