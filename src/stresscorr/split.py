r"""The force-balanced / unbalanced split of measured correlations per ``|q|`` shell, and its ceiling.

At each mode ``q`` the measured covariance of the stress, in the orthonormal (Mandel) components
``C^M = W C W``, has the trace ``T = tr C^M`` (the total power) and the force-balanced part

.. math::  E(q) = \mathrm{tr}\,(\Pi(q)\, C^M(q)), \qquad B = T - E,

with ``Pi(q)`` the projector onto the stresses with ``q_i sigma_ij(q) = 0``
(:func:`stresscorr.theory.predictions.balanced_projector`: the Airy direction in 2D, the
three-dimensional transverse space in 3D). ``B`` is the power of the force density: a balanced
(frozen, Airy) field has ``E/T = 1``, a longitudinal (thermal, sound-wave) one ``E/T`` near 0,
white noise of isotropic covariance ``1/3`` in 2D and ``1/2`` in 3D (the ranks over the
component counts). Shells ``lo < |q| a <= hi`` of width :data:`SHELL_WIDTH` (one of each pair
``q, -q``) up to :data:`QA_MAX`, or the grid's reach; per shell ``E`` and ``B`` are the means per
mode, ``E/T`` the ratio of the ensemble sums, with a jackknife error over samples.

The geometry's ceiling
----------------------
A bounded domain, a window, a mask and the particles' own discreteness leak part of a perfectly
balanced field into ``B``: its measured ``E/T`` is below 1. The ceiling is that ``E/T``, from the
positions, areas and the domain alone (no force of the data enters it): every frame's particles
carry random, exactly balanced forces on their own network (:class:`BalancedNetwork`), whose
per-particle stress the same estimator (window, mean, band) measures like the data.

* The network is the Delaunay triangulation of the positions (periodic images across the faces
  of a periodic cell), without the simplices that have an edge longer than
  :data:`LONG_EDGE` times the median edge (holes, concave boundaries, slivers on the hull):
  parameter-free, rigid, about ``d(d+1)`` neighbours per particle.
* The forces are central (one tension per edge, ``f = t l / |l|``), Gaussian, and projected in
  least squares onto zero net force on every particle that is not on the network's boundary
  (the faces that belong to one simplex; none in a periodic cell):
  :func:`stresscorr.balance.constraint_matrix`'s constraints on the tensions. The particles on
  the boundary carry the unbalanced forces that the walls, or the particles cut off by a mask,
  exert on a real sample. Central forces carry no torque, so the stress is symmetric and its
  divergence is the net force: a continuum field sampled at the particles would instead add the
  sampling's white, unbalanced noise, which discrete force balance does not have.
* The stress is the data's own contact formula, ``sigma_p = (1/a_p) sum_c sym(b_pc f_pc)``
  with the branch to the edge's midpoint (:func:`stresscorr.stress.stress_from_contacts`).

In a periodic cell the ceiling is 1 to 1e-3 up to ``|q| a = 1`` and falls at larger ``|q| a``,
where the particle sum's divergence ``2 (q.b) cos(q.b)`` departs from the exact ``2 sin(q.b)`` of
the force balance (``b`` half a bond); in a bounded domain it is lower at small ``|q| a`` too,
by the power the boundary's forces put into ``B``.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations
from typing import Any

import numpy as np
import scipy.sparse as sp
from scipy.sparse.linalg import LinearOperator, cg
from scipy.spatial import Delaunay

from .balance import constraint_matrix
from .reduction import one_of_each_pair, wavenumber
from .resampling import jackknife_error
from .sample import Contacts, Sample
from .stress import stress_from_contacts
from .theory.notation import notation
from .theory.predictions import balanced_projector

__all__ = ["QA_MAX", "SHELL_WIDTH", "BalancedNetwork", "ForceSplit", "balanced_field", "force_split", "shell_modes", "split_values"]

#: Width of the shells in ``|q| a`` (the issue asks no wider than 0.5; the amplitude shells use 0.25 too).
SHELL_WIDTH = 0.25
#: The largest ``|q| a`` the shells reach (continuum elasticity is of ``q a`` well below ``2 pi``).
QA_MAX = 3.0


def shell_modes(q: np.ndarray, spacing: float, *, width: float = SHELL_WIDTH,
                qa_max: float = QA_MAX) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(modes, shell, edges)``: flat grid indices of one of each pair ``q, -q`` with ``0 < |q| a <=
    hi``, the shell of each, and the shell edges (up to ``qa_max`` or the grid's reach along every axis)."""
    q = np.asarray(q, dtype=float)
    qa = wavenumber(q) * spacing
    reach = min(float(np.max(np.abs(q[..., k]))) for k in range(q.shape[-1])) * spacing
    edges = np.arange(0.0, min(qa_max, reach) + 1e-9, width)
    keep = one_of_each_pair(q, 1e-12 * float(np.max(wavenumber(q)))) & (qa > 0) & (qa <= edges[-1])
    modes = np.flatnonzero(keep)
    shell = np.minimum(np.searchsorted(edges, qa.reshape(-1)[modes], side="left") - 1, edges.size - 2)
    return modes, shell, edges


