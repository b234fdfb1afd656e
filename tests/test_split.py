"""The force-balanced split E/B per shell (:mod:`stresscorr.split`), its ceiling (random balanced
forces on the Delaunay network) and the geometry's band rule: against analytic ratios and invariants."""

import numpy as np
import pytest

from stresscorr import Sample
from stresscorr.correlation import StressCorrelation
from stresscorr.split import (QA_MAX, BalancedNetwork, SHELL_WIDTH, balanced_field, force_split, geometry_band,
                              predicted_ratio, shell_modes, shell_sums, split_values)
from stresscorr.theory import ElasticTensor
from stresscorr.theory.models import get_model
from stresscorr.theory.notation import notation, stored_components
from stresscorr.theory.predictions import airy_vector, balanced_projector
from stresscorr.stress import net_forces
from synthetic import airy_samples, thermal_samples


def _stored(CM: np.ndarray, dim: int) -> np.ndarray:
    """Stored (plain-component) correlations of Mandel-component matrices ``CM`` ``(..., n, n)``."""
    nt = notation(dim)
    w = nt.mandel_weights
    return np.stack([CM[..., a, b] / (w[a] * w[b]) for a, b in nt.correlation_pairs], axis=-1)


# ------------------------------------------------------------------ the balanced subspace
@pytest.mark.parametrize("dim", [2, 3])
def test_balanced_projector_is_the_divergence_free_subspace(dim):
    rng = np.random.default_rng(dim)
    q = rng.normal(size=(50, dim))
    Pi = balanced_projector(q)
    nt = notation(dim)
    np.testing.assert_allclose(Pi, np.swapaxes(Pi, -1, -2), atol=1e-14)
    np.testing.assert_allclose(Pi @ Pi, Pi, atol=1e-13)
    np.testing.assert_allclose(np.trace(Pi, axis1=-2, axis2=-1), dim * (dim - 1) / 2, atol=1e-12)
    # any projected stress (plain components) has q_i sigma_ij = 0
    x = rng.normal(size=(50, nt.n_components))
    s = np.einsum("mij,mj->mi", Pi, x) / nt.mandel_weights
    sigma = np.zeros((50, dim, dim))
    for k, (i, j) in enumerate(nt.pairs):
        sigma[:, i, j] = sigma[:, j, i] = s[:, k]
    np.testing.assert_allclose(np.einsum("mi,mij->mj", q, sigma), 0.0, atol=1e-12)
    assert np.all(balanced_projector(np.zeros((1, dim))) == 0)
    if dim == 2:  # rank 1: a a^T with a the Airy vector in Mandel components, unit length
        a = airy_vector(q) * nt.mandel_weights / np.sum(q**2, axis=-1)[:, None]
        np.testing.assert_allclose(Pi, a[:, :, None] * a[:, None, :], atol=1e-13)


@pytest.mark.parametrize("dim", [2, 3])
def test_split_of_known_covariances(dim):
    rng = np.random.default_rng(5)
    q = rng.normal(size=(20, dim))
    nt = notation(dim)
    n = nt.n_components
    # balanced: E/T = 1; white (isotropic in Mandel): the rank over the components
    for CM, expected in [(balanced_projector(q), 1.0), (np.broadcast_to(np.eye(n), (20, n, n)), dim * (dim - 1) / 2 / n)]:
        E, T = split_values(_stored(CM, dim), q)
        np.testing.assert_allclose(E / T, expected, rtol=1e-12)
    # a pure longitudinal stress q^ q^ carries no balanced power
    qh = q / np.linalg.norm(q, axis=-1, keepdims=True)
    v = np.stack([qh[:, i] * qh[:, j] for i, j in nt.pairs], axis=-1) * nt.mandel_weights
    E, T = split_values(_stored(v[:, :, None] * v[:, None, :], dim), q)
    np.testing.assert_allclose(E, 0.0, atol=1e-14)
    assert np.all(T > 0.5)


