"""Figures (matplotlib): the local path with its fillets, the speed profile by TPSM output, tracking, replanning.

Every function draws on the ``ax`` given (or a new figure) and returns the
axes, so figures can be combined and saved by the caller. Nothing here opens a
window: pick a backend as usual (``matplotlib.use("Agg")`` for files only).
"""
from __future__ import annotations

from typing import Optional

import numpy as np

__all__ = [
    "REPLAN_COLOURS",
    "ROUTE_COLOURS",
    "TPSM_COLOURS",
    "plot_local_path",
    "plot_obstacles",
    "plot_path_3d",
    "plot_replanning",
    "plot_replanning_frames",
    "plot_routes",
    "plot_speed_profile",
    "plot_terrain",
    "plot_tracking",
    "plot_values",
    "save_figure",
    "save_replanning_figures",
]

#: Colours of the paper's three destinations.
ROUTE_COLOURS = {"red": "#d62728", "green": "#2ca02c", "blue": "#1f4fd6"}

#: Colours of the TPSM outputs in the figures.
TPSM_COLOURS = {"ACC": "#2a9d3f", "CV": "#1f5fbf", "DEC": "#d1452c"}


def _axes(ax, **kw):
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt

    _, ax = plt.subplots(figsize=kw.get("figsize", (6.4, 5.2)), constrained_layout=True)
    return ax


