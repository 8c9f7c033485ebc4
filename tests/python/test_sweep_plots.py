"""Figures of a trafficability sweep: the site x day calendar per vehicle and the access map.

The calendar is saved to PNG and its pixels read back at the centres of known cells (dates evenly and unevenly
spaced, condition labels); panels, strips, legends, ticks and the checks of the inputs are checked on the figure.
The access map is checked for its panels, colour bar, hollow markers, labels and the note of sites off the map.
"""
from __future__ import annotations

import datetime as dt
import warnings

import matplotlib

matplotlib.use("Agg")

import matplotlib.dates as mdates  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.colors import to_rgb  # noqa: E402
from matplotlib.image import imread  # noqa: E402
from matplotlib.text import Text  # noqa: E402

from offroad import plots  # noqa: E402
from offroad.output.plots.sweep import SWEEP_STATE_COLOURS, SWEEP_STATE_LABELS, SWEEP_WET_COLOURS  # noqa: E402

DAY0 = dt.date(2024, 3, 1)

# --------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------


@pytest.fixture(autouse=True)
def close_figures():
    """A failing test leaves no figure open for the next one."""
    yield
    plt.close("all")


def days(n, start=DAY0):
    return [start + dt.timedelta(days=i) for i in range(n)]


def panels(fig, kind="calendar"):
    return [ax for ax in fig.axes if ax.get_label().startswith(f"{kind}: ")]


def saved_pixels(fig, tmp_path, name="fig.png"):
    """The figure saved by save_figure at its own dpi, read back as an (h, w, 3) float array in 0..1."""
    p = tmp_path / name
    plots.save_figure(fig, p, dpi=int(fig.dpi))
    img = imread(p)[..., :3]
    assert img.shape[:2] == fig.canvas.get_width_height()[::-1]
    return img


def pixel_at(img, ax, x, y):
    """The pixel under data point (x, y) of ``ax`` (display y grows upwards, image rows downwards)."""
    px, py = ax.transData.transform((x, y))
    return img[int(img.shape[0] - py), int(px)]


def assert_colour(got, colour, where):
    want = np.array(to_rgb(colour))
    assert np.allclose(got, want, atol=3 / 255), f"{where}: pixel {np.round(got * 255)} is not {colour}"


def assert_no_overlap(labels, what):
    boxes = [t.get_window_extent() for t in labels if t.get_visible() and t.get_text()]
    assert boxes, f"no {what} drawn"
    for m in range(len(boxes)):
        for n in range(m + 1, len(boxes)):
            assert not boxes[m].overlaps(boxes[n]), f"{what} {m} and {n} overlap"


def all_texts(fig):
    return [t.get_text() for t in fig.findobj(Text)]


def random_sweep(v, s, d, seed=0):
    rng = np.random.default_rng(seed)
    return rng.integers(0, 4, (v, s, d)), rng.random((v, d)) < 0.4


# --------------------------------------------------------------------------------------
# the calendar
# --------------------------------------------------------------------------------------

#: One vehicle, two sites, three columns: every state once or more, no two neighbours alike in a row.
STATE = np.array([[[3, 2, 1], [0, 3, 1]]])
WET = np.array([[False, True, False]])

COLUMNS = {
    "dates": days(3),
    "uneven dates": [DAY0, DAY0 + dt.timedelta(days=2), DAY0 + dt.timedelta(days=7)],
    "labels": ["dry", "wet", "frozen"],
}


def column_x(columns):
    if isinstance(columns[0], str):
        return np.arange(len(columns), dtype=float)
    return np.asarray(mdates.date2num(columns), dtype=float)


@pytest.mark.parametrize("kind", sorted(COLUMNS))
def test_calendar_cells_are_drawn_in_their_states_colours(tmp_path, kind):
    cols = COLUMNS[kind]
    fig = plots.plot_sweep_calendar(cols, ["north gate", "ford"], ["truck"], STATE, WET)
    img = saved_pixels(fig, tmp_path)
    (ax,) = panels(fig)
    (strip,) = panels(fig, "condition")
    for d, x in enumerate(column_x(cols)):
        for s in range(2):
            assert_colour(pixel_at(img, ax, x, s), SWEEP_STATE_COLOURS[STATE[0, s, d]], f"site {s} column {d}")
        assert_colour(pixel_at(img, strip, x, 0), SWEEP_WET_COLOURS[int(WET[0, d])], f"strip column {d}")
    plt.close(fig)


