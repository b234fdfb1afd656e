"""StressCorrelation in 2D and 3D: known answers by construction, normalisation, statistics, options."""

import re

import numpy as np
import pytest
from corr_helpers import (
    beltrami_amplitude,
    field_sample,
    field_sample_3d,
    grid_positions,
    stored_order,
    transverse_amplitude,
    white_sample,
)

from stresscorr import Box, Sample
from stresscorr.correlation import AngularBinning, NotComputedError, StressCorrelation, direct_sum, wavevectors
from stresscorr.correlation.profiles import NAMES
from stresscorr.theory import COMPONENTS, ElasticTensor, stress_correlations
from stresscorr.theory.notation import notation

ONE = {"nthreads": 1}
NT = notation(3)

N_GRID = 32
BOX = (32.0, 32.0)  # a = 1


def _theory_map6(tensor, box, m, g=1.0):
    c = stress_correlations(tensor, np.stack(wavevectors(box, m), axis=-1), g=g)
    return np.stack([c[..., i, j] for i, j in COMPONENTS.values()], axis=-1)


@pytest.mark.parametrize(
    "tensor", [ElasticTensor.isotropic(3.0, 1.0), ElasticTensor.square(2.0, 1.5, 0.4)], ids=["isotropic", "square"]
)
def test_gaussian_transverse_field_recovers_theory(tensor):
    rng = np.random.default_rng(2)
    g = 2.5
    amp = transverse_amplitude(tensor, N_GRID, BOX, g=g)
    est = StressCorrelation(N_GRID, band=(0.0, 2.9), n_theta=12)
    n_samples = 16
    for k in range(n_samples):
        est.compute(field_sample(amp, N_GRID, BOX, rng), reset=(k == 0))
    assert est.n_samples == n_samples
    theory6 = _theory_map6(tensor, BOX, N_GRID, g=g)
    qx, qy = est.qx, est.qy
    binning = AngularBinning(qx, qy, 1.0, (0.0, 2.9), 12)
    # prefactor: band sum of C_xxxx over theory; q and -q are one mode of a real field
    t = theory6[binning.mask, 0]
    measured = est.mean[..., 0, 0][binning.mask]
    ratio = measured.sum() / t.sum()
    sigma = np.sqrt(2 * np.sum(t**2) / n_samples) / t.sum()
    assert abs(ratio - 1) < 4 * sigma
    # shape: binned profile against the theory binned the same way, in units of its stderr
    prof = est.angular_profile()
    expected = binning.apply(theory6)
    z = np.stack([(prof.values[n] - expected[:, k]) / prof.stderr[n] for k, n in enumerate(NAMES)])
    assert np.mean(z**2) < 3.0 and np.max(np.abs(z)) < 6.0
    # the other tensor's prediction is rejected by the same data (the test can fail)
    other = ElasticTensor.square(2.0, 1.5, 0.4) if tensor.is_isotropic else ElasticTensor.isotropic(3.0, 1.0)
    wrong = binning.apply(_theory_map6(other, BOX, N_GRID, g=g))
    z_wrong = np.stack([(prof.values[n] - wrong[:, k]) / prof.stderr[n] for k, n in enumerate(NAMES)])
    assert np.mean(z_wrong**2) > 10
    # transverse field: force balance ratio is zero up to the transform's accuracy
    assert est.force_balance.value < 1e-12


