"""Readers of particle data (PeGS, generic CSV, LAMMPS dumps, HOOMD GSD, extended XYZ) and sample files (NPZ).

:func:`load_frames` is the one entry point by format name; every reader raises
:class:`DataFormatError` (file, line, problem) for a bad file.
"""

from .errors import DataFileNotFoundError, DataFormatError
from .readers import FORMATS, load_frames, open_frames  # first: fixes the registration order
from .generic import GenericReader, read_generic, write_generic
from .lammps_dump import LammpsDumpReader, read_lammps_dump
from .gsd import GsdReader, read_gsd
from .extxyz import ExtxyzReader, read_extxyz
from ._optional import MissingDependencyError
from .npz import NpzReader, SampleFileError, load_sample, save_sample, verify_sample
from .pegs import RIGIDLIBRARY_PX_TO_M, PegsReader, read_pegs

__all__ = [
    "FORMATS",
    "RIGIDLIBRARY_PX_TO_M",
    "DataFileNotFoundError",
    "DataFormatError",
    "ExtxyzReader",
    "GenericReader",
    "GsdReader",
    "LammpsDumpReader",
    "MissingDependencyError",
    "NpzReader",
    "PegsReader",
    "SampleFileError",
    "load_frames",
    "load_sample",
    "open_frames",
    "read_extxyz",
    "read_generic",
    "read_gsd",
    "read_lammps_dump",
    "read_pegs",
    "save_sample",
    "verify_sample",
    "write_generic",
]
