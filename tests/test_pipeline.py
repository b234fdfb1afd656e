"""The pipeline on synthetic samples with a known answer (no simulation), in 2D and 3D.

What a run does is the same in both dimensions and is tested once, parametrised over ``dim``:
it writes ``summary.json`` (the same keys), ``results.h5``, ``report.html`` and the figures of
its dimension, a second run reuses every stage, ``stresscorr report DIR`` redoes the theory,
the figures and the report. Then the physics of each dimension: 2D isotropic and square Airy
fields, white noise, boxes, changed samples; 3D the stress-only ensemble of a cubic tensor,
and 3D data files through :func:`stresscorr.analyze`.
"""

import json
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

from stresscorr import Sample
from stresscorr.cli import main
from stresscorr.config import parse_config
from stresscorr.pipeline import run_pipeline
from stresscorr.results import read_tree
from stresscorr.theory import ElasticTensor
from stresscorr.theory.notation import notation

from synthetic import airy_samples

sys.path.insert(0, str(Path(__file__).parent / "correlation"))
from corr_helpers import field_sample_3d, theory_amplitude_3d  # noqa: E402

SUMMARY_KEYS = {"system", "n_particles", "n_samples", "force_balance_ratio", "theory_r2", "theory_r2_mean",
                "elastic_parameters", "stresscorr_version", "config", "seeds", "timings"}


def config(**theory):
    return parse_config({"run": {"name": "synthetic", "source": "data"}, "data": {"paths": ["x"]},
                         "analysis": {"n_modes": 48, "q_cuts": [0.5, 1.0, 2.0]}, "theory": theory})


#: The 3D run: the stress-only ensemble of a cubic tensor on a 12^3 grid, the cubic model fitted.
#: The likelihood selection (every model with its +noise and +thermal forms: minutes in 3D) is
#: test_selection.py's; the least-squares table ``models`` ranks the four 3D models by AIC.
CONFIG_3D = {"run": {"name": "synthetic-3d", "source": "simulation"},
             "analysis": {"n_modes": 12, "q_band": [0.0, 2.6], "n_theta": 12},
             "theory": {"measure_elastic": False, "model": "cubic", "selection": False}}

#: The figures (stems in DIR/figures) a run of each dimension draws, and the least size of their PNGs.
FIGURE_FILES = {2: ("pair_distribution", "correlation_maps", "angular_profiles", "qcuts", "theory_maps"),
                3: ("pair_distribution", "slices", "sphere", "profiles")}
MIN_PNG_BYTES = {2: 5000, 3: 10_000}


@pytest.fixture(scope="module")
def samples_3d():
    n, box = 12, (12.0, 12.0, 12.0)
    A = theory_amplitude_3d(ElasticTensor.cubic(5.0, 1.5, 0.6), n, box, 1.0)
    rng = np.random.default_rng(11)
    return [field_sample_3d(A, n, box, rng) for _ in range(6)]


def _run_twice(cfg, samples, out):
    """A run into ``out`` and a second one on the same directory: both summaries and both logs."""
    first_log: list[str] = []
    first = run_pipeline(cfg, out, samples=samples, progress=False, log=first_log.append)
    mtime = (out / "results.h5").stat().st_mtime_ns
    again_log: list[str] = []
    again = run_pipeline(cfg, out, samples=samples, progress=False, log=again_log.append)
    return {"out": out, "summary": first, "again": again, "log": first_log, "again_log": again_log,
            "results_mtime": mtime}


@pytest.fixture(scope="module")
def run_2d(tmp_path_factory):
    samples = airy_samples(ElasticTensor.isotropic(2.0, 1.0), n=2)
    return _run_twice(config(), samples, tmp_path_factory.mktemp("run2"))


@pytest.fixture(scope="module")
def run_3d(samples_3d, tmp_path_factory):
    return _run_twice(parse_config(CONFIG_3D, source="test.toml"), samples_3d, tmp_path_factory.mktemp("run3"))


