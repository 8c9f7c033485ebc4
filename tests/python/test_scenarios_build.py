"""offroad.replanning.scenarios: every scenario builds as described and tests replanning.

What a drive makes of them (reached, replans, reversals) is tested elsewhere;
here: the setting, start and goal free in the true world, the route with full
knowledge where one must exist (and none round the sealed goal), hidden
obstacles across the prior route, the blind corridor too narrow to turn in.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import offroad
from offroad import DRY_SLOPE_LIMIT, Replanner, TPSMConfig, solve_grid
from offroad.replanning import scenarios as S
from offroad.replanning import Scenario

NAMES = ["wall_gap_left_edge", "wall_gap_right_edge", "wall_gap_middle", "wall_gap_off_centre", "wall_gap_3",
         "wall_gap_5", "u_trap", "blind_corridor", "zigzag_walls", "diagonal_wall", "random_field_1",
         "random_field_2", "random_field_3", "sealed_goal", "real_dem"]
SYNTHETIC = [n for n in NAMES if n != "real_dem"]


@pytest.fixture(scope="module")
def built():
    return S.suite()


def test_the_suite_holds_every_scenario(built):
    assert list(S.SCENARIOS) == NAMES and list(built) == NAMES
    for name, sc in built.items():
        assert isinstance(sc, Scenario) and sc.name == name and sc.description
        assert sc.obstacles and all(m.shape == sc.terrain.shape and m.dtype == bool and m.any()
                                    for m in sc.obstacles.values())
        union = np.zeros(sc.terrain.shape, bool)
        for m in sc.obstacles.values():
            union |= m
        assert np.array_equal(union, sc.true_obstacles)
        # hidden: none of them on the map
        assert not (sc.true_obstacles & (sc.terrain.obstacles != 0)).any()
        assert sc.sensor_range == 8.0 and sc.field_of_view is None
        assert sc.config == TPSMConfig(v0=2.0, rho=3.0) and sc.slope_limit == DRY_SLOPE_LIMIT
        assert set(sc.kwargs()) >= {"terrain", "start", "goal", "true_obstacles", "sensor_range", "slope_limit"}


def test_the_builders_are_deterministic():
    for name in ("random_field_1", "diagonal_wall", "real_dem"):
        a, b = S.SCENARIOS[name](), S.SCENARIOS[name]()
        assert np.array_equal(a.true_obstacles, b.true_obstacles)
    fields = [S.SCENARIOS[f"random_field_{k}"]().true_obstacles for k in (1, 2, 3)]
    assert not np.array_equal(fields[0], fields[1]) and not np.array_equal(fields[1], fields[2])


@pytest.mark.parametrize("name", SYNTHETIC)
def test_the_synthetic_setting(built, name):
    sc = built[name]
    t = sc.terrain
    assert t.shape == (80, 80) and tuple(t.cell_size) == (1.0, 1.0) and not (t.obstacles != 0).any()
    rows = t.shape[0]
    assert rows - 1 - sc.start[0] <= 6  # near the south edge
    assert sc.goal == (sc.start[0] - 60, sc.start[1])  # 60 m north
    z = t.elevation
    steepest = max(np.abs(np.diff(z, axis=0)).max(), np.abs(np.diff(z, axis=1)).max(),
                   np.abs(z[1:, 1:] - z[:-1, :-1]).max() / math.sqrt(2),
                   np.abs(z[1:, :-1] - z[:-1, 1:]).max() / math.sqrt(2))
    assert 0.01 < steepest < 0.5 * DRY_SLOPE_LIMIT  # sloped, well inside the dry limit


def test_start_and_goal_are_free_in_the_true_world(built):
    for sc in built.values():
        for cell in (sc.start, sc.goal):
            assert sc.terrain.obstacles[cell] == 0 and not sc.true_obstacles[cell]


def test_a_full_knowledge_route_exists_exactly_where_expected(built):
    for name, sc in built.items():
        fk = S.full_knowledge(sc)
        assert S.reachable_with_full_knowledge(sc) == fk.reachable == (name != "sealed_goal"), name
        if not fk.reachable:
            continue
        cells = np.asarray(fk.cells)
        assert tuple(cells[0]) == sc.start and tuple(cells[-1]) == sc.goal
        true_map = (sc.terrain.obstacles != 0) | sc.true_obstacles
        assert not true_map[cells[:, 0], cells[:, 1]].any()
        assert fk.length_m > S.prior_route(sc).length_m  # the hidden obstacles cost a detour
    sealed = S.full_knowledge(built["sealed_goal"])
    assert "no connection" in sealed.reason or "unreachable" in sealed.reason.lower()


def test_full_knowledge_uses_the_weights_the_drive_freezes(built):
    sc = built["wall_gap_middle"]
    rp = Replanner(sc.terrain, sc.goal, slope_limit=sc.slope_limit)  # what drive() builds on the prior map
    true_map = (sc.terrain.obstacles != 0) | sc.true_obstacles
    ref = solve_grid(sc.terrain.elevation, sc.terrain.cell_size, sc.goal, slope_limit=sc.slope_limit,
                     obstacles=true_map, weights=rp.weights)
    fk = S.full_knowledge(sc)
    assert np.array_equal(np.asarray(fk.cells), np.asarray(ref.route(sc.start).cells))
    assert fk.cost == pytest.approx(ref.values[sc.start], rel=1e-12)
    # not the weights re-resolved on the true map ('paper' averages over the allowed moves)
    other = solve_grid(sc.terrain.elevation, sc.terrain.cell_size, sc.goal, slope_limit=sc.slope_limit,
                       obstacles=true_map)
    assert (other.alpha_m, other.alpha_d) != rp.weights
    # the weights a drive freezes are these: the drive's own planner is built the same way
    assert S._replanner(sc, "paper", "value_iteration").weights == rp.weights


@pytest.mark.parametrize("name", NAMES)
def test_hidden_obstacles_cross_the_prior_route(built, name):
    sc = built[name]
    prior = S.prior_route(sc)
    assert prior.reachable
    cells = np.asarray(prior.cells)
    on_route = sc.true_obstacles[cells[:, 0], cells[:, 1]]
    assert on_route.any(), f"{name}: the prior route misses every hidden obstacle: nothing to replan"


def test_the_walls_and_their_gaps(built):
    gaps = {"wall_gap_left_edge": (0, 3), "wall_gap_right_edge": (76, 79), "wall_gap_middle": (38, 41),
            "wall_gap_off_centre": (14, 17), "wall_gap_3": (45, 47), "wall_gap_5": (54, 58)}
    for name, (c0, c1) in gaps.items():
        wall = built[name].obstacles["wall"]
        rows = np.flatnonzero(wall.any(axis=1))
        assert len(rows) == 1
        free = np.flatnonzero(~wall[rows[0]])
        assert free.tolist() == list(range(c0, c1 + 1))
    assert len(np.flatnonzero(~built["wall_gap_3"].obstacles["wall"][S.WALL_ROW])) == 3
    assert len(np.flatnonzero(~built["wall_gap_5"].obstacles["wall"][S.WALL_ROW])) == 5
    assert 39 <= np.mean(gaps["wall_gap_middle"]) <= 40  # the middle of an 80-cell row


def test_the_u_trap_opens_towards_the_start(built):
    u = built["u_trap"].obstacles["U"]
    rows, cols = np.nonzero(u)
    top, bottom, left, right = rows.min(), rows.max(), cols.min(), cols.max()
    start = built["u_trap"].start
    assert left < start[1] < right and bottom < start[0]  # the start faces the opening
    assert u[top, left:right + 1].all() and u[top:bottom + 1, left].all() and u[top:bottom + 1, right].all()
    assert not u[bottom, left + 1:right].any()  # open at the south
    assert (right - left - 1) > 2 * 3.0 * 2  # wide enough to turn in


def test_the_blind_corridor_is_too_narrow_to_turn_and_the_prior_route_enters_it(built):
    sc = built["blind_corridor"]
    inside = sc.corridor
    rows, cols = np.nonzero(inside)
    width = (cols.max() - cols.min() + 1) * sc.terrain.cell_size[0]
    length = (rows.max() - rows.min() + 1) * sc.terrain.cell_size[1]
    assert width == 3.0 and width < 2 * sc.config.rho  # a turn of radius rho needs 2 rho
    assert length > sc.sensor_range  # the dead end comes in sight only once the car is well inside
    walls, end = sc.obstacles["corridor walls"], sc.obstacles["dead end"]
    along = slice(rows.min(), rows.max() + 1)
    assert walls[along, cols.min() - 1].all() and walls[along, cols.max() + 1].all()
    assert end[rows.min() - 1, cols.min() - 1:cols.max() + 2].all()  # closed at the north
    assert not sc.true_obstacles[rows.max() + 1, cols.min():cols.max() + 1].any()  # open to the south
    prior = np.asarray(S.prior_route(sc).cells)
    entered = inside[prior[:, 0], prior[:, 1]]
    assert entered.sum() == rows.max() - rows.min() + 1  # the prior route runs the corridor's whole length
    assert end[prior[:, 0], prior[:, 1]].any()  # into the dead end


def test_the_sealed_goal_is_fenced_all_round(built):
    sc = built["sealed_goal"]
    true_map = (sc.terrain.obstacles != 0) | sc.true_obstacles
    sol = solve_grid(sc.terrain.elevation, sc.terrain.cell_size, sc.goal, slope_limit=sc.slope_limit,
                     obstacles=true_map)
    reach = np.isfinite(sol.values)
    assert reach.sum() < 13 * 13 and not reach[sc.start]  # only the inside of the fence reaches the goal


def test_the_real_dem_scenario(built):
    sc = built["real_dem"]
    assert sc.terrain.shape == (400, 400) and tuple(sc.terrain.cell_size) == (1.0, 1.0)
    d = math.hypot(sc.start[0] - sc.goal[0], sc.start[1] - sc.goal[1]) * 1.0
    assert 50 <= d <= 70
    prior = S.prior_route(sc)
    assert prior.reachable and prior.max_slope_deg <= math.degrees(math.atan(DRY_SLOPE_LIMIT)) + 1e-9
    assert prior.length_m < 1.1 * d  # drivable ground, nearly straight
    for name, tree in sc.obstacles.items():
        assert name.startswith("fallen tree")
        cells = np.asarray(prior.cells)
        assert tree[cells[:, 0], cells[:, 1]].any(), f"{name} is not across the route"
        # 2 cells wide: across the tree's line, 2 or 3 cells (a thin cut at its ends)
        rows = np.flatnonzero(tree.any(axis=1))
        widths = [np.count_nonzero(tree[r]) for r in rows[2:-2]]
        assert min(widths) >= 2
    with pytest.raises(offroad.OffroadError, match="400 x 400"):
        S.real_dem(S.synthetic_terrain())
    # not a Terrain, or the DEM's shape with other cells: refused too (the scenario's metres would be wrong)
    for bad in ("dem.tif", np.zeros((400, 400)), offroad.Terrain(np.zeros((400, 400)), (2.0, 2.0))):
        with pytest.raises(offroad.OffroadError, match="400 x 400 DEM of 1 m cells"):
            S.real_dem(bad)


def test_line_and_disc_masks():
    from offroad.replanning import disc_mask, line_mask

    m = line_mask((9, 9), (4, 1), (4, 7), width=1)
    assert m[4, 1:8].all() and m.sum() == 7
    assert line_mask((9, 9), (4, 4), (4, 4), width=1).sum() == 1  # a zero-length line is its cell
    d = disc_mask((9, 9), (4, 4), 1.0)
    assert d.sum() == 5 and d[4, 4] and d[3, 4] and not d[3, 3]
