"""The ``offroad`` command line."""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import List, Optional

__all__ = ["main"]

EXIT_OK, EXIT_BAD_INPUT, EXIT_UNREACHABLE = 0, 2, 3


class _Progress:
    """A progress line on stderr for a long step: a spinner with the elapsed time while it runs (on a terminal),
    and the time it took when it ends. Silent with --quiet or when stderr is not a terminal and the step is short."""

    def __init__(self, label: str, enabled: bool):
        import threading

        self.label, self.enabled = label, enabled
        self.t0 = time.perf_counter()
        self.tty = enabled and sys.stderr.isatty()
        self._stop = threading.Event()
        self._thread = None
        if self.tty:
            self._thread = threading.Thread(target=self._spin, daemon=True)
            self._thread.start()

    def _spin(self):
        marks = "|/-\\"
        k = 0
        while not self._stop.wait(0.2):
            sys.stderr.write(f"\r{marks[k % 4]} {self.label} {time.perf_counter() - self.t0:6.1f} s")
            sys.stderr.flush()
            k += 1

    def done(self):
        dt = time.perf_counter() - self.t0
        if self._thread:
            self._stop.set()
            self._thread.join()
            sys.stderr.write("\r\033[K")
        if self.enabled and (self.tty or dt > 1.0):
            sys.stderr.write(f"{self.label}: {dt:.1f} s\n")
            sys.stderr.flush()


def _progress_factory(args):
    enabled = not getattr(args, "quiet", False)
    return lambda label: _Progress(label, enabled)


def _demo(args: argparse.Namespace) -> int:
    from .demo import run_demo

    summary = run_demo(args.out, progress=_progress_factory(args))
    if args.json:
        print(json.dumps({k: v for k, v in summary.items() if k != "table_markdown"}, indent=1, default=str))
        return EXIT_OK
    w = summary["weather"]
    print(f"offroad demo: weather {w['file']} (station {w['station']}): dry = {w['dry']['day']}, wet = {w['wet']['day']}")
    for key, case in summary["cases"].items():
        print(f"  {key}: {case['shape'][0]} x {case['shape'][1]} cells, {case['cell_size_m'][0]:.3g} x "
              f"{case['cell_size_m'][1]:.3g} m, {case['crs']}")
    print()
    print(summary["table_markdown"])
    s = summary["simulation"]
    print(f"\nTracking (LiDAR red route, dry): {s['length_m']:.2f} m in {s['duration_s']:.2f} s, max |E| "
          f"{s['max_error_m']:.4f} m, RMS {s['rms_error_m']:.4f} m, min F_N {s['min_normal_force_n']:.0f} N")
    print(f"\nReport: {summary['report']}  ({summary['seconds']:.1f} s)")
    return EXIT_OK


def _pair(text: str, what: str):
    try:
        a, b = (float(v) for v in text.split(","))
    except ValueError:
        raise ValueError(f"{what} must be two numbers A,B (e.g. -105.5,40.1), got {text!r}") from None
    return a, b


def _cell_from(terrain, text: str, coords: str, what: str):
    a, b = _pair(text, what)
    if coords == "cell":
        if not (float(a).is_integer() and float(b).is_integer()):
            raise ValueError(f"{what} {text!r}: with --coords cell it must be two integers row,col")
        cell = terrain.to_cell((int(a), int(b)), "cell")
    else:
        cell = terrain.to_cell((a, b), coords)
    return cell


def _load_for_planning(args):
    import warnings

    from .terrain import load_terrain

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        step = _progress_factory(args)(f"reading {args.terrain}")
        terrain = load_terrain(args.terrain, crs=args.crs, resolution=args.resolution, landcover=args.landcover)
        step.done()
    for w in caught:
        print(f"offroad {args.command}: warning: {w.message}", file=sys.stderr)
    return terrain


def _conditions(args) -> dict:
    from .planning import DRY_SLOPE_LIMIT, WET_SLOPE_LIMIT

    if args.weather:
        if not args.date:
            raise ValueError("--weather needs --date YYYY-MM-DD")
        from .weather import load_weather

        c = load_weather(args.weather).classify(args.date)
        return {c.label: c}
    if args.date:
        raise ValueError("--date needs --weather FILE")
    if args.condition == "both":
        return {"dry": DRY_SLOPE_LIMIT, "wet": WET_SLOPE_LIMIT}
    return {args.condition: DRY_SLOPE_LIMIT if args.condition == "dry" else WET_SLOPE_LIMIT}


