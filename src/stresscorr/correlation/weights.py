r"""What an estimator transforms for one sample: the point weights of its stress and the measure ``A``.

A :class:`Weighting` is the part of an estimator's options that decides the field
(``source``, ``mean``, ``window``, and the grid and tolerance the bond quadrature needs);
called on a :class:`~stresscorr.sample.Sample` it returns ``(points, weights, A)``, the
``(P, d)`` points, the ``(P, n)`` weights handed to the Fourier adapter
(:mod:`stresscorr.correlation.fourier`) and the measure ``C`` is divided by.

Conventions owned here
    * ``source="particles"``: one point per particle, at its centre, with the weights
      ``a_p w_p (sigma_p - offset)`` (``w_p`` the window, ``offset`` 0 for ``mean="field"``,
      the ``a_p w_p``-weighted mean stress for ``mean="particle"``), built as a complex
      ``(n, N)`` buffer handed over as its transpose.
    * ``source="bonds"``: the quadrature points of each contact's two branch segments
      (:func:`~stresscorr.correlation.bonds.bond_points`, exact to ``eps`` up to the largest
      ``|q|`` of the grid), times the window at each point; ``mean="particle"`` removes the
      mean ``sum_s w_s W_s / sum_p a_p w_p`` as point weights ``-a_p w_p <sigma>`` at the
      particle centres.
    * The window over the box (:func:`~stresscorr.correlation.windows.cell_window_weights`:
      along the faces of a tilted cell).
    * ``A``: the box measure (area, volume) for a periodic sample without window,
      ``sum_p a_p w_p^2`` otherwise.
    * :meth:`Weighting.checked` refuses a sample whose ``C(q)`` float64 cannot hold.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..sample import Sample
from ..theory.notation import notation
from .bonds import bond_points
from .fourier import wavevectors
from .geometry import squared_norm
from .windows import cell_window_weights

__all__ = ["MEANS", "SOURCES", "Weighting"]

#: What ``mean`` may be: keep the field as is, or subtract the mean stress from every particle.
MEANS: tuple[str, ...] = ("field", "particle")
#: Where the stress sits: at the particle centres, or along the contacts' branch segments.
SOURCES: tuple[str, ...] = ("particles", "bonds")


@dataclass(frozen=True)
class Weighting:
    """The field an estimator transforms (module docstring); options checked by the estimator.

    Attributes
    ----------
    source : {"particles", "bonds"}
    mean : {"field", "particle"}
    window : None or (name, alpha)
        As :func:`~stresscorr.correlation.windows.check_window` returns it.
    n_modes : int
        ``M``: the bond quadrature is exact up to the grid's largest ``|q|``.
    eps : float
        The transform's tolerance, which the bond quadrature meets too.
    """

    source: str
    mean: str
    window: tuple[str, float] | None
    n_modes: int
    eps: float

    def __call__(self, sample: Sample) -> tuple[np.ndarray, np.ndarray, float]:
        """Points, weights (P, n) and the normalising area (volume in 3D) of one sample."""
        cell = sample.cell
        w_p = cell_window_weights(sample.positions, cell, self.window)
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
            q_max = float(np.sqrt(np.max(squared_norm(wavevectors(cell, self.n_modes)))))
            points, weights = bond_points(sample, q_max, self.eps)
            if self.window is not None:
                weights = weights * cell_window_weights(points, cell, self.window)[:, None]
            if self.mean == "particle":
                aw = sample.areas * w_p
                offset = weights.sum(axis=0) / aw.sum()
                points = np.concatenate([points, np.asarray(sample.positions)])
                weights = np.concatenate([weights, -aw[:, None] * offset[None, :]])
            return points, weights, area
        stress = np.asarray(sample.stress)
        n = notation(sample.dim).n_components
        aw = sample.areas * w_p
        offset = np.average(stress, axis=0, weights=aw) if self.mean == "particle" else np.zeros(n)
        # Built straight into a complex (n, N) buffer, handed to the adapter as its
        # (N, n) transpose: no real (N, n) intermediate (memory at N = 1e6).
        weights = np.zeros((n, sample.n_particles), dtype=complex)
        for k in range(n):
            np.multiply(stress[:, k] - offset[k], aw, out=weights.real[k])
        return np.asarray(sample.positions), weights.T, area

    def checked(self, sample: Sample) -> tuple[np.ndarray, np.ndarray, float]:
        """The weights of one sample, refusing a sample whose ``C(q)`` float64 cannot hold.

        ``|F_a(q)| <= W_a = sum_p |w_pa|`` for every mode, so ``C <= W^2 / A``: if that
        bound (times the ``M^d`` modes a band may sum) stays below 1e300 nothing overflows.
        """
        with np.errstate(over="ignore", invalid="ignore"):
            points, weights, area = self(sample)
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
