"""``offroad demo``: the paper's case study on real data that ships with the package.

Three real DEMs (``data/SOURCES.md``): a mountainous one (SRTM 3 arc-second,
Boulder County, Colorado), a flat one (SRTM 3 arc-second, Fort Worth, Texas;
the paper's "Indiana-like" case) and a 1 m LiDAR DEM (central Minnesota,
closest in kind to the paper's 3DEP grids). On each, one start and three
destinations (red, green, blue as in the paper's Fig. 3), planned under the
slope limits of a named wet day and a named dry day of a real NOAA GHCN-Daily
file (Seattle-Tacoma airport, 2015: the embedded data has no station near these
DEMs, so the weather is real but not local; the report says so). Then the
paper's LPP example, and one route of the LiDAR DEM turned into a trajectory
and driven by the simulated car. Everything is written to one folder with an
HTML report.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Dict, List, Optional, Tuple

import numpy as np

from ..base.errors import OffroadError
from ..data import LIDAR_GOALS, LIDAR_START, embedded, embedded_dem_path
from ..local_path import TPSMConfig, plan_local_path
from ..output import plots
from ..output.io import OutputDir
from ..output.report import Report
from ..replanning.scenario import demo_scenario
from ..sweeps import sweep, write_sweep_files
from ..terrain.load import load_terrain
from ..weather.readers import load_weather
from .study import TABLE_COLUMNS, plan_study, simulate_study, table_markdown

__all__ = ["CASES", "DEMO_GOALS", "DEMO_START", "WEATHER_DAYS", "DemoDem", "embedded", "embedded_dem_path",
           "read_projected_dem", "run_demo", "format_route_table"]

#: The weather file and the two named days whose conditions the demo plans under.
WEATHER_FILE = "ghcnd_cdo_USW00024233_2015.csv"
WEATHER_DAYS: Dict[str, str] = {"dry": "2015-07-15", "wet": "2015-03-15"}


@dataclass(frozen=True)
class Case:
    key: str
    title: str
    file: str
    crs: Optional[str]
    start: Tuple[int, int]
    goals: Dict[str, Tuple[int, int]]
    note: str


#: The demo's terrains, starts and destinations (row, col). The cells were
#: chosen so that, as in the paper's Oregon case, the wet limit lengthens some
#: routes and cuts one off on the mountainous DEM, while on the flat one every
#: goal stays reachable with small detours (the paper's Indiana case).
CASES: Tuple[Case, ...] = (
    Case("mountainous", "Mountainous: Boulder County, Colorado (SRTM 3 arc-second)", "boulder_co_srtm3.asc",
         "EPSG:4326", (106, 50), {"red": (104, 75), "green": (100, 130), "blue": (18, 213)},
         "WGS84 lon/lat grid with no .prj (SRTM); cells about 71 x 93 m from the geodesic at the centre latitude."),
    Case("flat", "Flat: Fort Worth, Texas (SRTM 3 arc-second)", "fort_worth_tx_srtm3.tif", None,
         (180, 60), {"red": (27, 35), "green": (178, 208), "blue": (84, 101)},
         "EPSG:4326 GeoTIFF; cells about 78 x 92 m."),
    Case("lidar", "Hilly, 1 m LiDAR: central Minnesota", "minnesota_lidar_1m.tif", None,
         LIDAR_START, dict(LIDAR_GOALS),
         "EPSG:26915 (UTM 15N) bare-earth LiDAR DEM, 1 m cells."),
)

#: Back-compatible names: the LiDAR case's start and goals.
DEMO_START: Tuple[int, int] = CASES[2].start
DEMO_GOALS: Dict[str, Tuple[int, int]] = dict(CASES[2].goals)




@dataclass
class DemoDem:
    """A DEM read for the demo: elevation (m), nodata mask, cell size (m), CRS text."""

    path: Path
    elevation: np.ndarray
    nodata: np.ndarray
    cell_size: Tuple[float, float]
    crs: str


def read_projected_dem(path) -> DemoDem:
    """A projected, metre DEM via :func:`offroad.load_terrain` (kept for scripts written against 0.1)."""

    t = load_terrain(path)
    if t.crs is None or not t.crs.is_projected or t.crs.axis_info[0].unit_conversion_factor != 1.0:

        raise OffroadError(f"{path}: CRS {t.crs} is not a projected CRS in metres")
    epsg = t.crs.to_epsg()
    return DemoDem(Path(path), t.elevation, t.obstacles != 0, t.cell_size, f"EPSG:{epsg}" if epsg else t.crs.name)


def format_route_table(rows: List[dict], conditions=("dry", "wet")) -> str:
    """The paper's Table I for the demo's routes, as Markdown."""

    return table_markdown(rows, list(conditions))


def run_demo(out_dir, *, progress=None) -> dict:
    """Runs the study; writes the report and its files to ``out_dir``; returns a JSON-ready summary."""

    t_start = time.perf_counter()
    weather_path = embedded(WEATHER_FILE)
    inputs = [embedded(c.file) for c in CASES] + [weather_path, embedded("nebraska_classes_2-7.laz")]
    with OutputDir(out_dir, inputs=inputs) as out:  # published on a clean exit; nothing half-written on an error

        record = load_weather(weather_path)
        conditions = _classify_days(record)
        rep = _new_report(out)
        _weather_section(rep, record, conditions)
        all_rows, cases = _route_studies(rep, out, conditions, progress)
        table_md = _table_section(rep, out, all_rows, conditions)
        _lidar_obstacles_section(rep, out)
        lpp = _lpp_section(rep, out)
        s = _tracking_section(rep, out, cases["lidar"], conditions, progress)
        d = _replanning_section(rep, out, cases["lidar"][1], progress)
        sw = _sweep_section(rep, out, cases["mountainous"], progress)
        elapsed = time.perf_counter() - t_start
        summary = _summary(out, weather_path, record, conditions, cases, all_rows, lpp, s, d, elapsed)
        summary["sweep"] = sw
        out.json("summary.json", summary)
        report_path = _files_section(rep, out, elapsed)
        summary["report"] = str(report_path)
        summary["table_markdown"] = table_md
        return summary


def _classify_days(record) -> dict:
    """The conditions of the named days; RuntimeError when the data does not classify one as named."""
    conditions = {label: record.classify(day) for label, day in WEATHER_DAYS.items()}
    for label, c in conditions.items():
        if c.label != label:  # the named days are chosen for this; fail loudly if the data says otherwise
            raise RuntimeError(f"the demo's {label} day {WEATHER_DAYS[label]} classifies as {c.label}")
    return conditions


def _new_report(out) -> Report:
    return Report("offroad: data-driven route planning, local path planning and control off road",
                  "A reproduction of the case study of Rastgoftar, Zhang and Atkins (ACC 2018) on real data shipped "
                  "with the package: global routes by value iteration under the slope limits of a wet and a dry day, "
                  "the local path planner's fillets and trajectory planning state machine, and the feedback-"
                  "linearising controller driving a kinematic car on the terrain surface (SUNDIALS CVODE).",
                  base=out.staging)


def _weather_section(rep, record, conditions) -> None:
    rep.heading("Weather")
    rep.paragraph(f"Station {record.station} ({record.name}), {record.format}, {record.units_source}. The shared data "
                  "has no station near the demo's DEMs: the weather is real but not local to them.")
    rep.table(["condition", "day", "slope limit", "reasons"],
              [[label, WEATHER_DAYS[label], f"tan {math.degrees(math.atan(c.slope_limit)):.2f} deg",
                "; ".join(c.reasons)] for label, c in conditions.items()])


def _route_studies(rep, out, conditions, progress):
    """The route study on each DEM of :data:`CASES`, each with its section: (all Table I rows, {key: (case, terrain,
    result)})."""
    all_rows, cases = [], {}
    for case in CASES:
        terrain = load_terrain(embedded(case.file), crs=case.crs)
        res = plan_study(terrain, case.start, case.goals, conditions, out, label=case.key, prefix=f"{case.key}_",
                         progress=progress)
        all_rows += res["rows"]
        cases[case.key] = (case, terrain, res)
        _case_section(rep, case, terrain, res)
    return all_rows, cases


def _case_section(rep, case, terrain, res) -> None:
    rep.heading(case.title)
    rep.paragraph(f"{terrain.shape[0]} x {terrain.shape[1]} cells; {case.note} Start {case.start}, goals "
                  + ", ".join(f"{k} {v}" for k, v in case.goals.items()) + f". Cost weights: the paper's rule "
                  f"(alpha_m {res['rows'][0]['alpha_m']:.4g}, alpha_d {res['rows'][0]['alpha_d']:.4g} dry).")
    rep.table(["path", "condition", "D (m)", "mean slope (deg)", "max slope (deg)", "note"],
              [[r["path"], r["condition"], r["length_m"], r["mean_slope_deg"], r["max_slope_deg"],
                r["reason"] or ""] for r in res["rows"]])
    rep.figures(res["figures"])  # an obstacle map without obstacles is one line (the DEM carries no classes)


def _table_section(rep, out, all_rows, conditions) -> str:
    """Table I of every DEM: written as CSV and Markdown, and its section; returns the Markdown."""
    out.csv("table_I.csv", TABLE_COLUMNS, ([r[k] for k in TABLE_COLUMNS] for r in all_rows))
    table_md = format_route_table(all_rows)
    out.text("table_I.md", table_md + "\n")
    rep.heading("Table I analog")
    rep.paragraph("Path length D and the mean and maximum move slope, per terrain, path and condition; N/A where "
                  "the goal cannot be reached under the limit. Every dry maximum is under 6.90 deg and every wet "
                  "maximum under 2.77 deg: the constraint is the move slope.")
    header = ["terrain", "path"] + [f"{c} {k}" for c in conditions for k in ("D (m)", "mean (deg)", "max (deg)")]
    by = {(r["terrain"], r["path"], r["condition"]): r for r in all_rows}
    rep.table(header, [[t, p] + [by[(t, p, c)][k] for c in conditions
                                 for k in ("length_m", "mean_slope_deg", "max_slope_deg")]
                       for t, p in dict.fromkeys((r["terrain"], r["path"]) for r in all_rows)])
    return table_md


def _lidar_obstacles_section(rep, out) -> None:
    """Obstacles from LiDAR classes: the raster DEMs of the study carry none."""
    rep.heading("Obstacles from LiDAR classes")
    tile = load_terrain(embedded("nebraska_classes_2-7.laz"), resolution=0.5)
    counts = tile.obstacle_counts()
    rep.paragraph("The raster DEMs of the study carry no obstacle classes (their obstacle maps are empty). A LiDAR "
                  f"tile does: the Nebraska tile ({tile.info['points']} points, US survey feet) gridded at 0.5 m gives "
                  f"{tile.shape[0]} x {tile.shape[1]} cells with "
                  + ", ".join(f"{n} {k}" for k, n in counts.items())
                  + f" cells (vegetation when it stands more than {tile.info['vegetation_height_m']:g} m over the "
                  f"ground; {100 * tile.info['filled_fraction']:.1f}% of the cells filled by interpolation).")
    rep.figure(out.figure("lidar_tile_obstacles.png", plots.plot_obstacles(
        tile, title="Nebraska LiDAR tile at 0.5 m: obstacle cells by reason")),
        "Obstacle cells of a LiDAR tile by reason: buildings (class 6), vegetation (classes 3-5 above 1 m), nodata")


def _lpp_section(rep, out) -> dict:
    """The paper's LPP example (Fig. 4): the printed breakpoints fit rho = 6 m. Returns {rho: trajectory}."""
    rep.heading("Local path planning: the paper's example")
    lpp = {}
    for rho in (6.0, 4.0):
        tr = plan_local_path([(885.0, 418.5), (892.5, 411.0), (885.0, 403.5)],
                             TPSMConfig(v0=2.0, psi_dot_max=1.0, rho=rho))
        lpp[rho] = tr
    rep.paragraph("Waypoints (885, 418.5), (892.5, 411), (885, 403.5), v0 = 2 m/s, psi_dot_max = 1 rad/s. Breakpoints "
                  f"with rho = 6 m: {', '.join(f'{b:.4f}' for b in lpp[6.0].breakpoints_s)} m (the paper's printed "
                  f"4.6066, 14.0314, 18.6380); with rho = 4 m (the radius the paper states): "
                  f"{', '.join(f'{b:.4f}' for b in lpp[4.0].breakpoints_s)} m. Starting at v_T = v0 the TPSM says "
                  f"{'/'.join(p['output'] for p in lpp[6.0].tpsm_trace)} throughout.")
    rep.figure(out.figure("lpp_paper_example.png", plots.plot_local_path(
        lpp[6.0], title="The paper's LPP example, rho = 6 m (its Fig. 4)")),
        "The paper's LPP example: two 10.61 m legs and a 90 deg fillet of radius 6 m")
    return lpp


