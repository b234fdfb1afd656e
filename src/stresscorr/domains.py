"""Bounded (non-periodic) domains of experiments, particle masks and crystalline order.

An experiment lives in a finite container: a rectangle, a disc, an annulus or a polygon.
Each :class:`Domain` answers ``contains(points)``, its ``area``, its ``bounds`` (the
bounding rectangle ``(xmin, ymin, xmax, ymax)``, which is the ``origin``/``box`` given to
:class:`~stresscorr.Sample` and so defines the Fourier grid), the distance of points to
its boundary and the direction to the nearest wall.

Conventions owned here
    * ``distance_to_boundary`` is positive inside the domain and negative outside.
    * ``boundary_normal(points)`` is the unit vector from a point towards the nearest
      wall (the direction of a wall contact, see :func:`stresscorr.stress.contacts_from_forces`).
    * :func:`fit_annulus` fits the two walls (one common centre) to the particles
      flagged as touching them: a flagged particle's centre lies one radius from its wall.
    * The bond-orientational order is ``psi_k(p) = (1/n_p) sum_q exp(i k theta_pq)``
      over the ``n_p`` neighbours ``q`` of ``p``, ``theta_pq`` the angle of
      ``x_q - x_p`` to the x axis; ``|psi_6| = 1`` in a perfect triangular lattice.

Dimension
    Everything here but :func:`subset` is plane geometry and 2D only: the domains
    (rectangle, disc, annulus, polygon), the circle and annulus fits, ``psi_k`` (an angle
    in the plane) and the Voronoi areas (a square grid). A 3D experiment would need its
    own containers; :attr:`Domain.cell` is the :class:`~stresscorr.box.Box` a domain
    gives a sample either way.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import least_squares
from scipy.spatial import Delaunay, cKDTree

from .box import Box
from .sample import Sample
from .validation import check_integer, check_type, require, to_float

__all__ = [
    "Annulus",
    "AnnulusFit",
    "Disc",
    "Domain",
    "Polygon",
    "Rectangle",
    "bond_orientational_order",
    "boundary_taper",
    "crystalline_mask",
    "domain_from_description",
    "fit_annulus",
    "fit_circle",
    "interior_mask",
    "select_crystalline",
    "select_interior",
    "subset",
    "voronoi_areas",
]


def _points(points: ArrayLike) -> np.ndarray:
    p = np.asarray(points, dtype=float)
    if p.ndim == 1 and p.shape == (2,):
        p = p[None, :]
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"points must have shape (N, 2), got {p.shape}")
    return p


def _number(name: str, value: Any) -> float:
    return to_float(name, value, must="be a number", accept="real")


def _positive(name: str, value: Any) -> float:
    v = _number(name, value)
    require(v > 0 and np.isfinite(v), name, value, must="be finite and > 0")
    return v


def _check_domain(domain: Any) -> "Domain":
    return check_type("domain", domain, Domain, must="be a stresscorr.domains.Domain")


def _centre(value: Any) -> tuple[float, float]:
    c = np.asarray(value, dtype=float)
    if c.shape != (2,) or not np.all(np.isfinite(c)):
        raise ValueError(f"centre must be two finite numbers, got {value!r}")
    return (float(c[0]), float(c[1]))


def _unit(v: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    length = np.hypot(v[:, 0], v[:, 1])
    ok = length > 0
    out = np.where(ok[:, None], v / np.where(ok, length, 1.0)[:, None], fallback)
    return out


class Domain(ABC):
    """A bounded region of the plane (abstract base; 2D only)."""

    @abstractmethod
    def contains(self, points: ArrayLike) -> np.ndarray:
        """Boolean mask, shape (N,): the points inside the domain (boundary included)."""

    @abstractmethod
    def distance_to_boundary(self, points: ArrayLike) -> np.ndarray:
        """Distance to the nearest wall, shape (N,); positive inside, negative outside."""

    @abstractmethod
    def boundary_normal(self, points: ArrayLike) -> np.ndarray:
        """Unit vectors, shape (N, 2), from each point towards the nearest wall."""

    @property
    @abstractmethod
    def area(self) -> float:
        """Area of the domain."""

    @property
    @abstractmethod
    def bounds(self) -> tuple[float, float, float, float]:
        """Bounding rectangle ``(xmin, ymin, xmax, ymax)``."""

    @abstractmethod
    def describe(self) -> dict:
        """A JSON-serialisable description (kind and parameters)."""

    @abstractmethod
    def scaled(self, factor: float) -> "Domain":
        """The same domain with all lengths multiplied by ``factor`` (unit conversion)."""

    @property
    def origin(self) -> tuple[float, float]:
        """Lower-left corner of :attr:`bounds` (the ``Sample.origin``)."""
        b = self.bounds
        return (b[0], b[1])

    @property
    def box(self) -> tuple[float, float]:
        """Size of :attr:`bounds` (the ``Sample.box``)."""
        b = self.bounds
        return (b[2] - b[0], b[3] - b[1])

    @property
    def cell(self) -> Box:
        """:attr:`bounds` as the (non-periodic) :class:`~stresscorr.box.Box` of a sample in this domain."""
        return Box(self.box, origin=self.origin, periodic=False)


@dataclass(frozen=True)
class Rectangle(Domain):
    """Axis-aligned rectangle ``[xmin, xmax] x [ymin, ymax]``."""

    xmin: float
    ymin: float
    xmax: float
    ymax: float

    def __post_init__(self) -> None:
        vals = [_number(k, getattr(self, k)) for k in ("xmin", "ymin", "xmax", "ymax")]
        if not all(np.isfinite(vals)) or vals[2] <= vals[0] or vals[3] <= vals[1]:
            raise ValueError(f"a Rectangle needs xmin < xmax and ymin < ymax, got {tuple(vals)}")
        for k, v in zip(("xmin", "ymin", "xmax", "ymax"), vals):
            object.__setattr__(self, k, v)

    def contains(self, points: ArrayLike) -> np.ndarray:
        p = _points(points)
        return (p[:, 0] >= self.xmin) & (p[:, 0] <= self.xmax) & (p[:, 1] >= self.ymin) & (p[:, 1] <= self.ymax)

    def _side_distances(self, p: np.ndarray) -> np.ndarray:
        return np.column_stack([p[:, 0] - self.xmin, self.xmax - p[:, 0], p[:, 1] - self.ymin, self.ymax - p[:, 1]])

    def distance_to_boundary(self, points: ArrayLike) -> np.ndarray:
        p = _points(points)
        inside = self.contains(p)
        dx = np.maximum(np.maximum(self.xmin - p[:, 0], p[:, 0] - self.xmax), 0.0)
        dy = np.maximum(np.maximum(self.ymin - p[:, 1], p[:, 1] - self.ymax), 0.0)
        return np.where(inside, self._side_distances(p).min(axis=1), -np.hypot(dx, dy))

    def boundary_normal(self, points: ArrayLike) -> np.ndarray:
        p = _points(points)
        sides = np.array([[-1.0, 0.0], [1.0, 0.0], [0.0, -1.0], [0.0, 1.0]])
        return sides[np.argmin(self._side_distances(p), axis=1)]

    @property
    def area(self) -> float:
        return (self.xmax - self.xmin) * (self.ymax - self.ymin)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        return (self.xmin, self.ymin, self.xmax, self.ymax)

    def describe(self) -> dict:
        return {"kind": "rectangle", "bounds": list(self.bounds)}

    def scaled(self, factor: float) -> "Rectangle":
        f = _positive("factor", factor)
        return Rectangle(self.xmin * f, self.ymin * f, self.xmax * f, self.ymax * f)


@dataclass(frozen=True)
class Disc(Domain):
    """Disc of ``radius`` about ``centre``."""

    centre: tuple[float, float]
    radius: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "centre", _centre(self.centre))
        object.__setattr__(self, "radius", _positive("radius", self.radius))

    def _rho(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        d = p - np.asarray(self.centre)
        return d, np.hypot(d[:, 0], d[:, 1])

    def contains(self, points: ArrayLike) -> np.ndarray:
        return self._rho(_points(points))[1] <= self.radius

    def distance_to_boundary(self, points: ArrayLike) -> np.ndarray:
        return self.radius - self._rho(_points(points))[1]

    def boundary_normal(self, points: ArrayLike) -> np.ndarray:
        d, _ = self._rho(_points(points))
        return _unit(d, np.array([1.0, 0.0]))

    @property
    def area(self) -> float:
        return float(np.pi * self.radius**2)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        cx, cy = self.centre
        r = self.radius
        return (cx - r, cy - r, cx + r, cy + r)

    def describe(self) -> dict:
        return {"kind": "disc", "centre": list(self.centre), "radius": self.radius}

    def scaled(self, factor: float) -> "Disc":
        f = _positive("factor", factor)
        return Disc((self.centre[0] * f, self.centre[1] * f), self.radius * f)


@dataclass(frozen=True)
class Annulus(Domain):
    """Ring ``inner_radius <= |x - centre| <= outer_radius``."""

    centre: tuple[float, float]
    inner_radius: float
    outer_radius: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "centre", _centre(self.centre))
        inner = _positive("inner_radius", self.inner_radius)
        outer = _positive("outer_radius", self.outer_radius)
        if outer <= inner:
            raise ValueError(f"outer_radius must exceed inner_radius, got {outer!r} <= {inner!r}")
        object.__setattr__(self, "inner_radius", inner)
        object.__setattr__(self, "outer_radius", outer)

    def _rho(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        d = p - np.asarray(self.centre)
        return d, np.hypot(d[:, 0], d[:, 1])

    def contains(self, points: ArrayLike) -> np.ndarray:
        rho = self._rho(_points(points))[1]
        return (rho >= self.inner_radius) & (rho <= self.outer_radius)

    def distance_to_boundary(self, points: ArrayLike) -> np.ndarray:
        rho = self._rho(_points(points))[1]
        return np.minimum(rho - self.inner_radius, self.outer_radius - rho)

    def boundary_normal(self, points: ArrayLike) -> np.ndarray:
        d, rho = self._rho(_points(points))
        radial = _unit(d, np.array([1.0, 0.0]))
        nearer_inner = rho - self.inner_radius < self.outer_radius - rho
        return np.where(nearer_inner[:, None], -radial, radial)

    @property
    def area(self) -> float:
        return float(np.pi * (self.outer_radius**2 - self.inner_radius**2))

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        cx, cy = self.centre
        r = self.outer_radius
        return (cx - r, cy - r, cx + r, cy + r)

    def describe(self) -> dict:
        return {
            "kind": "annulus",
            "centre": list(self.centre),
            "inner_radius": self.inner_radius,
            "outer_radius": self.outer_radius,
        }

    def scaled(self, factor: float) -> "Annulus":
        f = _positive("factor", factor)
        return Annulus((self.centre[0] * f, self.centre[1] * f), self.inner_radius * f, self.outer_radius * f)


@dataclass(frozen=True, eq=False)
class Polygon(Domain):
    """Simple polygon with ``vertices`` (K, 2) in order (either orientation, not closed)."""

    vertices: np.ndarray

    def __post_init__(self) -> None:
        v = np.asarray(self.vertices, dtype=float)
        if v.ndim != 2 or v.shape[1] != 2 or v.shape[0] < 3:
            raise ValueError(f"a Polygon needs vertices of shape (K >= 3, 2), got {v.shape}")
        if not np.all(np.isfinite(v)):
            raise ValueError("polygon vertices must be finite")
        x, y = v[:, 0], v[:, 1]
        signed = 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
        if abs(signed) <= 1e-12 * float(np.ptp(x) * np.ptp(y) or 1.0):
            raise ValueError(f"polygon vertices enclose no area (signed area {signed!r})")
        v = v.copy()
        v.flags.writeable = False
        object.__setattr__(self, "vertices", v)
        object.__setattr__(self, "_signed_area", signed)

    def contains(self, points: ArrayLike) -> np.ndarray:
        p = _points(points)
        a = self.vertices
        b = np.roll(a, -1, axis=0)
        px, py = p[:, 0:1], p[:, 1:2]
        # crossing number: edges that straddle the horizontal line through the point
        straddle = (a[:, 1] > py) != (b[:, 1] > py)
        with np.errstate(divide="ignore", invalid="ignore"):
            x_cross = a[:, 0] + (py - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
        inside = (np.sum(straddle & (px < x_cross), axis=1) % 2) == 1
        return inside | (self._edge_distance(p)[0] <= 1e-12 * np.sqrt(self.area))

    def _edge_distance(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        a = self.vertices
        e = np.roll(a, -1, axis=0) - a
        rel = p[:, None, :] - a[None, :, :]
        s = np.clip(np.einsum("nkd,kd->nk", rel, e) / np.einsum("kd,kd->k", e, e), 0.0, 1.0)
        nearest = a[None] + s[..., None] * e[None]
        dist = np.hypot(*(p[:, None, :] - nearest).transpose(2, 0, 1))
        return dist.min(axis=1), dist.argmin(axis=1)

    def distance_to_boundary(self, points: ArrayLike) -> np.ndarray:
        p = _points(points)
        dist, _ = self._edge_distance(p)
        return np.where(self.contains(p), dist, -dist)

    def boundary_normal(self, points: ArrayLike) -> np.ndarray:
        """Outward normal of the nearest edge (the direction to a flat wall)."""
        p = _points(points)
        _, k = self._edge_distance(p)
        e = np.roll(self.vertices, -1, axis=0) - self.vertices
        outward = np.column_stack([e[:, 1], -e[:, 0]]) * np.sign(self._signed_area)
        outward /= np.hypot(outward[:, 0], outward[:, 1])[:, None]
        return outward[k]

    @property
    def area(self) -> float:
        return abs(self._signed_area)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        lo = self.vertices.min(axis=0)
        hi = self.vertices.max(axis=0)
        return (float(lo[0]), float(lo[1]), float(hi[0]), float(hi[1]))

    def describe(self) -> dict:
        return {"kind": "polygon", "vertices": self.vertices.tolist()}

    def scaled(self, factor: float) -> "Polygon":
        return Polygon(self.vertices * _positive("factor", factor))


def domain_from_description(description: dict) -> Domain:
    """Rebuild a domain from :meth:`Domain.describe` (e.g. from ``Sample.metadata``)."""
    if not isinstance(description, dict) or "kind" not in description:
        raise ValueError(f"a domain description is a dict with a 'kind', got {description!r}")
    kind = description["kind"]
    d = description
    needed = {"rectangle": ("bounds",), "disc": ("centre", "radius"), "annulus": ("centre", "inner_radius", "outer_radius"),
              "polygon": ("vertices",)}.get(kind, ())
    missing = [key for key in needed if key not in d]
    if missing:
        raise ValueError(f"a {kind!r} domain description needs the key(s) {missing}, got {sorted(d)}")
    if kind == "rectangle":
        return Rectangle(*d["bounds"])
    if kind == "disc":
        return Disc(tuple(d["centre"]), d["radius"])
    if kind == "annulus":
        return Annulus(tuple(d["centre"]), d["inner_radius"], d["outer_radius"])
    if kind == "polygon":
        return Polygon(np.asarray(d["vertices"], dtype=float))
    raise ValueError(f"unknown domain kind {kind!r}; valid: 'rectangle', 'disc', 'annulus', 'polygon'")


def boundary_taper(points: ArrayLike, domain: Domain, width: float) -> np.ndarray:
    """A window that follows the domain: ``w = sin^2(pi d / (2 width))`` for a distance
    ``0 <= d < width`` from the nearest wall, 1 deeper inside, 0 outside.

    Unlike a taper over the bounding rectangle, it vanishes smoothly on the real walls
    (e.g. both rings of an annulus), so the sharp domain edge does not leak into every
    Fourier mode; the price is the data lost within ``width`` of the walls. Its
    transform, hence the leakage, is set by the domain shape: a taper width of a few
    grid wavelengths ``2 pi / |q|`` suppresses the edge sidelobes at that ``|q|``.
    """
    _check_domain(domain)
    w = _positive("width", width)
    d = domain.distance_to_boundary(_points(points))
    return np.where(d <= 0, 0.0, np.where(d >= w, 1.0, np.sin(0.5 * np.pi * np.clip(d, 0, w) / w) ** 2))


def voronoi_areas(positions: ArrayLike, domain: Domain, *, resolution: float | None = None) -> np.ndarray:
    """Areas of the Voronoi cells of the particles, clipped to ``domain``, on a grid.

    The domain is covered by a square grid of spacing ``resolution`` (default
    ``sqrt(area / N) / 12``, about 144 grid points per particle); each grid point inside
    the domain is given to its nearest particle centre (``cKDTree``). The relative error
    of a cell is about ``(perimeter x resolution / 2) / cell area``, a few percent at the
    default; the sum equals the grid estimate of the domain area. A particle that gets no
    grid point (a tiny cell, or a centre outside the domain) is given one grid cell, so
    every area is > 0.
    """
    _check_domain(domain)
    p = _points(positions)
    if len(p) == 0:
        raise ValueError("voronoi_areas needs at least one particle")
    h = float(np.sqrt(domain.area / len(p)) / 12) if resolution is None else _positive("resolution", resolution)
    xmin, ymin, xmax, ymax = domain.bounds
    nx = int(np.ceil((xmax - xmin) / h))
    ny = int(np.ceil((ymax - ymin) / h))
    if nx * ny > 50_000_000:
        raise ValueError(f"resolution {h:g} needs {nx * ny:,} grid points; use a coarser resolution")
    xs = xmin + (np.arange(nx) + 0.5) * h
    tree = cKDTree(p)
    counts = np.zeros(len(p))
    for ys in np.array_split(ymin + (np.arange(ny) + 0.5) * h, max(1, nx * ny // 2_000_000)):
        grid = np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)
        grid = grid[domain.contains(grid)]
        if len(grid):
            counts += np.bincount(tree.query(grid)[1], minlength=len(p))
    return np.maximum(counts, 1.0) * h * h


# ---------------------------------------------------------------------------- fits


def fit_circle(points: ArrayLike) -> tuple[tuple[float, float], float, float]:
    """Least-squares circle through points: ``(centre, radius, rms residual)``.

    An algebraic (Kasa) fit gives the start of a geometric fit that minimises
    ``sum (|x_k - c| - R)^2``.
    """
    p = _points(points)
    if p.shape[0] < 3:
        raise ValueError(f"a circle fit needs at least 3 points, got {p.shape[0]}")
    a = np.column_stack([2 * p, np.ones(len(p))])
    sol, *_ = np.linalg.lstsq(a, (p**2).sum(axis=1), rcond=None)
    c0 = sol[:2]
    r0 = np.sqrt(max(sol[2] + c0 @ c0, 0.0))

    def residual(x: np.ndarray) -> np.ndarray:
        return np.hypot(p[:, 0] - x[0], p[:, 1] - x[1]) - x[2]

    fit = least_squares(residual, np.r_[c0, r0])
    rms = float(np.sqrt(np.mean(fit.fun**2)))
    return (float(fit.x[0]), float(fit.x[1])), float(fit.x[2]), rms


@dataclass(frozen=True)
class AnnulusFit:
    """Result of :func:`fit_annulus`. Lengths in the units of the positions.

    Attributes
    ----------
    centre : (float, float)
        Common centre of both rings.
    inner_radius, outer_radius : float
        Radii of the walls.
    inner_rms, outer_rms : float
        RMS of the residuals ``|x_p - c| -/+ r_p - R`` of the flagged particles.
    n_inner, n_outer : int
        Number of flagged particles used.
    separate_centres : ((float, float), (float, float))
        Centres of independent circle fits to the flagged centres of each ring (a
        consistency check of the common centre).
    """

    centre: tuple[float, float]
    inner_radius: float
    outer_radius: float
    inner_rms: float
    outer_rms: float
    n_inner: int
    n_outer: int
    separate_centres: tuple[tuple[float, float], tuple[float, float]]

    @property
    def annulus(self) -> Annulus:
        """The fitted domain between the walls."""
        return Annulus(self.centre, self.inner_radius, self.outer_radius)

    def describe(self) -> dict:
        return {
            "centre": list(self.centre),
            "inner_radius": self.inner_radius,
            "outer_radius": self.outer_radius,
            "inner_rms": self.inner_rms,
            "outer_rms": self.outer_rms,
            "n_inner": self.n_inner,
            "n_outer": self.n_outer,
            "separate_centres": [list(c) for c in self.separate_centres],
        }

    def report(self) -> str:
        """A printable one-line summary."""
        return (
            f"annulus fit: centre ({self.centre[0]:.1f}, {self.centre[1]:.1f}); inner wall "
            f"{self.inner_radius:.1f} (rms {self.inner_rms:.2f}, {self.n_inner} particles); outer wall "
            f"{self.outer_radius:.1f} (rms {self.outer_rms:.2f}, {self.n_outer} particles)"
        )


def fit_annulus(
    positions: ArrayLike,
    radii: ArrayLike,
    edge_flags: ArrayLike,
    *,
    inner_flag: int = -1,
    outer_flag: int = 1,
) -> AnnulusFit:
    """Fit an annulus to the particles flagged as touching its rings.

    A particle touching the inner wall (radius ``R_in``) has its centre at
    ``|x_p - c| = R_in + r_p``; one touching the outer wall at ``R_out - r_p``. The fit
    minimises the sum of the squared residuals of both sets over ``(c, R_in, R_out)``
    (scipy ``least_squares``), started from a circle fit to the outer centres.

    Parameters
    ----------
    positions : array_like, shape (N, 2)
        Particle centres (several frames may be stacked: the rings do not move).
    radii : array_like, shape (N,)
    edge_flags : array_like of int, shape (N,)
        ``inner_flag`` marks particles touching the inner ring, ``outer_flag`` the
        outer ring (PeGS annulus convention: -1 and 1; 0 is interior).

    Returns
    -------
    AnnulusFit
    """
    p = _points(positions)
    r = np.asarray(radii, dtype=float)
    flags = np.asarray(edge_flags)
    if r.shape != (len(p),) or flags.shape != (len(p),):
        raise ValueError(f"radii and edge_flags must have shape ({len(p)},), got {r.shape} and {flags.shape}")
    inner = flags == inner_flag
    outer = flags == outer_flag
    for name, mask, flag in (("inner", inner, inner_flag), ("outer", outer, outer_flag)):
        if mask.sum() < 3:
            raise ValueError(
                f"fit_annulus needs >= 3 particles flagged {flag} ({name} ring), got {int(mask.sum())}; "
                f"flags present: {sorted(set(np.unique(flags).tolist()))}"
            )
    c_in, r_in, _ = fit_circle(p[inner])
    c_out, r_out, _ = fit_circle(p[outer])

    def residual(x: np.ndarray) -> np.ndarray:
        rho = np.hypot(p[:, 0] - x[0], p[:, 1] - x[1])
        return np.r_[rho[inner] - r[inner] - x[2], rho[outer] + r[outer] - x[3]]

    start = np.r_[c_out, r_in - r[inner].mean(), r_out + r[outer].mean()]
    fit = least_squares(residual, start)
    cx, cy, rin, rout = (float(v) for v in fit.x)
    n_in = int(inner.sum())
    res_in, res_out = fit.fun[:n_in], fit.fun[n_in:]
    return AnnulusFit(
        centre=(cx, cy),
        inner_radius=rin,
        outer_radius=rout,
        inner_rms=float(np.sqrt(np.mean(res_in**2))),
        outer_rms=float(np.sqrt(np.mean(res_out**2))),
        n_inner=n_in,
        n_outer=int(outer.sum()),
        separate_centres=(c_in, c_out),
    )


# ---------------------------------------------------------------------------- masks


def interior_mask(
    positions: ArrayLike,
    domain: Domain,
    *,
    margin: float = 0.0,
    radii: ArrayLike | None = None,
    edge_flags: ArrayLike | None = None,
) -> np.ndarray:
    """Particles inside ``domain`` and away from its walls.

    Keeps particle ``p`` if its centre is inside, its distance to the boundary minus its
    radius (if ``radii`` given) is at least ``margin``, and its edge flag (if given) is 0.
    """
    _check_domain(domain)
    p = _points(positions)
    require(np.isfinite(margin) and margin >= 0, "margin", margin, must="be finite and >= 0")
    gap = domain.distance_to_boundary(p)
    if radii is not None:
        r = np.asarray(radii, dtype=float)
        if r.shape != (len(p),):
            raise ValueError(f"radii must have shape ({len(p)},), got {r.shape}")
        gap = gap - r
    keep = domain.contains(p) & (gap >= margin)
    if edge_flags is not None:
        flags = np.asarray(edge_flags)
        if flags.shape != (len(p),):
            raise ValueError(f"edge_flags must have shape ({len(p)},), got {flags.shape}")
        keep &= flags == 0
    return keep


def _periodic_cell(box: Any) -> Box | None:
    """``box`` (lengths or a periodic :class:`~stresscorr.box.Box`) as a periodic Box, or None."""
    if box is None:
        return None
    if isinstance(box, Box):
        if not box.periodic:
            raise ValueError(f"box must be a periodic box (for minimum images), got {box!r}; leave it out for a bounded sample")
        return box
    return Box(box, periodic=True)


def _neighbour_pairs(p: np.ndarray, cutoff: float | None, box: Any) -> tuple[np.ndarray, np.ndarray]:
    """Neighbour pairs (both directions) and their separation vectors ``x_q - x_p``."""
    cell = _periodic_cell(box)
    if cutoff is None:
        if box is not None:
            raise ValueError("Delaunay neighbours are for bounded domains; give a cutoff for a periodic box")
        if len(p) < 3:
            raise ValueError(f"Delaunay neighbours need at least 3 points, got {len(p)}")
        tri = Delaunay(p)
        s = tri.simplices
        edges = np.concatenate([s[:, [0, 1]], s[:, [1, 2]], s[:, [2, 0]]])
        edges = np.unique(np.sort(edges, axis=1), axis=0)
        d = p[edges[:, 1]] - p[edges[:, 0]]
    else:
        cutoff = _positive("cutoff", cutoff)
        if box is None:
            edges = cKDTree(p).query_pairs(cutoff, output_type="ndarray")
            d = p[edges[:, 1]] - p[edges[:, 0]]
        else:
            b = np.asarray(cell.lengths)
            edges = cKDTree(np.mod(p, b), boxsize=b).query_pairs(cutoff, output_type="ndarray")
            d = cell.minimum_image(p[edges[:, 1]] - p[edges[:, 0]])
    both = np.concatenate([edges, edges[:, ::-1]])
    return both, np.concatenate([d, -d])


def bond_orientational_order(
    positions: ArrayLike,
    *,
    k: int = 6,
    cutoff: float | None = None,
    box: tuple[float, float] | Box | None = None,
) -> np.ndarray:
    """Local bond-orientational order ``psi_k`` of every particle, complex, shape (N,) (2D only).

    Parameters
    ----------
    positions : array_like, shape (N, 2)
    k : int
        Symmetry (6 for a triangular lattice, 4 for a square one).
    cutoff : float, optional
        Neighbours closer than ``cutoff`` (scipy ``cKDTree``). Default: the Delaunay
        triangulation (parameter free; hull particles then get spurious neighbours, so
        exclude the boundary).
    box : (float, float) or Box, optional
        Periodic box (minimum image; the origin does not matter); needs ``cutoff``.

    Returns
    -------
    ndarray of complex
        ``psi_k``; 0 for a particle without neighbours.
    """
    check_integer("k", k, minimum=1, must="be a positive integer")
    p = _points(positions)
    pairs, d = _neighbour_pairs(p, cutoff, box)
    phase = np.exp(1j * k * np.arctan2(d[:, 1], d[:, 0]))
    total = np.zeros(len(p), dtype=complex)
    count = np.zeros(len(p))
    np.add.at(total, pairs[:, 0], phase)
    np.add.at(count, pairs[:, 0], 1.0)
    return np.where(count > 0, total / np.maximum(count, 1.0), 0.0)


def crystalline_mask(
    positions: ArrayLike,
    *,
    threshold: float = 0.7,
    k: int = 6,
    cutoff: float | None = None,
    box: tuple[float, float] | Box | None = None,
) -> np.ndarray:
    """Particles in well-crystallised regions: ``|psi_k| >= threshold``.

    The paper analyses only the well-crystallised regions of its triangular-lattice
    experiment; it gives no threshold. ``|psi_6|`` is 1 in a perfect triangular lattice
    and about ``1/sqrt(n_neighbours) ~ 0.4`` in a random gas (Delaunay neighbours), so
    the default 0.7 separates the two; state the value used with any result.
    """
    require(0 <= threshold <= 1, "threshold", threshold, must="be in [0, 1]")
    return np.abs(bond_orientational_order(positions, k=k, cutoff=cutoff, box=box)) >= threshold


# ---------------------------------------------------------------------------- samples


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
