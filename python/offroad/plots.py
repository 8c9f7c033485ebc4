"""Figures (matplotlib): the local path with its fillets, the speed profile by TPSM output.

Every function draws on the ``ax`` given (or a new figure) and returns the
axes, so figures can be combined and saved by the caller. Nothing here opens a
window: pick a backend as usual (``matplotlib.use("Agg")`` for files only).
"""
from __future__ import annotations

from typing import Optional

import numpy as np

__all__ = ["TPSM_COLOURS", "plot_local_path", "plot_speed_profile", "save_figure"]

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
