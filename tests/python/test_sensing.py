"""offroad.replanning.sensing.visible_window: range, field of view and occlusion by ray casting.

The vectorised ray casting is checked against a slow oracle written
separately: pure Python in exact rational arithmetic (fractions), every
blocked cell tested against the segment as an open box (Liang-Barsky), every
grid corner between two blocked cells tested for lying on the segment.
"""
from __future__ import annotations

import math
import time
from fractions import Fraction

import numpy as np
import pytest

from offroad import OffroadError
from offroad.replanning.sensing import visible_window, window_bounds


# --------------------------------------------------------------------------------------
# the oracle
# --------------------------------------------------------------------------------------


def present_rule(shape, cell, p, R, heading=0.0, fov=None):
    """The rule of _Drive.sense without occlusion (a copy, cell by cell): {(row, col): seen} over its window."""
    rows, cols = shape
    dx, dy = cell
    r = rows - 1 - math.floor(p[1] / dy + 0.5)
    c = math.floor(p[0] / dx + 0.5)
    nr, nc = math.ceil(R / dy) + 1, math.ceil(R / dx) + 1
    out = {}
    for row in range(max(0, r - nr), min(rows, r + nr + 1)):
        for col in range(max(0, c - nc), min(cols, c + nc + 1)):
            ddx = col * dx - p[0]
            ddy = (rows - 1 - row) * dy - p[1]
            d2 = ddx * ddx + ddy * ddy
            ok = d2 <= R * R
            near = d2 <= (0.5 * max(dx, dy)) ** 2
            if fov is not None:
                a = math.atan2(ddy, ddx) - heading
                a = (a + math.pi) % (2 * math.pi) - math.pi
                ok = ok and (abs(a) <= 0.5 * fov or near)
            out[(row, col)] = (ok, near)
    return out


def meets_open_box(px, py, qx, qy, x0, x1, y0, y1, line=False):
    """The segment p-q (the whole line with line=True) meets the open box (x0, x1) x (y0, y1): exact (Fractions)."""
    lo, hi = (None, None) if line else (Fraction(0), Fraction(1))
    for p0, d, a, b in ((px, qx - px, x0, x1), (py, qy - py, y0, y1)):
        if d == 0:
            if not a < p0 < b:
                return False
            continue
        ta, tb = (a - p0) / d, (b - p0) / d
        if ta > tb:
            ta, tb = tb, ta
        lo = ta if lo is None or ta > lo else lo
        hi = tb if hi is None or tb < hi else hi
    return lo < hi


def oracle(blocked, cell, p, R, heading=0.0, fov=None, corner_rule=True, faces=False):
    """{(row, col): seen} with occlusion, in exact arithmetic, one cell and one obstacle at a time."""
    rows, cols = blocked.shape
    F = Fraction
    dx, dy = F(cell[0]), F(cell[1])
    px, py = F(p[0]), F(p[1])
    half = F(1, 2)

    def box(r, c):
        return (c - half) * dx, (c + half) * dx, (rows - 1 - r - half) * dy, (rows - 1 - r + half) * dy

    def contains_p(r, c):  # the closed box holds the sensor
        x0, x1, y0, y1 = box(r, c)
        return x0 <= px <= x1 and y0 <= py <= y1

    geo = present_rule(blocked.shape, cell, p, R, heading, fov)
    occluders = [(r, c) for (r, c) in zip(*np.nonzero(blocked)) if not contains_p(r, c)]
    # grid corners (between rows m, m+1 and cols k, k+1) with a diagonal pair of blocked cells
    corners = []
    for m in range(-1, rows):
        for k in range(-1, cols):
            def b(r, c):
                return 0 <= r < rows and 0 <= c < cols and bool(blocked[r, c]) and not contains_p(r, c)
            if (b(m, k) and b(m + 1, k + 1)) or (b(m, k + 1) and b(m + 1, k)):
                corners.append((m, k))
    def stopped(qx, qy, r, c):
        """The segment from the sensor to (qx, qy), a point of cell (r, c), is stopped."""
        if any(meets_open_box(px, py, qx, qy, *box(rb, cb)) for rb, cb in occluders if (rb, cb) != (r, c)):
            return True
        for m, k in corners if corner_rule else ():
            cx, cy = (k + half) * dx, (rows - 1 - m - half) * dy
            if (qx - px) * (cy - py) != (qy - py) * (cx - px):
                continue  # not on the line
            t = (cx - px) / (qx - px) if qx != px else (cy - py) / (qy - py)
            if not 0 < t < 1:
                continue
            # the two cells at the corner whose interiors the line does not enter: it passes between them
            around = [(m, k), (m, k + 1), (m + 1, k), (m + 1, k + 1)]
            aside = [rc for rc in around if not meets_open_box(px, py, qx, qy, *box(*rc), line=True)]
            if len(aside) == 2 and all(0 <= a < rows and 0 <= b_ < cols and blocked[a, b_] for a, b_ in aside):
                return True
        return False

    out = {}
    for (r, c), (ok, near) in geo.items():
        if not ok or near:
            out[(r, c)] = ok
            continue
        qx, qy = c * dx, (rows - 1 - r) * dy
        seen = not stopped(qx, qy, r, c)
        if faces and not seen and blocked[r, c]:
            x0, x1, y0, y1 = box(r, c)
            for fx, fy in ((x1, qy), (x0, qy), (qx, y1), (qx, y0)):  # the faces turned towards the sensor
                turned = (fx != qx and (px - fx) * (fx - qx) > 0) or (fy != qy and (py - fy) * (fy - qy) > 0)
                if turned and not stopped(fx, fy, r, c):
                    seen = True
                    break
        out[(r, c)] = seen
    return out


