#!/usr/bin/env python
"""Benchmark offroad.drive: replanning latency at 1000 x 1000 and the scenario suite.

Two parts, in one process:

latency   A 1000 x 1000 grid of 1 m cells (a smooth synthetic terrain, well
          inside the dry slope limit), the car driving 1.2 km from the south-west
          to the north-east corner through a field of hidden obstacles (seeded
          discs and fallen-tree lines on and near the prior route) that none of
          the map shows. Each replanning event (repair of the value function,
          state-space join search, the trajectories of the new plan) is timed
          with time.perf_counter in Python around the whole of it
          (ReplanEvent.seconds); p50, p99 and max over the events, and the
          parts: repair (C++), join search (C++), the rest (waypoints, TPSM,
          checks). The target: p99 <= 50 ms (20 Hz).

scenarios The suite of offroad.replanning.scenarios, each driven with and without
          occlusion: reached or not, driving time, driven length against the
          full-knowledge route (the route planned on the true map), replans,
          reversals, collisions (against every true obstacle).

Usage:
  python bench/bench_drive.py [--n 1000] [--seed 0] [--limit dry|wet] [--skip-latency] [--skip-scenarios] [--out FILE]

One JSON object goes to stdout, a table to stderr. Exit code 1 when a
scenario with a full-knowledge route is not reached or any collision happens.
"""
from __future__ import annotations

import argparse
import datetime
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

from _common import write_report  # noqa: E402

TARGET_P99_S = 0.050


def latency_case(n: int, seed: int, limit: float = None):
    import offroad
    from offroad.replanning import disc_mask, line_mask

    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:n, 0:n].astype(float)
    z = 3.0 * np.sin(xx / 97.0) * np.cos(yy / 131.0) + 0.002 * xx + 0.5 * np.sin((xx + yy) / 23.0)
    terrain = offroad.Terrain(z, cell_size=1.0)
    start, goal = (n - 21, 20), (20, n - 21)
    limit = offroad.DRY_SLOPE_LIMIT if limit is None else limit
    prior = offroad.solve_grid(z, 1.0, goal, slope_limit=limit).route(start)
    cells = np.asarray(prior.cells)
    hidden = np.zeros((n, n), dtype=bool)
    # obstacles on the prior route every ~25 m, and clutter near it
    for k in range(30, len(cells) - 30, 25):
        r, c = cells[k]
        if rng.random() < 0.5:
            hidden |= disc_mask((n, n), (r + rng.integers(-2, 3), c + rng.integers(-2, 3)), rng.uniform(1.5, 4.0))
        else:
            a = np.array([r, c]) + rng.integers(-6, 7, 2)
            b = a + rng.integers(-8, 9, 2)
            hidden |= line_mask((n, n), tuple(a), tuple(b), width=2)
    hidden[start] = hidden[goal] = False
    for cell in (start, goal):
        r, c = cell
        hidden[max(0, r - 3):r + 4, max(0, c - 3):c + 4] = False
    return terrain, start, goal, hidden, prior


def run_latency(n: int, seed: int, limit_name: str = "dry") -> dict:
    import offroad
    from offroad import TPSMConfig

    limit = {"dry": offroad.DRY_SLOPE_LIMIT, "wet": offroad.WET_SLOPE_LIMIT}[limit_name]
    terrain, start, goal, hidden, prior = latency_case(n, seed, limit)
    tic = time.perf_counter()
    r = offroad.drive(terrain, start, goal, true_obstacles=hidden, sensor_range=8.0, slope_limit=limit,
                      config=TPSMConfig(v0=2.0, rho=3.0))
    wall = time.perf_counter() - tic
    ev = [e for e in r.events if e.kind in ("replan", "extend", "stop")]
    secs = np.array([e.seconds for e in ev])
    repair = np.array([e.repair.seconds for e in ev])
    join = np.array([(e.join or {}).get("seconds", 0.0) for e in ev])
    out = {
        "n": n, "seed": seed, "limit": limit_name, "reached": r.reached, "reason": r.reason, "events": len(ev),
        "prior_route_m": prior.length_m, "driven_m": r.driven_length_m, "drive_s": r.duration,
        "wall_s": wall, "reversals": r.reversals, "collisions": len(r.collisions), "retimes": r.retimes,
    }
    if len(secs):
        out.update({
            "event_p50_ms": 1e3 * float(np.percentile(secs, 50)), "event_p99_ms": 1e3 * float(np.percentile(secs, 99)),
            "event_max_ms": 1e3 * float(secs.max()),
            "repair_p50_ms": 1e3 * float(np.percentile(repair, 50)), "repair_p99_ms": 1e3 * float(np.percentile(repair, 99)),
            "join_p50_ms": 1e3 * float(np.percentile(join, 50)), "join_p99_ms": 1e3 * float(np.percentile(join, 99)),
            "rest_p50_ms": 1e3 * float(np.percentile(secs - repair - join, 50)),
            "rest_p99_ms": 1e3 * float(np.percentile(secs - repair - join, 99)),
            "target_p99_ms": 1e3 * TARGET_P99_S, "meets_target": bool(np.percentile(secs, 99) <= TARGET_P99_S),
        })
    return out


