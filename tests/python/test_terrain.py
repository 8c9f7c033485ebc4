"""Terrain ingestion from rasters: georeference, metric cell sizes, obstacles, crop and resample."""
from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest
import rasterio
from affine import Affine

import offroad
from offroad.terrain import horn_gradient

DATA = Path(__file__).resolve().parents[1] / "data" / "terrain"
ST_HELENS = DATA / "st_helens_wa_10m.asc"
BOULDER = DATA / "boulder_co_srtm3_north48.asc"
FORT_WORTH = DATA / "fort_worth_tx_srtm3_crop.tif"
MINNESOTA = Path(offroad.__file__).parent / "data" / "minnesota_lidar_1m.tif"

# WGS84 ellipsoid, for the closed-form metric cell size (independent of pyproj)
A_WGS84 = 6378137.0
F_WGS84 = 1 / 298.257223563
E2 = F_WGS84 * (2 - F_WGS84)


def ellipsoid_cell(lat_deg: float, dlon_deg: float, dlat_deg: float):
    """East-west and north-south size of a small geographic cell from the radii of curvature."""
    phi = math.radians(lat_deg)
    w = math.sqrt(1 - E2 * math.sin(phi) ** 2)
    n = A_WGS84 / w  # prime vertical
    m = A_WGS84 * (1 - E2) / w**3  # meridian
    return n * math.cos(phi) * math.radians(dlon_deg), m * math.radians(dlat_deg)


# --- geographic rasters -------------------------------------------------------------------

@pytest.mark.parametrize("path,crs", [(FORT_WORTH, None), (BOULDER, "EPSG:4326")])
def test_geographic_cell_size_matches_ellipsoid(path, crs):
    t = offroad.load_terrain(path, crs=crs)
    assert t.crs.is_geographic
    sx, sy = t.map_cell_size
    rows, _ = t.shape
    lat_centre = t.origin[1] - (rows - 1) / 2 * sy
    dx, dy = ellipsoid_cell(lat_centre, sx, sy)
    assert t.cell_size[0] == pytest.approx(dx, rel=1e-6)
    assert t.cell_size[1] == pytest.approx(dy, rel=1e-6)
    # and it is far from the naive degrees * 111 km of a sphere ignoring latitude
    assert abs(t.cell_size[0] - sx * 111_320) > 0.1 * t.cell_size[0]
    assert any("geographic grid" in n for n in t.info["notes"])


def test_fort_worth_values_and_georeference_survive_the_copy():
    t = offroad.load_terrain(FORT_WORTH)
    with rasterio.open(FORT_WORTH) as ds:
        raw = ds.read(1).astype(float)
        assert t.transform == ds.transform
    np.testing.assert_array_equal(t.elevation, raw)  # int16 metres, no nodata in the crop
    lon, lat = t.lonlat_of(0, 0)
    assert (float(lon), float(lat)) == pytest.approx(t.origin, abs=1e-9)  # EPSG:4326: map = lon/lat
    assert t.cell_of(float(lon), float(lat), crs="lonlat") == (0, 0)


def test_boulder_without_crs_is_refused_with_a_hint():
    with pytest.raises(ValueError, match=r"boulder.*no CRS.*look like degrees.*EPSG:4326"):
        offroad.load_terrain(BOULDER)


def test_projected_raster_without_crs_needs_crs_or_local():
    with pytest.raises(ValueError, match=r"st_helens_wa_10m\.asc: the raster has no CRS"):
        offroad.load_terrain(ST_HELENS)
    t = offroad.load_terrain(ST_HELENS, crs="local")
    assert t.crs is None and t.cell_size == (10.0, 10.0)
    with pytest.raises(ValueError, match="has no CRS"):
        t.cell_of(-122.2, 46.2, crs="lonlat")


