"""The force-network-ensemble null (:mod:`stresscorr.fne`): the draws keep the network, the data's
force distribution and force balance; the pipeline fits them like the data."""

import json

import numpy as np
import pytest

from stresscorr import Sample
from stresscorr.analysis import analyze_samples
from stresscorr.balance import interior_particles
from stresscorr.cli import main
from stresscorr.comparison import compare_with_theory, fne_null
from stresscorr.config import parse_config
from stresscorr.fne import fne_contacts, fne_forces, fne_stresses, with_fne
from stresscorr.io.pegs import PegsReader
from stresscorr.sample import Contacts
from stresscorr.stress import net_forces, stress_from_contacts
from synthetic import pegs_lattice

SMALL = "[analysis]\nn_modes = 16\nq_band = [0.0, 1.6]\nq_cuts = [1.0]\ngr_rmax = 2.5\nfne_draws = 4\n[theory]\nselection = false\n"


def _network(dim, seed=0, n=60):
    from scipy.spatial import Delaunay

    rng = np.random.default_rng(seed)
    x = rng.uniform(0, 1, size=(n, dim))
    edges = {tuple(sorted((s[a], s[b]))) for s in Delaunay(x).simplices for a in range(dim + 1) for b in range(a + 1, dim + 1)}
    i, j = np.array(sorted(edges)).T
    half = 0.5 * (x[j] - x[i])
    return Contacts(i, j, rng.normal(size=(len(i), dim)), half, -half), x


@pytest.mark.parametrize("dim", [2, 3])
def test_draw_is_the_data_forces_permuted_in_their_contact_frames(dim):
    contacts, _ = _network(dim)
    f = contacts.force
    normal = contacts.branch_i / np.linalg.norm(contacts.branch_i, axis=1, keepdims=True)
    new = fne_forces(contacts, np.random.default_rng(1))
    along_old, along_new = np.sum(f * normal, axis=1), np.sum(new * normal, axis=1)
    perp_old = np.sqrt(np.sum(f**2, axis=1) - along_old**2)
    perp_new = np.sqrt(np.sum(new**2, axis=1) - along_new**2)
    # the multiset of (normal component, tangential magnitude) pairs is the data's
    old_pairs = sorted(zip(np.round(along_old, 12), np.round(perp_old, 12)))
    new_pairs = sorted(zip(np.round(along_new, 12), np.round(perp_new, 12)))
    assert old_pairs == new_pairs
    assert not np.allclose(new, f)  # and it is not the data's assignment
    # reproducible with the seed
    np.testing.assert_array_equal(new, fne_forces(contacts, np.random.default_rng(1)))


def test_draws_are_balanced_on_the_interior_and_stress_uses_the_areas(tmp_path):
    p, a = pegs_lattice(tmp_path, frames=(1,), n=8)
    frame = next(iter(PegsReader(p, a, px_to_m=0.01)))
    interior, _ = interior_particles(frame)
    rng = np.random.default_rng(3)
    balanced = fne_contacts(frame, rng)
    scale = np.sqrt(np.mean(frame.contacts.force**2))
    assert np.abs(net_forces(frame.n_particles, balanced)[interior]).max() < 1e-10 * scale
    np.testing.assert_array_equal(balanced.i, frame.contacts.i)
    stress = fne_stresses(frame, 2, np.random.default_rng(3))
    np.testing.assert_allclose(stress[:, 0], stress_from_contacts(frame.n_particles, balanced, frame.areas), rtol=1e-12)
    assert not np.allclose(stress[:, 0], stress[:, 1])
    # frames without contacts have no draws; draws = 0 leaves frames as they are
    bare = Sample(frame.positions, frame.stress, frame.cell)
    assert fne_stresses(bare, 2, rng) is None
    assert "fne_stress" not in next(with_fne([frame], 0)).metadata
    assert next(with_fne([frame], 3)).metadata["fne_stress"].shape == (64, 3, 3)


def test_fit_of_a_draw_equal_to_the_data_is_the_data_fit(tmp_path):
    # with_band_samples + fne_null fit an ensemble like compare_with_theory: the data's own band
    # values as the one "draw" give the data's R^2 (to the fit's tolerance: the maps rebuilt from the
    # band values agree to 1e-15, which moves the fitted amplitude by ~1e-6, the optimiser's tolerance)
    p, a = pegs_lattice(tmp_path, frames=(1, 2, 3), n=10)
    analysis = parse_config({"analysis": {"n_modes": 16, "q_band": [0.0, 1.6], "q_cuts": [1.0], "gr_rmax": 2.5}}).analysis
    res = analyze_samples(list(PegsReader(p, a, px_to_m=0.01)), analysis)
    res.null.update(fne_band_samples=res.band_samples[None], fne_seed=0)
    cmp = compare_with_theory(res, {"model": "isotropic", "selection": False})
    again = fne_null(res, cmp.model)
    assert set(again.r2[0]) == set(cmp.r2)
    for name, value in cmp.r2.items():
        assert again.r2[0][name] == pytest.approx(value, rel=1e-4, abs=1e-6)


def test_pipeline_reports_the_fne_null_and_the_excess(tmp_path, capsys):
    p, a = pegs_lattice(tmp_path, frames=(1, 2, 3), n=10)
    cfg = tmp_path / "a.toml"
    cfg.write_text(SMALL)
    out = tmp_path / "out"
    assert main(["analyze", str(p), str(a), "--format", "pegs", "--config", str(cfg), "--out", str(out)]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["theory_null_fne"]["draws"] == 4 and s["theory_null_fne"]["seed"] == 20261224
    assert set(s["theory_r2_null_fne"]) == set(s["theory_r2"])
    assert s["theory_r2_null_fne_mean"] == pytest.approx(np.mean(list(s["theory_r2_null_fne"].values())))
    excess = s["theory_r2_excess_over_fne"]
    assert excess["value"] == pytest.approx(s["theory_r2_mean"] - s["theory_r2_null_fne_mean"])
    assert excess["stderr"] >= s["theory_r2_null_fne_spread"] > 0
    assert all("E_over_T_fne" in sh for sh in s["eb"]["shells"])
    # analysed again from results.h5 (stresscorr report): the same numbers
    assert main(["report", str(out)]) == 0
    again = json.loads((out / "summary.json").read_text())
    assert again["theory_r2_null_fne"] == s["theory_r2_null_fne"]
    # no draws: the keys are there, empty
    cfg.write_text(SMALL.replace("fne_draws = 4", "fne_draws = 0"))
    assert main(["analyze", str(p), str(a), "--format", "pegs", "--config", str(cfg), "--out", str(tmp_path / "o2")]) == 0
    s0 = json.loads((tmp_path / "o2" / "summary.json").read_text())
    assert s0["theory_r2_null_fne"] is None and s0["theory_r2_excess_over_fne"] is None
