"""The end-to-end jobs behind ``offroad plan``, ``offroad simulate`` and ``offroad demo``.

:func:`plan_study` plans routes from one start to several goals under one or
more weather conditions and writes what a GIS user opens: the routes as
GeoJSON, cost-to-go and policy grids as GeoTIFF, the paper's Table I as CSV and
Markdown, and figures. :func:`simulate_study` turns one route into a local path
and drives the car along it. Both return JSON-ready summaries and the figures
they wrote, for :mod:`offroad.report`.
"""
from __future__ import annotations

import math
import time
from typing import Dict, List, Optional, Tuple

import numpy as np

from .io import OutputDir, route_features
from .planning import solve_grid

__all__ = ["TABLE_COLUMNS", "plan_study", "simulate_study", "table_markdown"]

#: Columns of the Table I CSV, in order.
TABLE_COLUMNS = ["terrain", "path", "condition", "date", "slope_limit_deg", "start_row", "start_col", "goal_row",
                 "goal_col", "reachable", "length_m", "mean_slope_deg", "max_slope_deg", "cost", "elevation_gain_m",
                 "elevation_loss_m", "cell_count", "alpha_m", "alpha_d", "reason"]


def _condition_limit(c) -> Tuple[float, Optional[str], List[str]]:
    """(slope limit, date, reasons) of a weather Condition or a bare limit."""
    if hasattr(c, "slope_limit"):
        date = c.date.isoformat() if getattr(c, "date", None) is not None else None
        return float(c.slope_limit), date, list(c.reasons)
    return float(c), None, []


def plan_study(terrain, start: Tuple[int, int], goals: Dict[str, Tuple[int, int]], conditions: Dict[str, object],
               out: OutputDir, *, label: str = "terrain", prefix: str = "", grids: bool = True,
               figures: bool = True, progress=None) -> dict:
    """Routes from ``start`` to each goal under each condition, with files written to ``out``.

    Parameters
    ----------
    terrain : offroad.Terrain
    start, goals : (row, col) cells; goals maps a name (red/green/blue get the paper's colours) to a cell
    conditions : maps a label ('dry', 'wet') to a weather Condition or a slope limit (tangent)
    out : OutputDir
    prefix : file-name prefix (e.g. 'mountainous/')
    grids : write V and the policy of every solve as GeoTIFF
    figures : write the terrain, routes, value-function and obstacle figures

    Returns
    -------
    dict
        ``rows`` (Table I rows as dicts), ``solutions`` {(condition, goal): GridSolution},
        ``routes`` (list of {name, condition, route}), ``figures`` [(path, caption)],
        ``files`` (written), ``unreachable`` (count).
    """
    from .terrain import _crs_label

    rows, routes, figs, solutions = [], [], [], {}
    timings = {}
    for cond, c in conditions.items():
        limit, date, reasons = _condition_limit(c)
        for name, goal in goals.items():
            t0 = time.perf_counter()
            step = progress(f"solving {label} {cond} -> {name} ({terrain.shape[0]} x {terrain.shape[1]})") \
                if progress else None
            sol = solve_grid(terrain, goal, slope_limit=limit)
            if step:
                step.done()
            timings[f"{cond}/{name}"] = time.perf_counter() - t0
            solutions[(cond, name)] = sol
            r = sol.route(start)
            routes.append({"name": name, "condition": cond, "route": r, "date": date, "terrain": label,
                           "slope_limit": limit})
            d = r.to_dict()
            rows.append({
                "terrain": label, "path": name, "condition": cond, "date": date,
                "slope_limit_deg": math.degrees(math.atan(limit)), "start_row": start[0], "start_col": start[1],
                "goal_row": goal[0], "goal_col": goal[1], "reachable": d["reachable"],
                "length_m": d["length_m"] if d["reachable"] else None,
                "mean_slope_deg": d["mean_slope_deg"] if d["reachable"] else None,
                "max_slope_deg": d["max_slope_deg"] if d["reachable"] else None,
                "cost": d["cost"] if d["reachable"] else None,
                "elevation_gain_m": d["elevation_gain_m"] if d["reachable"] else None,
                "elevation_loss_m": d["elevation_loss_m"] if d["reachable"] else None,
                "cell_count": d["cell_count"], "alpha_m": sol.alpha_m, "alpha_d": sol.alpha_d, "reason": d["reason"],
            })
            if grids:
                v = np.where(np.isfinite(sol.values), sol.values, np.nan)
                out.geotiff(f"{prefix}values_{cond}_{name}.tif", v.astype(np.float64), terrain, nodata=float("nan"),
                            description=f"cost to go towards {name} {tuple(goal)}, {cond}; NaN = cannot reach")
                out.geotiff(f"{prefix}policy_{cond}_{name}.tif", np.asarray(sol.policy, dtype=np.uint8), terrain,
                            nodata=0, description="action 1..8 = E, NE, N, NW, W, SW, S, SE; 9 = goal; 0 = none")
    fc = route_features(terrain, [dict(item, start=list(start), goal=list(goals[item["name"]])) for item in routes])
    out.json(f"{prefix}routes.geojson", fc)
    out.csv(f"{prefix}table_I.csv", TABLE_COLUMNS, ([row[k] for k in TABLE_COLUMNS] for row in rows))
    out.text(f"{prefix}table_I.md", table_markdown(rows, list(conditions)) + "\n")
    if figures:
        from . import plots

        figs.append((out.figure(f"{prefix}terrain.png", plots.plot_terrain(terrain, title=f"{label}: terrain")),
                     f"{label}: the terrain as a surface and a contour map (the paper's Fig. 2)"))
        figs.append((out.figure(f"{prefix}routes.png", plots.plot_routes(
            terrain, routes, start, goals, title=f"{label}: routes, dry (solid) and wet (dashed)")),
            f"{label}: routes from the start to each goal, dry and wet; a cross marks a goal that cannot be reached "
            "(the paper's Fig. 3)"))
        first = next(iter(goals))
        for cond in conditions:
            figs.append((out.figure(f"{prefix}values_{cond}_{first}.png", plots.plot_values(
                terrain, solutions[(cond, first)], start=start,
                title=f"{label}: cost to go towards {first}, {cond}")),
                f"{label}: the value function towards {first} under the {cond} limit; grey cells cannot reach it"))
        figs.append((out.figure(f"{prefix}obstacles.png", plots.plot_obstacles(
            terrain, title=f"{label}: obstacle cells by reason")), f"{label}: obstacle cells by reason"))
    return {
        "terrain": label, "source": terrain.source, "shape": list(terrain.shape), "crs": _crs_label(terrain.crs),
        "cell_size_m": list(terrain.cell_size), "start": list(start), "goals": {k: list(v) for k, v in goals.items()},
        "rows": rows, "routes": routes, "solutions": solutions, "figures": figs, "solve_seconds": timings,
        "unreachable": sum(1 for r in rows if not r["reachable"]),
    }


