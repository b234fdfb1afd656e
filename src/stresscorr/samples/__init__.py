"""Sample preparation (lattices, packings) and LAMMPS simulation.

* :class:`SimulationConfig` (:mod:`.config`): every parameter of a sample, validated. It looks
  its system and its preparation up by name in :mod:`.registry` and imports no strategy (each
  strategy takes the config as its argument, so it imports the config).
* :mod:`.systems`: each simulated system (triangular, square, amorphous) as a :class:`System`
  strategy, registered by name (:func:`get_system`, :func:`register_system`).
* :mod:`.areas`: the per-particle area rules (:data:`AREA_RULES`).
* :mod:`.lattices`, :mod:`.packings`: triangular and square crystals with quenched disorder,
  jammed bidisperse amorphous packings (:class:`Packing`).
* :mod:`.jamming`: the amorphous preparation run by LAMMPS' FIRE.
* :mod:`.preparations`: how a sample reaches its final density (``preparation``: damped or
  quasistatic), registered by name (:data:`PREPARATIONS`).
* :mod:`.lammps_input`: the LAMMPS script as a list of strings, and the data file.
* :mod:`.process`: the child process that runs one LAMMPS input (:mod:`.runner` is its script).
* :func:`run_sample` (:mod:`.driver`): one sample in a child LAMMPS process -> :class:`~stresscorr.Sample`.
* :func:`run_ensemble` (:mod:`.ensemble`): independent samples, resumable, local or Dask.
* :func:`measure_elastic_constants` (:mod:`.elastic`): C11, C22, C12, C66 from affine strains.
"""

from .areas import AREA_RULES, AreaRule
from .config import SYSTEMS, SimulationConfig
from .driver import run_sample
from .elastic import ElasticResult, measure_elastic_constants
from .ensemble import EnsembleResult, FailedSample, derive_seeds, load_ensemble, parse_selection, run_ensemble
from .errors import SimulationError
from .jamming import jam_with_lammps
from .lammps_input import build_lammps_input, write_data_file
from .lattices import Packing, apply_disorder, square_lattice, triangular_lattice
from .packings import amorphous_packing, build_packing
from .preparations import PREPARATIONS, Preparation  # importing the strategies registers them
from .systems import System, get_system, register_system

__all__ = [
    "AREA_RULES",
    "PREPARATIONS",
    "SYSTEMS",
    "AreaRule",
    "ElasticResult",
    "EnsembleResult",
    "FailedSample",
    "Packing",
    "Preparation",
    "SimulationConfig",
    "SimulationError",
    "System",
    "amorphous_packing",
    "apply_disorder",
    "build_lammps_input",
    "build_packing",
    "derive_seeds",
    "get_system",
    "jam_with_lammps",
    "load_ensemble",
    "measure_elastic_constants",
    "parse_selection",
    "register_system",
    "run_ensemble",
    "run_sample",
    "square_lattice",
    "triangular_lattice",
    "write_data_file",
]
