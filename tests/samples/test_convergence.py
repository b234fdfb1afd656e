"""Convergence-controlled samples (``stop_when_converged``): the input as data, the trace reader,
and tiny LAMMPS runs (the fixed protocol unchanged, the checks not perturbing the trajectory)."""

import hashlib
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from stresscorr.config import list_presets, load_preset
from stresscorr.samples.config import SimulationConfig
from stresscorr.samples.convergence import read_trace, steps_used
from stresscorr.samples.lammps_input import TRACE_COLUMNS, TRACE_FILE, build_lammps_input, lammps_number

REFERENCE = json.loads((Path(__file__).parent / "data" / "fixed_protocol_reference.json").read_text())
TINY = dict(n_x=16, n_y=16, relax_steps=2000, n_steps=1000, average_steps=200, converge_every=100, thermo_every=500)
ZERO = dict(relax_kinetic_tolerance=0.0, relax_force_tolerance=0.0, relax_stress_tolerance=0.0, average_tolerance=0.0)


# ------------------------------------------------------------------ the input
@pytest.mark.parametrize("name", sorted(REFERENCE["configs"]))
def test_fixed_protocol_input_is_unchanged(name):
    """stop_when_converged = false writes the input of the version before the feature, line for line."""
    config = SimulationConfig(**REFERENCE["configs"][name])
    assert config.stop_when_converged is False
    assert build_lammps_input(config, REFERENCE["seed"]) == REFERENCE["inputs"][name]


def test_converged_input_is_one_run_per_stage_with_halt():
    cmds = build_lammps_input(SimulationConfig(**TINY, stop_when_converged=True), 7)
    runs = [c for c in cmds if c.startswith("run ")]
    assert runs == ["run 2000", "run 1000"]  # the maxima, one run each: no chunks, no loop
    assert not any(c.startswith(("jump", "label", "next")) for c in cmds)
    index = {c.split()[1]: k for k, c in enumerate(cmds) if c.startswith("fix ")}
    # end-of-step order: trace and check see the previous checkpoint, store/state comes last
    assert index["rtrace"] < index["rhalt"] < index["rprev"] < cmds.index("run 2000")
    assert index["blk"] < index["atrace"] < index["ahalt"] < index["avgstress"] < cmds.index("run 1000")
    assert "fix rhalt all halt 100 v_rdone == 1 error continue message yes" in cmds
    assert "fix avgstress all store/state 100 v_axx v_ayy v_axy" in cmds
    assert "fix blk all ave/atom 10 10 100 c_stress[1] c_stress[2] c_stress[4]" in cmds
    (dump,) = [c for c in cmds if c.startswith("write_dump all custom")]
    assert "f_avgstress[1] f_avgstress[2] f_avgstress[3]" in dump
    c = SimulationConfig(**TINY)
    tol = [lammps_number(getattr(c, k)) for k in ("relax_kinetic_tolerance", "relax_force_tolerance",
                                                  "relax_stress_tolerance")]
    assert (f"variable rdone equal (v_rke<{tol[0]})&&(v_rforce<{tol[1]})&&(v_rchange<{tol[2]})&&(step>0)"
            in cmds)
    (adone,) = [c for c in cmds if c.startswith("variable adone")]
    assert adone.endswith("&&(step>=200)")  # 2 converge_every: two blocks to compare
    # the trace: relax truncates the file, nve appends; each stage prints its end step
    assert any(c.startswith("fix rtrace all print 100 ") and f"file {TRACE_FILE}" in c for c in cmds)
    assert any(c.startswith("fix atrace all print 100 ") and f"append {TRACE_FILE}" in c for c in cmds)
    assert f'print "# relax end $(step)" append {TRACE_FILE} screen no' in cmds
    assert cmds.index(f'print "# nve end $(step)" append {TRACE_FILE} screen no') == cmds.index("run 1000") + 1


