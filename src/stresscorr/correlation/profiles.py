r"""Angular profiles, q-cuts and the force-balance diagnostic of a correlation map.

All three reduce a map ``C_ab(q)`` on the ``(M,) * d`` grid (see
:mod:`stresscorr.correlation.fourier`) over a set of modes selected by the
dimensionless wavenumber ``|q| a``, with ``a = (V_box / N)^(1/d)`` the mean spacing.
The geometry of the angles is that of the dimension: a circle in 2D
(:class:`AngularBinning`, :class:`AngularProfile`), a sphere and planes through it in 3D
(:class:`SphericalBinning`, :class:`SphericalProfile`, :class:`PlanarBinning`); the force
balance is written once for any dimension (:func:`force_balance_terms`).

Angular profile (the paper's ``C_ijkl(theta)``)
    The mean of ``C`` over the modes with ``qa_min < |q| a <= qa_max`` (default
    ``(0, 1]``: the low-``q`` band where continuum elasticity applies) whose angle
    ``theta = atan2(q_y, q_x)`` mod ``2 pi`` falls in each of ``n_theta`` equal bins over
    ``[0, 2 pi)`` (bin ``k`` covers ``[k, k + 1) 2 pi / n_theta`` and is reported at its
    centre). Bins without a mode are NaN. Since ``C`` of the theory depends on ``theta``
    only, this average is the paper's "integrate over ``q``". "Normalised" divides every
    component (and its standard error) by the maximum over bins of the ``C_xxxx``
    profile, as in the paper's figures; the uncertainty of that maximum is not propagated.
q-cuts
    The same angular binning on a ring ``|q| a`` in ``(qa - h, qa + h]``.
Standard errors
    From the sample-to-sample scatter of the per-sample profiles (the estimator bins
    every sample's map and keeps running statistics of the binned values), so they
    include the correlations between modes that a window or a finite box creates.
Force-balance diagnostic
    .. math::

       R = \frac{\sum_{q \in band} \langle |q_i\, s_{ij}(q)|^2 \rangle}
                {\sum_{q \in band} |q|^2 \langle s_{ij}(q)\, s_{ij}(q)^* \rangle},
       \qquad |s|^2 = |s_{xx}|^2 + |s_{yy}|^2 + 2 |s_{xy}|^2 .

    Since ``|s q| <= |s|_F |q|`` for a symmetric ``s``, ``0 <= R <= 1``:

    * ``R = 0`` for a force-balanced (transverse, Airy) field, ``q_i s_ij = 0``;
    * ``R = 1`` for a purely longitudinal field ``s_ij = q_i q_j phi / |q|^2``
      (``|s q|^2 = |q|^2 |phi|^2 = |q|^2 |s|^2``);
    * ``R = 1/2`` for white noise (shuffled stresses: ``C_ab(q) = Sigma_ab`` flat) of
      *any* covariance ``Sigma``, on a band symmetric under ``q_x <-> q_y`` and
      ``q_x -> -q_x`` (a square box): the numerator
      ``q_x^2 (S_xx + S_ss) + q_y^2 (S_ss + S_yy) + 2 q_x q_y (S_xs + S_ys)`` averages to
      ``|q|^2 (S_xx + S_yy + 2 S_ss) / 2``, half the denominator;
    * ``R = 1/2`` also, mode by mode, for a pure pressure field ``s_ij = p delta_ij``.

    In ``d`` dimensions, ``|s|^2 = sum_ij |s_ij|^2`` (off-diagonal components counted
    twice) and white noise, or a pressure field, gives ``R = 1/d`` (``1/3`` in 3D) on a band
    with the symmetry of a cube; 0 and 1 keep their meaning. The reported value is the
    ratio of the ensemble means of numerator and denominator; its standard error is that
    of the per-sample ratios.
Spherical profile (3D)
    The modes of the shell ``qa_min < |q| a <= qa_max`` binned by the polar angle
    ``theta = arccos(q_z / |q|)`` in ``n_polar`` equal bins over ``[0, pi]`` and the azimuth
    ``phi = atan2(q_y, q_x)`` mod ``2 pi`` in ``n_azimuth`` equal bins over ``[0, 2 pi)``
    (reported at the bin centres); values ``(n_polar, n_azimuth)`` per component, NaN in
    empty bins (near the poles, where a bin covers a small solid angle). The same on a
    thin shell is a 3D q-cut.
Planar cut (3D)
    The modes of the band that lie in the plane through ``q = 0`` perpendicular to a
    direction ``n`` (within half the smallest grid step, ``|q.n| <= pi / max(L)``: in a
    cubic box exactly the lattice plane for ``n`` = (001), (110), (111)), binned by their
    angle ``psi = atan2(q.v, q.u)`` in the plane like a 2D profile; ``u`` is the coordinate
    axis least aligned with ``n`` (the first of equals) made perpendicular to ``n``, and
    ``v = n x u`` (:func:`plane_axes`). For ``n = (0, 0, 1)``: ``u = x``, ``v = y``, the 2D
    convention; for ``(1, 1, 0)``: ``u = [001]``, ``v = [1-10]/sqrt 2``, so the body diagonal
    ``[1-11]`` is at ``psi = atan(sqrt 2) = 54.7 deg``.
Tilted (sheared) cells
    The wavevectors of a tilted cell are the Cartesian components of its reciprocal lattice
    (:mod:`stresscorr.correlation.fourier`); every reduction here reads them as full arrays,
    so nothing changes but the grid: its modes fall unevenly into the angular bins (a sheared
    lattice; a bin and its mirror hold equal counts), and the white-noise ``R = 1/d`` holds to
    that unevenness of the band.
Dimension
    The component names and their storage order come from
    :func:`stresscorr.theory.notation.notation` of the dimension (2D: six, 3D: 21).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from ..theory.notation import notation

__all__ = [
    "NAMES",
    "AngularBinning",
    "AngularProfile",
    "ForceBalance",
    "ModeBinning",
    "PlanarBinning",
    "SphericalBinning",
    "SphericalProfile",
    "force_balance_spectrum",
    "force_balance_sums",
    "force_balance_terms",
    "plane_axes",
    "theta_centres",
]

#: Names of the six stored components of a 2D map, in storage order.
NAMES: tuple[str, ...] = notation(2).correlation_names


class AngularBinning:
    """Linear map from a 6-component map ``(M, M, 6)`` to angular bins ``(n_theta, 6)``.

    Parameters
    ----------
    qx, qy : (M, M) arrays
        The grid's wavevectors.
    spacing : float
        ``a``; the band is selected on ``|q| a``.
    qa_range : (float, float)
        ``(qa_min, qa_max)``, modes with ``qa_min < |q| a <= qa_max``.
    n_theta : int
        Number of equal bins over ``[0, 2 pi)``.
    """

    def __init__(self, qx: np.ndarray, qy: np.ndarray, spacing: float, qa_range: tuple[float, float], n_theta: int):
        qa = np.hypot(qx, qy) * spacing
        lo, hi = qa_range
        self.mask = (qa > lo) & (qa <= hi)
        theta = np.mod(np.arctan2(qy[self.mask], qx[self.mask]), 2.0 * np.pi)
        self.index = np.minimum((theta / (2.0 * np.pi) * n_theta).astype(np.int64), n_theta - 1)
        self.n_theta = int(n_theta)
        self.counts = np.bincount(self.index, minlength=self.n_theta)

    def apply(self, map6: np.ndarray) -> np.ndarray:
        """Bin means, shape ``(n_theta, 6)``; NaN in empty bins."""
        return _bin_means(self.index, self.counts, map6[self.mask])  # (n_band, 6) values


def _bin_means(index: np.ndarray, counts: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Mean of the rows of ``values`` in each bin ``index``, ``(n_bins, n_corr)``; NaN in empty bins."""
    n = counts.size
    sums = np.stack([np.bincount(index, weights=values[:, k], minlength=n) for k in range(values.shape[1])], axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return sums / counts[:, None]


def _flat_band(q: tuple[np.ndarray, ...], spacing: float, qa_range: tuple[float, float]) -> np.ndarray:
    """Flat grid indices of the modes with ``qa_min < |q| a <= qa_max``."""
    q2 = q[0] * q[0]
    for c in q[1:]:
        q2 = q2 + c * c
    qa = np.sqrt(q2) * spacing
    lo, hi = qa_range
    return np.flatnonzero((qa > lo) & (qa <= hi))


def _angle_bins(angle: np.ndarray, period: float, n: int) -> np.ndarray:
    """Bin index of angles in ``[0, period]`` over ``n`` equal bins (the upper end in the last)."""
    return np.minimum((angle / period * n).astype(np.int64), n - 1)


class ModeBinning:
    """A set of grid modes (flat indices ``modes``) and the bin of each: a linear map to bin means.

    The base of the 3D binnings: :meth:`apply` takes the values *at* ``modes`` (a stored
    map read through its layout, see :mod:`stresscorr.correlation.modes`), :meth:`apply_map`
    a full ``(M,) * d + (n_corr,)`` map (e.g. a theory evaluated on the grid).
    """

    modes: np.ndarray
    index: np.ndarray
    shape: tuple[int, ...]

    @property
    def counts(self) -> np.ndarray:
        """Modes per bin, in the shape of the bins."""
        return np.bincount(self.index, minlength=int(np.prod(self.shape))).reshape(self.shape)

    def apply(self, values: np.ndarray) -> np.ndarray:
        """Bin means ``shape + (n_corr,)`` of ``values`` ``(len(modes), n_corr)``; NaN in empty bins."""
        out = _bin_means(self.index, self.counts.ravel(), values)
        return out.reshape(self.shape + (values.shape[1],))

    def apply_map(self, full_map: np.ndarray) -> np.ndarray:
        """:meth:`apply` of a full map ``(M,) * d + (n_corr,)``."""
        return self.apply(full_map.reshape(-1, full_map.shape[-1])[self.modes])


class SphericalBinning(ModeBinning):
    """Modes of a shell ``qa_min < |q| a <= qa_max``, binned by polar and azimuthal angle (module docstring).

    Parameters
    ----------
    q : (qx, qy, qz)
        The grid's wavevectors, each ``(M, M, M)``.
    spacing : float
        ``a``.
    qa_range : (float, float)
    n_polar, n_azimuth : int
        Equal bins of ``theta`` over ``[0, pi]`` and of ``phi`` over ``[0, 2 pi)``.
    """

    def __init__(self, q: tuple[np.ndarray, ...], spacing: float, qa_range: tuple[float, float], n_polar: int, n_azimuth: int):
        self.modes = _flat_band(q, spacing, qa_range)
        qx, qy, qz = (c.reshape(-1)[self.modes] for c in q)
        theta = np.arctan2(np.hypot(qx, qy), qz)  # in [0, pi]; arccos(qz / |q|) without rounding past 1
        phi = np.mod(np.arctan2(qy, qx), 2.0 * np.pi)
        self.shape = (int(n_polar), int(n_azimuth))
        self.index = _angle_bins(theta, np.pi, n_polar) * n_azimuth + _angle_bins(phi, 2.0 * np.pi, n_azimuth)


def plane_axes(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(n, u, v)``: the unit normal of a plane and its in-plane axes (module docstring, Planar cut)."""
    n = np.asarray(normal, dtype=float)
    n = n / np.sqrt(n @ n)
    axis = np.eye(3)[int(np.argmin(np.round(np.abs(n), 12)))]  # least aligned; the first of equals
    u = axis - n * (n @ axis)
    u /= np.sqrt(u @ u)
    return n, u, np.cross(n, u)


class PlanarBinning(ModeBinning):
    """Modes of a band in the plane perpendicular to ``normal``, binned by their angle in it (module docstring).

    Parameters
    ----------
    q : (qx, qy, qz)
    spacing : float
    qa_range : (float, float)
    n_theta : int
        Equal bins of ``psi`` over ``[0, 2 pi)``.
    normal : (3,) array
        Any non-zero direction (Cartesian, in q space).
    half_width : float
        Largest ``|q.n|`` of a mode in the plane, in units of ``q``.
    """

    def __init__(
        self,
        q: tuple[np.ndarray, ...],
        spacing: float,
        qa_range: tuple[float, float],
        n_theta: int,
        normal: np.ndarray,
        half_width: float,
    ):
        band = _flat_band(q, spacing, qa_range)
        vec = np.stack([c.reshape(-1)[band] for c in q], axis=1)
        self.normal, self.u, self.v = plane_axes(normal)
        keep = np.abs(vec @ self.normal) <= half_width
        self.modes = band[keep]
        psi = np.mod(np.arctan2(vec[keep] @ self.v, vec[keep] @ self.u), 2.0 * np.pi)
        self.shape = (int(n_theta),)
        self.index = _angle_bins(psi, 2.0 * np.pi, n_theta)


def theta_centres(n_theta: int) -> np.ndarray:
    """Bin centres ``(k + 1/2) 2 pi / n_theta``."""
    return (np.arange(n_theta) + 0.5) * (2.0 * np.pi / n_theta)


def force_balance_terms(q: tuple[np.ndarray, ...], values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per mode ``|q_i s_ij|^2`` and ``|q|^2 |s|^2`` from correlations, in any dimension.

    ``q`` holds the ``d`` components at ``K`` modes (each ``(K,)``), ``values`` the
    correlations there, ``(K, n_corr)`` in the storage order of ``notation(d)``:
    ``sum_j |sum_i q_i s_ij|^2 = sum_ik q_i q_k G_ik`` with ``G_ik = sum_j C[(i, j), (k, j)]``,
    and ``|s|^2 = sum_a w_a^2 C[a, a]`` (``w`` the Mandel weights). In 2D it is the formula
    of :func:`force_balance_sums` (which keeps its own order of sums).
    """
    dim = len(q)
    nt = notation(dim)
    column = {}
    for k, (a, b) in enumerate(nt.correlation_pairs):
        column[a, b] = column[b, a] = k
    num = np.zeros(values.shape[0])
    for i in range(dim):
        for k in range(i, dim):
            g = sum(values[:, column[nt.component(i, j), nt.component(k, j)]] for j in range(dim))
            num += (1.0 if i == k else 2.0) * q[i] * q[k] * g
    q2 = sum(c * c for c in q)
    den = q2 * sum(w * w * values[:, column[a, a]] for a, w in enumerate(nt.mandel_weights))
    return num, den


def force_balance_sums(qx: np.ndarray, qy: np.ndarray, map6: np.ndarray, mask: np.ndarray) -> tuple[float, float]:
    """Numerator ``sum |q_i s_ij|^2`` and denominator ``sum |q|^2 |s|^2`` over ``mask``.

    ``map6`` holds ``C`` in the storage order ``xxxx, yyyy, xyxy, xxyy, xxxy, yyxy``.
    """
    c = map6[mask]
    x, y = qx[mask], qy[mask]
    xxxx, yyyy, xyxy, xxxy, yyxy = (c[:, NAMES.index(name)] for name in ("xxxx", "yyyy", "xyxy", "xxxy", "yyxy"))
    num = x * x * (xxxx + xyxy) + y * y * (xyxy + yyyy) + 2.0 * x * y * (xxxy + yyxy)
    den = (x * x + y * y) * (xxxx + yyyy + 2.0 * xyxy)
    return float(num.sum()), float(den.sum())


def force_balance_spectrum(
    qx: np.ndarray, qy: np.ndarray, map6: np.ndarray, spacing: float, edges: np.ndarray
) -> np.ndarray:
    """Force-balance ratio ``R`` in rings ``edges[k] < |q| a <= edges[k + 1]`` (NaN when empty).

    Shows *where* in ``q`` a field departs from force balance (e.g. long-wavelength
    ringing at low ``q`` on top of a frozen balanced field).
    """
    qa = np.hypot(qx, qy) * spacing
    out = np.full(len(edges) - 1, np.nan)
    for k in range(len(edges) - 1):
        mask = (qa > edges[k]) & (qa <= edges[k + 1])
        num, den = force_balance_sums(qx, qy, map6, mask)
        if den > 0:
            out[k] = num / den
    return out


def _normalized(profile, what: str):
    """``profile`` with every component divided by the maximum of its ``C_xxxx`` (once)."""
    if profile.normalized:
        return profile
    scale = float(np.nanmax(profile.values["xxxx"]))
    if not np.isfinite(scale) or scale <= 0:
        raise ValueError(f"cannot normalise: max of {what} is {scale!r} (must be > 0)")
    return dataclasses.replace(
        profile,
        values={n: v / scale for n, v in profile.values.items()},
        stderr={n: v / scale for n, v in profile.stderr.items()},
        scale=scale,
        normalized=True,
    )


@dataclass(frozen=True)
class AngularProfile:
    """An angular profile ``C(theta)`` of the correlation components, with standard errors.

    2D: the six components around the circle. 3D planar cut: the 21 components around
    the plane (``theta`` is its angle ``psi``, see the module docstring).

    Attributes
    ----------
    theta : (n_theta,) array
        Bin centres in ``[0, 2 pi)``.
    values, stderr : dict name -> (n_theta,) array
        Keyed ``xxxx, yyyy, xyxy, xxyy, xxxy, yyxy`` (2D; the 21 names of ``notation(3)`` in 3D).
    counts : (n_theta,) int array
        Modes per bin (of the last sample's grid).
    qa_range : (float, float)
        The band ``qa_min < |q| a <= qa_max``.
    n_samples : int
    scale : float
        What the values were divided by: 1, or ``max C_xxxx(theta)`` when normalised.
    """

    theta: np.ndarray
    values: dict[str, np.ndarray]
    stderr: dict[str, np.ndarray]
    counts: np.ndarray
    qa_range: tuple[float, float]
    n_samples: int
    scale: float = 1.0
    normalized: bool = field(default=False)

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self.values:
            raise KeyError(f"unknown component {name!r}; choose one of {', '.join(self.values)}")
        return self.values[name]

    @classmethod
    def from_arrays(
        cls,
        theta: np.ndarray,
        mean6: np.ndarray,
        stderr6: np.ndarray,
        counts: np.ndarray,
        qa_range: tuple[float, float],
        n_samples: int,
        names: tuple[str, ...] = NAMES,
    ) -> "AngularProfile":
        """Build from ``(n_theta, n_corr)`` arrays in the storage order of ``names`` (default :data:`NAMES`, 2D)."""
        return cls(
            theta=theta,
            values={n: mean6[:, k].copy() for k, n in enumerate(names)},
            stderr={n: stderr6[:, k].copy() for k, n in enumerate(names)},
            counts=counts.copy(),
            qa_range=(float(qa_range[0]), float(qa_range[1])),
            n_samples=int(n_samples),
        )

    def normalize(self) -> "AngularProfile":
        """Every component divided by the maximum of the ``C_xxxx`` profile (the paper's figures)."""
        return _normalized(self, "C_xxxx(theta)")


@dataclass(frozen=True)
class SphericalProfile:
    """A profile ``C(theta, phi)`` on a shell of a 3D grid, with standard errors (module docstring).

    Attributes
    ----------
    theta : (n_polar,) array
        Polar bin centres in ``[0, pi]`` (angle from ``+q_z``).
    phi : (n_azimuth,) array
        Azimuthal bin centres in ``[0, 2 pi)`` (from ``+q_x`` towards ``+q_y``).
    values, stderr : dict name -> (n_polar, n_azimuth) array
        Keyed by the 21 correlation names of ``notation(3)`` (``xxxx``, ..., ``xzxy``).
    counts : (n_polar, n_azimuth) int array
        Modes per bin (of the last sample's grid).
    qa_range : (float, float)
    n_samples : int
    scale : float
        What the values were divided by: 1, or ``max C_xxxx(theta, phi)`` when normalised.
    """

    theta: np.ndarray
    phi: np.ndarray
    values: dict[str, np.ndarray]
    stderr: dict[str, np.ndarray]
    counts: np.ndarray
    qa_range: tuple[float, float]
    n_samples: int
    scale: float = 1.0
    normalized: bool = field(default=False)

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self.values:
            raise KeyError(f"unknown component {name!r}; choose one of {', '.join(self.values)}")
        return self.values[name]

    @classmethod
    def from_arrays(
        cls,
        mean: np.ndarray,
        stderr: np.ndarray,
        counts: np.ndarray,
        qa_range: tuple[float, float],
        n_samples: int,
        names: tuple[str, ...] = notation(3).correlation_names,
    ) -> "SphericalProfile":
        """Build from ``(n_polar, n_azimuth, n_corr)`` arrays in the storage order of ``names``."""
        n_polar, n_azimuth = mean.shape[:2]
        return cls(
            theta=(np.arange(n_polar) + 0.5) * (np.pi / n_polar),
            phi=theta_centres(n_azimuth),
            values={n: mean[..., k].copy() for k, n in enumerate(names)},
            stderr={n: stderr[..., k].copy() for k, n in enumerate(names)},
            counts=np.array(counts),
            qa_range=(float(qa_range[0]), float(qa_range[1])),
            n_samples=int(n_samples),
        )

    def normalize(self) -> "SphericalProfile":
        """Every component divided by the maximum of ``C_xxxx`` over the bins."""
        return _normalized(self, "C_xxxx(theta, phi)")


@dataclass(frozen=True)
class ForceBalance:
    """Force-balance ratio ``R`` over the low-``q`` band (0 transverse, 1/d white, 1 longitudinal).

    Attributes
    ----------
    value : float
        Ratio of the ensemble-mean sums (see the module docstring; white noise gives
        ``1/d``).
    stderr : float
        Standard error of the per-sample ratios (NaN for one sample).
    numerator, denominator : float
        Ensemble means of the two band sums (stress^2 x area / length^2 units).
    qa_range : (float, float)
    n_samples : int
    """

    value: float
    stderr: float
    numerator: float
    denominator: float
    qa_range: tuple[float, float]
    n_samples: int

    def __float__(self) -> float:
        return self.value
