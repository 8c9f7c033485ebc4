"""Reverse stretches and cusps in the replanning figures (plot_replanning, plot_replanning_frames).

A real drive (the demo scenario, all forward) and a copy of it with some
samples marked as driven in reverse and one cusp: the figures draw the
reverse stretch as its own dashed line through exactly those samples and a
marker at the cusp, and draw neither for the drive without them.
"""
from __future__ import annotations

import dataclasses

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import offroad  # noqa: E402
from offroad import plots  # noqa: E402


@pytest.fixture(scope="module")
def forward():
    """The demo drive, made all forward (whatever the drive did: the figures' rule is what is tested)."""
    r = offroad.replanning.demo_scenario().drive()
    return dataclasses.replace(r, direction=np.ones(len(r.path_xy), dtype=np.int8), cusps=[])


def reversed_copy(r, k0, k1):
    """r with samples k0..k1 driven in reverse and a cusp at sample k0 - 1 (where the reverse run starts)."""
    d = np.ones(len(r.path_xy), dtype=np.int8)
    d[k0:k1 + 1] = -1
    x, y = r.path_xy[k0 - 1]
    cusp = {"t": float(r.t[k0 - 1]), "x": float(x), "y": float(y), "heading": 0.5, "from": "forward", "event": 1,
            "reason": "a dead end ahead"}
    return dataclasses.replace(r, direction=d, cusps=[cusp])


def line(ax, label):
    found = [x for x in ax.get_lines() if x.get_label() == label]
    return found[0] if len(found) == 1 else None


def points(ln):
    xy = np.column_stack([ln.get_xdata(), ln.get_ydata()]).astype(float)
    return xy[~np.isnan(xy).any(axis=1)]


def test_a_reverse_stretch_and_its_cusp_are_drawn(forward):
    n = len(forward.path_xy)
    k0, k1 = n // 3, n // 3 + 40
    r = reversed_copy(forward, k0, k1)
    assert r.reversals == 1 and r.reverse_length_m > 0
    ax = plots.plot_replanning(r)
    rev = line(ax, plots.REVERSE_LABEL)
    assert rev is not None and rev.get_linestyle() == "--"
    assert matplotlib.colors.to_hex(rev.get_color()) == plots.REPLAN_COLOURS["reverse"]
    assert matplotlib.colors.to_hex(rev.get_color()) != plots.REPLAN_COLOURS["driven"]
    # exactly the reverse samples, from the sample the run starts at (the cusp)
    np.testing.assert_array_equal(points(rev), r.path_xy[k0 - 1:k1 + 1])
    # the forward path leaves them out, but for the two ends it shares with the reverse run
    fwd = points(line(ax, "driven path"))
    assert len(fwd) == n - (k1 - k0 + 1) + 1
    fx = np.asarray(line(ax, "driven path").get_xdata(), float)
    assert np.isnan(fx[k0:k1]).all() and not np.isnan(fx[:k0]).any() and not np.isnan(fx[k1:]).any()
    # the length of the dashed line is the reverse length
    steps = np.hypot(*np.diff(points(rev), axis=0).T)
    assert steps.sum() == pytest.approx(r.reverse_length_m, rel=1e-12)
    # the cusp
    cusp = line(ax, plots.CUSP_LABEL)
    assert cusp is not None and cusp.get_marker() == plots.CUSP_MARKER and cusp.get_linestyle() == "None"
    np.testing.assert_array_equal(points(cusp), [r.path_xy[k0 - 1]])
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert plots.REVERSE_LABEL in labels and plots.CUSP_LABEL in labels
    plt.close(ax.figure)


def test_two_reverse_runs_share_one_line(forward):
    n = len(forward.path_xy)
    r = reversed_copy(forward, 100, 150)
    d = r.direction.copy()
    d[400:420] = -1
    r = dataclasses.replace(r, direction=d)
    ax = plots.plot_replanning(r)
    rev = line(ax, plots.REVERSE_LABEL)
    want = np.vstack([r.path_xy[99:151], r.path_xy[399:420]])
    np.testing.assert_array_equal(points(rev), want)
    assert np.isnan(np.asarray(rev.get_xdata(), float)).sum() > 0  # broken between the runs
    assert len(points(line(ax, "driven path"))) == n - 51 - 20 + 2
    plt.close(ax.figure)


