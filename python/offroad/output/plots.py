"""Figures (matplotlib): terrain, routes, value functions, obstacles, the local path, speed, tracking, replanning.

Every function draws on the ``ax`` given (or a new figure) and returns the
axes or the figure, so figures can be combined and saved by the caller.
Nothing here opens a window: pick a backend as usual (``matplotlib.use("Agg")``
for files only).

Rasters of any size are drawn: what goes to the screen is first reduced by
:func:`downsample` to at most :data:`MAX_PLOT_CELLS` cells (block means for
elevation, block minima for cost-to-go; for obstacles a block is drawn blocked
when at least half its cells are, with its most common reason), straight from
the full array in strips, so that a figure of a 16000 x 16000 grid needs no
full-size temporary. The axes keep the full grid's extent, and a map drawn
from blocks says so. A terrain without obstacle cells or without elevation
data has a one-line note instead (:func:`obstacles_note`, :func:`terrain_note`,
cheap checks on the data), for a report to print in place of the figure.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterator, Optional, Tuple

import numpy as np
from ..base.files import atomic_write_bytes
from ..base.frame import GridFrame
from ..terrain.model import OBSTACLE_REASONS, block_codes

__all__ = [
    "CUSP_LABEL",
    "CUSP_MARKER",
    "MAX_PLOT_CELLS",
    "OBSTACLE_COLOURS",
    "REPLAN_COLOURS",
    "REVERSE_LABEL",
    "REVERSE_STYLE",
    "ROUTE_COLOURS",
    "TPSM_COLOURS",
    "Downsampled",
    "downsample",
    "empty_note",
    "grid_extent",
    "obstacles_note",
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
    "terrain_note",
]

#: Colours of the paper's three destinations.
ROUTE_COLOURS = {"red": "#d62728", "green": "#2ca02c", "blue": "#1f4fd6"}

#: Colours of the TPSM outputs in the figures.
TPSM_COLOURS = {"ACC": "#2a9d3f", "CV": "#1f5fbf", "DEC": "#d1452c"}

#: Most cells of a raster that a figure draws: 1000 x 1000, more than the pixels of a square map of this module
#: saved at 110 dpi (0.26-0.46 Mpx, the report's) or at 150 dpi (0.48-0.86 Mpx, :func:`save_figure`'s).
MAX_PLOT_CELLS = 1_000_000

#: Cells of the 3-D terrain surface (about 120 x 120).
_SURFACE_CELLS = 120 * 120
#: Cells of the grid the contour lines are traced on.
_CONTOUR_CELLS = 250_000
#: Elements of the full array read at a time by the reductions (a strip of rows).
_STRIP_CELLS = 1 << 21

#: Colour of nodata cells on the elevation map.
_NODATA_COLOUR = "#5a4a6a"

_HOW = ("mean", "min", "max", "code")


# --------------------------------------------------------------------------------------
# Rasters for display
# --------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Downsampled:
    """A raster reduced for display by :func:`downsample`.

    ``data[i, j]`` stands for the block of ``step = (fr, fc)`` cells whose
    first cell is ``(i * fr, j * fc)`` of the full array of ``shape``; the
    last row and column of blocks hold what is left (they may be partial).
    With ``step == (1, 1)``, ``data`` is the input array itself (no copy).
    """

    data: np.ndarray
    step: Tuple[int, int]
    shape: Tuple[int, int]
    how: str

    @property
    def downsampled(self) -> bool:
        """True when blocks hold more than one cell."""
        return self.step != (1, 1)

    def extent(self, terrain, scale: float = 1.0, *, offset=(0, 0)):
        """``imshow`` extent (left, right, bottom, top) of the blocks in the terrain's metric frame, times ``scale``.

        The frame is :meth:`offroad.Terrain.metric_xy_of`'s, at the outer edges
        of the blocks; ``offset`` = (row, col) of this array's first cell in the
        terrain's grid (a window of it). Partial blocks are drawn whole: the image
        may reach past the grid by less than one block, so set the axes limits to
        the grid's extent (:func:`grid_extent`).
        """
        fr, fc = self.step
        nbr, nbc = self.data.shape
        r0, c0 = offset
        x, y = terrain.metric_xy_of(np.array([r0 + nbr * fr - 0.5, r0 - 0.5]),
                                    np.array([c0 - 0.5, c0 + nbc * fc - 0.5]))
        return [float(v) * scale for v in (x[0], x[1], y[0], y[1])]

    def centres(self, terrain, scale: float = 1.0):
        """(x, y): 1-D arrays of the block centres (the middle of the cells each block holds), times ``scale``.

        For an array of the terrain's whole grid, in its metric frame (:meth:`offroad.Terrain.metric_xy_of`).
        """
        rows, cols = self.shape
        fr, fc = self.step
        nbr, nbc = self.data.shape
        c_first = np.arange(nbc) * fc
        r_first = np.arange(nbr) * fr
        x, _ = terrain.metric_xy_of(0.0, 0.5 * (c_first + np.minimum(c_first + fc, cols) - 1))
        _, y = terrain.metric_xy_of(0.5 * (r_first + np.minimum(r_first + fr, rows) - 1), 0.0)
        return x * scale, y * scale


def _pair(cell_size) -> Tuple[float, float]:
    if np.ndim(cell_size) == 0:
        return float(cell_size), float(cell_size)
    dx, dy = cell_size
    return float(dx), float(dy)


def _block_step(shape, max_cells: int) -> int:
    """The least block side f with ceil(rows / f) * ceil(cols / f) <= max_cells (a binary search: that count falls with f)."""
    rows, cols = (int(v) for v in shape)
    if rows * cols <= max_cells:
        return 1
    lo, hi = max(1, math.isqrt(rows * cols // max_cells)), max(rows, cols)  # lo fails (or is 1), hi gives one block
    while lo < hi:
        f = (lo + hi) // 2
        if -(-rows // f) * -(-cols // f) <= max_cells:
            hi = f
        else:
            lo = f + 1
    return lo


def downsample(a, max_cells: Optional[int] = MAX_PLOT_CELLS, how: str = "mean", *,
               step: Optional[int] = None) -> Downsampled:
    """A 2-D array reduced to at most ``max_cells`` cells for display, in square blocks of ``f x f`` cells.

    Parameters
    ----------
    a : (rows, cols) array_like
        Any 2-D array: read in strips of rows, never copied whole (a view, a
        memmap or ``np.broadcast_to`` stays cheap).
    max_cells : int or None
        The most cells of the result; ``f`` is the smallest block side that
        fits. ``None``: no limit (``f = 1``, unless ``step`` is given).
    how : str
        How a block becomes one value:
        ``'mean'`` the mean of its finite cells, NaN where it has none (elevation);
        ``'min'`` / ``'max'`` the least / greatest cell, NaN ignored (``'min'`` for
        cost-to-go: a block reaches the goal when one of its cells does);
        ``'code'`` for obstacle codes (uint8) or a blocked mask (bool): blocked
        when at least half the block's cells are, with its most common code (a
        tie: the lower code, the precedence of the terrain's codes), else 0.
    step : int, optional
        Force the block side ``f`` (then ``max_cells`` is not used).

    Returns
    -------
    Downsampled
        ``.data`` (``ceil(rows / f) x ceil(cols / f)``; float64 for 'mean', else
        ``a``'s dtype), ``.step`` ``(f, f)``, ``.shape`` of ``a`` and
        ``.extent(terrain)`` / ``.centres(terrain)`` in the terrain's metric frame.
    """
    if how not in _HOW:
        raise ValueError(f"how must be one of {', '.join(_HOW)}, got {how!r}")
    a = a if isinstance(a, np.ndarray) else np.asarray(a)
    if a.ndim != 2 or a.size == 0:
        raise ValueError(f"downsample needs a non-empty 2-D array, got shape {a.shape}")
    if how == "code" and a.dtype not in (np.uint8, np.bool_):
        raise ValueError(f"how='code' needs uint8 obstacle codes or a bool mask, got dtype {a.dtype}")
    rows, cols = a.shape
    if step is not None:
        f = int(step)
        if f < 1:
            raise ValueError(f"step must be a positive integer, got {step!r}")
    elif max_cells is None:
        f = 1
    else:
        if max_cells < 1:
            raise ValueError(f"max_cells must be at least 1, got {max_cells!r}")
        f = _block_step(a.shape, int(max_cells))
    if f == 1:
        return Downsampled(a, (1, 1), (rows, cols), how)
    nbr, nbc = -(-rows // f), -(-cols // f)
    out = np.empty((nbr, nbc), dtype=np.float64 if how == "mean" else a.dtype)
    per = max(1, _STRIP_CELLS // max(1, cols * f))  # block rows per strip
    for b0 in range(0, nbr, per):
        b1 = min(nbr, b0 + per)
        r0, r1 = b0 * f, min(rows, b1 * f)
        full = (r1 - r0) // f  # block rows of f cells in this strip (the grid's last may be partial)
        if full:
            out[b0:b0 + full] = _reduce_rows(a[r0:r0 + full * f], f, f, how)
        if b0 + full < b1:
            out[b0 + full:b1] = _reduce_rows(a[r0 + full * f:r1], r1 - r0 - full * f, f, how)
    return Downsampled(out, (f, f), (rows, cols), how)


def _reduce_rows(strip, fh: int, fw: int, how: str) -> np.ndarray:
    """One value per block of ``fh`` rows x ``fw`` columns of ``strip`` (rows a multiple of fh; a partial last column).

    Rows are reduced first (a streaming pass over whole rows), then the column
    blocks with ``reduceat`` on what is left (``fh`` times smaller).
    """
    if how == "code":

        return block_codes(strip, fh, fw)
    n, cols = strip.shape
    b = strip.reshape(n // fh, fh, cols)
    starts = np.arange(0, cols, fw)
    if how == "mean":
        x = b if b.dtype == np.float64 else b.astype(np.float64)
        rows = x.sum(axis=1)
        if np.isfinite(rows).all():  # no NaN or inf in the strip: one pass
            width = np.diff(np.append(starts, cols))
            return np.add.reduceat(rows, starts, axis=1) / (fh * width)
        ok = np.isfinite(x)
        total = np.add.reduceat(np.where(ok, x, 0.0).sum(axis=1), starts, axis=1)
        count = np.add.reduceat(ok.sum(axis=1), starts, axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(count > 0, total / np.maximum(count, 1), np.nan)
    if b.dtype.kind == "f":
        f = np.fmin if how == "min" else np.fmax  # NaN ignored
    else:
        f = np.minimum if how == "min" else np.maximum
    return f.reduceat(f.reduce(b, axis=1), starts, axis=1)


def _strips(a) -> Iterator[np.ndarray]:
    """Row strips of ``a`` of about :data:`_STRIP_CELLS` elements (views)."""
    rows, cols = a.shape
    per = max(1, _STRIP_CELLS // max(1, cols))
    for r0 in range(0, rows, per):
        yield a[r0:r0 + per]


def _finite_stats(a, *, positive: bool = False) -> Tuple[int, float, float]:
    """(finite cells, least, greatest finite value) of ``a``, read in strips; NaN, NaN when there is no such value.

    With ``positive``, the least and greatest are of the finite values over 0 (a log colour scale).
    """
    n, lo, hi = 0, np.inf, -np.inf
    for s in _strips(a):
        mn, mx = float(s.min()), float(s.max())
        if np.isfinite(mn) and np.isfinite(mx):  # NaN would show in both: every cell is finite
            n += s.size
            if positive and mn <= 0:
                if mx <= 0:
                    continue
                mn = float(np.where(s > 0, s, np.inf).min())
            lo, hi = min(lo, mn), max(hi, mx)
            continue
        ok = np.isfinite(s)
        k = int(np.count_nonzero(ok))
        n += k
        if positive:
            ok &= s > 0
        if k and ok.any():
            lo = min(lo, float(np.where(ok, s, np.inf).min()))
            hi = max(hi, float(np.where(ok, s, -np.inf).max()))
    return (n, lo, hi) if lo <= hi else (n, float("nan"), float("nan"))


def _coarser(d: Downsampled, max_cells: int) -> Downsampled:
    """``d`` reduced further to at most ``max_cells`` blocks (blocks of blocks: the mean of means, and so on)."""
    c = downsample(d.data, max_cells, d.how)
    if not c.downsampled:
        return d
    return Downsampled(c.data, (d.step[0] * c.step[0], d.step[1] * c.step[1]), d.shape, d.how)


def grid_extent(terrain, scale: float = 1.0):
    """(left, right, bottom, top) of the whole grid in the terrain's metric frame (cell edges), times ``scale``."""
    rows, cols = terrain.shape
    x, y = terrain.metric_xy_of(np.array([rows - 0.5, -0.5]), np.array([-0.5, cols - 0.5]))
    return [float(v) * scale for v in (x[0], x[1], y[0], y[1])]


def _units(terrain) -> Tuple[float, str]:
    """(scale, unit) of the map axes: km for grids of 2 km or more, else m."""
    rows, cols = terrain.shape
    dx, dy = _pair(terrain.cell_size)
    return (1e-3, "km") if max(cols * dx, rows * dy) >= 2000.0 else (1.0, "m")


def _cells_xy(terrain, cells, scale: float):
    cells = np.asarray(cells).reshape(-1, 2)
    x, y = terrain.metric_xy_of(cells[:, 0], cells[:, 1])
    return np.asarray(x, dtype=float) * scale, np.asarray(y, dtype=float) * scale


def _hillshade(z, dx, dy, azimuth=315.0, altitude=45.0):
    """Shading in 0..1 of a (display-sized) elevation array; NaN cells take the mean, an axis of one cell is flat.

    The usual ``sin(alt) cos(slope) + cos(alt) sin(slope) cos(az - aspect)``
    written with the gradient alone (no angles), in float32 and in place.
    """
    z = np.asarray(z)
    ok = np.isfinite(z)
    zz = np.where(ok, z, float(z[ok].mean()) if ok.any() else 0.0).astype(np.float32)
    del ok
    gy = np.gradient(zz, dy, axis=0) if zz.shape[0] > 1 else np.zeros_like(zz)
    gx = np.gradient(zz, dx, axis=1) if zz.shape[1] > 1 else np.zeros_like(zz)
    del zz
    az, alt = np.radians(azimuth), np.radians(altitude)
    # slope = atan(|g|), aspect = atan2(-gx, gy): cos(slope) = 1 / n, sin(slope) cos(az - aspect) = (cos az gy - sin az gx) / n
    out = gy * np.float32(np.cos(alt) * np.cos(az))
    out -= gx * np.float32(np.cos(alt) * np.sin(az))
    out += np.float32(np.sin(alt))
    gx *= gx
    gy *= gy
    gx += gy
    del gy
    gx += 1.0
    np.sqrt(gx, out=gx)
    out /= gx
    return np.clip(out, 0.0, 1.0, out=out)


def _proportion(terrain) -> float:
    """Height over width of the grid on the ground."""
    rows, cols = terrain.shape
    dx, dy = _pair(terrain.cell_size)
    return (rows * dy) / (cols * dx)


def _shape_kind(terrain) -> str:
    """'tall' (more than twice as high as wide on the ground), 'wide' (less than half as high) or 'normal'."""
    r = _proportion(terrain)
    return "tall" if r > 2.0 else ("wide" if r < 0.5 else "normal")


def _map_layout(terrain, base, colorbar: bool = False) -> Tuple[Tuple[float, float], str]:
    """(figsize, kind) of a one-map figure: 'tall' and 'wide' grids get a figure of their proportions.

    A tall map has its legend (and colour bar) to its right, a wide one below it.
    """
    w, h = base
    r = _proportion(terrain)
    kind = _shape_kind(terrain)
    if kind == "tall":
        return (max(4.4, (h - 1.4) / r + 3.4 + (1.0 if colorbar else 0.0)), h), kind
    if kind == "wide":
        return (w, max(2.4, (w - 1.2) * r + 2.0 + (0.8 if colorbar else 0.0))), kind
    return (w, h), kind


def _map_axes(ax, terrain, scale, unit):
    """Labels, equal aspect and the limits of the whole grid on a map; few ticks across a narrow strip."""
    from matplotlib.ticker import MaxNLocator

    ext = grid_extent(terrain, scale)
    ax.set_xlim(ext[0], ext[1])
    ax.set_ylim(ext[2], ext[3])
    ax.set_aspect("equal")
    ax.set_xlabel(f"x ({unit}, east)")
    ax.set_ylabel(f"y ({unit}, north)")
    kind, r = _shape_kind(terrain), _proportion(terrain)
    if kind == "tall":
        ax.set_anchor("E")  # next to the legend or colour bar on its right
        ax.xaxis.set_major_locator(MaxNLocator(nbins=max(1, int(6 / r)) + 1))
        ax.tick_params(axis="x", labelrotation=90)
    elif kind == "wide":
        ax.yaxis.set_major_locator(MaxNLocator(nbins=max(1, int(6 * r)) + 1))


def _map_legend(fig, ax, kind: str, own: bool, handles=None, **kw):
    """The legend inside the map, or beside (tall) / below (wide) a narrow map that has its figure to itself."""
    if handles is None:
        handles, labels = ax.get_legend_handles_labels()
    else:
        labels = [h.get_label() for h in handles]
    if own and kind == "tall":
        kw.pop("loc", None)
        return fig.legend(handles, labels, loc="outside right center", **kw)
    if own and kind == "wide":
        kw.pop("loc", None)
        kw.setdefault("ncol", 3)
        return fig.legend(handles, labels, loc="outside lower center", **kw)
    kw.setdefault("loc", "best")
    return ax.legend(handles, labels, **kw)


def _map_colorbar(fig, ax, im, kind: str, label: str):
    if kind == "wide":
        return fig.colorbar(im, ax=ax, location="bottom", shrink=0.6, aspect=40, label=label)
    return fig.colorbar(im, ax=ax, shrink=0.85, label=label)


def _map_title(fig, ax, own: bool, text: str, fontsize=None):
    """A map's title: over the figure when the figure is the map's (a narrow map would clip it), else over the axes."""
    if own:
        fig.suptitle(_wrap(text, fig.get_figwidth(), fontsize or 12), fontsize=fontsize)
    else:
        ax.set_title(text, fontsize=fontsize)


def _wrap(text: str, width_in: float, fontsize: float) -> str:
    """``text`` broken into lines that fit ``width_in`` inches at ``fontsize`` points (about 0.62 em a character)."""
    import textwrap

    per_line = max(20, int(0.92 * width_in * 72 / (0.62 * fontsize)))
    return "\n".join(textwrap.fill(line, per_line) for line in text.split("\n"))


def _blocks_label(d: Downsampled, what: str = "mean") -> str:
    f = d.step[0]
    return f" ({what} of {f} x {f} cell blocks)" if d.downsampled else ""


#: What a map of obstacles drawn from blocks shows (after the block's size).
_BLOCKED_RULE = "drawn blocked where at least half the cells are"


def _obstacle_blocks_label(d: Downsampled) -> str:
    """' (8 x 8 cell blocks, drawn blocked where at least half the cells are)' for a map drawn from blocks, else ''."""
    f = d.step[0]
    return f" ({f} x {f} cell blocks, {_BLOCKED_RULE})" if d.downsampled else ""


def _shaded_relief(ax, terrain, scale, max_cells, *, vmax=1.3, alpha=0.9, tint=True):
    """Hillshade (and a translucent elevation tint) of the terrain, from its block means. Returns the Downsampled."""
    dx, dy = _pair(terrain.cell_size)
    d = downsample(terrain.elevation, max_cells, "mean")
    ext = d.extent(terrain, scale)
    ax.imshow(_hillshade(d.data, dx * d.step[1], dy * d.step[0]), extent=ext, origin="upper", cmap="gray",
              vmin=0, vmax=vmax, alpha=alpha, interpolation="nearest" if d.data.size < 2500 else "antialiased")
    if tint and np.isfinite(d.data).any():
        ax.imshow(d.data.astype(np.float32), extent=ext, origin="upper", cmap="terrain", alpha=0.35,
                  interpolation="nearest" if d.data.size < 2500 else "antialiased")
    return d


def _mark_empty(fig, note: str) -> None:
    fig._offroad_empty_note = note


def empty_note(fig) -> Optional[str]:
    """The one line that says why a figure of this module shows nothing, or None when it shows something.

    :func:`plot_obstacles` of a terrain without obstacle cells and
    :func:`plot_terrain` of a terrain without elevation data carry such a
    note. To skip drawing such a figure, ask the data first:
    :func:`obstacles_note`, :func:`terrain_note`. Accepts a figure or an Axes.
    """
    fig = fig if hasattr(fig, "savefig") else getattr(fig, "figure", fig)
    return getattr(fig, "_offroad_empty_note", None)


def _every_cell(shape, what: str, state: str) -> str:
    """'WHAT: the one cell is STATE' or 'WHAT: all N cells (rows x cols) are STATE'."""
    rows, cols = shape
    if rows * cols == 1:
        return f"{what}: the one cell is {state}"
    return f"{what}: all {_count(rows * cols)} cells ({rows} x {cols}) are {state}"


def obstacles_note(terrain) -> Optional[str]:
    """``'no obstacle cells: all N cells are free'`` when the terrain has no obstacle, else None.

    The cheap check (no drawing; it stops at the first strip of rows with an
    obstacle) behind :func:`plot_obstacles`' empty note: call it first to skip the figure.
    """
    if any(s.any() for s in _strips(terrain.obstacles)):
        return None
    return _every_cell(terrain.shape, "no obstacle cells", "free")


def terrain_note(terrain) -> Optional[str]:
    """``'no elevation data: all N cells are nodata'`` when no cell has an elevation, else None.

    The cheap check (no drawing; it stops at the first strip of rows with an
    elevation) behind :func:`plot_terrain`'s empty note: call it first to skip the figure.
    """
    if any(np.isfinite(s).any() for s in _strips(terrain.elevation)):
        return None
    return _every_cell(terrain.shape, "no elevation data", "nodata")


def _count(n: int) -> str:
    return f"{int(n):,}".replace(",", "\u2009")  # thin space between thousands


def _percent(frac: float) -> str:
    if frac <= 0:
        return "0%"
    if frac >= 1:
        return "100%"
    if frac < 0.001:
        return "under 0.1%"
    if frac > 0.999:
        return "over 99.9%"
    return f"{100 * frac:.1f}%"


#: Where a quantity of a title moves to a larger unit: unit -> (from, size, larger unit, decimals).
_LARGER_UNIT = {"m": (10_000.0, 1e3, "km", 1), "s": (3600.0, 3600.0, "h", 2)}


def _amount(v: float, unit: str) -> str:
    """A length or a duration for a title: '0.012 m', '74.1 m', '2400 m', '12.3 km'; '3.5 s', '250 s', '1.25 h'.

    Three significant digits under 100, whole units from 100, the larger unit
    from 10 km or one hour; '?' when not finite.
    """
    if not np.isfinite(v):
        return "?"
    if unit in _LARGER_UNIT:
        at, size, larger, decimals = _LARGER_UNIT[unit]
        if abs(v) >= at:
            return f"{v / size:.{decimals}f} {larger}"
    if abs(v) >= 100:
        return f"{v:.0f} {unit}"
    return f"{v:.3g} {unit}"


def _axes(ax, **kw):
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt

    _, ax = plt.subplots(figsize=kw.get("figsize", (6.4, 5.2)), constrained_layout=True)
    return ax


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
    ax = _axes(ax)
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
    ax.set_title(title or f"Local path: {_amount(length, 'm')}, {len(pieces)} piece{'s' if len(pieces) != 1 else ''}")
    return ax


def plot_speed_profile(trajectory, ax=None, *, against: str = "s", title: Optional[str] = None):
    """Speed along the path (``against='s'``) or in time (``'t'``), coloured by TPSM output, with the speed caps.

    The rule of each phase is written over it when there are at most 40
    phases; the joints of the pieces are drawn when there are at most 300.
    """
    ax = _axes(ax, figsize=(7.5, 3.8))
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
    ax.set_title(title or f"Speed profile by TPSM output ({_amount(float(trajectory.duration), 's')})")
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


def _label_3d(ax, xlabel, ylabel, zlabel):
    """Axis labels of a 3-D axes set off their tick labels (the z label clear of the z ticks and the figure's edge)."""
    ax.set_xlabel(xlabel, labelpad=6)
    ax.set_ylabel(ylabel, labelpad=6)
    ax.set_zlabel(zlabel, labelpad=10)
    ax.tick_params(axis="z", pad=4)
    from matplotlib.ticker import MaxNLocator

    ax.zaxis.set_major_locator(MaxNLocator(4))  # the z axis is short: more ticks would run into each other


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
    _label_3d(ax, "x (m)", "y (m)", "z (m)")
    ax.set_box_aspect(None, zoom=0.88)
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title(title or "Path over the terrain")
    return fig


# --------------------------------------------------------------------------------------
# Maps of the grid
# --------------------------------------------------------------------------------------

def _no_data(ax, text, **kw):
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center", fontsize=11, color="0.3",
            bbox=dict(boxstyle="round", fc="white", ec="0.7"), **kw)


