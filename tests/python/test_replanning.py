"""Online replanning: the Replanner's incremental repair against full solves, and offroad.drive.

The repair must give bit for bit the values and policy of a full solve on the
changed map with the same (frozen) weights; the SciPy Dijkstra reference of
test_planning.py checks the values independently. The drives run on small
synthetic terrains (1 m cells) and on the embedded Minnesota DEM.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import offroad
from offroad import DRY_SLOPE_LIMIT, WET_SLOPE_LIMIT, OffroadError, Replanner, TPSMConfig, drive, solve_grid

from route_oracle import assert_same_values, build_edges, reference_values  # noqa: E402

# --------------------------------------------------------------------------------------
# The repair equals a full solve
# --------------------------------------------------------------------------------------


def random_walk(rng, rows, cols, relief):
    z = np.cumsum(np.cumsum(rng.normal(0.0, relief, (rows, cols)), axis=0), axis=1) * 0.3
    return z + 0.5 * rng.normal(0.0, relief, (rows, cols))


@st.composite
def grids(draw):
    seed = draw(st.integers(0, 2**31 - 1))
    rng = np.random.default_rng(seed)
    rows, cols = draw(st.integers(4, 28)), draw(st.integers(4, 28))
    dx = draw(st.sampled_from([1.0, 2.0, 1.3]))
    dy = draw(st.sampled_from([1.0, 2.0, 0.9]))
    relief = draw(st.sampled_from([0.02, 0.08, 0.2]))
    z = random_walk(rng, rows, cols, relief)
    blocked = rng.random((rows, cols)) < draw(st.sampled_from([0.0, 0.1, 0.25]))
    goal = (int(rng.integers(rows)), int(rng.integers(cols)))
    blocked[goal] = False
    limit = draw(st.sampled_from([DRY_SLOPE_LIMIT, WET_SLOPE_LIMIT, math.inf]))
    weights = draw(st.sampled_from([(0.0, 1.0), (0.5, 0.5), (3.0, 0.2), "balanced"]))
    return seed, z, (dx, dy), blocked, goal, limit, weights


def fresh(z, cell_size, goal, blocked, limit, weights, method="value_iteration"):
    return solve_grid(z, cell_size, goal, slope_limit=limit, obstacles=blocked, weights=weights, method=method)


@settings(max_examples=60)
@given(grids(), st.data())
def test_repair_equals_a_full_solve_exactly(grid, data):
    seed, z, cell_size, blocked, goal, limit, weights = grid
    rng = np.random.default_rng(seed + 1)
    max_fraction = data.draw(st.sampled_from([1.0, 0.1, 0.0]))
    rp = Replanner(z, cell_size, goal, slope_limit=limit, obstacles=blocked, weights=weights,
                   max_fraction=max_fraction)
    frozen = rp.weights
    rows, cols = z.shape
    for _ in range(data.draw(st.integers(1, 4))):
        # cells on the current optimal tree (a stretch of a route) and random ones, blocked or freed
        start = (int(rng.integers(rows)), int(rng.integers(cols)))
        route = rp.route(start)
        on_tree = route.cells[1:-1][: int(rng.integers(0, 5))] if route.reachable else np.zeros((0, 2), int)
        others = np.column_stack([rng.integers(rows, size=6), rng.integers(cols, size=6)])
        cells = np.vstack([on_tree.reshape(-1, 2), others]).astype(np.int64)
        codes = np.where(rng.random(len(cells)) < 0.35, 0, 2).astype(np.uint8)
        codes[:len(on_tree)] = 2
        if data.draw(st.booleans()):  # usually keep the goal free (a blocked goal is tested below)
            codes[(cells[:, 0] == goal[0]) & (cells[:, 1] == goal[1])] = 0
        stats = rp.update(cells, codes)
        for (r, c), k in zip(cells, codes):
            blocked[r, c] = k != 0
        assert stats.mode in ("incremental", "unchanged", "full_solve")
        if max_fraction == 1.0 and not blocked[goal] and stats.mode == "full_solve":
            assert "goal" in stats.reason  # only a goal blocked before forces a solve
        if blocked[goal]:
            assert np.all(np.isinf(rp.values)) and not rp.policy.any()
            continue
        ref = fresh(z, cell_size, goal, blocked, limit, frozen)
        np.testing.assert_array_equal(rp.values, ref.values)  # bit for bit, inf where inf
        np.testing.assert_array_equal(rp.policy, ref.policy)
        np.testing.assert_array_equal(rp.obstacles != 0, blocked | ~np.isfinite(z))
    if not blocked[goal]:
        e = build_edges(z, cell_size[0], cell_size[1], limit, blocked)
        assert_same_values(rp.values, reference_values(e, z.shape, goal, *frozen))


def test_a_wall_across_the_route_is_repaired_incrementally_and_opened_again():
    rng = np.random.default_rng(3)
    z = random_walk(rng, 90, 120, 0.05)
    goal = (45, 100)
    rp = Replanner(z, 2.0, goal, slope_limit=DRY_SLOPE_LIMIT, max_fraction=1.0)
    values0, policy0 = rp.values, rp.policy
    route = rp.route((45, 5))
    assert route.reachable
    wall = np.zeros(z.shape, dtype=bool)
    wall[20:70, 30] = True
    stats = rp.block(wall, reason="water")
    assert stats.mode == "incremental" and stats.blocked == 50 and stats.reset > 50
    assert 0 < stats.values_changed <= stats.reset and stats.seconds > 0
    ref = solve_grid(z, 2.0, goal, slope_limit=DRY_SLOPE_LIMIT, obstacles=wall, weights=rp.weights)
    np.testing.assert_array_equal(rp.values, ref.values)
    np.testing.assert_array_equal(rp.policy, ref.policy)
    assert rp.obstacles[20, 30] == offroad.OBSTACLE_CODES["water"]
    detour = rp.route((45, 5))
    assert detour.length_m > route.length_m
    assert not wall[tuple(np.asarray(detour.cells).T)].any()
    stats = rp.free(wall)
    assert stats.mode == "incremental" and stats.freed == 50
    np.testing.assert_array_equal(rp.values, values0)
    np.testing.assert_array_equal(rp.policy, policy0)
    assert rp.last_stats == stats


def test_weights_stay_those_of_the_first_solve():
    rng = np.random.default_rng(5)
    z = random_walk(rng, 40, 40, 0.1)
    rp = Replanner(z, 2.0, (20, 20), slope_limit=DRY_SLOPE_LIMIT, weights="paper")
    first = offroad.cost_weights(z, 2.0, slope_limit=DRY_SLOPE_LIMIT)
    assert rp.weights == pytest.approx(first, rel=0, abs=0)
    mask = np.zeros(z.shape, dtype=bool)
    mask[5:15, 5:30] = True
    rp.block(mask)
    assert rp.weights == first
    # the paper's rule re-resolved on the changed map would differ, and so would every value
    assert offroad.cost_weights(z, 2.0, slope_limit=DRY_SLOPE_LIMIT, obstacles=mask) != first
    ref = solve_grid(z, 2.0, (20, 20), slope_limit=DRY_SLOPE_LIMIT, obstacles=mask, weights=rp.weights)
    np.testing.assert_array_equal(rp.values, ref.values)


def test_a_blocked_goal_and_the_fall_back():
    z = np.zeros((30, 30))
    rp = Replanner(z, 1.0, (15, 15), slope_limit=DRY_SLOPE_LIMIT, weights=(0.0, 1.0), max_fraction=0.05)
    stats = rp.block([(15, 15)])
    assert stats.mode == "full_solve" and "goal (15, 15) is blocked" in stats.reason
    assert np.isinf(rp.value((0, 0))) and rp.route((0, 0)).status == "goal_blocked"
    stats = rp.free([(15, 15)])
    assert stats.mode == "full_solve" and "was blocked before" in stats.reason
    assert rp.value((15, 0)) == 15.0
    ring = [(14, 14), (14, 15), (14, 16), (15, 14), (15, 16), (16, 14), (16, 16)]
    stats = rp.block(ring)
    assert stats.mode == "full_solve" and "max_fraction 0.05" in stats.reason
    rp.max_fraction = 1.0
    assert rp.free(ring).mode == "incremental"
    assert rp.solve_again().mode == "full_solve"


@pytest.mark.parametrize("call, pattern", [
    (lambda rp: rp.block([(0, 99)]), r"cells\[0\] = \(0, 99\) is off the grid"),
    (lambda rp: rp.block([(0.5, 1)]), "integer"),
    (lambda rp: rp.block(np.zeros((3, 3), bool)), "mask must have the grid's shape"),
    (lambda rp: rp.block([(1, 1)], reason="lava"), "reason must be one of"),
    (lambda rp: rp.update([(1, 1)], 300), r"codes must be 0..255"),
    (lambda rp: rp.update([(1, 1), (2, 2)], [1, 2, 3]), "one code or one per cell"),
    (lambda rp: rp.update([(1, 1)], 1.5), "codes must be integers"),
    (lambda rp: rp.free([(0, 0)]), r"cannot free cell \(0, 0\): its elevation is nan"),
    (lambda rp: setattr(rp, "max_fraction", 2.0), r"Replanner.max_fraction = 2: expected in \[0, 1\]"),
    (lambda rp: rp.route((10, 0)), r"start \(10, 0\) is off the grid"),
])
def test_bad_replanner_input_names_the_argument(call, pattern):
    z = np.zeros((10, 10))
    z[0, 0] = np.nan
    blocked = np.zeros((10, 10), bool)
    blocked[0, 0] = True
    rp = Replanner(z, 1.0, (5, 5), slope_limit=DRY_SLOPE_LIMIT, obstacles=blocked)
    before = rp.values
    with pytest.raises(ValueError, match=pattern):
        call(rp)
    np.testing.assert_array_equal(rp.values, before)


def test_replanner_takes_a_terrain_and_its_obstacles():
    t = offroad.Terrain(np.zeros((20, 30)), 2.0, obstacles=np.eye(20, 30, dtype=bool))
    rp = Replanner(t, (10, 25), slope_limit=DRY_SLOPE_LIMIT, method="dijkstra")
    assert rp.shape == (20, 30) and rp.cell_size == (2.0, 2.0) and rp.method == "dijkstra"
    assert rp.obstacles[3, 3] == offroad.OBSTACLE_CODES["user"] and np.isinf(rp.value((3, 3)))
    assert "Replanner 20x30" in repr(rp)
    with pytest.raises(ValueError, match="method must be"):
        Replanner(t, (10, 25), slope_limit=DRY_SLOPE_LIMIT, method="astar")


# --------------------------------------------------------------------------------------
# Driving with replanning
# --------------------------------------------------------------------------------------


def gentle(rows, cols, amplitude=0.6):
    """A 1 m terrain of gentle hills (slopes well under the dry limit)."""
    r, c = np.mgrid[:rows, :cols]
    return offroad.Terrain(100.0 + amplitude * np.sin(c / 7.0) * np.cos(r / 9.0), 1.0)


def corridor_case():
    """A mapped fence at col 40 with two gaps; the true world closes the one on the straight line."""
    rows, cols = 60, 80
    fence = np.zeros((rows, cols), bool)
    fence[:, 40] = True
    fence[27:33, 40] = False  # the corridor the first route takes
    fence[4:9, 40] = False  # another way round
    terrain = gentle(rows, cols).with_obstacles(fence, reason="building")
    closed = np.zeros((rows, cols), bool)
    closed[27:33, 40] = True
    return terrain, closed


CONFIG = TPSMConfig(v0=2.0, rho=4.0)


@pytest.fixture(scope="module")
def corridor_drive():
    terrain, closed = corridor_case()
    return drive(terrain, (30, 5), (30, 75), true_obstacles=closed, sensor_range=10.0,
                 slope_limit=DRY_SLOPE_LIMIT, config=CONFIG)


def inside_blocked(terrain, mask, xy, tol):
    """Samples deeper than tol inside a cell of mask: all four corners of the tol box in such cells (independent)."""
    rows, cols = mask.shape
    dx, dy = terrain.cell_size
    hit = np.ones(len(xy), bool)
    for sx in (-tol, tol):
        for sy in (-tol, tol):
            col = np.floor((xy[:, 0] + sx) / dx + 0.5).astype(int)
            row = rows - 1 - np.floor((xy[:, 1] + sy) / dy + 0.5).astype(int)
            ok = (row >= 0) & (row < rows) & (col >= 0) & (col < cols)
            b = ~ok
            b[ok] = mask[row[ok], col[ok]]
            hit &= b
    return hit


def test_a_closed_corridor_forces_a_detour_and_the_goal_is_reached(corridor_drive):
    r = corridor_drive
    terrain, closed = corridor_case()
    assert r.reached and "reached the goal (30, 75)" in r.reason
    first = r.events[0]
    assert first.kind == "initial" and first.route.reachable
    through_corridor = np.asarray(first.route.cells)
    assert np.any((through_corridor[:, 1] == 40) & (through_corridor[:, 0] >= 27) & (through_corridor[:, 0] <= 32))
    assert r.replans >= 1
    replans = [e for e in r.events if e.kind == "replan"]
    assert sum(e.cells_changed for e in replans) >= 1
    assert all(e.t > 0 and e.route.reachable and e.route_length_m > 0 and e.solve_seconds >= 0 for e in replans)
    assert replans[-1].route_length_m > first.route_length_m - 35  # from further along, but round the fence
    # the vehicle went through the northern gap (rows 4..8 -> y 51..55)
    x, y = r.path_xy[:, 0], r.path_xy[:, 1]
    k = np.flatnonzero((x[:-1] < 40) & (x[1:] >= 40))
    assert len(k) == 1 and 50.5 <= y[k[0]] <= 55.5
    assert r.driven_length_m > first.route_length_m + 10
    fr = np.asarray(r.final_route.cells)
    assert not closed[fr[:, 0], fr[:, 1]].any()
    assert not r.violations and not r.collisions
    assert r.known_obstacles[closed].sum() >= 1 and r.sensed[30, 40]
    # continuity of the driven path: no jump at the replans
    steps = np.hypot(*np.diff(r.path_xy, axis=0).T)
    assert steps.max() <= CONFIG.v0 * 0.02 * 1.05 + 1e-9


def test_the_final_route_is_optimal_for_the_final_known_map(corridor_drive):
    r = corridor_drive
    terrain = r.terrain
    known = r.known_obstacles
    fr = r.final_route
    assert fr.reachable and tuple(fr.cells[-1]) == (30, 75)
    assert not known[fr.cells[:, 0], fr.cells[:, 1]].any()
    ref = solve_grid(terrain.elevation, terrain.cell_size, (30, 75), slope_limit=DRY_SLOPE_LIMIT, obstacles=known,
                     weights=r.weights)
    np.testing.assert_array_equal(r.replanner.values, ref.values)  # the planner is in step with the known map
    start = tuple(fr.cells[0])
    assert fr.cost == pytest.approx(ref.values[start], rel=1e-12)
    e = build_edges(terrain.elevation, 1.0, 1.0, DRY_SLOPE_LIMIT, known)
    scipy_v = reference_values(e, known.shape, (30, 75), *r.weights)
    assert fr.cost == pytest.approx(scipy_v[start], rel=1e-12)


def test_the_vehicle_never_enters_a_sensed_obstacle():
    rng = np.random.default_rng(11)
    rows, cols = 70, 90
    terrain = gentle(rows, cols, 0.4)
    rr, cc = np.mgrid[:rows, :cols]
    hidden = np.zeros((rows, cols), bool)
    hidden |= (rr - 35) ** 2 + (cc - 20) ** 2 <= 9  # a boulder on the straight line
    hidden[27:42, 38] = True  # a log across it
    hidden |= (rr - 33) ** 2 + (cc - 58) ** 2 <= 16  # a pond
    hidden[np.abs((rr - 30) - (cc - 70)) <= 0.5] = True  # a diagonal log
    for _ in range(6):  # and clutter
        r0, c0 = rng.integers(15, 55), rng.integers(15, 75)
        hidden |= (rr - r0) ** 2 + (cc - c0) ** 2 <= rng.integers(1, 4) ** 2
    start, goal = (35, 3), (35, 86)
    hidden[start] = hidden[goal] = False
    r = drive(terrain, start, goal, true_obstacles=hidden, sensor_range=9.0, field_of_view=140.0,
              slope_limit=DRY_SLOPE_LIMIT, config=CONFIG, sense_interval=0.25)
    assert r.reached, r.reason
    assert r.replans >= 2
    assert r.violations == [] and r.collisions == []
    # independently: no driven sample deeper than the clearance inside a cell sensed blocked before it
    for k in np.flatnonzero(inside_blocked(terrain, hidden, r.path_xy, r.clearance)):
        rr_, cc_ = int(rows - 1 - np.floor(r.path_xy[k, 1] + 0.5)), int(np.floor(r.path_xy[k, 0] + 0.5))
        assert not (r.sensed_at[rr_, cc_] <= r.t[k]), f"t = {r.t[k]}: inside sensed obstacle {(rr_, cc_)}"
    assert not inside_blocked(terrain, hidden, r.path_xy, r.clearance).any()
    # the sensor looked ahead only: some cells beside the start were never seen
    assert np.isinf(r.sensed_at).any() and np.isfinite(r.sensed_at[start])


def test_a_sealed_goal_stops_the_vehicle_with_a_reason():
    terrain = gentle(50, 70)
    rr, cc = np.mgrid[:50, :70]
    d2 = (rr - 25) ** 2 + (cc - 60) ** 2
    ring = (d2 >= 16) & (d2 < 30)  # a hidden moat round the goal
    r = drive(terrain, (25, 4), (25, 60), true_obstacles=ring, sensor_range=16.0, slope_limit=DRY_SLOPE_LIMIT,
              config=CONFIG)
    assert not r.reached
    assert "sealed off" in r.reason and "no connection" in r.reason and "braked" in r.reason
    assert r.stopped and r.speed[-1] <= 0.1
    assert r.events[-1].kind == "stop" and not r.events[-1].route.reachable
    assert not r.final_route.reachable
    assert r.violations == [] and r.collisions == []
    # it stopped short of the moat, having braked along its heading
    assert np.all(np.diff(r.speed[-20:]) <= 1e-9)
    s = r.summary()
    json.dumps(s)
    assert s["reached"] is False and s["events"][-1]["kind"] == "stop"


def test_a_goal_unreachable_from_the_start_does_not_move():
    terrain = gentle(30, 30)
    wall = np.zeros((30, 30), bool)
    wall[:, 15] = True
    r = drive(terrain.with_obstacles(wall), (15, 2), (15, 28), true_obstacles=np.zeros((30, 30), bool),
              sensor_range=5.0, slope_limit=DRY_SLOPE_LIMIT)
    assert not r.reached and r.stopped and "no route on the prior map" in r.reason
    assert len(r.path_xy) == 1 and r.events[0].kind == "stop"


def test_an_obstacle_in_sight_at_the_start_replans_before_moving():
    terrain = gentle(40, 60)
    hidden = np.zeros((40, 60), bool)
    hidden[15:26, 8] = True
    r = drive(terrain, (20, 2), (20, 50), true_obstacles=hidden, sensor_range=8.0, slope_limit=DRY_SLOPE_LIMIT,
              config=CONFIG)
    assert r.reached and r.events[1].t == 0.0 and "before moving" in r.events[1].note
    assert r.collisions == []


@pytest.mark.parametrize("kw, pattern", [
    (dict(true_obstacles=np.zeros((3, 3), bool)), r"true_obstacles must have the terrain's shape \(40, 60\)"),
    (dict(sensor_range=0.0), "drive.sensor_range = 0.0: expected a finite number > 0"),
    (dict(field_of_view=400.0), "drive.field_of_view = 400.0: expected at most 360"),
    (dict(config=TPSMConfig(v_start=0.0)), "drive.config.v_start = 0.0: expected None or at least min_speed"),
    (dict(start=(20, 99)), r"start \(20, 99\) is off the grid"),
    (dict(clearance=0.6), "drive.clearance = 0.6: expected under half a cell"),
    (dict(config="fast"), "drive.config = a str: expected an offroad.TPSMConfig"),
    (dict(occlusion="yes"), "drive.occlusion = 'yes': expected True or False"),
    (dict(allow_reverse=1), "drive.allow_reverse = 1: expected True or False"),
    (dict(known_space=None), "drive.known_space = None: expected True or False"),
    (dict(reverse_speed=0.0), "drive.reverse_speed = 0.0: expected a finite number > 0"),
    (dict(reverse_speed=math.inf), "drive.reverse_speed = inf: expected a finite number > 0"),
    (dict(reverse_speed=0.08), "drive.reverse_speed = 0.08: expected more than 2 min_speed"),
    (dict(near_obstacle_speed=-1.0), "drive.near_obstacle_speed = -1.0: expected a finite number > 0"),
    (dict(join_expansions=0), "drive.join_expansions = 0: expected an integer >= 1"),
    (dict(join_expansions=2.5), "drive.join_expansions = 2.5: expected an integer >= 1"),
    (dict(join_expansions=True), "drive.join_expansions = True: expected an integer >= 1"),
])
def test_bad_drive_input_names_the_argument(kw, pattern):
    args = dict(terrain=gentle(40, 60), start=(20, 2), goal=(20, 50), true_obstacles=np.zeros((40, 60), bool),
                sensor_range=8.0, slope_limit=DRY_SLOPE_LIMIT)
    args.update(kw)
    with pytest.raises(ValueError, match=pattern):
        drive(**args)
    with pytest.raises(ValueError, match="terrain must be an offroad.Terrain"):
        drive(np.zeros((5, 5)), (1, 1), (3, 3), true_obstacles=np.zeros((5, 5), bool), sensor_range=1.0,
              slope_limit=DRY_SLOPE_LIMIT)


def test_demo_scenario_on_the_embedded_dem():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sc = offroad.replanning.demo_scenario()
    assert set(sc.obstacles) == {"fallen tree line", "pond", "closed corridor"}
    assert sc.terrain.obstacle_counts()["user"] == int(sc.obstacles_on_map["fence"].sum())
    r = sc.drive()
    assert r.reached, r.reason
    assert r.violations == [] and r.collisions == []
    # each hidden obstacle was sensed, and the plan changed for it
    for name, mask in sc.obstacles.items():
        assert r.known_obstacles[mask].any(), name
    assert r.replans >= 3
    assert {e.repair.mode for e in r.events[1:]} <= {"incremental", "full_solve"}
    assert any(e.repair.mode == "incremental" for e in r.events)
    json.dumps(r.summary())
    ax = offroad.plots.plot_replanning(r)
    assert ax.get_title().startswith("Replanning: reached")
    plt.close(ax.figure)
    with pytest.raises(OffroadError, match="400 x 400"):
        offroad.replanning.demo_scenario(gentle(40, 40))


def test_replanning_figures(corridor_drive, tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    r = corridor_drive
    frames = offroad.plots.plot_replanning_frames(r, r.terrain)
    assert len(frames) == len(r.events)
    assert "initial" in frames[0].axes[0].get_title() and "replan" in frames[1].axes[0].get_title()
    assert not plt.get_fignums()  # the frames are not pyplot figures: they do not pile up
    grid = offroad.plots.plot_replanning_frames(r, ncols=2)
    assert len([a for a in grid.axes if a.axison]) == len(r.events)
    plt.close(grid)
    with pytest.raises(ValueError, match="ncols must be a positive integer"):
        offroad.plots.plot_replanning_frames(r, ncols=0)
    paths = offroad.plots.save_replanning_figures(r, tmp_path / "figs", prefix="corridor", dpi=40)
    assert paths[0].name == "corridor_summary.png" and paths[-1].name == "corridor_frames.png"
    assert len(paths) == len(r.events) + 2 and all(p.stat().st_size > 2000 for p in paths)
    assert not list((tmp_path / "figs").glob("*.tmp*"))
    assert not plt.get_fignums()


def test_readme_replanning_examples_run(monkeypatch):
    import matplotlib

    matplotlib.use("Agg")
    root = Path(__file__).resolve().parents[2]
    text = root.joinpath("README.md").read_text()
    start = text.index("## Online replanning")
    section = text[start:text.index("\n## ", start + 1)]
    blocks = [b.split("```", 1)[0] for b in section.split("```python")[1:]]
    assert len(blocks) == 2
    monkeypatch.chdir(root)
    ns: dict = {"__name__": "readme"}
    save = 'offroad.plots.save_replanning_figures(result, "replanning_figures")'
    assert save in blocks[0]
    # the figures take seconds to render (21 PNGs): save_replanning_figures is tested on a shorter drive above
    exec(compile(blocks[0].replace(save, "pass"), "README.md", "exec"), ns)
    assert ns["result"].reached and ns["result"].violations == []
    assert ns["result"].reason.startswith("reached the goal (5, 395)")
    assert ns["result"].reversals >= 1 and ns["result"].cusps[0]["reason"]  # the example backs up once, and says why
    exec(compile(blocks[1], "README.md", "exec"), ns)
    assert ns["stats"].mode == "incremental" and ns["rp"].route((40, 330)).length_m == pytest.approx(79.4975, abs=1e-4)


def test_a_finer_arc_sample_step_keeps_a_fillet_off_an_obstacle_corner():
    from offroad.replanning.geometry import DriveGrid as _Grid

    obst = np.zeros((20, 20), bool)
    obst[11, 9] = True
    t = offroad.Terrain(np.zeros((20, 20)), 1.0, obstacles=obst)
    w = [(17.6, 12.3), (4.3, 3.7), (8.9, 11.1)]  # both legs clear of the cell; the corner arc passes it
    g = _Grid(t)
    coarse = offroad.plan_local_path(w, TPSMConfig(rho=3.2), t)  # samples every 0.25 m: clips the corner
    fine = offroad.plan_local_path(w, TPSMConfig(rho=3.2), t, arc_sample_step=0.005)
    deep = [g.intrudes(obst, tr.evaluate(np.linspace(0, tr.length, 40000))[0], 0.0025).any() for tr in (coarse, fine)]
    assert deep == [True, False]
    assert fine.corner_radii[0] < coarse.corner_radii[0]
    with pytest.raises(ValueError, match="arc_sample_step must be a length > 0 m"):
        offroad.plan_local_path(w, TPSMConfig(), t, arc_sample_step=0.0)


def test_without_reverse_the_blind_corridor_cannot_be_left_and_the_drive_says_so():
    """allow_reverse=False: the same corridor the suite leaves by backing up is a dead end for a car
    that only drives forward at its turning radius: it stops, at rest, with the search's reason."""
    from offroad.replanning.scenarios import SCENARIOS

    sc = SCENARIOS["blind_corridor"]()
    r = sc.drive(allow_reverse=False)
    assert not r.reached and r.reversals == 0 and not (r.direction < 0).any()
    assert r.stopped and "no join" in r.reason
    assert r.collisions == [] and r.violations == []
    back = sc.drive()
    assert back.reached and back.reversals >= 1


