"""Where the walls are: circle and annulus fits to the particles flagged as touching them.

Conventions owned here
    * :func:`fit_annulus` fits the two walls (one common centre) to the particles
      flagged as touching them: a flagged particle's centre lies one radius from its wall
      (``|x_p - c| = R_in + r_p`` at the inner ring, ``R_out - r_p`` at the outer one).
    * :func:`fit_circle` is geometric (``sum (|x_k - c| - R)^2``), started from the
      algebraic (Kasa) fit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import least_squares

from ._plane import as_points
from .shapes import Annulus

__all__ = ["AnnulusFit", "fit_annulus", "fit_circle"]


def fit_circle(points: ArrayLike) -> tuple[tuple[float, float], float, float]:
    """Least-squares circle through points: ``(centre, radius, rms residual)``.

    An algebraic (Kasa) fit gives the start of a geometric fit that minimises
    ``sum (|x_k - c| - R)^2``.
    """
    p = as_points(points)
    if p.shape[0] < 3:
        raise ValueError(f"a circle fit needs at least 3 points, got {p.shape[0]}")
    a = np.column_stack([2 * p, np.ones(len(p))])
    sol, *_ = np.linalg.lstsq(a, (p**2).sum(axis=1), rcond=None)
    c0 = sol[:2]
    r0 = np.sqrt(max(sol[2] + c0 @ c0, 0.0))

    def residual(x: np.ndarray) -> np.ndarray:
        return np.hypot(p[:, 0] - x[0], p[:, 1] - x[1]) - x[2]

    fit = least_squares(residual, np.r_[c0, r0])
    rms = float(np.sqrt(np.mean(fit.fun**2)))
    return (float(fit.x[0]), float(fit.x[1])), float(fit.x[2]), rms


@dataclass(frozen=True)
class AnnulusFit:
    """Result of :func:`fit_annulus`. Lengths in the units of the positions.

    Attributes
    ----------
    centre : (float, float)
        Common centre of both rings.
    inner_radius, outer_radius : float
        Radii of the walls.
    inner_rms, outer_rms : float
        RMS of the residuals ``|x_p - c| -/+ r_p - R`` of the flagged particles.
    n_inner, n_outer : int
        Number of flagged particles used.
    separate_centres : ((float, float), (float, float))
        Centres of independent circle fits to the flagged centres of each ring (a
        consistency check of the common centre).
    """

    centre: tuple[float, float]
    inner_radius: float
    outer_radius: float
    inner_rms: float
    outer_rms: float
    n_inner: int
    n_outer: int
    separate_centres: tuple[tuple[float, float], tuple[float, float]]

    @property
    def annulus(self) -> Annulus:
        """The fitted domain between the walls."""
        return Annulus(self.centre, self.inner_radius, self.outer_radius)

    def describe(self) -> dict:
        return {
            "centre": list(self.centre),
            "inner_radius": self.inner_radius,
            "outer_radius": self.outer_radius,
            "inner_rms": self.inner_rms,
            "outer_rms": self.outer_rms,
            "n_inner": self.n_inner,
            "n_outer": self.n_outer,
            "separate_centres": [list(c) for c in self.separate_centres],
        }

    def report(self) -> str:
        """A printable one-line summary."""
        return (
            f"annulus fit: centre ({self.centre[0]:.1f}, {self.centre[1]:.1f}); inner wall "
            f"{self.inner_radius:.1f} (rms {self.inner_rms:.2f}, {self.n_inner} particles); outer wall "
            f"{self.outer_radius:.1f} (rms {self.outer_rms:.2f}, {self.n_outer} particles)"
        )


def fit_annulus(
    positions: ArrayLike,
    radii: ArrayLike,
    edge_flags: ArrayLike,
    *,
    inner_flag: int = -1,
    outer_flag: int = 1,
) -> AnnulusFit:
    """Fit an annulus to the particles flagged as touching its rings.

    A particle touching the inner wall (radius ``R_in``) has its centre at
    ``|x_p - c| = R_in + r_p``; one touching the outer wall at ``R_out - r_p``. The fit
    minimises the sum of the squared residuals of both sets over ``(c, R_in, R_out)``
    (scipy ``least_squares``), started from a circle fit to the outer centres.

    Parameters
    ----------
    positions : array_like, shape (N, 2)
        Particle centres (several frames may be stacked: the rings do not move).
    radii : array_like, shape (N,)
    edge_flags : array_like of int, shape (N,)
        ``inner_flag`` marks particles touching the inner ring, ``outer_flag`` the
        outer ring (PeGS annulus convention: -1 and 1; 0 is interior).

    Returns
    -------
    AnnulusFit
    """
    p = as_points(positions)
    r = np.asarray(radii, dtype=float)
    flags = np.asarray(edge_flags)
    if r.shape != (len(p),) or flags.shape != (len(p),):
        raise ValueError(f"radii and edge_flags must have shape ({len(p)},), got {r.shape} and {flags.shape}")
    inner = flags == inner_flag
    outer = flags == outer_flag
    for name, mask, flag in (("inner", inner, inner_flag), ("outer", outer, outer_flag)):
        if mask.sum() < 3:
            raise ValueError(
                f"fit_annulus needs >= 3 particles flagged {flag} ({name} ring), got {int(mask.sum())}; "
                f"flags present: {sorted(set(np.unique(flags).tolist()))}"
            )
    c_in, r_in, _ = fit_circle(p[inner])
    c_out, r_out, _ = fit_circle(p[outer])

    def residual(x: np.ndarray) -> np.ndarray:
        rho = np.hypot(p[:, 0] - x[0], p[:, 1] - x[1])
        return np.r_[rho[inner] - r[inner] - x[2], rho[outer] + r[outer] - x[3]]

    start = np.r_[c_out, r_in - r[inner].mean(), r_out + r[outer].mean()]
    fit = least_squares(residual, start)
    cx, cy, rin, rout = (float(v) for v in fit.x)
    n_in = int(inner.sum())
    res_in, res_out = fit.fun[:n_in], fit.fun[n_in:]
    return AnnulusFit(
        centre=(cx, cy),
        inner_radius=rin,
        outer_radius=rout,
        inner_rms=float(np.sqrt(np.mean(res_in**2))),
        outer_rms=float(np.sqrt(np.mean(res_out**2))),
        n_inner=n_in,
        n_outer=int(outer.sum()),
        separate_centres=(c_in, c_out),
    )
