"""Terrain: an elevation grid in metres with its georeference and obstacle reasons.

One convention throughout offroad: the centre of cell ``(row, col)`` is at map
coordinates ``x = x0 + col * sx``, ``y = y0 - row * sy`` (row 0 north), where
``(x0, y0)`` is the centre of the north-west cell and ``(sx, sy)`` the cell
size in CRS units (``map_cell_size``). ``cell_size`` is the same spacing in
metres, which is what slopes are computed with: on a geographic grid (degrees)
it is the geodesic length of one cell at the grid's centre, on a grid in feet
it is the size in feet times the foot's length. A terrain made from arrays
without a transform has ``(x0, y0) = (0, 0)`` and metre map units.

Obstacles are ``uint8`` reason codes, 0 = free; :data:`OBSTACLE_REASONS` names
them. Where several reasons apply to a cell the lowest code is kept (nodata
before water before building, and so on).
"""
from __future__ import annotations

import math
import numbers
import os
import re
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, Mapping, Optional, Tuple

import numpy as np
from affine import Affine

from ._core import OffroadError

__all__ = [
    "OBSTACLE_CODES",
    "OBSTACLE_REASONS",
    "NLCD_OBSTACLES",
    "OffroadWarning",
    "Terrain",
    "load_terrain",
]


class OffroadWarning(UserWarning):
    """Something in a user's data looks wrong but does not stop the work (e.g. a suspicious CRS)."""


#: Obstacle reason code -> name. 0 means free. Lower codes win where several apply.
OBSTACLE_REASONS: Dict[int, str] = {
    1: "nodata",
    2: "water",
    3: "building",
    4: "vegetation",
    5: "wetland",
    6: "developed",
    7: "steep",
    8: "user",
}
#: Obstacle name -> code, the inverse of :data:`OBSTACLE_REASONS`.
OBSTACLE_CODES: Dict[str, int] = {v: k for k, v in OBSTACLE_REASONS.items()}

#: NLCD land-cover class -> obstacle reason, the default for ``landcover=``:
#: open water (11), developed land (21-24), forest (41-43) and wetlands (90, 95).
NLCD_OBSTACLES: Dict[int, str] = {
    11: "water",
    21: "developed", 22: "developed", 23: "developed", 24: "developed",
    41: "vegetation", 42: "vegetation", 43: "vegetation",
    90: "wetland", 95: "wetland",
}

_LOCAL = "local"  # crs="local": metres in an unknown projected CRS


def _to_crs(crs):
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


def _crs_label(crs) -> Optional[str]:
    if crs is None:
        return None
    epsg = crs.to_epsg(min_confidence=70)
    return f"EPSG:{epsg} ({crs.name})" if epsg else crs.name


def _unit_factor(value, what: str) -> float:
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


def _horizontal_factor(crs) -> float:
    """Metres per horizontal unit of a projected CRS."""
    axis = crs.axis_info[0]
    f = axis.unit_conversion_factor
    if not f or axis.unit_name in ("degree", "radian"):
        raise OffroadError(f"CRS {_crs_label(crs)} has angular axes; expected a projected CRS")
    return float(f)


def _vertical_factor(crs) -> Optional[float]:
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


def _apply(t, x, y):
    """Affine ``t`` applied to (x, y) (scalars or arrays), written out to avoid the deprecated ``t * xy``."""
    return t.a * x + t.b * y + t.c, t.d * x + t.e * y + t.f


def _combine(obstacles: np.ndarray, mask: np.ndarray, code: int) -> None:
    """Sets ``code`` where ``mask`` holds and no lower code is set (in place)."""
    replace = mask & ((obstacles == 0) | (obstacles > code))
    obstacles[replace] = code


