"""Models of C_ab(q) in 2D and 3D: predictions equal the tensor theory, the one registry, composition,
one Airy vector."""

import re
from pathlib import Path

import numpy as np
import pytest
from theory_cases import divergence, random_tensor

from stresscorr.cli import main
from stresscorr.fitting import fit_model
from stresscorr.theory import MODELS, ElasticTensor, Model, get_model, quartic_coefficients, stress_correlations
from stresscorr.theory import notation as nt
from stresscorr.theory.models import (
    AmplitudeShapeModel,
    CubicModel,
    MisfitCubicModel,
    MisfitIsotropicModel,
    MisfitScaledModel,
    NoiseModel,
    PoissonIsotropicModel,
    QuarticModel,
    ScaledModel,
    ScaledTensorModel,
    SquareModel,
    SumModel,
    applicable,
    config_choices,
    from_config,
    register,
)
from stresscorr.theory.predictions import misfit_stress_correlations, transverse_projector

ISOTROPIC = ElasticTensor.isotropic(2.0, 1.0)
SQUARE = ElasticTensor.square(3.0, 1.5, 0.4).rotated(0.0)
OBLIQUE = ElasticTensor.oblique(5.0, 2.0, 0.8, 0.9, 0.5, -0.3)

K3, MU3 = 2.5, 1.1
ISOTROPIC_3D = ElasticTensor.isotropic(K3, MU3, dim=3)
CUBIC = ElasticTensor.cubic(5.0, 1.5, 0.6)
TRICLINIC = random_tensor(np.random.default_rng(11), 3)


def poisson_params(g):
    """``(g C11, nu)`` of the 3D isotropic solid (K3, MU3): its stress-only prediction at ``g``."""
    return np.array([g * (K3 + 4 * MU3 / 3), (3 * K3 - 2 * MU3) / (2 * (3 * K3 + MU3))])


def cubic_params(g):
    C11, C12, C44 = CUBIC.cubic_constants
    return np.array([g * C11, C12 / C11, C44 / C11])


def isotropic_misfit_amplitude(g):
    """``g c^2`` with ``s(n) = c P(n)``, ``c = 2 mu (3 lam + 2 mu) / (lam + 2 mu)``: the isotropic
    misfit of (K3, MU3) at ``g`` as ``amplitude P_ij P_kl``."""
    lam = K3 - 2 * MU3 / 3
    return g * (2 * MU3 * (3 * lam + 2 * MU3) / (lam + 2 * MU3)) ** 2


# Every registered frozen model, in every dimension it applies to, with a tensor of its symmetry:
# id -> (dim, build, tensor, parameters at g, theory at g). In 2D the parameters are the model's
# own parameters_for; a model that is not an elastic prediction by itself (noise) is checked as
# a sum with one that is.
CASES = {
    "2D-isotropic": (2, lambda: get_model("isotropic"), ISOTROPIC, None, stress_correlations),
    "2D-square": (2, lambda: get_model("square"), SQUARE, None, stress_correlations),
    "2D-general": (2, lambda: get_model("general"), OBLIQUE, None, stress_correlations),
    "2D-scaled": (2, lambda: ScaledModel.from_tensor(OBLIQUE), OBLIQUE, None, stress_correlations),
    "2D-noise": (2, lambda: get_model("isotropic+noise"), ISOTROPIC, None, stress_correlations),
    "3D-isotropic": (3, lambda: get_model("isotropic", dim=3), ISOTROPIC_3D, poisson_params, stress_correlations),
    "3D-cubic": (3, lambda: get_model("cubic", dim=3), CUBIC, cubic_params, stress_correlations),
    "3D-scaled": (3, lambda: ScaledModel.from_tensor(TRICLINIC), TRICLINIC, lambda g: np.array([g]), stress_correlations),
    "3D-noise": (3, lambda: get_model("cubic+noise", dim=3), CUBIC, lambda g: np.concatenate([cubic_params(g), np.zeros(21)]),
                 stress_correlations),
    "3D-misfit-cubic": (3, lambda: get_model("misfit-cubic", dim=3), CUBIC,
                        lambda g: np.array([g * CUBIC.cubic_constants[0] ** 2, *cubic_params(g)[1:]]), misfit_stress_correlations),
    "3D-misfit-isotropic": (3, lambda: get_model("misfit-isotropic", dim=3), ISOTROPIC_3D,
                            lambda g: np.array([isotropic_misfit_amplitude(g)]), misfit_stress_correlations),
    "3D-misfit-scaled": (3, lambda: get_model("misfit-scaled", dim=3, tensor=TRICLINIC), TRICLINIC,
                         lambda g: np.array([g]), misfit_stress_correlations),
}
# The thermal models: built from a tensor (and k_B T), in the tensor's dimension; their prediction is
# the ensembles module's.
THERMAL_CASES = {
    "thermal": (lambda t: get_model("thermal", dim=t.dim, tensor=t, kT=0.7)),
    "thermal_free": (lambda t: get_model("thermal_free", dim=t.dim, tensor=t, kT=0.3)),
}
THERMAL_TENSORS = [ISOTROPIC, SQUARE.rotated(0.4), OBLIQUE, ISOTROPIC_3D, CUBIC.rotated(nt.axis_rotation([1.0, 2.0, 3.0], 0.8))]
THERMAL_IDS = ["isotropic", "square", "oblique", "3D-isotropic", "3D-rotated-cubic"]


