#!/usr/bin/env python
"""Benchmark offroad's global route planner against its peers on the reference problem.

The reference problem and the peers live in ``peers.py`` (shared with the other
benchmarks): an n x n fractal terrain (seed 0, RMS slope 4 deg), cell size
h = 2 m, 8-connected moves allowed where |dz| / d <= tan(6.90 deg) (dry) or
tan(2.77 deg) (wet), edge cost alpha_m * slope + alpha_d * d with the paper's
weights, goal at the centre cell.  The answer is the cost-to-go of every cell.

Everything is timed in this one process (time.perf_counter, median of
``--repeat`` runs), so that the ratios hold on a noisy machine:

  scipy_dijkstra_solve   scipy.sparse.csgraph.dijkstra on a prebuilt CSR graph
  scipy_pipeline         numpy edge construction + CSR build + that solve; each
                         part is timed on its own (as peers.py does) and the
                         pipeline is the sum of the three medians
  skimage_mcp            skimage.graph.MCP_Geometric.find_costs, unit costs and
                         no slope limit (timed once per n, not per limit)
  offroad_vi             offroad.solve_grid(..., method="value_iteration")
  offroad_dijkstra       offroad.solve_grid(..., method="dijkstra")
  numpy_vi               peers.value_iteration_numpy, Jacobi value iteration
                         (only with --numpy-vi; slow; always run once)

offroad runs with weights="paper", i.e. its own paper weights, and its own
DRY_SLOPE_LIMIT / WET_SLOPE_LIMIT; the report gives how far those are from the
peers' values.  Correctness: offroad's value-iteration values must have exactly
the inf pattern of scipy's and a max relative difference on finite cells of at
most 1e-12, or the script exits with code 1 (after printing the report).
offroad's Dijkstra and the numpy peer are compared too, for information.

Targets (per limit, issue 17): offroad_vi / scipy_dijkstra_solve <= 0.10 and
offroad_vi / scipy_pipeline <= 0.05.  The report gives value iteration's
updates per cell and ns per update (the time over the updates, whole-row
vector lanes counted one update per cell) and the vector kernels in use
(offroad.simd_level()).

``--kernels`` also times value iteration on the reference problem with each
vector kernel level the CPU runs (portable, avx2, avx512) and thresholds of
marked cells for a whole-row update (offroad.set_kernels; 65 = cell by cell
only), round robin in one run, dry and wet.

The general kernels (issue 16) are timed on the same grid and goal against
the symmetric solve, timed round robin with them (one run of each per round,
at least 7 rounds, medians), target <= 1.5: ``asymmetric`` (descent limit 1.5 x the climb
limit, climb factor 2, descent factor 0.5), ``side_slope`` (a side limit of
1.5 x the slope limit), both at once, and ``general_kernel_symmetric`` (the
general kernels on the paper's problem, a climb factor of 1 + 1e-12 forcing
them): the kernels' own overhead.

``--scaling N ...`` also times value iteration and Dijkstra (the whole ``solve_grid``: graph, solve, policy)
at each size, n x n: ns per cell, updates per cell, ns per update, and a copy of an n x n float64 array in the
same run for the machine's bytes a second (issue 17).

``--memory N`` also runs one offroad value-iteration solve (dry limit) on an
N x N peers.terrain(N) in a fresh child Python and reports the resident-set
high-water mark (getrusage ru_maxrss, KiB on Linux) after building the terrain
and after the solve, their difference and the solve time.  Building the terrain
needs large FFT temporaries that would hide the solver's peak, so the child
resets the high-water mark (Linux /proc/self/clear_refs, "5") once the terrain
is built; the report says whether that reset worked.  On Linux, exec copies the
parent's high-water mark into the child's ru_maxrss, so the child is started
before this process builds anything large, and the child's ru_maxrss at startup
(that inherited floor) and /proc VmHWM (which has no such floor) are reported
alongside.

Usage:
  python bench/bench_route.py [--n 1000] [--repeat 5] [--numpy-vi]
                              [--memory 4000] [--scaling 2000 4000 8000 16000]
                              [--peers PATH] [--out FILE]

One JSON object goes to stdout, a short table to stderr; --out FILE also writes
the JSON to FILE (atomically: temp file, then os.replace).
Exit codes: 0 ok, 1 values differ, 2 peers.py not found (or a child failed).
"""
from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from _common import DEFAULT_PEERS, REPO, peers_or_none, write_report  # noqa: E402
REL_TOL = 1e-12
TARGET_VS_SOLVE = 0.10  # issue 17 (issue 7 had 0.25)
TARGET_VS_PIPELINE = 0.05
TARGET_GENERAL = 1.5  # issue 16: an asymmetric or side-slope solve / the symmetric solve