@pytest.fixture(params=[2, 3], ids=lambda d: f"dim{d}")
def finished(request):
    """The run of dimension ``dim`` (module-scoped: one run and one rerun per dimension)."""
    return request.param, request.getfixturevalue(f"run_{request.param}d")


# ------------------------------------------------------------------ what every run does
def test_a_run_writes_summary_results_report_and_figures(finished):
    dim, run = finished
    out, summary = run["out"], run["summary"]
    names = notation(dim).correlation_names
    assert SUMMARY_KEYS <= set(summary)
    assert summary["dim"] == dim and set(summary["theory_r2"]) == set(names) and len(names) == {2: 6, 3: 21}[dim]
    on_disk = json.loads((out / "summary.json").read_text())
    assert on_disk["theory_r2"] == summary["theory_r2"]
    for name in FIGURE_FILES[dim]:
        assert (out / "figures" / f"{name}.png").stat().st_size > MIN_PNG_BYTES[dim]
        assert (out / "figures" / f"{name}.pdf").exists()
    html = (out / "report.html").read_text()
    assert "data:image/png;base64," in html and "Force balance" in html
    for name in FIGURE_FILES[dim]:
        assert f'<img alt="{name}"' in html  # every figure in the report
    tree = read_tree(out / "results.h5")
    n_modes = tree["config"]["analysis"]["n_modes"]
    assert n_modes == {2: 48, 3: 12}[dim]
    n = notation(dim).n_components
    assert tree["maps"]["mean"].shape == (n_modes,) * dim + (n, n)


def test_rerun_reuses_stages(finished):
    dim, run = finished
    assert (run["out"] / "results.h5").stat().st_mtime_ns == run["results_mtime"]
    messages = run["again_log"]
    assert any("reusing" in m for m in messages) and any("figures up to date" in m for m in messages)
    assert any("correlations up to date" in m for m in messages)
    assert run["again"]["theory_r2"] == pytest.approx(run["summary"]["theory_r2"])


def test_report_redoes_theory_figures_and_report(finished, tmp_path, capsys):
    dim, run = finished
    out = tmp_path / "run"
    shutil.copytree(run["out"], out)
    for name in ("summary.json", "report.html"):
        (out / name).unlink()
    shutil.rmtree(out / "figures")
    assert main(["report", str(out)]) == 0
    capsys.readouterr()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["dim"] == dim and summary["theory_r2"] == pytest.approx(run["summary"]["theory_r2"])
    for name in FIGURE_FILES[dim]:
        assert (out / "figures" / f"{name}.png").stat().st_size > MIN_PNG_BYTES[dim]
    assert f'<img alt="{FIGURE_FILES[dim][-1]}"' in (out / "report.html").read_text()


def test_summary_and_results_have_the_same_layout_in_both_dimensions(run_2d, run_3d):
    """One summary for every dimension (stresscorr.summary): the same keys; results.h5 the same
    groups but the view of the band that the dimension's reduction stores (profiles, planar cuts)."""
    from stresscorr.comparison import SUMMARY_KEYS as THEORY_KEYS
    from stresscorr.reduction import reduction

    two, three = run_2d["summary"], run_3d["summary"]
    assert set(two) == set(three) and set(THEORY_KEYS) <= set(two)
    trees = {d: read_tree(run["out"] / "results.h5") for d, run in ((2, run_2d), (3, run_3d))}
    stored = {d: reduction(d).stores for d in (2, 3)}
    assert stored == {2: "profiles", 3: "cuts"} and all(stored[d] in trees[d] for d in (2, 3))
    assert set(trees[2]) - {stored[2]} == set(trees[3]) - {stored[3]}
    assert set(trees[2]["maps"]) == set(trees[3]["maps"]) == {"mean", "stderr"}