def _tracking_section(rep, out, lidar_case, conditions, progress) -> dict:
    """Tracking simulation of one route, the LiDAR DEM's dry red route; returns its summary."""
    case, terrain, res = lidar_case
    route = next(i["route"] for i in res["routes"] if i["name"] == "red" and i["condition"] == "dry")
    sim = simulate_study(terrain, route, out, prefix="lidar_red_dry_", slope_limit=conditions["dry"],
                         config=TPSMConfig(v0=3.0, rho=4.0, psi_dot_max=0.5), control_rate=20.0,
                         initial_offset=(0.3, 0.4), label="LiDAR red route, dry", progress=progress)
    s = sim["summary"]
    rep.heading("Local path and tracking: the LiDAR DEM's red route, dry")
    rep.paragraph(f"The route ({route.length_m:.2f} m) cut short by feasible straight segments and joined by fillets: "
                  f"{s['length_m']:.2f} m, {s['pieces']} pieces, driven in {s['duration_s']:.2f} s with v0 = 3 m/s, "
                  f"rho = 4 m and psi_dot_max = 0.5 rad/s, so the car slows for the turns (TPSM: "
                  f"{', '.join(s['tpsm'])}). The car starts 0.5 m off the trajectory; control sampled at 20 Hz "
                  f"(zero-order hold), gains (10, 20), wheelbase 2.5 m. Max |E| {s['max_error_m']:.4f} m (the start), RMS "
                  f"{s['rms_error_m']:.4f} m, min F_N {s['min_normal_force_n']:.0f} N; the run "
                  f"{'reached the end of the trajectory' if s['ok'] else 'stopped: ' + s['message']} at "
                  f"t = {s['duration_s']:.1f} s.")
    rep.figures(sim["figures"])
    return s