def test_ascii_grid_nodata_becomes_nodata_obstacles():
    text = ST_HELENS.read_text().split()
    header = dict(zip(text[0:12:2], text[1:12:2]))
    values = np.array(text[12:], dtype=float).reshape(int(header["nrows"]), int(header["ncols"]))
    expected = values == float(header["NODATA_value"])
    t = offroad.load_terrain(ST_HELENS, crs="local")
    assert t.obstacle_counts() == {"nodata": int(expected.sum())} == {"nodata": 122}
    np.testing.assert_array_equal(t.obstacles == offroad.OBSTACLE_CODES["nodata"], expected)
    assert np.isnan(t.elevation[expected]).all()
    np.testing.assert_allclose(t.elevation[~expected], values[~expected], rtol=1e-6)  # float32 in the file
    # the corner convention: xllcorner + dx/2 is the west cell centre, yll + nrows*dy - dy/2 the north one
    assert t.origin == pytest.approx((float(header["xllcorner"]) + 5, float(header["yllcorner"]) + 122 * 10 - 5))


def test_ascii_grid_sidecar_prj_gives_the_crs(tmp_path):
    from pyproj import CRS

    dst = tmp_path / "helens.asc"
    shutil.copy(ST_HELENS, dst)
    dst.with_suffix(".prj").write_text(CRS.from_epsg(32610).to_wkt("WKT1_ESRI"))
    t = offroad.load_terrain(dst)
    assert t.crs.to_epsg() == 32610
    lon, lat = t.lonlat_of(0, 0)
    assert -126 < float(lon) < -114 and 0 < float(lat) < 84  # somewhere in UTM zone 10N


def test_a_given_crs_may_not_contradict_the_file():
    with pytest.raises(ValueError, match="disagrees"):
        offroad.load_terrain(FORT_WORTH, crs="EPSG:26915")


def test_feet_elevations_are_converted(tmp_path):
    t_m = offroad.load_terrain(FORT_WORTH)
    t_ft = offroad.load_terrain(FORT_WORTH, z_unit="ft")
    np.testing.assert_allclose(t_ft.elevation, t_m.elevation * 0.3048)
    t_us = offroad.load_terrain(FORT_WORTH, z_unit="us-ft")
    np.testing.assert_allclose(t_us.elevation, t_m.elevation * 1200 / 3937)
    with pytest.raises(ValueError, match="z_unit must be"):
        offroad.load_terrain(FORT_WORTH, z_unit="yards")


def test_projected_feet_crs_gives_metric_cells(tmp_path):
    path = tmp_path / "feet.tif"
    z = np.arange(12, dtype=np.float32).reshape(3, 4)
    with rasterio.open(path, "w", driver="GTiff", width=4, height=3, count=1, dtype="float32",
                       crs="EPSG:2277", transform=Affine(10, 0, 2_300_000, 0, -10, 7_000_000)) as ds:  # Texas ftUS
        ds.write(z, 1)
    t = offroad.load_terrain(path)
    assert t.map_cell_size == (10.0, 10.0)
    assert t.cell_size == pytest.approx((10 * 1200 / 3937, 10 * 1200 / 3937), rel=1e-12)


# --- bad files ------------------------------------------------------------------------------

def test_missing_empty_and_non_raster_files(tmp_path):
    with pytest.raises(ValueError, match=r"nope\.tif: no such file"):
        offroad.load_terrain(tmp_path / "nope.tif")
    empty = tmp_path / "empty.tif"
    empty.write_bytes(b"")
    with pytest.raises(ValueError, match=r"empty\.tif: the file is empty"):
        offroad.load_terrain(empty)
    text = tmp_path / "notes.tif"
    text.write_text("this is not a raster\n")
    with pytest.raises(ValueError, match=r"notes\.tif: not a raster GDAL can read"):
        offroad.load_terrain(text)


def test_truncated_geotiff_is_reported(tmp_path):
    cut = tmp_path / "cut.tif"
    data = FORT_WORTH.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match=r"cut\.tif: (not a raster GDAL can read|the raster could not be read whole)"):
        offroad.load_terrain(cut)


