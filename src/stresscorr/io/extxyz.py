"""Extended XYZ files (ASE's ``extxyz``; ``ase`` optional: ``pip install stresscorr[formats]``).

File
    One ``.xyz`` file of one or more frames, read with ``ase.io.iread(path, format="extxyz")``.
    Frames are labelled by an integer ``step`` (or ``timestep``) of their comment line when
    every frame has one (distinct), else by their index in the file (0, 1, ...).
Cell
    ``Lattice="ax ay az bx by bz cx cy cz"`` (rows: the edge vectors), which may be
    triclinic; the frame must be periodic in all three directions (``pbc="T T T"``; a frame
    without a lattice or with a non-periodic direction is refused). The package's
    :class:`~stresscorr.box.Box` is LAMMPS' form, ``a`` along x and ``b`` in the xy plane
    (:meth:`Box.from_matrix <stresscorr.box.Box.from_matrix>`); a cell in another
    orientation is refused (rotating it would rotate the stresses too). Origin: ASE's
    ``celldisp`` (zero unless given). Positions are wrapped into the cell.
Per-atom stress
    A per-atom array (``Properties=...:stress:R:6``) of 6 components in ASE's Voigt order
    ``(xx, yy, zz, yz, xz, xy)`` (the package's) or 9 (a row-major ``3 x 3``, symmetrised).
    ``stress_key`` names it; default the one of ``stress``, ``stresses``, ``virial``,
    ``virials`` the frame has (ASE puts some of these among the calculator results rather
    than ``atoms.arrays``: both are searched). What the array holds is ``stress_kind``:

    ``"stress"``
        the per-atom stress itself, tension positive, stress units;
    ``"stress_volume"``
        stress x volume (energy units; LAMMPS' ``stress/atom`` convention), tension positive;
    ``"virial"``
        the virial ``W = -stress x volume`` (energy units, compression positive: the
        ``virial`` of fitting data sets);
    ``"share"``
        ASE calculators' ``stresses`` (``ase.calculators.lj``: each atom's share of the cell
        stress, ``sigma_p v_p / V``, summing to the cell stress; tension positive).

    Default (``None``): by the key's name, ``"virial"`` for ``virial``/``virials``,
    ``"share"`` for ``stresses`` (ASE's calculator property), ``"stress"`` otherwise.
    ``metadata["stress_kind"]`` records the one used.
Per-atom volumes
    ``volume_key`` names a per-atom array of volumes; default cell volume / N.
Radii and ids
    A ``radius`` (or ``radii``) array, when present, gives the radii; an integer ``id``
    array the ids (``metadata["ids"]``; default 0..N-1). Atoms keep their file order.
Errors
    A file ASE cannot parse is a :class:`~stresscorr.io.errors.DataFormatError` naming the
    file (and ASE's reason); a value that is not finite names the file and its line (a frame
    of N atoms takes N + 2 lines).
"""

from __future__ import annotations

import os

import numpy as np

from ..box import Box
from ..sample import Sample
from ._optional import require_module
from ._text import MAX_MAGNITUDE, existing_file
from .base import FrameReader
from .errors import DataFormatError

__all__ = ["DEFAULT_STRESS_KEYS", "ExtxyzReader", "STRESS_KINDS", "read_extxyz"]

#: The per-atom arrays looked for when ``stress_key`` is not given, in this order.
DEFAULT_STRESS_KEYS = ("stress", "stresses", "virial", "virials")
#: What a per-atom stress array may hold (module docstring).
STRESS_KINDS = ("stress", "stress_volume", "virial", "share")
#: Entries of a row-major 3 x 3 tensor in the Voigt order (xx, yy, zz, yz, xz, xy); the symmetric partners.
_VOIGT_9 = ([0, 4, 8, 5, 2, 1], [0, 4, 8, 7, 6, 3])


def _check_atom_counts(name: str) -> None:
    """Refuse a frame whose atom count runs past the end of the file, before ASE reads it: ASE
    skips that many lines one by one, so a count of 1e23 would hang the reader. One pass over the
    file, a line at a time; lines that are not counts are left to ASE (its error names them)."""
    with open(name, "rb") as f:
        line_no, k = 0, 0
        while True:
            header = f.readline()
            line_no += 1
            if not header.strip():
                return
            try:
                n = int(header)
            except ValueError:
                return
            if n < 0:
                raise DataFormatError(name, line_no, f"not a readable extended XYZ file: frame {k} has a negative "
                                      f"atom count, {n}")
            follow = 0  # atom lines after the comment line, up to n
            if f.readline():
                while follow < n and f.readline():
                    follow += 1
            if follow < n:
                raise DataFormatError(name, line_no, f"not a readable extended XYZ file: frame {k} has an atom count "
                                      f"of {n}, but {follow} line(s) follow its comment line")
            line_no += n + 1
            while True:  # up to three VEC lines (ASE's old lattice lines)
                pos = f.tell()
                if not f.readline().lstrip().startswith(b"VEC"):
                    f.seek(pos)
                    break
                line_no += 1
            k += 1


