r"""Slices through the q space of a 3D measurement (:func:`plot_q_slices`).

Images of ``C_ab(q)`` on planes through ``q = 0``, where the pinch points of a
force-balanced stress field are: ``C`` depends on the direction of ``q`` only, so every
panel is a pattern of rays from the centre. One row per plane for the measurement, the
theory in the row below it. A plane is given by its normal ``n``: ``"qz=0"`` (also
``"qx=0"``, ``"qy=0"``), a Miller-like string ``"(110)"``, ``"(1-10)"``, ``"(111)"``, or a
3-vector. Its modes are those of the grid with ``|q.n| <=`` half the smallest grid step
and its axes are those of :func:`stresscorr.correlation.profiles.plane_axes` (the
convention of :class:`~stresscorr.correlation.profiles.PlanarBinning`): horizontal
``q.u``, vertical ``q.v``, so the angle from the horizontal axis towards the vertical one
is the angle ``psi`` of the planar cuts. For ``"qz=0"``: ``u = x``, ``v = y`` (the 2D
picture, :math:`q_x a` across, :math:`q_y a` up). For ``"(110)"`` (the plane
*perpendicular* to ``[110]``, modes with ``q_x = -q_y``): ``u = [001]``,
``v = [1\bar10]/\sqrt2``, i.e. :math:`q_z a` across and :math:`(q_x - q_y) a / \sqrt 2`
up (a grid step of ``sqrt 2`` times that of ``q_z``); the plane of modes with
``q_x = q_y`` is ``"(1-10)"``. Axes are in units of ``q a`` (``a`` the mean spacing);
the window is ``|q.u| a, |q.v| a <= qa_max`` (default: the largest ``|q_x| a`` of the
grid, so every panel is square). The modes of a coordinate plane or a ``(110)`` plane of an
orthogonal grid form a rectangular lattice and are drawn as an image, one pixel per mode;
those of any other plane (``(111)``, a sheared cell) as rectangles of the area per mode,
one per mode (bricks one row of modes high where the modes lie in rows).

Components and colour scales: :mod:`.components`.
"""

from __future__ import annotations

import re
from collections.abc import Sequence

import numpy as np
from matplotlib.figure import Figure

from .components import (DEFAULT_COMPONENTS, _LABEL, _colorbar, _colour_kwargs, _component, _components, _limits,
                         _row_labels, _signed)
from .style import FULL_WIDTH, _figure, _styled

__all__ = ["plot_q_slices"]


_COORD_PLANE = re.compile(r"^\s*q\s*([xyz])\s*=\s*0\s*$", re.IGNORECASE)
_MILLER = re.compile(r"^\s*[\(\[]?\s*(-?\d)\s*,?\s*(-?\d)\s*,?\s*(-?\d)\s*[\)\]]?\s*$")


def _plane(spec) -> tuple[np.ndarray, str]:
    """``(normal, label)`` of a plane given as ``"qz=0"``, ``"(110)"``, ``"(1-10)"`` or a 3-vector."""
    if isinstance(spec, str):
        m = _COORD_PLANE.match(spec)
        if m:
            axis = "xyz".index(m.group(1).lower())
            return np.eye(3)[axis], rf"$q_{m.group(1).lower()} = 0$"
        m = _MILLER.match(spec)
        if m:
            hkl = np.array([int(g) for g in m.groups()], float)
            if not np.any(hkl):
                raise ValueError(f"plane {spec!r} has a zero normal")
            digits = "".join(rf"\bar{{{abs(int(h))}}}" if h < 0 else str(int(h)) for h in hkl)
            return hkl, rf"$({digits})$ plane"
        raise ValueError(f"plane {spec!r}: use 'qz=0' (or qx, qy), a Miller normal like '(110)' or '(1-10)', or a 3-vector")
    n = np.asarray(spec, dtype=float)
    if n.shape != (3,) or not np.all(np.isfinite(n)) or not np.any(n):
        raise ValueError(f"a plane normal must be a finite non-zero 3-vector, got {spec!r}")
    return n, "plane " + r"$\perp$ (" + ", ".join(f"{v:g}" for v in n) + ")"


