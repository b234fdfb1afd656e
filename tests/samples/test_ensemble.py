"""Ensembles: seeds, atomic resumable output, failures, slices, the Dask executor."""

import json

import numpy as np
import pytest

from stresscorr.io.npz import load_sample
from stresscorr.samples.config import SimulationConfig
from stresscorr.samples.ensemble import derive_seeds, load_ensemble, parse_selection, run_ensemble, sample_path

TINY = SimulationConfig(n_x=8, n_y=8, n_steps=100, relax_steps=100, thermo_every=50)


def test_derived_seeds_are_stable_and_independent_of_the_count():
    s5, s3 = derive_seeds(42, 5), derive_seeds(42, 3)
    assert s5[:3] == s3 and len(set(s5)) == 5
    child = np.random.SeedSequence(42, spawn_key=(4,)).generate_state(1, dtype=np.uint32)[0]
    assert s5[4] == int(child)
    with pytest.raises(ValueError, match=r"n_samples must be an integer >= 1 \(got 0\)"):
        derive_seeds(1, 0)


def test_parse_selection():
    assert parse_selection("5-9", 20) == [5, 6, 7, 8, 9]
    assert parse_selection("0-2, 7,1", 8) == [0, 1, 2, 7]
    assert parse_selection(None, 3) == [0, 1, 2]
    assert parse_selection([2, 0], 3) == [0, 2]
    with pytest.raises(ValueError, match=r"bad sample selection '5:9': use e.g. '5-9'"):
        parse_selection("5:9", 20)
    with pytest.raises(ValueError, match=r"indices outside 0..9: \[10, 11\]"):
        parse_selection("8-11", 10)
    with pytest.raises(ValueError, match=r"range '4-2' is empty"):
        parse_selection("4-2", 10)


@pytest.mark.lammps
def test_rerun_skips_finished_samples_and_redoes_corrupt_ones(tmp_path):
    messages = []
    r = run_ensemble(TINY, 3, tmp_path, base_seed=7, workers=2, progress=False, log=messages.append)
    assert r.ok and r.completed == [0, 1, 2] and not r.skipped
    seeds = derive_seeds(7, 3)
    samples = r.samples()
    assert [s.metadata["seed"] for s in samples] == seeds
    assert [s.metadata["index"] for s in samples] == [0, 1, 2]
    assert (tmp_path / "samples" / "sample_0001" / "in.lammps").exists()
    assert not (tmp_path / "samples" / "sample_0001" / "final.dump").exists()
    manifest = json.loads((tmp_path / "ensemble.json").read_text())
    assert manifest["seeds"] == seeds and manifest["config"] == TINY.to_dict()

    first = sample_path(tmp_path, 1).stat().st_mtime_ns
    path2 = sample_path(tmp_path, 2)
    path2.write_bytes(path2.read_bytes()[:100])  # a killed writer cannot do this, a disk can
    messages.clear()
    r = run_ensemble(TINY, 3, tmp_path, base_seed=7, progress=False, log=messages.append)
    assert r.skipped == [0, 1] and r.completed == [2]
    assert messages[0] == "skipping 2 finished sample(s): 0-1"
    assert sample_path(tmp_path, 1).stat().st_mtime_ns == first
    np.testing.assert_array_equal(load_sample(path2).stress, samples[2].stress)
    assert len(load_ensemble(tmp_path)) == 3

    with pytest.raises(ValueError, match=r"another config \(differs in: temperature\)"):
        run_ensemble(TINY.replace(temperature=0.002), 3, tmp_path, base_seed=7, log=messages.append)


@pytest.mark.lammps
def test_slices_run_only_their_samples(tmp_path):
    r = run_ensemble(TINY, 6, tmp_path, select="4-5", progress=False, log=lambda m: None)
    assert r.completed == [4, 5] and len(r.paths) == 2
    assert not sample_path(tmp_path, 0).exists()
    r = run_ensemble(TINY, 6, tmp_path, select="3-4", progress=False, log=lambda m: None)
    assert r.completed == [3] and r.skipped == [4]
    assert load_sample(sample_path(tmp_path, 4)).metadata["seed"] == derive_seeds(0, 6)[4]


@pytest.mark.lammps
def test_failed_samples_are_reported_and_the_ensemble_goes_on(tmp_path):
    bad = TINY.replace(timestep=0.05)
    messages = []
    r = run_ensemble(bad, [11, 12], tmp_path, progress=False, log=messages.append)
    assert not r.ok and r.completed == [] and [f.seed for f in r.failed] == [11, 12]
    for f in r.failed:
        assert f.kind in ("unstable", "lost atoms")
        assert f.log_path.endswith("log.lammps")
        record = json.loads((tmp_path / "samples" / f"sample_{f.index:04d}.failed.json").read_text())
        assert record["seed"] == f.seed
    assert "failed sample 1 (seed 12)" in messages[-1]


@pytest.mark.lammps
def test_dask_executor_on_a_local_cluster(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=False,
                                  dashboard_address=None) as cluster:
        r = run_ensemble(TINY, 2, tmp_path / "d", executor="dask", progress=False,
                         scheduler_address=cluster.scheduler_address, log=lambda m: None)
    assert r.ok and r.completed == [0, 1]
    local = run_ensemble(TINY, 2, tmp_path / "l", progress=False, log=lambda m: None)
    for a, b in zip(r.samples(), local.samples()):
        np.testing.assert_array_equal(a.stress, b.stress)  # same (config, seed), same sample


def test_argument_errors(tmp_path):
    with pytest.raises(ValueError, match=r"executor must be one of \['local', 'dask'\] \(got 'mpi'\)"):
        run_ensemble(TINY, 1, tmp_path, executor="mpi")
    with pytest.raises(ValueError, match=r"executor 'dask' needs scheduler_address"):
        run_ensemble(TINY, 1, tmp_path, executor="dask")
    with pytest.raises(ValueError, match=r"workers must be an integer >= 1 \(got 0\)"):
        run_ensemble(TINY, 1, tmp_path, workers=0)
    with pytest.raises(TypeError, match=r"config must be a SimulationConfig \(got dict\)"):
        run_ensemble({}, 1, tmp_path)


def test_an_unexpected_error_is_a_failed_sample_not_a_crash(tmp_path, monkeypatch):
    import stresscorr.samples.driver as driver

    def broken(*args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(driver, "prepare_sample", broken)
    r = run_ensemble(TINY, 2, tmp_path, progress=False, log=lambda m: None)
    assert [f.kind for f in r.failed] == ["error", "error"]
    assert r.failed[0].message == "RuntimeError: disk full"


def test_manifest_without_a_newer_key_is_still_the_same_ensemble(tmp_path):
    """A key added to SimulationConfig later (at its default) must not orphan old ensembles."""
    import json

    from stresscorr.samples.ensemble import _write_manifest

    _write_manifest(tmp_path, TINY, [1, 2], None)
    path = tmp_path / "ensemble.json"
    manifest = json.loads(path.read_text())
    del manifest["config"]["relax_gamma"]  # as if written before the key existed
    path.write_text(json.dumps(manifest))
    _write_manifest(tmp_path, TINY, [1, 2], None)  # no error
    with pytest.raises(ValueError, match=r"another config \(differs in: n_steps\)"):
        _write_manifest(tmp_path, TINY.replace(n_steps=101), [1, 2], None)
