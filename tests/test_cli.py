"""CLI subcommands on synthetic data: analyze (npz), report, presets, one-line errors."""

import json

import pytest

from stresscorr.cli import main
from stresscorr.io.npz import save_sample
from stresscorr.theory import ElasticTensor

from synthetic import airy_samples


@pytest.fixture
def npz_files(tmp_path):
    paths = []
    for k, s in enumerate(airy_samples(ElasticTensor.isotropic(2.0, 1.0), L=32, n=3)):
        paths.append(str(save_sample(s, tmp_path / f"s{k}.npz")))
    return paths


def test_analyze_npz_then_report(tmp_path, npz_files, capsys):
    cfg = tmp_path / "a.toml"
    cfg.write_text("[analysis]\nn_modes = 32\nq_cuts = [0.5, 1.0]\n")
    out = tmp_path / "out"
    assert main(["analyze", *npz_files, "--format", "npz", "--out", str(out), "--config", str(cfg), "--name", "airy"]) == 0
    text = capsys.readouterr().out
    assert "R^2 vs theory (isotropic)" in text and "force-balance ratio" in text
    summary = json.loads((out / "summary.json").read_text())
    assert summary["n_samples"] == 3 and summary["system"] == "airy"
    (out / "report.html").unlink()
    assert main(["report", str(out)]) == 0
    assert (out / "report.html").exists()
    again = json.loads((out / "summary.json").read_text())
    assert again["theory_r2"] == summary["theory_r2"]


def test_presets_lists_paper_systems(capsys):
    assert main(["presets"]) == 0
    text = capsys.readouterr().out
    for name in ("demo", "paper-triangular", "paper-square", "paper-amorphous"):
        assert name in text


@pytest.mark.parametrize(
    "argv, message",
    [
        (["run", "--preset", "nope", "--out", "x"], "stresscorr: error: unknown preset 'nope'; choose one of demo"),
        (["run", "missing.toml", "--out", "x"], "stresscorr: error: missing.toml: no such configuration file"),
        (["report", "nowhere"], "stresscorr: error: nowhere/results.h5: no results"),
        (["analyze", "a.txt", "--format", "pegs", "--out", "x"], "stresscorr: error: format 'pegs' takes 2 file(s)"),
        (["run"], "stresscorr: error: run: the following arguments are required: --out (see 'stresscorr run --help')"),
        (["run", "--preset", "demo", "--out", "x", "--workers", "abc"], "stresscorr: error: run: argument --workers: invalid int value: 'abc'"),
        (["run", "--preset", "demo", "--out", "x", "--workers", "0"], "stresscorr: error: --workers must be an integer in [1, 64] (got 0)"),
        (["bogus"], "stresscorr: error: argument COMMAND: invalid choice: 'bogus'"),
        (["theory", "--g", "nan"], "stresscorr: error: --g must be a finite number > 0 (got nan)"),
        (["simulate", "--preset", "demo", "--out", "x", "--scheduler", "tcp://h:1"], "stresscorr: error: --scheduler needs --executor dask"),
    ],
)
def test_errors_are_one_line_exit_2(tmp_path, monkeypatch, capsys, argv, message):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith(message)
    assert err.count("\n") == 1


def test_config_error_names_file_and_key(tmp_path, capsys):
    cfg = tmp_path / "runs.toml"
    cfg.write_text("[simulation]\ntemperature = -1\n")
    assert main(["run", str(cfg), "--out", str(tmp_path / "o")]) == 2
    assert capsys.readouterr().err.strip() == "stresscorr: error: runs.toml: [simulation] temperature must be > 0 (got -1)"


DATA = __import__("pathlib").Path(__file__).resolve().parents[1] / ".." / "shared" / "data" / "rigidlibrary-annulus10"


@pytest.mark.skipif(not DATA.exists(), reason=f"real photoelastic data not found at {DATA}")
def test_analyze_real_photoelastic_annulus(tmp_path, capsys):
    out = tmp_path / "annulus"
    argv = ["analyze", str(DATA / "particle_positions.txt"), str(DATA / "Adjacency_list.txt"),
            "--format", "pegs", "--px-to-m", "2.7e-4", "--out", str(out)]
    assert main(argv) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["n_samples"] == 20
    # Wall-touching particles and a one-spacing margin are dropped: ~1420 of ~1780 remain.
    assert 1300 < summary["n_particles"] < 1600
    # The measured forces balance only partly (README: net force ~0.65 of the mean
    # contact force), and the diagnostic says so: far from 0, below the random value 0.5.
    assert 0.2 < summary["force_balance_ratio"] < 0.5
    assert (out / "figures" / "angular_profiles.png").exists()
