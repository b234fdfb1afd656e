"""The exception a failed simulation raises."""

from __future__ import annotations

from pathlib import Path

from ..errors import RunError

__all__ = ["SimulationError", "SimulationWarning"]


class SimulationError(RunError):
    """A sample's simulation failed.

    Attributes
    ----------
    seed : int or None
        The sample seed.
    log_path : pathlib.Path or None
        The LAMMPS log of the failed run (read it for the details).
    kind : str
        One of ``"lost atoms"``, ``"unstable"``, ``"impossible box"``, ``"missing feature"``,
        ``"crashed"``, ``"bad output"``, ``"lammps error"``.
    message : str
        What went wrong, without the kind and the seed and log (``str(error)`` has them).
    """

    def __init__(
        self,
        message: str,
        *,
        seed: int | None = None,
        log_path: str | Path | None = None,
        kind: str = "lammps error",
    ) -> None:
        self.seed = seed
        self.log_path = None if log_path is None else Path(log_path)
        self.kind = kind
        self.message = message
        where = []
        if seed is not None:
            where.append(f"sample seed {seed}")
        if self.log_path is not None:
            where.append(f"log: {self.log_path}")
        super().__init__(f"{kind}: {message}" + (f" ({'; '.join(where)})" if where else ""))

    def __reduce__(self):  # keep the attributes through pickling (dask, multiprocessing)
        return (_rebuild, (self.args[0], self.seed, self.log_path, self.kind, self.message))


def _rebuild(full_message: str, seed, log_path, kind, message=None) -> SimulationError:
    err = SimulationError.__new__(SimulationError)
    RuntimeError.__init__(err, full_message)
    err.seed, err.log_path, err.kind = seed, log_path, kind
    err.message = full_message if message is None else message
    return err


class SimulationWarning(UserWarning):
    """A sample finished but not as asked (e.g. the walls of a walled run never reached the onset
    pressure of its compression); the message names the seed and the file."""