def _axis_label(vec: np.ndarray) -> str:
    """``$q_x a$``, ``$(q_x - q_y)\\,a/\\sqrt{2}$``, ... for the in-plane direction ``vec``."""
    vec = np.asarray(vec, float)
    nz = np.abs(vec) > 1e-9
    w = vec / np.min(np.abs(vec[nz]))
    if np.allclose(w, np.round(w), atol=1e-6):
        w = np.round(w).astype(int)
        terms = []
        for k, c in enumerate(w):
            if c == 0:
                continue
            sign = "-" if c < 0 else "+"
            mag = "" if abs(c) == 1 else str(abs(c))
            terms.append((sign, f"{mag}q_{'xyz'[k]}"))
        body = (terms[0][0] if terms[0][0] == "-" else "") + terms[0][1]
        body += "".join(f" {s} {t}" for s, t in terms[1:])
        norm2 = int(np.sum(w * w))
        if norm2 == 1:
            return rf"${body}\,a$"
        root = str(round(np.sqrt(norm2))) if round(np.sqrt(norm2)) ** 2 == norm2 else rf"\sqrt{{{norm2}}}"
        return rf"$({body})\,a/{root}$" if len(terms) > 1 else rf"${body}\,a/{root}$"
    return r"$q\cdot(" + ", ".join(f"{v:.2f}" for v in vec) + r")\,a$"


def _grid_step(q: tuple[np.ndarray, ...]) -> float:
    """The smallest step of the q grid (``2 pi / max L`` for an orthogonal box)."""
    steps = []
    for axis in range(q[0].ndim):
        if q[0].shape[axis] < 2:
            continue
        d = np.stack([np.take(c, 1, axis=axis).ravel() - np.take(c, 0, axis=axis).ravel() for c in q])
        steps.append(float(np.sqrt(np.sum(d[:, 0] ** 2))))
    return min(steps) if steps else 1.0