def _replanning_section(rep, out, terrain, progress) -> dict:
    """Online replanning: obstacles the map does not have, found by the car's sensor while it drives. Returns the
    drive's summary (also written as replanning.json)."""
    scenario = demo_scenario(terrain)
    step = progress("driving the replanning scenario") if progress else None
    drive = scenario.drive()
    if step:
        step.done()
    d = drive.summary()
    rep.heading("Online replanning: sensed obstacles flow back to the route planner")
    rep.paragraph(scenario.description)
    rep.paragraph(f"Sensor range {d['sensor_range_m']:g} m, all round; the cost weights are frozen at the first "
                  f"solve's ({d['weights'][0]:.4g}, {d['weights'][1]:.4g}) so that the value function can be repaired "
                  f"from the changed cells. Result: "
                  + (f"reached the goal {tuple(d['goal'])} after {d['replans']} replans. " if d['reached'] else
                     f"{d['reason'] or 'the goal was not reached'} ({d['replans']} replans). ") +
                  f"The car drove {d['driven_length_m']:.1f} m in {d['duration_s']:.1f} s; the last route planned "
                  f"is {d['final_route_length_m'] or 0:.1f} m long; {d['sensed_obstacle_cells']} of the "
                  f"{d['hidden_obstacle_cells']} hidden obstacle cells were sensed, and the car entered a sensed "
                  f"obstacle {d['violations']} times. New routes are joined to the car's motion by a search in "
                  f"its state space (position, heading, forward or reverse, at the {scenario.config.rho:g} m "
                  f"turning radius).")
    rep.table(["event", "kind", "t (s)", "cells changed", "repair", "solve (ms)", "event (ms)", "legs",
               "new route (m)"],
              [[e["index"], e["kind"], e["t"], e["cells_changed"], e["repair"].get("mode"),
                1e3 * e["solve_seconds"] if e["solve_seconds"] is not None else None, 1e3 * e["seconds"],
                " ".join("fwd" if k > 0 else "rev" for k in e["directions"]) or "-", e["route_length_m"]]
               for e in d["events"]])
    rep.reversals(drive)  # how often and where the car backed up, and why each cusp was needed
    rep.figure(out.figure("replanning.png", plots.plot_replanning(drive, scenario.terrain)),
               "The drive: the map's fence (grey), obstacles sensed (red) and never sensed (pink), every plan (light "
               "blue), the final route (green) and the path driven (black), numbered where the plan changed")
    frames = plots.plot_replanning_frames(drive, scenario.terrain, ncols=4)
    rep.figure(out.figure("replanning_frames.png", frames, dpi=80),
               "One frame per replanning event: the map as known then, the sensor's range, the plan dropped and "
               "the new one")
    out.json("replanning.json", d)
    return d