def plot_terrain(terrain, *, title: Optional[str] = None, stride: Optional[int] = None,
                 max_cells: int = MAX_PLOT_CELLS):
    """The terrain as a 3-D surface and as a contour map (the paper's Fig. 2). Returns the figure.

    The map shows block means of at most ``max_cells`` cells (see
    :func:`downsample`), the surface about 120 x 120 (or blocks of ``stride``
    cells). Works on any grid: one cell, a flat or nodata-only terrain (no
    contours then), a huge one. Without elevation data the figure carries an
    :func:`empty_note` (:func:`terrain_note` tells before drawing).
    """
    import matplotlib.pyplot as plt

    z = terrain.elevation
    rows, cols = z.shape
    dx, dy = _pair(terrain.cell_size)
    scale, unit = _units(terrain)
    n_finite, zmin, zmax = _finite_stats(z)
    n_bad = z.size - n_finite
    has_data = n_finite > 0
    relief = zmax - zmin if has_data else float("nan")
    kind = _shape_kind(terrain)
    fig, ax3, ax = _terrain_figure(plt, terrain, kind)
    # bounded colours: a flat terrain gets a 1 m wide colour range around its height
    vmin, vmax = (zmin, zmax) if relief > 0 else ((zmin - 0.5, zmax + 0.5) if has_data else (0.0, 1.0))
    ext = grid_extent(terrain, scale)
    # --- the map's blocks first: the surface and the contours are drawn from them
    d = downsample(z, max_cells, "mean")
    surf = downsample(z, None, "mean", step=stride) if stride else _coarser(d, _SURFACE_CELLS)
    _terrain_surface(ax3, terrain, surf, ext, scale, (vmin, vmax) if has_data else None, relief, zmin, zmax)
    _terrain_surface_axes(ax3, (cols * dx, rows * dy), ext, unit, kind)
    if has_data:
        _terrain_contour_map(plt, fig, ax, terrain, d, scale, kind, (vmin, vmax), relief, zmin, zmax, n_bad)
    else:
        if kind == "normal":
            _no_data(ax, "no elevation data:\nevery cell is nodata")
        _mark_empty(fig, _every_cell(terrain.shape, "no elevation data", "nodata"))
    _map_axes(ax, terrain, scale, unit)
    if d.downsampled:
        ax.set_title(f"map: {_blocks_label(d).strip()[1:-1]}", fontsize=9)
    what = f"relief {_amount(relief, 'm')}" if has_data else "no elevation data"
    nodata = f", {_percent(n_bad / z.size)} nodata" if has_data and n_bad else ""
    fig.suptitle(_wrap(title or f"Terrain: {rows} x {cols} cells of {dx:.3g} x {dy:.3g} m, {what}{nodata}",
                       fig.get_figwidth(), 12))
    return fig


