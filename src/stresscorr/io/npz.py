"""One :class:`~stresscorr.sample.Sample` per ``.npz`` file, written atomically with a checksum.

Layout (``numpy.savez``, uncompressed): arrays ``positions`` (N, 2), ``stress`` (N, 3; xx, yy,
xy, tension positive, force per length), ``areas`` (N,), optional ``radii`` (N,), optional
``contacts_i``, ``contacts_j`` (M,), ``contacts_force``, ``contacts_branch_i``,
``contacts_branch_j`` (M, 2), and ``header``: a JSON string with ``format`` ("stresscorr-sample"),
``version`` (1), ``box``, ``origin``, ``periodic``, ``tilt`` (a tilted cell only), ``metadata`` and ``sha256``, the SHA-256 of
the arrays' names, dtypes, shapes and bytes in sorted order. :func:`load_sample` recomputes it,
so a corrupt file is detected, not silently read.

Several frames of one sample (a thermal sample's snapshots, ``sampling = "thermal"``) go into
one file with :func:`save_frames`: ``version`` 2, the arrays of frame ``k`` under the prefix
``f<kkkk>_`` (``f0003_positions`` ...), the header's ``metadata`` (common to the frames) plus
``frames`` (their count) and ``frame_metadata`` (one object per frame, merged over
``metadata`` on reading); one cell for all frames, one checksum over all arrays.
:func:`load_frames` reads both versions (a version-1 file is one frame); :func:`load_sample`
refuses a multi-frame file (naming :func:`load_frames`). Single-frame files are written exactly as
before (version 1).

The file is built in memory and written with :func:`stresscorr.results.atomic_write` (a temporary file, then
:func:`os.replace`): a
reader sees either the old file or the complete new one, never half a file.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InputError
from ..results import atomic_write
from ..box import Box
from ..sample import Contacts, Sample
from ..validation import check_type
from .base import FrameReader

__all__ = ["NpzReader", "SampleFileError", "count_frames", "load_frames", "load_sample", "save_frames",
           "save_sample", "verify_sample"]

_FORMAT = "stresscorr-sample"
_VERSION = 1
_FRAMES_VERSION = 2  # several frames in one file (save_frames)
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
    arrays = _arrays(sample)
    metadata = _json_metadata(sample.metadata)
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
    return _write(path, header, arrays)


def _arrays(sample: Sample, prefix: str = "") -> dict[str, np.ndarray]:
    arrays: dict[str, np.ndarray] = {
        f"{prefix}positions": sample.positions,
        f"{prefix}stress": sample.stress,
        f"{prefix}areas": sample.areas,
    }
    if sample.radii is not None:
        arrays[f"{prefix}radii"] = sample.radii
    if sample.contacts is not None:
        for name in _CONTACT_FIELDS:
            arrays[f"{prefix}contacts_{name}"] = getattr(sample.contacts, name)
    return arrays


def _json_metadata(metadata: dict) -> dict:
    try:
        return json.loads(json.dumps(_jsonable(metadata)))
    except (TypeError, ValueError) as exc:
        raise TypeError(f"sample metadata cannot be saved as JSON: {exc}") from exc


def _frame_prefix(k: int) -> str:
    return f"f{k:04d}_"


def save_frames(frames: list[Sample], path: str | Path) -> Path:
    """Write the frames of one sample to one file, atomically (version 2, see the module
    docstring); one frame is written by :func:`save_sample` (version 1, as always).

    Metadata entries equal in every frame go to the header's ``metadata``, the rest to
    ``frame_metadata``. Returns the path.

    Raises
    ------
    TypeError
        If a frame is not a :class:`Sample` or its metadata cannot be written as JSON.
    ValueError
        For no frame, or frames in different cells.
    """
    frames = list(frames)
    if not frames:
        raise ValueError("save_frames needs at least one frame")
    for k, frame in enumerate(frames):
        check_type(f"frames[{k}]", frame, Sample, must="be a stresscorr.Sample", template="{name} must {must} (got {got})")
    if len(frames) == 1:
        return save_sample(frames[0], path)
    cell = frames[0].cell
    for k, frame in enumerate(frames[1:], 1):
        c = frame.cell
        if (c.lengths, c.origin, c.periodic, c.tilt) != (cell.lengths, cell.origin, cell.periodic, cell.tilt):
            raise ValueError(f"frame {k} has another cell than frame 0: one file holds frames of one cell")
    arrays: dict[str, np.ndarray] = {}
    for k, frame in enumerate(frames):
        arrays.update(_arrays(frame, _frame_prefix(k)))
    metas = [_json_metadata(f.metadata) for f in frames]
    common = {key: value for key, value in metas[0].items() if all(key in m and m[key] == value for m in metas)}
    header = {
        "format": _FORMAT,
        "version": _FRAMES_VERSION,
        "frames": len(frames),
        "box": list(cell.lengths),
        "origin": list(cell.origin),
        "periodic": cell.periodic,
        **({"tilt": list(cell.tilt)} if cell.tilted else {}),
        "metadata": common,
        "frame_metadata": [{key: value for key, value in m.items() if key not in common} for m in metas],
        "sha256": _checksum(arrays),
    }
    return _write(Path(path), header, arrays)


def _write(path: Path, header: dict, arrays: dict[str, np.ndarray]) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    buffer = io.BytesIO()
    np.savez(buffer, header=np.array(json.dumps(header)), **arrays)
    return atomic_write(path, buffer.getbuffer())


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
    if header.get("version") not in (_VERSION, _FRAMES_VERSION):
        raise SampleFileError(path, f"unsupported version {header.get('version')!r} "
                                    f"(this reader: {_VERSION}, {_FRAMES_VERSION})")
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
    if header.get("version") == _FRAMES_VERSION:
        raise SampleFileError(path, f"holds {header.get('frames')} frames of one sample: read it with load_frames")
    return _build_sample(path, header, arrays, header.get("metadata"))


def load_frames(path: str | Path) -> list[Sample]:
    """The frames of a sample file: every frame of a :func:`save_frames` file (metadata: the
    common part with the frame's own merged over it), or ``[load_sample(path)]``.

    Raises
    ------
    SampleFileError
        As :func:`load_sample`.
    """
    path = Path(path)
    header, arrays = _read(path)
    if header.get("sha256") != _checksum(arrays):
        raise SampleFileError(path, "checksum mismatch: the file is corrupt")
    if header.get("version") == _VERSION:
        return [_build_sample(path, header, arrays, header.get("metadata"))]
    try:
        n = int(header["frames"])
        frame_meta = list(header["frame_metadata"])
        common = dict(header["metadata"])
        if len(frame_meta) != n:
            raise ValueError(f"{len(frame_meta)} frame_metadata entries for {n} frames")
    except (KeyError, TypeError, ValueError) as exc:
        raise SampleFileError(path, f"inconsistent content ({exc})") from exc
    out = []
    for k in range(n):
        prefix = _frame_prefix(k)
        own = {name[len(prefix):]: a for name, a in arrays.items() if name.startswith(prefix)}
        out.append(_build_sample(path, header, own, {**common, **frame_meta[k]}))
    return out


def count_frames(path: str | Path) -> int:
    """The number of frames of a sample file, from its header alone (no checksum check)."""
    try:
        with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as npz:
            header = json.loads(str(npz["header"]))
    except (zipfile.BadZipFile, EOFError, OSError, ValueError, KeyError) as exc:
        raise SampleFileError(path, f"not a readable sample file: {exc}") from exc
    return int(header.get("frames", 1)) if isinstance(header, dict) else 1


def _build_sample(path: Path, header: dict, arrays: dict[str, np.ndarray], metadata: Any) -> Sample:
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
            metadata=metadata,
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
        # (file, frame in file) of each frame: a multi-frame file (save_frames) gives several
        self._where = [(f, k) for f in range(len(self.files)) for k in range(count_frames(self.files[f]))]

    @property
    def frames(self) -> tuple[int, ...]:
        return tuple(range(len(self._where)))

    def _build(self, index: int) -> Sample:
        f, k = self._where[index]
        if k == 0 and (index + 1 == len(self._where) or self._where[index + 1][0] != f):
            sample = load_sample(self.files[f])  # a one-frame file, as always
        else:
            sample = load_frames(self.files[f])[k]
        # the file names the frame in messages (stresscorr.screening.sample_label)
        return sample.replace(metadata=dict(sample.metadata, sample_file=self.files[f]))
