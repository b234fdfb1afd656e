r"""Stress correlations in time: ``C_ab(q, t)`` of trajectories, window averages, sound speeds.

What is measured
----------------
For a trajectory of frames at equally spaced times ``t_k = t_0 + k dt`` the estimator's
transform ``F_a(q, t)`` (:meth:`stresscorr.correlation.StressCorrelation.fourier_stress`: the
same weights, mean and window as the equal-time maps) at the band modes gives

.. math::

   C_{ab}(q, \tau) = \frac{1}{A}\,\mathrm{Re}\,\frac{1}{2 n(\tau)} \sum_{t_0}
       \bigl[F_a(q, t_0 + \tau) F_b(q, t_0)^* + F_b(q, t_0 + \tau) F_a(q, t_0)^*\bigr],

averaged over the ``n(tau)`` time origins ``t_0`` of the trajectory (the sums over origins by
FFT over time, zero-padded: no wrap-around), symmetrised in ``a, b`` (time reversal: the
stress is even) and normalised like the equal-time maps, so ``C(q, 0)`` is the mean of the
frames' equal-time maps at those modes (a test checks it). ``A`` is the estimator's
normalisation of the frame (the box area or volume, or ``sum a_p w_p^2`` with a window).

Errors come from **blocks of time origins**: each trajectory's origins are cut into
``time_blocks`` contiguous blocks (a lag reaches past its block into the rest of the
trajectory, so no pair is lost), each block gives its own estimate, and the jackknife over
the blocks of every trajectory gives the standard errors. Blocks longer than the correlation
time are independent; a block shorter than it makes the errors too small (stated in
``summary.json``: the block length in units of the longest lag).

Window averages: the stress averaged over ``n`` consecutive frames (a window
``tau = n dt``) has the equal-time correlation

.. math::  C(q; \tau) = \sum_{|k| < n} \frac{n - |k|}{n^2}\, C(q, k\,dt),

which goes from the instantaneous ``C(q, 0)`` (``tau -> 0``) to the part that does not decay
(the frozen stress) as ``tau`` grows past the decay of the thermal part. The identity is
exact for the averaged frames up to the ends of the trajectory (a test checks it against averaging
the frames first).

Sound from the stress
---------------------
Each acoustic branch ``s`` of a harmonic solid gives the stress pattern ``v_s = V B e_s``
(:mod:`stresscorr.theory.dynamics`). The measured ``C(q, t)`` is projected on the dual
patterns (``w_s . v_r = delta_sr``): ``c_s(q, t) = w_s^T C(q, t) w_s`` holds branch ``s`` alone,
``c_s = k_B T / (rho omega_s^2) K_s(t)`` (+ a constant for a frozen part). With a tensor the
patterns are the tensor's; without one, those of an isotropic solid, which for every
isotropic (and 2D hexagonal) tensor are the geometric channels ``sigma_LL`` (longitudinal) and
``sigma_LT`` (transverse), independent of its constants. Fitting ``A K(omega, Gamma; t) + c_0``
to ``c_s`` of each mode over its first :data:`FIT_PERIODS` periods gives the measured
``omega_s(q)`` (and a damping ``Gamma``); ``c_s = omega_s / |q|`` is the sound speed, averaged
over the modes with ``|q| a <=`` :data:`SOUND_QA_MAX` (the continuum: a nearest-neighbour
chain's ``omega = 2 c / a sin(q a / 2)`` is 1 % below ``c q`` there).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Iterable

import numpy as np

from .errors import InputError
from .resampling import jackknife_error
from .sample import Sample
from .theory.notation import notation

__all__ = [
    "FIT_PERIODS",
    "SOUND_QA_MAX",
    "TimeCorrelations",
    "TrajectorySeries",
    "fourier_series",
    "half_space",
    "frame_times",
    "measure_time_correlations",
]

#: Modes with ``|q| a`` up to this give the sound speeds (the continuum's reach: see module docstring).
SOUND_QA_MAX = 0.5
#: A mode's branch correlation is fitted (and the time R^2 taken) over this many of its predicted
#: (else measured) periods: enough to measure a frequency, short of where damping leaves only noise.
FIT_PERIODS = 3.0
#: Relative tolerance on the spacing of frame times.
TIME_TOLERANCE = 1e-6


@dataclass
class TrajectorySeries:
    """One trajectory's transforms at the chosen modes: ``F`` ``(n_frames, n_modes, n)`` complex,
    the frame ``times`` and the normalisation ``area``; ``label`` names it in messages."""

    times: np.ndarray
    F: np.ndarray
    area: float
    label: str = "trajectory"

    @property
    def dt(self) -> float:
        return float(self.times[1] - self.times[0]) if self.times.size > 1 else float("nan")


def frame_times(frames: Iterable[Sample], *, timestep: float | None, label: str) -> np.ndarray:
    """Each frame's time: metadata ``time``, else ``step`` or ``timestep`` (LAMMPS) times ``timestep``."""
    out = []
    for k, frame in enumerate(frames):
        md = frame.metadata or {}
        if "time" in md:
            out.append(float(md["time"]))
            continue
        step = md.get("step", md.get("timestep"))
        if step is None:
            files = md.get("files") or []
            where = f" ({files[0]})" if files else ""
            raise InputError(f"{label}: frame {k}{where} carries no time (no 'time', 'step' or 'timestep' in its "
                             "metadata): time correlations need frames at known times ([analysis] time_correlations)")
        out.append(float(step) * (1.0 if timestep is None else float(timestep)))
    return np.asarray(out)


