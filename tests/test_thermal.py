"""The thermal protocol (``[simulation] sampling = "thermal"``): config, input, multi-frame sample
files, the snapshot decorrelation, and a tiny LAMMPS run (seconds). The preset
``thermal-triangular`` itself is not run here (minutes; see docs/simulation.md for its numbers)."""

import warnings

import numpy as np
import pytest

from stresscorr import Sample
from stresscorr.config import load_preset
from stresscorr.io.npz import NpzReader, SampleFileError, count_frames, load_frames, load_sample, save_frames, save_sample, verify_sample
from stresscorr.sample import Contacts
from stresscorr.samples.config import SimulationConfig
from stresscorr.samples.lammps_input import SAMPLING_RULES, build_lammps_input, snapshot_files, thermostat_seed
from stresscorr.samples.thermal import DECORRELATION_THRESHOLD, SnapshotCorrelationWarning, snapshot_decorrelation

THERMAL = dict(n_x=8, n_y=8, polydispersity=0.0, relax_steps=200, sampling="thermal",
               equilibration_steps=1000, n_snapshots=5, snapshot_every=200, thermo_every=500)


# ------------------------------------------------------------------ config and input
def test_defaults_are_the_final_protocol():
    c = SimulationConfig()
    assert (c.sampling, c.stress) == ("final", "lammps")
    assert not any("langevin" in line for line in build_lammps_input(c, 7))


@pytest.mark.parametrize("changes, message", [
    ({"sampling": "boltzmann"}, "sampling must be one of"),
    ({"stress": "virial"}, "stress must be one of"),
    ({**THERMAL, "equilibration_steps": 1100}, "equilibration_steps must be a multiple of snapshot_every"),
    ({**THERMAL, "average_steps": 100, "n_steps": 1000}, "average_steps must be 0 with sampling = 'thermal'"),
    ({"stress": "contacts", "contacts": False}, "contacts must be true with stress = 'contacts'"),
    ({"stress": "contacts", "average_steps": 100, "n_steps": 1000}, "average_steps must be 0 with stress = 'contacts'"),
    ({"n_snapshots": 0}, "n_snapshots must be >= 1"),
    ({"thermostat_damp": 0.0}, "thermostat_damp must be > 0"),
])
def test_bad_thermal_settings_are_refused(changes, message):
    with pytest.raises(ValueError, match=message):
        SimulationConfig(**changes)


def test_thermal_input_thermostats_translations_and_rotations():
    c = SimulationConfig(**THERMAL)
    cmds = build_lammps_input(c, 3)
    assert f"fix thermostat all langevin 0.001 0.001 0.05 {thermostat_seed(3)} omega yes" in cmds
    assert 1 <= thermostat_seed(3) <= 900_000_000  # the Marsaglia generator's range
    assert not any(line.startswith("velocity") for line in cmds)  # no zero-displacement start
    runs = [line for line in cmds if line.startswith("run ")]
    assert runs == ["run 200", "run 1000", "run 800"]  # relax, equilibrate, (n - 1) * every
    assert cmds.index("run 1000") < next(k for k, line in enumerate(cmds) if line.startswith("dump snap "))
    assert [s for s, _, _ in snapshot_files(c)] == [1000, 1200, 1400, 1600, 1800]
    # stop_when_converged: the damped relaxation stops when converged, the thermal stage is traced
    traced = build_lammps_input(c.replace(stop_when_converged=True, converge_every=200), 3)
    assert "thermal-snapshots" in SAMPLING_RULES
    assert any(line.startswith("fix rhalt") for line in traced)
    assert not any(line.startswith("fix ahalt") for line in traced)
    assert traced[-1].startswith('print "# nve end')


def test_thermal_preset():
    cfg = load_preset("thermal-triangular")
    sim = cfg.simulation_config()
    assert (sim.sampling, sim.stress, sim.polydispersity, sim.n_x, sim.n_y, sim.temperature) == (
        "thermal", "contacts", 0.0, 60, 60, 0.001)
    assert cfg.theory["model"] == "thermal" and cfg.theory["measure_elastic"] is True
    assert cfg.run["n_samples"] == 2 and cfg.run["workers"] == 2


# ------------------------------------------------------------------ multi-frame sample files
def _frame(rng, k, n=20):
    contacts = Contacts(np.array([0, 1]), np.array([1, 2]), rng.normal(size=(2, 2)),
                        rng.normal(size=(2, 2)), rng.normal(size=(2, 2)))
    return Sample(rng.uniform(0, 5, (n, 2)), rng.normal(size=(n, 3)), (5.0, 5.0), areas=np.full(n, 1.25),
                  radii=np.full(n, 0.5), contacts=contacts, metadata={"seed": 11, "frame": k, "step": 100 * k})


def test_frames_round_trip(tmp_path):
    rng = np.random.default_rng(0)
    frames = [_frame(rng, k) for k in range(4)]
    path = save_frames(frames, tmp_path / "s.npz")
    assert verify_sample(path) and count_frames(path) == 4
    back = load_frames(path)
    assert len(back) == 4
    for a, b in zip(frames, back):
        np.testing.assert_array_equal(a.positions, b.positions)
        np.testing.assert_array_equal(a.stress, b.stress)
        np.testing.assert_array_equal(a.contacts.force, b.contacts.force)
        assert b.metadata == a.metadata  # the seed (common) and the frame's own entries
    with pytest.raises(SampleFileError, match="holds 4 frames.*load_frames"):
        load_sample(path)
    reader = NpzReader(path, save_sample(frames[0], tmp_path / "one.npz"))
    assert reader.frames == (0, 1, 2, 3, 4)
    assert reader._build(2).metadata["frame"] == 2 and reader._build(4).metadata["frame"] == 0


