"""Samples without stress are left out of the ensemble; tensile contacts are counted (stresscorr.screening)."""

import numpy as np
import pytest

from stresscorr import Sample
from stresscorr.analysis import AnalysisResult, analyze_samples
from stresscorr.config import parse_config
from stresscorr.errors import InputError
from stresscorr.io import load_frames, save_sample
from stresscorr.io.generic import write_generic
from stresscorr.io.lammps_dump import LammpsDumpReader
from stresscorr.sample import Contacts
from stresscorr.screening import (
    DataWarning,
    Screening,
    describe_samples,
    drop_contacts,
    normal_forces,
    sample_label,
    screen_tensile,
    zero_stress_reason,
)
from stresscorr.stress import contacts_from_forces, stress_from_contacts
from stresscorr.theory import ElasticTensor

from synthetic import airy_samples, pegs_lattice

ANALYSIS = parse_config({"analysis": {"n_modes": 16, "q_cuts": [1.0], "q_band": [0.0, 1.6], "gr_rmax": 2.5}}).analysis


# ------------------------------------------------------------------ normal forces from the contacts
def test_normal_forces_recover_fn_of_pairs_and_walls():
    rng = np.random.default_rng(1)
    x = rng.uniform(0, 10, size=(6, 2))
    r = np.full(6, 0.5)
    i, j = np.array([0, 1, 2, 3, 4]), np.array([1, 2, 3, -1, -1])
    fn, ft = np.array([1.0, -2.0, 0.5, -0.25, 3.0]), rng.normal(size=5)
    walls = np.array([[0, 0], [0, 0], [0, 0], [1.0, 0.0], [0.0, -1.0]])
    for point in ("ratio", "radius"):
        c = contacts_from_forces(i, j, fn, ft, x, r, contact_point=point, wall_normals=walls)
        np.testing.assert_allclose(normal_forces(c), fn, rtol=1e-12)


def test_normal_forces_of_each_reader_have_the_sign_of_the_file(tmp_path):
    p, a = pegs_lattice(tmp_path, frames=(1,), n=4, tensile={1: 3})
    (s,) = load_frames([p, a], format="pegs")
    fn = normal_forces(s.contacts)
    assert (fn < 0).sum() == 3 and np.all(fn[:3] < 0)
    # generic: a write/read round trip keeps the signs
    write_generic([s], tmp_path / "g.csv", tmp_path / "c.csv")
    (g,) = load_frames([tmp_path / "g.csv", tmp_path / "c.csv"], format="generic")
    np.testing.assert_allclose(normal_forces(g.contacts), fn, rtol=1e-10)


def test_normal_forces_of_a_lammps_pair_dump(tmp_path):
    atoms = ("ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS ff ff pp\n0 4\n0 2\n-0.5 0.5\n"
             "ITEM: ATOMS id x y radius\n1 1 1 0.5\n2 2 1 0.5\n")
    # fx fy: the force on atom 1 by atom 2; -1 along x pushes 1 away from 2 (repulsive), +1 pulls (tensile)
    local = "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ENTRIES\n1\nITEM: BOX BOUNDS ff ff pp\n0 4\n0 2\n-0.5 0.5\nITEM: ENTRIES a b fx fy\n1 2 {fx} 0\n"
    for fx, sign in ((-1, 1), (1, -1)):
        (tmp_path / "d.atoms").write_text(atoms)
        (tmp_path / "d.local").write_text(local.format(fx=fx))
        s = LammpsDumpReader(tmp_path / "d.atoms", tmp_path / "d.local")[0]
        assert np.sign(normal_forces(s.contacts)[0]) == sign


# ------------------------------------------------------------------ labels
def _sample(metadata, stress=1.0):
    return Sample([[0.5, 0.5], [1.5, 0.5]], np.full((2, 3), stress), (2.0, 1.0), metadata=metadata)


@pytest.mark.parametrize(
    "metadata, label",
    [
        ({"format": "pegs", "frame": 10, "files": ["/d/particle_positions.txt", "/d/Adjacency_list.txt"]},
         "frame 10 of particle_positions.txt + Adjacency_list.txt"),
        ({"format": "lammps-dump", "frame": 2000, "timestep": 2000, "files": ["/d/dump.atoms"]}, "timestep 2000 of dump.atoms"),
        ({"sample_file": "/run/samples/sample_0003.npz", "index": 3, "seed": 9}, "sample_0003.npz"),
        ({"index": 3, "seed": 123}, "sample 3 (seed 123)"),
        ({}, "sample 4"),
    ],
)
def test_labels_name_the_frame_as_it_is_known(metadata, label):
    assert sample_label(_sample(metadata), 4) == label