def _plan(args: argparse.Namespace) -> int:
    from .io import OutputDir
    from .report import Report
    from .study import plan_study

    terrain = _load_for_planning(args)
    start = _cell_from(terrain, args.start, args.coords, "--start")
    names = ["red", "green", "blue"]
    goals = {(names[k] if k < 3 else f"goal{k + 1}"): _cell_from(terrain, g, args.coords, f"--goal {g}")
             for k, g in enumerate(args.goal)}
    conditions = _conditions(args)
    out = OutputDir(args.out, inputs=[args.terrain, args.weather, args.landcover])
    res = plan_study(terrain, start, goals, conditions, out, label=Path(args.terrain).stem,
                     progress=_progress_factory(args), grids=not args.no_grids)
    rep = Report(f"offroad plan: {Path(args.terrain).name}")
    rep.paragraph(f"{terrain.shape[0]} x {terrain.shape[1]} cells of {terrain.cell_size[0]:.4g} x "
                  f"{terrain.cell_size[1]:.4g} m; start {start}, goals " + ", ".join(f"{k} {v}" for k, v in goals.items()))
    for label, c in conditions.items():
        if hasattr(c, "reasons"):
            rep.paragraph(f"{label} ({args.date}): " + "; ".join(c.reasons))
    rep.table(["path", "condition", "D (m)", "mean slope (deg)", "max slope (deg)", "note"],
              [[r["path"], r["condition"], r["length_m"], r["mean_slope_deg"], r["max_slope_deg"], r["reason"] or ""]
               for r in res["rows"]])
    for png, caption in res["figures"]:
        rep.figure(png, caption)
    rep.files(sorted(str(p.relative_to(out.path)) for p in out.written) + ["summary.json", "report.html"])
    summary = {k: v for k, v in res.items() if k not in ("routes", "solutions", "figures")}
    summary["report"] = str(out.path / "report.html")
    out.json("summary.json", summary)
    out.text("report.html", rep.html())
    if args.json:
        print(json.dumps(summary, indent=1, default=str))
    else:
        from .study import table_markdown

        print(table_markdown(res["rows"], list(conditions)))
        print(f"\nReport: {summary['report']}")
    if res["unreachable"]:
        bad = [f"{r['path']} {r['condition']}" for r in res["rows"] if not r["reachable"]]
        print(f"offroad plan: goal unreachable: {', '.join(bad)} (files written to {out.path})", file=sys.stderr)
        return EXIT_UNREACHABLE
    return EXIT_OK


