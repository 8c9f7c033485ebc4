"""The vector kernels of value iteration (issue 17).

Value iteration updates a tile row with enough marked cells whole, in vector lanes, with kernels built for
AVX-512, AVX2 and portably (one cell at a time). Every kernel forms each candidate cost + V with the cell-by-cell
update's floating-point operations, so every level and every threshold of "enough" must give the same values and
policy, bit for bit, and the values must equal scipy's Dijkstra (the independent oracle) and offroad's own.
"""
from __future__ import annotations

import hashlib
import math
import os
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

import offroad
from test_asymmetric import oracle_values, terrain

LEVELS = ("portable", "avx2", "avx512")
# 1: every marked row whole; 65: none (the cell-by-cell updates only); 0: the default threshold
THRESHOLDS = (1, 3, 65, 0)


@pytest.fixture(autouse=True)
def _default_kernels():
    yield
    offroad.set_kernels("", 0)


def _digest(s) -> str:
    return hashlib.sha256(s.values.tobytes() + s.policy.tobytes()).hexdigest()


def _cases():
    """(name, z, obstacles, spacing, goals, keywords): symmetric and general, dry and wet limits, obstacles and
    nodata, shapes whose interior is not a whole number of vector groups or tiles, and one grid large enough
    for the solvers' two threads."""
    out = []
    for shape, seed in (((90, 120), 0), ((3, 200), 1), ((70, 3), 2), ((65, 66), 3), ((33, 129), 4), ((130, 127), 5),
                        ((600, 640), 6)):
        z, obst = terrain(rows=shape[0], cols=shape[1], seed=seed)
        free = np.argwhere(obst == 0)
        goals = [tuple(int(v) for v in free[len(free) // 2]), tuple(int(v) for v in free[len(free) // 5])]
        for limit in (0.25, 0.1):
            out.append((f"{shape}-{limit}-symmetric", z, obst, (10.0, 7.5), goals, dict(slope_limit=limit)))
            out.append((f"{shape}-{limit}-asymmetric", z, obst, (10.0, 7.5), goals,
                        dict(slope_limit=limit, descent_limit=1.5 * limit, climb_factor=2.0, descent_factor=0.5)))
            out.append((f"{shape}-{limit}-side", z, obst, (10.0, 7.5), goals[:1],
                        dict(slope_limit=limit, side_limit=1.2 * limit)))
    return out


CASES = _cases()


def _solve(case, method="value_iteration"):
    name, z, obst, spacing, goals, kw = case
    return offroad.solve_grid(z, spacing, goals, obstacles=obst, weights=(2.0, 0.8), method=method, **kw)


def test_the_levels_are_reported_and_bounded_by_the_cpu():
    best = offroad.simd_supported()
    assert best in LEVELS
    assert offroad.simd_level() == best or os.environ.get("OFFROAD_SIMD")
    for level in LEVELS:
        offroad.set_kernels(level)
        assert offroad.simd_level() == LEVELS[min(LEVELS.index(level), LEVELS.index(best))]
    offroad.set_kernels("")
    assert offroad.simd_level() in LEVELS


def test_every_level_and_threshold_gives_the_same_bits_and_scipys_values():
    want = {}
    for case in CASES:
        s = _solve(case, "dijkstra")
        want[case[0]] = s.values
    first = {}
    for level in LEVELS:
        for dense in THRESHOLDS:
            offroad.set_kernels(level, dense)
            for case in CASES:
                s = _solve(case)
                key = case[0]
                # value iteration's fixed point is Dijkstra's, bit for bit, at every level
                assert np.array_equal(s.values, want[key]), (level, dense, key)
                if key in first:
                    assert _digest(s) == first[key], (level, dense, key)
                else:
                    first[key] = _digest(s)
    # and the independent oracle
    for case in CASES[:12] + CASES[-6:]:
        name, z, obst, spacing, goals, kw = case
        ref = oracle_values(z, obst, spacing[0], spacing[1], goals, climb=kw["slope_limit"],
                            descent=kw.get("descent_limit", kw["slope_limit"]), side=kw.get("side_limit", math.inf),
                            alpha_m=2.0, alpha_d=0.8, climb_factor=kw.get("climb_factor", 1.0),
                            descent_factor=kw.get("descent_factor", 1.0))
        got = want[name]
        assert np.array_equal(np.isinf(got), np.isinf(ref)), name
        fin = np.isfinite(ref)
        np.testing.assert_allclose(got[fin], ref[fin], rtol=1e-12, atol=1e-9, err_msg=name)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(rows=st.integers(3, 70), cols=st.integers(3, 150), seed=st.integers(0, 10_000),
       limit=st.sampled_from([0.05, 0.12, 0.3, math.inf]), kind=st.sampled_from(["symmetric", "asymmetric", "side"]),
       level=st.sampled_from(LEVELS), dense=st.sampled_from(THRESHOLDS), relief=st.floats(0.2, 6.0))
def test_random_grids_match_dijkstra_and_scipy_at_any_level(rows, cols, seed, limit, kind, level, dense, relief):
    z, obst = terrain(rows=rows, cols=cols, seed=seed, relief=relief)
    free = np.argwhere(obst == 0)
    if len(free) == 0:
        return
    goal = tuple(int(v) for v in free[seed % len(free)])
    kw = dict(slope_limit=limit)
    if kind == "asymmetric":
        kw.update(descent_limit=0.7 * limit, climb_factor=1.5, descent_factor=0.25)
    elif kind == "side":
        kw.update(side_limit=0.15)
    offroad.set_kernels(level, dense)
    s = offroad.solve_grid(z, 5.0, goal, obstacles=obst, weights=(1.5, 1.0), **kw)
    d = offroad.solve_grid(z, 5.0, goal, obstacles=obst, weights=(1.5, 1.0), method="dijkstra", **kw)
    assert np.array_equal(s.values, d.values)
    ref = oracle_values(z, obst, 5.0, 5.0, [goal], climb=limit, descent=kw.get("descent_limit", limit),
                        side=kw.get("side_limit", math.inf), alpha_m=1.5, alpha_d=1.0,
                        climb_factor=kw.get("climb_factor", 1.0), descent_factor=kw.get("descent_factor", 1.0))
    assert np.array_equal(np.isinf(s.values), np.isinf(ref))
    fin = np.isfinite(ref)
    np.testing.assert_allclose(s.values[fin], ref[fin], rtol=1e-12, atol=1e-9)
    # the policy follows allowed moves downhill in value to the goal
    route = s.route(tuple(int(v) for v in free[(seed * 7) % len(free)]))
    if route.reachable:
        assert route.cost == pytest.approx(s.values[route.cells[0][0], route.cells[0][1]], rel=1e-12)


_CHILD = r"""
import hashlib, json, sys, numpy as np, offroad
sys.path.insert(0, sys.argv[1])
from test_asymmetric import terrain
z, obst = terrain(rows=300, cols=333, seed=9)
s = offroad.solve_grid(z, 4.0, (150, 160), slope_limit=0.1, obstacles=obst, weights=(2.0, 0.8))
print(json.dumps([offroad.simd_level(), hashlib.sha256(s.values.tobytes() + s.policy.tobytes()).hexdigest()]))
"""


def _child(env_extra):
    env = {k: v for k, v in os.environ.items() if k not in ("OFFROAD_SIMD", "OFFROAD_DENSE_ROWS")}
    env.update(env_extra)
    return subprocess.run([sys.executable, "-c", _CHILD, os.path.dirname(__file__)], env=env, capture_output=True,
                          text=True)


def test_the_environment_chooses_the_kernels():
    runs = {level: _child({"OFFROAD_SIMD": level}) for level in LEVELS}
    runs["dense"] = _child({"OFFROAD_DENSE_ROWS": "1"})
    runs["cells"] = _child({"OFFROAD_DENSE_ROWS": "65"})
    for key, p in runs.items():
        assert p.returncode == 0, (key, p.stderr)
    import json
    out = {k: json.loads(p.stdout) for k, p in runs.items()}
    assert out["portable"][0] == "portable"
    assert len({v[1] for v in out.values()}) == 1


@pytest.mark.parametrize("variable,value,message", [
    ("OFFROAD_SIMD", "sse9", "OFFROAD_SIMD='sse9': expected portable, avx2 or avx512"),
    ("OFFROAD_DENSE_ROWS", "0", "OFFROAD_DENSE_ROWS='0': expected a whole number from 1 to 65"),
    ("OFFROAD_DENSE_ROWS", "8x", "OFFROAD_DENSE_ROWS='8x': expected a whole number from 1 to 65"),
    ("OFFROAD_DENSE_ROWS", "66", "OFFROAD_DENSE_ROWS='66': expected a whole number from 1 to 65"),
])
def test_a_bad_environment_is_named(variable, value, message):
    p = _child({variable: value})
    assert p.returncode != 0
    assert message in p.stderr


def test_bad_settings_are_named():
    with pytest.raises(ValueError, match="simd='avx1024': expected portable, avx2 or avx512"):
        offroad.set_kernels("avx1024")
    with pytest.raises(ValueError, match="dense_rows='66': expected a whole number from 1 to 65"):
        offroad.set_kernels("", 66)
    with pytest.raises(ValueError, match="dense_rows='-1'"):
        offroad.set_kernels("portable", -1)
    # a refused setting changes nothing
    assert offroad.simd_level() == offroad.simd_supported() or os.environ.get("OFFROAD_SIMD")
