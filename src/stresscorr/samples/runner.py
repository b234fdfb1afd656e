"""Run one LAMMPS input in *this* process: the body of a sample's child process.

``python path/to/runner.py WORKDIR`` (optionally under ``mpiexec -n K``; the module imports
nothing from the package, so the child starts as fast as a bare ``lmp``) runs
``WORKDIR/in.lammps`` with the ``lammps`` Python module, logging to ``WORKDIR/log.lammps``,
and writes ``WORKDIR/status.json`` (rank 0): ``{"ok": true, "ke": ..., "atoms": ...,
"wall_s": ...}`` or ``{"ok": false, "error": "<LAMMPS message>"}``. The parent
(:func:`stresscorr.samples.process.run_child`) reads it; a crash that leaves no status file is
reported as such. Keeping LAMMPS in a child process means a crash cannot take finished samples
with it.

LAMMPS from PyPI links ``libmpi.so.12`` from the mpich wheel, which lives in
``<sys.prefix>/lib`` where the loader does not look: :func:`load_lammps` preloads it with
``RTLD_GLOBAL`` before ``import lammps``.
"""

from __future__ import annotations

import ctypes
import json
import math
import os
import sys
import time
from pathlib import Path
from types import ModuleType

__all__ = ["INPUT_FILE", "LOG_FILE", "STATUS_FILE", "load_lammps", "run_input"]

INPUT_FILE = "in.lammps"
LOG_FILE = "log.lammps"
STATUS_FILE = "status.json"


def load_lammps() -> ModuleType:
    """Import the ``lammps`` module, preloading the mpich wheel's ``libmpi.so.12`` if present.

    Raises
    ------
    ImportError
        If the ``lammps`` module cannot be imported (with the reason).
    """
    lib = Path(sys.prefix) / "lib" / "libmpi.so.12"
    if lib.exists():
        ctypes.CDLL(str(lib), mode=ctypes.RTLD_GLOBAL)
    try:
        import lammps
    except ImportError as exc:
        raise ImportError(
            f"cannot import the LAMMPS Python module ({exc}); install it with "
            "pip install 'lammps[mpi]'"
        ) from exc
    return lammps


def run_input(workdir: str | Path) -> dict:
    """Run ``workdir/in.lammps`` here and return (and, on rank 0, write) the status record."""
    workdir = Path(workdir).resolve()
    os.chdir(workdir)
    t0 = time.perf_counter()
    status: dict
    lmp = None
    rank = 0
    try:
        lammps = load_lammps()
        lmp = lammps.lammps(cmdargs=["-log", LOG_FILE, "-screen", "none", "-nocite"])
        rank = lmp.extract_setting("world_rank") if hasattr(lmp, "extract_setting") else 0
        lmp.file(INPUT_FILE)
        try:
            ke = float(lmp.get_thermo("ke"))
        except Exception:  # a script without a temperature compute (minimisation only)
            ke = None
        atoms = int(lmp.get_natoms())
        status = {"ok": True, "ke": ke, "atoms": atoms, "wall_s": time.perf_counter() - t0,
                  "lammps_version": int(lmp.version())}
        if ke is not None and not math.isfinite(ke):
            status = {"ok": False, "error": f"kinetic energy is not finite at the end ({ke})"}
    except Exception as exc:  # LAMMPS errors arrive as plain Exceptions
        status = {"ok": False, "error": _one_line(str(exc)) or type(exc).__name__}
    finally:
        if lmp is not None:
            lmp.close()
    if rank == 0:
        tmp = workdir / (STATUS_FILE + ".tmp")
        tmp.write_text(json.dumps(status))
        os.replace(tmp, workdir / STATUS_FILE)
    return status


def _one_line(message: str) -> str:
    """A LAMMPS error message on one line, without the 'ERROR:' prefix and the docs link."""
    lines = [ln.strip() for ln in message.splitlines()
             if ln.strip() and not ln.startswith("For more information")]
    return " ".join(lines).removeprefix("ERROR: ").strip()


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python runner.py WORKDIR", file=sys.stderr)
        return 2
    return 0 if run_input(args[0])["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
