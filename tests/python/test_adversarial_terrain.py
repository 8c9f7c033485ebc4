"""Raster DEMs and land cover built to break the reader, and the planner's arguments at their edges.

Each case asserts the class of its outcome: ``offroad.OffroadError`` (a
ValueError) naming the file or argument and the value, or a correct result
checked against an independent computation.
"""
from __future__ import annotations

import math
import threading
from pathlib import Path

import numpy as np
import pytest
import rasterio
from affine import Affine

import offroad
import offroad.app.demo
from adversarial import hills, write_geotiff


def asc(path: Path, header: dict, rows) -> Path:
    lines = [f"{k} {v}" for k, v in header.items()] + [" ".join(str(v) for v in r) for r in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


GOOD = {"ncols": 3, "nrows": 2, "xllcorner": 0, "yllcorner": 0, "cellsize": 10}


# --- ASCII grids ------------------------------------------------------------------------------------

@pytest.mark.parametrize("key, value, needle", [
    ("cellsize", "nan", "not finite"), ("cellsize", "inf", "not finite"), ("cellsize", "-10", ""),
    ("cellsize", "0", ""), ("xllcorner", "nan", "not finite"), ("ncols", "0", ""), ("nrows", "-2", ""),
    ("ncols", "abc", ""),
])
def test_asc_headers(tmp_path, key, value, needle):
    p = asc(tmp_path / "g.asc", dict(GOOD, **{key: value}), [[1, 2, 3], [4, 5, 6]])
    with pytest.raises(offroad.OffroadError) as e:
        offroad.load_terrain(p, crs="local")
    assert str(p) in str(e.value) and needle in str(e.value)


def test_asc_truncated_and_garbage_values(tmp_path):
    p = asc(tmp_path / "short.asc", GOOD, [[1, 2, 3], [4]])
    with pytest.raises(offroad.OffroadError, match="short.asc"):
        offroad.load_terrain(p, crs="local")
    for word in ("x", "nan", "NA", "1,5", "*"):
        p = asc(tmp_path / "text.asc", GOOD, [[1, 2, 3], [4, word, 6]])
        with pytest.raises(offroad.OffroadError, match=r"text.asc, line 7: .* is not a number"):
            offroad.load_terrain(p, crs="local")
    p = asc(tmp_path / "ok.asc", dict(GOOD, NODATA_value=-9999), [[1, -2.5e1, 3], [4, -9999, 6.0e+0]])
    t = offroad.load_terrain(p, crs="local")
    assert t.elevation[0, 1] == -25.0 and np.isnan(t.elevation[1, 1])


@pytest.mark.parametrize("shape", [(1, 1), (1, 2), (2, 1), (2, 2), (3, 3)])
def test_tiny_grids_load_and_plan(tmp_path, shape):
    z = np.arange(shape[0] * shape[1], dtype=float).reshape(shape) * 0.01 + 100
    p = asc(tmp_path / "tiny.asc", dict(GOOD, ncols=shape[1], nrows=shape[0]), z.tolist())
    t = offroad.load_terrain(p, crs="local")
    assert t.shape == shape and t.cell_size == (10.0, 10.0)
    np.testing.assert_array_equal(t.elevation, z.astype(np.float32))  # GDAL reads decimals in a .asc as Float32
    r = offroad.solve_grid(t, (shape[0] - 1, shape[1] - 1), slope_limit=offroad.DRY_SLOPE_LIMIT,
                           weights=(0.5, 0.5) if z.size == 1 else "paper").route((0, 0))
    assert r.reachable and r.cells[-1].tolist() == [shape[0] - 1, shape[1] - 1]


def test_undeclared_nodata_values_are_taken_as_nodata_with_a_warning(tmp_path):
    z = hills(20, 20)
    z[3, 4] = -32768.0  # an SRTM void written without a nodata declaration
    z[5, 6] = -3.4028235e38
    z[7, 8] = 1e308
    p = write_geotiff(tmp_path / "voids.tif", z, dtype="float64")
    with pytest.warns(offroad.OffroadWarning, match="outside any elevation on Earth"):
        t = offroad.load_terrain(p)
    assert np.isnan(t.elevation[[3, 5, 7], [4, 6, 8]]).all()
    assert (t.obstacles[[3, 5, 7], [4, 6, 8]] == offroad.OBSTACLE_CODES["nodata"]).all()
    assert np.isfinite(t.elevation).sum() == z.size - 3


def test_nan_and_inf_cells_are_nodata(tmp_path):
    z = hills(10, 10)
    z[1, 1], z[2, 2], z[3, 3] = np.nan, np.inf, -np.inf
    with pytest.warns(offroad.OffroadWarning, match=r"2 cell\(s\) hold -inf, inf m"):
        t = offroad.load_terrain(write_geotiff(tmp_path / "nan.tif", z, dtype="float64"))
    assert (t.obstacles[[1, 2, 3], [1, 2, 3]] == offroad.OBSTACLE_CODES["nodata"]).all()


def test_all_nodata_raster_loads_and_every_goal_is_named(tmp_path):
    z = np.full((8, 8), -9999.0)
    t = offroad.load_terrain(write_geotiff(tmp_path / "none.tif", z, nodata=-9999.0))
    assert (t.obstacles == offroad.OBSTACLE_CODES["nodata"]).all()
    assert t.summary()["elevation_m"] is None
    with pytest.raises(offroad.OffroadError, match=r"goal \(4, 4\) is a nodata cell"):
        offroad.solve_grid(t, (4, 4), slope_limit=offroad.DRY_SLOPE_LIMIT)


@pytest.mark.parametrize("dtype", ["uint8", "int16", "uint16", "int32", "float32", "float64"])
def test_integer_and_float_rasters(tmp_path, dtype):
    z = (np.arange(12).reshape(3, 4) + 10).astype(dtype)
    t = offroad.load_terrain(write_geotiff(tmp_path / f"{dtype}.tif", z))
    np.testing.assert_array_equal(t.elevation, z.astype(float))
    assert t.elevation.dtype == np.float64 and not t.elevation.flags.writeable


def test_complex_raster_is_refused(tmp_path):
    z = np.ones((3, 3), dtype=np.complex64)
    p = write_geotiff(tmp_path / "c.tif", z)
    with pytest.raises(offroad.OffroadError, match="real numbers"):
        offroad.load_terrain(p)


@pytest.mark.parametrize("transform, needle", [
    (Affine(2, 0.5, 500000, 0, -2, 5000000), "rotated"),
    (Affine(2, 0, 500000, 0, 2, 5000000), "north-up"),
])
def test_rotated_and_south_up_rasters(tmp_path, transform, needle):
    p = write_geotiff(tmp_path / "r.tif", hills(5, 5), transform=transform)
    with pytest.raises(offroad.OffroadError, match=needle):
        offroad.load_terrain(p)


def test_geographic_tag_on_projected_numbers(tmp_path):
    p = write_geotiff(tmp_path / "g.tif", hills(5, 5), crs="EPSG:4326")  # x 500000: not a longitude
    with pytest.raises(offroad.OffroadError, match="not longitudes and latitudes"):
        offroad.load_terrain(p)


@pytest.mark.parametrize("crs, needle", [(None, "no CRS"), ("EPSG:999999", "not a coordinate reference system")])
def test_missing_and_bad_crs(tmp_path, crs, needle):
    p = write_geotiff(tmp_path / "n.tif", hills(5, 5), crs=None)
    with pytest.raises(offroad.OffroadError, match=needle):
        offroad.load_terrain(p, crs=crs)


@pytest.mark.parametrize("band", [0, 2, True, -1, 1.5])
def test_bad_band(tmp_path, band):
    p = write_geotiff(tmp_path / "b.tif", hills(5, 5))
    with pytest.raises(offroad.OffroadError, match="band"):
        offroad.load_terrain(p, band=band)


def test_size_limit_is_a_setting(tmp_path, monkeypatch):
    p = write_geotiff(tmp_path / "s.tif", hills(40, 50))
    monkeypatch.setattr(offroad.limits, "max_cells", 1999)
    with pytest.raises(offroad.OffroadError, match=r"40 x 50 = 2,000 cells is above the limit of 1,999"):
        offroad.load_terrain(p)
    monkeypatch.setattr(offroad.limits, "max_cells", 2000)
    assert offroad.load_terrain(p).shape == (40, 50)
    t = offroad.load_terrain(p)
    with pytest.raises(offroad.OffroadError, match="resample"):
        t.resample(resolution=0.5)


def test_limits_from_the_environment(monkeypatch):
    from offroad.base.limits import Limits

    monkeypatch.setenv("OFFROAD_MAX_CELLS", "1234")
    assert Limits.from_env().max_cells == 1234
    monkeypatch.setenv("OFFROAD_MAX_CELLS", "lots")
    with pytest.raises(offroad.OffroadError, match="OFFROAD_MAX_CELLS"):
        Limits.from_env()


def test_terrain_elevation_is_never_shared_with_the_caller():
    z = hills(5, 6)
    t = offroad.Terrain(z, 2.0)
    z[0, 0] = -1.0
    assert t.elevation[0, 0] != -1.0
    with pytest.raises(ValueError):
        t.elevation[0, 0] = 5.0
    d = t.with_obstacles(np.eye(5, 6, dtype=bool))
    assert d.elevation is t.elevation  # derived terrains share the read-only array, no copy


# --- land cover ----------------------------------------------------------------------------------------

def test_landcover_that_does_not_overlap_is_an_error(tmp_path):
    dem = write_geotiff(tmp_path / "dem.tif", hills(20, 20))
    lc = write_geotiff(tmp_path / "lc.tif", np.full((20, 20), 11, dtype=np.uint8), origin=(700000.0, 5000000.0))
    with pytest.raises(offroad.OffroadError, match="does not overlap the terrain"):
        offroad.load_terrain(dem, landcover=lc)


def test_landcover_covering_part_of_the_terrain_warns(tmp_path):
    dem = write_geotiff(tmp_path / "dem.tif", hills(20, 20))
    lc = write_geotiff(tmp_path / "lc.tif", np.full((20, 10), 11, dtype=np.uint8), nodata=0)
    with pytest.warns(offroad.OffroadWarning, match=r"covers 50.0% of the terrain"):
        t = offroad.load_terrain(dem, landcover=lc)
    assert t.obstacle_counts() == {"water": 200}
    assert (t.obstacles[:, :10] == offroad.OBSTACLE_CODES["water"]).all() and (t.obstacles[:, 10:] == 0).all()


def test_landcover_all_nodata_is_an_error(tmp_path):
    dem = write_geotiff(tmp_path / "dem.tif", hills(10, 10))
    lc = write_geotiff(tmp_path / "lc.tif", np.zeros((10, 10), dtype=np.uint8), nodata=0)
    with pytest.raises(offroad.OffroadError, match="does not overlap|only nodata"):
        offroad.load_terrain(dem, landcover=lc)


def test_landcover_not_a_raster(tmp_path):
    dem = write_geotiff(tmp_path / "dem.tif", hills(10, 10))
    bad = tmp_path / "lc.tif"
    bad.write_text("no raster here")
    with pytest.raises(offroad.OffroadError, match="lc.tif"):
        offroad.load_terrain(dem, landcover=bad)


# --- the planner's arguments -----------------------------------------------------------------------------

@pytest.mark.parametrize("limit", [True, False, np.True_, "0.1", None, math.nan, -0.1, [0.1], object()])
def test_slope_limit_refuses_what_is_not_a_tangent(limit):
    with pytest.raises((offroad.OffroadError, ValueError), match="slope_limit"):
        offroad.solve_grid(np.zeros((3, 3)), 1.0, (1, 1), slope_limit=limit)


def test_infinite_slope_limit_means_none():
    z = np.array([[0.0, 100.0], [0.0, 0.0]])
    sol = offroad.solve_grid(z, 1.0, (0, 1), slope_limit=math.inf, weights=(0.5, 0.5))
    assert np.isfinite(sol.values).all()


@pytest.mark.parametrize("cell", [1e-300, 1e300, 5e-324])
def test_extreme_cell_sizes_give_finite_costs_or_a_clean_error(cell):
    z = hills(6, 6)
    try:
        sol = offroad.solve_grid(z, cell, (3, 3), slope_limit=math.inf, weights=(0.5, 0.5))
    except offroad.OffroadError as exc:
        assert "cell" in str(exc) or "weights" in str(exc)
    else:
        v = sol.values
        assert v[3, 3] == 0 and (np.isfinite(v) | np.isposinf(v)).all() and not np.isnan(v).any()


def test_huge_elevations_do_not_make_nan_costs():
    z = np.array([[0.0, 1e308, -1e308], [1e308, 0.0, 1e300], [0.0, 0.0, 0.0]])
    sol = offroad.solve_grid(z, 1.0, (2, 2), slope_limit=offroad.DRY_SLOPE_LIMIT, weights=(0.5, 0.5))
    assert not np.isnan(sol.values).any()
    assert np.isposinf(sol.values[0, 1]) and sol.values[2, 0] == pytest.approx(1.0)


def test_concurrent_loads_and_solves_agree(tmp_path):
    p = write_geotiff(tmp_path / "c.tif", hills(120, 150))
    ref = offroad.solve_grid(offroad.load_terrain(p), (60, 75), slope_limit=offroad.DRY_SLOPE_LIMIT).values
    results, errors = [None] * 6, []

    def work(k):
        try:
            t = offroad.load_terrain(p)
            results[k] = offroad.solve_grid(t, (60, 75), slope_limit=offroad.DRY_SLOPE_LIMIT,
                                            method=("value_iteration", "dijkstra")[k % 2]).values
        except Exception as exc:  # noqa: BLE001 - collected, asserted below
            errors.append(exc)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=120)
    assert errors == [] and all(r is not None for r in results)
    for r in results:
        np.testing.assert_array_equal(np.isinf(r), np.isinf(ref))
        np.testing.assert_allclose(r[np.isfinite(r)], ref[np.isfinite(ref)], rtol=1e-12)


