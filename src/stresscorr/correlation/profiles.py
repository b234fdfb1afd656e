r"""Angular profiles, q-cuts and the force-balance diagnostic of a correlation map.

All three reduce a map ``C_ab(q)`` on the ``M x M`` grid (see
:mod:`stresscorr.correlation.fourier`) over a set of modes selected by the
dimensionless wavenumber ``|q| a``, with ``a = sqrt(A_box / N)`` the mean spacing.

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

    The reported value is the ratio of the ensemble means of numerator and denominator;
    its standard error is that of the per-sample ratios.
Dimension
    2D only: the profiles bin the polar angle of ``q`` in the plane, and the
    force-balance sums are written out in the 2D components. The component names and
    their storage order come from :func:`stresscorr.theory.notation.notation` (2D).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..theory.notation import notation

__all__ = ["NAMES", "AngularBinning", "AngularProfile", "ForceBalance", "force_balance_spectrum", "force_balance_sums", "theta_centres"]

#: Names of the six stored components, in storage order.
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
        values = map6[self.mask]  # (n_band, 6)
        sums = np.stack([np.bincount(self.index, weights=values[:, k], minlength=self.n_theta) for k in range(values.shape[1])], axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            return sums / self.counts[:, None]


def theta_centres(n_theta: int) -> np.ndarray:
    """Bin centres ``(k + 1/2) 2 pi / n_theta``."""
    return (np.arange(n_theta) + 0.5) * (2.0 * np.pi / n_theta)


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


@dataclass(frozen=True)
class AngularProfile:
    """An angular profile ``C(theta)`` of the six components, with standard errors.

    Attributes
    ----------
    theta : (n_theta,) array
        Bin centres in ``[0, 2 pi)``.
    values, stderr : dict name -> (n_theta,) array
        Keyed ``xxxx, yyyy, xyxy, xxyy, xxxy, yyxy``.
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
            raise KeyError(f"unknown component {name!r}; choose one of {', '.join(NAMES)}")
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
    ) -> "AngularProfile":
        """Build from ``(n_theta, 6)`` arrays in the storage order of :data:`NAMES`."""
        return cls(
            theta=theta,
            values={n: mean6[:, k].copy() for k, n in enumerate(NAMES)},
            stderr={n: stderr6[:, k].copy() for k, n in enumerate(NAMES)},
            counts=counts.copy(),
            qa_range=(float(qa_range[0]), float(qa_range[1])),
            n_samples=int(n_samples),
        )

    def normalize(self) -> "AngularProfile":
        """Every component divided by the maximum of the ``C_xxxx`` profile (the paper's figures)."""
        if self.normalized:
            return self
        scale = float(np.nanmax(self.values["xxxx"]))
        if not np.isfinite(scale) or scale <= 0:
            raise ValueError(f"cannot normalise: max of C_xxxx(theta) is {scale!r} (must be > 0)")
        return AngularProfile(
            theta=self.theta,
            values={n: v / scale for n, v in self.values.items()},
            stderr={n: v / scale for n, v in self.stderr.items()},
            counts=self.counts,
            qa_range=self.qa_range,
            n_samples=self.n_samples,
            scale=scale,
            normalized=True,
        )


@dataclass(frozen=True)
class ForceBalance:
    """Force-balance ratio ``R`` over the low-``q`` band (0 transverse, 1/2 white, 1 longitudinal).

    Attributes
    ----------
    value : float
        Ratio of the ensemble-mean sums (see the module docstring).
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