def as_dict(r0, c0, seen):
    return {(r0 + i, c0 + j): bool(seen[i, j]) for i in range(seen.shape[0]) for j in range(seen.shape[1])}


def full(shape, r0, c0, seen):
    m = np.zeros(shape, bool)
    m[r0:r0 + seen.shape[0], c0:c0 + seen.shape[1]] = seen
    return m


# --------------------------------------------------------------------------------------
# the oracle agrees
# --------------------------------------------------------------------------------------


def scenes(n, seed):
    rng = np.random.default_rng(seed)
    for i in range(n):
        rows, cols = int(rng.integers(5, 13)), int(rng.integers(5, 13))
        cell = [(1.0, 1.0), (0.5, 0.5), (2.0, 2.0), (1.0, 0.5), (0.5, 2.0)][i % 5]
        blocked = rng.random((rows, cols)) < [0.1, 0.2, 0.35][i % 3]
        if i % 2 == 0:  # 1-cell diagonal logs (either way): corners between blocked cells
            d, flip = int(rng.integers(-3, 4)), i % 4 == 0
            for r in range(rows):
                c = (cols - 1 - r - d) if flip else r + d
                if 0 <= c < cols:
                    blocked[r, c] = True
        kind = i % 3 if i % 5 else 0
        if kind == 0:  # a cell centre: many segments through grid corners exactly
            r, c = int(rng.integers(rows)), int(rng.integers(cols))
            p = (c * cell[0], (rows - 1 - r) * cell[1])
        elif kind == 1:  # a grid corner or a point on a grid line
            r, c = int(rng.integers(rows)), int(rng.integers(cols))
            p = ((c + 0.5) * cell[0], (rows - 1 - r + (0.5 if rng.random() < 0.5 else 0.25)) * cell[1])
        else:  # anywhere, a little off the grid too
            p = (float(rng.uniform(-0.4, cols - 0.6)) * cell[0], float(rng.uniform(-0.4, rows - 0.6)) * cell[1])
        R = float(rng.uniform(1.5, 8.0)) * max(cell)
        fov = None if rng.random() < 0.6 else float(rng.uniform(0.5, 2 * math.pi))
        heading = float(rng.uniform(-math.pi, math.pi))
        yield blocked, cell, p, R, heading, fov


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_the_vectorised_ray_casting_equals_the_exact_oracle(seed):
    hidden = by_corners = 0
    for blocked, cell, p, R, heading, fov in scenes(20, seed):
        r0, c0, seen = visible_window(blocked, cell, p, R, heading=heading, field_of_view=fov)
        got = as_dict(r0, c0, seen)
        want = oracle(blocked, cell, p, R, heading, fov)
        assert got == want, [(k, got[k], want[k]) for k in want if got[k] != want[k]][:5]
        hidden += sum(as_dict(*visible_window(blocked, cell, p, R, heading=heading, field_of_view=fov,
                                              occlusion=False)).values()) - sum(got.values())
        by_corners += sum(oracle(blocked, cell, p, R, heading, fov, corner_rule=False).values()) - sum(want.values())
    assert hidden > 100 and by_corners > 0  # the scenes hide cells, some of them only behind corners


