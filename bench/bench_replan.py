#!/usr/bin/env python
"""Benchmark offroad's incremental replanning against a full solve on the reference problem.

The reference problem is the one of ``bench_route.py`` (``peers.py``: an
n x n fractal terrain, seed 0, h = 2 m, the paper's weights, goal at the
centre cell), under the dry and the wet limit. A :class:`offroad.Replanner`
solves it once; then about 100 cells are blocked and the value function is
repaired (``Replanner.block``), and the same cells are freed again
(``Replanner.free``, a repair that lowers values). Each is compared with a
full solve on the changed map with the same (frozen) weights:

  full_solve_again   Replanner.solve_again(): value iteration on the same
                     graph (what the repair saves)
  full_solve_grid    offroad.solve_grid(..., weights=frozen): graph built and
                     solved from the arrays (what a caller without a Replanner
                     would do)

Cases (each ~100 cells):

  wall_near_start  a straight, 4-connected wall of 100 cells across the
                   optimal route from the start (the reachable cell nearest
                   to (n/10, n/10)), 40 cells along the route from it
  route_near_start 100 consecutive cells of that route, from its 20th cell
  random           100 random free cells anywhere
  wall_near_goal   a 100-cell wall across the route 30 cells before the goal:
                   the optimal routes of much of the grid pass there, so the
                   repair gives way to a full solve (max_fraction)

Every repaired value array and policy must equal the full solve's bit for bit
(np.array_equal), or the script exits with code 1. Times are medians of
``--repeat`` runs (time.perf_counter around the Python call; the C++ time of
the repair alone is reported too). The target: block + repair of the
``wall_near_start`` and ``route_near_start`` cases at least 10 times faster
than full_solve_again.

``--sweep`` also forces the repair (max_fraction = 1) for walls at several
places along the route (0.1 = near the start, 0.95 = near the goal) and
reports repair time against the share of the grid reset, next to the full
solve: where the two cross is what sets the default ``max_fraction``.

Usage:
  python bench/bench_replan.py [--n 1000] [--repeat 7] [--sweep] [--peers PATH] [--out FILE]

One JSON object goes to stdout, a short table to stderr.
Exit codes: 0 ok, 1 a repair differs from the full solve, 2 peers.py not found.
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

from _common import DEFAULT_PEERS, peers_or_none, write_report  # noqa: E402
TARGET_SPEEDUP = 10.0



def median(xs):
    return float(np.median(xs)) if xs else float("nan")


def wall_across(route_cells, k, length, shape):
    """`length` cells of a 4-connected straight wall through route cell k, perpendicular to the route there.

    4-connected, so that no diagonal move slips between two of its cells.
    """
    a = np.asarray(route_cells[max(0, k - 3)], float)
    b = np.asarray(route_cells[min(len(route_cells) - 1, k + 3)], float)
    d = (b - a) / np.linalg.norm(b - a)
    perp = np.array([-d[1], d[0]])
    centre = np.asarray(route_cells[k], float)

    def side(sign):
        out = []
        for t in np.arange(0.0, 2.0 * length, 0.1):
            p = tuple(int(v) for v in np.rint(centre + sign * t * perp))
            if out and p == out[-1]:
                continue
            if out and p[0] != out[-1][0] and p[1] != out[-1][1]:
                out.append((out[-1][0], p[1]))  # close the diagonal step
            out.append(p)
        return out

    right, left = side(1), side(-1)[1:]
    cells, seen = [], set()
    for pair in zip(right, left):
        for p in pair:
            if p not in seen and 0 <= p[0] < shape[0] and 0 <= p[1] < shape[1]:
                seen.add(p)
                cells.append(p)
    return np.array(cells[:length], dtype=np.int64)


def block_and_free(offroad, rp, cells, repeat, z, h, goal, limit, mask0):
    """Times block + repair, solve_again and solve_grid on the blocked map, free + repair; checks equality."""
    t_block, t_block_cpp, t_again, t_grid, t_free, t_free_cpp = [], [], [], [], [], []
    ok = True
    stats_b = stats_f = None
    values0 = rp.values
    policy0 = rp.policy
    weights = rp.weights
    mask = mask0.copy()
    mask[cells[:, 0], cells[:, 1]] = 1
    for _ in range(repeat):
        t0 = time.perf_counter()
        stats_b = rp.block(cells)
        t_block.append(time.perf_counter() - t0)
        t_block_cpp.append(stats_b.seconds)
        v_rep, p_rep = rp.values, rp.policy
        t0 = time.perf_counter()
        rp.solve_again()
        t_again.append(time.perf_counter() - t0)
        ok &= bool(np.array_equal(v_rep, rp.values) and np.array_equal(p_rep, rp.policy))
        t0 = time.perf_counter()
        fresh = offroad.solve_grid(z, h, goal, slope_limit=limit, obstacles=mask, weights=weights)
        t_grid.append(time.perf_counter() - t0)
        ok &= bool(np.array_equal(v_rep, fresh.values) and np.array_equal(p_rep, fresh.policy))
        del fresh
        t0 = time.perf_counter()
        stats_f = rp.free(cells)
        t_free.append(time.perf_counter() - t0)
        t_free_cpp.append(stats_f.seconds)
        ok &= bool(np.array_equal(rp.values, values0) and np.array_equal(rp.policy, policy0))
    n = z.size
    again = median(t_again)
    return {
        "cells": int(len(cells)),
        "block": {"mode": stats_b.mode, "reason": stats_b.reason, "reset": stats_b.reset,
                  "reset_fraction": stats_b.reset / n, "settled": stats_b.settled,
                  "values_changed": stats_b.values_changed, "time_s": median(t_block),
                  "cpp_time_s": median(t_block_cpp), "all_times_s": t_block},
        "free": {"mode": stats_f.mode, "reason": stats_f.reason, "settled": stats_f.settled,
                 "values_changed": stats_f.values_changed, "time_s": median(t_free),
                 "cpp_time_s": median(t_free_cpp), "all_times_s": t_free},
        "full_solve_again_s": again,
        "full_solve_grid_s": median(t_grid),
        "speedup_block_vs_solve_again": again / median(t_block),
        "speedup_block_vs_solve_grid": median(t_grid) / median(t_block),
        "speedup_free_vs_solve_again": again / median(t_free),
        "equal_to_full_solve": ok,
    }


def bench_limit(offroad, peers, z, limit_name, repeat, sweep, rng):
    n = z.shape[0]
    h = peers.H
    goal = (n // 2, n // 2)
    limit = {"dry": offroad.DRY_SLOPE_LIMIT, "wet": offroad.WET_SLOPE_LIMIT}[limit_name]
    t0 = time.perf_counter()
    rp = offroad.Replanner(z, h, goal, slope_limit=limit, weights="paper")
    t_first = time.perf_counter() - t0
    values = rp.values
    mask0 = np.zeros(z.shape, dtype=np.uint8)
    # the start: the reachable cell nearest to (n/10, n/10)
    fin = np.argwhere(np.isfinite(values))
    start = tuple(int(v) for v in fin[np.argmin(np.hypot(fin[:, 0] - n / 10, fin[:, 1] - n / 10))])
    route = np.asarray(rp.route(start).cells)
    free_cells = np.argwhere(np.isfinite(values))
    free_cells = free_cells[(free_cells[:, 0] != goal[0]) | (free_cells[:, 1] != goal[1])]
    cases = {
        "wall_near_start": wall_across(route, 40, 100, z.shape),
        "route_near_start": route[20:120],
        "random": free_cells[rng.choice(len(free_cells), 100, replace=False)],
        "wall_near_goal": wall_across(route, len(route) - 31, 100, z.shape),
    }
    out = {"limit": limit_name, "slope_limit": float(limit), "first_solve_s": t_first, "start": list(start),
           "route_cells": int(len(route)), "reachable_fraction": float(np.isfinite(values).mean()),
           "weights": list(rp.weights), "max_fraction": rp.max_fraction, "cases": {}}
    for name, cells in cases.items():
        cells = np.ascontiguousarray(cells, dtype=np.int64)
        keep = ~((cells[:, 0] == goal[0]) & (cells[:, 1] == goal[1]))
        out["cases"][name] = block_and_free(offroad, rp, cells[keep], repeat, z, h, goal, limit, mask0)
    if sweep:
        rp.max_fraction = 1.0
        rows = []
        for frac in (0.1, 0.3, 0.5, 0.7, 0.8, 0.9, 0.95):
            k = int(frac * (len(route) - 1))
            cells = wall_across(route, k, 100, z.shape)
            keep = ~((cells[:, 0] == goal[0]) & (cells[:, 1] == goal[1]))
            r = block_and_free(offroad, rp, cells[keep], max(3, repeat // 2), z, h, goal, limit, mask0)
            rows.append({"wall_at_route_fraction": frac, "reset_fraction": r["block"]["reset_fraction"],
                         "block_s": r["block"]["time_s"], "full_solve_again_s": r["full_solve_again_s"],
                         "ratio_block_over_full": r["block"]["time_s"] / r["full_solve_again_s"],
                         "equal_to_full_solve": r["equal_to_full_solve"]})
        rp.max_fraction = out["max_fraction"]
        out["sweep_forced_repair"] = rows
    targets = {}
    for name in ("wall_near_start", "route_near_start"):
        s = out["cases"][name]["speedup_block_vs_solve_again"]
        targets[name] = {"target": TARGET_SPEEDUP, "speedup": s, "met": bool(s >= TARGET_SPEEDUP)}
    out["targets"] = targets
    return out



def table(res):
    lines = [f"offroad replanning benchmark  n={res['n']}  repeat={res['repeat']}  (median seconds)"]
    for r in res["limits"]:
        lines.append(f"  [{r['limit']}] first solve {r['first_solve_s']:.4f} s, reachable {r['reachable_fraction']:.4f},"
                     f" start {tuple(r['start'])}, route {r['route_cells']} cells, max_fraction {r['max_fraction']}")
        for name, c in r["cases"].items():
            b, f = c["block"], c["free"]
            lines.append(
                f"    {name:<17} block {b['time_s'] * 1e3:8.3f} ms ({b['mode']}, reset {b['reset_fraction'] * 100:5.2f} %)"
                f"  free {f['time_s'] * 1e3:8.3f} ms ({f['mode']})  full {c['full_solve_again_s'] * 1e3:7.2f} ms"
                f" / grid {c['full_solve_grid_s'] * 1e3:7.2f} ms  speedup {c['speedup_block_vs_solve_again']:6.1f}x"
                f"  equal {c['equal_to_full_solve']}")
        for name, t in r["targets"].items():
            lines.append(f"    target {name}: {t['speedup']:.1f}x >= {t['target']:g}x  {'MET' if t['met'] else 'NOT met'}")
        for row in r.get("sweep_forced_repair", []):
            lines.append(f"    sweep: wall at {row['wall_at_route_fraction']:.2f} of the route, reset "
                         f"{row['reset_fraction'] * 100:5.1f} % -> repair {row['block_s'] * 1e3:7.2f} ms vs full "
                         f"{row['full_solve_again_s'] * 1e3:7.2f} ms (ratio {row['ratio_block_over_full']:.2f})")
    lines.append(f"  overall: {'OK' if res['ok'] else 'FAIL'}")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=1000, help="grid size n (n x n), default 1000")
    ap.add_argument("--repeat", type=int, default=7, help="runs per timing; the median is reported (default 7)")
    ap.add_argument("--sweep", action="store_true", help="also sweep forced repairs against the share reset")
    ap.add_argument("--limits", default="dry,wet", help="comma-separated limits (dry, wet)")
    ap.add_argument("--peers", type=Path, default=DEFAULT_PEERS, help=f"path of peers.py (default {DEFAULT_PEERS})")
    ap.add_argument("--out", type=Path, help="also write the JSON here (atomically)")
    a = ap.parse_args(argv)
    peers = peers_or_none(a.peers, "bench_replan")
    if peers is None:
        return 2
    peers_path = a.peers.resolve()
    import offroad

    z = peers.terrain(a.n)
    rng = np.random.default_rng(0)
    res = {
        "benchmark": "offroad incremental replanning vs full solve",
        "n": a.n, "h": peers.H, "repeat": a.repeat, "timer": "time.perf_counter, median of repeat",
        "peers_path": str(peers_path),
        "versions": {"offroad": offroad.__version__, "python": platform.python_version(), "numpy": np.__version__},
        "machine": {"platform": platform.platform(), "processor": platform.processor(), "cpus": os.cpu_count()},
        "date": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "limits": [bench_limit(offroad, peers, z, name.strip(), a.repeat, a.sweep, rng)
                   for name in a.limits.split(",")],
    }
    res["ok"] = all(c["equal_to_full_solve"] for r in res["limits"] for c in r["cases"].values()) and all(
        row["equal_to_full_solve"] for r in res["limits"] for row in r.get("sweep_forced_repair", []))
    res["targets_met"] = all(t["met"] for r in res["limits"] for t in r["targets"].values())
    text = json.dumps(res, indent=2)
    print(text)
    print(table(res), file=sys.stderr)
    if a.out:
        write_report(a.out, text)
    return 0 if res["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
