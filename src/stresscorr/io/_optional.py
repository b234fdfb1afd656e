"""Optional dependencies of the readers (``pip install stresscorr[formats]``)."""

from __future__ import annotations

import importlib
from types import ModuleType

__all__ = ["MissingDependencyError", "require_module"]

#: The extra that installs every optional reader dependency.
EXTRA = "formats"


class MissingDependencyError(ImportError):
    """A format whose reader needs a package that is not installed."""


def require_module(module: str, format_name: str, package: str | None = None) -> ModuleType:
    """``import module``, or :class:`MissingDependencyError` naming the format and the install command."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise MissingDependencyError(
            f"format {format_name!r} needs the package {package or module!r}, which is not installed: "
            f"pip install stresscorr[{EXTRA}] (or pip install {package or module})"
        ) from exc
