"""Force-balance projection: the nearest contact forces that put every interior particle in equilibrium.

Contact forces solved from photoelastic images are solved contact by contact and are not
balanced: the net force on an interior particle of the RigidLibrary annulus is ~0.9 of its
mean contact force. :func:`balance_contacts` replaces them by the nearest forces, on the
same contact network, under which the net force (and with ``torque=True`` the net torque)
on every *interior* particle is exactly zero.

Conventions owned here
    * **Variables.** One force vector per contact, the force on ``i`` by ``j``
      (:class:`~stresscorr.sample.Contacts`); ``j`` receives ``-f`` (Newton's third law is
      built in, not imposed). Wall contacts (``j = -1``) are variables of their particle
      only. Branch vectors, indices and the order of the contacts are kept.
    * **Constraints.** ``A f = 0`` with :func:`constraint_matrix`: for each interior
      particle ``p`` (in index order) the ``d`` components of ``sum_c s_pc f_c``
      (``s = +1`` where ``p = i``, ``-1`` where ``p = j``), then, with ``torque=True`` (2D
      only), ``sum_c b_pc x f_pc`` (``b`` the branch vector of ``p`` at ``c``, ``f_pc`` the
      force on ``p``; divided by the rms branch length so that every row is a force: the
      scaling leaves the constraint set, hence the projection, unchanged). Particles that
      are not interior (at a wall whose forces are not in the data) are unconstrained.
    * **Least squares** (``method="lsq"``): minimise ``sum_c |f_c - f0_c|^2`` subject to
      ``A f = 0``: ``f = f0 - A^T (A A^T)^+ A f0``, the orthogonal projection of ``f0``
      onto the balanced forces. ``A A^T`` (a Laplacian of the contact graph, restricted to
      the interior, with the torque blocks) is factorised sparse (SuperLU) with a ridge of
      ``1e-10`` of its mean diagonal, which preconditions conjugate gradients on
      ``A A^T y = A f0`` (a few steps make ``A f`` vanish to rounding), so that interior
      particles with no contact, clusters of interior particles touching nothing else (where
      ``A A^T`` is singular) or nearly dependent torque constraints need no special case.
    * **Huber** (``method="huber"``): iteratively reweighted least squares of the same
      constrained problem, minimising ``sum_c w_c |f_c - f0_c|^2`` with ``w_c = 1`` for a
      change ``|f_c - f0_c| <= k s`` and ``k s / |f_c - f0_c|`` above (the Huber loss of
      the per-contact change): ``f = f0 - W^-1 A^T (A W^-1 A^T)^+ A f0``. ``s`` is
      ``scale`` or ``1.4826 x`` the median change of the least-squares solution over the
      *constrained* contacts (those touching an interior particle; the others do not
      change). A few grossly wrong contacts then absorb their own error instead of
      spreading it over their neighbours. The reweighting majorises the loss (it never
      raises it) and is Anderson-accelerated, every iterate balanced exactly.
    * **What the projection changed** (:class:`BalanceResult`, relative to the rms contact
      force ``|f0|_rms``): the rms and the largest per-contact change; the contacts whose
      normal force ``fn = -f . l / |l|`` (``l = branch_i - branch_j``, ``branch_i`` for a
      wall; ``fn > 0`` repulsive, :mod:`stresscorr.stress`) turned from ``>= 0`` to
      tensile; the contacts made zero (the only contact of an interior particle: nothing
      can balance it); with a friction coefficient ``mu``, the non-tensile contacts with
      ``|f_t| > mu fn`` before and after; the rms net force on the interior particles,
      divided by the mean ``|f0|``, before and after. A force of at most ``1e-12 |f0|_rms``
      (a zeroed contact, to rounding) counts as zero: neither tensile nor slipping.
    * **Dimension.** Forces ``(M, d)`` of any dimension; torque balance in 2D only.

:func:`balance_contacts` is a function of the contacts, the number of particles and the
interior mask alone (no pipeline state): the force-network-ensemble null calls it on
random forces on the measured network. :func:`balance_sample` applies it to a
:class:`~stresscorr.Sample` (stress recomputed, ``metadata["balance"]``), with the interior
of :func:`interior_particles`; :func:`balance_frames` to the frames of ``[data] balance``
(:func:`stresscorr.pipeline.load_data_frames`), with the record of ``summary.json``
(``data_balance``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Literal, Sequence

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import splu

from .sample import Contacts, Sample
from .screening import emit, sample_label
from .stress import stress_from_contacts
from .validation import check_choice, check_flag, check_integer, check_type, require, to_float

__all__ = ["BALANCE_METHODS", "BalanceResult", "balance_contacts", "balance_frames", "balance_sample",
           "constraint_matrix", "interior_particles"]

#: The methods of :func:`balance_contacts` (``[data] balance`` takes these and ``"none"``).
BALANCE_METHODS = ("lsq", "huber")
Method = Literal["lsq", "huber"]

#: 1.4826 x median |x| is the standard deviation of a Gaussian ``x`` (the MAD's consistency factor).
_MAD_TO_SIGMA = 1.4826
#: Ridge of the normal matrix, relative to its mean diagonal (a preconditioner only: module docstring).
_RIDGE = 1e-10
#: Conjugate-gradient steps of one projection at most.
_MAX_STEPS = 50
#: Huber reweightings remembered by the Anderson mixing.
_ANDERSON = 5


# ---------------------------------------------------------------------------- the constraints
def _check_network(contacts: Contacts, n_particles: int, interior: Any) -> np.ndarray:
    check_type("contacts", contacts, Contacts, must="be a stresscorr.Contacts")
    n = check_integer("n_particles", n_particles, minimum=1)
    if len(contacts) and max(int(contacts.i.max()), int(contacts.j.max())) >= n:
        raise ValueError(f"a contact refers to particle {max(int(contacts.i.max()), int(contacts.j.max()))}, "
                         f"but n_particles = {n}")
    mask = np.asarray(interior)
    if mask.dtype != bool or mask.shape != (n,):
        raise ValueError(f"interior must be a boolean array of shape ({n},), got {mask.dtype} {mask.shape}")
    return mask


def _branch_scale(contacts: Contacts) -> float:
    """The rms branch length (1 if there is none): the length that turns a torque row into a force."""
    pair = contacts.j >= 0
    lengths = np.concatenate([np.sum(contacts.branch_i**2, axis=1), np.sum(contacts.branch_j[pair] ** 2, axis=1)])
    scale = float(np.sqrt(np.mean(lengths))) if lengths.size else 0.0
    return scale if scale > 0 else 1.0


def constraint_matrix(contacts: Contacts, n_particles: int, interior: Any, *, torque: bool = False) -> sp.csr_matrix:
    """The sparse matrix ``A`` of the balance constraints ``A f = 0`` (module docstring).

    Columns: ``c d + a``, component ``a`` of the force on ``i`` at contact ``c``
    (``contacts.force.ravel()``). Rows: ``k d + a`` for the ``k``-th interior particle
    (in index order), component ``a`` of its net force; with ``torque`` (2D), then row
    ``d n_interior + k``, its net torque divided by the rms branch length.
    """
    mask = _check_network(contacts, n_particles, interior)
    d = contacts.dim
    torque = check_flag("torque", torque)
    if torque and d != 2:
        raise ValueError(f"torque balance is implemented for 2D contacts only (a scalar torque per particle); "
                         f"these contacts are {d}D: use torque=False")
    m = len(contacts)
    row_of = np.cumsum(mask) - 1  # interior particle -> its block
    n_int = int(mask.sum())
    i, j = contacts.i, contacts.j
    on_i = mask[i]
    on_j = (j >= 0) & mask[np.maximum(j, 0)]
    rows, cols, vals = [], [], []
    c = np.arange(m)
    for a in range(d):
        rows += [row_of[i[on_i]] * d + a, row_of[j[on_j]] * d + a]
        cols += [c[on_i] * d + a, c[on_j] * d + a]
        vals += [np.ones(int(on_i.sum())), -np.ones(int(on_j.sum()))]
    n_rows = d * n_int
    if torque:
        length = _branch_scale(contacts)
        bi, bj = contacts.branch_i / length, contacts.branch_j / length
        base = d * n_int
        # b x f = b_x f_y - b_y f_x on i; on j the force is -f at b_j
        rows += [base + row_of[i[on_i]]] * 2 + [base + row_of[j[on_j]]] * 2
        cols += [c[on_i] * d, c[on_i] * d + 1, c[on_j] * d, c[on_j] * d + 1]
        vals += [-bi[on_i, 1], bi[on_i, 0], bj[on_j, 1], -bj[on_j, 0]]
        n_rows += n_int
    return sp.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n_rows, d * m)
    )


class _Projection:
    """``x -> x - V A^T (A V A^T)^+ A x``, ``V`` a positive diagonal: the ``V^-1``-weighted
    projection onto ``A x = 0`` (module docstring).

    ``M = A V A^T`` is factorised once with a small ridge, and the consistent system
    ``M y = A x`` is solved by conjugate gradients with that factorisation as the
    preconditioner: the preconditioned spectrum is ``lambda / (lambda + ridge)``, 1 but for
    the few (near-)singular directions, so a handful of steps make ``A x`` vanish to rounding
    where plain refinement would stall (a torque constraint nearly dependent on the force
    constraints).
    """

    def __init__(self, A: sp.csr_matrix, variance: np.ndarray) -> None:
        self.A = A
        self.At = A.T.tocsr()
        self.variance = variance
        normal = (A @ sp.diags(variance) @ self.At).tocsc()
        diagonal = normal.diagonal()
        ridge = _RIDGE * float(diagonal[diagonal > 0].mean()) if np.any(diagonal > 0) else 1.0
        self.lu = splu((normal + ridge * sp.identity(normal.shape[0], format="csc")).tocsc(),
                       permc_spec="MMD_AT_PLUS_A")

    def __call__(self, x: np.ndarray, goal: float) -> np.ndarray:
        """Project ``x``: conjugate-gradient steps until ``max |A x| <= goal`` or rounding stops them
        (the best iterate is returned: once at rounding level, CG on a singular system breaks down)."""
        residual = self.A @ x  # the residual of M y = A x is A x_new: the constraint itself
        size = float(np.abs(residual).max()) if residual.size else 0.0
        best, best_x, stalled = size, x, 0
        if size <= goal:
            return x
        z = self.lu.solve(residual)
        direction, rz = z, float(residual @ z)
        for _ in range(_MAX_STEPS):
            step = self.variance * (self.At @ direction)
            curvature = float(direction @ (self.A @ step))
            if not (curvature > 0 and rz > 0):
                break
            x = x - (rz / curvature) * step
            residual = self.A @ x
            size = float(np.abs(residual).max())
            if size < best:
                stalled = stalled + 1 if size > 0.5 * best else 0
                best, best_x = size, x
            else:
                stalled += 1
            if best <= goal or stalled >= 3:  # done, or at rounding level
                break
            z = self.lu.solve(residual)
            rz_new = float(residual @ z)
            direction, rz = z + (rz_new / rz) * direction, rz_new
        return best_x


def _huber(A: sp.csr_matrix, x0: np.ndarray, x: np.ndarray, d: int, threshold: float, *, goal: float, tol: float,
           max_iter: int) -> tuple[np.ndarray, int, bool]:
    """Huber-weighted projection of ``x0`` from the start ``x``: ``(x, solves, converged)``.

    The reweighting ``x -> G(x)`` (weights ``min(1, threshold / |x_c - x0_c|)``, then the
    weighted projection of ``x0``) is a majorise-minimise step: it never raises the Huber
    loss, but converges linearly, slowly where many contacts sit near the threshold. It is
    accelerated by Anderson mixing of the last :data:`_ANDERSON` steps; the mixture is an
    affine combination of projections, so it is balanced exactly too, and it is kept only
    if its loss is lower than the plain step's (else the history restarts). Converged when
    one reweighting moves no component by more than ``tol``.
    """
    m = x0.size // d

    def change(v: np.ndarray) -> np.ndarray:
        return np.sqrt(np.sum((v - x0).reshape(m, d) ** 2, axis=1))

    def loss(v: np.ndarray) -> float:
        r = change(v)
        return float(np.sum(np.where(r <= threshold, 0.5 * r**2, threshold * r - 0.5 * threshold**2)))

    images: list[np.ndarray] = []
    steps: list[np.ndarray] = []
    for solves in range(1, max_iter + 1):
        ratio = change(x) / threshold
        weight = np.where(ratio > 1, 1.0 / np.where(ratio > 1, ratio, 1.0), 1.0)
        image = _Projection(A, np.repeat(1.0 / weight, d))(x0, goal)
        step = image - x
        if float(np.abs(step).max()) <= tol:
            return image, solves, True
        images, steps = (images + [image])[-_ANDERSON - 1:], (steps + [step])[-_ANDERSON - 1:]
        x = image
        if len(steps) > 1:
            d_steps = np.diff(np.array(steps), axis=0).T
            d_images = np.diff(np.array(images), axis=0).T
            gamma = np.linalg.lstsq(d_steps, step, rcond=None)[0]
            mixed = image - d_images @ gamma
            if loss(mixed) < loss(image):
                x = mixed
            else:
                images, steps = images[-1:], steps[-1:]
    return x, max_iter, False


# ---------------------------------------------------------------------------- the result
def _normal_directions(contacts: Contacts) -> tuple[np.ndarray, np.ndarray]:
    """Unit normals ``l / |l|`` (``l = branch_i - branch_j``; ``branch_i`` at a wall) and where ``|l| > 0``."""
    pair = (contacts.j >= 0)[:, None]
    branch = contacts.branch_i - np.where(pair, contacts.branch_j, 0.0)
    length = np.sqrt(np.sum(branch**2, axis=1))
    ok = length > 0
    return branch / np.where(ok, length, 1.0)[:, None], ok


def _normal_tangential(force: np.ndarray, normals: np.ndarray, ok: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``fn`` (> 0 repulsive) and ``|f_t|`` of each contact (0 where the normal is undefined)."""
    along = np.einsum("ij,ij->i", force, normals)
    tangential = np.sqrt(np.maximum(np.sum(force**2, axis=1) - along**2, 0.0))
    return np.where(ok, -along, 0.0), np.where(ok, tangential, 0.0)