def test_tolerances_are_substituted():
    c = SimulationConfig(**TINY, stop_when_converged=True, relax_kinetic_tolerance=2e-7,
                         relax_force_tolerance=0.004, relax_stress_tolerance=0.003, average_tolerance=0.002)
    text = "\n".join(build_lammps_input(c, 7))
    assert "(v_rke<2e-07)&&(v_rforce<0.004)&&(v_rchange<0.003)" in text
    assert "(v_achange<0.002)" in text


def test_converged_without_average_or_relaxation():
    cmds = build_lammps_input(SimulationConfig(**{**TINY, "average_steps": 0, "relax_steps": 0},
                                               stop_when_converged=True), 7)
    assert [c for c in cmds if c.startswith("run ")] == ["run 1000"]
    assert not any("viscous" in c or "ahalt" in c or "avgstress" in c for c in cmds)
    # the NVE stage is traced (first: it creates the file) and runs n_steps: a snapshot has no average
    assert any(c.startswith("fix atrace all print") and f"file {TRACE_FILE}" in c for c in cmds)


@pytest.mark.parametrize("changes, message", [
    ({"converge_every": 55}, r"^converge_every must be even and > 0 \(got 55\)$"),
    ({"converge_every": 0}, r"^converge_every must be even and > 0"),
    ({"converge_every": 150, "stop_when_converged": True},
     r"^n_steps must be a multiple of converge_every = 150 with stop_when_converged \(got 1000\)$"),
    ({"converge_every": 104, "stop_when_converged": True},
     r"^converge_every must be a multiple of average_every = 10 with stop_when_converged \(got 104\)$"),
    ({"average_tolerance": -1.0}, r"^average_tolerance must be >= 0"),
    ({"relax_force_tolerance": -1e-3}, r"^relax_force_tolerance must be >= 0"),
    ({"stop_when_converged": 1}, r"^stop_when_converged must be true or false \(got 1\)$"),
])
def test_config_rules(changes, message):
    with pytest.raises((ValueError, TypeError), match=message):
        SimulationConfig(**{**TINY, **changes})


def test_the_fixed_protocol_needs_no_convergence_rules():
    # an n_steps that is no multiple of converge_every is fine without stop_when_converged
    assert SimulationConfig(**{**TINY, "n_steps": 1010}).n_steps == 1010


#: The presets of quenched samples (damped relaxation + averaged or snapshot NVE stage).
QUENCHED_PRESETS = ("demo", "paper-triangular", "paper-square", "paper-amorphous", "perfect-triangular")


@pytest.mark.parametrize("name", QUENCHED_PRESETS)
def test_quenched_presets_stop_when_converged(name):
    assert name in list_presets()
    config = load_preset(name)
    assert config.simulation.get("stop_when_converged") is True
    config.simulation_config()  # valid


# ------------------------------------------------------------------ the trace
TRACE = """# stage step ke erot max_force stress_change pressure
relax 0 0 0 0 2.1 170.7
relax 500 1e-4 1e-5 0.05 0.5 168.6
relax 1000 5e-9 5e-9 3e-4 6e-4 168.59
# relax end 1000
# stage step ke erot max_force stress_change pressure
nve 0 0.001 1e-8 0 0 0
nve 500 3e-4 7e-5 0.1 2.4 168.59
nve 1000 2.8e-4 5e-5 0.07 6e-4 168.59
# nve end 1000
"""


