"""The look every figure shares, and the one way to write a figure to disk.

Every plotting function of :mod:`stresscorr.plotting` builds its
:class:`matplotlib.figure.Figure` without pyplot (no global state, no display needed) with
:func:`_figure` (constrained layout, sized for a two-column paper: :data:`FULL_WIDTH`), under the
package's font sizes (:func:`_styled`), and returns it; :func:`save_figure` writes it through the
Agg canvas (PNG and PDF by default), each file replaced whole, never half-written.

Conventions owned here: the font sizes, the figure width, the ticks of an angle axis
(:data:`_PI_TICKS`: ``0`` to ``2 pi`` in quarters) and the number format of panel labels
(:func:`_compact`).
"""

from __future__ import annotations

import io

from pathlib import Path
from typing import Sequence

import numpy as np
from matplotlib.figure import Figure

from ..results import atomic_write

__all__ = ["FULL_WIDTH", "save_figure"]

# Width of a two-column figure in inches (APS: 7.0 in); fonts readable at that size.
FULL_WIDTH = 7.0
_RC = {"font.size": 8, "axes.labelsize": 8, "axes.titlesize": 9, "legend.fontsize": 7}

#: The ticks of an angle axis from 0 to 2 pi.
_PI_TICKS = (np.linspace(0, 2 * np.pi, 5), ["0", r"$\pi/2$", r"$\pi$", r"$3\pi/2$", r"$2\pi$"])


def _figure(width: float, height: float) -> Figure:
    return Figure(figsize=(width, height), layout="constrained")


def _styled(function):
    """Run a plotting function under the package's font sizes (rcParams are read when the
    artists are created, so the context must cover the whole function)."""
    import functools

    @functools.wraps(function)
    def wrapper(*args, **kwargs):
        import matplotlib as mpl

        with mpl.rc_context(_RC):
            return function(*args, **kwargs)

    return wrapper


def save_figure(fig: Figure, path_stem: str | Path, *, formats: Sequence[str] = ("png", "pdf"), dpi: int = 200) -> list[Path]:
    """Write ``fig`` as ``path_stem.png`` and ``path_stem.pdf``; return the paths."""
    stem = Path(path_stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    out = []
    for fmt in formats:
        path = stem.with_suffix("." + fmt)
        buffer = io.BytesIO()
        fig.savefig(buffer, dpi=dpi, format=fmt)
        out.append(atomic_write(path, buffer.getbuffer()))  # a full disk: nothing half-written left
    return out


def _compact(value: float) -> str:
    """A number for a panel label: 3 decimals near 1, fewer for large magnitudes."""
    if not np.isfinite(value):
        return "n/a"
    return f"{value:.3f}" if abs(value) < 10 else f"{value:.3g}"