def wavevectors(n=40, seed=7, dim=2):
    """``n`` random wavevectors, then q = 0 and the unit vectors, ``(n + 1 + d, d)``."""
    q = np.random.default_rng(seed).normal(size=(dim, n))
    return np.concatenate([q.T, np.zeros((1, dim)), np.eye(dim)])


def at_zero(q):
    return np.all(q == 0, axis=-1)


def plain_products(q):
    """``P_a P_b`` of the plain components of the transverse projector: the isotropic misfit's shape."""
    P = transverse_projector(q)
    p = np.stack([P[..., i, j] for i, j in nt.notation(q.shape[-1]).pairs], axis=-1)
    return p[..., :, None] * p[..., None, :]


# ------------------------------------------------------------------------ the registry: every model, every dimension
def test_every_registered_model_has_a_case_in_every_dimension():
    covered = {(case.split("-", 1)[1], dim) for case, (dim, *_) in CASES.items()}
    covered |= {(name, t.dim) for name in THERMAL_CASES for t in THERMAL_TENSORS}
    assert covered == {(name, dim) for name, cls in MODELS.items() for dim in cls.dims}, "a new model needs its case here"


def test_every_model_is_registered_and_declares_its_dimensions():
    for name, cls in MODELS.items():
        assert cls.name == name and issubclass(cls, Model)
        assert cls.dims and set(cls.dims) <= {2, 3} and tuple(sorted(cls.dims)) == cls.dims
        for dim in (2, 3):
            assert applicable(name, dim) == (dim in cls.dims)
    # every concrete model class is a registered name or the form of one in a dimension
    import stresscorr.theory.models as models

    forms = {PoissonIsotropicModel: ("isotropic", 3, {}), ScaledTensorModel: ("scaled", 3, {"tensor": TRICLINIC})}
    for cls in (getattr(models, n) for n in models.__all__):
        if not (isinstance(cls, type) and issubclass(cls, Model)) or cls in (Model, SumModel, QuarticModel, AmplitudeShapeModel):
            continue
        if cls in forms:
            name, dim, options = forms[cls]
            assert MODELS[name] is not cls and isinstance(MODELS[name].for_dim(dim, **options), cls)
        else:
            assert MODELS[cls.name] is cls
    assert applicable("isotropic+noise", 3) and not applicable("square+noise", 3) and not applicable("hexagonal", 2)