def _terrain_figure(plt, terrain, kind: str):
    """(figure, 3-D axes, map axes) of :func:`plot_terrain` (``plt``: matplotlib.pyplot), laid out for its shape."""
    if kind == "wide":  # a wide strip: the surface over the map
        fig = plt.figure(figsize=(9.0, max(5.5, 9.0 * _proportion(terrain) + 5.0)), constrained_layout=True)
        gs = fig.add_gridspec(2, 1, height_ratios=(1.3, 1))
    else:  # side by side; a tall strip leaves the surface more room
        fig = plt.figure(figsize=(10.5, 6.4) if kind == "tall" else (12.5, 5.4), constrained_layout=True)
        gs = fig.add_gridspec(1, 2, width_ratios=(2.2, 1) if kind == "tall" else (1, 1))
    ax3, ax = fig.add_subplot(gs[0], projection="3d"), fig.add_subplot(gs[1])
    # constrained layout does not see the 3-D axes' z label: leave room for it between the panels
    fig.get_layout_engine().set(wspace=0.07, hspace=0.05)
    return fig, ax3, ax


def _terrain_surface(ax3, terrain, surf, ext, scale, vrange, relief, zmin, zmax) -> None:
    """The 3-D surface of the blocks ``surf`` (``vrange`` None: no elevation data, a note instead)."""
    # --- 3-D surface
    if vrange is None:
        ax3.text2D(0.5, 0.5, "no elevation data", transform=ax3.transAxes, ha="center", va="center", color="0.3")
        return
    vmin, vmax = vrange
    x, y = surf.centres(terrain, scale)
    zs = surf.data
    if len(x) < 2:  # one column of blocks: a strip between the grid's edges
        x = np.array(ext[:2])
        zs = np.repeat(zs, 2, axis=1)
    if len(y) < 2:
        y = np.array([ext[3], ext[2]])
        zs = np.repeat(zs, 2, axis=0)
    X, Y = np.meshgrid(x, y)
    ax3.plot_surface(X, Y, np.ma.masked_invalid(zs), cmap="terrain", vmin=vmin, vmax=vmax, linewidth=0,
                     antialiased=True, rstride=1, cstride=1)
    if relief == 0:
        ax3.set_zlim(zmin - 0.5, zmax + 0.5)