def _block_codes(codes: np.ndarray, fh: int, fw: int) -> np.ndarray:
    """One obstacle code per block of ``fh`` x ``fw`` cells, for a coarser picture of ``codes``.

    A block is blocked when at least half its cells are, and takes its most
    common non-zero code (a tie goes to the lower code, the precedence of
    :func:`_combine`); else it is 0. ``codes`` is uint8 (or bool: the result is
    then bool) with a multiple of ``fh`` rows; the last column of blocks holds
    the columns left over (it may be narrower than ``fw``).
    """
    a = codes.view(np.uint8) if codes.dtype == np.bool_ else codes
    if a.dtype != np.uint8:
        raise TypeError(f"obstacle codes must be uint8 or bool, got {codes.dtype}")
    n, cols = a.shape
    b = a.reshape(n // fh, fh, cols)
    starts = np.arange(0, cols, fw)
    cells = fh * np.diff(np.append(starts, cols))  # cells of a block, per column of blocks

    def count(mask):
        return np.add.reduceat(mask.sum(axis=1, dtype=np.int64), starts, axis=1)

    blocked = count(b != 0)
    out = np.zeros(blocked.shape, np.uint8)
    major = 2 * blocked >= cells
    if major.any():
        present = np.flatnonzero(np.bincount(a.reshape(-1), minlength=256)[1:]) + 1
        if len(present) == 1:
            out[major] = present[0]
        else:
            best = np.zeros(blocked.shape, np.int64)
            for c in present:  # ascending: a later code wins only with strictly more cells
                k = count(b == c)
                more = k > best
                best[more] = k[more]
                out[more] = c
            out[~major] = 0
    return out.view(np.bool_) if codes.dtype == np.bool_ else out


@dataclass
class Terrain:
    """An elevation grid in metres, its metric cell size, georeference and obstacles.

    Parameters
    ----------
    elevation : (rows, cols) array_like
        Elevation in metres, row 0 = north. Non-finite cells become ``nodata``
        obstacles. Kept as a read-only float64 array: a writeable array you pass
        is copied, a read-only one is shared (derived terrains share theirs).
    cell_size : float or (dx, dy)
        Spacing of column centres (dx) and row centres (dy) in metres.
    obstacles : (rows, cols) array_like, optional
        uint8 reason codes (see :data:`OBSTACLE_REASONS`) or a boolean mask
        (True = blocked, reason ``"user"``).
    crs : optional
        Anything pyproj accepts (``"EPSG:26915"``, a WKT string, a CRS object).
    transform : affine.Affine, optional
        GDAL-style transform from (col, row) of cell corners to map x, y. Without
        it the centre of the north-west cell is at (0, 0) and map units are metres.
    """

    elevation: np.ndarray
    cell_size: Tuple[float, float]
    obstacles: Optional[np.ndarray] = None
    crs: object = None
    transform: object = None
    source: Optional[str] = None
    warnings: Tuple[str, ...] = ()
    info: Dict[str, object] = field(default_factory=dict)
    obstacle_reasons: Dict[int, str] = field(default_factory=lambda: dict(OBSTACLE_REASONS))

    def __post_init__(self) -> None:

        from .planning import _cell_size, _elevation

        given = self.elevation
        z = _elevation(given)
        if z is given and z.flags.writeable:  # the caller's own array: never share it
            z = z.copy()
        z.setflags(write=False)  # read-only, so derived terrains can share it without a copy
        self.elevation = z
        self.cell_size = _cell_size(self.cell_size)
        self.crs = _to_crs(self.crs)
        rows, cols = z.shape
        if self.obstacles is None:
            obst = np.zeros(z.shape, dtype=np.uint8)
        else:
            a = np.asarray(self.obstacles)
            if a.shape != z.shape:
                raise OffroadError(f"obstacles must have the shape of elevation {z.shape}, got {a.shape}")
            if a.dtype == np.bool_:
                obst = np.where(a, np.uint8(OBSTACLE_CODES["user"]), np.uint8(0))
            elif a.dtype.kind in "iu":
                if a.size and (a.min() < 0 or a.max() > 255):
                    raise OffroadError(f"obstacle codes must be 0..255, got {a.min()}..{a.max()}")
                obst = a.astype(np.uint8, copy=True)
            else:
                raise OffroadError(f"obstacles must be uint8 reason codes or booleans, got dtype {a.dtype}")
        _combine(obst, ~np.isfinite(z), OBSTACLE_CODES["nodata"])
        self.obstacles = obst
        for code in np.unique(obst):
            if code and int(code) not in self.obstacle_reasons:
                self.obstacle_reasons[int(code)] = f"code {int(code)}"
        if self.transform is None:
            dx, dy = self.cell_size
            self.transform = Affine(dx, 0.0, -dx / 2, 0.0, -dy, dy / 2)
        elif not isinstance(self.transform, Affine):
            self.transform = Affine(*tuple(self.transform)[:6])
        t = self.transform
        if not all(math.isfinite(v) for v in tuple(t)[:6]):
            raise OffroadError(f"transform must hold finite numbers, got {tuple(t)[:6]}")
        if t.b != 0 or t.d != 0 or t.a <= 0 or t.e >= 0:
            raise OffroadError(f"transform must be north-up without rotation (a > 0, e < 0, b = d = 0), got {tuple(t)[:6]}")
        self.warnings = tuple(self.warnings)

    # --- geometry -----------------------------------------------------------------
    @property
    def shape(self) -> Tuple[int, int]:
        """(rows, cols)."""
        return self.elevation.shape  # type: ignore[return-value]

    @property
    def map_cell_size(self) -> Tuple[float, float]:
        """(sx, sy): the cell size in CRS units (degrees, feet or metres)."""
        return float(self.transform.a), float(-self.transform.e)

    @property
    def origin(self) -> Tuple[float, float]:
        """(x0, y0): map coordinates of the centre of the north-west cell."""
        x, y = _apply(self.transform, 0.5, 0.5)
        return float(x), float(y)

    @property
    def bounds(self) -> Tuple[float, float, float, float]:
        """(west, south, east, north) outer edges in map coordinates."""
        rows, cols = self.shape
        w, n = _apply(self.transform, 0, 0)
        e, s = _apply(self.transform, cols, rows)
        return float(w), float(s), float(e), float(n)

    @property
    def free(self) -> np.ndarray:
        """Boolean mask of the free cells."""
        return self.obstacles == 0

    def xy_of(self, row, col) -> Tuple[np.ndarray, np.ndarray]:
        """Map x, y of cell centres (arrays or scalars)."""
        x0, y0 = self.origin
        sx, sy = self.map_cell_size
        return x0 + np.asarray(col, dtype=float) * sx, y0 - np.asarray(row, dtype=float) * sy

    def metric_xy_of(self, row, col) -> Tuple[np.ndarray, np.ndarray]:
        """x, y in metres in the planner's local frame: (0, 0) at the south-west cell centre, x east, y north."""
        dx, dy = self.cell_size
        rows = self.shape[0]
        return np.asarray(col, dtype=float) * dx, (rows - 1 - np.asarray(row, dtype=float)) * dy

    def _transformer(self, crs, to_terrain: bool):
        import pyproj

        src = _to_crs(crs)
        if self.crs is None:
            raise OffroadError(
                f"the terrain{' ' + self.source if self.source else ''} has no CRS, so coordinates in {_crs_label(src)} "
                "cannot be placed on it; give map coordinates or (row, col)"
            )
        a, b = (src, self.crs) if to_terrain else (self.crs, src)
        return pyproj.Transformer.from_crs(a, b, always_xy=True)

    def lonlat_of(self, row, col) -> Tuple[np.ndarray, np.ndarray]:
        """Longitude and latitude (WGS84) of cell centres."""
        x, y = self.xy_of(row, col)
        lon, lat = self._transformer("EPSG:4326", to_terrain=False).transform(x, y)
        return np.asarray(lon), np.asarray(lat)

    def cell_of(self, x, y, crs=None) -> Tuple[int, int]:
        """(row, col) of the cell containing map point (x, y).

        Parameters
        ----------
        x, y : float
            Map coordinates in the terrain's CRS, or in ``crs`` when given
            (``crs="lonlat"`` or ``"EPSG:4326"``: x = longitude, y = latitude).

        Raises
        ------
        OffroadError
            When the point is off the grid, naming the point and the bounds.
        """
        try:
            if isinstance(x, (bool, np.bool_, str, bytes)) or isinstance(y, (bool, np.bool_, str, bytes)):
                raise TypeError
            px, py = float(x), float(y)
        except (TypeError, ValueError):
            raise OffroadError(f"point ({x!r}, {y!r}) must be two numbers (map x, y or lon, lat)") from None
        if not (math.isfinite(px) and math.isfinite(py)):
            raise OffroadError(f"point ({x!r}, {y!r}) is not finite")
        row_f, col_f, px, py = self._grid_position(px, py, crs)
        rows, cols = self.shape
        if not (0 <= row_f < rows and 0 <= col_f < cols):
            w, s, e, n = self.bounds
            where = f"({x}, {y})" + (f" in {crs}" if crs is not None else "")
            hint = ""
            if self._on_map(y, x, crs):
                order = "lon,lat (longitude first)" if crs is not None and _to_crs(crs).is_geographic else "x,y"
                hint = f"; ({y}, {x}), the other way round, would be on it: give the point as {order}"
            raise OffroadError(
                f"point {where} is off the terrain: map ({px:.6g}, {py:.6g}) is outside "
                f"x {w:.6g}..{e:.6g}, y {s:.6g}..{n:.6g}{hint}"
            )
        return int(math.floor(row_f)), int(math.floor(col_f))

    def _grid_position(self, x: float, y: float, crs=None):
        """(row, col) as fractions of cells, and the map (x, y), of a point in the terrain's CRS or in ``crs``."""
        if crs is not None:
            x, y = (float(v) for v in self._transformer(crs, to_terrain=True).transform(x, y))
        col_f, row_f = _apply(~self.transform, x, y)
        return row_f, col_f, x, y

    def _on_map(self, x, y, crs=None) -> bool:
        """Whether map point (x, y) (in ``crs`` when given) falls on the grid; False when it cannot be converted."""
        try:
            row_f, col_f, _, _ = self._grid_position(float(x), float(y), crs)
        except Exception:  # noqa: BLE001 - only a hint
            return False
        rows, cols = self.shape
        return bool(0 <= row_f < rows and 0 <= col_f < cols)

    def to_cell(self, point, coords: str = "cell") -> Tuple[int, int]:
        """A start or goal as (row, col): ``coords`` 'cell' (row, col), 'map' (x, y) or 'lonlat' (lon, lat)."""
        if coords == "cell":
            from .planning import _cell

            try:
                return _cell(point, "point", self.shape)
            except ValueError as exc:
                rows, cols = self.shape
                try:
                    r, c = (int(v) for v in point)
                except (TypeError, ValueError):
                    raise exc from None
                if "off the grid" in str(exc) and 0 <= c < rows and 0 <= r < cols:
                    raise OffroadError(f"{exc}; ({c}, {r}), the other way round, would be on it: give the cell as "
                                       "row,col") from None
                raise
        try:
            a, b = point
        except (TypeError, ValueError):
            raise OffroadError(f"point must be a pair, got {point!r}") from None
        if coords == "map":
            return self.cell_of(a, b)
        if coords == "lonlat":
            return self.cell_of(a, b, crs="EPSG:4326")
        raise OffroadError(f"coords must be 'cell', 'map' or 'lonlat', got {coords!r}")

    # --- derived terrains -------------------------------------------------------------
    def _derive(self, elevation, obstacles, transform, cell_size, note: str) -> "Terrain":
        # Terrain() copies an elevation array it is given as is, so the new terrain never shares this one's.
        info = dict(self.info)
        info.setdefault("history", [])
        info["history"] = list(info["history"]) + [note]
        return Terrain(elevation, cell_size, obstacles=obstacles, crs=self.crs, transform=transform,
                       source=self.source, warnings=self.warnings, info=info,
                       obstacle_reasons=dict(self.obstacle_reasons))

    def crop(self, rows: Optional[Tuple[int, int]] = None, cols: Optional[Tuple[int, int]] = None, *,
             bounds: Optional[Tuple[float, float, float, float]] = None, crs=None) -> "Terrain":
        """A window of the terrain: ``rows=(r0, r1)``, ``cols=(c0, c1)`` (half-open) or map ``bounds``.

        ``bounds`` is (west, south, east, north) in the terrain's CRS or in ``crs``;
        the cells whose centres fall inside are kept.
        """
        nr, nc = self.shape
        if bounds is not None:
            if rows is not None or cols is not None:
                raise OffroadError("give either rows/cols or bounds to crop, not both")
            w, s, e, n = (float(v) for v in bounds)
            if crs is not None:
                tr = self._transformer(crs, to_terrain=True)
                xs, ys = tr.transform([w, e, w, e], [s, s, n, n])
                w, e, s, n = min(xs), max(xs), min(ys), max(ys)
            x, _ = self.xy_of(0, np.arange(nc))
            _, y = self.xy_of(np.arange(nr), 0)
            cs, rs = np.flatnonzero((x >= w) & (x <= e)), np.flatnonzero((y >= s) & (y <= n))
            if cs.size == 0 or rs.size == 0:
                raise OffroadError(f"crop bounds {tuple(bounds)} hold no cell centre of the terrain (bounds {self.bounds})")
            rows, cols = (int(rs[0]), int(rs[-1]) + 1), (int(cs[0]), int(cs[-1]) + 1)
        r0, r1 = rows if rows is not None else (0, nr)
        c0, c1 = cols if cols is not None else (0, nc)
        if not (0 <= r0 < r1 <= nr and 0 <= c0 < c1 <= nc):
            raise OffroadError(f"crop window rows {r0}..{r1}, cols {c0}..{c1} is empty or off the grid {nr} x {nc}")
        t0 = self.transform
        t = Affine(t0.a, 0.0, t0.c + c0 * t0.a, 0.0, t0.e, t0.f + r0 * t0.e)
        return self._derive(self.elevation[r0:r1, c0:c1], self.obstacles[r0:r1, c0:c1].copy(), t,
                            self.cell_size, f"crop rows {r0}:{r1} cols {c0}:{c1}")

    def resample(self, shape: Optional[Tuple[int, int]] = None, resolution=None) -> "Terrain":
        """The terrain on another grid over the same north-west corner.

        Give ``shape=(rows, cols)`` (the grid spans the same extent) or
        ``resolution`` in metres (a number or (dx, dy); the grid holds the whole
        cells that fit). Along an axis made coarser, elevations are area-weighted
        means of the cells covered; along an axis made finer, linear
        interpolation between cell centres. A new cell is an obstacle when any
        cell it draws on is one (the lowest code wins), so nothing blocked is lost.
        """
        nr, nc = self.shape
        dx, dy = self.cell_size
        if (shape is None) == (resolution is None):
            raise OffroadError("give exactly one of shape=(rows, cols) or resolution= (metres) to resample")
        if shape is not None:
            try:
                mr, mc = shape
                if any(isinstance(v, (bool, np.bool_)) or not float(v).is_integer() for v in (mr, mc)):
                    raise ValueError
                mr, mc = int(mr), int(mc)
            except (TypeError, ValueError, OverflowError):
                raise OffroadError(f"shape must be (rows, cols), two integers, got {shape!r}") from None
            if mr < 1 or mc < 1:
                raise OffroadError(f"shape must be positive, got {shape!r}")
            fy, fx = nr / mr, nc / mc  # new cell in old cells
        else:
            from .planning import _cell_size

            rx, ry = _cell_size(resolution)
            fx, fy = rx / dx, ry / dy
            mc, mr = int(math.floor(nc / fx + 1e-9)), int(math.floor(nr / fy + 1e-9))
            if mr < 1 or mc < 1:
                raise OffroadError(f"resolution {resolution!r} m is coarser than the whole terrain ({nc * dx:g} x {nr * dy:g} m)")
        from ._limits import check_cells

        check_cells(mr, mc, f"resample of {self.source or 'the terrain'} to {'shape' if shape is not None else 'resolution'} "
                            f"{shape if shape is not None else resolution!r}")
        wy, wx = _axis_weights(nr, mr, fy), _axis_weights(nc, mc, fx)
        valid = np.isfinite(self.elevation)
        z = np.where(valid, self.elevation, 0.0)
        num = wy @ (wx @ z.T).T
        obst = np.zeros((mr, mc), dtype=np.uint8)
        for code in np.unique(self.obstacles):
            if code == 0:
                continue
            hit = (wy @ (wx @ (self.obstacles == code).astype(float).T).T) > 0
            _combine(obst, hit, int(code))
        den = wy @ (wx @ np.ones_like(z).T).T
        bad = (wy @ (wx @ (~valid).astype(float).T).T) > 0
        elev = np.where(bad, np.nan, num / den)
        t0 = self.transform
        t = Affine(t0.a * fx, 0.0, t0.c, 0.0, t0.e * fy, t0.f)
        return self._derive(elev, obst, t, (dx * fx, dy * fy), f"resample to {mr} x {mc}")

    def with_steep(self, slope_limit: float) -> "Terrain":
        """A copy with the locally steep cells marked ``"steep"``.

        The gradient is Horn's 3 x 3 estimate (the one GDAL's slope uses,
        linear extrapolation at the border); a free cell whose gradient magnitude exceeds
        ``slope_limit`` (a tangent) is marked. Cells next to nodata are not judged.
        """
        from .planning import _slope_limit

        limit = _slope_limit(slope_limit)
        g = horn_gradient(self.elevation, self.cell_size)
        steep = np.isfinite(g) & (g > limit)
        obst = self.obstacles.copy()
        _combine(obst, steep, OBSTACLE_CODES["steep"])
        return self._derive(self.elevation, obst, self.transform, self.cell_size, f"steep > {limit:.6g}")

    def with_obstacles(self, mask, reason: str = "user") -> "Terrain":
        """A copy with the cells of a boolean ``mask`` blocked for ``reason``."""
        m = np.asarray(mask)
        if m.shape != self.shape:
            raise OffroadError(f"mask must have the terrain's shape {self.shape}, got {m.shape}")
        if reason not in OBSTACLE_CODES:
            raise OffroadError(f"reason must be one of {sorted(OBSTACLE_CODES)}, got {reason!r}")
        obst = self.obstacles.copy()
        _combine(obst, m.astype(bool), OBSTACLE_CODES[reason])
        return self._derive(self.elevation, obst, self.transform, self.cell_size, f"{reason} mask")

    # --- reporting ----------------------------------------------------------------------
    def obstacle_counts(self, *, by_code: bool = False) -> Dict:
        """Number of cells per obstacle reason, in code order (reasons with no cell are left out).

        ``by_code=True`` keys them by code instead of name. Counted with a
        bincount over strips of rows: no sort and no full-size temporary.
        """
        o = self.obstacles
        rows, cols = o.shape
        per = max(1, (1 << 20) // max(1, cols))
        counts = np.zeros(256, dtype=np.int64)
        for r0 in range(0, rows, per):
            counts += np.bincount(o[r0:r0 + per].reshape(-1), minlength=256)
        codes = np.flatnonzero(counts[1:]) + 1
        if by_code:
            return {int(c): int(counts[c]) for c in codes}
        return {self.obstacle_reasons.get(int(c), f"code {int(c)}"): int(counts[c]) for c in codes}

    def summary(self) -> dict:
        """A JSON-ready description: grid, CRS, cell size, elevation range, obstacles, warnings."""
        z = self.elevation[np.isfinite(self.elevation)]
        rows, cols = self.shape
        out = {
            "source": self.source,
            "shape": [rows, cols],
            "crs": _crs_label(self.crs),
            "cell_size_m": [round(v, 6) for v in self.cell_size],
            "map_cell_size": [float(v) for v in self.map_cell_size],
            "origin": list(self.origin),
            "bounds": list(self.bounds),
            "extent_m": [cols * self.cell_size[0], rows * self.cell_size[1]],
            "elevation_m": {"min": float(z.min()), "max": float(z.max()), "mean": float(z.mean())} if z.size else None,
            "obstacles": self.obstacle_counts(),
            "free_fraction": float(np.count_nonzero(self.obstacles == 0) / self.obstacles.size),
            "warnings": list(self.warnings),
        }
        if self.crs is not None:
            try:
                lon, lat = self.lonlat_of((rows - 1) / 2, (cols - 1) / 2)
                out["centre_lonlat"] = [float(lon), float(lat)]
            except Exception:  # noqa: BLE001 - an odd CRS must not stop a summary
                pass
        out.update({k: v for k, v in self.info.items() if k not in out})
        return out

    def __repr__(self) -> str:
        rows, cols = self.shape
        dx, dy = self.cell_size
        blocked = int(np.count_nonzero(self.obstacles))
        return (f"Terrain({rows} x {cols} cells of {dx:.4g} x {dy:.4g} m, crs={_crs_label(self.crs)!r}, "
                f"{blocked} blocked{', source=' + repr(self.source) if self.source else ''})")


def _axis_weights(n_old: int, n_new: int, f: float):
    """Sparse (n_new, n_old) weights along one axis; new cell j spans old cells [j f, (j + 1) f)."""
    from scipy import sparse

    j = np.arange(n_new)
    if f >= 1.0:  # coarser: overlap lengths (box filter)
        lo, hi = j * f, np.minimum((j + 1) * f, n_old)
        first, last = np.floor(lo).astype(int), np.minimum(np.ceil(hi).astype(int), n_old) - 1
        width = int((last - first).max()) + 1
        k = first[:, None] + np.arange(width)[None, :]
        w = np.clip(np.minimum(hi[:, None], k + 1) - np.maximum(lo[:, None], k), 0.0, None)
        keep = (k <= last[:, None]) & (w > 0)
        rows, cols, vals = np.broadcast_to(j[:, None], k.shape)[keep], k[keep], w[keep]
    else:  # finer: linear interpolation between old centres, clamped at the edges
        centre = (j + 0.5) * f - 0.5
        c = np.clip(centre, 0, n_old - 1)
        k0 = np.minimum(np.floor(c).astype(int), n_old - 1)
        k1 = np.minimum(k0 + 1, n_old - 1)
        t = c - k0
        rows = np.concatenate([j, j])
        cols = np.concatenate([k0, k1])
        vals = np.concatenate([1 - t, t])
        keep = vals > 0
        rows, cols, vals = rows[keep], cols[keep], vals[keep]
    return sparse.csr_matrix((vals, (rows, cols)), shape=(n_new, n_old))


def horn_gradient(elevation: np.ndarray, cell_size: Tuple[float, float]) -> np.ndarray:
    """|grad z| by Horn's 3 x 3 formula; NaN where a neighbour is missing.

    At the border the grid is extended by linear extrapolation (odd reflection),
    so a plane's gradient is exact on every cell.
    """
    dx, dy = cell_size
    p = np.pad(np.asarray(elevation, dtype=float), 1, mode="reflect", reflect_type="odd")
    a, b, c = p[:-2, :-2], p[:-2, 1:-1], p[:-2, 2:]
    d, f = p[1:-1, :-2], p[1:-1, 2:]
    g, h, i = p[2:, :-2], p[2:, 1:-1], p[2:, 2:]
    gx = ((c + 2 * f + i) - (a + 2 * d + g)) / (8 * dx)
    gy = ((g + 2 * h + i) - (a + 2 * b + c)) / (8 * dy)
    return np.hypot(gx, gy)


# --- loading ------------------------------------------------------------------------------
_LIDAR_SUFFIXES = (".las", ".laz")


def load_terrain(
    path,
    *,
    resolution=None,
    crs=None,
    z_unit=None,
    band: int = 1,
    obstacles=None,
    landcover=None,
    landcover_classes: Optional[Mapping[int, str]] = None,
    steep_slope: Optional[float] = None,
    vegetation_height: float = 1.0,
    fill_holes: bool = True,
    bounds: Optional[Tuple[float, float, float, float]] = None,
) -> Terrain:
    """Reads a DEM raster (GeoTIFF, ESRI ASCII grid, anything GDAL opens) or a LiDAR ``.las``/``.laz`` tile.

    Parameters
    ----------
    path : str or Path
        The file. ``.las``/``.laz`` are gridded from their points (see
        :func:`offroad.lidar.grid_lidar`); everything else is opened with rasterio.
    resolution : float or (dx, dy), optional
        Cell size in metres: for LiDAR the grid spacing (default: about two
        ground points per cell); for rasters a resampling (default: as stored).
    crs : optional
        The CRS when the file has none (an ASCII grid without ``.prj``), e.g.
        ``"EPSG:4326"``; ``"local"`` for metre coordinates in an unknown
        projected CRS (no lon/lat conversions then). A file that has a CRS keeps it.
    z_unit : 'm', 'ft', 'us-ft' or float, optional
        Unit of the elevations; default: the CRS's vertical unit when it has one,
        else metres for rasters and the horizontal unit for LiDAR.
    band : int
        Raster band holding elevation.
    obstacles : (rows, cols) bool array, optional
        A user mask of blocked cells on the loaded grid (reason ``"user"``).
    landcover : path, optional
        A land-cover raster (NLCD classes by default) reprojected onto the grid
        by nearest neighbour; its classes in ``landcover_classes`` (default
        :data:`NLCD_OBSTACLES`) become obstacles.
    steep_slope : float, optional
        Mark cells whose 3 x 3 gradient exceeds this tangent as ``"steep"``
        (default: none; the planner's slope limit applies to every move anyway).
    vegetation_height : float
        LiDAR: vegetation points (classes 3-5) standing more than this many
        metres above the ground block their cell. 1 m by default: higher growth
        is brush or trees a car cannot push through.
    fill_holes : bool
        LiDAR: fill cells with no ground point by linear interpolation (Delaunay)
        inside the convex hull of the measured cells; outside it they are nodata
        (see :mod:`offroad.lidar`).
    bounds : (west, south, east, north), optional
        LiDAR: grid only this map window (in the file's CRS units).

    Returns
    -------
    Terrain

    Raises
    ------
    OffroadError
        A missing or unreadable file, no CRS, a rotated raster, an empty area,
        naming the file and the problem.
    """
    p = Path(path)
    if not p.exists():
        raise OffroadError(f"{_show(p)}: no such file")
    if p.is_dir():
        raise OffroadError(f"{_show(p)}: is a directory, expected a DEM or LiDAR file")
    if p.stat().st_size == 0:
        raise OffroadError(f"{_show(p)}: the file is empty")
    if p.suffix.lower() in _LIDAR_SUFFIXES:
        from .lidar import grid_lidar

        t = grid_lidar(p, resolution=resolution, crs=crs, z_unit=z_unit, vegetation_height=vegetation_height,
                       fill_holes=fill_holes, bounds=bounds)
    else:
        if bounds is not None:
            raise OffroadError("bounds= applies to LiDAR; crop a raster terrain with Terrain.crop(bounds=...)")
        t = _read_raster(p, crs=crs, z_unit=z_unit, band=band)
        if resolution is not None:
            t = t.resample(resolution=resolution)
    if landcover is not None:
        t = _apply_landcover(t, Path(landcover), landcover_classes)
    if obstacles is not None:
        t = t.with_obstacles(obstacles, "user")
    if steep_slope is not None:
        t = t.with_steep(steep_slope)
    for w in t.warnings:
        warnings.warn(w, OffroadWarning, stacklevel=2)
    return t


def _show(path) -> str:
    """A path (or any text) as printable text: bytes that are not UTF-8 (a name such as
    ``os.fsdecode(b"dem\\xff.tif")``) and control characters as \\xNN. The one helper of every reader's messages."""
    text = os.fspath(path) if isinstance(path, (os.PathLike, bytes)) else str(path)
    if isinstance(text, bytes):
        text = os.fsdecode(text)
    text = text.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")
    return re.sub(r"[\x00-\x1f\x7f]", lambda m: f"\\x{ord(m.group()):02x}", text)


def _open_raster(p: Path):
    import rasterio
    from rasterio.errors import RasterioError

    try:
        os.fsencode(str(p)).decode("utf-8")
    except UnicodeDecodeError:
        raise OffroadError(f"{_show(p)}: GDAL cannot open a path that is not valid UTF-8 ({os.fsencode(str(p))!r}); "
                           "rename the file or give a link to it with a UTF-8 name") from None
    try:
        return rasterio.open(p)
    except (RasterioError, ValueError, OSError) as exc:
        raise OffroadError(f"{_show(p)}: not a raster GDAL can read ({' '.join(str(exc).split())})") from None


#: Elevations outside this range (metres) are no elevation on Earth (the Dead Sea shore is at -430 m, the
#: deepest ocean at -10,935 m, Everest at 8,849 m): an undeclared nodata value such as -32768 or -3.4e38.
#: Raster cells outside it are taken as nodata, with a warning.
EARTH_ELEVATION_RANGE_M = (-11_000.0, 9_000.0)

#: Rows read from a raster at a time (bounds the temporaries of a masked read).
_READ_ROWS = 1024
#: GDAL's block cache while a raster is read, in MB.
_READ_CACHE_MB = 64


_ASC_BAD = re.compile(rb"[^0-9eE+\-.\s]")  # a character no number has (one C scan; "1-2" or "--" pass)
_ASC_HEADER = re.compile(rb"[ \t]*[A-Za-z_]+[ \t]+\S+[ \t]*\r?\n")


def _check_ascii_grid(p: Path) -> None:
    """GDAL's ASCII-grid reader takes a word among the numbers for 0: refuse such a file, naming the line.

    The check is one scan for characters no number holds (letters, commas, ...), so it is cheap on large
    grids; a token made of number characters in a wrong order ("1-2") is not caught.
    """
    import mmap

    with open(p, "rb") as f:
        if os.fstat(f.fileno()).st_size == 0:
            return
        with mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as m:
            pos = 0
            while True:  # the header: "keyword value" lines
                h = _ASC_HEADER.match(m, pos)
                if not h:
                    break
                pos = h.end()
            bad = _ASC_BAD.search(m, pos)
            if bad:
                line = m[:bad.start()].count(b"\n") + 1
                start = m.rfind(b"\n", 0, bad.start()) + 1
                end = m.find(b"\n", bad.start())
                text = m[start:end if end >= 0 else len(m)].decode("latin-1").strip()
                word = re.match(rb"\S*", m[bad.start():bad.start() + 40]).group().decode("latin-1")
                raise OffroadError(f"{_show(p)}, line {line}: {word!r} is not a number (line {text[:60]!r}); an ASCII grid "
                                   "holds numbers only after its header (GDAL would read the word as 0)")


def _read_raster(p: Path, *, crs, z_unit, band: int) -> Terrain:
    import rasterio
    from rasterio.errors import RasterioError

    from ._limits import check_cells

    with _open_raster(p) as ds:
        if isinstance(band, bool) or not isinstance(band, numbers.Integral) or not (1 <= band <= ds.count):
            raise OffroadError(f"{_show(p)}: band {band!r} requested, the raster has {ds.count} (1..{ds.count})")
        t = ds.transform
        if not all(math.isfinite(v) for v in tuple(t)[:6]):
            raise OffroadError(f"{_show(p)}: the georeference is not finite: cell size ({t.a}, {-t.e}), origin ({t.c}, {t.f}); "
                               "expected finite numbers (a corrupt header?)")
        if t.b != 0 or t.d != 0 or t.a <= 0 or t.e >= 0:
            raise OffroadError(f"{_show(p)}: the raster is rotated or not north-up (transform {tuple(t)[:6]}); warp it first")
        rows, cols = ds.height, ds.width
        check_cells(rows, cols, f"{_show(p)}: the raster")
        dtype = np.dtype(ds.dtypes[band - 1])
        if dtype.kind not in "biuf":
            raise OffroadError(f"{_show(p)}: band {band} holds {dtype} values; expected real numbers (elevations)")
        file_crs = _to_crs(ds.crs) if ds.crs is not None else None
        driver = ds.driver
        if driver == "AAIGrid":
            _check_ascii_grid(p)
        from rasterio.windows import Window

        z = np.empty((rows, cols), dtype=np.float64)
        try:
            with rasterio.Env(GDAL_CACHEMAX=_READ_CACHE_MB):  # GDAL's block cache would keep ~5% of RAM
                for r0 in range(0, rows, _READ_ROWS):
                    r1 = min(rows, r0 + _READ_ROWS)
                    strip = ds.read(band, window=Window(0, r0, cols, r1 - r0), masked=True)
                    z[r0:r1] = strip.filled(np.nan) if np.ma.is_masked(strip) else np.ma.getdata(strip)
        except (RasterioError, ValueError, OSError) as exc:
            raise OffroadError(f"{_show(p)}: the raster could not be read whole; is it truncated? "
                               f"({' '.join(str(exc).split())})") from None
    notes = []
    if file_crs is None:
        if crs is None:
            hint = ""
            w, n = _apply(t, 0, 0)
            e, s = _apply(t, cols, rows)
            if -180 <= w <= 180 and -180 <= e <= 180 and -90 <= s <= 90 and -90 <= n <= 90 and t.a < 0.1:
                hint = " Its coordinates look like degrees: pass crs='EPSG:4326' if they are WGS84 lon/lat."
            raise OffroadError(
                f"{_show(p)}: the raster has no CRS (no .prj or georeference), so its cell size in metres is unknown; "
                f"pass crs= (--crs on the command line; e.g. 'EPSG:26915', or 'local' for metre coordinates with no known CRS).{hint}"
            )
        if isinstance(crs, str) and crs.lower() == _LOCAL:
            the_crs = None
            notes.append("crs='local': coordinates taken as metres in an unknown projected CRS")
        else:
            the_crs = _to_crs(crs)
            notes.append(f"CRS {_crs_label(the_crs)} given by the caller")
    else:
        the_crs = file_crs
        if crs is not None and not (isinstance(crs, str) and crs.lower() == _LOCAL) and _to_crs(crs) != file_crs:
            raise OffroadError(f"{_show(p)}: the file's CRS is {_crs_label(file_crs)}; crs={crs!r} disagrees (reproject the file instead)")
    zf = _unit_factor(z_unit, "z_unit") if z_unit is not None else (_vertical_factor(the_crs) or 1.0)
    if zf != 1.0:
        z *= zf
    warn = []
    lo, hi = EARTH_ELEVATION_RANGE_M
    with np.errstate(invalid="ignore"):
        odd = ~((z >= lo) & (z <= hi)) & ~np.isnan(z)
    n_odd = int(np.count_nonzero(odd))
    if n_odd:
        vals = np.unique(z[odd])
        shown = ", ".join(f"{v:.6g}" for v in vals[:3]) + (", ..." if vals.size > 3 else "")
        warn.append(f"{_show(p)}: {n_odd} cell(s) hold {shown} m, outside any elevation on Earth ({lo:g}..{hi:g} m): taken as "
                    "nodata (an undeclared nodata value?); declare the raster's nodata value, or check z_unit")
        z[odd] = np.nan
    del odd
    sx, sy = t.a, -t.e
    if the_crs is None:
        cell = (sx, sy)
    elif the_crs.is_geographic:
        w, n = _apply(t, 0, 0)
        e, so = _apply(t, cols, rows)
        if not (-360 <= w <= 360 and -360 <= e <= 360 and -90 <= so <= 90 and -90 <= n <= 90):
            raise OffroadError(f"{_show(p)}: the CRS {_crs_label(the_crs)} is geographic but the raster spans x {w:.6g}..{e:.6g}, "
                               f"y {so:.6g}..{n:.6g}, which are not longitudes and latitudes; the CRS tag is wrong")
        lon_c, lat_c = _apply(t, cols / 2, rows / 2)
        cell = geodesic_cell_size(the_crs, lon_c, lat_c, sx, sy)
        _, lat_n = _apply(t, 0, 0.5)
        _, lat_s = _apply(t, 0, rows - 0.5)
        dxs = [geodesic_cell_size(the_crs, lon_c, lat, sx, sy)[0] for lat in (lat_n, lat_s)]
        spread = (max(dxs) - min(dxs)) / cell[0]
        notes.append(f"geographic grid: dx {min(dxs):.3f}..{max(dxs):.3f} m over the rows, "
                     f"{cell[0]:.3f} m at the centre latitude {lat_c:.4f} is used")
        if spread > 0.01:
            warn.append(f"{_show(p)}: the east-west cell size varies by {100 * spread:.1f}% between the north and south rows; "
                        "slopes use the centre value. Reproject to a projected CRS for exact slopes.")
    else:
        f = _horizontal_factor(the_crs)
        cell = (sx * f, sy * f)
    info = {"format": driver, "z_unit_m": zf, "notes": notes}
    z.setflags(write=False)  # handed over to the Terrain without a copy
    return Terrain(z, cell, crs=the_crs, transform=t, source=str(p), warnings=tuple(warn), info=info)


def _apply_landcover(t: Terrain, p: Path, classes: Optional[Mapping[int, str]]) -> Terrain:
    from rasterio.warp import Resampling, reproject

    mapping = dict(NLCD_OBSTACLES if classes is None else classes)
    for k, v in mapping.items():
        if v not in OBSTACLE_CODES:
            raise OffroadError(f"landcover_classes[{k}] = {v!r} is not an obstacle reason; use one of {sorted(OBSTACLE_CODES)}")
    from ._limits import check_cells

    with _open_raster(p) as ds:
        check_cells(ds.height, ds.width, f"{_show(p)}: the land-cover raster")
        lc_crs = ds.crs
        if lc_crs is None or t.crs is None:
            if (ds.height, ds.width) != t.shape:
                raise OffroadError(f"{_show(p)}: the land cover or the terrain has no CRS, so it must have the terrain's shape "
                                   f"{t.shape}; it has {(ds.height, ds.width)}")
            lc = ds.read(1)
            cover = ds.read_masks(1) > 0
        else:
            import rasterio.crs

            dst_crs = rasterio.crs.CRS.from_wkt(t.crs.to_wkt())
            lc = np.zeros(t.shape, dtype=np.int32)
            reproject(ds.read(1).astype(np.int32), lc, src_transform=ds.transform, src_crs=lc_crs,
                      dst_transform=t.transform, dst_crs=dst_crs,
                      resampling=Resampling.nearest, src_nodata=ds.nodata, dst_nodata=0)
            cover_u8 = np.zeros(t.shape, dtype=np.uint8)
            reproject(ds.read_masks(1), cover_u8, src_transform=ds.transform, src_crs=lc_crs,
                      dst_transform=t.transform, dst_crs=dst_crs, resampling=Resampling.nearest,
                      src_nodata=None, dst_nodata=0)
            cover = cover_u8 > 0
            del cover_u8
        lc_bounds = tuple(ds.bounds)
    covered = float(cover.mean())
    if covered == 0.0:
        raise OffroadError(
            f"{_show(p)}: the land cover does not overlap the terrain (or holds only nodata there): its bounds "
            f"{tuple(round(v, 6) for v in lc_bounds)} in {_crs_label(_to_crs(lc_crs)) if lc_crs else 'its own grid'}, "
            f"the terrain's {tuple(round(v, 6) for v in t.bounds)} in {_crs_label(t.crs) or 'its own grid'}")
    if covered < 1.0:  # t is load_terrain's own, fresh terrain: its warnings pass on to the derived ones
        t.warnings += (f"{_show(p)}: the land cover covers {100 * covered:.1f}% of the terrain; the rest has no "
                       "land-cover obstacles",)
    out = t
    for reason in sorted(set(mapping.values()), key=lambda r: OBSTACLE_CODES[r]):
        mask = np.isin(lc, [k for k, v in mapping.items() if v == reason])
        if mask.any():
            out = out.with_obstacles(mask, reason)
    out.info["landcover"] = str(p)
    out.info["landcover_coverage"] = covered
    return out