def test_the_known_space_rule_keeps_the_car_to_ground_it_has_seen():
    """known_space=True: at every driven sample, the car could stop (at decel_max) before reaching ground it
    had not seen yet along the way it went on; with occlusion and walls, that binds."""
    from offroad.replanning.scenarios import SCENARIOS

    sc = SCENARIOS["u_trap"]()
    dx, dy = sc.terrain.cell_size
    rows = sc.terrain.shape[0]
    b = sc.config.decel_max

    def unsafe_samples(r):
        """Samples (every 5th) from which the car, braking at decel_max along the path it then drove, would
        reach a cell not seen by then (other than its own): an independent reading of the rule."""
        xy, t, v = r.path_xy, r.t, np.abs(r.states[:, 3])
        seg = np.r_[0.0, np.cumsum(np.hypot(*np.diff(xy, axis=0).T))]
        col = np.floor(xy[:, 0] / dx + 0.5).astype(int)
        row = rows - 1 - np.floor(xy[:, 1] / dy + 0.5).astype(int)
        seen_at = r.sensed_at[row, col]
        bad = []
        for k in range(0, len(t), 5):
            j = np.searchsorted(seg, seg[k] + v[k] * v[k] / (2 * b))
            ahead = slice(k, min(j + 1, len(t)))
            if not np.all((seen_at[ahead] <= t[k] + 1e-9) | ((row[ahead] == row[k]) & (col[ahead] == col[k]))):
                bad.append(k)
        return bad

    r = sc.drive(occlusion=True)
    assert r.reached and r.retimes > 0 and r.collisions == []
    assert unsafe_samples(r) == []
    # the check can fail: without the rule the car outruns what it has seen (and, here, hits hidden walls)
    reckless = sc.drive(occlusion=True, known_space=False)
    assert unsafe_samples(reckless) and reckless.collisions
