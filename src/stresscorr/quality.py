"""Data-quality triage: what is wrong with each frame of real data, before any fit.

A force solution from photoelastic images (or any contact list from outside the package)
can be wrong in ways that pass every check of the readers and still decide a fit: tensile
normal forces, friction beyond Coulomb, a few forces ten times too large, a frame whose
contact list belongs to other positions. :func:`triage` measures, per frame:

* ``z``, the mean number of contacts of an *interior* particle, and the ``rattlers``:
  interior particles with fewer than ``d`` contacts (a frictional disc needs two to be
  held, by the two forces along the chord through its contact points; ``d`` in general).
  Interior: edge flag 0 where the reader gives edge flags (PeGS), every particle of a
  periodic sample, else the particles without a wall contact (``j = -1``).
* ``duplicates`` (a contact listed again in the same order ``(i, j)``) and ``asymmetric``
  pairs (a contact listed in one order only by a file that lists its contacts twice,
  ``(i, j)`` and ``(j, i)``): from ``raw``, the file's rows, when given, else from what the reader merged
  (PeGS: ``metadata["n_listed_twice"]``, ``["n_repeated_same_order"]``); ``None`` if
  neither says. ``self_contacts``: rows of ``raw`` with ``i == j``
  (:class:`~stresscorr.sample.Contacts` and the readers refuse them, so without ``raw`` 0).
* ``tensile``: contacts with ``fn < 0``, with ``fn = -f . n`` and ``n`` the unit branch
  vector ``l = branch_i - branch_j`` (``branch_i`` for a wall), the convention of
  :func:`stresscorr.screening.normal_forces`, in any dimension; ``|ft|`` is the norm of
  ``f - (f . n) n``.
* ``slipping``: compressive contacts (``fn > 0``) with ``|ft| > mu fn``: ``mu`` as given,
  else ``mu_estimate``, the frame's own :data:`SLIP_QUANTILE` quantile of ``|ft| / fn``
  (then the count is about 1% by construction and is not a flag).
* ``outliers``: contacts with ``|f|`` above ``median + OUTLIER_MADS x 1.4826 MAD`` of the
  frame's ``|f|`` (10 robust standard deviations; an exponential force distribution puts
  ~4e-4 of its contacts there).
* Centre distances: ``ratio = d / (r_i + r_j)`` of every pair contact, ``d`` the distance
  of the centres (minimum image in a periodic box). Photoelastic radii are systematically
  off (the annulus' touching centres are a median 1.107 (r_i + r_j) apart), so ``ratio``
  is compared with the frame's median, ``rel = ratio / median``; a median outside
  :data:`DISTANCE_RANGE` is itself impossible for touching discs (a frame whose contact
  ids belong to other positions: its contacts join random pairs, tens of diameters apart)
  and then ``rel = ratio``. ``apart``: ``rel > 2`` (a whole particle fits in the gap),
  ``overlapping``: ``rel < 0.5``. Without radii, half the distance to the nearest
  neighbour stands for each radius.
* ``residual``: the rms net contact force of the interior particles that have contacts,
  over the mean ``|f|`` of the frame's contacts (0 balanced, ~``sqrt(z)`` for random
  directions; the walls' forces are not in PeGS data, so edge particles are left out).
* ``position_hash``: a digest of the positions' bytes; :func:`triage_frames` names the
  frames identical to an earlier one.

Broken and flagged
    A frame is **broken** (:attr:`FrameQuality.broken`), i.e. its contacts are not contacts
    of its particles, when more than :data:`BROKEN_FRACTION` (5%) of its pair contacts are
    ``apart`` (a correct frame has none: the annulus' largest ``rel`` is 1.21, its
    smallest 0.45), when any contact is more than :data:`BROKEN_RATIO` (5x) apart (a branch
    vector five times too long puts five times a contact's moment into the stress: one such
    contact is a wrong index, not a measurement), or when it has self-contacts. A frame is
    **flagged** for any of: broken, duplicates, asymmetric pairs, tensile contacts,
    slipping contacts (``mu`` given), outliers, ``apart`` or ``overlapping`` contacts, the
    positions of an earlier frame. Rattlers, ``z`` and the residual are reported, not flagged.

Frames are named by the file's own label (:func:`stresscorr.screening.sample_label`): the
frame number of PeGS and generic data, the timestep of LAMMPS dumps, the file name of
sample files. :func:`screen_broken_frames` is what the pipeline runs on the frames of
``[data]`` before any other screening: broken frames refused (``[data] bad_frames =
"error"``, :class:`~stresscorr.errors.InputError`, exit 2) or left out with a warning
(``"skip"``); the record goes to ``summary.json`` as ``data_quality``
(:meth:`DataQuality.to_dict`: per-frame records, totals, ``flagged_frames``,
``identical_frames``, ``bad_frames``, ``skipped_frames``), carried in the
:class:`~stresscorr.screening.Screening` record.
"""