def _terrain_surface_axes(ax3, size, ext, unit, kind: str) -> None:
    """Limits, labels, proportions and view of the 3-D axes of :func:`plot_terrain` (``size``: the grid's sides, m)."""
    ax3.set_xlim(ext[0], ext[1])
    ax3.set_ylim(ext[2], ext[3])
    _label_3d(ax3, f"x ({unit})", f"y ({unit})", "z (m)")
    # true horizontal proportions, but neither side under a quarter of the other (a strip stays visible)
    sx, sy = size
    big = max(sx, sy)
    # a 3-D axes draws in a square: a long strip seen across its length may fill more of a wide panel
    ax3.set_box_aspect((max(sx, big / 4), max(sy, big / 4), big * 0.35), zoom=1.5 if kind == "wide" else 0.82)
    if kind != "normal":  # the long side across the view, few ticks on the short one
        from matplotlib.ticker import MaxNLocator

        ax3.view_init(elev=35, azim=-80 if kind == "wide" else -10)
        (ax3.yaxis if kind == "wide" else ax3.xaxis).set_major_locator(MaxNLocator(3))


def _terrain_contour_map(plt, fig, ax, terrain, d, scale, kind: str, vrange, relief, zmin, zmax, n_bad: int) -> None:
    """The elevation map of the blocks ``d`` with its colour bar, nodata legend and contours."""
    # --- map with contours
    vmin, vmax = vrange
    cmap = plt.get_cmap("terrain").with_extremes(bad=_NODATA_COLOUR)  # nodata apart from the white peaks
    im = ax.imshow(d.data.astype(np.float32), extent=d.extent(terrain, scale), origin="upper", cmap=cmap,
                   vmin=vmin, vmax=vmax, interpolation="nearest" if d.data.size < 2500 else "antialiased")
    if n_bad:
        from matplotlib.patches import Patch

        label = "nodata" + (" (a block with no elevation)" if d.downsampled else "")
        ax.legend(handles=[Patch(color=_NODATA_COLOUR, label=label)], loc="upper right", fontsize=8)
    _map_colorbar(fig, ax, im, kind, "elevation (m)")
    c = _coarser(d, _CONTOUR_CELLS)
    levels = np.unique(np.linspace(zmin, zmax, 16)) if relief > 0 else []
    if len(levels) >= 2 and min(c.data.shape) >= 2 and np.count_nonzero(np.isfinite(c.data)) >= 4:
        cx, cy = c.centres(terrain, scale)
        ax.contour(cx, cy, np.ma.masked_invalid(c.data), levels=levels, colors="k", linewidths=0.4, alpha=0.6)