def table_markdown(rows: List[dict], conditions: List[str]) -> str:
    """The paper's Table I layout: per path, D, mean and max slope for each condition; N/A when unreachable."""
    terrains = list(dict.fromkeys(r["terrain"] for r in rows))
    by = {(r["terrain"], r["path"], r["condition"]): r for r in rows}
    head = "| Terrain | Path | " + " | ".join(
        f"{c} D (m) | {c} mean slope (deg) | {c} max slope (deg)" for c in conditions) + " |"
    lines = [head, "|" + "---|" * (2 + 3 * len(conditions))]
    notes = []
    for t in terrains:
        for p in dict.fromkeys(r["path"] for r in rows if r["terrain"] == t):
            cells = []
            for c in conditions:
                r = by[(t, p, c)]
                if r["reachable"]:
                    cells += [f"{r['length_m']:.2f}", f"{r['mean_slope_deg']:.2f}", f"{r['max_slope_deg']:.2f}"]
                else:
                    cells += ["N/A", "N/A", "N/A"]
                    notes.append(f"- {t} {p} {c}: {r['reason']}")
            lines.append(f"| {t} | {p} | " + " | ".join(cells) + " |")
    return "\n".join(lines + ([""] + notes if notes else []))


def simulate_study(terrain, route, out: OutputDir, *, config=None, slope_limit=None, prefix: str = "",
                   control_rate: Optional[float] = 20.0, initial_offset=(0.3, 0.4), label: str = "route",
                   progress=None) -> dict:
    """Local path, trajectory and closed-loop tracking of one route on the terrain's surface; files to ``out``.

    Writes ``trajectory.csv`` (t, s, x, y, map_x, map_y, lon, lat, vx, vy, ax, ay, speed, tpsm),
    ``simulation.csv`` (see :meth:`SimulationResult.to_csv`), ``tpsm_trace.csv``, and the figures of
    the local path, the speed profile, the tracking and the 3-D path.
    """
    from . import plots
    from .control import simulate
    from .local_path import TPSMConfig, terrain_surface, trajectory_from_route

    config = config or TPSMConfig(v0=2.0, rho=4.0, psi_dot_max=1.0)
    surface = terrain_surface(terrain)
    traj = trajectory_from_route(route, terrain, config, slope_limit=slope_limit, surface=surface)
    step = progress(f"simulating {label} ({traj.duration:.0f} s of driving)") if progress else None
    sim = simulate(traj, surface, control_rate=control_rate, initial_offset=initial_offset)
    if step:
        step.done()
    # trajectory samples every 0.1 s, with map and lon/lat coordinates
    t = np.linspace(0.0, traj.duration, max(2, int(math.ceil(traj.duration / 0.1)) + 1))
    smp = traj.sample(t)
    rows = terrain.shape[0]
    dx, dy = terrain.cell_size
    col, row = smp.position[:, 0] / dx, (rows - 1) - smp.position[:, 1] / dy
    mx, my = terrain.xy_of(row, col)
    if terrain.crs is not None:
        lon, lat = terrain.lonlat_of(row, col)
    else:
        lon = lat = np.full(len(t), np.nan)
    trace = traj.tpsm_trace  # built from the core on each access: once here
    phase_of = np.searchsorted([p["t0"] for p in trace], t, side="right") - 1
    outputs = [trace[max(0, k)]["output"] for k in phase_of]
    out.csv(f"{prefix}trajectory.csv",
            ["t", "s", "x", "y", "map_x", "map_y", "lon", "lat", "vx", "vy", "ax", "ay", "speed", "tpsm"],
            ([t[i], smp.s[i], smp.position[i, 0], smp.position[i, 1], float(mx[i]), float(my[i]), float(lon[i]),
              float(lat[i]), smp.velocity[i, 0], smp.velocity[i, 1], smp.acceleration[i, 0],
              smp.acceleration[i, 1], smp.speed[i], outputs[i]] for i in range(len(t))))
    out.csv(f"{prefix}tpsm_trace.csv", ["output", "rule", "cap", "s0", "s1", "t0", "t1", "v0", "v1", "accel",
                                        "p0", "p1", "p2", "p3", "p4"],
            ([p["output"], p["rule"], p["cap"], p["s0"], p["s1"], p["t0"], p["t1"], p["v0"], p["v1"], p["accel"],
              *[p["propositions"][f"p{k}"] for k in range(5)]] for p in traj.tpsm_trace))
    sim_path = out.file(f"{prefix}simulation.csv")
    sim.to_csv(sim_path)
    out.written.append(sim_path)
    figs = [
        (out.figure(f"{prefix}local_path.png", plots.plot_local_path(
            traj, title=f"{label}: local path, {len(traj.pieces)} pieces, corner radii "
                        f"{', '.join(f'{r:.2g}' for r in traj.corner_radii[:8])} m")),
         f"{label}: the route's local path: straight segments and fillet arcs over the shortcut waypoints"),
        (out.figure(f"{prefix}speed_profile.png", plots.plot_speed_profile(traj)),
         f"{label}: the speed profile along the path, coloured by TPSM output, with the speed limits"),
        (out.figure(f"{prefix}tracking.png", plots.plot_tracking(sim)),
         f"{label}: desired and actual x and y, and the tracking error (the paper's Figs. 5 and 6)"),
        (out.figure(f"{prefix}path_3d.png", plots.plot_path_3d(sim)),
         f"{label}: the car's path over the terrain surface"),
    ]
    return {"trajectory": traj, "simulation": sim, "figures": figs, "config": config.to_dict(),
            "summary": {"length_m": traj.length, "duration_s": traj.duration, "pieces": len(traj.pieces),
                        "corner_radii_m": traj.corner_radii.tolist(),
                        "tpsm": [f"{p['output']} (rule {p['rule']}, {p['cap']})" for p in traj.tpsm_trace],
                        **sim.summary()}}
