"""Argument checks shared by every entry point: the wrong kind of value is a `TypeError`, the
right kind with a wrong value a `ValueError`, and both name the argument. numpy converts
almost anything to float64 (`"0.1"`, `True`, a masked array's hidden values), so every
conversion goes through here instead of `np.asarray(x, dtype=float)`."""

from __future__ import annotations

import numbers
from typing import Any

import numpy as np


def _kind(value: Any) -> str:
    return type(value).__name__


def number(name: str, value: Any) -> float:
    """A real number (int or float, Python or numpy); bools and strings are refused."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a number, got {_kind(value)}")
    try:
        return float(value)
    except OverflowError:
        raise ValueError(f"{name} is too large for a 64-bit float") from None


def finite(name: str, value: Any, low: float | None = None, high: float | None = None) -> float:
    """A finite real number, within [low, high] where given (NaN and ±inf are refused)."""
    x = number(name, value)
    if not np.isfinite(x):
        raise ValueError(f"{name} must be finite, got {x}")
    if (low is not None and x < low) or (high is not None and x > high):
        lo = "-inf" if low is None else f"{low:g}"
        hi = "inf" if high is None else f"{high:g}"
        raise ValueError(f"{name} must be in [{lo}, {hi}], got {x}")
    return x


def integer(name: str, value: Any, minimum: int | None = None) -> int:
    """An int (Python or numpy), at least `minimum`."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be an int, got {_kind(value)}")
    v = int(value)
    if minimum is not None and v < minimum:
        raise ValueError(f"{name} must be at least {minimum}, got {v}")
    return v


def flag(name: str, value: Any) -> bool:
    """True or False (numpy bools too); `"no"` or 0 are not flags."""
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(f"{name} must be True or False, got {_kind(value)}")
    return bool(value)


def string(name: str, value: Any) -> str:
    if not isinstance(value, str):
        raise TypeError(f"{name} must be a string, got {_kind(value)}")
    try:
        value.encode("utf-8")
    except UnicodeEncodeError as e:
        # A lone surrogate such as "\ud800" has no UTF-8 form, so it cannot reach Rust.
        raise ValueError(f"{name} is not valid text: {e.reason} at index {e.start}") from None
    return value


def array(what: str, value: Any) -> tuple[np.ndarray, bool]:
    """`value` as an array of real numbers (its own dtype), and whether it was a bool array.

    Masked arrays: without masked entries their data is used; with any, a `ValueError`
    (robustness has no value for a missing sample, and numpy would hand over whatever
    the masked slots hold). Strings, objects and complex numbers are a `TypeError`.
    """
    if isinstance(value, (str, bytes)):
        raise TypeError(f"{what}: expected real numbers, got {_kind(value)}")
    if np.ma.isMaskedArray(value):
        mask = np.ma.getmaskarray(value)
        if mask.any():
            first = tuple(int(i) for i in np.argwhere(mask)[0])
            at = first[0] if len(first) == 1 else first
            raise ValueError(
                f"{what} is a masked array with {int(mask.sum())} masked value(s), the first at {at}: "
                "robustness has no value for a missing sample; fill or drop them first "
                "(`x.filled(v)`, `x.compressed()`)"
            )
        value = np.ma.getdata(value)
    try:
        a = np.asarray(value)
    except (TypeError, ValueError) as e:  # ragged lists and the like
        raise ValueError(f"{what}: cannot be read as an array ({e})") from None
    if a.dtype.kind not in "biuf":
        raise TypeError(f"{what}: expected real numbers, got dtype {a.dtype}")
    return a, a.dtype.kind == "b"


def float_array(what: str, value: Any, *, allow_bool: bool = False) -> np.ndarray:
    """[`array`] converted to contiguous float64; bools refused unless `allow_bool`."""
    a, is_bool = array(what, value)
    if is_bool and not allow_bool:
        raise TypeError(f"{what}: expected numbers, got a bool array")
    return np.ascontiguousarray(a, dtype=np.float64)


def float_list(name: str, value: Any) -> list[float]:
    """A 1-d sequence of real numbers as a list of floats."""
    a = float_array(name, value)
    if a.ndim != 1:
        raise ValueError(f"{name} has shape {a.shape}; expected a 1-d sequence of numbers")
    return [float(v) for v in a]
