r"""Tapering windows for bounded (non-periodic) samples.

A bounded sample (an experiment) is not periodic: its field, transformed on the modes of
its bounding rectangle, jumps at the edges and the jump leaks into every mode. A window
``w(r)`` multiplies the particle weights, ``a_p sigma_p -> w(r_p) a_p sigma_p``, so the
measured spectrum becomes the true one convolved with the normalised ``|W(q)|^2``:

.. math::  C_w(q) = \frac{\int d^2k\,|W(q - k)|^2\, C(k) / (2\pi)^2}{\int d^2r\, w(r)^2}.

The windows are separable, ``w(x, y) = w_1(u) w_1(v)`` with ``u = (x - x_0)/L_x`` and
``v = (y - y_0)/L_y`` over the sample's box (its bounding rectangle; one factor per axis
of the box in any dimension; over a tilted cell, one factor per fractional coordinate, so
that the taper follows its faces, :func:`cell_window_weights`):

``"hann"``
    ``w_1(u) = sin^2(pi u)``: main lobe of ``|W|^2`` two grid modes wide on each side,
    sidelobes of ``|W|^2`` falling as ``n^{-6}``; the pinch point at ``q = 0`` is
    smeared over ``|n|, |m| <~ 2``.
``"tukey"`` or ``("tukey", alpha)``
    flat in the middle, ``sin^2`` tapers over a fraction ``alpha`` (default 0.5) of each
    axis (``alpha = 1`` is Hann, ``alpha -> 0`` the box); narrower main lobe, more
    sidelobe leakage, less data thrown away.
``None``
    the box window ``w = 1``: ``|W|^2`` sidelobes fall only as ``n^{-2}``.

Normalisation: the estimator divides by ``A_w = sum_p a_p w_p^2`` instead of the box area,
which keeps the level of white noise (``C = <a> Sigma``) unchanged. Neighbouring modes
become correlated over the main-lobe width, so an average over a band of modes gains
less from the number of modes; the standard errors of the estimator come from the
sample-to-sample scatter and include this.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..box import Box
from ..validation import require, to_float

__all__ = ["WINDOWS", "cell_window_weights", "check_window", "window_weights"]

#: Valid window names.
WINDOWS: tuple[str, ...] = ("hann", "tukey")


def check_window(window: Any) -> tuple[str, float] | None:
    """Validate a window specification; returns ``None`` or ``(name, alpha)``."""
    if window is None:
        return None
    if isinstance(window, str):
        name, alpha = window, 0.5
    elif isinstance(window, tuple) and len(window) == 2 and isinstance(window[0], str):
        name, alpha = window
    else:
        raise ValueError(
            f"window must be None, a name or (name, alpha), got {window!r}; valid names: {', '.join(WINDOWS)}"
        )
    if name not in WINDOWS:
        raise ValueError(f"unknown window {name!r}; choose None or one of {', '.join(map(repr, WINDOWS))}")
    if name == "hann" and not isinstance(window, str) and window[1] != 1.0:
        raise ValueError(f"the 'hann' window takes no parameter, got {window!r}; use ('tukey', alpha)")
    name_alpha = "window parameter alpha"
    alpha = to_float(name_alpha, alpha, must="be a number in (0, 1]", accept="any", exc=ValueError)
    require(0.0 < alpha <= 1.0, name_alpha, alpha, must="lie in (0, 1]")
    return name, (1.0 if name == "hann" else alpha)


def _taper(u: np.ndarray, alpha: float) -> np.ndarray:
    """1D Tukey taper on [0, 1] (Hann for alpha = 1); 0 outside."""
    u = np.clip(u, 0.0, 1.0)
    w = np.ones_like(u)
    edge = alpha / 2.0
    lo = u < edge
    hi = u > 1.0 - edge
    w[lo] = np.sin(np.pi * u[lo] / alpha) ** 2
    w[hi] = np.sin(np.pi * (1.0 - u[hi]) / alpha) ** 2
    return w


def window_weights(
    positions: np.ndarray, box: tuple[float, ...], origin: tuple[float, ...], window: Any
) -> np.ndarray:
    """Window values ``w(r_p)`` at the given positions, shape ``(N,)`` (ones for ``None``).

    ``box`` and ``origin`` are the lengths and the lower corner of the box (``Box.lengths``,
    ``Box.origin``), one per column of ``positions``.
    """
    spec = check_window(window)
    r = np.asarray(positions, dtype=float)
    if spec is None:
        return np.ones(r.shape[0])
    _, alpha = spec
    w = _taper((r[:, 0] - origin[0]) / box[0], alpha)
    for k in range(1, r.shape[1]):
        w = w * _taper((r[:, k] - origin[k]) / box[k], alpha)
    return w


def cell_window_weights(points: np.ndarray, cell: Box, window: Any) -> np.ndarray:
    """The window over a :class:`~stresscorr.box.Box` at ``points``: per Cartesian axis when orthogonal,
    per fractional coordinate of a tilted cell (the taper follows its faces)."""
    if window is not None and cell.tilted:
        return window_weights(cell.fractional(points), (1.0,) * cell.dim, (0.0,) * cell.dim, window)
    return window_weights(points, cell.lengths, cell.origin, window)
