"""End-to-end runs of tiny samples through LAMMPS (marked ``lammps``; they run in CI)."""

import sys

import numpy as np
import pytest

from stresscorr import Sample
from stresscorr.samples.config import SimulationConfig
from stresscorr.samples.driver import run_sample
from stresscorr.samples.errors import SimulationError
from stresscorr.samples.process import run_child
from stresscorr.samples.runner import INPUT_FILE

pytestmark = pytest.mark.lammps

TINY = dict(n_x=16, n_y=16, n_steps=200, relax_steps=200, thermo_every=100)


def _contact_virials(sample):
    """Per-particle stress x area from the contact list, two ways (a slow independent sum).

    half: LAMMPS' split, -(1/2) (x_i - x_j) (x) f to each disc of a contact;
    branch: sum over the disc's contacts of branch vector (x) force on it.
    Columns (xx, yy, xy) with xy = r_x f_y (LAMMPS' unsymmetrised convention).
    """
    c = sample.contacts
    half = np.zeros((sample.n_particles, 3))
    branch = np.zeros((sample.n_particles, 3))
    for i, j, f, bi, bj in zip(c.i, c.j, c.force, c.branch_i, c.branch_j):
        d = bi - bj  # = x_j - x_i
        w = 0.5 * np.array([d[0] * f[0], d[1] * f[1], d[0] * f[1]])
        half[i] += w
        half[j] += w
        branch[i] += [bi[0] * f[0], bi[1] * f[1], bi[0] * f[1]]
        branch[j] += [-bj[0] * f[0], -bj[1] * f[1], -bj[0] * f[1]]
    return half, branch


def test_tiny_triangular_sample_end_to_end(tmp_path):
    config = SimulationConfig(**TINY)
    s = run_sample(config, 7, tmp_path / "run")
    assert isinstance(s, Sample) and s.n_particles == 256 and s.periodic
    assert s.box == pytest.approx((16 * 0.97, 16 * 0.97 * np.sqrt(3) / 2))
    np.testing.assert_allclose(s.areas, s.box_area / 256)
    assert np.all(np.abs(s.radii / 0.5 - 1) <= 0.03 + 1e-12)
    # a compressed crystal: every disc has its six contacts, the pressure is ~ +180
    assert len(s.contacts) == 3 * 256
    assert 150 < s.metadata["pressure"] < 220
    assert s.metadata["seed"] == 7 and s.metadata["config"] == config.to_dict()
    assert s.metadata["lammps_version"] >= 20240829 and s.metadata["stress_source"] == "instantaneous, last step"
    for name in ("in.lammps", "sample.data", "log.lammps"):
        assert (tmp_path / "run" / name).exists()
    # the contact list reproduces LAMMPS' stress/atom
    half, branch = _contact_virials(s)
    virial = s.stress * s.areas[:, None]
    scale = np.abs(virial).max()
    np.testing.assert_allclose(half, virial, atol=1e-5 * scale)
    np.testing.assert_allclose(branch.sum(axis=0), virial.sum(axis=0), atol=1e-5 * scale)
    # branch vectors end on a common contact point: b_i - b_j = x_j - x_i, |b_i| ~ R_i
    r = np.linalg.norm(s.contacts.branch_i, axis=1)
    assert np.all(np.abs(r - s.radii[s.contacts.i]) < 0.03)


def test_same_config_and_seed_give_the_same_sample(tmp_path):
    config = SimulationConfig(**TINY, average_steps=100)
    a = run_sample(config, 3, tmp_path / "a")
    b = run_sample(config, 3, tmp_path / "b")
    c = run_sample(config, 4, tmp_path / "c")
    np.testing.assert_array_equal(a.stress, b.stress)
    assert not np.array_equal(a.stress, c.stress)
    assert a.metadata["stress_source"] == "time average over the last 100 steps"


def test_amorphous_packing_with_voronoi_areas(tmp_path):
    config = SimulationConfig(system="amorphous", n_particles=60, jamming_pressure=1e-3,
                              n_steps=200, relax_steps=200, thermo_every=100)
    s = run_sample(config, 1, tmp_path / "am")
    assert s.n_particles == 60
    assert s.areas.sum() == pytest.approx(s.box_area, rel=1e-9)
    assert s.areas.std() > 0.05 * s.areas.mean()  # two disc sizes: two cell sizes
    half, _ = _contact_virials(s)
    virial = s.stress * s.areas[:, None]
    np.testing.assert_allclose(half, virial, atol=1e-5 * np.abs(virial).max())


def test_absurd_timestep_is_reported_with_seed_and_log(tmp_path):
    config = SimulationConfig(**{**TINY, "timestep": 0.02})
    with pytest.raises(SimulationError, match=r"(unstable|lost atoms): .*sample seed 5; log: .*log\.lammps") as info:
        run_sample(config, 5, tmp_path / "bad")
    assert info.value.seed == 5 and info.value.log_path.exists()
    assert info.value.kind in ("unstable", "lost atoms")


def test_impossible_box(tmp_path):
    config = SimulationConfig(**{**TINY, "n_x": 2, "n_y": 2})
    with pytest.raises(SimulationError, match=r"impossible box: box 1.94 x .* is smaller than two particle diameters"):
        run_sample(config, 1, tmp_path / "small")


def test_missing_lammps_feature_and_crashed_child(tmp_path, monkeypatch):
    work = tmp_path / "w"
    work.mkdir()
    (work / INPUT_FILE).write_text("units lj\npair_style nosuchstyle\n")
    with pytest.raises(SimulationError, match=r"missing feature: Unrecognized pair style 'nosuchstyle'") as info:
        run_child(SimulationConfig(**TINY), 9, work, None)
    assert info.value.seed == 9
    monkeypatch.setattr(sys, "executable", "/bin/false")
    with pytest.raises(SimulationError, match=r"crashed: the LAMMPS process exited with code 1 without a status"):
        run_child(SimulationConfig(**TINY), 9, work, None)


def test_bad_arguments(tmp_path):
    with pytest.raises(TypeError, match=r"config must be a SimulationConfig \(got dict\)"):
        run_sample({}, 1, tmp_path)
    with pytest.raises(ValueError, match=r"seed must be a non-negative integer \(got -1\)"):
        run_sample(SimulationConfig(**TINY), -1, tmp_path)


def test_two_mpi_ranks_give_the_same_sample(tmp_path):
    config = SimulationConfig(**{**TINY, "n_steps": 100, "relax_steps": 100})
    one = run_sample(config, 2, tmp_path / "one")
    two = run_sample(config.replace(n_mpi=2), 2, tmp_path / "two")
    assert len(two.contacts) == len(one.contacts) == 3 * 256  # each pair once across ranks
    scale = np.abs(one.stress).max()
    np.testing.assert_allclose(two.stress, one.stress, atol=1e-6 * scale)
    np.testing.assert_allclose(two.positions, one.positions, atol=1e-9)


def test_simulation_error_survives_pickling():
    import pickle

    err = SimulationError("Lost atoms: original 4 current 3", seed=12, log_path="/x/log.lammps", kind="lost atoms")
    assert str(err) == "lost atoms: Lost atoms: original 4 current 3 (sample seed 12; log: /x/log.lammps)"
    back = pickle.loads(pickle.dumps(err))
    assert (back.seed, str(back.log_path), back.kind, str(back)) == (12, "/x/log.lammps", "lost atoms", str(err))
