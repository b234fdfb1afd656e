r"""The ensemble estimator of stress-stress correlations, :class:`StressCorrelation`."""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from ..box import Box
from ..errors import StresscorrError
from ..sample import Sample
from ..theory.notation import Notation, notation
from ..validation import check_choice, check_flag, check_integer, check_type, require, to_float
from .bonds import bond_points
from .fourier import FourierTransform, check_n_modes, wavevectors
from .profiles import (
    AngularBinning,
    AngularProfile,
    ForceBalance,
    force_balance_spectrum,
    force_balance_sums,
    theta_centres,
)
from .statistics import RunningStats
from .windows import check_window, window_weights

__all__ = ["NotComputedError", "StressCorrelation"]

MEANS: tuple[str, ...] = ("field", "particle")
SOURCES: tuple[str, ...] = ("particles", "bonds")
#: The dimension of the samples an estimator takes (2D: the profiles and the force
#: balance are 2D); every shape below follows from its notation.
DIM = 2
_BOX_RTOL = 1e-9


class NotComputedError(StresscorrError, RuntimeError):
    """A result was read before any sample was computed."""


def _check_sample(sample: Any) -> Sample:
    return check_type("sample", sample, Sample, must="be a stresscorr.Sample")


def _qa_range(name: str, value: Any) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a pair (qa_min, qa_max), got {value!r}") from exc
    if not (np.isfinite(lo) and np.isfinite(hi) and 0.0 <= lo < hi):
        raise ValueError(f"{name} must satisfy 0 <= qa_min < qa_max (finite), got {value!r}")
    return lo, hi


