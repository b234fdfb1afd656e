"""The 3D estimator: transform, stored half grid, known answers, profiles on the sphere and planes, force balance."""

from __future__ import annotations

import re

import numpy as np
import pytest
from corr_helpers import (
    beltrami_amplitude,
    fft_wavevectors_3d,
    field_sample_3d,
    grid_positions_3d,
    theory_amplitude_3d,
)

from stresscorr import Box, Sample
from stresscorr.correlation import StressCorrelation, direct_sum
from stresscorr.correlation.modes import mode_layout
from stresscorr.correlation.profiles import (
    PlanarBinning,
    SphericalBinning,
    force_balance_sums,
    force_balance_terms,
    plane_axes,
)
from stresscorr.theory import ElasticTensor3D, stress_correlations
from stresscorr.theory.notation import notation

ONE = {"nthreads": 1}
NT = notation(3)


def stored_order(C: np.ndarray) -> np.ndarray:
    """A ``(..., 6, 6)`` map in the storage order ``(..., 21)``."""
    return np.stack([C[..., a, b] for a, b in NT.correlation_pairs], axis=-1)


def nyquist_mask(m: int) -> np.ndarray:
    """Estimator-grid modes with a component -M/2 (even M): zero in the synthetic fields."""
    mask = np.zeros((m, m, m), dtype=bool)
    if m % 2 == 0:
        for axis in range(3):
            index = [slice(None)] * 3
            index[axis] = 0
            mask[tuple(index)] = True
    return mask


def white_sample(rng, n=400, box=(6.0, 7.0, 8.0), cov_root=None) -> Sample:
    pos = rng.uniform(0.0, 1.0, (n, 3)) * box
    root = np.eye(6) if cov_root is None else cov_root
    return Sample(pos, rng.standard_normal((n, 6)) @ root.T, box)


# ---------------------------------------------------------------------------- the transform and the stored half grid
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


