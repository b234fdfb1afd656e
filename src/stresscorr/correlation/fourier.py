r"""The one adapter between particle data and Fourier space.

Every Fourier transform of the package goes through this module; nothing else knows the
sign, the ``2 pi`` scaling, the mode order or finufft's calling conventions.

Conventions owned here
----------------------
Transform
    For point weights ``w_p`` (one or more per particle) at positions ``r_p``

    .. math::  F(q) = \sum_p w_p \, e^{-i q \cdot r_p},

    the sign of the theory module (``theory.stress_correlations``) and of the paper.
Box and dimension
    Every function takes the box as a :class:`~stresscorr.box.Box` (or, as before, the
    lengths ``(Lx, Ly)`` or ``(Lx, Ly, Lz)`` with a separate origin); the dimension is the
    box's (:data:`DIMENSIONS`: 2 and 3). The grid, the array order and the finufft mapping
    below are written for ``d`` axes and shown for 2D; 3D is finufft's type 1 in 3D on the
    same conventions (``q = 2 pi (n / Lx, m / Ly, l / Lz)``, arrays ``(M, M, M)`` in
    ``indexing='ij'`` order, ``q = 0`` at ``[M//2, M//2, M//2]``).
Wavevector grid
    ``q = 2 pi (n / Lx, m / Ly)`` with integers ``n, m`` in ``[-M/2, M/2)``, i.e.
    ``-M//2 <= n <= (M - 1)//2`` (for odd ``M`` the grid is symmetric, for even ``M``
    the extra mode is ``n = -M/2``). These are the periodic modes of the box: for them
    ``e^{-i q.r}`` is unchanged by ``r -> r + (Lx, 0)``, so wrapping positions into the
    box changes nothing.
Tilted (triclinic, sheared) cells
    For a :class:`~stresscorr.box.Box` with a tilt, the modes are the reciprocal lattice of
    its edge matrix ``H``: mode ``n = (n, m[, l])`` is ``q = 2 pi H^-T n``
    (:attr:`~stresscorr.box.Box.reciprocal`), the wavevectors for which ``e^{-i q.r}`` is
    unchanged by every edge vector. The arrays of :func:`wavevectors` hold the *Cartesian*
    components of those ``q``, in the same ``(M,) * d`` mode order as above, but they are no
    longer separable: in 2D ``qx = 2 pi n / Lx`` still depends on ``n`` only, while
    ``qy = 2 pi (m / Ly - n xy / (Lx Ly))`` depends on both. Consumers read them as full
    arrays (angles and ``|q|`` from ``qx, qy``), never as axes. An orthogonal box (zero tilt)
    takes the orthogonal code path: its grid and transforms are the same to the last bit.
Array order
    ``F[..., i, j]`` belongs to ``n = i - M//2`` (x) and ``m = j - M//2`` (y): the
    ``indexing='ij'`` order of :func:`numpy.meshgrid`, so ``qx[i, j]`` varies along the
    first axis and ``qy[i, j]`` along the second. ``q = 0`` sits at ``[M//2, M//2]``.
finufft mapping
    A type-1 NUFFT computes ``f[k1, k2] = sum_p c_p exp(isign i (k1 x_p + k2 y_p))`` for
    points on ``[-3 pi, 3 pi)``. The adapter passes the fractional coordinates
    ``x_p = 2 pi ((x_p - x0) / Lx mod 1)`` (same for y, origin ``(x0, y0)``; for a tilted
    cell ``2 pi (s_p mod 1)`` with ``s_p = H^-1 (r_p - origin)``, so that
    ``k . x_p = q . (r_p - origin)`` for ``q = 2 pi H^-T k``),
    ``isign = -1`` and ``modeord = 0`` (CMCL order: ``k = -M//2 ... (M - 1)//2``,
    exactly the grid above, first axis ``k1`` along x), then multiplies by
    ``exp(-i q . origin)`` so that ``F`` refers to absolute positions as written above.
    The ``n_trans`` weight sets are transformed in one call, and a
    :class:`FourierTransform` keeps its ``finufft.Plan`` for reuse: finufft sets the
    points per call, so one plan serves samples of any ``N``.
Accuracy
    finufft's ``eps`` bounds the error relative to ``sum_p |w_p|`` mode by mode
    (in practice ``||F - F_exact||_2 / ||F_exact||_2 <~ eps``); :func:`direct_sum` is
    the slow exact reference used by the tests.
"""

from __future__ import annotations

import ctypes
from collections.abc import Mapping
from typing import Any

import finufft
import numpy as np

from ..box import Box
from ..validation import check_integer, is_integer, refusal, require, to_float