def _default_kind(key: str) -> str:
    if key.lower() in ("virial", "virials"):
        return "virial"
    if key.lower() == "stresses":
        return "share"
    return "stress"


class ExtxyzReader(FrameReader):
    """Frames of an extended XYZ file with per-atom stresses (module docstring).

    Parameters
    ----------
    path : str or os.PathLike
        The ``.xyz`` / ``.extxyz`` file.
    stress_key : str, optional
        The per-atom stress array (default: the one of :data:`DEFAULT_STRESS_KEYS` present).
    stress_kind : {"stress", "stress_volume", "virial", "share"}, optional
        What the array holds (default by the key's name; module docstring).
    volume_key : str, optional
        A per-atom volume array; default cell volume / N.
    """

    format_name = "extxyz"
    n_paths = (1, 1)
    path_usage = "frames.xyz"

    def __init__(self, path: str | os.PathLike, *, stress_key: str | None = None, stress_kind: str | None = None,
                 volume_key: str | None = None) -> None:
        for opt, value in (("stress_key", stress_key), ("volume_key", volume_key)):
            if value is not None and (not isinstance(value, str) or not value.strip()):
                raise TypeError(f"{opt} must be the name of a per-atom array (str), got {value!r}")
        if stress_kind is not None and stress_kind not in STRESS_KINDS:
            raise ValueError(f"stress_kind must be one of {', '.join(map(repr, STRESS_KINDS))} (or None), got {stress_kind!r}")
        ase_io = require_module("ase.io", self.format_name, "ase")
        p = existing_file(path)
        name = str(p)
        self.files = [name]
        _check_atom_counts(name)
        try:
            atoms_list = list(ase_io.iread(name, index=":", format="extxyz"))
        except Exception as exc:  # ASE raises XYZError, ValueError, IndexError, KeyError... on a bad file
            raise DataFormatError(name, None, f"not a readable extended XYZ file: {type(exc).__name__}: {exc}") from None
        if not atoms_list:
            raise DataFormatError(name, None, "the file is empty (no frames)")
        self._data = []
        first_line = 1
        for k, atoms in enumerate(atoms_list):
            self._data.append(self._frame(name, k, first_line, atoms, stress_key, stress_kind, volume_key))
            first_line += len(atoms) + 2
        steps = []
        for atoms in atoms_list:
            step = atoms.info.get("step", atoms.info.get("timestep"))
            steps.append(int(step) if isinstance(step, (int, np.integer)) and not isinstance(step, bool) else None)
        if all(s is not None for s in steps) and len(set(steps)) == len(steps):
            self._labels = tuple(steps)
        else:
            self._labels = tuple(range(len(atoms_list)))

    @staticmethod
    def _frame(name: str, k: int, line: int, atoms, stress_key, stress_kind, volume_key) -> dict:
        where = f"frame {k} (line {line})"
        n = len(atoms)
        if n == 0:
            raise DataFormatError(name, line, f"frame {k}: no atoms")
        if not np.all(atoms.pbc):
            raise DataFormatError(name, line + 1, f"frame {k}: pbc = {atoms.pbc.tolist()}: the reader needs a cell periodic "
                                  "in all three directions (pbc=\"T T T\" and a Lattice)")
        lattice = np.asarray(atoms.cell[:], dtype=float)
        if not np.all(np.isfinite(lattice)) or np.any(np.abs(lattice) > MAX_MAGNITUDE):
            raise DataFormatError(name, line + 1, f"frame {k}: the Lattice is not finite: {lattice.tolist()}")
        try:
            cell = Box.from_matrix(lattice.T, origin=np.asarray(atoms.get_celldisp(), dtype=float).ravel(), periodic=True)
        except ValueError as exc:
            raise DataFormatError(name, line + 1, f"frame {k}: Lattice {lattice.tolist()}: {exc}") from None
        arrays = dict(atoms.arrays)
        if atoms.calc is not None:  # ASE moves per-atom stress, stresses ... into the calculator's results
            for key, value in getattr(atoms.calc, "results", {}).items():
                if np.ndim(value) >= 1 and np.shape(value)[0] == n:
                    arrays.setdefault(key, value)
        if stress_key is None:
            found = [key for key in DEFAULT_STRESS_KEYS if key in arrays]
            if len(found) != 1:
                listed = sorted(k2 for k2 in arrays if k2 not in ("numbers", "positions"))
                raise DataFormatError(
                    name, line + 1,
                    f"frame {k}: " + (f"no per-atom stress array ({', '.join(DEFAULT_STRESS_KEYS)}) among {listed}: "
                                      "name it with stress_key=..." if not found else
                                      f"{len(found)} per-atom stress arrays ({', '.join(found)}): name the one to use "
                                      f"with stress_key=..."),
                )
            key = found[0]
        else:
            key = stress_key
            if key not in arrays:
                listed = sorted(k2 for k2 in arrays if k2 not in ("numbers", "positions"))
                raise DataFormatError(name, line + 1, f"frame {k}: no per-atom array {key!r} among {listed}")
        raw = np.asarray(arrays[key])
        if not np.issubdtype(raw.dtype, np.number):
            raise DataFormatError(name, line + 1, f"frame {k}: the array {key!r} is not numeric ({raw.dtype})")
        raw = raw.astype(float).reshape(n, -1)
        if raw.shape[1] == 6:
            voigt = raw
        elif raw.shape[1] == 9:
            voigt = 0.5 * (raw[:, _VOIGT_9[0]] + raw[:, _VOIGT_9[1]])
        else:
            raise DataFormatError(name, line + 1, f"frame {k}: the array {key!r} has {raw.shape[1]} components per atom; "
                                  "expected 6 (xx yy zz yz xz xy) or 9 (a 3 x 3 tensor)")
        _finite(name, line, key, voigt if raw.shape[1] == 6 else raw)
        pos = np.asarray(atoms.positions, dtype=float)
        _finite(name, line, "positions", pos)
        volumes = None
        if volume_key is not None:
            if volume_key not in arrays:
                raise DataFormatError(name, line + 1, f"frame {k}: no per-atom volume array {volume_key!r}")
            volumes = np.asarray(arrays[volume_key], dtype=float).reshape(n, -1)
            if volumes.shape[1] != 1:
                raise DataFormatError(name, line + 1, f"frame {k}: the volume array {volume_key!r} must have one value per atom")
            volumes = volumes[:, 0]
            bad = ~(volumes > 0) | (volumes > MAX_MAGNITUDE)
            if np.any(bad):
                p = int(np.argmax(bad))
                raise DataFormatError(name, line + 2 + p, f"frame {k}: volume {volumes[p]!r} of atom {p} must be > 0 and finite")
        radii = None
        for rkey in ("radius", "radii"):
            if rkey in arrays:
                radii = np.asarray(arrays[rkey], dtype=float).reshape(-1)
                bad = ~(radii > 0) | ~np.isfinite(radii)
                if radii.shape != (n,) or np.any(bad):
                    p = int(np.argmax(bad)) if radii.shape == (n,) else 0
                    raise DataFormatError(name, line + 2 + p, f"frame {k}: the {rkey} array must hold one radius > 0 per atom")
                break
        ids = list(range(n))
        if "id" in arrays and np.issubdtype(np.asarray(arrays["id"]).dtype, np.integer):
            ids = [int(v) for v in np.asarray(arrays["id"]).reshape(-1)]
        return {"cell": cell, "positions": cell.wrap(pos), "voigt": voigt, "key": key,
                "kind": stress_kind or _default_kind(key), "volumes": volumes, "radii": radii, "ids": ids, "line": line,
                "where": where}

    @property
    def frames(self) -> tuple[int, ...]:
        return self._labels

    def _build(self, index: int) -> Sample:
        d = self._data[index]
        cell: Box = d["cell"]
        n = d["positions"].shape[0]
        volumes = d["volumes"] if d["volumes"] is not None else np.full(n, cell.volume / n)
        kind = d["kind"]
        with np.errstate(over="ignore"):
            if kind == "stress":
                stress = d["voigt"]
            elif kind == "stress_volume":
                stress = d["voigt"] / volumes[:, None]
            elif kind == "virial":
                stress = -d["voigt"] / volumes[:, None]
            else:  # share: sigma_p v_p / V
                stress = d["voigt"] * (cell.volume / volumes)[:, None]
        if not np.all(np.isfinite(stress)):
            p = int(np.argmax(~np.all(np.isfinite(stress), axis=1)))
            raise DataFormatError(self.files[0], d["line"] + 2 + p, f"frame {index}: the stress of atom {p} overflows float64")
        return Sample(d["positions"], stress, cell, volumes=volumes, radii=d["radii"],
                      metadata={"format": self.format_name, "frame": self._labels[index], "files": list(self.files),
                                "ids": d["ids"], "stress_key": d["key"], "stress_kind": kind})


def _finite(name: str, line: int, what: str, values: np.ndarray) -> None:
    """A located error at the first atom whose ``values`` are not finite numbers of magnitude <= MAX_MAGNITUDE."""
    bad = ~np.isfinite(values) | (np.abs(values) > MAX_MAGNITUDE)
    if np.any(bad):
        p, c = np.argwhere(bad)[0]
        raise DataFormatError(name, line + 2 + int(p), f"atom {int(p)}: {what} is not finite: {str(values[p, c]).lower()!r}"
                              if not np.isfinite(values[p, c]) else
                              f"atom {int(p)}: {what} is out of range: {values[p, c]!r} (|value| > {MAX_MAGNITUDE:g})")


def read_extxyz(path: str | os.PathLike, **options) -> list[Sample]:
    """Every frame of an extended XYZ file (:class:`ExtxyzReader`)."""
    return list(ExtxyzReader(path, **options))
