"""Bond-resolved stress (exactly transverse) and windows for bounded samples, in 2D and 3D."""

import numpy as np
import pytest
from corr_helpers import force_balanced_network, grid_positions

from stresscorr import Contacts, Sample
from stresscorr.correlation import (
    StressCorrelation,
    bond_points,
    bond_segments,
    bond_transform_direct,
    wavevectors,
    window_weights,
)
from stresscorr.correlation.bonds import quadrature_nodes

ONE = {"nthreads": 1}


@pytest.fixture(scope="module")
def network():
    return force_balanced_network(16, 16, np.random.default_rng(3))


def _divergence(f, qx, qy):
    return np.stack([qx * f[0] + qy * f[2], qx * f[2] + qy * f[1]])


def test_bond_transform_matches_exact_segments(network):
    est = StressCorrelation(24, source="bonds", eps=1e-11, band=None)
    f = est.fourier_stress(network)
    qx, qy = wavevectors(network.box, 24)
    ref = bond_transform_direct(network, qx, qy)
    assert np.linalg.norm(f - ref) / np.linalg.norm(ref) < 1e-9
    # q = 0 is the total virial, the same as the per-particle stresses'
    c = 12
    np.testing.assert_allclose(f[:, c, c].real, (network.areas[:, None] * network.stress).sum(axis=0), atol=1e-9)


def test_bond_stress_is_transverse_at_every_q(network):
    qx, qy = wavevectors(network.box, 24)
    f = StressCorrelation(24, source="bonds", eps=1e-12, band=None).fourier_stress(network)
    div = np.abs(_divergence(f, qx, qy))
    scale = np.hypot(qx, qy) * np.abs(f).max()
    assert div.max() < 1e-9 * scale.max()
    # the per-particle stresses of the same packing are not
    fp = StressCorrelation(24, eps=1e-12, band=None).fourier_stress(network)
    assert np.abs(_divergence(fp, qx, qy)).max() > 1e-2 * (np.hypot(qx, qy) * np.abs(fp).max()).max()
    # and the diagnostic tells them apart
    rb = StressCorrelation(48, source="bonds", band=(0.0, 3.0)).compute(network).force_balance.value
    rp = StressCorrelation(48, band=(0.0, 3.0)).compute(network).force_balance.value
    assert rb < 1e-14 and rp > 1e-3


def test_bond_mean_particle_removes_the_mean_at_the_particles(network):
    qx, qy = wavevectors(network.box, 12)
    f_field = StressCorrelation(12, source="bonds", eps=1e-12, band=None).fourier_stress(network)
    f_part = StressCorrelation(12, source="bonds", mean="particle", eps=1e-12, band=None).fourier_stress(network)
    c = 6
    assert np.abs(f_part[:, c, c]).max() < 1e-10 * np.abs(f_field[:, c, c]).max()
    # the difference is <sigma> rho_a(q); equal areas on a jittered lattice: rho_a = (A/N) sum exp(-i q r)
    rho = (network.box_area / network.n_particles) * np.exp(
        -1j * (qx[..., None] * network.positions[:, 0] + qy[..., None] * network.positions[:, 1])
    ).sum(axis=-1)
    mean = f_field[:, c, c].real / network.box_area
    np.testing.assert_allclose(f_field - f_part, mean[:, None, None] * rho, atol=1e-9 * np.abs(f_field).max())


def test_wall_contacts_have_one_segment():
    s = Sample(
        np.array([[1.0, 1.0], [2.0, 1.0]]),
        np.zeros((2, 3)),
        (4.0, 4.0),
        contacts=Contacts(
            np.array([0, 1]), np.array([1, -1]), np.array([[-1.0, 0.0], [2.0, 0.5]]),
            np.array([[0.5, 0.0], [0.4, 0.0]]), np.array([[-0.5, 0.0], [0.0, 0.0]]),
        ),
        periodic=False,
    )
    start, d, w = bond_segments(s)
    assert start.shape == (3, 2)
    np.testing.assert_allclose(w[0], [-0.5, 0.0, 0.0])  # b (x) f = 0.5 x -1
    np.testing.assert_allclose(w[2], [-0.5, 0.0, 0.0])  # particle 1's half: (-0.5) x (+1)
    np.testing.assert_allclose(w[1], [0.8, 0.0, 0.1])
    points, weights = bond_points(s, q_max=1.0, eps=1e-10)
    np.testing.assert_allclose(weights.sum(axis=0), w.sum(axis=0))


