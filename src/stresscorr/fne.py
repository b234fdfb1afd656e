"""The force-network-ensemble null: random forces on the measured contact network, made exactly balanced.

The shuffled null (stresses permuted among particles, :func:`stresscorr.analysis.shuffled_stresses`)
destroys force balance and with it most of the angular pattern of a frozen packing; it tests
"is there any structure at all". Most of the pattern of a force-balanced stress-only ensemble,
though, comes from force balance on the contact network alone (in 2D the isotropic stress-only
ensemble *is* the force network ensemble). This null keeps the network and force balance and
nothing else of the data's forces, and asks "is there more than force balance on this network":

* per frame and draw, every contact receives the force of another contact of the frame (a
  random permutation of the pairs (normal component, tangential magnitude), the data's own
  force distribution), in its own contact frame, the tangential part in a random direction
  perpendicular to its normal; one force per contact (Newton's third law kept);
* the forces are projected in least squares onto zero net force (and, with ``[data]
  balance_torque``, torque) on the frame's interior particles
  (:func:`stresscorr.balance.balance_contacts`, :func:`stresscorr.balance.interior_particles`);
* the per-particle stress is recomputed with the frame's own areas
  (:func:`stresscorr.stress.stress_from_contacts`), on the whole frame, before the ``[data]``
  selections, which then keep the same particles (``metadata["fne_stress"]``, ``(N, draws, n)``,
  is a per-particle array: :meth:`stresscorr.Sample.select` filters it);
* the analysis measures each draw exactly like the data (estimator, band) and the comparison
  fits the configured model to each draw's ensemble as to the data's
  (:func:`stresscorr.comparison.compare_with_theory`): ``theory_r2_null_fne``.
"""

from __future__ import annotations

from typing import Iterable, Iterator

import numpy as np

from .balance import _normal_directions, balance_contacts, interior_particles
from .sample import Contacts, Sample
from .stress import stress_from_contacts

__all__ = ["FNE_METHOD", "FNE_SEED", "fne_contacts", "fne_forces", "fne_stresses", "with_fne"]

#: Seed of the draws (with the frame's position in the data: one stream per frame).
FNE_SEED = 20261224
#: ``summary.json`` ``theory_null_fne`` ``method``.
FNE_METHOD = ("force network ensemble: the frame's contact forces permuted among its contacts (in each contact's "
              "own frame, tangential direction random), projected by least squares onto zero net force on the interior "
              "particles, stress recomputed with the same areas, analysed and fitted like the data")


def fne_forces(contacts: Contacts, rng: np.random.Generator) -> np.ndarray:
    """Random forces ``(M, d)`` on the network of ``contacts``: the data's own forces permuted
    among the contacts in their contact frames (module docstring)."""
    f = np.asarray(contacts.force, dtype=float)
    m, d = f.shape
    n, ok = _normal_directions(contacts)
    along = np.einsum("ij,ij->i", f, n)
    perp = np.sqrt(np.maximum(np.sum(f**2, axis=1) - along**2, 0.0))
    order = rng.permutation(m)
    along, perp = along[order], perp[order]
    # a random unit vector perpendicular to each normal
    u = rng.normal(size=(m, d))
    u -= np.einsum("ij,ij->i", u, n)[:, None] * n
    norm = np.sqrt(np.sum(u**2, axis=1))
    u = u / np.where(norm > 0, norm, 1.0)[:, None]
    out = along[:, None] * n + perp[:, None] * u
    return np.where(ok[:, None], out, f[order])


def fne_contacts(sample: Sample, rng: np.random.Generator, *, torque: bool = False) -> Contacts:
    """One draw: random forces on the sample's network (:func:`fne_forces`), balanced in least
    squares on its interior particles (:func:`stresscorr.balance.interior_particles`)."""
    c = sample.contacts
    interior, _ = interior_particles(sample)
    random = Contacts(c.i, c.j, fne_forces(c, rng), c.branch_i, c.branch_j)
    return balance_contacts(random, sample.n_particles, interior, method="lsq", torque=torque).contacts


def fne_stresses(sample: Sample, draws: int, rng: np.random.Generator, *, torque: bool = False) -> np.ndarray | None:
    """``(N, draws, n)``: the per-particle stresses of ``draws`` draws of :func:`fne_contacts`,
    with the sample's areas (None without contacts)."""
    if sample.contacts is None or len(sample.contacts) == 0:
        return None
    out = np.empty((sample.n_particles, draws, sample.stress.shape[1]))
    for k in range(draws):
        out[:, k] = stress_from_contacts(sample.n_particles, fne_contacts(sample, rng, torque=torque), sample.areas)
    return out


def with_fne(frames: Iterable[Sample], draws: int, *, torque: bool = False) -> Iterator[Sample]:
    """The frames with ``metadata["fne_stress"]`` (frames with contacts; ``draws`` 0: as they are)."""
    for position, frame in enumerate(frames):
        if draws > 0:
            stress = fne_stresses(frame, draws, np.random.default_rng([FNE_SEED, position]), torque=torque)
            if stress is not None:
                frame = frame.replace(metadata=dict(frame.metadata, fne_stress=stress))
        yield frame
