"""The sweep's sites: a CSV (name, lon, lat or name, x, y) or a GeoJSON of points, checked line by line."""
from __future__ import annotations

import csv
import dataclasses
import io
import json
import math
from pathlib import Path
from typing import List, Sequence, Tuple

from ..base.errors import OffroadError
from ..base.text import show

__all__ = ["Site", "read_sites", "sites_from_points"]

_LON, _LAT = ("lon", "longitude", "long", "lng"), ("lat", "latitude")


@dataclasses.dataclass(frozen=True)
class Site:
    """A named point: (a, b) = (lon, lat) when ``coords`` is "lonlat", map (x, y) in the terrain's CRS for "map"."""

    name: str
    a: float
    b: float
    coords: str = "lonlat"

    def to_dict(self) -> dict:
        keys = ("lon", "lat") if self.coords == "lonlat" else ("x", "y")
        return {"name": self.name, keys[0]: self.a, keys[1]: self.b}


def _number(text, where: str, column: str) -> float:
    if isinstance(text, bool):
        raise OffroadError(f"{where}: {column} = {text!r}: expected a number")
    try:
        v = float(text)
    except (TypeError, ValueError):
        raise OffroadError(f"{where}: {column} = {text!r}: expected a number") from None
    if not math.isfinite(v):
        raise OffroadError(f"{where}: {column} = {text!r}: expected a finite number")
    return v


def _site(name, a, b, coords: str, where: str) -> Site:
    if not isinstance(name, str) or not name.strip():
        raise OffroadError(f"{where}: name = {name!r}: expected a non-empty site name")
    if any(ord(ch) < 32 for ch in name):
        raise OffroadError(f"{where}: name = {name!r}: control characters are not allowed in a site name")
    ka, kb = ("lon", "lat") if coords == "lonlat" else ("x", "y")
    a, b = _number(a, where, ka), _number(b, where, kb)
    if coords == "lonlat" and not (-180 <= a <= 180 and -90 <= b <= 90):
        hint = " (lat, lon the other way round?)" if -90 <= a <= 90 and -180 <= b <= 180 else ""
        raise OffroadError(f"{where}: ({ka}, {kb}) = ({a}, {b}): expected longitude -180..180 and latitude -90..90"
                           f"{hint}")
    return Site(name.strip(), a, b, coords)


def _unique(sites: Sequence[Site], what: str) -> Tuple[Site, ...]:
    if not sites:
        raise OffroadError(f"{what}: no sites; expected at least two")
    seen = {}
    for s in sites:
        if s.name in seen:
            raise OffroadError(f"{what}: the site name {s.name!r} appears twice; each site needs its own name")
        seen[s.name] = s
    return tuple(sites)


def _columns(header: List[str], where: str) -> Tuple[int, int, int, str]:
    low = [h.strip().lower() for h in header]
    if "name" not in low:
        raise OffroadError(f"{where}: no 'name' column in the header {header}; expected name,lon,lat or name,x,y")
    lon = next((low.index(k) for k in _LON if k in low), None)
    lat = next((low.index(k) for k in _LAT if k in low), None)
    if lon is not None and lat is not None:
        return low.index("name"), lon, lat, "lonlat"
    if "x" in low and "y" in low:
        return low.index("name"), low.index("x"), low.index("y"), "map"
    raise OffroadError(f"{where}: the header {header} has no lon,lat (or longitude,latitude) and no x,y columns; "
                       "expected name,lon,lat (WGS84) or name,x,y (map coordinates in the terrain's CRS)")


