"""Raster DEMs (GeoTIFF, ASCII grid and what else GDAL reads) and land-cover rasters, read into a Terrain."""
from __future__ import annotations

import math
import numbers
import os
import re
from pathlib import Path
from typing import List, Mapping, Optional

import numpy as np

from ..base.errors import OffroadError
from ..base.limits import check_cells
from ..base.text import show
from .crs import (LOCAL, apply_affine, crs_label, geodesic_cell_size, horizontal_factor, to_crs, unit_factor,
                  vertical_factor)
from .model import NLCD_OBSTACLES, OBSTACLE_CODES, Terrain

__all__ = ["EARTH_ELEVATION_RANGE_M", "apply_landcover", "open_raster", "read_raster"]

def open_raster(p: Path):
    import rasterio
    from rasterio.errors import RasterioError

    try:
        os.fsencode(str(p)).decode("utf-8")
    except UnicodeDecodeError:
        raise OffroadError(f"{show(p)}: GDAL cannot open a path that is not valid UTF-8 ({os.fsencode(str(p))!r}); "
                           "rename the file or give a link to it with a UTF-8 name") from None
    try:
        return rasterio.open(p)
    except (RasterioError, ValueError, OSError) as exc:
        raise OffroadError(f"{show(p)}: not a raster GDAL can read ({' '.join(str(exc).split())})") from None


#: Elevations outside this range (metres) are no elevation on Earth (the Dead Sea shore is at -430 m, the
#: deepest ocean at -10,935 m, Everest at 8,849 m): an undeclared nodata value such as -32768 or -3.4e38.
#: Raster cells outside it are taken as nodata, with a warning.
EARTH_ELEVATION_RANGE_M = (-11_000.0, 9_000.0)


#: Rows read from a raster at a time (bounds the temporaries of a masked read).
_READ_ROWS = 1024


#: GDAL's block cache while a raster is read, in MB.
READ_CACHE_MB = 64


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
                raise OffroadError(f"{show(p)}, line {line}: {word!r} is not a number (line {text[:60]!r}); an ASCII grid "
                                   "holds numbers only after its header (GDAL would read the word as 0)")


def raster_header(p, *, crs=None, z_unit=None, band: int = 1) -> dict:
    """What :func:`read_raster` checks and derives from a raster's header, without reading its values (for a
    raster read window by window): ``transform``, ``shape``, ``crs``, ``z_factor`` (to metres), ``cell_size``
    (metres), ``nodata``, ``block_shape``, ``driver``, ``notes`` and ``warnings``. No limit on the size."""
    with open_raster(p) as ds:
        t, rows, cols, file_crs, driver = _check_raster(p, ds, band, whole=False)
        nodata, block = ds.nodatavals[band - 1], ds.block_shapes[band - 1]
    notes, warn = [], []
    the_crs = _raster_crs(p, t, rows, cols, file_crs, crs, notes)
    zf = unit_factor(z_unit, "z_unit") if z_unit is not None else (vertical_factor(the_crs) or 1.0)
    cell = _metric_cell_size(p, t, rows, cols, the_crs, notes, warn)
    return {"transform": t, "shape": (int(rows), int(cols)), "crs": the_crs, "z_factor": zf,
            "cell_size": tuple(float(v) for v in cell), "nodata": nodata, "block_shape": block, "driver": driver,
            "notes": tuple(notes), "warnings": tuple(warn)}


def read_raster(p: Path, *, crs, z_unit, band: int) -> Terrain:
    with open_raster(p) as ds:
        t, rows, cols, file_crs, driver = _check_raster(p, ds, band)
        z = _read_band(p, ds, band, rows, cols)
    notes = []
    the_crs = _raster_crs(p, t, rows, cols, file_crs, crs, notes)
    zf = unit_factor(z_unit, "z_unit") if z_unit is not None else (vertical_factor(the_crs) or 1.0)
    if zf != 1.0:
        z *= zf
    warn = []
    _drop_off_earth(p, z, warn)
    cell = _metric_cell_size(p, t, rows, cols, the_crs, notes, warn)
    info = {"format": driver, "z_unit_m": zf, "notes": notes}
    z.setflags(write=False)  # handed over to the Terrain without a copy
    return Terrain(z, cell, crs=the_crs, transform=t, source=str(p), warnings=tuple(warn), info=info)


