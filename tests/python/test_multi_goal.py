"""Several goals in one solve: V is the cost to the nearest goal and the policy leads there. Oracle: scipy's
multi-source Dijkstra on the reversed graph (route_oracle), and the minimum of single-goal solves."""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

import offroad
from route_oracle import assert_same_values, build_edges, edge_costs


def multi_source(z, dx, dy, limit, goals, alpha_m, alpha_d, blocked=None):
    """(cost to the nearest goal, index of the source each cell's distance comes from) by scipy."""
    e = build_edges(z, dx, dy, limit, blocked)
    n = z.size
    g = csr_matrix((edge_costs(e, alpha_m, alpha_d), (e.dst, e.src)), shape=(n, n))
    idx = [r * z.shape[1] + c for r, c in goals]
    dist, _, sources = dijkstra(g, directed=True, indices=idx, min_only=True, return_predecessors=True)
    return np.asarray(dist).reshape(z.shape), np.asarray(sources).reshape(z.shape)


def terrain(seed, shape=(60, 80), relief=0.02):
    rng = np.random.default_rng(seed)
    return np.cumsum(np.cumsum(rng.normal(size=shape), 0), 1) * relief


@pytest.mark.parametrize("method", ["value_iteration", "dijkstra"])
@pytest.mark.parametrize("limit", [offroad.DRY_SLOPE_LIMIT, offroad.WET_SLOPE_LIMIT])
def test_values_equal_scipy_multi_source_dijkstra(method, limit):
    z = terrain(1)
    blocked = np.zeros(z.shape, bool)
    blocked[20:40, 30] = True
    goals = [(5, 5), (55, 75), (30, 10), (10, 70)]
    sol = offroad.solve_grid(z, (2.0, 3.0), goals, slope_limit=limit, obstacles=blocked, weights=(0.4, 0.6),
                             method=method)
    ref, src = multi_source(z, 2.0, 3.0, limit, goals, 0.4, 0.6, blocked)
    assert_same_values(sol.values, ref)
    near = sol.nearest_goal
    fin = np.isfinite(ref)
    assert ((near >= 0) == fin).all() and (near[~fin] == -1).all()
    # the goal each cell's route ends at is one whose own cost equals the cell's: the nearest (ties allowed)
    single = np.stack([offroad.solve_grid(z, (2.0, 3.0), g, slope_limit=limit, obstacles=blocked, weights=(0.4, 0.6),
                                          method=method).values for g in goals])
    rows, cols = np.nonzero(fin)
    np.testing.assert_array_equal(single[near[rows, cols], rows, cols], sol.values[rows, cols])
    np.testing.assert_array_equal(np.min(single, axis=0), sol.values)
    # where scipy's nearest source is unique, it is ours
    goal_index = {r * z.shape[1] + c: k for k, (r, c) in enumerate(goals)}
    theirs = np.vectorize(lambda s: goal_index.get(int(s), -1))(src)
    unique = fin & (np.sum(single == sol.values[None], axis=0) == 1)
    assert unique.sum() > 0.9 * fin.sum()
    np.testing.assert_array_equal(near[unique], theirs[unique])


def test_routes_end_at_their_nearest_goal_and_cost_its_value():
    z = terrain(2)
    goals = [(3, 3), (50, 70), (25, 40)]
    sol = offroad.solve_grid(z, 2.0, goals, slope_limit=offroad.DRY_SLOPE_LIMIT)
    near = sol.nearest_goal
    for start in [(0, 0), (59, 79), (30, 60), (10, 45), (25, 40)]:
        r = sol.route(start)
        assert r.reachable
        assert tuple(r.cells[-1]) == goals[near[start]]
        assert r.cost == pytest.approx(sol.values[start], rel=1e-12, abs=0)
    assert sol.route((25, 40)).cell_count == 1  # a start on a goal


def test_a_mask_of_goals_and_duplicates():
    z = terrain(3)
    mask = np.zeros(z.shape, bool)
    mask[0, :] = True  # the whole north edge: the cost to leave by the north
    sol = offroad.solve_grid(z, 2.0, mask, slope_limit=offroad.DRY_SLOPE_LIMIT, weights=(0.0, 1.0))
    assert sol.goals.shape == (z.shape[1], 2) and (sol.values[0] == 0).all()
    ref, _ = multi_source(z, 2.0, 2.0, offroad.DRY_SLOPE_LIMIT, [tuple(g) for g in sol.goals], 0.0, 1.0)
    assert_same_values(sol.values, ref)
    twice = offroad.solve_grid(z, 2.0, [(5, 5), (40, 40), (5, 5)], slope_limit=offroad.DRY_SLOPE_LIMIT)
    once = offroad.solve_grid(z, 2.0, [(5, 5), (40, 40)], slope_limit=offroad.DRY_SLOPE_LIMIT)
    np.testing.assert_array_equal(twice.values, once.values)
    np.testing.assert_array_equal(twice.nearest_goal, once.nearest_goal)  # a repeated goal keeps its first index
    assert set(np.unique(twice.nearest_goal)) <= {-1, 0, 1}


