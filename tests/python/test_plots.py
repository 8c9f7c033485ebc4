"""Figures on every input: flat, tiny, all-blocked, nodata, unreachable goals, one-cell routes, short and long
trajectories, tall and wide grids, and huge grids (downsampled for display, no full-size copies).

Each figure is drawn and saved; where it can be checked, what is drawn is checked too: the extent of the axes
is the full grid's, the arrays handed to imshow are bounded, titles say what the data says, and no two labels
overlap or leave the figure.
"""
from __future__ import annotations

import math
from types import SimpleNamespace

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import offroad  # noqa: E402
from offroad import DRY_SLOPE_LIMIT, TPSMConfig, Terrain, drive, plan_local_path, plots, simulate, solve_grid  # noqa: E402
from offroad.local_path import terrain_surface  # noqa: E402
from offroad.terrain import OBSTACLE_REASONS  # noqa: E402

# --------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------


def hills(rows, cols, amp=5.0):
    y, x = np.mgrid[0:rows, 0:cols]
    return amp * np.sin(x / 7.0) * np.cos(y / 9.0) + 0.02 * x


def _terrains():
    part = hills(40, 40)
    return {
        "flat": Terrain(np.full((20, 30), 5.0), 1.0),
        "1x1": Terrain(np.ones((1, 1)), 1.0),
        "1x2": Terrain(np.array([[1.0, 2.0]]), 1.0),
        "2x1": Terrain(np.array([[1.0], [2.0]]), 1.0),
        "2x2": Terrain(np.array([[0.0, 0.05], [0.02, 0.08]]), 1.0),
        "3x3": Terrain(np.arange(9.0).reshape(3, 3) * 0.05, 1.0),
        "all_blocked": Terrain(hills(12, 12), 1.0, obstacles=np.ones((12, 12), bool)),
        "all_nan": Terrain(np.full((10, 10), np.nan), 1.0),
        "part_nan": Terrain(np.where(part > 3, np.nan, part), 1.0),
        "tall": Terrain(hills(300, 20), 10.0),
        "wide": Terrain(hills(20, 300), 10.0),
    }


TERRAINS = _terrains()


def grid_extent(terrain, scale):
    rows, cols = terrain.shape
    dx, dy = terrain.cell_size
    return np.array([-dx / 2, (cols - 0.5) * dx, -dy / 2, (rows - 0.5) * dy]) * scale


def scale_of(terrain):
    rows, cols = terrain.shape
    dx, dy = terrain.cell_size
    return 1e-3 if max(cols * dx, rows * dy) >= 2000 else 1.0


def texts(fig):
    """(axes index, kind, bbox) of the drawn texts: titles, axis labels, and tick labels of 2-D axes."""
    if not hasattr(fig.canvas, "get_renderer"):  # a Figure made outside pyplot
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        FigureCanvasAgg(fig)
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    out = []
    if fig._suptitle is not None and fig._suptitle.get_text():
        out.append((-1, "suptitle", fig._suptitle.get_window_extent(r)))
    for i, ax in enumerate(fig.axes):
        if not ax.axison:  # an empty slot of a grid of frames
            continue
        three_d = hasattr(ax, "zaxis")
        for a in [ax.xaxis, ax.yaxis] + ([ax.zaxis] if three_d else []):
            if a.label.get_visible() and a.label.get_text():
                out.append((i, f"{a.axis_name}label", a.label.get_window_extent(r)))
            if three_d:  # mplot3d places its tick labels while drawing; their extents are not reliable
                continue
            lo, hi = sorted(a.get_view_interval())
            eps = 1e-9 * (hi - lo)
            for loc, t in zip(a.get_majorticklocs(), a.get_majorticklabels()):
                if lo - eps <= loc <= hi + eps and t.get_visible() and t.get_text():
                    out.append((i, f"{a.axis_name}tick {t.get_text()}", t.get_window_extent(r)))
        if ax.title.get_text():
            out.append((i, "title", ax.title.get_window_extent(r)))
    return out


def assert_labels_clear(fig):
    """No two texts overlap (touching within a pixel counts), and none leaves the figure."""
    ts = texts(fig)
    w, h = fig.canvas.get_width_height()
    for i, kind, b in ts:
        assert b.x0 >= -1 and b.y0 >= -1 and b.x1 <= w + 1 and b.y1 <= h + 1, f"axes {i} {kind} is clipped: {b}"
    for m in range(len(ts)):
        for n in range(m + 1, len(ts)):
            a, b = ts[m][2], ts[n][2]
            if min(a.x1, b.x1) - max(a.x0, b.x0) > -1 and min(a.y1, b.y1) - max(a.y0, b.y0) > -1:
                raise AssertionError(f"axes {ts[m][0]} {ts[m][1]} overlaps axes {ts[n][0]} {ts[n][1]}")


def save(fig, tmp_path, name="fig.png"):
    fig = fig if hasattr(fig, "savefig") else fig.figure
    p = tmp_path / name
    plots.save_figure(fig, p, dpi=40)
    plt.close(fig)
    data = p.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 1000
    return p


def images(fig):
    return [im for ax in fig.axes for im in ax.get_images()]


def solution_for(terrain, goal=(0, 0)):
    """A solve of the terrain, or (where the planner refuses it: all blocked, no elevation) the goal alone."""
    try:
        return solve_grid(terrain, goal, slope_limit=DRY_SLOPE_LIMIT, weights=(0.5, 0.5))
    except (ValueError, offroad.OffroadError):
        v = np.full(terrain.shape, np.inf)
        v[goal] = 0.0
        return SimpleNamespace(values=v, goal=goal, slope_limit=DRY_SLOPE_LIMIT)


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