def _read_csv(p: Path, text: str) -> List[Site]:
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        raise OffroadError(f"{show(p)}: empty; expected a header name,lon,lat (or name,x,y) and one line per site")
    i_name, i_a, i_b, coords = _columns(rows[0], f"{show(p)}: line 1")
    low = [h.strip().lower() for h in rows[0]]
    if len(set(low)) != len(low):
        raise OffroadError(f"{show(p)}: line 1: a column is named twice in {rows[0]}")
    out = []
    for n, row in enumerate(rows[1:], start=2):
        if not any(c.strip() for c in row):
            continue
        if len(row) != len(rows[0]):
            raise OffroadError(f"{show(p)}: line {n}: {len(row)} fields, the header has {len(rows[0])}")
        out.append(_site(row[i_name], row[i_a], row[i_b], coords, f"{show(p)}: line {n}"))
    return out


def _read_geojson(p: Path, text: str) -> List[Site]:
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise OffroadError(f"{show(p)}: not valid JSON ({exc})") from None
    feats = doc.get("features") if isinstance(doc, dict) and doc.get("type") == "FeatureCollection" else None
    if not isinstance(feats, list):
        raise OffroadError(f"{show(p)}: expected a GeoJSON FeatureCollection of Point features")
    out = []
    for k, f in enumerate(feats):
        where = f"{show(p)}: features[{k}]"
        geom = f.get("geometry") if isinstance(f, dict) else None
        if not isinstance(geom, dict) or geom.get("type") != "Point":
            kind = geom.get("type") if isinstance(geom, dict) else geom
            raise OffroadError(f"{where}: geometry {kind!r}: expected a Point")
        xy = geom.get("coordinates")
        if not isinstance(xy, list) or len(xy) not in (2, 3):
            raise OffroadError(f"{where}: coordinates {xy!r}: expected [lon, lat]")
        props = f.get("properties") or {}
        name = props.get("name", props.get("id")) if isinstance(props, dict) else None
        out.append(_site(name if isinstance(name, str) else (None if name is None else str(name)), xy[0], xy[1],
                         "lonlat", where))
    return out


def read_sites(path) -> Tuple[Site, ...]:
    """Sites from a CSV (a header with name and lon,lat, or name and x,y) or a GeoJSON FeatureCollection of Points
    (WGS84 lon/lat, as RFC 7946 says; the name from the property "name" or "id").

    Raises
    ------
    OffroadError
        Naming the file, the line (or feature), the column and the value.
    """
    p = Path(path)
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        raise OffroadError(f"{show(p)}: no such file (the sites)") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise OffroadError(f"{show(p)}: not UTF-8 text (byte {exc.start})") from None
    if "\x00" in text:
        raise OffroadError(f"{show(p)}: holds a NUL byte; expected a text file of sites")
    if p.suffix.lower() in (".geojson", ".json") or text.lstrip().startswith("{"):
        sites = _read_geojson(p, text)
    else:
        sites = _read_csv(p, text)
    return _unique(sites, show(p))


def sites_from_points(points, what: str) -> Tuple[Site, ...]:
    """Sites given inline: a list of tables {name, lon, lat} or {name, x, y}."""
    if not isinstance(points, list):
        raise OffroadError(f"{what} = {points!r}: expected a list of {{name, lon, lat}} or {{name, x, y}} tables"[:300])
    out = []
    for k, t in enumerate(points):
        where = f"{what}[{k}]"
        if not isinstance(t, dict):
            raise OffroadError(f"{where} = {t!r}: expected a table {{name, lon, lat}} or {{name, x, y}}"[:300])
        keys = set(t)
        if {"lon", "lat"} <= keys and not keys & {"x", "y"}:
            out.append(_site(t.get("name"), t["lon"], t["lat"], "lonlat", where))
        elif {"x", "y"} <= keys and not keys & {"lon", "lat"}:
            out.append(_site(t.get("name"), t["x"], t["y"], "map", where))
        else:
            raise OffroadError(f"{where}: keys {sorted(keys)}: expected name with lon, lat or with x, y")
        extra = keys - {"name", "lon", "lat", "x", "y"}
        if extra:
            raise OffroadError(f"{where}: unknown key(s) {sorted(extra)}")
    return _unique(out, what)