from __future__ import annotations

import dataclasses
import hashlib
from dataclasses import asdict, dataclass, field
from typing import Any, Callable, Iterable, Sequence

import numpy as np

from .errors import InputError
from .sample import Contacts, Sample
from .screening import Screening, _label_parts, _label_text, _ranges, emit
from .stress import net_forces

__all__ = [
    "BAD_FRAME_POLICIES",
    "BROKEN_FRACTION",
    "BROKEN_RATIO",
    "DISTANCE_RANGE",
    "OUTLIER_MADS",
    "SLIP_QUANTILE",
    "DataQuality",
    "FrameQuality",
    "screen_broken_frames",
    "triage",
    "triage_frames",
]

#: The values of ``[data] bad_frames``.
BAD_FRAME_POLICIES = ("error", "skip")
#: The quantile of ``|ft| / fn`` that stands for the friction coefficient when none is given.
SLIP_QUANTILE = 0.99
#: An outlier's ``|f|`` lies this many robust standard deviations (1.4826 MAD) above the median.
OUTLIER_MADS = 10.0
#: ``d / (r_i + r_j)`` of a contact relative to the frame's median: inside, the discs can touch.
DISTANCE_RANGE = (0.5, 2.0)
#: More than this share of a frame's contacts beyond ``DISTANCE_RANGE[1]`` x the median: broken.
BROKEN_FRACTION = 0.05
#: Any contact beyond this many times the median: broken.
BROKEN_RATIO = 5.0

_MAD_TO_SIGMA = 1.4826
Log = Callable[[str], None]


@dataclass(frozen=True)
class FrameQuality:
    """The triage of one frame (module docstring); ``None`` where the frame cannot say (no contacts)."""

    label: str
    frame: Any
    n_particles: int
    n_interior: int
    n_contacts: int
    n_wall_contacts: int
    z: float | None
    rattlers: int
    duplicates: int | None
    asymmetric: int | None
    self_contacts: int
    tensile: int
    slipping: int
    mu: float | None
    mu_estimate: float | None
    outliers: int
    outlier_threshold: float | None
    distance_median: float | None
    apart: int
    overlapping: int
    apart_ratio_median: float | None
    beyond_broken_ratio: int
    residual: float | None
    position_hash: str
    identical_to: Any = None
    _parts: tuple = field(default=(), repr=False, compare=False)

    @property
    def n_pairs(self) -> int:
        return self.n_contacts - self.n_wall_contacts

    @property
    def apart_fraction(self) -> float:
        return self.apart / self.n_pairs if self.n_pairs else 0.0

    @property
    def joins_distant_particles(self) -> bool:
        """Broken by its centre distances: more than BROKEN_FRACTION apart, or any beyond BROKEN_RATIO."""
        return self.apart_fraction > BROKEN_FRACTION or self.beyond_broken_ratio > 0

    @property
    def broken_reasons(self) -> list[str]:
        """Why the frame is broken (empty if it is not)."""
        out = []
        if self.joins_distant_particles:
            out.append(f"{_percent(self.apart_fraction)} of its contacts ({self.apart}) join particles "
                       f"{self.apart_ratio_median:.2g}x farther apart than the sum of their radii "
                       "(contact ids that do not match the positions)")
        if self.self_contacts:
            out.append(f"{self.self_contacts} self-contact(s) (a particle in contact with itself)")
        return out

    @property
    def broken(self) -> bool:
        return bool(self.broken_reasons)

    @property
    def reasons(self) -> list[str]:
        """Why the frame is flagged: the broken reasons first, then every defect found."""
        out = self.broken_reasons
        if self.duplicates:
            out.append(f"{self.duplicates} duplicate contact(s) (listed again in the same order)")
        if self.asymmetric:
            out.append(f"{self.asymmetric} contact(s) listed in one order only (the file lists its contacts twice)")
        if self.tensile:
            out.append(f"{self.tensile} tensile contact(s) (fn < 0)")
        if self.slipping and self.mu is not None:
            out.append(f"{self.slipping} contact(s) with |ft| > mu fn (mu = {self.mu:g})")
        if self.outliers:
            out.append(f"{self.outliers} force outlier(s) (|f| > median + {OUTLIER_MADS:g} x 1.4826 MAD)")
        if self.apart and not self.joins_distant_particles:
            out.append(f"{self.apart} contact(s) between particles more than {DISTANCE_RANGE[1]:g}x the median "
                       "centre distance apart")
        if self.overlapping:
            out.append(f"{self.overlapping} contact(s) between particles closer than {DISTANCE_RANGE[0]:g}x the "
                       "median centre distance")
        if self.identical_to is not None:
            out.append(f"same positions as {self.identical_to}")
        return out

    @property
    def flagged(self) -> bool:
        return bool(self.reasons)

    def to_dict(self) -> dict[str, Any]:
        out = {k: v for k, v in asdict(self).items() if k != "_parts"}
        out.update(broken=self.broken, flagged=self.flagged, reasons=self.reasons)
        return out


