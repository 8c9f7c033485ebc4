"""``offroad demo``: the paper's route-planning study on embedded real data.

One start, three destinations (red, green, blue as in the paper's Fig. 3),
dry and wet slope limits, on a real 1 m LiDAR DEM that ships with the package.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Dict, List, Tuple

import numpy as np

from .planning import DRY_SLOPE_LIMIT, WET_SLOPE_LIMIT, solve_grid

__all__ = ["DemoDem", "read_projected_dem", "run_demo", "format_route_table", "DEMO_START", "DEMO_GOALS"]

#: The study's start and destinations on the embedded Minnesota DEM, (row, col).
#: The start lies in the largest region connected under the wet limit; red and
#: green are reachable in both conditions (with detours when wet), blue only
#: when dry, as in the paper's Oregon case.
DEMO_START: Tuple[int, int] = (40, 330)
DEMO_GOALS: Dict[str, Tuple[int, int]] = {"red": (5, 395), "green": (12, 280), "blue": (200, 200)}
CONDITIONS: Dict[str, float] = {"dry": DRY_SLOPE_LIMIT, "wet": WET_SLOPE_LIMIT}


@dataclass
class DemoDem:
    """A DEM read for the demo: elevation (m), nodata mask, cell size (m), CRS text."""

    path: Path
    elevation: np.ndarray
    nodata: np.ndarray
    cell_size: Tuple[float, float]
    crs: str


def embedded_dem_path() -> Path:
    """Path of the embedded Minnesota 1 m LiDAR DEM (see data/SOURCES.md)."""
    return Path(str(resources.files("offroad") / "data" / "minnesota_lidar_1m.tif"))


def read_projected_dem(path) -> DemoDem:
    """Band 1 of a north-up raster in a projected CRS with metre units, via rasterio.

    Nodata cells come back in ``nodata`` (and as NaN in ``elevation``). Geographic
    grids, feet, ASCII grids and LiDAR are beyond this reader.
    """
    import rasterio

    path = Path(path)
    with rasterio.open(path) as ds:
        if ds.crs is None:
            raise ValueError(f"{path}: the raster has no CRS; cell sizes in metres cannot be known")
        if not ds.crs.is_projected:
            raise ValueError(f"{path}: CRS {ds.crs} is not projected; this reader needs metre cells")
        t = ds.transform
        if t.b != 0 or t.d != 0 or t.e >= 0:
            raise ValueError(f"{path}: the raster is rotated or not north-up (transform {tuple(t)[:6]})")
        unit, metres = ds.crs.linear_units_factor
        if metres != 1.0:
            raise ValueError(f"{path}: CRS unit is {unit!r}; this reader needs metres")
        band = ds.read(1, masked=True)
        crs = ds.crs.to_string()
    nodata = np.ma.getmaskarray(band)
    z = band.astype(np.float64).filled(np.nan)  # integer DEMs too
    nodata |= ~np.isfinite(z)
    z[nodata] = np.nan
    return DemoDem(path, z, nodata, (abs(t.a), abs(t.e)), crs)


def run_demo(dem_path=None) -> dict:
    """Plan the study's six routes; returns a JSON-ready dict with the table rows."""
    dem = read_projected_dem(dem_path or embedded_dem_path())
    rows: List[dict] = []
    timings = {}
    for condition, limit in CONDITIONS.items():
        for name, goal in DEMO_GOALS.items():
            t0 = time.perf_counter()
            sol = solve_grid(dem.elevation, dem.cell_size, goal, slope_limit=limit, obstacles=dem.nodata)
            timings[f"{condition}/{name}"] = time.perf_counter() - t0
            route = sol.route(DEMO_START)
            row = {"condition": condition, "path": name, "start": list(DEMO_START), "goal": list(goal)}
            row.update(route.to_dict())
            row.update(alpha_m=sol.alpha_m, alpha_d=sol.alpha_d, iterations=sol.iterations)
            rows.append(row)
    return {
        "dem": str(dem.path.name),
        "crs": dem.crs,
        "shape": list(dem.elevation.shape),
        "cell_size_m": list(dem.cell_size),
        "slope_limits": {k: {"tan": v, "deg": math.degrees(math.atan(v))} for k, v in CONDITIONS.items()},
        "routes": rows,
        "solve_seconds": timings,
    }


def format_route_table(result: dict) -> str:
    """The paper's Table I for the demo routes, as a Markdown table."""
    paths = list(dict.fromkeys(r["path"] for r in result["routes"]))
    by = {(r["condition"], r["path"]): r for r in result["routes"]}
    head = "| Path | " + " | ".join(
        f"{c} D (m) | {c} mean slope (deg) | {c} max slope (deg)" for c in CONDITIONS
    ) + " |"
    lines = [head, "|" + "---|" * (1 + 3 * len(CONDITIONS))]
    for p in paths:
        cells = []
        for c in CONDITIONS:
            r = by[(c, p)]
            if r["reachable"]:
                cells += [f"{r['length_m']:.2f}", f"{r['mean_slope_deg']:.2f}", f"{r['max_slope_deg']:.2f}"]
            else:
                cells += ["N/A", "N/A", "N/A"]
        lines.append(f"| {p} | " + " | ".join(cells) + " |")
    notes = [f"- {r['condition']} {r['path']}: {r['reason']}" for r in result["routes"] if not r["reachable"]]
    return "\n".join(lines + ([""] + notes if notes else []))
