#!/usr/bin/env python
"""Benchmark offroad's tiled solve (``offroad.solve_tiled``) against the whole-grid solve, and on a grid larger
than this machine's memory.

Terrain: a generated DEM, the same function of (row, col) whatever the window it is read in, with h = 2 m:
rolling hills (200 m over 3-6 km), ridges (15 m over 300-500 m) and ripples (1.5 m over 40 m), and lakes
(nodata) where a slow field passes a threshold (6.2 % of an 8000 x 8000 grid). About 94-99 % of the cells
reach the centre under either limit; under the wet one (tan 2.77 deg) the routes wind round the ridges, so the
values reach a tile through several borders at different times and tiles are solved again more often.

``--sizes N ...`` (default 4000 8000), for each N and each limit, in this one process, one after the other:

  whole     offroad.solve_grid(z, 2.0, goal, slope_limit=..., weights=(alpha_m, alpha_d)) with the default
            threads (the weights of the 'paper' rule, computed once by offroad.cost_weights)
  serial    offroad.solve_tiled(z, goal, ..., tile=--tile, workers=0): the array in memory, every tile in
            this process (the solver's two threads on each tile)
  dask      offroad.solve_tiled(dem.tif, ..., client): the grid written first as a tiled float64 GeoTIFF
            (512 x 512 blocks, DEFLATE) that the workers read window by window, on a LocalCluster of 2 workers
            (one thread each, 127.0.0.1) started once before the first size

  with the goal at the centre cell. Reported: seconds; cell updates per cell (the whole-grid solver's
  cell_updates / cells; the tiled: the sum over its tile solves); tile solves per tile and rounds; the
  workers' peak RSS (getrusage in each task); and whether the values and policy equal the whole grid's
  bit for bit (they must).

``--huge N --dir DIR`` (e.g. 40000): the DEM written as a Cloud Optimized GeoTIFF (float32, DEFLATE, 512 x 512
  blocks, made by GDAL's COG driver (rasterio.shutil.copy) from a tiled GeoTIFF written window by window) in DIR (kept for
  later runs), then solve_tiled on it with the dry limit on a LocalCluster of 2 workers, weights 'paper' (the
  reduction over all tiles), store in DIR, goal at the centre; then the route from the north-west corner
  region. Reported: seconds of each stage, rounds, tile solves, updates per cell, the driver's and the
  workers' peak RSS, the disk used by the COG and the store, and the whole-grid estimate
  (limits.PLAN_BYTES_PER_CELL x cells) against this machine's memory.

``--memory T ...`` (e.g. 512 1024 2048): for each tile side T, in a fresh process with OMP_NUM_THREADS=1, the
  peak RSS (VmHWM, reset through /proc/self/clear_refs once the child has opened its files: a forked child
  inherits its parent's peak) before and after one tile solve read from the generated DEM as a GeoTIFF (3T x 3T,
  written by this process first; the middle tile, a goal at its centre, its halo at +inf), cold (from +inf),
  then warm (from its stored values and policy, with one halo side changed, as a tile solved again starts):
  bytes per cell of the block, (T + 2)^2, over the idle size. offroad.tiled.BYTES_PER_TILE_CELL
  is an upper bound of these.

``--halo N``: the halo's elevations from the client (each tile reads only its own window, aligned with the
  file's blocks) against each tile reading its window with the halo from the file, on the N x N DEM as a
  float64 GeoTIFF, every tile in this process, dry and wet, alternating, 2 runs each: seconds and the ratio of
  the medians.

Usage: python bench/bench_tiled.py [--sizes 4000 8000] [--tile 1024] [--huge 40000 --dir /data/tiled]
       [--memory 512 1024 2048] [--halo 4000] [--json out.json]
"""
from __future__ import annotations

import argparse
import json
import math
import os
import resource
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "bench"))

H = 2.0  # cell size [m]


def dem_window(r0: int, r1: int, c0: int, c1: int) -> np.ndarray:
    """The generated DEM on rows r0..r1-1, cols c0..c1-1 (float64 metres, NaN on lakes)."""
    y = (np.arange(r0, r1, dtype=np.float64) * H)[:, None]
    x = (np.arange(c0, c1, dtype=np.float64) * H)[None, :]
    z = (200.0 * np.sin(x / 3000.0) * np.cos(y / 4500.0) + 80.0 * np.sin((x + 0.6 * y) / 6000.0)
         + 15.0 * np.sin(x / 480.0 + 2.0 * np.sin(y / 700.0)) * np.cos(y / 330.0)
         + 1.5 * np.sin(x / 41.0) * np.sin(y / 37.0) + 500.0)
    lake = np.sin(x / 1700.0 + 1.3) * np.sin(y / 2100.0 + 0.4) + 0.35 * np.sin((x - y) / 900.0)
    z[lake > 0.93] = np.nan
    return z