def test_one_frame_is_the_single_frame_file_byte_for_byte(tmp_path):
    frame = _frame(np.random.default_rng(1), 0)
    a = save_sample(frame, tmp_path / "a.npz").read_bytes()
    b = save_frames([frame], tmp_path / "b.npz").read_bytes()
    assert a == b
    assert count_frames(tmp_path / "a.npz") == 1 and len(load_frames(tmp_path / "a.npz")) == 1


def test_corrupt_frames_file_is_detected(tmp_path):
    rng = np.random.default_rng(2)
    path = save_frames([_frame(rng, k) for k in range(2)], tmp_path / "s.npz")
    data = bytearray(path.read_bytes())
    i = data.find(b"f0001_stress") + 200
    data[i] ^= 0xFF
    path.write_bytes(bytes(data))
    assert not verify_sample(path)
    with pytest.raises(SampleFileError):
        load_frames(path)


def test_frames_of_different_cells_are_refused(tmp_path):
    rng = np.random.default_rng(3)
    a, b = _frame(rng, 0), _frame(rng, 1)
    with pytest.raises(ValueError, match="another cell"):
        save_frames([a, b.replace(box=(5.0, 6.0))], tmp_path / "s.npz")


# ------------------------------------------------------------------ decorrelation
def _ar1_frames(rho, n_frames=60, n=400, seed=0, dim=2):
    """Frames whose stress field follows s_t = rho s_{t-1} + sqrt(1 - rho^2) noise (plus a fixed part)."""
    rng = np.random.default_rng(seed)
    L = 20.0 if dim == 2 else 12.0
    pos = rng.uniform(0, L, (n, dim))
    c = 3 if dim == 2 else 6
    frozen = rng.normal(size=(n, c)) * 3
    s = rng.normal(size=(n, c))
    frames = []
    for _ in range(n_frames):
        frames.append(Sample(pos, frozen + s, (L,) * dim, areas=np.ones(n)))
        s = rho * s + np.sqrt(1 - rho**2) * rng.normal(size=(n, c))
    return frames


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("rho", [0.0, 0.5, 0.9])
def test_decorrelation_measures_the_lag1_correlation(rho, dim):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = snapshot_decorrelation(_ar1_frames(rho, n=400 if dim == 2 else 1728, dim=dim))
    assert abs(out["lag1"] - rho) < 0.08  # the frozen part is removed: it does not count
    assert out["n_modes"] > 10
    assert out["too_close"] == (rho > DECORRELATION_THRESHOLD)
    assert any(issubclass(w.category, SnapshotCorrelationWarning) for w in caught) == (rho > DECORRELATION_THRESHOLD)


def test_decorrelation_needs_three_frames():
    assert snapshot_decorrelation(_ar1_frames(0.0, n_frames=2))["lag1"] is None


# ------------------------------------------------------------------ LAMMPS (seconds)
@pytest.mark.lammps
def test_thermal_ensemble_on_a_tiny_lattice(tmp_path):
    pytest.importorskip("lammps")
    from stresscorr.samples.ensemble import load_ensemble, run_ensemble, sample_runs

    c = SimulationConfig(**THERMAL, stress="contacts")
    res = run_ensemble(c, 2, tmp_path, workers=1, progress=False, log=lambda m: None)
    assert res.ok
    frames = load_ensemble(tmp_path)
    assert len(frames) == 2 * c.n_snapshots
    seeds = [f.metadata["seed"] for f in frames]
    assert seeds[:5] == [seeds[0]] * 5 and seeds[5:] == [seeds[5]] * 5 and seeds[0] != seeds[5]
    assert [f.metadata["frame"] for f in frames[:5]] == list(range(5))
    assert [f.metadata["step"] for f in frames[:5]] == [1000, 1200, 1400, 1600, 1800]
    assert frames[0].metadata["n_atom_steps"] == 64 * (200 + 1000 + 800)
    runs = sample_runs(tmp_path)
    assert [r["n_frames"] for r in runs] == [5, 5] and all(r["decorrelation"]["lag1"] is not None for r in runs)
    # snapshots differ (thermal motion), the cell does not
    assert np.abs(frames[0].positions - frames[1].positions).max() > 0
    assert not list((tmp_path / "samples" / "sample_0000").glob("snap*.dump"))  # dumps removed
    # the symmetric stress from the contacts = LAMMPS' virial on xx, yy; LAMMPS' xy (r_x f_y) differs
    lammps = run_ensemble(c.replace(stress="lammps"), 2, tmp_path / "lammps", workers=1, progress=False, log=lambda m: None)
    other = lammps.samples()
    np.testing.assert_array_equal(other[3].positions, frames[3].positions)  # same trajectory
    np.testing.assert_allclose(other[3].stress[:, :2], frames[3].stress[:, :2], rtol=1e-5)
    assert np.abs(other[3].stress[:, 2] - frames[3].stress[:, 2]).max() > 1e-3
    # the rerun skips the finished multi-frame files
    again = run_ensemble(c, 2, tmp_path, workers=1, progress=False, log=lambda m: None)
    assert again.skipped == [0, 1]
