"""Ingestion benchmark and check: grid a synthetic 10-million-point tile, the Autzen LiDAR tile, and load the shared data.

Usage (from the repository root, after ``make install``)::

    .venv/bin/python bench/bench_ingest.py [--data ../shared/data] [--repeat 5] [--out FILE]
    .venv/bin/python bench/bench_ingest.py --synthetic-only [--points 10000000] [--large] [--baseline PYTHONPATH]

See bench/README.md for what the synthetic tile holds and the figures measured.

Prints a JSON report with three parts:

- ``synthetic``: a LAZ tile generated into a temporary folder (``--points``
  points, 10 million by default, over 2 x 2 km: a ground surface of waves,
  ground, vegetation, buildings, water and noise classes, and 13 % of the 1 m
  cells without a ground point; ``tile`` gives its relief, slopes and holes)
  gridded with ``load_terrain(path, resolution=1.0)`` in a fresh child process
  each, timing the call (and its stages: reading, binning, hole filling) and
  reading the child's peak RSS (``VmHWM``; ``ru_maxrss`` too); ``--large``
  adds a 30-million-point tile; ``--baseline PATH`` runs the same children
  with ``PYTHONPATH=PATH`` too (another checkout's ``python/``) and compares
  the DEMs. Target: 10 million points in under 10 s and 2 GiB.
- ``autzen``: for the 110,000-point Autzen tile at 1 m the median time of
  ``load_terrain`` in this process (imports and the CRS database warmed by a
  first call, which is timed on its own as ``first_call_s``);
- ``files``: for every file under ``terrain/``, ``lidar/`` and ``weather/``,
  what it loaded as (or the error).

Exit code 1 if a file fails to load or a synthetic child fails (or times
out), 2 if the data folder is missing (unless ``--synthetic-only``).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path
from typing import Optional

import numpy as np

# Files that need an argument the file cannot give: the CRS of rasters without one.
NEEDS = {
    "boulder_co_srtm3.asc": {"crs": "EPSG:4326"},  # SRTM in WGS84 lon/lat, no .prj
    "st_helens_wa_10m.asc": {"crs": "local"},  # projected metres, CRS not given
}


def load_all(data: Path) -> dict:
    import offroad

    out = {}
    for sub in ("terrain", "lidar"):
        for path in sorted((data / sub).iterdir()):
            kw = NEEDS.get(path.name, {})
            t0 = time.perf_counter()
            try:
                with warnings.catch_warnings(record=True) as caught:
                    warnings.simplefilter("always")
                    t = offroad.load_terrain(path, **kw)
                s = t.summary()
                out[f"{sub}/{path.name}"] = {
                    "ok": True, "seconds": round(time.perf_counter() - t0, 4), "args": kw, "shape": s["shape"],
                    "cell_size_m": s["cell_size_m"], "crs": s["crs"], "elevation_m": s["elevation_m"],
                    "obstacles": s["obstacles"], "warnings": [str(w.message) for w in caught],
                }
            except ValueError as exc:
                out[f"{sub}/{path.name}"] = {"ok": False, "error": str(exc)}
    weather = data / "weather"
    if weather.is_dir():
        for path in sorted(weather.iterdir()):
            t0 = time.perf_counter()
            try:
                rec = offroad.load_weather(path)
                s = rec.summary()
                out[f"weather/{path.name}"] = {"ok": True, "seconds": round(time.perf_counter() - t0, 4), **s}
            except ValueError as exc:
                out[f"weather/{path.name}"] = {"ok": False, "error": str(exc)}
    return out


# --- the synthetic tile ---------------------------------------------------------------------------------
SYN_SIZE_M = 2000  # the tile is SYN_SIZE_M x SYN_SIZE_M metres, 1 m cells on integer coordinates
SYN_X0, SYN_Y0 = 500_000.0, 4_870_000.0  # UTM zone 10N (EPSG:6339), near lon -123, lat 44
SYN_CRS = "EPSG:6339"
# Shares of the points by class (the rest are ground, class 2).
SYN_SHARES = {3: 0.06, 4: 0.07, 5: 0.14, 6: 0.10, 9: 0.06, 1: 0.02, 7: 0.004, 18: 0.004}
#: Changes whenever make_tile would write another tile for the same arguments: a kept tile (--keep-tiles)
#: is reused only when its metadata has this version, the seed, the points and the size asked for.
SYN_VERSION = 3
SYN_SEED = 1
SMALL_HOLE = 8  # offroad.terrain.lidar.SMALL_HOLE: the hole components filled from per-shape tables


def ground_z(x, y):
    """The synthetic ground in metres at map offsets x, y (metres from the tile's south-west corner)."""
    tau = 2 * np.pi
    return (300.0 + 45.0 * np.sin(tau * x / 1700 + 0.3) * np.cos(tau * y / 1300 - 0.5)
            + 14.0 * np.sin(tau * (x + 0.6 * y) / 520) + 5.0 * np.cos(tau * (0.8 * x - y) / 210)
            + 1.2 * np.sin(tau * x / 37) * np.sin(tau * y / 53))


def _hole_masks(rng, n: int):
    """Per 1 m cell (row 0 south here): building, water and gap masks, about 13 % of the cells in all."""
    r, c = np.mgrid[0:n, 0:n]
    yc, xc = r + 0.5, c + 0.5
    building = np.zeros((n, n), dtype=bool)
    k_ = n / 2000  # the layout scales with the tile
    for _ in range(max(int(420 * k_ * k_), 1)):  # rotated rectangles, 8-30 m a side
        cx, cy = rng.uniform(20, n - 20, 2)
        a, b = rng.uniform(4, 15, 2)
        th = rng.uniform(0, np.pi)
        k = int(math.ceil(math.hypot(a, b))) + 1
        r0, r1, c0, c1 = max(int(cy) - k, 0), min(int(cy) + k, n), max(int(cx) - k, 0), min(int(cx) + k, n)
        dx, dy = xc[r0:r1, c0:c1] - cx, yc[r0:r1, c0:c1] - cy
        u, v = dx * np.cos(th) + dy * np.sin(th), -dx * np.sin(th) + dy * np.cos(th)
        building[r0:r1, c0:c1] |= (np.abs(u) <= a) & (np.abs(v) <= b)
    lake = ((xc - 0.3 * n) / (170 * k_)) ** 2 + ((yc - 0.65 * n) / (105 * k_)) ** 2 <= 1
    river = np.abs(yc - (0.25 * n + 60 * k_ * np.sin(2 * np.pi * xc / (700 * k_)))) <= 6
    water = (lake | river) & ~building
    # Occlusion shadows (small blobs) and isolated empty cells (low point density) up to 13 % in all.
    gaps = np.zeros((n, n), dtype=bool)
    centres = rng.integers(0, n, size=(int(0.0012 * n * n), 2))
    radius = rng.uniform(0.8, 3.5, len(centres))
    for (cy, cx), rad in zip(centres, radius):
        k = int(rad) + 1
        r0, r1, c0, c1 = max(cy - k, 0), min(cy + k + 1, n), max(cx - k, 0), min(cx + k + 1, n)
        gaps[r0:r1, c0:c1] |= (r[r0:r1, c0:c1] - cy) ** 2 + (c[r0:r1, c0:c1] - cx) ** 2 <= rad ** 2
    taken = (building | water | gaps).mean()
    p_single = max(0.13 - taken, 0.0) / max(1 - taken, 1e-9)
    gaps |= rng.random((n, n)) < p_single
    gaps &= ~(building | water)
    return building, water, gaps


def _forest(n: int):
    r, c = np.mgrid[0:n, 0:n]
    f = np.sin(2 * np.pi * c / 610 + 1.0) * np.cos(2 * np.pi * r / 430) + 0.5 * np.sin(2 * np.pi * (c + r) / 170)
    return f > 0.35


def ground_stats(n: int) -> dict:
    """Relief and slopes of ``ground_z`` at the centres of the tile's 1 m cells."""
    c = np.arange(n) + 0.5
    z = ground_z(c[None, :], c[:, None])
    gy, gx = np.gradient(z)  # m per m: 1 m cells
    slope = np.hypot(gx, gy)
    return {"relief_m": round(float(z.max() - z.min()), 1), "max_slope": round(float(slope.max()), 3),
            "share_under_50_percent": round(float((slope < 0.5).mean()), 4)}


def hole_stats(ground: np.ndarray) -> dict:
    """The cells without a ground point as offroad's hole filling sees them: 4-connected components of up to
    SMALL_HOLE cells off the edge (per-shape tables), the others (triangulated on their rings)."""
    from scipy import ndimage

    holes = ~ground
    labels, k = ndimage.label(holes)
    size = np.bincount(labels.ravel(), minlength=k + 1)
    size[0] = 0
    boxes = ndimage.find_objects(labels)
    rows, cols = ground.shape
    edge = np.zeros(k + 1, dtype=bool)
    edge[1:] = [b[0].start == 0 or b[1].start == 0 or b[0].stop == rows or b[1].stop == cols for b in boxes]
    small = (size <= SMALL_HOLE) & ~edge
    small[0] = False
    large_cells = holes & ~small[labels]
    ring = np.zeros_like(holes)
    ring[1:, :] |= large_cells[:-1, :]
    ring[:-1, :] |= large_cells[1:, :]
    ring[:, 1:] |= large_cells[:, :-1]
    ring[:, :-1] |= large_cells[:, 1:]
    ring &= ground
    return {"cells": int(holes.sum()), "components": int(k),
            "cells_in_small_holes": int(holes[small[labels]].sum()) if small.any() else 0,
            "single_cell_holes": int((size == 1).sum()),
            "cells_in_large_holes": int(large_cells.sum()), "ring_cells_of_large_holes": int(ring.sum()),
            "largest_hole_cells": int(size.max()) if k else 0}


def make_tile(path: Path, points: int, size_m: int = SYN_SIZE_M, seed: int = SYN_SEED) -> dict:
    """Writes the synthetic LAZ tile to ``path`` and, next to it, the mask of the cells holding a ground point
    (``mask_path(path)``, row 0 south); returns what was generated (version, seed, cells per kind, point
    counts, the ground's relief and slopes, the holes)."""
    import laspy
    import pyproj

    rng = np.random.default_rng(seed)
    n = size_m
    building, water, gaps = _hole_masks(rng, n)
    forest = _forest(n) & ~building & ~water
    ground_cells = np.flatnonzero(~(building | water | gaps))
    counts = {k: int(round(v * points)) for k, v in SYN_SHARES.items()}
    counts[2] = points - sum(counts.values())
    if counts[2] < len(ground_cells):
        raise SystemExit(f"bench_ingest: {points} points are too few for the synthetic tile "
                         f"(at least {min_points(len(ground_cells))})")
    np.save(mask_path(path), ~(building | water | gaps))
    xs, ys, zs, cl = [], [], [], []
    scale = 0.01

    def put(cells, z_of, code):
        # Raw LAS integers (units of 1 cm from the tile's corner), every point inside its 1 m cell as the DEM
        # bins it: cells hold their west edge (x from cc + 0.00 to cc + 0.99) and a point on a row edge goes to
        # the row south of it, so y stays off the edges (rr + 0.01 to rr + 0.99)
        rr, cc = np.divmod(np.asarray(cells), n)
        xi = (cc * 100 + rng.integers(0, 100, len(cc))).astype(np.int32)
        yi = (rr * 100 + rng.integers(1, 100, len(rr))).astype(np.int32)
        z = z_of(xi * scale, yi * scale)
        xs.append(xi), ys.append(yi), zs.append(np.round(z / scale).astype(np.int32))
        cl.append(np.full(len(cc), code, np.uint8))

    def pick(mask, k):
        idx = np.flatnonzero(mask)
        return idx[rng.integers(0, len(idx), k)]

    def above(lo, hi):
        return lambda x, y: ground_z(x, y) + rng.uniform(lo, hi, len(x))

    # ground: one point in every ground cell, the rest at random over the ground cells
    extra = ground_cells[rng.integers(0, len(ground_cells), counts[2] - len(ground_cells))]
    put(np.concatenate([ground_cells, extra]), ground_z, 2)
    del extra
    for code, (lo, hi) in {3: (0.05, 0.5), 4: (0.5, 2.0), 5: (2.0, 25.0)}.items():  # low, medium, high vegetation
        put(pick(forest, counts[code]), above(lo, hi), code)
    put(pick(building, counts[6]), above(4.0, 12.0), 6)  # roofs
    put(pick(water, counts[9]), lambda x, y: ground_z(x, y) - 0.4, 9)
    put(pick(~(building | water), counts[1]), above(0.0, 3.0), 1)
    everywhere = np.ones((n, n), bool)
    put(pick(everywhere, counts[7]), above(-40.0, -3.0), 7)  # low noise
    put(pick(everywhere, counts[18]), above(60.0, 400.0), 18)  # high noise (birds, clouds)
    xi, yi, zi, cls = (np.concatenate(a) for a in (xs, ys, zs, cl))
    del xs, ys, zs, cl
    xi_strip = xi // 25_000  # flight lines: 250 m strips, points along each strip
    order = np.lexsort((yi, xi_strip))
    header = laspy.LasHeader(point_format=6, version="1.4")
    header.scales = np.array([scale, scale, scale])
    header.offsets = np.array([SYN_X0, SYN_Y0, 0.0])
    header.add_crs(pyproj.CRS.from_user_input(SYN_CRS))
    las = laspy.LasData(header)
    las.X, las.Y, las.Z = xi[order], yi[order], zi[order]
    las.classification = cls[order]
    las.return_number = np.ones(len(order), np.uint8)
    las.number_of_returns = np.ones(len(order), np.uint8)
    # what a real tile carries besides: a GPS time rising along the flight lines, an intensity per return
    las.gps_time = 3.0e8 + np.arange(len(order)) * 2e-6 + rng.random(len(order)) * 1e-6
    las.intensity = np.clip(rng.normal(1200, 400, len(order)), 0, 65535).astype(np.uint16)
    las.point_source_id = (1 + xi_strip[order]).astype(np.uint16)
    del xi, yi, zi, cls, order, xi_strip
    las.update_header()
    las.write(path)
    ground = ~(building | water | gaps)
    return {
        "version": SYN_VERSION, "seed": seed,
        "points": points, "size_m": [n, n], "crs": SYN_CRS, "file_mib": round(path.stat().st_size / 2 ** 20, 1),
        "min_points": min_points(int(ground.sum())),
        "points_per_class": {str(k): v for k, v in sorted(counts.items())},
        "cells_without_ground": {"building": float(building.mean()), "water": float(water.mean()),
                                 "gaps": float(gaps.mean()), "all": float((building | water | gaps).mean())},
        "buildings": int(max(int(420 * (n / 2000) ** 2), 1)),
        "ground": ground_stats(n), "holes": hole_stats(ground),
    }


def min_points(ground_cells: int) -> int:
    """The fewest points that give every ground cell its ground point (the ground's share is what the other
    classes leave)."""
    return int(math.ceil(ground_cells / (1 - sum(SYN_SHARES.values()))))


def mask_path(tile: Path) -> Path:
    return tile.with_suffix(".ground.npy")


CHILD = r"""
import json, resource, sys, time, warnings
t0 = time.perf_counter()
import numpy as np
import offroad
import offroad.terrain.lidar as lidar
t1 = time.perf_counter()
rss_import = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
stages = {}
def timed(name):  # the stages of grid_lidar, timed around the module's own functions
    f = getattr(lidar, name, None)
    if f is None:
        return
    def g(*args, **kw):
        s = time.perf_counter()
        try:
            return f(*args, **kw)
        finally:
            stages[name.strip("_")] = round(stages.get(name.strip("_"), 0.0) + time.perf_counter() - s, 3)
    setattr(lidar, name, g)
for name in ("_read_cloud", "_bin", "_fill"):
    timed(name)
with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    t = offroad.load_terrain(sys.argv[1], resolution=1.0)
t2 = time.perf_counter()
hwm = None
with open("/proc/self/status") as f:
    for line in f:
        if line.startswith("VmHWM:"):
            hwm = int(line.split()[1])
np.save(sys.argv[2], t.elevation)
print(json.dumps({
    "load_terrain_s": round(t2 - t1, 3), "import_s": round(t1 - t0, 3),
    "stages_s": dict(stages, other=round(t2 - t1 - sum(stages.values()), 3)),
    "ru_maxrss_kib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, "vmhwm_kib": hwm,
    "ru_maxrss_after_import_kib": rss_import, "shape": list(t.shape), "origin": list(t.origin),
    "measured_fraction": t.info.get("measured_fraction"), "filled_fraction": t.info.get("filled_fraction"),
    "obstacles": t.obstacle_counts(), "offroad": offroad.__file__,
}))
"""


def _child(tile: Path, pythonpath: Path, out: Path, timeout: float) -> dict:
    env = dict(os.environ, PYTHONPATH=str(pythonpath))
    t0 = time.perf_counter()
    try:
        proc = subprocess.run([sys.executable, "-c", CHILD, str(tile), str(out)], env=env, capture_output=True,
                              text=True, timeout=timeout)
    except subprocess.TimeoutExpired:  # killed by subprocess.run: a failed run, not a failed benchmark
        return {"ok": False, "error": [f"timed out after {timeout:g} s (--timeout)"], "wall_s": round(timeout, 2)}
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        return {"ok": False, "error": proc.stderr.strip().splitlines()[-1:] or [f"exit {proc.returncode}"],
                "wall_s": round(wall, 2)}
    res = json.loads(proc.stdout.strip().splitlines()[-1])
    # VmHWM: the child's own high-water mark (exec starts a new address space); ru_maxrss can carry over the
    # parent's size at fork, so it is the floor-inflated cross-check (the parent is kept small for it)
    peak = res["vmhwm_kib"] if res["vmhwm_kib"] is not None else res["ru_maxrss_kib"]
    res.update(ok=True, wall_s=round(wall, 2), peak_rss_kib=peak, peak_rss_gib=round(peak / 2 ** 20, 3))
    return res


def _accuracy(dem: np.ndarray, origin, measured: np.ndarray) -> dict:
    """The DEM against the analytic ground at the cell centres, over measured and filled cells."""
    rows, cols = dem.shape
    x = origin[0] - SYN_X0 + np.arange(cols)
    y = origin[1] - SYN_Y0 - np.arange(rows)
    truth = ground_z(x[None, :], y[:, None])
    err = dem - truth
    out = {}
    for name, mask in (("measured", measured & np.isfinite(dem)), ("filled", ~measured & np.isfinite(dem))):
        e = err[mask]
        out[name] = {"cells": int(mask.sum()), "rms_m": float(np.sqrt(np.mean(e ** 2))) if e.size else None,
                     "max_abs_m": float(np.abs(e).max()) if e.size else None}
    return out


def synthetic(points_list, size_m: int, baseline: Optional[Path], keep: Optional[Path], timeout: float) -> dict:
    here = Path(__file__).resolve().parent.parent / "python"
    report = {}
    with tempfile.TemporaryDirectory(prefix="bench_ingest_") as tmp:
        folder = keep or Path(tmp)
        folder.mkdir(parents=True, exist_ok=True)
        for points in points_list:
            tile = folder / f"synthetic_{points}_{size_m}m.laz"
            t0 = time.perf_counter()
            meta_path = tile.with_suffix(".json")
            meta = _kept_tile(tile, points, size_m)
            if meta is not None:
                meta["reused"] = str(tile)
            else:
                # in a child of its own: the generator's arrays never enlarge this process, which forks the others
                try:
                    subprocess.run([sys.executable, __file__, "--make-tile", str(tile), "--points", str(points),
                                    "--size-m", str(size_m)], check=True, timeout=timeout)
                except (subprocess.CalledProcessError, subprocess.TimeoutExpired) as exc:
                    report[f"{points}_points"] = {"tile": None, "runs": {"generator": {"ok": False, "error": [str(exc)]}}}
                    continue
                meta = json.loads(meta_path.read_text())
                meta["generate_s"] = round(time.perf_counter() - t0, 1)
            runs = {}
            dems = {}
            for name, pp in (("this", here), ("baseline", baseline)):
                if pp is not None:
                    runs[name] = _child(tile, pp, Path(tmp) / f"{name}_{points}.npy", timeout)
                    runs[name]["pythonpath"] = str(pp)
            for name, run in runs.items():  # read back once every child has run (they fork from a small parent)
                npy = Path(tmp) / f"{name}_{points}.npy"
                if run["ok"]:
                    dems[name] = (np.load(npy), run["origin"])
                    npy.unlink()
            entry = {"tile": meta, "runs": runs}
            ground = np.load(mask_path(tile))
            for name, (dem, origin) in dems.items():  # against the generator's ground surface
                entry[f"accuracy_{name}"] = _accuracy(dem, origin, _measured_mask(ground, dem.shape, origin))
            if len(dems) == 2:
                (a, oa), (b, ob) = dems["this"], dems["baseline"]
                same = a.shape == b.shape and oa == ob
                cmp = {"same_grid": same}
                if same:
                    both = np.isfinite(a) & np.isfinite(b)
                    diff = np.abs(a[both] - b[both])
                    cmp.update(max_abs_diff_m=float(diff.max()) if both.any() else None,
                               rms_diff_m=float(np.sqrt(np.mean(diff ** 2))) if both.any() else None,
                               cells_differing_over_1mm=int((diff > 1e-3).sum()),
                               finite_only_in_this=int((np.isfinite(a) & ~np.isfinite(b)).sum()),
                               finite_only_in_baseline=int((~np.isfinite(a) & np.isfinite(b)).sum()))
                entry["this_vs_baseline"] = cmp
                rt, rb = runs["this"], runs["baseline"]
                entry["speedup"] = round(rb["load_terrain_s"] / rt["load_terrain_s"], 2)
                entry["memory_ratio"] = round(rb["peak_rss_kib"] / rt["peak_rss_kib"], 2)
            if runs.get("this", {}).get("ok"):
                r = runs["this"]
                entry["target"] = {"seconds": 10.0, "peak_rss_gib": 2.0, "applies": points == 10_000_000 and size_m == SYN_SIZE_M,
                                   "met": r["load_terrain_s"] < 10.0 and r["peak_rss_gib"] < 2.0}
            report[f"{points}_points"] = entry
    return report


def _kept_tile(tile: Path, points: int, size_m: int) -> Optional[dict]:
    """The metadata of a tile kept by an earlier run, if it is the tile this generator would write now."""
    meta_path = tile.with_suffix(".json")
    if not (tile.exists() and meta_path.exists() and mask_path(tile).exists()):
        return None
    try:
        meta = json.loads(meta_path.read_text())
    except ValueError:
        return None
    want = {"version": SYN_VERSION, "seed": SYN_SEED, "points": points, "size_m": [size_m, size_m]}
    return meta if all(meta.get(k) == v for k, v in want.items()) else None


def _measured_mask(ground: np.ndarray, shape, origin) -> np.ndarray:
    """Which cells of the DEM hold a ground point in the synthetic tile (``ground``: the generator's mask, row 0
    south; generator row rr holds y in [rr, rr + 1) m from the south edge)."""
    n = ground.shape[0]
    rows, cols = shape
    top = int(round(origin[1] + 0.5 - SYN_Y0))  # DEM row i holds y in [top - i - 1, top - i)
    left = int(round(origin[0] - 0.5 - SYN_X0))
    rr = top - 1 - np.arange(rows)[:, None]
    cc = left + np.arange(cols)[None, :]
    inside = (rr >= 0) & (rr < n) & (cc >= 0) & (cc < n)
    return inside & ground[np.clip(rr, 0, n - 1), np.clip(cc, 0, n - 1)]


def autzen(data: Path, resolution: float, repeat: int) -> dict:
    path = data / "lidar" / "autzen_eugene_or.laz"
    t0 = time.perf_counter()
    import offroad

    t = offroad.load_terrain(path, resolution=resolution)
    first = time.perf_counter() - t0
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        t = offroad.load_terrain(path, resolution=resolution)
        times.append(time.perf_counter() - t0)
    return {
        "points": t.info["points"], "resolution_m": resolution, "shape": list(t.shape),
        "first_call_s": round(first, 4), "median_s": round(statistics.median(times), 4),
        "min_s": round(min(times), 4), "repeat": repeat,
        "filled_fraction": t.info["filled_fraction"], "target_s": 1.0,
        "met": statistics.median(times) < 1.0,
    }


def main(argv=None) -> int:
    here = Path(__file__).resolve().parent
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", type=Path, default=here.parent.parent / "shared" / "data")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--resolution", type=float, default=1.0, help="Autzen: the grid spacing in metres")
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--synthetic-only", action="store_true", help="only the synthetic tile (no shared data needed)")
    ap.add_argument("--no-synthetic", action="store_true", help="skip the synthetic tile")
    ap.add_argument("--points", type=int, default=10_000_000, help="points of the synthetic tile (default 10 million)")
    ap.add_argument("--large", action="store_true", help="also a 30-million-point synthetic tile")
    ap.add_argument("--size-m", type=int, default=SYN_SIZE_M, help="side of the synthetic tile in metres (default 2000)")
    ap.add_argument("--baseline", type=Path, default=None,
                    help="also run the synthetic children with PYTHONPATH=BASELINE (e.g. another checkout's python/)")
    ap.add_argument("--keep-tiles", type=Path, default=None,
                    help="write the synthetic tiles to this folder and reuse them on the next run")
    ap.add_argument("--timeout", type=float, default=1800.0, help="seconds allowed to one child")
    ap.add_argument("--make-tile", type=Path, default=None, help=argparse.SUPPRESS)  # the generator's child
    args = ap.parse_args(argv)
    if args.make_tile is not None:
        meta = make_tile(args.make_tile, args.points, args.size_m, seed=SYN_SEED)
        args.make_tile.with_suffix(".json").write_text(json.dumps(meta))
        return 0
    if args.synthetic_only and args.no_synthetic:
        ap.error("--synthetic-only and --no-synthetic exclude each other")
    if not args.synthetic_only and not args.data.is_dir():
        print(f"bench_ingest: no data folder at {args.data}", file=sys.stderr)
        return 2
    report = {}
    failed = []
    if not args.no_synthetic:
        points = [args.points] + ([30_000_000] if args.large and args.points != 30_000_000 else [])
        report["synthetic"] = synthetic(points, args.size_m, args.baseline, args.keep_tiles, args.timeout)
        for key, entry in report["synthetic"].items():
            for name, run in entry["runs"].items():
                if not run["ok"]:
                    failed.append(f"synthetic {key} ({name}): {run['error']}")
    if not args.synthetic_only:
        report["autzen"] = autzen(args.data, args.resolution, args.repeat)
        report["files"] = load_all(args.data)
        failed += [f"{k}: {v['error']}" for k, v in report["files"].items() if not v["ok"]]
    text = json.dumps(report, indent=1)
    print(text)
    if args.out:
        from _common import write_report

        write_report(args.out, text)
    for key, entry in report.get("synthetic", {}).items():
        if entry["tile"] is not None:
            m = entry["tile"]
            print(f"synthetic {key}: tile v{m['version']} seed {m['seed']}, {m['file_mib']} MiB, ground relief "
                  f"{m['ground']['relief_m']} m, slopes up to {m['ground']['max_slope']:.0%}; holes: "
                  f"{m['holes']['cells']:,} cells, {m['holes']['cells_in_large_holes']:,} in holes of more than "
                  f"{SMALL_HOLE} cells or on the edge (rings {m['holes']['ring_cells_of_large_holes']:,}), "
                  f"{m['holes']['cells_in_small_holes']:,} in smaller ones ({m['holes']['single_cell_holes']:,} "
                  f"single cells)", file=sys.stderr)
        for name, run in entry["runs"].items():
            if run["ok"]:
                print(f"synthetic {key} ({name}): load_terrain {run['load_terrain_s']:.2f} s "
                      f"({', '.join(f'{k} {v:.2f}' for k, v in run['stages_s'].items())}), peak RSS "
                      f"{run['peak_rss_gib']:.2f} GiB, {run['shape'][0]} x {run['shape'][1]} cells, filled "
                      f"{run['filled_fraction']:.3f}", file=sys.stderr)
        if "speedup" in entry:
            print(f"  baseline / this: time {entry['speedup']}x, peak RSS {entry['memory_ratio']}x; "
                  f"{entry['this_vs_baseline']}", file=sys.stderr)
        if "target" in entry and entry["target"]["applies"]:
            print(f"  target < 10 s and < 2 GiB: {'MET' if entry['target']['met'] else 'NOT met'}", file=sys.stderr)
    if "autzen" in report:
        a = report["autzen"]
        print(f"autzen {a['points']} points -> {a['shape'][0]} x {a['shape'][1]} at {a['resolution_m']} m: "
              f"median {a['median_s']:.3f} s (first call {a['first_call_s']:.3f} s), target < 1 s: "
              f"{'MET' if a['met'] else 'NOT met'}", file=sys.stderr)
        print(f"  {sum(v['ok'] for v in report['files'].values())} of {len(report['files'])} files loaded",
              file=sys.stderr)
    for f in failed:
        print(f"  FAILED {f}", file=sys.stderr)
    return 1 if failed else 0

if __name__ == "__main__":
    sys.exit(main())