def _percent(fraction: float) -> str:
    value = 100.0 * fraction
    return f"{value:.0f}%" if value >= 10 else f"{value:.2g}%"


def _norms(v: np.ndarray) -> np.ndarray:
    return np.sqrt(np.einsum("ij,ij->i", v, v))


def normal_tangential_magnitudes(contacts: Contacts) -> tuple[np.ndarray, np.ndarray]:
    """``(fn, |ft|)`` of each contact in any dimension (module docstring; ``fn > 0`` repulsive)."""
    pair = (contacts.j >= 0)[:, None]
    branch = contacts.branch_i - np.where(pair, contacts.branch_j, 0.0)
    length = _norms(branch)
    n = branch / np.where(length > 0, length, 1.0)[:, None]
    along = np.einsum("ij,ij->i", contacts.force, n)
    fn = np.where(length > 0, -along, 0.0)
    tangential = contacts.force - along[:, None] * n
    return fn, _norms(tangential)


def _interior(sample: Sample, wall_touching: np.ndarray) -> np.ndarray:
    flags = sample.metadata.get("edge_flags")
    if flags is not None and len(flags) == sample.n_particles:
        return np.asarray(flags) == 0
    if sample.periodic:
        return np.ones(sample.n_particles, bool)
    return ~wall_touching


def _radii(sample: Sample) -> np.ndarray:
    """The radii, else half the distance of each particle to its nearest neighbour."""
    if sample.radii is not None:
        return np.asarray(sample.radii)
    from scipy.spatial import cKDTree

    if sample.n_particles < 2:
        return np.ones(sample.n_particles)
    cell = sample.cell
    if cell.periodic and not cell.tilted:
        lengths = np.asarray(cell.lengths)
        tree = cKDTree(np.mod(sample.positions - np.asarray(cell.origin), lengths), boxsize=lengths)
        points = tree.data
    else:
        tree = cKDTree(sample.positions)
        points = sample.positions
    dist, _ = tree.query(points, k=2)
    return 0.5 * dist[:, 1]