def test_config_choices_by_dimension():
    assert config_choices(2) == ("isotropic", "square", "general", "thermal", "thermal_free")
    assert config_choices(3) == ("isotropic", "cubic", "misfit-isotropic", "misfit-cubic", "thermal", "thermal_free")
    # None: any dimension (the configuration is read before the data), in registry order
    assert config_choices() == config_choices(None) == (
        "isotropic", "square", "general", "cubic", "misfit-isotropic", "misfit-cubic", "thermal", "thermal_free")
    for three_d_only in ("cubic", "misfit-cubic", "misfit-isotropic"):
        assert three_d_only in config_choices(3) and three_d_only not in config_choices(2)
    for two_d_only in ("square", "general"):
        assert two_d_only in config_choices(2) and two_d_only not in config_choices(3)
    # scaled needs a tensor (given by the comparison), noise is a flag: neither is chosen by name
    assert not {"scaled", "misfit-scaled", "noise"} & set(config_choices())
    assert set(config_choices()) == set(config_choices(2)) | set(config_choices(3))


def test_a_model_without_a_form_in_a_dimension_is_not_applicable():
    from stresscorr.errors import InputError
    from stresscorr.theory.models import NotApplicable

    assert issubclass(NotApplicable, InputError)
    with pytest.raises(NotApplicable, match=re.escape("model 'square' applies to 2D data, not 3D")):
        get_model("square", dim=3)
    with pytest.raises(NotApplicable, match=re.escape("model 'general' applies to 2D data, not 3D")):
        get_model("general+noise", dim=3)
    with pytest.raises(NotApplicable, match=re.escape("model 'cubic' applies to 3D data, not 2D")):
        get_model("cubic")
    with pytest.raises(NotApplicable, match=re.escape("model 'misfit-cubic' applies to 3D data, not 2D")):
        get_model("misfit-cubic", dim=2)
    with pytest.raises(NotApplicable, match=re.escape("model 'scaled' in 3D needs a 3D elastic tensor")):
        get_model("scaled", dim=3)
    with pytest.raises(NotApplicable, match=re.escape("model 'scaled' in 3D needs a 3D elastic tensor")):
        get_model("scaled", dim=3, tensor=OBLIQUE)
    with pytest.raises(NotApplicable, match=re.escape("model 'misfit-scaled' needs a 3D elastic tensor")):
        get_model("misfit-scaled", dim=3)
    with pytest.raises(NotApplicable, match=re.escape("model 'thermal' for 3D data needs a 3D tensor, got a 2D one")):
        get_model("thermal", dim=3, tensor=ISOTROPIC, kT=1.0)
    with pytest.raises(ValueError, match=re.escape("dim must be 2 or 3, got 4")):
        get_model("isotropic", dim=4)


def test_the_3d_forms_of_the_names():
    iso = get_model("isotropic", dim=3)
    assert isinstance(iso, PoissonIsotropicModel) and iso.dim == 3
    assert iso.param_names == ("g_C11", "nu") and iso.separable and iso.shape_names == ("nu",)
    assert iso.n_components == 6 and iso.family == "frozen"
    assert get_model("isotropic").param_names == ("c",) and get_model("isotropic").dim == 2  # the 2D form
    cubic = get_model("cubic", dim=3)
    assert isinstance(cubic, CubicModel) and cubic.param_names == ("g_C11", "r12", "r44")
    lo, hi = cubic.bounds
    assert lo[0] == -np.inf and hi[0] == np.inf and len(lo) == 3
    scaled = get_model("scaled", dim=3, tensor=TRICLINIC)
    assert isinstance(scaled, ScaledTensorModel) and scaled.param_names == ("g",) and scaled.given is TRICLINIC
    assert ScaledModel.from_tensor(TRICLINIC).param_names == ("g",) and ScaledModel.from_tensor(OBLIQUE).param_names == ("c",)
    assert isinstance(get_model("misfit-isotropic", dim=3), MisfitIsotropicModel)
    assert get_model("misfit-isotropic", dim=3).param_names == ("amplitude",)
    assert isinstance(get_model("misfit-cubic", dim=3), MisfitCubicModel)
    assert get_model("misfit-cubic", dim=3).param_names == ("amplitude", "r12", "r44")
    assert isinstance(get_model("misfit-scaled", dim=3, tensor=CUBIC), MisfitScaledModel)
    assert get_model("misfit-scaled", dim=3, tensor=CUBIC).param_names == ("misfit_variance",)
    # the shape's derived quantity: the Zener ratio 2 C44 / (C11 - C12) (1 for an isotropic solid)
    assert cubic.shape_derived(cubic_params(1.0)[1:])["zener_ratio"] == pytest.approx(2 * 0.6 / 3.5)
    assert iso.shape_derived(poisson_params(1.0)[1:])["zener_ratio"] == pytest.approx(1.0)
    assert iso.tensor(poisson_params(1.0)[1:]).is_isotropic


