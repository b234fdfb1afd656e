"""Sound from stress in LAMMPS: a small copy of the ``thermal-dynamics`` preset (256 disks, two
trajectories of 240 frames; about a minute). The preset itself (1,600 disks) is measured in
docs/theory.md, "Stress correlations in time"."""

import tomllib
import warnings
from importlib import resources

import pytest

from stresscorr.config import parse_config
from stresscorr.pipeline import run_pipeline

pytestmark = pytest.mark.lammps


def test_sound_speeds_from_stress_match_the_measured_tensor(tmp_path):
    pytest.importorskip("lammps")
    raw = tomllib.loads(resources.files("stresscorr.presets").joinpath("thermal-dynamics.toml").read_text())
    raw["run"]["name"] = "thermal-dynamics-small"
    raw["simulation"].update(n_x=16, n_y=16, relax_steps=1000, equilibration_steps=2000, n_snapshots=240)
    raw["analysis"].update(n_modes=16, q_cuts=[0.5])
    raw["theory"]["selection"] = False
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # consecutive frames are correlated on purpose (SnapshotCorrelationWarning)
        summary = run_pipeline(parse_config(raw), tmp_path, progress=False, log=lambda m: None)
    measured, predicted = summary["sound_speeds_measured"], summary["sound_speeds_predicted"]
    assert measured["n_modes"] >= 2 and measured["qa_max"] <= 0.5
    for branch in ("longitudinal", "transverse"):
        # nothing fitted in the prediction: the tensor measured on the sample, the particles' density
        assert abs(measured[branch] / predicted[branch] - 1) < 0.05, (branch, measured, predicted)
        assert measured[f"{branch}_stderr"] > 0
    # 2 x 240 frames hold ~10 independent amplitudes per mode (thermostat time 0.5): R^2 0.6 here, 0.94 for the
    # preset, where a prediction 10 % off in frequency (density x 1.21) scores 0.12 and one without the
    # thermostat's friction 0.76
    assert summary["theory_time_r2_mean"] >= 0.5
    inputs = summary["time_correlations"]
    assert inputs["damping"] == pytest.approx(2.0) and inputs["damping_origin"].startswith("the thermostat")
    # the window average removes the thermal stress: little is left after a few periods
    shares = [w["share"] for w in summary["window_average"]]
    assert shares[0] == pytest.approx(1.0) and shares[-1] < 0.1
