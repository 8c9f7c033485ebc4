"""Figures (matplotlib): the local path with its fillets, the speed profile by TPSM output.

Every function draws on the ``ax`` given (or a new figure) and returns the
axes, so figures can be combined and saved by the caller. Nothing here opens a
window: pick a backend as usual (``matplotlib.use("Agg")`` for files only).
"""
from __future__ import annotations

from typing import Optional

import numpy as np

__all__ = ["TPSM_COLOURS", "plot_local_path", "plot_path_3d", "plot_speed_profile", "plot_tracking", "save_figure"]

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
            ax.annotate(f"ρ = {r:.3g} m", (cx, cy), textcoords="offset points", xytext=(6, 6), fontsize=8, color=colour)
    bp = np.concatenate([[0.0], trajectory.breakpoints_s])
    pos, _, _ = trajectory.evaluate(bp)
    ax.plot(pos[:, 0], pos[:, 1], "o", color="k", ms=3.5, zorder=4, label="breakpoints")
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


def save_figure(fig, path, dpi: int = 150) -> None:
    """Saves a figure whole or not at all (a temporary file in the same folder, then a rename)."""
    import os
    import tempfile
    from pathlib import Path

    p = Path(path)
    fd, tmp = tempfile.mkstemp(dir=p.parent, prefix=p.stem + ".", suffix=p.suffix or ".png")
    os.close(fd)
    try:
        fig.savefig(tmp, dpi=dpi)
        os.replace(tmp, p)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
