"""A small sweep built to be checked: a GeoTIFF with a ramp that a wet day closes, a nodata hole, sites on both
sides (one in the hole, one off the map), two vehicles and three weeks of the embedded real weather."""
from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np

import offroad
from offroad.data import embedded

ROWS, COLS, CELL = 90, 120, 10.0
X0, Y0 = 480000.0, 4440000.0
CRS = "EPSG:32613"
#: The ramp's slope: between the wet (tan 2.77 deg = 0.048) and the dry limit (tan 6.90 deg = 0.121), and steeper
#: than the wet limit along a diagonal too (0.07 / sqrt 2 = 0.0495).
RAMP = 0.07
CELLS = {"west_base": (45, 20), "east_base": (45, 100), "w1": (20, 30), "w2": (70, 35), "e1": (20, 90),
         "e2": (75, 110), "hole": (6, 6)}
WEATHER = "ghcnd_cdo_USW00024233_2015.csv"


def elevation() -> np.ndarray:
    col = np.arange(COLS, dtype=float)
    z = 100.0 + RAMP * CELL * np.clip(col - 50, 0, 20)
    z = np.tile(z, (ROWS, 1)) + 0.01 * np.arange(ROWS)[:, None]
    z[4:9, 4:9] = np.nan
    return z


def write_terrain(path: Path) -> Path:
    import rasterio
    from affine import Affine

    z = elevation()
    with rasterio.open(path, "w", driver="GTiff", height=ROWS, width=COLS, count=1, dtype="float64", crs=CRS,
                       transform=Affine(CELL, 0.0, X0, 0.0, -CELL, Y0), nodata=-9999.0) as ds:
        ds.write(np.where(np.isnan(z), -9999.0, z), 1)
    return path


def make(folder: Path, *, vehicles=None, weather=None, routes=None, sites_extra="") -> Path:
    """Writes dem.tif, sites.csv, the weather file and sweep.toml into ``folder``; returns the spec's path."""
    folder.mkdir(parents=True, exist_ok=True)
    write_terrain(folder / "dem.tif")
    t = offroad.load_terrain(folder / "dem.tif")
    lines = ["name,lon,lat"]
    for name, (r, c) in CELLS.items():
        lon, lat = t.lonlat_of(r, c)
        lines.append(f"{name},{float(lon):.9f},{float(lat):.9f}")
    lines.append("off,-90.0,45.0")
    (folder / "sites.csv").write_text("\n".join(lines) + "\n" + sites_extra)
    shutil.copy(embedded(WEATHER), folder / WEATHER)
    weather = weather or f'path = "{WEATHER}"\nstart = "2015-03-01"\nend = "2015-03-21"\n'
    routes = routes or 'starts = ["west_base", "east_base"]\n'
    vehicles = vehicles or ('[[vehicles]]\nname = "car"\n\n[[vehicles]]\nname = "truck"\ndry_slope_deg = 10\n'
                            'wet_slope_deg = 5\nweights = "balanced"\nrules = { rain_mm = 5.0, lookback_days = 2 }\n')
    spec = folder / "sweep.toml"
    spec.write_text(f'[terrain]\npath = "dem.tif"\n\n[sites]\npath = "sites.csv"\n\n[routes]\n{routes}\n'
                    f"[weather]\n{weather}\n{vehicles}")
    return spec
