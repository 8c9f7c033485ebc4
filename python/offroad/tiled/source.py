"""Where a tiled solve reads its elevations: a grid in memory (:class:`ArraySource`, for a Terrain or an array)
or a raster on disk read window by window (:class:`RasterSource`: a GeoTIFF, a Cloud Optimized GeoTIFF, anything
GDAL opens by windows, also by URL). A source is small and picklable: a worker reopens the file itself."""
from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Optional, Tuple

import numpy as np
from affine import Affine

from ..base import checks
from ..base.errors import OffroadError
from ..base.text import show
from ..base.limits import PLAN_BYTES_PER_CELL, check_tiled_cells, limits
from ..terrain.crs import to_crs
from ..terrain.model import OBSTACLE_CODES, Georeferenced, Terrain
from ..terrain.raster import EARTH_ELEVATION_RANGE_M

__all__ = ["ArraySource", "RasterSource", "as_source", "overview", "whole_grid_reason"]

_NODATA_CODE = OBSTACLE_CODES["nodata"]


class _Source(Georeferenced):
    """What every source has: ``shape``, ``cell_size``, ``transform``, ``crs``, ``source`` and ``block``."""

    shape: Tuple[int, int]
    cell_size: Tuple[float, float]

    def block(self, r0: int, r1: int, c0: int, c1: int) -> np.ndarray:
        """Elevations [m] of rows r0..r1-1, cols c0..c1-1 and a one-cell halo, (r1 - r0 + 2, c1 - c0 + 2),
        float64, NaN on blocked cells (obstacles, nodata) and off the grid."""
        rows, cols = self.shape
        out = np.full((r1 - r0 + 2, c1 - c0 + 2), np.nan)
        a0, a1, b0, b1 = max(0, r0 - 1), min(rows, r1 + 1), max(0, c0 - 1), min(cols, c1 + 1)
        out[a0 - r0 + 1:a1 - r0 + 1, b0 - c0 + 1:b1 - c0 + 1] = self.window(a0, a1, b0, b1)
        return out

    def window(self, r0: int, r1: int, c0: int, c1: int) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def obstacle_code(self, r: int, c: int) -> int:
        """The obstacle code of a cell (0 = free), for the reasons of a blocked start or goal."""
        return 0

    def blocked_reason(self, r: int, c: int) -> Optional[str]:
        """Why a cell is blocked, worded as :func:`offroad.planning.blocked_reason` (None when it is free)."""
        code = self.obstacle_code(r, c)
        if not code:
            return None
        if code == _NODATA_CODE:
            return "a nodata cell (no finite elevation)"
        return f"an obstacle cell (code {code})"

    def summary(self) -> dict:
        """A JSON-ready description, as ``Terrain.summary()`` without what needs the whole grid (elevation range,
        obstacle counts)."""
        out = self.geo_summary()
        out.update(read="window by window (tiled solve)", warnings=list(getattr(self, "warnings", ())))
        return out

    def values_at(self, cells: np.ndarray, tile: int) -> np.ndarray:
        """Elevations of (N, 2) cells, read one tile-sized window at a time."""
        cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
        out = np.empty(len(cells))
        keys = (cells[:, 0] // tile) * (1 << 31) + cells[:, 1] // tile
        for k in np.unique(keys):  # one window per tile the cells cross
            sel = keys == k
            rr, cc = cells[sel, 0], cells[sel, 1]
            r0, c0 = int(rr.min()), int(cc.min())
            w = self.window(r0, int(rr.max()) + 1, c0, int(cc.max()) + 1)
            out[sel] = w[rr - r0, cc - c0]
        return out


class ArraySource(_Source):
    """A grid already in memory: an elevation array and its cell size (and obstacles), or a Terrain."""

    def __init__(self, elevation, cell_size=1.0, *, obstacles=None, crs=None, transform=None, source=None):
        z = np.asarray(elevation, dtype=np.float64)
        if z.ndim != 2 or z.size == 0:
            raise OffroadError(f"elevation must be a non-empty 2-D array, got shape {z.shape}")
        blocked = ~np.isfinite(z)
        if obstacles is not None:
            o = np.asarray(obstacles)
            if o.shape != z.shape:
                raise OffroadError(f"obstacles must have the shape of elevation {z.shape}, got {o.shape}")
            blocked |= o != 0
            # a boolean mask blocks for the reason "user", as a Terrain's does; codes are kept as given
            self._codes = (np.where(o, np.uint8(OBSTACLE_CODES["user"]), np.uint8(0)) if o.dtype == np.bool_
                           else o.astype(np.uint8))
        else:
            self._codes = None
        self._z = np.where(blocked, np.nan, z)
        self._z.setflags(write=False)
        self.shape = z.shape
        self.cell_size = checks.cell_size(cell_size)
        dx, dy = self.cell_size
        self.transform = transform if transform is not None else Affine(dx, 0.0, -dx / 2, 0.0, -dy, dy / 2)
        self.crs = to_crs(crs)
        self.source = source

    @classmethod
    def from_terrain(cls, terrain: Terrain) -> "ArraySource":
        return cls(terrain.elevation, terrain.cell_size, obstacles=terrain.obstacles, crs=terrain.crs,
                   transform=terrain.transform, source=terrain.source)

    def window(self, r0, r1, c0, c1):
        return self._z[r0:r1, c0:c1]

    def obstacle_code(self, r, c):
        if self._codes is not None and self._codes[r, c]:
            return int(self._codes[r, c])
        return 0 if np.isfinite(self._z[r, c]) else _NODATA_CODE


class RasterSource(_Source):
    """A DEM raster read window by window (never whole): a GeoTIFF or COG path or URL, with the checks and
    conversions of :func:`offroad.load_terrain` (CRS, ``z_unit``, nodata, elevations off the Earth's range taken
    as nodata), so its blocks hold what ``load_terrain`` would give. ``obstacles``: an optional raster on the
    same grid whose non-zero cells are blocked (their codes kept for the reasons)."""

    def __init__(self, path, *, crs=None, z_unit=None, band: int = 1, obstacles=None):
        from ..terrain.load import check_local_file, is_url
        from ..terrain.raster import open_raster, raster_header

        from ..terrain.load import LIDAR_SUFFIXES

        self.path = str(path)
        if Path(self.path.split("?")[0]).suffix.lower() in LIDAR_SUFFIXES:
            raise OffroadError(f"{show(self.path)}: a tiled solve reads a DEM raster window by window, and a LiDAR "
                               "tile is gridded whole; grid it first (offroad.grid_lidar, written as a GeoTIFF with "
                               "offroad.output.io.write_geotiff)")
        if not is_url(self.path):
            check_local_file(Path(self.path))
        p = self.path if is_url(self.path) else Path(self.path)
        h = raster_header(p, crs=crs, z_unit=z_unit, band=band)
        self.nodata, self.blocksize = h["nodata"], h["block_shape"]
        self.zf = h["z_factor"]
        self.cell_size = h["cell_size"]
        self.shape = h["shape"]
        self.transform = t = h["transform"]
        rows, cols = self.shape
        self.crs = h["crs"]
        self.band = band
        self.driver = h["driver"]
        self.notes, self.warnings = h["notes"], h["warnings"]
        self.source = self.path
        self.obstacles = None if obstacles is None else str(obstacles)
        if self.obstacles is not None:
            with open_raster(Path(self.obstacles)) as ods:
                if (ods.height, ods.width) != self.shape or not ods.transform.almost_equals(t):
                    raise OffroadError(f"{show(self.obstacles)}: the obstacle raster must be on the DEM's grid "
                                       f"({rows} x {cols}, transform {tuple(t)[:6]}); it is {ods.height} x "
                                       f"{ods.width}, {tuple(ods.transform)[:6]}")
        self._ds = self._ods = None
        self._pid = None
        self._plain = None

    def __getstate__(self):
        d = dict(self.__dict__)
        d["_ds"] = d["_ods"] = d["_pid"] = d["_plain"] = None
        return d

    def _open(self):
        import rasterio

        if self._ds is None or self._pid != os.getpid():
            from rasterio.errors import RasterioError

            try:
                self._ds = rasterio.open(self.path)
                self._ods = rasterio.open(self.obstacles) if self.obstacles else None
            except (RasterioError, OSError) as exc:
                raise OffroadError(f"{show(self.path)}: cannot be opened in process {os.getpid()} "
                                   f"(a worker needs a path or URL it can read): {' '.join(str(exc).split())}") from None
            self._pid = os.getpid()
        return self._ds, self._ods

    def window(self, r0, r1, c0, c1):
        from rasterio.errors import RasterioError
        from rasterio.windows import Window

        import rasterio

        from ..terrain.raster import READ_CACHE_MB

        ds, ods = self._open()
        w = Window(c0, r0, c1 - c0, r1 - r0)
        try:
            # GDAL's block cache would keep ~5% of RAM per worker (1.9 GB peak per worker on the 40000^2 benchmark)
            with rasterio.Env(GDAL_CACHEMAX=READ_CACHE_MB):
                if self._plain is None:  # the mask is the nodata value (or none): no mask band to read
                    from rasterio.enums import MaskFlags

                    flags = set(ds.mask_flag_enums[self.band - 1])
                    self._plain = flags <= {MaskFlags.nodata, MaskFlags.all_valid}
                if self._plain:
                    z = ds.read(self.band, window=w).astype(np.float64)
                    if self.nodata is not None:
                        z[(z == self.nodata) | np.isnan(z)] = np.nan
                else:
                    a = ds.read(self.band, window=w, masked=True)
                    z = a.astype(np.float64).filled(np.nan) if np.ma.is_masked(a) else np.ma.getdata(a).astype(np.float64)
                o = ods.read(1, window=w) if ods is not None else None
            if o is not None:
                z[o != 0] = np.nan
        except (RasterioError, ValueError, OSError) as exc:
            raise OffroadError(f"{show(self.path)}: rows {r0}..{r1 - 1}, cols {c0}..{c1 - 1} could not be read; "
                               f"is it truncated? ({' '.join(str(exc).split())})") from None
        if self.zf != 1.0:
            z *= self.zf
        lo, hi = EARTH_ELEVATION_RANGE_M
        with np.errstate(invalid="ignore"):
            z[~((z >= lo) & (z <= hi))] = np.nan  # as load_terrain: off the Earth's range is nodata
        return z

    def obstacle_code(self, r, c):
        from rasterio.windows import Window

        ds, ods = self._open()
        if ods is not None:
            code = int(ods.read(1, window=Window(c, r, 1, 1))[0, 0])
            if code:
                return code
        return 0 if math.isfinite(float(self.window(r, r + 1, c, c + 1)[0, 0])) else _NODATA_CODE


def as_source(terrain, cell_size=None, *, obstacles=None, crs=None, z_unit=None) -> _Source:
    """A source from what a user gives: a source, a Terrain, a path or URL of a raster, or an elevation array
    (with ``cell_size``)."""
    if isinstance(terrain, _Source):
        return terrain
    if isinstance(terrain, Terrain):
        if obstacles is not None:  # a user mask on top of the terrain's own obstacles (reason "user")
            terrain = terrain.with_obstacles(checks.obstacle_mask(obstacles, terrain.shape) != 0, "user")
        return ArraySource.from_terrain(terrain)
    if isinstance(terrain, (str, Path)):
        return RasterSource(terrain, crs=crs, z_unit=z_unit, obstacles=obstacles)
    if cell_size is None:
        raise OffroadError("an elevation array needs cell_size= (metres, or (dx, dy))")
    return ArraySource(terrain, cell_size, obstacles=obstacles, crs=crs)


def overview(source, max_side: int = 1200) -> Tuple[np.ndarray, int]:
    """(every step-th cell's elevation, step): the source decimated to at most ``max_side`` cells a side for
    figures, read a band of rows at a time (never the whole grid)."""
    R, C = source.shape
    step = max(1, math.ceil(max(R, C) / max_side))
    z = np.empty((len(range(0, R, step)), len(range(0, C, step))))
    band = step * max(1, 1024 // step)
    for r0 in range(0, R, band):
        r1 = min(R, r0 + band)
        win = source.window(r0, r1, 0, C)[::step, ::step]
        z[r0 // step:r0 // step + win.shape[0]] = win
    return z, step


def whole_grid_reason(path) -> Optional[str]:
    """Why a raster must be solved tile by tile (its grid does not fit ``offroad.limits.memory`` or
    ``max_cells`` for a whole-grid plan), or None when it fits. LiDAR tiles and files GDAL cannot open give None
    (the whole-grid path reports them)."""
    import rasterio
    from rasterio.errors import RasterioError

    from ..terrain.load import LIDAR_SUFFIXES, is_url

    text = str(path)
    if not is_url(text) and Path(text).suffix.lower() in LIDAR_SUFFIXES:
        return None
    try:
        with rasterio.open(text) as ds:
            rows, cols = ds.height, ds.width
    except (RasterioError, OSError, ValueError):
        return None
    if limits.whole_grid_fits(rows, cols):
        return None
    check_tiled_cells(rows, cols, f"{show(text)}: the raster")
    need = rows * cols * PLAN_BYTES_PER_CELL
    return (f"the grid of {rows:,} x {cols:,} cells needs about {need / 2 ** 30:.3g} GiB for a whole-grid solve "
            f"({PLAN_BYTES_PER_CELL} bytes a cell), above offroad.limits.memory ({limits.memory / 2 ** 30:.3g} GiB, "
            "OFFROAD_MEMORY)" + (f" and max_cells ({limits.max_cells:,})" if rows * cols > limits.max_cells else ""))
