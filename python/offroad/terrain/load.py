"""``load_terrain``: any DEM a user has (raster or LiDAR) into a Terrain, with its options applied."""
from __future__ import annotations

import re
import warnings
from pathlib import Path
from typing import Mapping, Optional, Tuple

from ..base.errors import OffroadError, OffroadWarning
from ..base.text import show
from .lidar import grid_lidar
from .model import Terrain
from .raster import apply_landcover, read_raster

__all__ = ["is_url", "load_terrain"]

#: A URL (``https://``, ``s3://``...) or a GDAL virtual path (``/vsicurl/...``): handed to GDAL as written.
_URL = re.compile(r"^(?:[a-z][a-z0-9+.-]*://|/vsi[a-z0-9_]+/)", re.IGNORECASE)


def is_url(path) -> bool:
    """Whether ``path`` is a URL or a GDAL virtual path (read by GDAL as given, not as a local file)."""
    return isinstance(path, str) and bool(_URL.match(path))

# --- loading ------------------------------------------------------------------------------
LIDAR_SUFFIXES = (".las", ".laz")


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
    if is_url(path):
        if Path(path.split("?")[0]).suffix.lower() in LIDAR_SUFFIXES:
            raise OffroadError(f"{show(path)}: a LiDAR tile is read from a local file; download it first")
        p = path  # GDAL reads it (rasterio.open takes the text as is)
    else:
        p = Path(path)
        check_local_file(p)
    if not isinstance(p, str) and p.suffix.lower() in LIDAR_SUFFIXES:

        t = grid_lidar(p, resolution=resolution, crs=crs, z_unit=z_unit, vegetation_height=vegetation_height,
                       fill_holes=fill_holes, bounds=bounds)
    else:
        if bounds is not None:
            raise OffroadError("bounds= applies to LiDAR; crop a raster terrain with Terrain.crop(bounds=...)")
        t = read_raster(p, crs=crs, z_unit=z_unit, band=band)
        if resolution is not None:
            t = t.resample(resolution=resolution)
    if landcover is not None:
        t = apply_landcover(t, Path(landcover), landcover_classes)
    if obstacles is not None:
        t = t.with_obstacles(obstacles, "user")
    if steep_slope is not None:
        t = t.with_steep(steep_slope)
    for w in t.warnings:
        warnings.warn(w, OffroadWarning, stacklevel=2)
    return t


def check_local_file(p: Path) -> None:
    if not p.exists():
        raise OffroadError(f"{show(p)}: no such file")
    if p.is_dir():
        raise OffroadError(f"{show(p)}: is a directory, expected a DEM or LiDAR file")
    if p.stat().st_size == 0:
        raise OffroadError(f"{show(p)}: the file is empty")