def timed(fn, repeat):
    """(last result, median seconds, all seconds) of ``repeat`` calls of fn."""
    times = []
    out = None
    for _ in range(max(1, repeat)):
        out = None  # let the previous result go before the next run
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return out, float(np.median(times)), [float(t) for t in times]


def compare(a, ref):
    """Inf pattern and max relative / absolute difference of a against ref on finite cells."""
    a = np.asarray(a, dtype=np.float64).ravel()
    ref = np.asarray(ref, dtype=np.float64).ravel()
    fin_a, fin_r = np.isfinite(a), np.isfinite(ref)
    same_pattern = bool(np.array_equal(fin_a, fin_r))
    both = fin_a & fin_r
    diff = np.abs(a[both] - ref[both])
    scale = np.abs(ref[both])
    rel = np.divide(diff, scale, out=np.where(diff == 0, 0.0, np.inf), where=scale > 0)
    return {
        "same_inf_pattern": same_pattern,
        "pattern_mismatches": int(np.count_nonzero(fin_a != fin_r)),
        "max_rel_diff": float(rel.max()) if rel.size else 0.0,
        "max_abs_diff": float(diff.max()) if diff.size else 0.0,
    }


def general_variants(limit):
    """The asymmetric and side-slope solves timed against the symmetric one (issue 16), by name."""
    asym = dict(descent_limit=1.5 * limit, climb_factor=2.0, descent_factor=0.5)
    return {
        "asymmetric": asym,
        "side_slope": dict(side_limit=1.5 * limit),
        "asymmetric_side_slope": dict(asym, side_limit=1.5 * limit),
        "general_kernel_symmetric": dict(climb_factor=1.0 + 1e-12),  # the general kernels on (nearly) the paper's problem
    }


