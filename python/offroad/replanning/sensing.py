"""What a sensor on the vehicle sees of the grid: range, field of view and occlusion by obstacles.

:func:`visible_window` gives the cells seen from one position, in the window
of the grid around it, by the rules :func:`offroad.drive` senses with (the
cells whose centres lie within the range; with a field of view, within half
of it either side of the heading; the cells within half a cell always),
optionally with occlusion by ray casting against the true world's obstacles.

Frame: the metric frame of :mod:`offroad.base.frame`; cell (row, col) is the
box of side (dx, dy) centred on its point there.

Occlusion
---------
A cell is seen only when the straight segment from the sensor to the cell's
centre passes through no blocked cell other than the target cell itself (a
blocked cell's face is seen, what lies behind it is not) and other than the
cell the segment starts in, the sensor's (a sensor within its clearance
inside an obstacle's cell still sees out; on a cell boundary, the cell on the
side the segment leaves to). "Passes through" means:

- the segment meets the **open interior** of a blocked cell's box: a segment
  that only touches a blocked cell at one corner point grazes it and is not
  stopped by it;
- **corners between two blocked cells**: a segment through a grid corner
  point whose two cells on either side of the segment (the pair it passes
  between, diagonal to each other) are both blocked is stopped (hidden). This
  is the conservative reading of a zero-width gap, and it makes a diagonal
  line of blocked cells that touch only at their corners (a 1-cell-wide
  diagonal log) opaque. A segment through a corner counts as through it when
  the points where it crosses the corner's vertical and horizontal grid
  lines are less than ``1e-9`` of the smaller cell side apart.

With ``faces=True`` a blocked cell is also seen when the segment to the
midpoint of one of its faces turned towards the sensor passes the same
test: a wall along the line of sight then shows every cell of its face in
range, where by the centres alone only those nearest the sensor are seen.

The segment cannot run along a grid line for any length (its end is a cell
centre, off every grid line), so these two rules cover every case. Cells
outside the grid do not occlude.

Cost: the segments' crossings of the grid lines, computed for all segments
at once (NumPy; no loop in Python over cells or rays). Each segment is cut in
up to eight pieces; a summed-area table of the window skips the pieces with no
blocked cell near them, and the pieces are followed from the sensor out, a
segment found stopped dropping out. From a sensor off the grid the
crossings before a segment enters the window are skipped (off the grid, they
cannot stop it), so the cost does not grow with the distance. For a 30 m
sensor on 0.5 m cells (a 123 x 123 cell window, 11 000 segments), occlusion
made the call about 470 times slower among 10 % random clutter and 150 times
among a few walls, in one run (ratios, not timings: the test
``test_a_30_m_sensor_on_half_metre_cells_is_fast`` prints this machine's
figures). The drive's own sensor (8 m on 1 m cells, with ``faces``) cost
about a tenth of the 30 m one's.
"""
from __future__ import annotations

import math
from types import SimpleNamespace
from typing import Optional, Tuple

import numpy as np

from ..base import checks
from ..base.errors import OffroadError
from ..base.frame import GridFrame

__all__ = ["CORNER_TOLERANCE", "visible_window", "window_bounds"]

#: A segment passes through a grid corner when its crossings of the corner's two grid lines are closer than this
#: share of the smaller cell side.
CORNER_TOLERANCE = 1e-9


def _cell_size(cell_size) -> Tuple[float, float]:
    """(dx, dy) by :func:`offroad.planning._cell_size`'s rule, its ValueError an OffroadError naming ``cell_size``."""
    try:
        return checks.cell_size(cell_size)
    except ValueError as e:  # planning's message names cell_size, or cell_size dx / dy
        msg = str(e)
        raise OffroadError(msg if msg.startswith("cell_size must be") else f"cell_size must be finite and > 0: {msg}") \
            from None


def _flag(name, v) -> bool:
    if not isinstance(v, (bool, np.bool_)):
        raise OffroadError(f"{name} must be True or False, got {v!r}"[:300])
    return bool(v)


def _blocked(blocked) -> np.ndarray:
    a = np.asarray(blocked)
    if a.ndim != 2 or a.shape[0] < 1 or a.shape[1] < 1:
        raise OffroadError(f"blocked must be a (rows, cols) obstacle map with at least one cell, got shape {a.shape}")
    if a.dtype == np.bool_:
        return a
    if a.dtype.kind not in "iuf":
        raise OffroadError(f"blocked must be a boolean (or numeric: nonzero = blocked) map, got dtype {a.dtype}")
    if a.dtype.kind == "f" and not np.all(np.isfinite(a)):
        raise OffroadError("blocked must not hold NaN or infinite values")
    return a != 0


