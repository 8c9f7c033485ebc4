"""What a sensor on the vehicle sees of the grid: range, field of view and occlusion by obstacles.

:func:`visible_window` gives the cells seen from one position, in the window
of the grid around it, by the rules :func:`offroad.drive` senses with (the
cells whose centres lie within the range; with a field of view, within half
of it either side of the heading; the cells within half a cell always),
optionally with occlusion by ray casting against the true world's obstacles.

Frame: as in :mod:`offroad.replanning`, cell (row, col) is the box of side
(dx, dy) centred at x = col dx, y = (rows - 1 - row) dy.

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
segment found stopped dropping out. A 30 m sensor on 0.5 m cells (a 123 x
123 cell window, 11 000 segments) takes about 15-25 ms among 10 % random
clutter and 5-7 ms among a few walls, several hundred times the call without
occlusion (0.03 ms); ``test_a_30_m_sensor_on_half_metre_cells_is_fast``
prints the figures. The drive's own sensor (8 m on 1 m cells) costs about
0.3 ms.
"""
from __future__ import annotations

import math
import numbers
from typing import Optional, Tuple

import numpy as np

from ._core import OffroadError

__all__ = ["CORNER_TOLERANCE", "visible_window", "window_bounds"]

#: A segment passes through a grid corner when its crossings of the corner's two grid lines are closer than this
#: share of the smaller cell side.
CORNER_TOLERANCE = 1e-9


def _finite(name, v) -> float:
    if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(float(v)):
        raise OffroadError(f"{name} must be a finite number, got {v!r}")
    return float(v)


