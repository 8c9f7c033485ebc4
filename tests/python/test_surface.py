"""Terrain surfaces z = f(x, y) (offroad.Surface): the spline through a real DEM, analytic surfaces, bad input.

The independent oracle is SciPy's ``RectBivariateSpline(kx=3, ky=3, s=0)``:
with s = 0 FITPACK puts the interior knots at the data points except the second
and the second-to-last, which is the not-a-knot cubic spline along each axis,
the same function offroad interpolates with. So the two agree everywhere,
edges included, and differ only by the rounding of two different solvers
(FITPACK's Givens QR, offroad's moment system): observed below 2e-12 on the
real DEM patch, asserted at 1e-9 (elevations ~400 m, derivatives ~1).
"""
from __future__ import annotations

import math
import threading
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.interpolate import RectBivariateSpline

import offroad
from offroad import OffroadError, Surface, Terrain

MINNESOTA = Path(offroad.__file__).parent / "data" / "minnesota_lidar_1m.tif"
KEYS = ("z", "fx", "fy", "fxx", "fxy", "fyy")
# (d/dy order, d/dx order) of each output, for RectBivariateSpline.ev on (y, x)
ORDERS = {"z": (0, 0), "fx": (0, 1), "fy": (1, 0), "fxx": (0, 2), "fxy": (1, 1), "fyy": (2, 0)}


@pytest.fixture(scope="module")
def terrain() -> Terrain:
    return offroad.load_terrain(MINNESOTA)


@pytest.fixture(scope="module")
def surface(terrain) -> Surface:
    return Surface.from_terrain(terrain)


def scipy_spline(z: np.ndarray, dx: float, dy: float, x0: float, y0: float) -> RectBivariateSpline:
    """RectBivariateSpline over (y, x) ascending: the rows reversed, since row 0 is north."""
    rows, cols = z.shape
    xs = x0 + np.arange(cols) * dx
    ys = y0 - np.arange(rows) * dy
    return RectBivariateSpline(ys[::-1], xs, z[::-1], kx=3, ky=3, s=0)


def random_points(s: Surface, n: int, seed: int):
    x_min, y_min, x_max, y_max = s.bounds
    rng = np.random.default_rng(seed)
    x = np.concatenate([[x_min, x_max, x_min, x_max], rng.uniform(x_min, x_max, n)])
    y = np.concatenate([[y_min, y_min, y_max, y_max], rng.uniform(y_min, y_max, n)])
    return x, y


# --- the real DEM -----------------------------------------------------------------------------

def test_from_terrain_passes_through_every_cell_in_the_metric_frame(terrain, surface):
    rows, cols = terrain.shape
    dx, dy = terrain.cell_size
    assert surface.kind == "grid"
    assert surface.shape == (rows, cols)
    assert surface.cell_size == (dx, dy)
    assert surface.origin == (0.0, (rows - 1) * dy)
    assert surface.bounds == (0.0, 0.0, (cols - 1) * dx, (rows - 1) * dy)
    r, c = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    x, y = terrain.metric_xy_of(r, c)
    z = surface(x, y)
    assert z.shape == (rows, cols)
    np.testing.assert_allclose(z, terrain.elevation, rtol=1e-12, atol=0)


def test_from_grid_in_map_coordinates_matches_terrain_xy_of(terrain):
    s = Surface.from_grid(terrain.elevation, terrain.cell_size, terrain.origin)  # UTM metres
    rng = np.random.default_rng(3)
    r = rng.integers(0, terrain.shape[0], 500)
    c = rng.integers(0, terrain.shape[1], 500)
    x, y = terrain.xy_of(r, c)
    np.testing.assert_allclose(s(x, y), terrain.elevation[r, c], rtol=1e-12, atol=0)
    # the same surface as the metric frame, shifted
    m = Surface.from_terrain(terrain)
    xm, ym = terrain.metric_xy_of(r + 0.3, c + 0.6)
    xg, yg = terrain.xy_of(r + 0.3, c + 0.6)
    keep = m.contains(xm, ym)
    np.testing.assert_allclose(s(xg[keep], yg[keep]), m(xm[keep], ym[keep]), rtol=1e-12)