def _net(n_particles: int, contacts: Contacts, force: np.ndarray) -> np.ndarray:
    total = np.zeros((n_particles, force.shape[1]))
    np.add.at(total, contacts.i, force)
    pair = contacts.j >= 0
    np.add.at(total, contacts.j[pair], -force[pair])
    return total


@dataclass(frozen=True, eq=False)
class BalanceResult:
    """The balanced contacts and what the projection changed (module docstring).

    Attributes
    ----------
    contacts : Contacts
        The same contacts (indices, branch vectors, order) with the balanced forces.
    method : str
        ``"lsq"`` or ``"huber"``.
    torque : bool
        Whether the torques were balanced too.
    rms_relative_change, max_relative_change : float
        ``rms_c |f_c - f0_c|`` and ``max_c |f_c - f0_c|``, over ``rms_c |f0_c|``.
    n_turned_tensile : int
        Contacts with ``fn >= 0`` before and ``fn < 0`` after.
    n_zeroed : int
        Contacts whose force the projection made zero: the only contact of an interior
        particle (nothing can balance it).
    mu : float or None
        The friction coefficient of the slip counts.
    n_slipping_before, n_slipping_after : int or None
        Non-tensile contacts with ``|f_t| > mu fn`` (None without ``mu``).
    residual_before, residual_after : float
        rms over the interior particles of the net force, over the mean ``|f0|``.
    scale : float or None
        Huber's scale ``s`` of the per-contact change (None for lsq).
    iterations : int
        Weighted projections solved (1 for lsq; 1 + the reweightings for huber).
    converged : bool
        Huber's reweighting converged within ``max_iter`` (always True for lsq).
    n_contacts, n_interior, n_constrained : int
        Contacts, interior particles, contacts that touch an interior particle.
    """

    contacts: Contacts
    method: str
    torque: bool
    rms_relative_change: float
    max_relative_change: float
    n_turned_tensile: int
    n_zeroed: int
    mu: float | None
    n_slipping_before: int | None
    n_slipping_after: int | None
    residual_before: float
    residual_after: float
    scale: float | None
    iterations: int
    converged: bool
    n_contacts: int
    n_interior: int
    n_constrained: int

    def to_dict(self) -> dict[str, Any]:
        """Every attribute but the contacts, as JSON values (``summary.json``)."""
        return {
            "method": self.method,
            "torque": self.torque,
            "n_contacts": self.n_contacts,
            "n_interior": self.n_interior,
            "n_constrained": self.n_constrained,
            "rms_relative_change": self.rms_relative_change,
            "max_relative_change": self.max_relative_change,
            "n_turned_tensile": self.n_turned_tensile,
            "n_zeroed": self.n_zeroed,
            "mu": self.mu,
            "n_slipping_before": self.n_slipping_before,
            "n_slipping_after": self.n_slipping_after,
            "residual_before": self.residual_before,
            "residual_after": self.residual_after,
            "scale": self.scale,
            "iterations": self.iterations,
            "converged": self.converged,
        }


