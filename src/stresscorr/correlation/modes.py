r"""Which modes of the ``(M,) * d`` grid a correlation map stores: all of them, or one of each pair ``q, -q``.

The stress weights are real, so ``F(-q) = F(q)^*`` and ``C(-q) = C(q)``: half of a map
repeats the other half. A :class:`ModeLayout` says which modes are kept, and every
consumer (statistics, profiles, expansion to the full grid) reads a map through it.

Conventions owned here
    * A stored map is a float64 array ``(n_stored, n_corr)``: one row per stored mode, the
      correlation components in the storage order of the notation (``xxxx, yyyy, ...``).
    * ``"full"`` layout: every mode, row = flat index of the mode in the C order of the
      grid (``indexing='ij'``), so the stored map *is* the ``(M,) * d + (n_corr,)`` map
      and the full view costs nothing. The 2D estimator uses it (it keeps its maps as they
      were to the last bit: the transform's value at ``-q`` differs from its value at ``q``
      by rounding).
    * ``"hermitian"`` layout (3D): first the slab of modes with ``n_x <= 0`` (grid index
      ``i_x <= M // 2``, ``(M // 2 + 1) M^(d - 1)`` modes, contiguous in the grid: no copy),
      then, for even ``M``, the modes with ``n_x > 0`` whose mirror ``-q`` is off the grid
      (one of their other components is ``-M/2``), in C order. Every other mode has
      ``n_x > 0`` and reads the row of its mirror. About half the rows of the full layout:
      ``(M/2 + 1) M^2 + (M/2 - 1)(2M - 1)`` in 3D for even ``M``.
    * :attr:`ModeLayout.rows` maps every flat grid index to its row (computed once per
      layout, ``8 M^d`` bytes; the identity, never built, for the full layout).
    * :func:`symmetric_map` is the one expansion of a stored map to the symmetric
      ``(M,) * d + (n, n)`` array of the components.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Sequence

import numpy as np

__all__ = ["LAYOUTS", "ModeLayout", "mode_layout", "symmetric_map"]

#: The layouts of a stored map.
LAYOUTS: tuple[str, ...] = ("full", "hermitian")


class ModeLayout:
    """The stored modes of an ``(M,) * d`` grid (see the module docstring); build with :func:`mode_layout`.

    Attributes
    ----------
    n_modes, dim : int
    kind : {"full", "hermitian"}
    shape : tuple of int
        ``(M,) * d``.
    n_stored : int
        Rows of a stored map.
    zero_row : int
        The row of ``q = 0`` (the mode ``(M // 2,) * d``).
    """

    def __init__(self, n_modes: int, dim: int, kind: str) -> None:
        if kind not in LAYOUTS:
            raise ValueError(f"unknown layout {kind!r}; choose one of {', '.join(map(repr, LAYOUTS))}")
        self.n_modes, self.dim, self.kind = int(n_modes), int(dim), kind
        m, c = self.n_modes, self.n_modes // 2
        self.shape = (m,) * self.dim
        size = m**self.dim
        self.zero_row = int(np.ravel_multi_index((c,) * self.dim, self.shape))
        if kind == "full":
            self._slab = size
            self._extra = np.zeros(0, dtype=np.intp)
            self._rows: np.ndarray | None = None
        else:
            self._slab = (c + 1) * m ** (self.dim - 1)
            upper = np.arange(self._slab, size, dtype=np.intp)  # n_x > 0
            if m % 2 == 0:
                others = np.unravel_index(upper, self.shape)[1:]
                off_grid = np.zeros(upper.shape, dtype=bool)
                for axis in others:
                    off_grid |= axis == 0  # n = -M/2: its mirror +M/2 is not a mode
            else:
                off_grid = np.zeros(upper.shape, dtype=bool)
            self._extra = upper[off_grid]
            rows = np.arange(size, dtype=np.intp)
            rows[self._extra] = self._slab + np.arange(self._extra.size, dtype=np.intp)
            mirrored = upper[~off_grid]
            # the mirror of grid index i is 2c - i on every axis: flat index k0 - flat
            k0 = sum(2 * c * m**p for p in range(self.dim))
            rows[mirrored] = k0 - mirrored
            rows.flags.writeable = False
            self._extra.flags.writeable = False
            self._rows = rows
        self.n_stored = self._slab + int(self._extra.size)

    def __repr__(self) -> str:
        return f"ModeLayout(n_modes={self.n_modes}, dim={self.dim}, kind={self.kind!r}, n_stored={self.n_stored})"

    @property
    def rows(self) -> np.ndarray:
        """Row of every flat grid index, ``(M^d,)`` (read-only; built for the full layout on demand)."""
        if self._rows is None:
            return np.arange(self.n_modes**self.dim, dtype=np.intp)
        return self._rows

    def pieces(self, f: np.ndarray) -> list[tuple[slice, np.ndarray]]:
        """``f`` of shape ``(n,) + shape`` as ``(rows, values (n, k))`` pieces covering the stored rows.

        The slab is a view of ``f``; the extra modes of an even hermitian grid are gathered.
        """
        flat = f.reshape(f.shape[0], -1)
        out = [(slice(0, self._slab), flat[:, : self._slab])]
        if self._extra.size:
            out.append((slice(self._slab, self.n_stored), flat[:, self._extra]))
        return out

    def gather(self, stored: np.ndarray, modes: np.ndarray) -> np.ndarray:
        """The stored rows of the flat grid indices ``modes``: ``(len(modes),) + stored.shape[1:]``."""
        return stored[modes if self._rows is None else self._rows[modes]]

    def expand(self, stored: np.ndarray) -> np.ndarray:
        """The full map ``shape + stored.shape[1:]`` (a view for the full layout, a new array otherwise)."""
        full = stored if self._rows is None else stored[self._rows]
        return full.reshape(self.shape + stored.shape[1:])

    def multiplicity(self) -> np.ndarray:
        """How many grid modes each stored row stands for (1 or 2), ``(n_stored,)``."""
        if self._rows is None:
            return np.ones(self.n_stored, dtype=np.intp)
        return np.bincount(self._rows, minlength=self.n_stored)


@lru_cache(maxsize=8)
def mode_layout(n_modes: int, dim: int, kind: str) -> ModeLayout:
    """The shared :class:`ModeLayout` of a grid (cached: its index arrays are built once)."""
    return ModeLayout(n_modes, dim, kind)


def symmetric_map(stored: np.ndarray, layout: ModeLayout, pairs: Sequence[tuple[int, int]], n: int) -> np.ndarray:
    """A stored map ``(n_stored, n (n + 1) / 2)`` as the symmetric full map ``(M,) * d + (n, n)``.

    Column ``k`` of ``stored`` is the pair of components ``pairs[k] = (a, b)`` (the notation's
    ``correlation_pairs``), written at ``[..., a, b]`` and ``[..., b, a]``. Component by
    component, so that the only full-size array is the result.
    """
    out = np.empty(layout.shape + (n, n))
    rows = None if layout.kind == "full" else layout.rows.reshape(layout.shape)
    full = stored.reshape(layout.shape + (-1,)) if rows is None else None
    for k, (a, b) in enumerate(pairs):
        column = full[..., k] if rows is None else stored[:, k][rows]
        out[..., a, b] = column
        out[..., b, a] = column
    return out