def test_geographic_tag_on_projected_numbers_is_refused(tmp_path):
    path = tmp_path / "mislabelled.tif"
    with rasterio.open(path, "w", driver="GTiff", width=3, height=3, count=1, dtype="float32", crs="EPSG:4326",
                       transform=Affine(5, 0, 500000, 0, -5, 4000000)) as ds:
        ds.write(np.zeros((3, 3), np.float32), 1)
    with pytest.raises(ValueError, match=r"mislabelled\.tif: the CRS EPSG:4326 .* is geographic but .* not longitudes"):
        offroad.load_terrain(path)


def test_rotated_raster_is_refused(tmp_path):
    path = tmp_path / "rot.tif"
    with rasterio.open(path, "w", driver="GTiff", width=3, height=3, count=1, dtype="float32",
                       crs="EPSG:26915", transform=Affine(1, 0.2, 0, 0.2, -1, 0)) as ds:
        ds.write(np.zeros((3, 3), np.float32), 1)
    with pytest.raises(ValueError, match="rotated"):
        offroad.load_terrain(path)


# --- Terrain from arrays, coordinates -------------------------------------------------------------

def test_terrain_from_arrays_marks_nan_and_user_cells():
    z = np.arange(20.0).reshape(4, 5)
    z[1, 2] = np.nan
    user = np.zeros((4, 5), bool)
    user[3, 4] = True
    t = offroad.Terrain(z, (2.0, 3.0), obstacles=user)
    assert t.obstacle_counts() == {"nodata": 1, "user": 1}
    assert t.origin == (0.0, 0.0) and t.map_cell_size == (2.0, 3.0)
    assert t.xy_of(2, 3) == (6.0, -6.0)
    assert t.cell_of(6.9, -7.4) == (2, 3)
    with pytest.raises(ValueError, match=r"point \(11, 0\) is off the terrain"):
        t.cell_of(11, 0)
    with pytest.raises(ValueError, match="obstacles must have the shape"):
        offroad.Terrain(z, 1.0, obstacles=np.zeros((2, 2), bool))
    with pytest.raises(ValueError, match="cell_size dx must be"):
        offroad.Terrain(z, (0.0, 1.0))


def test_map_and_lonlat_round_trip_on_a_projected_dem():
    from pyproj import Transformer

    t = offroad.load_terrain(MINNESOTA)
    rows, cols = t.shape
    for r, c in [(0, 0), (10, 20), (rows - 1, cols - 1), (123, 321)]:
        x, y = t.xy_of(r, c)
        assert t.cell_of(float(x), float(y)) == (r, c)
        lon, lat = Transformer.from_crs("EPSG:26915", "EPSG:4326", always_xy=True).transform(float(x), float(y))
        assert t.lonlat_of(r, c) == pytest.approx((lon, lat))
        assert t.cell_of(lon, lat, crs="EPSG:4326") == (r, c)
        assert t.to_cell((lon, lat), "lonlat") == (r, c) == t.to_cell((float(x), float(y)), "map") == t.to_cell((r, c))
    with pytest.raises(ValueError, match="off the terrain"):
        t.cell_of(-93.0, 46.5, crs="lonlat")
    with pytest.raises(ValueError, match="coords must be"):
        t.to_cell((1, 2), "utm")


# --- crop, resample, steep, land cover --------------------------------------------------------

def test_crop_by_rows_and_by_bounds():
    t = offroad.load_terrain(MINNESOTA)
    c = t.crop((10, 50), (20, 60))
    np.testing.assert_array_equal(c.elevation, t.elevation[10:50, 20:60])
    assert c.origin == pytest.approx(tuple(float(v) for v in t.xy_of(10, 20)))
    x0, y0 = (float(v) for v in t.xy_of(49, 20))
    x1, y1 = (float(v) for v in t.xy_of(10, 59))
    b = t.crop(bounds=(x0, y0, x1, y1))
    np.testing.assert_array_equal(b.elevation, c.elevation)
    with pytest.raises(ValueError, match="crop window"):
        t.crop((50, 10))
    with pytest.raises(ValueError, match="hold no cell centre"):
        t.crop(bounds=(0, 0, 1, 1))