def _raw_counts(raw: tuple[np.ndarray, np.ndarray]) -> tuple[int, int, int]:
    """``(duplicates, asymmetric, self_contacts)`` of the file's rows ``(i, j)`` (``j = -1`` a wall)."""
    i, j = (np.asarray(a, dtype=np.int64).ravel() for a in raw)
    if i.shape != j.shape:
        raise ValueError(f"raw must be two index arrays of equal length, got {i.shape} and {j.shape}")
    self_contacts = int(np.sum(i == j))
    pair = (j >= 0) & (i != j)
    rows = np.column_stack([i[pair], j[pair]])
    if rows.size == 0:
        return 0, 0, self_contacts
    ordered, counts = np.unique(rows, axis=0, return_counts=True)
    duplicates = int(np.sum(counts - 1))
    key = np.column_stack([ordered.min(axis=1), ordered.max(axis=1)])
    _, orders = np.unique(key, axis=0, return_counts=True)  # 1: one order only, 2: both orders
    asymmetric = int(np.sum(orders == 1)) if np.any(orders == 2) else 0
    return duplicates, asymmetric, self_contacts


def _listing_counts(sample: Sample, raw, n_pairs: int) -> tuple[int | None, int | None, int]:
    if raw is not None:
        return _raw_counts(raw)
    md = sample.metadata
    if "n_listed_twice" not in md:
        return None, None, 0
    twice = int(md["n_listed_twice"])
    same = int(md.get("n_repeated_same_order", 0))
    both_orders = twice - same
    asymmetric = n_pairs - both_orders if both_orders > 0 else 0
    return same, asymmetric, 0


def triage(frame: Sample, *, raw: tuple[np.ndarray, np.ndarray] | None = None, mu: float | None = None,
           position: int = 0) -> FrameQuality:
    """The quality of one frame (module docstring).

    Parameters
    ----------
    frame : Sample
    raw : (ndarray, ndarray), optional
        The 0-based particle indices ``(i, j)`` of the file's contact rows before any merge
        (``j = -1`` a wall), for the duplicates, asymmetric pairs and self-contacts; without
        it, what the reader recorded in the metadata.
    mu : float, optional
        The friction coefficient (else the data's own quantile, ``mu_estimate``).
    position : int
        The frame's place in the ensemble (its label when the metadata give none).
    """
    if not isinstance(frame, Sample):
        raise TypeError(f"frame must be a stresscorr.Sample, got {type(frame).__name__}")
    if mu is not None and not (np.isfinite(mu) and mu >= 0):
        raise ValueError(f"mu must be finite and >= 0, got {mu!r}")
    parts = _label_parts(frame, position)
    n, d = frame.n_particles, frame.dim
    c = frame.contacts
    m = 0 if c is None else len(c)
    pair = np.zeros(0, bool) if c is None else c.j >= 0
    counts = np.zeros(n, dtype=np.int64)
    wall_touching = np.zeros(n, bool)
    if m:
        counts += np.bincount(c.i, minlength=n) + np.bincount(c.j[pair], minlength=n)
        wall_touching[c.i[~pair]] = True
    interior = _interior(frame, wall_touching)
    n_pairs = int(pair.sum())
    duplicates, asymmetric, self_contacts = _listing_counts(frame, raw, n_pairs)
    values: dict[str, Any] = dict(
        tensile=0, slipping=0, mu_estimate=None, outliers=0, outlier_threshold=None, distance_median=None,
        apart=0, overlapping=0, apart_ratio_median=None, beyond_broken_ratio=0, residual=None,
    )
    if m:
        fn, ft = normal_tangential_magnitudes(c)
        compressive = fn > 0
        values["tensile"] = int(np.sum(fn < 0))
        if compressive.any():
            values["mu_estimate"] = float(np.quantile(ft[compressive] / fn[compressive], SLIP_QUANTILE))
            limit = values["mu_estimate"] if mu is None else float(mu)
            values["slipping"] = int(np.sum(compressive & (ft > limit * fn)))
        magnitude = _norms(c.force)
        median = float(np.median(magnitude))
        scale = _MAD_TO_SIGMA * float(np.median(np.abs(magnitude - median)))
        if scale == 0:  # more than half the forces equal: the mean deviation (x sqrt(pi/2) for a normal)
            scale = 1.2533 * float(np.mean(np.abs(magnitude - median)))
        if scale > 0:
            values["outlier_threshold"] = median + OUTLIER_MADS * scale
            values["outliers"] = int(np.sum(magnitude > values["outlier_threshold"]))
        values.update(_distances(frame, c, pair))
        net = _norms(net_forces(n, c))
        held = interior & (counts > 0)
        mean_force = float(np.mean(magnitude))
        if held.any() and mean_force > 0:
            values["residual"] = float(np.sqrt(np.mean(net[held] ** 2)) / mean_force)
    digest = hashlib.sha256(np.ascontiguousarray(frame.positions, dtype=np.float64).tobytes()).hexdigest()[:16]
    return FrameQuality(
        label=_label_text(parts), frame=_frame_label(parts), n_particles=n, n_interior=int(interior.sum()),
        n_contacts=m, n_wall_contacts=m - n_pairs,
        z=float(np.mean(counts[interior])) if interior.any() else None,
        rattlers=int(np.sum(interior & (counts < d))), duplicates=duplicates, asymmetric=asymmetric,
        self_contacts=self_contacts, mu=None if mu is None else float(mu), position_hash=digest, _parts=parts,
        **values,
    )


