"""The frame-reader contract shared by every particle-data reader.

A reader parses and validates its files when it is constructed (so a bad file fails
at once, with :class:`~stresscorr.io.errors.DataFormatError` naming the file and the
line) and then behaves as a read-only sequence of frames: ``len(reader)``,
``reader[k]`` (a :class:`~stresscorr.Sample`), iteration, and ``reader.frames`` (the
frame labels as they appear in the files: PeGS frame numbers, LAMMPS timesteps...).

Readers register themselves: a subclass that sets ``format_name`` is added to
:data:`FORMATS` (name -> class) when its module is imported, so a new format is one
class (plus one import line in :mod:`stresscorr.io.readers`). ``n_paths`` and
``path_usage`` say which files it takes; its keyword-only constructor arguments are the
options it takes, and :func:`~stresscorr.io.readers.open_frames` refuses any other.
"""

from __future__ import annotations

import inspect
from abc import ABC, abstractmethod
from collections.abc import Iterator

from ..errors import InputError
from ..sample import Sample
from .errors import DataFormatError

__all__ = ["FORMATS", "FrameReader"]

#: Every registered reader, by format name, in registration order.
FORMATS: dict[str, type["FrameReader"]] = {}


class FrameReader(ABC):
    """Abstract base: a sequence of :class:`~stresscorr.Sample`, one per frame."""

    #: The format's name (``--format`` on the command line); set it to register the class.
    format_name: str = ""
    #: Smallest and largest number of input files (``None``: any number).
    n_paths: tuple[int, int | None] = (1, 1)
    #: The input files as the user gives them, for messages (e.g. ``"dump[, local dump]"``).
    path_usage: str = ""

    def __init_subclass__(cls, **kwargs) -> None:
        super().__init_subclass__(**kwargs)
        name = cls.__dict__.get("format_name")
        if name:
            if name in FORMATS and FORMATS[name] is not cls:
                raise TypeError(f"format {name!r} is registered twice ({FORMATS[name].__name__} and {cls.__name__})")
            FORMATS[name] = cls

    @classmethod
    def option_names(cls) -> tuple[str, ...]:
        """The options the format takes: the keyword-only arguments of its constructor."""
        params = inspect.signature(cls.__init__).parameters.values()
        return tuple(p.name for p in params if p.kind is inspect.Parameter.KEYWORD_ONLY)

    @property
    @abstractmethod
    def frames(self) -> tuple[int, ...]:
        """Frame labels, in file order."""

    @abstractmethod
    def _build(self, index: int) -> Sample:
        """The sample of the ``index``-th frame (0-based)."""

    def __len__(self) -> int:
        return len(self.frames)

    def __getitem__(self, index: int) -> Sample:
        if isinstance(index, bool) or not isinstance(index, int):
            raise TypeError(f"frame index must be an int, got {type(index).__name__}")
        n = len(self)
        if not -n <= index < n:
            raise IndexError(f"frame index {index} out of range for {n} frame(s)")
        return self._sample(index % n)

    def __iter__(self) -> Iterator[Sample]:
        for k in range(len(self)):
            yield self._sample(k)

    def _sample(self, index: int) -> Sample:
        """:meth:`_build`, with any refusal of the derived values reported against the file.

        The readers check their files line by line; what :class:`~stresscorr.Sample` still
        refuses (e.g. an area that underflows to zero) is a property of the file too, so it
        becomes a :class:`DataFormatError` naming the file and the frame.
        """
        try:
            return self._build(index)
        except InputError:  # already names its file
            raise
        except ValueError as exc:
            raise DataFormatError(self._frame_file(index), None, f"frame {self.frames[index]}: {exc}") from exc

    def _frame_file(self, index: int) -> str:
        """The file that holds the ``index``-th frame (for messages): the first of ``files``
        unless a reader spreads its frames over several files."""
        files = getattr(self, "files", None) or ["<unknown file>"]
        return str(files[0])

    def __repr__(self) -> str:
        return f"<{type(self).__name__} ({self.format_name}): {len(self)} frame(s)>"