def window_bounds(shape, cell_size, position, sensor_range) -> Tuple[int, int, int, int]:
    """(r0, r1, c0, c1): the window of the grid :func:`visible_window` looks at (clipped to the grid; may be empty).

    The cell of ``position`` plus ``ceil(range / side) + 1`` cells either way,
    as in ``offroad.replanning._Drive.sense``. The arguments are checked as
    :func:`visible_window` checks them.
    """
    try:
        rows, cols = (int(v) for v in shape)
    except (TypeError, ValueError):
        raise OffroadError(f"shape must be (rows, cols), got {shape!r}"[:300]) from None
    dx, dy = _cell_size(cell_size)
    px, py = _position(position)
    return _bounds(GridFrame.metric((rows, cols), (dx, dy)), px, py, _range(sensor_range))


def _position(position) -> Tuple[float, float]:
    try:
        px, py = position
    except (TypeError, ValueError):
        raise OffroadError(f"position must be (x, y), got {position!r}"[:300]) from None
    return (checks.number("", "position x", px, positive=False, expect="a finite number [m]"),
            checks.number("", "position y", py, positive=False, expect="a finite number [m]"))


def _range(sensor_range) -> float:
    return checks.number("", "sensor_range", sensor_range, expect="a finite number > 0 [m]")


def _bounds(frame: GridFrame, px, py, R) -> Tuple[int, int, int, int]:
    rows, cols, dx, dy = frame.rows, frame.cols, frame.dx, frame.dy
    u, v, nu, nv = px / dx, py / dy, R / dx, R / dy
    if not all(math.isfinite(q) for q in (u, v, nu, nv)):  # cells of 1e-300 m and the like
        raise OffroadError(f"position ({px!r}, {py!r}) m and sensor_range {R!r} m are beyond the float range in cells "
                           f"of ({dx!r}, {dy!r}) m")
    r, c = frame.nearest_cell(px, py)
    nr, nc = int(math.ceil(nv)) + 1, int(math.ceil(nu)) + 1
    return max(0, r - nr), min(rows, r + nr + 1), max(0, c - nc), min(cols, c + nc + 1)