def _check_spacing(times: np.ndarray, label: str) -> float:
    if times.size < 4:
        raise InputError(f"{label}: time correlations need at least 4 frames, got {times.size}")
    gaps = np.diff(times)
    dt = float(np.median(gaps))
    if not dt > 0:
        raise InputError(f"{label}: frame times must increase, got a median spacing of {dt!r}")
    bad = np.flatnonzero(np.abs(gaps - dt) > TIME_TOLERANCE * dt)
    if bad.size:
        k = int(bad[0])
        raise InputError(f"{label}: frames are not equally spaced in time (frame {k} at t = {times[k]:g}, frame {k + 1} "
                         f"at t = {times[k + 1]:g}; spacing {dt:g} elsewhere): time correlations need equal spacing")
    return dt


def fourier_series(frames: Iterable[Sample], estimator, modes: np.ndarray, *, timestep: float | None,
                   label: str) -> TrajectorySeries:
    """The transforms of a trajectory's frames at the flat grid indices ``modes`` (the estimator's
    weights, mean and window), with the frame times (:func:`frame_times`), checked equally spaced."""
    frames = list(frames)
    times = frame_times(frames, timestep=timestep, label=label)
    _check_spacing(times, label)
    F = []
    area = None
    for frame in frames:
        f, a = estimator.fourier_stress(frame, with_area=True)
        F.append(f.reshape(f.shape[0], -1)[:, modes].T)
        area = a if area is None else area
    return TrajectorySeries(times=times, F=np.asarray(F), area=float(area), label=label)


def _lag_sums(F: np.ndarray, start: int, stop: int, n_lags: int) -> tuple[np.ndarray, np.ndarray]:
    """``sum_{t0 in [start, stop)} F(t0 + k) F(t0)^*`` for ``k < n_lags`` (pairs inside the trajectory), per
    mode and component pair ``(n_lags, m, n, n)``, and the number of origins per lag. By FFT over time."""
    n = F.shape[0]
    end = min(stop + n_lags - 1, n)
    y = F[start:end]
    x = np.zeros_like(y)
    x[: stop - start] = F[start:stop]
    size = 1 << int(np.ceil(np.log2(2 * y.shape[0])))
    Y = np.fft.fft(y, size, axis=0)
    X = np.fft.fft(x, size, axis=0)
    corr = np.fft.ifft(Y[:, :, :, None] * np.conj(X[:, :, None, :]), axis=0)[:n_lags]
    k = np.arange(n_lags)
    counts = np.clip(np.minimum(stop, n - k) - start, 0, None).astype(float)
    return corr, counts


