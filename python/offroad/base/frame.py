"""The grid frames: every conversion between a cell (row, col) and a point (x, y).

Two frames, one owner (after grid_map's ``GridMapMath`` and rasterio's
``transform.xy`` / ``rowcol``). Row 0 is north in both, and a cell's point is
its centre:

* the **map frame** of a terrain: ``x = x0 + col * dx``, ``y = y0 - row * dy``,
  where ``(x0, y0)`` is the centre of the north-west cell and ``(dx, dy)`` the
  cell size in map units (the CRS's: degrees, feet or metres);
* the **metric frame** every planner, path and vehicle works in: metres, x east,
  y north, ``(0, 0)`` at the centre of the south-west cell, so
  ``x = col * dx``, ``y = (rows - 1 - row) * dy`` with ``(dx, dy)`` the cell
  size in metres. It is the map frame with ``x0 = 0``, ``y0 = (rows - 1) dy``,
  computed as written here so that a cell centre's y is an exact multiple of
  dy (the compiled core's ``offroad::GridFrame`` computes the same way).

The inverse maps a point to fractional cell coordinates, with cell centres at
integers, and to its nearest cell: the one whose square (centre +- half a cell)
holds it, ties going to the cell with the larger coordinate in x and y.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

__all__ = ["GridFrame"]


@dataclass(frozen=True)
class GridFrame:
    """A grid's frame: shape, cell size and, for the map frame, the north-west cell centre.

    ``x0 = y0 = None`` is the metric frame (see the module docstring).
    """

    rows: int
    cols: int
    dx: float
    dy: float
    x0: Optional[float] = None
    y0: Optional[float] = None

    @classmethod
    def metric(cls, shape: Tuple[int, int], cell_size: Tuple[float, float]) -> "GridFrame":
        """The metric frame of a grid of ``shape`` cells of ``cell_size`` (dx, dy) metres."""
        return cls(int(shape[0]), int(shape[1]), float(cell_size[0]), float(cell_size[1]))

    @property
    def is_metric(self) -> bool:
        return self.x0 is None


    # --- cell -> point ----------------------------------------------------------------
    def xy(self, row, col) -> Tuple[np.ndarray, np.ndarray]:
        """x, y of cell centres (scalars or arrays, fractional cells too)."""
        r = np.asarray(row, dtype=float)
        c = np.asarray(col, dtype=float)
        if self.is_metric:
            return c * self.dx, (self.rows - 1 - r) * self.dy
        return self.x0 + c * self.dx, self.y0 - r * self.dy

    def points(self, cells) -> np.ndarray:
        """(n, 2) points of (n, 2) cells (row, col)."""
        cells = np.asarray(cells)
        x, y = self.xy(cells[..., 0], cells[..., 1])
        return np.stack([x, y], axis=-1)

    def point(self, cell) -> np.ndarray:
        """The point (x, y) of one cell (row, col), as a float array of 2."""
        x, y = self.xy(cell[0], cell[1])
        return np.array([float(x), float(y)])

    # --- point -> cell ----------------------------------------------------------------
    def fractional(self, x, y) -> Tuple[np.ndarray, np.ndarray]:
        """(row, col) as fractions of cells, centres at integers."""
        px = np.asarray(x, dtype=float)
        py = np.asarray(y, dtype=float)
        if self.is_metric:
            return (self.rows - 1) - py / self.dy, px / self.dx
        return (self.y0 - py) / self.dy, (px - self.x0) / self.dx

    def nearest(self, x, y) -> Tuple[np.ndarray, np.ndarray]:
        """(row, col) int64 of the cells holding points (x, y); may be off the grid (see :meth:`inside`)."""
        px = np.asarray(x, dtype=float)
        py = np.asarray(y, dtype=float)
        if self.is_metric:
            col = np.floor(px / self.dx + 0.5)
            row = (self.rows - 1) - np.floor(py / self.dy + 0.5)
        else:
            col = np.floor((px - self.x0) / self.dx + 0.5)
            row = np.floor((self.y0 - py) / self.dy + 0.5)
        return row.astype(np.int64), col.astype(np.int64)

    def nearest_cell(self, x: float, y: float) -> Tuple[int, int]:
        """(row, col) of the cell holding one point, as Python ints (exact however far off the grid)."""
        if self.is_metric:
            return (self.rows - 1) - math.floor(y / self.dy + 0.5), math.floor(x / self.dx + 0.5)
        return math.floor((self.y0 - y) / self.dy + 0.5), math.floor((x - self.x0) / self.dx + 0.5)

    def inside(self, row, col) -> np.ndarray:
        """Whether cells (row, col) are on the grid."""
        r = np.asarray(row)
        c = np.asarray(col)
        return (r >= 0) & (r < self.rows) & (c >= 0) & (c < self.cols)
