"""The hybrid-A* join search through offroad._core, checked by independent NumPy oracles.

Scenes are built from NumPy arrays; V comes from the route planner (offroad._core.solve_grid).
Every returned sample is checked against the obstacle cells directly, and each segment's
fillet waypoints are rebuilt with offroad.plan_local_path and compared with the samples.
"""
import math

import numpy as np
import pytest

import offroad
from offroad import _core

D = 0.5  # cell size [m]
R = 3.0  # turning radius [m]
MARGIN = 0.1 * D


def _scene(n, goal_xy, walls=()):
    """A flat n x n grid, V towards goal_xy solved before the walls (x0, y0, x1, y1 rectangles) are known."""
    elevation = np.zeros((n, n))
    blocked = np.zeros((n, n), np.uint8)
    gx, gy = goal_xy
    goal = (n - 1 - int(math.floor(gy / D + 0.5)), int(math.floor(gx / D + 0.5)))
    values = _core.solve_grid(elevation, D, D, goal, np.inf, None, "explicit", 0.0, 1.0, "dijkstra").values.copy()
    xs = np.arange(n) * D
    ys = (n - 1 - np.arange(n)) * D
    for x0, y0, x1, y1 in walls:
        blocked[np.ix_((ys >= y0) & (ys <= y1), (xs >= x0) & (xs <= x1))] = 1
    return blocked, elevation, values


def _value(values, x, y):
    n = values.shape[0]
    return values[n - 1 - int(math.floor(y / D + 0.5)), int(math.floor(x / D + 0.5))]


def _targets(values, xs, y, heading):
    t = np.array([[x, y, heading] for x in xs], float)
    return t, np.array([_value(values, x, y) for x in xs])


def _check_clear(blocked, path):
    """Independent check: every sample's cell is free and no blocked cell's square is within margin / 2."""
    n_rows, n_cols = blocked.shape
    cols = np.floor(path[:, 0] / D + 0.5).astype(int)
    rows = n_rows - 1 - np.floor(path[:, 1] / D + 0.5).astype(int)
    assert ((cols >= 0) & (cols < n_cols) & (rows >= 0) & (rows < n_rows)).all()
    assert not blocked[rows, cols].any()
    br, bc = np.nonzero(blocked)
    if len(br):
        cx, cy = bc * D, (n_rows - 1 - br) * D
        ex = np.maximum(0.0, np.abs(path[:, :1] - cx[None, :]) - D / 2)
        ey = np.maximum(0.0, np.abs(path[:, 1:2] - cy[None, :]) - D / 2)
        assert np.hypot(ex, ey).min() >= 0.49 * MARGIN


def _check_geometry(result):
    """plan_local_path(segment waypoints, rho = R) reproduces the samples of each segment to 1e-6."""
    path = result["path"]
    assert len(path) >= 2
    steps = np.hypot(np.diff(path[:, 0]), np.diff(path[:, 1]))
    assert steps.max() <= MARGIN * (1 + 1e-9)
    # segments alternate direction: split the samples where the direction changes
    cuts = np.nonzero(np.diff(path[:, 3]) != 0)[0] + 1
    groups = np.split(path, cuts)
    assert len(groups) == len(result["segments"])
    for seg, rows in zip(result["segments"], groups):
        assert (rows[:, 3] == seg["direction"]).all()
        traj = offroad.plan_local_path(seg["waypoints"], offroad.TPSMConfig(rho=R))
        assert traj.length == pytest.approx(seg["length"], rel=1e-9)
        pos, tan, _ = traj.evaluate(np.linspace(0.0, seg["length"], len(rows)))
        np.testing.assert_allclose(pos, rows[:, :2], atol=1e-6, rtol=0)
        dh = np.angle(np.exp(1j * (np.arctan2(tan[:, 1], tan[:, 0]) - rows[:, 2])))
        assert np.abs(dh).max() <= 1e-6
    # the direction changes are the cusps, at the ends of the segments
    assert len(result["cusps"]) == len(result["segments"]) - 1
    for c, rows in zip(result["cusps"], groups[1:]):
        assert np.hypot(*(c[:2] - rows[0, :2])) <= 1e-9


