"""The force-balance projection (stresscorr.balance), [data] balance and the balanced contacts' export."""

import json
import time
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial import Delaunay

from stresscorr import Sample
from stresscorr.balance import (
    BalanceResult,
    balance_contacts,
    balance_frames,
    balance_sample,
    constraint_matrix,
    interior_particles,
)
from stresscorr.cli import main
from stresscorr.config import ConfigError, parse_config
from stresscorr.io.pegs import PegsReader, write_adjacency
from stresscorr.pipeline import load_data_frames, read_data_frames
from stresscorr.sample import Contacts
from stresscorr.screening import Screening
from stresscorr.stress import net_forces, stress_from_contacts

from synthetic import pegs_lattice

DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "rigidlibrary-annulus10"
SMALL = "[analysis]\nn_modes = 16\nq_band = [0.0, 1.6]\nq_cuts = [1.0]\ngr_rmax = 2.5\n"


# ------------------------------------------------------------------ networks
def delaunay_network(n=200, dim=2, seed=0):
    """Random discs in the unit square (cube), joined by their Delaunay edges; branch vectors to the
    mid-points; random forces. Returns (contacts, interior): interior = not on the convex hull."""
    rng = np.random.default_rng(seed)
    x = rng.uniform(0, 1, size=(n, dim))
    tri = Delaunay(x)
    edges = set()
    for simplex in tri.simplices:
        for a in range(dim + 1):
            for b in range(a + 1, dim + 1):
                edges.add((min(simplex[a], simplex[b]), max(simplex[a], simplex[b])))
    i, j = np.array(sorted(edges)).T
    half = 0.5 * (x[j] - x[i])
    contacts = Contacts(i, j, rng.normal(size=(len(i), dim)), half, -half)
    interior = np.ones(n, dtype=bool)
    interior[np.unique(tri.convex_hull)] = False
    return contacts, interior


def with_forces(contacts, force):
    return Contacts(contacts.i, contacts.j, force, contacts.branch_i, contacts.branch_j)


def net_torques(n, contacts):
    """Net torque on every particle, by a loop (independent of constraint_matrix)."""
    out = np.zeros(n)
    for c in range(len(contacts)):
        f, bi, bj = contacts.force[c], contacts.branch_i[c], contacts.branch_j[c]
        out[contacts.i[c]] += bi[0] * f[1] - bi[1] * f[0]
        if contacts.j[c] >= 0:
            out[contacts.j[c]] += -(bj[0] * f[1] - bj[1] * f[0])
    return out


def dense_constraints(contacts, n, interior, torque=False):
    """The constraint matrix built entry by entry, for the comparison with constraint_matrix."""
    d, m = contacts.dim, len(contacts)
    rows = []
    length = np.sqrt(np.mean(np.concatenate([np.sum(contacts.branch_i**2, 1),
                                             np.sum(contacts.branch_j[contacts.j >= 0] ** 2, 1)])))
    for p in np.flatnonzero(interior):
        for a in range(d):
            row = np.zeros(d * m)
            for c in range(m):
                if contacts.i[c] == p:
                    row[c * d + a] += 1
                if contacts.j[c] == p:
                    row[c * d + a] -= 1
            rows.append(row)
    if torque:
        for p in np.flatnonzero(interior):
            row = np.zeros(d * m)
            for c in range(m):
                for who, b, sign in ((contacts.i[c], contacts.branch_i[c], 1), (contacts.j[c], contacts.branch_j[c], -1)):
                    if who == p:
                        row[c * d] += -sign * b[1] / length
                        row[c * d + 1] += sign * b[0] / length
            rows.append(row)
    return np.array(rows)


# ------------------------------------------------------------------ the projection
def test_constraint_matrix_is_the_incidence_with_branches():
    contacts, interior = delaunay_network(25, seed=3)
    for torque in (False, True):
        A = constraint_matrix(contacts, 25, interior, torque=torque).toarray()
        np.testing.assert_allclose(A, dense_constraints(contacts, 25, interior, torque), rtol=0, atol=1e-15)


