"""Stress correlations in time (stresscorr.dynamics, stresscorr.sound): the estimator against direct
sums, the window-average identity, sound recovered from synthetic trajectories, and the refusals."""

import numpy as np
import pytest

from stresscorr import Sample
from stresscorr.correlation import StressCorrelation
from stresscorr.dynamics import (
    TimeCorrelations,
    TrajectorySeries,
    fourier_series,
    half_space,
    measure_time_correlations,
    trajectories,
)
from stresscorr.correlation.fourier import wavevectors
from stresscorr.errors import InputError
from stresscorr.sound import branch_channels, compare_in_time
from stresscorr.theory.dynamics import thermal_time_correlations
from stresscorr.theory.notation import notation
from stresscorr.theory.tensors import ElasticTensor


def _series(rng, n_frames=64, m=5, n=3, dt=0.1, area=2.0, label="t"):
    F = rng.normal(size=(n_frames, m, n)) + 1j * rng.normal(size=(n_frames, m, n))
    return TrajectorySeries(times=dt * np.arange(n_frames), F=F, area=area, label=label)


def test_lags_equal_the_direct_sum_over_origins():
    rng = np.random.default_rng(1)
    s = _series(rng)
    q = rng.normal(size=(5, 2))
    tc = measure_time_correlations([s], q=q, modes=np.arange(5), spacing=1.0, n_blocks=4, max_lag=7)
    assert tc.block_sums.shape == (4, 8, 5, 6)
    nt = notation(2)
    mean = tc.mean
    for k in range(8):
        for c, (a, b) in enumerate(nt.correlation_pairs):
            prods = [0.5 * (s.F[t + k, :, a] * np.conj(s.F[t, :, b]) + s.F[t + k, :, b] * np.conj(s.F[t, :, a])).real
                     for t in range(64 - k)]
            np.testing.assert_allclose(mean[k, :, c], np.mean(prods, axis=0) / s.area, rtol=1e-10, atol=1e-12)
    # the origins of every lag are counted once over the blocks
    np.testing.assert_array_equal(tc.block_counts.sum(0), 64 - np.arange(8))
    # lag 0 is the mean equal-time correlation of the frames
    np.testing.assert_allclose(mean[0, :, 0], np.mean(np.abs(s.F[:, :, 0]) ** 2, axis=0) / s.area, rtol=1e-12)


def test_jackknife_over_blocks_of_two_trajectories():
    rng = np.random.default_rng(2)
    series = [_series(rng, label="a"), _series(rng, label="b")]
    tc = measure_time_correlations(series, q=rng.normal(size=(5, 2)), modes=np.arange(5), spacing=1.0, n_blocks=3)
    assert tc.n_blocks == 6
    jack = tc.jackknife()
    # leave-one-out means recombine to the mean
    S = tc.block_sums.sum(0)
    for b in range(6):
        rest = (S - tc.block_sums[b]) / (tc.block_counts.sum(0) - tc.block_counts[b])[:, None, None]
        np.testing.assert_allclose(jack[b], rest)
    assert np.all(np.isfinite(tc.stderr)) and np.all(tc.stderr > 0)
    back = TimeCorrelations.from_tree(tc.to_tree())
    np.testing.assert_array_equal(back.mean, tc.mean)


def window_averaged(F, n_window, area):
    """Direct C(q; tau), the slow way: the 2D transforms averaged over every window of n_window consecutive
    frames, then their equal-time correlation (n_modes, n_corr)."""
    kernel = np.ones(n_window) / n_window
    avg = np.apply_along_axis(lambda v: np.convolve(v, kernel, mode="valid"), 0, F)
    ia, ib = np.array(notation(2).correlation_pairs).T
    return (avg[..., ia] * np.conj(avg[..., ib])).real.mean(0) / area