def test_thermal_isotropic_ratio_from_the_tensor():
    # q along x, u longitudinal: s = |q| u (lambda + 2 mu, lambda, 0); transverse: Mandel (0, 0, sqrt2 mu) |q| u.
    # With <|u_L|^2> = kT / ((lambda + 2 mu) q^2), <|u_T|^2> = kT / (mu q^2):
    # E = kT lambda^2 / (lambda + 2 mu), T = kT ((lambda + 2 mu) + lambda^2 / (lambda + 2 mu) + 2 mu).
    K, mu = 3.0, 1.2
    lam = K - mu
    model = get_model("thermal", dim=2, tensor=ElasticTensor.isotropic(K, mu), kT=0.7)
    L, a = 32, 1.0
    q = np.stack(np.meshgrid(*[2 * np.pi * np.fft.fftfreq(L)] * 2, indexing="ij"), axis=-1)
    ratio = predicted_ratio(model, np.zeros(0), q, a, np.ones(int(round(QA_MAX / SHELL_WIDTH))))
    expected = lam**2 / ((lam + 2 * mu) ** 2 + lam**2 + 2 * mu * (lam + 2 * mu))
    np.testing.assert_allclose(ratio, expected, rtol=1e-12)
    # frozen, force-balanced: exactly the ceiling; white noise: its own 1/3, whatever the ceiling;
    # their sum: the power-weighted mean
    ceiling = np.linspace(0.5, 1.0, ratio.size)
    iso = get_model("isotropic", dim=2)
    np.testing.assert_allclose(predicted_ratio(iso, np.array([1.0]), q, a, ceiling), ceiling, rtol=1e-12)
    noise = get_model("noise", dim=2)
    white = np.array([1.0, 1.0, 0.5, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(predicted_ratio(noise, white, q, a, ceiling), 1 / 3, rtol=1e-12)
    both = predicted_ratio(iso + noise, np.concatenate([[1.0], white]), q, a, ceiling)
    modes, shell, edges = shell_modes(q, a)
    q_modes = q.reshape(-1, 2)[modes]
    T_iso = shell_sums(stored_components(iso.correlations(np.array([1.0]), q_modes)), q_modes, shell, edges.size - 1)[:, 1]
    T_noise = 3.0 * np.bincount(shell, minlength=edges.size - 1)  # tr of the Mandel identity per mode
    np.testing.assert_allclose(both, (ceiling * T_iso + T_noise / 3) / (T_iso + T_noise), rtol=1e-12)


# ------------------------------------------------------------------ the measured split
def _measured_split(samples, n_modes=48, window=None):
    est = StressCorrelation(n_modes, band=None, planes=(), window=window)
    per_sample, ceilings = [], []
    rng = np.random.default_rng(0)
    for s in samples:
        est.compute(s)
        modes, shell, edges = shell_modes(est.q, s.spacing)
        qm = est.q.reshape(-1, s.dim)[modes]
        per_sample.append(shell_sums(est.correlations_at(modes, of="last"), qm, shell, edges.size - 1))
        est.compute(balanced_field(s, rng))
        ceilings.append(shell_sums(est.correlations_at(modes, of="last"), qm, shell, edges.size - 1))
    counts = np.bincount(shell, minlength=edges.size - 1)
    return force_split(edges, counts, np.stack(per_sample), np.stack(ceilings), (0.0, 1.0))


def test_frozen_airy_field_is_balanced_and_thermal_one_matches_its_tensor():
    tensor = ElasticTensor.isotropic(2.0, 1.0)
    fs = _measured_split(airy_samples(tensor, L=48, n=4))
    low = 0.5 * (fs.edges[:-1] + fs.edges[1:]) <= 1.5
    assert np.all(fs.ratio[low] >= 0.99)
    # the thermal field: E/T within 3 sigma of the tensor's prediction, shell by shell
    th = _measured_split(thermal_samples(tensor, L=48, n=6, kT=0.5))
    model = get_model("thermal", dim=2, tensor=tensor, kT=0.5)
    q = np.stack(np.meshgrid(*[2 * np.pi * np.fft.fftfreq(48)] * 2, indexing="ij"), axis=-1)
    predicted = predicted_ratio(model, np.zeros(0), q, 1.0, np.ones(th.ratio.size))
    inside = th.counts > 0
    z = (th.ratio - predicted)[inside] / th.ratio_stderr[inside]
    assert np.all(np.abs(z) < 3.5), z  # 12 shells: |z| < 3.5 fails by chance with p ~ 0.5 %
    assert np.all(th.ratio[inside] < 0.2)


def test_jackknife_of_the_ratio_is_the_delete_one_spread():
    rng = np.random.default_rng(3)
    S, n = 6, 4
    samples = rng.random((S, n, 2)) + np.array([0.0, 1.0])
    fs = force_split(np.linspace(0, 1, n + 1), np.full(n, 3), samples, samples, (0.0, 1.0))
    for k in range(n):
        loo = [samples[np.arange(S) != i, k, 0].sum() / samples[np.arange(S) != i, k, 1].sum() for i in range(S)]
        assert fs.ratio_stderr[k] == pytest.approx(np.sqrt((S - 1) / S * np.sum((np.array(loo) - np.mean(loo)) ** 2)), rel=1e-12)
    same = force_split(np.linspace(0, 1, n + 1), np.full(n, 3), np.repeat(samples[:1], S, 0), samples, (0.0, 1.0))
    np.testing.assert_allclose(same.ratio_stderr, 0.0, atol=1e-15)
    np.testing.assert_allclose(same.E, samples[0, :, 0] / 3)


# ------------------------------------------------------------------ the ceiling's network
@pytest.mark.parametrize("dim", [2, 3])
def test_network_forces_are_central_and_balanced_off_the_boundary(dim):
    rng = np.random.default_rng(dim)
    n = 400 if dim == 2 else 600
    pos = rng.random((n, dim)) * 10.0
    bounded = Sample(pos, np.zeros((n, 3 * dim - 3)), (10.0,) * dim, periodic=False)
    periodic = Sample(pos, np.zeros((n, 3 * dim - 3)), (10.0,) * dim)
    for sample in (bounded, periodic):
        net = BalancedNetwork(sample)
        c = net.draw_contacts(rng)
        scale = np.sqrt(np.mean(c.force**2))
        assert np.abs(net_forces(n, c)[net.interior]).max() < 1e-7 * scale
        # central: the force along the bond
        bond = c.branch_i - c.branch_j
        cross = np.linalg.norm(c.force - np.sum(c.force * bond, 1)[:, None] * bond / np.sum(bond**2, 1)[:, None], axis=1)
        assert cross.max() < 1e-12 * scale
        # a Delaunay network: about d (d + 1) neighbours per particle
        assert 2.5 * dim < 2 * len(c) / n < 2 * dim * (dim + 1)
    assert net.interior.all()  # periodic: no boundary
    assert 0.05 < 1 - BalancedNetwork(bounded).interior.mean() < 0.5  # bounded: the hull and its neighbours


def test_periodic_ceiling_is_one_at_small_q():
    # exact discrete balance: the estimator sees a balanced field up to |q| a ~ 1 (the particle
    # sum's divergence departs from the force balance at O((q b)^2) beyond)
    rng = np.random.default_rng(0)
    L = 32
    grid = np.stack(np.meshgrid(np.arange(L) + 0.5, np.arange(L) + 0.5, indexing="ij"), -1).reshape(-1, 2)
    s = Sample(np.mod(grid + 0.3 * rng.normal(size=grid.shape), L), np.zeros((L * L, 3)), (L, L))
    fs = _measured_split([BalancedNetwork(s).draw(rng) for _ in range(3)], n_modes=32)
    centres = 0.5 * (fs.edges[:-1] + fs.edges[1:])
    assert np.all(fs.ratio[centres <= 1.0] > 0.995)
    assert np.all(fs.ratio[centres > 2.5] < fs.ratio[centres <= 1.0].min())


# ------------------------------------------------------------------ the geometry's band
def _disc(seed, stress_seed):
    rng = np.random.default_rng(seed)
    N = 2500
    r = 24.0 * np.sqrt(rng.random(N))
    t = 2 * np.pi * rng.random(N)
    pos = 25.0 + np.stack([r * np.cos(t), r * np.sin(t)], axis=1)
    stress = np.random.default_rng(stress_seed).normal(size=(N, 3))
    return Sample(pos, stress, (50.0, 50.0), periodic=False, areas=np.full(N, np.pi * 24.0**2 / N))


def test_geometry_band_depends_on_the_geometry_alone():
    options = dict(eps=1e-9, mean="field", window="hann", finufft_opts={"nthreads": 1})
    analysis = {"n_modes": 48}
    band, record = geometry_band(_disc(0, 1), analysis, options)
    again, record2 = geometry_band(_disc(0, 2), analysis, options)  # other stresses, same particles
    assert band == again and record == record2
    lo, hi = band
    assert lo >= record["main_lobe_qa"] - 1e-12 and hi <= QA_MAX + 1e-12
    shells = record["ceiling"]
    inside = [c for c in shells if c["qa_low"] >= lo - 1e-12 and c["qa_high"] <= hi + 1e-12]
    assert inside and all(c["ceiling"] >= record["threshold"] for c in inside)
    assert record["threshold"] == pytest.approx(record["fraction"] * max(c["ceiling"] for c in shells if c["qa_low"] >= lo - 1e-12))
    # the band is the run of passing shells around the peak: the shells just outside it fail (or it ends)
    for edge, side in ((hi, "qa_low"), (lo, "qa_high")):
        beside = [c for c in shells if abs(c[side] - edge) < 1e-9 and c["qa_low"] >= record["main_lobe_qa"] - 1e-12]
        assert not beside or beside[0]["ceiling"] < record["threshold"]