def test_read_trace(tmp_path):
    path = tmp_path / TRACE_FILE
    path.write_text(TRACE)
    c = SimulationConfig(**{**TINY, "relax_steps": 3000, "n_steps": 2000, "average_steps": 500, "converge_every": 500},
                         stop_when_converged=True)
    t = read_trace(path, c)
    assert list(t) == ["relax", "nve"]
    assert (t["relax"]["steps"], t["relax"]["max_steps"], t["relax"]["converged"]) == (1000, 3000, True)
    assert (t["nve"]["steps"], t["nve"]["converged"]) == (1000, True)
    assert list(t["relax"]["checkpoints"]) == list(TRACE_COLUMNS)
    assert t["relax"]["checkpoints"]["step"] == [0, 500, 1000]
    assert math.isnan(t["relax"]["checkpoints"]["stress_change"][0])
    assert t["relax"]["checkpoints"]["stress_change"][1:] == [0.5, 6e-4]
    # the first block of the running average compares with an empty average
    nve = t["nve"]["checkpoints"]["stress_change"]
    assert math.isnan(nve[0]) and math.isnan(nve[1]) and nve[2] == 6e-4
    assert steps_used(c, t) == (1000, 1000) and steps_used(c, None) == (3000, 2000)
    json.dumps(t)  # goes into the sample's metadata


def test_read_trace_at_the_maxima(tmp_path):
    """A stage that ran to its maximum converged only if the rule holds at its last checkpoint."""
    path = tmp_path / TRACE_FILE
    path.write_text(TRACE)
    c = SimulationConfig(**{**TINY, "relax_steps": 1000, "n_steps": 1000, "average_steps": 500, "converge_every": 500},
                         stop_when_converged=True, relax_stress_tolerance=1e-4, average_tolerance=1e-4)
    t = read_trace(path, c)
    assert (t["relax"]["converged"], t["nve"]["converged"]) == (False, False)
    c0 = c.replace(average_steps=0)
    assert read_trace(path, c0)["nve"]["converged"] is None  # a snapshot has no rule


@pytest.mark.parametrize("text, message", [
    (TRACE.replace("# nve end 1000\n", ""), "no end line of the nve stage"),
    (TRACE.replace("relax 500 1e-4", "relax 500 x"), "not a checkpoint line"),
    (TRACE.replace("nve 500 3e-4 7e-5 0.1 2.4 168.59", "nve 500 3e-4"), "not a checkpoint line"),
])
def test_read_trace_errors(tmp_path, text, message):
    path = tmp_path / TRACE_FILE
    path.write_text(text)
    c = SimulationConfig(**TINY, stop_when_converged=True)
    with pytest.raises(ValueError, match=message):
        read_trace(path, c)
    with pytest.raises(ValueError, match="cannot read"):
        read_trace(tmp_path / "missing.txt", c)


# ------------------------------------------------------------------ LAMMPS
def _digest(sample) -> str:
    h = hashlib.sha256()
    for a in (sample.positions, sample.stress, sample.areas):
        h.update(np.ascontiguousarray(a, dtype=float).tobytes())
    return h.hexdigest()


@pytest.mark.lammps
def test_fixed_protocol_samples_are_bit_identical(tmp_path):
    """The samples of the fixed protocol are those of the version before the feature (same LAMMPS)."""
    from stresscorr.samples import run_sample

    for name, ref in REFERENCE["samples"].items():
        s = run_sample(SimulationConfig(**REFERENCE["configs"][name]), REFERENCE["seed"], tmp_path / name)
        if s.metadata["lammps_version"] != REFERENCE["lammps_version"]:
            pytest.skip(f"reference made with LAMMPS {REFERENCE['lammps_version']}, this is {s.metadata['lammps_version']}")
        assert _digest(s) == ref["sha256"], name
        steps = REFERENCE["configs"][name]
        assert (s.metadata["relax_steps_used"], s.metadata["n_steps_used"]) == (steps["relax_steps"], steps["n_steps"])
        assert "convergence" not in s.metadata