def test_white_noise_is_flat_at_the_known_level():
    rng = np.random.default_rng(5)
    n, box = 3000, (20.0, 20.0)
    chol = np.array([[1.0, 0.0, 0.0], [0.5, 0.8, 0.0], [-0.3, 0.2, 0.6]])
    sigma = chol @ chol.T
    est = StressCorrelation(24)
    for k in range(4):
        s = Sample(rng.uniform(0, 20, (n, 2)), rng.standard_normal((n, 3)) @ chol.T, box)
        est.compute(s, reset=(k == 0))
    level = box[0] * box[1] / n * sigma
    c = est.mean.reshape(-1, 3, 3)
    nonzero = np.ones(c.shape[0], bool)
    nonzero[(24 // 2) * 24 + 24 // 2] = False
    c = c[nonzero]
    n_indep = c.shape[0] * 4 / 2
    err = c.std(axis=0) / np.sqrt(n_indep)
    assert np.all(np.abs(c.mean(axis=0) - level) < 5 * err)
    # flat: low-q and high-q halves agree
    q = np.hypot(est.qx, est.qy).ravel()[nonzero]
    lo, hi = c[q < np.median(q)].mean(axis=0), c[q >= np.median(q)].mean(axis=0)
    assert np.all(np.abs(lo - hi) < 5 * 2 * err)  # each half has sqrt(2) x err, the difference 2 x err
    fb = est.force_balance
    assert abs(fb.value - 0.5) < 5 * fb.stderr + 0.02


def test_single_fourier_mode_gives_its_amplitude():
    n, box = 16, (8.0, 12.0)
    r = grid_positions(n, box)
    q0 = 2 * np.pi * np.array([2 / box[0], -3 / box[1]])
    q1 = 2 * np.pi * np.array([-1 / box[0], 5 / box[1]])
    a0, a1 = 1.7, 0.6
    stress = np.zeros((n * n, 3))
    stress[:, 0] = a0 * np.cos(r @ q0)
    stress[:, 2] = a1 * np.sin(r @ q1)
    est = StressCorrelation(n, eps=1e-12, band=None).compute(Sample(r, stress, box))
    area = box[0] * box[1]
    expect = np.zeros((n, n, 3, 3))
    for q, comp, amp in ((q0, 0, a0), (q1, 2, a1)):
        for sign in (1, -1):
            hit = np.isclose(est.qx, sign * q[0]) & np.isclose(est.qy, sign * q[1])
            assert hit.sum() == 1
            expect[hit, comp, comp] = amp**2 * area / 4
    np.testing.assert_allclose(est.mean, expect, atol=1e-9 * a0**2 * area)


def test_mean_particle_differs_by_mean_times_area_density():
    rng = np.random.default_rng(2)
    n, box = 500, (10.0, 10.0)
    r = rng.uniform(0, 10, (n, 2))
    areas = rng.uniform(0.1, 0.3, n)
    stress = rng.normal(size=(n, 3)) + np.array([-3.0, -2.0, 0.5])
    s = Sample(r, stress, box, areas=areas)
    f_field = StressCorrelation(12, mean="field", eps=1e-12).fourier_stress(s)
    f_part = StressCorrelation(12, mean="particle", eps=1e-12).fourier_stress(s)
    qx, qy = wavevectors(box, 12)
    rho = direct_sum(r, areas, qx, qy)[0]
    np.testing.assert_allclose(f_field - f_part, s.mean_stress()[:, None, None] * rho, atol=1e-9 * n * 3)


def test_uniform_stress_on_an_ideal_gas():
    # mean="particle" removes it entirely; mean="field" keeps sigma0 sigma0^T x density noise = (A/N)
    rng = np.random.default_rng(4)
    n, box = 2000, (15.0, 15.0)
    sigma0 = np.array([-2.0, -1.0, 0.3])
    est_f, est_p = StressCorrelation(16, mean="field", band=None), StressCorrelation(16, mean="particle", band=None)
    for k in range(3):
        s = Sample(rng.uniform(0, 15, (n, 2)), np.tile(sigma0, (n, 1)), box)
        est_f.compute(s, reset=(k == 0))
        est_p.compute(s, reset=(k == 0))
    assert np.max(np.abs(est_p.mean)) < 1e-20
    c = est_f.mean.reshape(-1, 3, 3).sum(axis=0) / (16 * 16 - 1)
    np.testing.assert_allclose(c, np.outer(sigma0, sigma0) * box[0] * box[1] / n, rtol=0.08)


def test_streaming_statistics_equal_numpy_and_merge():
    rng = np.random.default_rng(8)
    box = (6.0, 6.0)
    samples = [Sample(rng.uniform(0, 6, (300, 2)), rng.normal(size=(300, 3)), box) for _ in range(5)]
    kw = dict(band=(0.0, 1.5), rings=(1.0,), ring_half_width=0.2, n_theta=8)
    full = StressCorrelation(16, **kw)
    for k, s in enumerate(samples):
        full.compute(s, reset=(k == 0))
    maps = np.stack([full.sample_map(s) for s in samples])
    np.testing.assert_allclose(full.mean, maps.mean(axis=0), rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(full.stderr, maps.std(axis=0, ddof=1) / np.sqrt(5), rtol=1e-9, atol=1e-14)
    a, b = StressCorrelation(16, **kw), StressCorrelation(16, **kw)
    for k, s in enumerate(samples[:2]):
        a.compute(s, reset=(k == 0))
    for k, s in enumerate(samples[2:]):
        b.compute(s, reset=(k == 0))
    a.merge(b)
    assert a.n_samples == 5
    np.testing.assert_allclose(a.mean, full.mean, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(a.stderr, full.stderr, rtol=1e-9, atol=1e-14)
    pa, pf = a.angular_profile(), full.angular_profile()
    for name in NAMES:
        np.testing.assert_allclose(pa.stderr[name], pf.stderr[name], rtol=1e-9)
        np.testing.assert_allclose(pa[name], pf[name], rtol=1e-12)
    np.testing.assert_allclose(a.q_cuts()[1.0]["xyxy"], full.q_cuts()[1.0]["xyxy"], rtol=1e-12)
    assert a.force_balance.value == pytest.approx(full.force_balance.value, rel=1e-12)
    # the band profile is the binned mean map (same box and N for all samples)
    binning = AngularBinning(full.qx, full.qy, samples[0].spacing, (0.0, 1.5), 8)
    mean6 = np.stack([full.mean[..., i, j] for i, j in COMPONENTS.values()], axis=-1)
    np.testing.assert_allclose(binning.apply(mean6)[:, 3], pf["xxyy"], rtol=1e-10)


def test_results_before_compute_and_bad_options():
    est = StressCorrelation(8)
    assert est.n_samples == 0
    for name in ("mean", "stderr", "qx", "qy", "force_balance"):
        with pytest.raises(NotComputedError, match=r"call compute\(\) first"):
            getattr(est, name)
    with pytest.raises(NotComputedError, match=r"call compute\(\) first"):
        est.angular_profile()
    with pytest.raises(ValueError, match=r"mean must be one of 'field', 'particle', got 'global'"):
        StressCorrelation(8, mean="global")
    with pytest.raises(ValueError, match=r"source must be one of 'particles', 'bonds', got 'contacts'"):
        StressCorrelation(8, source="contacts")
    with pytest.raises(ValueError, match=r"unknown window 'hamming'; choose None or one of 'hann', 'tukey'"):
        StressCorrelation(8, window="hamming")
    with pytest.raises(ValueError, match=r"the 'hann' window takes no parameter, got \('hann', 0.5\)"):
        StressCorrelation(8, window=("hann", 0.5))
    with pytest.raises(ValueError, match=r"alpha must lie in \(0, 1\], got 2.0"):
        StressCorrelation(8, window=("tukey", 2.0))
    with pytest.raises(ValueError, match=r"band must satisfy 0 <= qa_min < qa_max \(finite\), got \(1.0, 0.5\)"):
        StressCorrelation(8, band=(1.0, 0.5))
    with pytest.raises(ValueError, match="n_theta must be an integer >= 1, got 0"):
        StressCorrelation(8, n_theta=0)
    with pytest.raises(ValueError, match=r"ring \|q\| a values must be finite and > 0, got -1.0"):
        StressCorrelation(8, rings=(0.5, -1.0))


def test_compute_errors():
    rng = np.random.default_rng(0)
    s = Sample(rng.uniform(0, 10, (1000, 2)), rng.normal(size=(1000, 3)), (10.0, 10.0))
    with pytest.raises(ValueError, match=r"reach \|q\| a = 1 but n_modes=8 covers only"):
        StressCorrelation(8).compute(s)
    with pytest.raises(TypeError, match="sample must be a stresscorr.Sample, got dict"):
        StressCorrelation(8).compute({})
    est = StressCorrelation(16, band=None).compute(s)
    other = Sample(rng.uniform(0, 11, (1000, 2)), rng.normal(size=(1000, 3)), (11.0, 11.0))
    with pytest.raises(ValueError, match=r"differs from the ensemble's box \(10.0, 10.0\)"):
        est.compute(other, reset=False)
    refused = Sample(rng.uniform(0, 10, (4000, 2)), rng.normal(size=(4000, 3)), (10.0, 10.0))
    est_band = StressCorrelation(16).compute(s)
    before = est_band.angular_profile()["xxxx"].copy()
    with pytest.raises(ValueError, match="reach"):
        est_band.compute(refused, reset=True)  # a refused sample leaves the ensemble as it was
    assert est_band.n_samples == 1
    np.testing.assert_array_equal(est_band.angular_profile()["xxxx"], before)
    est.compute(other)  # reset=True starts a new ensemble
    assert est.box == (11.0, 11.0)
    with pytest.raises(ValueError, match="source='bonds' needs a sample with contacts"):
        StressCorrelation(16, source="bonds", band=None).compute(s)
    with pytest.raises(ValueError, match="cannot merge estimators with different settings"):
        StressCorrelation(16).merge(StressCorrelation(16, mean="particle"))
    with pytest.raises(ValueError, match="no angular profile: the estimator was built with band=None"):
        est.angular_profile()


def test_translation_invariance_and_rotation_covariance():
    rng = np.random.default_rng(6)
    n, L, m = 400, 8.0, 15  # odd M: the grid is symmetric under q -> R q
    r = rng.uniform(0, L, (n, 2))
    stress = rng.normal(size=(n, 3))
    est = StressCorrelation(m, eps=1e-12, band=None)
    base = est.compute(Sample(r, stress, (L, L))).mean
    shifted = np.mod(r + np.array([2.7, -1.3]), L)
    np.testing.assert_allclose(est.compute(Sample(shifted, stress, (L, L))).mean, base, atol=1e-9 * np.abs(base).max())
    # rotate by 90 degrees: r' = (-y, x), sigma' = R sigma R^T = (yy, xx, -xy); C'(R q) = R C(q) R^T
    rot = np.mod(np.stack([-r[:, 1], r[:, 0]], axis=1), L)
    rot_stress = np.stack([stress[:, 1], stress[:, 0], -stress[:, 2]], axis=1)
    c_rot = est.compute(Sample(rot, rot_stress, (L, L))).mean
    # grid index of R q = (-m_q, n_q): i' = M - 1 - j, j' = i
    expected = np.empty_like(base)
    perm = np.array([1, 0, 2])
    sign = np.array([1.0, 1.0, -1.0])
    for i in range(m):
        for j in range(m):
            expected[m - 1 - j, i] = base[i, j][np.ix_(perm, perm)] * np.outer(sign, sign)
    np.testing.assert_allclose(c_rot, expected, atol=1e-9 * np.abs(base).max())


def test_last_sample_map_is_the_sample_map():
    rng = np.random.default_rng(3)
    from stresscorr import Sample
    from stresscorr.correlation import StressCorrelation

    est = StressCorrelation(16, band=None, finufft_opts={"nthreads": 1})
    samples = [Sample(rng.uniform(0, 10, (50, 2)), rng.normal(size=(50, 3)), (10.0, 10.0)) for _ in range(2)]
    for s in samples:
        est.compute(s, reset=False)
    np.testing.assert_array_equal(est.last_sample_map, est.sample_map(samples[-1]))


# ---------------------------------------------------------------------------- 3D: the transform and the stored half grid
@pytest.mark.parametrize("m", [5, 6])
def test_map_equals_the_direct_sum(m):
    """Odd and even grids: the hermitian storage gives every mode, C = Re F F^* / V, q = 0 set to 0."""
    rng = np.random.default_rng(m)
    box = Box((3.0, 4.0, 5.0), origin=(1.0, -2.0, 0.5))
    pos = box.wrap(rng.uniform(-5, 5, (60, 3)))
    s = Sample(pos, rng.normal(size=(60, 6)), box, volumes=rng.uniform(0.5, 1.5, 60))
    est = StressCorrelation(m, eps=1e-12, band=None, finufft_opts=ONE).compute(s)
    q = est.wavevectors
    assert est.dim == 3 and all(c.shape == (m, m, m) for c in q) and est.qz.shape == (m, m, m)
    F = direct_sum(s.positions, s.volumes[:, None] * s.stress, *q)
    ref = np.einsum("a...,b...->...ab", F, F.conj()).real / box.volume
    ref[(m // 2,) * 3] = 0.0
    np.testing.assert_allclose(est.mean, ref, rtol=1e-10, atol=1e-10 * np.abs(ref).max())
    np.testing.assert_array_equal(est.last_sample_map, est.mean)
    np.testing.assert_array_equal(est.sample_map(s), est.mean)
    assert est.mean.shape == est.stderr.shape == (m, m, m, 6, 6) and np.all(np.isnan(est.stderr))
    np.testing.assert_allclose(est.fourier_stress(s), F, rtol=1e-10, atol=1e-10 * np.abs(F).max())
    mean, stderr = est.component("xzxy")
    np.testing.assert_array_equal(mean, est.mean[..., 4, 5])
    modes = np.array([0, 7, m**3 - 1, (m**3) // 2])
    full = stored_order(est.mean).reshape(-1, 21)
    np.testing.assert_array_equal(est.correlations_at(modes), full[modes])
    np.testing.assert_array_equal(est.correlations_at(modes, of="last"), full[modes])
    assert np.all(np.isnan(est.correlations_at(modes, of="stderr")))
    with pytest.raises(ValueError, match=re.escape(f"modes must be a 1-D array of flat grid indices in [0, {m**3})")):
        est.correlations_at(np.array([m**3]))
    assert est.correlation_names == NT.correlation_names and len(est.correlation_names) == 21

# ---------------------------------------------------------------------------- 3D: known answers
def test_white_noise_is_the_flat_v_over_n_sigma():
    rng = np.random.default_rng(11)
    root = np.tril(rng.normal(size=(6, 6))) + 2 * np.eye(6)
    sigma = root @ root.T
    box, n = (6.0, 7.0, 8.0), 400
    est = StressCorrelation(7, band=(0.0, 2.0), n_polar=4, n_azimuth=4, planes=(), finufft_opts=ONE)
    averages = []
    samples = [white_sample(rng, n, box, root) for _ in range(12)]
    for s in samples:
        est.compute(s, reset=False)
        per_mode = est.last_sample_map.reshape(-1, 6, 6)
        averages.append(np.delete(per_mode, (7**3) // 2, axis=0).mean(axis=0))  # all modes but q = 0
    averages = np.array(averages)
    flat = np.prod(box) / n * sigma
    mean, sem = averages.mean(axis=0), averages.std(axis=0, ddof=1) / np.sqrt(len(averages))
    z = (mean - flat) / sem
    assert np.all(np.abs(z) < 4), z
    np.testing.assert_allclose(np.diag(mean), np.diag(flat), rtol=0.05)
    # white noise of any covariance: R = 1/d = 1/3 on a band of cubic symmetry (here nearly)
    assert est.force_balance.value == pytest.approx(1 / 3, abs=0.03)

def test_divergence_free_beltrami_fields_recovered():
    """sigma = curl curl Phi with white Phi: exactly force balanced, C = (V/N) G G^T (no theory used)."""
    n, box = 6, (6.0, 6.0, 6.0)
    G = beltrami_amplitude(n, box)
    rng = np.random.default_rng(5)
    est = StressCorrelation(n, band=(0.0, 2.0), planes=(), n_polar=3, n_azimuth=4, finufft_opts=ONE)
    for _ in range(16):
        est.compute(field_sample_3d(G, n, box, rng), reset=False)
    assert abs(est.force_balance.value) < 1e-12
    expected_fft = np.prod(box) / n**3 * np.einsum("...ab,...cb->...ac", G, G)
    expected = np.fft.fftshift(expected_fft, axes=(0, 1, 2))  # FFT order -> the estimator's grid
    mean, se = est.mean, est.stderr
    ok = se > 0
    chi2 = np.sum((mean - expected)[ok] ** 2) / np.sum(se[ok] ** 2)
    assert 0.8 < chi2 < 1.25, chi2
    assert np.sum((mean - 1.2 * expected)[ok] ** 2) / np.sum(se[ok] ** 2) > chi2 + 0.2  # the test has power

# ---------------------------------------------------------------------------- ensembles, dimensions and errors
def test_streamed_statistics_merge_and_dimensions():
    rng = np.random.default_rng(8)
    samples = [white_sample(rng) for _ in range(4)]
    kw = dict(band=(0.0, 1.5), rings=(1.0,), finufft_opts=ONE)
    whole = StressCorrelation(7, **kw)
    for s in samples:
        whole.compute(s, reset=False)
    a, b = StressCorrelation(7, **kw), StressCorrelation(7, **kw)
    for s in samples[:1]:
        a.compute(s, reset=False)
    for s in samples[1:]:
        b.compute(s, reset=False)
    a.merge(b)
    np.testing.assert_allclose(a.mean, whole.mean, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(a.stderr, whole.stderr, rtol=1e-9)
    assert a.force_balance.value == pytest.approx(whole.force_balance.value, rel=1e-12)
    np.testing.assert_allclose(a.planar_cuts()[(1, 1, 1)]["xyxy"], whole.planar_cuts()[(1, 1, 1)]["xyxy"], rtol=1e-12)
    fresh = StressCorrelation(7, **kw).merge(whole)
    assert fresh.dim == 3 and fresh.n_samples == 4
    two_d = Sample(rng.uniform(0, 5, (30, 2)), rng.normal(size=(30, 3)), (5.0, 5.0))
    with pytest.raises(ValueError, match=re.escape("this estimator holds 3D samples, got a 2D sample; use one estimator per dimension (or reset=True)")):
        whole.compute(two_d, reset=False)
    assert whole.n_samples == 4  # refused: unchanged
    other = StressCorrelation(7, **kw).compute(two_d)
    with pytest.raises(ValueError, match="cannot merge estimators of 2D samples into one of 3D samples"):
        whole.merge(other)
    with pytest.raises(ValueError, match="a 2D ensemble has no qz"):
        other.qz
    with pytest.raises(ValueError, match=re.escape("planar cuts are 3D: this ensemble is 2D")):
        other.planar_cuts()
    whole.compute(two_d)  # reset: a 2D ensemble now
    assert whole.dim == 2 and whole.mean.shape == (7, 7, 3, 3)

@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(planes=((0, 0, 0),)), "each plane normal must be a finite non-zero 3-vector, got (0.0, 0.0, 0.0)"),
        (dict(planes=((1, 1),)), "each plane normal must be a finite non-zero 3-vector, got (1.0, 1.0)"),
        (dict(planes=((1, 1, 0), (2, 2, 0))), "planes must be distinct directions"),
        (dict(planes=(("a", 1, 0),)), "planes must be a sequence of 3-vectors (plane normals)"),
        (dict(n_polar=0), "n_polar must be an integer >= 1, got 0"),
    ],
)
def test_options_refused_before_any_work(kwargs, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        StressCorrelation(8, **kwargs)

def test_component_names_and_too_large_3d_grids():
    rng = np.random.default_rng(1)
    est = StressCorrelation(6, band=None, finufft_opts=ONE).compute(white_sample(rng))
    with pytest.raises(ValueError, match="unknown component 'xxzx'; choose one of xxxx, yyyy, zzzz, yzyz"):
        est.component("xxzx")  # xz, not zx
    big = StressCorrelation(1025, band=None)
    with pytest.raises(ValueError, match=re.escape("n_modes must be <= 1024 for a 3D box, got 1025 (finufft's fine grid alone")):
        big.compute(white_sample(rng))
    assert big.n_samples == 0

def test_the_2d_estimator_reads_the_same_way():
    rng = np.random.default_rng(9)
    samples = [Sample(rng.uniform(0, 6, (80, 2)), rng.normal(size=(80, 3)), (6.0, 6.0)) for _ in range(3)]
    est = StressCorrelation(9, band=None, finufft_opts=ONE)
    for s in samples:
        est.compute(s, reset=False)
    names = notation(2).correlation_names
    assert est.dim == 2 and est.correlation_names == names
    modes = np.flatnonzero(rng.uniform(size=81) < 0.3)
    mean6 = np.stack([est.mean[..., a, b] for a, b in notation(2).correlation_pairs], axis=-1).reshape(-1, 6)
    np.testing.assert_array_equal(est.correlations_at(modes), mean6[modes])
    np.testing.assert_array_equal(est.component("xxxy")[0], est.mean[..., 0, 2])
    np.testing.assert_array_equal(est.component("xxxy")[1], est.stderr[..., 0, 2])