def test_one_goal_in_a_list_is_the_single_goal_solve():
    z = terrain(4)
    a = offroad.solve_grid(z, 2.0, (20, 20), slope_limit=offroad.WET_SLOPE_LIMIT)
    b = offroad.solve_grid(z, 2.0, [(20, 20)], slope_limit=offroad.WET_SLOPE_LIMIT)
    np.testing.assert_array_equal(a.values, b.values)
    np.testing.assert_array_equal(a.policy, b.policy)
    assert a.goal == b.goal == (20, 20) and a.goals.tolist() == [[20, 20]]
    assert set(np.unique(a.nearest_goal)) <= {-1, 0}


@pytest.mark.parametrize("goal, words", [
    ([], ["empty list"]),
    ([(1, 1), (99, 1)], ["goal[1]", "(99, 1)", "off the grid"]),
    ([(1, 1), (2, "x")], ["goal[1]", "pair of integers"]),
    (np.zeros((60, 80), bool), ["no True cell"]),
    (np.zeros((6, 8), bool), ["mask", "(60, 80)"]),
    ([(1, 1), (10, 10)], ["goal 1", "(10, 10)", "obstacle"]),
])
def test_bad_goal_lists_are_refused_naming_the_goal(goal, words):
    z = terrain(5)
    blocked = np.zeros(z.shape, np.uint8)
    blocked[10, 10] = 1
    with pytest.raises(ValueError) as e:
        offroad.solve_grid(z, 2.0, goal, slope_limit=offroad.DRY_SLOPE_LIMIT, obstacles=blocked)
    for w in words:
        assert w in str(e.value), (w, str(e.value))


def test_no_connection_to_any_goal_is_said():
    z = np.zeros((20, 20))
    blocked = np.zeros(z.shape, bool)
    blocked[:, 10] = True  # a wall: the east half reaches no goal
    sol = offroad.solve_grid(z, 1.0, [(0, 0), (19, 5)], slope_limit=offroad.DRY_SLOPE_LIMIT, obstacles=blocked,
                             weights=(0.0, 1.0))
    r = sol.route((5, 15))
    assert not r.reachable and r.status == "no_connection" and "any of the 2 goals" in r.reason
    twice = offroad.solve_grid(z, 1.0, [(0, 0), (19, 5), (0, 0)], slope_limit=offroad.DRY_SLOPE_LIMIT,
                               obstacles=blocked, weights=(0.0, 1.0))
    assert "any of the 2 goals" in twice.route((5, 15)).reason  # a goal given twice counts once
    assert (sol.nearest_goal[:, 11:] == -1).all()


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), k=st.integers(1, 6), wet=st.booleans())
def test_random_goal_sets_match_scipy(seed, k, wet):
    z = terrain(seed, shape=(24, 31), relief=0.05)
    rng = np.random.default_rng(seed + 1)
    goals = [(int(rng.integers(0, 24)), int(rng.integers(0, 31))) for _ in range(k)]
    limit = offroad.WET_SLOPE_LIMIT if wet else offroad.DRY_SLOPE_LIMIT
    sol = offroad.solve_grid(z, 1.5, goals, slope_limit=limit, weights=(0.3, 0.7))
    ref, _ = multi_source(z, 1.5, 1.5, limit, goals, 0.3, 0.7)
    assert_same_values(sol.values, ref)
    near = sol.nearest_goal
    for r, c in np.argwhere(np.isfinite(ref))[::17]:
        route = sol.route((int(r), int(c)))
        assert tuple(route.cells[-1]) == goals[near[r, c]]


def _cli(*args):
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-m", "offroad", *map(str, args)], capture_output=True, text=True,
                          timeout=300)


