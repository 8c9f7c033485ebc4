"""What every figure shares: rasters downsampled for display, map axes, legends, notes and saving."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterator, Optional, Tuple

import numpy as np

from ...base.files import atomic_write_bytes
from ...terrain.model import block_codes

#: Colours of the paper's three destinations.
ROUTE_COLOURS = {"red": "#d62728", "green": "#2ca02c", "blue": "#1f4fd6"}

#: Colours of the TPSM outputs in the figures.
TPSM_COLOURS = {"ACC": "#2a9d3f", "CV": "#1f5fbf", "DEC": "#d1452c"}

#: Most cells of a raster that a figure draws: 1000 x 1000, more than the pixels of a square map of this module
#: saved at 110 dpi (0.26-0.46 Mpx, the report's) or at 150 dpi (0.48-0.86 Mpx, :func:`save_figure`'s).
MAX_PLOT_CELLS = 1_000_000

#: Cells of the 3-D terrain surface (about 120 x 120).
SURFACE_CELLS = 120 * 120
#: Cells of the grid the contour lines are traced on.
CONTOUR_CELLS = 250_000
#: Elements of the full array read at a time by the reductions (a strip of rows).
_STRIP_CELLS = 1 << 21

#: Colour of nodata cells on the elevation map.
NODATA_COLOUR = "#5a4a6a"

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


def cell_pair(cell_size) -> Tuple[float, float]:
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


def row_strips(a) -> Iterator[np.ndarray]:
    """Row strips of ``a`` of about :data:`_STRIP_CELLS` elements (views)."""
    rows, cols = a.shape
    per = max(1, _STRIP_CELLS // max(1, cols))
    for r0 in range(0, rows, per):
        yield a[r0:r0 + per]


def finite_stats(a, *, positive: bool = False) -> Tuple[int, float, float]:
    """(finite cells, least, greatest finite value) of ``a``, read in strips; NaN, NaN when there is no such value.

    With ``positive``, the least and greatest are of the finite values over 0 (a log colour scale).
    """
    n, lo, hi = 0, np.inf, -np.inf
    for s in row_strips(a):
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


def coarser(d: Downsampled, max_cells: int) -> Downsampled:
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


def map_units(terrain) -> Tuple[float, str]:
    """(scale, unit) of the map axes: km for grids of 2 km or more, else m."""
    rows, cols = terrain.shape
    dx, dy = cell_pair(terrain.cell_size)
    return (1e-3, "km") if max(cols * dx, rows * dy) >= 2000.0 else (1.0, "m")


def cells_xy(terrain, cells, scale: float):
    cells = np.asarray(cells).reshape(-1, 2)
    x, y = terrain.metric_xy_of(cells[:, 0], cells[:, 1])
    return np.asarray(x, dtype=float) * scale, np.asarray(y, dtype=float) * scale


def hillshade(z, dx, dy, azimuth=315.0, altitude=45.0):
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


def proportion(terrain) -> float:
    """Height over width of the grid on the ground."""
    rows, cols = terrain.shape
    dx, dy = cell_pair(terrain.cell_size)
    return (rows * dy) / (cols * dx)


def shape_kind(terrain) -> str:
    """'tall' (more than twice as high as wide on the ground), 'wide' (less than half as high) or 'normal'."""
    r = proportion(terrain)
    return "tall" if r > 2.0 else ("wide" if r < 0.5 else "normal")


def map_layout(terrain, base, colorbar: bool = False) -> Tuple[Tuple[float, float], str]:
    """(figsize, kind) of a one-map figure: 'tall' and 'wide' grids get a figure of their proportions.

    A tall map has its legend (and colour bar) to its right, a wide one below it.
    """
    w, h = base
    r = proportion(terrain)
    kind = shape_kind(terrain)
    if kind == "tall":
        return (max(4.4, (h - 1.4) / r + 3.4 + (1.0 if colorbar else 0.0)), h), kind
    if kind == "wide":
        return (w, max(2.4, (w - 1.2) * r + 2.0 + (0.8 if colorbar else 0.0))), kind
    return (w, h), kind


def map_axes(ax, terrain, scale, unit):
    """Labels, equal aspect and the limits of the whole grid on a map; few ticks across a narrow strip."""
    from matplotlib.ticker import MaxNLocator

    ext = grid_extent(terrain, scale)
    ax.set_xlim(ext[0], ext[1])
    ax.set_ylim(ext[2], ext[3])
    ax.set_aspect("equal")
    ax.set_xlabel(f"x ({unit}, east)")
    ax.set_ylabel(f"y ({unit}, north)")
    kind, r = shape_kind(terrain), proportion(terrain)
    if kind == "tall":
        ax.set_anchor("E")  # next to the legend or colour bar on its right
        ax.xaxis.set_major_locator(MaxNLocator(nbins=max(1, int(6 / r)) + 1))
        ax.tick_params(axis="x", labelrotation=90)
    elif kind == "wide":
        ax.yaxis.set_major_locator(MaxNLocator(nbins=max(1, int(6 * r)) + 1))


def map_legend(fig, ax, kind: str, own: bool, handles=None, **kw):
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


def map_colorbar(fig, ax, im, kind: str, label: str):
    if kind == "wide":
        return fig.colorbar(im, ax=ax, location="bottom", shrink=0.6, aspect=40, label=label)
    return fig.colorbar(im, ax=ax, shrink=0.85, label=label)


def map_title(fig, ax, own: bool, text: str, fontsize=None):
    """A map's title: over the figure when the figure is the map's (a narrow map would clip it), else over the axes."""
    if own:
        fig.suptitle(wrap_text(text, fig.get_figwidth(), fontsize or 12), fontsize=fontsize)
    else:
        ax.set_title(text, fontsize=fontsize)


def wrap_text(text: str, width_in: float, fontsize: float) -> str:
    """``text`` broken into lines that fit ``width_in`` inches at ``fontsize`` points (about 0.62 em a character)."""
    import textwrap

    per_line = max(20, int(0.92 * width_in * 72 / (0.62 * fontsize)))
    return "\n".join(textwrap.fill(line, per_line) for line in text.split("\n"))


def blocks_label(d: Downsampled, what: str = "mean") -> str:
    f = d.step[0]
    return f" ({what} of {f} x {f} cell blocks)" if d.downsampled else ""


#: What a map of obstacles drawn from blocks shows (after the block's size).
_BLOCKED_RULE = "drawn blocked where at least half the cells are"


def obstacle_blocks_label(d: Downsampled) -> str:
    """' (8 x 8 cell blocks, drawn blocked where at least half the cells are)' for a map drawn from blocks, else ''."""
    f = d.step[0]
    return f" ({f} x {f} cell blocks, {_BLOCKED_RULE})" if d.downsampled else ""


def shaded_relief(ax, terrain, scale, max_cells, *, vmax=1.3, alpha=0.9, tint=True):
    """Hillshade (and a translucent elevation tint) of the terrain, from its block means. Returns the Downsampled."""
    dx, dy = cell_pair(terrain.cell_size)
    d = downsample(terrain.elevation, max_cells, "mean")
    ext = d.extent(terrain, scale)
    ax.imshow(hillshade(d.data, dx * d.step[1], dy * d.step[0]), extent=ext, origin="upper", cmap="gray",
              vmin=0, vmax=vmax, alpha=alpha, interpolation="nearest" if d.data.size < 2500 else "antialiased")
    if tint and np.isfinite(d.data).any():
        ax.imshow(d.data.astype(np.float32), extent=ext, origin="upper", cmap="terrain", alpha=0.35,
                  interpolation="nearest" if d.data.size < 2500 else "antialiased")
    return d


def mark_empty(fig, note: str) -> None:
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


def every_cell_note(shape, what: str, state: str) -> str:
    """'WHAT: the one cell is STATE' or 'WHAT: all N cells (rows x cols) are STATE'."""
    rows, cols = shape
    if rows * cols == 1:
        return f"{what}: the one cell is {state}"
    return f"{what}: all {format_count(rows * cols)} cells ({rows} x {cols}) are {state}"


def obstacles_note(terrain) -> Optional[str]:
    """``'no obstacle cells: all N cells are free'`` when the terrain has no obstacle, else None.

    The cheap check (no drawing; it stops at the first strip of rows with an
    obstacle) behind :func:`plot_obstacles`' empty note: call it first to skip the figure.
    """
    if any(s.any() for s in row_strips(terrain.obstacles)):
        return None
    return every_cell_note(terrain.shape, "no obstacle cells", "free")


def terrain_note(terrain) -> Optional[str]:
    """``'no elevation data: all N cells are nodata'`` when no cell has an elevation, else None.

    The cheap check (no drawing; it stops at the first strip of rows with an
    elevation) behind :func:`plot_terrain`'s empty note: call it first to skip the figure.
    """
    if any(np.isfinite(s).any() for s in row_strips(terrain.elevation)):
        return None
    return every_cell_note(terrain.shape, "no elevation data", "nodata")


def format_count(n: int) -> str:
    return f"{int(n):,}".replace(",", "\u2009")  # thin space between thousands


def format_percent(frac: float) -> str:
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


def format_amount(v: float, unit: str) -> str:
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


def style_axes(ax, **kw):
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt

    _, ax = plt.subplots(figsize=kw.get("figsize", (6.4, 5.2)), constrained_layout=True)
    return ax




def save_figure(fig, path, dpi: int = 150):
    """Saves a figure (or the figure of an Axes) whole or not at all, in the format of the file's suffix."""
    import io
    from pathlib import Path

    fig = fig if hasattr(fig, "savefig") else fig.figure
    p = Path(path)
    buf = io.BytesIO()
    fig.savefig(buf, format=(p.suffix[1:] or "png"), dpi=dpi)
    return atomic_write_bytes(p, buf.getvalue())


def label_3d(ax, xlabel, ylabel, zlabel):
    """Axis labels of a 3-D axes set off their tick labels (the z label clear of the z ticks and the figure's edge)."""
    ax.set_xlabel(xlabel, labelpad=6)
    ax.set_ylabel(ylabel, labelpad=6)
    ax.set_zlabel(zlabel, labelpad=10)
    ax.tick_params(axis="z", pad=4)
    from matplotlib.ticker import MaxNLocator

    ax.zaxis.set_major_locator(MaxNLocator(4))  # the z axis is short: more ticks would run into each other
