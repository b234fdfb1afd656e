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
from .fourier import FourierTransform, check_grid, check_n_modes, wavevectors
from .modes import ModeLayout, mode_layout
from .profiles import (
    AngularBinning,
    AngularProfile,
    ForceBalance,
    PlanarBinning,
    SphericalBinning,
    SphericalProfile,
    force_balance_spectrum,
    force_balance_sums,
    force_balance_terms,
    theta_centres,
)
from .statistics import RunningStats
from .windows import check_window, window_weights

__all__ = ["NotComputedError", "StressCorrelation"]

MEANS: tuple[str, ...] = ("field", "particle")
SOURCES: tuple[str, ...] = ("particles", "bonds")
#: The dimensions of the samples an estimator takes; every shape follows from the notation
#: of the first sample's dimension.
DIMENSIONS: tuple[int, ...] = (2, 3)
#: How each dimension stores its maps (:mod:`stresscorr.correlation.modes`): 2D keeps every
#: mode (its maps unchanged to the last bit), 3D one of each pair (q, -q) (half the memory).
LAYOUT: dict[int, str] = {2: "full", 3: "hermitian"}
#: The planar cuts of a 3D estimator by default: q_z = 0, the (110) plane, and the plane
#: perpendicular to the body diagonal.
PLANES: tuple[tuple[float, float, float], ...] = ((0.0, 0.0, 1.0), (1.0, 1.0, 0.0), (1.0, 1.0, 1.0))
_BOX_RTOL = 1e-9
#: Modes per block of the correlation products (21 x 16384 float64: 2.8 MB).
_MODE_BLOCK = 1 << 14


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


def _planes(value: Any) -> tuple[tuple[float, float, float], ...]:
    try:
        planes = tuple(tuple(float(c) for c in n) for n in value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"planes must be a sequence of 3-vectors (plane normals), got {value!r}") from exc
    for n in planes:
        if len(n) != 3 or not all(np.isfinite(n)) or not any(n):
            raise ValueError(f"each plane normal must be a finite non-zero 3-vector, got {n!r} in planes={value!r}")
    unit = [tuple(np.round(np.asarray(n) / np.linalg.norm(n), 12)) for n in planes]
    if len(set(unit)) != len(unit):
        raise ValueError(f"planes must be distinct directions (each is one planar cut), got planes={value!r}")
    return planes


