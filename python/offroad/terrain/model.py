"""Terrain: an elevation grid in metres with its georeference and obstacle reasons.

One convention throughout offroad, owned by :mod:`offroad.base.frame`: a
terrain's map frame (:attr:`Terrain.frame`) puts cell centres at map
coordinates from the north-west cell's centre ``(x0, y0)`` (row 0 north) in
steps of the cell size in CRS units ``(sx, sy)`` (``map_cell_size``), and its
metric frame (:attr:`Terrain.metric_frame`) in steps of the metric cell size
from the south-west cell's centre at (0, 0). ``cell_size`` is the same spacing in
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
from dataclasses import dataclass, field
from typing import Dict, Optional, Tuple

import numpy as np
from affine import Affine

from ..base import checks
from ..base.errors import OffroadError
from ..base.frame import GridFrame
from ..base.limits import check_cells
from .crs import apply_affine, crs_label, to_crs, transformer

__all__ = [
    "NLCD_OBSTACLES",
    "OBSTACLE_CODES",
    "OBSTACLE_REASONS",
    "Terrain",
    "block_codes",
    "combine_obstacles",
    "horn_gradient",
]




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

















def combine_obstacles(obstacles: np.ndarray, mask: np.ndarray, code: int) -> None:
    """Sets ``code`` where ``mask`` holds and no lower code is set (in place)."""
    replace = mask & ((obstacles == 0) | (obstacles > code))
    obstacles[replace] = code


def block_codes(codes: np.ndarray, fh: int, fw: int) -> np.ndarray:
    """One obstacle code per block of ``fh`` x ``fw`` cells, for a coarser picture of ``codes``.

    A block is blocked when at least half its cells are, and takes its most
    common non-zero code (a tie goes to the lower code, the precedence of
    :func:`combine_obstacles`); else it is 0. ``codes`` is uint8 (or bool: the result is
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


class Georeferenced:
    """Map geometry of a north-up grid: what :class:`Terrain` and the georeference of a raster too large to load
    (:class:`offroad.tiled.RasterSource`) share. Needs ``shape``, ``transform`` (an Affine), ``crs`` (a pyproj
    CRS or None), ``cell_size`` (dx, dy in metres) and ``source``."""

    def geo_summary(self) -> dict:
        """The georeference part of a JSON-ready summary: source, shape, CRS, cell sizes, origin, bounds, extent
        and (with a CRS) the centre's lon/lat."""
        rows, cols = self.shape
        out = {
            "source": self.source,
            "shape": [rows, cols],
            "crs": crs_label(self.crs),
            "cell_size_m": [round(v, 6) for v in self.cell_size],
            "map_cell_size": [float(v) for v in self.map_cell_size],
            "origin": list(self.origin),
            "bounds": list(self.bounds),
            "extent_m": [cols * self.cell_size[0], rows * self.cell_size[1]],
        }
        if self.crs is not None:
            try:
                lon, lat = self.lonlat_of((rows - 1) / 2, (cols - 1) / 2)
                out["centre_lonlat"] = [float(lon), float(lat)]
            except Exception:  # noqa: BLE001 - an odd CRS must not stop a summary
                pass
        return out

    @property
    def map_cell_size(self) -> Tuple[float, float]:
        """(sx, sy): the cell size in CRS units (degrees, feet or metres)."""
        return float(self.transform.a), float(-self.transform.e)

    @property
    def origin(self) -> Tuple[float, float]:
        """(x0, y0): map coordinates of the centre of the north-west cell."""
        x, y = apply_affine(self.transform, 0.5, 0.5)
        return float(x), float(y)

    @property
    def bounds(self) -> Tuple[float, float, float, float]:
        """(west, south, east, north) outer edges in map coordinates."""
        rows, cols = self.shape
        w, n = apply_affine(self.transform, 0, 0)
        e, s = apply_affine(self.transform, cols, rows)
        return float(w), float(s), float(e), float(n)

    @property
    def frame(self) -> GridFrame:
        """The map frame: cell centres in map coordinates (:mod:`offroad.base.frame`)."""
        x0, y0 = self.origin
        sx, sy = self.map_cell_size
        return GridFrame(self.shape[0], self.shape[1], sx, sy, x0, y0)

    @property
    def metric_frame(self) -> GridFrame:
        """The metric frame the planners and the vehicle work in: metres, (0, 0) at the south-west cell centre."""
        return GridFrame.metric(self.shape, self.cell_size)

    def xy_of(self, row, col) -> Tuple[np.ndarray, np.ndarray]:
        """Map x, y of cell centres (arrays or scalars)."""
        return self.frame.xy(row, col)

    def metric_xy_of(self, row, col) -> Tuple[np.ndarray, np.ndarray]:
        """x, y in metres in the planner's local frame: (0, 0) at the south-west cell centre, x east, y north."""
        return self.metric_frame.xy(row, col)

    def _transformer(self, crs, to_terrain: bool):
        src = to_crs(crs)
        if self.crs is None:
            raise OffroadError(
                f"the terrain{' ' + self.source if self.source else ''} has no CRS, so coordinates in {crs_label(src)} "
                "cannot be placed on it; give map coordinates or (row, col)"
            )
        a, b = (src, self.crs) if to_terrain else (self.crs, src)
        return transformer(a, b)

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
                order = "lon,lat (longitude first)" if crs is not None and to_crs(crs).is_geographic else "x,y"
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
        col_f, row_f = apply_affine(~self.transform, x, y)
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
            try:
                return checks.grid_cell(point, "point", self.shape)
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


@dataclass
class Terrain(Georeferenced):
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

        given = self.elevation
        z = checks.elevation_grid(given)
        if z is given and z.flags.writeable:  # the caller's own array: never share it
            z = z.copy()
        z.setflags(write=False)  # read-only, so derived terrains can share it without a copy
        self.elevation = z
        self.cell_size = checks.cell_size(self.cell_size)
        self.crs = to_crs(self.crs)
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
        combine_obstacles(obst, ~np.isfinite(z), OBSTACLE_CODES["nodata"])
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
    def free(self) -> np.ndarray:
        """Boolean mask of the free cells."""
        return self.obstacles == 0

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
            rx, ry = checks.cell_size(resolution)
            fx, fy = rx / dx, ry / dy
            mc, mr = int(math.floor(nc / fx + 1e-9)), int(math.floor(nr / fy + 1e-9))
            if mr < 1 or mc < 1:
                raise OffroadError(f"resolution {resolution!r} m is coarser than the whole terrain ({nc * dx:g} x {nr * dy:g} m)")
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
            combine_obstacles(obst, hit, int(code))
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
        limit = checks.slope_limit(slope_limit)
        g = horn_gradient(self.elevation, self.cell_size)
        steep = np.isfinite(g) & (g > limit)
        obst = self.obstacles.copy()
        combine_obstacles(obst, steep, OBSTACLE_CODES["steep"])
        return self._derive(self.elevation, obst, self.transform, self.cell_size, f"steep > {limit:.6g}")

    def with_obstacles(self, mask, reason: str = "user") -> "Terrain":
        """A copy with the cells of a boolean ``mask`` blocked for ``reason``."""
        m = np.asarray(mask)
        if m.shape != self.shape:
            raise OffroadError(f"mask must have the terrain's shape {self.shape}, got {m.shape}")
        if reason not in OBSTACLE_CODES:
            raise OffroadError(f"reason must be one of {sorted(OBSTACLE_CODES)}, got {reason!r}")
        obst = self.obstacles.copy()
        combine_obstacles(obst, m.astype(bool), OBSTACLE_CODES[reason])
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
        out = self.geo_summary()
        out.update({
            "elevation_m": {"min": float(z.min()), "max": float(z.max()), "mean": float(z.mean())} if z.size else None,
            "obstacles": self.obstacle_counts(),
            "free_fraction": float(np.count_nonzero(self.obstacles == 0) / self.obstacles.size),
            "warnings": list(self.warnings),
        })
        out.update({k: v for k, v in self.info.items() if k not in out})
        return out

    def __repr__(self) -> str:
        rows, cols = self.shape
        dx, dy = self.cell_size
        blocked = int(np.count_nonzero(self.obstacles))
        return (f"Terrain({rows} x {cols} cells of {dx:.4g} x {dy:.4g} m, crs={crs_label(self.crs)!r}, "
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



