#: The demo sweep's two vehicles: the paper's limits, and a tracked vehicle that climbs steeper and counts a
#: day wet only after more rain.
SWEEP_VEHICLES = (
    {"name": "paper car"},
    {"name": "tracked vehicle", "dry_slope_deg": 12.0, "wet_slope_deg": 6.0, "weights": "balanced",
     "rules": {"rain_mm": 10.0, "lookback_days": 2}},
)


def sweep_spec(case, terrain) -> dict:
    """The demo sweep: the mountainous DEM, its start and goals as lon/lat sites, a year of the real weather."""
    cells = {"start": case.start, **case.goals}
    points = []
    for name, (r, c) in cells.items():
        lon, lat = terrain.lonlat_of(r, c)
        points.append({"name": name, "lon": float(lon), "lat": float(lat)})
    return {"terrain": {"path": str(embedded(case.file)), "crs": case.crs}, "sites": {"points": points},
            "routes": {"starts": ["start"]},
            "weather": {"path": str(embedded(WEATHER_FILE)), "start": "2015-01-01", "end": "2015-12-31"},
            "vehicles": [dict(v) for v in SWEEP_VEHICLES]}


def _run_sweep(spec: dict, progress):
    """The sweep on a local Dask cluster (two worker processes at most); serially when no cluster can start."""
    import os

    step = progress("sweeping a year of weather on Dask") if progress else None
    try:
        try:
            return sweep(spec, workers=min(2, os.cpu_count() or 1)), None
        except (OSError, RuntimeError, TimeoutError) as exc:  # no local cluster here: the same rows serially
            return sweep(spec, workers=0), f"the local Dask cluster did not start ({exc}); run serially"
    finally:
        if step:
            step.done()


