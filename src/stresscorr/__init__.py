"""stresscorr: measure and predict stress-stress correlations in 2D solids.

Subpackages: :mod:`stresscorr.theory` (elasticity predictions),
:mod:`stresscorr.correlation` (the estimator), :mod:`stresscorr.samples`
(lattices, packings, LAMMPS), :mod:`stresscorr.io` (readers and results).
"""

from importlib.metadata import PackageNotFoundError, version

from .box import Box
from .sample import Contacts, Sample

try:
    __version__ = version("stresscorr")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0+unknown"

__all__ = ["Box", "Contacts", "Sample", "__version__"]