def test_labels_are_grouped_into_ranges_by_file():
    frames = [1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13, 14, 15, 16, 17, 19, 20]
    parts = [("frame", f, "p.txt + a.txt", "") for f in frames]
    assert describe_samples(parts) == "frames 1-9, 11-17, 19, 20 of p.txt + a.txt"
    assert describe_samples(parts[:1], [12]) == "frame 1 (12) of p.txt + a.txt"
    mixed = parts[:2] + [("timestep", 500, "dump.atoms", ""), ("file", None, "sample_0001.npz", "")]
    assert describe_samples(mixed) == "frames 1, 2 of p.txt + a.txt; timestep 500 of dump.atoms; sample_0001.npz"


# ------------------------------------------------------------------ samples without stress
def test_zero_stress_reasons():
    assert zero_stress_reason(_sample({})) is None
    assert zero_stress_reason(_sample({}, 0.0)) == "all-zero stress"
    empty = Contacts(np.zeros(0, int), np.zeros(0, int), np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2)))
    assert zero_stress_reason(_sample({}, 0.0).replace(contacts=empty)) == "no contacts (all-zero stress)"


@pytest.fixture(scope="module")
def airy():
    return airy_samples(ElasticTensor.isotropic(2.0, 1.0), L=24, n=3)


def _zero(sample, **metadata):
    return sample.replace(stress=np.zeros_like(sample.stress), metadata=metadata)


def test_zero_stress_samples_are_left_out_with_a_warning(airy):
    """Bit-identical to the ensemble without them: a zero sample is not averaged in as zero stress."""
    reference = analyze_samples(airy, ANALYSIS, progress=False)
    mixed = [_zero(airy[0], index=7, seed=70), airy[0], airy[1], _zero(airy[1], index=8, seed=80), airy[2]]
    with pytest.warns(DataWarning, match=r"^2 of 5 samples have all-zero stress and are left out of the averages: "
                                         r"samples 7 \(seed 70\), 8 \(seed 80\)$"):
        res = analyze_samples(mixed, ANALYSIS, progress=False)
    assert res.n_samples == 3
    np.testing.assert_array_equal(res.mean, reference.mean)
    np.testing.assert_array_equal(res.stderr, reference.stderr)
    assert res.screening["n_excluded"] == 2
    assert res.screening["excluded_samples"] == [{"label": "sample 7 (seed 70)", "reason": "all-zero stress"},
                                                 {"label": "sample 8 (seed 80)", "reason": "all-zero stress"}]
    back = AnalysisResult.from_tree(res.to_tree())
    assert back.screening == res.screening


def test_the_log_gets_the_warning_instead_of_warnings(airy):
    messages = []
    analyze_samples([_zero(airy[0]), airy[1]], ANALYSIS, progress=False, log=messages.append)
    assert messages == ["stresscorr: warning: 1 of 2 samples has all-zero stress and is left out of the averages: sample 0"]


def test_no_sample_left_is_refused(airy):
    with pytest.raises(InputError, match=r"^no sample left to analyse: 2 of 2 samples have all-zero stress: samples 0, 1$"):
        analyze_samples([_zero(airy[0]), _zero(airy[1])], ANALYSIS, progress=False)
    with pytest.raises(ValueError, match="^no samples to analyse$"):
        analyze_samples([], ANALYSIS, progress=False)


def test_npz_files_without_stress_are_named_by_file(tmp_path, airy):
    paths = [save_sample(s, tmp_path / f"sample_{k:04d}.npz") for k, s in enumerate([airy[0], _zero(airy[1]), airy[2]])]
    with pytest.warns(DataWarning, match=r"1 of 3 files has all-zero stress .*: sample_0001.npz$"):
        res = analyze_samples(load_frames(paths, format="npz"), ANALYSIS, progress=False)
    assert res.n_samples == 2 and res.screening["excluded_samples"][0]["label"] == "sample_0001.npz"


