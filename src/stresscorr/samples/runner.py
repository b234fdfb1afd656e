"""Run one LAMMPS input in *this* process: the body of a sample's child process.

``python path/to/runner.py WORKDIR`` (optionally under ``mpiexec -n K``; the module imports
nothing from the package, so the child starts as fast as a bare ``lmp``) runs
``WORKDIR/in.lammps`` with the ``lammps`` Python module, logging to ``WORKDIR/log.lammps``,
and writes ``WORKDIR/status.json`` (rank 0): ``{"ok": true, "ke": ..., "atoms": ...,
"wall_s": ...}`` or ``{"ok": false, "error": "<LAMMPS message>"}``. The parent
(:func:`stresscorr.samples.process.run_child`) reads it; a crash that leaves no status file is
reported as such. Keeping LAMMPS in a child process means a crash cannot take finished samples
with it.

The child never outlives the run that started it, whatever kills that run (``kill -9``
included): on Linux it asks the kernel for ``SIGKILL`` when its parent dies
(``prctl(PR_SET_PDEATHSIG)``), and everywhere a watcher thread ends it within
:data:`WATCH_INTERVAL` seconds of the death of the process named by the environment variable
``STRESSCORR_PARENT_PID`` (the run itself, also when ``mpiexec`` stands in between).

LAMMPS from PyPI links ``libmpi.so.12`` from the mpich wheel, which lives in
``<sys.prefix>/lib`` where the loader does not look: :func:`load_lammps` preloads it with
``RTLD_GLOBAL`` before ``import lammps``.
"""

from __future__ import annotations

import ctypes
import json
import math
import os
import signal
import sys
import threading
import time
from pathlib import Path
from types import ModuleType

__all__ = ["INPUT_FILE", "LOG_FILE", "PARENT_ENV", "STATUS_FILE", "die_with_parent", "load_lammps", "run_input"]

#: Environment variable holding the pid of the run this child belongs to.
PARENT_ENV = "STRESSCORR_PARENT_PID"
#: Seconds between two looks at the parent (the fallback where prctl is not available).
WATCH_INTERVAL = 0.2
_PR_SET_PDEATHSIG = 1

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


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by someone else
        return True
    return True


def die_with_parent(parent_pid: int | None = None) -> None:
    """End this process when its parent, or the run ``parent_pid``, dies.

    ``prctl(PR_SET_PDEATHSIG, SIGKILL)`` on Linux covers the direct parent at once; a daemon
    thread checks every :data:`WATCH_INTERVAL` s that the direct parent is unchanged and
    that ``parent_pid`` is alive (it also covers ``mpiexec`` in between, and other systems).
    LAMMPS runs in C with the GIL released, so the thread keeps running during a ``run``.
    """
    ppid = os.getppid()
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):  # pragma: no cover - exotic libc
            pass
    if not _alive(ppid) or os.getppid() != ppid or (parent_pid is not None and not _alive(parent_pid)):
        os._exit(1)  # the parent died before the request took effect

    def watch() -> None:
        while True:
            time.sleep(WATCH_INTERVAL)
            if os.getppid() != ppid or (parent_pid is not None and not _alive(parent_pid)):
                os._exit(1)

    threading.Thread(target=watch, name="stresscorr-parent-watch", daemon=True).start()


def _parent_from_env() -> int | None:
    try:
        return int(os.environ[PARENT_ENV])
    except (KeyError, ValueError):
        return None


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
    die_with_parent(_parent_from_env())
    return 0 if run_input(args[0])["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
