"""The frame-reader contract shared by every particle-data reader.

A reader parses and validates its files when it is constructed (so a bad file fails
at once, with :class:`~stresscorr.io.errors.DataFormatError` naming the file and the
line) and then behaves as a read-only sequence of frames: ``len(reader)``,
``reader[k]`` (a :class:`~stresscorr.Sample`), iteration, and ``reader.frames`` (the
frame labels as they appear in the files: PeGS frame numbers, LAMMPS timesteps...).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterator

from ..sample import Sample
from .errors import DataFormatError

__all__ = ["FrameReader"]


class FrameReader(ABC):
    """Abstract base: a sequence of :class:`~stresscorr.Sample`, one per frame."""

    format_name: str = ""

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
        except DataFormatError:
            raise
        except ValueError as exc:
            files = getattr(self, "files", None) or ["<unknown file>"]
            raise DataFormatError(files[0], None, f"frame {self.frames[index]}: {exc}") from exc

    def __repr__(self) -> str:
        return f"<{type(self).__name__} ({self.format_name}): {len(self)} frame(s)>"