def test_open_field_target_ahead_joins_forward_without_cusp():
    blocked, z, values = _scene(80, (35.0, 20.0))
    targets, costs = _targets(values, np.arange(8.0, 31.0, 2.0), 20.0, 0.0)
    r = _core.join_search(blocked, z, D, np.inf, values, 0.0, 1.0, (5.0, 20.0, 0.0), targets, costs,
                          turning_radius=R, start_direction=1)
    assert r["ok"], r["reason"]
    assert r["reason"] == ""
    assert len(r["cusps"]) == 0 and r["reverse_length"] == 0.0
    assert [s["direction"] for s in r["segments"]] == [1]
    assert r["cost"] == pytest.approx(30.0, rel=1e-9)
    end = targets[r["target"]]
    assert np.hypot(*(r["path"][-1, :2] - end[:2])) <= 1e-5
    assert set(r) == {"ok", "reason", "target", "cost", "length", "reverse_length", "expansions", "seconds",
                      "segments", "path", "cusps"}
    _check_clear(blocked, r["path"])
    _check_geometry(r)


def test_wall_in_front_route_behind_needs_a_cusp_and_stays_clear():
    blocked, z, values = _scene(80, (5.0, 20.0), walls=[(21.0, 2.0, 21.5, 38.0)])
    targets, costs = _targets(values, np.arange(18.0, 7.5, -1.0), 20.0, math.pi)
    r = _core.join_search(blocked, z, D, np.inf, values, 0.0, 1.0, (20.0, 20.0, 0.0), targets, costs,
                          turning_radius=R, start_direction=0)
    assert r["ok"], r["reason"]
    assert len(r["cusps"]) >= 1
    assert r["reverse_length"] > 0
    assert r["segments"][-1]["direction"] == 1
    assert r["length"] == pytest.approx(sum(s["length"] for s in r["segments"]), rel=1e-12)
    _check_clear(blocked, r["path"])
    _check_geometry(r)
    # the plain straight-ahead probe says why: the wall is 1 m ahead
    ahead = _core.free_run(blocked, z, D, np.inf, (20.0, 20.0, 0.0), 1, 0.0, 10.0)
    assert 0.5 < ahead < 0.8


def test_rolling_forward_the_first_segment_is_at_least_first_cusp_min():
    blocked, z, values = _scene(80, (5.0, 20.0), walls=[(21.0, 2.0, 21.5, 38.0)])
    targets, costs = _targets(values, np.arange(18.0, 7.5, -1.0), 20.0, math.pi)
    args = (blocked, z, D, np.inf, values, 0.0, 1.0, (20.0, 20.0, 0.0), targets, costs)
    r = _core.join_search(*args, turning_radius=R, start_direction=1, first_cusp_min=0.5)
    assert r["ok"], r["reason"]
    assert r["segments"][0]["direction"] == 1
    assert r["segments"][0]["length"] >= 0.5 - 1e-9
    _check_clear(blocked, r["path"])
    _check_geometry(r)
    stuck = _core.join_search(*args, turning_radius=R, start_direction=1, first_cusp_min=2.0)
    assert not stuck["ok"]
    assert "boxed in" in stuck["reason"]
    assert stuck["segments"] == [] and stuck["path"].shape == (0, 4) and stuck["cusps"].shape == (0, 3)


def test_boxed_in_a_pen_smaller_than_a_turn():
    pen = [(13, 13, 17, 13.4), (13, 16.6, 17, 17), (13, 13, 13.4, 17), (16.6, 13, 17, 17)]
    blocked, z, values = _scene(60, (25.0, 5.0), walls=pen)
    targets, costs = _targets(values, np.arange(20.0, 25.5, 1.0), 5.0, 0.0)
    r = _core.join_search(blocked, z, D, np.inf, values, 0.0, 1.0, (15.0, 15.0, 0.3), targets, costs,
                          turning_radius=R, start_direction=0)
    assert not r["ok"]
    assert "boxed in on the known map" in r["reason"]
    assert 1 < r["expansions"] < 20000