@pytest.mark.parametrize("window,cell,origin", [
    ((slice(100, 140), slice(200, 250)), (1.0, 1.0), (0.0, 39.0)),
    ((slice(0, 25), slice(370, 400)), (2.5, 1.5), (1000.0, 5000.0)),  # a corner of the DEM, uneven cells
    ((slice(300, 304), slice(10, 60)), (1.0, 1.0), (-20.0, 3.0)),    # 4 rows: one cubic along y
])
def test_matches_scipy_rect_bivariate_spline_everywhere(terrain, window, cell, origin):
    z = terrain.elevation[window]
    s = Surface.from_grid(z, cell, origin)
    ref = scipy_spline(z, *cell, *origin)
    x, y = random_points(s, 5000, 1)
    got = s.eval(x, y)
    for key in KEYS:
        np.testing.assert_allclose(got[key], ref.ev(y, x, *ORDERS[key]), rtol=0, atol=1e-9, err_msg=key)


@given(rows=st.integers(4, 12), cols=st.integers(4, 12), dx=st.floats(0.25, 30.0), dy=st.floats(0.25, 30.0),
       seed=st.integers(0, 2**32 - 1))
def test_random_grids_match_scipy(rows, cols, dx, dy, seed):
    rng = np.random.default_rng(seed)
    z = 300.0 + np.cumsum(rng.normal(0.0, 1.0, (rows, cols)), axis=1)
    s = Surface.from_grid(z, (dx, dy), (10.0, 20.0))
    ref = scipy_spline(z, dx, dy, 10.0, 20.0)
    x, y = random_points(s, 200, seed % 1000)
    got = s.eval(x, y)
    for key in KEYS:
        scale = 1.0 / min(dx, dy) ** sum(ORDERS[key])
        np.testing.assert_allclose(got[key], ref.ev(y, x, *ORDERS[key]), rtol=0, atol=1e-9 * max(1.0, scale),
                                   err_msg=key)


def test_curvature_at_cell_centres_obeys_the_spline_equations(terrain, surface):
    """Along a row of knots the surface is the 1-D spline of that row, so at the cell centres
    fxx[c-1] + 4 fxx[c] + fxx[c+1] = 6 (z[c-1] - 2 z[c] + z[c+1]) / dx^2 exactly (and likewise fyy along
    columns): the curvature the vehicle model reads is tied to the DEM's second differences, not invented."""
    z = terrain.elevation
    rows, cols = z.shape
    dx, dy = terrain.cell_size
    r, c = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    x, y = terrain.metric_xy_of(r, c)
    fxx, _, fyy = surface.hessian(x, y)
    lhs_x = fxx[:, :-2] + 4 * fxx[:, 1:-1] + fxx[:, 2:]
    rhs_x = 6 * (z[:, :-2] - 2 * z[:, 1:-1] + z[:, 2:]) / dx**2
    np.testing.assert_allclose(lhs_x, rhs_x, rtol=0, atol=1e-9)
    lhs_y = fyy[:-2] + 4 * fyy[1:-1] + fyy[2:]
    rhs_y = 6 * (z[:-2] - 2 * z[1:-1] + z[2:]) / dy**2
    np.testing.assert_allclose(lhs_y, rhs_y, rtol=0, atol=1e-9)
    # and at the ends, not-a-knot: the curvature is linear over the first and the last two intervals
    np.testing.assert_allclose(fxx[:, 0] - 2 * fxx[:, 1] + fxx[:, 2], 0.0, atol=1e-9)
    np.testing.assert_allclose(fyy[-1] - 2 * fyy[-2] + fyy[-3], 0.0, atol=1e-9)


# --- scalars, arrays, broadcasting ---------------------------------------------------------------

