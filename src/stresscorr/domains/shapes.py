"""The containers of experiments: :class:`Domain` and its shapes (rectangle, disc, annulus, polygon).

An experiment lives in a finite container. Each :class:`Domain` answers
``contains(points)``, its ``area``, its ``bounds`` (the bounding rectangle ``(xmin, ymin,
xmax, ymax)``, which is the ``origin``/``box`` given to :class:`~stresscorr.Sample` and so
defines the Fourier grid), the distance of points to its boundary and the direction to
the nearest wall; :meth:`Domain.describe` writes it as JSON-serialisable data and
:func:`domain_from_description` reads it back (``Sample.metadata["domain"]``).

Conventions owned here
    * ``distance_to_boundary`` is positive inside the domain and negative outside.
    * ``boundary_normal(points)`` is the unit vector from a point towards the nearest
      wall (the direction of a wall contact, see :func:`stresscorr.stress.contacts_from_forces`).
    * Domains are plane shapes (2D only); :attr:`Domain.cell` is the (non-periodic)
      :class:`~stresscorr.box.Box` a domain gives a sample.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..box import Box
from ..validation import check_type
from ._plane import as_number, as_points, positive_number

__all__ = ["Annulus", "Disc", "Domain", "Polygon", "Rectangle", "check_domain", "domain_from_description"]


def check_domain(domain: Any) -> "Domain":
    """``domain``, or a TypeError if it is not a :class:`Domain`."""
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
        vals = [as_number(k, getattr(self, k)) for k in ("xmin", "ymin", "xmax", "ymax")]
        if not all(np.isfinite(vals)) or vals[2] <= vals[0] or vals[3] <= vals[1]:
            raise ValueError(f"a Rectangle needs xmin < xmax and ymin < ymax, got {tuple(vals)}")
        for k, v in zip(("xmin", "ymin", "xmax", "ymax"), vals):
            object.__setattr__(self, k, v)

    def contains(self, points: ArrayLike) -> np.ndarray:
        p = as_points(points)
        return (p[:, 0] >= self.xmin) & (p[:, 0] <= self.xmax) & (p[:, 1] >= self.ymin) & (p[:, 1] <= self.ymax)

    def _side_distances(self, p: np.ndarray) -> np.ndarray:
        return np.column_stack([p[:, 0] - self.xmin, self.xmax - p[:, 0], p[:, 1] - self.ymin, self.ymax - p[:, 1]])

    def distance_to_boundary(self, points: ArrayLike) -> np.ndarray:
        p = as_points(points)
        inside = self.contains(p)
        dx = np.maximum(np.maximum(self.xmin - p[:, 0], p[:, 0] - self.xmax), 0.0)
        dy = np.maximum(np.maximum(self.ymin - p[:, 1], p[:, 1] - self.ymax), 0.0)
        return np.where(inside, self._side_distances(p).min(axis=1), -np.hypot(dx, dy))

    def boundary_normal(self, points: ArrayLike) -> np.ndarray:
        p = as_points(points)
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
        f = positive_number("factor", factor)
        return Rectangle(self.xmin * f, self.ymin * f, self.xmax * f, self.ymax * f)


@dataclass(frozen=True)
class Disc(Domain):
    """Disc of ``radius`` about ``centre``."""

    centre: tuple[float, float]
    radius: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "centre", _centre(self.centre))
        object.__setattr__(self, "radius", positive_number("radius", self.radius))

    def _rho(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        d = p - np.asarray(self.centre)
        return d, np.hypot(d[:, 0], d[:, 1])

    def contains(self, points: ArrayLike) -> np.ndarray:
        return self._rho(as_points(points))[1] <= self.radius

    def distance_to_boundary(self, points: ArrayLike) -> np.ndarray:
        return self.radius - self._rho(as_points(points))[1]

    def boundary_normal(self, points: ArrayLike) -> np.ndarray:
        d, _ = self._rho(as_points(points))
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
        f = positive_number("factor", factor)
        return Disc((self.centre[0] * f, self.centre[1] * f), self.radius * f)


@dataclass(frozen=True)
class Annulus(Domain):
    """Ring ``inner_radius <= |x - centre| <= outer_radius``."""

    centre: tuple[float, float]
    inner_radius: float
    outer_radius: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "centre", _centre(self.centre))
        inner = positive_number("inner_radius", self.inner_radius)
        outer = positive_number("outer_radius", self.outer_radius)
        if outer <= inner:
            raise ValueError(f"outer_radius must exceed inner_radius, got {outer!r} <= {inner!r}")
        object.__setattr__(self, "inner_radius", inner)
        object.__setattr__(self, "outer_radius", outer)

    def _rho(self, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        d = p - np.asarray(self.centre)
        return d, np.hypot(d[:, 0], d[:, 1])

    def contains(self, points: ArrayLike) -> np.ndarray:
        rho = self._rho(as_points(points))[1]
        return (rho >= self.inner_radius) & (rho <= self.outer_radius)

    def distance_to_boundary(self, points: ArrayLike) -> np.ndarray:
        rho = self._rho(as_points(points))[1]
        return np.minimum(rho - self.inner_radius, self.outer_radius - rho)

    def boundary_normal(self, points: ArrayLike) -> np.ndarray:
        d, rho = self._rho(as_points(points))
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
        f = positive_number("factor", factor)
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
        p = as_points(points)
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
        p = as_points(points)
        dist, _ = self._edge_distance(p)
        return np.where(self.contains(p), dist, -dist)

    def boundary_normal(self, points: ArrayLike) -> np.ndarray:
        """Outward normal of the nearest edge (the direction to a flat wall)."""
        p = as_points(points)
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
        return Polygon(self.vertices * positive_number("factor", factor))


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
