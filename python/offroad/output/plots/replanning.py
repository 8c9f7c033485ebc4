"""Figures of a drive with replanning (:func:`offroad.drive`): the whole drive and one frame per event."""
from __future__ import annotations

from typing import Optional

import numpy as np

from ...base.frame import GridFrame
from .common import (MAX_PLOT_CELLS, Downsampled, cell_pair, downsample, grid_extent, hillshade, row_strips,
                     save_figure, style_axes)

# --------------------------------------------------------------------------------------
# Replanning (offroad.drive)
# --------------------------------------------------------------------------------------

#: Colours of the replanning figures.
REPLAN_COLOURS = {"prior": "#5a5a5a", "sensed": "#d1452c", "hidden": "#f2a29a", "driven": "#111111",
                  "plan": "#1f5fbf", "old_plan": "#8fb3e8", "final": "#2a9d3f", "sensor": "#e0a800",
                  "reverse": "#8e24aa", "cusp": "#ff6f00"}

#: Label and style of the stretches driven in reverse, and of the cusps, in the replanning figures.
REVERSE_LABEL = "driven in reverse"
REVERSE_STYLE = "--"
CUSP_LABEL = "cusp (stop, change of direction)"
CUSP_MARKER = "D"


def _reverse_split(result, n: Optional[int] = None):
    """(forward_xy, reverse_xy) of the first n driven samples, NaN between runs; reverse_xy None without reverse.

    Sample k is driven in reverse when ``result.direction[k] < 0``: the step
    from sample k - 1 to k is (the convention of ``DriveResult.reverse_length_m``),
    so a reverse run is drawn from the sample before its first reverse sample
    (the cusp where the car stood) to its last one, and the forward path
    around it keeps the samples that end or start a forward step.
    """
    xy = np.asarray(result.path_xy, dtype=float)
    n = len(xy) if n is None else max(1, min(int(n), len(xy)))
    xy = xy[:n]
    direction = getattr(result, "direction", None)
    if direction is None or n < 2:
        return xy, None
    d = np.asarray(direction)
    if d.shape != (len(result.path_xy),):
        raise ValueError(f"result.direction must have one entry per driven sample ({len(result.path_xy)}), "
                         f"got shape {d.shape}")
    rev_step = d[1:n] < 0  # step k-1 -> k, for k = 1..n-1
    if not rev_step.any():
        return xy, None
    on_rev = np.zeros(n, dtype=bool)
    on_rev[1:] |= rev_step
    on_rev[:-1] |= rev_step
    on_fwd = np.zeros(n, dtype=bool)
    on_fwd[1:] |= ~rev_step
    on_fwd[:-1] |= ~rev_step
    fwd = np.where(on_fwd[:, None], xy, np.nan)
    rev = np.where(on_rev[:, None], xy, np.nan)
    # NaN breaks each line between its runs; a cusp's sample is on both (the forward run ends, the reverse starts)
    return fwd, rev


def _cusps(result, t_max: Optional[float] = None):
    """(k, 2) positions of the cusps driven (up to t_max)."""
    cusps = getattr(result, "cusps", None) or []
    pts = [(float(c["x"]), float(c["y"])) for c in cusps if t_max is None or float(c["t"]) <= t_max + 1e-9]
    return np.array(pts, dtype=float).reshape(-1, 2)


def _driven(ax, result, n=None, *, lw, label, t_max=None, small=False):
    """The driven path (its first n samples): forward in black, reverse stretches dashed purple, cusps marked."""
    fwd, rev = _reverse_split(result, n)
    if rev is None or not np.isnan(fwd[:, 0]).all():  # a drive all in reverse has no forward line (nor its label)
        ax.plot(fwd[:, 0], fwd[:, 1], "-", color=REPLAN_COLOURS["driven"], lw=lw, zorder=4, label=label)
    if rev is not None:
        ax.plot(rev[:, 0], rev[:, 1], REVERSE_STYLE, color=REPLAN_COLOURS["reverse"], lw=lw, zorder=4,
                label=REVERSE_LABEL)
    cusps = _cusps(result, t_max)
    if len(cusps):
        ax.plot(cusps[:, 0], cusps[:, 1], CUSP_MARKER, ms=4 if small else 6, mfc=REPLAN_COLOURS["cusp"], mec="k",
                mew=0.6, ls="none", zorder=6, label=CUSP_LABEL)


