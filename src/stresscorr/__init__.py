"""stresscorr: measure and predict stress-stress correlations in 2D solids.

``stresscorr.analyze(paths, format=...)`` analyses data files from Python (a notebook) and
returns a :class:`~stresscorr.api.Result` (:mod:`stresscorr.api`). Subpackages:
:mod:`stresscorr.theory` (elasticity predictions), :mod:`stresscorr.correlation` (the
estimator), :mod:`stresscorr.samples` (lattices, packings, LAMMPS), :mod:`stresscorr.io`
(readers and results).
"""

from ._version import __version__
from .box import Box
from .sample import Contacts, Sample

__all__ = ["Box", "Contacts", "Result", "Sample", "__version__", "analyze"]


def __getattr__(name: str):
    # The notebook entry point (stresscorr.api) pulls in the whole pipeline and matplotlib:
    # imported on first use, so that `import stresscorr` (and every subpackage) stays light.
    if name in ("analyze", "Result"):
        from . import api

        return getattr(api, name)
    raise AttributeError(f"module 'stresscorr' has no attribute {name!r}")
