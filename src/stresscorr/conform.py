"""The samples of one ensemble on one grid: each sample's box mapped onto the first sample's.

One estimator needs one q grid. Samples prepared to a target pressure (amorphous packings)
differ in box size by ~1e-3, and frames of a sheared run by the shear accumulated between
them; an affine map of each sample onto the first one's cell changes the correlations far
less than their statistical error. Differences above :data:`BOX_TOLERANCE` are refused,
naming both samples as a physicist finds them again (the frame's file, its timestep).
"""

from __future__ import annotations

import numpy as np

from .sample import Contacts, Sample
from .screening import sample_label

__all__ = ["BOX_TOLERANCE", "conform_box"]


#: Largest relative box difference between samples that is absorbed by rescaling.
BOX_TOLERANCE = 0.01


def conform_box(sample: Sample, reference: Sample, position: int = 0, first_position: int = 0) -> tuple[Sample, float]:
    """``sample`` with its positions rescaled affinely onto the reference sample's box.

    One estimator needs one q grid. Samples prepared to a target pressure (amorphous
    packings) differ in box size by ~1e-3; stretching the positions by that much changes
    the correlations far less than their statistical error. Differences above
    :data:`BOX_TOLERANCE` are refused. Returns the sample and the relative stretch.
    Tilted (sheared) cells are mapped by :func:`_conform_cell`.
    """
    if len(sample.box) != len(reference.box):
        raise ValueError(f"{sample_label(sample, position)} has {len(sample.box)} dimensions, the first sample "
                         f"({sample_label(reference, first_position)}) {len(reference.box)}: one analysis takes "
                         "samples of one dimension")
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
