"""LiDAR point clouds (``.las``/``.laz``) to a ground DEM with obstacle reasons.

Read with laspy (``.laz`` through the lazrs backend). Everything is vectorised
over the points with NumPy: points are binned by cell with integer arithmetic,
the ground elevation of a cell is the mean of its ground points (ASPRS class 2)
or, in a tile with no ground class, its lowest return; holes are filled by
linear interpolation (a Delaunay triangulation of the filled cells' centres).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Dict, Optional, Tuple

import numpy as np

from ._core import OffroadError
from .terrain import OBSTACLE_CODES, Terrain, _combine, _crs_label, _to_crs, _unit_factor, _vertical_factor

__all__ = ["grid_lidar", "lidar_info", "ASPRS_CLASSES"]

#: ASPRS LAS classification codes used here (LAS 1.4 R15, table 17).
ASPRS_CLASSES: Dict[int, str] = {
    0: "never classified", 1: "unclassified", 2: "ground", 3: "low vegetation", 4: "medium vegetation",
    5: "high vegetation", 6: "building", 7: "low point (noise)", 9: "water", 10: "rail", 11: "road surface",
    12: "overlap", 17: "bridge deck", 18: "high noise",
}
_GROUND, _WATER, _BUILDING = 2, 9, 6
_VEGETATION = (3, 4, 5)
_NOISE = (7, 18)


def _read(path: Path):
    import laspy

    try:
        las = laspy.read(path)
    except laspy.errors.LaspyException as exc:
        raise OffroadError(f"{path}: not a LAS/LAZ file laspy can read ({exc})") from None
    except (ValueError, OSError, EOFError) as exc:  # truncated files end here
        raise OffroadError(f"{path}: the LAS/LAZ file could not be read whole; is it truncated? ({exc})") from None
    if len(las.points) == 0:
        raise OffroadError(f"{path}: the LiDAR file holds no points")
    return las


def _file_crs(path: Path, las, crs):
    try:
        parsed = las.header.parse_crs()
    except Exception as exc:  # noqa: BLE001 - a broken CRS record is reported, not fatal
        parsed, err = None, str(exc)
    else:
        err = None
    if crs is not None:
        return (None if isinstance(crs, str) and crs.lower() == "local" else _to_crs(crs)), "given by the caller"
    if parsed is None:
        raise OffroadError(
            f"{path}: the LiDAR file has no CRS record{f' ({err})' if err else ''}; pass crs= "
            "(--crs on the command line; e.g. 'EPSG:6339', or 'local' for metre coordinates with no known CRS)"
        )
    return _to_crs(parsed), "from the file"


def _crs_check(crs, x: np.ndarray, y: np.ndarray) -> Optional[str]:
    """A warning when the points fall outside the CRS's area of use (a wrong CRS tag)."""
    if crs is None or crs.is_geographic:
        return None
    import pyproj

    xc, yc = float((x.min() + x.max()) / 2), float((y.min() + y.max()) / 2)
    try:
        lon, lat = pyproj.Transformer.from_crs(crs, "EPSG:4326", always_xy=True).transform(xc, yc)
    except pyproj.exceptions.ProjError:
        return f"the centre of the points ({xc:.1f}, {yc:.1f}) cannot be converted to lon/lat in {_crs_label(crs)}"
    if not (math.isfinite(lon) and math.isfinite(lat)):
        return f"the centre of the points ({xc:.1f}, {yc:.1f}) has no lon/lat in {_crs_label(crs)}"
    area = crs.area_of_use
    if area is None:
        return None
    margin = 1.0  # degrees: tiles near a zone edge are fine
    w, s, e, n = area.bounds
    if not (w - margin <= lon <= e + margin and s - margin <= lat <= n + margin):
        return (f"suspicious CRS: under {_crs_label(crs)} the points' centre lies at lon {lon:.3f}, lat {lat:.3f}, "
                f"outside that CRS's area of use ({' - '.join(area.name.split(' - ')[:2])}: lon {w:g}..{e:g}, lat {s:g}..{n:g}); "
                "the file's CRS tag is probably wrong. Pass crs= with the right one.")
    return None


