"""``stresscorr analyze`` with the files of a LAMMPS run: quoted patterns and shell lists, the
reader flags (--stress-columns, --area, --kinetic) checked before any work."""

from __future__ import annotations

import pytest

import stresscorr.pipeline
from stresscorr.cli import main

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