@pytest.mark.lammps
def test_checks_do_not_perturb_the_trajectory(tmp_path):
    """With every tolerance 0 the checks run but never stop: positions are bit-identical to the
    fixed protocol's, and the running average equals the fixed average over the whole NVE stage."""
    from stresscorr.samples import run_sample

    base = {**TINY, "average_steps": TINY["n_steps"]}
    fixed = run_sample(SimulationConfig(**base), 7, tmp_path / "fixed")
    checked = run_sample(SimulationConfig(**base, stop_when_converged=True, **ZERO), 7, tmp_path / "checked")
    assert np.array_equal(fixed.positions, checked.positions)
    np.testing.assert_allclose(checked.stress, fixed.stress, rtol=0, atol=1e-12 * np.abs(fixed.stress).max())
    trace = checked.metadata["convergence"]
    assert (trace["relax"]["steps"], trace["nve"]["steps"]) == (2000, 1000)
    assert trace["relax"]["checkpoints"]["step"] == list(range(0, 2001, 100))
    assert trace["nve"]["checkpoints"]["step"] == list(range(0, 1001, 100))
    assert not trace["relax"]["converged"] and not trace["nve"]["converged"]
    assert checked.metadata["n_atom_steps"] == fixed.metadata["n_atom_steps"] == 256 * 3000


@pytest.mark.lammps
def test_converged_sample_stops_early_and_reruns_bare(tmp_path):
    from stresscorr.samples import run_sample

    config = SimulationConfig(**TINY, stop_when_converged=True)
    s = run_sample(config, 7, tmp_path / "run")
    m = s.metadata
    relax, nve = m["convergence"]["relax"], m["convergence"]["nve"]
    assert relax["converged"] and relax["steps"] < 2000 and m["relax_steps_used"] == relax["steps"]
    assert nve["converged"] and 200 <= nve["steps"] <= 1000 and m["n_steps_used"] == nve["steps"]
    assert m["n_atom_steps"] == 256 * (relax["steps"] + nve["steps"])
    assert m["stress_source"] == f"time average over the whole NVE stage ({nve['steps']} steps, converged)"
    cp = relax["checkpoints"]
    assert cp["ke"][-1] < config.relax_kinetic_tolerance and cp["stress_change"][-1] < config.relax_stress_tolerance
    assert 150 < m["pressure"] < 220
    # the input alone reproduces the sample: lmp -in in.lammps stops on the same steps, same stress
    lmp = Path(sys.prefix) / "bin" / "lmp"
    if not lmp.exists():
        pytest.skip("no lmp executable")
    bare = tmp_path / "bare"
    bare.mkdir()
    for name in ("in.lammps", "sample.data"):
        shutil.copy(tmp_path / "run" / name, bare / name)
    subprocess.run([str(lmp), "-in", "in.lammps", "-log", "log.lammps", "-screen", "none", "-nocite"],
                   cwd=bare, check=True, stdout=subprocess.DEVNULL)
    assert _without_nan(read_trace(bare / TRACE_FILE, config)) == _without_nan(m["convergence"])
    assert (bare / "final.dump").read_text() == (tmp_path / "run" / "final.dump").read_text()


