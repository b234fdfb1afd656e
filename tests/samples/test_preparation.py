"""Preparation protocols (``[simulation] preparation``): the damped default unchanged, the
quasistatic compression as data, its validation, and one small LAMMPS run of each."""

import json
import re
from pathlib import Path

import numpy as np
import pytest

from stresscorr.config import ConfigError, parse_config
from stresscorr.samples.config import SimulationConfig, preparation_choices
from stresscorr.samples.driver import prepare_sample, sample_rng
from stresscorr.samples.elastic import elastic_input, preparation_input
from stresscorr.samples.lammps_input import (
    PREPARATIONS,
    build_lammps_input,
    preparation_commands,
    preparation_steps,
    quasistatic_box_steps,
    quasistatic_packing,
)

REFERENCE = json.loads((Path(__file__).parent / "data" / "fixed_protocol_reference.json").read_text())
SMALL = dict(system="square", n_x=10, n_y=10, relax_steps=300, n_steps=200, average_steps=100)
QS = dict(preparation="quasistatic", quasistatic_steps=4, quasistatic_relax_steps=150)
CHANGE_BOX = re.compile(r"^change_box all x final 0\.0 (\S+) y final 0\.0 (\S+) remap units box$")


def _boxes(cmds):
    return [tuple(float(v) for v in m.groups()) for m in map(CHANGE_BOX.match, cmds) if m]


# ------------------------------------------------------------------ damped: the default, unchanged
def test_damped_is_the_default_and_the_registry_gives_the_choices():
    assert SimulationConfig().preparation == "damped"
    assert preparation_choices() == tuple(PREPARATIONS) == ("damped", "quasistatic")
    assert preparation_commands(SimulationConfig(**SMALL)) == []


@pytest.mark.parametrize("name", sorted(REFERENCE["configs"]))
def test_explicit_damped_input_is_the_reference(name):
    """preparation = 'damped' written out gives the reference input of the fixed protocol."""
    config = SimulationConfig(**REFERENCE["configs"][name], preparation="damped")
    assert build_lammps_input(config, REFERENCE["seed"]) == REFERENCE["inputs"][name]


def test_damped_data_file_is_the_packing(tmp_path):
    config = SimulationConfig(**SMALL)
    packing = prepare_sample(config, 3, tmp_path)
    reference = config.system_strategy.build_packing(config, sample_rng(3))
    assert packing.box == reference.box
    text = (tmp_path / "sample.data").read_text()
    assert f"0.0 {packing.box[0]!r} xlo xhi" in text


# ------------------------------------------------------------------ quasistatic: the input as data
@pytest.mark.parametrize("system, n_y, spacing", [("square", 10, 0.98), ("triangular", 12, 0.97)])
def test_quasistatic_steps_end_at_exactly_the_final_box(system, n_y, spacing):
    config = SimulationConfig(**{**SMALL, "system": system, "n_y": n_y, "spacing": spacing}, **QS)
    final = config.system_strategy.build_packing(config, sample_rng(0)).box
    boxes = quasistatic_box_steps(config)
    assert len(boxes) == config.quasistatic_steps
    assert boxes[-1] == final  # the same floats as the damped protocol's data file
    start = np.array(final) / spacing
    strain = 1 - np.array(boxes) / start  # engineering strain from the touching box
    np.testing.assert_allclose(np.diff(np.vstack([[0, 0], strain]), axis=0), (1 - spacing) / 4, rtol=1e-12)
    cmds = build_lammps_input(config, 5)
    assert _boxes(cmds) == boxes  # written with enough digits to read back the same floats


def test_quasistatic_commands_sit_between_setup_and_the_damped_relaxation():
    config = SimulationConfig(**SMALL, **QS)
    cmds = build_lammps_input(config, 5)
    start, end = cmds.index("fix qsrelax all viscous 10.0"), cmds.index("unfix qsrelax")
    block = cmds[start + 1:end]
    assert block == [line for box in _boxes(cmds) for line in (
        f"change_box all x final 0.0 {box[0]!r} y final 0.0 {box[1]!r} remap units box", "run 150")]
    assert max(k for k, c in enumerate(cmds) if c.startswith("fix halt")) < start
    # the relaxation then counts its steps from 0, as in the damped protocol
    assert cmds[end + 1] == "reset_timestep 0" and end + 1 < cmds.index("fix relax all viscous 10.0")
    # everything else is the damped protocol's input, line for line
    damped = build_lammps_input(config.replace(preparation="damped"), 5)
    assert cmds[:start] + cmds[end + 2:] == damped
    assert preparation_steps(config) == 4 * 150 and preparation_steps(config.replace(preparation="damped")) == 0


