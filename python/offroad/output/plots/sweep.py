"""Figures of a trafficability sweep: many goal sites, vehicles and days (or conditions), a route solve for each.

:func:`plot_sweep_calendar` draws, per vehicle, a site x day grid of how well each site can be reached, under a
strip of the day's condition (wet or dry); :func:`plot_sweep_access` draws the sites on a shaded relief, one map
per vehicle, coloured by how often each was reachable from every start.
"""
from __future__ import annotations

import datetime
import math
from typing import List, Optional, Sequence, Tuple

import numpy as np

from .common import cell_pair, hillshade, wrap_text

# --------------------------------------------------------------------------------------
# Colours and sizes
# --------------------------------------------------------------------------------------

#: Colours and legend labels of the calendar's states, by code.
SWEEP_STATE_COLOURS = ("#d9d9d9", "#c0392b", "#f0b429", "#2e9e4f")
SWEEP_STATE_LABELS = ("no data (day skipped)", "cut off: no start reaches it", "reachable from some starts",
                      "reachable from every start")
#: Colours of the condition strip: dry, wet.
SWEEP_WET_COLOURS = ("#e3c98f", "#2b7bba")

#: Height of one site row at most, and of every panel's rows together at most (inches).
_ROW_MAX_IN = 0.22
_PANELS_MAX_IN = 18.0
#: Least height of a panel, height of the condition strip (inches).
_PANEL_MIN_IN = 0.45
_STRIP_IN = 0.16
#: Figure height outside the panels (suptitle, legend, x ticks and label) and per vehicle (its title), inches.
_CALENDAR_MARGIN_IN = 1.7
_VEHICLE_MARGIN_IN = 0.32
#: Font size of the site labels, and the rows one label needs at least (as a multiple of its size).
_SITE_FONT = (6.0, 8.0)
_SITE_SPACING = 1.35

#: Colour map of the access markers; colour of a preview cell without elevation.
_ACCESS_CMAP = "RdYlGn"
_NO_RELIEF = "#ececec"
#: Sites labelled on an access map: all up to this many, else only the least reachable few.
_LABEL_ALL = 40
_LABEL_FEW = 10
#: Off-map sites named in the note before '... and N more'.
_NAMED_OFF_MAP = 12


# --------------------------------------------------------------------------------------
# Checks of the inputs
# --------------------------------------------------------------------------------------

def _not_empty(items, what: str, why: str) -> list:
    items = list(items)
    if not items:
        raise ValueError(f"{what} is empty: {why}")
    return items


def _shaped(a, name: str, expected: Tuple[int, ...], meaning: str) -> np.ndarray:
    a = np.asarray(a)
    if a.shape != tuple(expected):
        raise ValueError(f"{name} has shape {a.shape}, expected {meaning} = {tuple(expected)}")
    return a


def _as_date(c):
    if isinstance(c, np.datetime64):
        return c.astype("datetime64[D]").item()
    return c


def _columns(columns) -> Tuple[list, bool]:
    """(the columns, True for dates / False for condition labels); dates must increase."""
    cols = [_as_date(c) for c in _not_empty(columns, "columns", "no day or condition to draw")]
    if all(isinstance(c, datetime.date) for c in cols):
        days = [c.date() if isinstance(c, datetime.datetime) else c for c in cols]
        if any(b <= a for a, b in zip(days, days[1:])):
            raise ValueError(f"columns must be increasing dates, got {days[0]} .. {days[-1]} out of order")
        return days, True
    if all(isinstance(c, str) for c in cols):
        return cols, False
    kinds = sorted({type(c).__name__ for c in cols})
    raise ValueError(f"columns must be all datetime.date or all str (condition labels), got {', '.join(kinds)}")


