r"""Figures of a 3D measurement: slices of ``C_ab(q)``, maps on the sphere, planar cuts.

Like :mod:`stresscorr.plotting`, every function builds a :class:`matplotlib.figure.Figure`
without pyplot (no global state, no display; :func:`save_figure` writes PNG and PDF through
the Agg canvas) from plain arrays, and returns it. Components are the 21 correlation names
of :func:`stresscorr.theory.notation.notation` ``(3)`` (``xxxx``, ``xxyz``, ...: the two
Voigt components ``xx, yy, zz, yz, xz, xy`` of the ``(6, 6)`` matrix, row then column).

Colour conventions (as in :mod:`stresscorr.plotting`): a diagonal component (a variance:
``xxxx``, ``yzyz``, ...) uses the sequential map ``magma`` from 0, any other component the
diverging ``RdBu_r`` centred on 0. Each component has one colour scale (one colour bar under
its column) shared by the measured and the theory panels; its limit is set by the theory when
there is one (noise does not set it), otherwise by the measurement. A component that vanishes
(by symmetry, on the plotted set) takes the largest limit of the figure, so that it shows as
blank instead of magnified round-off. NaN (no mode, an empty bin, ``q = 0``) is left blank.

:func:`plot_q_slices`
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
:func:`plot_sphere_maps`
    A spherical profile ``C(theta, phi)`` (the modes of a shell binned by polar angle
    ``theta`` from ``+q_z`` and azimuth ``phi`` from ``+q_x`` towards ``+q_y``) in an
    equal-area Mollweide (or Hammer) projection: latitude ``pi/2 - theta`` (north pole =
    ``+q_z``), longitude ``phi - pi`` (so ``phi = 0``, ``+q_x``, is the left and right edge,
    ``phi = pi``, ``-q_x``, the centre line). The bins are drawn as quadrilaterals on their
    edges (no interpolation); the tick labels give ``theta`` and ``phi``. One column per
    component; the measurement on top, the theory below.
:func:`plot_profiles_3d`
    Planar cuts ``C(psi)``: one panel per component, one colour per cut plane, the
    measurement as points with error bars and the theory as lines of the same colour;
    ``psi`` is the angle in the plane from ``u`` towards ``v`` (above).
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure

from .plotting import FULL_WIDTH, _figure, _styled, save_figure
from .theory.notation import notation

__all__ = [
    "DEFAULT_COMPONENTS",
    "plot_profiles_3d",
    "plot_q_slices",
    "plot_sphere_maps",
    "save_figure",
]

_NT = notation(3)
_NAMES: tuple[str, ...] = _NT.correlation_names
_PAIRS: dict[str, tuple[int, int]] = dict(_NT.correlations)
_LABEL: dict[str, str] = _NT.correlation_labels

#: The components drawn by default: four variances (normal and shear, in and out of the
#: xy plane) and two signed couplings (a normal-normal and a normal-shear one).
DEFAULT_COMPONENTS: tuple[str, ...] = ("xxxx", "zzzz", "xyxy", "yzyz", "xxyy", "xxyz")

_PI_TICKS = (np.linspace(0, 2 * np.pi, 5), ["0", r"$\pi/2$", r"$\pi$", r"$3\pi/2$", r"$2\pi$"])


# --------------------------------------------------------------------------- components
def _components(components: Sequence[str] | str) -> tuple[str, ...]:
    names = (components,) if isinstance(components, str) else tuple(components)
    if not names:
        raise ValueError("components must name at least one correlation component")
    unknown = [n for n in names if n not in _PAIRS]
    if unknown:
        raise ValueError(f"unknown component(s) {', '.join(map(repr, unknown))}; choose from {', '.join(_NAMES)}")
    return names


def _is_diagonal(name: str) -> bool:
    a, b = _PAIRS[name]
    return a == b


def _component(data, name: str, shape: tuple[int, ...]) -> np.ndarray:
    """One component of ``(..., 6, 6)``, ``(..., 21)`` (storage order of ``notation(3)``) or a mapping."""
    if isinstance(data, Mapping):
        out = np.asarray(data[name], dtype=float)
    else:
        arr = np.asarray(data)
        if arr.shape == shape + (6, 6):
            a, b = _PAIRS[name]
            out = arr[..., a, b]
        elif arr.shape == shape + (len(_NAMES),):
            out = arr[..., _NAMES.index(name)]
        else:
            raise ValueError(
                f"a correlation map must have shape {shape + (6, 6)} or {shape + (len(_NAMES),)} "
                f"(or be a mapping name -> {shape}), got {arr.shape}")
        out = np.real(out).astype(float)
    if out.shape != shape:
        raise ValueError(f"component {name!r} must have shape {shape}, got {out.shape}")
    return out


def _limits(names: Sequence[str], sources: Mapping[str, Sequence[np.ndarray]]) -> dict[str, float]:
    """Per component the largest ``|C|`` of its reference arrays (theory first, else measured).

    A vanishing component (below 1e-6 of the largest) gets the largest limit."""
    lim = {}
    for name in names:
        value = 0.0
        for arr in sources[name]:
            finite = np.abs(arr[np.isfinite(arr)])
            if finite.size:
                value = max(value, float(finite.max()))
        lim[name] = value
    top = max(lim.values(), default=0.0)
    if not np.isfinite(top) or top <= 0:
        top = 1.0
    return {n: (v if v > 1e-6 * top else top) for n, v in lim.items()}


def _signed(names: Sequence[str], sources: Mapping[str, Sequence[np.ndarray]], limits: Mapping[str, float]) -> dict[str, bool]:
    """A component is drawn on the diverging map unless it is a variance (diagonal) and its
    reference arrays hold no negative value (below -1e-9 of its limit): a derived quantity
    passed under a diagonal name (a deviation, a difference) still shows its sign."""
    out = {}
    for name in names:
        negative = any(np.any(arr[np.isfinite(arr)] < -1e-9 * limits[name]) for arr in sources[name])
        out[name] = not _is_diagonal(name) or negative
    return out


def _colour_kwargs(signed: bool, limit: float) -> dict:
    if signed:
        return {"cmap": "RdBu_r", "vmin": -limit, "vmax": limit}
    return {"cmap": "magma", "vmin": 0.0, "vmax": limit}


def _colorbar(fig, mappable, axes, *, location="bottom"):
    from matplotlib.ticker import MaxNLocator

    cb = fig.colorbar(mappable, ax=axes, location=location, shrink=0.85, aspect=14, pad=0.02)
    cb.locator = MaxNLocator(3)
    cb.formatter.set_powerlimits((-2, 3))
    cb.update_ticks()
    cb.ax.tick_params(labelsize=6)
    cb.ax.xaxis.get_offset_text().set_fontsize(6)
    return cb


def _row_labels(labels: Sequence[str], n: int) -> list[str]:
    labels = [labels] if isinstance(labels, str) else list(labels)
    if len(labels) < n:
        raise ValueError(f"labels must name the {n} row(s) (measured, theory), got {labels!r}")
    return labels[:n]


# --------------------------------------------------------------------------- planes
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
        from .correlation.profiles import plane_axes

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


# --------------------------------------------------------------------------- sphere
def _edges(centres: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Bin edges of (sorted) centres: the midpoints, the ends extrapolated and clipped to ``[lo, hi]``."""
    c = np.asarray(centres, float)
    if c.ndim != 1 or c.size < 1 or not np.all(np.isfinite(c)):
        raise ValueError(f"bin centres must be a finite 1D array, got shape {np.shape(centres)}")
    if c.size == 1:
        return np.array([lo, hi])
    if np.any(np.diff(c) <= 0):
        raise ValueError("bin centres must increase")
    mid = 0.5 * (c[1:] + c[:-1])
    return np.clip(np.concatenate([[c[0] - (mid[0] - c[0])], mid, [c[-1] + (c[-1] - mid[-1])]]), lo, hi)