def test_window_average_identity_against_averaging_the_frames():
    """An AR(1) series (long, so the ends of the trajectory do not matter): C(q; tau) from the lags
    equals the equal-time correlation of frames averaged over tau."""
    rng = np.random.default_rng(3)
    n, m = 20000, 3
    F = np.zeros((n, m, 3), complex)
    noise = rng.normal(size=(n, m, 3)) + 1j * rng.normal(size=(n, m, 3))
    for t in range(1, n):
        F[t] = 0.9 * F[t - 1] + noise[t]
    s = TrajectorySeries(times=np.arange(n) * 1.0, F=F, area=1.0)
    tc = measure_time_correlations([s], q=np.ones((m, 2)), modes=np.arange(m), spacing=1.0, n_blocks=2, max_lag=40)
    for nw in (1, 4, 16, 32):
        direct = window_averaged(F, nw, 1.0)
        # the two weight the ends of the trajectory differently: O(n_window / n_frames) of the scale
        scale = np.max(direct[:, :3])
        np.testing.assert_allclose(tc.window_average(nw), direct, rtol=2e-3, atol=3 * nw / n * scale + 1e-3)
    # the window removes most of the fluctuation of a series correlated over ~10 frames
    assert np.all(tc.window_average(32)[:, 0] < 0.5 * tc.window_average(1)[:, 0])
    with pytest.raises(ValueError, match="needs lags up to"):
        tc.window_average(100)


def _plane_wave_frames(omega, q, pattern, *, n_frames=256, dt_steps=5, timestep=0.002, n=900, L=30.0, seed=0,
                       seed_label=1):
    """Frames of particles at fixed random positions whose stress is a travelling plane wave
    pattern * cos(q.r - omega t) plus a little white noise."""
    rng = np.random.default_rng(seed)
    pos = rng.uniform(0, L, size=(n, 2))
    frames = []
    for k in range(n_frames):
        t = k * dt_steps * timestep
        amp = np.cos(pos @ q - omega * t)
        stress = amp[:, None] * pattern[None, :] + 0.01 * rng.normal(size=(n, 3))
        frames.append(Sample(pos, stress, (L, L), metadata={"seed": seed_label, "step": k * dt_steps}))
    return frames


def test_sound_from_a_travelling_wave_without_a_tensor():
    """A longitudinal pattern (sigma_LL only) travelling at omega: the longitudinal channel gives omega,
    the transverse one sees nothing (the geometric channels need no tensor)."""
    L = 30.0
    q = np.array([2 * np.pi / L * 2, 0.0])
    omega = 7.0
    pattern = np.array([1.0, 0.0, 0.0])  # sigma_xx: sigma_LL for q along x
    frames = _plane_wave_frames(omega, q, pattern, L=L)
    est = StressCorrelation(16, band=None, finufft_opts={"nthreads": 1})

    grid = np.stack(wavevectors((L, L), 16), axis=-1).reshape(-1, 2)
    j = int(np.argmin(np.linalg.norm(grid - q, axis=1)))
    groups = list(trajectories(frames))
    assert len(groups) == 1 and groups[0][0] == "sample seed 1"
    series = fourier_series(groups[0][1], est, np.array([j]), timestep=0.002, label="wave")
    np.testing.assert_allclose(series.dt, 0.01)
    tc = measure_time_correlations([series], q=grid[[j]], modes=np.array([j]), spacing=1.0, n_blocks=4)
    sound = compare_in_time(tc)
    W, longitudinal = branch_channels(grid[[j]])
    assert longitudinal[0] == 1
    np.testing.assert_allclose(sound.omega_measured[0, 1], omega, rtol=5e-3)  # a fit over 3 periods
    ch = sound.channels
    assert np.max(np.abs(ch[:, 0, 0])) < 1e-3 * np.max(np.abs(ch[:, 0, 1]))  # no transverse signal
    np.testing.assert_allclose(sound.speeds["longitudinal"], omega / np.linalg.norm(q), rtol=5e-3)


