"""Coordinate reference systems of terrains: what a user passes, labels, units and cell sizes."""
from __future__ import annotations

import functools
import math
import numbers
from typing import Optional, Tuple

from ..base.errors import OffroadError

__all__ = ["LOCAL", "apply_affine", "crs_label", "geodesic_cell_size", "horizontal_factor", "to_crs", "transformer",
           "unit_factor", "vertical_factor"]

LOCAL = "local"  # crs="local": metres in an unknown projected CRS


@functools.lru_cache(maxsize=64)
def transformer(src, dst):
    """The pyproj Transformer from ``src`` to ``dst`` (pyproj CRS objects; x = east / longitude first), made once
    per pair: making one takes about 1.6 ms, far more than transforming a route's points. pyproj's Transformer is
    thread-safe (3.1 and later), so the cached one can serve every thread."""
    import pyproj

    return pyproj.Transformer.from_crs(src, dst, always_xy=True)


def to_crs(crs):
    """A pyproj CRS from what a user gives (EPSG code, string, rasterio or pyproj CRS)."""
    if crs is None:
        return None
    import pyproj

    if isinstance(crs, pyproj.CRS):
        return crs
    if isinstance(crs, str) and crs.lower() in ("lonlat", "latlon", "wgs84", "geographic"):
        return pyproj.CRS.from_epsg(4326)
    if hasattr(crs, "to_wkt"):  # rasterio.crs.CRS
        return pyproj.CRS.from_wkt(crs.to_wkt())
    try:
        return pyproj.CRS.from_user_input(crs)
    except pyproj.exceptions.CRSError as exc:
        raise OffroadError(f"crs {crs!r} is not a coordinate reference system pyproj knows ({exc})") from None


def crs_label(crs) -> Optional[str]:
    if crs is None:
        return None
    epsg = crs.to_epsg(min_confidence=70)
    return f"EPSG:{epsg} ({crs.name})" if epsg else crs.name


def unit_factor(value, what: str) -> float:
    """Metres per unit for 'm', 'ft', 'us-ft' or a number."""
    if isinstance(value, numbers.Real) and not isinstance(value, bool):
        f = float(value)
    else:
        names = {"m": 1.0, "metre": 1.0, "meter": 1.0, "ft": 0.3048, "foot": 0.3048, "feet": 0.3048,
                 "us-ft": 1200.0 / 3937.0, "us survey foot": 1200.0 / 3937.0, "ftus": 1200.0 / 3937.0}
        key = str(value).strip().lower()
        if key not in names:
            raise OffroadError(f"{what} must be 'm', 'ft', 'us-ft' or metres per unit as a number, got {value!r}")
        f = names[key]
    if not (math.isfinite(f) and f > 0):
        raise OffroadError(f"{what} must be > 0 metres per unit, got {value!r}")
    return f


def horizontal_factor(crs) -> float:
    """Metres per horizontal unit of a projected CRS."""
    axis = crs.axis_info[0]
    f = axis.unit_conversion_factor
    if not f or axis.unit_name in ("degree", "radian"):
        raise OffroadError(f"CRS {crs_label(crs)} has angular axes; expected a projected CRS")
    return float(f)


def vertical_factor(crs) -> Optional[float]:
    """Metres per vertical unit when the CRS has a vertical axis, else None."""
    if crs is None:
        return None
    for sub in crs.sub_crs_list if crs.is_compound else [crs]:
        for axis in sub.axis_info:
            if axis.direction in ("up", "down") and axis.unit_conversion_factor:
                return float(axis.unit_conversion_factor)
    return None


def geodesic_cell_size(crs, x_centre: float, y_centre: float, sx: float, sy: float) -> Tuple[float, float]:
    """Metric (dx, dy) of a geographic cell of (sx, sy) degrees centred at (lon, lat), on the CRS's ellipsoid.

    dx is the geodesic between the centres of two cells side by side on the
    centre's parallel, dy between two cells one above the other on its meridian.
    """
    import pyproj

    ellipsoid = crs.ellipsoid
    geod = pyproj.Geod(a=ellipsoid.semi_major_metre, rf=ellipsoid.inverse_flattening) if ellipsoid else pyproj.Geod(ellps="WGS84")
    _, _, dx = geod.inv(x_centre - sx / 2, y_centre, x_centre + sx / 2, y_centre)
    _, _, dy = geod.inv(x_centre, y_centre - sy / 2, x_centre, y_centre + sy / 2)
    return float(dx), float(dy)


def apply_affine(t, x, y):
    """Affine ``t`` applied to (x, y) (scalars or arrays), written out to avoid the deprecated ``t * xy``."""
    return t.a * x + t.b * y + t.c, t.d * x + t.e * y + t.f
