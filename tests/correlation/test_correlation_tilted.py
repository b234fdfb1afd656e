"""Tilted (triclinic, sheared) cells: the reciprocal-lattice grid, the transform on fractional
coordinates, the known answers (white noise, a plane wave, a transverse field, the theory), 3D,
Lees-Edwards data, g(r), and the ensemble analysis of a sheared run (small shears mapped, the
results.h5 layout)."""

from __future__ import annotations

import numpy as np
import pytest

from stresscorr import Box, Sample
from stresscorr.analysis import analyze_samples, to_map6
from stresscorr.config import SCHEMA
from stresscorr.correlation import FourierTransform, StressCorrelation, direct_sum, pair_distribution, wavevectors
from stresscorr.correlation.fourier import mode_numbers
from stresscorr.sample import lees_edwards
from stresscorr.theory import ElasticTensor, stress_correlations
from stresscorr.theory.predictions import airy_vector

ONE = {"nthreads": 1}
CELL = Box((24.0, 20.0), origin=(1.0, -2.0), tilt=(3.5,))
CELL3 = Box((6.0, 7.0, 8.0), origin=(0.5, 0.0, -1.0), tilt=(1.0, -0.8, 0.6))


def lattice(cell: Box, n: int) -> np.ndarray:
    """The ``n^d`` points ``origin + H k / n`` of the cell, flattened in ``indexing='ij'`` order of ``k``."""
    k = np.meshgrid(*(np.arange(n) / n,) * cell.dim, indexing="ij")
    return cell.cartesian(np.stack([c.ravel() for c in k], axis=1))


def random_points(cell: Box, n: int, rng: np.random.Generator) -> np.ndarray:
    return cell.cartesian(rng.uniform(0.0, 1.0, (n, cell.dim)))


def fft_modes(n: int, cell: Box) -> tuple[np.ndarray, ...]:
    """The Cartesian ``q = 2 pi H^-T k`` of numpy's FFT order (k = fftfreq * n), and the Nyquist mask."""
    k = np.fft.fftfreq(n) * n
    ks = np.meshgrid(*(k,) * cell.dim, indexing="ij")
    b = cell.reciprocal
    q = tuple(sum(b[c, j] * ks[j] for j in range(cell.dim)) for c in range(cell.dim))
    nyquist = np.zeros(ks[0].shape, bool)
    for kk in ks:
        nyquist |= np.abs(kk) == n / 2
    return q, nyquist


def tilted_field(vector: np.ndarray, n: int, cell: Box, rng: np.random.Generator) -> Sample:
    """A Gaussian field on the lattice of the tilted cell with ``C_ab(q) = (V / N) v_a v_b`` at its modes.

    On the points ``origin + H k / n`` the estimator's transform is the DFT over ``k`` (mode ``m``:
    ``q = 2 pi H^-T m``) times the phase of the origin, which ``|F|^2`` does not see.
    """
    eta = np.fft.fft2(rng.standard_normal((n, n)))
    sigma = np.fft.ifft2(vector * eta[..., None], axes=(0, 1)).real
    return Sample(lattice(cell, n), sigma.reshape(-1, 3), cell)


# ---------------------------------------------------------------- the grid and the transform
@pytest.mark.parametrize("cell", [CELL, CELL3], ids=["2d", "3d"])
def test_wavevectors_are_the_reciprocal_lattice(cell):
    m = 7
    q = np.stack([c.ravel() for c in wavevectors(cell, m)], axis=1)  # (M^d, d) Cartesian
    n = np.stack([c.ravel() for c in np.meshgrid(*(mode_numbers(m),) * cell.dim, indexing="ij")], axis=1)
    # q . a_i = 2 pi n_i: the modes are periodic under every edge vector
    np.testing.assert_allclose(q @ cell.matrix / (2 * np.pi), n, atol=1e-12)
    np.testing.assert_allclose(cell.matrix.T @ cell.reciprocal, 2 * np.pi * np.eye(cell.dim), atol=1e-12)
    # and in 2D qx still depends on n alone, qy on both (not separable)
    if cell.dim == 2:
        qx, qy = wavevectors(cell, m)
        np.testing.assert_allclose(qx, np.broadcast_to(2 * np.pi * mode_numbers(m)[:, None] / cell.lengths[0], qx.shape))
        assert np.unique(np.round(qy, 12)).size > m