def visible_window(blocked, cell_size, position, sensor_range, *, heading: float = 0.0,
                   field_of_view: Optional[float] = None, occlusion: bool = True,
                   faces: bool = False) -> Tuple[int, int, np.ndarray]:
    """The cells a sensor at ``position`` sees: ``(r0, c0, seen)``, ``seen`` the mask of ``blocked[r0:r0+h, c0:c0+w]``.

    Parameters
    ----------
    blocked : (rows, cols) array_like of bool
        The true world's obstacle map: what occludes (nonzero = blocked).
    cell_size : float or (dx, dy)
        Cell sides [m].
    position : (x, y)
        The sensor [m], in the grid's metric frame (see the module docstring);
        with occlusion, at most 2**24 cells from the grid's origin.
    sensor_range : float
        Cells whose centres lie within this distance [m] can be seen.
    heading : float
        Direction the sensor looks [rad], from +x towards +y (with ``field_of_view``).
    field_of_view : float, optional
        Opening [rad] centred on ``heading`` (None: all round). The cells
        whose centres lie within half a cell (the larger side) of the sensor
        are seen whatever the direction, and whatever occludes.
    occlusion : bool
        Ray casting against ``blocked`` (see the module docstring); False
        gives exactly the rule of :func:`offroad.drive` without occlusion.
    faces : bool
        With occlusion, a **blocked** cell is also seen when the segment to
        the midpoint of one of its faces turned towards the sensor is clear
        (the same rules; the cell in front of the face must not be blocked).
        Without it (the default) a wall seen at a grazing angle shows only
        its cells near the sensor: the segment to a farther cell's centre
        enters through the wall cell before it (from a corridor's centre
        line, d cells from its wall, about d wall cells either way are seen).

    Returns
    -------
    r0, c0 : int
        The window's first row and column in the grid.
    seen : (h, w) bool array
        The cells seen, in the window (h or w is 0 when the sensor is so far
        off the grid that the window misses it).
    """
    b = _blocked(blocked)
    dx, dy = _cell_size(cell_size)
    px, py = _position(position)
    R = _range(sensor_range)
    heading = checks.number("", "heading", heading, positive=False, expect="a finite angle [rad]")
    fov = None
    if field_of_view is not None:
        fov = checks.number("", "field_of_view", field_of_view, expect="an angle in (0, 2 pi] radians or None")
        if fov > 2 * math.pi + 1e-12:
            raise OffroadError(f"field_of_view must be an angle in (0, 2 pi] radians or None, got {field_of_view!r}")
    occlusion, faces = _flag("occlusion", occlusion), _flag("faces", faces)
    rows, cols = b.shape
    frame = GridFrame.metric((rows, cols), (dx, dy))
    r0, r1, c0, c1 = _bounds(frame, px, py, R)
    h, w = max(0, r1 - r0), max(0, c1 - c0)
    if h == 0 or w == 0:
        return r0, c0, np.zeros((h, w), dtype=bool)
    # range and field of view (the rule without occlusion)
    cx, cy = frame.xy(np.arange(r0, r1)[:, None], np.arange(c0, c1)[None, :])
    ddx, ddy = cx - px, cy - py
    d2 = ddx * ddx + ddy * ddy
    seen = d2 <= R * R
    near = d2 <= (0.5 * max(dx, dy)) ** 2
    if fov is not None:
        ang = np.arctan2(ddy, ddx) - heading
        ang = (ang + np.pi) % (2 * np.pi) - np.pi
        seen &= (np.abs(ang) <= 0.5 * fov) | near
    if not occlusion:
        return r0, c0, seen
    if max(abs(px / dx), abs(py / dy)) > _FARTHEST:
        raise OffroadError(f"position ({px!r}, {py!r}) m is more than 2**24 cells from the grid's origin: too far for "
                           "occlusion (give occlusion=False)")
    win = b[r0:r1, c0:c1]
    todo = seen & ~near
    if not todo.any() or not win.any():
        return r0, c0, seen
    ti = np.argwhere(todo)
    v0, u0 = (float(q) for q in frame.fractional(px, py))  # the sensor in (col, row) units
    hidden = _occluded(win, (dx, dy), r0, c0, u0, v0, ti)
    if faces:
        _faces_seen(win, (dx, dy), r0, c0, u0, v0, ti, hidden)
    out = seen.copy()
    out[ti[hidden, 0], ti[hidden, 1]] = False
    return r0, c0, out


def _faces_seen(win, cell, r0, c0, u0, v0, ti, hidden) -> None:
    """Clears ``hidden`` for the blocked targets one of whose faces towards the sensor (at column u0, row v0, in
    cells) is in sight."""
    k = np.flatnonzero(hidden & win[ti[:, 0], ti[:, 1]])
    if not len(k):
        return
    gc, gr = (ti[k, 1] + c0).astype(np.float64), (ti[k, 0] + r0).astype(np.float64)
    for side, (ou, ov) in (("east", (0.5, 0.0)), ("west", (-0.5, 0.0)), ("south", (0.0, 0.5)), ("north", (0.0, -0.5))):
        fu, fv = gc + ou, gr + ov
        turned = (ou * (u0 - fu) > 0) | (ov * (v0 - fv) > 0)  # the sensor on the outer side of the face
        sel = np.flatnonzero(turned & hidden[k])
        if len(sel):
            clear = ~_occluded(win, cell, r0, c0, u0, v0, ti[k[sel]],
                               ends=np.column_stack([fu[sel], fv[sel]]))
            hidden[k[sel[clear]]] = False


#: Farthest a sensor may be from the grid's origin, in cells, with occlusion: beyond, the rounding of the crossings
#: (about this times 2**-52 cells) passes the corner tolerance.
_FARTHEST = 2.0 ** 24
#: Most pieces a segment is cut in: the quick filter looks for blocked cells round each, and the crossings are
#: followed piece by piece from the sensor outwards (segments found stopped drop out).
_PIECES = 8
#: Grid lines a piece crosses, about (|du| + |dv| of a segment, in cells, per piece).
_PIECE_CELLS = 16.0


