"""The two ``dump local`` contact layouts of LAMMPS runs, each turned into :class:`~stresscorr.sample.Contacts`.

The layouts, and the one convention every contact follows, are described in the
docstring of :mod:`stresscorr.io.lammps_dump` ("Contacts"): each row becomes the force
**on id1 by id2** and branch vectors from each centre to a common contact point
(``b_i - b_j = x_j - x_i``, minimum image); a pair listed twice must repeat the force with
the opposite sign when its ids are swapped (:func:`~stresscorr.io._contacts.dedupe_contacts`).

* :func:`pair_contacts`: ``id1 id2`` and the force vector, optionally a tangential force
  (``property/local patom1 patom2`` with ``pair/local fx fy[ fz]``, any run); the contact
  point on the line of centres, splitting the distance in the ratio of the radii. Its
  column counts follow the dimension of the cell (:class:`~stresscorr.io._dump_columns.DumpDimension`).
* :func:`granular_contacts`: the seven columns :data:`GRANULAR_CONTACT_COLUMNS` of the
  ``contacts.dump`` of :mod:`stresscorr.samples` (2D), LAMMPS' granular contact point.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ..box import Box
from ..sample import Contacts
from ._contacts import dedupe_contacts
from ._dump_columns import DUMP_DIMENSIONS
from ._dump_text import DumpFrame
from ._options import check_rtol
from .errors import DataFormatError

__all__ = ["GRANULAR_CONTACT_COLUMNS", "granular_contacts", "pair_contacts"]

#: Columns of the granular contact layout (:mod:`stresscorr.io.lammps_dump` docstring), in order.
GRANULAR_CONTACT_COLUMNS = ("id1", "id2", "fn", "ftx", "fty", "dx", "dy")


def pair_contacts(
    entries: DumpFrame,
    atom_frame: DumpFrame,
    ids: np.ndarray,
    positions: np.ndarray,
    radii: np.ndarray | None,
    cell: Box,
    *,
    columns: Sequence[str] | None,
    rtol: float,
) -> Contacts:
    """The contacts of a ``dump local`` frame in the pair layout, in the cell of its atom frame.

    Parameters
    ----------
    entries : DumpFrame
        The ``ITEM: ENTRIES`` frame of the timestep of ``atom_frame``.
    atom_frame : DumpFrame
        The atom frame (for messages).
    ids : ndarray of int, shape (N,)
        The atom ids, sorted (index -> id).
    positions : ndarray, shape (N, d)
        Positions in ``cell``, in the order of ``ids``.
    radii : ndarray, shape (N,), or None
        The radii (needed for the contact points; ``None``: refused).
    cell : Box
        The frame's cell: its dimension sets the column counts, its images the branch vectors.
    columns : sequence of str, optional
        ``id1, id2``, the force and optionally the tangential force; default the first
        ``2 + d`` columns, or all ``2 + 2 d`` when the header has exactly that many.
    rtol : float
        Tolerance for the two copies of a contact to agree.

    Raises
    ------
    DataFormatError
        At the row of an unknown atom id, a self-contact, coincident centres, copies of a
        contact that disagree; at the atom frame when it has no radii.
    """
    t = entries.table
    name = entries.path
    d = cell.dim
    layout = DUMP_DIMENSIONS[d]
    short, full = layout.contact_counts
    if columns is not None:
        names = tuple(columns)
    else:
        names = t.names if len(t.names) == full else t.names[:short]
    if len(names) not in (short, full) or any(not t.has(c) for c in names):
        raise DataFormatError(
            name, entries.line, f"contact columns {names} ({layout.contact_text}) not all in {list(t.names)}"
        )
    timestep = atom_frame.timestep
    pair_ids = np.column_stack([t.int_column(names[0]), t.int_column(names[1])])
    look = np.minimum(np.searchsorted(ids, pair_ids), len(ids) - 1)
    bad = ids[look] != pair_ids
    if np.any(bad):
        row, col = np.argwhere(bad)[0]
        raise t.error(int(row), f"contact refers to atom id {int(pair_ids[row, col])}, which is not at timestep {timestep}")
    i, j = look[:, 0], look[:, 1]
    if np.any(i == j):
        raise t.error(int(np.argmax(i == j)), "an atom in contact with itself")
    force = np.column_stack([t.column(c) for c in names[2:2 + d]])
    if len(names) == full:
        force = force + np.column_stack([t.column(c) for c in names[2 + d:2 + 2 * d]])
    keep, _ = dedupe_contacts(i, j, force, t.lines, name, ids=ids, value_names=("fx", "fy", "fz")[:d],
                              reversed_sign=-1.0, rtol=rtol)
    rows = np.flatnonzero(keep)
    i, j, force = i[keep], j[keep], force[keep]
    if radii is None:
        raise DataFormatError(atom_frame.path, atom_frame.line, "contacts need a 'radius' column to place the contact points")
    x = positions
    sep = cell.minimum_image(x[j] - x[i])
    coincident = np.all(sep == 0, axis=1)
    if np.any(coincident):
        k = int(np.argmax(coincident))
        raise t.error(
            int(rows[k]),
            f"atoms {int(ids[i[k]])} and {int(ids[j[k]])} of this contact are at the same position "
            f"{tuple(x[i[k]].tolist())} at timestep {timestep}: no contact point",
        )
    r = radii
    b_i = (r[i] / (r[i] + r[j]))[:, None] * sep
    return Contacts(i, j, force, b_i, b_i - sep)


def granular_contacts(
    entries: DumpFrame,
    ids: np.ndarray,
    radii: np.ndarray,
    *,
    duplicate_rtol: float = 1e-6,
) -> Contacts:
    """The contacts of a ``dump local`` frame in the granular layout (:mod:`stresscorr.io.lammps_dump` docstring).

    Parameters
    ----------
    entries : DumpFrame
        The ``ITEM: ENTRIES`` frame, columns :data:`GRANULAR_CONTACT_COLUMNS` by position.
    ids : ndarray of int, shape (N,)
        The atom id of each particle index of the sample.
    radii : ndarray, shape (N,)
        Radius of each particle index.
    duplicate_rtol : float
        Tolerance for the two copies of a contact to agree.

    Returns
    -------
    Contacts
        Each touching pair once, in the order of its first row; indices into ``ids``.

    Raises
    ------
    DataFormatError
        At the row of an unknown atom id, a self-contact, coincident centres, or copies of a
        contact that disagree.
    """
    rtol = check_rtol("duplicate_rtol", duplicate_rtol)
    t = entries.table
    if len(t.names) != len(GRANULAR_CONTACT_COLUMNS):
        raise DataFormatError(
            t.path, entries.line,
            f"expected the {len(GRANULAR_CONTACT_COLUMNS)} columns {' '.join(GRANULAR_CONTACT_COLUMNS)} of the "
            f"granular contact layout, got {len(t.names)}: {list(t.names)}",
        )
    ids = np.asarray(ids, dtype=np.int64)
    t = t.select(np.any(t.values[:, 2:5] != 0.0, axis=1))  # zero force: neighbours, not a contact
    pair_ids = np.column_stack([t.int_column(t.names[0]), t.int_column(t.names[1])])
    order = np.argsort(ids, kind="stable")
    look = np.searchsorted(ids[order], pair_ids)
    found = look < len(ids)
    found[found] = ids[order[look[found]]] == pair_ids[found]
    if not np.all(found):
        row, col = np.argwhere(~found)[0]
        raise t.error(int(row), f"contact refers to atom id {int(pair_ids[row, col])}, which is not in the atom dump")
    index = order[look]
    i, j = index[:, 0], index[:, 1]
    if np.any(i == j):
        raise t.error(int(np.argmax(i == j)), "an atom in contact with itself")
    values = t.values
    delta = values[:, 5:7]
    r = np.sqrt(np.sum(delta**2, axis=1))
    if np.any(r == 0):
        raise t.error(int(np.argmax(r == 0)), "the two centres of this contact coincide (dx = dy = 0)")
    n = delta / r[:, None]
    force = values[:, 2:3] * n + values[:, 3:5]
    keep, _ = dedupe_contacts(i, j, force, t.lines, t.path, ids=ids, value_names=("fx", "fy"),
                              reversed_sign=-1.0, rtol=rtol)
    i, j, force, n, r = i[keep], j[keep], force[keep], n[keep], r[keep]
    ri, rj = radii[i], radii[j]
    half_overlap = 0.5 * (ri + rj - r)
    branch_i = -n * (ri - half_overlap)[:, None]
    branch_j = n * (rj - half_overlap)[:, None]
    return Contacts(i, j, force, branch_i, branch_j)