@_styled
def plot_sphere_maps(
    theta: np.ndarray,
    phi: np.ndarray,
    values: Mapping[str, np.ndarray],
    theory: Mapping[str, np.ndarray] | None = None,
    *,
    components: Sequence[str] = DEFAULT_COMPONENTS,
    projection: str = "mollweide",
    labels: Sequence[str] = ("measured", "theory"),
    title: str | None = None,
    theta_edges: np.ndarray | None = None,
) -> Figure:
    """Maps of ``C(theta, phi)`` on the sphere, equal-area projection (module docstring).

    Parameters
    ----------
    theta : (n_polar,) array
        Polar bin centres in ``[0, pi]`` (from ``+q_z``): ``SphericalProfile.theta``.
    phi : (n_azimuth,) array
        Azimuthal bin centres in ``[0, 2 pi)`` (from ``+q_x`` towards ``+q_y``).
    values, theory : mapping name -> (n_polar, n_azimuth) array
        ``SphericalProfile.values`` and the theory on the same bins (optional, the lower row).
        NaN (an empty bin) is blank.
    components : sequence of str
        One column each.
    projection : {"mollweide", "hammer"}
    labels : (str, str)
        Names of the two rows.
    theta_edges : (n_polar + 1,) array, optional
        The polar bin edges (default: midpoints of the centres), e.g. of equal-solid-angle bins.
    """
    if projection not in ("mollweide", "hammer"):
        raise ValueError(f"projection must be 'mollweide' or 'hammer', got {projection!r}")
    theta = np.asarray(theta, float)
    phi = np.asarray(phi, float)
    shape = (theta.size, phi.size)
    names = _components(components)
    lat_edges = np.pi / 2 - (_edges(theta, 0.0, np.pi) if theta_edges is None else np.asarray(theta_edges, float))  # decreasing with theta: north pole = +q_z
    lon_edges = _edges(phi, 0.0, 2 * np.pi) - np.pi
    LON, LAT = np.meshgrid(lon_edges, lat_edges)  # (n_polar + 1, n_azimuth + 1): rows theta, columns phi
    rows = {"measured": values} if theory is None else {"measured": values, "theory": theory}
    data = {kind: {n: _component(src, n, shape) for n in names} for kind, src in rows.items()}
    ref_arrays = {n: [data["theory" if theory is not None else "measured"][n]] for n in names}
    limits = _limits(names, ref_arrays)
    signed = _signed(names, ref_arrays, limits)
    row_label = dict(zip(rows, _row_labels(labels, len(rows))))

    n_cols = len(names)
    width = min(FULL_WIDTH, 1.75 * n_cols + 0.6) if n_cols <= 4 else min(1.55 * n_cols + 0.4, 12.0)
    panel = (width - 0.4) / n_cols
    fig = _figure(width, len(rows) * panel * 0.62 + 0.75 + (0.2 if title else 0.0))
    axes = np.empty((len(rows), n_cols), dtype=object)
    for r in range(len(rows)):
        for j in range(n_cols):
            axes[r, j] = fig.add_subplot(len(rows), n_cols, r * n_cols + j + 1, projection=projection)
    mappables = {}
    lon_ticks = np.radians([-90, 0, 90])
    lat_ticks = np.radians([-60, -30, 0, 30, 60])
    for r, kind in enumerate(rows):
        for j, name in enumerate(names):
            ax = axes[r, j]
            mappables[name] = ax.pcolormesh(LON, LAT, np.ma.masked_invalid(data[kind][name]), shading="flat",
                                            rasterized=True, **_colour_kwargs(signed[name], limits[name]))
            ax.set_xticks(lon_ticks)
            ax.set_yticks(lat_ticks)
            ax.grid(True, color="0.6", lw=0.3, alpha=0.7)
            ax.set_xticklabels([r"$\frac{\pi}{2}$", r"$\pi$", r"$\frac{3\pi}{2}$"], fontsize=6, color="0.3")
            if j == 0:
                ax.set_yticklabels(["150°", "120°", "90°", "60°", "30°"], fontsize=5)
                ax.set_ylabel(row_label[kind] + "\n" + r"$\theta$", fontsize=7,
                              fontweight="bold" if kind == "measured" else "normal")
            else:
                ax.set_yticklabels([])
            if r == 0:
                ax.set_title(_LABEL[name], pad=4)
    for j, name in enumerate(names):
        _colorbar(fig, mappables[name], list(axes[:, j]))
    fig.suptitle(title if title else (
        rf"$C(\theta, \phi)$, {projection.capitalize()} projection: north pole $+q_z$, "
        r"$\phi = 0$ ($+q_x$) at the edges, $\phi = \pi$ at the centre"))
    return fig