@pytest.mark.parametrize("dim", [2, 3])
def test_exact_harmonic_correlations_give_the_predicted_speeds_and_r2_one(dim):
    """C(q, t) built from the prediction itself (any tensor): the fits return its frequencies and the
    time R^2 against it is 1, in 2D and 3D."""
    rng = np.random.default_rng(7)
    n = 3 if dim == 2 else 6
    A = rng.normal(size=(n, n))
    tensor = ElasticTensor.from_matrix(A @ A.T + n * np.eye(n), notation="voigt")
    q = rng.normal(size=(6, dim))
    q = 0.3 * q / np.linalg.norm(q, axis=1, keepdims=True) * rng.uniform(0.5, 1.5, size=(6, 1))
    dt = 0.05
    t = dt * np.arange(200)
    C = thermal_time_correlations(tensor, q, t, kT=1.0, density=1.3, damping=0.2)
    ia, ib = np.array(notation(dim).correlation_pairs).T
    values = np.moveaxis(C[..., ia, ib], 1, 0)  # (lags, m, n_corr)
    blocks = np.stack([values * (1 + 0.001 * b) for b in range(4)])  # four slightly different blocks
    counts = np.ones((4, t.size))
    tc = TimeCorrelations(dt=dt, q=q, modes=np.arange(6), spacing=1.0, block_sums=blocks, block_counts=counts)
    sound = compare_in_time(tc, tensor=tensor, kT=1.0, density=1.3, damping=0.2)
    np.testing.assert_allclose(sound.omega_measured, sound.omega_predicted, rtol=1e-5)
    np.testing.assert_allclose(sound.damping_measured, 0.2, rtol=1e-3, atol=1e-5)
    assert min(sound.r2.values()) > 0.9999
    s = sound.to_summary()
    assert set(s["sound_speeds_measured"]) >= {"longitudinal", "longitudinal_stderr", "transverse", "transverse_stderr"}
    np.testing.assert_allclose(s["sound_speeds_measured"]["longitudinal"], s["sound_speeds_predicted"]["longitudinal"],
                               rtol=1e-5)
    # a wrong density moves the prediction and the R^2 falls (the comparison can fail)
    wrong = compare_in_time(tc, tensor=tensor, kT=1.0, density=1.3 * 1.21, damping=0.2)
    assert max(wrong.r2.values()) < 0.99


def test_half_space_keeps_one_of_each_pair():
    q = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0], [1.0, -2.0], [-1.0, 2.0]])
    np.testing.assert_array_equal(half_space(q), [True, False, True, False, True, False])


def test_frames_must_be_equally_spaced_and_timed():
    frames = _plane_wave_frames(1.0, np.array([0.4, 0.0]), np.array([1.0, 0, 0]), n_frames=8, n=50)
    frames[5].metadata["step"] = 27  # 25 expected
    est = StressCorrelation(8, band=None)
    with pytest.raises(InputError, match="wave: frames are not equally spaced in time .frame 4 at t = 20"):
        fourier_series(frames, est, np.array([1]), timestep=None, label="wave")
    del frames[5].metadata["step"]
    with pytest.raises(InputError, match="wave: frame 5 carries no time"):
        fourier_series(frames, est, np.array([1]), timestep=None, label="wave")
    with pytest.raises(InputError, match="need at least 4 frames"):
        fourier_series(frames[:3], est, np.array([1]), timestep=None, label="wave")
    rng = np.random.default_rng(0)
    with pytest.raises(InputError, match="4 blocks of time origins need at least 8 frames"):
        measure_time_correlations([_series(rng, n_frames=6)], q=np.ones((5, 2)), modes=np.arange(5), spacing=1.0)
    with pytest.raises(InputError, match="b: frames 0.2 apart, the first trajectory's 0.1"):
        measure_time_correlations([_series(rng), _series(rng, dt=0.2, label="b")], q=np.ones((5, 2)),
                                  modes=np.arange(5), spacing=1.0)


