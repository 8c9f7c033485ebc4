"""Cells of the drive's world in the metric frame: boxes, probes, and masks of discs and lines."""
from __future__ import annotations

from typing import Tuple

import numpy as np

from ..base.frame import GridFrame


class DriveGrid:
    """Cell geometry of a terrain in its metric frame (:class:`offroad.base.frame.GridFrame`): boxes and probes."""

    def __init__(self, terrain):
        self.frame = GridFrame.metric(terrain.shape, terrain.cell_size)
        self.rows, self.cols = terrain.shape
        self.dx, self.dy = terrain.cell_size
        self.z = terrain.elevation

    def rc(self, x, y):
        return self.frame.nearest(x, y)

    def cell(self, xy) -> Tuple[int, int]:
        r, c = self.rc(xy[0], xy[1])
        return int(r), int(c)

    def inside(self, r, c):
        return self.frame.inside(r, c)

    def blocked_at(self, mask, x, y):
        """True where (x, y) lies in a cell of ``mask`` or off the grid."""
        r, c = self.rc(x, y)
        ok = self.inside(r, c)
        out = ~ok
        out[ok] = mask[r[ok], c[ok]]
        return out

    def intrudes(self, mask, xy, b):
        """Points whose L-inf distance to the free cells exceeds b (all four corners of their box blocked)."""
        xy = np.atleast_2d(xy)
        res = np.ones(len(xy), dtype=bool)
        for sx in (-b, b):
            for sy in (-b, b):
                res &= self.blocked_at(mask, xy[:, 0] + sx, xy[:, 1] + sy)
        return res

    def box_cells(self, xy, b):
        """Flat indices of the cells within L-inf distance b of each point (4 per point, -1 off the grid)."""
        out = []
        for sx in (-b, b):
            for sy in (-b, b):
                r, c = self.rc(xy[:, 0] + sx, xy[:, 1] + sy)
                ok = self.inside(r, c)
                out.append(np.where(ok, r * self.cols + c, -1))
        return np.stack(out, axis=1)

    def centre(self, cell) -> np.ndarray:
        return self.frame.point(cell)

    def centres(self, cells) -> np.ndarray:
        return self.frame.points(cells)

    def box_probe(self, pos, half):
        """(rows, cols, on_grid) of 9 points per sample: the corners, edge middles and centre of its box of
        half-width ``half`` (< one cell). Every cell the box overlaps holds one of them."""
        for sx in (-half, 0.0, half):
            for sy in (-half, 0.0, half):
                r, c = self.rc(pos[:, 0] + sx, pos[:, 1] + sy)
                yield r, c, self.inside(r, c)


def disc_mask(shape, centre, radius) -> np.ndarray:
    """(rows, cols) bool: the cells whose centres lie within ``radius`` cells of ``centre`` (row, col): a pond."""
    rr, cc = np.ogrid[:shape[0], :shape[1]]
    return (rr - centre[0]) ** 2 + (cc - centre[1]) ** 2 <= radius * radius


def line_mask(shape, a, b, width=1) -> np.ndarray:
    """(rows, cols) bool: the cells within width/2 (+ half a cell) of the segment between cells a and b
    (row, col): a fallen tree, a wall, a fence."""
    rr, cc = np.mgrid[:shape[0], :shape[1]]
    a, b = np.asarray(a, float), np.asarray(b, float)
    ab = b - a
    n2 = float(ab @ ab)
    t = np.clip(((rr - a[0]) * ab[0] + (cc - a[1]) * ab[1]) / n2, 0.0, 1.0) if n2 > 0 else np.zeros(rr.shape)
    d2 = (rr - a[0] - t * ab[0]) ** 2 + (cc - a[1] - t * ab[1]) ** 2
    return d2 <= (0.5 * width) ** 2 + 0.25
