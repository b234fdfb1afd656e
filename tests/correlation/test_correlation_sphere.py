"""The 3D reductions of the estimator: profiles on the sphere and on planes through q = 0, their
geometry, the force balance of 3D fields, and the theory recovered from divergence-free fields."""

from __future__ import annotations

import numpy as np
import pytest
from corr_helpers import (
    fft_wavevectors_3d,
    field_sample_3d,
    grid_positions_3d,
    nyquist_mask,
    stored_order,
    theory_amplitude_3d,
)

from stresscorr import Sample
from stresscorr.correlation import StressCorrelation
from stresscorr.correlation.profiles import (
    PlanarBinning,
    SphericalBinning,
    force_balance_sums,
    force_balance_terms,
    plane_axes,
)
from stresscorr.theory import ElasticTensor, stress_correlations
from stresscorr.theory.notation import notation

ONE = {"nthreads": 1}
NT = notation(3)


# ---------------------------------------------------------------------------- the theory on the sphere and planes
@pytest.fixture(scope="module")
def cubic_ensemble():
    """Gaussian transverse fields with C = theory.stress_correlations(cubic, g), and their estimator."""
    n, box, g = 8, (8.0, 8.0, 8.0), 1.3
    tensor = ElasticTensor.cubic(5.0, 1.5, 0.6)  # Zener ratio 0.34: far from isotropic
    A = theory_amplitude_3d(tensor, n, box, g)
    rng = np.random.default_rng(1)
    est = StressCorrelation(n, band=(0.0, 2.3), n_polar=6, n_azimuth=8, n_theta=8, rings=(1.5,), ring_half_width=0.3, finufft_opts=ONE)
    samples = [field_sample_3d(A, n, box, rng) for _ in range(12)]
    per_sample = []
    for s in samples:
        est.compute(s, reset=False)
        per_sample.append(est.last_sample_map)
    theory = stress_correlations(tensor, est.q, g=g)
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

# ---------------------------------------------------------------------------- force balance in 3D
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
