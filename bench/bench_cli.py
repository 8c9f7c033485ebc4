"""The main job at scale: `offroad plan` on large GeoTIFFs, against the solver alone, in time and memory.

Usage (from the repository root, after ``make install``)::

    .venv/bin/python bench/bench_cli.py [--sizes 2000 4000 8000] [--workdir DIR] [--no-grids] [--out FILE]

For each size n it writes an n x n fractal DEM (2 m cells, UTM 13N, Float32
GeoTIFF; kept in ``--workdir`` and reused), then runs in fresh child processes:

- ``solver``: the DEM read as float64 and one ``offroad.solve_grid`` (dry, goal
  at the centre): the solver's own time and peak RSS (elevation included);
- ``cli``: ``offroad plan DEM --coords cell --start ... --goal ... --goal ...
  --condition both --out DIR --json --quiet`` (two goals, both conditions: four
  solves, eight Cloud Optimized GeoTIFFs, figures, report), timed from outside
  (wall clock, and the child's peak RSS from ``wait4``), with the stages the
  CLI records in ``summary.json`` (seconds, RSS and peak RSS so far).

The figures: ``time_ratio`` = the CLI's wall time / the sum of its four solves
(from its own stage log), ``memory_ratio`` = the CLI's peak RSS / the solver
child's peak RSS. Targets (issue 11), at the largest size: both at most 3.
Prints JSON on stdout and a table on stderr. Exit code 0; 1 if a child fails.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from _common import write_report  # noqa: E402

TARGET = 3.0
H = 2.0

SOLVER_CHILD = r"""
import json, resource, sys, time
import numpy as np, rasterio, offroad
path, n = sys.argv[1], int(sys.argv[2])
t0 = time.perf_counter()
with rasterio.open(path) as ds:
    z = ds.read(1, out_dtype="float64")
