"""HOOMD-blue GSD trajectories (``gsd`` package, optional: ``pip install stresscorr[formats]``).

File
    One ``.gsd`` trajectory (``hoomd.write.GSD``); every frame is a sample, labelled by its
    ``configuration/step``. Frames may differ in particle count and box.
Positions and box
    ``particles/position`` in the box ``configuration/box = [Lx, Ly, Lz, xy, xz, yz]``.
    HOOMD's tilt factors are *fractional*: the edge vectors are ``a = (Lx, 0, 0)``, ``b =
    (xy Ly, Ly, 0)``, ``c = (xz Lz, yz Lz, Lz)``, so LAMMPS' (and :class:`~stresscorr.box.Box`'s)
    tilts are ``(xy Ly, xz Lz, yz Lz)``. HOOMD's box is centred on the origin: positions are
    ``H (s - 1/2)``, ``s`` in ``[0, 1)^3``, so the sample's origin is ``-H (1, 1, 1) / 2``.
    The box is periodic; positions (float32 in the file) are wrapped into the cell, which only
    moves a particle that rounding put on the wrong side of a face. A 2D file
    (``configuration/dimensions = 2``, or ``Lz = 0``) gives 2D samples: ``(Lx, Ly)``, tilt
    ``xy Ly``, the x and y of the positions (z must be 0).
Stress
    HOOMD logs per-particle virials (``hoomd.logging.Logger(categories=['particle'])`` with
    a force, ``logger.add(lj, quantities=['virials'])``) as ``log/particles/md/pair/LJ/virials``:
    ``(N, 6)``, components ``(xx, xy, xz, yy, yz, zz)``, energy units (stress x volume).
    HOOMD's virial is the *pressure-like* one: a pair contributes ``W_ab = (1/2) F_ij,a
    r_ij,b`` (HOOMD's ``PotentialPair``: ``virial_xx += (1/2) (F/r) dx dx``, ``F/r > 0``
    repulsive) and the pressure is ``P = (2K + tr W) / (d V)``; so a compressed packing has
    a *positive* virial. The sample's stress is tension positive, hence ``sigma v = -W``
    (``virial_sign = -1``, the default; give ``+1`` for a quantity already
    tension positive). The per-particle virial holds no kinetic part.
    ``virial_key`` names the log entry (with or without the ``log/`` prefix) or several,
    added (one per force: pair, bond, wall ...); default the one ``(N, 6)`` entry of the
    frame's log whose name ends in ``virials`` (none or several are refused, naming them).
Per-particle volumes (areas in 2D)
    Box volume / N (the estimator uses ``v_p sigma_p``, the virial itself, so the
    correlations do not depend on the choice).
Radii
    ``particles/diameter / 2`` when the file stores diameters, else none.
"""

from __future__ import annotations

import os
from collections.abc import Sequence

import numpy as np

from ..box import Box
from ..sample import Sample
from ._optional import require_module
from ._text import MAX_MAGNITUDE, existing_file
from .base import FrameReader
from .errors import DataFormatError

__all__ = ["GsdReader", "VIRIAL_ORDER", "box_of", "read_gsd"]

#: HOOMD's order of the six virial components.
VIRIAL_ORDER = ("xx", "xy", "xz", "yy", "yz", "zz")
#: Columns of HOOMD's virial taken to the package's order: 3D Voigt (xx, yy, zz, yz, xz, xy), 2D (xx, yy, xy).
_TO_PACKAGE = {3: [0, 3, 5, 4, 2, 1], 2: [0, 3, 1]}


def box_of(box: Sequence[float], dimensions: int) -> Box:
    """The periodic :class:`~stresscorr.box.Box` of a HOOMD box ``[Lx, Ly, Lz, xy, xz, yz]`` (module docstring)."""
    lx, ly, lz, xy, xz, yz = (float(v) for v in box)
    if dimensions == 2:
        tilt = (xy * ly,)
        origin = (-(lx + xy * ly) / 2, -ly / 2)
        return Box((lx, ly), origin=origin, tilt=tilt)
    tilt = (xy * ly, xz * lz, yz * lz)
    origin = (-(lx + tilt[0] + tilt[1]) / 2, -(ly + tilt[2]) / 2, -lz / 2)
    return Box((lx, ly, lz), origin=origin, tilt=tilt)