def _check_raster(p: Path, ds, band, *, whole: bool = True):
    """The raster's transform, rows, columns, CRS (None when it has none) and driver, after checking the band,
    the georeference, the size and the type of the values (an ASCII grid: its numbers too)."""
    if isinstance(band, bool) or not isinstance(band, numbers.Integral) or not (1 <= band <= ds.count):
        raise OffroadError(f"{show(p)}: band {band!r} requested, the raster has {ds.count} (1..{ds.count})")
    t = ds.transform
    if not all(math.isfinite(v) for v in tuple(t)[:6]):
        raise OffroadError(f"{show(p)}: the georeference is not finite: cell size ({t.a}, {-t.e}), origin ({t.c}, {t.f}); "
                           "expected finite numbers (a corrupt header?)")
    if t.b != 0 or t.d != 0 or t.a <= 0 or t.e >= 0:
        raise OffroadError(f"{show(p)}: the raster is rotated or not north-up (transform {tuple(t)[:6]}); warp it first")
    rows, cols = ds.height, ds.width
    if whole:  # read whole into memory: within limits.max_cells (a tiled solve reads it by windows)
        check_cells(rows, cols, f"{show(p)}: the raster")
    dtype = np.dtype(ds.dtypes[band - 1])
    if dtype.kind not in "biuf":
        raise OffroadError(f"{show(p)}: band {band} holds {dtype} values; expected real numbers (elevations)")
    file_crs = to_crs(ds.crs) if ds.crs is not None else None
    driver = ds.driver
    if driver == "AAIGrid":
        _check_ascii_grid(p)
    return t, rows, cols, file_crs, driver


def _read_band(p: Path, ds, band: int, rows: int, cols: int) -> np.ndarray:
    """The band as float64, nodata as NaN, read ``_READ_ROWS`` rows at a time."""
    import rasterio
    from rasterio.errors import RasterioError
    from rasterio.windows import Window

    z = np.empty((rows, cols), dtype=np.float64)
    try:
        with rasterio.Env(GDAL_CACHEMAX=READ_CACHE_MB):  # GDAL's block cache would keep ~5% of RAM
            for r0 in range(0, rows, _READ_ROWS):
                r1 = min(rows, r0 + _READ_ROWS)
                strip = ds.read(band, window=Window(0, r0, cols, r1 - r0), masked=True)
                z[r0:r1] = strip.filled(np.nan) if np.ma.is_masked(strip) else np.ma.getdata(strip)
    except (RasterioError, ValueError, OSError) as exc:
        raise OffroadError(f"{show(p)}: the raster could not be read whole; is it truncated? "
                           f"({' '.join(str(exc).split())})") from None
    return z


def _raster_crs(p: Path, t, rows: int, cols: int, file_crs, crs, notes: List[str]):
    """The terrain's CRS: the file's, else the caller's (None for 'local'), noted in ``notes``; no CRS at all,
    or one disagreeing with the file's, is an error."""
    if file_crs is not None:
        if crs is not None and not (isinstance(crs, str) and crs.lower() == LOCAL) and to_crs(crs) != file_crs:
            raise OffroadError(f"{show(p)}: the file's CRS is {crs_label(file_crs)}; crs={crs!r} disagrees (reproject the file instead)")
        return file_crs
    if crs is None:
        hint = ""
        w, n = apply_affine(t, 0, 0)
        e, s = apply_affine(t, cols, rows)
        if -180 <= w <= 180 and -180 <= e <= 180 and -90 <= s <= 90 and -90 <= n <= 90 and t.a < 0.1:
            hint = " Its coordinates look like degrees: pass crs='EPSG:4326' if they are WGS84 lon/lat."
        raise OffroadError(
            f"{show(p)}: the raster has no CRS (no .prj or georeference), so its cell size in metres is unknown; "
            f"pass crs= (--crs on the command line; e.g. 'EPSG:26915', or 'local' for metre coordinates with no known CRS).{hint}"
        )
    if isinstance(crs, str) and crs.lower() == LOCAL:
        notes.append("crs='local': coordinates taken as metres in an unknown projected CRS")
        return None
    the_crs = to_crs(crs)
    notes.append(f"CRS {crs_label(the_crs)} given by the caller")
    return the_crs


