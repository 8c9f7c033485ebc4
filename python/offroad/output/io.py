"""Writing results that other tools open: GeoJSON routes, Cloud Optimized GeoTIFF grids, CSV tables.

Every writer is atomic: it writes a temporary file in the destination folder
and renames it into place, so a file is either whole or absent. A run's
results folder (:class:`OutputDir`) is atomic as a whole too: everything is
written into a hidden staging folder beside it and published only when the
run succeeds (:meth:`OutputDir.commit`); a run that fails leaves nothing
behind. No path registered as an input is ever written.
"""
from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
from pathlib import Path
from typing import Callable, Iterable, List, Optional, Sequence, Tuple

import numpy as np

from ..base.errors import OffroadError
from ..base.files import UMASK, atomic_write_bytes, atomic_write_text, csv_text, publish
from ..terrain.crs import crs_label
from .plots import save_figure

__all__ = ["OutputDir", "atomic_write_bytes", "atomic_write_text", "cells_lonlat", "route_features", "write_geotiff"]





#: Rows of a grid converted and written at a time (a strip of the GeoTIFF writers).
STRIP_ROWS = 512
#: GDAL's block cache while a GeoTIFF is written, in MB: bounds the memory of the COG copy.
GDAL_CACHE_MB = 256








def _rasterio_crs(terrain):
    import rasterio.crs

    return None if terrain.crs is None else rasterio.crs.CRS.from_wkt(terrain.crs.to_wkt())


def write_geotiff(path, array, terrain, *, nodata=None, description: str = "", dtype=None,
                  convert: Optional[Callable[[np.ndarray], np.ndarray]] = None, resampling: str = "average") -> Path:
    """Band 1 = ``array`` on the terrain's grid, with its transform and CRS (none for a local terrain).

    Written as a Cloud Optimized GeoTIFF (GDAL's COG driver: 512 x 512 tiles,
    DEFLATE with the predictor that suits the type, overviews down to one tile
    made with ``resampling``, ``nodata`` set). The array is converted to ``dtype``
    (default its own) strip by strip (``convert`` is applied to each strip
    first), so no full-size copy is made: a read-only view of a solver's
    values can be passed as it is. Whole or not at all.
    """
    import rasterio
    import rasterio.shutil
    from rasterio.windows import Window

    p = Path(path)
    a = array
    if getattr(a, "ndim", None) != 2:
        a = np.asarray(a)
        if a.ndim != 2:
            raise OffroadError(f"{p.name}: a GeoTIFF band must be a 2-D array, got shape {a.shape}")
    rows, cols = a.shape
    out_dtype = np.dtype(dtype if dtype is not None else a.dtype)
    if (rows, cols) != tuple(terrain.shape):
        raise OffroadError(f"{p.name}: the array's shape {a.shape} is not the terrain's {terrain.shape}")
    floating = out_dtype.kind == "f"
    src_tmp = tempfile.mkstemp(dir=p.parent, prefix="." + p.name + ".", suffix=".src.tif")
    dst_tmp = tempfile.mkstemp(dir=p.parent, prefix="." + p.name + ".", suffix=".tmp.tif")
    for fd, _ in (src_tmp, dst_tmp):
        os.close(fd)
    src_tmp, dst_tmp = src_tmp[1], dst_tmp[1]
    try:
        block = 512 if min(rows, cols) >= 512 else 256
        with rasterio.Env(GDAL_CACHEMAX=GDAL_CACHE_MB):
            # 1. the full-resolution band, uncompressed and tiled, written strip by strip
            with rasterio.open(src_tmp, "w", driver="GTiff", width=cols, height=rows, count=1, dtype=out_dtype,
                               crs=_rasterio_crs(terrain), transform=terrain.transform, nodata=nodata,
                               tiled=True, blockxsize=block, blockysize=block, BIGTIFF="IF_SAFER") as ds:
                for r0 in range(0, rows, STRIP_ROWS):
                    r1 = min(rows, r0 + STRIP_ROWS)
                    strip = np.asarray(a[r0:r1])
                    if convert is not None:
                        strip = convert(strip)
                    ds.write(np.ascontiguousarray(strip, dtype=out_dtype), 1, window=Window(0, r0, cols, r1 - r0))
                if description:
                    ds.set_band_description(1, description)
            # 2. the COG copy (overviews, compression on every core). LEVEL 6 took 1.7x the time of
            # LEVEL 1 for a file 4 % smaller on an 8000 x 8000 value grid.
            rasterio.shutil.copy(src_tmp, dst_tmp, driver="COG", BLOCKSIZE=block, OVERVIEWS="AUTO",
                                 RESAMPLING=resampling.upper(), COMPRESS="DEFLATE", LEVEL=1,
                                 PREDICTOR=3 if floating else 2, NUM_THREADS="ALL_CPUS", BIGTIFF="IF_SAFER")
        publish(dst_tmp, p)
    except BaseException:
        Path(dst_tmp).unlink(missing_ok=True)
        raise
    finally:
        Path(src_tmp).unlink(missing_ok=True)
    return p


