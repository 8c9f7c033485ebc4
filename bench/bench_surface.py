"""Speed of offroad.Surface: spline construction and evaluation on an n x n grid.

Times (medians of --repeat runs, time.perf_counter) Surface.from_grid on an
n x n random-walk terrain, vectorised evaluation of all six outputs and of z
alone at --points points (random over the grid, and along a path with small
steps, which is how an ODE integrator queries the surface), and scalar calls
from Python. Prints JSON to stdout. No assertions: this measures, it does not test.

    .venv/bin/python bench/bench_surface.py --n 1000 --points 1000000
"""
from __future__ import annotations

import argparse
import json
import sys

import numpy as np

import offroad
from _common import median_time  # noqa: E402  (bench/ is the script's folder)



def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1000, help="grid size n x n (default 1000)")
    ap.add_argument("--points", type=int, default=1_000_000, help="points per vectorised call (default 1e6)")
    ap.add_argument("--repeat", type=int, default=5, help="runs per timing, median reported (default 5)")
    ap.add_argument("--scalar-calls", type=int, default=100_000, help="scalar Python calls timed (default 1e5)")
    args = ap.parse_args(argv)

    rng = np.random.default_rng(0)
    n = args.n
    z = 300.0 + np.cumsum(np.cumsum(rng.normal(0.0, 0.05, (n, n)), axis=0), axis=1) / n
    build = median_time(lambda: offroad.Surface.from_grid(z, 1.0, (0.0, n - 1.0)), args.repeat)
    s = offroad.Surface.from_grid(z, 1.0, (0.0, n - 1.0))

    m = args.points
    xr, yr = rng.uniform(0, n - 1, m), rng.uniform(0, n - 1, m)
    t = np.linspace(0.0, 1.0, m)
    xp, yp = 10.0 + t * (n - 21.0), 10.0 + t * (n - 21.0) * 0.7  # a straight drive across the grid

    out = {
        "n": n,
        "points": m,
        "repeat": args.repeat,
        "from_grid_s": build,
        "from_grid_cells_per_s": n * n / build,
    }
    for name, (x, y) in {"random": (xr, yr), "path": (xp, yp)}.items():
        t_all = median_time(lambda: s.eval(x, y), args.repeat)
        t_z = median_time(lambda: s(x, y), args.repeat)
        out[f"eval_all_{name}_points_per_s"] = m / t_all
        out[f"eval_z_{name}_points_per_s"] = m / t_z
    k = args.scalar_calls
    xs, ys = xr[:k].tolist(), yr[:k].tolist()

    def scalar():
        for a, b in zip(xs, ys):
            s(a, b)

    out["scalar_python_call_s"] = median_time(scalar, args.repeat) / k
    json.dump(out, sys.stdout, indent=2)
    print()
    return 0


if __name__ == "__main__":
    sys.exit(main())