def _cell_size(cell_size) -> Tuple[float, float]:
    if isinstance(cell_size, numbers.Real) and not isinstance(cell_size, bool):
        pair = (cell_size, cell_size)
    else:
        try:
            pair = tuple(cell_size)
        except TypeError:
            raise OffroadError(f"cell_size must be a number or (dx, dy), got {cell_size!r}") from None
    if len(pair) != 2 or any(isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(float(v))
                             or float(v) <= 0 for v in pair):
        raise OffroadError(f"cell_size must be a number or (dx, dy), finite and > 0, got {cell_size!r}")
    return float(pair[0]), float(pair[1])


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
    as in ``offroad.replanning._Drive.sense``.
    """
    rows, cols = shape
    dx, dy = cell_size
    x, y = position
    c = int(math.floor(x / dx + 0.5))
    r = rows - 1 - int(math.floor(y / dy + 0.5))
    nr, nc = int(math.ceil(sensor_range / dy)) + 1, int(math.ceil(sensor_range / dx)) + 1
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
        The sensor [m], in the grid's metric frame (see the module docstring).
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
    try:
        px, py = position
    except (TypeError, ValueError):
        raise OffroadError(f"position must be (x, y), got {position!r}") from None
    px, py = _finite("position x", px), _finite("position y", py)
    if isinstance(sensor_range, bool) or not isinstance(sensor_range, numbers.Real) \
            or not (math.isfinite(float(sensor_range)) and float(sensor_range) > 0):
        raise OffroadError(f"sensor_range must be a finite number > 0, got {sensor_range!r}")
    R = float(sensor_range)
    heading = _finite("heading", heading)
    fov = None
    if field_of_view is not None:
        if isinstance(field_of_view, bool) or not isinstance(field_of_view, numbers.Real) \
                or not (math.isfinite(float(field_of_view)) and 0 < float(field_of_view) <= 2 * math.pi + 1e-12):
            raise OffroadError(f"field_of_view must be an angle in (0, 2 pi] radians or None, got {field_of_view!r}")
        fov = float(field_of_view)
    rows, cols = b.shape
    r0, r1, c0, c1 = window_bounds(b.shape, (dx, dy), (px, py), R)
    h, w = max(0, r1 - r0), max(0, c1 - c0)
    if h == 0 or w == 0:
        return r0, c0, np.zeros((h, w), dtype=bool)
    # the present rule of _Drive.sense
    ddx = (np.arange(c0, c1) * dx)[None, :] - px
    ddy = ((rows - 1 - np.arange(r0, r1)) * dy)[:, None] - py
    d2 = ddx * ddx + ddy * ddy
    seen = d2 <= R * R
    near = d2 <= (0.5 * max(dx, dy)) ** 2
    if fov is not None:
        ang = np.arctan2(ddy, ddx) - heading
        ang = (ang + np.pi) % (2 * np.pi) - np.pi
        seen &= (np.abs(ang) <= 0.5 * fov) | near
    if not occlusion:
        return r0, c0, seen
    win = b[r0:r1, c0:c1]
    todo = seen & ~near
    if not todo.any() or not win.any():
        return r0, c0, seen
    ti = np.argwhere(todo)
    hidden = _occluded(win, (dx, dy), rows, r0, c0, px, py, ti)
    if faces:
        _faces_seen(win, (dx, dy), rows, r0, c0, px, py, ti, hidden)
    out = seen.copy()
    out[ti[hidden, 0], ti[hidden, 1]] = False
    return r0, c0, out


def _faces_seen(win, cell, rows, r0, c0, px, py, ti, hidden) -> None:
    """Clears ``hidden`` for the blocked targets one of whose faces towards the sensor is in sight."""
    dx, dy = cell
    u0, v0 = px / dx, (rows - 1) - py / dy
    k = np.flatnonzero(hidden & win[ti[:, 0], ti[:, 1]])
    if not len(k):
        return
    gc, gr = (ti[k, 1] + c0).astype(np.float64), (ti[k, 0] + r0).astype(np.float64)
    for side, (ou, ov) in (("east", (0.5, 0.0)), ("west", (-0.5, 0.0)), ("south", (0.0, 0.5)), ("north", (0.0, -0.5))):
        fu, fv = gc + ou, gr + ov
        turned = (ou * (u0 - fu) > 0) | (ov * (v0 - fv) > 0)  # the sensor on the outer side of the face
        sel = np.flatnonzero(turned & hidden[k])
        if len(sel):
            clear = ~_occluded(win, cell, rows, r0, c0, px, py, ti[k[sel]],
                               ends=np.column_stack([fu[sel], fv[sel]]))
            hidden[k[sel[clear]]] = False


#: Most pieces a segment is cut in: the quick filter looks for blocked cells round each, and the crossings are
#: followed piece by piece from the sensor outwards (segments found stopped drop out).
_PIECES = 8
#: Grid lines a piece crosses, about (|du| + |dv| of a segment, in cells, per piece).
_PIECE_CELLS = 16.0


def _occluded(win, cell, rows, r0, c0, px, py, targets, ends=None) -> np.ndarray:
    """For each target (window row, col): whether a blocked cell of ``win`` stops the segment to its centre.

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
    dx, dy = cell
    h, w = win.shape
    n = len(targets)
    hidden = np.zeros(n, dtype=bool)
    u0, v0 = px / dx, (rows - 1) - py / dy  # the sensor in (col, row) units
    tr, tc = targets[:, 0], targets[:, 1]
    gr, gc = tr + r0, tc + c0  # the targets' grid rows and cols
    ut, vt = (gc.astype(np.float64), gr.astype(np.float64)) if ends is None else (ends[:, 0], ends[:, 1])
    Du, Dv = ut - u0, vt - v0
    # pieces crossing about _PIECE_CELLS grid lines, at most _PIECES (a short sensor needs no cutting)
    K = int(min(_PIECES, max(1, math.ceil(float(np.max(np.abs(Du) + np.abs(Dv))) / _PIECE_CELLS)))) if n else 1
    # --- which pieces have a blocked cell (other than the target) near them
    sat = np.zeros((h + 1, w + 1), dtype=np.int32)
    np.cumsum(np.cumsum(win, axis=0, dtype=np.int32), axis=1, out=sat[1:, 1:])
    tgt = win[tr, tc]
    near = np.zeros((K, n), dtype=bool)
    for q in range(K):  # the pieces of every segment at once
        ua, ub = u0 + Du * (q / K), u0 + Du * ((q + 1) / K)
        va, vb = v0 + Dv * (q / K), v0 + Dv * ((q + 1) / K)
        ca = np.clip(np.floor(np.minimum(ua, ub) + 0.5).astype(np.int64) - 1 - c0, 0, w - 1)
        cb = np.clip(np.floor(np.maximum(ua, ub) + 0.5).astype(np.int64) + 1 - c0, 0, w - 1) + 1
        ra = np.clip(np.floor(np.minimum(va, vb) + 0.5).astype(np.int64) - 1 - r0, 0, h - 1)
        rb = np.clip(np.floor(np.maximum(va, vb) + 0.5).astype(np.int64) + 1 - r0, 0, h - 1) + 1
        count = sat[rb, cb] - sat[ra, cb] - sat[rb, ca] + sat[ra, ca]
        count -= tgt & (ra <= tr) & (tr < rb) & (ca <= tc) & (tc < cb)  # the target does not count
        near[q] = count > 0
    if not near.any():
        return hidden
    # a False border: a cell off the window (off the grid: the window holds every segment of a sensor on the
    # grid) is clipped onto it, and does not occlude
    pad = np.zeros((h + 2, w + 2), dtype=bool)
    pad[1:-1, 1:-1] = win
    flat = pad.ravel()
    W = w + 2
    off_grid = not (0 <= math.floor(v0 + 0.5) - r0 < h and 0 <= math.floor(u0 + 0.5) - c0 < w)
    length = np.hypot(Du * dx, Dv * dy)  # [m]
    su, sv = np.sign(Du), np.sign(Dv)
    # vertical grid lines u = k + 0.5 strictly between the sensor and the target, k = first_v + su j, j < n_v;
    # horizontal ones v = m + 0.5, m = first_h + sv j, j < n_h
    first_v = np.where(su > 0, np.floor(u0 - 0.5) + 1, np.ceil(u0 - 0.5) - 1)
    first_h = np.where(sv > 0, np.floor(v0 - 0.5) + 1, np.ceil(v0 - 0.5) - 1)
    n_v = np.where(su > 0, np.ceil(ut - 0.5) - first_v, np.where(su < 0, first_v - np.floor(ut - 0.5), 0))
    n_h = np.where(sv > 0, np.ceil(vt - 0.5) - first_h, np.where(sv < 0, first_h - np.floor(vt - 0.5), 0))
    n_v, n_h = np.maximum(n_v, 0).astype(np.int64), np.maximum(n_h, 0).astype(np.int64)
    eps = CORNER_TOLERANCE * min(dx, dy)
    target_flat = (tr + 1) * W + (tc + 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        # along the vertical lines: v at line k is v0 + (k + 0.5 - u0) Dv / Du, linear in j
        slope_v = np.where(su != 0, Dv / Du, 0.0)
        av = v0 + (first_v + 0.5 - u0) * slope_v
        bv = slope_v * su
        thr_v = eps * np.abs(Dv) / length  # |v - (m + 0.5)| under it: through the corner (CORNER_TOLERANCE)
        col_v = first_v + (su > 0) - c0 + 1  # the (padded window's) column entered at j = 0
        slope_h = np.where(sv != 0, Du / Dv, 0.0)
        ah = u0 + (first_h + 0.5 - v0) * slope_h
        bh = slope_h * sv
        thr_h = eps * np.abs(Du) / length
        row_h = first_h + (sv > 0) - r0 + 1
    # the crossings j of each piece: t_j = (e0 + j) / |D| in [q / K, (q + 1) / K), as bounds B_q <= j < B_q+1
    qs = np.arange(K + 1)[:, None] / K
    e0v, e0h = su * (first_v + 0.5 - u0), sv * (first_h + 0.5 - v0)
    bnd_v = np.clip(np.ceil(qs * np.abs(Du) - e0v), 0, n_v).astype(np.int64)
    bnd_h = np.clip(np.ceil(qs * np.abs(Dv) - e0h), 0, n_h).astype(np.int64)
    bnd_v[K], bnd_h[K] = n_v, n_h
    for q in range(K):  # pieces, from the sensor out: all the segments still seen and near a blocked cell
        act = np.flatnonzero(near[q] & ~hidden)
        if not len(act):
            continue
        hid = np.zeros(len(act), dtype=bool)
        tf = target_flat[act][:, None]
        # --- vertical lines: the row there; a corner when it is (almost) on a horizontal line too
        lo, hi = bnd_v[q, act], bnd_v[q + 1, act]
        J = int((hi - lo).max())
        if J > 0:
            j = (lo[:, None] + np.arange(J)[None, :]).astype(np.float64)
            v = av[act][:, None] + bv[act][:, None] * j
            fl = np.floor(v)
            fr = v - fl
            corner = np.abs(fr - 0.5) < thr_v[act][:, None]
            valid = j < hi[:, None]
            col = col_v[act][:, None] + su[act][:, None] * j
            row = fl + (fr >= 0.5) - (r0 - 1)
            if off_grid:
                col, row = np.clip(col, 0, w + 1), np.clip(row, 0, h + 1)
            f = (row * W + col).astype(np.int64)
            hit = flat.take(f, mode="clip") & (f != tf) & valid & ~corner
            hid |= hit.any(axis=1)
            corner &= valid
            if corner.any():  # the cell entered is the diagonal one; the two it passes between together
                ii, jj = np.nonzero(corner)
                m = fl[ii, jj]  # the horizontal line m + 0.5
                s_v = sv[act][ii]
                row_c = m + (s_v > 0) - (r0 - 1)
                row_a = m + (s_v < 0) - (r0 - 1)
                col_c = col[ii, jj]
                col_a = col_c - su[act][ii]
                if off_grid:
                    row_c, row_a = np.clip(row_c, 0, h + 1), np.clip(row_a, 0, h + 1)
                    col_a = np.clip(col_a, 0, w + 1)
                fc = (row_c * W + col_c).astype(np.int64)
                fb = (row_a * W + col_c).astype(np.int64)
                fd = (row_c * W + col_a).astype(np.int64)
                stop = (flat[fc] & (fc != tf[ii, 0])) | (flat[fb] & flat[fd])
                np.logical_or.at(hid, ii, stop)
        # --- horizontal lines: the column there; corners are the vertical lines' (left out here)
        lo, hi = bnd_h[q, act], bnd_h[q + 1, act]
        J = int((hi - lo).max())
        if J > 0:
            j = (lo[:, None] + np.arange(J)[None, :]).astype(np.float64)
            u = ah[act][:, None] + bh[act][:, None] * j
            fl = np.floor(u)
            fr = u - fl
            corner = np.abs(fr - 0.5) < thr_h[act][:, None]
            valid = j < hi[:, None]
            if corner.any():  # a corner whose vertical line is not crossed (the sensor on it) stays ordinary
                ii, jj = np.nonzero(corner)
                line = fl[ii, jj] + 0.5
                s_u = su[act][ii]
                crossed = (s_u * (line - u0) > 0) & (s_u * (ut[act][ii] - line) > 0)
                corner[ii[~crossed], jj[~crossed]] = False
            row = row_h[act][:, None] + sv[act][:, None] * j
            col = fl + (fr >= 0.5) - (c0 - 1)
            if off_grid:
                col, row = np.clip(col, 0, w + 1), np.clip(row, 0, h + 1)
            f = (row * W + col).astype(np.int64)
            hit = flat.take(f, mode="clip") & (f != tf) & valid & ~corner
            hid |= hit.any(axis=1)
        hidden[act] = hid
    return hidden
