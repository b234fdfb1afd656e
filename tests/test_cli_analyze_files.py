"""``stresscorr analyze`` with the files of a LAMMPS run: quoted patterns and shell lists, the
reader flags (--stress-columns, --area, --kinetic) checked before any work; the dumps of a 3D run
through ``analyze`` and ``report``; a model without a form in the data's dimension (``--model``
or ``[theory] model``) refused in one line before any work."""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest

import stresscorr.pipeline
from stresscorr.cli import main
from stresscorr.theory import ElasticTensor
from stresscorr.theory.notation import notation

sys.path.insert(0, str(Path(__file__).parent / "correlation"))
from corr_helpers import field_sample_3d, theory_amplitude_3d  # noqa: E402

HEADER = ("ITEM: TIMESTEP\n{t}\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS pp pp pp\n0 4\n0 2\n-0.5 0.5\n"
          "ITEM: ATOMS id x y radius vx vy mass c_sp[1] c_sp[2] c_sp[4] c_sf[1] c_sf[2] c_sf[4] c_vor[1]\n"
          "1 1 1 0.5 0 0 1 -1 -1 0 0 0 0 4\n2 3 1 0.5 0 0 1 -1 -2 0 0 0 0 4\n")


@pytest.fixture
def run_dir(tmp_path, monkeypatch):
    for t in (0, 500, 1000):
        (tmp_path / f"snap.{t}.dump").write_text(HEADER.format(t=t))
    monkeypatch.chdir(tmp_path)
    seen = []

    def fake_run_pipeline(config, out, progress=None):  # the analysis itself is tested elsewhere
        seen.append(config)
        return {"system": "x", "n_particles": 2, "n_samples": 3, "theory_r2": {}, "theory_model": "isotropic",
                "theory_r2_mean": 0.0, "force_balance_ratio": 0.0}

    monkeypatch.setattr(stresscorr.pipeline, "run_pipeline", fake_run_pipeline)
    return tmp_path, seen


def test_a_quoted_pattern_and_the_shells_list_are_the_same_files(run_dir, capsys):
    tmp_path, seen = run_dir
    # 'snap.*.dump' in quotes reaches stresscorr as it is; unquoted, the shell lists the files
    assert main(["analyze", "snap.*.dump", "--format", "lammps-dump", "--out", "a"]) == 0
    assert main(["analyze", "snap.0.dump", "snap.1000.dump", "snap.500.dump", "--format", "lammps-dump", "--out", "b"]) == 0
    quoted, listed = (c.data["paths"] for c in seen)
    assert quoted == listed == [str(tmp_path / f"snap.{t}.dump") for t in (0, 1000, 500)]
    assert seen[0].run["name"] == tmp_path.name
    capsys.readouterr()


def test_a_pattern_matching_nothing_is_refused_before_any_work(run_dir, capsys):
    tmp_path, seen = run_dir
    assert main(["analyze", "snaps.*.dump", "--format", "lammps-dump", "--out", "out"]) == 2
    assert capsys.readouterr().err == "stresscorr: error: snaps.*.dump: no file matches this pattern\n"
    assert not (tmp_path / "out").exists() and not seen


def test_reader_flags_reach_data_and_are_refused_by_formats_without_them(run_dir, capsys):
    tmp_path, seen = run_dir
    argv = ["analyze", "snap.*.dump", "--format", "lammps-dump", "--out", "a"]
    assert main(argv + ["--stress-columns", "c_sp, c_sf", "--area", "c_vor[1]", "--kinetic"]) == 0
    data = seen[-1].data
    assert (data["stress_columns"], data["area"], data["kinetic"]) == (["c_sp", "c_sf"], "c_vor[1]", True)
    assert main(argv) == 0
    assert (seen[-1].data["stress_columns"], seen[-1].data["area"], seen[-1].data["kinetic"]) == (None, None, None)
    capsys.readouterr()
    for flags, message in [
        (["--area", "c_vor[1]"], ("--area does not apply to --format npz: format 'npz' does not take the option "
                                  "'area' (it takes no options)")),
        (["--kinetic"], ("--kinetic does not apply to --format npz: format 'npz' does not take the option 'kinetic' "
                         "(it takes no options)")),
    ]:
        assert main(["analyze", "snap.0.dump", "--format", "npz", "--out", "n", *flags]) == 2
        assert capsys.readouterr().err == f"stresscorr: error: {message}\n"
    assert main(argv + ["--stress-columns", "c_sp,,c_sf"]) == 2
    assert capsys.readouterr().err == ("stresscorr: error: --stress-columns must not contain an empty name, "
                                       "got ('c_sp', '', 'c_sf')\n")
    assert not (tmp_path / "n").exists()


# ---------------------------------------------------------------- the dumps of a 3D run
#: Small and quick: 3 frames of 512 particles, 8 modes (the band |q| a <= 2.3 holds 46 of them);
#: the likelihood selection (minutes in 3D) is test_selection.py's.
FAST_3D = "[analysis]\nn_modes = 8\nq_band = [0.0, 2.3]\nq_cuts = [1.0]\n[theory]\nmodel = 'cubic'\nselection = false\n"