def test_calendar_colours_follow_the_state_not_the_position(tmp_path):
    """The same cells with the states swapped change colour: the check above can fail."""
    swapped = np.where(STATE == 3, 1, np.where(STATE == 1, 3, STATE))
    fig = plots.plot_sweep_calendar(days(3), ["a", "b"], ["truck"], swapped)
    img = saved_pixels(fig, tmp_path)
    (ax,) = panels(fig)
    x0 = column_x(days(3))[0]
    assert_colour(pixel_at(img, ax, x0, 0), SWEEP_STATE_COLOURS[1], "site 0 day 0")
    got = pixel_at(img, ax, x0, 0)
    assert not np.allclose(got, to_rgb(SWEEP_STATE_COLOURS[3]), atol=3 / 255)
    plt.close(fig)


@pytest.mark.parametrize("v", [1, 3])
@pytest.mark.parametrize("with_wet", [False, True])
def test_one_panel_per_vehicle_and_a_strip_iff_wet(tmp_path, v, with_wet):
    state, wet = random_sweep(v, 4, 10)
    names = [f"vehicle {k}" for k in range(v)]
    fig = plots.plot_sweep_calendar(days(10), list("abcd"), names, state, wet if with_wet else None)
    plots.save_figure(fig, tmp_path / "fig.png", dpi=60)
    assert len(panels(fig)) == v
    assert len(panels(fig, "condition")) == (v if with_wet else 0)
    assert len(fig.axes) == v * (2 if with_wet else 1)
    titles = {ax.get_title(loc="left") for ax in fig.axes} - {""}
    assert titles == set(names)
    legend = [t.get_text() for t in fig.legends[0].get_texts()]
    assert all(label in legend for label in SWEEP_STATE_LABELS)
    assert any("wet" in t for t in legend) == with_wet
    plt.close(fig)
    assert not plt.fignum_exists(fig.number)


def test_a_year_of_100_sites_for_2_vehicles_renders_without_warnings(tmp_path):
    state, wet = random_sweep(2, 100, 365)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fig = plots.plot_sweep_calendar(days(365, dt.date(2023, 1, 1)), [f"site {i}" for i in range(100)],
                                        ["truck", "quad"], state, wet)
        plots.save_figure(fig, tmp_path / "year.png", dpi=100)
    assert (tmp_path / "year.png").stat().st_size > 10_000
    bottom = panels(fig)[-1]
    months = [t.get_text() for t in bottom.get_xticklabels()]
    assert [m for m in months if m] == ["2023"] + [dt.date(2023, k, 1).strftime("%b")
                                                   for k in range(2, 13)]
    assert all(not t.get_visible() or not t.get_text() for t in panels(fig)[0].get_xticklabels())
    for ax in panels(fig):
        assert 0 < len(ax.get_yticklabels()) <= 100
        assert_no_overlap(ax.get_yticklabels(), "site label")
    assert_no_overlap(bottom.get_xticklabels(), "month label")
    assert fig.get_figheight() <= 26
    plt.close(fig)


def test_the_largest_sweep_stays_legible_and_bounded(tmp_path):
    state, wet = random_sweep(6, 200, 1000)
    fig = plots.plot_sweep_calendar(days(1000), [f"site {i}" for i in range(200)], [f"v{k}" for k in range(6)],
                                    state, wet)
    plots.save_figure(fig, tmp_path / "big.png", dpi=50)
    assert len(panels(fig)) == 6 and fig.get_figheight() <= 26
    for ax in panels(fig):
        labels = [t for t in ax.get_yticklabels() if t.get_text()]
        assert 5 <= len(labels) < 200  # thinned, not dropped
        assert_no_overlap(labels, "site label")
    assert_no_overlap(panels(fig)[-1].get_xticklabels(), "date label")
    plt.close(fig)


