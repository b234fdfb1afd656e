"""Result files: nested mappings of arrays in HDF5, with provenance.

HDF5 (through h5py) is chosen because it is self-describing (named, typed, chunked
arrays with attributes), readable from any language (h5py, MATLAB, Julia, ``h5dump``),
and holds the (M, M, 3, 3) maps and their standard errors without conversion.

Layout of ``results.h5`` written by the pipeline::

    /                attrs: stresscorr_version, config (JSON), seeds (JSON), ...
    /grid            qx, qy (M, M), attrs: spacing a, box
    /maps            mean, stderr (M, M, 3, 3): components (xx, yy, xy)
    /profiles        theta, <component>/{mean, stderr, mean_normalised, stderr_normalised}
    /theory          profiles and maps on the same grid
    /qcuts           q_a, <component> (n_cuts, n_theta) ...
    /pair_distribution  r, g

:func:`write_tree` and :func:`read_tree` map nested ``dict``s of arrays and scalars to
groups and datasets and back; strings and JSON-able values go into attributes.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import platform
from pathlib import Path
from typing import Any, Mapping

import h5py
import numpy as np

__all__ = ["digest", "finite_or_null", "json_default", "read_tree", "versions", "write_json", "write_tree"]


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


def write_tree(path: str | Path, tree: Mapping[str, Any], *, attrs: Mapping[str, Any] | None = None) -> Path:
    """Write a nested mapping atomically (temporary file, then rename) to ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with h5py.File(tmp, "w") as f:
            _write_group(f, tree)
            for key, value in (attrs or {}).items():
                f.attrs[key] = json.dumps(value, default=json_default)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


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
    """``obj`` as JSON in ``path``, atomically (a temporary file, then a rename); NaN as null."""
    path = Path(path)
    text = json.dumps(finite_or_null(obj), indent=2, default=json_default, allow_nan=False) + "\n"
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        with open(tmp, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)  # a full disk leaves no half-written temporary behind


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