@pytest.mark.parametrize("cell, m", [(CELL, 9), (CELL, 8), (CELL3, 6)], ids=["2d-odd", "2d-even", "3d"])
def test_transform_is_the_direct_sum_at_the_cartesian_q(cell, m):
    rng = np.random.default_rng(3)
    r = random_points(cell, 300, rng)
    r_images = r + (cell.matrix @ rng.integers(-2, 3, (cell.dim, 300))).T  # any image: the same modes
    n = 3 if cell.dim == 2 else 6
    w = rng.standard_normal((300, n))
    f = FourierTransform(m, n_trans=n, eps=1e-13, finufft_opts=ONE)(r_images, w, cell)
    exact = direct_sum(r, w, *wavevectors(cell, m))
    assert np.linalg.norm(f - exact) / np.linalg.norm(exact) < 1e-11


def test_a_zero_tilt_is_the_orthogonal_box_to_the_last_bit():
    rng = np.random.default_rng(4)
    s = Sample(rng.uniform(0, 5, (200, 2)), rng.standard_normal((200, 3)), Box((5.0, 5.0), tilt=0.0))
    assert s.cell == Box((5.0, 5.0)) and not s.cell.tilted
    est = StressCorrelation(16, rings=(1.0,), finufft_opts=ONE).compute(s)
    ref = StressCorrelation(16, rings=(1.0,), finufft_opts=ONE).compute(s.replace(box=Box((5.0, 5.0))))
    np.testing.assert_array_equal(est.mean, ref.mean)


# ---------------------------------------------------------------- known answers
def test_white_noise_in_a_tilted_cell_is_flat_at_v_over_n_sigma():
    rng = np.random.default_rng(5)
    cov = np.array([[2.0, 0.3, 0.1], [0.3, 1.0, -0.2], [0.1, -0.2, 0.5]])
    chol = np.linalg.cholesky(cov)
    n = 3000
    est = StressCorrelation(32, band=(0.0, 1.5), n_theta=8, finufft_opts=ONE)
    for _ in range(6):
        est.compute(Sample(random_points(CELL, n, rng), rng.standard_normal((n, 3)) @ chol.T, CELL), reset=False)
    level = CELL.volume / n * cov
    mean = est.mean.reshape(-1, 3, 3)
    mean = np.delete(mean, np.ravel_multi_index((16, 16), (32, 32)), axis=0)  # q = 0
    np.testing.assert_allclose(mean.mean(axis=0), level, atol=0.05 * level[0, 0])  # 6 x 512 modes: ~2% scatter
    prof = est.angular_profile()
    np.testing.assert_allclose(prof["xxxx"], level[0, 0], rtol=0.15)
    np.testing.assert_allclose(prof["yyyy"], level[1, 1], rtol=0.15)
    assert est.force_balance.value == pytest.approx(0.5, abs=0.03)


