"""The ensemble analysis: samples -> correlation maps, profiles, q-cuts, force balance, g(r).

:func:`analyze_samples` runs the estimator over an ensemble and returns an
:class:`AnalysisResult`, the record every later stage (theory comparison, figures,
report) reads; ``to_tree``/``from_tree`` map it to and from ``results.h5``. Samples whose
stress is all zero are left out of the ensemble with a warning (:mod:`stresscorr.screening`).
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable

import numpy as np

from .errors import InputError
from .sample import Contacts, Sample
from .screening import Screening, emit, sample_label, zero_stress_reason
from .theory.notation import COMPONENTS

__all__ = ["AnalysisResult", "BOX_TOLERANCE", "NULL_SEED", "analyze_samples", "shuffled_stresses", "to_map6"]

_NAMES = tuple(COMPONENTS)
_PAIRS = tuple(COMPONENTS.values())


def show_progress(progress: bool | None) -> bool:
    """Progress bars on a terminal only, unless asked for explicitly."""
    return sys.stderr.isatty() if progress is None else bool(progress)


def to_map6(C: np.ndarray) -> np.ndarray:
    """The six independent components of ``(..., 3, 3)`` maps, ``(..., 6)`` in COMPONENTS order."""
    return np.stack([C[..., a, b] for a, b in _PAIRS], axis=-1)


@dataclass
class AnalysisResult:
    """Everything measured from an ensemble of samples, on one q grid."""

    qx: np.ndarray
    qy: np.ndarray
    spacing: float
    box: tuple[float, float]
    n_particles: int
    n_samples: int
    mean: np.ndarray
    stderr: np.ndarray
    theta: np.ndarray
    profile: dict[str, np.ndarray]
    profile_stderr: dict[str, np.ndarray]
    qcuts: dict[float, tuple[dict[str, np.ndarray], dict[str, np.ndarray]]]
    force_balance: float
    force_balance_stderr: float
    gr_r: np.ndarray
    gr_g: np.ndarray
    gr_length: float
    band: tuple[float, float]
    n_theta: int
    ring_half_width: float
    snapshot: dict[str, np.ndarray] = field(default_factory=dict)
    #: The largest entry of ``|H_ref H^-1 - 1|`` of the affine maps that put the samples on the
    #: first sample's box (:func:`_conform_box`): the relative stretch of orthogonal boxes, the
    #: strain (shear included) between the tilted cells of a sheared run.
    box_stretch: float = 0.0
    #: The tilt factors of the first sample's cell (``xy`` in 2D), ``()`` for an orthogonal box;
    #: ``grid/tilt`` in results.h5 for a tilted cell only (``grid/qx, qy`` are then the Cartesian
    #: components of its reciprocal-lattice wavevectors ``2 pi H^-T n``).
    tilt: tuple[float, ...] = ()
    #: Per-sample maps on the band modes, (n_samples, n_band, 6) in COMPONENTS order, for
    #: jackknife errors of fitted parameters.
    band_samples: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 6)))
    #: What the ensemble left out and counted: :meth:`stresscorr.screening.Screening.to_dict`.
    screening: dict[str, Any] = field(default_factory=lambda: Screening().to_dict())
    #: The null baseline: the same maps and profiles of the samples with their per-particle
    #: stresses shuffled among the particles (:func:`shuffled_stresses`): ``seed``, ``mean``
    #: (M, M, 3, 3), ``profile`` and ``profile_stderr`` (keyed by component). Empty when not
    #: computed (results of earlier versions).
    null: dict[str, Any] = field(default_factory=dict)
    #: Particles of the first sample before the ``[data]`` selections (walls, psi_6 mask);
    #: ``n_particles`` is what was analysed. Equal without a selection.
    n_particles_total: int = 0

    def __post_init__(self) -> None:
        if not self.n_particles_total:
            self.n_particles_total = self.n_particles

    def to_tree(self) -> dict[str, Any]:
        return {
            "grid": {"qx": self.qx, "qy": self.qy, "spacing": self.spacing, "box": np.asarray(self.box),
                     **({"tilt": np.asarray(self.tilt)} if any(self.tilt) else {})},
            "maps": {"mean": self.mean, "stderr": self.stderr},
            "profiles": {
                "theta": self.theta,
                "band": np.asarray(self.band),
                **{n: {"mean": self.profile[n], "stderr": self.profile_stderr[n]} for n in _NAMES},
            },
            "qcuts": {
                f"{r:g}": {n: {"mean": m[n], "stderr": e[n]} for n in _NAMES} for r, (m, e) in self.qcuts.items()
            },
            "qcut_values": np.array(sorted(self.qcuts)),
            "force_balance": {"ratio": self.force_balance, "stderr": self.force_balance_stderr},
            "pair_distribution": {"r": self.gr_r, "g": self.gr_g, "length": self.gr_length},
            "snapshot": self.snapshot,
            "counts": {"n_particles": self.n_particles, "n_samples": self.n_samples, "n_theta": self.n_theta,
                       **({"n_particles_total": self.n_particles_total}
                          if self.n_particles_total != self.n_particles else {})},
            "ring_half_width": self.ring_half_width,
            "box_stretch": self.box_stretch,
            "band_samples": self.band_samples,
            "screening": json.dumps(self.screening),
            **({"null": {"seed": self.null["seed"], "mean": self.null["mean"],
                         **{n: {"profile": self.null["profile"][n], "stderr": self.null["profile_stderr"][n]} for n in _NAMES}}}
               if self.null else {}),
        }

    @classmethod
    def from_tree(cls, tree: dict[str, Any]) -> "AnalysisResult":
        cuts = {}
        for r in np.atleast_1d(tree["qcut_values"]):
            node = tree["qcuts"][f"{float(r):g}"]
            cuts[float(r)] = ({n: node[n]["mean"] for n in _NAMES}, {n: node[n]["stderr"] for n in _NAMES})
        prof = tree["profiles"]
        return cls(
            qx=tree["grid"]["qx"],
            qy=tree["grid"]["qy"],
            spacing=float(tree["grid"]["spacing"]),
            box=tuple(np.asarray(tree["grid"]["box"]).tolist()),
            n_particles=int(tree["counts"]["n_particles"]),
            n_particles_total=int(tree["counts"].get("n_particles_total", tree["counts"]["n_particles"])),
            n_samples=int(tree["counts"]["n_samples"]),
            mean=tree["maps"]["mean"],
            stderr=tree["maps"]["stderr"],
            theta=prof["theta"],
            profile={n: prof[n]["mean"] for n in _NAMES},
            profile_stderr={n: prof[n]["stderr"] for n in _NAMES},
            qcuts=cuts,
            force_balance=float(tree["force_balance"]["ratio"]),
            force_balance_stderr=float(tree["force_balance"]["stderr"]),
            gr_r=tree["pair_distribution"]["r"],
            gr_g=tree["pair_distribution"]["g"],
            gr_length=float(tree["pair_distribution"]["length"]),
            band=tuple(np.asarray(prof["band"]).tolist()),
            n_theta=int(tree["counts"]["n_theta"]),
            ring_half_width=float(tree["ring_half_width"]),
            snapshot=tree.get("snapshot", {}),
            box_stretch=float(tree.get("box_stretch", 0.0)),
            tilt=tuple(np.asarray(tree["grid"].get("tilt", ())).tolist()),
            band_samples=np.asarray(tree.get("band_samples", np.zeros((0, 0, 6)))),
            screening=Screening.from_dict(json.loads(tree["screening"]) if "screening" in tree else None).to_dict(),
            null=_null_from_tree(tree.get("null")),
        )


#: Seed of the permutations of :func:`shuffled_stresses` (recorded with the null maps).
NULL_SEED = 20240917


def shuffled_stresses(sample: Sample, rng: np.random.Generator) -> Sample:
    """The sample with its per-particle stresses permuted among the particles (the null baseline).

    Positions, areas and box are kept; contacts are dropped (the null is of particle stresses).
    Every spatial correlation is destroyed, the one-point distribution kept: its ``C(q)`` is
    flat at the level of the stresses' variance.
    """
    return sample.replace(stress=np.asarray(sample.stress)[rng.permutation(sample.n_particles)], contacts=None)


def _null_from_tree(node: Any) -> dict[str, Any]:
    if not node:
        return {}
    return {"seed": int(node["seed"]), "mean": np.asarray(node["mean"]),
            "profile": {n: np.asarray(node[n]["profile"]) for n in _NAMES},
            "profile_stderr": {n: np.asarray(node[n]["stderr"]) for n in _NAMES}}


def _window(option: str, samples_periodic: bool):
    if option == "auto":
        return None if samples_periodic else "hann"
    return None if option == "none" else option


#: Largest relative box difference between samples that is absorbed by rescaling.
BOX_TOLERANCE = 0.01


def _conform_box(sample: Sample, reference: Sample, position: int = 0, first_position: int = 0) -> tuple[Sample, float]:
    """``sample`` with its positions rescaled affinely onto the reference sample's box.

    One estimator needs one q grid. Samples prepared to a target pressure (amorphous
    packings) differ in box size by ~1e-3; stretching the positions by that much changes
    the correlations far less than their statistical error. Differences above
    :data:`BOX_TOLERANCE` are refused. Returns the sample and the relative stretch.
    Tilted (sheared) cells are mapped by :func:`_conform_cell`.
    """
    if sample.cell.tilted or reference.cell.tilted:
        return _conform_cell(sample, reference, position, first_position)
    box = np.asarray(sample.box)
    ref = np.asarray(reference.box)
    stretch = float(np.max(np.abs(ref / box - 1.0)))
    if stretch == 0.0:
        return sample, 0.0
    if stretch > BOX_TOLERANCE:
        # named as a physicist finds them again (the frame's file, its timestep)
        raise ValueError(
            f"{sample_label(sample, position)}: sample box {tuple(box.tolist())} differs from the first sample's "
            f"{tuple(ref.tolist())} ({sample_label(reference, first_position)}) by "
            f"{stretch:.2%} (> {BOX_TOLERANCE:.0%}): analyse samples of different boxes separately"
        )
    origin = np.asarray(sample.origin)
    positions = np.asarray(reference.origin) + (np.asarray(sample.positions) - origin) * (ref / box)
    areas = np.asarray(sample.areas) * float(np.prod(ref / box))
    contacts = sample.contacts
    if contacts is not None:
        contacts = Contacts(contacts.i, contacts.j, contacts.force, contacts.branch_i * (ref / box), contacts.branch_j * (ref / box))
    conformed = Sample(positions, sample.stress, reference.box, areas=areas, radii=sample.radii, contacts=contacts,
                       periodic=sample.periodic, origin=reference.origin, metadata=sample.metadata)
    return conformed, stretch


def _conform_cell(sample: Sample, reference: Sample, position: int, first_position: int) -> tuple[Sample, float]:
    """:func:`_conform_box` of tilted cells: the affine map ``F = H_ref H^-1`` of the edge matrices.

    Frames of a sheared run (``fix deform ... xy``) differ by the shear accumulated between them;
    ``F`` maps a frame's fractional coordinates onto the first frame's cell (positions
    ``origin_ref + F (r - origin)``, branch vectors ``F b``, areas times ``det F``; stresses kept).
    The strain is the largest entry of ``|F - 1|``; above :data:`BOX_TOLERANCE` the frame is refused.
    """
    cell, ref = sample.cell, reference.cell
    if cell.lengths == ref.lengths and cell.tilt == ref.tilt:
        return sample, 0.0
    f = ref.matrix @ cell.inverse
    strain = float(np.max(np.abs(f - np.eye(cell.dim))))
    if strain == 0.0:
        return sample, 0.0
    if strain > BOX_TOLERANCE:
        raise ValueError(
            f"{sample_label(sample, position)}: sample cell {cell.extent_text()} differs from the first sample's "
            f"{ref.extent_text()} ({sample_label(reference, first_position)}) by a strain of {strain:.2%} "
            f"(> {BOX_TOLERANCE:.0%}, the largest entry of |H_ref H^-1 - 1|): analyse samples of different cells separately"
        )
    contacts = sample.contacts
    if contacts is not None:
        contacts = Contacts(contacts.i, contacts.j, contacts.force, contacts.branch_i @ f.T, contacts.branch_j @ f.T)
    conformed = sample.replace(positions=ref.cartesian(cell.fractional(sample.positions)), box=ref,
                               areas=np.asarray(sample.areas) * (ref.volume / cell.volume), contacts=contacts)
    return conformed, strain


def analyze_samples(
    samples: Iterable[Sample],
    analysis: dict[str, Any],
    *,
    n_total: int | None = None,
    progress: bool | None = None,
    log: Callable[[str], None] | None = None,
    screening: Screening | None = None,
) -> AnalysisResult:
    """Run the estimator, profiles, q-cuts, force balance and g(r) over ``samples``.

    ``analysis`` is the ``[analysis]`` table of a :class:`~stresscorr.config.RunConfig`.
    A sample whose stress is all zero (a frame without contacts) is left out, with one
    warning naming every such sample: to ``log`` if given (the pipeline's), else a
    :class:`~stresscorr.screening.DataWarning`. ``screening`` (a record of the data's
    screening so far) receives the exclusions; the result's ``screening`` holds it.

    Raises
    ------
    InputError
        If every sample has all-zero stress (nothing to analyse).
    ValueError
        If there is no sample at all, or the samples' boxes differ by more than
        :data:`BOX_TOLERANCE`.
    """
    from tqdm import tqdm

    from .correlation import StressCorrelation, pair_distribution

    est = None
    band_mask = None
    band_list: list[np.ndarray] = []
    max_stretch = 0.0
    gr_sum = None
    gr_length = None
    first = None
    first_position = 0
    count = 0
    screening = Screening() if screening is None else screening
    n_excluded = 0
    bar = tqdm(samples, total=n_total, desc="correlations", unit="sample", disable=not show_progress(progress), leave=False)
    for position, sample in enumerate(bar):
        reason = zero_stress_reason(sample)
        if reason is not None:
            # Averaged in, a sample without stress scales every C(q) down (screening docstring).
            screening.exclude(sample, position, reason)
            n_excluded += 1
            continue
        if est is None:
            first, first_position = sample, position
            width = analysis["q_cut_width"]
            if width == "auto":
                # Rings must hold whole modes: 0.6 grid steps either side of |q| a.
                width = 0.6 * 2 * np.pi * sample.spacing / min(sample.cell.heights)
            est = StressCorrelation(
                analysis["n_modes"],
                eps=analysis["eps"],
                mean=analysis["mean"],
                window=_window(analysis["window"], sample.periodic),
                source=analysis["source"],
                band=tuple(analysis["q_band"]),
                n_theta=analysis["n_theta"],
                rings=tuple(analysis["q_cuts"]),
                ring_half_width=width,
                # One finufft thread: bit-identical maps run to run (threaded spreading sums
                # in a varying order), and faster on small grids and shared cores.
                finufft_opts={"nthreads": 1},
            )
            # The null baseline: the same estimator (band, bins, window) on stresses shuffled
            # among the particles; no rings (the q-cuts have no null).
            null_est = StressCorrelation(est.n_modes, eps=est.eps, mean=est.mean_mode, window=est.window,
                                         band=est.band, n_theta=est.n_theta, finufft_opts={"nthreads": 1})
            null_rng = np.random.default_rng(NULL_SEED)
        sample, stretch = _conform_box(sample, first, position, first_position)
        max_stretch = max(max_stretch, stretch)
        est.compute(sample, reset=False)
        null_est.compute(shuffled_stresses(sample, null_rng), reset=False)
        if band_mask is None:
            qa = np.hypot(est.qx, est.qy) * first.spacing
            band_mask = (qa > est.band[0]) & (qa <= est.band[1])
        band_list.append(to_map6(est.last_sample_map)[band_mask])
        if gr_length is None:
            # The unit (first g(r) peak) and the range are fixed by the first sample, so that
            # every sample is histogrammed on the same r grid.
            gr_length = pair_distribution(sample, r_max=1.0, n_bins=1).length
            gr_rmax = analysis["gr_rmax"]
            if sample.periodic:
                gr_rmax = min(gr_rmax, 0.49 * min(sample.cell.heights) / gr_length)
        pd = pair_distribution(sample, r_max=gr_rmax, n_bins=250, unit=gr_length)
        if gr_sum is None:
            gr_r = pd.r
            gr_sum = np.zeros_like(pd.g)
        gr_sum = gr_sum + pd.g
        count += 1
    if n_excluded:
        if est is None:
            raise InputError(f"no sample left to analyse: {screening.exclusions_text(n_excluded)}")
        emit(screening.exclusions_text(count + n_excluded, " and are left out of the averages"), log)
    if est is None:
        raise ValueError("no samples to analyse")
    prof = est.angular_profile()
    null_prof = null_est.angular_profile()
    cuts = {float(r): (dict(p.values), dict(p.stderr)) for r, p in est.q_cuts().items()} if est.rings else {}
    fb = est.force_balance
    snapshot = {"positions": np.asarray(first.positions)}
    if first.radii is not None:
        snapshot["radii"] = np.asarray(first.radii)
    return AnalysisResult(
        qx=est.qx,
        qy=est.qy,
        spacing=first.spacing,
        box=first.box,
        n_particles=first.n_particles,
        n_particles_total=int(first.metadata.get("selections", [{"of": first.n_particles}])[0]["of"]),
        n_samples=est.n_samples,
        mean=est.mean,
        stderr=est.stderr,
        theta=prof.theta,
        profile=dict(prof.values),
        profile_stderr=dict(prof.stderr),
        qcuts=cuts,
        force_balance=float(fb.value),
        force_balance_stderr=float(fb.stderr),
        gr_r=gr_r,
        gr_g=gr_sum / count,
        gr_length=float(gr_length),
        band=tuple(est.band),
        n_theta=est.n_theta,
        ring_half_width=est.ring_half_width,
        snapshot=snapshot,
        box_stretch=max_stretch,
        tilt=first.cell.tilt if first.cell.tilted else (),
        band_samples=np.stack(band_list),
        screening=screening.to_dict(),
        null={"seed": NULL_SEED, "mean": null_est.mean, "profile": dict(null_prof.values),
              "profile_stderr": dict(null_prof.stderr)},
    )