def lidar_info(path) -> dict:
    """A JSON-ready summary of a LAS/LAZ file without gridding it: header, CRS, units, class counts."""
    p = Path(path)
    if not p.exists():
        raise OffroadError(f"{p}: no such file")
    las = _read(p)
    h = las.header
    try:
        crs = _to_crs(h.parse_crs())
    except Exception:  # noqa: BLE001
        crs = None
    classes, counts = np.unique(np.asarray(las.classification), return_counts=True)
    x, y = np.asarray(las.x), np.asarray(las.y)
    out = {
        "source": str(p),
        "format": f"LAS {h.version.major}.{h.version.minor}, point format {h.point_format.id}",
        "points": int(len(las.points)),
        "crs": _crs_label(crs),
        "horizontal_unit": crs.axis_info[0].unit_name if crs is not None else None,
        "bounds": [float(h.mins[0]), float(h.mins[1]), float(h.maxs[0]), float(h.maxs[1])],
        "z_range": [float(h.mins[2]), float(h.maxs[2])],
        "classes": {f"{int(c)} {ASPRS_CLASSES.get(int(c), 'other')}": int(n) for c, n in zip(classes, counts)},
        "warnings": [w for w in [_crs_check(crs, x, y)] if w],
    }
    return out


def _nice(v: float) -> float:
    """The 1-2-5 value nearest above v."""
    e = math.floor(math.log10(v))
    for m in (1, 2, 5, 10):
        if m * 10 ** e >= v * (1 - 1e-9):
            return float(m * 10 ** e)
    return float(10 ** (e + 1))