def bench_limit(peers, offroad, z, goal, limit_name, repeat, numpy_vi):
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import dijkstra

    n = z.shape[0]
    h = peers.H
    peer_limit = {"dry": peers.DRY, "wet": peers.WET}[limit_name]
    off_limit = {"dry": offroad.DRY_SLOPE_LIMIT, "wet": offroad.WET_SLOPE_LIMIT}[limit_name]
    r = {
        "limit": limit_name,
        "slope_limit": float(off_limit),
        "slope_limit_diff_offroad_minus_peers": float(off_limit - peer_limit),
    }

    # scipy pipeline: edges, CSR, solve (the solve alone is scipy_dijkstra_solve)
    (src, dst, slope, length, am, ad), t_edges, _ = timed(lambda: peers.edge_arrays(z, h, peer_limit), repeat)
    w = am * slope + ad * length
    del slope, length
    g, t_csr, _ = timed(lambda: csr_matrix((w, (dst, src)), shape=(n * n, n * n)), repeat)
    n_edges = int(len(w))
    del src, dst, w
    gi = goal[0] * n + goal[1]
    V_ref, t_solve, t_solve_all = timed(lambda: dijkstra(g, directed=True, indices=gi), repeat)
    del g
    V_ref = V_ref.reshape(z.shape)

    # offroad
    sol_vi, t_vi, t_vi_all = timed(
        lambda: offroad.solve_grid(z, h, goal, slope_limit=off_limit, weights="paper", method="value_iteration"),
        repeat,
    )
    sol_dj, t_dj, t_dj_all = timed(
        lambda: offroad.solve_grid(z, h, goal, slope_limit=off_limit, weights="paper", method="dijkstra"),
        repeat,
    )

    # issue 16: the general kernels (climb and descent that differ, a side-slope limit), same grid and goal,
    # timed round robin with the symmetric solve (one run of each per round), so that the machine's noise
    # falls on all of them alike; the ratios are of the medians
    kinds = {"symmetric": {}, **general_variants(off_limit)}
    times = {k: [] for k in kinds}
    last = {}
    for _ in range(max(repeat, 7)):
        for name, kw in kinds.items():
            t0 = time.perf_counter()
            last[name] = offroad.solve_grid(z, h, goal, slope_limit=off_limit, weights="paper",
                                            method="value_iteration", **kw)
            times[name].append(time.perf_counter() - t0)
    t_sym = float(np.median(times["symmetric"]))
    variants = {"symmetric_round_robin_s": t_sym}
    for name, kw in general_variants(off_limit).items():
        sol, t = last[name], float(np.median(times[name]))
        variants[name] = {
            "options": kw, "kernel": sol.kernel, "time_s": t, "all_times_s": times[name],
            "over_symmetric_vi": t / t_sym,
            "target": TARGET_GENERAL, "met": bool(t / t_sym <= TARGET_GENERAL),
            "reachable_fraction": float(np.isfinite(sol.values).mean()),
            "cell_updates_per_cell": float(sol.cell_updates / z.size),
        }
    del last

    pipeline = t_edges + t_csr + t_solve
    cells = z.size
    r.update(
        edges=n_edges,
        reachable_fraction=float(np.isfinite(V_ref).mean()),
        peers_alpha_m=float(am),
        peers_alpha_d=float(ad),
        offroad_alpha_m=float(sol_vi.alpha_m),
        offroad_alpha_d=float(sol_vi.alpha_d),
        alpha_m_diff_offroad_minus_peers=float(sol_vi.alpha_m - am),
        times_s={
            "scipy_edges": t_edges,
            "scipy_csr": t_csr,
            "scipy_dijkstra_solve": t_solve,
            "scipy_pipeline": pipeline,
            "offroad_vi": t_vi,
            "offroad_dijkstra": t_dj,
        },
        all_times_s={
            "scipy_dijkstra_solve": t_solve_all,
            "offroad_vi": t_vi_all,
            "offroad_dijkstra": t_dj_all,
        },
        offroad_vi={
            "iterations": int(sol_vi.iterations),
            "cell_updates": int(sol_vi.cell_updates),
            "cell_updates_per_cell": float(sol_vi.cell_updates / cells),
            "ns_per_update": 1e9 * t_vi / max(1, int(sol_vi.cell_updates)),
            "ns_per_cell": 1e9 * t_vi / cells,
            "simd_level": offroad.simd_level(),
        },
        offroad_dijkstra={
            "iterations": int(sol_dj.iterations),
            "cell_updates": int(sol_dj.cell_updates),
            "cell_updates_per_cell": float(sol_dj.cell_updates / cells),
        },
    )

    check_vi = compare(sol_vi.values, V_ref)
    check_vi["tolerance"] = REL_TOL
    check_vi["ok"] = bool(check_vi["same_inf_pattern"] and check_vi["max_rel_diff"] <= REL_TOL)
    r["check_offroad_vi_vs_scipy"] = check_vi
    r["check_offroad_dijkstra_vs_scipy"] = compare(sol_dj.values, V_ref)  # information only
    del sol_vi, sol_dj

    if numpy_vi:
        (Vv, sweeps), t_nvi, _ = timed(lambda: peers.value_iteration_numpy(z, h, peer_limit, goal, am, ad), 1)
        r["times_s"]["numpy_vi"] = t_nvi
        r["numpy_vi"] = {"sweeps": int(sweeps), **compare(Vv, V_ref)}
        r["ratios_numpy_vi"] = {"offroad_vi_over_numpy_vi": t_vi / t_nvi}

    r["ratios"] = {
        "offroad_vi_over_scipy_solve": t_vi / t_solve,
        "offroad_vi_over_scipy_pipeline": t_vi / pipeline,
        "offroad_dijkstra_over_scipy_solve": t_dj / t_solve,
    }
    r["general_kernels"] = variants
    r["targets"] = {
        "offroad_vi_over_scipy_solve": {
            "target": TARGET_VS_SOLVE,
            "value": t_vi / t_solve,
            "met": bool(t_vi / t_solve <= TARGET_VS_SOLVE),
        },
        "offroad_vi_over_scipy_pipeline": {
            "target": TARGET_VS_PIPELINE,
            "value": t_vi / pipeline,
            "met": bool(t_vi / pipeline <= TARGET_VS_PIPELINE),
        },
    }
    return r


