"""The measurement of a 3D ensemble: the estimator over the samples, kept for the fit and the figures.

:func:`analyze_samples_3d` is the 3D counterpart of :func:`stresscorr.analysis.analyze_samples`:
one :class:`~stresscorr.correlation.StressCorrelation` on the ``(M, M, M)`` grid, and the same
null baseline (the stresses shuffled among the particles, :func:`~stresscorr.analysis.shuffled_stresses`).
What a 3D map needs differs from a 2D one, so the result differs too (:class:`Analysis3DResult`):

* the 21 independent components at the **band modes** ``qa_min < |q| a <= qa_max`` of every
  sample (``band_values``, ``(n_samples, n_band, 21)``; one of each pair ``q, -q``, whose
  correlations are equal): the angular binning, the fit and the jackknife over samples are done
  on them afterwards (:mod:`stresscorr.comparison3d`), so that choosing the bins needs no new pass
  over the samples;
* the mean map on the grid (``grid_mean``, ``(M, M, M, 21)``, with the grid's ``q``) for the
  slices through q space (``M <= 64`` keeps it under 45 MB);
* the band's profiles on the planar cuts of :data:`~stresscorr.correlation.estimator.PLANES`
  (``(001)``, ``(110)``, ``(111)``) with their standard errors;
* the force-balance ratio ``R`` on the band (0 transverse, 1/3 white, 1 longitudinal).

The result is a nested mapping in ``results.h5`` (:meth:`Analysis3DResult.to_tree`), which the
pipeline reuses when the inputs and the ``[analysis]`` table are unchanged.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .analysis import NULL_SEED, _conform_box, _window, shuffled_stresses, show_progress
from .errors import InputError
from .sample import Sample
from .screening import Screening, emit, zero_stress_reason
from .theory.notation import notation

__all__ = ["Analysis3DResult", "analyze_samples_3d", "band_modes"]

NAMES: tuple[str, ...] = notation(3).correlation_names


def band_modes(q: tuple[np.ndarray, ...], spacing: float, band: tuple[float, float]) -> np.ndarray:
    """Flat indices of the modes with ``qa_min < |q| a <= qa_max`` and one of each pair ``(q, -q)``
    (the first in lexicographic order of the integer mode, ``q`` and ``-q`` carry the same ``C``)."""
    qx, qy, qz = (np.asarray(c) for c in q)
    qa = np.sqrt(qx * qx + qy * qy + qz * qz) * spacing
    inside = (qa > band[0]) & (qa <= band[1])
    # one of each pair: qz > 0, or qz == 0 and qy > 0, or qz == qy == 0 and qx > 0
    tol = 1e-12 * float(np.max(np.abs(qa))) / spacing
    half = (qz > tol) | ((np.abs(qz) <= tol) & ((qy > tol) | ((np.abs(qy) <= tol) & (qx > tol))))
    return np.flatnonzero(inside & half)


@dataclass
class Analysis3DResult:
    """A 3D ensemble's correlations, as :func:`analyze_samples_3d` leaves them.

    Attributes
    ----------
    band_q : (n_band, 3) array
        Cartesian wavevectors of the band modes.
    band_values, null_values : (n_samples, n_band, 21) arrays
        Per sample, the 21 correlations (storage order of ``notation(3)``) at the band modes, of
        the samples and of their shuffled-stress null.
    q_grid : (3, M, M, M) array
        The grid's Cartesian wavevectors (``indexing='ij'``).
    grid_mean : (M, M, M, 21) array
        The ensemble mean on the grid.
    cuts : dict cut label -> {"normal": (3,), "psi": (n_theta,), "mean", "stderr": (n_theta, 21)}
        The planar cuts of the band.
    """

    spacing: float
    box: tuple[float, ...]
    n_modes: int
    n_particles: int
    n_samples: int
    band: tuple[float, float]
    band_q: np.ndarray
    band_values: np.ndarray
    null_values: np.ndarray
    q_grid: np.ndarray
    grid_mean: np.ndarray
    cuts: dict[str, dict[str, np.ndarray]]
    force_balance: float
    force_balance_stderr: float
    null_seed: int = NULL_SEED
    screening: dict[str, Any] = field(default_factory=dict)
    dim: int = 3

    def to_tree(self) -> dict[str, Any]:
        return {
            "dim": 3, "spacing": self.spacing, "box": np.asarray(self.box), "n_modes": self.n_modes,
            "n_particles": self.n_particles, "n_samples": self.n_samples, "band": np.asarray(self.band),
            "band_q": self.band_q, "band_values": self.band_values, "null_values": self.null_values,
            "q_grid": self.q_grid, "grid_mean": self.grid_mean, "cuts": self.cuts, "force_balance": self.force_balance,
            "force_balance_stderr": self.force_balance_stderr, "null_seed": self.null_seed,
            "screening": self.screening,
        }

    @classmethod
    def from_tree(cls, tree: dict[str, Any]) -> "Analysis3DResult":
        return cls(
            spacing=float(tree["spacing"]), box=tuple(float(v) for v in np.asarray(tree["box"])),
            n_modes=int(tree["n_modes"]), n_particles=int(tree["n_particles"]), n_samples=int(tree["n_samples"]),
            band=tuple(float(v) for v in np.asarray(tree["band"])), band_q=np.asarray(tree["band_q"]),
            band_values=np.asarray(tree["band_values"]), null_values=np.asarray(tree["null_values"]),
            q_grid=np.asarray(tree["q_grid"]), grid_mean=np.asarray(tree["grid_mean"]),
            cuts={k: {n: np.asarray(a) for n, a in v.items()} for k, v in tree["cuts"].items()},
            force_balance=float(tree["force_balance"]), force_balance_stderr=float(tree["force_balance_stderr"]),
            null_seed=int(tree["null_seed"]), screening=dict(tree.get("screening") or {}),
        )


def analyze_samples_3d(
    samples: Iterable[Sample],
    analysis: dict[str, Any],
    *,
    n_total: int | None = None,
    progress: bool | None = None,
    log: Callable[[str], None] | None = None,
    screening: Screening | None = None,
) -> Analysis3DResult:
    """Run the 3D estimator over ``samples`` (``analysis``: the ``[analysis]`` table; its
    ``n_modes``, ``eps``, ``mean``, ``q_band``, ``n_theta`` (the planar cuts), ``window`` (``auto``:
    a Hann window for bounded samples) and ``source``). Samples with all-zero stress are left out with one
    warning, as in 2D.

    Raises
    ------
    InputError
        If every sample has all-zero stress.
    ValueError
        If there is no sample, a sample is not 3D, or the boxes differ beyond the tolerance.
    """
    from tqdm import tqdm

    from .correlation import StressCorrelation

    screening = Screening() if screening is None else screening
    band = tuple(float(v) for v in analysis["q_band"])
    est = null_est = None
    first, first_position = None, 0
    modes = None
    values, nulls = [], []
    n_excluded = 0
    sums = None
    bar = tqdm(samples, total=n_total, desc="correlations", unit="sample", disable=not show_progress(progress), leave=False)
    for position, sample in enumerate(bar):
        if sample.dim != 3:
            raise ValueError(f"sample {position} is {sample.dim}D; a 3D analysis takes 3D samples only")
        reason = zero_stress_reason(sample)
        if reason is not None:
            screening.exclude(sample, position, reason)
            n_excluded += 1
            continue
        if est is None:
            first, first_position = sample, position
            opts = dict(eps=analysis["eps"], mean=analysis["mean"], band=band, n_theta=analysis["n_theta"],
                        window=_window(analysis["window"], sample.periodic), finufft_opts={"nthreads": 1})
            est = StressCorrelation(analysis["n_modes"], source=analysis["source"], **opts)
            null_est = StressCorrelation(analysis["n_modes"], planes=(), **opts)  # particle stresses, shuffled
            null_rng = np.random.default_rng(NULL_SEED)
        sample, _ = _conform_box(sample, first, position, first_position)
        est.compute(sample, reset=False)
        null_est.compute(shuffled_stresses(sample, null_rng), reset=False)
        if modes is None:
            q = est.wavevectors
            modes = band_modes(q, first.spacing, band)
            if modes.size == 0:
                raise ValueError(f"no grid mode in the band q a in {band} (n_modes = {est.n_modes})")
            band_q = np.stack([c.reshape(-1)[modes] for c in q], axis=1)
        values.append(est.correlations_at(modes, of="last"))
        nulls.append(null_est.correlations_at(modes, of="last"))
    if est is None:
        if n_excluded:
            raise InputError(f"no sample left to analyse: {screening.exclusions_text(n_excluded)}")
        raise ValueError("no samples to analyse")
    if n_excluded:
        emit(screening.exclusions_text(est.n_samples + n_excluded, " and are left out of the averages"), log)
    grid_mean = est.correlations_at(np.arange(est.n_modes**3)).reshape((est.n_modes,) * 3 + (len(NAMES),))
    cuts = {}
    for normal, prof in est.planar_cuts().items():
        label = "(" + "".join(str(int(round(v))) for v in normal) + ")"
        cuts[label] = {"normal": np.asarray(normal, dtype=float), "psi": prof.theta,
                       "mean": np.stack([prof.values[n] for n in NAMES], -1),
                       "stderr": np.stack([prof.stderr[n] for n in NAMES], -1)}
    a = first.spacing
    fb = est.force_balance
    return Analysis3DResult(
        spacing=float(a), box=tuple(float(v) for v in first.box), n_modes=int(est.n_modes),
        n_particles=int(first.n_particles), n_samples=int(est.n_samples), band=band, band_q=band_q,
        band_values=np.stack(values), null_values=np.stack(nulls), q_grid=np.stack(est.wavevectors),
        grid_mean=grid_mean, cuts=cuts,
        force_balance=float(fb.value), force_balance_stderr=float(fb.stderr), screening=screening.to_dict(),
    )