def _without_nan(value):
    """NaN (the step-0 stress change) as None, so that two traces compare equal."""
    if isinstance(value, dict):
        return {k: _without_nan(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_without_nan(v) for v in value]
    return None if isinstance(value, float) and math.isnan(value) else value


# ------------------------------------------------------------------ the figure
def test_plot_convergence(tmp_path):
    from stresscorr.plotting import plot_convergence, save_figure

    path = tmp_path / TRACE_FILE
    path.write_text(TRACE)
    c = SimulationConfig(**{**TINY, "relax_steps": 3000, "n_steps": 2000, "average_steps": 500, "converge_every": 500},
                         stop_when_converged=True)
    t = read_trace(path, c)
    no_relax = {"nve": t["nve"]}
    fig = plot_convergence([t, t, no_relax], tolerances={"relax_stress_tolerance": 1e-3, "average_tolerance": 1e-3,
                                                         "relax_kinetic_tolerance": 1e-6}, title="three samples")
    ax_s, ax_k = fig.axes
    assert ax_s.get_yscale() == ax_k.get_yscale() == "log"
    # relax, switch and nve for two samples, nve only for the third, and the tolerances
    assert len(ax_s.lines) == 2 * 3 + 1 + 2 and len(ax_k.lines) == 2 * 3 + 1 + 1
    relax_line = ax_s.lines[0]
    np.testing.assert_array_equal(relax_line.get_xdata(), [500, 1000])  # step 0 compares with nothing
    nve_line = ax_s.lines[2]  # after the switch line
    np.testing.assert_array_equal(nve_line.get_xdata(), [2000])  # after the relaxation's 1000 steps
    (written,) = save_figure(fig, tmp_path / "convergence", formats=("png",))
    assert written.suffix == ".png" and written.stat().st_size > 1000


# ------------------------------------------------------------------ the pipeline
@pytest.mark.lammps
def test_pipeline_records_steps_and_draws_the_convergence_figure(tmp_path):
    from stresscorr.config import parse_config
    from stresscorr.pipeline import run_pipeline

    raw = {
        "run": {"name": "tiny-converged", "n_samples": 3, "seed": 7, "workers": 1},
        "simulation": {"system": "triangular", "n_x": 14, "n_y": 14, "relax_steps": 2000, "n_steps": 1000,
                       "average_steps": 200, "converge_every": 100, "thermo_every": 500,
                       "stop_when_converged": True},
        "analysis": {"n_modes": 24, "q_band": [0.0, 1.6], "n_theta": 12, "q_cuts": [1.0], "gr_rmax": 2.5},
    }
    out = tmp_path / "run"
    summary = run_pipeline(parse_config(raw), out, progress=False, log=lambda m: None)
    steps = summary["sample_steps"]
    assert [r["index"] for r in steps] == [0, 1, 2] and [r["seed"] for r in steps] == summary["seeds"]
    for r in steps:
        assert 0 < r["relax_steps_used"] < 2000 and 200 <= r["n_steps_used"] <= 1000
        assert r["relax_converged"] is True and r["nve_converged"] is True
        assert "convergence" not in r  # the traces stay in the sample files and the figure
    assert json.loads((out / "summary.json").read_text())["sample_steps"] == steps
    assert (out / "figures" / "convergence.png").stat().st_size > 5000
    report = (out / "report.html").read_text()
    assert "<figure id='convergence'>" in report and "stop_when_converged = true" in report


def test_stopping_rules_are_looked_up_by_the_system(monkeypatch):
    """The hook of other protocols: a system names its rules; a new rule is one registry entry."""
    from stresscorr.samples import lammps_input, systems

    tri = systems.SYSTEMS["triangular"]
    assert tri.stopping_rules == ("damped", "frozen-average")
    calls = []

    def snapshots(config, *, trace_file, first):
        calls.append((trace_file, first))
        return ["# decorrelated snapshots"]

    monkeypatch.setitem(lammps_input.SAMPLING_RULES, "snapshots", snapshots)
    monkeypatch.setattr(type(tri), "stopping_rules", ("damped", "snapshots"))
    cmds = build_lammps_input(SimulationConfig(**TINY, stop_when_converged=True), 7)
    assert "# decorrelated snapshots" in cmds and calls == [(TRACE_FILE, False)]
    assert not any(c.startswith("fix ahalt") for c in cmds)
    monkeypatch.setattr(type(tri), "stopping_rules", ("damped", "unknown"))
    with pytest.raises(ValueError, match=r"names stopping rules \('damped', 'unknown'\); known"):
        build_lammps_input(SimulationConfig(**TINY, stop_when_converged=True), 7)


def test_elastic_preparation_follows_the_stopping_rule():
    from stresscorr.samples.elastic import elastic_input, preparation_input

    fixed = SimulationConfig(**TINY)
    conv = fixed.replace(stop_when_converged=True)
    assert "run 2000" in preparation_input(fixed) and not any("rhalt" in c for c in preparation_input(fixed))
    prep = preparation_input(conv)
    assert "fix rhalt all halt 100 v_rdone == 1 error continue message yes" in prep
    assert prep[-1] == "write_restart prepared.restart" and prep.index("run 2000") < len(prep) - 1
    # the settling of each strain case stays fixed (it is not the sample's relaxation)
    case = elastic_input(conv, (1e-4, 0.0, 0.0))
    assert "run 2000" in case and sum(c.startswith("fix rhalt") for c in case) == 1


def test_sample_runs_reads_the_headers(tmp_path):
    """summary.json's sample_steps: from the sample files' headers, older files included."""
    from stresscorr import Sample
    from stresscorr.io.npz import save_sample
    from stresscorr.samples.ensemble import sample_path, sample_runs

    trace = {"relax": {"steps": 1500, "max_steps": 10000, "converged": True, "checkpoints": {}},
             "nve": {"steps": 1000, "max_steps": 10000, "converged": True, "checkpoints": {}}}
    metas = [
        {"seed": 11, "index": 0, "relax_steps_used": 1500, "n_steps_used": 1000, "convergence": trace},
        {"seed": 12, "index": 1, "config": {"relax_steps": 10000, "n_steps": 10000}},  # written before the keys
        {"seed": 13, "index": 2, "relax_steps_used": 10000, "n_steps_used": 10000},
    ]
    for k, meta in enumerate(metas):
        save_sample(Sample(np.zeros((2, 2)) + [[0, 0], [1, 1]], np.zeros((2, 3)), (2.0, 2.0), metadata=meta),
                    sample_path(tmp_path, k))
    (tmp_path / "samples" / "sample_0003.npz").write_bytes(b"truncated")
    runs = sample_runs(tmp_path, [11, 12])
    assert [(r["index"], r["seed"], r["relax_steps_used"], r["n_steps_used"]) for r in runs] == [
        (0, 11, 1500, 1000), (1, 12, 10000, 10000)]
    assert runs[0]["relax_converged"] is True and runs[0]["convergence"] == trace
    assert runs[1]["relax_converged"] is None and "convergence" not in runs[1]
    assert len(sample_runs(tmp_path)) == 3


def test_report_says_how_many_steps():
    from stresscorr.report import _steps_paragraph

    runs = [{"relax_steps_used": 1500, "n_steps_used": 1000, "relax_converged": True, "nve_converged": True},
            {"relax_steps_used": 2500, "n_steps_used": 1000, "relax_converged": True, "nve_converged": False}]
    text = _steps_paragraph(runs, {"stop_when_converged": True, "relax_steps": 10000, "n_steps": 10000})
    assert "1,500&ndash;2,500 (mean 2,000) steps" in text and "NVE stage 1,000 steps" in text
    assert "the relaxation's rule held for 2, the NVE average's for 1 of 2 samples" in text
    assert "Fixed protocol" in _steps_paragraph(runs, {"stop_when_converged": False})
    assert "quasistatic" not in _steps_paragraph(runs, {"preparation": "damped"})
    quasi = _steps_paragraph(runs, {"preparation": "quasistatic", "quasistatic_start": 1.0, "quasistatic_steps": 20,
                                    "quasistatic_relax_steps": 500})
    assert "distance of 1 d to the final box in 20 steps of 500 damped steps each" in quasi
    # a walled replica: no NVE average (no rule to count), and the walls' compression is named
    held = [dict(r, nve_converged=None) for r in runs]
    walled = _steps_paragraph(held, {"stop_when_converged": True, "relax_steps": 5000, "n_steps": 500,
                                     "wall_compression": 0.0104, "compression_steps": 10,
                                     "compression_onset_pressure": 1.0})
    assert "the relaxation's rule held for 2 of 2 samples (the NVE stage records the last step" in walled
    assert "NVE average" not in walled
    assert "compressed the box by 1.04% of its side in 10 quasi-static steps, from the jamming onset" in walled