@pytest.mark.parametrize("name", CASES)
def test_prediction_equals_tensor_theory(name):
    dim, build, tensor, params, theory = CASES[name]
    model = build()
    assert model.dim == dim
    q = wavevectors(dim=dim)
    g = 0.7
    p = model.parameters_for(tensor, g=g) if params is None else params(g)
    C = model.correlations(p, q)
    want = theory(tensor, q, g=g)
    n = nt.notation(dim).n_components
    assert C.shape == q.shape[:-1] + (n, n)
    np.testing.assert_allclose(C, want, rtol=1e-12, atol=1e-13 * np.abs(want).max())
    assert np.all(C[at_zero(q)] == 0.0)  # q = 0, the mean stress, is not predicted


@pytest.mark.parametrize("name", CASES)
def test_prediction_is_transverse(name):
    dim, build, tensor, params, _ = CASES[name]
    model = build()
    q = wavevectors(dim=dim)
    C = model.correlations(model.parameters_for(tensor) if params is None else params(1.0), q)
    # q_i sigma_ij = 0 for every column of C (2D: q_x s_xx + q_y s_xy = 0 and q_x s_xy + q_y s_yy = 0).
    scale = np.abs(C).max()
    np.testing.assert_allclose(divergence(C, q), 0.0, atol=1e-13 * scale * np.abs(q).max())
    if dim == 2:
        qx, qy = q[:, 0], q[:, 1]
        np.testing.assert_allclose(qx[:, None] * C[:, 0, :] + qy[:, None] * C[:, 2, :], 0.0, atol=1e-13 * scale)
        np.testing.assert_allclose(qx[:, None] * C[:, 2, :] + qy[:, None] * C[:, 1, :], 0.0, atol=1e-13 * scale)


