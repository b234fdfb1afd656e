"""The package version, in one leaf module that imports nothing.

Every module that records or prints the version (``stresscorr.__version__``, the provenance of
a sample and of a run, ``stresscorr --version``) takes it from here, never from the package
top: ``stresscorr/__init__.py`` imports the modules it re-exports, so a module that took a name
from it would import itself in a loop. It must equal ``[project] version`` in pyproject.toml
(tests/test_imports.py checks that).
"""

__version__ = "0.1.0"