#: Colour (and opacity) of the obstacles under the routes.
_ROUTE_OBSTACLES = ("#000000", 0.5)


def plot_routes(terrain, routes, start, goals, *, title: Optional[str] = None, ax=None,
                max_cells: int = MAX_PLOT_CELLS):
    """Routes from one start to several goals under dry and wet limits (the paper's Fig. 3).

    ``routes`` is a list of dicts with ``name`` (a goal name, coloured by
    :data:`ROUTE_COLOURS` when it is red/green/blue), ``condition`` ('dry' solid,
    'wet' dashed) and ``route``; ``goals`` maps names to cells. Unreachable
    routes are listed in the legend, marked with a cross at their goal when
    ``goals`` has it; a route of one cell (start = goal) is a dot. The shaded
    relief and the obstacles are drawn from at most ``max_cells`` blocks
    (:func:`downsample`; the legend says when the obstacles are).
    """
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    size, kind = _map_layout(terrain, (8.4, 7.0))
    own = ax is None
    if own:
        fig, ax = plt.subplots(figsize=size, constrained_layout=True)
    else:
        fig = ax.figure
    scale, unit = _units(terrain)
    _shaded_relief(ax, terrain, scale, max_cells)
    blocked = downsample(terrain.obstacles, max_cells, "code")
    extra = []
    if np.any(blocked.data):
        colour, alpha = _ROUTE_OBSTACLES
        ax.imshow(np.ma.masked_equal(blocked.data != 0, False), extent=blocked.extent(terrain, scale),
                  origin="upper", cmap=ListedColormap([colour]), alpha=alpha, vmin=0, vmax=1,
                  interpolation="nearest")
        extra.append(Patch(color=colour, alpha=alpha, label="obstacle" + _obstacle_blocks_label(blocked)))
    palette = list(ROUTE_COLOURS.values())
    for k, item in enumerate(routes):
        name, cond, r = item["name"], item["condition"], item["route"]
        colour = ROUTE_COLOURS.get(name, palette[k % len(palette)])
        style = "-" if cond == "dry" else "--"
        if r.reachable:
            x, y = _cells_xy(terrain, r.cells, scale)
            ax.plot(x, y, style, color=colour, lw=2.2 if cond == "dry" else 1.8, marker="o" if len(x) == 1 else None,
                    label=f"{name} {cond}: {_amount(r.length_m, 'm')}, max {r.max_slope_deg:.2f} deg")
        elif name in goals:
            gx, gy = _cells_xy(terrain, goals[name], scale)
            ax.plot(gx, gy, "x", color=colour, ms=14, mew=3, label=f"{name} {cond}: unreachable")
        else:  # no goal cell to mark: listed all the same
            ax.plot([], [], ls="none", color=colour, label=f"{name} {cond}: unreachable")
    sx, sy = _cells_xy(terrain, start, scale)
    ax.plot(sx, sy, "o", color="k", mfc="yellow", ms=11, label="start", zorder=5)
    for name, cell in goals.items():
        gx, gy = _cells_xy(terrain, cell, scale)
        ax.plot(gx, gy, "*", color=ROUTE_COLOURS.get(name, "k"), mec="k", ms=16, zorder=5)
        ax.annotate(name, (gx[0], gy[0]), textcoords="offset points", xytext=(8, 6), fontsize=9, weight="bold")
    _map_axes(ax, terrain, scale, unit)
    handles, _ = ax.get_legend_handles_labels()
    _map_legend(fig, ax, kind, own, handles=handles + extra, fontsize=7.5, framealpha=0.85)
    _map_title(fig, ax, own, title or "Routes: dry (solid) and wet (dashed) slope limits")
    return fig