def _occluded(win, cell, r0, c0, u0, v0, targets, ends=None) -> np.ndarray:
    """For each target (window row, col): whether a blocked cell of ``win`` stops the segment from the sensor (at
    column u0, row v0 of the grid, in cells) to the target's centre.

    ``ends`` (n, 2): the segments' ends in grid (col, row) units instead of the
    centres (a point of the target's box: the midpoint of one of its faces).

    Each segment is followed through the grid lines it crosses: the cell it
    enters at each crossing is tested, so the cell it starts in (the
    sensor's) never is; the target is left out. At a corner the cell entered
    is the diagonal one, and the two cells it passes between are tested
    together. The segments are cut in :data:`_PIECES` pieces; a summed-area
    table tells which pieces have a blocked cell near them (their box of
    cells grown by one), and only their crossings are followed, all segments
    at once, piece by piece from the sensor (a segment found stopped drops out).
    """
    n = len(targets)
    hidden = np.zeros(n, dtype=bool)
    tr, tc = targets[:, 0], targets[:, 1]
    gr, gc = tr + r0, tc + c0  # the targets' grid rows and cols
    ut, vt = (gc.astype(np.float64), gr.astype(np.float64)) if ends is None else (ends[:, 0], ends[:, 1])
    Du, Dv = ut - u0, vt - v0
    # pieces crossing about _PIECE_CELLS grid lines, at most _PIECES (a short sensor needs no cutting)
    K = int(min(_PIECES, max(1, math.ceil(float(np.max(np.abs(Du) + np.abs(Dv))) / _PIECE_CELLS)))) if n else 1
    near = _pieces_near_blocked(win, r0, c0, u0, v0, Du, Dv, tr, tc, K)
    if not near.any():
        return hidden
    s = _segments(win, cell, r0, c0, u0, v0, ut, vt, Du, Dv, tr, tc)
    bnd_v, bnd_h = _piece_bounds(s, K)
    for q in range(K):  # pieces, from the sensor out: all the segments still seen and near a blocked cell
        act = np.flatnonzero(near[q] & ~hidden)
        if not len(act):
            continue
        hid = np.zeros(len(act), dtype=bool)
        tf = s.target_flat[act][:, None]
        _vertical_line_stops(s, act, tf, bnd_v[q, act], bnd_v[q + 1, act], hid)
        _horizontal_line_stops(s, act, tf, bnd_h[q, act], bnd_h[q + 1, act], hid)
        hidden[act] = hid
    return hidden


def _pieces_near_blocked(win, r0, c0, u0, v0, Du, Dv, tr, tc, K) -> np.ndarray:
    """(K, n): whether piece q of each segment has a blocked cell (other than the target) near it (summed-area table)."""
    h, w = win.shape
    n = len(tr)
    sat = np.zeros((h + 1, w + 1), dtype=np.int32)
    np.cumsum(np.cumsum(win, axis=0, dtype=np.int32), axis=1, out=sat[1:, 1:])
    tgt = win[tr, tc]
    near = np.zeros((K, n), dtype=bool)
    for q in range(K):  # the pieces of every segment at once
        ua, ub = u0 + Du * (q / K), u0 + Du * ((q + 1) / K)
        va, vb = v0 + Dv * (q / K), v0 + Dv * ((q + 1) / K)
        # the box's part in the window (empty for a piece wholly outside it: a sensor off the grid)
        ca = np.clip(np.floor(np.minimum(ua, ub) + 0.5) - 1 - c0, 0, w).astype(np.int64)
        cb = np.clip(np.floor(np.maximum(ua, ub) + 0.5) + 2 - c0, ca, w).astype(np.int64)
        ra = np.clip(np.floor(np.minimum(va, vb) + 0.5) - 1 - r0, 0, h).astype(np.int64)
        rb = np.clip(np.floor(np.maximum(va, vb) + 0.5) + 2 - r0, ra, h).astype(np.int64)
        count = sat[rb, cb] - sat[ra, cb] - sat[rb, ca] + sat[ra, ca]
        count -= tgt & (ra <= tr) & (tr < rb) & (ca <= tc) & (tc < cb)  # the target does not count
        near[q] = count > 0
    return near


