"""Result files: nested mappings of arrays in HDF5, with provenance.

HDF5 (through h5py) is chosen because it is self-describing (named, typed, chunked
arrays with attributes), readable from any language (h5py, MATLAB, Julia, ``h5dump``),
and holds the (M, M, 3, 3) maps and their standard errors without conversion.

Layout of ``results.h5`` written by the pipeline, one for 2D and 3D
(:meth:`stresscorr.analysis.AnalysisResult.to_tree`)::

    /                attrs: stresscorr_version, config (JSON), seeds (JSON), ...
    /grid            qx, qy (, qz) ((M,) * d), spacing a, box (, tilt)
    /maps            mean, stderr ((M,) * d + (n, n)): plain components (xx, yy, xy) / (xx, yy, zz, yz, xz, xy)
    /band_modes      flat grid indices of the band; /band_samples (S, n_band, n_corr)
    /profiles        theta, band, <component>/{mean, stderr}   (2D: the band's C(theta))
    /cuts            <plane>/{normal, theta, mean, stderr}       (3D: planar cuts)
    /null            seed, band_samples (the shuffled-stress baseline)
    /theory          the fitted model's maps and profiles on the same grid
    /qcuts           <|q| a>/<component>/{mean, stderr} ...
    /pair_distribution  r, g, length

:func:`write_tree` and :func:`read_tree` map nested ``dict``s of arrays and scalars to
groups and datasets and back; strings and JSON-able values go into attributes.

Every file the package writes goes through :func:`atomic_write` (a temporary file in the same
directory, flushed and synced, then renamed over the target): a full disk or a crash leaves
the previous file, or none, never a truncated one, and the temporary file is removed. An HDF5
file is built in memory first (h5py on a ``BytesIO``), so that a full disk meets a plain
Python write, whose ``ENOSPC`` stops the writer at once, and never the HDF5 library's own
writes (whose destructors keep writing after the first failure).
"""

from __future__ import annotations

import functools
import hashlib
import io
import json
import os
import platform
from pathlib import Path
from typing import Any, Mapping

import h5py
import numpy as np

__all__ = ["atomic_write", "digest", "finite_or_null", "json_default", "read_tree", "versions", "write_json", "write_tree"]


def _write_group(group: h5py.Group, tree: Mapping[str, Any]) -> None:
    for key, value in tree.items():
        if not isinstance(key, str) or "/" in key:
            raise ValueError(f"result keys must be strings without '/', got {key!r}")
        if isinstance(value, Mapping):
            _write_group(group.create_group(key), value)
        elif isinstance(value, (str, bool)) or value is None:
            group.attrs[key] = json.dumps(value)
        else:
            arr = np.asarray(value)
            if arr.dtype == object:
                group.attrs[key] = json.dumps(value)
            else:
                group.create_dataset(key, data=arr, compression="gzip" if arr.size > 1024 else None)


def atomic_write(path: str | Path, data: bytes | memoryview) -> Path:
    """Write ``data`` to ``path`` atomically (module docstring); an ``OSError`` names ``path``."""
    path = Path(path)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        if exc.filename is None or Path(exc.filename) == tmp:
            raise OSError(exc.errno, exc.strerror or str(exc), str(path)) from exc
        raise
    finally:
        tmp.unlink(missing_ok=True)  # a full disk leaves no half-written temporary behind
    return path


def write_tree(path: str | Path, tree: Mapping[str, Any], *, attrs: Mapping[str, Any] | None = None) -> Path:
    """Write a nested mapping atomically to ``path`` (built in memory, then :func:`atomic_write`)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    buffer = io.BytesIO()
    with h5py.File(buffer, "w") as f:
        _write_group(f, tree)
        for key, value in (attrs or {}).items():
            f.attrs[key] = json.dumps(value, default=json_default)
    return atomic_write(path, buffer.getbuffer())


def json_default(value: Any):
    """``json.dumps`` hook for numpy scalars and arrays and paths."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"cannot store {type(value).__name__} in a result file")


def _read_group(group: h5py.Group) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, attr in group.attrs.items():
        out[key] = json.loads(attr)
    for key, item in group.items():
        out[key] = _read_group(item) if isinstance(item, h5py.Group) else item[()]
    return out


def read_tree(path: str | Path) -> dict[str, Any]:
    """Read a file written by :func:`write_tree` back into nested dicts of arrays."""
    path = Path(path)
    try:
        with h5py.File(path, "r") as f:
            return _read_group(f)
    except FileNotFoundError:
        raise FileNotFoundError(f"{path}: no such result file") from None
    except OSError as exc:
        raise ValueError(f"{path}: not a readable HDF5 result file ({exc})") from None


def digest(obj: Any) -> str:
    """A short, stable digest of a JSON-able value (stage keys, caches)."""
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()[:16]


def write_json(path: Path, obj: Any) -> None:
    """``obj`` as JSON in ``path``, atomically (:func:`atomic_write`); NaN as null."""
    text = json.dumps(finite_or_null(obj), indent=2, default=json_default, allow_nan=False) + "\n"
    atomic_write(path, text.encode("utf-8"))


def finite_or_null(obj: Any) -> Any:
    """NaN and infinities as JSON null (bare NaN is not valid JSON for strict parsers)."""
    if isinstance(obj, dict):
        return {k: finite_or_null(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite_or_null(v) for v in obj]
    if isinstance(obj, (float, np.floating)) and not np.isfinite(obj):
        return None
    return obj


@functools.lru_cache(maxsize=1)
def versions() -> dict[str, str]:
    """Versions of the package and of the libraries that produce the numbers."""
    from importlib.metadata import PackageNotFoundError, version

    from ._version import __version__

    out = {"python": platform.python_version(), "stresscorr": __version__}
    for name in ("numpy", "scipy", "finufft", "lammps", "h5py", "matplotlib"):
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = "not installed"
    return out