t1 = time.perf_counter()
sol = offroad.solve_grid(z, 2.0, (n // 2, n // 2), slope_limit=offroad.DRY_SLOPE_LIMIT)
t2 = time.perf_counter()
reach = float(np.isfinite(sol.values).mean())
print(json.dumps({"read_s": t1 - t0, "solve_s": t2 - t1, "reachable_fraction": reach,
                  "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def make_dem(path: Path, n: int, seed: int = 0) -> None:
    """An n x n fractal terrain (power-law spectrum, RMS slope 4 deg) as a Float32 GeoTIFF, written in strips."""
    import numpy as np
    import rasterio
    from rasterio.transform import from_origin
    from rasterio.windows import Window

    rng = np.random.default_rng(seed)
    kx = np.fft.fftfreq(n)[:, None]
    ky = np.fft.rfftfreq(n)[None, :]
    k = np.hypot(kx, ky)
    k[0, 0] = 1.0
    spec = (rng.normal(size=k.shape) + 1j * rng.normal(size=k.shape)) / k ** 1.6
    del k
    spec[0, 0] = 0.0
    z = np.fft.irfft2(spec, s=(n, n)).astype(np.float32)
    del spec
    gy, gx = np.gradient(z, H)
    scale = np.tan(np.radians(4.0)) / float(np.sqrt(np.mean(gx.astype(np.float64) ** 2 + gy.astype(np.float64) ** 2)))
    del gx, gy
    z *= np.float32(scale)
    z += np.float32(1500.0)
    tmp = path.with_suffix(".part.tif")
    with rasterio.open(tmp, "w", driver="GTiff", width=n, height=n, count=1, dtype="float32", crs="EPSG:32613",
                       transform=from_origin(480000.0, 4450000.0, H, H), tiled=True, blockxsize=512,
                       blockysize=512, compress="deflate", predictor=3, BIGTIFF="IF_SAFER") as ds:
        for r0 in range(0, n, 1024):
            ds.write(z[r0:r0 + 1024], 1, window=Window(0, r0, n, min(1024, n - r0)))
    os.replace(tmp, path)


def run_child(cmd, env) -> dict:
    """Runs cmd; wall time, the child's peak RSS (wait4) and its stdout."""
    t0 = time.perf_counter()
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        p = subprocess.Popen(cmd, stdout=out, stderr=err, env=env)
        _, status, usage = os.wait4(p.pid, 0)
        wall = time.perf_counter() - t0
        p.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        err.seek(0)
        return {"returncode": p.returncode, "wall_s": wall, "peak_rss_mib": usage.ru_maxrss / 1024,
                "stdout": out.read().decode(errors="replace"), "stderr": err.read().decode(errors="replace")}


def bench_size(n: int, work: Path, python: str, no_grids: bool, env) -> dict:
    dem = work / f"fractal_{n}.tif"
    if not dem.exists():
        # in a child, so that this process stays small: a child's peak RSS starts from its parent's at fork
        t0 = time.perf_counter()
        subprocess.run([python, "-c", f"import sys; sys.path.insert(0, {str(Path(__file__).resolve().parent)!r}); "
                        f"import bench_cli; bench_cli.make_dem(__import__('pathlib').Path({str(dem)!r}), {n})"],
                       check=True, env=env)
        print(f"  n={n}: DEM written in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    solver = run_child([python, "-c", SOLVER_CHILD, str(dem), str(n)], env)
    if solver["returncode"] != 0:
        return {"n": n, "error": "solver child failed", "stderr": solver["stderr"][-2000:]}
    solver.update(json.loads(solver.pop("stdout")))
    solver.pop("stderr")
    out = work / f"plan_{n}{'_nogrids' if no_grids else ''}"
    start, g1, g2 = (n // 10, n // 10), (n // 2, n // 2), (9 * n // 10, 4 * n // 5)
    cmd = [python, "-m", "offroad", "plan", str(dem), "--coords", "cell", "--start", f"{start[0]},{start[1]}",
           "--goal", f"{g1[0]},{g1[1]}", "--goal", f"{g2[0]},{g2[1]}", "--condition", "both", "--out", str(out),
           "--json", "--quiet"] + (["--no-grids"] if no_grids else [])
    cli = run_child(cmd, env)
    if cli["returncode"] not in (0, 3):
        return {"n": n, "error": "offroad plan failed", "stderr": cli["stderr"][-2000:]}
    summary = json.loads((out / "summary.json").read_text())
    cli.pop("stdout")
    cli.pop("stderr")
    solves = float(summary["solve_s"])
    stages = [{k: (round(v, 3) if isinstance(v, float) else v) for k, v in s.items()} for s in summary["stages"]]
    return {
        "n": n, "cells": n * n, "solver": {k: round(v, 4) if isinstance(v, float) else v for k, v in solver.items()},
        "cli": {"wall_s": round(cli["wall_s"], 3), "peak_rss_mib": round(cli["peak_rss_mib"], 1),
                "solves_s": round(solves, 3), "stages": stages, "returncode": cli["returncode"],
                "grids": not no_grids},
        "time_ratio": round(cli["wall_s"] / solves, 3),
        "memory_ratio": round(cli["peak_rss_mib"] / solver["peak_rss_mib"], 3),
        "bytes_per_cell": {"solver": round(solver["peak_rss_mib"] * 2 ** 20 / (n * n), 1),
                           "cli": round(cli["peak_rss_mib"] * 2 ** 20 / (n * n), 1)},
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[2000, 4000, 8000])
    ap.add_argument("--workdir", type=Path, default=None, help="where DEMs and results go (default: a temp folder)")
    ap.add_argument("--no-grids", action="store_true", help="run the CLI with --no-grids")
    ap.add_argument("--python", default=sys.executable)
    ap.add_argument("--out", type=Path, default=None, help="also write the JSON report here")
    a = ap.parse_args(argv)
    work = a.workdir or Path(tempfile.mkdtemp(prefix="offroad-bench-cli-"))
    work.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, MPLBACKEND="Agg")
    results = []
    for n in a.sizes:
        r = bench_size(n, work, a.python, a.no_grids, env)
        results.append(r)
        if "error" in r:
            print(f"n={n}: {r['error']}\n{r['stderr']}", file=sys.stderr)
            continue
        print(f"n={n:6d}: solver {r['solver']['solve_s']:7.2f} s {r['solver']['peak_rss_mib']:8.0f} MiB | plan "
              f"{r['cli']['wall_s']:7.2f} s (solves {r['cli']['solves_s']:6.2f} s) {r['cli']['peak_rss_mib']:8.0f} MiB"
              f" | time x{r['time_ratio']:.2f} memory x{r['memory_ratio']:.2f}", file=sys.stderr)
        for s in r["cli"]["stages"]:
            print(f"    {s['stage']:24s} {s['seconds']:7.2f} s  rss {s['rss_mib'] or 0:8.0f} MiB  peak "
                  f"{s['peak_rss_mib'] or 0:8.0f} MiB", file=sys.stderr)
    ok = [r for r in results if "error" not in r]
    largest = max(ok, key=lambda r: r["n"]) if ok else None
    report = {
        "benchmark": "bench_cli", "workdir": str(work), "results": results,
        "targets": None if largest is None else {
            "n": largest["n"],
            "time_ratio": {"value": largest["time_ratio"], "target": TARGET, "met": largest["time_ratio"] <= TARGET},
            "memory_ratio": {"value": largest["memory_ratio"], "target": TARGET,
                             "met": largest["memory_ratio"] <= TARGET},
        },
    }
    text = json.dumps(report, indent=1)
    print(text)
    if a.out:
        write_report(a.out, text)
    return 0 if len(ok) == len(results) else 1


if __name__ == "__main__":
    sys.exit(main())
