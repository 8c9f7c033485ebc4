"""Per-call cost of the local path's grid checks on a large grid: segment_feasible and shortcut_route.

These read the caller's NumPy elevation and obstacle arrays in place (offroad::TerrainView); before
issue 13 each call copied the whole grid first. Run it with two builds (PYTHONPATH of each) to compare:

    .venv/bin/python bench/bench_terrain_view.py [--n 2000] [--repeat 40]

Prints the median milliseconds per call as JSON.
"""
from __future__ import annotations

import argparse
import json

import numpy as np

from offroad import _core

from _common import median_time  # noqa: E402  (bench/ is the script's folder)




def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=2000, help="grid size n (n x n), default 2000")
    ap.add_argument("--repeat", type=int, default=40, help="calls per timing; the median is reported (default 40)")
    a = ap.parse_args()
    n = a.n
    z = np.cumsum(np.random.default_rng(0).normal(0, 0.02, (n, n)), axis=1)
    obstacles = np.zeros((n, n), np.uint8)
    m = n // 2
    cells = np.array([[m, c] for c in range(m, m + 10)], dtype=np.int64)
    out = {
        "n": n,
        "segment_feasible_ms": 1e3 * median_time(
            lambda: _core.segment_feasible(z, 1.0, 1.0, obstacles, (m, m), (m + 3, m + 8), 0.5), a.repeat),
        "segment_feasible_no_mask_ms": 1e3 * median_time(
            lambda: _core.segment_feasible(z, 1.0, 1.0, None, (m, m), (m + 3, m + 8), 0.5), a.repeat),
        "shortcut_route_ms": 1e3 * median_time(lambda: _core.shortcut_route(z, 1.0, 1.0, obstacles, cells, 0.5), a.repeat),
    }
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
