"""Per-particle stresses from contacts: hand-counted packings, the virial sum rule, signs."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from stresscorr import Contacts
from stresscorr.stress import (
    contact_frame,
    contact_virial,
    contacts_from_forces,
    force_imbalance,
    net_forces,
    normal_tangential,
    stress_from_contacts,
)


def two_disks(fn=1.0, ft=0.0):
    positions = np.array([[0.0, 0.0], [2.0, 0.0]])
    radii = np.array([1.0, 1.0])
    return contacts_from_forces([0], [1], [fn], [ft], positions, radii)


def slow_stress(n, contacts, areas):
    """Independent loop: full 2x2 tensors, symmetrised at the end."""
    full = np.zeros((n, 2, 2))
    for c in range(len(contacts)):
        i, j = contacts.i[c], contacts.j[c]
        full[i] += np.outer(contacts.branch_i[c], contacts.force[c])
        if j >= 0:
            full[j] += np.outer(contacts.branch_j[c], -contacts.force[c])
    sym = 0.5 * (full + full.transpose(0, 2, 1))
    return np.column_stack([sym[:, 0, 0], sym[:, 1, 1], sym[:, 0, 1]]) / areas[:, None], full


def random_contacts(rng, n=30, m=60, n_walls=5):
    positions = rng.uniform(0, 10, size=(n, 2))
    radii = rng.uniform(0.5, 1.0, size=n)
    i = rng.integers(0, n, size=m)
    j = (i + rng.integers(1, n, size=m)) % n
    j[:n_walls] = -1
    return (
        positions,
        radii,
        contacts_from_forces(
            i, j, rng.normal(size=m), rng.normal(size=m), positions, radii,
            wall_normals=rng.normal(size=(m, 2)),
        ),
    )


class TestHandCounted:
    def test_repulsive_contact_along_x_is_compressive(self):
        stress = stress_from_contacts(2, two_disks(fn=1.0), np.pi)
        # r = (1, 0), f on 0 = (-1, 0): r_x f_x = -1 on both disks; area pi.
        np.testing.assert_allclose(stress, [[-1 / np.pi, 0, 0], [-1 / np.pi, 0, 0]], atol=1e-15)

    def test_tensile_contact_gives_positive_stress(self):
        stress = stress_from_contacts(2, two_disks(fn=-2.0), 1.0)
        np.testing.assert_allclose(stress[:, 0], [2.0, 2.0])

    def test_tangential_force_gives_symmetrised_shear(self):
        stress = stress_from_contacts(2, two_disks(fn=0.0, ft=1.0), 1.0)
        # t = z x n = (0, 1); r (x) f = [[0, 1], [0, 0]] on both; symmetric part xy = 1/2.
        np.testing.assert_allclose(stress, [[0, 0, 0.5], [0, 0, 0.5]], atol=1e-15)

    def test_tangential_sign_convention(self):
        # n = +y from 0 to 1, so t = z x n = -x; ft > 0 pushes particle 0 along -x.
        positions = np.array([[0.0, 0.0], [0.0, 2.0]])
        c = contacts_from_forces([0], [1], [0.0], [3.0], positions, [1.0, 1.0])
        np.testing.assert_allclose(c.force, [[-3.0, 0.0]], atol=1e-15)
        n, t = contact_frame([[0.0, 5.0]])
        np.testing.assert_allclose(t, [[-1.0, 0.0]], atol=1e-15)

    def test_both_copies_of_a_contact_give_the_same_physics(self):
        positions = np.array([[0.0, 0.0], [1.5, 1.0]])
        a = contacts_from_forces([0], [1], [0.7], [0.2], positions, [1.0, 0.8])
        b = contacts_from_forces([1], [0], [0.7], [0.2], positions, [1.0, 0.8])
        np.testing.assert_allclose(b.force, -a.force, atol=1e-15)
        np.testing.assert_allclose(stress_from_contacts(2, a, 1.0), stress_from_contacts(2, b, 1.0), atol=1e-15)

    def test_periodic_triangular_lattice_is_isotropic(self):
        nx, ny, d, fn = 6, 4, 1.3, 0.8
        box = (nx * d, ny * d * np.sqrt(3) / 2)
        x = [((k + 0.5 * (m % 2)) * d, m * d * np.sqrt(3) / 2) for m in range(ny) for k in range(nx)]
        x = np.array(x)
        pairs = cKDTree(x, boxsize=box).query_pairs(1.01 * d, output_type="ndarray")
        assert len(pairs) == 3 * len(x)
        c = contacts_from_forces(
            pairs[:, 0], pairs[:, 1], np.full(len(pairs), fn), np.zeros(len(pairs)), x,
            np.full(len(x), d / 2), box=box, periodic=True,
        )
        area = box[0] * box[1] / len(x)
        stress = stress_from_contacts(len(x), c, area)
        # sigma = -(d fn / 2a) sum_6 n (x) n = -(3 d fn / 2a) I, with a = sqrt(3) d^2 / 2
        expected = -np.sqrt(3) * fn / d
        np.testing.assert_allclose(stress, np.tile([expected, expected, 0.0], (len(x), 1)), atol=1e-12)
        np.testing.assert_allclose(contact_virial(c) / (box[0] * box[1]), [expected, expected, 0], atol=1e-12)
        np.testing.assert_allclose(net_forces(len(x), c), 0.0, atol=1e-12)
        np.testing.assert_allclose(force_imbalance(len(x), c), 0.0, atol=1e-12)

    def test_wall_contact_counts_for_the_particle_only(self):
        c = contacts_from_forces([0], [-1], [2.0], [0.0], [[0.0, 0.0], [5.0, 0.0]], [1.0, 1.0],
                                 wall_normals=[[0.0, -1.0]])
        stress = stress_from_contacts(2, c, 1.0)
        np.testing.assert_allclose(stress, [[0, -2.0, 0], [0, 0, 0]], atol=1e-15)
        np.testing.assert_allclose(c.branch_i, [[0.0, -1.0]], atol=1e-15)


class TestContactPoint:
    def test_ratio_and_radius_agree_for_touching_disks(self):
        positions = np.array([[0.0, 0.0], [1.8, 2.4]])  # distance 3 = 1 + 2
        a = contacts_from_forces([0], [1], [1.0], [0.1], positions, [1.0, 2.0], contact_point="ratio")
        b = contacts_from_forces([0], [1], [1.0], [0.1], positions, [1.0, 2.0], contact_point="radius")
        np.testing.assert_allclose(a.branch_i, b.branch_i, atol=1e-15)
        np.testing.assert_allclose(a.branch_j, b.branch_j, atol=1e-15)

    def test_ratio_splits_the_centre_distance(self):
        # radii 10% small: distance 3.3 for radii 1 and 2 -> contact at 1.1 from particle 0
        positions = np.array([[0.0, 0.0], [3.3, 0.0]])
        a = contacts_from_forces([0], [1], [1.0], [0.0], positions, [1.0, 2.0])
        np.testing.assert_allclose(a.branch_i, [[1.1, 0.0]])
        np.testing.assert_allclose(a.branch_j, [[-2.2, 0.0]])
        b = contacts_from_forces([0], [1], [1.0], [0.0], positions, [1.0, 2.0], contact_point="radius")
        np.testing.assert_allclose(b.branch_i - b.branch_j, [[3.0, 0.0]])

    def test_periodic_minimum_image(self):
        positions = np.array([[0.5, 5.0], [9.5, 5.0]])
        c = contacts_from_forces([0], [1], [1.0], [0.0], positions, [0.5, 0.5], box=(10.0, 10.0), periodic=True)
        np.testing.assert_allclose(c.branch_i, [[-0.5, 0.0]], atol=1e-12)
        np.testing.assert_allclose(c.force, [[1.0, 0.0]], atol=1e-12)

    def test_normal_tangential_inverts_the_construction(self):
        rng = np.random.default_rng(3)
        positions, radii, c = random_contacts(rng, n_walls=0)
        normal = positions[c.j] - positions[c.i]
        fn, ft = normal_tangential(c.force, normal)
        again = contacts_from_forces(c.i, c.j, fn, ft, positions, radii)
        np.testing.assert_allclose(again.force, c.force, atol=1e-12)


class TestInvariants:
    def test_matches_independent_loop_and_is_the_symmetric_part(self):
        rng = np.random.default_rng(1)
        positions, radii, c = random_contacts(rng)
        areas = rng.uniform(1, 2, size=len(positions))
        expected, full = slow_stress(len(positions), c, areas)
        stress = stress_from_contacts(len(positions), c, areas)
        np.testing.assert_allclose(stress, expected, rtol=1e-12, atol=1e-14)
        # the antisymmetric part (torques) is present in the raw sum and dropped
        assert np.abs(full[:, 0, 1] - full[:, 1, 0]).max() > 0.1

    def test_virial_sum_rule(self):
        rng = np.random.default_rng(2)
        positions, radii, c = random_contacts(rng)
        areas = rng.uniform(1, 2, size=len(positions))
        stress = stress_from_contacts(len(positions), c, areas)
        total = (areas[:, None] * stress).sum(axis=0)
        np.testing.assert_allclose(total, contact_virial(c), rtol=1e-12)
        # independent: sum over contacts of branch (x) force, symmetrised
        branch = positions[c.j] - positions[c.i]
        pair = c.j >= 0
        v = np.einsum("ca,cb->ab", branch[pair], c.force[pair])
        v += np.einsum("ca,cb->ab", c.branch_i[~pair], c.force[~pair])
        np.testing.assert_allclose(total, [v[0, 0], v[1, 1], 0.5 * (v[0, 1] + v[1, 0])], rtol=1e-12)

    def test_rotation_covariance(self):
        # rotating the packing and its forces rotates each stress: sigma' = R sigma R^T
        rng = np.random.default_rng(5)
        positions, radii, c = random_contacts(rng, n_walls=0)
        normal = positions[c.j] - positions[c.i]
        fn, ft = normal_tangential(c.force, normal)
        angle = 0.7
        rot = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
        turned = contacts_from_forces(c.i, c.j, fn, ft, positions @ rot.T, radii)
        s = stress_from_contacts(len(positions), c, 1.0)
        s_turned = stress_from_contacts(len(positions), turned, 1.0)
        full = np.array([[s[:, 0], s[:, 2]], [s[:, 2], s[:, 1]]]).transpose(2, 0, 1)
        expected = rot @ full @ rot.T
        np.testing.assert_allclose(s_turned, np.column_stack([expected[:, 0, 0], expected[:, 1, 1], expected[:, 0, 1]]),
                                   atol=1e-12)

    def test_net_force_is_newton_third_law(self):
        rng = np.random.default_rng(4)
        positions, radii, c = random_contacts(rng)
        net = net_forces(len(positions), c)
        wall = c.j == -1
        np.testing.assert_allclose(net.sum(axis=0), c.force[wall].sum(axis=0), atol=1e-12)

    def test_empty_contacts_give_zero_stress(self):
        c = Contacts(np.zeros(0, int), np.zeros(0, int), np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 2)))
        np.testing.assert_array_equal(stress_from_contacts(3, c, 1.0), 0.0)
        assert np.isnan(force_imbalance(3, c)).all()


class TestErrors:
    def test_bad_contact_point(self):
        with pytest.raises(ValueError, match="contact_point must be one of .*'middle'"):
            contacts_from_forces([0], [1], [1.0], [0.0], [[0, 0], [1, 0]], [1, 1], contact_point="middle")

    def test_wall_without_normals(self):
        with pytest.raises(ValueError, match="1 wall contact.*need wall_normals"):
            contacts_from_forces([0], [-1], [1.0], [0.0], [[0, 0], [1, 0]], [1, 1])

    def test_index_out_of_range(self):
        with pytest.raises(ValueError, match=r"0 <= i < 2.*j in \[5, 5\]"):
            contacts_from_forces([0], [5], [1.0], [0.0], [[0, 0], [1, 0]], [1, 1])

    def test_self_contact(self):
        with pytest.raises(ValueError, match="joins particle 1 to itself"):
            contacts_from_forces([1], [1], [1.0], [0.0], [[0, 0], [1, 0]], [1, 1])

    def test_coincident_particles(self):
        with pytest.raises(ValueError, match="same position"):
            contacts_from_forces([0], [1], [1.0], [0.0], [[0, 0], [0, 0]], [1, 1])

    def test_float_indices(self):
        with pytest.raises(TypeError, match="integer arrays, got float64"):
            contacts_from_forces([0.0], [1.0], [1.0], [0.0], [[0, 0], [1, 0]], [1, 1])

    def test_bad_radius(self):
        with pytest.raises(ValueError, match=r"radii\[1\] = -1.0"):
            contacts_from_forces([0], [1], [1.0], [0.0], [[0, 0], [1, 0]], [1, -1])

    def test_periodic_needs_box(self):
        with pytest.raises(ValueError, match="needs the box"):
            contacts_from_forces([0], [1], [1.0], [0.0], [[0, 0], [1, 0]], [1, 1], periodic=True)

    def test_force_shape(self):
        with pytest.raises(ValueError, match=r"normal_force must have shape \(1,\), got \(2,\)"):
            contacts_from_forces([0], [1], [1.0, 2.0], [0.0], [[0, 0], [1, 0]], [1, 1])

    def test_stress_bad_areas(self):
        with pytest.raises(ValueError, match=r"areas\[1\] = 0.0"):
            stress_from_contacts(2, two_disks(), [1.0, 0.0])
        with pytest.raises(ValueError, match=r"shape \(2,\) or be a scalar, got \(3,\)"):
            stress_from_contacts(2, two_disks(), [1.0, 1.0, 1.0])

    def test_stress_bad_n_particles(self):
        with pytest.raises(ValueError, match="refers to particle 1, but n_particles = 1"):
            stress_from_contacts(1, two_disks(), 1.0)
        with pytest.raises(ValueError, match="positive integer, got 2.5"):
            stress_from_contacts(2.5, two_disks(), 1.0)

    def test_stress_needs_contacts_object(self):
        with pytest.raises(TypeError, match="got list"):
            stress_from_contacts(2, [], 1.0)