def _segments(win, cell, r0, c0, u0, v0, ut, vt, Du, Dv, tr, tc) -> SimpleNamespace:
    """The padded window and, per segment, the grid lines it crosses and where it crosses them (linear in j)."""
    dx, dy = cell
    h, w = win.shape
    s = SimpleNamespace(h=h, w=w, r0=r0, c0=c0, u0=u0, v0=v0, ut=ut, vt=vt, Du=Du, Dv=Dv)
    # a False border: a cell off the window (off the grid: the window holds every segment of a sensor on the
    # grid) is clipped onto it, and does not occlude
    pad = np.zeros((h + 2, w + 2), dtype=bool)
    pad[1:-1, 1:-1] = win
    s.flat = pad.ravel()
    s.W = W = w + 2
    s.off_grid = not (0 <= math.floor(v0 + 0.5) - r0 < h and 0 <= math.floor(u0 + 0.5) - c0 < w)
    length = np.hypot(Du * dx, Dv * dy)  # [m]
    s.su, s.sv = su, sv = np.sign(Du), np.sign(Dv)
    # vertical grid lines u = k + 0.5 strictly between the sensor and the target, k = first_v + su j, j < n_v;
    # horizontal ones v = m + 0.5, m = first_h + sv j, j < n_h
    s.first_v = first_v = np.where(su > 0, np.floor(u0 - 0.5) + 1, np.ceil(u0 - 0.5) - 1)
    s.first_h = first_h = np.where(sv > 0, np.floor(v0 - 0.5) + 1, np.ceil(v0 - 0.5) - 1)
    n_v = np.where(su > 0, np.ceil(ut - 0.5) - first_v, np.where(su < 0, first_v - np.floor(ut - 0.5), 0))
    n_h = np.where(sv > 0, np.ceil(vt - 0.5) - first_h, np.where(sv < 0, first_h - np.floor(vt - 0.5), 0))
    s.n_v, s.n_h = np.maximum(n_v, 0).astype(np.int64), np.maximum(n_h, 0).astype(np.int64)
    eps = CORNER_TOLERANCE * min(dx, dy)
    s.target_flat = (tr + 1) * W + (tc + 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        # along the vertical lines: v at line k is v0 + (k + 0.5 - u0) Dv / Du, linear in j
        slope_v = np.where(su != 0, Dv / Du, 0.0)
        s.av = v0 + (first_v + 0.5 - u0) * slope_v
        s.bv = slope_v * su
        s.thr_v = eps * np.abs(Dv) / length  # |v - (m + 0.5)| under it: through the corner (CORNER_TOLERANCE)
        s.col_v = first_v + (su > 0) - c0 + 1  # the (padded window's) column entered at j = 0
        slope_h = np.where(sv != 0, Du / Dv, 0.0)
        s.ah = u0 + (first_h + 0.5 - v0) * slope_h
        s.bh = slope_h * sv
        s.thr_h = eps * np.abs(Du) / length
        s.row_h = first_h + (sv > 0) - r0 + 1
    return s


def _piece_bounds(s, K) -> Tuple[np.ndarray, np.ndarray]:
    """(K + 1, n) bounds of the crossings j of each piece, vertical and horizontal lines: B_q <= j < B_q+1."""
    # the crossings j of each piece: t_j = (e0 + j) / |D| in [q / K, (q + 1) / K), as bounds B_q <= j < B_q+1
    qs = np.arange(K + 1)[:, None] / K
    e0v, e0h = s.su * (s.first_v + 0.5 - s.u0), s.sv * (s.first_h + 0.5 - s.v0)
    # from a sensor off the grid, the crossings before the segment enters the window are off the grid (they
    # cannot stop it) and are skipped, all but the last (it may lie on the window's edge)
    t_in = _entry(s.u0, s.v0, s.Du, s.Dv, (s.c0 - 0.5, s.c0 + s.w - 0.5), (s.r0 - 0.5, s.r0 + s.h - 0.5)) \
        if s.off_grid else 0.0
    lo_v = np.maximum(np.ceil(t_in * np.abs(s.Du) - e0v) - 1, 0)
    lo_h = np.maximum(np.ceil(t_in * np.abs(s.Dv) - e0h) - 1, 0)
    bnd_v = np.clip(np.ceil(qs * np.abs(s.Du) - e0v), lo_v, s.n_v).astype(np.int64)
    bnd_h = np.clip(np.ceil(qs * np.abs(s.Dv) - e0h), lo_h, s.n_h).astype(np.int64)
    bnd_v[K], bnd_h[K] = s.n_v, s.n_h
    return bnd_v, bnd_h


def _vertical_line_stops(s, act, tf, lo, hi, hid) -> None:
    """Marks in ``hid`` the segments ``act`` stopped at their crossings lo <= j < hi of vertical grid lines."""
    # --- vertical lines: the row there; a corner when it is (almost) on a horizontal line too
    cross = _crossings(lo, hi, s.av[act], s.bv[act], s.thr_v[act])
    if cross is None:
        return
    j, fl, fr, corner, valid = cross
    col = s.col_v[act][:, None] + s.su[act][:, None] * j
    row = fl + (fr >= 0.5) - (s.r0 - 1)
    col = _stops_at(s, row, col, tf, valid & ~corner, hid)
    corner &= valid
    if corner.any():  # the cell entered is the diagonal one; the two it passes between together
        _corner_stops(s, act, tf, fl, col, corner, hid)


def _corner_stops(s, act, tf, fl, col, corner, hid) -> None:
    """Marks in ``hid`` the segments stopped at a corner: the diagonal cell entered, or the two passed between."""
    ii, jj = np.nonzero(corner)
    m = fl[ii, jj]  # the horizontal line m + 0.5
    s_v = s.sv[act][ii]
    row_c = m + (s_v > 0) - (s.r0 - 1)
    row_a = m + (s_v < 0) - (s.r0 - 1)
    col_c = col[ii, jj]
    col_a = col_c - s.su[act][ii]
    if s.off_grid:
        row_c, row_a = np.clip(row_c, 0, s.h + 1), np.clip(row_a, 0, s.h + 1)
        col_a = np.clip(col_a, 0, s.w + 1)
    fc = (row_c * s.W + col_c).astype(np.int64)
    fb = (row_a * s.W + col_c).astype(np.int64)
    fd = (row_c * s.W + col_a).astype(np.int64)
    stop = (s.flat[fc] & (fc != tf[ii, 0])) | (s.flat[fb] & s.flat[fd])
    np.logical_or.at(hid, ii, stop)


def _horizontal_line_stops(s, act, tf, lo, hi, hid) -> None:
    """Marks in ``hid`` the segments ``act`` stopped at their crossings lo <= j < hi of horizontal grid lines."""
    # --- horizontal lines: the column there; corners are the vertical lines' (left out here)
    cross = _crossings(lo, hi, s.ah[act], s.bh[act], s.thr_h[act])
    if cross is None:
        return
    j, fl, fr, corner, valid = cross
    if corner.any():  # a corner whose vertical line is not crossed (the sensor on it) stays ordinary
        ii, jj = np.nonzero(corner)
        line = fl[ii, jj] + 0.5
        s_u = s.su[act][ii]
        crossed = (s_u * (line - s.u0) > 0) & (s_u * (s.ut[act][ii] - line) > 0)
        corner[ii[~crossed], jj[~crossed]] = False
    row = s.row_h[act][:, None] + s.sv[act][:, None] * j
    col = fl + (fr >= 0.5) - (s.c0 - 1)
    _stops_at(s, row, col, tf, valid & ~corner, hid)


def _stops_at(s, row, col, tf, ordinary, hid) -> np.ndarray:
    """Marks in ``hid`` the segments whose cell entered at an ``ordinary`` crossing (padded window row, col; off
    the grid clipped onto its False border) is blocked and not the target; returns the (clipped) columns."""
    if s.off_grid:
        col, row = np.clip(col, 0, s.w + 1), np.clip(row, 0, s.h + 1)
    f = (row * s.W + col).astype(np.int64)
    hit = s.flat.take(f, mode="clip") & (f != tf) & ordinary
    hid |= hit.any(axis=1)
    return col


def _crossings(lo, hi, a, b, thr):
    """Crossings lo <= j < hi of grid lines by each segment, at the coordinate a + b j along them.

    (j, floor, fraction, corner, valid) as (n, J) arrays, ``corner`` where the
    fraction is within ``thr`` of 0.5 (a grid line across), ``valid`` where
    j < hi (the rows are padded to the longest); None when no segment crosses one.
    """
    J = int((hi - lo).max())
    if J <= 0:
        return None
    j = (lo[:, None] + np.arange(J)[None, :]).astype(np.float64)
    x = a[:, None] + b[:, None] * j
    fl = np.floor(x)
    fr = x - fl
    return j, fl, fr, np.abs(fr - 0.5) < thr[:, None], j < hi[:, None]


def _entry(u0, v0, Du, Dv, us, vs) -> np.ndarray:
    """Per segment (u0, v0) + t (Du, Dv): the least t in [0, 1] at which it is in the box us x vs (slabs)."""
    t = np.zeros(len(Du))
    with np.errstate(divide="ignore", invalid="ignore"):
        for p0, d, (a, b) in ((u0, Du, us), (v0, Dv, vs)):
            ta, tb = (a - p0) / d, (b - p0) / d
            t = np.maximum(t, np.where(d != 0, np.minimum(ta, tb), 0.0))
    return np.minimum(t, 1.0)