def _drop_off_earth(p: Path, z: np.ndarray, warn: List[str]) -> None:
    """Cells outside ``EARTH_ELEVATION_RANGE_M`` made NaN (in place), with a warning in ``warn``."""
    lo, hi = EARTH_ELEVATION_RANGE_M
    with np.errstate(invalid="ignore"):
        odd = ~((z >= lo) & (z <= hi)) & ~np.isnan(z)
    n_odd = int(np.count_nonzero(odd))
    if n_odd:
        vals = np.unique(z[odd])
        shown = ", ".join(f"{v:.6g}" for v in vals[:3]) + (", ..." if vals.size > 3 else "")
        warn.append(f"{show(p)}: {n_odd} cell(s) hold {shown} m, outside any elevation on Earth ({lo:g}..{hi:g} m): taken as "
                    "nodata (an undeclared nodata value?); declare the raster's nodata value, or check z_unit")
        z[odd] = np.nan


def _metric_cell_size(p: Path, t, rows: int, cols: int, the_crs, notes: List[str], warn: List[str]):
    """The cell size (dx, dy) in metres: as stored without a CRS, through the CRS's unit when projected, at
    the centre latitude when geographic (with a note, and a warning when it varies over the rows)."""
    sx, sy = t.a, -t.e
    if the_crs is None:
        return (sx, sy)
    if not the_crs.is_geographic:
        f = horizontal_factor(the_crs)
        return (sx * f, sy * f)
    w, n = apply_affine(t, 0, 0)
    e, so = apply_affine(t, cols, rows)
    if not (-360 <= w <= 360 and -360 <= e <= 360 and -90 <= so <= 90 and -90 <= n <= 90):
        raise OffroadError(f"{show(p)}: the CRS {crs_label(the_crs)} is geographic but the raster spans x {w:.6g}..{e:.6g}, "
                           f"y {so:.6g}..{n:.6g}, which are not longitudes and latitudes; the CRS tag is wrong")
    lon_c, lat_c = apply_affine(t, cols / 2, rows / 2)
    cell = geodesic_cell_size(the_crs, lon_c, lat_c, sx, sy)
    _, lat_n = apply_affine(t, 0, 0.5)
    _, lat_s = apply_affine(t, 0, rows - 0.5)
    dxs = [geodesic_cell_size(the_crs, lon_c, lat, sx, sy)[0] for lat in (lat_n, lat_s)]
    spread = (max(dxs) - min(dxs)) / cell[0]
    notes.append(f"geographic grid: dx {min(dxs):.3f}..{max(dxs):.3f} m over the rows, "
                 f"{cell[0]:.3f} m at the centre latitude {lat_c:.4f} is used")
    if spread > 0.01:
        warn.append(f"{show(p)}: the east-west cell size varies by {100 * spread:.1f}% between the north and south rows; "
                    "slopes use the centre value. Reproject to a projected CRS for exact slopes.")
    return cell


def apply_landcover(t: Terrain, p: Path, classes: Optional[Mapping[int, str]]) -> Terrain:
    from rasterio.warp import Resampling, reproject

    mapping = dict(NLCD_OBSTACLES if classes is None else classes)
    for k, v in mapping.items():
        if v not in OBSTACLE_CODES:
            raise OffroadError(f"landcover_classes[{k}] = {v!r} is not an obstacle reason; use one of {sorted(OBSTACLE_CODES)}")

    with open_raster(p) as ds:
        check_cells(ds.height, ds.width, f"{show(p)}: the land-cover raster")
        lc_crs = ds.crs
        if lc_crs is None or t.crs is None:
            if (ds.height, ds.width) != t.shape:
                raise OffroadError(f"{show(p)}: the land cover or the terrain has no CRS, so it must have the terrain's shape "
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
            f"{show(p)}: the land cover does not overlap the terrain (or holds only nodata there): its bounds "
            f"{tuple(round(v, 6) for v in lc_bounds)} in {crs_label(to_crs(lc_crs)) if lc_crs else 'its own grid'}, "
            f"the terrain's {tuple(round(v, 6) for v in t.bounds)} in {crs_label(t.crs) or 'its own grid'}")
    if covered < 1.0:  # t is load_terrain's own, fresh terrain: its warnings pass on to the derived ones
        t.warnings += (f"{show(p)}: the land cover covers {100 * covered:.1f}% of the terrain; the rest has no "
                       "land-cover obstacles",)
    out = t
    for reason in sorted(set(mapping.values()), key=lambda r: OBSTACLE_CODES[r]):
        mask = np.isin(lc, [k for k, v in mapping.items() if v == reason])
        if mask.any():
            out = out.with_obstacles(mask, reason)
    out.info["landcover"] = str(p)
    out.info["landcover_coverage"] = covered
    return out
