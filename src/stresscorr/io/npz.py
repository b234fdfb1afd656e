"""One :class:`~stresscorr.sample.Sample` per ``.npz`` file, written atomically with a checksum.

Layout (``numpy.savez``, uncompressed): arrays ``positions`` (N, 2), ``stress`` (N, 3; xx, yy,
xy, tension positive, force per length), ``areas`` (N,), optional ``radii`` (N,), optional
``contacts_i``, ``contacts_j`` (M,), ``contacts_force``, ``contacts_branch_i``,
``contacts_branch_j`` (M, 2), and ``header``: a JSON string with ``format`` ("stresscorr-sample"),
``version`` (1), ``box``, ``origin``, ``periodic``, ``tilt`` (a tilted cell only), ``metadata`` and ``sha256``, the SHA-256 of
the arrays' names, dtypes, shapes and bytes in sorted order. :func:`load_sample` recomputes it,
so a corrupt file is detected, not silently read.

The file is written to ``<path>.tmp-<pid>`` and moved into place with :func:`os.replace`: a
reader sees either the old file or the complete new one, never half a file.
"""

from __future__ import annotations

import hashlib
import json
import os
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..box import Box
from ..sample import Contacts, Sample
from ..validation import check_type
from .base import FrameReader

__all__ = ["NpzReader", "SampleFileError", "load_sample", "save_sample", "verify_sample"]

_FORMAT = "stresscorr-sample"
_VERSION = 1
_CONTACT_FIELDS = ("i", "j", "force", "branch_i", "branch_j")


class SampleFileError(InputError):
    """A sample file that cannot be read: missing, truncated, corrupt or of another format.

    Attributes
    ----------
    path : pathlib.Path
    """

    def __init__(self, path: str | Path, reason: str) -> None:
        self.path = Path(path)
        super().__init__(f"{self.path}: {reason}")


def _checksum(arrays: dict[str, np.ndarray]) -> str:
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(f"{name}|{a.dtype.str}|{a.shape}|".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _jsonable(value: Any) -> Any:
    """Metadata as JSON: numpy scalars and arrays become Python numbers and lists."""
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    return value


def save_sample(sample: Sample, path: str | Path) -> Path:
    """Write ``sample`` to ``path`` atomically (see the module docstring). Returns the path.

    Raises
    ------
    TypeError
        If ``sample`` is not a :class:`Sample` or its metadata cannot be written as JSON.
    """
    check_type("sample", sample, Sample, must="be a stresscorr.Sample", template="{name} must {must} (got {got})")
    path = Path(path)
    arrays: dict[str, np.ndarray] = {
        "positions": sample.positions,
        "stress": sample.stress,
        "areas": sample.areas,
    }
    if sample.radii is not None:
        arrays["radii"] = sample.radii
    if sample.contacts is not None:
        for name in _CONTACT_FIELDS:
            arrays[f"contacts_{name}"] = getattr(sample.contacts, name)
    try:
        metadata = json.loads(json.dumps(_jsonable(sample.metadata)))
    except (TypeError, ValueError) as exc:
        raise TypeError(f"sample metadata cannot be saved as JSON: {exc}") from exc
    header = {
        "format": _FORMAT,
        "version": _VERSION,
        "box": list(sample.cell.lengths),
        "origin": list(sample.cell.origin),
        "periodic": sample.cell.periodic,
        **({"tilt": list(sample.cell.tilt)} if sample.cell.tilted else {}),
        "metadata": metadata,
        "sha256": _checksum(arrays),
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f"{path.name}.tmp-{os.getpid()}")
    try:
        with open(tmp, "wb") as fh:
            np.savez(fh, header=np.array(json.dumps(header)), **arrays)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def _read(path: Path) -> tuple[dict, dict[str, np.ndarray]]:
    if not path.exists():
        raise SampleFileError(path, "no such file")
    try:
        with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as npz:
            arrays = {name: npz[name] for name in npz.files}
    except (zipfile.BadZipFile, EOFError, OSError, ValueError) as exc:
        raise SampleFileError(path, f"not a readable .npz file (truncated or corrupt?): {exc}") from exc
    if "header" not in arrays:
        raise SampleFileError(path, "no 'header' entry: not a stresscorr sample file")
    try:
        header = json.loads(str(arrays.pop("header")))
    except json.JSONDecodeError as exc:
        raise SampleFileError(path, f"corrupt header ({exc})") from exc
    if not isinstance(header, dict):
        raise SampleFileError(path, f"corrupt header: a JSON object was expected, got {type(header).__name__}")
    if header.get("format") != _FORMAT:
        raise SampleFileError(path, f"format {header.get('format')!r} is not {_FORMAT!r}")
    if header.get("version") != _VERSION:
        raise SampleFileError(path, f"unsupported version {header.get('version')!r} (this reader: {_VERSION})")
    return header, arrays


def verify_sample(path: str | Path) -> bool:
    """True if ``path`` is a complete sample file whose checksum matches; never raises."""
    try:
        header, arrays = _read(Path(path))
    except SampleFileError:
        return False
    return header.get("sha256") == _checksum(arrays)


def load_sample(path: str | Path) -> Sample:
    """Read a sample written by :func:`save_sample` (contacts and metadata included).

    Raises
    ------
    SampleFileError
        Naming the path, if the file is missing, truncated, corrupt (checksum mismatch) or not
        a stresscorr sample file.
    """
    path = Path(path)
    header, arrays = _read(path)
    if header.get("sha256") != _checksum(arrays):
        raise SampleFileError(path, "checksum mismatch: the file is corrupt")
    contacts = None
    if "contacts_i" in arrays:
        contacts = Contacts(*(arrays[f"contacts_{name}"] for name in _CONTACT_FIELDS))
    try:
        box = tuple(header["box"])
        if header.get("tilt") is not None:  # a sheared cell
            box = Box(box, origin=tuple(header["origin"]), periodic=bool(header["periodic"]), tilt=tuple(header["tilt"]))
        return Sample(
            arrays["positions"],
            arrays["stress"],
            box,
            areas=arrays["areas"],
            radii=arrays.get("radii"),
            contacts=contacts,
            periodic=bool(header["periodic"]),
            origin=tuple(header["origin"]),
            metadata=header["metadata"],
        )
    except (KeyError, TypeError, ValueError) as exc:
        raise SampleFileError(path, f"inconsistent content ({exc})") from exc


class NpzReader(FrameReader):
    """Sample files written by :func:`save_sample` as frames, one file per frame.

    Each file is checked to exist when the reader is made; it is read (and its checksum
    verified) when its frame is asked for, so an ensemble is never held in memory twice.
    """

    format_name = "npz"
    n_paths = (1, None)
    path_usage = "sample_0000.npz ..."

    def __init__(self, *paths: str | os.PathLike) -> None:
        self.files = [os.fspath(p) for p in paths]
        for path in self.files:
            if not Path(path).exists():
                raise SampleFileError(path, "no such file")

    @property
    def frames(self) -> tuple[int, ...]:
        return tuple(range(len(self.files)))

    def _build(self, index: int) -> Sample:
        sample = load_sample(self.files[index])
        # the file names the frame in messages (stresscorr.screening.sample_label)
        return sample.replace(metadata=dict(sample.metadata, sample_file=self.files[index]))