def test_reeds_shepp_and_free_run():
    assert _core.reeds_shepp((0.0, 0.0, 0.0), (-5.0, 0.0, 0.0), 2.0) == [("S", pytest.approx(-5.0))]
    segs = _core.reeds_shepp((0.0, 0.0, 0.0), (0.0, 4.0, math.pi), 2.0)  # a half circle to the left
    assert [k for k, _ in segs] == ["L"] and segs[0][1] == pytest.approx(2.0 * math.pi)
    blocked = np.zeros((20, 20), np.uint8)
    z = np.zeros((20, 20))
    assert _core.free_run(blocked, z, D, np.inf, (2.0, 5.0, 0.0), -1, 0.0, 1.5) == pytest.approx(1.5)
    # a slope limit the terrain breaks: a ramp of 1 m per cell along x
    ramp = np.tile(np.arange(20.0), (20, 1))
    assert _core.free_run(blocked, ramp, D, 0.5, (2.0, 5.0, 0.0), 1, 0.0, 3.0) < D  # slope 2 > 0.5 within a cell
    assert _core.free_run(blocked, ramp, D, 0.5, (2.0, 5.0, math.pi / 2), 1, 0.0, 3.0) == pytest.approx(3.0)  # across
    assert _core.free_run(blocked, ramp, D, 5.0, (2.0, 5.0, 0.0), 1, 0.0, 3.0) == pytest.approx(3.0)


def test_bad_inputs_raise_clear_errors():
    blocked, z, values = _scene(20, (5.0, 5.0))
    t, c = np.array([[5.0, 5.0, 0.0]]), np.array([0.0])
    good = dict(turning_radius=R, start_direction=1)
    with pytest.raises(ValueError, match="blocked has shape"):
        _core.join_search(blocked[:5], z, D, np.inf, values, 0.0, 1.0, (2.0, 2.0, 0.0), t, c, **good)
    with pytest.raises(ValueError, match="values must be a float array of the grid's shape"):
        _core.join_search(blocked, z, D, np.inf, values[:, :3], 0.0, 1.0, (2.0, 2.0, 0.0), t, c, **good)
    with pytest.raises(ValueError, match="targets must be a"):
        _core.join_search(blocked, z, D, np.inf, values, 0.0, 1.0, (2.0, 2.0, 0.0), t[:, :2], c, **good)
    with pytest.raises(ValueError, match="target_costs must be"):
        _core.join_search(blocked, z, D, np.inf, values, 0.0, 1.0, (2.0, 2.0, 0.0), t, np.zeros(2), **good)
    with pytest.raises(ValueError, match="start must be a pose"):
        _core.join_search(blocked, z, D, np.inf, values, 0.0, 1.0, (2.0, math.nan, 0.0), t, c, **good)
    with pytest.raises(ValueError, match="JoinOptions.turning_radius = 0: expected a finite radius > 0 m"):
        _core.join_search(blocked, z, D, np.inf, values, 0.0, 1.0, (2.0, 2.0, 0.0), t, c, turning_radius=0.0)
    with pytest.raises(ValueError, match="cell_size"):
        _core.join_search(blocked, z, -1.0, np.inf, values, 0.0, 1.0, (2.0, 2.0, 0.0), t, c, **good)
    with pytest.raises(ValueError, match="start_direction"):
        _core.join_search(blocked, z, D, np.inf, values, 0.0, 1.0, (2.0, 2.0, 0.0), t, c, turning_radius=R,
                          start_direction=2)
    with pytest.raises(ValueError, match="target 0 must be finite"):
        _core.join_search(blocked, z, D, np.inf, values, 0.0, 1.0, (2.0, 2.0, 0.0), np.array([[math.inf, 0, 0]]),
                          c, **good)
    with pytest.raises(ValueError, match="turning radius must be a finite length > 0"):
        _core.reeds_shepp((0, 0, 0), (1, 1, 0), -1.0)
    with pytest.raises(ValueError, match="direction must be"):
        _core.free_run(blocked, z, D, np.inf, (2.0, 2.0, 0.0), 0, 0.0, 1.0)


def _bilinear(z, x, y):
    """Independent bilinear elevation between cell centres (cell centre x = col D, y = (rows - 1 - row) D)."""
    n_rows, n_cols = z.shape
    fc, fj = x / D, y / D
    c0 = np.clip(np.floor(fc).astype(int), 0, n_cols - 1)
    j0 = np.clip(np.floor(fj).astype(int), 0, n_rows - 1)
    c1, j1 = np.minimum(c0 + 1, n_cols - 1), np.minimum(j0 + 1, n_rows - 1)
    a, b = np.clip(fc - c0, 0, 1), np.clip(fj - j0, 0, 1)
    r0, r1 = n_rows - 1 - j0, n_rows - 1 - j1
    return ((1 - a) * (1 - b) * z[r0, c0] + a * (1 - b) * z[r0, c1] + (1 - a) * b * z[r1, c0]
            + a * b * z[r1, c1])


