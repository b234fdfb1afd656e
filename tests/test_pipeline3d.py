"""The main job on 3D samples: dispatch, summary keys, figures, report, reuse, data files."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent / "correlation"))
from corr_helpers import field_sample_3d, theory_amplitude_3d  # noqa: E402

from stresscorr.config import parse_config  # noqa: E402
from stresscorr.pipeline import run_pipeline  # noqa: E402
from stresscorr.theory import ElasticTensor3D  # noqa: E402
from stresscorr.theory.notation import notation  # noqa: E402

CONFIG = {"run": {"name": "synthetic-3d", "source": "simulation"},
          "analysis": {"n_modes": 12, "q_band": [0.0, 2.6], "n_theta": 12},
          "theory": {"measure_elastic": False}}


@pytest.fixture(scope="module")
def samples():
    n, box = 12, (12.0, 12.0, 12.0)
    A = theory_amplitude_3d(ElasticTensor3D.cubic(5.0, 1.5, 0.6), n, box, 1.0)
    rng = np.random.default_rng(11)
    return [field_sample_3d(A, n, box, rng) for _ in range(6)]


def test_3d_run_summary_figures_report_and_reuse(samples, tmp_path):
    config = parse_config(CONFIG, source="test.toml")
    logs: list[str] = []
    s = run_pipeline(config, tmp_path, samples=samples, log=logs.append, progress=False)
    names = notation(3).correlation_names
    assert s["dim"] == 3 and set(s["theory_r2"]) == set(names) and len(names) == 21
    assert s["theory_model"] == "cubic"  # these fields are the stress-only ensemble of a cubic tensor
    assert s["theory_r2_mean"] > 0.8 and s["theory_r2_mean_stderr"] > 0
    assert s["theory_r2_null_mean"] < 0 and abs(s["force_balance_ratio"]) < 1e-9
    assert s["n_samples"] == 6 and s["angular_bins"]["n_polar"] >= 2
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert on_disk["theory_r2"] == pytest.approx(s["theory_r2"])
    for name in ("slices.png", "sphere.png", "profiles.png"):
        assert (tmp_path / "figures" / name).stat().st_size > 10_000
    html = (tmp_path / "report.html").read_text()
    assert "figures/sphere.png" in html and "misfit" in html
    again = run_pipeline(config, tmp_path, samples=samples, log=logs.append, progress=False)
    assert any("correlations up to date" in m for m in logs) and any("figures up to date" in m for m in logs)
    assert again["theory_r2"] == pytest.approx(s["theory_r2"])


def test_3d_data_files_take_the_3d_path(samples, tmp_path):
    from stresscorr.io.npz import save_sample

    paths = [str(save_sample(smp, tmp_path / f"s{k}.npz")) for k, smp in enumerate(samples)]
    raw = {**CONFIG, "run": {"name": "files-3d", "source": "data"}, "data": {"format": "npz", "paths": paths}}
    s = run_pipeline(parse_config(raw, source="t.toml"), tmp_path / "out", log=lambda m: None, progress=False)
    assert s["dim"] == 3 and s["n_samples"] == 6 and s["theory_r2_mean"] > 0.8