def _window(result, terrain, margin):
    """(x0, x1, y0, y1) around what happened: the routes, the path, the hidden obstacles."""
    pts = [result.path_xy]
    for e in result.events:
        if e.waypoints is not None:
            pts.append(e.waypoints)
        if e.route is not None and e.route.reachable:
            r = np.asarray(e.route.cells)
            pts.append(np.column_stack(terrain.metric_xy_of(r[:, 0], r[:, 1])))
    box = _hidden_box(result)
    if box is not None:
        r = np.array([box[0], box[1]])
        c = np.array([box[2], box[3]])
        pts.append(np.column_stack(terrain.metric_xy_of(r, c)))
    pts = np.vstack([np.atleast_2d(p) for p in pts if len(p)])
    left, right, bottom, top = grid_extent(terrain)
    x0, x1 = max(left, pts[:, 0].min() - margin), min(right, pts[:, 0].max() + margin)
    y0, y1 = max(bottom, pts[:, 1].min() - margin), min(top, pts[:, 1].max() + margin)
    return x0, x1, y0, y1


def _hidden_box(result):
    """(row0, row1, col0, col1) around the cells blocked in the true world and not on the map, or None; in strips."""
    rows_hit, cols_hit = [], np.zeros(result.true_blocked.shape[1], dtype=bool)
    for tb, pr in zip(row_strips(result.true_blocked), row_strips(result.prior_obstacles)):
        h = tb & ~pr
        rows_hit.append(h.any(axis=1))
        cols_hit |= h.any(axis=0)
    rr = np.flatnonzero(np.concatenate(rows_hit)) if rows_hit else np.zeros(0, int)
    cc = np.flatnonzero(cols_hit)
    if not len(rr):
        return None
    return int(rr[0]), int(rr[-1]), int(cc[0]), int(cc[-1])


def _map(ax, result, terrain, known, window, max_cells: int = MAX_PLOT_CELLS) -> Downsampled:
    """Hillshade, prior obstacles, obstacles known (sensed) and still hidden, in the terrain's metric frame.

    Only the cells inside ``window`` are drawn (a frame shows a small part of a
    large grid), from at most ``max_cells`` blocks: a block shows a layer when
    at least half its cells are in it. Returns the elevation's blocks (their
    ``step`` is the layers').
    """
    from matplotlib.colors import ListedColormap

    rows, cols = terrain.shape
    dx, dy = cell_pair(terrain.cell_size)
    x0, x1, y0, y1 = window
    frame = GridFrame.metric((rows, cols), (dx, dy))
    (r_top, c_left), (r_bottom, c_right) = frame.nearest_cell(x0, y1), frame.nearest_cell(x1, y0)
    c0, c1 = max(0, c_left - 1), min(cols, c_right + 2)
    r0, r1 = max(0, r_top - 1), min(rows, r_bottom + 2)
    sub = (slice(r0, r1), slice(c0, c1))
    z = downsample(terrain.elevation[sub], max_cells, "mean")
    extent = z.extent(terrain, offset=(r0, c0))
    ax.imshow(hillshade(z.data, dx * z.step[1], dy * z.step[0]), cmap="gray", vmin=-0.3, vmax=1.3, extent=extent,
              origin="upper", interpolation="nearest", zorder=0)
    # the layers at the same blocks
    f = z.step[0]
    true_b = downsample(result.true_blocked[sub], step=f, how="code").data
    known_b = downsample(known[sub], step=f, how="code").data
    prior_b = downsample(result.prior_obstacles[sub], step=f, how="code").data
    layers = np.zeros(true_b.shape, dtype=np.int8)
    layers[true_b & ~known_b] = 1
    layers[known_b & ~prior_b] = 2
    layers[prior_b] = 3
    cmap = ListedColormap([(0, 0, 0, 0), REPLAN_COLOURS["hidden"], REPLAN_COLOURS["sensed"], REPLAN_COLOURS["prior"]])
    ax.imshow(layers, cmap=cmap, vmin=-0.5, vmax=3.5, extent=extent, origin="upper", interpolation="nearest",
              zorder=1, alpha=0.9)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, east)")
    ax.set_ylabel("y (m, north)")
    return z


def _legend_handles(blocks: Downsampled):
    from matplotlib.patches import Patch

    f = blocks.step[0]
    how = f" ({f} x {f} cell blocks, drawn where at least half the cells are)" if blocks.downsampled else ""
    return [Patch(color=REPLAN_COLOURS["prior"], label="obstacle on the map" + how),
            Patch(color=REPLAN_COLOURS["sensed"], label="obstacle sensed"),
            Patch(color=REPLAN_COLOURS["hidden"], label="obstacle not (yet) sensed")]


def _route_xy(route, terrain):
    r = np.asarray(route.cells)
    return np.column_stack(terrain.metric_xy_of(r[:, 0], r[:, 1]))


