"""The ``offroad`` command line."""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import List, Optional

__all__ = ["main"]

EXIT_OK, EXIT_BAD_INPUT = 0, 2


def _demo(args: argparse.Namespace) -> int:
    from .demo import CONDITIONS, DEMO_GOALS, DEMO_START, format_route_table, run_demo

    result = run_demo(args.dem)
    if args.json:
        print(json.dumps(result, indent=1))
        return EXIT_OK
    limits = ", ".join(f"{k} {v['deg']:.2f} deg" for k, v in result["slope_limits"].items())
    print(f"offroad demo: {result['dem']} ({result['crs']}, {result['shape'][0]} x {result['shape'][1]} cells, "
          f"{result['cell_size_m'][0]:g} x {result['cell_size_m'][1]:g} m)")
    print(f"start {DEMO_START}, goals " + ", ".join(f"{k} {v}" for k, v in DEMO_GOALS.items()) + f"; limits {limits}")
    print()
    print(format_route_table(result))
    total = sum(result["solve_seconds"].values())
    print(f"\n{len(result['routes'])} value-iteration solves in {total:.3f} s")
    return EXIT_OK


_LIDAR = (".las", ".laz")
_WEATHER = (".csv", ".dly")


def _kind(path: str, forced: Optional[str]) -> str:
    """'lidar', 'weather' or 'raster', from --kind or the file name."""
    if forced:
        return forced
    suffix = Path(path).suffix.lower()
    return "lidar" if suffix in _LIDAR else "weather" if suffix in _WEATHER else "raster"


def _print_mapping(d: dict, indent: str = "") -> None:
    for k, v in d.items():
        if isinstance(v, dict) and v:
            print(f"{indent}{k}:")
            _print_mapping(v, indent + "  ")
        elif isinstance(v, list) and v and all(isinstance(x, str) for x in v):
            print(f"{indent}{k}:")
            for x in v:
                print(f"{indent}  - {x}")
        else:
            if isinstance(v, (list, dict)) and not v:
                v = "none"
            elif isinstance(v, float):
                v = f"{v:.6g}"
            elif isinstance(v, list):
                v = ", ".join(f"{x:.6g}" if isinstance(x, float) else str(x) for x in v)
            print(f"{indent}{k}: {v}")


def _info(args: argparse.Namespace) -> int:
    import warnings

    from . import lidar_info, load_terrain

    kind = _kind(args.file, args.kind)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        if kind == "weather":
            from .weather import load_weather

            result = {"kind": "weather", **load_weather(args.file).summary()}
        elif kind == "lidar":
            result = {"kind": "lidar", **lidar_info(args.file)}
            if args.resolution is not None:
                result["grid"] = load_terrain(args.file, resolution=args.resolution, crs=args.crs).summary()
        else:
            result = {"kind": "raster", **load_terrain(args.file, crs=args.crs).summary()}
    seen = set(result.get("warnings", []))
    extra = [str(w.message) for w in caught if str(w.message) not in seen]
    if extra:
        result["warnings"] = list(result.get("warnings", [])) + extra
    if args.json:
        print(json.dumps(result, indent=1, default=str))
    else:
        _print_mapping(result)
    return EXIT_OK


def _weather(args: argparse.Namespace) -> int:
    from .weather import load_weather

    record = load_weather(args.file)
    when = (args.date, args.until) if args.until else args.date
    condition = record.classify(when, missing=args.missing)
    d = condition.to_dict()
    if args.json:
        print(json.dumps(d, indent=1, default=str))
        return EXIT_OK
    span = f"{args.date}..{args.until}" if args.until else args.date
    print(f"{record.station} {record.name or ''}".strip() + f", {span}: {condition.label.upper()} "
          f"(slope limit tan {math.degrees(math.atan(condition.slope_limit)):.2f} deg = {condition.slope_limit:.4f})")
    for reason in condition.reasons:
        print(f"  - {reason}")
    return EXIT_OK


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="offroad", description="Data-driven route planning for off-road driving (Rastgoftar et al., ACC 2018)."
    )
    from . import __version__

    parser.add_argument("--version", action="version", version=f"offroad {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    demo = sub.add_parser("demo", help="plan the paper's routes on the embedded real DEM and print the table",
                          description="Plan routes from one start to three goals under dry and wet slope limits "
                                      "on the embedded 1 m LiDAR DEM, and print the paper's Table I for them.")
    demo.add_argument("--dem", default=None, help="another projected DEM (GeoTIFF) to run on (default: embedded)")
    demo.add_argument("--json", action="store_true", help="print the results as JSON")
    demo.set_defaults(func=_demo)

    info = sub.add_parser("info", help="summarise a DEM, LiDAR or NOAA weather file",
                          description="Summarise a DEM raster (GeoTIFF, ASCII grid, ...), a LiDAR tile (.las/.laz) "
                                      "or a NOAA weather file (GHCN-Daily CSV or .dly, LCD hourly CSV).")
    info.add_argument("file", help="the file")
    info.add_argument("--kind", choices=("raster", "lidar", "weather"), default=None,
                      help="what the file is (default: from its name: .las/.laz LiDAR, .csv/.dly weather, else raster)")
    info.add_argument("--crs", default=None, help="CRS of a raster or LiDAR file that has none (e.g. EPSG:4326, or 'local')")
    info.add_argument("--resolution", type=float, default=None, help="LiDAR: also grid it at this many metres")
    info.add_argument("--json", action="store_true", help="print the summary as JSON")
    info.set_defaults(func=_info)

    weather = sub.add_parser("weather", help="dry or wet on a date, from a NOAA weather file",
                             description="Decide dry or wet (and so the slope limit) on a date or a window of "
                                         "dates from a NOAA weather file, with the reasons.")
    weather.add_argument("file", help="GHCN-Daily CSV or .dly, or LCD hourly CSV")
    weather.add_argument("--date", required=True, help="YYYY-MM-DD (the first day with --until)")
    weather.add_argument("--until", default=None, help="YYYY-MM-DD: classify the window --date..--until (wet if any day is)")
    weather.add_argument("--missing", choices=("error", "nearest", "dry"), default="error",
                         help="a day without precipitation data: fail (default), use the nearest day with data, "
                              "or assume dry (said in the reasons)")
    weather.add_argument("--json", action="store_true", help="print the decision as JSON")
    weather.set_defaults(func=_weather)
    return parser


def main(argv: Optional[List[str]] = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_BAD_INPUT
    try:
        return args.func(args)
    except (ValueError, OSError) as exc:
        print(f"offroad {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