# ---------------------------------------------------------------------------- the projection
def balance_contacts(
    contacts: Contacts,
    n_particles: int,
    interior: Any,
    *,
    method: Method = "lsq",
    torque: bool = False,
    scale: float | None = None,
    huber_k: float = 1.345,
    max_iter: int = 50,
    tol: float = 1e-6,
    mu: float | None = None,
) -> BalanceResult:
    """The nearest contact forces under which every interior particle is in equilibrium.

    Parameters
    ----------
    contacts : Contacts
        The measured network and forces ``f0`` (force on ``i`` by ``j``).
    n_particles : int
        ``N``, the number of particles the indices refer to.
    interior : array_like of bool, shape (N,)
        The particles whose net force (and torque) must vanish; the others (whose wall
        forces are not in the data) are unconstrained.
    method : {"lsq", "huber"}
        Least squares, or Huber-weighted least squares of the per-contact change (module
        docstring).
    torque : bool
        Balance the torques of the interior particles too (2D only).
    scale : float, optional
        Huber's scale ``s`` of the change (force units); default ``1.4826 x`` the median
        change of the least-squares solution over the constrained contacts.
    huber_k : float
        Huber's threshold in units of ``s``.
    max_iter : int
        Reweightings at most (huber).
    tol : float
        Huber stops when one reweighting moves no force component by more than
        ``tol x rms |f0|`` (Anderson-accelerated: 15-26 reweightings on the annulus frames
        at the default). The constraints hold to rounding whatever ``tol``.
    mu : float, optional
        Friction coefficient of the slip counts of the result.

    Returns
    -------
    BalanceResult

    Raises
    ------
    ValueError
        For an unknown method, ``torque=True`` on 3D contacts, a bad interior mask or a
        parameter out of range.
    """
    mask = _check_network(contacts, n_particles, interior)
    check_choice("method", method, BALANCE_METHODS)
    torque = check_flag("torque", torque)
    if scale is not None:
        scale = to_float("scale", scale, must="be a number > 0 or None")
        require(np.isfinite(scale) and scale > 0, "scale", scale, must="be a finite number > 0 or None")
    huber_k = to_float("huber_k", huber_k, must="be a number > 0")
    require(np.isfinite(huber_k) and huber_k > 0, "huber_k", huber_k, must="be a finite number > 0")
    max_iter = check_integer("max_iter", max_iter, minimum=1)
    tol = to_float("tol", tol, must="be a number > 0")
    require(np.isfinite(tol) and tol > 0, "tol", tol, must="be a finite number > 0")
    if mu is not None:
        mu = to_float("mu", mu, must="be a number >= 0 or None")
        require(np.isfinite(mu) and mu >= 0, "mu", mu, must="be a finite number >= 0 or None")

    A = constraint_matrix(contacts, n_particles, mask, torque=torque)
    d, m = contacts.dim, len(contacts)
    f0 = np.asarray(contacts.force, dtype=float)
    magnitude0 = np.sqrt(np.sum(f0**2, axis=1))
    rms0 = float(np.sqrt(np.mean(magnitude0**2))) if m else 0.0
    force_scale = rms0 if rms0 > 0 else 1.0
    x0 = f0.ravel()
    constrained = mask[contacts.i] | ((contacts.j >= 0) & mask[np.maximum(contacts.j, 0)])
    goal = 1e-15 * force_scale * max(1, m) ** 0.5

    x = _Projection(A, np.ones(d * m))(x0, goal) if A.shape[0] else x0.copy()
    iterations, converged, huber_scale = 1, True, None
    if method == "huber" and A.shape[0]:
        change = np.sqrt(np.sum((x - x0).reshape(m, d) ** 2, axis=1))
        huber_scale = float(scale) if scale is not None else (
            _MAD_TO_SIGMA * float(np.median(change[constrained])) if constrained.any() else 0.0)
        if huber_scale > 0:
            x, solves, converged = _huber(A, x0, x, d, huber_k * huber_scale, goal=goal, tol=tol * force_scale,
                                          max_iter=max_iter)
            iterations += solves
    force = x.reshape(m, d)
    balanced = Contacts(contacts.i, contacts.j, force, contacts.branch_i, contacts.branch_j)

    change = np.sqrt(np.sum((force - f0) ** 2, axis=1))
    normals, ok = _normal_directions(contacts)
    fn0, ft0 = _normal_tangential(f0, normals, ok)
    fn1, ft1 = _normal_tangential(force, normals, ok)
    mean0 = float(magnitude0.mean()) if m else 0.0

    def residual(values: np.ndarray) -> float:
        if not mask.any() or mean0 == 0:
            return 0.0
        net = _net(n_particles, contacts, values)[mask]
        return float(np.sqrt(np.mean(np.sum(net**2, axis=1)))) / mean0

    # A force at rounding level (|f| <= 1e-12 |f0|_rms: a contact the balance zeroes) has no sign.
    zero = 1e-12 * force_scale
    nonzero0, nonzero1 = magnitude0 > zero, np.sqrt(np.sum(force**2, axis=1)) > zero

    def slipping(fn: np.ndarray, ft: np.ndarray, nonzero: np.ndarray) -> int | None:
        return None if mu is None else int(np.sum(nonzero & (fn >= 0) & (ft > mu * fn)))

    return BalanceResult(
        contacts=balanced,
        method=method,
        torque=torque,
        rms_relative_change=float(np.sqrt(np.mean(change**2))) / force_scale if m else 0.0,
        max_relative_change=float(change.max()) / force_scale if m else 0.0,
        n_turned_tensile=int(np.sum(((fn0 >= 0) | ~nonzero0) & (fn1 < 0) & nonzero1)),
        n_zeroed=int(np.sum(nonzero0 & ~nonzero1)),
        mu=mu,
        n_slipping_before=slipping(fn0, ft0, nonzero0),
        n_slipping_after=slipping(fn1, ft1, nonzero1),
        residual_before=residual(f0),
        residual_after=residual(force),
        scale=huber_scale,
        iterations=iterations,
        converged=converged,
        n_contacts=m,
        n_interior=int(mask.sum()),
        n_constrained=int(constrained.sum()),
    )


