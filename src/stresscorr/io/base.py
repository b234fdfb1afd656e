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
        return self._build(index % n)

    def __iter__(self) -> Iterator[Sample]:
        for k in range(len(self)):
            yield self._build(k)

    def __repr__(self) -> str:
        return f"<{type(self).__name__} ({self.format_name}): {len(self)} frame(s)>"