def _rss_mib() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def run_sizes(sizes, tile: int, out: dict) -> None:
    import offroad
    from offroad.base.cluster import local_cluster

    client, cluster = local_cluster(2)
    folder = tempfile.mkdtemp(prefix="bench-tiled-")
    try:
        client.run(lambda: __import__("offroad") and None)
        for n in sizes:
            z = dem_window(0, n, 0, n)
            dem = write_geotiff(z, Path(folder) / f"dem_{n}.tif")
            goal = (n // 2, n // 2)
            for cond, limit in (("dry", offroad.DRY_SLOPE_LIMIT), ("wet", offroad.WET_SLOPE_LIMIT)):
                w = offroad.cost_weights(z, H, slope_limit=limit, obstacles=~np.isfinite(z))
                rec = {"n": n, "condition": cond, "tile": tile, "reachable_share": None}
                t0 = time.perf_counter()
                ref = offroad.solve_grid(z, H, goal, slope_limit=limit, obstacles=~np.isfinite(z), weights=w)
                rec["whole_s"] = time.perf_counter() - t0
                rec["whole_updates_per_cell"] = ref.cell_updates / z.size
                rec["reachable_share"] = float(np.isfinite(ref.values).mean())
                for mode, src, kw in (("serial", z, {"workers": 0, "cell_size": H}), ("dask", dem, {"client": client})):
                    t0 = time.perf_counter()
                    with offroad.solve_tiled(src, goal, limit, weights=w, tile=tile, **kw) as s:
                        rec[f"{mode}_s"] = time.perf_counter() - t0
                        st = s.stats
                        rec[f"{mode}_tile_solves"] = st["tile_solves"]
                        rec[f"{mode}_tile_solves_per_tile"] = st["tile_solves"] / st["tiles"]
                        rec[f"{mode}_rounds"] = st["rounds"]
                        rec[f"{mode}_updates_per_cell"] = st["updates_per_cell"]
                        rec[f"{mode}_peak_rss_mib"] = st["peak_worker_rss_mib"]
                        rec[f"{mode}_equal"] = bool(np.array_equal(s.values(), ref.values)
                                                    and np.array_equal(s.policy(), ref.policy))
                rec["tiles"] = st["tiles"]
                rec["dask_vs_whole"] = rec["dask_s"] / rec["whole_s"]
                rec["serial_vs_whole"] = rec["serial_s"] / rec["whole_s"]
                print(json.dumps(rec), flush=True)
                out.setdefault("sizes", []).append(rec)
                del ref
    finally:
        client.close()
        cluster.close()
        shutil.rmtree(folder, ignore_errors=True)


def write_geotiff(z: np.ndarray, path: Path) -> Path:
    """z as a tiled float64 GeoTIFF (512 x 512 blocks, DEFLATE), NaN as nodata: the out-of-core runs' input."""
    import rasterio
    from affine import Affine

    with rasterio.open(path, "w", driver="GTiff", height=z.shape[0], width=z.shape[1], count=1, dtype="float64",
                       nodata=-9999.0, crs="EPSG:32615", transform=Affine(H, 0.0, 500000.0, 0.0, -H, 4500000.0),
                       tiled=True, blockxsize=512, blockysize=512, compress="deflate") as ds:
        ds.write(np.where(np.isfinite(z), z, -9999.0), 1)
    return path


def write_cog(n: int, d: Path) -> Path:
    """The generated DEM of n x n cells as a COG in d (made once; kept)."""
    import rasterio
    from affine import Affine
    from rasterio.windows import Window

    cog = d / f"dem_{n}.tif"
    if cog.exists():
        return cog
    raw = d / f"dem_{n}_tiled.tif"
    prof = {"driver": "GTiff", "height": n, "width": n, "count": 1, "dtype": "float32", "nodata": -9999.0,
            "crs": "EPSG:32615", "transform": Affine(H, 0.0, 500000.0, 0.0, -H, 4500000.0), "tiled": True,
            "blockxsize": 512, "blockysize": 512, "compress": "deflate", "predictor": 3, "BIGTIFF": "YES"}
    t0 = time.perf_counter()
    with rasterio.open(raw, "w", **prof) as ds:
        step = 2048
        for r0 in range(0, n, step):
            r1 = min(n, r0 + step)
            z = dem_window(r0, r1, 0, n)
            ds.write(np.where(np.isfinite(z), z, -9999.0).astype(np.float32), 1, window=Window(0, r0, n, r1 - r0))
    t1 = time.perf_counter()
    from rasterio.shutil import copy as rio_copy

    # GDAL's COG driver (in rasterio's GDAL), as gdal_translate -of COG would run it
    rio_copy(str(raw), str(cog) + ".part", driver="COG", COMPRESS="DEFLATE", PREDICTOR="YES", BLOCKSIZE=512,
             BIGTIFF="YES", NUM_THREADS=2, OVERVIEWS="NONE")
    os.replace(str(cog) + ".part", cog)
    raw.unlink()
    print(json.dumps({"cog": str(cog), "write_s": t1 - t0, "cog_s": time.perf_counter() - t1,
                      "cog_bytes": cog.stat().st_size}), flush=True)
    return cog


def run_huge(n: int, d: Path, tile: int, out: dict) -> None:
    import offroad
    from offroad.base.cluster import local_cluster
    from offroad.base.limits import PLAN_BYTES_PER_CELL

    d.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    cog = write_cog(n, d)
    rec = {"n": n, "cells": n * n, "tile": tile, "cog_bytes": cog.stat().st_size, "cog_s": time.perf_counter() - t0,
           "whole_grid_estimate_gib": PLAN_BYTES_PER_CELL * n * n / 2 ** 30,
           "machine_memory_gib": os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2 ** 30}
    store = d / f"store_{n}_{tile}"
    if store.exists():
        shutil.rmtree(store)
    client, cluster = local_cluster(2)
    last = [time.perf_counter()]

    def progress(p):
        if time.perf_counter() - last[0] > 30:
            last[0] = time.perf_counter()
            print(json.dumps({"progress": p, "s": round(time.perf_counter() - t0, 1), "rss_mib": _rss_mib()}), flush=True)

    try:
        t0 = time.perf_counter()
        s = offroad.solve_tiled(str(cog), (n // 2, n // 2), offroad.DRY_SLOPE_LIMIT, tile=tile, store=store,
                                client=client, progress=progress)
        rec["solve_s"] = time.perf_counter() - t0
    finally:
        client.close()
        cluster.close()
    st = s.stats
    rec.update({k: st[k] for k in ("tiles", "tiles_solved", "tile_solves", "rounds", "max_solves_per_tile",
                                   "updates_per_cell", "tile_seconds", "peak_worker_rss_mib", "weights_s")})
    rec["alpha"] = [s.alpha_m, s.alpha_d]
    rec["store_bytes"] = s.store.disk_bytes()
    t0 = time.perf_counter()
    start = next((r, c) for r in range(0, n, 97) for c in range(0, n, 97) if math.isfinite(s.value_at((r, c))))
    route = s.route(start)
    rec["route_s"] = time.perf_counter() - t0
    rec["route"] = {"start": list(start), "cells": route.cell_count, "length_m": route.length_m,
                    "cost": route.cost, "value_at_start": s.value_at(start), "max_slope_deg": route.max_slope_deg}
    rec["driver_peak_rss_mib"] = _rss_mib()
    print(json.dumps(rec), flush=True)
    out["huge"] = rec


_MEMORY_CHILD = r"""
import json, sys
from pathlib import Path
import numpy as np
import offroad
from offroad.tiled import RasterSource, TileLayout, TileStore
from offroad.tiled.solve import TileJob, run_tile_job
T, dem, store = int(sys.argv[1]), sys.argv[2], sys.argv[3]
src = RasterSource(dem)
lay = TileLayout(*src.shape, T)
st = TileStore.create(store, lay, {})
src.window(0, 2, 0, 2); st.tile_values((0, 0))
def rss():  # the peak RSS (VmHWM) in bytes
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) * 1024
open("/proc/self/clear_refs", "w").write("5")  # the peak starts here (a forked child inherits its parent's)
base = rss()
inf = np.inf
ring = (np.full(T + 2, inf), np.full(T + 2, inf), np.full(T, inf), np.full(T, inf))
g = np.array([[T // 2 + 1, T // 2 + 1]])
run_tile_job(TileJob(st, (1, 1), ring, g, offroad.DRY_SLOPE_LIMIT, 0.5, 0.5, False), src)
cold = rss()
ring = (np.full(T + 2, 1e6), np.full(T + 2, inf), np.full(T, inf), np.full(T, inf))  # a changed halo
run_tile_job(TileJob(st, (1, 1), ring, g, offroad.DRY_SLOPE_LIMIT, 0.5, 0.5, True), src)
warm = rss()
cells = (T + 2) ** 2
print(json.dumps({"tile": T, "idle_mib": base / 2 ** 20, "peak_mib": warm / 2 ** 20,
                  "cold_bytes_per_cell": (cold - base) / cells, "warm_bytes_per_cell": (warm - base) / cells}))
"""


def run_memory(tiles, out: dict) -> None:
    """Each tile side's memory in a fresh process (the DEM written here first, so that its making is not in the
    child's peak)."""
    import subprocess

    for T in tiles:
        folder = Path(tempfile.mkdtemp(prefix="bench-tiled-memory-"))
        try:
            dem = write_geotiff(dem_window(0, 3 * T, 0, 3 * T), folder / "dem.tif")
            env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONPATH=os.pathsep.join(
                [str(REPO / "python")] + ([os.environ["PYTHONPATH"]] if os.environ.get("PYTHONPATH") else [])))
            p = subprocess.run([sys.executable, "-c", _MEMORY_CHILD, str(T), str(dem), str(folder / "store")],
                               capture_output=True, text=True, env=env, timeout=900, check=True)
        finally:
            shutil.rmtree(folder, ignore_errors=True)
        rec = json.loads(p.stdout.strip().splitlines()[-1])
        print(json.dumps(rec), flush=True)
        out.setdefault("memory", []).append(rec)


def run_halo(n: int, tile: int, out: dict) -> None:
    import offroad
    from offroad.tiled.solve import TileJob

    folder = Path(tempfile.mkdtemp(prefix="bench-tiled-halo-"))
    original = TileJob.__init__

    def from_file(self, *a, **k):  # the tile reads its halo from the file
        original(self, *a, **k)
        object.__setattr__(self, "zring", None)

    try:
        z = dem_window(0, n, 0, n)
        dem = write_geotiff(z, folder / "dem.tif")
        for cond, limit in (("dry", offroad.DRY_SLOPE_LIMIT), ("wet", offroad.WET_SLOPE_LIMIT)):
            w = offroad.cost_weights(z, H, slope_limit=limit, obstacles=~np.isfinite(z))
            times = {"client": [], "file": []}
            for _ in range(2):
                for how in ("client", "file"):
                    TileJob.__init__ = from_file if how == "file" else original
                    t0 = time.perf_counter()
                    with offroad.solve_tiled(str(dem), (n // 2, n // 2), limit, weights=w, tile=tile, workers=0):
                        times[how].append(time.perf_counter() - t0)
            rec = {"n": n, "condition": cond, "tile": tile, "seconds": times,
                   "file_vs_client": float(np.median(times["file"]) / np.median(times["client"]))}
            print(json.dumps(rec), flush=True)
            out.setdefault("halo", []).append(rec)
    finally:
        TileJob.__init__ = original
        shutil.rmtree(folder, ignore_errors=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=int, nargs="*", default=[4000, 8000])
    ap.add_argument("--tile", type=int, default=1024)
    ap.add_argument("--huge", type=int, default=None)
    ap.add_argument("--dir", type=Path, default=None)
    ap.add_argument("--memory", type=int, nargs="*", default=[])
    ap.add_argument("--halo", type=int, default=None)
    ap.add_argument("--json", type=Path, default=None)
    a = ap.parse_args(argv)
    out = {"tile": a.tile}
    if a.huge and a.dir is None:
        ap.error("--huge needs --dir (a folder with room for the COG and the store)")
    # the clusters first: their workers are started from this process and would report its peak RSS as theirs
    # once it had held the --halo grids (the peak is inherited)
    if a.sizes:
        run_sizes(a.sizes, a.tile, out)
    if a.huge:
        run_huge(a.huge, a.dir, a.tile, out)
    if a.memory:
        run_memory(a.memory, out)
    if a.halo:
        run_halo(a.halo, a.tile, out)
    if a.json:
        from _common import write_report

        write_report(a.json, json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