@pytest.mark.parametrize("make", [
    lambda t: Surface.from_terrain(t),
    lambda t: Surface.plane(3.0, 0.05, -0.02),
    lambda t: Surface.quadric(100.0, -0.001, -0.002, 0.0005, 0.1, 0.0),
    lambda t: Surface.hills(2.0, 40.0, 60.0, 0.3, 1.1, z0=250.0),
    lambda t: Surface.gaussian(8.0, 12.0, x0=100.0, y0=200.0, z0=380.0),
])
def test_vectorised_equals_scalar(terrain, make):
    s = make(terrain)
    x, y = random_points(Surface.from_terrain(terrain), 300, 5)
    many = s.eval(x, y)
    gx, gy = s.gradient(x, y)
    hxx, hxy, hyy = s.hessian(x, y)
    for k in range(x.size):
        one = s.eval(float(x[k]), float(y[k]))
        assert all(isinstance(one[key], float) for key in KEYS)
        for key in KEYS:
            assert many[key][k] == one[key], key  # the same C++ code: bit for bit
        assert s(float(x[k]), float(y[k])) == one["z"]
    np.testing.assert_array_equal(s.z(x, y), many["z"])
    np.testing.assert_array_equal(s(x, y), many["z"])
    for a, key in ((gx, "fx"), (gy, "fy"), (hxx, "fxx"), (hxy, "fxy"), (hyy, "fyy")):
        np.testing.assert_array_equal(a, many[key])


def test_broadcasting_and_argument_types(surface):
    x = np.array([[1.0], [2.0], [3.0]])
    y = np.array([[5.0, 6.0, 7.0, 8.0]])
    z = surface(x, y)
    assert z.shape == (3, 4) and z.dtype == np.float64
    assert z[2, 1] == surface(3.0, 6.0)
    assert surface(x, 5.0).shape == (3, 1)
    assert surface([1.0, 2.0], [5.0, 6.0]).shape == (2,)
    assert isinstance(surface(np.float32(1.5), np.array(2.5)), float)  # 0-d arrays and NumPy scalars give floats
    assert isinstance(surface(2, 3), float)
    assert surface(np.array([2, 3], dtype=np.int32), 4).tolist() == [surface(2.0, 4.0), surface(3.0, 4.0)]
    assert surface(np.empty((0, 2)), 1.0).shape == (0, 2)
    non_contiguous = np.arange(20.0).reshape(4, 5)[:, ::2]
    np.testing.assert_array_equal(surface(non_contiguous, 3.0), surface(np.ascontiguousarray(non_contiguous), 3.0))
    fx, fy = surface.gradient(4.0, 5.0)
    assert isinstance(fx, float) and isinstance(fy, float)