# ---------------------------------------------------------------------------- samples
def interior_particles(sample: Sample) -> tuple[np.ndarray, str]:
    """The particles whose every contact force is in the data, and the rule that chose them.

    * a periodic sample: every particle;
    * the reader's edge flags (``metadata["edge_flags"]``, PeGS: 0 interior): the
      particles flagged 0;
    * else a bounded sample: the particles whose surface is at least one mean radius from
      the walls of ``metadata["domain"]`` (the bounding box without one), by
      :func:`stresscorr.domains.interior_mask` (one spacing when the radii are unknown).
    """
    check_type("sample", sample, Sample, must="be a stresscorr.Sample")
    n = sample.n_particles
    if sample.periodic:
        return np.ones(n, dtype=bool), "every particle (periodic)"
    flags = sample.metadata.get("edge_flags")
    if flags is not None and len(flags) == n:
        return np.asarray(flags) == 0, "edge flag 0"
    from .domains import Rectangle, domain_from_description, interior_mask

    description = sample.metadata.get("domain")
    if description is not None:
        domain = domain_from_description(description)
    else:
        lo = np.asarray(sample.origin)
        hi = lo + np.asarray(sample.box)
        domain = Rectangle(lo[0], lo[1], hi[0], hi[1])
    if sample.radii is None:
        return interior_mask(sample.positions, domain, margin=sample.spacing), "one spacing from the walls"
    margin = float(np.mean(sample.radii))
    return (interior_mask(sample.positions, domain, margin=margin, radii=sample.radii),
            "surface one mean radius from the walls")


