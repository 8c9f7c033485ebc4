"""Closed-loop benchmark: offroad's CVODE simulation against scipy's solve_ivp on the same model in NumPy.

The paper's LPP example (waypoints (885, 418.5), (892.5, 411), (885, 403.5),
rho = 6 m, v0 = 2 m/s) on an analytic sinusoidal hill, the car started 0.5 m
off the trajectory, gains (10, 20). Both integrators get the same tolerances,
restart at the trajectory's breakpoints and report on the same output grid;
the NumPy model is ``tests/python/vehicle_numpy.py`` (written from the
equations, independently of the C++ code), with the same desired trajectory.
Both results are checked against the closed form of E'' + k1 E' + k2 E = 0.

Usage: .venv/bin/python bench/bench_control.py [--repeat 7] [--rtol 1e-8] [--method RK45] [--out FILE]
"""
from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests" / "python"))
import vehicle_numpy as ref  # noqa: E402

import offroad  # noqa: E402

A, LX, LY, PX, PY, Z0 = 2.0, 40.0, 30.0, 0.3, 1.1, 50.0  # the hill
L, K1, K2 = 2.5, 10.0, 20.0
OFFSET = (0.3, 0.4)


def hill_numpy(x, y):
    """z = Z0 + A sin(2 pi x / LX + PX) sin(2 pi y / LY + PY) and its derivatives, in plain NumPy."""
    kx, ky = 2 * math.pi / LX, 2 * math.pi / LY
    sx, cx = math.sin(kx * x + PX), math.cos(kx * x + PX)
    sy, cy = math.sin(ky * y + PY), math.cos(ky * y + PY)
    return (Z0 + A * sx * sy, A * kx * cx * sy, A * ky * sx * cy, -A * kx * kx * sx * sy, A * kx * ky * cx * cy,
            -A * ky * ky * sx * sy)


def run_scipy(traj, t_out, rtol, atol, method):
    """The NumPy model with solve_ivp, restarted at the breakpoints like offroad."""
    def desired(t):
        s = traj.sample(t)
        return s.position[0], s.velocity[0], s.acceleration[0]

    # the same start as offroad: position offset, velocity matched, steering from the curvature
    d0 = desired(0.0)
    x0, y0 = d0[0][0] + OFFSET[0], d0[0][1] + OFFSET[1]
    _, fx, fy, *_ = hill_numpy(x0, y0)
    u = np.array([d0[1][0], d0[1][1], fx * d0[1][0] + fy * d0[1][1]])
    frames = ref.frames(fx, fy, 0.0)
    i_t, j_t = frames[2], frames[3]
    kappa0 = traj.evaluate([0.0])[2][0]
    delta0 = math.atan(L * kappa0)
    state = np.array([x0, y0, math.atan2(u @ j_t, u @ i_t) - delta0, np.linalg.norm(u), delta0])
    bounds = [0.0] + [b for b in traj.breakpoints_t if 0 < b < traj.duration] + [traj.duration]
    out = [state[None, :]]
    for a, b in zip(bounds[:-1], bounds[1:]):
        te = t_out[(t_out > a) & (t_out <= b)]
        extra = not (te.size and te[-1] == b)  # the segment's end is needed to restart from
        te_all = np.append(te, b) if extra else te
        sol = solve_ivp(ref.rhs, (a, b), state, method=method, rtol=rtol, atol=atol, t_eval=te_all,
                        args=(hill_numpy, desired, L, K1, K2))
        if not sol.success:
            raise RuntimeError(sol.message)
        out.append(sol.y.T[:-1] if extra else sol.y.T)
        state = sol.y[:, -1]
    return np.vstack(out)


def closed_form(t, e0=0.5):
    r1, r2 = -5 + math.sqrt(5), -5 - math.sqrt(5)
    return e0 * (r2 * np.exp(r1 * t) - r1 * np.exp(r2 * t)) / (r2 - r1)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--scipy-repeat", type=int, default=3)
    ap.add_argument("--rtol", type=float, default=1e-8)
    ap.add_argument("--atol", type=float, default=1e-8)
    ap.add_argument("--method", default="RK45", help="solve_ivp method (RK45, DOP853, LSODA, ...)")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args(argv)
    traj = offroad.plan_local_path([(885.0, 418.5), (892.5, 411.0), (885.0, 403.5)],
                                   offroad.TPSMConfig(v0=2.0, psi_dot_max=1.0, rho=6.0))
    hill = offroad.Surface.hills(amplitude=A, wavelength_x=LX, wavelength_y=LY, phase_x=PX, phase_y=PY, z0=Z0)
    # the hill as offroad sees it and as NumPy computes it agree
    e = hill.eval(886.0, 417.0)
    assert np.allclose([e[k] for k in ("z", "fx", "fy", "fxx", "fxy", "fyy")], hill_numpy(886.0, 417.0), rtol=1e-13)

    def ours():
        return offroad.simulate(traj, hill, initial_offset=OFFSET, rtol=args.rtol, atol=args.atol, output_dt=0.01)

    ours()  # warm
    times = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        r = ours()
        times.append(time.perf_counter() - t0)
    assert r.ok, r.message
    t_out = r.t
    s_times = []
    for _ in range(args.scipy_repeat):
        t0 = time.perf_counter()
        y = run_scipy(traj, t_out, args.rtol, args.atol, args.method)
        s_times.append(time.perf_counter() - t0)
    desired = traj.sample(t_out).position
    err_scipy = np.linalg.norm(y[:, :2] - desired, axis=1)
    cf = closed_form(t_out)
    report = {
        "problem": "paper LPP example, rho 6 m, v0 2 m/s, on hills(A=2, Lx=40, Ly=30), start 0.5 m off, gains (10, 20)",
        "rtol": args.rtol, "atol": args.atol, "outputs": len(t_out), "duration_s": float(t_out[-1]),
        "offroad_cvode_s": {"median": statistics.median(times), "min": min(times), "repeat": args.repeat},
        "offroad_steps": r.steps, "offroad_rhs_evals": r.rhs_evals,
        "scipy_solve_ivp_s": {"median": statistics.median(s_times), "min": min(s_times), "repeat": args.scipy_repeat,
                              "method": args.method},
        "speedup_median": statistics.median(s_times) / statistics.median(times),
        "target_speedup": 50.0,
        "offroad_max_dev_from_closed_form_m": float(np.abs(r.error - cf).max()),
        "scipy_max_dev_from_closed_form_m": float(np.abs(err_scipy - cf).max()),
        "max_state_difference": float(np.abs(y - r.state).max()),
    }
    report["met"] = report["speedup_median"] >= 50.0
    text = json.dumps(report, indent=1)
    print(text)
    if args.out:
        from _common import write_report

        write_report(args.out, text)
    print(f"offroad {report['offroad_cvode_s']['median'] * 1e3:.2f} ms, solve_ivp ({args.method}) "
          f"{report['scipy_solve_ivp_s']['median'] * 1e3:.1f} ms: {report['speedup_median']:.0f}x "
          f"(target >= 50x: {'MET' if report['met'] else 'NOT met'}); deviation from the closed form "
          f"{report['offroad_max_dev_from_closed_form_m']:.2e} m vs {report['scipy_max_dev_from_closed_form_m']:.2e} m",
          file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
