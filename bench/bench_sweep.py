#!/usr/bin/env python
"""Benchmark offroad's trafficability sweep: its overhead over the solves, and its speed-up on Dask.

The reference problem of ``peers.py`` (shared with the other benchmarks):
``peers.terrain(n)``, h = 2 m, written as a float64 GeoTIFF in UTM 15N
(EPSG:32615, north-west corner at 500000 E, 4400000 N) into a temporary folder,
with a sites CSV (name,x,y in map coordinates, at cell centres) and a sweep
spec (TOML): ``--starts`` start sites (default 2, near opposite corners) and
``--goals`` goal sites (default 16, on a near-square lattice over the grid;
the grid has no obstacles, so every site is on a free cell), the weather as
``conditions = ["dry", "wet"]``, one vehicle with the default limits and
weights = "paper". Solves: 2 conditions x goals x 1 vehicle (32 by default),
each read for the routes of every start.

Threads: ``offroad.limits.threads`` is the most threads one solve may use
(default OFFROAD_THREADS, else OMP_NUM_THREADS, else the machine's); the
solver runs two threads on grids of >= 2^18 cells when it is >= 2. Dask's
nanny sets OMP_NUM_THREADS=1 in the workers it starts, so a sweep worker
solves on one thread; the workers' setting is read with client.run and
reported (``threads``).

Everything is timed in this one process (time.perf_counter), in ``--repeat``
rounds; each round runs, in this order:

  pure_threads_1     offroad.solve_grid(terrain, goal_cell, slope_limit=...,
                     weights="paper") for every job with limits.threads = 1,
                     the terrain loaded once (by offroad.load_terrain, as a
                     worker loads it), only the calls timed and summed
  serial_threads_1   offroad.sweep(spec.toml, workers=0) with limits.threads
                     = 1, after offroad.sweeps.clear_cache(): the spec, the
                     terrain load, the solves, the routes of every start, the
                     preview and the result
  pure_threads_default, serial_threads_default
                     the same with limits.threads = 0 (the default; set back
                     to 0 after each pair in any case)
  dask_1, dask_2     offroad.sweep(spec.toml, client) on a LocalCluster of 1
                     and of 2 workers (processes, one thread each, 127.0.0.1,
                     the dashboard on a free port of 127.0.0.1)

The two clusters and their clients are started before the first round, and
the workers' imports warmed; each Dask run clears the workers' terrain caches
first (client.run(offroad.sweeps.clear_cache)), so each worker's terrain load
is inside the timed part. Interleaving the rounds spreads the machine's
drifting load over all the figures; the medians are reported, every time is
kept.

Figures: overhead per solve = (serial - pure) / solves at the same thread
count, and that as a fraction of the mean solve at that count (target < 0.10,
judged on threads = 1, as a worker solves; overhead_in_sweep_* is the same
against the serial sweep's own stats()["solve_s"]); speed-up = dask_1 /
dask_2 (target >= 1.7); dask_2_vs_serial_default = serial_threads_default /
dask_2, what a user of this machine gains from Dask over one process whose
solver uses its default threads; solve_threads_speedup = pure_threads_1 /
pure_threads_default. Diagnostics: the sweep's own stats() (solve_s: seconds
inside solve_grid, summed over its tasks; task_s), each worker's tasks, busy
seconds, solve seconds, terrain load seconds (offroad.sweeps.cache_info) and
CPU seconds, the end imbalance (busiest minus idlest worker), the time
outside the busiest worker's tasks, the cores one solve uses (CPU seconds of
this process over the wall time), and the machine's load from /proc/stat:
the cores others used during each run (the machine is shared; runs where
others used more than DISTURBED_CORES are listed as disturbed).

Correctness: the routes tables (SweepResult.routes()) of every serial and
Dask run must equal the first serial run's (pyarrow Table.equals), or the
script exits with code 1 after printing the report. The pure solves'
iteration counts are compared with the serial sweep's at the same thread
count (information).

Usage:
  python bench/bench_sweep.py [--n 1000] [--goals 16] [--starts 2] [--repeat 3]
                              [--peers PATH] [--out FILE]

One JSON object goes to stdout, a short table to stderr; --out FILE also writes
the JSON to FILE (atomically: temp file, then os.replace).
Exit codes: 0 ok, 1 the routes tables differ, 2 peers.py not found (or
offroad / distributed / rasterio cannot be imported).
"""
from __future__ import annotations