def _distances(frame: Sample, c: Contacts, pair: np.ndarray) -> dict[str, Any]:
    """The centre-distance counts of the pair contacts (module docstring)."""
    if not pair.any():
        return {}
    i, j = c.i[pair], c.j[pair]
    separation = frame.positions[j] - frame.positions[i]
    if frame.periodic:
        separation = frame.cell.minimum_image(separation)
    radii = _radii(frame)
    ratio = _norms(separation) / (radii[i] + radii[j])
    median = float(np.median(ratio))
    reference = median if DISTANCE_RANGE[0] <= median <= DISTANCE_RANGE[1] else 1.0
    rel = ratio / reference
    apart = rel > DISTANCE_RANGE[1]
    return {
        "distance_median": median,
        "apart": int(apart.sum()),
        "overlapping": int(np.sum(rel < DISTANCE_RANGE[0])),
        "apart_ratio_median": float(np.median(ratio[apart])) if apart.any() else None,
        "beyond_broken_ratio": int(np.sum(rel > BROKEN_RATIO)),
    }


def _frame_label(parts: tuple) -> Any:
    """The file's own label of a frame: its number (PeGS frame, LAMMPS timestep), else the file name."""
    number = parts[1]
    if number is None:
        return parts[2]
    return int(number) if isinstance(number, (int, np.integer)) else number


@dataclass
class DataQuality:
    """The triage of an ensemble: per-frame records, what the pipeline did with the broken ones."""

    frames: list[FrameQuality]
    bad_frames: str | None = None
    skipped: list[Any] = field(default_factory=list)

    @property
    def broken(self) -> list[FrameQuality]:
        return [f for f in self.frames if f.broken]

    @property
    def flagged_frames(self) -> list[dict[str, Any]]:
        """``[{"frame": label, "reasons": [...]}]`` of every flagged frame."""
        return [{"frame": f.frame, "reasons": f.reasons} for f in self.frames if f.flagged]

    @property
    def identical_frames(self) -> list[list[Any]]:
        """Groups of frames (labels) with the same positions."""
        groups: dict[str, list[Any]] = {}
        for f in self.frames:
            groups.setdefault(f.position_hash, []).append(f.frame)
        return [g for g in groups.values() if len(g) > 1]

    def totals(self) -> dict[str, Any]:
        frames = self.frames

        def total(name):
            known = [getattr(f, name) for f in frames if getattr(f, name) is not None]
            return int(sum(known)) if known else None

        def mean(name):
            known = [getattr(f, name) for f in frames if getattr(f, name) is not None]
            return float(np.mean(known)) if known else None

        out = {"n_frames": len(frames), "n_flagged": sum(f.flagged for f in frames),
               "n_broken": len(self.broken), "n_skipped": len(self.skipped)}
        for name in ("n_particles", "n_contacts", "rattlers", "duplicates", "asymmetric", "self_contacts", "tensile",
                     "slipping", "outliers", "apart", "overlapping"):
            out[name] = total(name)
        for name in ("z", "residual", "mu_estimate", "distance_median"):
            out[f"{name}_mean"] = mean(name)
        return out

    def broken_text(self) -> str:
        """``p.txt + a.txt: frames 3, 7 are broken: ...``: one clause per file and reason (module docstring)."""
        groups: dict[tuple, list[FrameQuality]] = {}
        for f in self.broken:
            noun, _, where, _ = f._parts
            groups.setdefault((noun, where, f.joins_distant_particles, f.self_contacts > 0), []).append(f)
        out = []
        for (noun, where, apart, selfc), members in groups.items():
            many = len(members) > 1
            numbers = [m._parts[1] if m._parts[1] is not None else m._parts[2] for m in members]
            subject = (f"{where}: " if where and noun != "file" else "") + (
                f"{noun}{'s' if many else ''} {_ranges(numbers)}" if noun != "file" else ", ".join(map(str, numbers)))
            clauses = []
            if apart:
                n_apart = sum(m.apart for m in members)
                n_pairs = sum(m.n_pairs for m in members)
                ratios = [m.apart_ratio_median for m in members if m.apart_ratio_median is not None]
                clauses.append(f"{_percent(n_apart / n_pairs)} of {'their' if many else 'its'} contacts join particles "
                               f"{float(np.median(ratios)):.2g}x farther apart than the sum of their radii "
                               "(contact ids that do not match the positions)")
            if selfc:
                clauses.append(f"{sum(m.self_contacts for m in members)} self-contact(s) (a particle in contact with itself)")
            out.append(f"{subject} {'are' if many else 'is'} broken: {' and '.join(clauses)}")
        return "; ".join(out)

    def to_dict(self) -> dict[str, Any]:
        return {
            "frames": [f.to_dict() for f in self.frames],
            "totals": self.totals(),
            "flagged_frames": self.flagged_frames,
            "identical_frames": self.identical_frames,
            "bad_frames": self.bad_frames,
            "skipped_frames": list(self.skipped),
        }


