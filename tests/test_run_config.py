"""Configuration files: defaults, presets, and errors that name file, table and key."""

import pytest

from stresscorr.config import ConfigError, list_presets, load_config, load_preset, parse_config


def write(tmp_path, text, name="runs.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_defaults_and_simulation_table(tmp_path):
    cfg = load_config(write(tmp_path, '[run]\nn_samples = 2\n[simulation]\nsystem = "square"\nn_x = 10\nn_y = 10\n'))
    assert cfg.analysis["n_modes"] == 64 and cfg.analysis["q_band"] == "auto"
    sim = cfg.simulation_config()
    assert sim.system == "square" and sim.n_x == 10
    seeds = cfg.seeds()
    assert len(seeds) == 2 and len(set(seeds)) == 2
    assert cfg.seeds() == seeds  # deterministic


def test_explicit_seeds(tmp_path):
    cfg = load_config(write(tmp_path, "[run]\nseeds = [5, 7, 9]\n"))
    assert cfg.seeds() == [5, 7, 9]
    with pytest.raises(ConfigError, match=r"runs.toml: \[run\] seeds must be distinct"):
        load_config(write(tmp_path, "[run]\nseeds = [5, 5]\n"))


@pytest.mark.parametrize(
    "text, message",
    [
        ("[analysis]\nn_modes = 2\n", r"runs.toml: \[analysis\] n_modes must be an integer in \[4, 4096\] \(got 2\)"),
        ("[analysis]\nn_mode = 64\n", r"runs.toml: \[analysis\] unknown key 'n_mode'; allowed: .*n_modes"),
        ("[analyses]\n", r"runs.toml: unknown table \[analyses\]; allowed: \[analysis\]"),
        ('[analysis]\nmean = "global"\n', r"\[analysis\] mean must be one of 'field', 'particle' \(got 'global'\)"),
        ("[analysis]\nq_band = [1.0, 0.5]\n", r"\[analysis\] q_band must satisfy 0 <= low < high"),
        ("[run]\nn_samples = 0\n", r"\[run\] n_samples must be an integer >= 1 \(got 0\)"),
        ("[run]\nn_samples = 2.5\n", r"\[run\] n_samples must be an integer >= 1 \(got 2.5\)"),
        ("[theory]\ng = -1\n", r"\[theory\] unknown key 'g'; allowed: "),
        ("[simulation]\ntemperature = -1\n", r"runs.toml: \[simulation\] temperature must be > 0 \(got -1\)"),
        ("[simulation]\nfriction = -0.1\n", r"runs.toml: \[simulation\] friction must be"),
        ("[simulation]\nn_steps = 0\n", r"runs.toml: \[simulation\] n_steps must be"),
        ("[simulation]\ntemprature = 1\n", r"runs.toml: \[simulation\] .*temprature"),
        ('[run]\nsource = "data"\n', r"\[data\] paths must be given when \[run\] source = 'data'"),
    ],
)
def test_errors_name_file_table_and_key(tmp_path, text, message):
    with pytest.raises(ConfigError, match=message):
        load_config(write(tmp_path, text))


def test_bad_toml_and_missing_file(tmp_path):
    with pytest.raises(ConfigError, match=r"bad.toml: not valid TOML"):
        load_config(write(tmp_path, "[run\n", name="bad.toml"))
    with pytest.raises(ConfigError, match=r"nope.toml: no such configuration file"):
        load_config(tmp_path / "nope.toml")


def test_data_paths_relative_to_config(tmp_path):
    cfg = load_config(write(tmp_path, '[run]\nsource = "data"\n[data]\nformat = "pegs"\npaths = ["a.txt", "b.txt"]\n'))
    assert cfg.data["paths"] == [str(tmp_path / "a.txt"), str(tmp_path / "b.txt")]


def test_presets_load_and_unknown_preset():
    names = list_presets()
    assert {"demo", "paper-triangular", "paper-square", "paper-amorphous"} <= set(names)
    paper = load_preset("paper-triangular").simulation_config()
    assert paper.n_x * paper.n_y == 22_400
    square = load_preset("paper-square").simulation_config()
    assert square.n_x * square.n_y == 10_000 and square.young_modulus == 1e6
    with pytest.raises(ConfigError, match="unknown preset 'paper-hexagonal'; choose one of amorphous-3d, demo, demo-3d, "):
        load_preset("paper-hexagonal")


def test_to_dict_round_trip():
    cfg = load_preset("demo")
    again = parse_config(cfg.to_dict())
    assert again.to_dict() == cfg.to_dict()