@pytest.mark.parametrize("call, needle", [
    (lambda t: t.crop(rows=(5, 2)), "crop window"),
    (lambda t: t.crop(bounds=(math.nan, 0, 1, 1)), "crop bounds"),
    (lambda t: t.resample(shape=(0, 5)), "shape"),
    (lambda t: t.resample(shape=(True, 3)), "shape"),
    (lambda t: t.resample(shape=(2.5, 3)), "shape"),
    (lambda t: t.resample(resolution=True), "cell_size"),
    (lambda t: t.resample(resolution="2"), "cell_size"),
    (lambda t: t.resample(), "exactly one"),
    (lambda t: t.cell_of(math.nan, 0), "not finite"),
    (lambda t: t.cell_of("a", "b"), "two numbers"),
    (lambda t: t.cell_of(True, 0), "two numbers"),
    (lambda t: t.to_cell("ab", "cell"), "pair"),
    (lambda t: t.to_cell((1, 2), "xyz"), "coords"),
    (lambda t: t.with_steep(True), "slope_limit"),
    (lambda t: t.with_obstacles(np.zeros((10, 12), bool), "lava"), "reason"),
    (lambda t: t.with_obstacles(np.zeros((3, 3), bool)), "shape"),
])
def test_hostile_terrain_methods(call, needle):
    t = offroad.Terrain(hills(10, 12), 2.0, crs="EPSG:32615")
    with pytest.raises((offroad.OffroadError, ValueError), match=needle):
        call(t)


