"""Writing results that other tools open: GeoJSON routes, GeoTIFF grids, CSV tables.

Every writer is atomic: it writes a temporary file in the destination folder
and renames it into place, so a file is either whole or absent, and it refuses
to overwrite any path registered as an input (:class:`OutputDir`).
"""
from __future__ import annotations

import csv
import io
import json
import math
import os
import tempfile
from pathlib import Path
from typing import Iterable, List, Sequence

import numpy as np

from ._core import OffroadError

__all__ = ["OutputDir", "atomic_write_bytes", "atomic_write_text", "route_features", "write_geotiff"]


_UMASK = os.umask(0)
os.umask(_UMASK)


def _publish(tmp: str, p: Path) -> None:
    """Gives the temporary file the usual permissions (mkstemp makes it 0600) and renames it into place."""
    os.chmod(tmp, 0o666 & ~_UMASK)
    os.replace(tmp, p)


def atomic_write_bytes(path, data: bytes) -> Path:
    """Writes ``data`` to ``path`` through a temporary file and a rename."""
    p = Path(path)
    fd, tmp = tempfile.mkstemp(dir=p.parent, prefix="." + p.name + ".", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        _publish(tmp, p)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return p


def atomic_write_text(path, text: str) -> Path:
    return atomic_write_bytes(path, text.encode("utf-8"))


def write_geotiff(path, array: np.ndarray, terrain, *, nodata=None, description: str = "") -> Path:
    """Band 1 = ``array`` on the terrain's grid, with its transform and CRS (none for a local terrain)."""
    import rasterio

    p = Path(path)
    a = np.asarray(array)
    fd, tmp = tempfile.mkstemp(dir=p.parent, prefix="." + p.name + ".", suffix=".tif")
    os.close(fd)
    try:
        crs = None if terrain.crs is None else rasterio.crs.CRS.from_wkt(terrain.crs.to_wkt())
        predictor = 3 if a.dtype.kind == "f" else 2
        with rasterio.open(tmp, "w", driver="GTiff", width=a.shape[1], height=a.shape[0], count=1, dtype=a.dtype,
                           crs=crs, transform=terrain.transform, nodata=nodata, compress="deflate",
                           predictor=predictor) as ds:
            ds.write(a, 1)
            if description:
                ds.set_band_description(1, description)
        _publish(tmp, p)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return p


def _lonlat(terrain, cells: np.ndarray):
    """(lon, lat) of cell centres, or map (x, y) when the terrain has no CRS."""
    rows, cols = cells[:, 0], cells[:, 1]
    if terrain.crs is None:
        x, y = terrain.xy_of(rows, cols)
        return np.column_stack([x, y]), False
    lon, lat = terrain.lonlat_of(rows, cols)
    return np.column_stack([np.atleast_1d(lon), np.atleast_1d(lat)]), True


def route_features(terrain, routes: Sequence[dict]) -> dict:
    """A GeoJSON FeatureCollection of routes (LineStrings in WGS84 lon/lat) with their Table I metrics.

    Each item of ``routes`` is a dict with ``route`` (an offroad Route) and any
    properties to record (name, condition, ...). Unreachable routes are kept as
    features with a null geometry and the reason. The terrain's CRS is recorded
    in the collection's ``terrain_crs``; a terrain without a CRS gives map x, y
    and says so in ``coordinates``.
    """
    from .terrain import _crs_label

    feats = []
    wgs84 = terrain.crs is not None
    for item in routes:
        r = item["route"]
        props = {k: v for k, v in item.items() if k != "route"}
        props.update(r.to_dict())
        props.pop("cells", None)
        geometry = None
        if r.reachable and r.cell_count >= 1:
            pts, wgs84 = _lonlat(terrain, np.asarray(r.cells))
            coords = pts.tolist()
            geometry = {"type": "LineString", "coordinates": coords if len(coords) > 1 else coords * 2}
            props["cells"] = np.asarray(r.cells).tolist()
        feats.append({"type": "Feature", "geometry": geometry, "properties": _jsonable(props)})
    return {
        "type": "FeatureCollection",
        "terrain_crs": _crs_label(terrain.crs) if terrain.crs is not None else None,
        "terrain_crs_wkt": terrain.crs.to_wkt() if terrain.crs is not None else None,
        "coordinates": "WGS84 longitude, latitude (RFC 7946)" if wgs84 else "map x, y of a terrain without a CRS",
        "features": feats,
    }


def _jsonable(v):
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (np.floating, float)):
        f = float(v)
        return f if math.isfinite(f) else None
    if isinstance(v, np.ndarray):
        return _jsonable(v.tolist())
    return v


def csv_text(header: Sequence[str], rows: Iterable[Sequence]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for row in rows:
        w.writerow(["" if v is None else (repr(float(v)) if isinstance(v, (float, np.floating)) else v) for v in row])
    return buf.getvalue()


class OutputDir:
    """A results folder: creates it, writes files atomically, never touches an input.

    Parameters
    ----------
    path : folder to write into (created if missing; an existing file there is refused)
    inputs : the files the run reads; writing to any of them raises OffroadError
    """

    def __init__(self, path, inputs: Iterable = ()):
        self.path = Path(path)
        if self.path.exists() and not self.path.is_dir():
            raise OffroadError(f"--out {self.path} exists and is not a folder")
        self.inputs = {Path(p).resolve() for p in inputs if p is not None}
        if self.path.resolve() in self.inputs:
            raise OffroadError(f"--out {self.path} is one of the inputs")
        self.path.mkdir(parents=True, exist_ok=True)
        self.written: List[Path] = []

    def file(self, name: str) -> Path:
        p = self.path / name
        if p.resolve() in self.inputs:
            raise OffroadError(f"refusing to overwrite the input {p}: choose another --out folder")
        p.parent.mkdir(parents=True, exist_ok=True)  # names may hold a subfolder ("mountainous/routes.png")
        return p

    def _done(self, p: Path) -> Path:
        self.written.append(p)
        return p

    def text(self, name: str, text: str) -> Path:
        return self._done(atomic_write_text(self.file(name), text))

    def json(self, name: str, data) -> Path:
        return self.text(name, json.dumps(_jsonable(data), indent=1) + "\n")

    def csv(self, name: str, header: Sequence[str], rows: Iterable[Sequence]) -> Path:
        return self.text(name, csv_text(header, rows))

    def geotiff(self, name: str, array, terrain, **kw) -> Path:
        return self._done(write_geotiff(self.file(name), array, terrain, **kw))

    def figure(self, name: str, fig, dpi: int = 110) -> Path:
        """Saves a figure (or an Axes' figure) as PNG and closes it."""
        import matplotlib.pyplot as plt

        from .plots import save_figure

        fig = fig if hasattr(fig, "savefig") else fig.figure
        try:
            return self._done(save_figure(fig, self.file(name), dpi=dpi))
        finally:
            plt.close(fig)