def test_quadrature_nodes_reach_eps():
    for kappa in (0.0, 1.0, 8.0, 20.0):
        t, w = quadrature_nodes(kappa, 1e-10)
        exact = np.exp(-0.5j * kappa) * np.sinc(kappa / (2 * np.pi))
        assert abs(np.sum(w * np.exp(-1j * kappa * t)) - exact) < 1e-10
    with pytest.raises(ValueError, match="bond segments too long for the grid"):
        quadrature_nodes(500.0, 1e-12)


def test_window_keeps_the_white_noise_level():
    rng = np.random.default_rng(9)
    n, box = 3000, (20.0, 20.0)
    est = StressCorrelation(16, window="hann", band=None)
    for k in range(4):
        s = Sample(rng.uniform(0, 20, (n, 2)), rng.standard_normal((n, 3)), box, periodic=False)
        est.compute(s, reset=(k == 0))
    diag = est.mean[..., [0, 1, 2], [0, 1, 2]]
    away = np.hypot(est.qx, est.qy) > 2 * 2 * np.pi / 20  # outside the main lobe of the q = 0 mode
    assert diag[away].mean() == pytest.approx(box[0] * box[1] / n, rel=0.05)


def test_window_cuts_the_leakage_of_a_non_periodic_field():
    n, box = 64, (16.0, 16.0)
    r = grid_positions(n, box)
    stress = np.zeros((n * n, 3))
    stress[:, 0] = r[:, 0] / box[0]  # a ramp: a jump when made periodic
    s = Sample(r, stress, box, periodic=False)
    plain = StressCorrelation(n, mean="particle", band=None).compute(s).mean[..., 0, 0]
    hann = StressCorrelation(n, mean="particle", window="hann", band=None).compute(s).mean[..., 0, 0]
    c = n // 2
    # the box window leaks ~ n^-2 along q_x; Hann (a jump in the second derivative) ~ n^-6
    assert plain[c + 8, c] / plain[c + 1, c] == pytest.approx(1 / 64, rel=0.2)
    assert hann[c + 8, c] < 1e-3 * plain[c + 8, c]
    assert hann[c + 16, c] / hann[c + 8, c] == pytest.approx(2.0**-6, rel=0.3)
    w = window_weights(r, box, (0.0, 0.0), ("tukey", 0.5))
    assert w.max() == 1.0 and w.min() == 0.0
    np.testing.assert_allclose(window_weights(r, box, (0.0, 0.0), ("tukey", 1.0)), window_weights(r, box, (0.0, 0.0), "hann"))


def test_bonds_and_windows_take_the_3d_path():
    """The bond-resolved stress and the tapers are written for any dimension: the 3D path agrees with its references."""
    from stresscorr import Contacts
    from stresscorr.correlation import bond_transform_direct

    rng = np.random.default_rng(6)
    box = (4.0, 4.0, 4.0)
    pos = rng.uniform(0.5, 3.5, (40, 3))
    i, j = rng.choice(40, 30), rng.choice(40, 30)
    j[i == j] = (j[i == j] + 1) % 40
    rij = pos[j] - pos[i]
    lam = rng.uniform(0.3, 0.7, 30)[:, None]
    contacts = Contacts(i, j, rng.normal(size=(30, 3)), lam * rij, -(1 - lam) * rij)
    s = Sample(pos, rng.normal(size=(40, 6)), box, contacts=contacts)
    est = StressCorrelation(5, eps=1e-12, source="bonds", band=None, finufft_opts=ONE)
    est.compute(s)
    exact = bond_transform_direct(s, *est.wavevectors)
    np.testing.assert_allclose(est.fourier_stress(s), exact, rtol=1e-9, atol=1e-9 * np.abs(exact).max())
    # a Hann window over a bounded 3D sample keeps the level of white noise: C = <v> Sigma at every q != 0
    est = StressCorrelation(6, window="hann", band=None, finufft_opts=ONE)
    for _ in range(8):
        bounded = Sample(rng.uniform(0, 6.0, (500, 3)), rng.normal(size=(500, 6)), (6.0, 6.0, 6.0), periodic=False)
        est.compute(bounded, reset=False)
    diagonal = np.delete(est.mean.reshape(-1, 6, 6), 6**3 // 2, axis=0)[:, range(6), range(6)]
    assert np.mean(diagonal) / (216.0 / 500) == pytest.approx(1.0, abs=0.05)
