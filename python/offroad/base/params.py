"""Parameter sets: what Python adds to the C++ ``validate()`` of each parameter struct.

Every parameter set (vehicle, gains, actuator limits, simulation options, TPSM
limits, join and repair options) is checked once, by its C++ ``validate()``.
Python checks only what C++ cannot see, the kind of each value (a real number,
never a bool or a string), with :func:`typed_field`, and raises the C++ check's
message as an :class:`~offroad.OffroadError` with :func:`validated`. One message
style everywhere: ``Owner.field = value: expected rule``.
"""
from __future__ import annotations

import math
import numbers
from typing import Optional

import numpy as np

from .checks import is_bool
from .errors import OffroadError

__all__ = ["short_repr", "typed_field", "validated"]


def short_repr(v) -> str:
    """repr(v) for a message, cut short (an int of 10**5000 has no repr at all)."""
    try:
        r = repr(v)
    except ValueError:
        return f"a {type(v).__name__} without a printable value"
    return r if len(r) <= 120 else r[:60] + f"... ({len(r)} characters)"


def typed_field(owner: str, name: str, v, *, optional: bool = False, nan_is_none: bool = False, pair: bool = False):
    """The one type check Python adds to the C++ validate()s: what a field of a parameter set must be.

    A real number (int, float, NumPy scalar or 0-d array of one) as a float, never bool or str;
    ``optional``: None too; ``nan_is_none``: the C++ field spells None as NaN, so a NaN given here
    is refused (it would pass as None); ``pair``: a pair of real numbers. The values themselves are
    the C++ side's to check. OffroadError "owner.name = value: expected ...", the C++ messages' style.
    """
    if v is None and optional:
        return None
    if pair:
        items = None
        if not isinstance(v, (str, bytes)) and not is_bool(v):
            try:
                items = list(v)
            except TypeError:
                pass
        if items is None or len(items) != 2:
            raise OffroadError(f"{owner}.{name} = {short_repr(v)}: expected a pair of real numbers"[:300])
        return tuple(typed_field(owner, f"{name}[{k}]", x) for k, x in enumerate(items))
    x = v.item() if isinstance(v, np.ndarray) and v.ndim == 0 and v.dtype.kind in "iuf" else v
    if is_bool(x) or not isinstance(x, numbers.Real):
        raise OffroadError(f"{owner}.{name} = {short_repr(v)}: expected a real number{' or None' if optional else ''} "
                           f"(not bool or str)"[:300])
    try:
        x = float(x)
    except OverflowError:  # an int beyond float's range
        raise OffroadError(f"{owner}.{name} = {short_repr(v)}: expected a number within a float's range") from None
    if nan_is_none and math.isnan(x):
        raise OffroadError(f"{owner}.{name} = nan: expected a real number or None (None, not NaN, leaves it free)")
    return x


def validated(struct, owner: Optional[str] = None):
    """``struct`` after its C++ validate(), the one check of its values: OffroadError with its message
    (naming the Python class ``owner`` in place of the C++ struct's name when given)."""
    try:
        struct.validate()
    except ValueError as exc:
        msg = str(exc)
        if owner is not None:
            msg = msg.replace(f"{type(struct).__name__}.", f"{owner}.", 1)
        raise OffroadError(msg) from None
    return struct
