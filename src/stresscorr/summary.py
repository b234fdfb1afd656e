"""``summary.json``: the one place a run's summary is put together, for every dimension.

:func:`build_summary` gathers the analysis (sizes, force balance, band, box), the theory
comparison's keys (:data:`stresscorr.comparison.SUMMARY_KEYS`), the measured elastic
constants, the simulated samples' steps and thermal snapshots, provenance and timings. The
README lists the keys; the report (:mod:`stresscorr.report`) reads this mapping.
"""

from __future__ import annotations

from datetime import datetime, timezone
from typing import Any, Callable, Sequence

from .analysis import AnalysisResult
from .comparison import Comparison
from .reduction import reduction
from .results import versions
from .screening import Screening

__all__ = ["build_summary", "snapshot_decorrelation"]

#: What ``elastic_constants_measured`` keeps of a measurement's record: of the 2D one (four
#: strains) and of the 3D one (six strains, the Voigt matrix).
_ELASTIC_2D = ("constants", "bulk_modulus", "mu_p", "mu_s", "linearity", "seed", "amplitudes", "simulation_overrides",
               "n_particles")
_ELASTIC_3D = ("voigt", "cubic", "asymmetry", "linearity", "seed", "amplitudes", "simulation_overrides", "n_particles")


def _elastic(record: dict[str, Any] | None) -> dict[str, Any] | None:
    if record is None:
        return None
    if "voigt" in record:
        return {k: record[k] for k in _ELASTIC_3D if k in record}
    return {k: record.get(k) for k in _ELASTIC_2D}


def build_summary(
    config, res: AnalysisResult, cmp: Comparison, *, system: str, seeds: Sequence[int], failed: Sequence[dict],
    runs: Sequence[dict], snapshots: dict[str, Any] | None, timings: dict[str, float], elastic: tuple | None,
) -> dict[str, Any]:
    """The content of ``summary.json`` (module docstring)."""
    theory = cmp.to_dict()
    return {
        "system": system,
        "name": config.run["name"],
        "n_particles": res.n_particles_total,
        "n_particles_analysed": res.n_particles,
        "n_samples": res.n_samples,
        "n_failed": len(failed),
        "failed_samples": list(failed),
        **Screening.from_dict(res.screening).to_dict(),  # n_excluded, excluded_samples, tensile...
        "force_balance_ratio": res.force_balance,
        "force_balance_stderr": res.force_balance_stderr,
        "force_balance_reference": reduction(res.dim).force_balance_white,
        **{k: v for k, v in theory.items() if k != "measured_tensor_comparison"},
        "elastic_constants_measured": _elastic(None if elastic is None else elastic[1]),
        "measured_tensor_comparison": theory["measured_tensor_comparison"],
        "eb": _split(res, cmp),
        "q_band": list(res.band),
        "q_band_rule": res.band_rule or None,
        "spacing": res.spacing,
        "box": list(res.box.lengths),
        "box_stretch_max": res.box_stretch,
        "stresscorr_version": versions()["stresscorr"],
        "versions": dict(versions()),
        "config": config.to_dict(),
        "seeds": list(seeds),
        "sample_steps": list(runs),
        "snapshot_decorrelation": snapshots,
        "timings": timings,
        "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
    }


def _split(res: AnalysisResult, cmp: Comparison) -> dict[str, Any] | None:
    """``eb``: the force-balanced split per shell with its ceiling (:mod:`stresscorr.split`), and the
    ``E/T`` the configured and the best model predict."""
    from .split import model_ratios

    fs = res.force_split
    if fs is None:
        return None
    out = fs.to_dict()
    inside = fs.counts > 0
    out["predicted"] = {name: [float(v) for v in r[inside]]
                        for name, r in model_ratios(cmp, res.q, res.spacing, fs.ceiling).items()}
    return out


def snapshot_decorrelation(runs: Sequence[dict], log: Callable[[str], None]) -> dict[str, Any] | None:
    """The lag-1 correlation of consecutive thermal snapshots over the samples (None without
    thermal samples), logged as a warning when above the threshold
    (:mod:`stresscorr.samples.thermal`)."""
    found = [(r["seed"], r["decorrelation"]) for r in runs if r.get("decorrelation")]
    if not found:
        return None
    lags = [d["lag1"] for _, d in found if d.get("lag1") is not None]
    out = {
        "lag1_per_sample": {str(seed): d.get("lag1") for seed, d in found},
        "lag1_max": max(lags) if lags else None,
        "threshold": found[0][1].get("threshold"),
        "snapshot_every": found[0][1].get("snapshot_every"),
        "n_frames": sum(int(r.get("n_frames") or 1) for r in runs if r.get("decorrelation")),
        "too_close": any(d.get("too_close") for _, d in found),
    }
    if out["too_close"]:
        log(f"stresscorr: warning: consecutive thermal snapshots are correlated (lag-1 correlation of the "
            f"low-|q| stress modes up to {out['lag1_max']:.2f} > {out['threshold']}): the error bars are "
            "understated; raise [simulation] snapshot_every")
    return out