def run_scenarios() -> list:
    from offroad.replanning.scenarios import SCENARIOS, full_knowledge, reachable_with_full_knowledge

    rows = []
    for name in sorted(SCENARIOS):
        sc = SCENARIOS[name]()
        ok_full = reachable_with_full_knowledge(sc)
        ideal = full_knowledge(sc).length_m if ok_full else None
        for occlusion in (False, True):
            tic = time.perf_counter()
            r = sc.drive(occlusion=occlusion)
            wall = time.perf_counter() - tic
            ev = [e.seconds for e in r.events if e.kind in ("replan", "extend", "stop")]
            rows.append({
                "scenario": name, "occlusion": occlusion, "full_knowledge_route": ok_full,
                "reached": r.reached, "expected": ok_full == r.reached and (ok_full or "sealed off" in r.reason),
                "time_s": r.duration, "driven_m": r.driven_length_m, "full_knowledge_m": ideal,
                "ratio": (r.driven_length_m / ideal) if ideal else None, "replans": r.replans,
                "reversals": r.reversals, "reverse_m": r.reverse_length_m, "collisions": len(r.collisions),
                "event_max_ms": 1e3 * max(ev) if ev else None, "wall_s": wall, "reason": r.reason,
            })
    return rows


def table(lat, rows) -> str:
    lines = []
    if lat:
        lines.append(f"latency ({lat['n']} x {lat['n']}, {lat['limit']}, {lat['events']} events, reached={lat['reached']}): "
                     f"p50 {lat.get('event_p50_ms', float('nan')):.1f} ms, p99 {lat.get('event_p99_ms', float('nan')):.1f} ms, "
                     f"max {lat.get('event_max_ms', float('nan')):.1f} ms (repair p99 {lat.get('repair_p99_ms', float('nan')):.1f}, "
                     f"join p99 {lat.get('join_p99_ms', float('nan')):.1f}, rest p99 {lat.get('rest_p99_ms', float('nan')):.1f})")
    if rows:
        lines.append(f"{'scenario':<24} {'occl':>4} {'reached':>7} {'time s':>7} {'driven m':>8} {'full m':>7} "
                     f"{'ratio':>5} {'replans':>7} {'rev':>3} {'coll':>4}")
        for r in rows:
            full = f"{r['full_knowledge_m']:.1f}" if r["full_knowledge_m"] else "-"
            ratio = f"{r['ratio']:.2f}" if r["ratio"] else "-"
            lines.append(f"{r['scenario']:<24} {'yes' if r['occlusion'] else 'no':>4} {str(r['reached']):>7} "
                         f"{r['time_s']:7.1f} {r['driven_m']:8.1f} {full:>7} {ratio:>5} {r['replans']:7d} "
                         f"{r['reversals']:3d} {r['collisions']:4d}")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=1000, help="latency grid size n (n x n), default 1000")
    ap.add_argument("--seed", type=int, default=0, help="seed of the hidden obstacles (default 0)")
    ap.add_argument("--limit", choices=("dry", "wet"), default="dry", help="slope limit of the latency drive")
    ap.add_argument("--skip-latency", action="store_true")
    ap.add_argument("--skip-scenarios", action="store_true")
    ap.add_argument("--out", type=Path, help="also write the JSON here (atomically)")
    a = ap.parse_args(argv)
    import offroad

    lat = None if a.skip_latency else run_latency(a.n, a.seed, a.limit)
    rows = [] if a.skip_scenarios else run_scenarios()
    report = {"benchmark": "bench_drive", "when": datetime.datetime.now().isoformat(timespec="seconds"),
              "machine": platform.platform(), "offroad": offroad.__version__, "latency": lat, "scenarios": rows}
    text = json.dumps(report, indent=2)
    print(text)
    print(table(lat, rows), file=sys.stderr)
    if a.out:
        write_report(a.out, text)
    bad = [r for r in rows if not r["expected"] or r["collisions"]]
    if lat and lat["collisions"]:
        bad.append(lat)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