def _simulate(args: argparse.Namespace) -> int:
    from .io import OutputDir
    from .local_path import TPSMConfig
    from .report import Report
    from .study import plan_study, simulate_study

    terrain = _load_for_planning(args)
    start = _cell_from(terrain, args.start, args.coords, "--start")
    goal = _cell_from(terrain, args.goal, args.coords, "--goal")
    conditions = _conditions(args)
    if len(conditions) != 1:
        raise ValueError("offroad simulate needs one condition: --condition dry|wet or --weather FILE --date D")
    (label, cond), = conditions.items()
    config = TPSMConfig.from_toml(args.config) if args.config else TPSMConfig(v0=args.v0, rho=args.rho,
                                                                             psi_dot_max=args.psi_dot_max)
    out = OutputDir(args.out, inputs=[args.terrain, args.weather, args.landcover, args.config])
    res = plan_study(terrain, start, {"route": goal}, conditions, out, label=Path(args.terrain).stem,
                     progress=_progress_factory(args), grids=False, figures=False)
    route = res["routes"][0]["route"]
    if not route.reachable:
        print(f"offroad simulate: goal unreachable: {route.reason}", file=sys.stderr)
        return EXIT_UNREACHABLE
    offset = _pair(args.offset, "--offset")
    sim = simulate_study(terrain, route, out, config=config, slope_limit=cond,
                         control_rate=args.control_rate or None, initial_offset=offset, label=f"route, {label}",
                         progress=_progress_factory(args))
    rep = Report(f"offroad simulate: {Path(args.terrain).name}")
    s = sim["summary"]
    rep.paragraph(f"Route {start} -> {goal} ({label}): {route.length_m:.2f} m; local path {s['length_m']:.2f} m in "
                  f"{s['duration_s']:.2f} s; max |E| {s['max_error_m']:.4g} m, RMS {s['rms_error_m']:.4g} m, min F_N "
                  f"{s['min_normal_force_n']:.0f} N; {s['message']}.")
    for png, caption in sim["figures"]:
        rep.figure(png, caption)
    summary = {"route": route.to_dict(), "config": sim["config"], **s, "report": str(out.path / "report.html")}
    out.json("summary.json", summary)
    out.text("report.html", rep.html())
    if args.json:
        print(json.dumps(summary, indent=1, default=str))
    else:
        print(f"route {route.length_m:.2f} m, trajectory {s['length_m']:.2f} m in {s['duration_s']:.2f} s, "
              f"max |E| {s['max_error_m']:.4g} m, min F_N {s['min_normal_force_n']:.0f} N")
        print(f"Report: {summary['report']}")
    return EXIT_OK if s["ok"] else EXIT_BAD_INPUT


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
    demo = sub.add_parser("demo", help="the paper's case study on the embedded real data, with a report",
                          description="Plan routes from one start to three goals under the slope limits of a named "
                                      "wet and dry day (real NOAA data) on a mountainous, a flat and a LiDAR DEM "
                                      "(all embedded), print the paper's Table I for them, drive one route with the "
                                      "simulated car, and write every result and an HTML report to --out.")
    demo.add_argument("--out", default="offroad-demo", help="folder for the results (default: ./offroad-demo)")
    demo.add_argument("--json", action="store_true", help="print the summary as JSON")
    demo.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    demo.set_defaults(func=_demo)

    def planning_args(p, several_goals: bool):
        p.add_argument("terrain", help="DEM raster (GeoTIFF, ASCII grid, ...) or LiDAR .las/.laz")
        p.add_argument("--start", required=True, help="A,B: lon,lat (default), map x,y or row,col (see --coords)")
        if several_goals:
            p.add_argument("--goal", required=True, action="append", help="A,B like --start; repeat for more goals")
        else:
            p.add_argument("--goal", required=True, help="A,B like --start")
        p.add_argument("--coords", choices=("lonlat", "map", "cell"), default="lonlat",
                       help="what --start and --goal are (default lonlat)")
        p.add_argument("--weather", default=None, help="NOAA weather file deciding dry or wet on --date")
        p.add_argument("--date", default=None, help="YYYY-MM-DD, with --weather")
        p.add_argument("--condition", choices=("dry", "wet", "both") if several_goals else ("dry", "wet"),
                       default="dry", help="slope limit when no weather is given (default dry)")
        p.add_argument("--landcover", default=None, help="NLCD-style land-cover raster adding obstacles")
        p.add_argument("--crs", default=None, help="CRS of a file that has none (e.g. EPSG:4326, or 'local')")
        p.add_argument("--resolution", type=float, default=None, help="grid spacing in metres (LiDAR; resampling)")
        p.add_argument("--out", required=True, help="folder for the results (created; inputs are never overwritten)")
        p.add_argument("--json", action="store_true", help="print the summary as JSON")
        p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")

    plan = sub.add_parser("plan", help="routes from a start to one or more goals on your DEM or LiDAR file",
                          description="Plan routes on a DEM or LiDAR file and write them as GeoJSON, the cost to go "
                                      "and policy as GeoTIFF, Table I as CSV and Markdown, figures and an HTML report. "
                                      "Exit code 3 when a goal cannot be reached (the files are still written).")
    planning_args(plan, True)
    plan.add_argument("--no-grids", action="store_true", help="do not write the value and policy GeoTIFFs")
    plan.set_defaults(func=_plan)

    simulate = sub.add_parser("simulate", help="plan a route, make it a trajectory and drive it with the simulated car",
                              description="Plan a route, turn it into a local path and trajectory (fillets, TPSM) "
                                          "and simulate the car tracking it on the terrain surface (CVODE). Writes "
                                          "the trajectory and simulation as CSV, figures and a report.")
    planning_args(simulate, False)
    simulate.add_argument("--config", default=None, help="TOML file with a [tpsm] table (offroad.TPSMConfig)")
    simulate.add_argument("--v0", type=float, default=2.0, help="nominal speed, m/s (default 2)")
    simulate.add_argument("--rho", type=float, default=4.0, help="fillet radius, m (default 4)")
    simulate.add_argument("--psi-dot-max", type=float, default=1.0, help="yaw-rate limit, rad/s (default 1)")
    simulate.add_argument("--control-rate", type=float, default=20.0,
                          help="controller rate, Hz, zero-order hold (0: continuous; default 20)")
    simulate.add_argument("--offset", default="0.3,0.4", help="start offset from the trajectory, dx,dy m (default 0.3,0.4)")
    simulate.set_defaults(func=_simulate)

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
        message = " ".join(str(exc).split())  # one line
        print(f"offroad {args.command}: error: {message}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())