def _trajectory_xy(traj, step=0.25):
    s = np.linspace(0.0, traj.length, max(2, int(np.ceil(traj.length / step)) + 1))
    pos, _, _ = traj.evaluate(s)
    return pos


def plot_replanning(result, terrain=None, ax=None, *, margin: float = 15.0, title: Optional[str] = None):
    """The whole drive of :func:`offroad.drive` on one map (the summary figure).

    Hillshade of the terrain; obstacles of the map (grey), sensed (red) and
    never sensed (pink); every planned trajectory (light blue, thin), the final
    route (green), the driven path (black) with the places where the plan
    changed (numbered), start and goal. Stretches driven in reverse
    (``result.direction < 0``) are dashed purple ("driven in reverse") and
    each cusp of ``result.cusps`` is a diamond; a drive without them draws
    neither. Returns the axes.
    """
    terrain = result.terrain if terrain is None else terrain
    ax = style_axes(ax, figsize=(7.5, 6.5))
    window = _window(result, terrain, margin)
    handles = _legend_handles(_map(ax, result, terrain, result.known_obstacles, window))
    first = True
    for e in result.events:
        if e.trajectory is not None:
            xy = _trajectory_xy(e.trajectory)
            ax.plot(xy[:, 0], xy[:, 1], "-", color=REPLAN_COLOURS["old_plan"], lw=1.0, zorder=2,
                    label="planned trajectories" if first else None)
            first = False
    fr = result.final_route
    if fr is not None and fr.reachable:
        xy = _route_xy(fr, terrain)
        ax.plot(xy[:, 0], xy[:, 1], ":", color=REPLAN_COLOURS["final"], lw=2.0, zorder=3, label="final route (grid)")
    _driven(ax, result, lw=1.8, label="driven path")
    _event_marks(ax, result.events[1:], window)
    sx, sy = terrain.metric_xy_of(*result.start)
    gx, gy = terrain.metric_xy_of(*result.goal)
    ax.plot([sx], [sy], "s", color="k", ms=7, zorder=6, label="start")
    ax.plot([gx], [gy], "*", color="#e0a800", mec="k", ms=13, zorder=6, label="goal")
    h, _ = ax.get_legend_handles_labels()
    ax.legend(handles=h + handles, loc="best", fontsize=7, framealpha=0.85)
    state = "reached" if result.reached else "NOT reached"
    ax.set_title(title or f"Replanning: {state} in {result.duration:.1f} s, {result.replans} replans, "
                          f"{result.driven_length_m:.1f} m driven", fontsize=10)
    return ax


def _event_marks(ax, events, window):
    """A ring at each event's position, numbered where the number does not crowd an earlier one."""
    if not events:
        return
    p = np.array([e.position for e in events], dtype=float).reshape(-1, 2)
    ax.plot(p[:, 0], p[:, 1], "o", ms=5, mfc="white", mec=REPLAN_COLOURS["plan"], ls="none", zorder=5)
    x0, x1, y0, y1 = window
    room = 0.035 * max(x1 - x0, y1 - y0)  # about two label widths at the figure's size
    placed = np.zeros((0, 2))
    for e, q in zip(events, p):
        if len(placed) and np.min(np.hypot(*(placed - q).T)) < room:
            continue
        placed = np.vstack([placed, q])
        ax.annotate(str(e.index), tuple(q), textcoords="offset points", xytext=(4, 4), fontsize=7,
                    color=REPLAN_COLOURS["plan"], zorder=6)


def plot_replanning_frames(result, terrain=None, *, margin: float = 15.0, ncols: Optional[int] = None,
                           figsize_per_frame=(4.2, 3.8)):
    """One frame per event of the drive: the plan as it changed.

    Each frame shows the map as known at the event (obstacles sensed so far
    in red, those not yet sensed in pink), the sensor's range around the
    vehicle, the path driven so far (its reverse stretches and cusps as in
    :func:`plot_replanning`), the plan being dropped (light blue) and
    the new one (blue), with the time, the cells changed and the solve time.
    With ``ncols=None`` returns a list of figures, one per event (created
    outside pyplot, so that many frames do not pile up as open windows: save
    them with :func:`save_figure` or ``fig.savefig``, show one with
    ``display(fig)`` in a notebook); with ``ncols=k`` one pyplot figure with the
    frames on a grid of k columns (fewer when there are fewer frames).
    """
    import matplotlib.pyplot as plt
    from matplotlib.figure import Figure

    terrain = result.terrain if terrain is None else terrain
    window = _window(result, terrain, margin)
    events = result.events
    if ncols is None:
        figs = []
        for k in range(len(events)):
            fig = Figure(figsize=(6.4, 5.6), constrained_layout=True)
            _frame(fig.subplots(), result, terrain, k, window)
            figs.append(fig)
        return figs
    if isinstance(ncols, bool) or not isinstance(ncols, int) or ncols < 1:
        raise ValueError(f"ncols must be a positive integer or None, got {ncols!r}")
    ncols = max(1, min(ncols, len(events)))  # no empty columns past the last frame
    nrows = int(np.ceil(len(events) / ncols))
    fig, axs = plt.subplots(nrows, ncols, figsize=(figsize_per_frame[0] * ncols, figsize_per_frame[1] * nrows),
                            constrained_layout=True, squeeze=False)
    for k, ax in enumerate(axs.ravel()):
        if k < len(events):
            _frame(ax, result, terrain, k, window, small=True)
        else:
            ax.axis("off")
    return fig