@pytest.mark.parametrize("kwargs, needle", [
    (dict(elevation=np.zeros((2, 2, 2)), cell_size=1), "2-D"),
    (dict(elevation=[["a"]], cell_size=1), "real numbers"),
    (dict(elevation=np.zeros((0, 3)), cell_size=1), "empty"),
    (dict(elevation=np.zeros((2, 2)), cell_size=math.nan), "cell_size"),
    (dict(elevation=np.zeros((2, 2)), cell_size=True), "cell_size"),
    (dict(elevation=np.zeros((2, 2)), cell_size=(1, -1)), "cell_size"),
    (dict(elevation=np.zeros((2, 2)), cell_size=1, obstacles=np.zeros((3, 3))), "shape"),
    (dict(elevation=np.zeros((2, 2)), cell_size=1, obstacles=np.zeros((2, 2))), "dtype"),
    (dict(elevation=np.zeros((2, 2)), cell_size=1, obstacles=np.full((2, 2), 300)), "0..255"),
    (dict(elevation=np.zeros((2, 2)), cell_size=1, crs="nonsense"), "coordinate reference system"),
    (dict(elevation=np.zeros((2, 2)), cell_size=1, transform=(1, 0.5, 0, 0, -1, 0)), "north-up"),
    (dict(elevation=np.zeros((2, 2)), cell_size=1, transform=(math.nan, 0, 0, 0, -1, 0)), "finite"),
])
def test_hostile_terrain_constructor(kwargs, needle):
    with pytest.raises((offroad.OffroadError, ValueError), match=needle):
        offroad.Terrain(**kwargs)


