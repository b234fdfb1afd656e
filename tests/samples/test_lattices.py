"""Lattice geometry, quenched disorder and the amorphous preparation."""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from stresscorr.samples.config import SimulationConfig
from stresscorr.samples.lattices import apply_disorder, square_lattice, triangular_lattice
from stresscorr.samples.packings import amorphous_packing, build_packing, harmonic_forces


def _neighbour_distances(packing, k):
    tree = cKDTree(packing.positions, boxsize=packing.box)
    d, _ = tree.query(packing.positions, k=k + 1)
    return d[:, 1:]


@pytest.mark.parametrize(("n_x", "n_y"), [(6, 4), (7, 10), (160, 140)])
def test_triangular_lattice_counts_and_neighbours(n_x, n_y):
    a = 0.97
    p = triangular_lattice(n_x, n_y, a)
    assert p.n_particles == n_x * n_y
    assert p.box == pytest.approx((n_x * a, n_y * a * np.sqrt(3) / 2))
    assert p.cell_area * p.n_particles == pytest.approx(p.box[0] * p.box[1])
    assert np.all((p.positions >= 0) & (p.positions < np.array(p.box)))
    d = _neighbour_distances(p, 7)
    # every site, including those at the box edges (periodic images), has 6 neighbours at a
    np.testing.assert_allclose(d[:, :6], a, rtol=1e-12)
    assert np.all(d[:, 6] > 1.7 * a)  # the next shell is at sqrt(3) a


def test_square_lattice_counts_and_neighbours():
    p = square_lattice(5, 9, 1.1, diameter=1.2)
    assert p.n_particles == 45 and p.box == pytest.approx((5.5, 9.9))
    assert p.cell_area == pytest.approx(1.21)
    d = _neighbour_distances(p, 5)
    np.testing.assert_allclose(d[:, :4], 1.1, rtol=1e-12)
    np.testing.assert_allclose(d[:, 4], 1.1 * np.sqrt(2), rtol=1e-12)
    assert np.all(p.diameters == 1.2)


def test_lattice_argument_errors():
    with pytest.raises(ValueError, match=r"n_y must be even for a periodic triangular lattice \(got 5\)"):
        triangular_lattice(4, 5)
    with pytest.raises(ValueError, match=r"spacing must be a finite number > 0 \(got -1.0\)"):
        square_lattice(4, 4, -1.0)
    with pytest.raises(TypeError, match=r"n_x must be an integer \(got 4.0\)"):
        square_lattice(4.0, 4)


def test_disorder_keeps_sites_and_has_the_requested_spread():
    perfect = triangular_lattice(40, 40, 0.97)
    rng = np.random.default_rng(11)
    p = apply_disorder(perfect, rng, polydispersity=0.01)
    np.testing.assert_array_equal(p.positions, perfect.positions)
    rel = p.diameters - 1.0
    assert abs(rel.std() - 0.01) < 0.001 and abs(rel.mean()) < 0.001
    assert np.max(np.abs(rel)) <= 0.03 + 1e-15  # clipped at 3 sigma
    q = apply_disorder(perfect, np.random.default_rng(11), polydispersity=0.01, vacancy_fraction=0.1)
    assert q.n_particles == 1600 - 160
    # the same seed gives the same diameters on the surviving sites
    keep = np.isin(perfect.positions.view("f8,f8").ravel(), q.positions.view("f8,f8").ravel())
    np.testing.assert_array_equal(q.diameters, p.diameters[keep])
    none = apply_disorder(perfect, np.random.default_rng(0))
    np.testing.assert_array_equal(none.diameters, perfect.diameters)


def test_disorder_argument_errors():
    p = square_lattice(4, 4)
    with pytest.raises(TypeError, match=r"rng must be a numpy.random.Generator \(got int\)"):
        apply_disorder(p, 3)
    with pytest.raises(ValueError, match=r"polydispersity must be in \[0, 0.3\) \(got 0.5\)"):
        apply_disorder(p, np.random.default_rng(0), polydispersity=0.5)
    with pytest.raises(ValueError, match=r"vacancy_fraction must be in \[0, 0.5\) \(got -0.1\)"):
        apply_disorder(p, np.random.default_rng(0), vacancy_fraction=-0.1)


def test_build_packing_is_a_function_of_config_and_seed():
    c = SimulationConfig(system="square", n_x=6, n_y=6, polydispersity=0.02)
    a = build_packing(c, np.random.default_rng(5))
    b = build_packing(c, np.random.default_rng(5))
    np.testing.assert_array_equal(a.diameters, b.diameters)
    assert not np.array_equal(a.diameters, build_packing(c, np.random.default_rng(6)).diameters)


def test_harmonic_forces_of_one_overlapping_pair_across_the_boundary():
    pos = np.array([[0.1, 1.0], [1.9, 1.0]])  # distance 0.2 through the periodic x boundary
    f, p = harmonic_forces(pos, np.array([0.5, 0.5]), (2.0, 2.0))
    # overlap 0.5 - 0.2 = 0.3; particle 0 is pushed to +x (away from its image at -0.1)
    np.testing.assert_allclose(f, [[0.3, 0.0], [-0.3, 0.0]], atol=1e-15)
    assert p == pytest.approx(0.3 * 0.2 / (2 * 4.0))


def test_amorphous_packing_is_jammed_and_bidisperse():
    p = amorphous_packing(40, np.random.default_rng(2), jamming_pressure=1e-3, extra_compression=0.0)
    assert np.sum(p.diameters == 1.0) == 27 and np.sum(p.diameters == 1.4) == 13
    forces, pressure = harmonic_forces(p.positions, p.diameters, p.box)
    assert 1e-3 < pressure < 2e-3
    assert np.max(np.abs(forces)) < 1e-8
    assert 0.78 < p.area_fraction() < 0.90  # jamming of a small bidisperse packing
    q = amorphous_packing(40, np.random.default_rng(2), jamming_pressure=1e-3, extra_compression=0.017)
    assert q.box[0] == pytest.approx(p.box[0] * 0.983)
    assert harmonic_forces(q.positions, q.diameters, q.box)[1] > 5 * pressure
