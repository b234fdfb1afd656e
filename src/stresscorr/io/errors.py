"""Exceptions for bad data files: every message names the file, the line and the problem."""

from __future__ import annotations

import os

from ..errors import InputError

__all__ = ["DataFileNotFoundError", "DataFormatError"]


class DataFormatError(InputError):
    """A data file that cannot be read as the format it claims.

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    line : int or None
        1-based line number of the problem (``None`` when it concerns the whole file).
    message : str
        What is wrong, e.g. ``"field 3 (x) is not a number: 'abc'"``.

    The string form is ``"<path>:<line>: <message>"`` (or ``"<path>: <message>"``),
    the form compilers use, so editors can jump to the line.
    """

    def __init__(self, path: str | os.PathLike, line: int | None, message: str) -> None:
        self.path = os.fspath(path)
        self.line = line
        self.message = message
        where = self.path if line is None else f"{self.path}:{line}"
        super().__init__(f"{where}: {message}")

    def __reduce__(self):  # keep pickling (multiprocessing) working with three arguments
        return (type(self), (self.path, self.line, self.message))


class DataFileNotFoundError(DataFormatError, FileNotFoundError):
    """A data file that does not exist (also a :class:`FileNotFoundError`)."""

    def __init__(self, path: str | os.PathLike, message: str = "no such file") -> None:
        DataFormatError.__init__(self, path, None, message)

    def __reduce__(self):
        return (type(self), (self.path, self.message))