def test_quasistatic_with_stop_when_converged_keeps_the_rules():
    config = SimulationConfig(**{**SMALL, "converge_every": 100}, **QS, stop_when_converged=True)
    cmds = build_lammps_input(config, 5)
    runs = [c for c in cmds if c.startswith("run ")]
    assert runs == ["run 150"] * 4 + ["run 300", "run 200"]
    assert cmds.index("unfix qsrelax") < cmds.index("fix rhalt all halt 100 v_rdone == 1 error continue message yes")


def test_quasistatic_start_sets_the_expanded_box():
    config = SimulationConfig(**SMALL, **QS, quasistatic_start=0.99)
    final = config.system_strategy.build_packing(config, sample_rng(0))
    expanded = quasistatic_packing(config, final)
    np.testing.assert_allclose(expanded.box, np.array(final.box) * 0.99 / 0.98, rtol=1e-15)
    boxes = quasistatic_box_steps(config)
    np.testing.assert_allclose(boxes[0], np.array(final.box) * (0.99 - 0.01 / 4) / 0.98, rtol=1e-14)
    assert boxes[-1] == final.box


def test_quasistatic_data_file_holds_the_touching_packing(tmp_path):
    config = SimulationConfig(**SMALL, **QS, polydispersity=0.0)
    packing = prepare_sample(config, 3, tmp_path)
    final = config.system_strategy.build_packing(config, sample_rng(3))
    assert packing.box == final.box and packing.cell_area == final.cell_area  # the sample's: final
    expanded = quasistatic_packing(config, final)
    np.testing.assert_allclose(expanded.box, np.array(final.box) / 0.98, rtol=1e-15)
    # nearest neighbours just touch: spacing = diameter
    d = np.linalg.norm(expanded.positions[1] - expanded.positions[0])
    assert d == pytest.approx(config.diameter, rel=1e-14)
    text = (tmp_path / "sample.data").read_text()
    assert f"0.0 {expanded.box[0]!r} xlo xhi" in text and f"0.0 {expanded.box[1]!r} ylo yhi" in text
    first_atom = next(line for line in text.splitlines() if line.startswith("1 1 "))
    x, y = (float(v) for v in first_atom.split()[4:6])
    assert (x, y) == tuple(expanded.positions[0])


def test_elastic_preparation_compresses_too():
    config = SimulationConfig(**SMALL, **QS)
    for cmds in (preparation_input(config), elastic_input(config, (1e-4, 0.0, 0.0))):
        assert _boxes(cmds) == quasistatic_box_steps(config)
        assert cmds.index("unfix qsrelax") < cmds.index("fix relax all viscous 10.0")
    assert _boxes(preparation_input(config.replace(preparation="damped"))) == []


def test_a_new_protocol_is_one_registry_entry(monkeypatch):
    """The extension seam: a protocol registered in PREPARATIONS is a config choice, and its
    commands and initial packing are what the input and the data file get."""
    from stresscorr.samples import preparations
    from stresscorr.samples.lammps_input import PREPARATIONS as reexported

    assert reexported is preparations.PREPARATIONS
    grow = preparations.Preparation("grow", lambda config: ["# grow the discs", "run 7"],
                                    lambda config, packing: packing)
    monkeypatch.setitem(preparations.PREPARATIONS, "grow", grow)
    config = SimulationConfig(**SMALL, preparation="grow")
    assert "grow" in preparation_choices()
    cmds = build_lammps_input(config, 5)
    assert cmds.index("# grow the discs") < cmds.index("fix relax all viscous 10.0")
    assert preparation_steps(config) == 7


# ------------------------------------------------------------------ validation
@pytest.mark.parametrize("changes, exc, message", [
    ({"preparation": "slow"}, ValueError, r"^preparation must be one of \['damped', 'quasistatic'\] \(got 'slow'\)$"),
    ({"preparation": 1}, ValueError, r"^preparation must be one of \['damped', 'quasistatic'\] \(got 1\)$"),
    ({"preparation": "quasistatic", "quasistatic_steps": 0}, ValueError, r"^quasistatic_steps must be >= 1 \(got 0\)$"),
    ({"quasistatic_relax_steps": 0}, ValueError, r"^quasistatic_relax_steps must be >= 1 \(got 0\)$"),
    ({"quasistatic_steps": 2.5}, TypeError, r"^quasistatic_steps must be an integer \(got 2.5\)$"),
    ({"preparation": "quasistatic", "quasistatic_start": 0.98}, ValueError,
     r"^quasistatic_start must be > spacing = 0\.98 with preparation = 'quasistatic' \(it starts expanded\) \(got 0\.98\)$"),
    ({"quasistatic_start": 0.0}, ValueError, r"^quasistatic_start must be in \(0, 1\.5\]"),
    ({"system": "amorphous", "n_particles": 50, "preparation": "quasistatic"}, ValueError,
     r"^preparation = 'quasistatic' needs a periodic lattice system \(got system = 'amorphous'\).*use preparation = 'damped'$"),
])
def test_bad_preparations_are_named(changes, exc, message):
    with pytest.raises(exc, match=message):
        SimulationConfig(**{**SMALL, **changes})