def _calendar_inputs(columns, sites, vehicles, state, wet):
    cols, dated = _columns(columns)
    sites = [str(s) for s in _not_empty(sites, "sites", "no goal site to draw")]
    vehicles = [str(v) for v in _not_empty(vehicles, "vehicles", "no panel to draw")]
    v, s, d = len(vehicles), len(sites), len(cols)
    state = _shaped(state, "state", (v, s, d), "(vehicles, sites, columns)")
    bad = ~np.isin(state, (0, 1, 2, 3))
    if bad.any():
        raise ValueError(f"state holds codes other than 0, 1, 2, 3 (e.g. {state[bad].flat[0]!r})")
    if wet is not None:
        wet = _shaped(wet, "wet", (v, d), "(vehicles, columns)").astype(bool)
    return cols, dated, sites, vehicles, state.astype(np.int8), wet


# --------------------------------------------------------------------------------------
# The calendar
# --------------------------------------------------------------------------------------

def plot_sweep_calendar(columns, sites, vehicles, state, wet=None, *, title: Optional[str] = None):
    """Per vehicle, a grid of goal sites (rows) by days or conditions (columns) coloured by reachability.

    Parameters
    ----------
    columns : sequence of datetime.date or of str
        The D days of a date-range sweep (increasing; x ticks by month for long
        ranges, by day for short ones), or the condition labels of a sweep with
        no dates (``["dry", "wet"]``, categorical ticks).
    sites : sequence of str
        The S goal sites, the rows of each panel (thinned labels when many).
    vehicles : sequence of str
        The V vehicles, one panel each, stacked and sharing the x axis.
    state : (V, S, D) int array
        0 no data (a day skipped: no weather decision), 1 cut off (no start
        reaches the site), 2 reachable from some starts only, 3 from every start.
    wet : (V, D) bool array, optional
        That vehicle's condition each day, drawn as a strip over its panel.

    Returns the figure; its panels carry the label ``'calendar: <vehicle>'``,
    the strips ``'condition: <vehicle>'``. Wrong shapes and empty inputs raise
    ValueError.
    """
    import matplotlib.pyplot as plt

    cols, dated, sites, vehicles, state, wet = _calendar_inputs(columns, sites, vehicles, state, wet)
    n_v, n_s, n_d = state.shape
    layout = _calendar_layout(n_v, n_s, n_d, wet is not None)
    fig = plt.figure(figsize=layout["figsize"], constrained_layout=True)
    panels, strips = _calendar_axes(fig, n_v, wet is not None, layout["panel_in"])
    edges = _column_edges(cols, dated)
    for k, name in enumerate(vehicles):
        _calendar_panel(panels[k], name, state[k], edges, sites, layout["row_in"])
        if wet is not None:
            _condition_strip(strips[k], name, wet[k], edges)
        (strips[k] if wet is not None else panels[k]).set_title(name, loc="left", fontsize=9, fontweight="bold")
    for ax in panels[:-1]:
        ax.tick_params(axis="x", which="both", labelbottom=False)
    _column_ticks(panels[-1], cols, dated, layout["figsize"][0])
    _calendar_legend(fig, wet is not None)
    fig.suptitle(wrap_text(title or _calendar_title(cols, dated, n_v, n_s), layout["figsize"][0], 12))
    return fig


def _calendar_layout(n_v: int, n_s: int, n_d: int, strip: bool) -> dict:
    """Figure size, height of a site row and of each panel (inches): rows shrink so that the panels fit a cap."""
    row_in = min(_ROW_MAX_IN, _PANELS_MAX_IN / (n_v * n_s))
    panel_in = max(_PANEL_MIN_IN, n_s * row_in)
    per_vehicle = panel_in + _VEHICLE_MARGIN_IN + (_STRIP_IN + 0.05 if strip else 0.0)
    width = min(13.0, max(7.5, 4.0 + 0.3 * n_d))
    return {"figsize": (width, _CALENDAR_MARGIN_IN + n_v * per_vehicle), "row_in": row_in, "panel_in": panel_in}