def plot_values(terrain, solution, *, title: Optional[str] = None, start=None, max_cells: int = MAX_PLOT_CELLS):
    """The cost-to-go V of a solution (log colour scale), unreachable cells shown grey, with the goal.

    Drawn from block minima of at most ``max_cells`` blocks (a block is
    coloured when one of its cells reaches the goal); the share of cells that
    reach the goal is counted on the full grid.
    """
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    size, kind = _map_layout(terrain, (8.0, 6.4), colorbar=True)
    fig, ax = plt.subplots(figsize=size, constrained_layout=True)
    v = solution.values if isinstance(solution.values, np.ndarray) else np.asarray(solution.values, dtype=float)
    scale, unit = _units(terrain)
    d = downsample(v, max_cells, "min")
    ext = d.extent(terrain, scale)
    small = np.asarray(d.data, dtype=float)
    reach_small = np.isfinite(small)
    ax.imshow(reach_small, extent=ext, origin="upper", cmap="Greys_r", vmin=-1, vmax=1.5, interpolation="nearest")
    n_finite, lo, hi = _finite_stats(v, positive=True)
    coloured = reach_small & (small > 0)
    if coloured.any() and np.isfinite(lo):
        if not hi > lo:  # one value: a decade around it
            lo, hi = lo / np.sqrt(10.0), hi * np.sqrt(10.0)
        im = ax.imshow(np.where(coloured, small, np.nan).astype(np.float32), extent=ext, origin="upper", cmap="viridis",
                       norm=LogNorm(vmin=lo, vmax=hi), interpolation="nearest" if small.size < 2500 else "antialiased")
        _map_colorbar(fig, ax, im, kind, "cost to go V (log scale)")
    gx, gy = _cells_xy(terrain, solution.goal, scale)
    ax.plot(gx, gy, "*", color="w", mec="k", ms=16, label="goal")
    if start is not None:
        sx, sy = _cells_xy(terrain, start, scale)
        ax.plot(sx, sy, "o", color="k", mfc="yellow", ms=10, label="start")
    limit = float(solution.slope_limit)
    lim = "no slope limit" if not np.isfinite(limit) else f"slope limit {np.degrees(np.arctan(limit)):.2f} deg"
    total = int(v.size)
    if n_finite <= 1:
        reach = "no other cell reaches the goal"
    else:
        reach = f"{_percent(n_finite / total)} of cells reach the goal (grey: cannot)"
    _map_axes(ax, terrain, scale, unit)
    _map_title(fig, ax, True, title or f"Cost to go, {lim}: {reach}{_blocks_label(d, 'least')}", fontsize=10)
    _map_legend(fig, ax, kind, True, fontsize=8, **({"loc": "lower right"} if kind == "normal" else {}))
    return fig