def test_resample_coarser_is_the_block_mean_and_keeps_obstacles():
    t = offroad.load_terrain(MINNESOTA)
    blocked = np.zeros(t.shape, bool)
    blocked[7, 13] = True
    t = t.with_obstacles(blocked, "water")
    r = t.resample(shape=(100, 100))
    assert r.cell_size == (4.0, 4.0)
    np.testing.assert_allclose(r.elevation, t.elevation.reshape(100, 4, 100, 4).mean(axis=(1, 3)), rtol=1e-13)
    assert r.obstacle_counts() == {"water": 1} and r.obstacles[1, 3] == offroad.OBSTACLE_CODES["water"]
    assert r.bounds == pytest.approx(t.bounds)
    # by resolution: 3 m cells, whole cells only
    r3 = t.resample(resolution=3.0)
    assert r3.shape == (133, 133) and r3.cell_size == (3.0, 3.0)
    np.testing.assert_allclose(r3.elevation[5, 7], t.elevation[15:18, 21:24].mean(), rtol=1e-13)
    # non-integer ratio: the area-weighted mean of the cells covered
    r25 = t.resample(resolution=2.5)
    w = np.array([1, 1, 0.5])
    expected = (w[:, None] * w[None, :] * t.elevation[0:3, 0:3]).sum() / 6.25
    assert r25.elevation[0, 0] == pytest.approx(expected, rel=1e-13)


def test_resample_finer_interpolates_between_centres():
    z = np.array([[0.0, 10.0], [20.0, 30.0]])
    t = offroad.Terrain(z, 2.0)
    f = t.resample(shape=(4, 4))
    assert f.cell_size == (1.0, 1.0)
    # new centres at old-cell coordinates -0.25, 0.25, 0.75, 1.25 (clamped to 0..1)
    u = np.clip(np.array([-0.25, 0.25, 0.75, 1.25]), 0, 1)
    expected = 20 * u[:, None] + 10 * u[None, :]
    np.testing.assert_allclose(f.elevation, expected)
    nodata = offroad.Terrain(np.array([[0.0, np.nan], [1.0, 2.0]]), 1.0).resample(shape=(4, 4))
    assert np.isnan(nodata.elevation[0, 3]) and nodata.obstacles[0, 3] == offroad.OBSTACLE_CODES["nodata"]
    with pytest.raises(ValueError, match="exactly one of"):
        t.resample()


def test_horn_gradient_is_exact_on_quadrics_and_marks_steep():
    y, x = np.mgrid[0:30, 0:40].astype(float)
    dx, dy = 2.0, 3.0
    X, Y = x * dx, -y * dy  # map x east, y north
    z = 0.01 * X**2 - 0.002 * Y**2 + 0.003 * X * Y + 0.05 * X
    g = horn_gradient(z, (dx, dy))
    gx = 0.02 * X + 0.003 * Y + 0.05
    gy = -0.004 * Y + 0.003 * X
    np.testing.assert_allclose(g[1:-1, 1:-1], np.hypot(gx, gy)[1:-1, 1:-1], rtol=1e-10)
    np.testing.assert_allclose(horn_gradient(0.3 * X - 0.2 * Y, (dx, dy)), math.hypot(0.3, 0.2), rtol=1e-12)
    plane = offroad.Terrain(0.1 * X, (dx, dy))
    assert plane.with_steep(0.09).obstacle_counts() == {"steep": 1200}
    assert plane.with_steep(0.11).obstacle_counts() == {}
    t = offroad.load_terrain(MINNESOTA, steep_slope=offroad.DRY_SLOPE_LIMIT)
    expected = horn_gradient(t.elevation, t.cell_size) > offroad.DRY_SLOPE_LIMIT
    assert t.obstacle_counts()["steep"] == int(expected.sum()) > 0