def test_random_forces_on_a_delaunay_network_become_balanced():
    contacts, interior = delaunay_network(200)
    n = 200
    res = balance_contacts(contacts, n, interior)
    assert isinstance(res, BalanceResult) and res.method == "lsq" and res.iterations == 1 and res.converged
    scale = np.sqrt(np.mean(np.sum(contacts.force**2, axis=1)))
    net = net_forces(n, res.contacts)
    assert np.abs(net[interior]).max() < 1e-10 * scale
    assert res.residual_after < 1e-10 < 0.5 < res.residual_before
    assert np.abs(net[~interior]).max() > 0.1 * scale  # the hull particles are not constrained
    # the same network: indices, branches, order
    for name in ("i", "j", "branch_i", "branch_j"):
        np.testing.assert_array_equal(getattr(res.contacts, name), getattr(contacts, name))
    # what it changed, by hand
    change = np.sqrt(np.sum((res.contacts.force - contacts.force) ** 2, axis=1))
    assert res.rms_relative_change == pytest.approx(np.sqrt(np.mean(change**2)) / scale, rel=1e-12)
    assert res.max_relative_change == pytest.approx(change.max() / scale, rel=1e-12)
    assert res.n_interior == interior.sum() and res.n_contacts == len(contacts)
    untouched = ~interior[contacts.i] & ~interior[contacts.j]
    assert res.n_constrained == len(contacts) - untouched.sum()
    np.testing.assert_array_equal(res.contacts.force[untouched], contacts.force[untouched])
    record = res.to_dict()
    assert json.loads(json.dumps(record)) == record and "contacts" not in record


def test_an_exactly_balanced_network_is_unchanged():
    contacts, interior = delaunay_network(200, seed=1)
    for torque in (False, True):
        balanced = balance_contacts(contacts, 200, interior, torque=torque).contacts
        scale = np.abs(balanced.force).max()
        for method in ("lsq", "huber"):
            again = balance_contacts(balanced, 200, interior, method=method, torque=torque)
            assert np.abs(again.contacts.force - balanced.force).max() < 1e-12 * scale
            assert again.rms_relative_change < 1e-12 and again.n_turned_tensile == 0


def test_lsq_is_the_minimiser_of_the_kkt_system():
    """f minimises |f - f0|^2 subject to A f = 0: the dense KKT system [[I, A^T], [A, 0]] solved directly."""
    contacts, interior = delaunay_network(30, seed=2)
    for torque in (False, True):
        A = dense_constraints(contacts, 30, interior, torque)
        f0 = contacts.force.ravel()
        k, v = A.shape
        kkt = np.block([[np.eye(v), A.T], [A, np.zeros((k, k))]])
        solution = np.linalg.lstsq(kkt, np.concatenate([f0, np.zeros(k)]), rcond=None)[0][:v]
        res = balance_contacts(contacts, 30, interior, torque=torque)
        np.testing.assert_allclose(res.contacts.force.ravel(), solution, rtol=0, atol=1e-12 * np.abs(f0).max())
        # and no balanced perturbation does better
        rng = np.random.default_rng(5)
        null = np.linalg.svd(A)[2][np.linalg.matrix_rank(A):]
        for _ in range(5):
            other = res.contacts.force.ravel() + 1e-3 * rng.normal(size=len(null)) @ null
            assert np.sum((other - f0) ** 2) > np.sum((res.contacts.force.ravel() - f0) ** 2)


def test_singular_constraints_interior_everywhere_and_rattlers():
    """Every particle interior (the total force is zero whatever f: A A^T singular) and interior
    particles without contacts: still exact."""
    contacts, _ = delaunay_network(60, seed=4)
    n = 62  # two rattlers, 60 and 61
    res = balance_contacts(contacts, n, np.ones(n, bool))
    assert np.abs(net_forces(n, res.contacts)).max() < 1e-12 * np.abs(contacts.force).max()