def split_values(values: np.ndarray, q_modes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(E, T)`` per mode of stored correlations ``values`` ``(..., n_modes, n_corr)`` at ``q_modes``."""
    dim = q_modes.shape[-1]
    nt = notation(dim)
    w = nt.mandel_weights
    n = nt.n_components
    C = np.zeros(values.shape[:-1] + (n, n))
    for k, (a, b) in enumerate(nt.correlation_pairs):
        C[..., a, b] = C[..., b, a] = values[..., k] * w[a] * w[b]
    Pi = balanced_projector(q_modes)
    return np.einsum("...ij,...ji->...", Pi, C), np.trace(C, axis1=-2, axis2=-1)


def shell_sums(values: np.ndarray, q_modes: np.ndarray, shell: np.ndarray, n_shells: int) -> np.ndarray:
    """Sums over each shell's modes of ``E`` and ``T``, ``(n_shells, 2)``."""
    E, T = split_values(values, q_modes)
    return np.stack([np.bincount(shell, weights=E, minlength=n_shells),
                     np.bincount(shell, weights=T, minlength=n_shells)], axis=-1)


#: Simplices with an edge longer than this many median edges are not part of the network.
LONG_EDGE = 2.5


#: Relative residual of the conjugate-gradient projection (E/T is wanted to ~1e-3).
PROJECTION_RTOL = 1e-10


class BalancedNetwork:
    """Random, exactly balanced central forces on the Delaunay network of a sample's particles
    (module docstring); :meth:`draw` is a new field.

    The projection ``t = t0 - A^T (A A^T)^+ A t0`` solves ``A A^T y = A t0`` by conjugate gradients
    with a Jacobi preconditioner (``A A^T`` is a Laplacian of the network, singular only along its
    rigid motions, where the right-hand side has no part): a factorisation, exact in 2D, costs
    minutes for 10^4 spheres in 3D, the iteration a second. The net force left is
    :data:`PROJECTION_RTOL` of ``|A t0|``.
    """

    def __init__(self, sample: Sample):
        self.sample = sample
        i, j, vectors, interior = _delaunay_network(sample)
        self.n_edges = i.size
        self.interior = interior
        length = np.sqrt(np.sum(vectors**2, axis=1))
        unit = vectors / length[:, None]
        d = sample.dim
        contacts = Contacts(i, j, unit, 0.5 * vectors, -0.5 * vectors)
        self._unit, self._i, self._j, self._half = unit, i, j, 0.5 * vectors
        m = i.size
        # the constraints on the tensions: A acting on the central forces t l / |l|
        embed = sp.csr_matrix((unit.ravel(), (np.arange(m * d), np.repeat(np.arange(m), d))), shape=(m * d, m))
        self._A = (constraint_matrix(contacts, sample.n_particles, interior) @ embed).tocsr()
        self._At = self._A.T.tocsr()
        normal = (self._A @ self._At).tocsr()
        diagonal = normal.diagonal()
        inverse = np.where(diagonal > 0, 1.0 / np.where(diagonal > 0, diagonal, 1.0), 0.0)
        self._normal = normal
        self._jacobi = LinearOperator(normal.shape, matvec=lambda x: inverse * x, dtype=float)

    def draw_contacts(self, rng: np.random.Generator) -> Contacts:
        """One random balanced set of central forces on the network (Gaussian tensions, projected)."""
        t0 = rng.normal(size=self.n_edges)
        y, _ = cg(self._normal, self._A @ t0, rtol=PROJECTION_RTOL, atol=0.0, maxiter=20 * self._normal.shape[0] + 100,
                  M=self._jacobi)
        t = t0 - self._At @ y
        return Contacts(self._i, self._j, t[:, None] * self._unit, self._half, -self._half)

    def draw(self, rng: np.random.Generator) -> Sample:
        """The sample with the per-particle stress of one draw of :meth:`draw_contacts`."""
        stress = stress_from_contacts(self.sample.n_particles, self.draw_contacts(rng), self.sample.areas)
        return self.sample.replace(stress=stress, contacts=None)


def balanced_field(sample: Sample, rng: np.random.Generator) -> Sample:
    """The sample with a random, exactly balanced stress field at its particles (one draw of
    :class:`BalancedNetwork`)."""
    return BalancedNetwork(sample).draw(rng)


def _delaunay_network(sample: Sample) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(i, j, vectors, interior)``: the edges of the network (``vectors`` from ``i`` to ``j``,
    minimum image) and the particles not on its boundary (module docstring)."""
    pos = np.asarray(sample.positions, dtype=float)
    n, d = pos.shape
    if n < d + 2:
        raise ValueError(f"the ceiling's network needs at least {d + 2} particles, got {n}")
    pairs = list(combinations(range(d + 1), 2))
    if sample.periodic:
        cell = sample.cell
        frac = cell.fractional(pos) % 1.0
        margin = 3.0 * sample.spacing / np.asarray(cell.heights)
        points, index = [cell.cartesian(frac)], [np.arange(n)]
        for shift in np.array(np.meshgrid(*[[-1, 0, 1]] * d, indexing="ij")).reshape(d, -1).T:
            if not shift.any():
                continue
            near = np.all((shift == 0) | ((shift == 1) & (frac < margin)) | ((shift == -1) & (frac > 1 - margin)), axis=1)
            points.append(cell.cartesian(frac[near] + shift))
            index.append(np.flatnonzero(near))
        pts, idx = np.concatenate(points), np.concatenate(index)
        simplices = Delaunay(pts).simplices
        simplices = simplices[np.any(simplices < n, axis=1)]
    else:
        pts, idx = pos, np.arange(n)
        simplices = Delaunay(pts).simplices
    lengths = np.stack([np.linalg.norm(pts[simplices[:, a]] - pts[simplices[:, b]], axis=1) for a, b in pairs], axis=1)
    simplices = simplices[np.all(lengths <= LONG_EDGE * np.median(lengths), axis=1)]
    edges = np.concatenate([simplices[:, [a, b]] for a, b in pairs])
    if sample.periodic:
        edges = edges[edges[:, 0] < n]  # an image edge is the same bond seen from its other end
        vectors = pts[edges[:, 1]] - pts[edges[:, 0]]
        i, j = idx[edges[:, 0]], idx[edges[:, 1]]
        # one bond per unordered pair and separation (the images of one edge, counted twice)
        swap = i > j
        key_i, key_j = np.where(swap, j, i), np.where(swap, i, j)
        key_v = np.round(np.where(swap[:, None], -vectors, vectors) / sample.spacing, 6)
        _, first = np.unique(np.column_stack([key_i, key_j, key_v]), axis=0, return_index=True)
        i, j, vectors = i[first], j[first], vectors[first]
        interior = np.ones(n, dtype=bool)
    else:
        edges = np.unique(np.sort(edges, axis=1), axis=0)
        i, j = edges[:, 0], edges[:, 1]
        vectors = pts[j] - pts[i]
        faces = np.concatenate([np.sort(np.delete(simplices, k, axis=1), axis=1) for k in range(d + 1)])
        unique, count = np.unique(faces, axis=0, return_counts=True)
        interior = np.zeros(n, dtype=bool)
        interior[np.unique(simplices)] = True
        interior[np.unique(unique[count == 1])] = False
    return i, j, vectors, interior


@dataclass(frozen=True)
class ForceSplit:
    """``E``, ``B`` and ``E/T`` per shell, with the ceiling (module docstring)."""

    edges: np.ndarray
    counts: np.ndarray
    E: np.ndarray
    B: np.ndarray
    ratio: np.ndarray
    ratio_stderr: np.ndarray
    ceiling: np.ndarray
    band: tuple[float, float]
    #: ``E/T`` per shell of the force-network-ensemble draws (random balanced forces on the
    #: measured network, :mod:`stresscorr.fne`), pooled over draws and samples; None without them.
    fne: np.ndarray | None = None

    def _in_band(self) -> np.ndarray:
        centres = 0.5 * (self.edges[:-1] + self.edges[1:])
        return (centres > self.band[0]) & (centres <= self.band[1]) & (self.counts > 0)

    @property
    def band_ratio(self) -> float:
        """``E/T`` over the shells of the fitted band (their sums' ratio)."""
        inside = self._in_band()
        if not inside.any():
            return float("nan")
        return float(np.sum(self.E[inside] * self.counts[inside]) / np.sum((self.E + self.B)[inside] * self.counts[inside]))

    @property
    def band_ceiling(self) -> float:
        inside = self._in_band()
        return float(np.mean(self.ceiling[inside])) if inside.any() else float("nan")

    def to_dict(self) -> dict[str, Any]:
        """``summary.json``'s ``eb``."""
        fne = self.fne if self.fne is not None else np.full(self.ratio.shape, np.nan)
        shells = [{"qa_low": float(lo), "qa_high": float(hi), "n_modes": int(c), "E": float(e), "B": float(b),
                   "E_over_T": float(r), "E_over_T_stderr": float(s), "ceiling": float(cl),
                   **({"E_over_T_fne": float(f)} if self.fne is not None else {})}
                  for lo, hi, c, e, b, r, s, cl, f in zip(self.edges[:-1], self.edges[1:], self.counts, self.E, self.B,
                                                          self.ratio, self.ratio_stderr, self.ceiling, fne) if c > 0]
        inside = self._in_band()
        return {"shells": shells, "E_over_T_mean": self.band_ratio, "E_over_T_ceiling_mean": self.band_ceiling,
                "E_over_T_fne_mean": float(np.mean(self.fne[inside])) if self.fne is not None and inside.any() else None,
                "shell_width_qa": SHELL_WIDTH,
                "method": "E = tr(Pi C^M) with Pi the projector onto force-balanced stresses, T = tr C^M, per mode "
                          "(Mandel components); per shell the ratio of the ensemble sums, jackknife over samples; "
                          "ceiling: random exactly balanced fields at the same particles, same estimator"}


def _ratio(sums: np.ndarray) -> np.ndarray:
    E, T = sums[..., 0], sums[..., 1]
    with np.errstate(invalid="ignore", divide="ignore"):
        return E / T


def force_split(edges: np.ndarray, counts: np.ndarray, samples: np.ndarray, ceiling: np.ndarray,
                band: tuple[float, float], fne: np.ndarray | None = None) -> ForceSplit:
    """The :class:`ForceSplit` of per-sample shell sums ``samples`` and ``ceiling`` ``(S, n_shells, 2)``
    (and of the force-network-ensemble draws ``fne``, ``(draws, S, n_shells, 2)``)."""
    S = samples.shape[0]
    total = samples.sum(axis=0)
    ratio = _ratio(total)
    if S >= 3:
        loo = np.stack([_ratio(total - samples[i]) for i in range(S)])
        err = jackknife_error(loo)
    else:
        err = np.full(ratio.shape, np.nan)
    with np.errstate(invalid="ignore", divide="ignore"):
        E = total[:, 0] / (S * counts)
        B = (total[:, 1] - total[:, 0]) / (S * counts)
    return ForceSplit(np.asarray(edges), np.asarray(counts), E, B, ratio, err, _ratio(ceiling.sum(axis=0)),
                      tuple(float(v) for v in band), None if fne is None else _ratio(np.asarray(fne).sum(axis=(0, 1))))


def predicted_ratio(model, params: np.ndarray, q: np.ndarray, spacing: float, ceiling: np.ndarray) -> np.ndarray:
    """``E/T`` per shell a fitted model predicts here, its parts' shell sums added: a part whose own
    correlations are force balanced (``E/T = 1`` on every shell: the frozen models) keeps the
    geometry's ceiling of its power in ``E`` (exact for a balanced model alone); any other part
    (thermal, from the tensor; white noise, from its covariance) its own ``E/T``, unchanged by
    the geometry (the leading approximation: a smooth spectrum leaks into itself)."""
    from .theory.notation import stored_components

    modes, shell, edges = shell_modes(q, spacing)
    q_modes = np.asarray(q, dtype=float).reshape(-1, q.shape[-1])[modes]
    total = np.zeros((edges.size - 1, 2))
    for part, p in model.split(np.asarray(params, dtype=float)):
        sums = shell_sums(stored_components(part.correlations(p, q_modes)), q_modes, shell, edges.size - 1)
        own = _ratio(sums)
        balanced = bool(np.all(own[np.isfinite(own)] > 1.0 - 1e-9))
        total += sums * np.stack([ceiling if balanced else np.ones_like(ceiling), np.ones_like(ceiling)], axis=-1)
    return _ratio(total)


def model_ratios(cmp, q: np.ndarray, spacing: float, ceiling: np.ndarray) -> dict[str, np.ndarray]:
    """``E/T`` per shell that the configured model and the selection's best model (fitted, of a
    :class:`~stresscorr.comparison.Comparison`) predict here (:func:`predicted_ratio`), by name."""
    models = {cmp.model.name: (cmp.model, cmp.fit.values)}
    if cmp.selection is not None:
        best = cmp.selection.best
        models[best.name] = (best.model, np.array([best.params[n] for n in best.model.param_names]))
    return {name: predicted_ratio(m, p, q, spacing, ceiling) for name, (m, p) in models.items()}


#: The rule's threshold, relative to the best shell: the band is the shells where the geometry
#: keeps at least this fraction of the largest balanced share it keeps anywhere (above the
#: window's main lobe). The ceiling is limited from below by the window and the boundary's
#: forces and from above by the particle sum's discreteness (module docstring); an absolute
#: threshold can exclude every shell of a real geometry (the annulus peaks at 0.88), a
#: fraction of the peak cannot. What the geometry leaks beyond its best (at most 10 %) costs
#: the R^2 of the profiles about as much.
CEILING_FRACTION = 0.9
#: Random balanced fields of the rule's ceiling (on the first frame's particles).
RULE_DRAWS = 8
#: Seed of the rule's random balanced fields.
RULE_SEED = 20261223


def geometry_band(sample: Sample, analysis: dict, estimator_options: dict) -> tuple[tuple[float, float], dict[str, Any]]:
    """The default band of a bounded sample, from its geometry alone (no force enters): the
    contiguous run of shells around the ceiling's peak (the ceiling of :data:`RULE_DRAWS`
    random balanced fields on this frame's particles, :class:`BalancedNetwork`) where the
    ceiling is at least :data:`CEILING_FRACTION` of the peak, among the shells above the
    window's main lobe, up to :data:`QA_MAX` or the grid's reach. Returns the band and its
    record (``summary.json`` ``q_band_rule``)."""
    from .correlation import StressCorrelation

    est = StressCorrelation(analysis["n_modes"], band=None, planes=(), **estimator_options)
    rng = np.random.default_rng(RULE_SEED)
    network = BalancedNetwork(sample)
    sums = None
    for _ in range(RULE_DRAWS):
        est.compute(network.draw(rng))
        q = est.q
        if sums is None:
            modes, shell, edges = shell_modes(q, sample.spacing)
            q_modes = q.reshape(-1, q.shape[-1])[modes]
            sums = np.zeros((edges.size - 1, 2))
        sums += shell_sums(est.correlations_at(modes, of="last"), q_modes, shell, edges.size - 1)
    ceiling = _ratio(sums)
    lobe = _main_lobe_qa(sample, estimator_options.get("window"))
    above = (edges[:-1] >= lobe - 1e-12) & np.isfinite(ceiling)
    if not above.any():
        raise ValueError(f"no |q| shell above the window's main lobe (|q| a > {lobe:.3g}) within the grid's reach "
                         f"|q| a = {edges[-1]:.3g}: raise [analysis] n_modes or give [analysis] q_band")
    peak_shell = int(np.flatnonzero(above)[np.argmax(ceiling[above])])
    peak = float(ceiling[peak_shell])
    ok = above & (ceiling >= CEILING_FRACTION * peak)
    first = last = peak_shell
    while first - 1 >= 0 and ok[first - 1]:
        first -= 1
    while last + 1 < ok.size and ok[last + 1]:
        last += 1
    band = (float(edges[first]), float(edges[last + 1]))
    record = {"rule": f"bounded sample: the shells around the peak of the geometry's ceiling (random, exactly balanced "
                      f"forces on the particles' Delaunay network, {RULE_DRAWS} draws on the first frame) where it is at "
                      f"least {CEILING_FRACTION} of the peak, above the window's main lobe (|q| a > {lobe:.3g}), "
                      f"up to |q| a = {edges[-1]:.3g}",
              "fraction": CEILING_FRACTION, "peak": peak, "threshold": CEILING_FRACTION * peak, "main_lobe_qa": lobe,
              "ceiling": [{"qa_low": float(a), "qa_high": float(b), "ceiling": float(c)}
                          for a, b, c in zip(edges[:-1], edges[1:], ceiling)],
              "band": list(band)}
    return band, record


def _main_lobe_qa(sample: Sample, window) -> float:
    """``|q| a`` of the window's main lobe half-width: ``k`` grid steps ``2 pi / L`` of the longest edge
    (Hann and Tukey: 2; none: 1, the box's own sinc)."""
    steps = 1.0 if window is None else 2.0
    return steps * 2.0 * np.pi * sample.spacing / max(sample.cell.edge_lengths)
