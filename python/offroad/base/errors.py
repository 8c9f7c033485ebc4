"""offroad's error and warning classes."""
from __future__ import annotations

from .._core import OffroadError

__all__ = ["OffroadError", "OffroadWarning"]


class OffroadWarning(UserWarning):
    """Something in a user's data looks wrong but does not stop the work (e.g. a suspicious CRS)."""