import argparse
import contextlib
import datetime
import json
import math
import os
import platform
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from _common import DEFAULT_PEERS, REPO, peers_or_none, write_report  # noqa: E402

TARGET_OVERHEAD_FRACTION = 0.10
TARGET_SPEEDUP = 1.7
CRS = "EPSG:32615"
WEST, NORTH = 500000.0, 4400000.0  # the grid's north-west corner [m]
CONDITIONS = ("dry", "wet")
#: (label, limits.threads): the thread settings of the pure solves and the serial sweep; 0 is the default.
THREADS = (("threads_1", 1), ("threads_default", 0))
KINDS = ("pure_threads_1", "serial_threads_1", "pure_threads_default", "serial_threads_default", "dask_1", "dask_2")
#: A run during which others used more cores than this is reported as disturbed.
DISTURBED_CORES = 0.2


# --- the problem --------------------------------------------------------------------------------------------
def lattice(count: int, n: int, margin: float):
    """``count`` cells (row, col) spread over an n x n grid: a near-square lattice, ``margin`` of the side kept
    clear at each edge, rows filled first."""
    cols = max(1, math.ceil(math.sqrt(count)))
    rows = max(1, math.ceil(count / cols))

    def at(k, m):
        lo, hi = margin * (n - 1), (1 - margin) * (n - 1)
        return int(round(lo + (hi - lo) * (k + 0.5) / m))

    return [(at(k // cols, rows), at(k % cols, cols)) for k in range(count)]


def start_cells(count: int, n: int):
    """Start cells near opposite corners (then the other two, then a lattice): (n/10, n/10), (9n/10, 9n/10), ..."""
    a, b = int(round(0.1 * (n - 1))), int(round(0.9 * (n - 1)))
    corners = [(a, a), (b, b), (a, b), (b, a)]
    if count <= len(corners):
        return corners[:count]
    return corners + lattice(count - len(corners), n, 0.05)


def cell_xy(cell, h):
    """Map (x, y) of a cell's centre."""
    r, c = cell
    return WEST + (c + 0.5) * h, NORTH - (r + 0.5) * h


def write_problem(folder: Path, z: np.ndarray, h: float, starts, goals) -> Path:
    """dem.tif, sites.csv and sweep.toml in ``folder``; returns the spec's path."""
    import rasterio
    from rasterio.transform import from_origin

    n_rows, n_cols = z.shape
    with rasterio.open(folder / "dem.tif", "w", driver="GTiff", width=n_cols, height=n_rows, count=1,
                       dtype="float64", crs=CRS, transform=from_origin(WEST, NORTH, h, h)) as ds:
        ds.write(np.asarray(z, dtype=np.float64), 1)
    lines = ["name,x,y"]
    for name, cell in list(starts.items()) + list(goals.items()):
        x, y = cell_xy(cell, h)
        lines.append(f"{name},{x!r},{y!r}")
    (folder / "sites.csv").write_text("\n".join(lines) + "\n", encoding="utf-8")
    names = lambda d: "[" + ", ".join(f'"{k}"' for k in d) + "]"  # noqa: E731
    toml = "\n".join([
        "[terrain]", 'path = "dem.tif"', "",
        "[sites]", 'path = "sites.csv"', "",
        "[routes]", f"starts = {names(starts)}", f"goals = {names(goals)}", "",
        "[weather]", "conditions = " + "[" + ", ".join(f'"{c}"' for c in CONDITIONS) + "]", "",
        "[[vehicles]]", 'name = "car"', 'weights = "paper"', "",
    ])
    spec = folder / "sweep.toml"
    spec.write_text(toml, encoding="utf-8")
    return spec


class Bench:
    """The problem on disk and in memory: the spec's path, the terrain, the jobs, the sites' cells, the clients."""

    def __init__(self, offroad, folder: Path, peers, n: int, starts: dict, goals: dict):
        from offroad.sweeps import decide_days, load_spec, plan_jobs

        self.offroad, self.clients, self.h, self.plain = offroad, {}, float(peers.H), None
        # read before any cluster starts: the core takes its default from the environment when first asked, and
        # a Nanny sets OMP_NUM_THREADS=1 in this process's environment too (before spawning its worker)
        self.threads_at_start = offroad.limits.threads
        self.env_at_start = thread_env()
        z = peers.terrain(n)
        self.spec_path = write_problem(folder, z, self.h, starts, goals)
        del z
        spec = load_spec(self.spec_path)
        _, labels, _ = decide_days(spec)
        self.jobs = plan_jobs(spec, labels)
        self.terrain = offroad.load_terrain(folder / "dem.tif")
        self.cells = {s.name: tuple(self.terrain.to_cell((s.a, s.b), s.coords)) for s in spec.sites}
        expect = {**starts, **goals}
        moved = {k: (c, expect[k]) for k, c in self.cells.items() if c != tuple(expect[k])}
        blocked = {k: c for k, c in self.cells.items() if self.terrain.obstacles[c]}
        if moved or blocked:
            raise ValueError(f"sites not where they were put {moved} or on obstacles {blocked}")


# --- the timings ----------------------------------------------------------------------------------------------
CLK_TCK = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100


def proc_stat():
    """(busy, total) jiffies of the whole machine (/proc/stat's first line; busy = total - idle - iowait), or
    None off Linux. The machine is shared: what this benchmark did not use was someone else's."""
    try:
        with open("/proc/stat") as f:
            v = [int(x) for x in f.readline().split()[1:]]
    except (OSError, ValueError):
        return None
    total = sum(v[:8])  # user nice system idle iowait irq softirq steal (guest is inside user)
    return total - v[3] - v[4], total


class Probe:
    """Around a timed run: its wall time, this process's CPU seconds (all threads; add the workers' with
    ``extra_cpu``) and the machine's busy cores over it, from which the cores others used."""

    def __enter__(self):
        self.s0, self.c0, self.t0 = proc_stat(), time.process_time(), time.perf_counter()
        return self

    def __exit__(self, *exc):
        self.wall = time.perf_counter() - self.t0
        self.cpu = time.process_time() - self.c0
        s1 = proc_stat()
        self.busy = (s1[0] - self.s0[0]) / CLK_TCK if s1 and self.s0 else float("nan")
        return False

    def load(self, extra_cpu: float = 0.0) -> dict:
        own = self.cpu + extra_cpu
        w = self.wall if self.wall > 0 else float("nan")
        return {"own_cpu_s": own, "own_cores": own / w, "machine_busy_cores": self.busy / w,
                "other_cores": (self.busy - own) / w}


@contextlib.contextmanager
def solver_threads(offroad, n: int):
    """``offroad.limits.threads = n`` (0: the default) inside; back to the default (0) after, in any case."""
    offroad.limits.threads = n
    try:
        yield offroad.limits.threads
    finally:
        offroad.limits.threads = 0


def pure_solves(b: Bench) -> dict:
    """Every job's solve_grid on the loaded terrain: the wall seconds summed over the calls, this process's CPU
    seconds over them, per-job seconds, iterations and reachable fractions, the machine's load."""
    wall = cpu = 0.0
    each, iterations, reach = [], [], []
    with Probe() as probe:
        for job in b.jobs:
            c0, t0 = time.process_time(), time.perf_counter()
            sol = b.offroad.solve_grid(b.terrain, b.cells[job.goal], slope_limit=job.slope_limit,
                                       weights=job.weights, method=job.method)
            t = time.perf_counter() - t0
            cpu += time.process_time() - c0
            wall += t
            each.append(t)
            iterations.append(int(sol.iterations))
            reach.append(float(np.isfinite(sol.values).mean()))
            del sol
    return {"wall_s": wall, "cpu_s": cpu, "each_s": each, "iterations": iterations, "reach": reach,
            "load": {"wall_s": probe.wall, **probe.load()}}


_PLAIN = {}


def _plain_init(dem: str):
    """A plain worker process (no Dask): the terrain loaded once, one solver thread, as a sweep worker has."""
    import offroad

    offroad.limits.threads = 1
    _PLAIN["offroad"], _PLAIN["terrain"] = offroad, offroad.load_terrain(dem)


def _plain_solve(args):
    goal, limit, weights, method = args
    off = _PLAIN["offroad"]
    return int(off.solve_grid(_PLAIN["terrain"], goal, slope_limit=limit, weights=weights, method=method).iterations)


def start_plain_pool(b: "Bench", processes: int = 2):
    """A pool of plain processes (multiprocessing, spawn), warmed: the machine's own ceiling for two solves at a
    time, with nothing of Dask in between."""
    import multiprocessing as mp

    pool = mp.get_context("spawn").Pool(processes, initializer=_plain_init, initargs=(str(b.spec_path.parent /
                                                                                          "dem.tif"),))
    pool.map(_plain_solve, [(b.cells[b.jobs[0].goal], b.jobs[0].slope_limit, b.jobs[0].weights, "value_iteration")]
             * processes, chunksize=1)
    return pool


def plain_run(b: "Bench", pool) -> dict:
    """Every job's solve on the plain pool, one job at a time to a free process (as Dask hands them out)."""
    import psutil  # a dependency of distributed

    args = [(b.cells[j.goal], j.slope_limit, j.weights, j.method) for j in b.jobs]
    procs = [psutil.Process(p.pid) for p in pool._pool]  # noqa: SLF001 - the pool's processes, for their CPU time

    def cpu():
        return sum(t.user + t.system for t in (p.cpu_times() for p in procs))

    c0 = cpu()
    with Probe() as probe:
        its = pool.map(_plain_solve, args, chunksize=1)
    return {"wall_s": probe.wall, "iterations": its, "load": {"wall_s": probe.wall, **probe.load(cpu() - c0)}}


def worker_cpu():
    """This process's CPU seconds (all threads); runs on the workers."""
    return time.process_time()


def thread_env() -> dict:
    return {k: os.environ.get(k) for k in ("OFFROAD_THREADS", "OMP_NUM_THREADS")}


def worker_threads():
    """offroad.limits.threads and the environment's OFFROAD_THREADS, OMP_NUM_THREADS; runs on the workers."""
    import offroad

    return {"limits_threads": offroad.limits.threads, **thread_env()}


def warm_worker():
    """Imports what a task needs (offroad, rasterio for the GeoTIFF); runs on the workers."""
    import offroad
    import rasterio

    return offroad.__version__, rasterio.__version__


def start_clusters(b: Bench, sizes=(1, 2)):
    """A LocalCluster and Client of each size into ``b.clients`` ({k: (cluster, client)}), as offroad.sweep
    starts them (offroad.sweeps.local_cluster), workers warmed."""
    from offroad.sweeps import local_cluster

    for k in sizes:
        client, cluster = local_cluster(k)
        b.clients[k] = (cluster, client)
        client.wait_for_workers(k)
        client.run(warm_worker)


def close_clusters(b: Bench):
    for k in sorted(b.clients, reverse=True):  # the last started first: each restores the log levels it found
        cluster, client = b.clients.pop(k)
        client.close()
        cluster.close()


def dask_run(b: Bench, client):
    """(result, diagnostics) of one timed sweep on ``client``, the workers' caches cleared first."""
    client.run(b.offroad.sweeps.clear_cache)
    cpu0 = client.run(worker_cpu)
    with Probe() as probe:
        res = b.offroad.sweep(b.spec_path, client)
    cpu1 = client.run(worker_cpu)
    caches = client.run(b.offroad.sweeps.cache_info)
    cpu = {a: cpu1[a] - cpu0[a] for a in cpu0}
    return res, sweep_diagnostics(res, probe, caches, cpu)


def sweep_diagnostics(res, probe, caches=None, cpu=None):
    """The sweep's stats and, per worker process, its tasks, busy seconds (the tasks' total_s, terrain load
    included), solve seconds, terrain loads, CPU seconds; the end imbalance, the time outside the busiest
    worker's tasks, the machine's load."""
    wall, st, per = probe.wall, res.stats(), {}
    blank = lambda pid: {"pid": pid, "tasks": 0, "busy_s": 0.0, "solve_s": 0.0}  # noqa: E731
    for r in res.results:
        s = r["stats"]
        w = per.setdefault(s["pid"], blank(s["pid"]))
        w["tasks"] += 1
        w["busy_s"] += s["total_s"]
        w["solve_s"] += s["solve_s"]
    for addr, c in (caches or {}).items():
        w = per.setdefault(c["pid"], blank(c["pid"]))
        w.update(address=addr, terrain_loads=c["loads"], terrain_load_s=c["load_s"], cache_hits=c["hits"])
        if cpu and addr in cpu:
            w["cpu_s"] = cpu[addr]
    workers = sorted(per.values(), key=lambda w: w["pid"])
    busy = [w["busy_s"] for w in workers if w["tasks"]] or [0.0]
    return {
        "wall_s": wall,
        "stats": {k: st[k] for k in ("solves", "tasks", "rows", "unique_routes", "solve_s", "task_s", "mode",
                                     "workers", "seconds")},
        "per_worker": workers,
        "busiest_worker_s": max(busy),
        "end_imbalance_s": max(busy) - min(busy),
        "outside_tasks_s": wall - max(busy),  # the spec, scheduling, transfers, the preview, the result
        "utilisation": st["task_s"] / (max(1, len(busy)) * wall) if wall > 0 else float("nan"),
        **probe.load(sum(cpu.values()) if cpu else 0.0),
    }


class Record:
    """Every round's times, runs (their diagnostics), routes checks and the solves' details."""

    def __init__(self):
        self.times = {k: [] for k in KINDS}
        self.extra = {k: [] for k in ("pure_threads_1_cpu", "pure_threads_default_cpu", "serial_threads_1_solve",
                                      "serial_threads_default_solve")}
        self.runs = {k: [] for k in KINDS}
        self.times["plain_2"], self.runs["plain_2"] = [], []  # no routes: the solves alone, on two processes
        self.equal = {k: [] for k in KINDS if not k.startswith("pure")}
        self.per_job = {label: [] for label, _ in THREADS}
        self.iterations, self.reach, self.threads_used = {}, {}, {}
        self.reference = None

    def routes(self, kind: str, res):
        routes = res.routes()
        if self.reference is None:
            self.reference = routes
        self.equal[kind].append(bool(routes.equals(self.reference)))


def run_round(b: Bench, rec: Record):
    """One round: the pure solves and the serial sweep at each thread setting, then Dask on 1 and 2 workers."""
    from offroad.sweeps import clear_cache

    for label, n in THREADS:
        with solver_threads(b.offroad, n) as used:
            rec.threads_used[label] = used
            p = pure_solves(b)
            clear_cache()
            with Probe() as probe:
                res = b.offroad.sweep(b.spec_path, workers=0)
        rec.times["pure_" + label].append(p["wall_s"])
        rec.extra[f"pure_{label}_cpu"].append(p["cpu_s"])
        rec.runs["pure_" + label].append(p["load"])
        rec.per_job[label].append(p["each_s"])
        rec.iterations.setdefault("pure_" + label, p["iterations"])
        rec.reach.setdefault(label, p["reach"])
        rec.times["serial_" + label].append(probe.wall)
        rec.extra[f"serial_{label}_solve"].append(res.stats()["solve_s"])
        rec.runs["serial_" + label].append(sweep_diagnostics(res, probe))
        rec.iterations.setdefault("serial_" + label, [int(r["stats"]["iterations"]) for r in res.results])
        rec.routes("serial_" + label, res)
        del res
    if b.plain is not None:
        p = plain_run(b, b.plain)
        rec.times["plain_2"].append(p["wall_s"])
        rec.runs["plain_2"].append(p["load"])
        rec.iterations.setdefault("plain_2", p["iterations"])
    for k in sorted(b.clients):
        res, diag = dask_run(b, b.clients[k][1])
        rec.times[f"dask_{k}"].append(diag["wall_s"])
        rec.runs[f"dask_{k}"].append(diag)
        rec.routes(f"dask_{k}", res)
        del res


def median(xs):
    return float(statistics.median(xs))


# --- the report -------------------------------------------------------------------------------------------------
def compute_figures(rec: Record, solves: int) -> dict:
    """The medians and the figures made of them (see the module docstring); None where not finite."""
    med = {k: median(v) for k, v in {**rec.times, **rec.extra}.items() if v}
    f = {}
    for label, _ in THREADS:
        pure, serial, inside = med["pure_" + label], med["serial_" + label], med[f"serial_{label}_solve"]
        f.update({
            f"pure_{label}_s": pure,
            f"pure_{label}_per_solve_s": pure / solves,
            f"pure_{label}_cpu_over_wall": med[f"pure_{label}_cpu"] / pure,
            f"serial_{label}_s": serial,
            f"serial_{label}_stats_solve_s": inside,
            f"overhead_{label}_per_solve_s": (serial - pure) / solves,
            f"overhead_{label}_fraction": (serial - pure) / pure,
            f"overhead_in_sweep_{label}_per_solve_s": (serial - inside) / solves,
            f"overhead_in_sweep_{label}_fraction": (serial - inside) / inside,
        })
    f.update({
        "solve_threads_speedup": med["pure_threads_1"] / med["pure_threads_default"],
        "dask_1_s": med["dask_1"],
        "dask_2_s": med["dask_2"],
        "speedup": med["dask_1"] / med["dask_2"],
        "dask_2_vs_serial_default": med["serial_threads_default"] / med["dask_2"],
        "dask_1_vs_serial_threads_1": med["serial_threads_1"] / med["dask_1"],
    })
    if med.get("plain_2"):
        f.update({
            "plain_2_s": med["plain_2"],
            # two plain processes against the solves one at a time on one thread: what two solves at once get
            # from this machine, the ceiling of any 2-worker speed-up here
            "plain_2_speedup": med["pure_threads_1"] / med["plain_2"],
            "speedup_of_ceiling": (med["dask_1"] / med["dask_2"]) / (med["pure_threads_1"] / med["plain_2"]),
        })
    return {k: (v if math.isfinite(v) else None) for k, v in f.items()}


def targets(f: dict) -> dict:
    over, speed = f["overhead_threads_1_fraction"], f["speedup"]
    return {
        "overhead_fraction": {"target": f"< {TARGET_OVERHEAD_FRACTION}", "value": over,
                              "met": bool(over is not None and over < TARGET_OVERHEAD_FRACTION),
                              "judged_on": "limits.threads = 1, as a sweep worker solves"},
        "speedup": {"target": f">= {TARGET_SPEEDUP}", "value": speed,
                    "met": bool(speed is not None and speed >= TARGET_SPEEDUP)},
    }


def machine_load(rec: Record) -> dict:
    """The cores others used, over every timed run: median, max, the disturbed runs, each run's figures."""
    others = [r["other_cores"] for v in rec.runs.values() for r in v if math.isfinite(r["other_cores"])]
    disturbed = [{"kind": k, "round": i, "other_cores": r["other_cores"]} for k, v in rec.runs.items()
                 for i, r in enumerate(v) if r["other_cores"] > DISTURBED_CORES]
    return {
        "other_cores_median": median(others) if others else None,
        "other_cores_max": max(others) if others else None,
        "disturbed_above_cores": DISTURBED_CORES,
        "disturbed_runs": disturbed,
        "by_run": {k: [{x: r[x] for x in ("own_cores", "other_cores", "machine_busy_cores")} for r in v]
                   for k, v in rec.runs.items()},
    }


def solves_detail(b: Bench, rec: Record) -> dict:
    """Per thread setting and condition: the median seconds of each job over the rounds (mean, min, max of
    them), and the reachable fraction of the grid."""
    out = {}
    for label, _ in THREADS:
        job_med = np.median(np.array(rec.per_job[label]), axis=0)
        by = {c: [float(job_med[i]) for i, j in enumerate(b.jobs) if any(cond == c for _, cond in j.uses)] for c in CONDITIONS}
        out[label] = {c: {"mean_s": float(np.mean(v)), "min_s": float(np.min(v)), "max_s": float(np.max(v)),
                          "reachable_fraction": float(np.mean([rec.reach[label][i] for i, j in enumerate(b.jobs)
                                                               if any(cond == c for _, cond in j.uses)]))}
                      for c, v in by.items() if v}
    return out


def pick(rec: Record, kind: str) -> dict:
    """The run of ``kind`` whose wall time is the median one."""
    ts = rec.times[kind]
    i = int(np.argsort(ts)[(len(ts) - 1) // 2])
    return {"round": i, **rec.runs[kind][i]}


def threads_info(b: Bench, rec: Record) -> dict:
    """This process's thread settings and the workers' (client.run(worker_threads))."""
    workers = {f"dask_{k}": b.clients[k][1].run(worker_threads) for k in sorted(b.clients)}
    return {
        "this_process": {"at_start": b.threads_at_start, **rec.threads_used},
        "env_at_start": b.env_at_start,
        "env_after_clusters": thread_env(),
        "workers": workers,
        "workers_all_one": all(w["limits_threads"] == 1 for v in workers.values() for w in v.values()),
    }


def build_report(a, peers_path, b: Bench, rec: Record, threads: dict, versions: dict) -> dict:
    solves = len(b.jobs)
    figures = compute_figures(rec, solves)
    routes_equal = all(all(v) for v in rec.equal.values())
    it = rec.iterations
    return {
        "benchmark": "offroad trafficability sweep: overhead and Dask speed-up",
        "n": a.n, "h": b.h, "crs": CRS,
        "solves": solves, "goals": a.goals, "starts": a.starts, "vehicles": 1, "conditions": list(CONDITIONS),
        "repeat": a.repeat,
        "timer": "time.perf_counter; medians of repeat rounds, each: " + ", ".join(KINDS + ("plain_2",)),
        "peers_path": str(peers_path),
        "threads": threads,
        "figures": figures,
        "targets": targets(figures),
        "routes_equal": routes_equal,
        "routes_equal_each_run": rec.equal,
        "iterations_match_serial": {label: bool(it["pure_" + label] == it["serial_" + label]) for label, _ in THREADS},
        "iterations_same_for_both_thread_settings": bool(it["pure_threads_1"] == it["pure_threads_default"]),
        "iterations_total": {k: int(sum(v)) for k, v in it.items()},
        "times_s": {**rec.times, **rec.extra},
        "solves_detail": solves_detail(b, rec),
        "machine_load": machine_load(rec),
        "serial": {label: pick(rec, "serial_" + label) for label, _ in THREADS},
        "dask": {f"dask_{k}": pick(rec, f"dask_{k}") for k in sorted(b.clients)},
        "versions": versions,
        "machine": {"platform": platform.platform(), "cpu_count": os.cpu_count(),
                    "usable_cpus": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None},
        "date_utc": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
        "ok": routes_equal,
    }


def _met(t: dict) -> str:
    return "MET" if t["met"] else "NOT met"


def _num(x, fmt: str) -> str:
    return format(x, fmt) if x is not None else "n/a"


def table(res: dict) -> str:
    f, t, th = res["figures"], res["targets"], res["threads"]
    workers = sorted({w["limits_threads"] for v in th["workers"].values() for w in v.values()})
    lines = [f"offroad sweep benchmark  n={res['n']}  solves={res['solves']}  repeat={res['repeat']}  "
             f"cpus={res['machine']['cpu_count']}  (median seconds)",
             f"  threads: default here {th['this_process'].get('threads_default')}, in the Dask workers {workers}"]
    for label, _ in THREADS:
        name = label.replace("threads_", "threads=")
        lines.append(f"  pure solves  {name:<15} {f[f'pure_{label}_s']:8.3f} s  "
                     f"({f[f'pure_{label}_per_solve_s'] * 1e3:.1f} ms/solve, "
                     f"{_num(f[f'pure_{label}_cpu_over_wall'], '.2f')} cores)")
        lines.append(f"  serial sweep {name:<15} {f[f'serial_{label}_s']:8.3f} s  (its own solve_s "
                     f"{f[f'serial_{label}_stats_solve_s']:.3f} s); overhead/solve "
                     f"{f[f'overhead_{label}_per_solve_s'] * 1e3:.2f} ms = "
                     f"{_num(f[f'overhead_{label}_fraction'], '.3f')} of a mean solve (within the sweep "
                     f"{_num(f[f'overhead_in_sweep_{label}_fraction'], '.3f')})")
    lines.append(f"  overhead target (threads=1): {_num(t['overhead_fraction']['value'], '.3f')} < "
                 f"{TARGET_OVERHEAD_FRACTION}  {_met(t['overhead_fraction'])}")
    for k, d in res["dask"].items():
        lines.append(f"  {k:<28} {f[k + '_s']:8.3f} s  (busiest worker {d['busiest_worker_s']:.3f} s, end "
                     f"imbalance {d['end_imbalance_s']:.3f} s, outside tasks {d['outside_tasks_s']:.3f} s, "
                     f"{d['own_cores']:.2f} cores used, others {d['other_cores']:.2f})")
    lines.append(f"  speed-up dask_1 / dask_2     {_num(f['speedup'], '8.3f')}    target >= {TARGET_SPEEDUP}  "
                 f"{_met(t['speedup'])}")
    if f.get("plain_2_s"):
        lines.append(f"  two plain processes (no Dask) {f['plain_2_s']:8.3f} s: the machine's ceiling for two solves "
                     f"at once, {_num(f['plain_2_speedup'], '.3f')} x the pure solves at threads=1; the Dask "
                     f"speed-up is {_num(f['speedup_of_ceiling'], '.3f')} of it")
    lines.append(f"  serial (default threads) / dask_2: {_num(f['dask_2_vs_serial_default'], '.3f')}; "
                 f"serial (threads=1) / dask_1: {_num(f['dask_1_vs_serial_threads_1'], '.3f')}; "
                 f"solve threads speed-up {_num(f['solve_threads_speedup'], '.3f')}")
    load = res["machine_load"]
    lines.append(f"  others' load on the machine, median over the runs: {_num(load['other_cores_median'], '.2f')} "
                 f"cores (max {_num(load['other_cores_max'], '.2f')}); disturbed runs (> {DISTURBED_CORES}): "
                 f"{len(load['disturbed_runs'])}")
    lines.append(f"  routes tables equal to the first serial run's (every run): {res['routes_equal']}")
    return "\n".join(lines)


def parse_args(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=1000, help="grid size n (n x n), default 1000")
    ap.add_argument("--goals", type=int, default=16, help="goal sites (default 16); solves = 2 x goals")
    ap.add_argument("--starts", type=int, default=2, help="start sites (default 2)")
    ap.add_argument("--repeat", type=int, default=3, help="rounds; the medians are reported (default 3)")
    ap.add_argument("--peers", type=Path, default=DEFAULT_PEERS, help=f"path of peers.py (default {DEFAULT_PEERS})")
    ap.add_argument("--out", type=Path, help="also write the JSON here (atomically)")
    a = ap.parse_args(argv)
    if a.n < 16 or a.goals < 1 or a.starts < 1 or a.repeat < 1:
        ap.error("need --n >= 16, --goals >= 1, --starts >= 1, --repeat >= 1")
    return a


def main(argv=None):
    a = parse_args(argv)
    peers = peers_or_none(a.peers, "bench_sweep")
    if peers is None:
        return 2
    peers_path = a.peers.resolve()
    try:
        import offroad
        import distributed
        import rasterio
    except ImportError as e:
        print(f"bench_sweep: cannot import {e.name} ({e}); run `make install` in {REPO} first", file=sys.stderr)
        return 2
    versions = {"offroad": offroad.__version__, "python": platform.python_version(), "numpy": np.__version__,
                "distributed": distributed.__version__, "rasterio": rasterio.__version__}
    goals = {f"g{k:02d}": c for k, c in enumerate(lattice(a.goals, a.n, 0.1))}
    starts = {f"s{k}": c for k, c in enumerate(start_cells(a.starts, a.n))}
    clash = set(goals.values()) & set(starts.values())
    if clash:
        print(f"bench_sweep: a start and a goal share the cell(s) {sorted(clash)}; change --goals or --starts",
              file=sys.stderr)
        return 2
    folder = Path(tempfile.mkdtemp(prefix="offroad-bench-sweep-"))
    rec = Record()
    try:
        try:
            b = Bench(offroad, folder, peers, a.n, starts, goals)
        except ValueError as e:
            print(f"bench_sweep: {e}", file=sys.stderr)
            return 2
        try:
            start_clusters(b)  # before any timing
            b.plain = start_plain_pool(b)
            for _ in range(a.repeat):
                run_round(b, rec)
            report = build_report(a, peers_path, b, rec, threads_info(b, rec), versions)
        finally:
            close_clusters(b)
            if b.plain is not None:
                b.plain.close()
                b.plain.join()
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    text = json.dumps(report, indent=1)
    print(text)
    print(table(report), file=sys.stderr)
    if a.out:
        write_report(a.out, text)
    return 0 if report["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