#: Smallest ``M``: the modes ``-1`` and ``0`` of each axis.
MIN_MODES = 2
#: Largest ``M``: the estimator's running statistics alone take ``96 M^2`` bytes (26 GB here).
MAX_MODES = 16384
#: Largest ``M`` of a 3D grid: its finufft fine grid alone takes ``128 M^3`` bytes (137 GB).
MAX_MODES_3D = 1024
#: The dimensions of the boxes the adapter transforms.
DIMENSIONS: tuple[int, ...] = (2, 3)

__all__ = [
    "DIMENSIONS",
    "MAX_MODES",
    "MAX_MODES_3D",
    "MIN_MODES",
    "FourierTransform",
    "check_grid",
    "check_n_modes",
    "direct_sum",
    "mode_numbers",
    "wavevectors",
]


def check_n_modes(
    n_modes: Any, *, limits: tuple[int, int] = (MIN_MODES, MAX_MODES), numpy: bool = True, template: str | None = None
) -> int:
    """``n_modes`` (``M``, modes per axis) as an ``int``: the one definition of a valid ``M``.

    By default the limits are the adapter's, ``[MIN_MODES, MAX_MODES]``, with one message
    per failure (``TypeError`` for a non-integer). A caller with a narrower policy (a run
    configuration: ``[4, 4096]``) passes ``limits`` inside those and its message
    ``template`` (e.g. :data:`stresscorr.validation.SETTING`): then any failure is one
    ``ValueError`` ``"must be an integer in [lo, hi] (got M)"``. ``numpy=False`` refuses
    numpy integers (configuration values are Python ints).
    """
    lo, hi = limits
    if not (MIN_MODES <= lo <= hi <= MAX_MODES):
        raise ValueError(f"n_modes limits must lie within [{MIN_MODES}, {MAX_MODES}], got {limits!r}")
    if template is not None:
        return check_integer("n_modes", n_modes, minimum=lo, maximum=hi, numpy=numpy, template=template)
    if not is_integer(n_modes, numpy=numpy):
        raise refusal("n_modes", "be an integer", repr(n_modes), exc=TypeError)
    require(n_modes >= lo, "n_modes", n_modes, must=f"be >= {lo}")
    if n_modes > hi:
        raise ValueError(
            f"n_modes must be <= {hi}, got {n_modes!r} "
            f"(an (M, M) grid of statistics would take {96 * int(n_modes) ** 2 / 2**30:.0f} GiB)"
        )
    return int(n_modes)


def check_grid(n_modes: int, dim: int) -> None:
    """Refuse a grid of ``n_modes`` per axis too large for a ``dim``-dimensional box (3D: ``M <= MAX_MODES_3D``)."""
    if dim == 3 and n_modes > MAX_MODES_3D:
        raise ValueError(
            f"n_modes must be <= {MAX_MODES_3D} for a 3D box, got {n_modes} "
            f"(finufft's fine grid alone would take {128 * n_modes**3 / 2**30:.0f} GiB)"
        )


#: The previous private name of :func:`check_n_modes`.
_check_n_modes = check_n_modes


def _check_finufft_opts(opts: Any) -> dict:
    """The extra ``finufft.Plan`` options, checked by name and type before any transform."""
    if opts is None:
        return {}
    if not isinstance(opts, Mapping):
        raise TypeError(f"finufft_opts must be a dict of finufft options, got {type(opts).__name__}")
    opts = dict(opts)
    fixed = {"isign", "modeord"} & opts.keys()
    if fixed:
        raise ValueError(f"finufft_opts may not set {sorted(fixed)}: the adapter fixes isign=-1, modeord=0")
    try:  # the option struct of the installed finufft, to name the valid options
        from finufft._finufft import FinufftOpts
    except ImportError:  # pragma: no cover - another finufft layout: finufft checks at first use
        return opts
    fields = {name: ctype for name, ctype in FinufftOpts._fields_ if name != "modeord" and not name.startswith("fftw_")}
    valid = sorted(fields)
    probe = FinufftOpts()
    for key, value in opts.items():
        if key not in valid:
            raise ValueError(f"unknown finufft option {key!r} in finufft_opts; valid options: {', '.join(valid)}")
        try:
            if isinstance(value, bool) and key != "fftw":
                raise TypeError
            setattr(probe, key, value)
        except TypeError:
            kind = "a number" if fields[key] in (ctypes.c_double, ctypes.c_float) else "an integer"
            raise TypeError(f"finufft option {key!r} must be {kind}, got {value!r}") from None
    return opts


