"""Pair distribution g(r): lattices (peak positions, coordination) and the ideal gas."""

import numpy as np
import pytest

from stresscorr import Sample
from stresscorr.correlation import pair_distribution


def _triangular(nx, ny, d=1.3):
    ii, jj = np.meshgrid(np.arange(nx), np.arange(ny), indexing="ij")
    pos = np.stack([(ii + 0.5 * (jj % 2)) * d, jj * d * np.sqrt(3) / 2], axis=-1).reshape(-1, 2)
    return Sample(pos, np.zeros((pos.shape[0], 3)), (nx * d, ny * d * np.sqrt(3) / 2))


def _square(n, d=0.7):
    ii, jj = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    pos = np.stack([ii * d, jj * d], axis=-1).reshape(-1, 2)
    return Sample(pos, np.zeros((pos.shape[0], 3)), (n * d, n * d))


def _neighbours_within(pdf, lo, hi):
    # number of neighbours per particle in lo < r <= hi: sum of rho g dA over the bins
    shells = np.pi * np.diff((pdf.edges * pdf.length) ** 2)
    sel = (pdf.r > lo) & (pdf.r <= hi)
    return float(np.sum(pdf.g[sel] * shells[sel]) * pdf.density)


def test_triangular_lattice_peaks():
    s = _triangular(30, 30)
    pdf = pair_distribution(s, r_max=3.0, n_bins=300)
    assert pdf.length == pytest.approx(1.3, abs=2 * s.spacing / 400)
    nn = s.n_particles
    # 6 at 1, 6 at sqrt(3), 6 at 2, nothing in between (density uses N - 1 pairs per particle)
    factor = (nn - 1) / nn
    assert _neighbours_within(pdf, 0.9, 1.1) * factor == pytest.approx(6, rel=1e-2)
    assert _neighbours_within(pdf, 1.1, 1.65) == 0
    assert _neighbours_within(pdf, 1.65, 1.8) * factor == pytest.approx(6, rel=1e-2)
    assert _neighbours_within(pdf, 1.95, 2.05) * factor == pytest.approx(6, rel=1e-2)


def test_square_lattice_peaks_in_a_given_unit():
    s = _square(30)
    pdf = pair_distribution(s, r_max=2.2, n_bins=211, unit=0.7)  # no bin edge on a lattice distance
    assert pdf.length == 0.7
    assert pdf.r[np.argmax(pdf.g)] == pytest.approx(1.0, abs=0.011)
    assert _neighbours_within(pdf, 0.95, 1.05) == pytest.approx(4, rel=1e-2)
    assert _neighbours_within(pdf, 1.36, 1.46) == pytest.approx(4, rel=1e-2)
    assert _neighbours_within(pdf, 1.05, 1.36) == 0


def test_ideal_gas_is_one():
    rng = np.random.default_rng(0)
    s = Sample(rng.uniform(0, 50, (5000, 2)), np.zeros((5000, 3)), (50.0, 50.0))
    pdf = pair_distribution(s, r_max=5.0, n_bins=10, unit=s.spacing)
    # each bin holds thousands of pairs: Poisson errors of a few percent at most
    counts = pdf.g * np.pi * np.diff((pdf.edges * pdf.length) ** 2) * pdf.density * s.n_particles
    np.testing.assert_allclose(pdf.g, 1.0, atol=5 / np.sqrt(counts.min()))
    assert abs(np.mean(pdf.g) - 1) < 0.01


def test_bad_arguments():
    s = _square(10)
    with pytest.raises(ValueError, match="must be below half the shorter box side"):
        pair_distribution(s, r_max=6.0)
    with pytest.raises(ValueError, match="unit must be 'peak' or a length > 0, got 'first'"):
        pair_distribution(s, unit="first")
    with pytest.raises(ValueError, match="unit must be 'peak' or a length > 0, got -1.0"):
        pair_distribution(s, unit=-1.0)
    with pytest.raises(ValueError, match="n_bins must be an integer >= 1, got 0"):
        pair_distribution(s, n_bins=0)
    with pytest.raises(TypeError, match="sample must be a stresscorr.Sample"):
        pair_distribution(np.zeros((4, 2)))
