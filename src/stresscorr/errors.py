"""The package's exceptions: one root, and what each kind of failure means for the CLI.

Every exception the package raises on purpose derives from :class:`StresscorrError`, and
also from the built-in class a caller would expect (``ValueError`` for bad input,
``RuntimeError`` for a failure at run time), so ``except ValueError`` keeps working.

``exit_status`` is what ``stresscorr`` returns when the exception stops a command:

====================  =====  ==============================================================
class                 exit   meaning
====================  =====  ==============================================================
:class:`InputError`   2      bad input or usage: a configuration, file, option or value
:class:`RunError`     1      a failure at run time that stops the job (every sample failed,
                             the disk full, an unwritable output directory)
====================  =====  ==============================================================

The concrete classes live beside the code that raises them:
``ConfigError`` (:mod:`stresscorr.config`), ``DataFormatError`` and
``DataFileNotFoundError`` (:mod:`stresscorr.io.errors`), ``SampleFileError``
(:mod:`stresscorr.io.npz`), ``SimulationError`` (:mod:`stresscorr.samples.errors`),
``NotComputedError`` (:mod:`stresscorr.correlation.estimator`).
"""

from __future__ import annotations

__all__ = ["InputError", "RunError", "StresscorrError"]


class StresscorrError(Exception):
    """Root of every exception the package raises on purpose."""

    #: Exit status of the CLI when this exception stops a command.
    exit_status: int = 1


class InputError(StresscorrError, ValueError):
    """Bad input or usage (exit status 2): the message names the argument, file or key."""

    exit_status = 2


class RunError(StresscorrError, RuntimeError):
    """A failure at run time that stops the job (exit status 1)."""

    exit_status = 1
