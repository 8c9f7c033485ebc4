"""Checks of the numbers handed to offroad's functions, shared by its modules (private).

One rule everywhere: a real number is an int, a float, a NumPy integer or float
scalar, or a 0-d array of one; bools (Python's or NumPy's, alone or inside a
list) and strings are refused, with an :class:`offroad.OffroadError` (a
``ValueError``) naming the parameter and the value.
"""
from __future__ import annotations

import math
import numbers
from typing import Optional

import numpy as np

from ._core import OffroadError
from ._limits import check_samples

__all__ = ["_is_bool", "_holds_bool", "_real", "_number", "_real_array"]


def _is_bool(v) -> bool:
    return isinstance(v, (bool, np.bool_)) or (isinstance(v, np.ndarray) and v.dtype.kind == "b")


def _real(v, what: str) -> float:
    """A real number: int, float, NumPy scalar or 0-d array of one; never bool or str. OffroadError naming ``what``."""
    if isinstance(v, np.ndarray) and v.ndim == 0 and v.dtype.kind in "iuf":
        v = v.item()
    if _is_bool(v) or not isinstance(v, numbers.Real):
        raise OffroadError(f"{what} must be a number, got {v!r}"[:300])
    try:
        return float(v)
    except OverflowError:  # an int beyond float's range
        raise OffroadError(f"{what} must be a finite number, got {v!r}"[:300]) from None


def _number(owner: str, name: str, v, *, positive=True, allow_inf=False, expect: Optional[str] = None) -> float:
    """A real number (see :func:`_real`), not NaN, finite unless ``allow_inf``, > 0 if ``positive``.

    The error names ``owner.name`` (or ``name`` alone for an empty owner), the value and ``expect``.
    """
    what = f"{owner}.{name}" if owner else name
    v = _real(v, what)
    if math.isnan(v) or (math.isinf(v) and not allow_inf) or (positive and not v > 0):
        expect = expect or f"{'> 0' if positive else 'finite'}{' (inf for no limit)' if allow_inf else ''}"
        raise OffroadError(f"{what} must be {expect}, got {v!r}")
    return v


def _holds_bool(v) -> bool:
    """Whether a list or tuple (nested too) holds a bool: NumPy would turn [True, 1.0] into [1.0, 1.0]."""
    if not isinstance(v, (list, tuple)):
        return False
    try:
        items = np.asarray(v, dtype=object).ravel()
    except (TypeError, ValueError):  # ragged: refused by the caller's own conversion
        return False
    return any(_is_bool(x) for x in items)


def _real_array(v, name: str, unit: str, *, what: Optional[str] = None, flatten: bool = False,
                finite: bool = True) -> np.ndarray:
    """A C-contiguous 1-D float64 array from a real number or a 1-D array_like of real numbers.

    Strings, bools (alone, as a bool array or inside a list) and objects are refused, and so
    is more than one dimension unless ``flatten`` (then the values are taken in C order). At most
    ``offroad.limits.max_samples`` values (counted before any copy; the error names ``what``,
    default ``name``); with ``finite`` every value must be finite. Errors are OffroadError naming
    ``name`` (with the index of a bad value) and ``unit``.
    """
    if isinstance(v, (str, bytes)) or _is_bool(v):
        raise OffroadError(f"{name} must be a number or a 1-D array of {unit}, got {v!r}"[:300])
    try:
        a = np.asarray(v)
    except (TypeError, ValueError):
        raise OffroadError(f"{name} must be a number or a 1-D array of {unit}, got {v!r}"[:300]) from None
    if a.dtype.kind not in "iuf" or _holds_bool(v):
        raise OffroadError(f"{name} must be a number or a 1-D array of {unit} (real numbers, not bools), "
                           f"got {v!r}"[:300])
    if flatten:
        a = a.ravel()
    if a.ndim > 1:
        raise OffroadError(f"{name} must be a number or a 1-D array of {unit}, got an array of shape {a.shape}")
    check_samples(a.size, what or name)
    a = np.ascontiguousarray(np.atleast_1d(a), dtype=float)
    if finite:
        bad = ~np.isfinite(a)
        if bad.any():
            k = int(np.argmax(bad))
            raise OffroadError(f"{name}[{k}] = {a[k]} is not finite: {name} must hold finite {unit}")
    return a