def test_a_ridge_steeper_than_the_slope_limit_is_driven_around():
    n, limit = 80, 0.3
    z = np.zeros((n, n))
    xs, ys = np.arange(n) * D, (n - 1 - np.arange(n)) * D
    z[np.ix_((ys >= 15) & (ys <= 25), (xs >= 12) & (xs <= 14))] = 3.0  # a 3 m high ridge across the way
    blocked = np.zeros((n, n), np.uint8)
    goal = (n - 1 - int(30 / D), int(35 / D))
    values = _core.solve_grid(z, D, D, goal, limit, None, "explicit", 0.0, 1.0, "dijkstra").values.copy()
    targets, costs = _targets(values, np.arange(20.0, 31.0, 2.0), 30.0, 0.0)
    r = _core.join_search(blocked, z, D, limit, values, 0.0, 1.0, (5.0, 20.0, 0.0), targets, costs,
                          turning_radius=R, start_direction=1)
    assert r["ok"], r["reason"]
    p = r["path"]
    # independent slope check over chords of about one cell (every 10th sample, <= 0.5 m apart)
    zs = _bilinear(z, p[::10, 0], p[::10, 1])
    ds = np.hypot(np.diff(p[::10, 0]), np.diff(p[::10, 1]))
    assert (np.abs(np.diff(zs)) <= limit * ds + 0.05).all()
    assert np.abs(_bilinear(z, p[:, 0], p[:, 1])).max() < 1.0  # never up the ridge
    _check_geometry(r)
    # the same search without a slope limit drives straight over it
    flat = _core.join_search(blocked, z, D, np.inf, values, 0.0, 1.0, (5.0, 20.0, 0.0), targets, costs,
                             turning_radius=R, start_direction=1)
    assert flat["ok"]
    assert _bilinear(z, flat["path"][:, 0], flat["path"][:, 1]).max() > 1.0
    assert flat["cost"] < r["cost"]  # alpha_m = 0: the climb costs nothing, the detour does


def test_unknown_elevation_blocks_like_an_obstacle():
    blocked, z, values = _scene(80, (5.0, 20.0))
    xs, ys = np.arange(80) * D, (79 - np.arange(80)) * D
    z[np.ix_((ys >= 2) & (ys <= 38), (xs >= 21) & (xs <= 21.5))] = np.nan  # the wall as a NaN band
    targets, costs = _targets(values, np.arange(18.0, 7.5, -1.0), 20.0, math.pi)
    r = _core.join_search(blocked, z, D, np.inf, values, 0.0, 1.0, (20.0, 20.0, 0.0), targets, costs,
                          turning_radius=R, start_direction=0)
    assert r["ok"], r["reason"]
    assert len(r["cusps"]) >= 1
    _check_clear(np.isnan(z).astype(np.uint8), r["path"])
    _check_geometry(r)


def test_cost_is_distance_plus_slope_term_plus_the_target_cost():
    n, k, alpha_m = 80, 0.1, 2.0
    xs = np.arange(n) * D
    z = np.tile(k * xs, (n, 1))  # a uniform ramp up towards +x
    blocked = np.zeros((n, n), np.uint8)
    goal = (n - 1 - int(20 / D), int(35 / D))
    values = _core.solve_grid(z, D, D, goal, np.inf, None, "explicit", alpha_m, 1.0, "dijkstra").values.copy()
    targets, costs = _targets(values, np.arange(10.0, 31.0, 2.0), 20.0, 0.0)
    r = _core.join_search(blocked, z, D, np.inf, values, alpha_m, 1.0, (5.0, 20.0, 0.0), targets, costs,
                          turning_radius=R, start_direction=1, reverse_factor=3.0)
    assert r["ok"], r["reason"]
    assert len(r["segments"]) == 1 and r["reverse_length"] == 0.0
    # straight up the ramp: alpha_d L + alpha_m (k L) / ((dx + dy) / 2) + V(target)
    expect = r["length"] * (1.0 + alpha_m * k / D) + costs[r["target"]]
    assert r["cost"] == pytest.approx(expect, rel=1e-9)
