"""Per-particle stresses from contact forces (the granular / Love-Weber virial).

Conventions owned here
    * **Contact frame.** For a contact between particles ``i`` and ``j`` the unit normal
      ``n`` points from the centre of ``i`` to the centre of ``j`` (minimum image in a
      periodic box). The tangential unit vector is ``t = z x n = (-n_y, n_x)``, i.e. ``n``
      turned by +90 degrees (counter-clockwise).
    * **Force signs.** A normal force ``fn > 0`` is *repulsive* (compressive); ``fn < 0``
      is tensile (adhesion). A tangential force ``ft > 0`` acts on ``i`` along ``+t``.
      The force on ``i`` by ``j`` is therefore::

          f_ij = -fn n + ft t          (and f_ji = -f_ij)

      This convention is symmetric under the exchange ``i <-> j`` (``n`` and ``t`` both
      flip): a file that lists a contact twice, as ``(i, j, fn, ft)`` and
      ``(j, i, fn, ft)``, lists the *same* numbers twice.
    * **Contact point.** On the line of centres. ``contact_point="ratio"`` (default)
      splits the centre distance ``d`` in the ratio of the radii: the contact point is at
      ``d r_i / (r_i + r_j)`` from ``i``. It coincides with "at the particle's radius" for
      touching disks, stays a single point for overlapping disks, and is robust to radii
      that are systematically too small (photoelastic data). ``contact_point="radius"``
      puts it at ``r_i n`` from ``i`` and at ``-r_j n`` from ``j`` (two points when the
      disks overlap or have a gap).
    * **Stress.** Tension positive, components ``(xx, yy, xy)``, in stress units::

          sigma_p = (1 / a_p) sum_c  sym( r_pc (x) f_pc )

      with ``r_pc`` the contact point minus the centre of ``p`` and ``f_pc`` the force on
      ``p`` at contact ``c``; ``sym`` takes the symmetric part (the antisymmetric part is
      the torque, non-zero when tangential forces are unbalanced). A repulsive contact
      along ``x`` gives ``sigma_xx < 0``. Wall contacts (``j = -1``) count for ``i`` only.
    * **Virial sum rule.** ``sum_p a_p sigma_p = sum_c sym(l_c (x) f_c)`` with the branch
      vector ``l_c = branch_i - branch_j`` (for walls ``l_c = branch_i``), which for a
      periodic packing in equilibrium equals ``box stress x box area``. See
      :func:`contact_virial`.
    * **Dimension.** The contact frame (a normal and *one* tangential direction, ``z x n``),
      :func:`contacts_from_forces`, :func:`normal_tangential` and
      :func:`scaled_disc_areas` (disc areas ``~ r^2``) are 2D only. The stress and virial
      sums (:func:`stress_from_contacts`, :func:`contact_virial`, :func:`net_forces`,
      :func:`force_imbalance`) take the dimension of the contacts' vectors and the
      components of :mod:`stresscorr.theory.notation`.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from .box import Box
from .sample import Contacts
from .theory.notation import notation, symmetric_part
from .validation import check_choice, check_integer, check_type, require, require_all

__all__ = [
    "contact_frame",
    "contact_virial",
    "contacts_from_forces",
    "force_imbalance",
    "net_forces",
    "normal_tangential",
    "scaled_disc_areas",
    "stress_from_contacts",
]

ContactPoint = Literal["ratio", "radius"]
_CONTACT_POINTS = ("ratio", "radius")


def _norms(v: np.ndarray) -> np.ndarray:
    """``|v|`` of each row (``hypot`` in 2D)."""
    if v.shape[1] == 2:
        return np.hypot(v[:, 0], v[:, 1])
    return np.sqrt(np.sum(v * v, axis=1))


def contact_frame(normal: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Unit normal and tangential vectors ``(n, t)`` with ``t = z x n = (-n_y, n_x)``.

    Parameters
    ----------
    normal : array_like, shape (M, 2)
        Normal directions from ``i`` towards ``j`` (any non-zero length).

    Returns
    -------
    n, t : ndarray, shape (M, 2)
    """
    n = np.asarray(normal, dtype=float)
    if n.ndim != 2 or n.shape[1] != 2:
        raise ValueError(f"normal must have shape (M, 2), got {n.shape}")
    length = np.hypot(n[:, 0], n[:, 1])
    if np.any(~(length > 0)):
        k = int(np.argmax(~(length > 0)))
        raise ValueError(f"normal {k} has zero or non-finite length ({n[k].tolist()})")
    n = n / length[:, None]
    return n, np.column_stack([-n[:, 1], n[:, 0]])


