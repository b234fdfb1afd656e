"""What the columns of a LAMMPS atom dump mean, per dimension: positions, stresses, velocities.

The reader (:mod:`stresscorr.io.lammps_dump`) is written once for every dimension; what
differs between a 2D and a 3D dump lives here, in one :class:`DumpDimension` per
dimension (:data:`DUMP_DIMENSIONS`): the position columns, the ``compute stress/atom``
components in the package's order, the velocity columns of the kinetic stress, the
contact columns of the pair layout, the name of the per-atom measure and the words its
messages use.

Conventions owned here
    * Positions: ``x y[ z]`` (wrapped), ``xu yu[ zu]`` (unwrapped) or ``xs ys[ zs]``
      (scaled), looked for in that order (:data:`POSITION_COLUMNS`). A header with the z
      column of one of these sets is a 3D dump (:func:`frame_dimension`).
    * Stress: ``compute stress/atom`` writes ``[1]..[6] = xx yy zz xy xz yz`` (``[1] [2]
      [4]`` in 2D; :data:`LAMMPS_STRESS_INDEX`); the package's component order is that of
      :func:`stresscorr.theory.notation.notation` (``(xx, yy, xy)``; 3D Voigt ``(xx, yy, zz,
      yz, xz, xy)``), so a compute's columns are ``[1] [2] [4]`` in 2D and ``[1] [2] [3]
      [6] [5] [4]`` in 3D (:data:`STRESS_COMPONENTS`). Explicit ``stress_columns`` name
      the columns of each part in the package's order; a compute name stands for all of
      them (:func:`resolve_stress`).
    * Pair-layout contacts: ``id1 id2`` then the force on ``id1`` (``d`` columns),
      optionally followed by a tangential force (``d`` more): ``2 + d`` or ``2 + 2 d``
      columns (:attr:`DumpDimension.contact_counts`).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

from ..box import DIMENSIONS, TILTS
from ..theory.notation import notation
from ._dump_text import DumpFrame
from .errors import DataFormatError

__all__ = [
    "DUMP_DIMENSIONS",
    "KINETIC_COLUMNS",
    "KINETIC_COLUMNS_3D",
    "LAMMPS_STRESS_INDEX",
    "POSITION_COLUMNS",
    "STRESS_COMPONENTS",
    "DumpDimension",
    "frame_dimension",
    "reading_dimension",
    "resolve_stress",
]

#: ``compute stress/atom``'s column of each tensor component ``(i, j)``: ``[1]..[6] = xx yy zz xy xz yz``.
LAMMPS_STRESS_INDEX: dict[tuple[int, int], int] = {(0, 0): 1, (1, 1): 2, (2, 2): 3, (0, 1): 4, (0, 2): 5, (1, 2): 6}

#: The ``compute stress/atom`` components of each dimension, in the package's order:
#: 2D ``(xx, yy, xy)`` = ``[1] [2] [4]``; 3D Voigt ``(xx, yy, zz, yz, xz, xy)`` = ``[1] [2] [3] [6] [5] [4]``
#: (LAMMPS' order is ``xx yy zz xy xz yz``).
STRESS_COMPONENTS: dict[int, tuple[int, ...]] = {
    d: tuple(LAMMPS_STRESS_INDEX[pair] for pair in notation(d).pairs) for d in DIMENSIONS
}

#: The position columns a dump may give, per dimension (wrapped, unwrapped, scaled).
POSITION_COLUMNS: dict[int, tuple[tuple[str, ...], ...]] = {
    2: (("x", "y"), ("xu", "yu"), ("xs", "ys")),
    3: (("x", "y", "z"), ("xu", "yu", "zu"), ("xs", "ys", "zs")),
}

_AXES = "xyz"


@dataclass(frozen=True)
class DumpDimension:
    """What a dump read in ``dim`` dimensions names: its columns, and the words of its messages.

    The words are those the reader always used: a 2D dump is the default and is not
    qualified (``"the kinetic stress needs ..."``), a 3D one is (``"the kinetic stress of
    a 3D dump needs ..."``).
    """

    dim: int
    #: The per-atom measure: ``"area"`` (2D) or ``"volume"`` (3D), as :class:`~stresscorr.Sample` names it.
    measure: str
    #: How a message names a dump of this dimension: ``""`` or ``" of a 3D dump"``.
    qualifier: str
    #: Stress columns come in ``"threes"`` or ``"sixes"``.
    group_word: str
    #: Added to the refusal of a ragged ``stress_columns``: the component order spelled in columns.
    order_note: str = ""
    #: Added to the refusal of mixed periodicity flags.
    periodicity_note: str = ""
    #: What a box of no usable float64 measure lacks (``"area (underflow)"``, ``"volume"``).
    unusable_measure: str = ""

    @property
    def positions(self) -> tuple[tuple[str, ...], ...]:
        """The wrapped, unwrapped and scaled position columns (:data:`POSITION_COLUMNS`)."""
        return POSITION_COLUMNS[self.dim]

    @property
    def stress_components(self) -> tuple[int, ...]:
        """The ``compute stress/atom`` components in the package's order (:data:`STRESS_COMPONENTS`)."""
        return STRESS_COMPONENTS[self.dim]

    @property
    def velocities(self) -> tuple[str, ...]:
        """``vx vy[ vz]``."""
        return tuple(f"v{a}" for a in _AXES[: self.dim])

    @property
    def kinetic_columns(self) -> tuple[str, ...]:
        """The columns of the kinetic stress ``-m v_a v_b``: ``mass`` and the velocities."""
        return ("mass", *self.velocities)

    @property
    def contact_counts(self) -> tuple[int, int]:
        """Columns of a pair-layout contact row: ``id1 id2`` and the force, then optionally the tangential force."""
        return (2 + self.dim, 2 + 2 * self.dim)

    @property
    def contact_text(self) -> str:
        """The pair-layout columns in words: ``id1, id2, fx, fy[, tx, ty]`` in 2D."""
        axes = _AXES[: self.dim]
        return (f"id1, id2, {', '.join('f' + a for a in axes)}[, {', '.join('t' + a for a in axes)}]"
                f"{self.qualifier}")

    @property
    def n_tilts(self) -> int:
        """The tilt factors a box of this dimension has (:data:`stresscorr.box.TILTS`): the others must be zero."""
        return len(TILTS[self.dim])


#: Every dimension a dump is read in.
DUMP_DIMENSIONS: dict[int, DumpDimension] = {
    2: DumpDimension(2, measure="area", qualifier="", group_word="threes", unusable_measure="area (underflow)"),
    3: DumpDimension(
        3, measure="volume", qualifier=" of a 3D dump", group_word="sixes",
        order_note=", the package's Voigt order: " + " ".join(f"c_s[{k}]" for k in STRESS_COMPONENTS[3]),
        periodicity_note=" (pp pp pp, or bounded in all three)", unusable_measure="volume",
    ),
}

#: Columns the kinetic stress ``-m v_a v_b`` needs (``kinetic=True``).
KINETIC_COLUMNS = DUMP_DIMENSIONS[2].kinetic_columns
#: The same in 3D.
KINETIC_COLUMNS_3D = DUMP_DIMENSIONS[3].kinetic_columns


def frame_dimension(fr: DumpFrame) -> int:
    """3 when the header has the z column of one of its x y position pairs (``z``, ``zu``, ``zs``), else 2."""
    t = fr.table
    for cols in POSITION_COLUMNS[3]:
        if all(t.has(c) for c in cols):
            return 3
    return 2


def reading_dimension(frames: Sequence[DumpFrame], dimension: int | None) -> int:
    """The dimension of a reading: ``dimension``, or that of the first frame's header
    (:func:`frame_dimension`), which every frame must share."""
    if dimension == 2:
        return 2
    dims = [frame_dimension(fr) for fr in frames]
    if dimension == 3:
        for fr, d in zip(frames, dims):
            if d != 3:
                raise DataFormatError(
                    fr.path, fr.line, f"timestep {fr.timestep}: dimension=3 needs x y z, xu yu zu or xs ys zs "
                    f"columns; got {list(fr.table.names)}",
                )
        return 3
    for fr, d in zip(frames, dims):
        if d != dims[0]:
            first = frames[0]
            raise DataFormatError(
                fr.path, fr.line, f"timestep {fr.timestep} is {d}D (its positions are {list(fr.table.names)}) but "
                f"timestep {first.timestep} of {first.path} is {dims[0]}D: one reading is 2D or 3D "
                "(dimension=2 reads a 2D run that dumped z as 2D)",
            )
    return dims[0]


def _components_text(dim: int) -> str:
    return ", ".join(f"[{k}]" for k in sorted(STRESS_COMPONENTS[dim]))


def _stress_computes(columns: Sequence[str], dim: int = 2) -> list[str]:
    """The ``c_<name>`` of every compute whose components (``[1] [2] [4]`` in 2D, ``[1]`` to ``[6]``
    in 3D) are all among ``columns``."""
    out = []
    for col in columns:
        m = re.fullmatch(r"(c_\w+)\[1\]", col)
        if m and all(f"{m.group(1)}[{k}]" in columns for k in STRESS_COMPONENTS[dim]):
            out.append(m.group(1))
    return out


def _triple(compute: str, dim: int = 2) -> tuple[str, ...]:
    """The stress columns of a compute in the package's component order (:data:`STRESS_COMPONENTS`)."""
    return tuple(f"{compute}[{k}]" for k in STRESS_COMPONENTS[dim])


def resolve_stress(
    spec: Sequence[str] | None, fr: DumpFrame, *, has_contacts: bool, dim: int = 2
) -> tuple[tuple[str, ...], ...]:
    """The stress x area (x volume in 3D) columns, as groups in the package's component order
    (``(xx, yy, xy)`` triples in 2D, Voigt sixes in 3D) to add, from ``stress_columns`` (or
    detected) against the header of ``fr``; ``()``: none (the stress comes from contacts)."""
    cols = fr.table.names
    size = len(STRESS_COMPONENTS[dim])
    if spec is None:
        computes = _stress_computes(cols, dim)
        if len(computes) > 1:
            raise DataFormatError(
                fr.path, fr.line,
                f"{len(computes)} per-atom stress computes in the header ({', '.join(computes)}): name the ones to "
                f"use, e.g. stress_columns = {[computes[0]]!r} for one, or {computes[:2]!r} to add them (a virial "
                "split into pair and fix parts)",
            )
        if computes:
            return (_triple(computes[0], dim),)
        if not has_contacts:
            raise DataFormatError(
                fr.path, fr.line,
                f"no per-atom stress columns (c_<name>{_components_text(dim)}) in {list(cols)} and no dump local "
                "contact file: pass stress_columns=... or a dump local file",
            )
        return ()
    groups: list[tuple[str, ...]] = []
    pending: list[str] = []
    for entry in spec:
        if entry in cols or entry.endswith("]") or pending:
            pending.append(entry)  # a column (a missing one is reported with the others below)
            if len(pending) == size:
                groups.append(tuple(pending))
                pending = []
        elif all(c in cols for c in _triple(entry, dim)):
            groups.append(_triple(entry, dim))
        else:
            raise DataFormatError(
                fr.path, fr.line,
                f"stress_columns entry {entry!r} is neither a column nor a compute with columns "
                f"{entry}{_components_text(dim)} in {list(cols)}",
            )
    if pending:
        layout = DUMP_DIMENSIONS[dim]
        raise ValueError(
            f"stress_columns{layout.qualifier} must name columns in {layout.group_word} "
            f"({', '.join(notation(dim).component_names)} of each part{layout.order_note}) or computes, got {list(spec)!r}"
        )
    return tuple(groups)