class GsdReader(FrameReader):
    """Frames of a HOOMD-blue GSD trajectory with logged per-particle virials (module docstring).

    Parameters
    ----------
    path : str or os.PathLike
        The ``.gsd`` file.
    virial_key : str or sequence of str, optional
        The log entry (or entries, added) of the per-particle virials, e.g.
        ``"particles/md/pair/LJ/virials"``; default the one entry ending in ``virials``.
    virial_sign : {-1, +1}
        ``stress x volume = virial_sign * virial``: ``-1`` (default) for HOOMD's
        pressure-like virial, ``+1`` for a logged quantity that is already tension positive.
    """

    format_name = "gsd"
    n_paths = (1, 1)
    path_usage = "trajectory.gsd"

    def __init__(self, path: str | os.PathLike, *, virial_key: str | Sequence[str] | None = None,
                 virial_sign: int = -1) -> None:
        if virial_key is not None:
            keys = (virial_key,) if isinstance(virial_key, str) else tuple(virial_key)
            if not keys or not all(isinstance(k, str) and k.strip() for k in keys):
                raise TypeError(f"virial_key must be a log key (str) or a sequence of them, got {virial_key!r}")
            virial_key = tuple(k[4:] if k.startswith("log/") else k for k in keys)
        if isinstance(virial_sign, bool) or virial_sign not in (-1, 1):
            raise ValueError(f"virial_sign must be -1 (HOOMD's pressure-like virial) or +1, got {virial_sign!r}")
        gsd_hoomd = require_module("gsd.hoomd", self.format_name, "gsd")
        p = existing_file(path)
        self.files = [str(p)]
        name = str(p)
        try:
            traj = gsd_hoomd.open(name, mode="r")
        except Exception as exc:  # gsd raises RuntimeError (not a GSD file), OSError, ValueError...
            raise DataFormatError(name, None, f"not a readable GSD file: {exc}") from None
        self._data: list[dict] = []
        try:
            n = len(traj)
            if n == 0:
                raise DataFormatError(name, None, "the GSD file has no frames")
            has_diameter = any(traj.file.chunk_exists(frame=k, name="particles/diameter") for k in range(n))
            for k in range(n):
                try:
                    frame = traj[k]
                except Exception as exc:
                    raise DataFormatError(name, None, f"frame {k}: cannot be read ({exc})") from None
                self._data.append(self._frame(name, k, frame, virial_key, has_diameter))
        finally:
            traj.close()
        self._sign = float(virial_sign)
        self._keys = virial_key
        steps = [d["step"] for d in self._data]
        if len(set(steps)) != len(steps):
            dup = next(s for s in steps if steps.count(s) > 1)
            raise DataFormatError(name, None, f"step {dup} appears in two frames ({[k for k, s in enumerate(steps) if s == dup]}): "
                                  "which one is meant? keep one copy")

    @staticmethod
    def _frame(name: str, k: int, frame, keys: tuple[str, ...] | None, has_diameter: bool) -> dict:
        where = f"frame {k} (step {int(frame.configuration.step)})"
        box = np.asarray(frame.configuration.box, dtype=float)
        if box.shape != (6,) or not np.all(np.isfinite(box)) or np.any(np.abs(box) > MAX_MAGNITUDE):
            raise DataFormatError(name, None, f"{where}: configuration/box must be 6 finite numbers, got {box.tolist()}")
        dim = 2 if int(frame.configuration.dimensions) == 2 or box[2] == 0 else 3
        try:
            cell = box_of(box, dim)
        except ValueError as exc:
            raise DataFormatError(name, None, f"{where}: configuration/box {box.tolist()}: {exc}") from None
        n = int(frame.particles.N)
        if n == 0:
            raise DataFormatError(name, None, f"{where}: no particles")
        pos = np.asarray(frame.particles.position, dtype=float)
        if pos.shape != (n, 3):
            raise DataFormatError(name, None, f"{where}: particles/position has shape {pos.shape}, expected ({n}, 3)")
        _finite(name, where, "particles/position", pos)
        if dim == 2:
            if np.any(pos[:, 2] != 0):
                p = int(np.argmax(pos[:, 2] != 0))
                raise DataFormatError(name, None, f"{where}: a 2D frame needs z = 0; particle {p} has z = {pos[p, 2]!r}")
            pos = pos[:, :2]
        log = {str(key): value for key, value in frame.log.items()}
        if keys is None:
            found = [key for key, v in log.items() if key.endswith("virials") and np.shape(v) == (n, 6)]
            if len(found) != 1:
                what = "no" if not found else f"{len(found)}"
                raise DataFormatError(
                    name, None,
                    f"{where}: {what} per-particle virial log entries ((N, 6), name ending in 'virials') among "
                    f"{sorted(log) or 'no log entries'}" + (
                        ": log them (hoomd.logging.Logger(categories=['particle']), logger.add(force, "
                        "quantities=['virials']), hoomd.write.GSD(..., logger=logger))" if not found else
                        f": name the one to use, or several to add, e.g. virial_key={found[0]!r}"
                    ),
                )
            use = tuple(found)
        else:
            use = keys
        virial = np.zeros((n, 6))
        for key in use:
            if key not in log:
                raise DataFormatError(name, None, f"{where}: no log entry {key!r} (the log has {sorted(log) or 'no entries'})")
            v = np.asarray(log[key])
            if v.shape != (n, 6) or not np.issubdtype(v.dtype, np.number):
                raise DataFormatError(name, None, f"{where}: log entry {key!r} has shape {v.shape}, expected ({n}, 6) "
                                      f"per-particle virials {VIRIAL_ORDER}")
            v = v.astype(float)
            _finite(name, where, f"log entry {key!r}", v)
            virial = virial + v
        radii = None
        if has_diameter:
            diameter = np.asarray(frame.particles.diameter, dtype=float)
            bad = ~(diameter > 0) | ~np.isfinite(diameter)
            if np.any(bad):
                p = int(np.argmax(bad))
                raise DataFormatError(name, None, f"{where}: particle {p} has diameter {diameter[p]!r} (must be > 0)")
            radii = diameter / 2
        return {"step": int(frame.configuration.step), "cell": cell, "positions": cell.wrap(pos),
                "virial": virial, "keys": list(use), "radii": radii}

    @property
    def frames(self) -> tuple[int, ...]:
        return tuple(d["step"] for d in self._data)

    def _build(self, index: int) -> Sample:
        d = self._data[index]
        cell: Box = d["cell"]
        n = d["positions"].shape[0]
        volumes = np.full(n, cell.volume / n)
        with np.errstate(over="ignore"):
            stress = self._sign * d["virial"][:, _TO_PACKAGE[cell.dim]] / volumes[:, None]
        if not np.all(np.isfinite(stress)):
            raise DataFormatError(self.files[0], None, f"frame {index} (step {d['step']}): virial / volume overflows float64")
        measure = {"volumes": volumes} if cell.dim == 3 else {"areas": volumes}
        return Sample(d["positions"], stress, cell, **measure, radii=d["radii"],
                      metadata={"format": self.format_name, "frame": d["step"], "step": d["step"], "files": list(self.files),
                                "ids": list(range(n)), "virial_keys": d["keys"], "virial_sign": int(self._sign)})


def _finite(name: str, where: str, what: str, values: np.ndarray) -> None:
    bad = ~np.isfinite(values) | (np.abs(values) > MAX_MAGNITUDE)
    if np.any(bad):
        p, c = np.argwhere(bad)[0]
        v = float(values[p, c])
        raise DataFormatError(name, None, f"{where}: {what} of particle {int(p)} is not finite: {str(v).lower()!r}"
                              if not np.isfinite(v) else
                              f"{where}: {what} of particle {int(p)} is out of range: {v!r} (|value| > {MAX_MAGNITUDE:g})")


def read_gsd(path: str | os.PathLike, **options) -> list[Sample]:
    """Every frame of a GSD trajectory (:class:`GsdReader`)."""
    return list(GsdReader(path, **options))