def normal_tangential(force: ArrayLike, normal: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Decompose forces on ``i`` into ``(fn, ft)``: the inverse of ``f = -fn n + ft t``."""
    f = np.asarray(force, dtype=float)
    n, t = contact_frame(normal)
    if f.shape != n.shape:
        raise ValueError(f"force must have shape {n.shape} like normal, got {f.shape}")
    return -np.einsum("ij,ij->i", f, n), np.einsum("ij,ij->i", f, t)


def contacts_from_forces(
    i: ArrayLike,
    j: ArrayLike,
    normal_force: ArrayLike,
    tangential_force: ArrayLike,
    positions: ArrayLike,
    radii: ArrayLike,
    *,
    box: tuple[float, float] | Box | None = None,
    periodic: bool = False,
    contact_point: ContactPoint = "ratio",
    wall_normals: ArrayLike | None = None,
) -> Contacts:
    """Build :class:`~stresscorr.Contacts` from scalar normal and tangential forces.

    Parameters
    ----------
    i, j : array_like of int, shape (M,)
        0-based particle indices; ``j = -1`` is a wall.
    normal_force, tangential_force : array_like, shape (M,)
        ``fn`` (> 0 repulsive) and ``ft`` (> 0 along ``t = z x n`` on ``i``); see the
        module docstring for the frame. The force on ``i`` is ``-fn n + ft t``.
    positions : array_like, shape (N, 2)
        Particle centres.
    radii : array_like, shape (N,)
        Particle radii (> 0), used to place the contact point.
    box : (float, float) or Box, optional
        Box lengths, needed when ``periodic`` (minimum-image normals); a periodic
        :class:`~stresscorr.box.Box` implies ``periodic``.
    periodic : bool
        Use the minimum image of ``x_j - x_i``.
    contact_point : {"ratio", "radius"}
        Where the contact point lies on the line of centres (module docstring).
    wall_normals : array_like, shape (M, 2), optional
        For wall contacts, the direction from the particle centre to the wall contact
        point (rows of inter-particle contacts are ignored). Required if any ``j = -1``.
        The wall contact point is at ``r_i n``.

    Returns
    -------
    Contacts
    """
    check_choice("contact_point", contact_point, _CONTACT_POINTS, must=f"be one of {_CONTACT_POINTS}")
    i = np.asarray(i)
    j = np.asarray(j)
    if i.ndim != 1 or j.shape != i.shape:
        raise ValueError(f"i and j must be 1D of equal length, got {i.shape} and {j.shape}")
    if i.size and not (np.issubdtype(i.dtype, np.integer) and np.issubdtype(j.dtype, np.integer)):
        raise TypeError(f"i and j must be integer arrays, got {i.dtype} and {j.dtype}")
    m = i.shape[0]
    try:
        fn = np.asarray(normal_force, dtype=float)
        ft = np.asarray(tangential_force, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(
            f"normal_force and tangential_force must be arrays of numbers, got {normal_force!r} and {tangential_force!r}"
        ) from None
    for name, arr in (("normal_force", fn), ("tangential_force", ft)):
        if arr.shape != (m,):
            raise ValueError(f"{name} must have shape ({m},), got {arr.shape}")
    x = np.asarray(positions, dtype=float)
    r = np.asarray(radii, dtype=float)
    if x.ndim != 2 or x.shape[1] != 2:
        raise ValueError(f"positions must have shape (N, 2), got {x.shape}")
    n_particles = x.shape[0]
    if r.shape != (n_particles,):
        raise ValueError(f"radii must have shape ({n_particles},), got {r.shape}")
    require_all(r > 0, "radii", r, must="be > 0")
    if m and (i.min() < 0 or i.max() >= n_particles or j.min() < -1 or j.max() >= n_particles):
        raise ValueError(
            f"contact indices must satisfy 0 <= i < {n_particles} and -1 <= j < {n_particles}, "
            f"got i in [{i.min()}, {i.max()}], j in [{j.min()}, {j.max()}]"
        )
    if m and np.any(i == j):
        k = int(np.argmax(i == j))
        raise ValueError(f"contact {k} joins particle {int(i[k])} to itself")
    cell = None
    if isinstance(box, Box):
        if periodic and not box.periodic:
            raise ValueError(f"periodic=True contradicts the non-periodic box {box!r}")
        cell = box if box.periodic else None
    elif periodic:
        if box is None:
            raise ValueError("periodic=True needs the box lengths (box=(Lx, Ly))")
        box_arr = np.asarray(box, dtype=float)
        if box_arr.shape != (2,) or np.any(~(box_arr > 0)):
            raise ValueError(f"box must be two lengths > 0, got {box!r}")
        cell = Box(tuple(float(v) for v in box_arr), periodic=True)

    wall = j == -1
    pair = ~wall
    normal = np.zeros((m, 2))
    dist = np.zeros(m)
    d = x[j[pair]] - x[i[pair]]
    if cell is not None:
        d = cell.minimum_image(d)
    normal[pair] = d
    dist[pair] = np.hypot(d[:, 0], d[:, 1])
    if np.any(wall):
        if wall_normals is None:
            raise ValueError(f"{int(wall.sum())} wall contact(s) (j = -1) need wall_normals")
        wn = np.asarray(wall_normals, dtype=float)
        if wn.shape != (m, 2):
            raise ValueError(f"wall_normals must have shape ({m}, 2), got {wn.shape}")
        normal[wall] = wn[wall]
    if np.any(pair & ~(np.hypot(normal[:, 0], normal[:, 1]) > 0)):
        k = int(np.argmax(pair & ~(np.hypot(normal[:, 0], normal[:, 1]) > 0)))
        raise ValueError(f"contact {k}: particles {int(i[k])} and {int(j[k])} are at the same position")
    n, t = contact_frame(normal) if m else (np.zeros((0, 2)), np.zeros((0, 2)))
    force = -fn[:, None] * n + ft[:, None] * t

    ri = r[i]
    rj = np.where(pair, r[np.where(pair, j, 0)], 0.0)
    if contact_point == "ratio":
        reach_i = np.where(pair, dist * ri / (ri + rj), ri)
        reach_j = np.where(pair, dist * rj / (ri + rj), 0.0)
    else:
        reach_i, reach_j = ri, rj
    branch_i = reach_i[:, None] * n
    branch_j = -reach_j[:, None] * n
    return Contacts(i.astype(np.int64), j.astype(np.int64), force, branch_i, branch_j)


def _check_contacts(n_particles: int, contacts: Contacts) -> None:
    check_type("contacts", contacts, Contacts, must="be a stresscorr.Contacts")
    check_integer("n_particles", n_particles, minimum=1, must="be a positive integer")
    if len(contacts) and max(int(contacts.i.max()), int(contacts.j.max())) >= n_particles:
        raise ValueError(
            f"a contact refers to particle {max(int(contacts.i.max()), int(contacts.j.max()))}, "
            f"but n_particles = {n_particles}"
        )


def stress_from_contacts(n_particles: int, contacts: Contacts, areas: ArrayLike) -> np.ndarray:
    """Per-particle stress ``sigma_p = (1/a_p) sum_c sym(r_pc (x) f_pc)``.

    Parameters
    ----------
    n_particles : int
        Number of particles ``N``.
    contacts : Contacts
        Each contact listed once; the force on ``j`` is ``-force``; wall contacts
        (``j = -1``) contribute to ``i`` only.
    areas : array_like, shape (N,) or float
        Per-particle areas ``a_p > 0`` (a scalar is used for every particle).

    Returns
    -------
    ndarray, shape (N, 3)
        ``(xx, yy, xy)``, tension positive, in force / length (2D stress).
    """
    _check_contacts(n_particles, contacts)
    a = np.asarray(areas, dtype=float)
    if a.ndim == 0:
        a = np.full(n_particles, float(a))
    if a.shape != (n_particles,):
        raise ValueError(f"areas must have shape ({n_particles},) or be a scalar, got {a.shape}")
    require_all((a > 0) & np.isfinite(a), "areas", a, must="be finite and > 0")
    moment = np.zeros((n_particles, notation(contacts.dim).n_components))
    np.add.at(moment, contacts.i, symmetric_part(contacts.branch_i, contacts.force))
    pair = contacts.j >= 0
    np.add.at(moment, contacts.j[pair], symmetric_part(contacts.branch_j[pair], -contacts.force[pair]))
    return moment / a[:, None]


def contact_virial(contacts: Contacts) -> np.ndarray:
    """Total contact virial ``sum_c sym(l_c (x) f_c)``, shape (3,), ``(xx, yy, xy)``.

    ``l_c = branch_i - branch_j`` for pairs and ``branch_i`` for walls; ``f_c`` is the
    force on ``i``. Equals ``sum_p a_p sigma_p`` from :func:`stress_from_contacts`, and
    for a periodic packing it is the box stress times the box area (tension positive).
    """
    check_type("contacts", contacts, Contacts, must="be a stresscorr.Contacts")
    branch = contacts.branch_i - np.where((contacts.j >= 0)[:, None], contacts.branch_j, 0.0)
    return symmetric_part(branch, contacts.force).sum(axis=0)


def net_forces(n_particles: int, contacts: Contacts) -> np.ndarray:
    """Net contact force on each particle, shape (N, 2) (zero in mechanical equilibrium)."""
    _check_contacts(n_particles, contacts)
    total = np.zeros((n_particles, contacts.dim))
    np.add.at(total, contacts.i, contacts.force)
    pair = contacts.j >= 0
    np.add.at(total, contacts.j[pair], -contacts.force[pair])
    return total


def force_imbalance(n_particles: int, contacts: Contacts) -> np.ndarray:
    """Per-particle force-balance ratio ``|sum_c f_pc| / mean_c |f_pc|``.

    0 for a particle in mechanical equilibrium; about ``sqrt(z)`` for ``z`` contacts of
    random directions. NaN for particles without contacts.
    """
    _check_contacts(n_particles, contacts)
    net = net_forces(n_particles, contacts)
    magnitude = _norms(contacts.force)
    total = np.zeros(n_particles)
    count = np.zeros(n_particles)
    pair = contacts.j >= 0
    np.add.at(total, contacts.i, magnitude)
    np.add.at(total, contacts.j[pair], magnitude[pair])
    np.add.at(count, contacts.i, 1.0)
    np.add.at(count, contacts.j[pair], 1.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(count > 0, _norms(net) / (total / np.maximum(count, 1)), np.nan)


def scaled_disc_areas(radii: ArrayLike, total_area: float) -> np.ndarray:
    """Per-particle areas ``a_p = A r_p^2 / sum_q r_q^2``: the domain area ``A`` shared
    in proportion to the disc areas (each disc plus its share of the voids).

    The Fourier stress of the correlation estimator uses ``a_p sigma_p = sum_c
    sym(r_pc (x) f_pc)``, which does not depend on ``a_p``; the areas matter only for
    the per-particle stress values, and these make ``sum_p a_p = A`` so that the
    area-weighted mean stress is the domain stress.
    """
    r = np.asarray(radii, dtype=float)
    if r.ndim != 1 or r.size == 0 or np.any(~(r > 0)) or not np.all(np.isfinite(r)):
        raise ValueError(f"radii must be a non-empty 1D array of finite values > 0, got shape {r.shape}")
    require(np.isfinite(total_area) and total_area > 0, "total_area", total_area, must="be finite and > 0")
    return total_area * r**2 / np.sum(r**2)