def test_a_plane_wave_at_a_reciprocal_lattice_vector_peaks_there_with_its_amplitude():
    """sigma_xx = A cos(q0 . r) on the cell's lattice: C_xxxx = A^2 V / 4 at +-q0 exactly, 0 elsewhere."""
    n, m, amp = 24, 16, 1.7
    q0_modes = np.array([3, -2])
    q0 = CELL.reciprocal @ q0_modes
    r = lattice(CELL, n)
    stress = np.zeros((n * n, 3))
    stress[:, 0] = amp * np.cos(r @ q0)
    est = StressCorrelation(m, finufft_opts=ONE).compute(Sample(r, stress, CELL))
    c = est.component("xxxx")[0]
    peaks = np.argwhere(c > 1e-6 * c.max())
    np.testing.assert_array_equal(sorted(map(tuple, peaks)), sorted([(m // 2 + 3, m // 2 - 2), (m // 2 - 3, m // 2 + 2)]))
    i, j = m // 2 + 3, m // 2 - 2
    np.testing.assert_allclose([est.qx[i, j], est.qy[i, j]], q0, rtol=1e-12)
    assert c[i, j] / (amp**2 * CELL.volume / 4) == pytest.approx(1.0, abs=1e-8)
    # random positions: the same peak, its amplitude within the sqrt(2 / N) scatter of a sample
    # (|N + sum exp(-2i q0.r)|^2 / N^2: 2.2% at N = 4096; 0.8% over 8 samples)
    rng = np.random.default_rng(6)
    est = StressCorrelation(m, band=None, finufft_opts=ONE)
    for _ in range(8):
        r = random_points(CELL, 4096, rng)
        stress = np.zeros((4096, 3))
        stress[:, 0] = amp * np.cos(r @ q0)
        est.compute(Sample(r, stress, CELL), reset=False)
    c = est.component("xxxx")[0]
    assert np.unravel_index(np.argmax(c), c.shape) in ((i, j), (m - i, m - j))
    assert c[i, j] / (amp**2 * CELL.volume / 4) == pytest.approx(1.0, rel=0.035)


def test_a_transverse_field_on_the_tilted_lattice_is_force_balanced_and_has_the_theory():
    """The Airy field built at the Cartesian q of the tilted modes: R = 0 and the theory's profile."""
    n = 32
    tensor = ElasticTensor.isotropic(2.0, 1.0)
    q, nyq = fft_modes(n, CELL)
    a = airy_vector(np.stack(q, axis=-1))
    denom = np.einsum("...i,ij,...j->...", a, tensor.compliance("voigt"), a)
    h = np.zeros(denom.shape)
    ok = (denom > 0) & ~nyq
    h[ok] = np.sqrt(n * n / (CELL.volume * denom[ok]))
    rng = np.random.default_rng(7)
    est = StressCorrelation(n, band=(0.0, 2.0), n_theta=12, finufft_opts=ONE)
    for _ in range(4):
        est.compute(tilted_field(a * h[..., None], n, CELL, rng), reset=False)
    assert est.force_balance.value < 1e-12
    theory = to_map6(stress_correlations(tensor, est.q))
    measured = to_map6(est.mean)
    band = (np.hypot(est.qx, est.qy) * est._spacing <= 2.0) & (np.hypot(est.qx, est.qy) > 0)
    # the mean over the band of measured / theory is 1 (a Gaussian field of 4 samples: ~2%)
    ratio = measured[band][:, 0].sum() / theory[band][:, 0].sum()
    assert ratio == pytest.approx(1.0, rel=0.06)


def test_3d_white_noise_and_plane_wave_in_a_tilted_cell():
    rng = np.random.default_rng(8)
    n = 2000
    est = StressCorrelation(10, band=(0.0, 1.0), finufft_opts=ONE)
    for _ in range(4):
        est.compute(Sample(random_points(CELL3, n, rng), rng.standard_normal((n, 6)), CELL3), reset=False)
    mean = est.component("xxxx")[0].ravel()
    mean = np.delete(mean, np.ravel_multi_index((5, 5, 5), (10,) * 3))
    assert mean.mean() == pytest.approx(CELL3.volume / n, rel=0.03)
    assert est.force_balance.value == pytest.approx(1 / 3, abs=0.03)
    # plane wave in zz at the mode (1, -2, 2)
    r = lattice(CELL3, 12)
    q0 = CELL3.reciprocal @ np.array([1, -2, 2])
    stress = np.zeros((r.shape[0], 6))
    stress[:, 2] = np.cos(r @ q0)
    c = StressCorrelation(8, band=None, planes=(), finufft_opts=ONE).compute(Sample(r, stress, CELL3)).component("zzzz")[0]
    assert np.unravel_index(np.argmax(c), c.shape) in ((5, 2, 6), (3, 6, 2))
    assert c[5, 2, 6] / (CELL3.volume / 4) == pytest.approx(1.0, abs=1e-8)


# ---------------------------------------------------------------- the estimator's checks
def test_samples_of_another_tilt_are_refused_and_the_reach_uses_the_longest_edge():
    rng = np.random.default_rng(9)
    s = Sample(random_points(CELL, 500, rng), rng.standard_normal((500, 3)), CELL)
    est = StressCorrelation(16, finufft_opts=ONE).compute(s)
    other = Box(CELL.lengths, origin=CELL.origin, tilt=(3.6,))
    with pytest.raises(ValueError, match=r"sample box \(24.0, 20.0\) tilt \(3.6,\) differs from the ensemble's box "
                                         r"\(24.0, 20.0\) tilt \(3.5,\): the q grids would differ"):
        est.compute(s.replace(box=other, positions=other.wrap(s.positions)), reset=False)
    assert est.n_samples == 1
    sheared = Box((10.0, 10.0), tilt=(4.9,))  # |b| = 11.1: the grid reaches less far
    cloud = Sample(random_points(sheared, 100, rng), rng.standard_normal((100, 3)), sheared)
    with pytest.raises(ValueError, match=r"covers only \|q\| a <= 0.564"):
        StressCorrelation(4, band=(0.0, 0.9), finufft_opts=ONE).compute(cloud)


def test_a_window_tapers_along_the_faces_of_a_tilted_cell():
    rng = np.random.default_rng(10)
    r = random_points(CELL, 4000, rng)
    s = Sample(r, rng.standard_normal((4000, 3)), Box(CELL.lengths, origin=CELL.origin, tilt=CELL.tilt, periodic=False))
    est = StressCorrelation(24, window="hann", mean="particle", band=None, finufft_opts=ONE)
    for _ in range(3):
        est.compute(s.replace(stress=rng.standard_normal((4000, 3))), reset=False)
    # white noise under a window stays at <a^2 w^2> N / sum(a w^2) = a (the areas are equal)
    mean = est.component("xxxx")[0]
    far = np.hypot(est.qx, est.qy) * s.spacing > 1.0
    assert mean[far].mean() == pytest.approx(CELL.volume / 4000, rel=0.05)


# ---------------------------------------------------------------- Lees-Edwards
def test_lees_edwards_data_give_the_correlations_of_the_tilted_cell():
    """Positions in the orthogonal box with images shifted by dx are the tilted cell's sample."""
    rng = np.random.default_rng(11)
    lx, ly, dx = 24.0, 20.0, 3.5 + 2 * 24.0  # an offset of whole lx more changes no image
    tilted = Box((lx, ly), tilt=(3.5,))
    r = random_points(tilted, 800, rng)
    stress = rng.standard_normal((800, 3))
    orthogonal = Sample(np.column_stack([np.mod(r[:, 0], lx), r[:, 1]]), stress, (lx, ly))
    mapped = lees_edwards(orthogonal, dx)
    assert mapped.cell == tilted and mapped.metadata["lees_edwards_offset"] == dx
    est = StressCorrelation(12, rings=(0.5,), finufft_opts=ONE)
    a = est.compute(mapped).mean
    b = est.compute(Sample(r, stress, tilted)).mean
    np.testing.assert_allclose(a, b, rtol=1e-7, atol=1e-9 * np.abs(b).max())
    # against the definition: the images of the Lees-Edwards box are r + (i lx + j dx, j ly)
    qvec = np.stack([c.ravel() for c in wavevectors(tilted, 12)], axis=1)
    for image in ([lx, 0.0], [dx, ly], [dx - 3 * lx, ly]):
        np.testing.assert_allclose(np.exp(-1j * (qvec @ image)), 1.0, atol=1e-9)
    with pytest.raises(ValueError, match=r"already tilted"):
        lees_edwards(mapped, 1.0)
    with pytest.raises(ValueError, match=r"not \(periodic=False\)"):
        lees_edwards(orthogonal.replace(periodic=False), 1.0)


def test_lees_edwards_cell_reduces_the_offset():
    assert Box.lees_edwards((10.0, 4.0), 13.0).tilt == (3.0,)
    assert Box.lees_edwards((10.0, 4.0), 7.0).tilt == (-3.0,)
    assert Box.lees_edwards((10.0, 4.0), 5.0).tilt == (-5.0,)  # [-lx/2, lx/2)
    assert Box.lees_edwards((10.0, 4.0, 2.0), 1.0).tilt == (1.0, 0.0, 0.0)
    with pytest.raises(ValueError, match=r"finite"):
        Box.lees_edwards((10.0, 4.0), np.inf)


# ---------------------------------------------------------------- g(r)
def test_pair_distribution_of_a_tilted_cell_is_the_minimum_image_count():
    rng = np.random.default_rng(12)
    cell = Box((10.0, 12.0), origin=(0.5, 0.5), tilt=(-4.0,))  # heights 9.49 and 12
    r = random_points(cell, 600, rng)
    s = Sample(r, np.zeros((600, 3)), cell)
    pd = pair_distribution(s, r_max=4.0, n_bins=16, unit=1.0)
    d = cell.minimum_image(r[:, None, :] - r[None, :, :]).reshape(-1, 2)
    dist = np.hypot(d[:, 0], d[:, 1])
    counts = np.histogram(dist[dist > 0], bins=pd.edges)[0]
    np.testing.assert_allclose(pd.g, counts * cell.volume / (600 * 599 * np.pi * np.diff(pd.edges**2)), rtol=1e-12)
    with pytest.raises(ValueError, match=r"below half the smallest height of the tilted cell"):
        pair_distribution(s, r_max=4.8, unit=1.0)  # below half the lengths, not of the heights


# ---------------------------------------------------------------- the ensemble analysis
ANALYSIS = {key: value[0] for key, value in SCHEMA["analysis"].items()} | {"n_modes": 24, "q_cuts": [1.0], "gr_rmax": 2.0}


def sheared_frame(fractional: np.ndarray, stress: np.ndarray, xy: float, label: str) -> Sample:
    cell = Box((20.0, 18.0), tilt=(xy,))
    return Sample(cell.cartesian(fractional), stress, cell,
                  metadata={"format": "lammps-dump", "timestep": 100, "files": [label]})


def test_frames_of_a_sheared_run_are_mapped_onto_the_first_cell_and_the_strain_recorded():
    rng = np.random.default_rng(13)
    s = rng.uniform(0.0, 1.0, (500, 2))
    stress = rng.standard_normal((500, 3))
    first = sheared_frame(s, stress, 0.9, "a.dump")
    later = sheared_frame(s, stress, 0.9 + 0.005 * 18.0, "b.dump")  # 0.5% more shear strain
    res = analyze_samples([first, later], ANALYSIS, progress=False)
    same = analyze_samples([first, first], ANALYSIS, progress=False)
    assert res.box_stretch == pytest.approx(0.005, rel=1e-9) and same.box_stretch == 0.0
    np.testing.assert_allclose(res.mean, same.mean, rtol=1e-8, atol=1e-12 * np.abs(same.mean).max())
    assert res.tilt == (0.9,)
    # an orthogonal first frame and a sheared one: the same map, the strain its tilt / ly
    res0 = analyze_samples([sheared_frame(s, stress, 0.0, "a.dump"), sheared_frame(s, stress, 0.09, "b.dump")],
                           ANALYSIS, progress=False)
    assert res0.box_stretch == pytest.approx(0.005) and res0.tilt == ()
    with pytest.raises(ValueError, match=r"^timestep 100 of b\.dump: sample cell \[0, 20\) x \[0, 18\) tilted by xy = 1.26 differs from the first "
                                         r"sample's \[0, 20\) x \[0, 18\) tilted by xy = 0.9 \(timestep 100 of a\.dump\) by a strain "
                                         r"of 2.00% \(> 1%"):
        analyze_samples([first, sheared_frame(s, stress, 0.9 + 0.02 * 18.0, "b.dump")], ANALYSIS, progress=False)


def test_results_of_a_tilted_cell_keep_the_2d_layout_with_cartesian_wavevectors(tmp_path):
    from stresscorr.analysis import AnalysisResult
    from stresscorr.results import read_tree, write_tree

    rng = np.random.default_rng(14)
    cell = Box((20.0, 18.0), tilt=(2.0,))
    frames = [Sample(random_points(cell, 500, rng), rng.standard_normal((500, 3)), cell) for _ in range(2)]
    res = analyze_samples(frames, ANALYSIS, progress=False)
    write_tree(tmp_path / "results.h5", res.to_tree())
    tree = read_tree(tmp_path / "results.h5")
    m = ANALYSIS["n_modes"]
    assert tree["grid"]["qx"].shape == tree["grid"]["qy"].shape == (m, m)
    assert tree["maps"]["mean"].shape == (m, m, 3, 3)
    qx, qy = wavevectors(cell, m)
    np.testing.assert_array_equal(tree["grid"]["qx"], qx)
    np.testing.assert_array_equal(tree["grid"]["qy"], qy)
    np.testing.assert_array_equal(tree["grid"]["tilt"], [2.0])
    back = AnalysisResult.from_tree(tree)
    assert back.tilt == (2.0,) and back.box.lengths == (20.0, 18.0)
    ortho = analyze_samples([f.replace(box=Box((20.0, 18.0)), positions=Box((20.0, 18.0)).wrap(f.positions)) for f in frames],
                            ANALYSIS, progress=False)
    assert "tilt" not in ortho.to_tree()["grid"]
