r"""The correlation components a figure draws: their names, labels, panel order and colour scales.

A component is named by its two stress components (:func:`stresscorr.theory.notation.notation`):
the six ``xxxx, yyyy, xyxy, xxyy, xxxy, yyxy`` in 2D, the 21 of ``notation(3)`` in 3D
(``xxxx``, ``xxyz``, ...: the two Voigt components ``xx, yy, zz, yz, xz, xy`` of the
``(6, 6)`` matrix, row then column). A name means the same component in either dimension and
has one panel title, ``$C_{name}$`` (:data:`_LABEL`).

The figures of a 2D measurement (maps, profiles, theory, real space) draw all six in the paper's
panel order, :data:`PANEL_ORDER` (two rows of three). Their maps are normalised by the maximum of
``C_xxxx`` (as in the paper); the non-negative diagonal components (xxxx, yyyy, xyxy) use a
sequential map from 0, the components that can change sign (:data:`SIGNED`: xxyy, xxxy, yyxy) a
diverging map centred on 0; all six share one limit so the panels can be compared by eye.

The figures of a 3D measurement (:mod:`.slices`, :mod:`.sphere`, the planar cuts of
:mod:`.profiles`) draw the components they are asked for (:data:`DEFAULT_COMPONENTS`), each
taken from an array ``(..., 6, 6)``, ``(..., 21)`` (storage order of ``notation(3)``) or a
mapping name -> array (:func:`_component`). A diagonal component (a variance: ``xxxx``,
``yzyz``, ...) uses the sequential map ``magma`` from 0, any other component the diverging
``RdBu_r`` centred on 0. Each component has one colour scale (one colour bar under its column)
shared by the measured and the theory panels; its limit is set by the theory when there is one
(noise does not set it), otherwise by the measurement. A component that vanishes (by symmetry,
on the plotted set) takes the largest limit of the figure, so that it shows as blank instead of
magnified round-off. NaN (no mode, an empty bin, ``q = 0``) is left blank.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from ..theory.notation import DIMENSIONS, notation

__all__ = ["DEFAULT_COMPONENTS", "PANEL_ORDER"]

#: The paper's panel order (two rows of three).
PANEL_ORDER: tuple[str, ...] = ("xxxx", "xxyy", "xxxy", "yyyy", "yyxy", "xyxy")
#: The 2D components that can change sign (drawn on a diverging map).
SIGNED = frozenset({"xxyy", "xxxy", "yyxy"})
#: The panel title of every component name, of either dimension (a 2D name is that of the
#: same in-plane component in 3D, with the same title).
_LABEL: dict[str, str] = {name: label for d in DIMENSIONS for name, label in notation(d).correlation_labels.items()}

_NT = notation(3)
_NAMES: tuple[str, ...] = _NT.correlation_names
_PAIRS: dict[str, tuple[int, int]] = dict(_NT.correlations)

#: The components drawn by default: four variances (normal and shear, in and out of the
#: xy plane) and two signed couplings (a normal-normal and a normal-shear one).
DEFAULT_COMPONENTS: tuple[str, ...] = ("xxxx", "zzzz", "xyxy", "yzyz", "xxyy", "xxyz")


def _components(components: Sequence[str] | str) -> tuple[str, ...]:
    names = (components,) if isinstance(components, str) else tuple(components)
    if not names:
        raise ValueError("components must name at least one correlation component")
    unknown = [n for n in names if n not in _PAIRS]
    if unknown:
        raise ValueError(f"unknown component(s) {', '.join(map(repr, unknown))}; choose from {', '.join(_NAMES)}")
    return names


def _is_diagonal(name: str) -> bool:
    a, b = _PAIRS[name]
    return a == b


def _component(data, name: str, shape: tuple[int, ...]) -> np.ndarray:
    """One component of ``(..., 6, 6)``, ``(..., 21)`` (storage order of ``notation(3)``) or a mapping."""
    if isinstance(data, Mapping):
        out = np.asarray(data[name], dtype=float)
    else:
        arr = np.asarray(data)
        if arr.shape == shape + (6, 6):
            a, b = _PAIRS[name]
            out = arr[..., a, b]
        elif arr.shape == shape + (len(_NAMES),):
            out = arr[..., _NAMES.index(name)]
        else:
            raise ValueError(
                f"a correlation map must have shape {shape + (6, 6)} or {shape + (len(_NAMES),)} "
                f"(or be a mapping name -> {shape}), got {arr.shape}")
        out = np.real(out).astype(float)
    if out.shape != shape:
        raise ValueError(f"component {name!r} must have shape {shape}, got {out.shape}")
    return out


def _limits(names: Sequence[str], sources: Mapping[str, Sequence[np.ndarray]]) -> dict[str, float]:
    """Per component the largest ``|C|`` of its reference arrays (theory first, else measured).

    A vanishing component (below 1e-6 of the largest) gets the largest limit."""
    lim = {}
    for name in names:
        value = 0.0
        for arr in sources[name]:
            finite = np.abs(arr[np.isfinite(arr)])
            if finite.size:
                value = max(value, float(finite.max()))
        lim[name] = value
    top = max(lim.values(), default=0.0)
    if not np.isfinite(top) or top <= 0:
        top = 1.0
    return {n: (v if v > 1e-6 * top else top) for n, v in lim.items()}


def _signed(names: Sequence[str], sources: Mapping[str, Sequence[np.ndarray]], limits: Mapping[str, float]) -> dict[str, bool]:
    """A component is drawn on the diverging map unless it is a variance (diagonal) and its
    reference arrays hold no negative value (below -1e-9 of its limit): a derived quantity
    passed under a diagonal name (a deviation, a difference) still shows its sign."""
    out = {}
    for name in names:
        negative = any(np.any(arr[np.isfinite(arr)] < -1e-9 * limits[name]) for arr in sources[name])
        out[name] = not _is_diagonal(name) or negative
    return out


def _colour_kwargs(signed: bool, limit: float) -> dict:
    if signed:
        return {"cmap": "RdBu_r", "vmin": -limit, "vmax": limit}
    return {"cmap": "magma", "vmin": 0.0, "vmax": limit}


def _colorbar(fig, mappable, axes, *, location="bottom"):
    from matplotlib.ticker import MaxNLocator

    cb = fig.colorbar(mappable, ax=axes, location=location, shrink=0.85, aspect=14, pad=0.02)
    cb.locator = MaxNLocator(3)
    cb.formatter.set_powerlimits((-2, 3))
    cb.update_ticks()
    cb.ax.tick_params(labelsize=6)
    cb.ax.xaxis.get_offset_text().set_fontsize(6)
    return cb


def _row_labels(labels: Sequence[str], n: int) -> list[str]:
    labels = [labels] if isinstance(labels, str) else list(labels)
    if len(labels) < n:
        raise ValueError(f"labels must name the {n} row(s) (measured, theory), got {labels!r}")
    return labels[:n]