def test_frames_without_contacts_are_left_out(tmp_path):
    p, a = pegs_lattice(tmp_path, frames=(1, 2, 3, 4, 5), n=6, empty=(2, 3, 5))
    with pytest.warns(DataWarning, match=r"^3 of 5 frames have no contacts \(all-zero stress\) and are left out of the "
                                         r"averages: frames 2, 3, 5 of particle_positions.txt \+ Adjacency_list.txt$"):
        res = analyze_samples(load_frames([p, a], format="pegs"), ANALYSIS, progress=False)
    assert res.n_samples == 2
    assert [e["label"] for e in res.screening["excluded_samples"]] == [
        f"frame {f} of particle_positions.txt + Adjacency_list.txt" for f in (2, 3, 5)]


# ------------------------------------------------------------------ tensile contacts
@pytest.fixture
def tensile_frames(tmp_path):
    p, a = pegs_lattice(tmp_path, frames=(1, 2, 3), n=5, tensile={1: 4, 3: 1})
    return load_frames([p, a], format="pegs")


def test_tensile_contacts_are_counted_and_kept(tensile_frames):
    record = Screening()
    with pytest.warns(DataWarning, match=r"^5 tensile contact\(s\) \(fn < 0\) in 2 of 3 frames: frames 1 \(4\), 3 \(1\) of "
                                         r"particle_positions.txt \+ Adjacency_list.txt; kept \(\[data\] tensile = 'keep'"):
        kept = screen_tensile(tensile_frames, "keep", record=record)
    assert all(k is s for k, s in zip(kept, tensile_frames))
    assert record.to_dict()["tensile_contacts"] == {"frame 1 of particle_positions.txt + Adjacency_list.txt": 4,
                                                    "frame 3 of particle_positions.txt + Adjacency_list.txt": 1}
    assert record.to_dict()["n_tensile_contacts"] == 5 and record.tensile == "keep"


def test_dropped_tensile_contacts_leave_the_stress_of_the_others(tensile_frames, tmp_path):
    with pytest.warns(DataWarning, match="dropped"):
        dropped = screen_tensile(tensile_frames, "drop")
    for before, after in zip(tensile_frames, dropped):
        keep = normal_forces(before.contacts) >= 0
        assert len(after.contacts) == keep.sum() and np.all(normal_forces(after.contacts) >= 0)
        expected = stress_from_contacts(before.n_particles, after.contacts, before.areas)
        np.testing.assert_array_equal(after.stress, expected)
    assert dropped[1] is tensile_frames[1]  # no tensile contact: the same sample
    assert dropped[0].metadata["n_tensile_dropped"] == 4 and dropped[0].metadata["n_contacts"] == 36


def test_dropping_from_a_file_stress_subtracts_their_share(tensile_frames):
    s = tensile_frames[0]
    offset = s.replace(stress=s.stress + np.array([1.0, 2.0, 3.0]))  # not the contacts' stress
    mask = normal_forces(s.contacts) < 0
    after = drop_contacts(offset, mask)
    np.testing.assert_allclose(after.stress - np.array([1.0, 2.0, 3.0]), drop_contacts(s, mask).stress, atol=1e-12)


def test_tensile_error_refuses_the_data_naming_the_frames(tensile_frames):
    with pytest.raises(InputError, match=r"^5 tensile contact\(s\) \(fn < 0\) in 2 of 3 frames: frames 1 \(4\), 3 \(1\) of "
                                         r"particle_positions.txt \+ Adjacency_list.txt; runs.toml: \[data\] tensile = 'error' "
                                         r"refuses them \(set it to 'keep' or 'drop'\)$"):
        screen_tensile(tensile_frames, "error", where="runs.toml: [data] tensile")


def test_no_tensile_contact_no_warning(tmp_path):
    p, a = pegs_lattice(tmp_path, frames=(1, 2), n=4)
    frames = load_frames([p, a], format="pegs")
    record = Screening()
    for policy in ("keep", "drop", "error"):
        out = screen_tensile(frames, policy, record=record)  # filterwarnings = error: no warning
        assert all(o is f for o, f in zip(out, frames))
    assert record.tensile_contacts == {}
    with pytest.raises(ValueError, match=r"^tensile must be one of 'keep', 'drop', 'error', got 'yes'$"):
        screen_tensile(frames, "yes")