def _calendar_axes(fig, n_v: int, strip: bool, panel_in: float) -> Tuple[list, list]:
    """(panels, strips): a panel per vehicle (under its condition strip), all sharing the first panel's x axis."""
    ratios = [_STRIP_IN, panel_in] * n_v if strip else [panel_in] * n_v
    gs = fig.add_gridspec(len(ratios), 1, height_ratios=ratios)
    fig.get_layout_engine().set(hspace=0.0, h_pad=0.02)
    panels: List = []
    strips: List = []
    first = None
    for k in range(n_v):
        if strip:
            strips.append(fig.add_subplot(gs[2 * k], sharex=first))
            first = first or strips[-1]
        panels.append(fig.add_subplot(gs[2 * k + 1 if strip else k], sharex=first))
        first = first or panels[-1]
    return panels, strips


def _calendar_panel(ax, name: str, codes, edges, sites, row_in: float) -> None:
    """One vehicle's sites x columns grid of states, its site labels and the axes' label."""
    _cells(ax, codes, edges, SWEEP_STATE_COLOURS)
    ax.set_label(f"calendar: {name}")
    _site_ticks(ax, sites, row_in)


def _condition_strip(ax, name: str, wet_row, edges) -> None:
    """The thin strip of one vehicle's condition by column (wet blue, dry sand) over its panel."""
    _cells(ax, wet_row[None, :].astype(np.int8), edges, SWEEP_WET_COLOURS)
    ax.set_label(f"condition: {name}")
    ax.set_yticks([0], ["wet / dry"], fontsize=7)
    ax.tick_params(axis="x", which="both", bottom=False, labelbottom=False)


def _column_edges(cols, dated: bool) -> np.ndarray:
    """x of the D + 1 cell edges: halfway between the columns (dates as matplotlib date numbers, labels 0..D-1)."""
    if dated:
        import matplotlib.dates as mdates

        x = np.asarray(mdates.date2num(cols), dtype=float)
    else:
        x = np.arange(len(cols), dtype=float)
    if len(x) == 1:
        return np.array([x[0] - 0.5, x[0] + 0.5])
    mid = 0.5 * (x[1:] + x[:-1])
    return np.concatenate([[x[0] - (mid[0] - x[0])], mid, [x[-1] + (x[-1] - mid[-1])]])


def _cells(ax, codes, edges, colours) -> None:
    """``codes`` (rows, D) coloured by ``colours`` in one image (a mesh when the columns are unevenly spaced)."""
    from matplotlib.colors import ListedColormap

    rows = codes.shape[0]
    kw = dict(cmap=ListedColormap(list(colours)), vmin=-0.5, vmax=len(colours) - 0.5)
    steps = np.diff(edges)
    if np.allclose(steps, steps[0], rtol=1e-9, atol=1e-9):
        ax.imshow(codes, extent=(edges[0], edges[-1], rows - 0.5, -0.5), origin="upper", aspect="auto",
                  interpolation="nearest", **kw)
    else:
        ax.pcolormesh(edges, np.arange(rows + 1) - 0.5, codes, shading="flat", antialiased=False, **kw)
    ax.set_xlim(edges[0], edges[-1])
    ax.set_ylim(rows - 0.5, -0.5)


def _site_ticks(ax, sites: Sequence[str], row_in: float) -> None:
    """Site names on the y axis: every row while they fit, else every k-th row (k as small as fits)."""
    row_pt = row_in * 72.0
    size = min(_SITE_FONT[1], max(_SITE_FONT[0], 0.8 * row_pt))
    step = max(1, math.ceil(_SITE_SPACING * size / row_pt))
    at = np.arange(0, len(sites), step)
    ax.set_yticks(at, [sites[i] for i in at], fontsize=size)
    if step > 1:
        ax.set_yticks(np.arange(len(sites)), minor=True)
        ax.tick_params(axis="y", which="minor", length=1.5)