CHILD_CODE = r"""
import resource
startup_maxrss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # floor inherited at exec
import gc, json, sys, time
sys.path.insert(0, sys.argv[2])
import numpy as np
import peers
import offroad

def maxrss():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # KiB on Linux

def status(key):
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith(key + ":"):
                    return int(line.split()[1])  # KiB
    except OSError:
        pass
    return None

def current_rss():
    return status("VmRSS")

N = int(sys.argv[1])
z = peers.terrain(N)
goal = (N // 2, N // 2)
gc.collect()
terrain_build_peak = maxrss()
try:
    with open("/proc/self/clear_refs", "w") as f:
        f.write("5")  # reset the RSS high-water mark (Linux >= 4.0)
except OSError:
    pass
baseline = maxrss()
baseline_current = current_rss()
baseline_hwm = status("VmHWM")
# the reset worked if the high-water mark now sits at the current RSS (ru_maxrss cannot go
# below startup_maxrss, the parent's peak that exec copies into the child)
reset = baseline_hwm is not None and baseline_current is not None and baseline_hwm <= baseline_current + 1024
t0 = time.perf_counter()
sol = offroad.solve_grid(z, peers.H, goal, slope_limit=offroad.DRY_SLOPE_LIMIT, weights="paper",
                         method="value_iteration")
t = time.perf_counter() - t0
peak = maxrss()
print(json.dumps({
    "n": N, "limit": "dry", "method": "value_iteration",
    "startup_maxrss_kib": startup_maxrss,
    "terrain_build_peak_kib": terrain_build_peak,
    "hwm_reset_after_terrain": bool(reset),
    "baseline_kib": baseline, "baseline_current_rss_kib": baseline_current,
    "peak_after_solve_kib": peak, "after_solve_current_rss_kib": current_rss(),
    "vmhwm_baseline_kib": baseline_hwm, "vmhwm_after_solve_kib": status("VmHWM"),
    "solve_s": t, "iterations": int(sol.iterations),
    "reachable_fraction": float(np.isfinite(sol.values).mean()),
}))
"""