def _as_box(box: Any, origin: Any = None) -> Box:
    """``box`` as a :class:`Box` the adapter can transform: a Box, or lengths with ``origin``.

    Lengths are checked as before (``box must be two finite lengths > 0``, or three); a
    Box given with an ``origin`` that differs from its own is refused.
    """
    if isinstance(box, Box):
        if origin is not None and tuple(float(v) for v in origin) != box.origin:
            raise ValueError(f"origin {origin!r} differs from the origin of the Box given, {box.origin}; give one of them")
        cell = box
    else:
        arr = np.asarray(box, dtype=float)
        if arr.shape not in ((2,), (3,)) or not np.all(np.isfinite(arr)) or np.any(arr <= 0):
            count = "three" if arr.shape == (3,) else "two"
            raise ValueError(f"box must be {count} finite lengths > 0, got {box!r}")
        if origin is None:
            origin = (0.0,) * arr.shape[0]
        cell = Box(tuple(float(v) for v in arr), origin=tuple(float(v) for v in origin))
    if cell.dim not in DIMENSIONS:
        raise ValueError(f"the Fourier adapter transforms {' or '.join(f'{d}D' for d in DIMENSIONS)} boxes, got a {cell.dim}D box")
    return cell


def mode_numbers(n_modes: int) -> np.ndarray:
    """Integer mode numbers ``-M//2 ... (M-1)//2`` of one grid axis, in array order."""
    m = check_n_modes(n_modes)
    return np.arange(-(m // 2), (m + 1) // 2)


def wavevectors(box: Box | tuple[float, ...], n_modes: int) -> tuple[np.ndarray, ...]:
    """The ``(M, M)`` wavevector grids ``qx, qy = 2 pi (n / Lx, m / Ly)`` (``indexing='ij'``).

    One ``(M,) * d`` grid per axis of the box (a :class:`Box` or its lengths), as a tuple:
    ``(qx, qy, qz)``, each ``(M, M, M)``, for a 3D box. For a tilted :class:`Box` the
    Cartesian components of ``q = 2 pi H^-T n`` on the same mode grid (module docstring):
    full arrays, not separable.
    """
    cell = _as_box(box)
    n = mode_numbers(n_modes)
    if cell.tilted:
        modes = np.meshgrid(*(n.astype(float),) * cell.dim, indexing="ij")
        b = cell.reciprocal
        out = []
        for row in b:
            q = row[0] * modes[0]
            for coefficient, mode in zip(row[1:], modes[1:]):
                if coefficient != 0.0:
                    q = q + coefficient * mode
            out.append(q)
        return tuple(out)
    lengths = cell.lengths
    return tuple(np.meshgrid(*(2.0 * np.pi * n / length for length in lengths), indexing="ij"))


def _as_weights(weights: Any, n_points: int) -> np.ndarray:
    w = np.asarray(weights)
    if w.ndim == 1:
        w = w[:, None]
    if w.ndim != 2 or w.shape[0] != n_points:
        raise ValueError(f"weights must have shape (N,) or (N, K) with N = {n_points}, got {np.shape(weights)}")
    return w


def _as_positions(positions: Any, dim: int = DIMENSIONS[0]) -> np.ndarray:
    r = np.asarray(positions, dtype=float)
    if r.ndim != 2 or r.shape[1] != dim:
        raise ValueError(f"positions must have shape (N, {dim}), got {r.shape}")
    return r


def direct_sum(positions: np.ndarray, weights: np.ndarray, *q: np.ndarray, chunk: int = 64) -> np.ndarray:
    """Slow exact ``F_k(q) = sum_p w_pk exp(-i q . r_p)`` (numpy; the reference for tests).

    Parameters
    ----------
    positions : (N, d) array
    weights : (N,) or (N, K) array, real or complex
    qx, qy[, qz] : arrays of equal shape
        Arbitrary wavevectors, one component per axis of the positions.
    chunk : int
        Wavevectors evaluated per numpy call (bounds memory at ``chunk * N`` complex).

    Returns
    -------
    ndarray, complex, shape ``(K,) + qx.shape``
    """
    r = _as_positions(positions, len(q) if len(q) in DIMENSIONS else DIMENSIONS[0])
    w = _as_weights(weights, r.shape[0])
    if len(q) != r.shape[1]:
        raise TypeError(f"direct_sum needs {r.shape[1]} wavevector components ({', '.join(('qx', 'qy', 'qz')[: r.shape[1]])}), got {len(q)}")
    q = tuple(np.asarray(c, dtype=float) for c in q)
    if any(c.shape != q[0].shape for c in q):
        names = ("qx", "qy", "qz")[: len(q)]
        raise ValueError(f"{' and '.join(names)} must have equal shapes, got {' and '.join(str(c.shape) for c in q)}")
    shape = q[0].shape
    q = np.stack([c.ravel() for c in q], axis=1)
    out = np.empty((w.shape[1], q.shape[0]), dtype=complex)
    for start in range(0, q.shape[0], chunk):
        phase = np.exp(-1j * (q[start : start + chunk] @ r.T))  # (chunk, N)
        out[:, start : start + chunk] = (phase @ w).T
    return out.reshape((w.shape[1],) + shape)


class FourierTransform:
    """Reusable type-1 NUFFT of ``n_trans`` weight sets onto the ``(M,) * d`` box grid (2D and 3D boxes).

    Parameters
    ----------
    n_modes : int
        ``M``, modes per axis (>= 2).
    n_trans : int, keyword-only
        Weight sets transformed together (3 for the 2D stress components, 6 in 3D).
    eps : float, keyword-only
        finufft tolerance, in ``[1e-15, 1e-1]``.
    finufft_opts : dict, keyword-only
        Extra options for ``finufft.Plan`` (e.g. ``{"nthreads": 1}``); ``isign`` and
        ``modeord`` are fixed by the conventions above and may not be given.

    Notes
    -----
    See the module docstring for the sign, the grid and the mapping to finufft.
    """

    def __init__(
        self, n_modes: int, *, n_trans: int = 3, eps: float = 1e-9, finufft_opts: dict | None = None
    ) -> None:
        self.n_modes = check_n_modes(n_modes)
        self.n_trans = check_integer("n_trans", n_trans, minimum=1)
        eps = to_float("eps", eps, must="be a number in [1e-15, 1e-1]", accept="real")
        require(1e-15 <= eps <= 1e-1, "eps", eps, must="lie in [1e-15, 1e-1]")
        self.eps = eps
        self._opts = _check_finufft_opts(finufft_opts)
        self._plan: finufft.Plan | None = None
        self._plan_dim: int | None = None

    def __getstate__(self) -> dict:
        # A finufft plan holds C pointers: drop it; it is rebuilt on first use.
        state = self.__dict__.copy()
        state["_plan"] = None
        return state

    def _get_plan(self, dim: int) -> finufft.Plan:
        check_grid(self.n_modes, dim)
        if self._plan is None or getattr(self, "_plan_dim", None) != dim:
            self._plan_dim = dim
            self._plan = finufft.Plan(
                1,
                (self.n_modes,) * dim,
                n_trans=self.n_trans,
                eps=self.eps,
                isign=-1,
                modeord=0,
                **self._opts,
            )
        return self._plan

    @staticmethod
    def _scaled(coord: np.ndarray, start: float, length: float) -> np.ndarray:
        """``2 pi ((x - x0) / L mod 1)``, in place on one new array."""
        out = coord - start
        out /= length
        np.mod(out, 1.0, out=out)
        out *= 2.0 * np.pi
        return out

    def __call__(
        self,
        positions: np.ndarray,
        weights: np.ndarray,
        box: Box | tuple[float, float],
        origin: tuple[float, float] | None = None,
    ) -> np.ndarray:
        """``F_k(q)`` on the grid, complex array of shape ``(n_trans, M, M)`` (``(n_trans, M, M, M)`` in 3D).

        Parameters
        ----------
        positions : (N, d) array
            Any positions; they are wrapped into the box (exact for the grid modes).
        weights : (N, n_trans) array, real or complex
        box : Box, (Lx, Ly) or (Lx, Ly, Lz)
            A :class:`~stresscorr.box.Box` carries its origin; lengths take ``origin``.
        origin : (x0, y0[, z0]), optional
            Lower corner of the box (default the Box's, or the zero vector).
        """
        cell = _as_box(box, origin)
        r = _as_positions(positions, cell.dim)
        w = _as_weights(weights, r.shape[0])
        if w.shape[1] != self.n_trans:
            raise ValueError(f"weights must have {self.n_trans} columns (n_trans), got {w.shape[1]}")
        if cell.tilted:  # fractional coordinates of the cell: mode k is q = 2 pi H^-T k
            s = cell.fractional(r)
            coords = [self._scaled(s[:, k], 0.0, 1.0) for k in range(cell.dim)]
            del s
        else:
            coords = [self._scaled(r[:, k], start, length) for k, (start, length) in enumerate(zip(cell.origin, cell.lengths))]
        c = np.ascontiguousarray(w.T, dtype=complex)
        plan = self._get_plan(cell.dim)
        plan.setpts(*coords)
        f = plan.execute(c[0] if self.n_trans == 1 else c).reshape((self.n_trans,) + (self.n_modes,) * cell.dim)
        if any(start != 0.0 for start in cell.origin):
            q = wavevectors(cell, self.n_modes)
            phase = q[0] * cell.origin[0]
            for qk, start in zip(q[1:], cell.origin[1:]):
                phase = phase + qk * start
            f *= np.exp(-1j * phase)
        return f
