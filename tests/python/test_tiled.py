"""The tiled solve (offroad.solve_tiled) against the whole-grid solve, its oracle: the same values and policy
bit for bit (the same inf pattern), with obstacles and nodata, both limits, tile sizes that do and do not divide
the grid, goals on tile borders and corners, several goals, and maze-like wet terrain whose values cross tile
borders many times; from arrays, Terrains and GeoTIFFs read window by window; in this process and on Dask (a
LocalCluster, and a scheduler and workers as separate processes, in test_tiled_cluster.py)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import offroad
from offroad.tiled import ArraySource, RasterSource, TileLayout, TileStore, solve_tiled
from offroad.tiled.solve import TileJob

pytest.importorskip("zarr")

DRY, WET = offroad.DRY_SLOPE_LIMIT, offroad.WET_SLOPE_LIMIT


def rolling(rows, cols, seed=0, h=10.0, scale=0.06):
    """A random rolling terrain whose moves straddle both limits (a correlated random walk)."""
    rng = np.random.default_rng(seed)
    z = scale * (np.cumsum(rng.normal(0, 1, (rows, cols)), axis=0) + np.cumsum(rng.normal(0, 1, (rows, cols)), axis=1))
    return z * h / 10.0


def maze(rows, cols, period=6):
    """Flat ground with obstacle walls every ``period`` rows, each open at alternate ends: the one corridor
    snakes across the grid, so values cross every tile border of a small tile many times."""
    obst = np.zeros((rows, cols), dtype=bool)
    for k, r in enumerate(range(period - 1, rows - 1, period)):
        obst[r, :] = True
        if k % 2 == 0:
            obst[r, cols - 2:] = False
        else:
            obst[r, :2] = False
    z = 0.02 * np.sin(np.arange(cols) / 5.0)[None, :] * np.ones((rows, 1))  # gentle: wet allows every move
    return z, obst


def assert_same(tiled, ref):
    v, p = tiled.values(), tiled.policy()
    assert np.array_equal(np.isinf(v), np.isinf(ref.values)), "the inf patterns differ"
    assert np.array_equal(v, ref.values), f"values differ at {np.argwhere(v != ref.values)[:5].tolist()}"
    assert np.array_equal(p, ref.policy), f"policies differ at {np.argwhere(p != ref.policy)[:5].tolist()}"


# --- exactness --------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("limit", [DRY, WET], ids=["dry", "wet"])
@pytest.mark.parametrize("tile", [30, 17, 64, 200], ids=["divides", "does-not-divide", "one-row-of-tiles", "one-tile"])
def test_equals_solve_grid_with_obstacles(limit, tile):
    z = rolling(90, 120, seed=1)
    obst = np.random.default_rng(2).random(z.shape) < 0.06
    z[40:44, 10:70] = np.nan  # a nodata band
    obst[np.isnan(z)] = True
    goal = (45, 75)
    w = offroad.cost_weights(z, 10.0, slope_limit=limit, obstacles=obst)
    ref = offroad.solve_grid(z, 10.0, goal, slope_limit=limit, obstacles=obst, weights=w)
    assert 0.2 < np.isfinite(ref.values).mean() < 1.0  # a problem with reachable and unreachable parts
    with solve_tiled(z, goal, limit, cell_size=10.0, obstacles=obst, weights=w, tile=tile, workers=0) as s:
        assert_same(s, ref)
        assert s.stats["tiles"] == -(-90 // tile) * -(-120 // tile)


@pytest.mark.parametrize("goal", [(30, 30), (29, 29), (30, 29), (0, 0), (89, 119), (0, 119), (59, 60)],
                         ids=["tile-corner", "corner-before", "edge", "grid-nw", "grid-se", "grid-ne", "edges"])
def test_goals_on_tile_borders_and_corners(goal):
    z = rolling(90, 120, seed=3)
    ref = offroad.solve_grid(z, 10.0, goal, slope_limit=DRY, weights=(0.4, 0.6))
    with solve_tiled(z, goal, DRY, cell_size=10.0, weights=(0.4, 0.6), tile=30, workers=0) as s:
        assert_same(s, ref)
        assert s.value_at(goal) == 0.0 and s.policy((goal[0], goal[0] + 1), (goal[1], goal[1] + 1))[0, 0] == 9


def test_several_goals_in_different_tiles():
    z = rolling(80, 80, seed=4)
    goals = [(5, 5), (40, 41), (79, 0), (31, 32)]
    ref = offroad.solve_grid(z, 10.0, goals, slope_limit=DRY, weights="balanced")
    with solve_tiled(z, goals, DRY, cell_size=10.0, weights=(ref.alpha_m, ref.alpha_d), tile=16, workers=0) as s:
        assert_same(s, ref)
        assert sorted(s.goals) == sorted(goals)


@pytest.mark.parametrize("tile", [8, 13])
def test_maze_wet_terrain_crosses_tile_borders_many_times(tile):
    z, obst = maze(72, 60)
    ref = offroad.solve_grid(z, 5.0, (0, 0), slope_limit=WET, obstacles=obst, weights=(0.5, 0.5))
    far = np.nanmax(np.where(np.isfinite(ref.values), ref.values, np.nan))
    assert far > 0.5 * 5.0 * 60 * 8  # the corridor snakes: the far end costs 8 grid widths and more
    with solve_tiled(z, (0, 0), WET, cell_size=5.0, obstacles=obst, weights=(0.5, 0.5), tile=tile, workers=0) as s:
        assert_same(s, ref)
        st = s.stats
        assert st["rounds"] >= 72 // tile  # the values went down every row of tiles, in order
        assert st["tile_solves"] >= st["tiles_solved"]
        assert st["max_solves_per_tile"] >= 2  # some tile is reached through more than one border, at different times
        # the route from the far end follows the corridor through every tile row, as the whole grid's
        end = tuple(np.argwhere(ref.values == far)[0])
        a, b = ref.route(end), s.route(end)
        assert a.to_dict() == b.to_dict() and b.cell_count > 60 * 10


def test_rule_weights_are_a_reduction_over_tiles():
    """'paper' and 'balanced' average over every allowed move: summed per tile, with compensation. They agree with
    the whole grid's to 1e-14 and the values to 1e-12 (relative); with the tiled weights given explicitly, the
    whole-grid values are the same bit for bit."""
    z = rolling(100, 90, seed=5, h=30.0)
    obst = np.zeros(z.shape, dtype=bool)
    obst[::7, ::5] = True
    for rule in ("paper", "balanced"):
        ref = offroad.solve_grid(z, 30.0, (50, 45), slope_limit=DRY, obstacles=obst, weights=rule)
        with solve_tiled(z, (50, 45), DRY, cell_size=30.0, obstacles=obst, weights=rule, tile=23, workers=0) as s:
            assert s.alpha_m == pytest.approx(ref.alpha_m, rel=1e-14)
            assert s.alpha_d == pytest.approx(ref.alpha_d, rel=1e-14)
            assert s.edge_stats["count"] == ref.edge_stats["count"]
            v = s.values()
            fin = np.isfinite(ref.values)
            assert np.array_equal(fin, np.isfinite(v))
            assert np.allclose(v[fin], ref.values[fin], rtol=1e-12, atol=0)
            again = offroad.solve_grid(z, 30.0, (50, 45), slope_limit=DRY, obstacles=obst,
                                       weights=(s.alpha_m, s.alpha_d))
            assert_same(s, again)


def test_no_move_anywhere_refuses_the_rule_weights():
    z = np.arange(100.0).reshape(10, 10) * 50.0  # every move far steeper than any limit
    with pytest.raises(offroad.OffroadError, match="no move is allowed anywhere"):
        solve_tiled(z, (5, 5), WET, cell_size=1.0, tile=4, workers=0)


def test_terrain_is_solved_with_its_obstacles():
    t = offroad.Terrain(rolling(50, 60, seed=6), 10.0, crs="EPSG:32615")
    t = t.with_steep(0.06)
    assert np.count_nonzero(t.obstacles == offroad.OBSTACLE_CODES["steep"]) > 0
    ref = offroad.solve_grid(t, (25, 30), slope_limit=DRY, weights=(0.3, 0.7))
    with solve_tiled(t, (25, 30), DRY, weights=(0.3, 0.7), tile=16, workers=0) as s:
        assert_same(s, ref)


# --- routes ------------------------------------------------------------------------------------------------------

def test_routes_equal_the_whole_grid_routes_and_say_why_not():
    z = rolling(90, 120, seed=7)
    obst = np.zeros(z.shape, dtype=bool)
    obst[:, 60] = True
    obst[70:, 60] = False  # one gap in a wall through the grid
    obst[10, 10] = True
    t = offroad.Terrain(z, 10.0, obstacles=obst)
    ref = offroad.solve_grid(t, (20, 100), slope_limit=DRY, weights=(0.5, 0.5))
    with solve_tiled(t, (20, 100), DRY, weights=(0.5, 0.5), tile=25, workers=0) as s:
        starts = [(r, c) for r in range(0, 90, 11) for c in range(0, 120, 13)] + [(10, 10), (89, 0)]
        reach = 0
        for st in starts:
            a, b = ref.route(st), s.route(st)
            assert a.status == b.status, st
            if a.reachable:
                reach += 1
                assert a.to_dict() == b.to_dict(), st  # cells, actions and the Table I metrics, to the bit
                assert b.cost == pytest.approx(s.value_at(st), rel=1e-12)  # summed from the start, V from the goal
            else:
                assert b.reason == a.reason, st  # worded as the core words it
        assert reach > 20
        assert "obstacle" in s.route((10, 10)).reason


# --- files -------------------------------------------------------------------------------------------------------

def _write_dem(path: Path, z: np.ndarray, nodata=-9999.0, crs="EPSG:32615", block=16):
    import rasterio
    from affine import Affine

    prof = {"driver": "GTiff", "height": z.shape[0], "width": z.shape[1], "count": 1, "dtype": "float32",
            "nodata": nodata, "crs": crs, "transform": Affine(10.0, 0, 500000.0, 0, -10.0, 4400000.0),
            "tiled": True, "blockxsize": block, "blockysize": block}
    with rasterio.open(path, "w", **prof) as ds:
        ds.write(np.where(np.isfinite(z), z, nodata).astype(np.float32), 1)
    return path


def test_geotiff_read_window_by_window_equals_load_terrain(tmp_path):
    z = rolling(70, 95, seed=8) + 300.0
    z[5:9, 30:60] = np.nan
    dem = _write_dem(tmp_path / "dem.tif", z)
    t = offroad.load_terrain(dem)
    src = RasterSource(dem)
    assert src.shape == t.shape and src.cell_size == t.cell_size and src.crs == t.crs
    whole = src.block(0, 70, 0, 95)[1:-1, 1:-1]
    assert np.array_equal(np.isnan(whole), t.obstacles != 0)
    assert np.array_equal(whole[np.isfinite(whole)], t.elevation[t.obstacles == 0])
    for limit in (DRY, WET):
        ref = offroad.solve_grid(t, (35, 47), slope_limit=limit, weights="paper")
        with solve_tiled(str(dem), (35, 47), limit, weights=(ref.alpha_m, ref.alpha_d), tile=20, workers=0,
                         store=tmp_path / f"store_{limit:.3f}") as s:
            assert_same(s, ref)
            assert Path(s.path).is_dir()  # a store given by path is kept
        assert (tmp_path / f"store_{limit:.3f}" / "values").is_dir()


def test_write_geotiff_round_trips(tmp_path):
    import rasterio

    z = rolling(40, 50, seed=9) + 100.0
    dem = _write_dem(tmp_path / "dem.tif", z)
    with solve_tiled(dem, (20, 25), WET, weights=(0.5, 0.5), tile=16, workers=0) as s:
        s.write_geotiff(tmp_path / "v.tif", "values", dtype="float64")
        s.write_geotiff(tmp_path / "p.tif", "policy")
        v, p = s.values(), s.policy()
    with rasterio.open(tmp_path / "v.tif") as ds:
        got = ds.read(1)
        assert ds.crs.to_epsg() == 32615 and ds.transform == rasterio.open(dem).transform
        assert ds.profile["tiled"] and ds.block_shapes[0] == (16, 16)
    assert np.array_equal(np.isnan(got), ~np.isfinite(v)) and np.array_equal(got[np.isfinite(v)], v[np.isfinite(v)])
    with rasterio.open(tmp_path / "p.tif") as ds:
        assert np.array_equal(ds.read(1), p)


def test_temporary_store_is_removed_and_a_used_store_refused(tmp_path):
    z = rolling(30, 30, seed=10)
    s = solve_tiled(z, (15, 15), DRY, cell_size=10.0, weights=(0.5, 0.5), tile=8, workers=0)
    path = Path(s.path)
    assert path.is_dir()
    s.close()
    assert not path.exists()
    (tmp_path / "used").mkdir()
    (tmp_path / "used" / "x").write_text("mine")
    with pytest.raises(offroad.OffroadError, match="not empty"):
        solve_tiled(z, (15, 15), DRY, cell_size=10.0, weights=(0.5, 0.5), tile=8, workers=0, store=tmp_path / "used")
    assert (tmp_path / "used" / "x").read_text() == "mine"


def test_truncated_geotiff_names_the_file_and_window(tmp_path):
    z = rolling(64, 64, seed=11) + 50.0
    dem = _write_dem(tmp_path / "dem.tif", z)
    data = dem.read_bytes()
    bad = tmp_path / "cut.tif"
    bad.write_bytes(data[: len(data) // 2])
    with pytest.raises(offroad.OffroadError, match=r"cut\.tif.*(truncated|could not be read|not a raster)"):
        solve_tiled(bad, (10, 10), DRY, weights=(0.5, 0.5), tile=16, workers=0)


# --- hostile input --------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("kw, match", [
    ({"goal": (30, 5)}, "off the grid"),
    ({"goal": (-1, 5)}, "off the grid"),
    ({"goal": (3, 3)}, r"obstacle \(code 8\)"),
    ({"goal": (4, 4)}, "nodata"),
    ({"tile": 0}, "tile must be an integer >= 1"),
    ({"tile": True}, "tile must be an integer"),
    ({"tile": 2.5}, "tile must be an integer"),
    ({"workers": -1}, "workers must be an integer >= 0"),
    ({"weights": (-1.0, 1.0)}, "alpha_m"),
    ({"weights": "fast"}, "weights must be"),
    ({"slope_limit": float("nan")}, "slope"),
])
def test_bad_arguments_are_refused(kw, match):
    z = rolling(20, 20, seed=12)
    z[4, 4] = np.nan
    obst = np.zeros(z.shape, dtype=np.uint8)
    obst[3, 3] = 8
    args = {"goal": (10, 10), "slope_limit": DRY, "tile": 8, "workers": 0, "weights": (0.5, 0.5)}
    args.update(kw)
    goal = args.pop("goal")
    with pytest.raises((offroad.OffroadError, ValueError), match=match):
        solve_tiled(z, goal, cell_size=10.0, obstacles=obst, **args)


def test_array_without_cell_size_is_refused():
    with pytest.raises(offroad.OffroadError, match="cell_size"):
        solve_tiled(np.zeros((5, 5)), (2, 2), DRY, workers=0)


def test_window_reads_are_checked():
    with solve_tiled(np.zeros((10, 10)), (2, 2), DRY, cell_size=1.0, weights=(0.5, 0.5), tile=4, workers=0) as s:
        with pytest.raises(offroad.OffroadError, match="not inside"):
            s.values((0, 11), (0, 5))
        with pytest.raises((offroad.OffroadError, ValueError), match="off the grid"):
            s.route((10, 0))
            assert s.values((2, 3), (2, 4)).tolist() == [[0.0, 0.5]]  # alpha_d x 1 m


# --- the pieces ---------------------------------------------------------------------------------------------------

def test_halo_is_the_ring_of_the_neighbours_values():
    """The halo assembled from the neighbours' borders equals the ring sliced from the whole grid's values."""
    rng = np.random.default_rng(13)
    V = rng.random((23, 31))
    lay = TileLayout(23, 31, 7)
    from offroad.tiled.layout import borders_of

    borders = {}
    for t in lay.tiles():
        r0, r1, c0, c1 = lay.bounds(t)
        borders[t] = borders_of(V[r0:r1, c0:c1])
    P = np.pad(V, 1, constant_values=np.inf)
    for t in lay.tiles():
        r0, r1, c0, c1 = lay.bounds(t)
        top, bottom, left, right = lay.halo(t, borders)
        ring = P[r0:r1 + 2, c0:c1 + 2]
        assert np.array_equal(top, ring[0]) and np.array_equal(bottom, ring[-1])
        assert np.array_equal(left, ring[1:-1, 0]) and np.array_equal(right, ring[1:-1, -1])


def test_woken_neighbours_are_those_a_change_can_improve():
    lay = TileLayout(20, 20, 10)
    from offroad.tiled.layout import borders_of

    mine = np.full((10, 10), 50.0)
    old = borders_of(np.full((10, 10), np.inf))
    new = borders_of(mine)
    # neighbours already lower than 50 + step everywhere cannot improve; unsolved ones (no borders) are woken
    low = {(0, 1): borders_of(np.full((10, 10), 50.5)), (1, 0): borders_of(np.full((10, 10), 52.0))}
    woken = lay.woken((0, 0), old, new, low, step=1.0)
    assert set(woken) == {(1, 0), (1, 1)}  # (0, 1) is within one step; (1, 1) has no borders yet
    assert woken[(1, 0)] == 50.0


def test_sources_pickle_without_their_open_file(tmp_path):
    import pickle

    dem = _write_dem(tmp_path / "dem.tif", rolling(20, 20, seed=14) + 10.0)
    src = RasterSource(dem)
    src.block(0, 5, 0, 5)  # opens the file
    again = pickle.loads(pickle.dumps(src))
    assert np.array_equal(again.block(3, 9, 2, 11), src.block(3, 9, 2, 11), equal_nan=True)
    a = ArraySource(np.ones((4, 4)), 2.0)
    assert a.block(0, 4, 0, 4).shape == (6, 6) and np.isnan(a.block(0, 4, 0, 4)[0]).all()


def test_store_chunks_are_the_tiles(tmp_path):
    import zarr

    lay = TileLayout(50, 70, 16)
    TileStore.create(tmp_path / "s", lay, {"x": 1})
    g = zarr.open_group(str(tmp_path / "s"), mode="r")
    assert g["values"].chunks == (16, 16) and g["policy"].dtype == np.uint8 and g.attrs["x"] == 1
    assert math.isinf(g["values"][0, 0])


def test_the_readme_example_runs(monkeypatch, tmp_path):
    """The README's solve_tiled example, as written (a LocalCluster), from the repository's root paths."""
    pytest.importorskip("distributed")
    repo = Path(__file__).resolve().parents[2]
    text = (repo / "README.md").read_text()
    start = text.index("## DEMs bigger than memory")
    block = text[text.index("```python", start) + 9: text.index("```", text.index("```python", start) + 9)]
    assert "offroad.solve_tiled(" in block
    block = block.replace('"tests/data/', '"' + str(repo / "tests" / "data") + '/')
    monkeypatch.chdir(tmp_path)
    ns = {"__name__": "__main__"}  # run as a script is
    exec(compile(block, "README", "exec"), ns)
    t = offroad.load_terrain(repo / "tests" / "data" / "terrain" / "fort_worth_tx_srtm3_crop.tif")
    ref = offroad.solve_grid(t, (110, 100), slope_limit=WET)
    assert ns["route"].reachable and ns["route"].length_m == ref.route((5, 5)).length_m
    assert np.allclose(ns["window"], ref.values[:50, :50], rtol=1e-12)
    import rasterio

    with rasterio.open(tmp_path / "values_wet.tif") as ds:
        assert ds.shape == t.shape and ds.dtypes[0] == "float32"


def test_a_grid_above_the_tiled_limit_is_refused_up_front(monkeypatch, tmp_path):
    monkeypatch.setattr(offroad.limits, "max_tiled_cells", 399)
    with pytest.raises(offroad.OffroadError, match=r"20 x 20 = 400 cells.*max_tiled_cells \(399, environment "
                                                   r"OFFROAD_MAX_TILED_CELLS\)"):
        solve_tiled(np.zeros((20, 20)), (2, 2), DRY, cell_size=1.0, workers=0)
    monkeypatch.setattr(offroad.limits, "memory", 10)  # tiled by itself, and above the tiled limit: refused
    dem = _write_dem(tmp_path / "d.tif", rolling(20, 20, seed=1))
    from offroad.tiled.source import whole_grid_reason

    with pytest.raises(offroad.OffroadError, match="d.tif: the raster is 20 x 20"):
        whole_grid_reason(dem)


def test_a_dem_served_over_http_is_read_window_by_window(tmp_path):
    """The DEM from a URL (a server on 127.0.0.1 started and stopped here): the same solve; a missing file named."""
    from local_http import serve

    z = rolling(60, 70, seed=15) + 200.0
    dem = _write_dem(tmp_path / "dem.tif", z)
    ref = offroad.solve_grid(offroad.load_terrain(dem), (30, 35), slope_limit=WET, weights=(0.5, 0.5))
    with serve(tmp_path) as base:
        url = f"{base}/dem.tif"
        with solve_tiled(url, (30, 35), WET, weights=(0.5, 0.5), tile=16, workers=0) as s:
            assert_same(s, ref)
            assert s.source.source == url
        with pytest.raises(offroad.OffroadError, match="nothing.tif"):
            solve_tiled(url.replace("dem.tif", "nothing.tif"), (30, 35), WET, tile=16, workers=0)


def test_a_lidar_tile_is_refused_with_what_to_do():
    laz = Path(offroad.data.embedded("nebraska_classes_2-7.laz"))
    with pytest.raises(offroad.OffroadError, match=r"nebraska_classes_2-7\.laz: a tiled solve reads a DEM raster.*grid it first"):
        solve_tiled(laz, (0, 0), DRY, workers=0)


def test_an_obstacle_raster_on_the_dem_grid_blocks_its_cells(tmp_path):
    import rasterio

    z = rolling(40, 50, seed=16) + 80.0
    dem = _write_dem(tmp_path / "dem.tif", z)
    codes = np.zeros(z.shape, dtype=np.uint8)
    codes[10:30, 20] = 2  # water
    codes[5, 5] = 3
    with rasterio.open(dem) as ds:
        prof = dict(ds.profile, dtype="uint8", nodata=None)
    with rasterio.open(tmp_path / "obst.tif", "w", **prof) as ds:
        ds.write(codes, 1)
    src = RasterSource(dem, obstacles=tmp_path / "obst.tif")
    assert src.obstacle_code(15, 20) == 2 and src.obstacle_code(0, 0) == 0
    ref = offroad.solve_grid(offroad.load_terrain(dem), (20, 40), slope_limit=DRY, obstacles=codes, weights=(0.5, 0.5))
    with solve_tiled(src, (20, 40), DRY, weights=(0.5, 0.5), tile=16, workers=0) as s:
        assert_same(s, ref)
        assert "code 3" in s.route((5, 5)).reason
    with pytest.raises(offroad.OffroadError, match="must be on the DEM's grid"):
        RasterSource(dem, obstacles=_write_dem(tmp_path / "other.tif", z[:30]))


def test_a_terrain_with_a_user_mask_on_top(tmp_path):
    t = offroad.Terrain(rolling(30, 30, seed=17), 10.0)
    mask = np.zeros(t.shape, bool)
    mask[:, 12] = True
    mask[25:, 12] = False
    ref = offroad.solve_grid(t, (5, 25), slope_limit=DRY, obstacles=mask, weights=(0.5, 0.5))
    with solve_tiled(t, (5, 25), DRY, obstacles=mask, weights=(0.5, 0.5), tile=8, workers=0) as s:
        assert_same(s, ref)


def test_a_failed_solve_leaves_no_store_and_no_partial_geotiff(tmp_path, monkeypatch):
    z = rolling(30, 30, seed=18)
    with pytest.raises(offroad.OffroadError, match="directory, and this is a file"):
        (tmp_path / "file").write_text("mine")
        solve_tiled(z, (5, 5), DRY, cell_size=10.0, weights=(0.5, 0.5), tile=8, workers=0, store=tmp_path / "file")
    assert (tmp_path / "file").read_text() == "mine"
    from offroad.tiled import solve as solve_module

    def boom(*a, **k):
        raise RuntimeError("a tile failed")

    monkeypatch.setattr(solve_module, "run_tile_job", boom)
    (tmp_path / "empty").mkdir()
    for store in (tmp_path / "new", tmp_path / "empty"):
        with pytest.raises(RuntimeError, match="a tile failed"):
            solve_tiled(z, (5, 5), DRY, cell_size=10.0, weights=(0.5, 0.5), tile=8, workers=0, store=store)
    assert not (tmp_path / "new").exists() and list((tmp_path / "empty").iterdir()) == []
    monkeypatch.undo()
    with solve_tiled(z, (5, 5), DRY, cell_size=10.0, weights=(0.5, 0.5), tile=8, workers=0) as s:
        (tmp_path / "v.tif").write_text("an old file")
        monkeypatch.setattr(s.store, "tile_values", boom)
        with pytest.raises(RuntimeError):
            s.write_geotiff(tmp_path / "v.tif")
    assert (tmp_path / "v.tif").read_text() == "an old file"
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


def test_halo_elevations_from_the_client_give_the_same_solve(tmp_path, monkeypatch):
    """Each tile reads only its own window and gets its halo's elevations from the client (NaN for a neighbour
    not read yet, whose values are all +inf): the same values and policy as tiles that read their halo."""
    from offroad.tiled import solve as solve_module

    z = rolling(64, 80, seed=19) + 300.0
    z[30:33, 10:50] = np.nan
    dem = _write_dem(tmp_path / "dem.tif", z)
    ref = offroad.solve_grid(offroad.load_terrain(dem), (32, 60), slope_limit=WET, weights=(0.5, 0.5))
    got = []
    real = solve_module.run_tile_job

    def spy(job, source):
        got.append(job.zring is not None)
        return real(job, source)

    monkeypatch.setattr(solve_module, "run_tile_job", spy)
    with solve_tiled(dem, (32, 60), WET, weights=(0.5, 0.5), tile=16, workers=0) as s:
        assert_same(s, ref)
    assert got and all(got)
    original = TileJob.__init__

    def without_ring(self, *a, **k):  # every tile reads its halo from the file instead
        original(self, *a, **k)
        object.__setattr__(self, "zring", None)

    monkeypatch.setattr(TileJob, "__init__", without_ring)
    got.clear()
    with solve_tiled(dem, (32, 60), WET, weights=(0.5, 0.5), tile=16, workers=0) as s:
        assert_same(s, ref)
    assert got and not any(got)


def test_a_goal_on_a_masked_cell_is_named_an_obstacle_not_nodata():
    z = rolling(20, 20, seed=20)
    mask = np.zeros(z.shape, bool)
    mask[5, 5] = True
    with pytest.raises(offroad.OffroadError, match=r"the goal \(5, 5\) is an obstacle \(code 8\)"):
        solve_tiled(z, (5, 5), DRY, cell_size=10.0, obstacles=mask, workers=0)
