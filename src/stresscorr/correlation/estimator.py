r"""The ensemble estimator of stress-stress correlations, :class:`StressCorrelation`.

Written once for every dimension: what a sample contributes is its :mod:`.weights`, the
transform the :mod:`.fourier` adapter's, and everything that differs between 2D and 3D
(the stored modes, the angular bins and profiles, the planar cuts, the wavevector
components, the force balance's sums) the :mod:`.geometry` of the dimension, a table keyed
by ``d`` as the component notation is (:func:`stresscorr.theory.notation.notation`).
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from ..box import Box
from ..errors import StresscorrError
from ..sample import Sample
from ..theory.notation import Notation, notation
from ..validation import check_choice, check_flag, check_type
from .fourier import FourierTransform, check_grid, check_n_modes, wavevectors
from .geometry import GEOMETRIES, PLANES, Binnings, Geometry, Reductions, geometry, longest_edge
from .modes import ModeLayout, mode_layout, symmetric_map
from .profiles import AngularProfile, ForceBalance, SphericalProfile, theta_centres
from .statistics import RunningStats
from .weights import MEANS, SOURCES, Weighting
from .windows import check_window

__all__ = ["NotComputedError", "StressCorrelation"]

#: The dimensions of the samples an estimator takes (those of :data:`~.geometry.GEOMETRIES`);
#: every shape follows from the notation and the geometry of the first sample's dimension.
DIMENSIONS: tuple[int, ...] = tuple(GEOMETRIES)
_BOX_RTOL = 1e-9
#: Modes per block of the correlation products (21 x 16384 float64: 2.8 MB).
_MODE_BLOCK = 1 << 14


class NotComputedError(StresscorrError, RuntimeError):
    """A result was read before any sample was computed."""


def _check_sample(sample: Any) -> Sample:
    return check_type("sample", sample, Sample, must="be a stresscorr.Sample")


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
    a ``reset``); what it changes (stored modes, bins, profile types, planar cuts, the
    names of the wavevector components) is the table of :mod:`stresscorr.correlation.geometry`.
    :attr:`q` holds the grid's wavevectors as one ``(M,) * d + (d,)`` array, and
    :attr:`wavevectors` (:attr:`qx`, :attr:`qy`, :attr:`qz`) the same as one grid per axis.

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
        # the angular options, the same for every dimension (each geometry reads those it has)
        self._reductions = reductions = Reductions.checked(
            band=band, n_theta=n_theta, rings=rings, ring_half_width=ring_half_width,
            n_polar=n_polar, n_azimuth=n_azimuth, planes=planes,
        )
        self.band = reductions.band
        self.n_theta = reductions.n_theta
        self.rings = reductions.rings
        self.ring_half_width = reductions.ring_half_width
        self.n_polar = reductions.n_polar
        self.n_azimuth = reductions.n_azimuth
        self.planes = reductions.planes
        self._finufft_opts = finufft_opts
        # the transform of the first dimension is built now: it validates eps and the finufft options
        first = DIMENSIONS[0]
        self._fourier = FourierTransform(self.n_modes, n_trans=notation(first).n_components, eps=eps, finufft_opts=finufft_opts)
        self._transforms: dict[int, FourierTransform] = {first: self._fourier}
        self.eps = self._fourier.eps
        self._weighting = Weighting(self.source, self.mean_mode, self.window, self.n_modes, self.eps)
        self.dim: int | None = None
        self._geometry: Geometry | None = None
        self._map: RunningStats | None = None
        self._last_map: np.ndarray | None = None
        self._binnings: tuple[Any, Binnings] | None = None  # (the grid's key, its binnings)
        self._cell: Box | None = None
        self._spacing: float | None = None

    # ------------------------------------------------------------------ state
    def _reset(self, dim: int) -> None:
        """Empty statistics for samples of ``dim`` dimensions."""
        self.dim = dim
        self._notation: Notation = notation(dim)
        self._geometry = geometry(dim)
        self._layout: ModeLayout = mode_layout(self.n_modes, dim, self._geometry.layout)
        stored = self._notation.n_correlations
        self._cell = None
        self._spacing = None
        self._map = RunningStats((self._layout.n_stored, stored))
        self._last_map = None
        # the per-sample reductions, keyed as in stresscorr.correlation.geometry
        bins = self._geometry.bins(self._reductions)
        self._reduced = {key: RunningStats(shape + (stored,)) for key, shape in bins.items()}
        self._reduced["fb"] = RunningStats((3,))  # numerator, denominator, ratio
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
        """Points, weights (P, n) and the normalising area (volume in 3D) of one sample (:mod:`.weights`)."""
        return self._weighting(sample)

    def _checked_weights(self, sample: Sample) -> tuple[np.ndarray, np.ndarray, float]:
        """:meth:`_weights`, refusing a sample whose ``C(q)`` float64 cannot hold (:meth:`.Weighting.checked`)."""
        return self._weighting.checked(sample)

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

    def fourier_stress(self, sample: Sample, *, with_area: bool = False) -> np.ndarray | tuple[np.ndarray, float]:
        """``F_a(q)`` of one sample (weights, mean and window as configured), shape ``(n,) + (M,) * d``.

        ``(3, M, M)`` in 2D, ``(6, M, M, M)`` in 3D. ``q = 0`` is included as computed (it
        is the total weight, zero with ``mean="particle"``). ``with_area``: also the
        normalisation ``A`` of the maps (``C = Re[F F^*] / A``, class docstring).
        """
        _check_sample(sample)
        self._check_dim(sample)
        points, weights, area = self._checked_weights(sample)
        f = self._transform(sample.dim)(points, weights, sample.cell)
        return (f, float(area)) if with_area else f

    def sample_map(self, sample: Sample) -> np.ndarray:
        """``C_ab(q)`` of one sample alone, shape ``(M,) * d + (n, n)`` (not accumulated)."""
        points, weights, area = self._prepare(sample)
        layout = mode_layout(self.n_modes, sample.dim, geometry(sample.dim).layout)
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
        longest = longest_edge(sample.cell)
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
        values, counts = self._geometry.reduce(stored, self._layout, self._binnings_of(sample))
        for key, value in values.items():
            self._reduced[key].push(value)
        self._map.push(stored)
        self._last_map = stored
        self._counts.update(counts)
        self._cell = sample.cell
        self._spacing = sample.spacing
        return self

    def _binnings_of(self, sample: Sample) -> Binnings:
        """The binnings of the sample's grid (band, planes, rings), built once per box and spacing."""
        key = (sample.box, sample.cell.tilt, sample.spacing)
        if self._binnings is None or self._binnings[0] != key:
            q = wavevectors(sample.cell, self.n_modes)
            self._binnings = (key, self._geometry.binnings(q, sample.cell, sample.spacing, self._reductions))
        return self._binnings[1]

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
        for key, stats in self._reduced.items():
            stats.merge(other._reduced[key])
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
    def q(self) -> np.ndarray:
        """The grid's wavevectors as one array ``(M,) * d + (d,)``: ``q[..., k]`` is component ``k`` (a new array).

        ``q[i, j]`` (``q[i, j, l]`` in 3D) is the Cartesian wavevector of the mode at that
        grid index, in the ``indexing='ij'`` order of :attr:`mean`; the components are
        :attr:`wavevectors` stacked on a last axis (the package's ``(..., d)`` convention).
        """
        return np.stack(self.wavevectors, axis=-1)

    def _wavevector_component(self, name: str) -> np.ndarray:
        """The ``(M,) * d`` grid of one wavevector component, refusing one the dimension lacks."""
        self._require()
        names = self._geometry.wavevector_names
        if name not in names:
            raise ValueError(f"a {self.dim}D ensemble has no {name}: its wavevectors are ({', '.join(names)})")
        return self.wavevectors[names.index(name)]

    @property
    def qx(self) -> np.ndarray:
        """``(M,) * d`` x components of the wavevectors (``indexing='ij'``)."""
        return self._wavevector_component("qx")

    @property
    def qy(self) -> np.ndarray:
        """``(M,) * d`` y components of the wavevectors (``indexing='ij'``)."""
        return self._wavevector_component("qy")

    @property
    def qz(self) -> np.ndarray:
        """``(M, M, M)`` z components of the wavevectors of a 3D ensemble (``indexing='ij'``)."""
        return self._wavevector_component("qz")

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

    def _profile(self, key: Any, qa_range: tuple[float, float], normalized: bool) -> AngularProfile | SphericalProfile:
        """The profile of the band or a ring (the geometry's :attr:`~.geometry.Geometry.profile_type`)."""
        stats = self._reduced[key]
        prof = self._geometry.profile(
            stats.mean, stats.stderr, self._counts[key], qa_range, self.n_samples, self._notation.correlation_names,
            self._reductions,
        )
        return prof.normalize() if normalized else prof

    def angular_profile(self, *, normalized: bool = False) -> AngularProfile | SphericalProfile:
        """The band-averaged ``C(theta)`` (2D) or ``C(theta, phi)`` on the sphere (3D).

        See :mod:`stresscorr.correlation.profiles`; in 3D a :class:`SphericalProfile` of
        the 21 components.
        """
        self._require()
        if self.band is None:
            raise ValueError("no angular profile: the estimator was built with band=None")
        return self._profile("band", self.band, normalized)

    def q_cuts(self, *, normalized: bool = False) -> dict[float, AngularProfile | SphericalProfile]:
        """``C(theta)`` on each configured ring (a shell, ``C(theta, phi)``, in 3D), keyed by its ``|q| a``.

        ``normalized`` divides each ring by the maximum of its own ``C_xxxx``.
        """
        self._require()
        if not self.rings:
            raise ValueError("no q-cuts: the estimator was built with rings=()")
        return {r: self._profile(r, self._reductions.ring_range(r), normalized) for r in self.rings}

    def planar_cuts(self, *, normalized: bool = False) -> dict[tuple[float, float, float], AngularProfile]:
        """The band's ``C(psi)`` in each configured plane of a 3D ensemble, keyed by the plane's normal.

        Each is an :class:`AngularProfile` of the 21 components over the angle ``psi`` in the
        plane (its axes: :func:`stresscorr.correlation.profiles.plane_axes`).
        ``normalized`` divides each cut by the maximum of its own ``C_xxxx``.
        """
        self._require()
        if not self._geometry.planar:
            raise ValueError(f"planar cuts are 3D: this ensemble is {self.dim}D (see angular_profile)")
        if self.band is None or not self.planes:
            raise ValueError("no planar cuts: the estimator was built with band=None or planes=()")
        out = {}
        for n in self._geometry.planes(self._reductions):
            stats = self._reduced[("plane", n)]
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
        fb = self._reduced["fb"]
        mean = fb.mean
        return ForceBalance(
            value=float(mean[0] / mean[1]) if mean[1] > 0 else float("nan"),
            stderr=float(fb.stderr[2]),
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
            step = 2.0 * np.pi / longest_edge(self._cell) * a
            n_max = (self.n_modes - 1) // 2
            k = max(1, -(-n_max // 16))
            edges = step * (0.5 + k * np.arange(n_max // k + 1))
        try:
            e = np.asarray(edges, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"edges must be an increasing sequence of at least 2 values >= 0, got {edges!r}") from None
        if e.ndim != 1 or e.size < 2 or not np.all(np.isfinite(e)) or np.any(np.diff(e) <= 0) or e[0] < 0:
            raise ValueError(f"edges must be an increasing sequence of at least 2 values >= 0, got {edges!r}")
        spectrum = self._geometry.spectrum(self.wavevectors, self._map.mean, self._layout, a, e)
        return 0.5 * (e[1:] + e[:-1]), spectrum

    def __repr__(self) -> str:
        return (
            f"StressCorrelation(n_modes={self.n_modes}, eps={self.eps:g}, mean={self.mean_mode!r}, "
            f"window={self.window!r}, source={self.source!r}, band={self.band!r}, n_samples={self.n_samples})"
        )


#: The previous private name of :func:`~.geometry.longest_edge` (pipeline3d imports it).
_longest_edge = longest_edge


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


def _expand(stored: np.ndarray, layout: ModeLayout, nt: Notation) -> np.ndarray:
    """A stored map as the symmetric full map ``(M,) * d + (n, n)`` of the notation's components."""
    return symmetric_map(stored, layout, nt.correlation_pairs, nt.n_components)