def _column_ticks(ax, cols, dated: bool, width_in: float) -> None:
    """Month or day ticks of dates (by the range's length), or the condition labels (thinned when they crowd)."""
    if dated:
        _date_ticks(ax, (cols[-1] - cols[0]).days + 1)
        ax.set_xlabel("date")
        return
    size = 8.0
    longest = max(len(c) for c in cols)
    fits = max(1, int(0.8 * width_in * 72.0 / (0.62 * size * longest + 10.0)))
    step = max(1, math.ceil(len(cols) / fits))
    at = np.arange(0, len(cols), step)
    ax.set_xticks(at, [cols[i] for i in at], fontsize=size)
    ax.set_xlabel("condition")


def _date_ticks(ax, span_days: int) -> None:
    """Every day (two weeks or less), a few days a month (three months or less), months, quarters or years."""
    import matplotlib.dates as mdates

    minor = None
    if span_days <= 14:
        major = mdates.DayLocator()
    elif span_days <= 40:
        major = mdates.DayLocator(bymonthday=(1, 5, 10, 15, 20, 25))
    elif span_days <= 92:
        major = mdates.DayLocator(bymonthday=(1, 8, 15, 22))
    elif span_days <= 550:
        major = mdates.MonthLocator()
    elif span_days <= 1200:
        major, minor = mdates.MonthLocator(bymonth=(1, 4, 7, 10)), mdates.MonthLocator()
    else:
        major, minor = mdates.YearLocator(), mdates.MonthLocator(bymonth=(1, 4, 7, 10))
    ax.xaxis.set_major_locator(major)
    # a day or three: whole dates (the concise labels of a single tick would be its time of day)
    ax.xaxis.set_major_formatter(mdates.DateFormatter("%Y-%m-%d") if span_days <= 3 else
                                 mdates.ConciseDateFormatter(major))
    if minor is not None:
        ax.xaxis.set_minor_locator(minor)
    ax.tick_params(axis="x", labelsize=8)


def _calendar_legend(fig, strip: bool) -> None:
    from matplotlib.patches import Patch

    handles = [Patch(facecolor=c, edgecolor="0.4", label=t) for c, t in zip(SWEEP_STATE_COLOURS, SWEEP_STATE_LABELS)]
    if strip:
        handles += [Patch(facecolor=SWEEP_WET_COLOURS[1], edgecolor="0.4", label="wet day (strip)"),
                    Patch(facecolor=SWEEP_WET_COLOURS[0], edgecolor="0.4", label="dry day (strip)")]
    ncol = max(1, min(len(handles), int(fig.get_figwidth() / 2.1)))
    fig.legend(handles=handles, loc="outside lower center", ncol=ncol, fontsize=8, frameon=False)


def _calendar_title(cols, dated: bool, n_v: int, n_s: int) -> str:
    if dated:
        what = _count(len(cols), "day") + (f", {cols[0].isoformat()} to {cols[-1].isoformat()}" if len(cols) > 1
                                           else f", {cols[0].isoformat()}")
    else:
        what = _count(len(cols), "condition")
    return f"Trafficability of {_count(n_s, 'goal site')} for {_count(n_v, 'vehicle')}: {what}"


def _count(n: int, what: str) -> str:
    return f"{n} {what}" + ("" if n == 1 else "s")


# --------------------------------------------------------------------------------------
# The access map
# --------------------------------------------------------------------------------------

def _access_inputs(elevation, extent, cell_size, site_xy, site_names, vehicles, fraction):
    names = [str(s) for s in _not_empty(site_names, "site_names", "no goal site to draw")]
    vehicles = [str(v) for v in _not_empty(vehicles, "vehicles", "no panel to draw")]
    z = np.asarray(elevation, dtype=float)
    if z.ndim != 2 or z.size == 0:
        raise ValueError(f"elevation has shape {z.shape}, expected a non-empty 2-D array (rows, cols)")
    ext = _shaped(np.asarray(extent, dtype=float).ravel(), "extent", (4,), "(left, right, bottom, top)")
    if not (np.isfinite(ext).all() and ext[0] < ext[1] and ext[2] < ext[3]):
        raise ValueError(f"extent must be finite (left, right, bottom, top) with left < right and bottom < top, "
                         f"got {tuple(ext.tolist())}")
    dx, dy = cell_pair(cell_size)
    if not (dx > 0 and dy > 0 and math.isfinite(dx) and math.isfinite(dy)):
        raise ValueError(f"cell_size must be positive and finite, got {(dx, dy)}")
    s = len(names)
    xy = _shaped(site_xy, "site_xy", (s, 2), "(sites, 2)").astype(float)
    frac = _shaped(fraction, "fraction", (len(vehicles), s), "(vehicles, sites)").astype(float)
    if (np.isfinite(frac) & ((frac < 0) | (frac > 1))).any() or np.isinf(frac).any():
        raise ValueError("fraction must lie in [0, 1] (NaN for no data)")
    return z, tuple(ext.tolist()), (dx, dy), xy, names, vehicles, frac