# --------------------------------------------------------------------------------------
# downsample
# --------------------------------------------------------------------------------------

def reference_blocks(a, f, reduce):
    rows, cols = a.shape
    out = np.empty((-(-rows // f), -(-cols // f)), dtype=float)
    for i in range(out.shape[0]):  # the reference loops over blocks: fine on these small arrays
        for j in range(out.shape[1]):
            out[i, j] = reduce(a[i * f:(i + 1) * f, j * f:(j + 1) * f])
    return out


def _mean_finite(b):
    v = b[np.isfinite(b)]
    return v.mean() if v.size else np.nan


def _display_code(b):
    """A block of obstacle codes as a map draws it: blocked when at least half its cells are, its most common code
    (a tie: the lower code)."""
    nz = b[b != 0]
    if 2 * nz.size < b.size:
        return 0
    codes, counts = np.unique(nz, return_counts=True)
    return codes[np.argmax(counts)]  # argmax takes the first of equal counts: the lower code


@pytest.mark.parametrize("shape,max_cells", [((23, 37), 40), ((50, 9), 20), ((7, 300), 30), ((64, 64), 64)])
def test_downsample_matches_a_block_reference(shape, max_cells):
    rng = np.random.default_rng(sum(shape))
    z = rng.normal(size=shape) * 10
    z[rng.random(shape) < 0.2] = np.nan
    z[:3, :3] = np.nan  # a whole block of nodata
    d = plots.downsample(z, max_cells, "mean")
    f = d.step[0]
    assert d.step == (f, f) and d.data.size <= max_cells
    assert d.data.shape == (math.ceil(shape[0] / f), math.ceil(shape[1] / f))
    np.testing.assert_allclose(d.data, reference_blocks(z, f, _mean_finite), rtol=1e-12, equal_nan=True)
    np.testing.assert_array_equal(plots.downsample(z, max_cells, "min").data,
                                  reference_blocks(z, f, lambda b: np.nan if np.isnan(b).all() else np.nanmin(b)))
    np.testing.assert_array_equal(plots.downsample(z, max_cells, "max").data,
                                  reference_blocks(z, f, lambda b: np.nan if np.isnan(b).all() else np.nanmax(b)))
    seen = set()
    for p_free in (0.5, 0.3):  # about half the cells blocked (both sides of the rule), and most of them
        codes = rng.choice(np.array([0, 2, 4, 7], np.uint8), size=shape, p=[p_free] + [(1 - p_free) / 3] * 3)
        dc = plots.downsample(codes, max_cells, "code")
        assert dc.data.dtype == np.uint8
        ref = reference_blocks(codes, f, _display_code)
        np.testing.assert_array_equal(dc.data, ref)
        seen |= set(np.unique(ref))
        # a mask: blocked where at least half the block is
        np.testing.assert_array_equal(plots.downsample(codes != 0, max_cells, "code").data, ref != 0)
    assert seen == {0, 2, 4, 7}
    np.testing.assert_array_equal(plots.downsample(codes, max_cells, "max").data, reference_blocks(codes, f, np.max))
    with pytest.raises(ValueError, match="how must be"):  # 'nearest' had no caller: gone
        plots.downsample(codes, max_cells, "nearest")
    with pytest.raises(ValueError, match="uint8"):
        plots.downsample(codes.astype(np.int64), max_cells, "code")
    # a finer grid of the same numbers keeps the mean of the whole (no NaN): block means of equal blocks
    v = np.arange(64.0).reshape(8, 8)
    np.testing.assert_array_equal(plots.downsample(v, 4, "mean").data,
                                  [[v[:4, :4].mean(), v[:4, 4:].mean()], [v[4:, :4].mean(), v[4:, 4:].mean()]])


def test_downsample_small_arrays_are_not_copied_and_the_extent_is_the_grids():
    z = np.arange(12.0).reshape(3, 4)
    t = Terrain(z, (2.0, 3.0))
    d = plots.downsample(z)
    assert d.data is z and d.step == (1, 1) and not d.downsampled
    np.testing.assert_array_equal(d.extent(t), [-1.0, 7.0, -1.5, 7.5])
    np.testing.assert_array_equal(plots.grid_extent(t), [-1.0, 7.0, -1.5, 7.5])
    x, y = d.centres(t)
    np.testing.assert_array_equal(x, [0, 2, 4, 6])
    np.testing.assert_array_equal(y, [6, 3, 0])
    # the cell centres are the terrain's own (metric_xy_of)
    np.testing.assert_array_equal(x, t.metric_xy_of(0, np.arange(4))[0])
    np.testing.assert_array_equal(y, t.metric_xy_of(np.arange(3), 0)[1])
    # a window of the grid: rows 1.., cols 2..
    np.testing.assert_array_equal(plots.downsample(z[1:, 2:]).extent(t, offset=(1, 2)), [3.0, 7.0, -1.5, 4.5])
    # 10 x 7 cells in blocks of 3: 4 x 3 blocks reach past the grid by less than one block
    big = plots.downsample(np.zeros((10, 7)), step=3)
    t = Terrain(np.zeros((10, 7)), 1.0)
    assert big.data.shape == (4, 3)
    left, right, bottom, top = big.extent(t)
    assert (left, top) == (-0.5, 9.5) and 6.5 <= right < 6.5 + 3 and -0.5 - 3 < bottom <= -0.5
    x, y = big.centres(t)
    np.testing.assert_array_equal(x, [1, 4, 6])  # the last block holds column 6 alone
    np.testing.assert_array_equal(y, [8, 5, 2, 0])
    with pytest.raises(ValueError, match="how must be"):
        plots.downsample(z, how="median")
    with pytest.raises(ValueError, match="2-D"):
        plots.downsample(np.zeros(5))


def test_downsample_a_huge_grid_without_copying_it(tmp_path):
    n = 16000
    z = np.broadcast_to(np.linspace(0.0, 100.0, n)[None, :], (n, n))  # 2 GB of float64 that takes no memory
    d = plots.downsample(z)
    assert d.data.size <= plots.MAX_PLOT_CELLS and d.step[0] == 16 and d.data.shape == (1000, 1000)
    np.testing.assert_allclose(d.data[0, :3], [np.linspace(0, 100, n)[16 * k:16 * k + 16].mean() for k in range(3)])
    mm = np.lib.format.open_memmap(tmp_path / "z.npy", mode="w+", dtype=np.float32, shape=(3000, 5000))
    mm[:] = 1.0
    mm[:, 4000:] = np.nan
    d = plots.downsample(mm, 100_000, "mean")
    assert d.data.size <= 100_000
    assert np.isnan(d.data[:, -1]).all() and np.all(d.data[:, 0] == 1.0)


# --------------------------------------------------------------------------------------
# maps on every input
# --------------------------------------------------------------------------------------

MAPS = ["terrain", "routes", "values", "obstacles"]
LABEL_CHECKS = ("1x2", "flat", "part_nan", "tall", "wide")


def draw_map(kind, terrain):
    rows, cols = terrain.shape
    goal, start = (0, 0), (rows - 1, cols - 1)
    if kind == "terrain":
        return plots.plot_terrain(terrain)
    if kind == "obstacles":
        return plots.plot_obstacles(terrain)
    sol = solution_for(terrain, goal)
    if kind == "values":
        return plots.plot_values(terrain, sol, start=start)
    route = sol.route(start) if hasattr(sol, "route") else SimpleNamespace(reachable=False)
    one = sol.route(goal) if hasattr(sol, "route") else None
    items = [{"name": "red", "condition": "dry", "route": route}]
    if one is not None:
        items.append({"name": "blue", "condition": "wet", "route": one})
    return plots.plot_routes(terrain, items, start, {"red": goal, "blue": goal})


@pytest.mark.parametrize("name", list(TERRAINS))
@pytest.mark.parametrize("kind", MAPS)
def test_every_map_draws_every_terrain(kind, name, tmp_path):
    terrain = TERRAINS[name]
    fig = draw_map(kind, terrain)
    s = scale_of(terrain)
    ext = grid_extent(terrain, s)
    maps = [ax for ax in fig.axes if not hasattr(ax, "zaxis") and ax.get_xlabel().startswith("x (")]
    assert len(maps) == 1 and (maps[0].get_images() or name == "all_nan"), "no map drawn"
    for ax in maps:  # the whole grid, exactly
        np.testing.assert_allclose([*ax.get_xlim(), *ax.get_ylim()], ext, rtol=1e-12, atol=1e-12)
    for im in images(fig):  # small grids are drawn cell for cell: the image covers the grid exactly
        np.testing.assert_allclose(im.get_extent(), ext, rtol=1e-12, atol=1e-12)
        assert im.get_array().shape[:2] == terrain.shape
    if name in LABEL_CHECKS:  # the text layout (a draw of its own) on the shapes that strain it
        assert_labels_clear(fig)
    save(fig, tmp_path)


def test_the_former_failures_draw(tmp_path):
    # a constant tile failed in the contours ("Contour levels must be increasing"), a 1 x 2 raster with a TypeError
    fig = plots.plot_terrain(TERRAINS["flat"])
    assert "relief 0 m" in fig._suptitle.get_text()
    assert not fig.axes[1].collections  # no contour lines on a flat map
    save(fig, tmp_path, "flat.png")
    fig = plots.plot_terrain(TERRAINS["1x2"])
    assert "1 x 2 cells" in fig._suptitle.get_text() and "relief 1 m" in fig._suptitle.get_text()
    assert len(fig.axes[0].collections) == 1  # the surface, a strip between the cell edges
    save(fig, tmp_path, "1x2.png")


def test_titles_and_notes_say_what_the_data_says():
    fig = plots.plot_terrain(TERRAINS["part_nan"])
    frac = np.isnan(TERRAINS["part_nan"].elevation).mean()
    assert f"{100 * frac:.1f}% nodata" in fig._suptitle.get_text() and plots.empty_note(fig) is None
    fig = plots.plot_terrain(TERRAINS["all_nan"])
    assert "no elevation data" in fig._suptitle.get_text()
    assert plots.empty_note(fig) == "no elevation data: all 100 cells (10 x 10) are nodata"
    fig = plots.plot_obstacles(TERRAINS["flat"])
    assert plots.empty_note(fig) == plots.obstacles_note(TERRAINS["flat"]) == \
        "no obstacle cells: all 600 cells (20 x 30) are free"
    assert plots.empty_note(fig.axes[0]) == plots.empty_note(fig)  # an Axes will do
    assert plots.obstacles_note(TERRAINS["1x1"]) == "no obstacle cells: the one cell is free"
    fig = plots.plot_obstacles(TERRAINS["all_blocked"])
    assert plots.empty_note(fig) is None and plots.obstacles_note(TERRAINS["all_blocked"]) is None
    labels = [t.get_text() for t in fig.legends[0].get_texts()] if fig.legends else \
        [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert labels == ["user: 144 cells", "free: 0%"]
    fig = plots.plot_obstacles(TERRAINS["part_nan"])
    n = int(np.isnan(TERRAINS["part_nan"].elevation).sum())
    assert [t.get_text() for t in fig.axes[0].get_legend().get_texts()][0] == f"nodata: {n} cells"
    # a goal that nothing reaches
    t = TERRAINS["3x3"]
    v = np.full(t.shape, np.inf)
    v[1, 1] = 0.0
    fig = plots.plot_values(t, SimpleNamespace(values=v, goal=(1, 1), slope_limit=DRY_SLOPE_LIMIT))
    assert "no other cell reaches the goal" in fig._suptitle.get_text()
    assert len(images(fig)) == 1  # the grey map only: no colour scale for nothing
    # everything reaches: a log scale over the values, the share counted
    sol = solution_for(TERRAINS["flat"])
    fig = plots.plot_values(TERRAINS["flat"], sol)
    assert "100% of cells reach the goal" in fig._suptitle.get_text() and len(images(fig)) == 2
    norm = images(fig)[1].norm
    finite = sol.values[np.isfinite(sol.values) & (sol.values > 0)]
    assert norm.vmin == pytest.approx(finite.min()) and norm.vmax == pytest.approx(finite.max())
    # no slope limit
    fig = plots.plot_values(t, SimpleNamespace(values=v, goal=(1, 1), slope_limit=math.inf))
    assert "no slope limit" in fig._suptitle.get_text()


def test_a_route_of_one_cell_is_a_dot():
    t = TERRAINS["3x3"]
    sol = solution_for(t, (1, 1))
    r = sol.route((1, 1))
    assert r.reachable and len(r.cells) == 1
    fig = plots.plot_routes(t, [{"name": "red", "condition": "dry", "route": r}], (1, 1), {"red": (1, 1)})
    line = next(line for line in fig.axes[0].get_lines() if line.get_label().startswith("red dry"))
    assert line.get_marker() == "o" and line.get_xdata().tolist() == [1.0]


def test_routes_on_a_given_axes_keep_their_title_there():
    fig, ax = plt.subplots()
    out = plots.plot_routes(TERRAINS["tall"], [], (0, 0), {"red": (5, 5)}, ax=ax, title="mine")
    assert out is fig and ax.get_title() == "mine" and ax.get_legend() is not None


# --------------------------------------------------------------------------------------
# huge grids
# --------------------------------------------------------------------------------------

def huge_terrain(n, folder, cell=2.0):
    """An n x n terrain over a read-only memmap of its elevation (shared, not copied): hills along x, a band of water."""
    path = folder / f"z{n}.npy"
    mm = np.lib.format.open_memmap(path, mode="w+", dtype=np.float64, shape=(n, n))
    row = 50.0 * np.sin(np.linspace(0.0, 60.0, n))
    for r0 in range(0, n, 1024):
        mm[r0:r0 + 1024] = row
    mm.flush()
    del mm
    z = np.load(path, mmap_mode="r")
    band = np.zeros(n, np.uint8)
    band[n // 3:n // 3 + n // 50] = 2
    t = Terrain(z, cell, obstacles=np.broadcast_to(band[None, :], (n, n)))
    assert np.shares_memory(t.elevation, z)  # a read-only array is kept, not copied
    return t


@pytest.fixture(scope="module")
def huge_terrains(tmp_path_factory):
    """huge_terrain(n), made once per n for the module."""
    made = {}

    def make(n):
        if n not in made:
            made[n] = huge_terrain(n, tmp_path_factory.mktemp("huge"))
        return made[n]

    yield make
    made.clear()


#: The huge-grid test scaled down: the same blocks of 16 x 16 (terrain) and 8 x 8 cells as 16000 and 8000 cells a
#: side under MAX_PLOT_CELLS, on memmaps of 4000 and 2000 cells a side (128 and 32 MB on disk) with max_cells / 16.
HUGE_SCALE = 4
HUGE_MAX_CELLS = plots.MAX_PLOT_CELLS // HUGE_SCALE ** 2


@pytest.mark.parametrize("kind", MAPS)
def test_a_huge_grid_is_drawn_from_a_bounded_raster(kind, huge_terrains, tmp_path):
    n = (16000 if kind == "terrain" else 8000) // HUGE_SCALE  # a read-only memmap: not in memory
    t = huge_terrains(n)
    cap = dict(max_cells=HUGE_MAX_CELLS)
    if kind == "values":
        v = np.broadcast_to(np.linspace(0.0, 1e4, n)[None, :], (n, n))
        fig = plots.plot_values(t, SimpleNamespace(values=v, goal=(0, 0), slope_limit=DRY_SLOPE_LIMIT), **cap)
    elif kind == "routes":
        k = np.arange(0, n, 97)
        r = SimpleNamespace(reachable=True, cells=np.column_stack([k, k]), length_m=45e3, max_slope_deg=3.0)
        fig = plots.plot_routes(t, [{"name": "red", "condition": "dry", "route": r}], (0, 0), {"red": (n - 1, n - 1)},
                                **cap)
    elif kind == "terrain":
        fig = plots.plot_terrain(t, **cap)
    else:
        fig = plots.plot_obstacles(t, **cap)
    ext = grid_extent(t, 1e-3)
    ims = images(fig)
    assert ims
    side = 1000 // HUGE_SCALE
    for im in ims:
        a = im.get_array()
        assert a.shape[0] * a.shape[1] <= HUGE_MAX_CELLS
        assert a.shape[:2] == (side, side)  # blocks of 16 x 16 or 8 x 8 cells
        left, right, bottom, top = im.get_extent()  # the blocks cover the grid, to the cell
        assert (left, top) == pytest.approx((ext[0], ext[3])) and right == pytest.approx(ext[1])
        assert bottom == pytest.approx(ext[2])
    for ax in fig.axes:
        if ax.get_images():
            np.testing.assert_allclose([*ax.get_xlim(), *ax.get_ylim()], ext, rtol=1e-12)
    if kind == "obstacles":
        text = [x.get_text() for x in fig.axes[0].get_legend().get_texts()]
        assert text[0] == f"water: {(n // 50) * n:,} cells".replace(",", "\u2009")
    if kind == "terrain":
        assert f"{n} x {n} cells" in fig._suptitle.get_text() and "relief 100 m" in fig._suptitle.get_text()
        assert "16 x 16 cell blocks" in fig.axes[1].get_title()
    if kind == "values":
        assert "16" not in fig._suptitle.get_text() and "8 x 8 cell blocks" in fig._suptitle.get_text()
    save(fig, tmp_path)


# --------------------------------------------------------------------------------------
# local path, speed, tracking
# --------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def short_trajectory():
    return plan_local_path([(0.0, 0.0), (0.01, 0.0)], TPSMConfig(v0=1.0))


@pytest.fixture(scope="module")
def long_trajectory():
    rng = np.random.default_rng(3)
    return plan_local_path(np.cumsum(rng.normal(0, 20, (1500, 2)), axis=0), TPSMConfig(v0=3.0, rho=2.0))


def test_local_path_and_speed_of_a_very_short_trajectory(short_trajectory, tmp_path):
    ax = plots.plot_local_path(short_trajectory)
    assert ax.get_title() == "Local path: 0.01 m, 1 piece"
    assert_labels_clear(ax.figure)
    save(ax, tmp_path, "lp.png")
    for against in ("s", "t"):
        ax = plots.plot_speed_profile(short_trajectory, against=against)
        cv = next(line for line in ax.get_lines() if line.get_label() == "CV")
        assert np.allclose(cv.get_ydata(), 1.0)
        save(ax, tmp_path, f"speed_{against}.png")


def test_a_long_path_is_a_few_lines_not_thousands(long_trajectory, tmp_path):
    tr = long_trajectory
    assert len(tr.pieces) > 2000
    ax = plots.plot_local_path(tr)
    assert len(ax.get_lines()) <= 6  # legs, waypoints, lines, arcs, breakpoints (no circles for so many arcs)
    assert sum(len(line.get_xdata()) for line in ax.get_lines()) < 260_000
    assert not ax.texts  # no labels on so many pieces
    save(ax, tmp_path, "lp.png")
    ax = plots.plot_speed_profile(tr)
    assert len(ax.get_lines()) <= 4 and not ax.texts and not ax.collections  # too many joints to draw
    save(ax, tmp_path, "speed.png")


@pytest.fixture(scope="module")
def flat_runs():
    surface = terrain_surface(Terrain(np.zeros((50, 50)), 1.0))
    short = simulate(plan_local_path([(10, 10), (10.02, 10)], TPSMConfig(v0=1.0)), surface)
    square = simulate(plan_local_path([(2, 2), (47, 2), (47, 47), (2, 47)], TPSMConfig(v0=2.0, rho=3.0)), surface,
                      initial_offset=(0.3, 0.0))
    return short, square


def test_tracking_and_3d_path_of_short_and_flat_runs(flat_runs, tmp_path):
    for k, run in enumerate(flat_runs):
        fig = plots.plot_tracking(run)
        assert len(fig.axes) == 3 and len(fig.axes[0].get_lines()[0].get_xdata()) == len(run.t)
        if k:
            assert_labels_clear(fig)
        save(fig, tmp_path, f"tracking{k}.png")
        fig = plots.plot_path_3d(run)
        ax = fig.axes[0]
        lo, hi = ax.get_zlim()
        span = max(np.ptp(ax.get_xlim()), np.ptp(ax.get_ylim()))
        assert hi - lo >= 0.04 * span  # flat ground: the path lies on it, not high over it
        if k:
            assert_labels_clear(fig)
        save(fig, tmp_path, f"path3d{k}.png")


def test_the_3d_path_shows_the_whole_surface_it_draws(tmp_path):
    terrain = Terrain(hills(30, 30, amp=3.0), 1.0)
    surface = terrain_surface(terrain)
    run = simulate(plan_local_path([(1, 1), (28, 2), (28, 28)], TPSMConfig(v0=2.0, rho=3.0)), surface)
    fig = plots.plot_path_3d(run, margin=5.0)  # the window is the whole terrain: 60 x 60 samples of its bounds
    bx0, by0, bx1, by1 = surface.bounds
    gx, gy = np.meshgrid(np.linspace(bx0, bx1, 60), np.linspace(by0, by1, 60))
    gz = np.asarray(surface(gx, gy))
    lo, hi = fig.axes[0].get_zlim()
    assert lo <= gz.min() and hi >= gz.max()  # a z range fitted to the path alone cut the surface off
    save(fig, tmp_path)


def test_the_3d_z_label_is_clear_of_the_map(tmp_path):
    # like the demo's mountainous DEM: 144 x 240 cells of 71 x 92.5 m, 2000..3200 m (four-digit z ticks)
    t = Terrain(2600.0 + hills(144, 240, amp=600.0), (71.0, 92.5))
    fig = plots.plot_terrain(t, title="mountainous: terrain")
    fig.canvas.draw()
    r = fig.canvas.get_renderer()
    z = fig.axes[0].zaxis.label.get_window_extent(r)
    y = fig.axes[1].yaxis.label.get_window_extent(r)
    assert z.x1 + 5 < y.x0  # it touched the map's y label before
    assert_labels_clear(fig)
    save(fig, tmp_path)


# --------------------------------------------------------------------------------------
# replanning
# --------------------------------------------------------------------------------------

CONFIG = TPSMConfig(v0=2.0, rho=2.0, psi_dot_max=1.0)


@pytest.fixture(scope="module")
def drives():
    """A drive whose goal gets sealed off (many events, a stop), and one that stops before it starts (3 x 3)."""
    ring = np.zeros((20, 20), bool)
    ring[8:13, 8:13] = True
    ring[9:12, 9:12] = False
    sealed = drive(Terrain(np.zeros((20, 20)), 1.0), (2, 2), (10, 10), true_obstacles=ring, sensor_range=5.0,
                   slope_limit=DRY_SLOPE_LIMIT, config=CONFIG, weights=(0.5, 0.5))
    # the middle column is a wall on the map: no route, so the car never moves (it once never moved for a
    # bug: a path ending on the surface's corner was evaluated a rounding error off it)
    wall = np.zeros((3, 3), bool)
    wall[:, 1] = True
    tiny = drive(Terrain(np.zeros((3, 3)), 1.0).with_obstacles(wall), (0, 0), (2, 2),
                 true_obstacles=np.zeros((3, 3), bool),
                 sensor_range=2.0, slope_limit=DRY_SLOPE_LIMIT, config=TPSMConfig(v0=0.5, rho=0.3),
                 weights=(0.5, 0.5))
    return {"sealed": sealed, "tiny": tiny}


def test_replanning_figures_of_a_sealed_goal_and_a_drive_that_never_moves(drives, tmp_path):
    sealed, tiny = drives["sealed"], drives["tiny"]
    assert not sealed.reached and sealed.events[-1].kind == "stop" and len(sealed.events) >= 5
    assert not tiny.reached and len(tiny.path_xy) == 1 and tiny.events[0].trajectory is None
    for name, r in drives.items():
        ax = plots.plot_replanning(r)
        assert ax.get_title().startswith("Replanning: NOT reached")
        assert_labels_clear(ax.figure)
        save(ax, tmp_path, f"{name}_summary.png")
        frames = plots.plot_replanning_frames(r)
        assert len(frames) == len(r.events)
        assert_labels_clear(frames[-1])
        grid = plots.plot_replanning_frames(r, ncols=3)
        assert_labels_clear(grid)  # the frame titles were clipped on a grid
        save(grid, tmp_path, f"{name}_grid.png")
    paths = plots.save_replanning_figures(tiny, tmp_path / "tiny", dpi=30)
    assert [p.name for p in paths] == ["replanning_summary.png", "replanning_event_00.png", "replanning_frames.png"]
    assert all(p.stat().st_size > 1000 for p in paths)
    # what is in them: the figures' sizes at 30 dpi (the grid of one frame has one column), each a picture of its own
    pictures = [plt.imread(p) for p in paths]
    assert [a.shape[:2] for a in pictures] == [(195, 225), (168, 192), (114, 126)]
    for a in pictures:
        assert len(np.unique(a.reshape(-1, a.shape[-1]), axis=0)) > 20  # a drawing, not a blank page
    assert not np.array_equal(pictures[0][:168, :192], pictures[1])
    paths = plots.save_replanning_figures(sealed, tmp_path / "sealed", prefix="s", dpi=20, grid_columns=2)
    assert [p.name for p in paths] == ["s_summary.png"] + [f"s_event_{k:02d}.png" for k in range(len(sealed.events))] \
        + ["s_frames.png"]
    frames = [plt.imread(p) for p in paths[1:-1]]
    assert all(a.shape[:2] == (112, 128) for a in frames)
    assert all(not np.array_equal(a, b) for a, b in zip(frames, frames[1:]))  # each event its own frame
    assert plt.imread(paths[-1]).shape[:2] == (76 * math.ceil(len(sealed.events) / 2), 168)
    title = plots.plot_replanning_frames(sealed)[-1].axes[0].get_title()
    assert title.startswith(f"#{sealed.events[-1].index} stop at t = ") and "no route" in title
    assert "\n" in title and "full_solve" not in title  # two lines, words for people


def assert_texts_apart(ax):
    """No two texts of ``ax`` touch, as drawn."""
    ax.figure.canvas.draw()
    boxes = [t.get_window_extent() for t in ax.texts]
    assert all(b.width > 2 and b.height > 2 for b in boxes)  # every one drawn (none off the axes)
    for m in range(len(boxes)):
        for n in range(m + 1, len(boxes)):
            assert not boxes[m].overlaps(boxes[n]), f"{ax.texts[m].get_text()!r} touches {ax.texts[n].get_text()!r}"


def test_event_numbers_do_not_crowd(drives):
    r = drives["sealed"]
    ax = plots.plot_replanning(r)
    assert 1 <= len(ax.texts) <= len(r.events) - 1
    assert_texts_apart(ax)
    # events bunched together: some go without a number, and the numbers drawn stay apart
    fig, ax = plt.subplots(figsize=(7.5, 6.5), constrained_layout=True)
    window = (0.0, 20.0, 0.0, 20.0)
    ax.set_xlim(*window[:2])
    ax.set_ylim(*window[2:])
    ax.set_aspect("equal")
    events = [SimpleNamespace(index=k, position=(3 + 0.12 * k, 5 + 0.1 * (k % 4))) for k in range(1, 120)]
    plots.replanning._event_marks(ax, events, window)
    assert 10 < len(ax.texts) < len(events)
    assert_texts_apart(ax)
    # the check sees numbers that touch: every one of them drawn
    for e in events:
        ax.annotate(str(e.index), e.position, textcoords="offset points", xytext=(4, 4), fontsize=7)
    with pytest.raises(AssertionError, match="touches"):
        assert_texts_apart(ax)


# --------------------------------------------------------------------------------------
# obstacle maps from blocks, the grid's frame, notes before drawing
# --------------------------------------------------------------------------------------

def legend_labels(fig):
    legend = fig.legends[0] if fig.legends else fig.axes[0].get_legend()
    return [t.get_text() for t in legend.get_texts()]


def test_scattered_nodata_does_not_paint_the_map_black():
    # 1% of the cells nodata, scattered: no block of 10 x 10 is half nodata, so the map shows none
    rng = np.random.default_rng(7)
    z = hills(400, 400)
    z[rng.random(z.shape) < 0.01] = np.nan
    t = Terrain(z, 1.0)
    n_bad = int(np.isnan(z).sum())
    fig = plots.plot_obstacles(t, max_cells=40 * 40)
    idx = images(fig)[1].get_array()
    assert idx.shape == (40, 40) and np.ma.getmaskarray(idx).all()  # every block drawn free
    assert legend_labels(fig) == [f"nodata: {n_bad:,} cells".replace(",", "\u2009"),
                                  f"free: {100 * (1 - n_bad / z.size):.1f}%"]
    assert "(10 x 10 cell blocks, drawn blocked where at least half the cells are)" in \
        fig._suptitle.get_text().replace("\n", " ")
    # blocks of 10 x 10: half nodata and 90 nodata are drawn nodata; none and 49 are not
    z = np.zeros((20, 20))
    z[:10, :5] = np.nan  # block (0, 0): 50 cells
    z[:10, 10:] = np.nan
    z[np.arange(10), np.arange(10, 20)] = 0.0  # block (0, 1): 90 cells
    z[10:, 10:] = np.nan
    z[15:, 10:] = 0.0
    z[10, 10] = 0.0  # block (1, 1): 49 cells
    t = Terrain(z, 1.0)
    assert [int(np.isnan(z[r:r + 10, c:c + 10]).sum()) for r in (0, 10) for c in (0, 10)] == [50, 90, 0, 49]
    fig = plots.plot_obstacles(t, max_cells=4)
    np.testing.assert_array_equal(~np.ma.getmaskarray(images(fig)[1].get_array()), [[True, True], [False, False]])
    np.testing.assert_array_equal(plots.downsample(t.obstacles, 4, "code").data,
                                  [[offroad.OBSTACLE_CODES["nodata"]] * 2, [0, 0]])


def test_obstacle_counts_over_many_strips_are_the_cells():
    rng = np.random.default_rng(5)
    o = rng.choice(np.array([0, 0, 0, 2, 3, 200], np.uint8), size=(3001, 777))  # 2.3 M cells: three strips
    t = Terrain(np.zeros(o.shape), 1.0, obstacles=o)
    codes, n = np.unique(o, return_counts=True)
    assert t.obstacle_counts(by_code=True) == {int(c): int(k) for c, k in zip(codes, n) if c}
    assert t.obstacle_counts() == {OBSTACLE_REASONS[2]: int(n[1]), OBSTACLE_REASONS[3]: int(n[2]), "code 200": int(n[3])}
    assert list(t.obstacle_counts()) == [OBSTACLE_REASONS[2], OBSTACLE_REASONS[3], "code 200"]  # in code order
    assert Terrain(np.zeros((2, 2)), 1.0).obstacle_counts() == {}


def test_a_block_takes_its_most_common_reason_the_lower_on_a_tie():
    water, building, user = (offroad.OBSTACLE_CODES[k] for k in ("water", "building", "user"))
    assert water < building < user
    o = np.zeros((4, 4), np.uint8)
    o[:2, :2] = [[building, building], [water, 0]]  # building 2, water 1
    o[:2, 2:] = [[user, water], [user, water]]  # a tie: the lower code
    o[2:, :2] = [[user, 0], [0, 0]]  # a quarter blocked: free
    o[2:, 2:] = [[user, user], [user, user]]
    d = plots.downsample(o, step=2, how="code").data
    assert d.tolist() == [[building, water], [0, user]]
    t = Terrain(np.zeros((4, 4)), 1.0, obstacles=o)
    fig = plots.plot_obstacles(t, max_cells=4)
    assert legend_labels(fig) == ["water: 3 cells", "building: 2 cells", "user: 7 cells", "free: 25.0%"]


def test_maps_from_blocks_say_so():
    t = Terrain(hills(60, 60), 1.0, obstacles=np.pad(np.ones((30, 30), bool), ((0, 30), (0, 30))))
    fig = plots.plot_obstacles(t, max_cells=100)
    assert fig._suptitle.get_text().replace("\n", " ") == \
        "Obstacle cells by reason (6 x 6 cell blocks, drawn blocked where at least half the cells are)"
    assert "blocks" not in plots.plot_obstacles(t)._suptitle.get_text()  # cell for cell: nothing to say
    sol = solution_for(t, (59, 59))
    items = [{"name": "red", "condition": "dry", "route": sol.route((40, 0))}]
    fig = plots.plot_routes(t, items, (40, 0), {"red": (59, 59)}, max_cells=100)
    assert "obstacle (6 x 6 cell blocks, drawn blocked where at least half the cells are)" in legend_labels(fig)
    assert "obstacle" in legend_labels(plots.plot_routes(t, items, (40, 0), {"red": (59, 59)}))


def test_the_replanning_map_draws_a_layer_where_half_a_block_is_in_it(drives):
    r = drives["sealed"]
    window = plots.replanning._window(r, r.terrain, 15.0)
    fig, ax = plt.subplots()
    blocks = plots.replanning._map(ax, r, r.terrain, r.known_obstacles, window, max_cells=100)
    f = blocks.step[0]
    assert f > 1
    layers = ax.get_images()[1].get_array()
    rows, cols = r.terrain.shape
    prior = plots.downsample(r.prior_obstacles, step=f, how="code").data
    assert layers.shape == prior.shape  # the window is the whole of this small grid
    want = np.zeros(layers.shape, int)
    known = reference_blocks(r.known_obstacles, f, lambda b: 2 * b.sum() >= b.size).astype(bool)
    true = reference_blocks(r.true_blocked, f, lambda b: 2 * b.sum() >= b.size).astype(bool)
    want[true & ~known] = 1
    want[known & ~prior] = 2
    want[prior] = 3
    np.testing.assert_array_equal(layers, want)
    assert want.any()
    labels = [h.get_label() for h in plots.replanning._legend_handles(blocks)]
    assert labels[0] == f"obstacle on the map ({f} x {f} cell blocks, drawn where at least half the cells are)"


def test_the_grid_frame_is_the_terrains():
    t = Terrain(np.zeros((5, 8)), (2.0, 3.0))
    left, right, bottom, top = plots.grid_extent(t)
    x, y = t.metric_xy_of(np.array([0, 4]), np.array([0, 7]))
    assert (left, right) == (x[0] - 1.0, x[1] + 1.0) and (bottom, top) == (y[1] - 1.5, y[0] + 1.5)
    assert plots.grid_extent(t, 1e-3) == pytest.approx([left * 1e-3, right * 1e-3, bottom * 1e-3, top * 1e-3])


def test_notes_come_from_the_data_before_any_drawing():
    assert plots.terrain_note(TERRAINS["all_nan"]) == "no elevation data: all 100 cells (10 x 10) are nodata"
    assert plots.terrain_note(Terrain(np.array([[np.nan]]), 1.0)) == "no elevation data: the one cell is nodata"
    assert plots.terrain_note(TERRAINS["part_nan"]) is None and plots.terrain_note(TERRAINS["1x1"]) is None
    late = np.full((3000, 1000), np.nan)
    late[-1, -1] = 2.0  # the one elevation in the last strip
    assert plots.terrain_note(Terrain(late, 1.0)) is None
    assert plots.empty_note(plots.plot_terrain(TERRAINS["all_nan"])) == plots.terrain_note(TERRAINS["all_nan"])
    o = np.zeros((3000, 1000), bool)
    assert plots.obstacles_note(Terrain(np.zeros(o.shape), 1.0, obstacles=o)) == \
        "no obstacle cells: all 3\u2009000\u2009000 cells (3000 x 1000) are free"
    o[-1, -1] = True
    assert plots.obstacles_note(Terrain(np.zeros(o.shape), 1.0, obstacles=o)) is None


def test_block_step_is_the_least_that_fits():
    def linear(rows, cols, m):
        f = 1
        while -(-rows // f) * -(-cols // f) > m:
            f += 1
        return f

    for rows, cols, m in [(23, 37, 40), (50, 9, 20), (7, 300, 30), (1, 1, 1), (1000, 1, 7), (97, 89, 10), (5, 5, 4)]:
        assert plots.common._block_step((rows, cols), m) == linear(rows, cols, m), (rows, cols, m)
    import time

    t0 = time.perf_counter()
    assert plots.common._block_step((1, 10 ** 9), 100) == 10 ** 7  # took 2 s by trying every f
    assert plots.common._block_step((3, 10 ** 12), 1) == 10 ** 12
    assert time.perf_counter() - t0 < 0.05


def test_a_grid_of_frames_has_no_empty_columns(drives):
    r = drives["sealed"]
    fig = plots.plot_replanning_frames(r, ncols=50)
    assert len(fig.axes) == len(r.events) and fig.get_figwidth() == pytest.approx(4.2 * len(r.events))


def test_an_unreachable_route_without_its_goal_is_listed():
    t = TERRAINS["3x3"]
    items = [{"name": "elsewhere", "condition": "wet", "route": SimpleNamespace(reachable=False)},
             {"name": "red", "condition": "dry", "route": SimpleNamespace(reachable=False)}]
    fig = plots.plot_routes(t, items, (0, 0), {"red": (2, 2)})
    assert legend_labels(fig)[:2] == ["elsewhere wet: unreachable", "red dry: unreachable"]
    line = next(x for x in fig.axes[0].get_lines() if x.get_label() == "elsewhere wet: unreachable")
    assert len(line.get_xdata()) == 0 and line.get_marker() in ("None", "none", None, "")


def test_a_long_path_draws_at_most_the_budget(long_trajectory):
    ax = plots.plot_local_path(long_trajectory)
    path = [x for x in ax.get_lines() if x.get_label() in ("straight segment", "fillet arc")]
    assert len(path) == 2 and sum(len(x.get_xdata()) for x in path) <= plots.path._PATH_SAMPLES


def test_quantities_in_titles():
    assert [plots.common.format_amount(v, "m") for v in (0, 0.012, 0.35, 2.5, 12.34, 74.1, 2400, 12_345, math.nan)] == \
        ["0 m", "0.012 m", "0.35 m", "2.5 m", "12.3 m", "74.1 m", "2400 m", "12.3 km", "?"]
    assert [plots.common.format_amount(v, "s") for v in (3.5, 250, 4500)] == ["3.5 s", "250 s", "1.25 h"]
