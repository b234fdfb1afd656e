"""The Fourier adapter: finufft against the direct sum, grid order and conventions."""

import numpy as np
import pytest

from stresscorr.correlation import FourierTransform, direct_sum, mode_numbers, wavevectors


@pytest.mark.parametrize("m", [15, 16])
@pytest.mark.parametrize("eps", [1e-6, 1e-10])
def test_finufft_matches_direct_sum(m, eps):
    rng = np.random.default_rng(3 + m)
    box, origin = (3.0, 5.0), (-1.0, 2.0)
    r = origin + rng.uniform(0, 1, (400, 2)) * box
    w = rng.normal(size=(400, 3))
    f = FourierTransform(m, eps=eps)(r, w, box, origin)
    qx, qy = wavevectors(box, m)
    ref = direct_sum(r, w, qx, qy)
    assert f.shape == (3, m, m)
    rel = np.linalg.norm(f - ref) / np.linalg.norm(ref)
    assert rel <= 20 * eps
    # mode-wise bound relative to sum |w| (finufft's guarantee)
    assert np.max(np.abs(f - ref)) <= 20 * eps * np.abs(w).sum(axis=0).max()


def test_plan_reused_for_different_n():
    rng = np.random.default_rng(0)
    ft = FourierTransform(8, eps=1e-12)
    box = (1.0, 1.0)
    qx, qy = wavevectors(box, 8)
    for n in (50, 7, 120):
        r = rng.uniform(0, 1, (n, 2))
        w = rng.normal(size=(n, 3))
        np.testing.assert_allclose(ft(r, w, box), direct_sum(r, w, qx, qy), atol=1e-10 * np.abs(w).sum())


def test_grid_order_and_sign():
    # one particle: F(q) = w exp(-i q.r), so the phase tells which axis is which
    box, m = (2.0, 7.0), 6
    r = np.array([[0.3, 1.1]])
    f = FourierTransform(m, n_trans=1, eps=1e-13)(r, np.array([2.0]), box)[0]
    qx, qy = wavevectors(box, m)
    np.testing.assert_allclose(f, 2.0 * np.exp(-1j * (qx * 0.3 + qy * 1.1)), atol=1e-11)
    np.testing.assert_array_equal(mode_numbers(6), np.arange(-3, 3))
    np.testing.assert_array_equal(mode_numbers(5), np.arange(-2, 3))
    assert qx[0, 5] == pytest.approx(-3 * 2 * np.pi / 2.0) and qy[0, 5] == pytest.approx(2 * 2 * np.pi / 7.0)
    assert qx[m // 2, m // 2] == 0 and qy[m // 2, m // 2] == 0


def test_wrapping_changes_nothing():
    rng = np.random.default_rng(1)
    box = (2.0, 3.0)
    r = rng.uniform(0, 1, (30, 2)) * box
    w = rng.normal(size=(30, 3))
    ft = FourierTransform(10, eps=1e-12)
    shifted = r + np.array([2.0, -6.0])  # whole periods
    np.testing.assert_allclose(ft(shifted, w, box), ft(r, w, box), atol=1e-10 * np.abs(w).sum())


def test_direct_sum_one_mode_by_hand():
    r = np.array([[1.0, 2.0], [0.5, -1.0]])
    w = np.array([1.0, 3.0])
    out = direct_sum(r, w, np.array(0.7), np.array(-0.2))
    assert out.shape == (1,)
    assert out[0] == pytest.approx(np.exp(-1j * (0.7 - 0.4)) + 3 * np.exp(-1j * (0.35 + 0.2)))


def test_bad_arguments():
    with pytest.raises(ValueError, match="n_modes must be >= 2, got 1"):
        FourierTransform(1)
    with pytest.raises(TypeError, match="n_modes must be an integer, got 4.0"):
        FourierTransform(4.0)
    with pytest.raises(ValueError, match=r"eps must lie in \[1e-15, 1e-1\], got 0.5"):
        FourierTransform(8, eps=0.5)
    with pytest.raises(ValueError, match="may not set \\['isign'\\]"):
        FourierTransform(8, finufft_opts={"isign": 1})
    ft = FourierTransform(8)
    with pytest.raises(ValueError, match="must have 3 columns"):
        ft(np.zeros((4, 2)), np.zeros((4, 2)), (1.0, 1.0))
    with pytest.raises(ValueError, match=r"box must be two finite lengths > 0, got \(1.0, -1.0\)"):
        ft(np.zeros((4, 2)), np.zeros((4, 3)), (1.0, -1.0))