@pytest.mark.parametrize("seed", [4, 5])
def test_faces_of_blocked_cells_against_the_oracle(seed):
    more = 0
    for blocked, cell, p, R, heading, fov in scenes(16, seed):
        got = as_dict(*visible_window(blocked, cell, p, R, heading=heading, field_of_view=fov, faces=True))
        want = oracle(blocked, cell, p, R, heading, fov, faces=True)
        assert got == want, [(k, got[k], want[k]) for k in want if got[k] != want[k]][:5]
        plain = as_dict(*visible_window(blocked, cell, p, R, heading=heading, field_of_view=fov))
        assert all(got[k] or not plain[k] for k in plain)  # faces only adds blocked cells
        assert all(got[k] == plain[k] for k in plain if not blocked[k])
        more += sum(got.values()) - sum(plain.values())
    assert more > 0


def test_a_wall_along_the_line_of_sight_shows_its_cells_with_faces():
    b = np.zeros((30, 13), bool)
    b[5:25, 4] = b[5:25, 8] = True  # a corridor 3 cells wide inside, cols 5..7
    p = (6.0, 14.0)  # its centre line, row 15
    plain = full(b.shape, *visible_window(b, 1.0, p, 8.0))
    faced = full(b.shape, *visible_window(b, 1.0, p, 8.0, faces=True))
    # by the centres, only the wall cells within about 2 rows; by the faces, all of them in range
    assert plain[13:18, 4].all() and not plain[[10, 11, 19, 20], 4].any()
    assert faced[8:23, 4].all() and faced[8:23, 8].all()
    assert not faced[:, :4].any() and not faced[:, 9:].any()  # nothing behind the walls
    assert np.array_equal(plain & ~b, faced & ~b)


def test_segments_cut_in_pieces_give_the_same(monkeypatch):
    from offroad.replanning import sensing

    # small scenes with every segment cut in the most pieces, against the oracle
    monkeypatch.setattr(sensing, "_PIECE_CELLS", 1.0)
    for blocked, cell, p, R, heading, fov in scenes(12, 7):
        got = as_dict(*visible_window(blocked, cell, p, R, heading=heading, field_of_view=fov))
        assert got == oracle(blocked, cell, p, R, heading, fov)
    # a large window: cut in 1, 3 and 8 pieces, the same
    rng = np.random.default_rng(8)
    b = rng.random((160, 160)) < 0.08
    b[40:120, 100] = True
    b |= np.eye(160, k=-30, dtype=bool)  # a 1-cell diagonal log
    results = []
    for cells in (1e9, 20.0, 1.0):
        monkeypatch.setattr(sensing, "_PIECE_CELLS", cells)
        for p in [(80.0, 80.0), (61.3, 97.7), (100.5, 79.5)]:
            results.append(visible_window(b, 1.0, p, 40.0)[2])
    assert all(np.array_equal(a, c) for a, c in zip(results[:3], results[3:6]))
    assert all(np.array_equal(a, c) for a, c in zip(results[:3], results[6:]))


def test_a_segment_through_the_corner_of_two_blocked_cells_is_stopped():
    b = np.zeros((9, 9), bool)
    p = (6.0, 2.0)  # the centre of cell (6, 6); 45 degrees to (4, 4) passes the corner between rows 5/6, cols 5/6
    b[5, 6] = True
    seen = full(b.shape, *visible_window(b, 1.0, p, 6.0))
    assert seen[4, 4] and seen[5, 5]  # one blocked cell at the corner: grazed, not stopped
    b[6, 5] = True
    seen = full(b.shape, *visible_window(b, 1.0, p, 6.0))
    assert not seen[4, 4] and not seen[5, 5] and not seen[3, 3]  # the zero-width gap is closed
    assert seen[5, 6] and seen[6, 5]  # the two cells themselves are seen
    # a 1-cell-wide diagonal log (cells touching at corners) is opaque
    log = np.eye(15, dtype=bool)
    seen = full(log.shape, *visible_window(log, 1.0, (3.0, 3.0), 10.0))  # cell (11, 3), below the log
    assert seen[11, 3] and seen[5, 5] and not seen[2, 10] and not seen[5, 9]


