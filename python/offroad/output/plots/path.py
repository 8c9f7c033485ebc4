"""Figures of the local path, its speed profile and the tracking of the simulated car."""
from __future__ import annotations

from typing import Optional

import numpy as np

from .common import TPSM_COLOURS, format_amount, label_3d, style_axes

# --------------------------------------------------------------------------------------
# Local path, speed, tracking
# --------------------------------------------------------------------------------------

#: Most points of the lines and arcs of a local path (a path of many km is sampled more coarsely).
_PATH_SAMPLES = 200_000


def _joined(parts):
    """One array of the parts with a NaN row between them (one Line2D for many pieces)."""
    parts = [np.asarray(p, dtype=float) for p in parts if len(p)]
    if not parts:
        return np.zeros((0, 2))
    gap = np.full((1,) + parts[0].shape[1:], np.nan)
    out = [parts[0]]
    for p in parts[1:]:
        out += [gap, p]
    return np.concatenate(out)


def plot_local_path(trajectory, ax=None, *, show_waypoints: bool = True, show_circles: bool = True,
                    samples_per_metre: float = 20.0, title: Optional[str] = None):
    """The fillet path over its waypoints, like the paper's Fig. 4.

    Lines and arcs are drawn in different colours; the fillet circles are
    dashed, their centres marked (up to 60 arcs); breakpoints (ends of
    pieces) are dots. Paths of any length: the lines and arcs take at most
    200 000 points (:data:`_PATH_SAMPLES`), unless the path has so many pieces
    that the few points each needs (2 a straight segment, 8 an arc, and a
    break between pieces) are more; labels only where there are few.
    """
    ax = style_axes(ax)
    w = np.asarray(trajectory.waypoints, dtype=float)
    pieces = trajectory.pieces
    length = float(trajectory.length)
    if show_waypoints:
        ms = 5 if len(w) <= 200 else 2
        ax.plot(w[:, 0], w[:, 1], "--", color="0.55", lw=1.0, zorder=1, label="waypoint legs")
        ax.plot(w[:, 0], w[:, 1], "s", color="0.25", ms=ms, zorder=3, label="waypoints")
    # a piece takes max(least, ceil(L density) + 1) <= least + L density + 2 points, and one more for the break
    # after it: the budget left after those fixed points is shared out along the length
    least = {"line": 2, "arc": 8}
    fixed = sum(least[p["kind"]] + 3 for p in pieces)
    density = min(samples_per_metre, max(0, _PATH_SAMPLES - fixed) / max(length, 1e-9))
    s_of = {"line": [], "arc": []}
    for piece in pieces:
        n = max(least[piece["kind"]], int(np.ceil(piece["length"] * density)) + 1)
        s_of[piece["kind"]].append(np.linspace(piece["s0"], piece["s0"] + piece["length"], n))
    for kind, colour, label in (("line", "#1f5fbf", "straight segment"), ("arc", "#d1452c", "fillet arc")):
        if not s_of[kind]:
            continue
        s = np.concatenate(s_of[kind])
        pos, _, _ = trajectory.evaluate(s)
        sizes = np.cumsum([len(x) for x in s_of[kind]])[:-1]
        xy = _joined(np.split(pos, sizes))
        ax.plot(xy[:, 0], xy[:, 1], "-", color=colour, lw=2.4 if len(pieces) < 400 else 1.4, zorder=2, label=label)
    arcs = [p for p in pieces if p["kind"] == "arc"]
    if show_circles and arcs and len(arcs) <= 60:
        colour = "#d1452c"
        a = np.linspace(0, 2 * np.pi, 120)
        rings, centres = [], []
        for piece in arcs:
            r = piece["radius"]
            h0 = piece["heading"]
            sign = 1.0 if piece["curvature"] > 0 else -1.0
            cx = piece["start"][0] - sign * r * np.sin(h0)
            cy = piece["start"][1] + sign * r * np.cos(h0)
            rings.append(np.column_stack([cx + r * np.cos(a), cy + r * np.sin(a)]))
            centres.append((cx, cy, r))
        ring = _joined(rings)
        ax.plot(ring[:, 0], ring[:, 1], ":", color=colour, lw=0.8, zorder=1)
        c = np.asarray(centres)
        ax.plot(c[:, 0], c[:, 1], "+", color=colour, ms=8, ls="none")
        if len(pieces) <= 7:
            for cx, cy, r in centres:
                ax.annotate(f"ρ = {r:.3g} m", (cx, cy), textcoords="offset points", xytext=(6, 6), fontsize=8,
                            color=colour)
    bp = np.concatenate([[0.0], np.asarray(trajectory.breakpoints_s, dtype=float)])
    pos, _, _ = trajectory.evaluate(bp)
    ax.plot(pos[:, 0], pos[:, 1], "o", color="k", ms=3.5 if len(bp) <= 400 else 1.5, zorder=4, label="breakpoints")
    if len(bp) <= 6:  # label the breakpoints of short paths (the paper's figure); longer ones would clutter
        for s, (x, y) in zip(bp[1:-1], pos[1:-1]):
            ax.annotate(f"s = {s:.4f}", (x, y), textcoords="offset points", xytext=(5, -11), fontsize=7)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x (m, east)")
    ax.set_ylabel("y (m, north)")
    ax.grid(True, lw=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(title or f"Local path: {format_amount(length, 'm')}, {len(pieces)} piece{'s' if len(pieces) != 1 else ''}")
    return ax


def plot_speed_profile(trajectory, ax=None, *, against: str = "s", title: Optional[str] = None):
    """Speed along the path (``against='s'``) or in time (``'t'``), coloured by TPSM output, with the speed caps.

    The rule of each phase is written over it when there are at most 40
    phases; the joints of the pieces are drawn when there are at most 300.
    """
    ax = style_axes(ax, figsize=(7.5, 3.8))
    if against not in ("s", "t"):
        raise ValueError(f"against must be 's' or 't', got {against!r}")
    trace = trajectory.tpsm_trace
    n = 50 if len(trace) <= 400 else max(4, 20_000 // max(1, len(trace)))
    ts = [np.linspace(ph["t0"], ph["t1"], n) for ph in trace]
    if ts:
        smp = trajectory.sample(np.concatenate(ts))
        xs = smp.s if against == "s" else smp.t
        xs, vs = np.split(np.asarray(xs), len(ts)), np.split(np.asarray(smp.speed), len(ts))
    else:
        xs = vs = []
    for out in ("ACC", "CV", "DEC"):
        idx = [k for k, ph in enumerate(trace) if ph["output"] == out]
        if not idx:
            continue
        xy = _joined([np.column_stack([xs[k], vs[k]]) for k in idx])
        ax.plot(xy[:, 0], xy[:, 1], "-", color=TPSM_COLOURS[out], lw=2.6 if len(trace) <= 400 else 1.4, label=out)
    if len(trace) <= 40:
        for k, ph in enumerate(trace):
            m = len(xs[k]) // 2
            ax.annotate(f"r{ph['rule']}", (xs[k][m], vs[k][m]), textcoords="offset points", xytext=(0, 6), fontsize=7,
                        ha="center", color=TPSM_COLOURS[ph["output"]])
    if against == "s":
        caps = [c for c in trajectory.speed_caps if np.isfinite(c[2])]
        if caps:
            seg = _joined([np.array([[s0, cap], [s1, cap]]) for s0, s1, cap, _ in caps])
            ax.plot(seg[:, 0], seg[:, 1], "-", color="0.6", lw=1.0, label="speed limit")
        joints = np.asarray(trajectory.breakpoints_s, dtype=float)[:-1]
        ax.set_xlabel("arc length s (m)")
    else:
        joints = np.asarray(trajectory.breakpoints_t, dtype=float)
        ax.set_xlabel("time t (s)")
    if 0 < len(joints) <= 300:
        ax.vlines(joints, 0, 1, transform=ax.get_xaxis_transform(), color="0.8", lw=0.6, zorder=0)
    ax.set_ylabel("speed (m/s)")
    ax.set_ylim(bottom=0)
    ax.grid(True, lw=0.3)
    ax.legend(loc="lower right", fontsize=8, ncol=4)
    ax.set_title(title or f"Speed profile by TPSM output ({format_amount(float(trajectory.duration), 's')})")
    return ax


def plot_tracking(result, *, title: Optional[str] = None):
    """Desired and actual x and y against time, and the error |E| (log scale), like the paper's Figs. 5 and 6.

    Returns the figure (three axes sharing the time axis).
    """
    import matplotlib.pyplot as plt

    fig, axs = plt.subplots(3, 1, figsize=(7.5, 7.2), sharex=True, constrained_layout=True)
    t = np.asarray(result.t, dtype=float)
    few = len(t) < 3  # a run of one or two samples: show the samples themselves
    for ax, k, name in ((axs[0], 0, "x"), (axs[1], 1, "y")):
        ax.plot(t, result.desired[:, k], "-o" if few else "-", color="0.2", lw=2.2, label=f"{name}_d (desired)")
        ax.plot(t, result.state[:, k], "--o" if few else "--", color="#d1452c", lw=1.6, label=f"{name} (car)")
        ax.set_ylabel(f"{name} (m)")
        ax.grid(True, lw=0.3)
        ax.legend(loc="best", fontsize=8)
    err = np.maximum(np.asarray(result.error, dtype=float), 1e-16)
    axs[2].semilogy(t, err, "-o" if few else "-", color="#1f5fbf", lw=1.6, label="|E| = |(x, y) - (x_d, y_d)|")
    sat = np.asarray(result.saturated) != 0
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
    gz = np.zeros(0)
    if hi_x > lo_x and hi_y > lo_y:
        gx, gy = np.meshgrid(np.linspace(lo_x, hi_x, 60), np.linspace(lo_y, hi_y, 60))
        gz = np.asarray(surface(gx, gy), dtype=float)
        if np.isfinite(gz).any():
            ax.plot_surface(gx, gy, gz, cmap="terrain", alpha=0.55, linewidth=0, antialiased=True)
    zd = surface(result.desired[:, 0], result.desired[:, 1])
    ax.plot(result.desired[:, 0], result.desired[:, 1], zd + 0.05, "-", color="0.1", lw=2.0, label="desired r_d")
    ax.plot(x, y, result.z + 0.05, "--", color="#d1452c", lw=1.8, label="car")
    ax.scatter([x[0]], [y[0]], [result.z[0] + 0.05], color="#d1452c", s=20)
    # a flat stretch: a z range of a twentieth of the view, so that the path lies on the surface, not over it
    z_all = np.concatenate([np.ravel(gz), np.ravel(zd), np.ravel(result.z)])
    z_all = z_all[np.isfinite(z_all)]
    if len(z_all):
        zlo, zhi = float(z_all.min()), float(z_all.max()) + 0.05
        need = 0.05 * max(hi_x - lo_x, hi_y - lo_y, 1e-9)
        if zhi - zlo < need:
            mid = 0.5 * (zlo + zhi)
            ax.set_zlim(mid - need / 2, mid + need / 2)
    label_3d(ax, "x (m)", "y (m)", "z (m)")
    ax.set_box_aspect(None, zoom=0.88)
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title(title or "Path over the terrain")
    return fig


