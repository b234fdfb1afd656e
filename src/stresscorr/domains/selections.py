"""Samples cut down to a selection: the interior of a bounded sample, its crystalline regions.

Each ``select_*`` builds its mask (:mod:`~stresscorr.domains.walls`,
:mod:`~stresscorr.domains.order`) from the sample and returns :func:`subset`, which records
the reason and the counts in ``metadata["selections"]``.
"""

from __future__ import annotations

from numpy.typing import ArrayLike

from ..sample import Sample
from ..validation import check_type
from .order import crystalline_mask
from .shapes import Domain, domain_from_description
from .walls import interior_mask

__all__ = ["select_crystalline", "select_interior", "subset"]


def subset(sample: Sample, keep: ArrayLike, *, reason: str = "") -> Sample:
    """A new sample with the particles where ``keep`` is true: :meth:`Sample.select` as a function.

    Contacts are kept (re-indexed) when both of their particles are kept (wall contacts
    when their particle is), and per-particle lists in the metadata (any list of length
    N, e.g. ``ids``, ``edge_flags``) are filtered too; ``metadata["selections"]``
    records ``reason`` and the counts. Stresses are not recomputed: a kept particle
    keeps the stress of all its contacts.
    """
    check_type("sample", sample, Sample, must="be a stresscorr.Sample")
    return sample.select(keep, reason=reason)


def select_interior(
    sample: Sample,
    *,
    margin: float = 0.0,
    domain: Domain | None = None,
    exclude_flagged: bool = True,
) -> Sample:
    """The particles away from the walls of a bounded sample (:func:`interior_mask`).

    ``domain`` defaults to ``sample.metadata["domain"]`` (set by the readers of bounded
    data); the particle radii are subtracted when known; particles whose
    ``metadata["edge_flags"]`` is non-zero (touching a wall) are dropped when
    ``exclude_flagged``.
    """
    if domain is None:
        description = sample.metadata.get("domain")
        if description is None:
            raise ValueError("the sample has no metadata['domain']; pass domain=...")
        domain = domain_from_description(description)
    flags = sample.metadata.get("edge_flags") if exclude_flagged else None
    keep = interior_mask(sample.positions, domain, margin=margin, radii=sample.radii, edge_flags=flags)
    return subset(sample, keep, reason=f"interior (margin {margin:g}{', edge flags' if flags is not None else ''})")


def select_crystalline(
    sample: Sample,
    *,
    threshold: float = 0.7,
    k: int = 6,
    cutoff: float | None = None,
) -> Sample:
    """The particles of well-crystallised regions (:func:`crystalline_mask`)."""
    box = sample.cell if (sample.periodic and cutoff is not None) else None
    if sample.periodic and cutoff is None:
        raise ValueError("a periodic sample needs a neighbour cutoff for psi_k (Delaunay is for bounded samples)")
    keep = crystalline_mask(sample.cell.relative(sample.positions), threshold=threshold, k=k, cutoff=cutoff, box=box)
    return subset(sample, keep, reason=f"|psi_{k}| >= {threshold:g}")