@pytest.mark.parametrize("m", [4, 5, 6])
def test_hermitian_layout(m):
    layout = mode_layout(m, 3, "hermitian")
    c = m // 2
    extra = (m // 2 - 1) * (2 * m - 1) if m % 2 == 0 else 0
    assert layout.n_stored == (c + 1) * m * m + extra
    assert layout.multiplicity().sum() == m**3 and set(np.unique(layout.multiplicity())) <= {1, 2}
    # every mode reads the row of itself or of its mirror -q
    idx = np.array(np.unravel_index(np.arange(m**3), layout.shape)).T - c  # mode numbers
    first = np.full(layout.n_stored, -1)
    for flat, row in enumerate(layout.rows):
        if first[row] < 0:
            first[row] = flat
    owner = idx[first[layout.rows]]
    assert np.all(np.all(owner == idx, axis=1) | np.all(owner == -idx, axis=1))
    assert layout.rows[layout.zero_row] == layout.zero_row
    # a map with C(q) = C(-q) round trips through storage
    rng = np.random.default_rng(0)
    full = rng.normal(size=(m,) * 3 + (2,))
    stored = np.empty((layout.n_stored, 2))
    stored[layout.rows] = full.reshape(-1, 2)  # the last writer of a row wins: -q for mirrored rows
    back = layout.expand(stored)
    np.testing.assert_array_equal(layout.gather(stored, np.arange(m**3)), back.reshape(-1, 2))
    assert mode_layout(m, 2, "full").n_stored == m * m and mode_layout(m, 3, "hermitian") is layout


def test_memory_layout_of_the_statistics():
    """21 independent components, about half the modes: what keeps M = 128 under 2 GB."""
    rng = np.random.default_rng(3)
    est = StressCorrelation(8, band=None, finufft_opts=ONE).compute(white_sample(rng))
    assert est._map.shape == (5 * 64 + 3 * 15, 21)
    assert est._last_map.shape == est._map.shape


# ---------------------------------------------------------------------------- known answers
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


@pytest.fixture(scope="module")
def cubic_ensemble():
    """Gaussian transverse fields with C = theory.stress_correlations(cubic, g), and their estimator."""
    n, box, g = 8, (8.0, 8.0, 8.0), 1.3
    tensor = ElasticTensor3D.cubic(5.0, 1.5, 0.6)  # Zener ratio 0.34: far from isotropic
    A = theory_amplitude_3d(tensor, n, box, g)
    rng = np.random.default_rng(1)
    est = StressCorrelation(n, band=(0.0, 2.3), n_polar=6, n_azimuth=8, n_theta=8, rings=(1.5,), ring_half_width=0.3, finufft_opts=ONE)
    samples = [field_sample_3d(A, n, box, rng) for _ in range(12)]
    per_sample = []
    for s in samples:
        est.compute(s, reset=False)
        per_sample.append(est.last_sample_map)
    theory = stress_correlations(tensor, est.qx, est.qy, est.qz, g=g)
    theory[nyquist_mask(n)] = 0.0
    return est, theory, np.array(per_sample), g


def test_divergence_free_theory_fields_recovered_within_their_statistics(cubic_ensemble):
    est, theory, per_sample, g = cubic_ensemble
    assert est.n_samples == 12
    mean, se = est.mean, est.stderr
    ok = se > 0
    chi2 = np.sum((mean - theory)[ok] ** 2) / np.sum(se[ok] ** 2)
    assert 0.85 < chi2 < 1.2, chi2
    # the amplitude, fitted sample by sample: g within three standard errors
    fits = per_sample.reshape(len(per_sample), -1) @ theory.ravel() / np.sum(theory * theory)
    g_hat, g_err = g * fits.mean(), g * fits.std(ddof=1) / np.sqrt(fits.size)
    assert abs(g_hat - g) < 3 * g_err and g_err < 0.03 * g
    assert abs(est.force_balance.value) < 1e-12  # transverse on the grid, to rounding


def test_spherical_and_planar_profiles_follow_the_theory(cubic_ensemble):
    est, theory, _, g = cubic_ensemble
    prof = est.angular_profile()
    assert prof.values["xxxx"].shape == (6, 8) and prof.counts.sum() > 0 and len(prof.values) == 21
    sphere = SphericalBinning(est.wavevectors, est._spacing, est.band, 6, 8)
    binned = sphere.apply_map(stored_order(theory))
    np.testing.assert_array_equal(sphere.counts, prof.counts)
    z = np.array([(prof.values[k] - binned[..., i]) / prof.stderr[k] for i, k in enumerate(NT.correlation_names)])
    z = z[np.isfinite(z)]
    assert np.mean(z**2) < 1.5 and np.mean(np.abs(z) > 4) < 0.01
    cuts = est.planar_cuts()
    assert set(cuts) == {(0.0, 0.0, 1.0), (1.0, 1.0, 0.0), (1.0, 1.0, 1.0)}
    for normal, cut in cuts.items():
        plane = PlanarBinning(est.wavevectors, est._spacing, est.band, 8, np.asarray(normal), np.pi / 8.0)
        expected = plane.apply_map(stored_order(theory))
        for i, k in enumerate(NT.correlation_names):
            good = np.isfinite(cut.stderr[k]) & (cut.stderr[k] > 0)
            assert np.all(np.abs(cut.values[k] - expected[:, i])[good] < 5 * cut.stderr[k][good] + 1e-12)
    shell = est.q_cuts()[1.5]
    assert shell.values["zzzz"].shape == (6, 8) and shell.qa_range == pytest.approx((1.2, 1.8))
    normed = est.angular_profile(normalized=True)
    assert np.nanmax(normed["xxxx"]) == pytest.approx(1.0) and normed.scale == pytest.approx(np.nanmax(prof["xxxx"]))


def test_force_balance_longitudinal_and_pressure_fields():
    n, box = 6, (6.0, 6.0, 6.0)
    q, nyq = fft_wavevectors_3d(n, box)
    vec = np.stack(q, axis=-1)
    q2 = np.sum(vec * vec, axis=-1)
    hat = np.zeros_like(vec)
    hat[q2 > 0] = vec[q2 > 0] / np.sqrt(q2[q2 > 0])[:, None]
    longitudinal = np.zeros((n, n, n, 6, 6))
    longitudinal[..., 0] = np.stack([hat[..., i] * hat[..., j] for i, j in NT.pairs], axis=-1)
    longitudinal[nyq] = 0.0
    rng = np.random.default_rng(2)
    est = StressCorrelation(n, band=(0.0, 2.0), planes=(), finufft_opts=ONE).compute(field_sample_3d(longitudinal, n, box, rng))
    assert est.force_balance.value == pytest.approx(1.0, rel=1e-12)
    pressure = Sample(grid_positions_3d(n, box), np.outer(rng.normal(size=n**3), [1, 1, 1, 0, 0, 0]), box)
    assert est.compute(pressure).force_balance.value == pytest.approx(1 / 3, rel=1e-12)
    centres, spectrum = est.force_balance_spectrum()
    assert centres.size == spectrum.size and np.allclose(spectrum[np.isfinite(spectrum)], 1 / 3, rtol=1e-12)


def test_force_balance_terms_reduce_to_the_2d_formula():
    rng = np.random.default_rng(4)
    qx, qy = rng.normal(size=(2, 7, 7))
    map6 = rng.normal(size=(7, 7, 6))
    mask = rng.uniform(size=(7, 7)) < 0.6
    num, den = force_balance_terms((qx[mask], qy[mask]), map6[mask])
    np.testing.assert_allclose((num.sum(), den.sum()), force_balance_sums(qx, qy, map6, mask), rtol=1e-12)


# ---------------------------------------------------------------------------- geometry of the profiles
def test_planes_and_their_axes_in_a_cubic_box():
    n, u, v = plane_axes((0, 0, 1))
    np.testing.assert_array_equal(u, [1, 0, 0])
    np.testing.assert_allclose(v, [0, 1, 0])
    n, u, v = plane_axes((1, 1, 0))
    np.testing.assert_allclose(u, [0, 0, 1])
    np.testing.assert_allclose(v, np.array([1, -1, 0]) / np.sqrt(2))
    body = np.array([1, -1, 1]) / np.sqrt(3)  # a body diagonal in the (110) plane
    assert np.degrees(np.arctan2(body @ v, body @ u)) == pytest.approx(54.7356, abs=1e-4)
    n, u, v = plane_axes((1, 1, 1))
    np.testing.assert_allclose(u, np.array([2, -1, -1]) / np.sqrt(6))
    np.testing.assert_allclose(v, np.array([0, 1, -1]) / np.sqrt(2))
    L, m = 5.0, 9
    q = tuple(np.meshgrid(*(2 * np.pi * np.arange(-(m // 2), (m + 1) // 2) / L,) * 3, indexing="ij"))
    for normal in ((0, 0, 1), (1, 1, 0), (1, 1, 1)):
        plane = PlanarBinning(q, 1.0, (0.0, 4.0), 12, np.asarray(normal, float), np.pi / L)
        vec = np.stack([c.reshape(-1)[plane.modes] for c in q], axis=1)
        assert plane.modes.size >= 18 and np.max(np.abs(vec @ np.asarray(normal, float))) < 1e-12  # exactly in the plane
    sphere = SphericalBinning(q, 1.0, (0.0, 4.0), 9, 12)
    qa = np.sqrt(sum(c * c for c in q)).reshape(-1)
    assert sphere.counts.sum() == np.sum((qa > 0) & (qa <= 4.0))
    # the poles of the sphere: q along +z in the first polar bin, -z in the last
    zp = np.flatnonzero((q[0].ravel() == 0) & (q[1].ravel() == 0) & (q[2].ravel() > 0) & (qa <= 4))
    rows = np.searchsorted(sphere.modes, zp)
    assert np.all(sphere.index[rows] // 12 == 0)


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