def balance_sample(sample: Sample, method: Method = "lsq", *, torque: bool = False, **options: Any) -> Sample:
    """``sample`` with its contact forces balanced (:func:`balance_contacts`) on :func:`interior_particles`.

    The stress is recomputed from the balanced contacts with the same areas when it was the
    contacts' stress (as the readers of contact data compute it); any other stress (read
    from a file) has the change of the contacts' stress added, which is the same by
    linearity. ``metadata["balance"]`` holds :meth:`BalanceResult.to_dict` and the rule of
    the interior. A sample without contacts (or with none) is returned as it is.
    """
    check_type("sample", sample, Sample, must="be a stresscorr.Sample")
    c = sample.contacts
    if c is None or len(c) == 0:
        return sample
    interior, rule = interior_particles(sample)
    result = balance_contacts(c, sample.n_particles, interior, method=method, torque=torque, **options)
    n = sample.n_particles
    before = stress_from_contacts(n, c, sample.areas)
    after = stress_from_contacts(n, result.contacts, sample.areas)
    scale = float(np.abs(sample.stress).max())
    if np.allclose(sample.stress, before, rtol=1e-9, atol=1e-12 * scale):
        stress = after
    else:
        stress = sample.stress + (after - before)
    record = dict(result.to_dict(), interior=rule)
    return sample.replace(stress=stress, contacts=result.contacts, metadata=dict(sample.metadata, balance=record))


