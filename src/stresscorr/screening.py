"""Which samples enter an ensemble: samples without stress are left out, tensile contacts counted.

Two faults of real data pass every check of the readers and bias the averages without a word:

* **Samples without stress.** A frame whose contact list is empty (a contact list cut at a
  force threshold, a frame the force solver skipped) has all-zero stresses. Averaged in, it
  scales ``C(q)`` down by the fraction of such frames. :func:`stresscorr.analysis.analyze_samples`
  leaves out every sample whose stress is exactly zero everywhere, whatever its source
  (a reader, a simulation, ``.npz`` files), says so, and refuses an ensemble with none left
  (:class:`~stresscorr.errors.InputError`). Reasons: ``"no contacts (all-zero stress)"`` when
  the sample has a contact list and it is empty, ``"all-zero stress"`` otherwise.
* **Tensile contacts** (``fn < 0``, see :mod:`stresscorr.stress`): photoelastic force solvers
  produce them, dry grains cannot carry them. :func:`screen_tensile` counts them per frame and
  applies a policy (``[data] tensile``): ``"keep"`` (the default: counted and reported, the
  data unchanged), ``"drop"`` (the contacts removed and their share of the stress subtracted,
  which for a stress computed from the contacts is the stress of the remaining contacts) or
  ``"error"`` (the data refused). ``fn`` is read from the contacts themselves,
  ``fn = -f . l / |l|`` with the branch vector ``l = branch_i - branch_j`` (``branch_i`` for
  a wall), which every reader sets along the contact normal.

Labels name a sample as a physicist would find it again: ``frame 10 of particle_positions.txt
+ Adjacency_list.txt`` (PeGS and generic frames), ``timestep 2000 of dump.atoms`` (LAMMPS
dumps), ``sample_0003.npz`` (sample files), ``sample 3 (seed 123)`` (a simulated sample),
else ``sample k`` (0-based position in the ensemble).

What was left out or counted is recorded in a :class:`Screening` (``summary.json``:
``excluded_samples``, ``n_excluded``, ``tensile``, ``tensile_contacts``,
``n_tensile_contacts``, and ``data_quality``, the triage of :mod:`stresscorr.quality`).
Warnings go to a ``log`` callable when one is given (the pipeline's: stderr on the command
line), else to :mod:`warnings` as :class:`DataWarning`.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable, Sequence

import numpy as np

from .errors import InputError
from .sample import Contacts, Sample
from .stress import stress_from_contacts

__all__ = [
    "DataWarning",
    "Screening",
    "TENSILE_POLICIES",
    "describe_samples",
    "drop_contacts",
    "emit",
    "normal_forces",
    "sample_label",
    "screen_tensile",
    "zero_stress_reason",
]

#: The values of ``[data] tensile``.
TENSILE_POLICIES = ("keep", "drop", "error")

Log = Callable[[str], None]


class DataWarning(UserWarning):
    """Data the analysis worked around: samples left out, tensile contacts kept or dropped."""


def emit(message: str, log: Log | None, *, stacklevel: int = 3) -> None:
    """``message`` as a warning: to ``log`` (prefixed ``stresscorr: warning:``) or :mod:`warnings`."""
    if log is None:
        warnings.warn(message, DataWarning, stacklevel=stacklevel)
    else:
        log(f"stresscorr: warning: {message}")


# ------------------------------------------------------------------ labels
def _label_parts(sample: Sample, position: int) -> tuple[str, Any, str, str]:
    """``(noun, number, where, extra)``: ``"frame", 10, "p.txt + a.txt", ""``."""
    md = sample.metadata
    if md.get("sample_file"):
        return "file", None, os.path.basename(str(md["sample_file"])), ""
    files = " + ".join(os.path.basename(str(f)) for f in md.get("files", []) or [])
    if md.get("format") == "lammps-dump" and "timestep" in md:
        return "timestep", md["timestep"], files, ""
    if "frame" in md and files:
        return "frame", md["frame"], files, ""
    if "index" in md:
        return "sample", md["index"], "", f" (seed {md['seed']})" if "seed" in md else ""
    return "sample", position, "", ""


def sample_label(sample: Sample, position: int = 0) -> str:
    """How to name ``sample`` in a message (module docstring); ``position`` is its place in the ensemble."""
    return _label_text(_label_parts(sample, position))


def _label_text(parts: tuple[str, Any, str, str]) -> str:
    noun, number, where, extra = parts
    if number is None:
        return where
    return f"{noun} {number}" + (f" of {where}" if where else "") + extra


def _ranges(numbers: Sequence[Any]) -> str:
    """``1-9, 11, 19-20`` for sorted integers; anything else as it is."""
    if not all(isinstance(n, (int, np.integer)) and not isinstance(n, bool) for n in numbers):
        return ", ".join(str(n) for n in numbers)
    values = sorted(int(n) for n in numbers)
    out, start, prev = [], values[0], values[0]
    for v in values[1:] + [None]:
        if v is not None and v == prev + 1:
            prev = v
            continue
        out.append(str(start) if start == prev else (f"{start}, {prev}" if prev == start + 1 else f"{start}-{prev}"))
        if v is not None:
            start = prev = v
    return ", ".join(out)


def describe_samples(parts: Sequence[tuple[str, Any, str, str]], counts: Sequence[int] | None = None) -> str:
    """Labels grouped by file: ``frames 1-9, 11-17 of p.txt + a.txt``; with ``counts``,
    ``frames 3 (12), 7 (1) of ...``."""
    groups: dict[tuple[str, str], list[int]] = {}
    for k, (noun, _, where, _) in enumerate(parts):
        groups.setdefault((noun, where), []).append(k)
    out = []
    for (noun, where), members in groups.items():
        if noun == "file":
            out.append(", ".join(parts[k][2] + ("" if counts is None else f" ({counts[k]})") for k in members))
            continue
        plural = noun + ("s" if len(members) > 1 else "")
        if counts is not None:
            numbers = ", ".join(f"{parts[k][1]}{parts[k][3]} ({counts[k]})" for k in members)
        elif any(parts[k][3] for k in members):  # seeds: each sample with its own
            numbers = ", ".join(f"{parts[k][1]}{parts[k][3]}" for k in members)
        else:
            numbers = _ranges([parts[k][1] for k in members])
        out.append(f"{plural} {numbers}" + (f" of {where}" if where else ""))
    return "; ".join(out)


# ------------------------------------------------------------------ zero stress
#: Why a sample is left out: reason (in ``summary.json``) -> what the warning says of it.
_ZERO_STRESS = {
    "no contacts (all-zero stress)": "have no contacts (all-zero stress)",
    "all-zero stress": "have all-zero stress",
}


def zero_stress_reason(sample: Sample) -> str | None:
    """Why ``sample`` carries no stress (``None`` if it does): see the module docstring."""
    if np.any(sample.stress != 0):
        return None
    if sample.contacts is not None and len(sample.contacts) == 0:
        return "no contacts (all-zero stress)"
    return "all-zero stress"


# ------------------------------------------------------------------ tensile contacts
def normal_forces(contacts: Contacts) -> np.ndarray:
    """The normal force ``fn`` of each contact (``> 0`` repulsive, ``< 0`` tensile)."""
    pair = (contacts.j >= 0)[:, None]
    branch = contacts.branch_i - np.where(pair, contacts.branch_j, 0.0)
    length = np.hypot(branch[:, 0], branch[:, 1])
    along = np.einsum("ij,ij->i", contacts.force, branch)
    return np.where(length > 0, -along / np.where(length > 0, length, 1.0), 0.0)


def drop_contacts(sample: Sample, drop: np.ndarray) -> Sample:
    """``sample`` without the contacts where ``drop`` is true, and without their share of the stress.

    A stress computed from the contacts (PeGS, contacts-only generic and LAMMPS data) is
    recomputed from the contacts that remain; any other stress (read from the file) has the
    dropped contacts' share subtracted, which is the same by linearity.
    """
    c = sample.contacts
    drop = np.asarray(drop, dtype=bool)
    if c is None or not drop.any():
        return sample
    kept = ~drop
    contacts = Contacts(c.i[kept], c.j[kept], c.force[kept], c.branch_i[kept], c.branch_j[kept])
    n = sample.n_particles
    from_contacts = stress_from_contacts(n, c, sample.areas)
    scale = float(np.abs(sample.stress).max())
    if np.allclose(sample.stress, from_contacts, rtol=1e-9, atol=1e-12 * scale):
        stress = stress_from_contacts(n, contacts, sample.areas)
    else:
        removed = Contacts(c.i[drop], c.j[drop], c.force[drop], c.branch_i[drop], c.branch_j[drop])
        stress = sample.stress - stress_from_contacts(n, removed, sample.areas)
    metadata = dict(sample.metadata, n_tensile_dropped=int(drop.sum()))
    if "n_contacts" in metadata:
        metadata["n_contacts"] = int(kept.sum())
    return sample.replace(stress=stress, contacts=contacts, metadata=metadata)


# ------------------------------------------------------------------ the record
@dataclass
class Screening:
    """What an ensemble left out and what it counted (the ``summary.json`` keys of the module docstring).

    ``tensile`` is the policy applied to the data (``None``: tensile contacts not screened,
    e.g. simulated samples); ``balance`` what ``[data] balance`` changed
    (:func:`stresscorr.balance.balance_frames`; ``None``: not balanced).
    """

    tensile: str | None = None
    excluded: list[dict[str, str]] = field(default_factory=list)
    tensile_contacts: dict[str, int] = field(default_factory=dict)
    #: What ``[data] balance`` changed (``summary.json`` ``data_balance``; None: not balanced).
    balance: dict[str, Any] | None = None
    #: The data-quality triage of the frames read (:meth:`stresscorr.quality.DataQuality.to_dict`; None: not triaged).
    data_quality: dict[str, Any] | None = None
    _parts: list[tuple[tuple, str]] = field(default_factory=list, repr=False, compare=False)

    def exclude(self, sample: Sample, position: int, reason: str) -> None:
        """Record that ``sample`` (``position`` in the ensemble) is left out, and why."""
        parts = _label_parts(sample, position)
        self.excluded.append({"label": _label_text(parts), "reason": reason})
        self._parts.append((parts, reason))

    def exclusions_text(self, n_seen: int, outcome: str = "") -> str:
        """``18 of 20 frames have no contacts (all-zero stress){outcome}: frames 1-9, ... of p.txt + a.txt``
        for the samples :meth:`exclude` recorded, one clause per reason."""
        out = []
        for reason in dict.fromkeys(r for _, r in self._parts):
            parts = [p for p, r in self._parts if r == reason]
            nouns = parts[0][0] + "s"
            what = _ZERO_STRESS.get(reason, reason)
            if len(parts) == 1:
                what, outcome_ = what.replace("have ", "has ", 1), outcome.replace(" are ", " is ")
            else:
                outcome_ = outcome
            out.append(f"{len(parts)} of {n_seen} {nouns} {what}{outcome_}: "
                       f"{describe_samples(parts)}")
        return "; ".join(out)

    def to_dict(self) -> dict[str, Any]:
        return {
            "n_excluded": len(self.excluded),
            "excluded_samples": [dict(e) for e in self.excluded],
            "tensile": self.tensile,
            "tensile_contacts": dict(self.tensile_contacts),
            "n_tensile_contacts": int(sum(self.tensile_contacts.values())),
            "data_balance": self.balance,
            "data_quality": self.data_quality,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any] | None) -> "Screening":
        d = d or {}
        return cls(tensile=d.get("tensile"), balance=d.get("data_balance"),
                   excluded=[dict(e) for e in d.get("excluded_samples", [])],
                   tensile_contacts={str(k): int(v) for k, v in (d.get("tensile_contacts") or {}).items()},
                   data_quality=d.get("data_quality"))


def screen_tensile(
    samples: Iterable[Sample],
    policy: str = "keep",
    *,
    log: Log | None = None,
    record: Screening | None = None,
    where: str = "[data] tensile",
) -> list[Sample]:
    """Count the tensile contacts of every sample and apply ``policy`` (module docstring).

    Returns the samples (``"drop"``: without their tensile contacts). ``record`` receives
    the counts; ``where`` names the setting in the refusal (e.g. ``"runs.toml: [data] tensile"``).

    Raises
    ------
    InputError
        With ``policy="error"``, naming every frame that has tensile contacts and their number.
    ValueError
        For an unknown policy.
    """
    if policy not in TENSILE_POLICIES:
        raise ValueError(f"tensile must be one of {', '.join(repr(p) for p in TENSILE_POLICIES)}, got {policy!r}")
    samples = list(samples)
    parts, counts, masks = [], [], []
    for k, sample in enumerate(samples):
        mask = np.zeros(0, bool) if sample.contacts is None else normal_forces(sample.contacts) < 0
        masks.append(mask)
        if mask.any():
            parts.append(_label_parts(sample, k))
            counts.append(int(mask.sum()))
    if record is not None:
        record.tensile = policy
        record.tensile_contacts.update({_label_text(p): n for p, n in zip(parts, counts)})
    if not counts:
        return samples
    total = sum(counts)
    nouns = parts[0][0] + "s"
    found = (f"{total} tensile contact(s) (fn < 0) in {len(counts)} of {len(samples)} {nouns}: "
             f"{describe_samples(parts, counts)}")
    if policy == "error":
        raise InputError(f"{found}; {where} = 'error' refuses them (set it to 'keep' or 'drop')")
    if policy == "keep":
        emit(f"{found}; kept ([data] tensile = 'keep'; 'drop' removes them, 'error' refuses the data)", log)
        return samples
    emit(f"{found}; dropped ([data] tensile = 'drop': removed with their share of the stress)", log)
    return [drop_contacts(s, m) if m.any() else s for s, m in zip(samples, masks)]
