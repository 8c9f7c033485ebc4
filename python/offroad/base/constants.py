"""The paper's numbers that several layers share."""
from __future__ import annotations

from .. import _core

__all__ = ["DRY_SLOPE_LIMIT", "WET_SLOPE_LIMIT"]

#: tan(6.90 deg): the paper's slope limit |dz| / d in dry weather (a 12.10 % grade).
DRY_SLOPE_LIMIT: float = _core.DRY_SLOPE_LIMIT
#: tan(2.77 deg): the paper's slope limit |dz| / d in wet weather (a 4.84 % grade).
WET_SLOPE_LIMIT: float = _core.WET_SLOPE_LIMIT