def write_dumps_3d(directory: Path, n_frames: int = 3, n: int = 8) -> None:
    """``snap.<t>.dump`` of a 3D run: the stress-only ensemble of a cubic tensor on an n^3 grid of
    unit spacing, stress x volume in LAMMPS' order (xx yy zz xy xz yz) as compute stress/atom writes it."""
    box = (float(n),) * 3
    amplitude = theory_amplitude_3d(ElasticTensor.cubic(5.0, 1.5, 0.6), n, box)
    rng = np.random.default_rng(3)
    for t in range(n_frames):
        s = field_sample_3d(amplitude, n, box, rng)
        moment = (s.stress * s.volumes[:, None])[:, [0, 1, 2, 5, 4, 3]]  # Voigt -> LAMMPS order
        lines = ["ITEM: TIMESTEP", str(t), "ITEM: NUMBER OF ATOMS", str(s.n_particles), "ITEM: BOX BOUNDS pp pp pp",
                 *(f"0 {length!r}" for length in box),
                 "ITEM: ATOMS id type x y z c_s[1] c_s[2] c_s[3] c_s[4] c_s[5] c_s[6]"]
        lines += [" ".join([str(k + 1), "1", *map(repr, p), *map(repr, m)])
                  for k, (p, m) in enumerate(zip(s.positions.tolist(), moment.tolist()))]
        (directory / f"snap.{t}.dump").write_text("\n".join(lines) + "\n")


def write_dumps_2d(directory: Path, n: int = 6) -> None:
    """``snap.0.dump`` of a 2D run: an n x n grid, stress x area in LAMMPS' columns 1, 2, 4."""
    rng = np.random.default_rng(0)
    lines = ["ITEM: TIMESTEP", "0", "ITEM: NUMBER OF ATOMS", str(n * n), "ITEM: BOX BOUNDS pp pp pp",
             f"0 {n}", f"0 {n}", "-0.5 0.5", "ITEM: ATOMS id type x y c_s[1] c_s[2] c_s[3] c_s[4]"]
    lines += [f"{i * n + j + 1} 1 {i + 0.5} {j + 0.5} {a!r} {b!r} 0 {c!r}"
              for i in range(n) for j in range(n) for a, b, c in [rng.normal(size=3).tolist()]]
    (directory / "snap.0.dump").write_text("\n".join(lines) + "\n")


def test_the_dumps_of_a_3d_run_through_analyze_then_report(tmp_path, monkeypatch, capsys):
    write_dumps_3d(tmp_path)
    (tmp_path / "fast.toml").write_text(FAST_3D)
    monkeypatch.chdir(tmp_path)
    names = notation(3).correlation_names
    assert main(["analyze", "snap.*.dump", "--format", "lammps-dump", "--out", "run", "--config", "fast.toml"]) == 0
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["dim"] == 3 and summary["n_samples"] == 3 and summary["n_particles_analysed"] == 512
    assert len(summary["theory_r2"]) == 21 and set(summary["theory_r2"]) == set(names)
    for name in ("slices.png", "sphere.png"):
        assert (tmp_path / "run" / "figures" / name).stat().st_size > 10_000
    # stresscorr report DIR: the theory, figures, summary and report again from results.h5
    shutil.rmtree(tmp_path / "run" / "figures")
    (tmp_path / "run" / "summary.json").unlink()
    assert main(["report", "run"]) == 0
    again = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert again["dim"] == 3 and len(again["theory_r2"]) == 21 and again["theory_r2"] == summary["theory_r2"]
    for name in ("slices.png", "sphere.png"):
        assert (tmp_path / "run" / "figures" / name).stat().st_size > 10_000
    capsys.readouterr()


@pytest.mark.parametrize("given", ["flag", "config"])
def test_a_2d_model_on_3d_data_is_refused_in_one_line_before_any_work(given, tmp_path, monkeypatch, capsys):
    write_dumps_3d(tmp_path, n_frames=1, n=4)
    monkeypatch.chdir(tmp_path)
    argv = ["analyze", "snap.0.dump", "--format", "lammps-dump", "--out", "out"]
    if given == "flag":
        argv += ["--model", "square"]
    else:
        (tmp_path / "square.toml").write_text("[theory]\nmodel = 'square'\n")
        argv += ["--config", "square.toml"]
    assert main(argv) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1, lines
    where = "command line" if given == "flag" else "square.toml"
    assert lines[0].startswith(f"stresscorr: error: {where}: [theory] model = 'square' does not apply to 3D data; "
                               "choose one of "), lines[0]
    assert "'cubic'" in lines[0] and "'square'" not in lines[0].split("choose one of ")[1]
    assert not (tmp_path / "out" / "results.h5").exists()


@pytest.mark.parametrize("given", ["flag", "config"])
def test_a_3d_model_on_2d_data_is_refused_in_one_line_before_any_work(given, tmp_path, monkeypatch, capsys):
    write_dumps_2d(tmp_path)
    monkeypatch.chdir(tmp_path)
    argv = ["analyze", "snap.0.dump", "--format", "lammps-dump", "--out", "out"]
    if given == "flag":
        argv += ["--model", "cubic"]
    else:
        (tmp_path / "cubic.toml").write_text("[theory]\nmodel = 'cubic'\n")
        argv += ["--config", "cubic.toml"]
    assert main(argv) == 2
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) == 1, lines
    where = "command line" if given == "flag" else "cubic.toml"
    assert lines[0].startswith(f"stresscorr: error: {where}: [theory] model = 'cubic' does not apply to 2D data; "
                               "choose one of "), lines[0]
    assert "'square'" in lines[0] and "'cubic'" not in lines[0].split("choose one of ")[1]
    assert not (tmp_path / "out" / "results.h5").exists()