def _frame(ax, result, terrain, k, window, small=False):
    e = result.events[k]
    blocks = _map(ax, result, terrain, e.known_obstacles, window)
    _driven(ax, result, max(1, e.path_index), lw=1.6, label="driven", t_max=e.t, small=small)
    prev = next((p for p in reversed(result.events[:k]) if p.trajectory is not None), None)
    if prev is not None:
        xy = _trajectory_xy(prev.trajectory)
        ax.plot(xy[:, 0], xy[:, 1], "--", color=REPLAN_COLOURS["old_plan"], lw=1.2, zorder=2, label="previous plan")
    if e.trajectory is not None:
        xy = _trajectory_xy(e.trajectory)
        ax.plot(xy[:, 0], xy[:, 1], "-", color=REPLAN_COLOURS["plan"], lw=2.0, zorder=3, label="new plan")
    if len(e.new_cells):
        cx, cy = terrain.metric_xy_of(e.new_cells[:, 0], e.new_cells[:, 1])
        ax.plot(cx, cy, "x", color="k", ms=3 if small else 4, mew=0.8, zorder=5, label="cells changed")
    if k > 0:
        import matplotlib.patches as mpatches

        ax.add_patch(mpatches.Circle(e.position, result.sensor_range, fill=False, ls=":", lw=1.0,
                                     color=REPLAN_COLOURS["sensor"], zorder=5))
    ax.plot([e.position[0]], [e.position[1]], "o", color=REPLAN_COLOURS["sensor"], mec="k", ms=6, zorder=6)
    gx, gy = terrain.metric_xy_of(*result.goal)
    ax.plot([gx], [gy], "*", color="#e0a800", mec="k", ms=11, zorder=6)
    rl = f"route {e.route_length_m:.1f} m" if e.route_length_m is not None else "no route"
    mode = str(e.repair.mode).replace("_", " ")
    f = blocks.step[0]
    ax.set_title(f"#{e.index} {e.kind} at t = {e.t:.1f} s: {rl}\n"
                 f"{e.cells_changed} cell{'' if e.cells_changed == 1 else 's'} changed, {mode} "
                 f"{1e3 * e.solve_seconds:.2f} ms" + (f"\nmap of {f} x {f} cell blocks" if blocks.downsampled else ""),
                 fontsize=8 if small else 10)
    if not small or k == 0:
        ax.legend(loc="best", fontsize=6 if small else 7, framealpha=0.85)


def save_replanning_figures(result, directory, terrain=None, *, prefix: str = "replanning", dpi: int = 120,
                            grid_columns: Optional[int] = 3) -> list:
    """Writes the summary figure, one PNG per event and (with ``grid_columns``) the frames on one grid.

    Files: ``{prefix}_summary.png``, ``{prefix}_event_00.png``, ... and
    ``{prefix}_frames.png``, in ``directory`` (created if missing). Returns
    the paths written. Each file is written whole or not at all.
    """
    from pathlib import Path

    import matplotlib.pyplot as plt

    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    ax = plot_replanning(result, terrain)
    p = out / f"{prefix}_summary.png"
    save_figure(ax.figure, p, dpi=dpi)
    plt.close(ax.figure)
    paths.append(p)
    for k, fig in enumerate(plot_replanning_frames(result, terrain)):
        p = out / f"{prefix}_event_{k:02d}.png"
        save_figure(fig, p, dpi=dpi)
        paths.append(p)
    if grid_columns:
        fig = plot_replanning_frames(result, terrain, ncols=grid_columns)
        p = out / f"{prefix}_frames.png"
        save_figure(fig, p, dpi=dpi)
        plt.close(fig)
        paths.append(p)
    return paths