# --------------------------------------------------------------------------------------
# walls, the present rule, field of view, edges
# --------------------------------------------------------------------------------------


def test_a_wall_hides_what_is_behind_it_and_its_face_is_seen():
    rows, cols = 31, 31
    b = np.zeros((rows, cols), bool)
    b[10:21, 15] = True  # a north-south wall 11 cells long, 5 cells east of the sensor
    p = (10.0, 15.0)  # cell (15, 10)
    seen = full(b.shape, *visible_window(b, 1.0, p, 12.0))
    assert seen[15, 15] and seen[12:19, 15].all()  # its face
    assert not seen[15, 16:23].any()  # straight behind it
    assert not seen[13:18, 16:22].any()
    assert seen[15, 10:15].all()  # in front of it
    assert seen[15, 3:10].all() and seen[8, 15] and seen[22, 15]  # the other way, and past its ends
    no_occ = full(b.shape, *visible_window(b, 1.0, p, 12.0, occlusion=False))
    assert no_occ[15, 16:23].all()
    # the wall's far side is never seen, its cells beyond the near face row are seen (their faces) or not
    assert not (seen & ~no_occ).any()
    # on anisotropic cells too
    b2 = np.zeros((31, 61), bool)
    b2[10:21, 30] = True
    seen2 = full(b2.shape, *visible_window(b2, (0.5, 1.0), (10.0, 15.0), 12.0))
    assert seen2[15, 30] and not seen2[15, 31:45].any() and seen2[15, 5:30].all()


@pytest.mark.parametrize("cell,p,R,heading,fov", [
    ((1.0, 1.0), (7.3, 4.9), 5.0, 0.0, None),
    ((0.5, 0.5), (3.1, 2.2), 3.7, 1.0, math.radians(120)),
    ((1.0, 2.0), (0.0, 0.0), 9.0, -2.0, math.radians(60)),
    ((2.0, 1.0), (30.0, 3.0), 4.0, 3.0, math.radians(10)),  # the near cell is seen whatever the heading
    ((1.0, 1.0), (-0.4, 19.4), 6.0, 0.5, 2 * math.pi),
])
def test_without_occlusion_it_is_the_present_rule(cell, p, R, heading, fov):
    rng = np.random.default_rng(5)
    b = rng.random((20, 20)) < 0.3
    r0, c0, seen = visible_window(b, cell, p, R, heading=heading, field_of_view=fov, occlusion=False)
    want = {k: ok for k, (ok, near) in present_rule(b.shape, cell, p, R, heading, fov).items()}
    assert as_dict(r0, c0, seen) == want
    assert (r0, c0) == window_bounds(b.shape, cell, p, R)[::2]
    # occlusion only takes cells away
    r0b, c0b, occ = visible_window(b, cell, p, R, heading=heading, field_of_view=fov)
    assert (r0b, c0b) == (r0, c0) and not (occ & ~seen).any()
    # nothing blocked: occlusion changes nothing
    assert np.array_equal(visible_window(np.zeros_like(b), cell, p, R, heading=heading, field_of_view=fov)[2], seen)


def test_field_of_view():
    b = np.zeros((41, 41), bool)
    p = (20.0, 20.0)  # cell (20, 20)
    seen = full(b.shape, *visible_window(b, 1.0, p, 10.0, heading=math.pi / 2, field_of_view=math.radians(90)))
    assert seen[10, 20] and seen[15, 16] and seen[15, 24] and seen[20, 20]  # ahead (north), at 45 deg, itself
    assert not seen[25, 20] and not seen[20, 25] and not seen[20, 15] and not seen[14, 13]
    b[15, 20] = True
    seen = full(b.shape, *visible_window(b, 1.0, p, 10.0, heading=math.pi / 2, field_of_view=math.radians(90)))
    assert seen[15, 20] and not seen[12, 20] and not seen[11, 20] and seen[12, 17]