def test_landcover_raster_gives_reasons(tmp_path):
    t = offroad.load_terrain(MINNESOTA)
    w, s, e, n = t.bounds
    lc = np.full((14, 14), 71, np.uint8)  # grassland: free
    lc[2:4, 3:6] = 11  # water
    lc[8, 8] = 42  # evergreen forest
    lc[10, 1] = 95  # wetland
    lc[12, 12] = 23  # developed
    path = tmp_path / "nlcd.tif"
    with rasterio.open(path, "w", driver="GTiff", width=14, height=14, count=1, dtype="uint8", crs=t.crs.to_wkt(),
                       transform=Affine(30, 0, w, 0, -30, n), nodata=0) as ds:
        ds.write(lc, 1)
    tl = offroad.load_terrain(MINNESOTA, landcover=path)
    rows, cols = np.mgrid[0 : t.shape[0], 0 : t.shape[1]]
    lc_at = lc[rows // 30, cols // 30]  # 1 m cells inside 30 m pixels
    names = {11: "water", 42: "vegetation", 95: "wetland", 23: "developed"}
    for cls, name in names.items():
        assert tl.obstacle_counts()[name] == int((lc_at == cls).sum()) > 0
        assert (tl.obstacles[lc_at == cls] == offroad.OBSTACLE_CODES[name]).all()
    assert (tl.obstacles[lc_at == 71] == 0).all()
    only_water = offroad.load_terrain(MINNESOTA, landcover=path, landcover_classes={11: "water"})
    assert set(only_water.obstacle_counts()) == {"water"}
    with pytest.raises(ValueError, match="not an obstacle reason"):
        offroad.load_terrain(MINNESOTA, landcover=path, landcover_classes={11: "lake"})


# --- planning on a Terrain -------------------------------------------------------------------

def test_planner_takes_a_terrain():
    t = offroad.load_terrain(ST_HELENS, crs="local")
    goal, start = (60, 40), (100, 30)
    a = offroad.solve_grid(t, goal, slope_limit=offroad.DRY_SLOPE_LIMIT)
    b = offroad.solve_grid(t.elevation, t.cell_size, goal, slope_limit=offroad.DRY_SLOPE_LIMIT, obstacles=t.obstacles != 0)
    np.testing.assert_array_equal(a.values, b.values)
    r = offroad.plan_route(t, start, goal, slope_limit=offroad.DRY_SLOPE_LIMIT)
    assert r.cost == a.route(start).cost
    assert offroad.cost_weights(t, slope_limit=1.0) == offroad.cost_weights(
        t.elevation, t.cell_size, slope_limit=1.0, obstacles=t.obstacles)
    with pytest.raises(ValueError, match="carries its cell size"):
        offroad.solve_grid(t, 10.0, goal, slope_limit=1.0)
    nodata_cell = tuple(int(v) for v in np.argwhere(t.obstacles)[0])
    with pytest.raises(ValueError, match=rf"goal \({nodata_cell[0]}, {nodata_cell[1]}\) is on an obstacle cell \(code 1\)"):
        offroad.solve_grid(t, nodata_cell, slope_limit=1.0)
    extra = np.zeros(t.shape, bool)
    extra[:, 35:45] = True
    blocked = offroad.solve_grid(t, goal=(60, 30), slope_limit=1.0, obstacles=extra)
    assert np.isinf(blocked.values[:, 35:45]).all()


def test_cost_weights_on_a_terrain_refuses_an_extra_cell_size():
    t = offroad.load_terrain(ST_HELENS, crs="local")
    with pytest.raises(ValueError, match="carries its cell size"):
        offroad.cost_weights(t, 5.0, slope_limit=1.0)