# --------------------------------------------------------------------------- planar cuts
@_styled
def plot_profiles_3d(
    psi: np.ndarray,
    cuts: Mapping[str, Mapping[str, np.ndarray]],
    theory_cuts: Mapping[str, Mapping[str, np.ndarray]] | None = None,
    *,
    stderr: Mapping[str, Mapping[str, np.ndarray]] | None = None,
    components: Sequence[str] = DEFAULT_COMPONENTS,
    theory_psi: np.ndarray | None = None,
    ylabel: str = r"$C(\psi)$",
    title: str | None = None,
) -> Figure:
    """Profiles ``C(psi)`` along planar cuts: points with error bars, theory lines (module docstring).

    Parameters
    ----------
    psi : (n_theta,) array
        Angle in the plane (from ``u`` towards ``v``, :func:`~stresscorr.correlation.profiles.plane_axes`).
    cuts : mapping cut name -> (mapping component -> (n_theta,) array)
        E.g. ``{"(001)": profile.values, "(110)": ...}``; one colour per cut.
    theory_cuts : same structure, optional
        Drawn as lines, on ``theory_psi`` when given (a finer grid), else on ``psi``.
    stderr : same structure as ``cuts``, optional
        Error bars.
    components : sequence of str
        One panel each (three per row).
    """
    psi = np.asarray(psi, float)
    names = _components(components)
    if not cuts:
        raise ValueError("cuts must hold at least one cut")
    t_psi = psi if theory_psi is None else np.asarray(theory_psi, float)
    n_cols = min(3, len(names))
    n_rows = -(-len(names) // n_cols)
    fig = _figure(FULL_WIDTH, 1.9 * n_rows + 0.6 + (0.2 if title else 0.0))
    axes = np.atleast_2d(fig.subplots(n_rows, n_cols, sharex=True, squeeze=False))
    for ax, name in zip(axes.flat, names):
        for k, (cut, comps) in enumerate(cuts.items()):
            colour = f"C{k % 10}"
            y = _component(comps, name, psi.shape)
            err = None if stderr is None or cut not in stderr else _component(stderr[cut], name, psi.shape)
            ax.errorbar(psi, y, yerr=err, fmt="o", ms=2.5, color=colour, elinewidth=0.8, capsize=1.5, zorder=3)
            if theory_cuts is not None and cut in theory_cuts:
                ax.plot(t_psi, _component(theory_cuts[cut], name, t_psi.shape), color=colour, lw=1.1, alpha=0.85,
                        zorder=2)
        ax.axhline(0.0, color="0.7", lw=0.5, zorder=0)
        ax.set_title(_LABEL[name])
        ax.set_xlim(0, 2 * np.pi)
        ax.set_xticks(*_PI_TICKS)
        ax.yaxis.get_major_formatter().set_powerlimits((-2, 3))
    for ax in axes.flat[len(names):]:
        ax.set_visible(False)
    for j in range(n_cols):
        col = [axes[i, j] for i in range(n_rows) if i * n_cols + j < len(names)]
        col[-1].set_xlabel(r"$\psi$ (angle in the cut plane)")
        col[-1].xaxis.set_tick_params(labelbottom=True)
    for ax in axes[:, 0]:
        ax.set_ylabel(ylabel)
    from matplotlib.lines import Line2D

    has_theory = theory_cuts is not None
    handles = [Line2D([], [], color=f"C{k % 10}", marker="o", ms=3, lw=1.1 if has_theory and cut in theory_cuts else 0)
               for k, cut in enumerate(cuts)]
    legend_labels = [f"cut {cut}" for cut in cuts]
    caption = "points: measured" + (r" ($\pm$ s.e.)" if stderr is not None else "") + ("; lines: theory" if has_theory else "")
    handles.append(Line2D([], [], lw=0))
    legend_labels.append(caption)
    fig.legend(handles, legend_labels, loc="outside lower center", ncols=len(handles), frameon=False)
    if title:
        fig.suptitle(title)
    return fig
