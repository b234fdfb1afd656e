"""Checks of user input, shared by every module that takes arguments, options or settings.

One implementation of each test (is this a real number, an integer in a range, one of
some choices, a finite real array of a shape...) and one way of writing the refusal, so
that the same mistake gets the same message everywhere. The wording of a message stays
with the caller: each check takes the requirement as a verb phrase (``must="be a finite
number > 0"``) and quotes the bad value.

Message forms
    :data:`ARGUMENT`, for function and constructor arguments:
    ``"<name> must <requirement>, got <value>"``, e.g.
    ``n_theta must be an integer >= 1, got 0``.
    :data:`SETTING`, for configuration keys, whose caller prefixes
    ``"<file>: [table] <key> "``: ``"must <requirement> (got <value>)"``, e.g.
    ``runs.toml: [analysis] n_modes must be an integer in [4, 4096] (got 2)``.
    The value is quoted with ``repr``; type checks quote the type's name instead.
Exceptions
    ``TypeError`` for a value of the wrong kind and ``ValueError`` for one of the right
    kind out of range, unless a caller keeps another historical choice (it says so).
Scalars
    What counts as a number differs in kind, not by accident, between the callers;
    :func:`to_float` names the four kinds (``accept=``): ``"number"`` (Python or numpy
    int/float scalars, never bool), ``"python"`` (``int`` and ``float`` only: TOML
    values), ``"real"`` (anything ``float()`` takes except bool, strings and arrays of
    rank >= 1: numpy 0-d arrays, fractions) and ``"any"`` (anything ``float()`` takes).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = [
    "ARGUMENT",
    "SETTING",
    "bounds_text",
    "check_choice",
    "check_flag",
    "check_integer",
    "check_type",
    "float_array",
    "index_array",
    "is_integer",
    "is_real",
    "one_of",
    "real_array",
    "real_number",
    "refusal",
    "require",
    "require_all",
    "shape_text",
    "to_float",
]

#: ``"<name> must <requirement>, got <value>"``: arguments of functions and constructors.
ARGUMENT = "{name} must {must}, got {got}"
#: ``"must <requirement> (got <value>)"``: configuration keys (the caller prefixes the key).
SETTING = "must {must} (got {got})"

_ACCEPT = ("number", "python", "real", "any")


def refusal(name: str, must: str, got: str, *, exc: type[Exception] = ValueError, template: str = ARGUMENT) -> Exception:
    """The exception (not raised) saying that ``name`` must ``must``; ``got`` is already formatted."""
    return exc(template.format(name=name, must=must, got=got))


def require(
    condition: Any, name: str, value: Any, *, must: str, exc: type[Exception] = ValueError, template: str = ARGUMENT
) -> None:
    """Raise ``exc("<name> must <must>, got <value!r>")`` unless ``condition`` holds."""
    if not condition:
        raise refusal(name, must, repr(value), exc=exc, template=template)


def require_all(ok: np.ndarray, name: str, values: np.ndarray, *, must: str, label: str | None = None) -> None:
    """``ValueError("<name> must <must>; <label>[k] = <value>")`` at the first ``k`` where ``ok`` is false.

    For per-particle arrays: ``areas must be > 0; areas[1] = 0.0``. ``label`` is the
    array's name in the message (default ``name``).
    """
    ok = np.asarray(ok)
    if not np.all(ok):
        k = int(np.argmax(~ok))
        raise ValueError(f"{name} must {must}; {label or name}[{k}] = {np.asarray(values)[k].item()!r}")


def check_type(name: str, value: Any, kind: type | tuple[type, ...], *, must: str, template: str = ARGUMENT) -> Any:
    """``value`` if it is an instance of ``kind``, else ``TypeError`` quoting its type's name.

    ``check_type("sample", s, Sample, must="be a stresscorr.Sample")`` gives
    ``sample must be a stresscorr.Sample, got ndarray``.
    """
    if not isinstance(value, kind):
        raise refusal(name, must, type(value).__name__, exc=TypeError, template=template)
    return value


def check_flag(name: str, value: Any, *, must: str = "be True or False", exc: type[Exception] = TypeError,
               template: str = ARGUMENT, numpy: bool = True) -> bool:
    """``value`` as a ``bool``: Python booleans, and numpy booleans unless ``numpy=False``."""
    kinds = (bool, np.bool_) if numpy else bool
    require(isinstance(value, kinds), name, value, must=must, exc=exc, template=template)
    return bool(value)


def one_of(choices: Sequence[Any]) -> str:
    """``"be one of 'a', 'b'"``: the requirement of :func:`check_choice`."""
    return f"be one of {', '.join(map(repr, choices))}"


def check_choice(
    name: str, value: Any, choices: Sequence[str], *, must: str | None = None, template: str = ARGUMENT
) -> str:
    """``value`` if it is one of the strings ``choices``, else ``ValueError`` listing them."""
    require(isinstance(value, str) and value in choices, name, value, must=must or one_of(choices), template=template)
    return value


def is_real(value: Any, *, numpy: bool = True) -> bool:
    """A real scalar number: ``int``/``float`` (and numpy ones unless ``numpy=False``), never a bool."""
    kinds = (int, float, np.integer, np.floating) if numpy else (int, float)
    return isinstance(value, kinds) and not isinstance(value, (bool, np.bool_))


def is_integer(value: Any, *, numpy: bool = True) -> bool:
    """An integer scalar: ``int`` (and numpy integers unless ``numpy=False``), never a bool."""
    kinds = (int, np.integer) if numpy else int
    return isinstance(value, kinds) and not isinstance(value, (bool, np.bool_))


def bounds_text(minimum: Any = None, maximum: Any = None) -> str:
    """``" in [4, 4096]"``, ``" >= 1"``, ``" <= 9"`` or ``""``: the range of :func:`check_integer`."""
    if minimum is not None and maximum is not None:
        return f" in [{minimum}, {maximum}]"
    if minimum is not None:
        return f" >= {minimum}"
    if maximum is not None:
        return f" <= {maximum}"
    return ""


def check_integer(
    name: str,
    value: Any,
    *,
    minimum: int | None = None,
    maximum: int | None = None,
    must: str | None = None,
    numpy: bool = True,
    template: str = ARGUMENT,
) -> int:
    """``value`` as an ``int`` in ``[minimum, maximum]``, else one ``ValueError`` for any failure.

    The default requirement is ``"be an integer" + bounds_text(minimum, maximum)``
    (``n_theta must be an integer >= 1, got 0``); ``numpy=False`` refuses numpy integers.
    """
    ok = is_integer(value, numpy=numpy) and (minimum is None or value >= minimum) and (maximum is None or value <= maximum)
    require(ok, name, value, must=must or f"be an integer{bounds_text(minimum, maximum)}", template=template)
    return int(value)


def to_float(
    name: str,
    value: Any,
    *,
    must: str,
    accept: str = "number",
    exc: type[Exception] = TypeError,
    template: str = ARGUMENT,
) -> float:
    """``value`` as a ``float`` if it is a number of the kind ``accept`` (module docstring).

    Not a check of the range: NaN and infinities pass (see :func:`require`). Otherwise
    ``exc("<name> must <must>, got <value!r>")``.
    """
    if accept not in _ACCEPT:
        raise ValueError(f"accept must be one of {', '.join(map(repr, _ACCEPT))}, got {accept!r}")
    if accept in ("number", "python"):
        require(is_real(value, numpy=accept == "number"), name, value, must=must, exc=exc, template=template)
        return float(value)
    if accept == "real" and (isinstance(value, (bool, np.bool_, str, bytes)) or np.ndim(value) != 0):
        raise refusal(name, must, repr(value), exc=exc, template=template)
    try:
        return float(value)
    except (TypeError, ValueError):
        raise refusal(name, must, repr(value), exc=exc, template=template) from None


# ---------------------------------------------------------------------------- arrays


def shape_text(shape: tuple[int | str | None, ...]) -> str:
    """``(N, 2)``, ``(3,)``: a shape as Python writes it, ``None`` shown as ``N``."""
    dims = ["N" if s is None else str(s) for s in shape]
    return "(" + ", ".join(dims) + ("," if len(dims) == 1 else "") + ")"


def _where(name: str, index: np.ndarray) -> str:
    return f"{name}[{', '.join(str(int(k)) for k in index)}]"


def float_array(name: str, value: Any, shape: tuple[int | None, ...], why: str = "") -> np.ndarray:
    """``value`` as a float64 array of ``shape`` (``None``: any length), all finite.

    Raises ``TypeError`` for what is not an array of real numbers (None, strings,
    booleans, complex numbers, ragged lists) and ``ValueError`` for a wrong shape or a
    NaN/inf, naming ``name`` and the bad value; ``why`` explains the expected shape.
    """
    if value is None:
        raise TypeError(f"{name} must be an array of numbers of shape {shape_text(shape)}, got None")
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged nested lists
        raise TypeError(f"{name} must be a rectangular array of numbers, got a ragged {type(value).__name__}") from exc
    dtype = raw.dtype
    if dtype.kind == "b":
        raise TypeError(f"{name} must hold numbers, got booleans")
    if dtype.kind == "c":
        raise TypeError(f"{name} must hold real numbers, got complex values (dtype {dtype})")
    if dtype.kind == "O":  # e.g. a list mixing Python and numpy numbers
        try:
            raw = raw.astype(float)
        except (TypeError, ValueError):
            raw = None
    elif dtype.kind not in "iuf":  # strings, dates, bytes
        raw = None
    if raw is None:
        raise TypeError(f"{name} must be an array of numbers, got {type(value).__name__} of dtype {dtype}")
    arr = np.asarray(raw, dtype=float)
    if arr.ndim != len(shape) or any(s is not None and s != n for s, n in zip(shape, arr.shape)):
        raise ValueError(f"{name} must have shape {shape_text(shape)}{why}, got {arr.shape}")
    finite = np.isfinite(arr)
    if not np.all(finite):
        bad = np.argwhere(~finite)[0]
        raise ValueError(f"{name} contains a non-finite value: {_where(name, bad)} = {float(arr[tuple(bad)])!r}")
    return arr


def index_array(name: str, value: Any) -> np.ndarray:
    """A 1D array of integers (e.g. contact indices) as int64; floats, booleans, None are a TypeError."""
    if value is None:
        raise TypeError(f"{name} must be a 1D array of integers, got None")
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be a 1D array of integers, got a ragged {type(value).__name__}") from exc
    if arr.ndim != 1:
        raise ValueError(f"{name} must be 1D, got shape {arr.shape}")
    if arr.size and (arr.dtype.kind not in "iu"):
        raise TypeError(f"{name} must hold integers (particle indices), got dtype {arr.dtype}")
    if arr.dtype.kind == "u" and arr.size and arr.max() > np.iinfo(np.int64).max:
        raise ValueError(f"{name} holds an index too large for int64: {int(arr.max())}")
    return arr.astype(np.int64)


def real_array(value: object, name: str, shape: tuple[int, ...] | None = None) -> np.ndarray:
    """``value`` as a float64 array (of ``shape`` if given); NaN is left to the caller.

    ``TypeError`` names ``name`` for what is not an array of real numbers (None, strings,
    booleans, complex values); ``ValueError`` for a wrong shape. (The theory's check:
    it takes the name second, and ``shape`` is exact.)
    """
    if value is None or isinstance(value, (str, bytes)):
        raise TypeError(f"{name} must be an array of real numbers, got {type(value).__name__}")
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as exc:  # ragged nested lists
        raise TypeError(f"{name} must be a rectangular array of real numbers, got a ragged {type(value).__name__}") from exc
    if raw.dtype.kind not in "iuf":
        raise TypeError(f"{name} must be an array of real numbers, got dtype {raw.dtype}")
    arr = raw.astype(float)
    if shape is not None and arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    return arr


def real_number(value: object, name: str) -> float:
    """``value`` as a finite float; ``TypeError`` for a non-number (bool, str, array), ``ValueError`` for NaN/inf.

    (The theory's check: it takes the name second; a numpy complex scalar is a ``ValueError``.)
    """
    out = to_float(name, value, must="be a real number", accept="real")
    require(not isinstance(value, complex) and np.isfinite(out), name, value, must="be a finite real number")
    return out
