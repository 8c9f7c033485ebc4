"""Ingestion benchmark and check: grid the Autzen LiDAR tile and load every file of the shared data.

Usage (from the repository root, after ``make install``)::

    .venv/bin/python bench/bench_ingest.py [--data ../shared/data] [--repeat 5] [--out FILE]

Prints a JSON report: for the 110,000-point Autzen tile at 1 m the median time
of ``load_terrain`` in this process (imports and the CRS database warmed by a
first call, which is timed on its own as ``first_call_s``) and, for every file
under ``terrain/``, ``lidar/`` and ``weather/``, what it loaded as (or the error).
Exit code 1 if a file fails to load, 2 if the data folder is missing.
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
import warnings
from pathlib import Path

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


def main(argv=None) -> int:
    here = Path(__file__).resolve().parent
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", type=Path, default=here.parent.parent / "shared" / "data")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--resolution", type=float, default=1.0)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    if not args.data.is_dir():
        print(f"bench_ingest: no data folder at {args.data}", file=sys.stderr)
        return 2
    autzen = args.data / "lidar" / "autzen_eugene_or.laz"
    t0 = time.perf_counter()
    import offroad

    t = offroad.load_terrain(autzen, resolution=args.resolution)
    first = time.perf_counter() - t0
    times = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        t = offroad.load_terrain(autzen, resolution=args.resolution)
        times.append(time.perf_counter() - t0)
    report = {
        "autzen": {
            "points": t.info["points"], "resolution_m": args.resolution, "shape": list(t.shape),
            "first_call_s": round(first, 4), "median_s": round(statistics.median(times), 4),
            "min_s": round(min(times), 4), "repeat": args.repeat,
            "filled_fraction": t.info["filled_fraction"], "target_s": 1.0,
            "met": statistics.median(times) < 1.0,
        },
        "files": load_all(args.data),
    }
    text = json.dumps(report, indent=1)
    print(text)
    if args.out:
        from _common import write_report

        write_report(args.out, text)
    a = report["autzen"]
    print(f"autzen {a['points']} points -> {a['shape'][0]} x {a['shape'][1]} at {a['resolution_m']} m: "
          f"median {a['median_s']:.3f} s (first call {a['first_call_s']:.3f} s), target < 1 s: "
          f"{'MET' if a['met'] else 'NOT met'}", file=sys.stderr)
    bad = [k for k, v in report["files"].items() if not v["ok"]]
    for k in bad:
        print(f"  FAILED {k}: {report['files'][k]['error']}", file=sys.stderr)
    print(f"  {len(report['files']) - len(bad)} of {len(report['files'])} files loaded", file=sys.stderr)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