#: Colours of the obstacle reasons in :func:`plot_obstacles`.
OBSTACLE_COLOURS = {"nodata": "#000000", "water": "#2b7bba", "building": "#b8322a", "vegetation": "#2f8f3a",
                    "wetland": "#7fc8b7", "developed": "#e39b2f", "steep": "#8c6bb1", "user": "#ff00aa"}


def plot_obstacles(terrain, *, title: Optional[str] = None, max_cells: int = MAX_PLOT_CELLS):
    """The obstacle cells coloured by reason (water, building, vegetation, nodata, steep, ...).

    A map downsampled to at most ``max_cells`` blocks draws a block blocked
    when at least half its cells are, in the colour of its most common reason
    (the title says so); the counts in the legend are of the full grid's cells
    (:meth:`offroad.Terrain.obstacle_counts`). A terrain without obstacles
    gives a figure with an :func:`empty_note` (and the words on the map);
    :func:`obstacles_note` tells before drawing.
    """
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch


    size, kind = _map_layout(terrain, (8.0, 6.4))
    fig, ax = plt.subplots(figsize=size, constrained_layout=True)
    scale, unit = _units(terrain)
    _shaded_relief(ax, terrain, scale, max_cells, vmax=1.2, alpha=1.0, tint=False)
    counts = terrain.obstacle_counts(by_code=True)
    reasons = getattr(terrain, "obstacle_reasons", OBSTACLE_REASONS)
    handles, blocks = [], ""
    if counts:
        d = downsample(terrain.obstacles, max_cells, "code")
        blocks = _obstacle_blocks_label(d)
        lut = np.zeros(256, np.int16)
        cols = []
        for i, (c, n) in enumerate(counts.items()):
            lut[c] = i + 1
            name = reasons.get(c, f"code {c}")
            cols.append(OBSTACLE_COLOURS.get(name, "#888888"))
            handles.append(Patch(color=cols[-1], label=f"{name}: {_count(n)} cells"))
        idx = np.ma.masked_equal(lut[d.data], 0)
        ax.imshow(idx, extent=d.extent(terrain, scale), origin="upper", cmap=ListedColormap(cols), vmin=0.5,
                  vmax=len(cols) + 0.5, interpolation="nearest")
    else:
        _mark_empty(fig, _every_cell(terrain.shape, "no obstacle cells", "free"))
    total = terrain.shape[0] * terrain.shape[1]
    handles.append(Patch(color="#dddddd", label=f"free: {_percent((total - sum(counts.values())) / total)}"))
    _map_legend(fig, ax, kind, True, handles=handles, fontsize=8)
    _map_axes(ax, terrain, scale, unit)
    text = title or "Obstacle cells by reason"
    _map_title(fig, ax, True, f"{text}{blocks}" if counts else f"{text}: none, every cell is free")
    return fig


def save_figure(fig, path, dpi: int = 150):
    """Saves a figure (or the figure of an Axes) whole or not at all, in the format of the file's suffix."""
    import io
    from pathlib import Path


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
    for tb, pr in zip(_strips(result.true_blocked), _strips(result.prior_obstacles)):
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
    dx, dy = _pair(terrain.cell_size)
    x0, x1, y0, y1 = window
    frame = GridFrame.metric((rows, cols), (dx, dy))
    (r_top, c_left), (r_bottom, c_right) = frame.nearest_cell(x0, y1), frame.nearest_cell(x1, y0)
    c0, c1 = max(0, c_left - 1), min(cols, c_right + 2)
    r0, r1 = max(0, r_top - 1), min(rows, r_bottom + 2)
    sub = (slice(r0, r1), slice(c0, c1))
    z = downsample(terrain.elevation[sub], max_cells, "mean")
    extent = z.extent(terrain, offset=(r0, c0))
    ax.imshow(_hillshade(z.data, dx * z.step[1], dy * z.step[0]), cmap="gray", vmin=-0.3, vmax=1.3, extent=extent,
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
    ax = _axes(ax, figsize=(7.5, 6.5))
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
