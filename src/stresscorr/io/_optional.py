"""Optional dependencies of the readers (``pip install stresscorr[formats]``)."""

from __future__ import annotations

import importlib
from types import ModuleType

from ..errors import StresscorrError

__all__ = ["MissingDependencyError", "require_module"]

#: The extra that installs every optional reader dependency.
EXTRA = "formats"


class MissingDependencyError(StresscorrError, ImportError):
    """A format whose reader needs a package that is not installed.

    Under the package's root (the CLI prints its one line) and an :class:`ImportError`
    (``except ImportError`` keeps working). Exit status 2, as for bad input or usage: the
    fix is the user's, the install command the message names. Not a ``ValueError``: it is
    no bad value, and code that turns a ``ValueError`` into an option's message must not
    catch it.
    """

    exit_status = 2


def require_module(module: str, format_name: str, package: str | None = None) -> ModuleType:
    """``import module``, or :class:`MissingDependencyError` naming the format and the install command."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise MissingDependencyError(
            f"format {format_name!r} needs the package {package or module!r}, which is not installed: "
            f"pip install stresscorr[{EXTRA}] (or pip install {package or module})"
        ) from exc