def plot_sweep_access(elevation, extent, cell_size, site_xy, site_names, vehicles, fraction, *, unit: str = "m",
                      title: Optional[str] = None):
    """The goal sites on a shaded relief, one map per vehicle side by side, coloured by how often they were reachable.

    Parameters
    ----------
    elevation : 2-D float array
        A small preview of the DEM (NaN nodata; it may be all NaN: no relief then).
    extent : (left, right, bottom, top)
        Of the preview, in map units (``unit``).
    cell_size : float or (dx, dy)
        The preview's cell size in metres (for the hillshade).
    site_xy : (S, 2) array
        Map coordinates of the sites; a row with NaN (or outside ``extent``) is
        off the map: not drawn, named in a note under the maps.
    site_names : sequence of str
        The S site names, written next to their markers (all of them up to 40
        sites, else only the 10 least reachable of each map).
    vehicles : sequence of str
        The V vehicles, one map each.
    fraction : (V, S) float array
        How often the site was reachable from every start, in [0, 1]; NaN (not a
        goal site, or no data) is drawn as a hollow marker.

    Returns the figure: V maps (labelled ``'access: <vehicle>'``) and one shared colour bar.
    """
    import matplotlib.pyplot as plt

    z, ext, (dx, dy), xy, names, vehicles, frac = _access_inputs(elevation, extent, cell_size, site_xy,
                                                                 site_names, vehicles, fraction)
    fig, axes = _access_figure(plt, ext, len(vehicles))
    on = _on_map(xy, ext)
    size = 50.0 if len(names) <= _LABEL_ALL else (26.0 if len(names) <= 100 else 14.0)
    for k, (ax, name) in enumerate(zip(axes, vehicles)):
        ax.set_label(f"access: {name}")
        _relief(ax, z, ext, dx, dy)
        _access_markers(ax, xy, frac[k], on, size)
        _access_labels(ax, xy, names, frac[k], on)
        _access_axes(ax, ext, name, unit, first=k == 0)
    _access_colorbar(fig, axes)
    _access_legend(fig, names, on, np.isnan(frac[:, on]).any())
    fig.suptitle(wrap_text(title or f"Access to {_count(len(names), 'goal site')}: how often each was reachable "
                           "from every start", fig.get_figwidth(), 12))
    return fig


def _access_figure(plt, ext, n_v: int):
    """(figure, maps): V maps side by side of the extent's proportions, sharing both axes."""
    ratio = (ext[3] - ext[2]) / (ext[1] - ext[0])
    panel_w = min(5.0, 14.0 / n_v)
    panel_h = min(7.0, max(1.6, panel_w * ratio))
    panel_w = min(panel_w, max(1.6, panel_h / ratio))
    fig = plt.figure(figsize=(n_v * panel_w + 1.8, panel_h + 2.0), constrained_layout=True)
    axes = fig.subplots(1, n_v, sharex=True, sharey=True, squeeze=False)[0]
    return fig, list(axes)


def _access_axes(ax, ext, name: str, unit: str, *, first: bool) -> None:
    """The extent, equal scales, the vehicle's name and the axis labels (y on the first map only)."""
    ax.set_xlim(ext[0], ext[1])
    ax.set_ylim(ext[2], ext[3])
    ax.set_aspect("equal")
    ax.set_title(name, fontsize=10, fontweight="bold")
    ax.set_xlabel(f"x ({unit}, east)")
    if first:
        ax.set_ylabel(f"y ({unit}, north)")
    else:
        ax.tick_params(axis="y", labelleft=False)