def _point_lonlat(terrain, cell):
    """([lon, lat] or None, [map x, map y]) of a cell centre."""
    r, c = int(cell[0]), int(cell[1])
    x, y = terrain.xy_of(r, c)
    lonlat = None
    if terrain.crs is not None:
        lon, lat = terrain.lonlat_of(r, c)
        lonlat = [float(lon), float(lat)]
    return lonlat, [float(x), float(y)]


def cells_lonlat(terrain, cells) -> Tuple[np.ndarray, bool]:
    """((N, 2) lon, lat of the centres of (N, 2) cells, True), or (map x, y, False) when the terrain has no CRS."""
    cells = np.asarray(cells, dtype=np.int64).reshape(-1, 2)
    rows, cols = cells[:, 0], cells[:, 1]
    if terrain.crs is None:
        x, y = terrain.xy_of(rows, cols)
        return np.column_stack([np.atleast_1d(x), np.atleast_1d(y)]), False
    lon, lat = terrain.lonlat_of(rows, cols)
    return np.column_stack([np.atleast_1d(lon), np.atleast_1d(lat)]), True


#: Route metrics that are null (not 0) in the GeoJSON of an unreachable route.
_METRICS = ("length_m", "mean_slope_deg", "max_slope_deg", "cost", "elevation_gain_m", "elevation_loss_m",
            "cell_count")


def route_features(terrain, routes: Sequence[dict]) -> dict:
    """A GeoJSON FeatureCollection of routes (LineStrings in WGS84 lon/lat) with their Table I metrics.

    Each item of ``routes`` is a dict with ``route`` (an offroad Route) and any
    properties to record (name, condition, ``start`` and ``goal`` cells, ...).
    Unreachable routes are kept as features with a null geometry,
    ``reachable: false``, the reason, and null metrics (so that a filter such as
    ``cost < 1000`` never picks them). ``start`` and ``goal`` are (row, col);
    ``start_lonlat``/``goal_lonlat`` (WGS84) and ``start_xy``/``goal_xy`` (map
    coordinates in the terrain's CRS) are added. The terrain's CRS is recorded
    in the collection's ``terrain_crs``; a terrain without a CRS gives map x, y
    and says so in ``coordinates``.
    """

    feats = []
    wgs84 = terrain.crs is not None
    for item in routes:
        r = item["route"]
        props = {k: v for k, v in item.items() if k != "route"}
        props.update(r.to_dict())
        props.pop("cells", None)
        for end in ("start", "goal"):
            if props.get(end) is not None:
                lonlat, xy = _point_lonlat(terrain, props[end])
                props[end] = [int(props[end][0]), int(props[end][1])]
                props[f"{end}_lonlat"] = lonlat
                props[f"{end}_xy"] = xy
        geometry = None
        if r.reachable and r.cell_count >= 1:
            pts, wgs84 = cells_lonlat(terrain, r.cells)
            coords = pts.tolist()
            geometry = {"type": "LineString", "coordinates": coords if len(coords) > 1 else coords * 2}
            props["cells"] = np.asarray(r.cells).tolist()
        else:
            for k in _METRICS:
                props[k] = None
        feats.append({"type": "Feature", "geometry": geometry, "properties": _jsonable(props)})
    return {
        "type": "FeatureCollection",
        "terrain_crs": crs_label(terrain.crs) if terrain.crs is not None else None,
        "terrain_crs_wkt": terrain.crs.to_wkt() if terrain.crs is not None else None,
        "coordinates": "WGS84 longitude, latitude (RFC 7946)" if wgs84 else "map x, y of a terrain without a CRS",
        "features": feats,
    }


def _jsonable(v):
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, (np.bool_,)):
        return bool(v)
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (np.floating, float)):
        f = float(v)
        return f if math.isfinite(f) else None
    if isinstance(v, np.ndarray):
        return _jsonable(v.tolist())
    if isinstance(v, Path):
        return str(v)
    return v