# ------------------------------------------------------------------ 2D: Airy fields, noise, boxes
def test_isotropic_synthetic_recovers_theory(tmp_path):
    K, mu, g = 2.0, 1.0, 0.3
    samples = airy_samples(ElasticTensor.isotropic(K, mu), g=g, n=12)
    summary = run_pipeline(config(model="isotropic"), tmp_path, samples=samples, progress=False, log=lambda m: None)
    assert set(summary["theory_r2"]) == {"xxxx", "yyyy", "xyxy", "xxyy", "xxxy", "yyxy"}
    # 12 samples, ~5 modes per angular bin: R^2 is limited by statistics, not by the model.
    assert summary["theory_r2_mean"] > 0.9
    assert 1.0 < summary["theory_chi2_reduced"] < 3.0  # 2.3 measured for 12 exact samples (see FitResult)
    assert summary["force_balance_ratio"] < 1e-6
    gY = g * 4 * K * mu / (K + mu)
    fitted = summary["elastic_parameters"]["gY (fitted amplitude)"]
    err = summary["elastic_parameters"]["gY stderr"]
    assert abs(fitted - gY) < 4 * err and err < 0.1 * gY


def test_square_synthetic_fits_shape(tmp_path):
    K, mu_p, mu_s = 2.0, 1.0, 0.3
    samples = airy_samples(ElasticTensor.square(K, mu_p, mu_s), n=6, seed=3)
    s = run_pipeline(config(model="square"), tmp_path, samples=samples, progress=False, log=lambda m: None)
    C_A = (K + mu_p) / (4 * K * mu_p)
    C_B = 1 / mu_s - 1 / mu_p
    p = s["elastic_parameters"]
    assert abs(p["C_B/C_A (fitted shape)"] - C_B / C_A) < 4 * p["C_B/C_A stderr"]
    assert s["theory_r2_mean"] > 0.9


def test_white_noise_is_flagged_unbalanced(tmp_path):
    rng = np.random.default_rng(5)
    L = 48
    x, y = np.meshgrid(np.arange(L) + 0.5, np.arange(L) + 0.5, indexing="ij")
    pos = np.stack([x.ravel(), y.ravel()], axis=1)
    samples = [Sample(pos, rng.normal(size=(L * L, 3)), (L, L)) for _ in range(3)]
    s = run_pipeline(config(), tmp_path, samples=samples, progress=False, log=lambda m: None)
    assert s["force_balance_ratio"] == pytest.approx(0.5, abs=0.05)
    assert s["theory_r2_mean"] < 0.5


def test_boxes_that_differ_slightly_are_conformed(tmp_path):
    """Packings prepared to a target pressure differ in box by ~1e-3: rescaled, recorded."""
    base = airy_samples(ElasticTensor.isotropic(2.0, 1.0), n=2)
    s = base[1]
    stretched = Sample(s.positions * 1.002, s.stress, (s.box[0] * 1.002, s.box[1] * 1.002))
    summary = run_pipeline(config(), tmp_path, samples=[base[0], stretched], progress=False, log=lambda m: None)
    assert summary["n_samples"] == 2
    assert summary["box_stretch_max"] == pytest.approx(0.002, rel=0.01)
    far = Sample(s.positions * 1.05, s.stress, (s.box[0] * 1.05, s.box[1] * 1.05))
    with pytest.raises(ValueError, match=r"differs from the first sample's .* by 4.76% \(> 1%\)"):
        run_pipeline(config(), tmp_path / "far", samples=[base[0], far], progress=False, log=lambda m: None)