def test_short_ranges_have_day_ticks_and_labels_categorical_ticks(tmp_path):
    state, _ = random_sweep(1, 3, 10)
    fig = plots.plot_sweep_calendar(days(10), list("abc"), ["truck"], state)
    plots.save_figure(fig, tmp_path / "days.png", dpi=60)
    ticks = [t.get_text() for t in panels(fig)[0].get_xticklabels() if t.get_text()]
    assert ticks == ["Mar"] + [f"{d:02d}" for d in range(2, 11)]
    plt.close(fig)
    fig = plots.plot_sweep_calendar(["dry", "wet"], list("abc"), ["truck"], state[:, :, :2])
    plots.save_figure(fig, tmp_path / "labels.png", dpi=60)
    assert [t.get_text() for t in panels(fig)[0].get_xticklabels()] == ["dry", "wet"]
    plt.close(fig)


BAD_CALENDAR = [
    (dict(state=np.zeros((1, 2, 4), int)), r"state has shape \(1, 2, 4\), expected .*\(1, 2, 3\)"),
    (dict(state=np.zeros((2, 3), int)), r"state has shape \(2, 3\), expected .*\(1, 2, 3\)"),
    (dict(wet=np.zeros((1, 2), bool)), r"wet has shape \(1, 2\), expected .*\(1, 3\)"),
    (dict(wet=np.zeros(3, bool)), r"wet has shape \(3,\), expected .*\(1, 3\)"),
    (dict(vehicles=[], state=np.zeros((0, 2, 3), int)), "vehicles is empty"),
    (dict(sites=[], state=np.zeros((1, 0, 3), int)), "sites is empty"),
    (dict(columns=[], state=np.zeros((1, 2, 0), int)), "columns is empty"),
    (dict(state=np.full((1, 2, 3), 4)), "codes other than"),
    (dict(columns=[DAY0, "wet", "dry"]), "all datetime.date or all str"),
    (dict(columns=days(3)[::-1]), "increasing"),
]


@pytest.mark.parametrize("change, message", BAD_CALENDAR)
def test_bad_calendar_inputs_raise(change, message):
    args = dict(columns=days(3), sites=["a", "b"], vehicles=["truck"], state=STATE, wet=WET)
    args.update(change)
    before = plt.get_fignums()
    with pytest.raises(ValueError, match=message):
        plots.plot_sweep_calendar(args["columns"], args["sites"], args["vehicles"], args["state"], args["wet"])
    assert plt.get_fignums() == before  # checked before any figure is made


# --------------------------------------------------------------------------------------
# the access map
# --------------------------------------------------------------------------------------

def hills(n=40):
    y, x = np.mgrid[0:n, 0:n]
    return 20 * np.sin(x / 6.0) * np.cos(y / 8.0)


EXTENT = (0.0, 4.0, 0.0, 4.0)  # km
SITE_XY = np.array([[1.0, 1.0], [np.nan, np.nan], [3.0, 2.5], [2.0, 3.5], [9.0, 9.0]])
SITE_NAMES = ["ridge", "far camp", "ford", "quarry", "outpost"]
FRACTION = np.array([[0.1, 0.5, np.nan, 1.0, 0.3],
                     [0.9, np.nan, 0.2, np.nan, 0.0],
                     [0.0, 0.0, 0.5, 0.5, 0.5]])


def access(elevation=None, **kw):
    args = dict(elevation=hills() if elevation is None else elevation, extent=EXTENT, cell_size=(100.0, 100.0),
                site_xy=SITE_XY, site_names=SITE_NAMES, vehicles=["truck", "quad", "tank"], fraction=FRACTION)
    args.update(kw)
    return plots.plot_sweep_access(args["elevation"], args["extent"], args["cell_size"], args["site_xy"],
                                   args["site_names"], args["vehicles"], args["fraction"], unit="km")


def collection(ax, gid):
    (c,) = [c for c in ax.collections if c.get_gid() == gid]
    return c


