"""The pipeline on synthetic samples with a known answer (no simulation)."""

import json

import numpy as np
import pytest

from stresscorr import Sample
from stresscorr.config import parse_config
from stresscorr.pipeline import run_pipeline
from stresscorr.results import read_tree
from stresscorr.theory import ElasticTensor

from synthetic import airy_samples

SUMMARY_KEYS = {"system", "n_particles", "n_samples", "force_balance_ratio", "theory_r2", "theory_r2_mean",
                "elastic_parameters", "stresscorr_version", "config", "seeds", "timings"}


def config(**theory):
    return parse_config({"run": {"name": "synthetic", "source": "data"}, "data": {"paths": ["x"]},
                         "analysis": {"n_modes": 48, "q_cuts": [0.5, 1.0, 2.0]}, "theory": theory})


def test_isotropic_synthetic_recovers_theory(tmp_path):
    K, mu, g = 2.0, 1.0, 0.3
    samples = airy_samples(ElasticTensor.isotropic(K, mu), g=g, n=12)
    summary = run_pipeline(config(model="isotropic"), tmp_path, samples=samples, progress=False, log=lambda m: None)
    assert SUMMARY_KEYS <= set(summary)
    assert set(summary["theory_r2"]) == {"xxxx", "yyyy", "xyxy", "xxyy", "xxxy", "yyxy"}
    # 12 samples, ~5 modes per angular bin: R^2 is limited by statistics, not by the model.
    assert summary["theory_r2_mean"] > 0.9
    assert 1.0 < summary["theory_chi2_reduced"] < 3.0  # 2.3 measured for 12 exact samples (see FitResult)
    assert summary["force_balance_ratio"] < 1e-6
    gY = g * 4 * K * mu / (K + mu)
    fitted = summary["elastic_parameters"]["gY (fitted amplitude)"]
    err = summary["elastic_parameters"]["gY stderr"]
    assert abs(fitted - gY) < 4 * err and err < 0.1 * gY
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert on_disk["theory_r2"] == summary["theory_r2"]
    for name in ("pair_distribution", "correlation_maps", "angular_profiles", "qcuts", "theory_maps"):
        assert (tmp_path / "figures" / f"{name}.png").stat().st_size > 5000
        assert (tmp_path / "figures" / f"{name}.pdf").exists()
    html = (tmp_path / "report.html").read_text()
    assert "data:image/png;base64," in html and "Force balance" in html
    tree = read_tree(tmp_path / "results.h5")
    assert tree["maps"]["mean"].shape == (48, 48, 3, 3)
    assert tree["config"]["analysis"]["n_modes"] == 48


def test_rerun_reuses_stages(tmp_path):
    samples = airy_samples(ElasticTensor.isotropic(2.0, 1.0), n=2)
    messages = []
    run_pipeline(config(), tmp_path, samples=samples, progress=False, log=messages.append)
    mtime = (tmp_path / "results.h5").stat().st_mtime_ns
    run_pipeline(config(), tmp_path, samples=samples, progress=False, log=messages.append)
    assert (tmp_path / "results.h5").stat().st_mtime_ns == mtime
    assert any("reusing" in m for m in messages) and any("figures up to date" in m for m in messages)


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
