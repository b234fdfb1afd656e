"""CLI subcommands on synthetic data: analyze (npz), report, presets, one-line errors."""

import json

import numpy as np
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
        (["run", "--preset", "nope", "--out", "x"], "stresscorr: error: unknown preset 'nope'; choose one of amorphous-3d, demo, demo-3d, "),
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


def test_demo_takes_every_option_of_run():
    # `stresscorr demo` is `stresscorr run --preset demo` (the README's quick start): the same
    # handler reads the same options (a missing one failed the quick start with an AttributeError)
    from stresscorr.cli import build_parser

    parser = build_parser()
    run = vars(parser.parse_args(["run", "--preset", "demo", "--out", "x"]))
    demo = vars(parser.parse_args(["demo"]))
    assert demo["func"] is run["func"] and set(run) <= set(demo)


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
    assert 1700 < summary["n_particles"] < 1900
    assert 1300 < summary["n_particles_analysed"] < 1600
    # The measured forces balance only partly (README: net force ~0.65 of the mean
    # contact force), and the diagnostic says so: far from 0, below the random value 0.5
    # (over the geometry's band, where the balanced share is highest: 0.165 measured).
    assert 0.1 < summary["force_balance_ratio"] < 0.5
    # The band came from the geometry alone (issue 25 item 5): above the window's main lobe,
    # where random balanced fields at these particles keep E/T >= the threshold.
    rule = summary["q_band_rule"]
    lo, hi = summary["q_band"]
    assert rule["rule"].startswith("bounded sample") and rule["band"] == [lo, hi]
    assert lo >= rule["main_lobe_qa"] - 1e-9 and hi <= 3.0 + 1e-9
    inside = [c for c in rule["ceiling"] if c["qa_low"] >= lo - 1e-9 and c["qa_high"] <= hi + 1e-9]
    assert inside and all(c["ceiling"] >= rule["threshold"] for c in inside)
    # The split per shell: the raw forces' balanced share over the band is below the geometry's
    # ceiling (unbalanced force errors: 0.78 against 0.84 measured) and rises with |q| a (0.43 -> 0.8).
    eb = summary["eb"]
    assert eb["E_over_T_mean"] < eb["E_over_T_ceiling_mean"] - 0.02
    assert eb["shells"][0]["E_over_T"] < eb["shells"][-1]["E_over_T"] - 0.2
    # The triage: no broken frame; the force-network null with its ten draws and the excess
    assert summary["data_quality"]["totals"]["n_broken"] == 0 and summary["data_quality"]["totals"]["n_frames"] == 20
    assert summary["theory_null_fne"]["draws"] == 10
    assert np.isfinite(summary["theory_r2_excess_over_fne"]["stderr"])
    # Balanced (Huber), the same images: E/T over the band rises to the ceiling (0.83 against 0.84)
    # and the data pass their force-network null (excess 0.11 +- 0.07 measured)
    assert main(argv[:-1] + [str(tmp_path / "huber"), "--balance", "huber"]) == 0
    huber = json.loads((tmp_path / "huber" / "summary.json").read_text())
    assert huber["q_band"] == summary["q_band"]  # the band is the geometry's, not the forces'
    assert huber["eb"]["E_over_T_mean"] > eb["E_over_T_mean"] + 0.03
    assert huber["eb"]["E_over_T_mean"] > eb["E_over_T_ceiling_mean"] - 0.05
    assert huber["theory_r2_excess_over_fne"]["value"] > summary["theory_r2_excess_over_fne"]["value"]
    assert (out / "figures" / "angular_profiles.png").exists()


# ------------------------------------------------------------------ faults of the data (stresscorr.screening)
from synthetic import pegs_lattice  # noqa: E402

SMALL = "[analysis]\nn_modes = 16\nq_band = [0.0, 1.6]\nq_cuts = [1.0]\ngr_rmax = 2.5\n"
FRAMES_OF = "particle_positions.txt + Adjacency_list_fmin1e-02.txt"


@pytest.mark.skipif(not DATA.exists(), reason=f"real photoelastic data not found at {DATA}")
def test_analyze_contact_list_cut_at_a_force_threshold(tmp_path, capsys):
    """Only frames 10 and 18 of the cut list have contacts: 2 samples, the 18 others named as left out."""
    out = tmp_path / "cut"
    argv = ["analyze", str(DATA / "particle_positions.txt"), str(DATA / "Adjacency_list_fmin1e-02.txt"),
            "--format", "pegs", "--px-to-m", "2.7e-4", "--out", str(out)]
    assert main(argv) == 0
    captured = capsys.readouterr()
    assert captured.err.splitlines() == [
        "stresscorr: warning: 18 of 20 frames have no contacts (all-zero stress) and are left out of the averages: "
        f"frames 1-9, 11-17, 19, 20 of {FRAMES_OF}"
    ]
    assert "2 samples (18 left out: all-zero stress, see summary.json)" in captured.out
    summary = json.loads((out / "summary.json").read_text())
    assert summary["n_samples"] == 2 and summary["n_excluded"] == 18
    left_out = [f for f in range(1, 21) if f not in (10, 18)]
    assert summary["excluded_samples"] == [{"label": f"frame {f} of {FRAMES_OF}", "reason": "no contacts (all-zero stress)"}
                                           for f in left_out]
    assert summary["tensile"] == "keep" and summary["n_tensile_contacts"] == 0
    assert "18 sample(s) left out of the averages" in (out / "report.html").read_text()
    # A rerun reuses the correlations and still reports what they left out.
    assert main(argv) == 0
    assert json.loads((out / "summary.json").read_text())["excluded_samples"] == summary["excluded_samples"]