def test_access_map_draws_a_panel_per_vehicle_a_colorbar_hollow_markers_and_the_off_map_note(tmp_path):
    fig = access()
    plots.save_figure(fig, tmp_path / "access.png")
    maps = panels(fig, "access")
    assert [ax.get_title() for ax in maps] == ["truck", "quad", "tank"]
    assert len([ax for ax in fig.axes if ax.get_label() == "<colorbar>"]) == 1
    assert len(fig.axes) == 4
    on = [0, 2, 3]  # far camp has no coordinates, the outpost is outside the extent
    for k, ax in enumerate(maps):
        filled, hollow = collection(ax, "sites"), collection(ax, "sites without data")
        known = [i for i in on if np.isfinite(FRACTION[k, i])]
        assert np.allclose(filled.get_array(), FRACTION[k, known])
        assert np.allclose(filled.get_offsets(), SITE_XY[known])
        assert len(hollow.get_offsets()) == len(on) - len(known)
        face, edge = hollow.get_facecolors(), hollow.get_edgecolors()
        assert face.size == 0 or np.all(face[:, 3] == 0), face  # hollow: no fill ('none' leaves no face colour)
        assert edge.size and np.all(edge[:, 3] > 0), edge  # ... but a visible ring
        assert filled.get_facecolors().size and np.all(filled.get_facecolors()[:, 3] > 0)
        assert sorted(t.get_text() for t in ax.texts) == sorted(SITE_NAMES[i] for i in on)
        assert ax.get_xlabel() == "x (km, east)"
        assert ax.get_xlim() == EXTENT[:2] and ax.get_ylim() == EXTENT[2:]
    assert sum(len(collection(ax, "sites without data").get_offsets()) for ax in maps) == 2
    notes = [t for t in all_texts(fig) if "off the map" in t]
    assert len(notes) == 1 and "far camp" in notes[0] and "outpost" in notes[0] and "ridge" not in notes[0]
    plt.close(fig)


def test_an_all_nan_elevation_preview_still_renders(tmp_path):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fig = access(np.full((6, 6), np.nan))
        plots.save_figure(fig, tmp_path / "nan.png")
    assert (tmp_path / "nan.png").stat().st_size > 5_000
    assert all(not ax.images for ax in panels(fig, "access"))
    assert "no elevation data" in all_texts(fig)
    plt.close(fig)


def test_many_sites_label_only_the_least_reachable(tmp_path):
    rng = np.random.default_rng(3)
    s = 60
    frac = rng.random((2, s))
    frac[:, 5] = np.nan
    fig = access(site_xy=rng.random((s, 2)) * 4, site_names=[f"s{i}" for i in range(s)], vehicles=["a", "b"],
                 fraction=frac)
    plots.save_figure(fig, tmp_path / "many.png", dpi=60)
    for k, ax in enumerate(panels(fig, "access")):
        least = {f"s{i}" for i in np.argsort(np.where(np.isnan(frac[k]), np.inf, frac[k]))[:10]}
        assert {t.get_text() for t in ax.texts} == least
    assert not [t for t in all_texts(fig) if "off the map" in t]
    plt.close(fig)


BAD_ACCESS = [
    (dict(site_xy=np.zeros((5, 3))), r"site_xy has shape \(5, 3\), expected .*\(5, 2\)"),
    (dict(site_xy=np.zeros((4, 2))), r"site_xy has shape \(4, 2\), expected .*\(5, 2\)"),
    (dict(fraction=np.zeros((3, 4))), r"fraction has shape \(3, 4\), expected .*\(3, 5\)"),
    (dict(fraction=np.zeros(5)), r"fraction has shape \(5,\), expected .*\(3, 5\)"),
    (dict(elevation=np.zeros(5)), r"elevation has shape \(5,\)"),
    (dict(extent=(0.0, 1.0, 2.0)), r"extent has shape \(3,\), expected .*\(4,\)"),
    (dict(vehicles=[], fraction=np.zeros((0, 5))), "vehicles is empty"),
    (dict(site_names=[], site_xy=np.zeros((0, 2)), fraction=np.zeros((3, 0))), "site_names is empty"),
    (dict(fraction=FRACTION * 2), r"fraction must lie in \[0, 1\]"),
]


@pytest.mark.parametrize("change, message", BAD_ACCESS)
def test_bad_access_inputs_raise(change, message):
    before = plt.get_fignums()
    with pytest.raises(ValueError, match=message):
        access(**change)
    assert plt.get_fignums() == before