class StressCorrelation:
    r"""Stress-stress correlations ``C_ab(q)`` of an ensemble of 2D samples.

    .. math::

       C_{ab}(q) = \frac{\langle \mathrm{Re}[F_a(q)\, F_b(q)^*] \rangle}{A},
       \qquad F_a(q) = \sum_p w(r_p)\, a_p\, \sigma^p_a\, e^{-i q \cdot r_p},

    on the periodic modes ``q = 2 pi (n / Lx, m / Ly)``, ``n, m`` in ``[-M/2, M/2)`` (see
    :mod:`stresscorr.correlation.fourier`), components ``a, b`` in ``(xx, yy, xy)``,
    stress tension positive, ``<.>`` the average over the computed samples, and
    ``C(q = 0) = 0``. ``A`` is the box area ``Lx Ly`` for a periodic sample without window
    and ``sum_p a_p w_p^2`` otherwise. This is the continuum convention of
    :func:`stresscorr.theory.stress_correlations`: the coarse-grained field is
    ``sigma(r) = sum_p a_p sigma_p delta(r - r_p)`` (``a_p sigma_p`` is each particle's
    virial, independent of how areas are assigned), its mean lives at ``q = 0`` only, and
    ``C`` is directly comparable to ``g A_a A_b / (A.S.A)``; for white noise of covariance
    ``Sigma`` it is flat at ``<a_p^2> N Sigma / A`` (``(A_box / N) Sigma`` for equal areas).

    Parameters
    ----------
    n_modes : int
        ``M``, modes per axis; the grid reaches ``|q| a`` of about ``pi M / sqrt(N)``.
    eps : float, keyword-only
        finufft tolerance (relative, see the Fourier module).
    mean : {"field", "particle"}, keyword-only
        ``"field"`` (default): transform ``a_p sigma_p`` as is and drop ``q = 0``.
        ``"particle"``: subtract the (area- and window-weighted) mean stress from every
        particle first, ``a_p (sigma_p - <sigma>)``. The two differ by
        ``<sigma> rho_a(q)``, ``rho_a(q) = sum_p a_p w_p e^{-i q.r_p}``: the mean stress
        times the fluctuation of the assigned areas, a spurious isotropic and
        non-force-balanced background whenever the areas are not a tiling (equal areas
        on displaced particles). With ``source="bonds"`` the mean of the bond field,
        ``sum_s w_s W_s / sum_p a_p w_p``, is removed as point weights
        ``-a_p w_p <sigma>`` at the particle centres. Use it for bounded samples, whose
        mean does not live at ``q = 0`` only.
    window : None, "hann", "tukey" or ("tukey", alpha), keyword-only
        Taper over the sample's box for bounded samples (see
        :mod:`stresscorr.correlation.windows` for the leakage it leaves).
    source : {"particles", "bonds"}, keyword-only
        ``"particles"``: each particle's stress at its centre. ``"bonds"``: each
        contact's stress spread along its two branch segments (needs
        ``sample.contacts``; exactly transverse for force-balanced central forces, see
        :mod:`stresscorr.correlation.bonds`).
    band : (float, float) or None, keyword-only
        ``(qa_min, qa_max)`` of the angular profile and force-balance band,
        ``qa_min < |q| a <= qa_max``, ``a = sqrt(A_box / N)``; default ``(0, 1)``.
        ``None`` disables per-sample profiles.
    n_theta : int, keyword-only
        Angular bins over ``[0, 2 pi)`` (default 36).
    rings : sequence of float, keyword-only
        ``|q| a`` of the q-cuts to accumulate (default none).
    ring_half_width : float, keyword-only
        Half-width ``h`` of each ring in ``|q| a``: modes in ``(qa - h, qa + h]``.
    finufft_opts : dict, keyword-only
        Extra ``finufft.Plan`` options, e.g. ``{"nthreads": 1}``.

    Notes
    -----
    Samples are accumulated with streaming (Welford) statistics: maps are not kept, and
    :meth:`merge` combines estimators filled on disjoint samples (other processes).
    ``stderr`` is the standard error of the mean over samples (NaN for one sample).
    All samples of one estimator must share the box (relative tolerance 1e-9), so that
    the grids agree. Samples are 2D (:data:`DIM`); the shapes of the maps (``M`` per
    axis, ``n`` components, ``n (n + 1) / 2`` stored correlations) come from the
    notation of that dimension.
    """

    def __init__(
        self,
        n_modes: int,
        *,
        eps: float = 1e-9,
        mean: str = "field",
        window: Any = None,
        source: str = "particles",
        band: tuple[float, float] | None = (0.0, 1.0),
        n_theta: int = 36,
        rings: Sequence[float] = (),
        ring_half_width: float = 0.05,
        finufft_opts: dict | None = None,
    ) -> None:
        self.n_modes = check_n_modes(n_modes)
        self.mean_mode = check_choice("mean", mean, MEANS)
        self.source = check_choice("source", source, SOURCES)
        self.window = check_window(window)
        self.band = None if band is None else _qa_range("band", band)
        self.n_theta = check_integer("n_theta", n_theta, minimum=1)
        h = to_float("ring_half_width", ring_half_width, must="be a number > 0", accept="any", exc=ValueError)
        require(np.isfinite(h) and h > 0, "ring_half_width", ring_half_width, must="be a finite number > 0")
        self.ring_half_width = h
        try:
            ring_list = [float(r) for r in rings]
        except (TypeError, ValueError) as exc:
            raise ValueError(f"rings must be a sequence of numbers |q| a > 0, got {rings!r}") from exc
        for r in ring_list:
            if not (np.isfinite(r) and r > 0):
                raise ValueError(f"ring |q| a values must be finite and > 0, got {r!r} in rings={rings!r}")
        if len(set(ring_list)) != len(ring_list):
            raise ValueError(f"rings must be distinct (each ring is one q-cut), got rings={rings!r}")
        self.rings = tuple(ring_list)
        self.dim = DIM
        self._notation: Notation = notation(self.dim)
        self._fourier = FourierTransform(self.n_modes, n_trans=self._notation.n_components, eps=eps, finufft_opts=finufft_opts)
        self.eps = self._fourier.eps
        self._reset()

    # ------------------------------------------------------------------ state
    def _reset(self) -> None:
        grid = (self.n_modes,) * self.dim
        stored = self._notation.n_correlations
        self._cell: Box | None = None
        self._spacing: float | None = None
        self._map = RunningStats(grid + (stored,))
        self._band = RunningStats((self.n_theta, stored))
        self._ring = {r: RunningStats((self.n_theta, stored)) for r in self.rings}
        self._fb = RunningStats((3,))  # numerator, denominator, ratio
        self._counts: dict[Any, np.ndarray] = {}

    def _config(self) -> tuple:
        return (self.n_modes, self.mean_mode, self.window, self.source, self.band, self.n_theta, self.rings, self.ring_half_width)

    def _require(self) -> None:
        if self._map.n == 0:
            raise NotComputedError("no sample accumulated yet: call compute() first")

    @property
    def _box(self) -> tuple[float, ...] | None:
        """The ensemble's box lengths (None before a compute)."""
        return None if self._cell is None else self._cell.lengths

    # ------------------------------------------------------------------ per sample
    def _weights(self, sample: Sample) -> tuple[np.ndarray, np.ndarray, float]:
        """Points, weights (P, n) and the normalising area of one sample."""
        cell = sample.cell
        w_p = window_weights(sample.positions, cell.lengths, cell.origin, self.window)
        if not np.any(w_p > 0):
            raise ValueError(
                f"the window {self.window} is zero at every particle of this sample "
                "(they all lie on the edges of its box): nothing to transform"
            )
        if sample.periodic and self.window is None:
            area = sample.box_area
        else:
            area = float(np.sum(sample.areas * w_p * w_p))
        if self.source == "bonds":
            q_max = float(np.sqrt(np.max(_squared_norm(wavevectors(cell, self.n_modes)))))
            points, weights = bond_points(sample, q_max, self.eps)
            if self.window is not None:
                weights = weights * window_weights(points, cell.lengths, cell.origin, self.window)[:, None]
            if self.mean_mode == "particle":
                aw = sample.areas * w_p
                offset = weights.sum(axis=0) / aw.sum()
                points = np.concatenate([points, np.asarray(sample.positions)])
                weights = np.concatenate([weights, -aw[:, None] * offset[None, :]])
            return points, weights, area
        stress = np.asarray(sample.stress)
        n = self._notation.n_components
        aw = sample.areas * w_p
        offset = np.average(stress, axis=0, weights=aw) if self.mean_mode == "particle" else np.zeros(n)
        # Built straight into a complex (n, N) buffer, handed to the adapter as its
        # (N, n) transpose: no real (N, n) intermediate (memory at N = 1e6).
        weights = np.zeros((n, sample.n_particles), dtype=complex)
        for k in range(n):
            np.multiply(stress[:, k] - offset[k], aw, out=weights.real[k])
        return np.asarray(sample.positions), weights.T, area

    def _checked_weights(self, sample: Sample) -> tuple[np.ndarray, np.ndarray, float]:
        """:meth:`_weights`, refusing a sample whose ``C(q)`` float64 cannot hold.

        ``|F_a(q)| <= W_a = sum_p |w_pa|`` for every mode, so ``C <= W^2 / A``: if that
        bound (times the ``M^2`` modes a band may sum) stays below 1e300 nothing overflows.
        """
        with np.errstate(over="ignore", invalid="ignore"):
            points, weights, area = self._weights(sample)
            total = float(np.max(np.sum(np.abs(weights), axis=0)))
        if not (np.isfinite(area) and area > 0):
            raise ValueError(
                f"the normalising area sum_p a_p w_p^2 of this sample is {area!r}: the window {self.window} is zero "
                "at every particle (all lie on the edges of the box) or the areas underflow"
            )
        if not np.isfinite(total) or (
            total > 0 and 2 * np.log10(total) - np.log10(area) + 2 * np.log10(self.n_modes) > 300
        ):
            raise ValueError(
                f"the stress field of this sample is too large for float64 (sum_p |a_p sigma_p| = {total:.3g}, "
                f"area {area:.3g}): C(q) would overflow; rescale the stresses or lengths"
            )
        return points, weights, area

    def _check_dim(self, sample: Sample) -> None:
        if sample.dim != self.dim:
            raise ValueError(f"this estimator takes {self.dim}D samples, got a {sample.dim}D sample")

    def fourier_stress(self, sample: Sample) -> np.ndarray:
        """``F_a(q)`` of one sample (weights, mean and window as configured), shape ``(3, M, M)``.

        ``q = 0`` is included as computed (it is the total weight, zero with
        ``mean="particle"``).
        """
        _check_sample(sample)
        self._check_dim(sample)
        points, weights, _ = self._checked_weights(sample)
        return self._fourier(points, weights, sample.cell)

    def sample_map(self, sample: Sample) -> np.ndarray:
        """``C_ab(q)`` of one sample alone, shape ``(M, M, 3, 3)`` (not accumulated)."""
        return _expand(self._map6(sample), self._notation)

    def _map6(self, sample: Sample) -> np.ndarray:
        """The stored correlations ``(M, M, 6)`` of one sample (``(M,) * d + (n (n + 1) / 2,)``)."""
        _check_sample(sample)
        self._check_dim(sample)
        if self.source == "bonds" and sample.contacts is None:
            raise ValueError("source='bonds' needs a sample with contacts (sample.contacts is None)")
        points, weights, area = self._checked_weights(sample)
        f = self._fourier(points, weights, sample.cell)
        re, im = f.real, f.imag
        pairs = self._notation.correlation_pairs
        out = np.empty((self.n_modes,) * self.dim + (len(pairs),))
        for k, (a, b) in enumerate(pairs):
            out[..., k] = re[a] * re[b] + im[a] * im[b]
        out /= area
        out[(self.n_modes // 2,) * self.dim] = 0.0  # q = 0
        return out

    def _check_reach(self, sample: Sample) -> None:
        top = self.band[1] if self.band else 0.0
        if self.rings:
            top = max(top, max(self.rings) + self.ring_half_width)
        if top == 0.0:
            return
        reach = 2.0 * np.pi * ((self.n_modes - 1) // 2) / max(sample.box) * sample.spacing
        if top > reach:
            need = int(np.ceil(top / sample.spacing * max(sample.box) / np.pi)) + 2
            raise ValueError(
                f"the profile band/rings reach |q| a = {top:g} but n_modes={self.n_modes} covers only "
                f"|q| a <= {reach:.3g} in every direction for this sample; use n_modes >= {need}, a smaller band, or band=None"
            )

    def compute(self, sample: Sample, reset: bool = True) -> "StressCorrelation":
        """Add one sample (after clearing the ensemble if ``reset``); returns ``self``.

        The sample is fully processed before the ensemble is touched: if it is refused
        (wrong box, grid too coarse for the band, no contacts for ``source="bonds"``), the
        accumulated statistics are unchanged.
        """
        _check_sample(sample)
        check_flag("reset", reset)
        if not reset and self._box is not None and not np.allclose(sample.box, self._box, rtol=_BOX_RTOL, atol=0.0):
            raise ValueError(
                f"sample box {sample.box} differs from the ensemble's box {self._box}: the q grids would differ; "
                "use one estimator per box"
            )
        self._check_reach(sample)
        map6 = self._map6(sample)
        qx, qy = wavevectors(sample.cell, self.n_modes)
        a = sample.spacing
        pushes: list[tuple[Any, np.ndarray]] = []
        counts: dict[Any, np.ndarray] = {}
        if self.band is not None:
            binning = AngularBinning(qx, qy, a, self.band, self.n_theta)
            num, den = force_balance_sums(qx, qy, map6, binning.mask)
            pushes.append(("band", binning.apply(map6)))
            pushes.append(("fb", np.array([num, den, num / den if den > 0 else np.nan])))
            counts["band"] = binning.counts
        for r in self.rings:
            h = self.ring_half_width
            binning = AngularBinning(qx, qy, a, (max(r - h, 0.0), r + h), self.n_theta)
            pushes.append((r, binning.apply(map6)))
            counts[r] = binning.counts
        if reset:
            self._reset()
        for key, value in pushes:
            target = self._band if key == "band" else self._fb if key == "fb" else self._ring[key]
            target.push(value)
        self._map.push(map6)
        self._last_map6 = map6
        self._counts.update(counts)
        self._cell = sample.cell
        self._spacing = a
        return self

    def merge(self, other: "StressCorrelation") -> "StressCorrelation":
        """Fold in the samples of another estimator with the same settings; returns ``self``."""
        if not isinstance(other, StressCorrelation):
            raise TypeError(f"can only merge another StressCorrelation, got {type(other).__name__}")
        if other._config() != self._config():
            raise ValueError(f"cannot merge estimators with different settings: {other._config()} vs {self._config()}")
        if other._map.n == 0:
            return self
        if self._box is not None and not np.allclose(other._box, self._box, rtol=_BOX_RTOL, atol=0.0):
            raise ValueError(f"cannot merge estimators of different boxes: {other._box} vs {self._box}")
        self._map.merge(other._map)
        self._band.merge(other._band)
        for r in self.rings:
            self._ring[r].merge(other._ring[r])
        self._fb.merge(other._fb)
        self._counts = {**other._counts, **self._counts}
        if self._cell is None:
            self._cell, self._spacing = other._cell, other._spacing
        return self

    # ------------------------------------------------------------------ results
    @property
    def n_samples(self) -> int:
        """Number of accumulated samples (0 before any compute)."""
        return self._map.n

    @property
    def box(self) -> tuple[float, float]:
        """The box lengths of the ensemble (``cell.lengths``)."""
        self._require()
        return self._box

    @property
    def cell(self) -> Box:
        """The :class:`~stresscorr.box.Box` of the last sample (all share its lengths)."""
        self._require()
        return self._cell

    @property
    def wavevectors(self) -> tuple[np.ndarray, ...]:
        """``(qx, qy)``: the ``(M, M)`` wavevector grids, one per axis (``indexing='ij'``)."""
        self._require()
        return wavevectors(self._cell, self.n_modes)

    @property
    def qx(self) -> np.ndarray:
        """``(M, M)`` x components of the wavevectors (``indexing='ij'``)."""
        return self.wavevectors[0]

    @property
    def qy(self) -> np.ndarray:
        """``(M, M)`` y components of the wavevectors (``indexing='ij'``)."""
        return self.wavevectors[1]

    @property
    def last_sample_map(self) -> np.ndarray:
        """``C_ab(q)`` of the most recently computed sample alone, ``(M, M, 3, 3)``.

        The map :meth:`compute` has just accumulated, kept so that per-sample analyses
        (e.g. jackknife resampling) need no second transform; same as :meth:`sample_map`.
        """
        self._require()
        return _expand(self._last_map6, self._notation)

    @property
    def mean(self) -> np.ndarray:
        """Ensemble mean ``C_ab(q)``, shape ``(M, M, 3, 3)``, symmetric in the last two axes."""
        self._require()
        return _expand(self._map.mean, self._notation)

    @property
    def stderr(self) -> np.ndarray:
        """Standard error of :attr:`mean` over samples, ``(M, M, 3, 3)``; NaN for one sample."""
        self._require()
        return _expand(self._map.stderr, self._notation)

    def angular_profile(self, *, normalized: bool = False) -> AngularProfile:
        """The band-averaged ``C(theta)`` (see :mod:`stresscorr.correlation.profiles`)."""
        self._require()
        if self.band is None:
            raise ValueError("no angular profile: the estimator was built with band=None")
        prof = AngularProfile.from_arrays(
            theta_centres(self.n_theta), self._band.mean, self._band.stderr, self._counts["band"], self.band, self.n_samples
        )
        return prof.normalize() if normalized else prof

    def q_cuts(self, *, normalized: bool = False) -> dict[float, AngularProfile]:
        """``C(theta)`` on each configured ring, keyed by its ``|q| a``.

        ``normalized`` divides each ring by the maximum of its own ``C_xxxx``.
        """
        self._require()
        if not self.rings:
            raise ValueError("no q-cuts: the estimator was built with rings=()")
        out = {}
        h = self.ring_half_width
        for r, stats in self._ring.items():
            prof = AngularProfile.from_arrays(
                theta_centres(self.n_theta), stats.mean, stats.stderr, self._counts[r], (max(r - h, 0.0), r + h), self.n_samples
            )
            out[r] = prof.normalize() if normalized else prof
        return out

    @property
    def force_balance(self) -> ForceBalance:
        """Force-balance ratio over the band: 0 transverse, 1/2 white noise, 1 longitudinal."""
        self._require()
        if self.band is None:
            raise ValueError("no force-balance diagnostic: the estimator was built with band=None")
        mean = self._fb.mean
        return ForceBalance(
            value=float(mean[0] / mean[1]) if mean[1] > 0 else float("nan"),
            stderr=float(self._fb.stderr[2]),
            numerator=float(mean[0]),
            denominator=float(mean[1]),
            qa_range=self.band,
            n_samples=self.n_samples,
        )

    def force_balance_spectrum(self, edges: Sequence[float] | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Force-balance ratio of the mean map in rings of ``|q| a``: ``(ring centres, R)``.

        ``edges`` defaults to at most 16 rings, each a whole number of grid steps wide and
        centred on multiples of the step, up to the largest ``|q| a`` the grid covers in
        every direction; ``a`` is the spacing of the last sample. Empty rings are NaN.
        No error bars.
        """
        self._require()
        a = self._spacing
        if edges is None:
            # rings of whole grid steps, centred on multiples of the step: none is empty
            step = 2.0 * np.pi / max(self._box) * a
            n_max = (self.n_modes - 1) // 2
            k = max(1, -(-n_max // 16))
            edges = step * (0.5 + k * np.arange(n_max // k + 1))
        try:
            e = np.asarray(edges, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"edges must be an increasing sequence of at least 2 values >= 0, got {edges!r}") from None
        if e.ndim != 1 or e.size < 2 or not np.all(np.isfinite(e)) or np.any(np.diff(e) <= 0) or e[0] < 0:
            raise ValueError(f"edges must be an increasing sequence of at least 2 values >= 0, got {edges!r}")
        return 0.5 * (e[1:] + e[:-1]), force_balance_spectrum(self.qx, self.qy, self._map.mean, a, e)

    def __repr__(self) -> str:
        return (
            f"StressCorrelation(n_modes={self.n_modes}, eps={self.eps:g}, mean={self.mean_mode!r}, "
            f"window={self.window!r}, source={self.source!r}, band={self.band!r}, n_samples={self.n_samples})"
        )


def _squared_norm(q: tuple[np.ndarray, ...]) -> np.ndarray:
    """``|q|^2`` summed over the components in axis order (``qx qx + qy qy``)."""
    out = q[0] * q[0]
    for qk in q[1:]:
        out = out + qk * qk
    return out


def _expand(map6: np.ndarray, nt: Notation) -> np.ndarray:
    """``(..., 6)`` in storage order to the symmetric ``(..., 3, 3)`` (``(..., n, n)``)."""
    n = nt.n_components
    out = np.empty(map6.shape[:-1] + (n, n))
    for k, (a, b) in enumerate(nt.correlation_pairs):
        out[..., a, b] = map6[..., k]
        out[..., b, a] = map6[..., k]
    return out