def grid_lidar(
    path,
    *,
    resolution=None,
    crs=None,
    z_unit=None,
    vegetation_height: float = 1.0,
    fill_holes: bool = True,
    bounds: Optional[Tuple[float, float, float, float]] = None,
) -> Terrain:
    """Grids a LAS/LAZ tile to a ground DEM with water, building and vegetation obstacles.

    See :func:`offroad.load_terrain` for the parameters. The grid's cells are
    aligned on multiples of the resolution in the file's CRS units; elevation
    and cell size come out in metres whatever the file's units (feet and US
    survey feet are converted from the CRS; z takes the CRS's vertical unit, or
    its horizontal one when it has none, the usual case for LAS files).

    ``terrain.info`` records the ground source, the filled fraction, the number
    of points used and the points per class.
    """
    p = Path(path)
    las = _read(p)
    the_crs, crs_source = _file_crs(p, las, crs)
    hf = 1.0
    if the_crs is not None:
        if the_crs.is_geographic:
            raise OffroadError(f"{p}: LiDAR in a geographic CRS ({_crs_label(the_crs)}) is not supported; reproject it")
        hf = float(the_crs.axis_info[0].unit_conversion_factor)
    if z_unit is not None:
        zf = _unit_factor(z_unit, "z_unit")
        z_note = "given by the caller"
    else:
        vf = _vertical_factor(the_crs)
        zf, z_note = (vf, "the CRS's vertical unit") if vf else (hf, "the horizontal unit (no vertical CRS)")
    x, y = np.asarray(las.x, dtype=np.float64), np.asarray(las.y, dtype=np.float64)
    z = np.asarray(las.z, dtype=np.float64) * zf
    cls = np.asarray(las.classification, dtype=np.uint8)
    warns = [w for w in [_crs_check(the_crs, x, y)] if w]
    if warns:
        warns = [f"{p}: {w}" for w in warns]
    if bounds is not None:
        w, s, e, n = (float(v) for v in bounds)
        keep = (x >= w) & (x <= e) & (y >= s) & (y <= n)
        if not keep.any():
            raise OffroadError(
                f"{p}: no points in the requested area x {w:g}..{e:g}, y {s:g}..{n:g} "
                f"(the file covers x {x.min():.6g}..{x.max():.6g}, y {y.min():.6g}..{y.max():.6g})"
            )
        x, y, z, cls = x[keep], y[keep], z[keep], cls[keep]
    usable = ~np.isin(cls, _NOISE)
    ground = cls == _GROUND
    has_ground = bool(ground.any())
    src_pts = ground if has_ground else usable
    if not src_pts.any():
        raise OffroadError(f"{p}: no ground or usable points (all {len(cls)} are noise)")
    if resolution is None:
        area = (x.max() - x.min()) * (y.max() - y.min()) * hf * hf
        density = src_pts.sum() / max(area, 1e-9)
        res_m = _nice(math.sqrt(2.0 / density))
        rx = ry = res_m
        res_note = f"chosen: about 2 {'ground ' if has_ground else ''}points per cell ({density:.3g} per m^2)"
    else:
        from .planning import _cell_size

        rx, ry = _cell_size(resolution)
        res_note = "given by the caller"
    sx, sy = rx / hf, ry / hf  # map units
    x_lo = math.floor(x.min() / sx) * sx
    y_hi = math.ceil(y.max() / sy) * sy
    if y_hi == y.max():
        y_hi += sy
    cols = int(math.floor((x.max() - x_lo) / sx)) + 1
    rows = int(math.floor((y_hi - y.min()) / sy)) + 1
    if rows * cols > 50_000_000:
        raise OffroadError(f"{p}: a {rx:g} m grid over these points has {rows} x {cols} cells; choose a coarser resolution")
    col = np.clip(((x - x_lo) / sx).astype(np.int64), 0, cols - 1)
    row = np.clip(((y_hi - y) / sy).astype(np.int64), 0, rows - 1)
    cell = row * cols + col
    n = rows * cols
    ci, zi = cell[src_pts], z[src_pts]
    count = np.bincount(ci, minlength=n)
    if has_ground:
        elev = np.bincount(ci, weights=zi, minlength=n) / np.maximum(count, 1)
    else:
        elev = np.full(n, np.inf)
        np.minimum.at(elev, ci, zi)
    elev[count == 0] = np.nan
    elev = elev.reshape(rows, cols)
    measured = count.reshape(rows, cols) > 0
    filled = np.zeros((rows, cols), dtype=bool)
    if fill_holes and (~measured).any() and measured.sum() >= 3:
        elev, filled = _fill(elev, measured)
    from affine import Affine

    transform = Affine(sx, 0.0, x_lo, 0.0, -sy, y_hi)
    obst = np.zeros((rows, cols), dtype=np.uint8)
    _combine(obst, ~np.isfinite(elev), OBSTACLE_CODES["nodata"])
    flat = elev.ravel()
    for code, mask in (("water", cls == _WATER), ("building", cls == _BUILDING)):
        hit = np.zeros(n, dtype=bool)
        hit[cell[mask]] = True
        _combine(obst, hit.reshape(rows, cols), OBSTACLE_CODES[code])
    veg = np.isin(cls, _VEGETATION)
    vc = cell[veg]
    above = z[veg] - flat[vc]
    tall = np.isfinite(above) & (above > float(vegetation_height))
    hit = np.zeros(n, dtype=bool)
    hit[vc[tall]] = True
    _combine(obst, hit.reshape(rows, cols), OBSTACLE_CODES["vegetation"])
    classes, counts = np.unique(cls, return_counts=True)
    info = {
        "format": f"LAS {las.header.version.major}.{las.header.version.minor} point format {las.header.point_format.id}",
        "points": int(len(cls)),
        "points_per_class": {int(c): int(k) for c, k in zip(classes, counts)},
        "ground_source": "class 2 (ground), mean per cell" if has_ground
        else "no ground class in the tile: lowest return per cell (noise classes 7, 18 left out)",
        "measured_fraction": float(measured.mean()),
        "filled_fraction": float(filled.mean()),
        "resolution_m": [rx, ry],
        "resolution_note": res_note,
        "crs_source": crs_source,
        "z_unit_m": zf,
        "z_unit_note": z_note,
        "vegetation_height_m": float(vegetation_height),
    }
    if not has_ground:
        warns.append(f"{p}: the tile has no ground class (2); the DEM uses the lowest return per cell")
    return Terrain(elev, (rx, ry), obstacles=obst, crs=the_crs, transform=transform, source=str(p),
                   warnings=tuple(warns), info=info)


def _fill(elev: np.ndarray, measured: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """Linear interpolation of the holes inside the convex hull of the measured cells."""
    from scipy.interpolate import LinearNDInterpolator
    from scipy.spatial import QhullError

    r, c = np.nonzero(measured)
    hr, hc = np.nonzero(~measured)
    try:
        f = LinearNDInterpolator(np.column_stack([r, c]).astype(float), elev[r, c])
    except QhullError:  # all measured cells on a line: nothing to interpolate inside
        return elev, np.zeros_like(measured)
    vals = f(np.column_stack([hr, hc]).astype(float))
    out = elev.copy()
    out[hr, hc] = vals
    filled = np.zeros_like(measured)
    filled[hr, hc] = np.isfinite(vals)
    return out, filled