class OutputDir:
    """A results folder that is written whole or not at all, and never touches an input.

    Files are written into a hidden staging folder beside ``path``
    (``.NAME.XXXXXX.partial``) and published by :meth:`commit`: when ``path``
    does not exist the staging folder is renamed to it (the whole set appears
    at once); when it exists, each file is moved into it (replacing a file of
    the same name, leaving others alone). :meth:`abort` (or an exception in a
    ``with`` block) removes the staging folder, and any parent folders this
    object created, so a failed run leaves nothing.

    Parameters
    ----------
    path : folder to publish into (created at commit; an existing file there is refused)
    inputs : the files the run reads; publishing over any of them raises OffroadError, before anything is published
    """

    def __init__(self, path, inputs: Iterable = ()):
        self.path = Path(path)
        if self.path.exists() and not self.path.is_dir():
            raise OffroadError(f"--out {self.path} exists and is not a folder")
        self.inputs = {Path(p).resolve() for p in inputs if p is not None}
        target = self.path.resolve()
        if target in self.inputs:
            raise OffroadError(f"--out {self.path} is one of the inputs")
        self._created: List[Path] = []
        parent = target.parent
        missing = []
        while not parent.exists():
            missing.append(parent)
            parent = parent.parent
        for d in reversed(missing):
            try:
                d.mkdir()
            except FileExistsError:
                continue
            except OSError as exc:
                self._remove_created()
                raise OffroadError(f"--out {self.path}: cannot create the folder {d} ({exc.strerror})") from None
            self._created.append(d)
        try:
            self.staging = Path(tempfile.mkdtemp(dir=target.parent, prefix=f".{target.name}.", suffix=".partial"))
        except OSError as exc:
            self._remove_created()
            raise OffroadError(f"--out {self.path}: cannot write in {target.parent} ({exc.strerror})") from None
        os.chmod(self.staging, 0o777 & ~UMASK)
        self.names: List[str] = []
        self.state = "open"

    # --- paths -----------------------------------------------------------------------
    def final(self, name: str) -> Path:
        """Where ``name`` will be once published."""
        return self.path / name

    def check_names(self, names: Iterable[str]) -> None:
        """Refuses, before any work, output names that would overwrite an input."""
        for name in names:
            dest = (self.path / name).resolve()
            if dest in self.inputs:
                raise OffroadError(f"refusing to overwrite the input {self.path / name}: choose another --out folder")

    def file(self, name: str) -> Path:
        """The staging path to write ``name`` to (subfolders are created), registered for publishing."""
        if self.state != "open":
            raise OffroadError(f"the output folder {self.path} is already {self.state}")
        self.check_names([name])
        p = self.staging / name
        p.parent.mkdir(parents=True, exist_ok=True)  # names may hold a subfolder ("mountainous/routes.png")
        if name not in self.names:
            self.names.append(name)
        return p

    @property
    def written(self) -> List[Path]:
        """The final paths of the files registered so far."""
        return [self.path / n for n in self.names]

    # --- writers ---------------------------------------------------------------------
    def text(self, name: str, text: str) -> Path:
        atomic_write_text(self.file(name), text)
        return self.final(name)

    def json(self, name: str, data) -> Path:
        return self.text(name, json.dumps(_jsonable(data), indent=1) + "\n")

    def csv(self, name: str, header: Sequence[str], rows: Iterable[Sequence]) -> Path:
        return self.text(name, csv_text(header, rows))

    def geotiff(self, name: str, array, terrain, **kw) -> Path:
        write_geotiff(self.file(name), array, terrain, **kw)
        return self.final(name)

    def figure(self, name: str, fig, dpi: int = 110) -> Path:
        """Saves a figure (or an Axes' figure) as PNG and closes it; returns the staging path (to embed it)."""
        import matplotlib.pyplot as plt


        fig = fig if hasattr(fig, "savefig") else fig.figure
        try:
            return save_figure(fig, self.file(name), dpi=dpi)
        finally:
            plt.close(fig)

    # --- publishing --------------------------------------------------------------------
    def commit(self) -> Path:
        """Publishes every file written; returns the folder."""
        if self.state != "open":
            raise OffroadError(f"the output folder {self.path} is already {self.state}")
        self.check_names(self.names)
        for p in self.staging.rglob(".*"):  # temporaries of a writer that was interrupted
            if p.is_file() and p.name.endswith((".tmp", ".tif")):
                p.unlink()
        published = False
        if not self.path.exists():
            try:
                os.rename(self.staging, self.path)
                published = True
            except OSError:
                published = False  # created meanwhile (another run): merge into it below
        if not published:
            try:
                self.path.mkdir(parents=True, exist_ok=True)
                for src in sorted(p for p in self.staging.rglob("*") if p.is_file()):
                    dest = self.path / src.relative_to(self.staging)
                    dest.parent.mkdir(parents=True, exist_ok=True)
                    os.replace(src, dest)
            except OSError as exc:
                raise OffroadError(f"--out {self.path}: could not publish the results ({exc})") from None
            finally:
                shutil.rmtree(self.staging, ignore_errors=True)
        self.state = "committed"
        return self.path

    def _remove_created(self) -> None:
        for d in reversed(self._created):
            try:
                d.rmdir()
            except OSError:
                break

    def abort(self) -> None:
        """Removes everything written; nothing is published."""
        if self.state != "open":
            return
        shutil.rmtree(self.staging, ignore_errors=True)
        self._remove_created()
        self.state = "aborted"

    def __enter__(self) -> "OutputDir":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            if self.state == "open":
                self.commit()
        else:
            self.abort()

    def __del__(self):  # a forgotten OutputDir leaves no staging folder behind
        try:
            if getattr(self, "state", None) == "open":
                self.abort()
        except Exception:  # noqa: BLE001 - interpreter shutdown
            pass