def triage_frames(frames: Iterable[Sample], *, raw: Sequence | None = None, mu: float | None = None) -> DataQuality:
    """:func:`triage` of every frame (``raw``: one entry per frame, or ``None``), and the frames
    whose positions repeat an earlier frame's (``identical_to``)."""
    frames = list(frames)
    if raw is not None and len(raw) != len(frames):
        raise ValueError(f"raw must have one entry per frame ({len(frames)}), got {len(raw)}")
    records = []
    first: dict[str, str] = {}  # position hash -> label of the first frame with these positions
    for k, frame in enumerate(frames):
        q = triage(frame, raw=None if raw is None else raw[k], mu=mu, position=k)
        if q.position_hash in first:
            q = dataclasses.replace(q, identical_to=first[q.position_hash])
        else:
            first[q.position_hash] = q.label
        records.append(q)
    return DataQuality(records)


def screen_broken_frames(
    frames: Iterable[Sample],
    policy: str = "error",
    *,
    mu: float | None = None,
    log: Log | None = None,
    record: Screening | None = None,
) -> list[Sample]:
    """Triage ``frames`` and apply ``policy`` to the broken ones (``[data] bad_frames``).

    ``"error"`` refuses them, ``"skip"`` leaves them out with one warning (to ``log``, else a
    :class:`~stresscorr.screening.DataWarning`). ``record`` receives the
    :meth:`DataQuality.to_dict` as its ``data_quality``.

    Raises
    ------
    InputError
        With ``policy="error"`` and a broken frame, or when every frame is broken: one line
        naming the frames by their labels and the reason.
    ValueError
        For an unknown policy.
    """
    if policy not in BAD_FRAME_POLICIES:
        raise ValueError(f"bad_frames must be one of {', '.join(repr(p) for p in BAD_FRAME_POLICIES)}, got {policy!r}")
    frames = list(frames)
    quality = triage_frames(frames, mu=mu)
    quality.bad_frames = policy
    broken = {k for k, f in enumerate(quality.frames) if f.broken}
    if broken and policy == "skip":
        quality.skipped = [quality.frames[k].frame for k in sorted(broken)]
    if record is not None:
        record.data_quality = quality.to_dict()
    if not broken:
        return frames
    text = quality.broken_text()
    if policy == "error":
        raise InputError(f"{text}; [data] bad_frames = 'skip' leaves them out")
    if len(broken) == len(frames):
        raise InputError(f"{text}; no frame is left to analyse")
    emit(f"{text}; left out ([data] bad_frames = 'skip')", log)
    return [f for k, f in enumerate(frames) if k not in broken]