def test_changed_samples_are_recomputed_and_report_keeps_reuse(tmp_path):
    from stresscorr.pipeline import report_from_directory

    samples = airy_samples(ElasticTensor.isotropic(2.0, 1.0), n=2)
    messages = []
    first = run_pipeline(config(), tmp_path, samples=samples, progress=False, log=messages.append)
    report_from_directory(tmp_path, log=messages.append)
    messages.clear()
    again = run_pipeline(config(), tmp_path, samples=samples, progress=False, log=messages.append)
    assert any("reusing" in m for m in messages), "a report must not invalidate the correlations"
    assert again["theory_r2"] == first["theory_r2"]
    # The same particles with their stresses permuted: same count, same sum, new answer.
    rng = np.random.default_rng(0)
    shuffled = [Sample(s.positions, s.stress[rng.permutation(s.n_particles)], s.box) for s in samples]
    messages.clear()
    changed = run_pipeline(config(), tmp_path, samples=shuffled, progress=False, log=messages.append)
    assert not any("reusing" in m for m in messages)
    assert changed["force_balance_ratio"] > 0.3 > first["force_balance_ratio"]


def test_report_reads_results_of_an_older_version(tmp_path):
    """A stored configuration with a key this version dropped is reported, not refused."""
    from stresscorr.pipeline import report_from_directory
    from stresscorr.results import read_tree, write_tree

    run_pipeline(config(), tmp_path, samples=airy_samples(ElasticTensor.isotropic(2.0, 1.0), n=2),
                 progress=False, log=lambda m: None)
    tree = read_tree(tmp_path / "results.h5")
    attrs = {k: tree.pop(k) for k in ("config", "seeds", "system", "stresscorr_version")}
    attrs["config"]["theory"]["g"] = 1.0  # a key of an earlier version
    write_tree(tmp_path / "results.h5", tree, attrs=attrs)
    messages = []
    summary = report_from_directory(tmp_path, log=messages.append)
    assert summary["n_samples"] == 2
    assert any("ignoring [theory] g" in m for m in messages)


# ------------------------------------------------------------------ 3D: a cubic ensemble, data files
def test_the_cubic_ensemble_of_a_cubic_tensor_is_recognised(run_3d):
    s = run_3d["summary"]
    # these fields are the stress-only ensemble of a cubic tensor: the configured cubic model, and
    # the least AIC of the four 3D models fitted alone
    assert s["theory_model"].startswith("cubic") and s["config"]["theory"]["model"] == "cubic"
    assert set(s["models"]) == {"isotropic", "cubic", "misfit-isotropic", "misfit-cubic"}
    assert min(s["models"], key=lambda name: s["models"][name]["aic"]) == "cubic"
    assert s["theory_r2_mean"] > 0.8 and s["theory_r2_mean_stderr"] > 0
    assert s["theory_r2_null_mean"] < 0 and abs(s["force_balance_ratio"]) < 1e-9
    assert s["n_samples"] == 6 and s["angular_bins"]["n_polar"] >= 2
    html = (run_3d["out"] / "report.html").read_text()
    assert '<img alt="sphere"' in html and "misfit" in html


def test_data_files_of_3d_samples_through_analyze(samples_3d, tmp_path, monkeypatch):
    """``stresscorr.analyze(paths, format=..., out=DIR)`` on 3D data files: the run of the command
    line in DIR (its figures are tested above), the 21 components in memory."""
    import stresscorr
    import stresscorr.pipeline
    from stresscorr.io.npz import save_sample

    paths = [str(save_sample(smp, tmp_path / f"s{k}.npz")) for k, smp in enumerate(samples_3d)]
    monkeypatch.setattr(stresscorr.pipeline, "make_figures", lambda *args, **kwargs: [])
    result = stresscorr.analyze(paths, format="npz", out=tmp_path / "out", **CONFIG_3D["analysis"],
                                **{k: v for k, v in CONFIG_3D["theory"].items() if k != "measure_elastic"})
    names = notation(3).correlation_names
    assert result.analysis.dim == 3 and set(result.comparison.r2) == set(names) and len(result.comparison.r2) == 21
    s = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert s["dim"] == 3 and s["n_samples"] == 6 and s["theory_r2_mean"] > 0.8
    assert result.r2 == s["theory_r2"]  # the numbers in memory are those of DIR/summary.json
