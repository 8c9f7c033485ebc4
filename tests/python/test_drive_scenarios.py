"""The replanning scenario suite driven end to end (issue: replanning that gets through).

Every scenario of :mod:`offroad.replanning.scenarios` is driven with and without
occlusion. Where a full-knowledge route exists the car must reach the goal;
where none does (the sealed goal) it must stop, at rest, saying so. In every
case the driven path is checked against the TRUE obstacles by code written
here (cell arithmetic of its own, not the planner's): the reference point
never gets more than the clearance inside a blocked cell, also between
output samples. The planner's values at the end equal a fresh solve on the
final known map bit for bit, and the final route is optimal on it.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from offroad import solve_grid
from offroad.replanning.scenarios import SCENARIOS, full_knowledge, reachable_with_full_knowledge

NAMES = sorted(SCENARIOS)


@pytest.fixture(scope="module")
def built():
    return {name: SCENARIOS[name]() for name in NAMES}


_drives = {}


def driven(built, name, occlusion):
    key = (name, occlusion)
    if key not in _drives:
        _drives[key] = built[name].drive(occlusion=occlusion)
    return _drives[key]


def deepest_intrusion(path_xy, blocked, dx, dy):
    """Largest depth [m] of the path inside blocked cells (L-inf distance to the nearest free ground)."""
    rows, cols = blocked.shape
    # densify: linear interpolation between samples, at most 1 cm apart
    seg = np.diff(path_xy, axis=0)
    n = np.maximum(1, np.ceil(np.hypot(seg[:, 0], seg[:, 1]) / 0.01).astype(int))
    idx = np.repeat(np.arange(len(seg)), n)
    frac = np.concatenate([np.arange(k) / k for k in n])
    pts = np.vstack([path_xy[idx] + frac[:, None] * seg[idx], path_xy[-1:]])
    col = np.floor(pts[:, 0] / dx + 0.5).astype(int)
    row = rows - 1 - np.floor(pts[:, 1] / dy + 0.5).astype(int)
    assert ((row >= 0) & (row < rows) & (col >= 0) & (col < cols)).all(), "the path left the grid"
    inside = blocked[row, col]
    if not inside.any():
        return 0.0
    # depth: distance from the point to its cell's nearest edge shared with a free cell (or any edge, a bound)
    cx, cy = col * dx, (rows - 1 - row) * dy
    edge = np.minimum(0.5 * dx - np.abs(pts[:, 0] - cx), 0.5 * dy - np.abs(pts[:, 1] - cy))
    return float(edge[inside].max())


@pytest.mark.parametrize("occlusion", [False, True], ids=["all-seeing", "occluded"])
@pytest.mark.parametrize("name", NAMES)
def test_each_scenario_reaches_the_goal_or_stops_saying_it_is_sealed(built, name, occlusion):
    sc = built[name]
    r = driven(built, name, occlusion)
    assert r.occlusion is occlusion
    if reachable_with_full_knowledge(sc):
        assert r.reached, f"{name}: {r.reason}"
        assert r.reason.startswith("reached the goal")
        end = r.path_xy[-1]
        gx, gy = sc.goal[1] * sc.terrain.cell_size[0], (sc.terrain.shape[0] - 1 - sc.goal[0]) * sc.terrain.cell_size[1]
        assert math.hypot(end[0] - gx, end[1] - gy) <= 0.5 * max(sc.terrain.cell_size) + 1e-9
    else:
        assert not r.reached
        assert "sealed off" in r.reason, r.reason
        assert r.stopped and abs(r.states[-1, 3]) <= 2 * 0.05 + 1e-12
    # never inside a true obstacle (beyond the clearance), checked independently of the planner
    dx, dy = sc.terrain.cell_size
    assert deepest_intrusion(r.path_xy, r.true_blocked, dx, dy) <= r.clearance + 1e-9
    assert r.collisions == [] and r.violations == []


@pytest.mark.parametrize("occlusion", [False, True], ids=["all-seeing", "occluded"])
@pytest.mark.parametrize("name", NAMES)
def test_the_planner_ends_in_step_with_the_known_map_and_its_route_is_optimal(built, name, occlusion):
    r = driven(built, name, occlusion)
    t = r.terrain
    ref = solve_grid(t.elevation, t.cell_size, r.goal, slope_limit=built[name].slope_limit,
                     obstacles=r.known_obstacles, weights=r.weights)
    np.testing.assert_array_equal(r.replanner.values, ref.values)  # incremental repairs == a full solve, bit for bit
    np.testing.assert_array_equal(r.replanner.policy, ref.policy)
    fr = r.final_route
    if not reachable_with_full_knowledge(built[name]):
        assert not fr.reachable  # the sealed goal: the last plan found no route
        return
    assert fr.reachable
    # the last plan's route was optimal on the map known when it was planned; a map known later has only
    # more obstacles. Past its last cell known blocked now (an obstacle sensed on a stretch the car left
    # for its state-space join), the route misses all of them, so every move there is still optimal:
    # V(a) = C(a, b) + V(b) in a fresh solve on the final map
    cells = np.asarray(fr.cells)
    hit = np.flatnonzero(r.known_obstacles[cells[:, 0], cells[:, 1]])
    tail = cells[hit[-1] + 1:] if len(hit) else cells
    assert len(tail) >= 2 and tuple(tail[-1]) == tuple(r.goal)
    am, ad = r.weights
    z = t.elevation
    dx, dy = t.cell_size
    for a, b in zip(tail[:-1], tail[1:]):
        d = math.hypot((b[1] - a[1]) * dx, (b[0] - a[0]) * dy)
        move = am * abs(z[tuple(b)] - z[tuple(a)]) / d + ad * d
        assert ref.values[tuple(a)] == pytest.approx(move + ref.values[tuple(b)], rel=1e-9)
    if not len(hit):
        assert fr.cost == pytest.approx(ref.values[tuple(cells[0])], rel=1e-12)


def test_the_blind_corridor_is_left_in_reverse(built):
    for occlusion in (False, True):
        r = driven(built, "blind_corridor", occlusion)
        assert r.reached, r.reason
        assert r.reversals >= 1 and r.reverse_length_m > 1.0
        assert (r.direction < 0).any()
        for c in r.cusps:
            assert c["reason"], c  # the trace says why
        # the reverse samples move against the car's body heading
        rev = np.flatnonzero(r.direction[1:] < 0) + 1
        v = r.states[rev, 3]
        assert (v < 0).all()


def test_driven_length_is_close_to_the_full_knowledge_route(built):
    """No scenario with a full-knowledge route needs more than 4x its length: a loose bound (the car
    explores what it cannot see; the U-shaped trap with occlusion measured 3.2x, its walls hiding the
    way round until the car has driven along them); the ratios are in bench/bench_drive.py's table."""
    for name in NAMES:
        sc = built[name]
        if not reachable_with_full_knowledge(sc):
            continue
        ideal = full_knowledge(sc).length_m
        for occlusion in (False, True):
            r = driven(built, name, occlusion)
            assert r.driven_length_m >= 0.9 * ideal  # it cannot beat the optimum by much (fillets cut corners)
            assert r.driven_length_m <= 4.0 * ideal, (name, occlusion, r.driven_length_m, ideal)