@dataclass
class TimeCorrelations:
    """``C_ab(q, t)`` at a set of modes, per block of time origins (module docstring).

    ``block_sums`` ``(n_blocks, n_lags, n_modes, n_corr)``: per block the sums over its origins of
    the symmetrised products / ``A``; ``block_counts`` ``(n_blocks, n_lags)`` the origins. ``q``
    ``(n_modes, d)``, ``modes`` their flat grid indices, ``dt`` the frame spacing.
    """

    dt: float
    q: np.ndarray
    modes: np.ndarray
    spacing: float
    block_sums: np.ndarray
    block_counts: np.ndarray
    n_frames: list[int] = field(default_factory=list)
    block_frames: int = 0

    @property
    def dim(self) -> int:
        return int(self.q.shape[-1])

    @property
    def names(self) -> tuple[str, ...]:
        return notation(self.dim).correlation_names

    @property
    def lags(self) -> np.ndarray:
        return self.dt * np.arange(self.block_sums.shape[1])

    @property
    def n_blocks(self) -> int:
        return int(self.block_sums.shape[0])

    @property
    def qa(self) -> np.ndarray:
        return np.linalg.norm(self.q, axis=-1) * self.spacing

    @property
    def mean(self) -> np.ndarray:
        """``(n_lags, n_modes, n_corr)``: every origin of every trajectory."""
        return self.block_sums.sum(0) / self.block_counts.sum(0)[:, None, None]

    def jackknife(self) -> np.ndarray:
        """Leave-one-block-out means ``(n_blocks, n_lags, n_modes, n_corr)``."""
        S, c = self.block_sums.sum(0), self.block_counts.sum(0)
        return (S[None] - self.block_sums) / (c[None] - self.block_counts)[..., None, None]

    @property
    def stderr(self) -> np.ndarray:
        return jackknife_error(self.jackknife())

    def matrix(self, values: np.ndarray | None = None) -> np.ndarray:
        """Stored correlations ``(..., n_corr)`` as symmetric matrices ``(..., n, n)``."""
        values = self.mean if values is None else values
        nt = notation(self.dim)
        out = np.empty(values.shape[:-1] + (nt.n_components, nt.n_components))
        for c, (a, b) in enumerate(nt.correlation_pairs):
            out[..., a, b] = out[..., b, a] = values[..., c]
        return out

    def window_average(self, n_window: int, values: np.ndarray | None = None) -> np.ndarray:
        """``C(q; tau = n_window dt)`` ``(n_modes, n_corr)`` from the lags (module docstring)."""
        values = self.mean if values is None else values
        n = int(n_window)
        if not 1 <= n <= values.shape[0]:
            raise ValueError(f"a window of {n} frames needs lags up to {n - 1}; the correlations hold {values.shape[0]}")
        k = np.arange(n)
        w = (n - k) / n**2
        w[1:] *= 2  # +k and -k
        return np.einsum("k,k...->...", w, values[:n])

    def to_tree(self) -> dict[str, Any]:
        return {"dt": self.dt, "q": self.q, "modes": self.modes, "spacing": self.spacing, "lags": self.lags,
                "block_sums": self.block_sums, "block_counts": self.block_counts, "mean": self.mean,
                "stderr": self.stderr, "n_frames": np.asarray(self.n_frames), "block_frames": self.block_frames}

    @classmethod
    def from_tree(cls, tree: dict[str, Any]) -> "TimeCorrelations":
        return cls(dt=float(tree["dt"]), q=np.asarray(tree["q"]), modes=np.asarray(tree["modes"], dtype=np.int64),
                   spacing=float(tree["spacing"]), block_sums=np.asarray(tree["block_sums"]),
                   block_counts=np.asarray(tree["block_counts"]),
                   n_frames=[int(v) for v in np.atleast_1d(tree.get("n_frames", []))],
                   block_frames=int(tree.get("block_frames", 0)))