class StressCorrelation:
    r"""Stress-stress correlations ``C_ab(q)`` of an ensemble of 2D or 3D samples.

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

    In 3D everything reads with volumes: ``q = 2 pi (n / Lx, m / Ly, l / Lz)`` on the
    ``(M, M, M)`` grid (finufft's type 1 in 3D), components in the Voigt order
    ``(xx, yy, zz, yz, xz, xy)``, ``a_p`` the particle volumes, ``A`` the box volume
    ``V = Lx Ly Lz``; white noise gives ``(V / N) Sigma``. The dimension of an estimator is
    that of its first sample (:attr:`dim`; a sample of another dimension is refused until
    a ``reset``).

    A tilted (triclinic, sheared) cell, a :class:`~stresscorr.box.Box` with a ``tilt``, reads
    the same on its reciprocal lattice: mode ``n`` is ``q = 2 pi H^-T n`` (``H`` the edge
    matrix), the transform runs on the fractional coordinates, and :attr:`qx`, :attr:`qy`
    (:attr:`qz`) are the Cartesian components of those ``q`` on the same ``(M,) * d`` array
    (no longer separable). Everything that bins or selects modes (profiles, q-cuts, the
    band, the force balance) reads these Cartesian ``q``; the band's ``a`` is still
    ``(V / N)^(1/d)``, ``V = det H``. On a tilted grid the modes of an angular bin are
    slightly uneven across the band (the grid is a sheared lattice: a bin may hold one mode
    more or less than its mirror), which the per-bin means absorb. A window tapers in the
    fractional coordinates (along the cell's faces). Samples of one estimator share the
    lengths and the tilt (tilts within ``1e-9`` of the longest length).

    Parameters
    ----------
    n_modes : int
        ``M``, modes per axis; the grid reaches ``|q| a`` of about ``pi M / N^(1/d)``.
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
        ``qa_min < |q| a <= qa_max``, ``a = (V_box / N)^(1/d)``; default ``(0, 1)``.
        ``None`` disables per-sample profiles.
    n_theta : int, keyword-only
        Angular bins over ``[0, 2 pi)`` (default 36): of the 2D profiles, and of the
        angle in the plane of the 3D planar cuts.
    rings : sequence of float, keyword-only
        ``|q| a`` of the q-cuts to accumulate (default none): rings in 2D, thin spherical
        shells in 3D.
    ring_half_width : float, keyword-only
        Half-width ``h`` of each ring in ``|q| a``: modes in ``(qa - h, qa + h]``.
    n_polar, n_azimuth : int, keyword-only
        3D only: bins of the polar angle over ``[0, pi]`` (default 18) and of the azimuth
        over ``[0, 2 pi)`` (default 36) of the spherical profiles.
    planes : sequence of 3-vectors, keyword-only
        3D only: the normals of the planar cuts (default :data:`PLANES`: ``q_z = 0``, the
        (110) plane, the (111) plane); ``()`` for none. See
        :mod:`stresscorr.correlation.profiles` for the modes and the angle of a cut.
    finufft_opts : dict, keyword-only
        Extra ``finufft.Plan`` options, e.g. ``{"nthreads": 1}``.

    Notes
    -----
    Samples are accumulated with streaming (Welford) statistics: maps are not kept, and
    :meth:`merge` combines estimators filled on disjoint samples (other processes).
    ``stderr`` is the standard error of the mean over samples (NaN for one sample).
    All samples of one estimator must share the box (relative tolerance 1e-9), so that
    the grids agree. The shapes of the maps (``M`` per axis, ``n`` components,
    ``n (n + 1) / 2`` stored correlations) come from the notation of the dimension.

    Memory. The statistics keep the ``n (n + 1) / 2`` independent components only (6 in
    2D, 21 in 3D), as ``(modes, components)`` float64 arrays: every mode in 2D, one of
    each pair ``(q, -q)`` in 3D (:mod:`stresscorr.correlation.modes`), i.e. about
    ``2 x 8 x 21 x M^3 / 2 = 168 M^3`` bytes for the mean and the sums of squares (352 MB
    at ``M = 128``), plus the last sample's map (half that). :attr:`mean`,
    :attr:`stderr`, :attr:`last_sample_map` and :meth:`sample_map` build the full
    ``(M,) * d + (n, n)`` array on each call: ``288 M^3`` bytes in 3D (604 MB at
    ``M = 128``); :meth:`component` reads one component, ``8 M^3`` bytes, and
    :meth:`correlations_at` the 21 components at chosen modes (a band).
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
        n_polar: int = 18,
        n_azimuth: int = 36,
        planes: Sequence[Sequence[float]] = PLANES,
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
        self.n_polar = check_integer("n_polar", n_polar, minimum=1)
        self.n_azimuth = check_integer("n_azimuth", n_azimuth, minimum=1)
        self.planes = _planes(planes)
        self._finufft_opts = finufft_opts
        # the 2D transform is built now: it validates eps and the finufft options
        self._fourier = FourierTransform(self.n_modes, n_trans=notation(2).n_components, eps=eps, finufft_opts=finufft_opts)
        self._transforms: dict[int, FourierTransform] = {2: self._fourier}
        self.eps = self._fourier.eps
        self.dim: int | None = None
        self._map: RunningStats | None = None
        self._last_map: np.ndarray | None = None
        self._geometry: tuple[Any, dict] | None = None
        self._cell: Box | None = None
        self._spacing: float | None = None

    # ------------------------------------------------------------------ state
    def _reset(self, dim: int) -> None:
        """Empty statistics for samples of ``dim`` dimensions."""
        self.dim = dim
        self._notation: Notation = notation(dim)
        self._layout: ModeLayout = mode_layout(self.n_modes, dim, LAYOUT[dim])
        stored = self._notation.n_correlations
        bins = (self.n_theta,) if dim == 2 else (self.n_polar, self.n_azimuth)
        self._cell = None
        self._spacing = None
        self._map = RunningStats((self._layout.n_stored, stored))
        self._last_map = None
        self._band = RunningStats(bins + (stored,))
        self._ring = {r: RunningStats(bins + (stored,)) for r in self.rings}
        self._plane = {n: RunningStats((self.n_theta, stored)) for n in self.planes} if dim == 3 else {}
        self._fb = RunningStats((3,))  # numerator, denominator, ratio
        self._counts: dict[Any, np.ndarray] = {}

    def _config(self) -> tuple:
        return (
            self.n_modes, self.mean_mode, self.window, self.source, self.band, self.n_theta, self.rings,
            self.ring_half_width, self.n_polar, self.n_azimuth, self.planes,
        )

    def _require(self) -> None:
        if self.n_samples == 0:
            raise NotComputedError("no sample accumulated yet: call compute() first")

    @property
    def _box(self) -> tuple[float, ...] | None:
        """The ensemble's box lengths (None before a compute)."""
        return None if self._cell is None else self._cell.lengths

    def _transform(self, dim: int) -> FourierTransform:
        if dim not in self._transforms:
            self._transforms[dim] = FourierTransform(
                self.n_modes, n_trans=notation(dim).n_components, eps=self.eps, finufft_opts=self._finufft_opts
            )
        return self._transforms[dim]

    # ------------------------------------------------------------------ per sample
    def _weights(self, sample: Sample) -> tuple[np.ndarray, np.ndarray, float]:
        """Points, weights (P, n) and the normalising area (volume in 3D) of one sample."""
        cell = sample.cell
        w_p = _window_weights(sample.positions, cell, self.window)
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
                weights = weights * _window_weights(points, cell, self.window)[:, None]
            if self.mean_mode == "particle":
                aw = sample.areas * w_p
                offset = weights.sum(axis=0) / aw.sum()
                points = np.concatenate([points, np.asarray(sample.positions)])
                weights = np.concatenate([weights, -aw[:, None] * offset[None, :]])
            return points, weights, area
        stress = np.asarray(sample.stress)
        n = notation(sample.dim).n_components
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
        bound (times the ``M^d`` modes a band may sum) stays below 1e300 nothing overflows.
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
            total > 0 and 2 * np.log10(total) - np.log10(area) + sample.dim * np.log10(self.n_modes) > 300
        ):
            raise ValueError(
                f"the stress field of this sample is too large for float64 (sum_p |a_p sigma_p| = {total:.3g}, "
                f"area {area:.3g}): C(q) would overflow; rescale the stresses or lengths"
            )
        return points, weights, area

    def _check_dim(self, sample: Sample) -> None:
        if sample.dim not in DIMENSIONS:  # pragma: no cover - Sample refuses these already
            raise ValueError(f"this estimator takes 2D or 3D samples, got a {sample.dim}D sample")

    def _prepare(self, sample: Sample) -> tuple[np.ndarray, np.ndarray, float]:
        """Everything that may refuse a sample, before any transform: checks and weights."""
        _check_sample(sample)
        self._check_dim(sample)
        check_grid(self.n_modes, sample.dim)
        if self.source == "bonds" and sample.contacts is None:
            raise ValueError("source='bonds' needs a sample with contacts (sample.contacts is None)")
        return self._checked_weights(sample)

    def fourier_stress(self, sample: Sample) -> np.ndarray:
        """``F_a(q)`` of one sample (weights, mean and window as configured), shape ``(n,) + (M,) * d``.

        ``(3, M, M)`` in 2D, ``(6, M, M, M)`` in 3D. ``q = 0`` is included as computed (it
        is the total weight, zero with ``mean="particle"``).
        """
        _check_sample(sample)
        self._check_dim(sample)
        points, weights, _ = self._checked_weights(sample)
        return self._transform(sample.dim)(points, weights, sample.cell)

    def sample_map(self, sample: Sample) -> np.ndarray:
        """``C_ab(q)`` of one sample alone, shape ``(M,) * d + (n, n)`` (not accumulated)."""
        points, weights, area = self._prepare(sample)
        layout = mode_layout(self.n_modes, sample.dim, LAYOUT[sample.dim])
        return _expand(self._correlate(points, weights, area, sample.cell, layout), layout, notation(sample.dim))

    def _correlate(self, points: np.ndarray, weights: np.ndarray, area: float, cell: Box, layout: ModeLayout) -> np.ndarray:
        """The stored map ``(n_stored, n (n + 1) / 2)`` of one sample's weights (``(M * M, 6)`` in 2D)."""
        f = self._transform(cell.dim)(points, weights, cell)
        ia, ib = np.array(notation(cell.dim).correlation_pairs).T
        out = np.empty((layout.n_stored, ia.size))
        for rows, piece in layout.pieces(f):
            # in blocks of modes: (n_corr, block) products that stay in cache, written as rows
            for start in range(0, piece.shape[1], _MODE_BLOCK):
                block = piece[:, start : start + _MODE_BLOCK]
                re, im = block.real, block.imag
                products = re[ia] * re[ib]
                products += im[ia] * im[ib]
                products /= area
                first = rows.start + start
                out[first : first + block.shape[1]] = products.T
        del f
        out[layout.zero_row] = 0.0  # q = 0
        return out

    def _check_reach(self, sample: Sample) -> None:
        top = self.band[1] if self.band else 0.0
        if self.rings:
            top = max(top, max(self.rings) + self.ring_half_width)
        if top == 0.0:
            return
        longest = _longest_edge(sample.cell)
        reach = 2.0 * np.pi * ((self.n_modes - 1) // 2) / longest * sample.spacing
        if top > reach:
            need = int(np.ceil(top / sample.spacing * longest / np.pi)) + 2
            raise ValueError(
                f"the profile band/rings reach |q| a = {top:g} but n_modes={self.n_modes} covers only "
                f"|q| a <= {reach:.3g} in every direction for this sample; use n_modes >= {need}, a smaller band, or band=None"
            )

    def compute(self, sample: Sample, reset: bool = True) -> "StressCorrelation":
        """Add one sample (after clearing the ensemble if ``reset``); returns ``self``.

        The sample is fully checked before the ensemble is touched: if it is refused
        (wrong box or dimension, grid too coarse for the band, no contacts for
        ``source="bonds"``), the accumulated statistics are unchanged.
        """
        _check_sample(sample)
        check_flag("reset", reset)
        if not reset and self.n_samples and sample.dim != self.dim:
            raise ValueError(
                f"this estimator holds {self.dim}D samples, got a {sample.dim}D sample; "
                "use one estimator per dimension (or reset=True)"
            )
        if not reset and self._cell is not None and not _same_cell(sample.cell, self._cell):
            raise ValueError(
                f"sample box {_cell_text(sample.cell)} differs from the ensemble's box {_cell_text(self._cell)}: "
                "the q grids would differ; use one estimator per box"
            )
        self._check_reach(sample)
        points, weights, area = self._prepare(sample)
        # nothing below refuses the sample: release what the new one replaces before its transform
        self._last_map = None
        if reset or self._map is None:
            self._reset(sample.dim)
        stored = self._correlate(points, weights, area, sample.cell, self._layout)
        del points, weights
        pushes, counts = (self._reduce_2d if sample.dim == 2 else self._reduce_3d)(stored, sample)
        for key, value in pushes:
            self._target(key).push(value)
        self._map.push(stored)
        self._last_map = stored
        self._counts.update(counts)
        self._cell = sample.cell
        self._spacing = sample.spacing
        return self

    def _target(self, key: Any) -> RunningStats:
        if key == "band":
            return self._band
        if key == "fb":
            return self._fb
        if isinstance(key, tuple):
            return self._plane[key[1]]
        return self._ring[key]

    def _reduce_2d(self, stored: np.ndarray, sample: Sample) -> tuple[list, dict]:
        """Per-sample profiles, force balance and q-cuts of a 2D map (the circle)."""
        map6 = stored.reshape(self._layout.shape + (stored.shape[1],))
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
        return pushes, counts

    def _geometry_3d(self, sample: Sample) -> dict:
        """The binnings of a 3D grid (sphere, planes, shells), built once per box and spacing."""
        key = (sample.box, sample.cell.tilt, sample.spacing)
        if self._geometry is not None and self._geometry[0] == key:
            return self._geometry[1]
        q = wavevectors(sample.cell, self.n_modes)
        a = sample.spacing
        out: dict[Any, Any] = {}
        if self.band is not None:
            sphere = SphericalBinning(q, a, self.band, self.n_polar, self.n_azimuth)
            out["band"] = sphere
            out["band_q"] = tuple(c.reshape(-1)[sphere.modes] for c in q)
            half_width = 0.5 * 2.0 * np.pi / _longest_edge(sample.cell)
            for n in self.planes:
                out[("plane", n)] = PlanarBinning(q, a, self.band, self.n_theta, np.asarray(n), half_width)
        h = self.ring_half_width
        for r in self.rings:
            out[r] = SphericalBinning(q, a, (max(r - h, 0.0), r + h), self.n_polar, self.n_azimuth)
        self._geometry = (key, out)
        return out

    def _reduce_3d(self, stored: np.ndarray, sample: Sample) -> tuple[list, dict]:
        """Per-sample spherical profile, planar cuts, force balance and shells of a 3D map."""
        geometry = self._geometry_3d(sample)
        layout = self._layout
        pushes: list[tuple[Any, np.ndarray]] = []
        counts: dict[Any, np.ndarray] = {}
        for key, binning in geometry.items():
            if key == "band_q":
                continue
            values = layout.gather(stored, binning.modes)
            pushes.append((key, binning.apply(values)))
            counts[key] = binning.counts
            if key == "band":
                num, den = (float(t.sum()) for t in force_balance_terms(geometry["band_q"], values))
                pushes.append(("fb", np.array([num, den, num / den if den > 0 else np.nan])))
        return pushes, counts

    def merge(self, other: "StressCorrelation") -> "StressCorrelation":
        """Fold in the samples of another estimator with the same settings; returns ``self``."""
        if not isinstance(other, StressCorrelation):
            raise TypeError(f"can only merge another StressCorrelation, got {type(other).__name__}")
        if other._config() != self._config():
            raise ValueError(f"cannot merge estimators with different settings: {other._config()} vs {self._config()}")
        if other.n_samples == 0:
            return self
        if self.n_samples and other.dim != self.dim:
            raise ValueError(f"cannot merge estimators of {other.dim}D samples into one of {self.dim}D samples")
        if self._cell is not None and other._cell is not None and not _same_cell(other._cell, self._cell):
            raise ValueError(
                f"cannot merge estimators of different boxes: {_cell_text(other._cell)} vs {_cell_text(self._cell)}"
            )
        if self.n_samples == 0:
            self._reset(other.dim)
        self._map.merge(other._map)
        self._band.merge(other._band)
        for r in self.rings:
            self._ring[r].merge(other._ring[r])
        for n in self._plane:
            self._plane[n].merge(other._plane[n])
        self._fb.merge(other._fb)
        self._counts = {**other._counts, **self._counts}
        if self._cell is None:
            self._cell, self._spacing = other._cell, other._spacing
            self._last_map = other._last_map
        return self

    # ------------------------------------------------------------------ results
    @property
    def n_samples(self) -> int:
        """Number of accumulated samples (0 before any compute)."""
        return 0 if self._map is None else self._map.n

    @property
    def box(self) -> tuple[float, ...]:
        """The box lengths of the ensemble (``cell.lengths``)."""
        self._require()
        return self._box

    @property
    def cell(self) -> Box:
        """The :class:`~stresscorr.box.Box` of the last sample (all share its lengths)."""
        self._require()
        return self._cell

    @property
    def correlation_names(self) -> tuple[str, ...]:
        """The independent components, in storage order (``xxxx, yyyy, xyxy, ...``; 21 in 3D)."""
        self._require()
        return self._notation.correlation_names

    @property
    def wavevectors(self) -> tuple[np.ndarray, ...]:
        """``(qx, qy[, qz])``: the ``(M,) * d`` wavevector grids, one per axis (``indexing='ij'``)."""
        self._require()
        return wavevectors(self._cell, self.n_modes)

    @property
    def qx(self) -> np.ndarray:
        """``(M,) * d`` x components of the wavevectors (``indexing='ij'``)."""
        return self.wavevectors[0]

    @property
    def qy(self) -> np.ndarray:
        """``(M,) * d`` y components of the wavevectors (``indexing='ij'``)."""
        return self.wavevectors[1]

    @property
    def qz(self) -> np.ndarray:
        """``(M, M, M)`` z components of the wavevectors of a 3D ensemble (``indexing='ij'``)."""
        self._require()
        if self.dim != 3:
            raise ValueError(f"a {self.dim}D ensemble has no qz: its wavevectors are (qx, qy)")
        return self.wavevectors[2]

    @property
    def last_sample_map(self) -> np.ndarray:
        """``C_ab(q)`` of the most recently computed sample alone, ``(M,) * d + (n, n)``.

        The map :meth:`compute` has just accumulated, kept so that per-sample analyses
        (e.g. jackknife resampling) need no second transform; same as :meth:`sample_map`.
        """
        self._require()
        if self._last_map is None:
            raise NotComputedError("no sample map kept: this estimator only merged the statistics of others")
        return _expand(self._last_map, self._layout, self._notation)

    @property
    def mean(self) -> np.ndarray:
        """Ensemble mean ``C_ab(q)``, shape ``(M,) * d + (n, n)``, symmetric in the last two axes (a new array)."""
        self._require()
        return _expand(self._map.mean, self._layout, self._notation)

    @property
    def stderr(self) -> np.ndarray:
        """Standard error of :attr:`mean` over samples, ``(M,) * d + (n, n)``; NaN for one sample."""
        self._require()
        return _expand(self._map.stderr, self._layout, self._notation)

    def component(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """``(mean, stderr)`` of one correlation component (e.g. ``"zzzz"``, ``"xzxy"``), each ``(M,) * d``.

        The memory-light way to read a 3D map: one component costs ``8 M^3`` bytes, the
        full :attr:`mean` 36 times that. ``name`` is one of :attr:`correlation_names`.
        """
        self._require()
        names = self._notation.correlation_names
        if name not in names:
            raise ValueError(f"unknown component {name!r}; choose one of {', '.join(names)}")
        mean, stderr = self._map.select((slice(None), names.index(name)))
        return self._layout.expand(mean[:, None])[..., 0], self._layout.expand(stderr[:, None])[..., 0]

    def correlations_at(self, modes: np.ndarray, *, of: str = "mean") -> np.ndarray:
        """The stored correlations at some grid modes, ``(len(modes), n (n + 1) / 2)`` in storage order.

        ``modes`` are flat indices into the ``(M,) * d`` grid (C order, e.g.
        ``np.flatnonzero(band_mask)``); ``of`` is ``"mean"``, ``"stderr"`` or ``"last"`` (the
        last sample's map). What a band-limited analysis (a fit, a jackknife over samples)
        reads without building a full map: the cost is that of the modes asked for.
        """
        self._require()
        kinds = ("mean", "stderr", "last")
        if of not in kinds:
            raise ValueError(f"of must be one of {', '.join(map(repr, kinds))}, got {of!r}")
        modes = np.asarray(modes)
        size = self.n_modes**self.dim
        if modes.ndim != 1 or modes.dtype.kind not in "iu" or (modes.size and (modes.min() < 0 or modes.max() >= size)):
            raise ValueError(f"modes must be a 1-D array of flat grid indices in [0, {size}), got {modes!r}")
        if of == "last":
            if self._last_map is None:
                raise NotComputedError("no sample map kept: this estimator only merged the statistics of others")
            return self._layout.gather(self._last_map, modes)
        rows = self._layout.rows[modes]
        mean, stderr = self._map.select((rows,))
        return mean if of == "mean" else stderr

    def angular_profile(self, *, normalized: bool = False) -> AngularProfile | SphericalProfile:
        """The band-averaged ``C(theta)`` (2D) or ``C(theta, phi)`` on the sphere (3D).

        See :mod:`stresscorr.correlation.profiles`; in 3D a :class:`SphericalProfile` of
        the 21 components.
        """
        self._require()
        if self.band is None:
            raise ValueError("no angular profile: the estimator was built with band=None")
        if self.dim == 3:
            prof = SphericalProfile.from_arrays(
                self._band.mean, self._band.stderr, self._counts["band"], self.band, self.n_samples, self._notation.correlation_names
            )
            return prof.normalize() if normalized else prof
        prof = AngularProfile.from_arrays(
            theta_centres(self.n_theta), self._band.mean, self._band.stderr, self._counts["band"], self.band, self.n_samples
        )
        return prof.normalize() if normalized else prof

    def q_cuts(self, *, normalized: bool = False) -> dict[float, AngularProfile | SphericalProfile]:
        """``C(theta)`` on each configured ring (a shell, ``C(theta, phi)``, in 3D), keyed by its ``|q| a``.

        ``normalized`` divides each ring by the maximum of its own ``C_xxxx``.
        """
        self._require()
        if not self.rings:
            raise ValueError("no q-cuts: the estimator was built with rings=()")
        out = {}
        h = self.ring_half_width
        for r, stats in self._ring.items():
            qa_range = (max(r - h, 0.0), r + h)
            if self.dim == 3:
                prof = SphericalProfile.from_arrays(
                    stats.mean, stats.stderr, self._counts[r], qa_range, self.n_samples, self._notation.correlation_names
                )
            else:
                prof = AngularProfile.from_arrays(
                    theta_centres(self.n_theta), stats.mean, stats.stderr, self._counts[r], qa_range, self.n_samples
                )
            out[r] = prof.normalize() if normalized else prof
        return out

    def planar_cuts(self, *, normalized: bool = False) -> dict[tuple[float, float, float], AngularProfile]:
        """The band's ``C(psi)`` in each configured plane of a 3D ensemble, keyed by the plane's normal.

        Each is an :class:`AngularProfile` of the 21 components over the angle ``psi`` in the
        plane (its axes: :func:`stresscorr.correlation.profiles.plane_axes`).
        ``normalized`` divides each cut by the maximum of its own ``C_xxxx``.
        """
        self._require()
        if self.dim != 3:
            raise ValueError(f"planar cuts are 3D: this ensemble is {self.dim}D (see angular_profile)")
        if self.band is None or not self.planes:
            raise ValueError("no planar cuts: the estimator was built with band=None or planes=()")
        out = {}
        for n, stats in self._plane.items():
            prof = AngularProfile.from_arrays(
                theta_centres(self.n_theta), stats.mean, stats.stderr, self._counts[("plane", n)], self.band,
                self.n_samples, self._notation.correlation_names,
            )
            out[n] = prof.normalize() if normalized else prof
        return out

    @property
    def force_balance(self) -> ForceBalance:
        """Force-balance ratio over the band: 0 transverse, ``1/d`` white noise, 1 longitudinal."""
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

        ``edges`` defaults to at most 16 rings (shells in 3D), each a whole number of grid
        steps wide and centred on multiples of the step, up to the largest ``|q| a`` the
        grid covers in every direction; ``a`` is the spacing of the last sample. Empty
        rings are NaN. No error bars.
        """
        self._require()
        a = self._spacing
        if edges is None:
            # rings of whole grid steps, centred on multiples of the step: none is empty
            step = 2.0 * np.pi / _longest_edge(self._cell) * a
            n_max = (self.n_modes - 1) // 2
            k = max(1, -(-n_max // 16))
            edges = step * (0.5 + k * np.arange(n_max // k + 1))
        try:
            e = np.asarray(edges, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"edges must be an increasing sequence of at least 2 values >= 0, got {edges!r}") from None
        if e.ndim != 1 or e.size < 2 or not np.all(np.isfinite(e)) or np.any(np.diff(e) <= 0) or e[0] < 0:
            raise ValueError(f"edges must be an increasing sequence of at least 2 values >= 0, got {edges!r}")
        if self.dim == 2:
            map6 = self._map.mean.reshape(self._layout.shape + (-1,))
            return 0.5 * (e[1:] + e[:-1]), force_balance_spectrum(self.qx, self.qy, map6, a, e)
        q = self.wavevectors
        mean = self._map.mean
        flat = tuple(c.reshape(-1) for c in q)
        qa = np.sqrt(_squared_norm(flat)) * a
        out = np.full(e.size - 1, np.nan)
        for k in range(e.size - 1):
            modes = np.flatnonzero((qa > e[k]) & (qa <= e[k + 1]))
            num, den = (float(t.sum()) for t in force_balance_terms(tuple(c[modes] for c in flat), self._layout.gather(mean, modes)))
            if den > 0:
                out[k] = num / den
        return 0.5 * (e[1:] + e[:-1]), out

    def __repr__(self) -> str:
        return (
            f"StressCorrelation(n_modes={self.n_modes}, eps={self.eps:g}, mean={self.mean_mode!r}, "
            f"window={self.window!r}, source={self.source!r}, band={self.band!r}, n_samples={self.n_samples})"
        )


def _longest_edge(cell: Box) -> float:
    """The longest edge vector's length (``max(lengths)`` of an orthogonal box).

    ``2 pi K / longest`` is the largest ``|q|`` that the modes ``|n_i| <= K`` cover in every
    direction: the reciprocal cell's face ``i`` lies ``2 pi / |a_i|`` from ``q = 0``.
    """
    return max(cell.lengths) if not cell.tilted else max(cell.edge_lengths)


def _same_cell(a: Box, b: Box) -> bool:
    """The same q grid: lengths within :data:`_BOX_RTOL` and tilts within ``_BOX_RTOL`` of the longest length."""
    if not np.allclose(a.lengths, b.lengths, rtol=_BOX_RTOL, atol=0.0):
        return False
    if not (a.tilted or b.tilted):
        return True
    return bool(np.all(np.abs(np.subtract(a.tilt, b.tilt)) <= _BOX_RTOL * max(a.lengths)))


def _cell_text(cell: Box) -> str:
    """The lengths of a box, and its tilt if it has one (messages)."""
    return f"{cell.lengths}" + (f" tilt {cell.tilt}" if cell.tilted else "")


def _window_weights(points: np.ndarray, cell: Box, window: Any) -> np.ndarray:
    """The window over the box at ``points``: per Cartesian axis when orthogonal, per fractional
    coordinate of a tilted cell (the taper follows its faces)."""
    if window is not None and cell.tilted:
        return window_weights(cell.fractional(points), (1.0,) * cell.dim, (0.0,) * cell.dim, window)
    return window_weights(points, cell.lengths, cell.origin, window)


def _squared_norm(q: tuple[np.ndarray, ...]) -> np.ndarray:
    """``|q|^2`` summed over the components in axis order (``qx qx + qy qy``)."""
    out = q[0] * q[0]
    for qk in q[1:]:
        out = out + qk * qk
    return out


def _expand(stored: np.ndarray, layout: ModeLayout, nt: Notation) -> np.ndarray:
    """A stored map ``(n_stored, n (n + 1) / 2)`` as the symmetric full map ``(M,) * d + (n, n)``.

    Component by component, so that the only full-size array is the result.
    """
    n = nt.n_components
    out = np.empty(layout.shape + (n, n))
    rows = None if layout.kind == "full" else layout.rows.reshape(layout.shape)
    full = stored.reshape(layout.shape + (-1,)) if rows is None else None
    for k, (a, b) in enumerate(nt.correlation_pairs):
        column = full[..., k] if rows is None else stored[:, k][rows]
        out[..., a, b] = column
        out[..., b, a] = column
    return out