def test_the_edges_of_the_grid():
    b = np.zeros((12, 12), bool)
    b[9, 2] = True
    # at a corner of the grid: the window is clipped, the cells behind the block still hidden
    r0, c0, seen = visible_window(b, 1.0, (0.0, 0.0), 6.0)  # cell (11, 0)
    assert (r0, c0) == (4, 0) and seen.shape == (8, 8)
    m = full(b.shape, r0, c0, seen)
    assert m[11, 0] and m[9, 2] and not m[8, 3] and not m[7, 4] and m[11, 5]
    # just off the grid (the vehicle within its clearance of the edge): seen from outside
    r0, c0, seen = visible_window(b, 1.0, (-0.49, 5.0), 4.0)
    assert seen.any() and c0 == 0
    assert as_dict(r0, c0, seen) == oracle(b, (1.0, 1.0), (-0.49, 5.0), 4.0)
    # a few cells off the grid: what lies outside it does not occlude, nor wraps round to the other side
    b3 = np.random.default_rng(4).random((12, 12)) < 0.25
    for p in [(-3.0, 5.0), (-2.6, -2.2), (13.7, 4.0), (5.5, 13.5), (14.0, 14.0)]:
        r0, c0, seen = visible_window(b3, 1.0, p, 7.0)
        assert as_dict(r0, c0, seen) == oracle(b3, (1.0, 1.0), p, 7.0), p
    # far off the grid: an empty window
    r0, c0, seen = visible_window(b, 1.0, (-50.0, 5.0), 4.0)
    assert seen.shape[1] == 0 and seen.dtype == bool
    # a blocked cell holding the sensor does not blind it
    b2 = np.zeros((9, 9), bool)
    b2[4, 4] = True
    seen = full(b2.shape, *visible_window(b2, 1.0, (4.0, 4.0), 4.0))
    assert seen[4, 4] and seen[4, 0] and seen[0, 4]


def test_integer_maps_and_a_single_cell():
    b = np.zeros((10, 10), np.uint8)
    b[5, 5] = 3
    assert np.array_equal(visible_window(b, 1.0, (2.0, 4.0), 5.0)[2], visible_window(b != 0, 1.0, (2.0, 4.0), 5.0)[2])
    r0, c0, seen = visible_window(np.ones((1, 1), bool), 1.0, (0.0, 0.0), 1.0)
    assert (r0, c0) == (0, 0) and seen.tolist() == [[True]]


@pytest.mark.parametrize("call,pattern", [
    (lambda: visible_window(np.zeros(5, bool), 1.0, (0, 0), 3.0), r"blocked must be a \(rows, cols\)"),
    (lambda: visible_window(np.zeros((0, 4), bool), 1.0, (0, 0), 3.0), r"at least one cell"),
    (lambda: visible_window(np.array([["a"]]), 1.0, (0, 0), 3.0), r"boolean"),
    (lambda: visible_window(np.zeros((4, 4)), 0.0, (0, 0), 3.0), r"cell_size must be"),
    (lambda: visible_window(np.zeros((4, 4)), (1.0, math.nan), (0, 0), 3.0), r"cell_size must be"),
    (lambda: visible_window(np.zeros((4, 4)), 1.0, (math.nan, 0), 3.0), r"position x must be a finite number"),
    (lambda: visible_window(np.zeros((4, 4)), 1.0, (0, math.inf), 3.0), r"position y must be a finite number"),
    (lambda: visible_window(np.zeros((4, 4)), 1.0, 3.0, 3.0), r"position must be \(x, y\)"),
    (lambda: visible_window(np.zeros((4, 4)), 1.0, (0, 0), 0.0), r"sensor_range must be a finite number > 0"),
    (lambda: visible_window(np.zeros((4, 4)), 1.0, (0, 0), -2.0), r"sensor_range must be a finite number > 0"),
    (lambda: visible_window(np.zeros((4, 4)), 1.0, (0, 0), math.inf), r"sensor_range must be a finite number > 0"),
    (lambda: visible_window(np.zeros((4, 4)), 1.0, (0, 0), 3.0, heading=math.nan), r"heading must be"),
    (lambda: visible_window(np.zeros((4, 4)), 1.0, (0, 0), 3.0, field_of_view=0.0), r"field_of_view must be"),
    (lambda: visible_window(np.zeros((4, 4)), 1.0, (0, 0), 3.0, field_of_view=7.0), r"field_of_view must be"),
    # ints beyond float, cells so small that the position in cells overflows, flags that are not bools
    (lambda: visible_window(np.zeros((4, 4)), 1.0, (10 ** 400, 0), 3.0), r"position x must be a finite number"),
    (lambda: visible_window(np.zeros((4, 4)), 10 ** 400, (0, 0), 3.0), r"cell_size"),
    (lambda: visible_window(np.zeros((4, 4)), 1e-300, (1e10, 0), 3.0), r"beyond the float range in cells"),
    (lambda: visible_window(np.zeros((4, 4)), 1e-10, (0, 0), 1e300), r"beyond the float range in cells"),
    (lambda: visible_window(np.zeros((4, 4)), 1.0, (0, 0), 3.0, occlusion=None), r"occlusion must be True or False"),
    (lambda: visible_window(np.zeros((4, 4)), 1.0, (0, 0), 3.0, faces="yes"), r"faces must be True or False"),
    (lambda: visible_window(np.ones((4, 4), bool), 1.0, (2.0 ** 24 + 1, 0), 2.0 ** 25), r"too far for occlusion"),
    (lambda: window_bounds((4, 4), 1.0, (math.nan, 0), 3.0), r"position x must be a finite number"),
    (lambda: window_bounds((4, 4), -1.0, (0, 0), 3.0), r"cell_size"),
])
def test_bad_input_names_the_argument(call, pattern):
    with pytest.raises(OffroadError, match=pattern):
        call()