def test_a_drive_without_reverse_draws_no_reverse_artist(forward):
    assert forward.reversals == 0 and not (forward.direction < 0).any()
    ax = plots.plot_replanning(forward)
    labels = [x.get_label() for x in ax.get_lines()]
    assert plots.REVERSE_LABEL not in labels and plots.CUSP_LABEL not in labels
    np.testing.assert_array_equal(points(line(ax, "driven path")), forward.path_xy)
    assert not any(x.get_marker() == plots.CUSP_MARKER for x in ax.get_lines())
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert plots.REVERSE_LABEL not in legend
    plt.close(ax.figure)
    for fig in plots.plot_replanning_frames(forward):
        assert plots.REVERSE_LABEL not in [x.get_label() for x in fig.axes[0].get_lines()]
    # direction None (a result made before the field existed) is all forward too
    ax = plots.plot_replanning(dataclasses.replace(forward, direction=None))
    assert plots.REVERSE_LABEL not in [x.get_label() for x in ax.get_lines()]
    plt.close(ax.figure)


def test_the_frames_show_the_reverse_driven_so_far(forward):
    events = forward.events
    assert len(events) >= 3 and events[0].path_index == 0
    e = events[2]
    n = e.path_index  # frame 2 shows samples 0 .. n - 1 as driven
    assert n > 40
    # a run that ends before event 2, and one that goes on past it
    r = reversed_copy(forward, n - 35, n - 25)
    d = r.direction.copy()
    d[n - 10:n + 30] = -1
    r = dataclasses.replace(r, direction=d)
    frames = plots.plot_replanning_frames(r)
    assert len(frames) == len(events)
    first = [x.get_label() for x in frames[0].axes[0].get_lines()]
    assert plots.REVERSE_LABEL not in first and plots.CUSP_LABEL not in first  # nothing driven yet
    ax = frames[2].axes[0]
    rev = line(ax, plots.REVERSE_LABEL)
    assert rev is not None and rev.get_linestyle() == "--"
    np.testing.assert_array_equal(points(rev), np.vstack([r.path_xy[n - 36:n - 24], r.path_xy[n - 11:n]]))
    cusp = line(ax, plots.CUSP_LABEL)  # the cusp at sample n - 36, before event 2
    assert cusp is not None and r.cusps[0]["t"] <= e.t
    np.testing.assert_array_equal(points(cusp), [r.path_xy[n - 36]])
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert plots.REVERSE_LABEL in labels
    # a cusp after the event is not in its frame
    late = dataclasses.replace(r, cusps=[dict(r.cusps[0], t=e.t + 1.0)])
    assert line(plots.plot_replanning_frames(late)[2].axes[0], plots.CUSP_LABEL) is None
    grid = plots.plot_replanning_frames(r, ncols=3)
    assert line(grid.axes[2], plots.REVERSE_LABEL) is not None
    plt.close(grid)


def test_a_direction_of_the_wrong_length_is_refused(forward):
    bad = dataclasses.replace(forward, direction=np.ones(3, dtype=np.int8))
    with pytest.raises(ValueError, match="one entry per driven sample"):
        plots.plot_replanning(bad)
    plt.close("all")


def test_the_figures_with_reverse_save(forward, tmp_path):
    r = reversed_copy(forward, 200, 260)
    paths = plots.save_replanning_figures(r, tmp_path, prefix="rev", dpi=30)
    assert len(paths) == len(r.events) + 2 and all(p.stat().st_size > 1000 for p in paths)
    assert not plt.get_fignums()


def test_a_drive_all_in_reverse_is_one_dashed_line_and_no_empty_forward_line(forward):
    r = dataclasses.replace(forward, direction=-np.ones(len(forward.path_xy), dtype=np.int8))
    assert r.reverse_length_m == pytest.approx(forward.driven_length_m, rel=1e-12)
    ax = plots.plot_replanning(r)
    np.testing.assert_array_equal(points(line(ax, plots.REVERSE_LABEL)), r.path_xy)
    assert line(ax, "driven path") is None  # before: an all-NaN line, its label in the legend with nothing drawn
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert plots.REVERSE_LABEL in labels and "driven path" not in labels
    plt.close(ax.figure)
    frames = plots.plot_replanning_frames(r)
    assert line(frames[0].axes[0], "driven") is not None  # one sample driven: no step, nothing in reverse yet
    assert line(frames[-1].axes[0], "driven") is None and line(frames[-1].axes[0], plots.REVERSE_LABEL) is not None