def _on_map(xy, ext) -> np.ndarray:
    """Sites with both coordinates finite and inside the extent."""
    x, y = xy[:, 0], xy[:, 1]
    with np.errstate(invalid="ignore"):
        return np.isfinite(xy).all(axis=1) & (x >= ext[0]) & (x <= ext[1]) & (y >= ext[2]) & (y <= ext[3])


def _relief(ax, z, ext, dx: float, dy: float) -> None:
    """Grey hillshade of the preview (no tint: the markers carry the colours); nodata pale, all nodata a note."""
    import matplotlib.pyplot as plt

    ok = np.isfinite(z)
    ax.set_facecolor(_NO_RELIEF)
    if not ok.any():
        ax.text(0.02, 0.02, "no elevation data", transform=ax.transAxes, fontsize=7, color="0.35",
                ha="left", va="bottom")
        return
    shade = np.ma.masked_array(hillshade(z, dx, dy), mask=~ok)
    ax.imshow(shade, extent=ext, origin="upper", cmap=plt.get_cmap("gray").with_extremes(bad=_NO_RELIEF),
              vmin=-0.3, vmax=1.3, interpolation="nearest")


def _access_markers(ax, xy, frac, on, size: float) -> None:
    """Filled markers coloured by the fraction; hollow ones where it is NaN (gids 'sites' and 'sites without data')."""
    known = on & np.isfinite(frac)
    unknown = on & ~np.isfinite(frac)
    ax.scatter(xy[known, 0], xy[known, 1], c=frac[known], cmap=_ACCESS_CMAP, vmin=0.0, vmax=1.0, s=size,
               edgecolors="k", linewidths=0.6, zorder=3, gid="sites")
    ax.scatter(xy[unknown, 0], xy[unknown, 1], s=size, facecolors="none", edgecolors="0.15", linewidths=1.0,
               zorder=3, gid="sites without data")


def _access_labels(ax, xy, names, frac, on) -> None:
    """Names next to the markers: every site on the map up to 40, else the 10 least reachable ones."""
    import matplotlib.patheffects as pe

    idx = np.flatnonzero(on)
    if len(names) > _LABEL_ALL:
        idx = idx[np.isfinite(frac[idx])]
        idx = idx[np.argsort(frac[idx], kind="stable")[:_LABEL_FEW]]
    for i in idx:
        t = ax.annotate(names[i], (xy[i, 0], xy[i, 1]), textcoords="offset points", xytext=(4, 3), fontsize=7,
                        annotation_clip=True, clip_on=True, zorder=4,
                        path_effects=[pe.withStroke(linewidth=2, foreground="white")])
        t.set_in_layout(False)


def _access_colorbar(fig, axes) -> None:
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    sm = ScalarMappable(norm=Normalize(0.0, 1.0), cmap=_ACCESS_CMAP)
    fig.colorbar(sm, ax=axes, shrink=0.85, label="share reachable from every start")


def _access_legend(fig, names, on, hollow: bool) -> None:
    """Under the maps: what a hollow marker means, and the sites off the map (not drawn)."""
    from matplotlib.lines import Line2D

    handles = []
    if hollow:
        handles.append(Line2D([], [], ls="none", marker="o", mfc="none", mec="0.15", label="no data / not a goal"))
    off = [names[i] for i in np.flatnonzero(~on)]
    if off:
        more = f" and {len(off) - _NAMED_OFF_MAP} more" if len(off) > _NAMED_OFF_MAP else ""
        text = f"off the map, not drawn: {', '.join(off[:_NAMED_OFF_MAP])}{more}"
        handles.append(Line2D([], [], ls="none", label=wrap_text(text, 0.8 * fig.get_figwidth(), 8)))
    if handles:
        fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), fontsize=8, frameon=False)