def test_analyze_counts_tensile_contacts_per_frame(tmp_path, capsys):
    p, a = pegs_lattice(tmp_path, frames=(1, 2, 3), n=10, tensile={1: 7, 3: 2})
    cfg = tmp_path / "a.toml"
    cfg.write_text(SMALL)
    out = tmp_path / "out"
    assert main(["analyze", str(p), str(a), "--format", "pegs", "--config", str(cfg), "--out", str(out)]) == 0
    assert capsys.readouterr().err.splitlines() == [
        "stresscorr: warning: 9 tensile contact(s) (fn < 0) in 2 of 3 frames: frames 1 (7), 3 (2) of "
        "particle_positions.txt + Adjacency_list.txt; kept ([data] tensile = 'keep'; 'drop' removes them, "
        "'error' refuses the data)"
    ]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["n_samples"] == 3 and summary["tensile"] == "keep" and summary["n_tensile_contacts"] == 9
    assert summary["tensile_contacts"] == {"frame 1 of particle_positions.txt + Adjacency_list.txt": 7,
                                           "frame 3 of particle_positions.txt + Adjacency_list.txt": 2}
    assert "9 tensile contact(s)" in (out / "report.html").read_text()

    cfg.write_text(SMALL + "[data]\ntensile = 'error'\n")
    assert main(["analyze", str(p), str(a), "--format", "pegs", "--config", str(cfg), "--out", str(tmp_path / "e")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("stresscorr: error: 9 tensile contact(s) (fn < 0) in 2 of 3 frames")
    assert err.rstrip().endswith(f"{cfg}: [data] tensile = 'error' refuses them (set it to 'keep' or 'drop')")

    cfg.write_text(SMALL + "[data]\ntensile = 'drop'\n")
    assert main(["analyze", str(p), str(a), "--format", "pegs", "--config", str(cfg), "--out", str(tmp_path / "d")]) == 0
    assert "; dropped ([data] tensile = 'drop'" in capsys.readouterr().err
    dropped = json.loads((tmp_path / "d" / "summary.json").read_text())
    assert dropped["tensile"] == "drop" and dropped["n_tensile_contacts"] == 9
    assert dropped["theory_r2"] != summary["theory_r2"]  # the stresses changed


def test_analyze_refuses_data_without_any_stress(tmp_path, capsys):
    p, a = pegs_lattice(tmp_path, frames=(1, 2), n=6, empty=(1, 2))
    assert main(["analyze", str(p), str(a), "--format", "pegs", "--out", str(tmp_path / "o")]) == 2
    assert capsys.readouterr().err == (
        "stresscorr: error: no sample left to analyse: 2 of 2 frames have no contacts (all-zero stress): "
        "frames 1, 2 of particle_positions.txt + Adjacency_list.txt\n")


@pytest.mark.parametrize(
    "flags, config, message",
    [
        (["--format", "generic", "--px-to-m", "2.7e-4"], None,
         "--px-to-m does not apply to --format generic: format 'generic' does not take the option 'px_to_m' "
         "(its options are stress, duplicate_rtol)"),
        (["--format", "npz", "--px-to-m", "1"], None,
         "--px-to-m does not apply to --format npz: format 'npz' does not take the option 'px_to_m' (it takes no options)"),
        (["--format", "pegs", "--px-to-m", "0"], "[data]\npx_to_m = 1\n", "--px-to-m must be a finite number > 0, got 0.0"),
        (["--format", "pegs", "--px-to-m", "nan"], None, "--px-to-m must be a finite number > 0, got nan"),
        (["--format", "generic"], "[data]\npx_to_m = 2.7e-4\n",
         "a.toml: [data] px_to_m = 0.00027: format 'generic' does not take the option 'px_to_m' "
         "(its options are stress, duplicate_rtol)"),
        (["--format", "npz"], "[data]\nframes = [1]\n",
         "a.toml: [data] frames = [1]: format 'npz' does not take the option 'frames' (it takes no options)"),
        (["--format", "pegs"], "[data]\ntensile = 'maybe'\n",
         "a.toml: [data] tensile must be one of 'keep', 'drop', 'error' (got 'maybe')"),
    ],
    ids=["px-to-m generic", "px-to-m npz", "px-to-m 0 with a config", "px-to-m nan", "config px_to_m generic",
         "config frames npz", "config tensile"],
)
def test_data_options_are_refused_before_any_work(tmp_path, monkeypatch, capsys, flags, config, message):
    """One line naming the option where it was given (the flag, or the file and key) and the format; exit 2."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "x.csv").write_text("id,x,y,sxx,syy,sxy\n1,0,0,1,1,0\n2,1,1,1,1,0\n")
    argv = ["analyze", "x.csv", *flags, "--out", "out"] + (["--config", "a.toml"] if config else [])
    if config:
        (tmp_path / "a.toml").write_text(config)
    assert main(argv) == 2
    assert capsys.readouterr().err == f"stresscorr: error: {message}\n"
    assert not (tmp_path / "out").exists()  # nothing done


def test_run_refuses_a_data_option_of_another_format(tmp_path, capsys):
    cfg = tmp_path / "runs.toml"
    cfg.write_text("[run]\nsource = 'data'\n[data]\nformat = 'lammps-dump'\npaths = ['d.atoms']\npx_to_m = 2\n")
    assert main(["run", str(cfg), "--out", str(tmp_path / "o")]) == 2
    assert capsys.readouterr().err == ("stresscorr: error: runs.toml: [data] px_to_m = 2.0: format 'lammps-dump' does not "
                                       "take the option 'px_to_m' (its options are stress_columns, area, "
                                       "contact_columns, duplicate_rtol, kinetic, volume, dimension)\n")
    assert not (tmp_path / "o").exists()