def balance_frames(
    samples: Sequence[Sample],
    method: Method = "lsq",
    *,
    torque: bool = False,
    log: Callable[[str], None] | None = None,
    where: str = "[data] balance",
) -> tuple[list[Sample], dict[str, Any]]:
    """Every sample with contacts balanced (:func:`balance_sample`), and the record of ``summary.json``.

    The record (``data_balance``) is ``{"method", "torque", "frames": [...], "totals": {...}}``:
    per balanced frame its label (:func:`stresscorr.screening.sample_label`), the file's
    own ``frame`` label when it has one, and :meth:`BalanceResult.to_dict` with the rule of
    the interior; the totals are the frames and contacts balanced, the contacts turned
    tensile and zeroed, the mean rms relative change, the largest relative change, the mean residual
    before and the largest after, and the frames whose Huber reweighting did not converge
    (said in a warning to ``log``). ``log`` also receives one line saying what was done.
    """
    check_choice("method", method, BALANCE_METHODS)
    out, frames = [], []
    for position, sample in enumerate(samples):
        balanced = balance_sample(sample, method, torque=torque)
        if balanced is not sample:
            entry = {"label": sample_label(sample, position)}
            if "frame" in sample.metadata:
                entry["frame"] = sample.metadata["frame"]
            frames.append({**entry, **balanced.metadata["balance"]})
        out.append(balanced)
    totals = {
        "n_frames": len(frames),
        "n_contacts": int(sum(f["n_contacts"] for f in frames)),
        "n_turned_tensile": int(sum(f["n_turned_tensile"] for f in frames)),
        "n_zeroed": int(sum(f["n_zeroed"] for f in frames)),
        "rms_relative_change_mean": float(np.mean([f["rms_relative_change"] for f in frames])) if frames else None,
        "max_relative_change": max((f["max_relative_change"] for f in frames), default=None),
        "residual_before_mean": float(np.mean([f["residual_before"] for f in frames])) if frames else None,
        "residual_after_max": max((f["residual_after"] for f in frames), default=None),
        "n_not_converged": int(sum(not f["converged"] for f in frames)),
    }
    if frames and log is not None:
        log(f"stresscorr: {where} = {method!r}{' (with torques)' if torque else ''}: the contact forces of "
            f"{len(frames)} frame(s) balanced on their interior particles; rms change "
            f"{totals['rms_relative_change_mean']:.3g} of the rms force (mean over frames), "
            f"{totals['n_turned_tensile']} contact(s) turned tensile, net force on an interior particle "
            f"{totals['residual_before_mean']:.3g} -> {totals['residual_after_max']:.1e} of the mean force")
    stuck = [f["label"] for f in frames if not f["converged"]]
    if stuck:
        emit(f"{where} = 'huber': the reweighting did not converge in {len(stuck)} frame(s) ({', '.join(stuck)}); "
             "their forces are balanced but not the Huber minimiser", log)
    return out, {"method": method, "torque": bool(torque), "frames": frames, "totals": totals}