def test_pipeline_writes_time_correlations_for_timed_frames(tmp_path, monkeypatch):
    """Timed frames through run_pipeline: results.h5 holds the time group, summary.json the measured
    speeds (no tensor: no prediction), the figure is drawn, and report rebuilds it from the directory."""
    from stresscorr.config import parse_config
    from stresscorr.pipeline import report_from_directory, run_pipeline
    from stresscorr.results import read_tree

    L = 30.0
    q = np.array([2 * np.pi / L * 2, 0.0])
    frames = (_plane_wave_frames(7.0, q, np.array([1.0, 0.0, 0.0]), L=L, n_frames=24, seed_label=1)
              + _plane_wave_frames(7.0, q, np.array([1.0, 0.0, 0.0]), L=L, n_frames=24, seed=1, seed_label=2))
    config = parse_config({"run": {"name": "wave", "source": "data"}, "data": {"paths": ["x"], "timestep": 0.002},
                           "analysis": {"n_modes": 16, "q_band": [0.0, 0.6], "q_cuts": [0.5], "time_correlations": True, "time_blocks": 2,
                                        "fne_draws": 0},
                           "theory": {"selection": False}})
    import stresscorr.figures
    import stresscorr.pipeline

    # only the figure this feature adds (the others are the pipeline's, tested in test_pipeline.py)
    only = {"time_correlations": stresscorr.figures.FIGURES["time_correlations"]}
    monkeypatch.setattr(stresscorr.figures, "FIGURES", only)
    monkeypatch.setattr(stresscorr.pipeline, "FIGURES", only)
    summary = run_pipeline(config, tmp_path, progress=False, log=lambda m: None, samples=frames)
    tree = read_tree(tmp_path / "results.h5")
    assert tree["time"]["block_sums"].shape[0] == 4  # 2 trajectories x 2 blocks
    assert summary["sound_speeds_predicted"] is None and summary["theory_time_r2_mean"] is None
    c = summary["sound_speeds_measured"]
    assert set(c) >= {"longitudinal", "longitudinal_stderr", "transverse", "transverse_stderr"}
    # the wave's mode is the only one with signal: its speed is omega / |q|
    j = int(np.argmin(np.abs(np.asarray(tree["time"]["q"]) - q).sum(axis=1)))
    assert np.isclose(np.linalg.norm(tree["time"]["q"][j]), np.linalg.norm(q))
    assert (tmp_path / "figures" / "time_correlations.png").is_file()
    monkeypatch.setattr(stresscorr.pipeline, "make_figures", lambda *args, **kwargs: [])  # drawn above
    again = report_from_directory(tmp_path, log=lambda m: None)
    assert again["sound_speeds_measured"] == c
    assert summary["time_correlations"]["damping_origin"] == "none (Newtonian dynamics)"


def test_untimed_frames_are_refused_after_the_maps_are_saved(tmp_path):
    from stresscorr.config import parse_config
    from stresscorr.pipeline import run_pipeline

    frames = _plane_wave_frames(1.0, np.array([0.4, 0.0]), np.array([1.0, 0, 0]), n_frames=6, n=100, L=10.0)
    for f in frames:
        del f.metadata["step"], f.metadata["seed"]
        f.metadata["files"] = ["run/frames.xyz"]
    config = parse_config({"run": {"name": "w", "source": "data"}, "data": {"paths": ["x"]},
                           "analysis": {"n_modes": 8, "q_cuts": [0.5], "time_correlations": True, "fne_draws": 0},
                           "theory": {"selection": False}})
    with pytest.raises(InputError, match=r"frames from run/frames.xyz: frame 0 \(run/frames.xyz\) carries no time"):
        run_pipeline(config, tmp_path, progress=False, log=lambda m: None, samples=frames)
    assert (tmp_path / "results.h5").is_file()  # the equal-time maps are kept