def test_large_arrays_from_two_threads(surface):
    """Large arrays run without the GIL; concurrent evaluations give the serial results."""
    x, y = random_points(surface, 200_000, 9)
    expected = surface.eval(x, y)
    results = [None, None]

    def run(i):
        results[i] = surface.eval(x, y)

    threads = [threading.Thread(target=run, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for r in results:
        for key in KEYS:
            np.testing.assert_array_equal(r[key], expected[key])


# --- analytic surfaces ------------------------------------------------------------------------------

def test_analytic_formulas_and_derivatives():
    x = np.array([-3.0, 0.0, 2.5, 40.0])
    y = np.array([1.0, -7.0, 0.5, 12.0])
    p = Surface.plane(1.0, 0.1, -0.2).eval(x, y)
    np.testing.assert_allclose(p["z"], 1.0 + 0.1 * x - 0.2 * y, rtol=1e-15)
    np.testing.assert_array_equal(p["fxx"], 0.0)
    q = Surface.quadric(5.0, a=-0.01, b=-0.02, c=0.003, d=0.1, e=0.2).eval(x, y)
    np.testing.assert_allclose(q["z"], 5.0 - 0.01 * x**2 - 0.02 * y**2 + 0.003 * x * y + 0.1 * x + 0.2 * y, rtol=1e-14)
    np.testing.assert_allclose(q["fx"], -0.02 * x + 0.003 * y + 0.1, rtol=1e-14)
    np.testing.assert_array_equal(q["fxx"], -0.02)
    np.testing.assert_array_equal(q["fxy"], 0.003)
    np.testing.assert_array_equal(q["fyy"], -0.04)
    h = Surface.hills(3.0, 40.0, 60.0, phase_x=0.5, phase_y=-0.25, z0=2.0).eval(x, y)
    u, v = 2 * np.pi * x / 40 + 0.5, 2 * np.pi * y / 60 - 0.25
    np.testing.assert_allclose(h["z"], 2.0 + 3.0 * np.sin(u) * np.sin(v), rtol=1e-14)
    np.testing.assert_allclose(h["fxy"], 3.0 * (2 * np.pi / 40) * (2 * np.pi / 60) * np.cos(u) * np.cos(v), rtol=1e-13)
    g = Surface.gaussian(10.0, 5.0, x0=2.0, y0=1.0, z0=1.0)
    np.testing.assert_allclose(g(x, y), 1.0 + 10.0 * np.exp(-((x - 2) ** 2 + (y - 1) ** 2) / 50.0), rtol=1e-14)
    top = g.eval(2.0, 1.0)
    assert (top["z"], top["fx"], top["fy"], top["fxy"]) == (11.0, 0.0, 0.0, 0.0)
    assert top["fxx"] == pytest.approx(-10.0 / 25.0) and top["fyy"] == pytest.approx(-0.4)


@pytest.mark.parametrize("s", [
    Surface.hills(3.0, 40.0, 60.0, 0.3, 1.1, z0=250.0),
    Surface.gaussian(8.0, 12.0, x0=5.0, y0=-3.0, z0=250.0),
    Surface.quadric(100.0, 0.004, 0.001, -0.0015),
])
def test_analytic_derivatives_against_central_differences(s):
    x, y = np.random.default_rng(2).uniform(-50, 50, (2, 200))
    h = 2e-4  # truncation h^2 f''' / 6 < 1e-10, rounding eps * 260 m / h ~ 3e-10
    e = s.eval(x, y)
    ex, wx, ny, sy = s.eval(x + h, y), s.eval(x - h, y), s.eval(x, y + h), s.eval(x, y - h)
    np.testing.assert_allclose(e["fx"], (ex["z"] - wx["z"]) / (2 * h), rtol=0, atol=1e-8)
    np.testing.assert_allclose(e["fy"], (ny["z"] - sy["z"]) / (2 * h), rtol=0, atol=1e-8)
    np.testing.assert_allclose(e["fxx"], (ex["fx"] - wx["fx"]) / (2 * h), rtol=0, atol=1e-8)
    np.testing.assert_allclose(e["fyy"], (ny["fy"] - sy["fy"]) / (2 * h), rtol=0, atol=1e-8)
    np.testing.assert_allclose(e["fxy"], (ny["fx"] - sy["fx"]) / (2 * h), rtol=0, atol=1e-8)


def test_grid_reproduces_a_quadric_crest_up_to_the_edges():
    """Not-a-knot keeps the curvature right at the edges (natural end conditions would give fxx = 0 there)."""
    crest = Surface.quadric(50.0, a=-0.02, b=-0.01, c=0.005, d=0.3)
    xs, ys = np.arange(0.0, 20.5, 0.5), 30.0 - np.arange(0.0, 15.75, 0.75)
    z = crest(xs[None, :], ys[:, None])
    s = Surface.from_grid(z, (0.5, 0.75), (0.0, 30.0))
    x, y = random_points(s, 2000, 4)
    got, want = s.eval(x, y), crest.eval(x, y)
    for key in KEYS:
        np.testing.assert_allclose(got[key], want[key], rtol=0, atol=1e-10, err_msg=key)


def test_properties_and_repr(surface):
    g = Surface.gaussian(1.0, 4.0, x0=2.0, y0=3.0)
    assert g.kind == "gaussian"
    assert g.bounds == (-math.inf, -math.inf, math.inf, math.inf)
    assert g.shape is None and g.cell_size is None and g.origin is None
    assert g.params == {"z0": 0.0, "height": 1.0, "x0": 2.0, "y0": 3.0, "sigma": 4.0}
    assert repr(g) == "<Surface gaussian z0=0 height=1 x0=2 y0=3 sigma=4>"
    assert Surface.plane().params == {"z0": 0.0, "slope_x": 0.0, "slope_y": 0.0}
    assert Surface.hills(1.0, 2.0, 3.0).kind == "hills"
    assert Surface.quadric(a=1.0).params["a"] == 1.0
    assert repr(surface) == "<Surface grid 400 x 400 cells of 1 x 1 m, x 0..399, y 0..399>"
    assert surface.params == {"dx": 1.0, "dy": 1.0, "x0": 0.0, "y0": 399.0, "rows": 400, "cols": 400}
    assert offroad.Surface is offroad._core.Surface
    assert "Surface" in offroad.__all__


def test_contains(surface):
    assert surface.contains(0.0, 0.0) and surface.contains(399.0, 399.0)
    assert not surface.contains(-1e-9, 10.0)
    assert not surface.contains(10.0, 399.0000001)
    assert not surface.contains(math.nan, 10.0)
    assert not surface.contains(10.0, math.inf)
    inside = surface.contains(np.array([-1.0, 0.0, 200.0, 399.0, 400.0, np.nan]), 5.0)
    assert inside.dtype == np.bool_
    assert inside.tolist() == [False, True, True, True, False, False]
    assert Surface.plane().contains(1e300, -1e300)
    assert not Surface.plane().contains(math.nan, 0.0)


# --- bad input ----------------------------------------------------------------------------------

def test_points_outside_the_grid_name_the_point_and_the_extent(surface):
    with pytest.raises(OffroadError, match=r"point \(400, 5\) is outside the surface: x 0\.\.399, y 0\.\.399 "
                                           r"\(the cell centres of its 400 x 400 grid\); check contains"):
        surface(400.0, 5.0)
    with pytest.raises(ValueError, match=r"point \(x\[1, 0\], y\[1, 0\]\) = \(-0\.5, 7\) is outside the surface"):
        surface.eval(np.array([[1.0], [-0.5]]), 7.0)
    with pytest.raises(OffroadError, match="outside"):
        surface.gradient([1.0, 2.0], [3.0, 1000.0])


@pytest.mark.parametrize("x,y,match", [
    (math.nan, 1.0, r"^x = nan is not a finite coordinate$"),
    (1.0, -math.inf, r"^y = -inf is not a finite coordinate$"),
    ([1.0, math.nan], 1.0, r"^x\[1\] = nan is not a finite coordinate$"),
    (1.0, np.array([[1.0, 2.0], [3.0, np.inf]]), r"^y\[1, 1\] = inf is not a finite coordinate$"),
    ("a", 1.0, r"x must be a number or an array of real numbers \(metres\), got 'a'"),
    (1.0, np.array([True, False]), r"y must be a number or an array of real numbers \(metres\), got an array of dtype bool"),
    (1.0, [1 + 2j], r"y must be .* dtype complex128"),
    ([1.0, 2.0, 3.0], [1.0, 2.0], r"x and y must broadcast to one shape, got shapes \(3,\) and \(2,\)"),
])
def test_bad_coordinates(surface, x, y, match):
    for f in (surface, surface.z, surface.gradient, surface.hessian, surface.eval):
        with pytest.raises(ValueError, match=match):
            f(x, y)


def test_bad_grids_name_the_argument_and_value():
    ok = np.zeros((3, 4))
    with pytest.raises(ValueError, match=r"cell_size dx \(east-west\) must be a finite number > 0 m \(got 0\)"):
        Surface.from_grid(ok, 0.0)
    with pytest.raises(ValueError, match=r"cell_size dy \(north-south\) must be a finite number > 0 m \(got -2\)"):
        Surface.from_grid(ok, (1.0, -2.0))
    with pytest.raises(ValueError, match=r"cell_size dx .* \(got nan\)"):
        Surface.from_grid(ok, (math.nan, 1.0))
    for bad in ("2", True, (1.0,), (1.0, 2.0, 3.0), None, (1.0, "a")):
        with pytest.raises(ValueError, match=r"cell_size must be a number or a pair \(dx, dy\) in metres, got"):
            Surface.from_grid(ok, bad)
    for bad in ((1.0,), "xy", 3.0, (1.0, None)):
        with pytest.raises(ValueError, match=r"origin must be a pair \(x0, y0\)"):
            Surface.from_grid(ok, 1.0, bad)
    with pytest.raises(ValueError, match=r"origin must be a finite map point \(x0, y0\), got \(nan, 0\)"):
        Surface.from_grid(ok, 1.0, (math.nan, 0.0))
    with pytest.raises(ValueError, match=r"elevation must be a 2-D array \(rows, cols\); got a 1-D array of shape \(4,\)"):
        Surface.from_grid(np.zeros(4), 1.0)
    with pytest.raises(ValueError, match=r"at least 2 rows and 2 columns for a surface \(got shape \(1, 4\)\)"):
        Surface.from_grid(np.zeros((1, 4)), 1.0)
    with pytest.raises(ValueError, match=r"elevation must hold real numbers \(metres\), got dtype bool"):
        Surface.from_grid(np.zeros((3, 3), dtype=bool), 1.0)
    with pytest.raises(ValueError, match=r"elevation must hold real numbers"):
        Surface.from_grid([["a", "b"], ["c", "d"]], 1.0)
    z = np.ones((5, 6))
    z[2, 3] = np.nan
    z[4, 0] = np.inf
    with pytest.raises(ValueError, match=r"elevation is nan at cell \(2, 3\) \(2 non-finite cells in all\); a surface "
                                         r"needs a finite elevation at every cell: fill the holes or crop the grid first"):
        Surface.from_grid(z, 1.0)
    assert Surface.from_grid(np.arange(6, dtype=np.int16).reshape(2, 3), 1).z(1.0, -0.5) == pytest.approx(2.5)


def test_bad_analytic_parameters():
    with pytest.raises(ValueError, match=r"^hills wavelength_x must be a finite number > 0, got 0$"):
        Surface.hills(1.0, 0.0, 10.0)
    with pytest.raises(ValueError, match=r"^hills wavelength_y must be a finite number > 0, got -5$"):
        Surface.hills(1.0, 10.0, -5.0)
    with pytest.raises(ValueError, match=r"^gaussian sigma must be a finite number > 0, got -1$"):
        Surface.gaussian(1.0, -1.0)
    with pytest.raises(ValueError, match=r"^plane slope_x must be a finite number, got inf$"):
        Surface.plane(slope_x=math.inf)
    with pytest.raises(ValueError, match=r"^plane z0 must be a real number, got 'a'$"):
        Surface.plane("a")
    with pytest.raises(ValueError, match=r"^quadric c must be a real number, got True$"):
        Surface.quadric(c=True)


def test_from_terrain_refuses_nodata_and_suggests_crop_or_fill(terrain):
    z = terrain.elevation.copy()
    z[10:13, 20:22] = np.nan  # a hole of 6 cells
    holed = Terrain(z, terrain.cell_size, crs=terrain.crs, transform=terrain.transform, source="holed.tif")
    with pytest.raises(OffroadError, match=r"the terrain holed\.tif has 6 of its 400 x 400 cells without an elevation "
                                           r"\(nodata\), the first at cell \(10, 20\); .*crop the terrain .*Terrain\.crop"
                                           r".* or fill the holes first"):
        Surface.from_terrain(holed)
    cropped = holed.crop(rows=(13, 400))
    s = Surface.from_terrain(cropped)
    assert s.shape == (387, 400)
    x, y = cropped.metric_xy_of(0, 21)
    assert s(float(x), float(y)) == pytest.approx(terrain.elevation[13, 21], rel=1e-12)
    with pytest.raises(ValueError, match=r"terrain must be an offroad\.Terrain .*got <class 'numpy\.ndarray'>"):
        Surface.from_terrain(terrain.elevation)