def bench_scaling(peers, offroad, sizes, repeat):
    """Value iteration and Dijkstra from 2000^2 up (issue 17): ns per cell, updates per cell and ns per update,
    and the bytes a second a copy of the values array moves in the same run, for reference."""
    out = []
    for n in sizes:
        z = peers.terrain(n)
        goal = (n // 2, n // 2)
        a = np.empty(n * n)
        a.fill(1.0)
        b = np.empty_like(a)
        (_, t_copy, _) = timed(lambda: np.copyto(b, a), max(3, repeat))
        del a, b
        for name, limit in (("dry", offroad.DRY_SLOPE_LIMIT), ("wet", offroad.WET_SLOPE_LIMIT)):
            row = {"n": n, "limit": name, "copy_bytes_per_s": 2 * 8 * n * n / t_copy}
            for method in ("value_iteration", "dijkstra"):
                sol, t, _ = timed(lambda: offroad.solve_grid(z, peers.H, goal, slope_limit=limit, weights="paper",
                                                             method=method), repeat)
                key = "vi" if method == "value_iteration" else "dijkstra"
                row[key] = {"time_s": t, "ns_per_cell": 1e9 * t / (n * n),
                            "updates_per_cell": float(sol.cell_updates) / (n * n),
                            "ns_per_update": 1e9 * t / max(1, int(sol.cell_updates)),
                            # the solve's arrays (values, policy, elevation, padded elevation) read or written
                            # once, against the copy's rate
                            "bytes_per_s_one_pass": (8 + 1 + 8 + 8) * n * n / t}
                del sol
            out.append(row)
            print(f"  [scaling] n={n} {name}: VI {row['vi']['ns_per_cell']:.1f} ns/cell "
                  f"({row['vi']['updates_per_cell']:.2f} updates/cell, {row['vi']['ns_per_update']:.1f} ns/update), "
                  f"Dijkstra {row['dijkstra']['ns_per_cell']:.1f} ns/cell; copy {row['copy_bytes_per_s'] / 1e9:.1f} GB/s",
                  file=sys.stderr, flush=True)
        del z
    return out


def bench_kernels(peers, offroad, n, repeat):
    """Value iteration on the reference problem with each vector kernel level and whole-row threshold
    (offroad.set_kernels), timed round robin (one run of each per round, medians), dry and wet."""
    z = peers.terrain(n)
    goal = (n // 2, n // 2)
    levels = ["portable", "avx2", "avx512"]
    best = levels.index(offroad.simd_supported())
    configs = [(lv, d) for lv in levels[:best + 1] for d in (0, 1, 4, 8, 16, 65)]
    out = []
    try:
        for name, limit in (("dry", offroad.DRY_SLOPE_LIMIT), ("wet", offroad.WET_SLOPE_LIMIT)):
            times = {c: [] for c in configs}
            updates = {}
            digests = set()
            for _ in range(max(3, repeat)):
                for c in configs:
                    offroad.set_kernels(*c)
                    t0 = time.perf_counter()
                    sol = offroad.solve_grid(z, peers.H, goal, slope_limit=limit, weights="paper",
                                             method="value_iteration")
                    times[c].append(time.perf_counter() - t0)
                    updates[c] = float(sol.cell_updates) / z.size
                    digests.add(hash(sol.values.tobytes()))
                    del sol
            base = float(np.median(times[(levels[best], 0)]))
            for c in configs:
                t = float(np.median(times[c]))
                out.append({"limit": name, "simd": c[0], "dense_rows": c[1] or "default", "time_s": t,
                            "over_default": t / base, "updates_per_cell": updates[c]})
                print(f"  [kernels] {name} {c[0]:<8} dense_rows={c[1] or 'default':<7} {t * 1e3:7.1f} ms "
                      f"x{t / base:.2f}  {updates[c]:.2f} updates/cell", file=sys.stderr, flush=True)
            out.append({"limit": name, "same_values_everywhere": len(digests) == 1})
            if len(digests) != 1:
                print(f"  [kernels] {name}: the kernels' values DIFFER", file=sys.stderr)
    finally:
        offroad.set_kernels("", 0)
    return out


def bench_memory(peers_path: Path, N: int):
    import resource

    parent_maxrss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    proc = subprocess.run(
        [sys.executable, "-c", CHILD_CODE, str(N), str(peers_path.parent)],
        capture_output=True, text=True,
    )
    if proc.returncode != 0:
        return {"n": N, "error": f"child exited with {proc.returncode}", "stderr": proc.stderr[-2000:]}
    m = json.loads(proc.stdout.strip().splitlines()[-1])
    m["parent_maxrss_at_spawn_kib"] = parent_maxrss
    m["delta_kib"] = m["peak_after_solve_kib"] - m["baseline_kib"]
    if m.get("vmhwm_baseline_kib") is not None and m.get("vmhwm_after_solve_kib") is not None:
        m["vmhwm_delta_kib"] = m["vmhwm_after_solve_kib"] - m["vmhwm_baseline_kib"]
    # ru_maxrss is floored at the parent's peak (copied at exec); the delta is only meaningful
    # if the baseline is above that floor
    m["baseline_above_inherited_floor"] = bool(m["baseline_kib"] > m["startup_maxrss_kib"])
    mib = 1.0 / 1024.0
    m["baseline_mib"] = m["baseline_kib"] * mib
    m["peak_after_solve_mib"] = m["peak_after_solve_kib"] * mib
    m["delta_mib"] = m["delta_kib"] * mib
    m["delta_bytes_per_cell"] = m["delta_kib"] * 1024.0 / (N * N)
    m["units"] = "ru_maxrss and VmHWM in KiB (Linux); *_mib = KiB / 1024"
    return m



def table(res):
    lines = [f"offroad route benchmark  n={res['n']}  repeat={res['repeat']}  (median seconds)"]
    lines.append(f"  skimage MCP find_costs (no limit): {res['skimage_mcp_s']:.4f} s")
    for r in res["limits"]:
        t = r["times_s"]
        lines.append(
            f"  [{r['limit']}] reachable {r['reachable_fraction']:.4f}  edges {r['edges']}"
            f"  alpha_m diff {r['alpha_m_diff_offroad_minus_peers']:.2e}"
        )
        row = ["scipy_edges", "scipy_csr", "scipy_dijkstra_solve", "scipy_pipeline", "offroad_vi",
               "offroad_dijkstra"] + (["numpy_vi"] if "numpy_vi" in t else [])
        for k in row:
            lines.append(f"    {k:<22} {t[k]:10.4f} s")
        vi = r["offroad_vi"]
        lines.append(f"    offroad VI: {vi['iterations']} iterations, {vi['cell_updates_per_cell']:.2f} updates/cell, "
                     f"{vi['ns_per_update']:.2f} ns/update, {vi['ns_per_cell']:.2f} ns/cell ({vi['simd_level']} kernels)")
        for k, g in r.get("general_kernels", {}).items():
            if not isinstance(g, dict):
                continue
            lines.append(f"    {k:<24} {g['time_s']:8.4f} s  x{g['over_symmetric_vi']:.2f} of symmetric VI "
                         f"(target <= {g['target']}) {'MET' if g['met'] else 'NOT met'}; reachable "
                         f"{g['reachable_fraction']:.3f}, {g['cell_updates_per_cell']:.2f} updates/cell")
        for k, tg in r["targets"].items():
            lines.append(f"    {k:<32} {tg['value']:.4f}  target <= {tg['target']}  "
                         f"{'MET' if tg['met'] else 'NOT met'}")
        c = r["check_offroad_vi_vs_scipy"]
        lines.append(f"    values vs scipy: same inf pattern {c['same_inf_pattern']}, "
                     f"max rel diff {c['max_rel_diff']:.3e}  {'OK' if c['ok'] else 'FAIL'}")
    m = res.get("memory")
    if m:
        if "error" in m:
            lines.append(f"  memory N={m['n']}: {m['error']}")
        else:
            lines.append(f"  memory N={m['n']}: baseline {m['baseline_mib']:.1f} MiB, peak {m['peak_after_solve_mib']:.1f}"
                         f" MiB, delta {m['delta_mib']:.1f} MiB ({m['delta_bytes_per_cell']:.1f} B/cell),"
                         f" solve {m['solve_s']:.3f} s, hwm reset {m['hwm_reset_after_terrain']},"
                         f" VmHWM delta {m.get('vmhwm_delta_kib', float('nan')) / 1024:.1f} MiB")
    lines.append(f"  overall: {'OK' if res['ok'] else 'FAIL'}")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=1000, help="grid size n (n x n), default 1000")
    ap.add_argument("--repeat", type=int, default=5, help="runs per timing; the median is reported (default 5)")
    ap.add_argument("--numpy-vi", action="store_true", help="also time the numpy value iteration peer (slow)")
    ap.add_argument("--memory", type=int, metavar="N", help="measure peak RSS of one N x N offroad VI solve")
    ap.add_argument("--peers", type=Path, default=DEFAULT_PEERS, help=f"path of peers.py (default {DEFAULT_PEERS})")
    ap.add_argument("--out", type=Path, help="also write the JSON here (atomically)")
    ap.add_argument("--scaling", type=int, nargs="+", metavar="N",
                    help="also time value iteration and Dijkstra at these sizes (e.g. 2000 4000 8000 16000): ns per "
                         "cell, updates per cell, ns per update, against a copy of the values array")
    ap.add_argument("--kernels", action="store_true",
                    help="also time value iteration with each vector kernel level and whole-row threshold")
    a = ap.parse_args(argv)

    peers = peers_or_none(a.peers, "bench_route", "the reference problem and the peer baselines")
    if peers is None:
        return 2
    peers_path = a.peers.resolve()
    try:
        import offroad
    except ImportError as e:
        print(f"bench_route: cannot import offroad ({e}); install it with "
              f"`cd {REPO} && .venv/bin/pip install --no-build-isolation -q .`", file=sys.stderr)
        return 2
    import scipy
    import skimage
    import skimage.graph as sg

    # the memory child first, while this process is small: exec copies the parent's RSS
    # high-water mark into the child's ru_maxrss, which would otherwise hide the solver's peak
    memory = bench_memory(peers_path, a.memory) if a.memory else None

    n = a.n
    z = peers.terrain(n)
    goal = (n // 2, n // 2)
    res = {
        "benchmark": "offroad global route planner vs peers",
        "n": n,
        "h": peers.H,
        "goal": list(goal),
        "repeat": a.repeat,
        "timer": "time.perf_counter, median of repeat",
        "peers_path": str(peers_path),
        "versions": {
            "offroad": offroad.__version__,
            "python": platform.python_version(),
            "numpy": np.__version__,
            "scipy": scipy.__version__,
            "skimage": skimage.__version__,
        },
        "machine": {"platform": platform.platform(), "cpu_count": os.cpu_count()},
        "date_utc": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
    }

    mcp = sg.MCP_Geometric(np.ones((n, n)), fully_connected=True)
    _, res["skimage_mcp_s"], _ = timed(lambda: mcp.find_costs([goal]), a.repeat)
    del mcp

    res["limits"] = [bench_limit(peers, offroad, z, goal, lim, a.repeat, a.numpy_vi) for lim in ("dry", "wet")]
    if a.kernels:
        res["kernels"] = bench_kernels(peers, offroad, n, a.repeat)
    if a.scaling:
        res["scaling"] = bench_scaling(peers, offroad, a.scaling, min(a.repeat, 3))
    del z
    if memory is not None:
        res["memory"] = memory

    values_ok = all(r["check_offroad_vi_vs_scipy"]["ok"] for r in res["limits"]) and all(
        k.get("same_values_everywhere", True) for k in res.get("kernels", []))
    res["values_ok"] = values_ok
    res["targets_met"] = all(t["met"] for r in res["limits"] for t in r["targets"].values())
    res["general_targets_met"] = all(g["met"] for r in res["limits"] for g in r["general_kernels"].values()
                                     if isinstance(g, dict))
    res["ok"] = values_ok
    text = json.dumps(res, indent=1)
    print(text)
    print(table(res), file=sys.stderr)
    if a.out:
        write_report(a.out, text)
    if not values_ok:
        return 1
    if a.memory and "error" in res["memory"]:
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