def test_huber_keeps_an_outlier_from_spreading_onto_its_neighbours():
    """A balanced network with 5% noise and one interior contact corrupted to 10x: Huber leaves the
    neighbours' forces closer to the clean ones than least squares does."""
    network, interior = delaunay_network(200, seed=6)
    rng = np.random.default_rng(7)
    clean = balance_contacts(with_forces(network, np.abs(rng.normal(size=network.force.shape)) + 1.0), 200,
                             interior).contacts.force
    scale = np.sqrt(np.mean(np.sum(clean**2, axis=1)))
    measured = clean + 0.05 * scale * rng.normal(size=clean.shape)
    both_interior = np.flatnonzero(interior[network.i] & interior[network.j])
    bad = int(both_interior[len(both_interior) // 2])
    measured[bad] *= 10.0
    ends = {int(network.i[bad]), int(network.j[bad])}
    neighbours = np.array([c for c in range(len(network)) if c != bad
                           and ({int(network.i[c]), int(network.j[c])} & ends)])
    errors = {}
    for method in ("lsq", "huber"):
        res = balance_contacts(with_forces(network, measured), 200, interior, method=method)
        assert res.residual_after < 1e-10
        error = np.sqrt(np.sum((res.contacts.force - clean) ** 2, axis=1))
        errors[method] = (np.sqrt(np.mean(error[neighbours] ** 2)) / scale, error[bad] / scale, res)
    lsq, huber = errors["lsq"], errors["huber"]
    print(f"\nneighbours' rms error / rms force: lsq {lsq[0]:.3f}, huber {huber[0]:.3f}; "
          f"the outlier's own: lsq {lsq[1]:.2f}, huber {huber[1]:.2f} (huber: {huber[2].iterations} solves, "
          f"scale {huber[2].scale / scale:.3f} of the rms force)")
    assert huber[0] < 0.5 * lsq[0]  # the neighbours: at most half the error
    assert huber[1] < lsq[1]  # the outlier absorbs its own error
    assert huber[2].converged and huber[2].method == "huber" and huber[2].scale > 0


def test_huber_result_is_the_constrained_huber_minimiser():
    """Optimality of min sum_c rho(|f_c - f0_c|) s.t. A f = 0: the gradient rho'(r) (f - f0) / r is
    normal to the balanced forces (in the range of A^T), and balanced perturbations raise the loss."""
    contacts, interior = delaunay_network(40, seed=13)
    force = contacts.force.copy()
    force[7] *= 12.0
    contacts = with_forces(contacts, force)
    res = balance_contacts(contacts, 40, interior, method="huber", tol=1e-10, max_iter=200)
    assert res.converged
    threshold = 1.345 * res.scale
    delta = res.contacts.force - contacts.force
    r = np.sqrt(np.sum(delta**2, axis=1))
    assert (r > threshold).sum() >= 1  # some contacts in the linear part of the loss
    gradient = (np.minimum(1.0, threshold / np.maximum(r, 1e-300))[:, None] * delta).ravel()
    A = dense_constraints(contacts, 40, interior)
    null = np.linalg.svd(A)[2][np.linalg.matrix_rank(A):]
    assert np.abs(null @ gradient).max() < 1e-8 * np.abs(gradient).max()

    def loss(f):
        rr = np.sqrt(np.sum((f - contacts.force) ** 2, axis=1))
        return np.sum(np.where(rr <= threshold, 0.5 * rr**2, threshold * rr - 0.5 * threshold**2))

    rng = np.random.default_rng(14)
    for _ in range(5):
        other = res.contacts.force + 1e-3 * (rng.normal(size=len(null)) @ null).reshape(-1, 2)
        assert loss(other) > loss(res.contacts.force)


def test_huber_scale_given_and_its_limit():
    contacts, interior = delaunay_network(80, seed=8)
    lsq = balance_contacts(contacts, 80, interior)
    # a scale far above every change: every weight 1, the least-squares solution
    wide = balance_contacts(contacts, 80, interior, method="huber", scale=1e6)
    np.testing.assert_allclose(wide.contacts.force, lsq.contacts.force, rtol=0, atol=1e-12)
    assert wide.scale == 1e6 and wide.iterations == 2


def test_torque_balance_in_2d():
    contacts, interior = delaunay_network(200, seed=9)
    n = 200
    scale = np.sqrt(np.mean(np.sum(contacts.force**2, axis=1))) * np.sqrt(np.mean(np.sum(contacts.branch_i**2, 1)))
    forces_only = balance_contacts(contacts, n, interior)
    assert np.abs(net_torques(n, forces_only.contacts)[interior]).max() > 0.1 * scale
    res = balance_contacts(contacts, n, interior, torque=True)
    assert res.torque and res.to_dict()["torque"] is True
    assert np.abs(net_torques(n, res.contacts)[interior]).max() < 1e-10 * scale
    assert np.abs(net_forces(n, res.contacts)[interior]).max() < 1e-10 * np.abs(contacts.force).max()
    assert res.rms_relative_change > forces_only.rms_relative_change  # more constraints, a larger change
    huber = balance_contacts(contacts, n, interior, torque=True, method="huber")
    assert np.abs(net_torques(n, huber.contacts)[interior]).max() < 1e-10 * scale


def test_three_dimensional_forces():
    contacts, interior = delaunay_network(120, dim=3, seed=10)
    for method in ("lsq", "huber"):
        res = balance_contacts(contacts, 120, interior, method=method)
        assert res.contacts.dim == 3 and res.residual_after < 1e-10
        assert np.abs(net_forces(120, res.contacts)[interior]).max() < 1e-10 * np.abs(contacts.force).max()


def test_what_the_projection_changed_tensile_and_slip():
    """One interior disc with two contacts: the balanced pair is f0' = -f1' = (f0 - f1) / 2, and the
    counts read the contact normal (fn = -f . n, n from i to j)."""

    def pair(angle, force):
        x = np.array([[0.0, 0.0], [1.0, 0.0], [np.cos(angle), np.sin(angle)]])
        i, j = np.array([0, 0]), np.array([1, 2])
        return Contacts(i, j, np.asarray(force, float), 0.5 * (x[j] - x[i]), -0.5 * (x[j] - x[i]))

    interior = np.array([True, False, False])
    # opposite contacts, fn = 1 both; ft 0 and 0.4 -> 0.2 and 0.2: one slipping before (mu = 0.1), two after
    res = balance_contacts(pair(np.pi, [[-1.0, 0.0], [1.0, 0.4]]), 3, interior, mu=0.1)
    np.testing.assert_allclose(res.contacts.force, [[-1.0, -0.2], [1.0, 0.2]], atol=1e-15)
    assert (res.n_slipping_before, res.n_slipping_after, res.n_turned_tensile, res.mu) == (1, 2, 0, 0.1)
    # contacts 60 degrees apart cannot both push: a weak one (fn 0.1) turns tensile (fn -0.2)
    n1 = np.array([0.5, np.sqrt(3) / 2])
    res = balance_contacts(pair(np.pi / 3, [[-0.1, 0.0], -n1]), 3, interior)
    np.testing.assert_allclose(res.contacts.force[0], [0.2, np.sqrt(3) / 4], atol=1e-15)
    assert res.n_turned_tensile == 1 and res.n_slipping_after is None and res.mu is None
    # an already tensile contact made repulsive is not counted
    res = balance_contacts(pair(np.pi, [[1.0, 0.0], [3.0, 0.0]]), 3, interior)
    np.testing.assert_allclose(res.contacts.force, [[-1.0, 0.0], [1.0, 0.0]], atol=1e-15)
    assert res.n_turned_tensile == 0
    # the only contact of an interior disc cannot be balanced: zeroed, and a zero force has no sign
    lone = Contacts([0], [1], [[-0.3, 0.1]], [[0.5, 0.0]], [[-0.5, 0.0]])
    res = balance_contacts(lone, 2, np.array([True, False]), mu=0.1)
    np.testing.assert_allclose(res.contacts.force, 0.0, atol=1e-17)
    assert (res.n_zeroed, res.n_turned_tensile, res.n_slipping_before, res.n_slipping_after) == (1, 0, 1, 0)


def test_refusals():
    contacts, interior = delaunay_network(30, seed=11)
    with pytest.raises(ValueError, match=r"^method must be one of 'lsq', 'huber', got 'l2'$"):
        balance_contacts(contacts, 30, interior, method="l2")
    with pytest.raises(ValueError, match=r"^interior must be a boolean array of shape \(30,\), got int64 \(30,\)$"):
        balance_contacts(contacts, 30, interior.astype(np.int64))
    with pytest.raises(ValueError, match=r"^interior must be a boolean array of shape \(30,\), got bool \(29,\)$"):
        balance_contacts(contacts, 30, interior[:-1])
    with pytest.raises(ValueError, match="a contact refers to particle 29, but n_particles = 20"):
        balance_contacts(contacts, 20, interior[:20])
    with pytest.raises(TypeError, match="contacts must be a stresscorr.Contacts, got ndarray"):
        balance_contacts(contacts.force, 30, interior)
    with pytest.raises(ValueError, match=r"^scale must be a finite number > 0 or None, got -1.0$"):
        balance_contacts(contacts, 30, interior, method="huber", scale=-1)
    with pytest.raises(ValueError, match=r"^huber_k must be a finite number > 0, got 0.0$"):
        balance_contacts(contacts, 30, interior, method="huber", huber_k=0)
    with pytest.raises(ValueError, match=r"^max_iter must be an integer >= 1, got 0$"):
        balance_contacts(contacts, 30, interior, max_iter=0)
    with pytest.raises(ValueError, match=r"^mu must be a finite number >= 0 or None, got -0.5$"):
        balance_contacts(contacts, 30, interior, mu=-0.5)
    with pytest.raises(TypeError, match="torque must be True or False, got 'yes'"):
        balance_contacts(contacts, 30, interior, torque="yes")
    contacts3, interior3 = delaunay_network(40, dim=3, seed=12)
    with pytest.raises(ValueError, match=r"^torque balance is implemented for 2D contacts only \(a scalar torque per "
                       r"particle\); these contacts are 3D: use torque=False$"):
        balance_contacts(contacts3, 40, interior3, torque=True)
    with pytest.raises(ValueError, match="method must be one of 'lsq', 'huber', got 'none'"):
        balance_frames([], "none")


# ------------------------------------------------------------------ samples and the data path
def test_balance_sample_recomputes_the_stress_and_records_the_change(tmp_path):
    p, a = pegs_lattice(tmp_path, frames=(1,), n=8)
    frame = PegsReader(p, a)[0]
    balanced = balance_sample(frame, "lsq")
    np.testing.assert_array_equal(balanced.stress, stress_from_contacts(64, balanced.contacts, frame.areas))
    assert not np.allclose(balanced.stress, frame.stress)
    record = balanced.metadata["balance"]
    assert record["method"] == "lsq" and record["interior"] == "edge flag 0" and record["n_interior"] == 64
    assert record["residual_after"] < 1e-10 < record["residual_before"]
    np.testing.assert_array_equal(balanced.areas, frame.areas)
    # a stress that is not the contacts' (read from a file) gets the change of the contacts' stress
    other = frame.replace(stress=frame.stress + 1.0)
    np.testing.assert_allclose(balance_sample(other, "lsq").stress, balanced.stress + 1.0, rtol=1e-12)
    # no contacts: nothing to do
    bare = Sample(frame.positions, frame.stress, frame.cell)
    assert balance_sample(bare) is bare


def test_interior_particles_rules(tmp_path):
    p, a = pegs_lattice(tmp_path, frames=(1,), n=6)
    frame = PegsReader(p, a)[0]
    flags = np.array(frame.metadata["edge_flags"])
    flags[:6] = -1
    flagged = frame.replace(metadata=dict(frame.metadata, edge_flags=flags.tolist()))
    mask, rule = interior_particles(flagged)
    assert rule == "edge flag 0" and mask.sum() == 30 and not mask[:6].any()
    # no flags: the surface a mean radius from the walls of the domain (the lattice's outer ring out)
    unflagged = frame.replace(metadata={k: v for k, v in frame.metadata.items() if k != "edge_flags"})
    mask, rule = interior_particles(unflagged)
    assert rule == "surface one mean radius from the walls"
    grid = mask.reshape(6, 6)
    assert grid[1:-1, 1:-1].all() and not grid[0].any() and not grid[-1].any()
    periodic = Sample(frame.positions, frame.stress, (200.0, 200.0), contacts=frame.contacts)
    mask, rule = interior_particles(periodic)
    assert mask.all() and rule == "every particle (periodic)"


def config_of(p, a, **data):
    return parse_config({"run": {"source": "data"}, "data": {"format": "pegs", "paths": [str(p), str(a)], **data}},
                        source="runs.toml")


def test_data_balance_key_in_the_configuration(tmp_path):
    assert config_of("p", "a").data["balance"] == "none" and config_of("p", "a").data["balance_torque"] is False
    with pytest.raises(ConfigError, match=r"^runs.toml: \[data\] balance must be one of 'none', 'lsq', 'huber' "
                       r"\(got 'x'\)$"):
        config_of("p", "a", balance="x")
    with pytest.raises(ConfigError, match=r"^runs.toml: \[data\] balance_torque must be true or false \(got 1\)$"):
        config_of("p", "a", balance_torque=1)
    # the frames of [data]: balanced after the tensile screening, the record in the screening
    p, a = pegs_lattice(tmp_path, frames=(1, 2), n=8, tensile={1: 3})
    logged = []
    record = Screening()
    frames = load_data_frames(config_of(p, a, balance="huber", tensile="drop", exclude_walls=False),
                              log=logged.append, screening=record)
    assert record.tensile == "drop" and record.balance["method"] == "huber"
    assert [f["frame"] for f in record.balance["frames"]] == [1, 2]
    assert record.balance["frames"][0]["n_contacts"] == 2 * 7 * 8 - 3  # the tensile ones dropped first
    assert record.balance["totals"]["n_frames"] == 2 and record.balance["totals"]["residual_after_max"] < 1e-10
    assert all(np.abs(net_forces(64, f.contacts)).max() < 1e-10 for f in frames)
    assert logged[-1].startswith("stresscorr: runs.toml: [data] balance = 'huber': the contact forces of 2 frame(s) "
                                 "balanced on their interior particles; rms change ")
    summary = record.to_dict()
    assert summary["data_balance"] == record.balance
    assert Screening.from_dict(json.loads(json.dumps(summary))).balance == record.balance
    assert Screening().to_dict()["data_balance"] is None
    # the selections come after the balance: whole frames balanced, then the walls excluded
    whole = read_data_frames(config_of(p, a, balance="lsq"), log=logged.append)
    assert whole[0].n_particles == 64 and "balance" in whole[0].metadata


def test_balanced_contacts_exported_and_read_back(tmp_path):
    p, a = pegs_lattice(tmp_path, frames=(3, 7), n=8)
    frames = [balance_sample(f, "lsq") for f in PegsReader(p, a, px_to_m=0.01)]
    out = write_adjacency(tmp_path / "balanced.txt", frames)
    back = list(PegsReader(p, out, px_to_m=0.01))
    assert [f.metadata["frame"] for f in back] == [3, 7]
    for mine, read in zip(frames, back):
        np.testing.assert_array_equal(read.contacts.i, mine.contacts.i)
        np.testing.assert_allclose(read.contacts.force, mine.contacts.force, rtol=0, atol=1e-14)
        np.testing.assert_allclose(read.stress, mine.stress, rtol=1e-12, atol=1e-12 * np.abs(mine.stress).max())
    first = out.read_text().splitlines()
    assert first[0].startswith("# Adjacency_list written by stresscorr: frame, id1, id2, ft, fn")
    assert first[1].split(",")[:3] == ["3", "1", "9"]  # the file's frame label and ids
    with pytest.raises(ValueError, match="frame 3 is a selection of the particles read"):
        write_adjacency(tmp_path / "x.txt", frames[0].select(np.arange(64) > 3, reason="cut"))
    with pytest.raises(ValueError, match=r"frame 0 \(position 0\) is not a frame read by the PeGS reader"):
        write_adjacency(tmp_path / "x.txt", Sample(frames[0].positions, frames[0].stress, frames[0].cell))
    c = frames[0].contacts
    walled = frames[0].replace(contacts=Contacts(np.r_[c.i, 0], np.r_[c.j, -1], np.r_[c.force, [[1.0, 0.0]]],
                                                 np.r_[c.branch_i, [[-0.1, 0.0]]], np.r_[c.branch_j, [[0.0, 0.0]]]))
    with pytest.raises(ValueError, match="frame 3 has 1 wall contact"):
        write_adjacency(tmp_path / "x.txt", walled)
    text = write_adjacency(tmp_path / "w.txt", walled, wall_id=0).read_text().splitlines()
    assert text[-1].split(",")[:3] == ["3", "1", "0"] and float(text[-1].split(",")[4]) == pytest.approx(1.0)
    assert not (tmp_path / "x.txt").exists()


def test_cli_analyze_balance_and_export(tmp_path, capsys):
    p, a = pegs_lattice(tmp_path, frames=(1, 2, 3), n=10)
    cfg = tmp_path / "a.toml"
    cfg.write_text(SMALL)
    out, exported = tmp_path / "out", tmp_path / "balanced.txt"
    argv = ["analyze", str(p), str(a), "--format", "pegs", "--config", str(cfg), "--out", str(out)]
    assert main(argv + ["--balance", "lsq", "--export-balanced", str(exported)]) == 0
    captured = capsys.readouterr()
    assert "[data] balance = 'lsq': the contact forces of 3 frame(s) balanced" in captured.err
    assert f"wrote the balanced contact forces to {exported}" in captured.out
    summary = json.loads((out / "summary.json").read_text())
    assert summary["data_balance"]["method"] == "lsq" and summary["data_balance"]["totals"]["n_frames"] == 3
    assert [f["frame"] for f in summary["data_balance"]["frames"]] == [1, 2, 3]
    assert summary["config"]["data"]["balance"] == "lsq"
    for frame in PegsReader(p, exported):
        assert np.abs(net_forces(100, frame.contacts)).max() < 1e-10
    # refused before any work: nothing to export, or not PeGS data
    assert main(argv[:-1] + [str(tmp_path / "o2"), "--export-balanced", str(tmp_path / "e.txt")]) == 2
    assert capsys.readouterr().err == ("stresscorr: error: --export-balanced needs a balance: --balance lsq or huber "
                                       "(or [data] balance in --config)\n")
    assert not (tmp_path / "o2").exists()
    plain = json.loads(json.dumps(summary))
    assert main(argv[:-1] + [str(tmp_path / "o3")]) == 0
    assert json.loads((tmp_path / "o3" / "summary.json").read_text())["data_balance"] is None
    unbalanced = json.loads((tmp_path / "o3" / "summary.json").read_text())
    assert plain["theory_r2"] != unbalanced["theory_r2"]
    print(f"force-balance ratio of the maps: balanced {plain['force_balance_ratio']:.3f}, "
          f"raw {unbalanced['force_balance_ratio']:.3f}")
    assert plain["force_balance_ratio"] < 0.5 * unbalanced["force_balance_ratio"]


# ------------------------------------------------------------------ the real annulus
@pytest.mark.skipif(not DATA.exists(), reason=f"real photoelastic data not found at {DATA}")
def test_real_annulus_frame_balanced_exactly_in_well_under_a_second():
    frame = PegsReader(DATA / "particle_positions.txt", DATA / "Adjacency_list.txt", frames=[1],
                       px_to_m=2.7e-4)[0]
    interior, rule = interior_particles(frame)
    assert rule == "edge flag 0"
    lines = []
    for method in ("lsq", "huber"):
        best = np.inf
        for _ in range(3):
            t0 = time.perf_counter()
            res = balance_contacts(frame.contacts, frame.n_particles, interior, method=method, mu=0.5)
            best = min(best, time.perf_counter() - t0)
        lines.append(f"{method}: {best * 1e3:.0f} ms, rms change {res.rms_relative_change:.3f}, max change "
                     f"{res.max_relative_change:.2f} (of the rms force), {res.n_turned_tensile} turned tensile, "
                     f"|ft| > 0.5 fn {res.n_slipping_before} -> {res.n_slipping_after}, residual "
                     f"{res.residual_before:.3f} -> {res.residual_after:.1e}, {res.iterations} solves")
        assert res.residual_after < 1e-10 and res.residual_before > 0.5
        if method == "lsq":
            assert best < 1.0
    print(f"\nannulus frame 1 ({frame.n_particles} particles, {len(frame.contacts)} contacts, "
          f"{interior.sum()} interior):\n  " + "\n  ".join(lines))