def _sweep_section(rep, out, mountainous, progress) -> dict:
    """A year of the real weather, the mountainous DEM's sites, two vehicles: which goal each reaches, day by day."""
    case, terrain, _ = mountainous
    res, fallback = _run_sweep(sweep_spec(case, terrain), progress)
    files = write_sweep_files(res, out, prefix="sweep/")
    st = res.stats()
    rep.heading("A season of weather: which goals each vehicle reaches, day by day")
    rep.paragraph(f"offroad sweep on the mountainous DEM: its start and three goals, every day of 2015 decided dry or "
                  f"wet from the weather record (each vehicle with its own rules), two vehicles. {st['solves']} "
                  f"solves (one per vehicle, condition and goal) gave {files['rows']} route rows, "
                  + (f"on a local Dask cluster of {st['workers']} worker processes" if st["mode"] == "dask"
                     else "serially") + f", in {st['seconds']:.1f} s" + (f" ({fallback})" if fallback else "") +
                  ". The paper car has tan 6.90 / 2.77 deg and counts a day wet after 2.5 mm in 3 days, the tracked "
                  "vehicle tan 12 / 6 deg and wet after 10 mm in 2 days. " + _access_sentence(files["access"]) +
                  " The sweep's own report, GeoParquet routes and access table are in sweep/.")
    rep.table(["vehicle", "goal", "reachable (share of days)", "longest cut-off (days)", "from"],
              [[a["vehicle"], a["site"], a["fraction_reachable"], a["longest_cutoff_days"], a["longest_cutoff_first"]]
               for a in files["access"]])
    rep.figures(files["figures"])
    return {"stats": st, "access": files["access"], "fallback": fallback}


