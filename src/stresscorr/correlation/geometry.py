r"""What the dimension decides in a correlation map: one :class:`Geometry` per ``d``, in one table.

:class:`~stresscorr.correlation.StressCorrelation` is written once for any dimension. Every
difference between a 2D and a 3D ensemble is a field or a method of the geometry of its
dimension (:data:`GEOMETRIES`, :func:`geometry`), as the notation of the components is
:func:`stresscorr.theory.notation.notation` of it:

=====================  ===================================  =========================================
                       2D (:class:`Circle`)                 3D (:class:`Sphere`)
=====================  ===================================  =========================================
stored modes           ``"full"``: every mode (the maps     ``"hermitian"``: one of each pair
(:mod:`.modes`)        unchanged to the last bit)           ``(q, -q)`` (half the memory)
wavevector components  ``qx, qy``                           ``qx, qy, qz``
band and ring bins     ``(n_theta,)`` over the circle       ``(n_polar, n_azimuth)`` over the sphere
                       (:class:`AngularBinning`)            (:class:`SphericalBinning`)
their profiles         :class:`AngularProfile`              :class:`SphericalProfile`
planar cuts            none                                 ``(n_theta,)`` in each plane of ``planes``
                                                            (:class:`PlanarBinning`)
force balance          :func:`force_balance_sums` on the    :func:`force_balance_terms` at the
                       grid (its own order of sums)         modes read through the layout
=====================  ===================================  =========================================

(classes and functions of :mod:`stresscorr.correlation.profiles`). Each geometry keeps the
arithmetic its dimension had before there was a table, so the maps, profiles and force
balance of either are the same to the last bit.

Conventions owned here
    * The reductions of a map (:class:`Reductions`: the band, the rings, the bins, the
      planes) are the estimator's options, the same for every dimension; a geometry reads
      the ones that apply to it (a 2D ensemble ignores ``n_polar``, ``n_azimuth`` and
      ``planes``).
    * The per-sample reductions are keyed ``"band"`` (the band's profile), each ring's
      ``|q| a`` (its q-cut), ``("plane", normal)`` (a planar cut) and ``"fb"`` (the band's
      force-balance numerator, denominator and their ratio); the keys of their running
      statistics and of their mode counts are the same.
    * :data:`PLANES`: the planar cuts of a 3D ensemble by default.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Mapping, Sequence

import numpy as np

from ..box import Box
from ..validation import check_integer, require, to_float
from .modes import ModeLayout
from .profiles import (
    AngularBinning,
    AngularProfile,
    PlanarBinning,
    SphericalBinning,
    SphericalProfile,
    force_balance_spectrum,
    force_balance_sums,
    force_balance_terms,
    theta_centres,
)

__all__ = ["GEOMETRIES", "PLANES", "Binnings", "Circle", "Geometry", "Reductions", "Sphere", "geometry", "longest_edge"]

#: The planar cuts of a 3D estimator by default: q_z = 0, the (110) plane, and the plane
#: perpendicular to the body diagonal.
PLANES: tuple[tuple[float, float, float], ...] = ((0.0, 0.0, 1.0), (1.0, 1.0, 0.0), (1.0, 1.0, 1.0))


def longest_edge(cell: Box) -> float:
    """The longest edge vector's length (``max(lengths)`` of an orthogonal box).

    ``2 pi K / longest`` is the largest ``|q|`` that the modes ``|n_i| <= K`` cover in every
    direction: the reciprocal cell's face ``i`` lies ``2 pi / |a_i|`` from ``q = 0``.
    """
    return max(cell.lengths) if not cell.tilted else max(cell.edge_lengths)


def squared_norm(q: Sequence[np.ndarray]) -> np.ndarray:
    """``|q|^2`` summed over the components in axis order (``qx qx + qy qy``)."""
    out = q[0] * q[0]
    for qk in q[1:]:
        out = out + qk * qk
    return out


def _qa_range(name: str, value: Any) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be a pair (qa_min, qa_max), got {value!r}") from exc
    if not (np.isfinite(lo) and np.isfinite(hi) and 0.0 <= lo < hi):
        raise ValueError(f"{name} must satisfy 0 <= qa_min < qa_max (finite), got {value!r}")
    return lo, hi


def _rings(rings: Any) -> tuple[float, ...]:
    try:
        ring_list = [float(r) for r in rings]
    except (TypeError, ValueError) as exc:
        raise ValueError(f"rings must be a sequence of numbers |q| a > 0, got {rings!r}") from exc
    for r in ring_list:
        if not (np.isfinite(r) and r > 0):
            raise ValueError(f"ring |q| a values must be finite and > 0, got {r!r} in rings={rings!r}")
    if len(set(ring_list)) != len(ring_list):
        raise ValueError(f"rings must be distinct (each ring is one q-cut), got rings={rings!r}")
    return tuple(ring_list)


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


@dataclass(frozen=True)
class Reductions:
    """The reductions of a map an estimator was built with (its options, the same in every dimension).

    See :class:`~stresscorr.correlation.StressCorrelation` for each; build with :meth:`checked`.
    """

    band: tuple[float, float] | None
    n_theta: int
    rings: tuple[float, ...]
    ring_half_width: float
    n_polar: int
    n_azimuth: int
    planes: tuple[tuple[float, float, float], ...]

    @classmethod
    def checked(
        cls,
        *,
        band: Any,
        n_theta: Any,
        rings: Any,
        ring_half_width: Any,
        n_polar: Any,
        n_azimuth: Any,
        planes: Any,
    ) -> "Reductions":
        """The options checked one by one, in this order, each refusal naming the bad value."""
        band = None if band is None else _qa_range("band", band)
        n_theta = check_integer("n_theta", n_theta, minimum=1)
        h = to_float("ring_half_width", ring_half_width, must="be a number > 0", accept="any", exc=ValueError)
        require(np.isfinite(h) and h > 0, "ring_half_width", ring_half_width, must="be a finite number > 0")
        return cls(
            band=band,
            n_theta=n_theta,
            rings=_rings(rings),
            ring_half_width=h,
            n_polar=check_integer("n_polar", n_polar, minimum=1),
            n_azimuth=check_integer("n_azimuth", n_azimuth, minimum=1),
            planes=_planes(planes),
        )

    def ring_range(self, ring: float) -> tuple[float, float]:
        """``(qa_min, qa_max)`` of the q-cut at ``|q| a = ring``: ``(ring - h, ring + h]``, clipped at 0."""
        h = self.ring_half_width
        return (max(ring - h, 0.0), ring + h)


@dataclass(frozen=True)
class Binnings:
    """The binnings of one grid and spacing (built once, read for every sample on it).

    Attributes
    ----------
    profiles : dict
        Key (module docstring: ``"band"``, a ring, ``("plane", normal)``) -> binning.
    band_q : tuple of arrays
        The wavevector components the band's force balance reads: the ``(M, M)`` grids in
        2D (read through the band's mask), their values at the band's modes in 3D.
    """

    profiles: dict[Any, Any]
    band_q: tuple[np.ndarray, ...]


def _ratio_row(num: float, den: float) -> np.ndarray:
    """The force-balance statistics of one sample: numerator, denominator, their ratio (NaN for 0)."""
    return np.array([num, den, num / den if den > 0 else np.nan])


class Geometry:
    """How one dimension reads a correlation map (module docstring); one per ``d`` in :data:`GEOMETRIES`.

    Attributes
    ----------
    dim : int
    layout : str
        The :class:`~stresscorr.correlation.modes.ModeLayout` kind of the stored maps.
    wavevector_names : tuple of str
        The wavevector components, in axis order (``("qx", "qy")``, ``("qx", "qy", "qz")``).
    planar : bool
        Whether the dimension has planar cuts.
    profile_type : type
        What :meth:`profile` builds (:class:`AngularProfile`, :class:`SphericalProfile`).
    """

    dim: int
    layout: str
    wavevector_names: tuple[str, ...]
    planar: bool
    profile_type: type

    def __repr__(self) -> str:
        return f"{type(self).__name__}(dim={self.dim})"

    # ------------------------------------------------------------------ what a dimension has
    def profile_bins(self, options: Reductions) -> tuple[int, ...]:
        """The bins of the band's profile and of every q-cut."""
        raise NotImplementedError

    def planes(self, options: Reductions) -> tuple[tuple[float, float, float], ...]:
        """The normals of the planar cuts this dimension takes (none without :attr:`planar`)."""
        return options.planes if self.planar else ()

    def bins(self, options: Reductions) -> dict[Any, tuple[int, ...]]:
        """The bins of every reduction, by key (``"fb"`` aside: three numbers)."""
        shape = self.profile_bins(options)
        out: dict[Any, tuple[int, ...]] = {"band": shape}
        out.update({ring: shape for ring in options.rings})
        out.update({("plane", n): (options.n_theta,) for n in self.planes(options)})
        return out

    # ------------------------------------------------------------------ per grid, per sample
    def _shell(self, q: tuple[np.ndarray, ...], spacing: float, qa_range: tuple[float, float], options: Reductions) -> Any:
        """The binning of the modes ``qa_min < |q| a <= qa_max`` by their direction."""
        raise NotImplementedError

    def _band_q(self, q: tuple[np.ndarray, ...], band: Any) -> tuple[np.ndarray, ...]:
        """:attr:`Binnings.band_q` of the band's binning."""
        raise NotImplementedError

    def binnings(self, q: tuple[np.ndarray, ...], cell: Box, spacing: float, options: Reductions) -> Binnings:
        """Every binning of the grid ``q`` (the wavevectors of ``cell``) with mean spacing ``a``."""
        out: dict[Any, Any] = {}
        band_q: tuple[np.ndarray, ...] = ()
        if options.band is not None:
            out["band"] = self._shell(q, spacing, options.band, options)
            band_q = self._band_q(q, out["band"])
            # a mode is in a plane within half the smallest grid step
            half_width = 0.5 * 2.0 * np.pi / longest_edge(cell)
            for n in self.planes(options):
                out[("plane", n)] = PlanarBinning(q, spacing, options.band, options.n_theta, np.asarray(n), half_width)
        for ring in options.rings:
            out[ring] = self._shell(q, spacing, options.ring_range(ring), options)
        return Binnings(out, band_q)

    def _values(self, stored: np.ndarray, layout: ModeLayout, binning: Any) -> np.ndarray:
        """What ``binning.apply`` takes from a stored map."""
        raise NotImplementedError

    def _force_balance(self, band_q: tuple[np.ndarray, ...], binning: Any, values: np.ndarray) -> tuple[float, float]:
        """The band's force-balance numerator and denominator from :meth:`_values` of its binning."""
        raise NotImplementedError

    def reduce(self, stored: np.ndarray, layout: ModeLayout, binnings: Binnings) -> tuple[dict, dict]:
        """One sample's stored map reduced: ``(values, counts)`` by key (module docstring)."""
        values: dict[Any, np.ndarray] = {}
        counts: dict[Any, np.ndarray] = {}
        for key, binning in binnings.profiles.items():
            at = self._values(stored, layout, binning)
            values[key] = binning.apply(at)
            counts[key] = binning.counts
            if key == "band":
                values["fb"] = _ratio_row(*self._force_balance(binnings.band_q, binning, at))
        return values, counts

    # ------------------------------------------------------------------ results
    def profile(
        self,
        mean: np.ndarray,
        stderr: np.ndarray,
        counts: np.ndarray,
        qa_range: tuple[float, float],
        n_samples: int,
        names: tuple[str, ...],
        options: Reductions,
    ) -> AngularProfile | SphericalProfile:
        """The :attr:`profile_type` of the band or a q-cut from its statistics ``bins + (n_corr,)``."""
        raise NotImplementedError

    def spectrum(
        self, q: tuple[np.ndarray, ...], stored: np.ndarray, layout: ModeLayout, spacing: float, edges: np.ndarray
    ) -> np.ndarray:
        """Force-balance ratio of a stored map in the rings ``edges[k] < |q| a <= edges[k + 1]`` (NaN when empty)."""
        raise NotImplementedError


class Circle(Geometry):
    """2D: angular bins over the circle, the full layout (module docstring)."""

    dim = 2
    layout = "full"
    wavevector_names = ("qx", "qy")
    planar = False
    profile_type = AngularProfile

    def profile_bins(self, options: Reductions) -> tuple[int, ...]:
        return (options.n_theta,)

    def _shell(self, q, spacing, qa_range, options):
        qx, qy = q
        return AngularBinning(qx, qy, spacing, qa_range, options.n_theta)

    def _band_q(self, q, band):
        return q

    def _values(self, stored, layout, binning):
        return stored.reshape(layout.shape + (stored.shape[1],))  # the full layout: the map itself

    def _force_balance(self, band_q, binning, values):
        qx, qy = band_q
        return force_balance_sums(qx, qy, values, binning.mask)

    def profile(self, mean, stderr, counts, qa_range, n_samples, names, options):
        return AngularProfile.from_arrays(theta_centres(options.n_theta), mean, stderr, counts, qa_range, n_samples, names)

    def spectrum(self, q, stored, layout, spacing, edges):
        qx, qy = q
        return force_balance_spectrum(qx, qy, stored.reshape(layout.shape + (-1,)), spacing, edges)


class Sphere(Geometry):
    """3D: bins over the sphere, planar cuts, the hermitian layout (module docstring)."""

    dim = 3
    layout = "hermitian"
    wavevector_names = ("qx", "qy", "qz")
    planar = True
    profile_type = SphericalProfile

    def profile_bins(self, options: Reductions) -> tuple[int, ...]:
        return (options.n_polar, options.n_azimuth)

    def _shell(self, q, spacing, qa_range, options):
        return SphericalBinning(q, spacing, qa_range, options.n_polar, options.n_azimuth)

    def _band_q(self, q, band):
        return tuple(c.reshape(-1)[band.modes] for c in q)

    def _values(self, stored, layout, binning):
        return layout.gather(stored, binning.modes)

    def _force_balance(self, band_q, binning, values):
        num, den = (float(t.sum()) for t in force_balance_terms(band_q, values))
        return num, den

    def profile(self, mean, stderr, counts, qa_range, n_samples, names, options):
        return SphericalProfile.from_arrays(mean, stderr, counts, qa_range, n_samples, names)

    def spectrum(self, q, stored, layout, spacing, edges):
        flat = tuple(c.reshape(-1) for c in q)
        qa = np.sqrt(squared_norm(flat)) * spacing
        out = np.full(edges.size - 1, np.nan)
        for k in range(edges.size - 1):
            modes = np.flatnonzero((qa > edges[k]) & (qa <= edges[k + 1]))
            num, den = (float(t.sum()) for t in force_balance_terms(tuple(c[modes] for c in flat), layout.gather(stored, modes)))
            if den > 0:
                out[k] = num / den
        return out


#: The geometry of each dimension an estimator takes.
GEOMETRIES: Mapping[int, Geometry] = MappingProxyType({2: Circle(), 3: Sphere()})


def geometry(dim: int) -> Geometry:
    """The :class:`Geometry` of dimension ``dim`` (2 or 3)."""
    if dim not in GEOMETRIES:
        raise ValueError(f"no correlation geometry for dimension {dim!r}; known: {sorted(GEOMETRIES)}")
    return GEOMETRIES[dim]