def test_a_cell_off_the_grid_whose_swap_is_on_it_says_so():
    t = offroad.Terrain(hills(10, 30), 2.0)
    with pytest.raises(offroad.OffroadError, match=r"\(5, 20\), the other way round, would be on it"):
        t.to_cell((20, 5), "cell")
    with pytest.raises(ValueError) as e:
        t.to_cell((40, 40), "cell")
    assert "other way round" not in str(e.value)


def test_the_surface_around_a_route_equals_the_whole_terrain_surface_along_it():
    """study.route_surface splines only a window: at the route the values match the whole DEM's spline."""
    import offroad.app.demo
    from offroad.local_path import terrain_surface
    from offroad.app.study import route_surface

    t = offroad.load_terrain(offroad.app.demo.embedded("minnesota_lidar_1m.tif"))
    route = offroad.solve_grid(t, (5, 395), slope_limit=offroad.DRY_SLOPE_LIMIT).route((40, 330))
    x, y = t.metric_xy_of(route.cells[:, 0], route.cells[:, 1])
    local, whole = route_surface(t, route).eval(x, y), terrain_surface(t).eval(x, y)
    assert len(x) > 50
    for k in ("z", "fx", "fy", "fxx", "fxy", "fyy"):
        np.testing.assert_allclose(local[k], whole[k], rtol=0, atol=1e-9 * (1 + np.abs(whole[k]).max()))