def plot_local_path(trajectory, ax=None, *, show_waypoints: bool = True, show_circles: bool = True,
                    samples_per_metre: float = 20.0, title: Optional[str] = None):
    """The fillet path over its waypoints, like the paper's Fig. 4.

    Lines and arcs are drawn in different colours; the fillet circles are
    dashed, their centres marked; breakpoints (ends of pieces) are dots.
    """
    ax = _axes(ax)
    w = trajectory.waypoints
    if show_waypoints:
        ax.plot(w[:, 0], w[:, 1], "--", color="0.55", lw=1.0, zorder=1, label="waypoint legs")
        ax.plot(w[:, 0], w[:, 1], "s", color="0.25", ms=5, zorder=3, label="waypoints")
    first = {"line": True, "arc": True}
    for piece in trajectory.pieces:
        n = max(2, int(np.ceil(piece["length"] * samples_per_metre)))
        s = np.linspace(piece["s0"], piece["s0"] + piece["length"], n)
        pos, _, _ = trajectory.evaluate(s)
        kind = piece["kind"]
        colour = "#1f5fbf" if kind == "line" else "#d1452c"
        label = None
        if first[kind]:
            label = "straight segment" if kind == "line" else "fillet arc"
            first[kind] = False
        ax.plot(pos[:, 0], pos[:, 1], "-", color=colour, lw=2.4, zorder=2, label=label)
        if kind == "arc" and show_circles:
            r = piece["radius"]
            h0 = piece["heading"]
            sign = 1.0 if piece["curvature"] > 0 else -1.0
            cx = piece["start"][0] - sign * r * np.sin(h0)
            cy = piece["start"][1] + sign * r * np.cos(h0)
            a = np.linspace(0, 2 * np.pi, 200)
            ax.plot(cx + r * np.cos(a), cy + r * np.sin(a), ":", color=colour, lw=0.8, zorder=1)
            ax.plot([cx], [cy], "+", color=colour, ms=8)
            if len(trajectory.pieces) <= 7:
                ax.annotate(f"ρ = {r:.3g} m", (cx, cy), textcoords="offset points", xytext=(6, 6), fontsize=8,
                            color=colour)
    bp = np.concatenate([[0.0], trajectory.breakpoints_s])
    pos, _, _ = trajectory.evaluate(bp)
    ax.plot(pos[:, 0], pos[:, 1], "o", color="k", ms=3.5, zorder=4, label="breakpoints")
    if len(bp) <= 6:  # label the breakpoints of short paths (the paper's figure); longer ones would clutter
        for s, (x, y) in zip(bp[1:-1], pos[1:-1]):
            ax.annotate(f"s = {s:.4f}", (x, y), textcoords="offset points", xytext=(5, -11), fontsize=7)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m, east)")
    ax.set_ylabel("y (m, north)")
    ax.grid(True, lw=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(title or f"Local path: {trajectory.length:.3f} m, {len(trajectory.pieces)} pieces")
    return ax


def plot_speed_profile(trajectory, ax=None, *, against: str = "s", title: Optional[str] = None):
    """Speed along the path (``against='s'``) or in time (``'t'``), coloured by TPSM output, with the speed caps."""
    ax = _axes(ax, figsize=(7.5, 3.8))
    if against not in ("s", "t"):
        raise ValueError(f"against must be 's' or 't', got {against!r}")
    seen = set()
    for ph in trajectory.tpsm_trace:
        t = np.linspace(ph["t0"], ph["t1"], 50)
        smp = trajectory.sample(t)
        x = smp.s if against == "s" else t
        out = ph["output"]
        ax.plot(x, smp.speed, "-", color=TPSM_COLOURS[out], lw=2.6, label=out if out not in seen else None)
        seen.add(out)
        ax.annotate(f"r{ph['rule']}", (x[len(x) // 2], smp.speed[len(x) // 2]), textcoords="offset points",
                    xytext=(0, 6), fontsize=7, ha="center", color=TPSM_COLOURS[out])
    if against == "s":
        for k, (s0, s1, cap, source) in enumerate(trajectory.speed_caps):
            ax.plot([s0, s1], [cap, cap], "-", color="0.6", lw=1.0, label="speed limit" if k == 0 else None)
        for b in trajectory.breakpoints_s[:-1]:
            ax.axvline(b, color="0.8", lw=0.6, zorder=0)
        ax.set_xlabel("arc length s (m)")
    else:
        for b in trajectory.breakpoints_t:
            ax.axvline(b, color="0.8", lw=0.6, zorder=0)
        ax.set_xlabel("time t (s)")
    ax.set_ylabel("speed (m/s)")
    ax.set_ylim(bottom=0)
    ax.grid(True, lw=0.3)
    ax.legend(loc="lower right", fontsize=8, ncol=4)
    ax.set_title(title or f"Speed profile by TPSM output ({trajectory.duration:.2f} s)")
    return ax


def plot_tracking(result, *, title: Optional[str] = None):
    """Desired and actual x and y against time, and the error |E| (log scale), like the paper's Figs. 5 and 6.

    Returns the figure (three axes sharing the time axis).
    """
    import matplotlib.pyplot as plt

    fig, axs = plt.subplots(3, 1, figsize=(7.5, 7.2), sharex=True, constrained_layout=True)
    t = result.t
    for ax, k, name in ((axs[0], 0, "x"), (axs[1], 1, "y")):
        ax.plot(t, result.desired[:, k], "-", color="0.2", lw=2.2, label=f"{name}_d (desired)")
        ax.plot(t, result.state[:, k], "--", color="#d1452c", lw=1.6, label=f"{name} (car)")
        ax.set_ylabel(f"{name} (m)")
        ax.grid(True, lw=0.3)
        ax.legend(loc="best", fontsize=8)
    err = np.maximum(result.error, 1e-16)
    axs[2].semilogy(t, err, "-", color="#1f5fbf", lw=1.6, label="|E| = |(x, y) - (x_d, y_d)|")
    sat = result.saturated != 0
    if sat.any():
        axs[2].semilogy(t[sat], err[sat], ".", color="#d1452c", ms=3, label="an actuator limit binds")
    axs[2].set_ylabel("tracking error (m)")
    axs[2].set_xlabel("time (s)")
    axs[2].grid(True, which="both", lw=0.3)
    axs[2].legend(loc="best", fontsize=8)
    rate = result.options.get("control_rate")
    mode = "continuous control" if not rate else f"control sampled at {rate:g} Hz"
    fig.suptitle(title or f"Tracking ({mode}): max |E| {result.max_error:.3g} m, RMS {result.rms_error:.3g} m")
    return fig


def plot_path_3d(result, surface=None, *, margin: float = 5.0, title: Optional[str] = None):
    """The car's path over the surface in 3-D, with the desired path, like the paper's Fig. 5 (3-D view)."""
    import matplotlib.pyplot as plt

    surface = result.surface if surface is None else surface
    fig = plt.figure(figsize=(7.5, 6.0), constrained_layout=True)
    ax = fig.add_subplot(projection="3d")
    x, y = result.state[:, 0], result.state[:, 1]
    lo_x, hi_x = min(x.min(), result.desired[:, 0].min()) - margin, max(x.max(), result.desired[:, 0].max()) + margin
    lo_y, hi_y = min(y.min(), result.desired[:, 1].min()) - margin, max(y.max(), result.desired[:, 1].max()) + margin
    bx0, by0, bx1, by1 = surface.bounds
    lo_x, hi_x, lo_y, hi_y = max(lo_x, bx0), min(hi_x, bx1), max(lo_y, by0), min(hi_y, by1)
    gx, gy = np.meshgrid(np.linspace(lo_x, hi_x, 60), np.linspace(lo_y, hi_y, 60))
    gz = surface(gx, gy)
    ax.plot_surface(gx, gy, gz, cmap="terrain", alpha=0.55, linewidth=0, antialiased=True)
    zd = surface(result.desired[:, 0], result.desired[:, 1])
    ax.plot(result.desired[:, 0], result.desired[:, 1], zd + 0.05, "-", color="0.1", lw=2.0, label="desired r_d")
    ax.plot(x, y, result.z + 0.05, "--", color="#d1452c", lw=1.8, label="car")
    ax.scatter([x[0]], [y[0]], [result.z[0] + 0.05], color="#d1452c", s=20)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title(title or "Path over the terrain")
    return fig


def _extent_km(terrain):
    """imshow extent in km of the terrain's local metric frame (x east from the west column, y north)."""
    rows, cols = terrain.shape
    dx, dy = terrain.cell_size
    return [-dx / 2 / 1e3, (cols - 0.5) * dx / 1e3, -dy / 2 / 1e3, (rows - 0.5) * dy / 1e3]


def _cells_km(terrain, cells):
    cells = np.asarray(cells).reshape(-1, 2)
    x, y = terrain.metric_xy_of(cells[:, 0], cells[:, 1])
    return np.asarray(x) / 1e3, np.asarray(y) / 1e3


def _hillshade(z, dx, dy, azimuth=315.0, altitude=45.0):
    zz = np.where(np.isfinite(z), z, np.nanmean(z) if np.isfinite(z).any() else 0.0)
    gy, gx = np.gradient(zz, dy, dx)
    slope = np.arctan(np.hypot(gx, gy))
    aspect = np.arctan2(-gx, gy)
    az, alt = np.radians(azimuth), np.radians(altitude)
    return np.clip(np.sin(alt) * np.cos(slope) + np.cos(alt) * np.sin(slope) * np.cos(az - aspect), 0, 1)


def plot_terrain(terrain, *, title: Optional[str] = None, stride: Optional[int] = None):
    """The terrain as a 3-D surface and as a contour map (the paper's Fig. 2). Returns the figure."""
    import matplotlib.pyplot as plt

    z = terrain.elevation
    rows, cols = z.shape
    dx, dy = terrain.cell_size
    fig = plt.figure(figsize=(12.5, 5.2), constrained_layout=True)
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    step = stride or max(1, int(max(rows, cols) / 120))
    rr, cc = np.mgrid[0:rows:step, 0:cols:step]
    x, y = terrain.metric_xy_of(rr, cc)
    ax3.plot_surface(np.asarray(x) / 1e3, np.asarray(y) / 1e3, z[::step, ::step], cmap="terrain", linewidth=0,
                     antialiased=True, rstride=1, cstride=1)
    ax3.set_xlabel("x (km)")
    ax3.set_ylabel("y (km)")
    ax3.set_zlabel("z (m)")
    relief = np.nanmax(z) - np.nanmin(z)
    ax3.set_box_aspect((cols * dx, rows * dy, max(cols * dx, rows * dy) * 0.35))
    ax = fig.add_subplot(1, 2, 2)
    ext = _extent_km(terrain)
    im = ax.imshow(z, extent=ext, origin="upper", cmap="terrain")
    levels = np.linspace(np.nanmin(z), np.nanmax(z), 16)
    xs = (np.arange(cols) * dx) / 1e3
    ys = ((rows - 1 - np.arange(rows)) * dy) / 1e3
    ax.contour(xs, ys, z, levels=levels, colors="k", linewidths=0.4, alpha=0.6)
    fig.colorbar(im, ax=ax, shrink=0.85, label="elevation (m)")
    ax.set_xlabel("x (km, east)")
    ax.set_ylabel("y (km, north)")
    ax.set_aspect("equal")
    fig.suptitle(title or f"Terrain: {rows} x {cols} cells of {dx:.3g} x {dy:.3g} m, relief {relief:.0f} m")
    return fig


def plot_routes(terrain, routes, start, goals, *, title: Optional[str] = None, ax=None):
    """Routes from one start to several goals under dry and wet limits (the paper's Fig. 3).

    ``routes`` is a list of dicts with ``name`` (a goal name, coloured by
    :data:`ROUTE_COLOURS` when it is red/green/blue), ``condition`` ('dry' solid,
    'wet' dashed) and ``route``; ``goals`` maps names to cells. Unreachable
    routes are marked with a cross at their goal and listed in the legend.
    """
    import matplotlib.pyplot as plt

    if ax is None:
        fig, ax = plt.subplots(figsize=(8.4, 7.0), constrained_layout=True)
    else:
        fig = ax.figure
    dx, dy = terrain.cell_size
    ax.imshow(_hillshade(terrain.elevation, dx, dy), extent=_extent_km(terrain), origin="upper", cmap="gray",
              vmin=0, vmax=1.3, alpha=0.9)
    ax.imshow(np.ma.masked_invalid(terrain.elevation), extent=_extent_km(terrain), origin="upper", cmap="terrain",
              alpha=0.35)
    blocked = np.ma.masked_equal(terrain.obstacles, 0)
    if blocked.count():
        ax.imshow(blocked > 0, extent=_extent_km(terrain), origin="upper", cmap="Greys", alpha=0.5, vmin=0, vmax=1)
    palette = list(ROUTE_COLOURS.values())
    for k, item in enumerate(routes):
        name, cond, r = item["name"], item["condition"], item["route"]
        colour = ROUTE_COLOURS.get(name, palette[k % len(palette)])
        style = "-" if cond == "dry" else "--"
        if r.reachable:
            x, y = _cells_km(terrain, r.cells)
            ax.plot(x, y, style, color=colour, lw=2.2 if cond == "dry" else 1.8,
                    label=f"{name} {cond}: {r.length_m / 1e3:.3g} km, max {r.max_slope_deg:.2f} deg")
        else:
            gx, gy = _cells_km(terrain, goals[name])
            ax.plot(gx, gy, "x", color=colour, ms=14, mew=3, label=f"{name} {cond}: unreachable")
    sx, sy = _cells_km(terrain, start)
    ax.plot(sx, sy, "o", color="k", mfc="yellow", ms=11, label="start", zorder=5)
    for name, cell in goals.items():
        gx, gy = _cells_km(terrain, cell)
        ax.plot(gx, gy, "*", color=ROUTE_COLOURS.get(name, "k"), mec="k", ms=16, zorder=5)
        ax.annotate(name, (gx[0], gy[0]), textcoords="offset points", xytext=(8, 6), fontsize=9, weight="bold")
    ax.set_xlabel("x (km, east)")
    ax.set_ylabel("y (km, north)")
    ax.set_aspect("equal")
    ax.legend(loc="best", fontsize=7.5, framealpha=0.85)
    ax.set_title(title or "Routes: dry (solid) and wet (dashed) slope limits")
    return fig


def plot_values(terrain, solution, *, title: Optional[str] = None, start=None):
    """The cost-to-go V of a solution (log colour scale), unreachable cells shown grey, with the goal."""
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    fig, ax = plt.subplots(figsize=(8.0, 6.4), constrained_layout=True)
    v = np.asarray(solution.values, dtype=float)
    finite = np.isfinite(v) & (v > 0)
    ax.imshow(np.isfinite(v), extent=_extent_km(terrain), origin="upper", cmap="Greys_r", vmin=-1, vmax=1.5)
    if finite.any():
        im = ax.imshow(np.ma.masked_where(~finite, v), extent=_extent_km(terrain), origin="upper", cmap="viridis",
                       norm=LogNorm(vmin=v[finite].min(), vmax=v[finite].max()))
        fig.colorbar(im, ax=ax, shrink=0.85, label="cost to go V (log scale)")
    gx, gy = _cells_km(terrain, solution.goal)
    ax.plot(gx, gy, "*", color="w", mec="k", ms=16, label="goal")
    if start is not None:
        sx, sy = _cells_km(terrain, start)
        ax.plot(sx, sy, "o", color="k", mfc="yellow", ms=10, label="start")
    reach = np.isfinite(v).mean()
    ax.set_title(title or f"Cost to go, slope limit {np.degrees(np.arctan(solution.slope_limit)):.2f} deg: "
                          f"{100 * reach:.1f}% of cells reach the goal (grey: cannot)")
    ax.set_xlabel("x (km, east)")
    ax.set_ylabel("y (km, north)")
    ax.legend(loc="lower right", fontsize=8)
    return fig


def plot_obstacles(terrain, *, title: Optional[str] = None):
    """The obstacle cells coloured by reason (water, building, vegetation, nodata, steep, ...)."""
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    colours = {"nodata": "#000000", "water": "#2b7bba", "building": "#b8322a", "vegetation": "#2f8f3a",
               "wetland": "#7fc8b7", "developed": "#e39b2f", "steep": "#8c6bb1", "user": "#ff00aa"}
    fig, ax = plt.subplots(figsize=(8.0, 6.4), constrained_layout=True)
    dx, dy = terrain.cell_size
    ax.imshow(_hillshade(terrain.elevation, dx, dy), extent=_extent_km(terrain), origin="upper", cmap="gray",
              vmin=0, vmax=1.2)
    codes = sorted(int(c) for c in np.unique(terrain.obstacles) if c)
    handles = []
    if codes:
        lut = np.zeros(256, int)
        cols = []
        for i, c in enumerate(codes):
            lut[c] = i + 1
            name = terrain.obstacle_reasons.get(c, f"code {c}")
            cols.append(colours.get(name, "#888888"))
            handles.append(Patch(color=cols[-1], label=f"{name}: {int((terrain.obstacles == c).sum())} cells"))
        idx = np.ma.masked_equal(lut[terrain.obstacles], 0)
        ax.imshow(idx, extent=_extent_km(terrain), origin="upper", cmap=ListedColormap(cols), vmin=1,
                  vmax=len(codes), interpolation="nearest")
    free = 100 * float((terrain.obstacles == 0).mean())
    handles.append(Patch(color="#dddddd", label=f"free: {free:.1f}%"))
    ax.legend(handles=handles, loc="best", fontsize=8)
    ax.set_xlabel("x (km, east)")
    ax.set_ylabel("y (km, north)")
    ax.set_title(title or "Obstacle cells by reason")
    return fig


def save_figure(fig, path, dpi: int = 150):
    """Saves a figure (or the figure of an Axes) whole or not at all, in the format of the file's suffix."""
    import io
    from pathlib import Path

    from .io import atomic_write_bytes

    fig = fig if hasattr(fig, "savefig") else fig.figure
    p = Path(path)
    buf = io.BytesIO()
    fig.savefig(buf, format=(p.suffix[1:] or "png"), dpi=dpi)
    return atomic_write_bytes(p, buf.getvalue())


# --------------------------------------------------------------------------------------
# Replanning (offroad.drive)
# --------------------------------------------------------------------------------------

#: Colours of the replanning figures.
REPLAN_COLOURS = {"prior": "#5a5a5a", "sensed": "#d1452c", "hidden": "#f2a29a", "driven": "#111111",
                  "plan": "#1f5fbf", "old_plan": "#8fb3e8", "final": "#2a9d3f", "sensor": "#e0a800"}


def _window(result, terrain, margin):
    """(x0, x1, y0, y1) around what happened: the routes, the path, the hidden obstacles."""
    pts = [result.path_xy]
    for e in result.events:
        if e.waypoints is not None:
            pts.append(e.waypoints)
        if e.route is not None and e.route.reachable:
            r = np.asarray(e.route.cells)
            pts.append(np.column_stack(terrain.metric_xy_of(r[:, 0], r[:, 1])))
    hidden = np.argwhere(result.true_blocked & ~result.prior_obstacles)
    if len(hidden):
        pts.append(np.column_stack(terrain.metric_xy_of(hidden[:, 0], hidden[:, 1])))
    pts = np.vstack([np.atleast_2d(p) for p in pts if len(p)])
    dx, dy = terrain.cell_size
    rows, cols = terrain.shape
    x0, x1 = max(-dx / 2, pts[:, 0].min() - margin), min((cols - 0.5) * dx, pts[:, 0].max() + margin)
    y0, y1 = max(-dy / 2, pts[:, 1].min() - margin), min((rows - 0.5) * dy, pts[:, 1].max() + margin)
    return x0, x1, y0, y1


def _map(ax, result, terrain, known, window):
    """Hillshade, prior obstacles, obstacles known (sensed) and still hidden, in the terrain's metric frame.

    Only the cells inside ``window`` are drawn (a frame shows a small part of a large grid).
    """
    from matplotlib.colors import ListedColormap

    rows, cols = terrain.shape
    dx, dy = terrain.cell_size
    x0, x1, y0, y1 = window
    c0, c1 = max(0, int(np.floor(x0 / dx + 0.5)) - 1), min(cols, int(np.floor(x1 / dx + 0.5)) + 2)
    r0, r1 = max(0, rows - 1 - int(np.floor(y1 / dy + 0.5)) - 1), min(rows, rows - int(np.floor(y0 / dy + 0.5)) + 1)
    extent = ((c0 - 0.5) * dx, (c1 - 0.5) * dx, (rows - r1 - 0.5) * dy, (rows - r0 - 0.5) * dy)
    sub = (slice(r0, r1), slice(c0, c1))
    ax.imshow(_hillshade(terrain.elevation[sub], dx, dy), cmap="gray", vmin=-0.3, vmax=1.3, extent=extent,
              origin="upper", interpolation="nearest", zorder=0)
    layers = np.zeros((r1 - r0, c1 - c0), dtype=np.int8)
    known = known[sub]
    prior = result.prior_obstacles[sub]
    layers[result.true_blocked[sub] & ~known] = 1
    layers[known & ~prior] = 2
    layers[prior] = 3
    cmap = ListedColormap([(0, 0, 0, 0), REPLAN_COLOURS["hidden"], REPLAN_COLOURS["sensed"], REPLAN_COLOURS["prior"]])
    ax.imshow(layers, cmap=cmap, vmin=-0.5, vmax=3.5, extent=extent, origin="upper", interpolation="nearest",
              zorder=1, alpha=0.9)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, east)")
    ax.set_ylabel("y (m, north)")


def _legend_handles():
    from matplotlib.patches import Patch

    return [Patch(color=REPLAN_COLOURS["prior"], label="obstacle on the map"),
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
    changed (numbered), start and goal. Returns the axes.
    """
    terrain = result.terrain if terrain is None else terrain
    ax = _axes(ax, figsize=(7.5, 6.5))
    window = _window(result, terrain, margin)
    _map(ax, result, terrain, result.known_obstacles, window)
    handles = _legend_handles()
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
    ax.plot(result.path_xy[:, 0], result.path_xy[:, 1], "-", color=REPLAN_COLOURS["driven"], lw=1.8, zorder=4,
            label="driven path")
    for e in result.events[1:]:
        ax.plot([e.position[0]], [e.position[1]], "o", ms=5, mfc="white", mec=REPLAN_COLOURS["plan"], zorder=5)
        ax.annotate(str(e.index), e.position, textcoords="offset points", xytext=(4, 4), fontsize=7,
                    color=REPLAN_COLOURS["plan"], zorder=6)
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


def plot_replanning_frames(result, terrain=None, *, margin: float = 15.0, ncols: Optional[int] = None,
                           figsize_per_frame=(4.2, 3.8)):
    """One frame per event of the drive: the plan as it changed.

    Each frame shows the map as known at the event (obstacles sensed so far
    in red, those not yet sensed in pink), the sensor's range around the
    vehicle, the path driven so far, the plan being dropped (light blue) and
    the new one (blue), with the time, the cells changed and the solve time.
    With ``ncols=None`` returns a list of figures, one per event (created
    outside pyplot, so that many frames do not pile up as open windows: save
    them with :func:`save_figure` or ``fig.savefig``, show one with
    ``display(fig)`` in a notebook); with ``ncols=k`` one pyplot figure with the
    frames on a grid of k columns.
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
    _map(ax, result, terrain, e.known_obstacles, window)
    driven = result.path_xy[:max(1, e.path_index)]
    ax.plot(driven[:, 0], driven[:, 1], "-", color=REPLAN_COLOURS["driven"], lw=1.6, zorder=4, label="driven")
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
    rl = f"{e.route_length_m:.1f} m" if e.route_length_m is not None else "no route"
    fs = 8 if small else 10
    ax.set_title(f"#{e.index} {e.kind} t = {e.t:.1f} s: {e.cells_changed} cells, {e.repair.mode} "
                 f"{1e3 * e.solve_seconds:.2f} ms, route {rl}", fontsize=fs)
    if not small or k == 0:
        ax.legend(loc="best", fontsize=6 if small else 7, framealpha=0.85)


def save_replanning_figures(result, directory, terrain=None, *, prefix: str = "replanning", dpi: int = 120,
                            grid_columns: Optional[int] = 3) -> list:
    """Writes the summary figure, one PNG per event and (with ``grid_columns``) the frames on one grid.

    Files: ``{prefix}_summary.png``, ``{prefix}_event_00.png``, ... and
    ``{prefix}_frames.png``, in ``directory`` (created if missing). Returns
    the paths written. Each file is written whole or not at all.
    """
    import matplotlib.pyplot as plt
    from pathlib import Path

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
