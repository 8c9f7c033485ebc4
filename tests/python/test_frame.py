"""offroad.base.frame.GridFrame: the one owner of cell <-> point conversions, against independent oracles.

The map frame against rasterio's ``transform.xy`` / ``rowcol`` (centres, and the cell holding a point); the metric
frame against its defining formula and against the terrain it belongs to; both directions, corners, negative
coordinates, points off the grid and huge distances.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
import rasterio.transform
from affine import Affine

import offroad
from offroad.base.frame import GridFrame

# (rows, cols, sx, sy, west, north): a projected grid with negative coordinates, a lon/lat one, a one-cell one
GRIDS = [(7, 11, 2.5, 3.0, -1234.5, -50.0), (40, 30, 1 / 1200, 1 / 1200, -105.55, 40.2104), (1, 1, 1.0, 1.0, 0.0, 1.0)]


def map_frame(rows, cols, sx, sy, west, north):
    return GridFrame(rows, cols, sx, sy, west + 0.5 * sx, north - 0.5 * sy)


@pytest.mark.parametrize("grid", GRIDS)
def test_map_centres_equal_rasterio(grid):
    rows, cols, sx, sy, west, north = grid
    f = map_frame(*grid)
    r, c = np.mgrid[:rows, :cols]
    x, y = f.xy(r, c)
    xr, yr = rasterio.transform.xy(Affine(sx, 0, west, 0, -sy, north), r.ravel(), c.ravel(), offset="center")
    np.testing.assert_allclose(x.ravel(), xr, rtol=0, atol=1e-9 * max(sx, abs(west)))
    np.testing.assert_allclose(y.ravel(), yr, rtol=0, atol=1e-9 * max(sy, abs(north)))


@pytest.mark.parametrize("grid", GRIDS)
def test_nearest_equals_rasterio_rowcol_inside_cells(grid):
    rows, cols, sx, sy, west, north = grid
    f = map_frame(*grid)
    rng = np.random.default_rng(3)
    # points inside cells, away from their edges (on an edge the two roundings may legitimately differ)
    rr, cc = rng.integers(0, rows, 500), rng.integers(0, cols, 500)
    fx, fy = rng.uniform(0.01, 0.99, 500), rng.uniform(0.01, 0.99, 500)
    x, y = west + (cc + fx) * sx, north - (rr + fy) * sy
    r, c = f.nearest(x, y)
    rr2, cc2 = rasterio.transform.rowcol(Affine(sx, 0, west, 0, -sy, north), x, y)
    assert r.tolist() == list(rr2) == rr.tolist()
    assert c.tolist() == list(cc2) == cc.tolist()
    assert all(f.nearest_cell(float(a), float(b)) == (int(p), int(q)) for a, b, p, q in zip(x[:50], y[:50], r, c))


@pytest.mark.parametrize("shape, cell", [((5, 8), (1.0, 1.0)), ((13, 4), (0.3, 2.7)), ((1, 1), (5.0, 5.0))])
def test_metric_frame_is_its_formula_and_the_terrains(shape, cell):
    rows, cols = shape
    dx, dy = cell
    f = GridFrame.metric(shape, cell)
    r, c = np.mgrid[:rows, :cols]
    x, y = f.xy(r, c)
    assert np.array_equal(x, c * dx) and np.array_equal(y, (rows - 1 - r) * dy)  # bit for bit, as the core
    assert f.point((rows - 1, 0)).tolist() == [0.0, 0.0]  # the south-west centre is the origin
    t = offroad.Terrain(np.zeros(shape), cell)
    tx, ty = t.metric_xy_of(r, c)
    assert np.array_equal(tx, x) and np.array_equal(ty, y)
    assert t.metric_frame == f
    # round trip: centres come back as their cells, fractions as themselves
    assert [a.tolist() for a in f.nearest(x, y)] == [r.tolist(), c.tolist()]
    fr, fc = f.fractional(x, y)
    np.testing.assert_allclose(fr, r, atol=1e-12)
    np.testing.assert_allclose(fc, c, atol=1e-12)
    assert np.array_equal(f.points(np.stack([r, c], axis=-1)), np.stack([x, y], axis=-1))


def test_metric_nearest_ties_and_the_grid_edges():
    f = GridFrame.metric((4, 6), (2.0, 3.0))
    # half-way between two centres: the cell with the larger coordinate (x east, y north: the smaller row)
    assert f.nearest_cell(1.0, 0.0) == (3, 1)
    assert f.nearest_cell(0.0, 1.5) == (2, 0)
    # the outer edges: inside on the south and west edges' inner side, off the grid just beyond
    assert f.nearest_cell(-1.0, -1.5) == (3, 0)
    assert f.nearest_cell(-1.0 - 1e-9, 0.0) == (3, -1)
    assert not f.inside(*f.nearest(np.array([-1.0 - 1e-9]), np.array([0.0])))[0]
    assert f.inside(np.array([0, 3]), np.array([0, 5])).all()
    assert not f.inside(np.array([-1, 4, 0]), np.array([0, 0, 6])).any()


def test_nearest_cell_is_exact_far_off_the_grid():
    """Python ints, so a point 1e300 m away gives its (huge) cell instead of an int64 overflow."""
    f = GridFrame.metric((10, 10), (1.0, 1.0))
    r, c = f.nearest_cell(1e300, -1e300)
    assert isinstance(r, int) and isinstance(c, int)
    assert c == math.floor(1e300 + 0.5) and r == 9 - math.floor(-1e300 + 0.5)
    assert f.nearest_cell(-3.7, 12.2) == (9 - 12, -4)  # negative coordinates round down, not towards zero


def test_terrain_frames_follow_its_transform():
    z = np.arange(12.0).reshape(3, 4)
    t = offroad.Terrain(z, (10.0, 20.0), transform=Affine(10.0, 0, 500.0, 0, -20.0, 900.0))
    assert t.frame == GridFrame(3, 4, 10.0, 20.0, 505.0, 890.0)
    x, y = t.xy_of(2, 3)
    assert (float(x), float(y)) == (535.0, 850.0)
    assert t.frame.nearest_cell(535.0, 850.0) == (2, 3) == t.cell_of(535.0, 850.0)