def test_numpy_scalars_and_0_d_arrays_are_numbers():
    b = np.random.default_rng(2).random((12, 12)) < 0.2
    want = visible_window(b, 1.0, (5.0, 6.0), 4.0, heading=0.5, field_of_view=2.0)
    got = visible_window(b, np.array(1.0), np.array([5.0, 6.0]), np.array(4.0), heading=np.float32(0.5),
                         field_of_view=np.array(2.0))
    assert got[:2] == want[:2] and np.array_equal(got[2], want[2])
    assert window_bounds(b.shape, 1.0, (5.0, 6.0), 4.0) == window_bounds(b.shape, (1, 1), np.array([5, 6]), 4)


@pytest.mark.parametrize("dist", [1e3, 1e5, 1.6e7])
def test_a_sensor_far_off_the_grid_with_the_range_to_reach_it(dist):
    # the segments' crossings off the grid are skipped: before, a sensor 1e6 cells away took 0.6 GB (and 1e7
    # cells away 6 GB); farther than 2**24 cells from the origin occlusion is refused
    rng = np.random.default_rng(6)
    b = rng.random((8, 9)) < 0.3
    for ang in (0.3, 2.0, 3.5, 5.0):
        p = (4.2 + dist * math.cos(ang), 3.4 + dist * math.sin(ang))
        got = as_dict(*visible_window(b, 1.0, p, dist + 20.0))
        assert got == oracle(b, (1.0, 1.0), p, dist + 20.0), ang
        assert any(got.values()) and not all(got.values())  # some cells seen, some hidden
    # with a range that does not reach the grid: an empty window
    r0, c0, seen = visible_window(b, 1.0, (dist, dist), 10.0)
    assert seen.size == 0


def test_a_30_m_sensor_on_half_metre_cells_is_fast():
    rng = np.random.default_rng(0)
    b = rng.random((400, 400)) < 0.1  # dense clutter: the slow case (sparse maps skip most segments)
    b[150:250, 230] = True  # and a wall
    args = (b, 0.5, (100.3, 100.1), 30.0)

    def best(occ):
        times = []
        for _ in range(5):
            t0 = time.perf_counter()
            visible_window(*args, occlusion=occ)
            times.append(time.perf_counter() - t0)
        return min(times)

    plain, occluded = best(False), best(True)
    print(f"\nvisible_window, 30 m on 0.5 m cells: {1e3 * plain:.3f} ms without occlusion, {1e3 * occluded:.1f} ms "
          f"with (x{occluded / plain:.0f})")
    assert occluded < 0.5  # seconds: a sensing every half second of driving stays affordable