def test_cli_plan_nearest_routes_to_the_cheapest_goal_and_writes_which_goal_each_cell_reaches(tmp_path):
    import json

    import rasterio

    dem = offroad.data.embedded("boulder_co_srtm3.asc")
    common = [dem, "--crs", "EPSG:4326", "--coords", "cell", "--start", "106,50", "--goal", "100,130",
              "--goal", "104,75", "--goal", "18,213", "--condition", "both"]
    p = _cli("plan", *common, "--nearest", "--out", tmp_path / "near", "--quiet")
    assert p.returncode == 0, p.stderr
    each = _cli("plan", *common, "--out", tmp_path / "each", "--quiet")
    assert each.returncode == 3  # the far goal is cut off when wet
    near = json.loads((tmp_path / "near" / "routes.geojson").read_text())["features"]
    per_goal = json.loads((tmp_path / "each" / "routes.geojson").read_text())["features"]
    assert [f["properties"]["condition"] for f in near] == ["dry", "wet"]
    for f in near:
        props = f["properties"]
        costs = {tuple(g["properties"]["goal"]): g["properties"]["cost"] for g in per_goal
                 if g["properties"]["condition"] == props["condition"] and g["properties"]["reachable"]}
        best = min(costs, key=costs.get)
        assert tuple(props["goal"]) == best and props["name"] == "nearest"
        assert props["cost"] == pytest.approx(costs[best], rel=1e-12)
        assert [[100, 130], [104, 75], [18, 213]][props["nearest_goal"]] == list(best)
    terrain = offroad.load_terrain(dem, crs="EPSG:4326")
    sol = offroad.solve_grid(terrain, [(100, 130), (104, 75), (18, 213)], slope_limit=offroad.WET_SLOPE_LIMIT)
    with rasterio.open(tmp_path / "near" / "nearest_goal_wet.tif") as ds:
        np.testing.assert_array_equal(ds.read(1), sol.nearest_goal)
        assert ds.nodata == -1
    report = (tmp_path / "near" / "report.html").read_text()
    assert "the nearest goal is" in report


def test_cli_plan_nearest_needs_two_goals(tmp_path):
    dem = offroad.data.embedded("boulder_co_srtm3.asc")
    p = _cli("plan", dem, "--crs", "EPSG:4326", "--coords", "cell", "--start", "106,50", "--goal", "100,130",
             "--nearest", "--out", tmp_path / "o")
    assert p.returncode == 2 and "--nearest" in p.stderr and "at least twice" in p.stderr
    assert not (tmp_path / "o").exists()


def test_the_readme_python_example_runs_with_its_several_goals(monkeypatch, tmp_path):
    from pathlib import Path

    text = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    start = text.index("## Python\n")
    block = text[text.index("```python", start) + 9: text.index("```", text.index("```python", start) + 9)]
    assert "goal=[(500, 500), (100, 900), (900, 100)]" in block
    rng = np.random.default_rng(9)
    np.save(tmp_path / "my_dem.npy", np.cumsum(np.cumsum(rng.normal(size=(1000, 1000)), 0), 1) * 0.002)
    monkeypatch.chdir(tmp_path)
    ns = {}
    exec(compile(block, "README", "exec"), ns)
    near, z = ns["near"], ns["z"]
    singles = [offroad.solve_grid(z, (2.0, 2.0), g, slope_limit=offroad.WET_SLOPE_LIMIT, obstacles=ns["blocked"])
               for g in [(500, 500), (100, 900), (900, 100)]]
    np.testing.assert_array_equal(np.minimum.reduce([s.values for s in singles]), near.values)
    end = tuple(near.route((10, 20)).cells[-1])
    assert end == [(500, 500), (100, 900), (900, 100)][near.nearest_goal[10, 20]]


def test_a_mask_of_forty_thousand_goals_on_a_flat_grid():
    z = np.zeros((400, 400))
    mask = np.zeros(z.shape, bool)
    mask[::2, ::2] = True  # every cell is a goal or next to one
    sol = offroad.solve_grid(z, 1.0, mask, slope_limit=offroad.DRY_SLOPE_LIMIT, weights=(0.0, 1.0))
    assert sol.goals.shape == (40000, 2)
    v = sol.values
    assert (v[mask] == 0).all()
    assert set(np.unique(v[~mask])) == {1.0, float(np.hypot(1.0, 1.0))}
    assert (v[1::2, 1::2] == np.hypot(1.0, 1.0)).all()  # cells with diagonal goal neighbours only
    near = sol.nearest_goal
    rows, cols = np.nonzero(~mask)
    goal_cells = sol.goals[near[rows, cols]]
    assert (np.abs(goal_cells - np.column_stack([rows, cols])).max(axis=1) == 1).all()  # a neighbouring goal