def test_3d_amplitude_shape_models_scale_with_their_amplitude_and_take_their_shape_from_a_tensor():
    q = wavevectors(dim=3)
    ok = ~at_zero(q)
    # isotropic at nu: the stress-only prediction of ElasticTensor.isotropic(K, mu, dim=3) (any K, mu of that nu)
    iso = get_model("isotropic", dim=3)
    for K, mu in ((1.0, 1.0), (4.0, 0.5)):
        nu = (3 * K - 2 * mu) / (2 * (3 * K + mu))
        t = ElasticTensor.isotropic(K, mu, dim=3)
        want = stress_correlations(t, q, g=0.3)
        got = iso.correlations([0.3 * t.voigt[0, 0], nu], q)
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-13 * np.abs(want).max())
    # misfit-cubic: the misfit prediction of cubic(C11, C12, C44) at g is amplitude g C11^2 of cubic(1, r12, r44)
    mis = get_model("misfit-cubic", dim=3)
    unit = mis.correlations([1.0, 0.3, 0.45], q)
    np.testing.assert_allclose(unit, misfit_stress_correlations(ElasticTensor.cubic(1.0, 0.3, 0.45), q), rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(mis.correlations([2.5, 0.3, 0.45], q), 2.5 * unit, rtol=1e-14)
    assert np.all(np.linalg.matrix_rank(unit[ok], tol=1e-9) == 1)  # one stress function per mode
    # misfit-isotropic: amplitude P_ij P_kl, whatever the Poisson ratio
    np.testing.assert_allclose(get_model("misfit-isotropic", dim=3).correlations([1.7], q), 1.7 * plain_products(q),
                               rtol=1e-12, atol=1e-14)
    # a separable model predicts amplitude x unit(shape) on a basis; NaN at q = 0
    from stresscorr.theory.predictions import Basis

    basis = Basis.at(q)
    cubic = get_model("cubic", dim=3)
    raw = cubic.predict(cubic_params(2.0), basis)
    assert np.all(np.isnan(raw[basis.at_zero])) and not np.any(np.isnan(raw[~basis.at_zero]))
    np.testing.assert_allclose(raw[ok], 2.0 * CUBIC.cubic_constants[0] * cubic.unit(cubic_params(1.0)[1:], basis)[ok], rtol=1e-14)


def test_white_noise_is_flat_and_not_transverse():
    q = wavevectors()
    qx, qy = q[:, 0], q[:, 1]
    values = np.array([0.3, 0.2, 0.1, 0.05, -0.02, 0.01])  # xxxx, yyyy, xyxy, xxyy, xxxy, yyxy
    C = NoiseModel().correlations(values, q)
    nonzero = (qx != 0) | (qy != 0)
    np.testing.assert_array_equal(C[nonzero][:, 0, 0], 0.3)
    np.testing.assert_array_equal(C[nonzero][:, 1, 0], 0.05)
    np.testing.assert_array_equal(C[nonzero][:, 0, 1], 0.05)
    assert np.all(C[~nonzero] == 0.0)


def test_3d_white_noise_has_21_parameters_and_is_a_constant_symmetric_matrix():
    model = NoiseModel(dim=3)
    names = nt.notation(3).correlation_names
    assert model.dim == 3 and model.n_params == 21 and model.param_names == tuple(f"noise_{n}" for n in names)
    assert get_model("noise", dim=3).n_params == 21 and NoiseModel().n_params == 6
    q = wavevectors(dim=3)
    values = np.arange(1.0, 22.0)
    C = model.correlations(values, q)
    assert C.shape == q.shape[:-1] + (6, 6)
    nonzero = ~at_zero(q)
    np.testing.assert_array_equal(C[nonzero], np.broadcast_to(C[nonzero][0], C[nonzero].shape))  # constant off q = 0
    np.testing.assert_array_equal(C, np.swapaxes(C, -1, -2))  # symmetric
    for value, (a, b) in zip(values, nt.notation(3).correlation_pairs):
        assert np.all(C[nonzero][:, a, b] == value) and np.all(C[nonzero][:, b, a] == value)
    assert np.all(C[~nonzero] == 0.0)
    np.testing.assert_array_equal(model.parameters_for(CUBIC), np.zeros(21))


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
    assert list(MODELS) == ["isotropic", "square", "general", "scaled", "cubic", "misfit-isotropic", "misfit-cubic",
                            "misfit-scaled", "noise", "thermal", "thermal_free"]
    # scaled needs a tensor (given by the comparison), noise is a flag
    assert config_choices(2) == ("isotropic", "square", "general", "thermal", "thermal_free")
    for name, cls in MODELS.items():
        assert cls.name == name and issubclass(cls, Model)


def test_unknown_model_names_the_valid_choices():
    # the choices of the dimension asked for ('cubic' is a model now: of 3D data)
    choices = "'isotropic', 'square', 'general', 'scaled', 'noise', 'thermal', 'thermal_free'"
    with pytest.raises(ValueError, match=re.escape(f"unknown model 'hexagonal'; choose one of {choices} (or several joined with '+'")):
        get_model("hexagonal")
    with pytest.raises(ValueError, match=re.escape(f"unknown model 'hexagonal'; choose one of {choices}")):
        get_model("isotropic+hexagonal")
    choices_3d = "'isotropic', 'scaled', 'cubic', 'misfit-isotropic', 'misfit-cubic', 'misfit-scaled', 'noise', 'thermal', 'thermal_free'"
    with pytest.raises(ValueError, match=re.escape(f"unknown model 'hexagonal'; choose one of {choices_3d} (or several joined with '+'")):
        get_model("hexagonal", dim=3)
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


def test_3d_composite_name_and_parameters():
    model = get_model("isotropic+noise", dim=3)
    assert isinstance(model, SumModel) and model.dim == 3
    assert model.name == "isotropic+noise" and model.label == "isotropic (nu free) + white noise"
    assert model.n_params == 23 == len(set(model.param_names))
    assert model.param_names[:2] == ("g_C11", "nu")
    assert model.param_names[-21:] == tuple(f"noise_{n}" for n in nt.notation(3).correlation_names)
    assert (get_model("cubic", dim=3) + NoiseModel(dim=3)).name == "cubic+noise"
    assert len(model.bounds[0]) == 23


def test_a_sum_of_parts_of_different_dimensions_is_refused():
    with pytest.raises(ValueError, match=re.escape("the parts of 'isotropic+noise' are of different dimensions (2D, 3D)")):
        get_model("isotropic") + NoiseModel(dim=3)
    with pytest.raises(ValueError, match=re.escape("the parts of 'cubic+thermal' are of different dimensions (2D, 3D)")):
        get_model("cubic", dim=3) + get_model("thermal", tensor=ISOTROPIC, kT=1.0)
    with pytest.raises(ValueError, match=re.escape("the parts of 'isotropic+isotropic+noise' are of different dimensions (2D, 3D)")):
        SumModel((get_model("isotropic"), get_model("isotropic+noise", dim=3)))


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
    q = np.array([[0.0, 0.0], [1.0, 0.5]])
    model = get_model("general+noise")
    # D = -q_x^4 is negative off the q_y axis: no prediction there, noise included.
    C = model.correlations(np.array([-1.0, 0, 0, 0, 0, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5]), q)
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
    """The ``(m, m, 2)`` grid of wavevectors of a 40 x 40 box and the band 0 < |q| <= 1."""
    n = np.arange(-m // 2, m // 2)
    q = np.stack(np.meshgrid(2 * np.pi * n / 40.0, 2 * np.pi * n / 40.0, indexing="ij"), axis=-1)
    qa = np.linalg.norm(q, axis=-1)
    return q, (qa <= 1.0) & (qa > 0)


def test_a_model_without_parameters_is_evaluated_and_composes():
    q, mask = grid()
    fixed = Fixed(SQUARE, 0.5)
    white = np.array([0.3, 0.3, 0.1, 0.1, 0.0, 0.0])
    exact = (fixed + NoiseModel()).correlations(white, q)
    err = 0.01 * np.abs(exact).max() * np.ones_like(exact)
    y = exact + np.random.default_rng(4).normal(size=exact.shape) * err
    alone = fit_model(fixed, q, y, err, mask)
    assert alone.params == {} and alone.message == "no free parameters"
    assert alone.dof == 6 * int(mask.sum())  # every (q, component) point, no parameter
    assert alone.covariance.shape == (0, 0)
    both = fit_model(fixed + NoiseModel(), q, y, err, mask)
    assert both.model.name == "fixed-test+noise" and both.model.n_params == 6
    np.testing.assert_allclose(both.noise, white, atol=0.02)
    assert alone.chi2 > 3 * both.chi2
    np.testing.assert_array_equal(both.coefficients, fixed.coefficients)


def test_bounds_are_honoured():
    class Bounded(type(get_model("isotropic"))):
        @property
        def bounds(self):
            return np.array([0.5]), np.array([np.inf])

    q, mask = grid()
    C = stress_correlations(ISOTROPIC, q)  # c = 1/Y = 0.375
    fit = fit_model(Bounded(), q, C, 0.01 * np.ones_like(C), mask)
    assert fit.params["c"] == pytest.approx(0.5, rel=1e-6)
    free = fit_model(get_model("isotropic"), q, C, 0.01 * np.ones_like(C), mask)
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
@pytest.mark.parametrize("tensor", THERMAL_TENSORS, ids=THERMAL_IDS)
def test_thermal_prediction_equals_the_ensembles_module(name, tensor):
    model = THERMAL_CASES[name](tensor)
    assert model.dim == tensor.dim
    q = wavevectors(dim=tensor.dim)
    kT = model.kT if name == "thermal" else 0.45
    p = model.parameters_for(tensor, g=kT) if name == "thermal_free" else np.zeros(0)
    C = model.correlations(p, q)
    want = thermal_stress_correlations(tensor, q, kT=kT)
    np.testing.assert_allclose(C, want, rtol=1e-12, atol=1e-13 * np.abs(want).max())
    assert np.all(C[at_zero(q)] == 0.0)
    # Longitudinal, not transverse: B^T C = kT B^T V.
    div = divergence(C, q)[:, 0, :]  # q_i sigma_ix (2D: q_x s_xx + q_y s_xy)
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


@pytest.mark.parametrize("dim", [2, 3])
def test_frozen_plus_thermal_is_the_white_local_covariance(dim):
    """isotropic+thermal at g = kT is g V at every q != 0 (docs/theory.md: one Gaussian, split in two)."""
    g = 0.6
    tensor = {2: ISOTROPIC, 3: ISOTROPIC_3D}[dim]
    model = build_model("isotropic+thermal", {"tensor": tensor, "kT": g}, dim=dim)
    assert model.name == "isotropic+thermal" and model.dim == dim
    assert model.n_params == {2: 1, 3: 2}[dim]  # the thermal part is fixed (the frozen part: c; g_C11, nu)
    assert family_label(model) == "frozen+thermal"
    q = wavevectors(dim=dim)
    frozen = get_model("isotropic", dim=dim)
    p = frozen.parameters_for(tensor, g=g) if dim == 2 else poisson_params(g)
    C = model.correlations(p, q)
    ok = ~at_zero(q)
    np.testing.assert_allclose(C[ok], np.broadcast_to(g * tensor.voigt, C[ok].shape), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(frozen.correlations(p, q), frozen_stress_correlations(tensor, q, g=g), rtol=1e-9, atol=1e-12)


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


@pytest.mark.parametrize("name, dim, ok", [
    ("isotropic", None, "isotropic"), ("isotropic+thermal", None, "isotropic+thermal"), (" thermal + noise", None, "thermal+noise"),
    ("square+thermal+noise", None, "square+thermal+noise"), ("square+thermal+noise", 2, "square+thermal+noise"),
    ("cubic", None, "cubic"), ("isotropic+cubic", None, "isotropic+cubic"), ("misfit-cubic+noise", 3, "misfit-cubic+noise"),
    ("cubic + thermal", 3, "cubic+thermal"),
])
def test_config_names_accept_sums(name, dim, ok):
    assert check_config_name(name, dim) == ok


@pytest.mark.parametrize("name, dim, message", [
    ("cubic", 2, "must be one of 'isotropic', 'square', 'general', 'thermal', 'thermal_free' for 2D data (got 'cubic')"),
    ("square", 3, "must be one of 'isotropic', 'cubic', 'misfit-isotropic', 'misfit-cubic', 'thermal', 'thermal_free' for 3D data "
                  "(got 'square')"),
    ("hexagonal", None, "must be one of 'isotropic', 'square', 'general', 'cubic', 'misfit-isotropic', 'misfit-cubic', 'thermal', "
                        "'thermal_free' (got 'hexagonal')"),
    ("noise", None, "must be one of"),
    ("scaled", None, "must be one of"),
    ("noise", 3, "must be one of"),
    ("scaled", 3, "must be one of"),
    ("isotropic+cubic", 2, "or several of them and 'noise' joined with '+'"),
    ("cubic+square", None, "must join models of one dimension ('cubic' 3D, 'square' 2D)"),
    ("thermal+thermal", None, "each once"),
    ("thermal+thermal", 3, "each once"),
])
def test_config_names_refuse_unknown_parts(name, dim, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        check_config_name(name, dim)
