"""Angular profiles, q-cuts and the force-balance diagnostic (reference values 0, 1/2, 1)."""

import numpy as np
import pytest
from corr_helpers import field_sample, grid_positions, longitudinal_amplitude, transverse_amplitude

from stresscorr import Sample
from stresscorr.correlation import AngularBinning, AngularProfile, StressCorrelation, wavevectors
from stresscorr.correlation.profiles import NAMES
from stresscorr.theory import ElasticTensor

BOX = (32.0, 32.0)


def test_binning_puts_modes_in_the_right_bins():
    qx, qy = wavevectors((2 * np.pi, 2 * np.pi), 16)  # q = integers
    b = AngularBinning(qx, qy, 1.0, (0.0, 3.0), 8)
    assert b.counts.sum() == np.count_nonzero((np.hypot(qx, qy) > 0) & (np.hypot(qx, qy) <= 3))
    map6 = np.zeros((16, 16, 6))
    i0 = 8  # q = 0 row/column
    map6[i0 + 2, i0 + 0, 0] = 8.0  # q = (2, 0): theta = 0 -> bin 0
    map6[i0 + 0, i0 + 2, 1] = 4.0  # q = (0, 2): theta = pi/2 -> bin 2
    map6[i0 - 1, i0 - 1, 2] = 5.0  # q = (-1, -1): theta = 5 pi/4 -> bin 5
    out = b.apply(map6)
    assert out[0, 0] == pytest.approx(8.0 / b.counts[0])
    assert out[2, 1] == pytest.approx(4.0 / b.counts[2])
    assert out[5, 2] == pytest.approx(5.0 / b.counts[5])
    assert np.count_nonzero(out) == 3


def test_profile_normalisation_and_q_cuts_of_an_isotropic_field():
    rng = np.random.default_rng(7)
    tensor = ElasticTensor.isotropic(2.0, 1.0)
    amp = transverse_amplitude(tensor, 32, BOX, g=3.0)
    est = StressCorrelation(32, band=(0.0, 2.0), n_theta=16, rings=(0.5, 2.0), ring_half_width=0.25)
    for k in range(6):
        est.compute(field_sample(amp, 32, BOX, rng), reset=(k == 0))
    raw = est.angular_profile()
    norm = est.angular_profile(normalized=True)
    assert isinstance(norm, AngularProfile) and norm.normalized
    assert np.nanmax(norm["xxxx"]) == pytest.approx(1.0)
    assert norm.scale == pytest.approx(np.nanmax(raw["xxxx"]))
    for name in NAMES:
        np.testing.assert_allclose(norm.values[name] * norm.scale, raw.values[name])
        np.testing.assert_allclose(norm.stderr[name] * norm.scale, raw.stderr[name])
    # C_xxxx = g Y sin^4: the maximum sits at theta = pi/2 and 3 pi/2, zero along the axes
    assert np.argmax(raw["xxxx"]) in (3, 4, 11, 12)
    cuts = est.q_cuts()
    assert set(cuts) == {0.5, 2.0}
    assert cuts[2.0].qa_range == (1.75, 2.25)
    qa = np.hypot(est.qx, est.qy)  # a = 1
    assert cuts[0.5].counts.sum() == np.count_nonzero((qa > 0.25) & (qa <= 0.75))
    # ring of a scale-free (degree-0) spectrum: same level as the band, within errors
    ratio = np.nanmean(cuts[2.0]["xxxx"]) / np.nanmean(raw["xxxx"])
    assert ratio == pytest.approx(1.0, abs=0.1)
    with pytest.raises(KeyError, match="unknown component 'xxyx'"):
        raw["xxyx"]


def test_force_balance_reference_values():
    rng = np.random.default_rng(1)
    n = 32
    r = grid_positions(n, BOX)
    est = StressCorrelation(n, band=(0.0, 2.5))
    # transverse (Airy): 0
    s = field_sample(transverse_amplitude(ElasticTensor.square(1.0, 2.0, 0.5), n, BOX), n, BOX, rng)
    assert est.compute(s).force_balance.value < 1e-14
    # purely longitudinal q q / q^2 phi: 1, mode by mode
    s = field_sample(longitudinal_amplitude(n, BOX), n, BOX, rng)
    assert est.compute(s).force_balance.value == pytest.approx(1.0, abs=1e-9)
    # pure pressure field p delta_ij: 1/2, mode by mode
    p = rng.standard_normal(n * n)
    s = Sample(r, np.stack([p, p, 0 * p], axis=1), BOX)
    assert est.compute(s).force_balance.value == pytest.approx(0.5, abs=1e-9)
    # white noise with an arbitrary covariance (shuffled stresses): 1/2 on average
    chol = np.array([[2.0, 0.0, 0.0], [1.0, 0.5, 0.0], [0.3, -0.4, 0.2]])
    for k in range(6):
        s = Sample(rng.uniform(0, 32, (n * n, 2)), rng.standard_normal((n * n, 3)) @ chol.T, BOX)
        est.compute(s, reset=(k == 0))
    fb = est.force_balance
    assert fb.n_samples == 6 and fb.qa_range == (0.0, 2.5)
    assert fb.numerator / fb.denominator == pytest.approx(fb.value)
    assert abs(fb.value - 0.5) < 4 * fb.stderr
    assert fb.stderr < 0.02


def test_force_balance_spectrum_locates_the_unbalanced_modes():
    rng = np.random.default_rng(12)
    n = 32
    from corr_helpers import fft_wavevectors

    qx, qy, _ = fft_wavevectors(n, BOX)
    low = (np.hypot(qx, qy) <= 1.0)[..., None]  # a = 1
    amp = transverse_amplitude(ElasticTensor.isotropic(1.0, 1.0), n, BOX) + 0.3 * low * longitudinal_amplitude(n, BOX)
    est = StressCorrelation(n, band=(0.0, 2.5)).compute(field_sample(amp, n, BOX, rng))
    centres, ratio = est.force_balance_spectrum([0.0, 1.0, 2.0, 3.0])
    np.testing.assert_allclose(centres, [0.5, 1.5, 2.5])
    assert ratio[0] > 1e-2 and ratio[1] < 1e-12 and ratio[2] < 1e-12
    centres, ratio = est.force_balance_spectrum()
    step = 2 * np.pi / 32
    np.testing.assert_allclose(centres, step * np.arange(1, 16))  # 15 rings of one grid step
    assert np.all(np.isfinite(ratio)) and ratio[0] > 1e-2 and np.all(ratio[6:] < 1e-12)
    with pytest.raises(ValueError, match=r"edges must be an increasing sequence of at least 2 values >= 0, got \[1.0, 0.5\]"):
        est.force_balance_spectrum([1.0, 0.5])
