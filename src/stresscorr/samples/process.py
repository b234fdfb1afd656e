"""The child process that runs one LAMMPS input, and how its failures are classified.

:func:`run_child` starts ``python .../stresscorr/samples/runner.py WORKDIR`` (under ``mpiexec -n
n_mpi`` when ``n_mpi > 1``), waits for it and reads the ``status.json`` it leaves; a LAMMPS error, a
crash, a timeout or a missing status becomes a :class:`~stresscorr.samples.errors.SimulationError`
with the seed, the log path and a ``kind``. Every LAMMPS run of the package goes through here (a
sample, the amorphous preparation, each strain case of the elastic constants), so that a LAMMPS
crash cannot take the caller down.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

from . import runner
from .config import SimulationConfig
from .errors import SimulationError
from .runner import LOG_FILE, STATUS_FILE

__all__ = ["OUTPUT_FILE", "classify_error", "run_child"]

#: The child's stdout and stderr (the tail is quoted when it dies without a status).
OUTPUT_FILE = "runner.out"


def classify_error(message: str) -> str:
    """The :attr:`SimulationError.kind` of a LAMMPS error message."""
    low = message.lower()
    if "lost atoms" in low:
        return "lost atoms"
    if "halt" in low:  # fix halt: kinetic energy above max_kinetic_energy
        return "unstable"
    if "unrecognized" in low or ("unknown" in low and "style" in low) or "not enabled" in low:
        return "missing feature"
    return "lammps error"


def run_child(config: SimulationConfig, seed: int | None, workdir: Path, timeout: float | None) -> dict:
    """Run ``workdir/in.lammps`` in a child process; return its status or raise SimulationError.

    Only ``config.n_mpi`` is read (the number of MPI ranks).
    """
    # run runner.py as a script: importing the package would cost ~0.3 s of start-up per sample
    cmd = [sys.executable, str(Path(runner.__file__).resolve()), str(workdir)]
    if config.n_mpi > 1:
        mpiexec = shutil.which("mpiexec", path=str(Path(sys.prefix) / "bin")) or shutil.which("mpiexec")
        if mpiexec is None:
            raise SimulationError(f"n_mpi = {config.n_mpi} needs mpiexec, which is not installed",
                                  seed=seed, kind="missing feature")
        cmd = [mpiexec, "-n", str(config.n_mpi)] + cmd
    status_file = workdir / STATUS_FILE
    status_file.unlink(missing_ok=True)
    # The child ends itself when this process dies (runner.die_with_parent): no orphan keeps
    # writing into a directory that a rerun is about to use.
    env = dict(os.environ, OMP_NUM_THREADS="1", **{runner.PARENT_ENV: str(os.getpid())})
    with open(workdir / OUTPUT_FILE, "w") as out:
        try:
            proc = subprocess.run(cmd, stdout=out, stderr=subprocess.STDOUT, env=env,
                                  timeout=timeout, check=False)
        except subprocess.TimeoutExpired:
            raise SimulationError(f"timed out after {timeout} s", seed=seed,
                                  log_path=workdir / LOG_FILE, kind="crashed") from None
    if not status_file.exists():
        tail = (workdir / OUTPUT_FILE).read_text()[-500:].strip()
        raise SimulationError(
            f"the LAMMPS process exited with code {proc.returncode} without a status"
            + (f": {tail}" if tail else ""), seed=seed, log_path=workdir / LOG_FILE, kind="crashed",
        )
    status = json.loads(status_file.read_text())
    if not status.get("ok"):
        msg = status.get("error", "unknown error")
        raise SimulationError(msg, seed=seed, log_path=workdir / LOG_FILE, kind=classify_error(msg))
    return status
