"""LiDAR tiles to DEMs: ground gridding, units, obstacles per class, holes, CRS checks, bad files."""
from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import laspy
import numpy as np
import pytest

import offroad

DATA = Path(__file__).resolve().parents[1] / "data" / "lidar"
NEBRASKA = DATA / "nebraska_classes_2-7.laz"  # lossless LAZ copy of nebraska_classes_2-7.las
MVK = DATA / "mvk_thin_water_class9.las"
US_FOOT = 1200 / 3937  # metres per US survey foot (exact by definition)


def reference_cells(path: Path, t: offroad.Terrain, z_factor: float):
    """Per cell (row, col): lists of (class, z in metres), binned point by point in plain Python."""
    las = laspy.read(path)
    sx, sy = t.map_cell_size
    west, north = t.transform.c, t.transform.f
    cells = defaultdict(list)
    for x, y, z, c in zip(np.asarray(las.x).tolist(), np.asarray(las.y).tolist(), np.asarray(las.z).tolist(),
                          np.asarray(las.classification).tolist()):
        r, k = int((north - y) // sy), int((x - west) // sx)
        cells[(min(r, t.shape[0] - 1), min(k, t.shape[1] - 1))].append((c, z * z_factor))
    return cells


@pytest.fixture(scope="module")
def nebraska():
    return offroad.load_terrain(NEBRASKA, resolution=1.0)


def test_nebraska_units_and_ground_elevations(nebraska):
    t = nebraska
    assert t.crs.to_epsg() == 6880
    assert t.cell_size == (1.0, 1.0)
    assert t.map_cell_size == pytest.approx((1 / US_FOOT, 1 / US_FOOT))  # feet in the map, metres in the planner
    cells = reference_cells(NEBRASKA, t, US_FOOT)
    ground = {rc: [z for c, z in pts if c == 2] for rc, pts in cells.items()}
    measured = {rc: np.mean(v) for rc, v in ground.items() if v}
    for (r, c), z in measured.items():
        assert t.elevation[r, c] == pytest.approx(z, rel=1e-12)
    all_ground = np.concatenate([v for v in ground.values() if v])
    zmin, zmax = np.nanmin(t.elevation), np.nanmax(t.elevation)
    assert all_ground.min() <= zmin and zmax <= all_ground.max()
    assert 412.0 < zmin < zmax < 413.5  # metres: the tile's ground is 1354-1355 US ft
    assert t.info["ground_source"].startswith("class 2")
    assert t.info["points_per_class"] == {2: 9808, 3: 158, 4: 724, 5: 10956, 6: 3737, 7: 25}
    assert t.info["measured_fraction"] == pytest.approx(len(measured) / t.elevation.size)


def test_nebraska_obstacles_per_class(nebraska):
    t = nebraska
    cells = reference_cells(NEBRASKA, t, US_FOOT)
    nodata = {tuple(rc) for rc in np.argwhere(t.obstacles == offroad.OBSTACLE_CODES["nodata"])}
    building = {rc for rc, pts in cells.items() if any(c == 6 for c, _ in pts)} - nodata
    veg = {rc for rc, pts in cells.items()
           if any(c in (3, 4, 5) and z - t.elevation[rc] > 1.0 for c, z in pts)} - nodata - building
    counts = t.obstacle_counts()
    assert counts["building"] == len(building) > 0
    assert counts["vegetation"] == len(veg) > 0
    assert "water" not in counts
    for rc in building:
        assert t.obstacles[rc] == offroad.OBSTACLE_CODES["building"]
    # a higher vegetation threshold blocks fewer cells, never more
    tall = offroad.load_terrain(NEBRASKA, resolution=1.0, vegetation_height=5.0).obstacle_counts()
    assert tall.get("vegetation", 0) < counts["vegetation"]
    assert tall["building"] == counts["building"]


def test_same_points_from_las_and_laz(tmp_path):
    las = laspy.read(NEBRASKA)
    plain = tmp_path / "nebraska.las"
    las.write(plain)
    a = offroad.load_terrain(NEBRASKA, resolution=2.0)
    b = offroad.load_terrain(plain, resolution=2.0)
    np.testing.assert_array_equal(a.elevation, b.elevation)
    np.testing.assert_array_equal(a.obstacles, b.obstacles)


def test_mvk_suspicious_crs_is_reported_and_water_found():
    with pytest.warns(offroad.OffroadWarning, match=r"suspicious CRS.*Mississippi West.*lon -74\.6.*lat 39\.8"):
        t = offroad.load_terrain(MVK, resolution=20.0)
    assert any("suspicious CRS" in w for w in t.warnings)
    assert any("suspicious CRS" in w for w in t.summary()["warnings"])
    info = offroad.lidar_info(MVK)
    assert any("suspicious CRS" in w for w in info["warnings"])
    assert info["classes"]["9 water"] == 37 and info["points"] == 6280
    cells = reference_cells(MVK, t, 1.0)
    water = {rc for rc, pts in cells.items() if any(c == 9 for c, _ in pts)}
    nodata = {tuple(rc) for rc in np.argwhere(t.obstacles == offroad.OBSTACLE_CODES["nodata"])}
    assert t.obstacle_counts()["water"] == len(water - nodata) > 0


def test_a_correct_crs_given_by_the_caller_silences_the_warning(recwarn):
    # The coordinates fit NAD83 / Mississippi West in US survey feet (EPSG:2255): the tag lost the unit.
    t = offroad.load_terrain(MVK, resolution=20.0, crs="EPSG:2255")
    assert not [w for w in recwarn if issubclass(w.category, offroad.OffroadWarning)]
    assert t.info["crs_source"] == "given by the caller"
    lon, lat = t.summary()["centre_lonlat"]
    assert -91.65 < lon < -89.37 and 31.0 < lat < 35.01  # inside the zone now
    assert t.map_cell_size[0] == pytest.approx(20.0 / US_FOOT)


def test_tile_without_ground_class_uses_lowest_return(tmp_path):
    las = laspy.read(NEBRASKA)
    keep = np.asarray(las.classification) != 2
    no_ground = laspy.LasData(las.header)
    no_ground.points = las.points[keep]
    path = tmp_path / "no_ground.las"
    no_ground.write(path)
    with pytest.warns(offroad.OffroadWarning, match="no ground class"):
        t = offroad.load_terrain(path, resolution=1.0, fill_holes=False)
    assert "lowest return" in t.info["ground_source"]
    cells = reference_cells(path, t, US_FOOT)
    for rc, pts in cells.items():
        usable = [z for c, z in pts if c not in (7, 18)]
        if usable:
            assert t.elevation[rc] == pytest.approx(min(usable), rel=1e-12)


def test_holes_are_filled_inside_the_hull_and_reported(tmp_path):
    las = laspy.read(NEBRASKA)
    x, y, cls = np.asarray(las.x), np.asarray(las.y), np.asarray(las.classification)
    xm, ym = np.median(x[cls == 2]), np.median(y[cls == 2])
    hole = (cls == 2) & (np.abs(x - xm) < 8) & (np.abs(y - ym) < 8)  # a 16 ft square of ground removed
    cut = laspy.LasData(las.header)
    cut.points = las.points[~hole]
    path = tmp_path / "hole.las"
    cut.write(path)
    raw = offroad.load_terrain(path, resolution=1.0, fill_holes=False)
    filled = offroad.load_terrain(path, resolution=1.0)
    gaps = np.isnan(raw.elevation)
    newly = gaps & np.isfinite(filled.elevation)
    assert newly.sum() >= 9
    assert filled.info["filled_fraction"] == pytest.approx(newly.mean())
    assert raw.info["filled_fraction"] == 0.0
    lo, hi = np.nanmin(raw.elevation), np.nanmax(raw.elevation)
    assert ((filled.elevation[newly] >= lo) & (filled.elevation[newly] <= hi)).all()  # linear: no overshoot
    np.testing.assert_array_equal(filled.elevation[~gaps], raw.elevation[~gaps])


def test_default_resolution_gives_about_two_ground_points_per_cell():
    t = offroad.load_terrain(NEBRASKA)
    res = t.cell_size[0]
    assert res in (0.1, 0.2, 0.5, 1.0, 2.0, 5.0)
    assert "about 2 ground points per cell" in t.info["resolution_note"]


def test_bad_lidar_input(tmp_path):
    with pytest.raises(ValueError, match=r"no points in the requested area"):
        offroad.load_terrain(NEBRASKA, bounds=(0, 0, 10, 10))
    cut = tmp_path / "cut.las"
    data = MVK.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(ValueError, match=r"cut\.las: .*(truncated|not a LAS/LAZ)"):
        offroad.load_terrain(cut)
    junk = tmp_path / "junk.laz"
    junk.write_bytes(b"not a point cloud at all" * 10)
    with pytest.raises(ValueError, match=r"junk\.laz: not a LAS/LAZ file"):
        offroad.load_terrain(junk)
    with pytest.raises(ValueError, match="cell_size dx must be"):
        offroad.load_terrain(NEBRASKA, resolution=-1.0)


def test_lidar_terrain_plans_a_route(nebraska):
    t = nebraska
    free = np.argwhere(t.obstacles == 0)
    sol = offroad.solve_grid(t, tuple(free[0]), slope_limit=offroad.DRY_SLOPE_LIMIT)
    assert np.isinf(sol.values[t.obstacles != 0]).all()
    reach = np.argwhere(np.isfinite(sol.values))
    assert len(reach) > len(free) // 2  # most free cells reach the goal round the buildings and trees
    far = tuple(reach[np.argmax(np.abs(reach - free[0]).sum(axis=1))])
    route = sol.route(far)
    assert route.reachable and route.cell_count >= 5
    assert (t.obstacles[route.cells[:, 0], route.cells[:, 1]] == 0).all()
    assert route.max_slope_deg <= np.degrees(np.arctan(offroad.DRY_SLOPE_LIMIT)) + 1e-12


# --- hole filling: the Delaunay interpolant of all the measured cells, inside their hull ------------------
def hole_masks(seed: int):
    """Measured-cell masks with every kind of hole: single cells, small and large gaps, ones on the edge."""
    from scipy import ndimage

    rng = np.random.default_rng(seed)
    rows, cols = (int(v) for v in rng.integers(4, 60, 2))
    kind = seed % 4
    if kind == 0:  # random gaps
        measured = rng.random((rows, cols)) > rng.uniform(0.05, 0.7)
    elif kind == 1:  # blobs (buildings, water) and random gaps
        measured = rng.random((rows, cols)) > 0.1
        measured &= ~ndimage.binary_dilation(rng.random((rows, cols)) < 0.01, iterations=int(rng.integers(1, 6)))
    elif kind == 2:  # a few measured cells only: a large hull with long edges
        measured = rng.random((rows, cols)) > rng.uniform(0.9, 0.99)
    else:  # rectangles cut out, one of them at the edge
        measured = np.ones((rows, cols), dtype=bool)
        for _ in range(3):
            r0, c0 = rng.integers(0, rows), rng.integers(0, cols)
            measured[r0:r0 + rng.integers(1, 12), c0:c0 + rng.integers(1, 12)] = False
        measured &= rng.random((rows, cols)) > 0.05
    return measured


def inside_hull(measured: np.ndarray) -> np.ndarray:
    """Cells inside or on the convex hull of the measured cells' centres, by exact integer cross products."""
    from scipy.spatial import ConvexHull

    pts = np.argwhere(measured)
    hull = ConvexHull(pts.astype(float))
    ring = pts[hull.vertices].tolist()  # counter-clockwise
    rr, cc = np.mgrid[0:measured.shape[0], 0:measured.shape[1]]
    inside = np.ones(measured.shape, dtype=bool)
    for (r1, c1), (r2, c2) in zip(ring, ring[1:] + ring[:1]):
        inside &= (r2 - r1) * (cc - c1) - (c2 - c1) * (rr - r1) >= 0
    return inside


@pytest.mark.parametrize("threads", [1, 3])
@pytest.mark.parametrize("seed", range(24))
def test_fill_is_the_delaunay_interpolant_of_all_the_measured_cells(seed, threads, monkeypatch):
    """On z = r^2 + c^2 (+ a plane) the Delaunay interpolant is the lower convex hull of the lifted cells, the
    same for every triangulation of cells on a common circle: offroad's fill, which triangulates only around
    the holes (in bands of rows, one per thread), must equal scipy's linear interpolation over all the
    measured cells, cell for cell."""
    from scipy.interpolate import LinearNDInterpolator

    monkeypatch.setattr(offroad.terrain.lidar, "_THREADS", threads)
    monkeypatch.setattr(offroad.terrain.lidar, "_BAND_CELLS", 1)  # bands however few the holes
    measured = hole_masks(seed)
    if measured.sum() < 3 or measured.all():
        pytest.skip("nothing to fill")
    rr, cc = np.mgrid[0:measured.shape[0], 0:measured.shape[1]]
    z = (rr - 7.3) ** 2 + (cc - 11.6) ** 2 + 0.4 * rr - 1.7 * cc
    elev = np.where(measured, z, np.nan)
    r, c = np.nonzero(measured)
    ref = LinearNDInterpolator(np.column_stack([r, c]).astype(float), z[r, c])(np.column_stack([rr.ravel(), cc.ravel()]))
    ref = ref.reshape(measured.shape)
    out, filled = offroad.terrain.lidar._fill(elev, measured)
    np.testing.assert_array_equal(filled, ~measured & np.isfinite(ref))
    np.testing.assert_array_equal(filled, ~measured & inside_hull(measured))
    np.testing.assert_allclose(out[filled], ref[filled], rtol=1e-12, atol=1e-9)
    np.testing.assert_array_equal(out[measured], elev[measured])
    assert np.isnan(out[~measured & ~filled]).all()


@pytest.mark.parametrize("seed", range(6))
def test_holes_on_a_plane_are_filled_exactly_inside_the_hull(tmp_path, seed):
    """A tile whose ground points sit at the cell centres of a plane, holes of every kind cut out: through
    load_terrain the filled cells are those inside the measured cells' hull, each on the plane."""
    measured = hole_masks(100 + seed)
    if measured.sum() < 3 or measured.all():
        pytest.skip("nothing to fill")
    rows, cols = measured.shape
    r, c = np.nonzero(measured)
    x0, y0 = 500_000.0, 4_870_000.0
    x, y = x0 + c + 0.5, y0 + rows - r - 0.5  # row 0 north
    plane = lambda x, y: 250.0 + 0.031 * (x - x0) - 0.017 * (y - y0)  # noqa: E731
    h = laspy.LasHeader(point_format=6, version="1.4")
    h.scales, h.offsets = np.array([0.001, 0.001, 1e-6]), np.array([x0, y0, 0.0])
    h.add_crs(pyproj_crs("EPSG:6339"))
    las = laspy.LasData(h)
    las.x, las.y, las.z, las.classification = x, y, plane(x, y), np.full(len(x), 2, np.uint8)
    path = tmp_path / "plane.laz"
    las.write(path)
    t = offroad.load_terrain(path, resolution=1.0)
    # the grid: whole columns from the westmost point, whole rows down from the northmost
    c0, r0 = c.min(), r.min()
    grid_measured = measured[r0:r.max() + 1, c0:c.max() + 1]
    assert t.shape == grid_measured.shape
    expect_filled = ~grid_measured & inside_hull(grid_measured)
    filled = np.isfinite(t.elevation) & ~grid_measured
    np.testing.assert_array_equal(filled, expect_filled)
    rr, cc = np.nonzero(np.isfinite(t.elevation))
    xc, yc = t.xy_of(rr, cc)
    np.testing.assert_allclose(t.elevation[rr, cc], plane(xc, yc), rtol=0, atol=2e-6)  # z stored to 1e-6 m
    assert t.info["filled_fraction"] == pytest.approx(expect_filled.mean())


def pyproj_crs(code):
    import pyproj

    return pyproj.CRS.from_user_input(code)


def count_batches(monkeypatch):
    """Wraps the filling's rasteriser and interpolation to count the batches they work in."""
    seen = {"raster": 0, "interpolate": 0}
    raster, interpolate = offroad.terrain.lidar._raster, offroad.terrain.lidar._interpolate

    def counted_raster(*args):
        for batch in raster(*args):
            seen["raster"] += 1
            yield batch

    def counted_interpolate(*args):
        seen["interpolate"] += 1
        return interpolate(*args)

    monkeypatch.setattr(offroad.terrain.lidar, "_raster", counted_raster)
    monkeypatch.setattr(offroad.terrain.lidar, "_interpolate", counted_interpolate)
    return seen


@pytest.mark.parametrize("threads", [1, 2])
@pytest.mark.parametrize("seed", [1, 3, 5, 7, 11])
def test_fill_in_many_batches_is_the_delaunay_interpolant(seed, threads, monkeypatch):
    """The holes filled a few cells at a time (the batch lowered from 2**18 to 7 cells, so every band and the
    small holes take many batches): the same cells as in one batch, bit for bit, and scipy's interpolation
    over all the measured cells on z = r^2 + c^2 (+ a plane)."""
    from scipy.interpolate import LinearNDInterpolator

    monkeypatch.setattr(offroad.terrain.lidar, "_THREADS", threads)
    monkeypatch.setattr(offroad.terrain.lidar, "_BAND_CELLS", 1)
    measured = hole_masks(seed)
    rr, cc = np.mgrid[0:measured.shape[0], 0:measured.shape[1]]
    z = (rr - 7.3) ** 2 + (cc - 11.6) ** 2 + 0.4 * rr - 1.7 * cc
    elev = np.where(measured, z, np.nan)
    whole, whole_filled = offroad.terrain.lidar._fill(elev, measured)
    monkeypatch.setattr(offroad.terrain.lidar, "_RASTER_BATCH", 7)
    seen = count_batches(monkeypatch)
    out, filled = offroad.terrain.lidar._fill(elev, measured)
    assert seen["raster"] > 1 and seen["interpolate"] >= filled.sum() / 8  # at most 7 cells (or one small hole)
    np.testing.assert_array_equal(filled, whole_filled)
    np.testing.assert_array_equal(out, whole)  # NaN where not filled
    r, c = np.nonzero(measured)
    ref = LinearNDInterpolator(np.column_stack([r, c]).astype(float), z[r, c])(
        np.column_stack([rr.ravel(), cc.ravel()]).astype(float)).reshape(measured.shape)
    np.testing.assert_array_equal(filled, ~measured & np.isfinite(ref))
    np.testing.assert_allclose(out[filled], ref[filled], rtol=1e-12, atol=1e-9)


def test_fill_in_place_writes_only_the_holes():
    measured = hole_masks(9)
    rr, cc = np.mgrid[0:measured.shape[0], 0:measured.shape[1]]
    elev = np.where(measured, 3.0 * rr - cc, np.nan)
    copy, copy_filled = offroad.terrain.lidar._fill(elev, measured)
    work = elev.copy()
    out, filled = offroad.terrain.lidar._fill(work, measured, out=work)
    assert out is work
    np.testing.assert_array_equal(filled, copy_filled)
    np.testing.assert_array_equal(out, copy)


def test_fill_memory_does_not_grow_with_the_holes(monkeypatch):
    """A 1200 x 1200 grid whose middle (a disc of 1.1 million cells) is one hole: the filling allocates (numpy's
    arrays, as tracemalloc sees them) its grid-sized arrays and a batch, not ~190 bytes per filled cell as it
    did when it collected every filled cell's vertices and weights before writing any."""
    import tracemalloc

    monkeypatch.setattr(offroad.terrain.lidar, "_RASTER_BATCH", 1 << 14)
    n = 1200
    rr, cc = np.ogrid[0:n, 0:n]
    measured = (rr - n / 2) ** 2 + (cc - n / 2) ** 2 > 590.0 ** 2
    elev = np.where(measured, 1.0 * rr + 0.5 * cc, np.nan)
    holes = int((~measured).sum())
    assert holes > 1_000_000
    tracemalloc.start()
    try:
        out, filled = offroad.terrain.lidar._fill(elev, measured, out=elev)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert filled.sum() == holes
    np.testing.assert_allclose(out, 1.0 * rr + 0.5 * cc, rtol=1e-12)
    # per grid cell: the labels (4 bytes), the band map (1), the band's cumulative counts (4), its target and
    # ring (2), the filled mask (1), ...; 32 bytes a cell at most, and ~10 MB for the batches
    assert peak < 32 * n * n + 10e6, f"{peak / holes:.0f} bytes per filled cell"