def measure_time_correlations(series: list[TrajectorySeries], *, q: np.ndarray, modes: np.ndarray, spacing: float,
                              n_blocks: int = 4, max_lag: int | None = None) -> TimeCorrelations:
    """``C(q, t)`` of trajectories (their frames at the same spacing ``dt``), with ``n_blocks`` blocks of
    time origins per trajectory. ``max_lag`` (frames; default: half the shortest block, at least 2)."""
    if not series:
        raise InputError("time correlations need at least one trajectory")
    dts = [_check_spacing(s.times, s.label) for s in series]
    dt = dts[0]
    for s, d in zip(series, dts):
        if abs(d - dt) > TIME_TOLERANCE * dt:
            raise InputError(f"{s.label}: frames {d:g} apart, the first trajectory's {dt:g}: one C(q, t) needs one spacing")
    n_blocks = int(n_blocks)
    shortest = min(s.F.shape[0] for s in series)
    if n_blocks < 1 or shortest // n_blocks < 2:
        raise InputError(f"{n_blocks} blocks of time origins need at least {2 * max(n_blocks, 1)} frames per trajectory, "
                         f"the shortest has {shortest}")
    block = shortest // n_blocks
    n_lags = max(2, block // 2) if max_lag is None else int(max_lag) + 1
    nt = notation(int(q.shape[-1]))
    ia, ib = np.array(nt.correlation_pairs).T
    sums, counts = [], []
    for s in series:
        edges = np.linspace(0, s.F.shape[0], n_blocks + 1).astype(int)
        for b in range(n_blocks):
            corr, c = _lag_sums(s.F, edges[b], edges[b + 1], n_lags)
            sym = 0.5 * (corr[..., ia, ib] + corr[..., ib, ia]).real / s.area
            sums.append(sym)
            counts.append(c)
    return TimeCorrelations(dt=dt, q=np.asarray(q, dtype=float), modes=np.asarray(modes, dtype=np.int64),
                            spacing=float(spacing), block_sums=np.asarray(sums), block_counts=np.asarray(counts),
                            n_frames=[int(s.F.shape[0]) for s in series], block_frames=int(block))


def half_space(q: np.ndarray) -> np.ndarray:
    """Mask of one mode of each pair ``(q, -q)`` (the first non-zero component positive): a real
    field's ``C(-q, t)`` equals ``C(q, t)``."""
    q = np.asarray(q, dtype=float)
    keep = np.zeros(q.shape[0], dtype=bool)
    undecided = np.ones(q.shape[0], dtype=bool)
    for k in range(q.shape[1]):
        keep |= undecided & (q[:, k] > 0)
        undecided &= q[:, k] == 0
    return keep


def trajectories(frames: Iterable[Sample]) -> Iterable[tuple[str, list[Sample]]]:
    """Consecutive frames grouped into trajectories by their metadata ``seed`` (one trajectory when
    the frames carry none), each with a label for messages."""
    key, label, group = None, None, []
    for frame in frames:
        md = frame.metadata or {}
        seed = md.get("seed")
        if group and seed != key:
            yield label, group
            group = []
        if not group:
            key = seed
            files = md.get("files") or []
            label = (f"sample seed {seed}" if seed is not None else
                     f"{md.get('format', 'data')} frames from {files[0]}" if files else "the frames")
        group.append(frame)
    if group:
        yield label, group


def particle_mass_density(frame: Sample, material_density: float) -> float:
    """Mass per area (2D discs, LAMMPS ``density/disc``) or volume (3D spheres) of particles of the
    given material density: ``rho_m sum pi r^2 / A`` or ``rho_m sum 4/3 pi r^3 / V``."""
    if frame.radii is None:
        raise InputError("the mass density of the frames needs their radii (or [theory] density)")
    r = np.asarray(frame.radii, dtype=float)
    measure = np.pi * r**2 if frame.dim == 2 else 4.0 / 3.0 * np.pi * r**3
    return float(material_density * measure.sum() / frame.cell.volume)


def time_correlations_of(groups: Iterable[tuple[str, list[Sample]]], analysis: dict[str, Any], res, *,
                         timestep: float | None, material_density: float | None = None) -> dict[str, Any]:
    """The ``time`` tree of an :class:`~stresscorr.analysis.AnalysisResult`: ``C(q, t)`` at one of each
    pair of the result's band modes, over the trajectories ``groups`` (:func:`trajectories`), with the
    estimator's settings of the equal-time maps; ``mass_density`` when ``material_density`` is given."""
    from .analysis import _window
    from .correlation import StressCorrelation

    d = res.dim
    band_q = res.q.reshape(-1, d)[res.band_modes]
    keep = half_space(band_q)
    modes, q = res.band_modes[keep], band_q[keep]
    est = None
    series = []
    rho = None
    for label, frames in groups:
        if est is None:
            est = StressCorrelation(analysis["n_modes"], eps=analysis["eps"], mean=analysis["mean"],
                                    window=_window(analysis["window"], frames[0].periodic), source=analysis["source"],
                                    band=None, finufft_opts={"nthreads": 1})
            if material_density is not None:
                rho = particle_mass_density(frames[0], material_density)
        series.append(fourier_series(frames, est, modes, timestep=timestep, label=label))
    max_lag = None if analysis.get("time_max_lag", "auto") == "auto" else int(analysis["time_max_lag"])
    tc = measure_time_correlations(series, q=q, modes=modes, spacing=res.spacing,
                                   n_blocks=analysis.get("time_blocks", 4), max_lag=max_lag)
    tree = tc.to_tree()
    if rho is not None:
        tree["mass_density"] = rho
    return tree