def _access_sentence(access) -> str:
    """What the access table says, vehicle by vehicle: the goals it loses on some days, or that it loses none."""
    parts = []
    for vehicle in dict.fromkeys(a["vehicle"] for a in access):
        lost = [a for a in access if a["vehicle"] == vehicle and (a["fraction_reachable"] or 0.0) < 1.0]
        if not lost:
            parts.append(f"The {vehicle} reaches every goal on every day.")
            continue
        parts.append(f"The {vehicle} reaches " + "; ".join(
            f"{a['site']} on {100 * (a['fraction_reachable'] or 0.0):.0f}% of the days (the longest cut-off "
            f"{a['longest_cutoff_days']} days from {a['longest_cutoff_first']})" for a in lost) + ".")
    return " ".join(parts)


def _summary(out, weather_path, record, conditions, cases, all_rows, lpp, s, d, elapsed) -> dict:
    """The JSON-ready summary of the demo (summary.json)."""
    return {
        "out": str(out.path), "weather": {"file": weather_path.name, "station": record.station,
                                          **{k: {"day": WEATHER_DAYS[k], "label": c.label, "reasons": list(c.reasons),
                                                 "slope_limit": c.slope_limit} for k, c in conditions.items()}},
        "cases": {k: {kk: vv for kk, vv in r.items() if kk in ("terrain", "shape", "crs", "cell_size_m", "start",
                                                                "goals", "solve_seconds", "unreachable")}
                  for k, (_, _, r) in cases.items()},
        "routes": all_rows,
        "lpp_breakpoints": {"rho_6": lpp[6.0].breakpoints_s.tolist(), "rho_4": lpp[4.0].breakpoints_s.tolist()},
        "simulation": s,
        "replanning": {k: v for k, v in d.items() if k != "events"},
        "seconds": elapsed,
    }


def _files_section(rep, out, elapsed):
    """The report's list of files and its closing line; writes report.html and returns its path."""
    rep.heading("Files")
    rep.paragraph("Routes as GeoJSON (WGS84, the terrain CRS recorded), cost-to-go and policy as GeoTIFF, Table I as "
                  "CSV and Markdown, the trajectory, TPSM trace and simulation as CSV, the figures as PNG:")
    rep.files(sorted(str(p.relative_to(out.path)) for p in out.written) + ["report.html"])
    rep.paragraph(f"Made by offroad in {elapsed:.1f} s.", css="note")
    return out.text("report.html", rep.html())