def _levels(values: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Distinct values (clustered within ``tol``) and the level index of every entry."""
    order = np.argsort(values)
    sorted_v = values[order]
    new = np.concatenate([[True], np.diff(sorted_v) > tol])
    group = np.cumsum(new) - 1
    levels = np.array([sorted_v[group == g].mean() for g in range(group[-1] + 1)])
    index = np.empty(values.size, int)
    index[order] = group
    return levels, index


class _PlaneSlice:
    """The grid modes of a plane through ``q = 0``: their in-plane coordinates (in ``q a``)."""

    def __init__(self, q: tuple[np.ndarray, ...], spacing: float, spec):
        self.normal, self.title = _plane(spec)
        from ..correlation.profiles import plane_axes

        n, self.u, self.v = plane_axes(self.normal)
        vec = np.stack([c.reshape(-1) for c in q], axis=1)
        step = _grid_step(q)
        self.index = np.flatnonzero(np.abs(vec @ n) <= 0.5 * step * (1 + 1e-9))
        self.x = (vec[self.index] @ self.u) * spacing
        self.y = (vec[self.index] @ self.v) * spacing
        self.origin = (vec[self.index] ** 2).sum(axis=1) == 0.0
        self.xlabel = _axis_label(self.u)
        self.ylabel = _axis_label(self.v)
        tol = 1e-6 * step * spacing
        self.xs, self.ix = _levels(self.x, tol)
        self.ys, self.iy = _levels(self.y, tol)
        self.regular = all(
            lv.size > 1 and np.allclose(np.diff(lv), np.diff(lv)[0], rtol=1e-6, atol=tol) for lv in (self.xs, self.ys)
        ) and np.unique(self.ix * self.ys.size + self.iy).size == self.index.size and self._rows_without_gaps()

    def _rows_without_gaps(self) -> bool:
        """Every row of the image is one run of pixels (not a centred lattice's every other one)."""
        for row in range(self.ys.size):
            cols = np.sort(self.ix[self.iy == row])
            if cols.size and np.any(np.diff(cols) != 1):
                return False
        return True

    def values(self, component: np.ndarray) -> np.ndarray:
        out = component.reshape(-1)[self.index].astype(float)
        out[self.origin] = np.nan
        return out

    def image(self, values: np.ndarray) -> np.ndarray:
        """Rows follow the vertical coordinate, columns the horizontal one (imshow, origin lower)."""
        img = np.full((self.ys.size, self.xs.size), np.nan)
        img[self.iy, self.ix] = values
        return img

    def extent(self) -> tuple[float, float, float, float]:
        dx = self.xs[1] - self.xs[0]
        dy = self.ys[1] - self.ys[0]
        return (self.xs[0] - dx / 2, self.xs[-1] + dx / 2, self.ys[0] - dy / 2, self.ys[-1] + dy / 2)

    def draw(self, ax, values: np.ndarray, **kwargs):
        if self.regular:
            return ax.imshow(self.image(values), origin="lower", extent=self.extent(), interpolation="nearest",
                             aspect="equal", **kwargs)
        # Not a rectangular lattice (a (111) plane, a sheared cell): one rectangle per mode, in data
        # units, of the area per mode: as bricks (one row of modes high) when the modes lie in rows
        # of the vertical coordinate, which tile the plane; squares otherwise.
        from matplotlib.collections import PolyCollection

        w, h = self._cell()
        corners = 0.5 * np.array([[-w, -h], [w, -h], [w, h], [-w, h]])
        verts = np.stack([self.x, self.y], axis=1)[:, None, :] + corners[None]
        cmap, vmin, vmax = kwargs.pop("cmap"), kwargs.pop("vmin"), kwargs.pop("vmax")
        coll = PolyCollection(verts, array=np.ma.masked_invalid(values), cmap=cmap, linewidths=0, **kwargs)
        coll.set_clim(vmin, vmax)
        ax.add_collection(coll)
        return coll

    def _cell(self) -> tuple[float, float]:
        """Width and height of the rectangle drawn for a mode (module docstring of :meth:`draw`)."""
        pts = np.stack([self.x, self.y], axis=1)
        if len(pts) < 3:
            return 1.0, 1.0
        centre = pts[np.argmin((pts**2).sum(axis=1))]
        d = pts - centre
        r = np.sqrt((d**2).sum(axis=1))
        order = np.argsort(r)[1:]  # without the centre itself
        d1 = d[order[0]]
        cross = np.abs(d1[0] * d[order, 1] - d1[1] * d[order, 0])
        independent = cross > 1e-6 * r[order] * r[order[0]]
        if not independent.any():  # all on one line
            side = float(r[order[0]])
            return side, side
        area = float(cross[independent][0])
        if self.ys.size > 1 and len(pts) >= 3 * self.ys.size:  # rows: bricks one row high
            height = float(np.min(np.diff(self.ys)))
            return area / height, height
        side = float(np.sqrt(area))
        return side, side


@_styled
def plot_q_slices(
    qx: np.ndarray,
    qy: np.ndarray,
    qz: np.ndarray,
    measured,
    theory=None,
    *,
    spacing: float,
    components: Sequence[str] = DEFAULT_COMPONENTS,
    planes: Sequence = ("qz=0", "(110)"),
    qa_max: float | None = None,
    labels: Sequence[str] = ("measured", "theory"),
    title: str | None = None,
) -> Figure:
    """Images of ``C_ab(q)`` on planes through ``q = 0``: the pinch points (module docstring).

    Parameters
    ----------
    qx, qy, qz : ndarray, shape (M, M, M)
        The wavevector grid (``StressCorrelation.qx`` ..., ``indexing='ij'``).
    measured, theory : ndarray
        ``(M, M, M, 6, 6)`` (Voigt order, plain components: ``StressCorrelation.mean``,
        :func:`stresscorr.theory.stress_correlations`), ``(M, M, M, 21)`` in the storage
        order of ``notation(3)``, or a mapping name -> ``(M, M, M)``. ``theory`` optional: a
        row below each measured row, on the same colour scale.
    spacing : float
        The mean particle spacing ``a``; the axes are ``q a``.
    components : sequence of str
        Correlation names of ``notation(3)``, one column each.
    planes : sequence
        ``"qz=0"``, ``"qx=0"``, ``"qy=0"``, a Miller normal ``"(110)"``, ``"(1-10)"``, or a
        normal 3-vector; ``"(110)"`` is the plane perpendicular to ``[110]`` (axes ``q_z a``
        across, ``(q_x - q_y) a / sqrt 2`` up).
    qa_max : float, optional
        Half-width of every panel's window in ``q a`` (default: the largest ``|q_x| a``).
    labels : (str, str)
        Names of the two rows (e.g. two systems instead of measurement and theory).

    The mode ``q = 0`` is not drawn (blank). The image of the ``qz=0`` plane of an orthogonal
    grid is ``C[:, :, M // 2]`` transposed (rows ``q_y``, columns ``q_x``).
    """
    q = tuple(np.asarray(c, dtype=float) for c in (qx, qy, qz))
    shape = q[0].shape
    if len(shape) != 3 or any(c.shape != shape for c in q):
        raise ValueError(f"qx, qy, qz must be (M, M, M) arrays of one shape, got {[c.shape for c in q]}")
    spacing = float(spacing)
    if not np.isfinite(spacing) or spacing <= 0:
        raise ValueError(f"spacing must be a positive number, got {spacing!r}")
    names = _components(components)
    slices = [_PlaneSlice(q, spacing, p) for p in (planes if not isinstance(planes, str) else (planes,))]
    if not slices:
        raise ValueError("planes must name at least one plane")
    if qa_max is None:
        qa_max = float(np.max(np.abs(q[0]))) * spacing
    sources = {"measured": measured} if theory is None else {"measured": measured, "theory": theory}
    data = {  # kind -> plane -> component -> values on the plane's modes
        kind: [{n: s.values(_component(arr, n, shape)) for n in names} for s in slices] for kind, arr in sources.items()
    }

    def _in_window(s, v):
        return np.where((np.abs(s.x) <= qa_max) & (np.abs(s.y) <= qa_max), v, np.nan)

    ref = data["theory"] if theory is not None else data["measured"]
    ref_arrays = {n: [_in_window(s, ref[k][n]) for k, s in enumerate(slices)] for n in names}
    limits = _limits(names, ref_arrays)
    signed = _signed(names, ref_arrays, limits)

    from matplotlib.ticker import MaxNLocator

    kinds = list(sources)
    row_label = dict(zip(kinds, _row_labels(labels, len(kinds))))
    n_rows, n_cols = len(slices) * len(kinds), len(names)
    fig = _figure(min(FULL_WIDTH, 1.1 * n_cols + 1.0), 1.12 * n_rows + 0.9 + (0.3 if title else 0.0))
    axes = np.atleast_2d(fig.subplots(n_rows, n_cols, squeeze=False))
    mappables = {}
    for k, s in enumerate(slices):
        for r, kind in enumerate(kinds):
            row = k * len(kinds) + r
            for j, name in enumerate(names):
                ax = axes[row, j]
                mappables[name] = s.draw(ax, data[kind][k][name], **_colour_kwargs(signed[name], limits[name]))
                ax.set_xlim(-qa_max, qa_max)
                ax.set_ylim(-qa_max, qa_max)
                ax.set_aspect("equal")
                ax.xaxis.set_major_locator(MaxNLocator(5, integer=True, symmetric=True))
                ax.yaxis.set_major_locator(MaxNLocator(5, integer=True, symmetric=True))
                ax.tick_params(labelsize=6, length=2, pad=1)
                if row == 0:
                    ax.set_title(_LABEL[name])
                if j:
                    ax.set_yticklabels([])
                else:
                    ax.set_ylabel(s.ylabel, fontsize=7, labelpad=1)
                    ax.annotate(f"{row_label[kind]}\n{s.title}", (0, 0.5), xytext=(-30, 0), xycoords="axes fraction",
                                textcoords="offset points", ha="right", va="center", rotation=90, fontsize=7,
                                fontweight="bold" if kind == "measured" else "normal")
                if r == len(kinds) - 1:
                    ax.set_xlabel(s.xlabel, fontsize=7, labelpad=1)
                else:
                    ax.set_xticklabels([])
    for j, name in enumerate(names):
        _colorbar(fig, mappables[name], axes[:, j])
    fig.suptitle(title if title else r"$C_{ab}(q)$ on planes through $q = 0$ (blank: $q = 0$, no mode)")
    return fig