def test_bad_preparation_in_a_run_config_names_the_table_and_key():
    raw = {"run": {"n_samples": 1}, "simulation": {**SMALL, "preparation": "sudden"}}
    with pytest.raises(ConfigError, match=r"runs\.toml.*\[simulation\].*preparation must be one of"):
        parse_config(raw, source="runs.toml")
    ok = parse_config({"run": {"n_samples": 1}, "simulation": {**SMALL, **QS}}, source="runs.toml")
    assert ok.simulation_config().preparation == "quasistatic"


# ------------------------------------------------------------------ LAMMPS
def _net_force_ratio(sample, forces=None):
    """rms net contact force on a disc over the mean contact force magnitude (``forces``: the
    contact forces to sum, by default the sample's)."""
    c = sample.contacts
    f = c.force if forces is None else forces
    net = np.zeros((len(sample.positions), 2))
    np.add.at(net, c.i, f)
    inner = c.j >= 0
    np.add.at(net, c.j[inner], -f[inner])
    return float(np.sqrt(np.mean(np.sum(net**2, axis=1))) / np.linalg.norm(f, axis=1).mean())


@pytest.mark.lammps
def test_quasistatic_sample_ends_in_the_damped_box_force_balanced(tmp_path):
    from stresscorr.samples import run_sample

    config = SimulationConfig(**SMALL, **QS)
    quasi = run_sample(config, 11, tmp_path / "quasi")
    damped = run_sample(config.replace(preparation="damped"), 11, tmp_path / "damped")
    assert quasi.box == damped.box  # exactly: the same floats
    assert quasi.box == config.system_strategy.build_packing(config, sample_rng(11)).box
    assert np.all(np.isfinite(quasi.stress)) and len(quasi.positions) == 100
    assert quasi.metadata["preparation_steps"] == 600 and damped.metadata["preparation_steps"] == 0
    assert quasi.metadata["n_atom_steps"] == 100 * (600 + 300 + 200)
    log = (tmp_path / "quasi" / "log.lammps").read_text()
    assert log.count("change_box all x final") == 4
    # compressed to the same density: a positive pressure of the same order as the damped one
    assert quasi.metadata["pressure"] > 0 and 0.5 < quasi.metadata["pressure"] / damped.metadata["pressure"] < 2
    # force balanced (up to the T = 0.001 vibrations of the NVE stage): the net contact force on a
    # disc is a few % of the contact forces (2.6% quasistatic, 5.2% damped measured), while the
    # same forces shuffled among the contacts give O(1); and the Fourier diagnostic is near 0
    # (0.5 for a random field)
    from stresscorr.correlation import StressCorrelation

    for sample in (quasi, damped):
        assert _net_force_ratio(sample) < 0.1
        shuffled = np.random.default_rng(0).permutation(sample.contacts.force)
        assert _net_force_ratio(sample, shuffled) > 1.0
        assert StressCorrelation(10, band=(0.0, 2.0)).compute(sample).force_balance.value < 0.02


@pytest.mark.lammps
def test_quasistatic_then_converged_relaxation_counts_its_own_steps(tmp_path):
    """After the compression the relaxation's rule sees steps from 0: the steps it used are at most
    relax_steps, and its checkpoints are those of a damped run's trace."""
    from stresscorr.samples import run_sample

    config = SimulationConfig(**{**SMALL, "relax_steps": 1000, "converge_every": 100, "thermo_every": 500},
                              **QS, stop_when_converged=True)
    s = run_sample(config, 11, tmp_path / "run")
    relax = s.metadata["convergence"]["relax"]
    assert 0 < relax["steps"] <= 1000 and s.metadata["relax_steps_used"] == relax["steps"]
    assert relax["checkpoints"]["step"][0] == 0 and relax["checkpoints"]["step"][-1] == relax["steps"]
    assert s.metadata["n_atom_steps"] == 100 * (600 + relax["steps"] + s.metadata["n_steps_used"])
