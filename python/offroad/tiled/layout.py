"""How a grid is cut into tiles, and the one-cell halo of a tile assembled from its neighbours' borders."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Iterator, Tuple

import numpy as np

Tile = Tuple[int, int]

#: A tile's border values (its own outermost rows and columns): top row, bottom row, left column, right column.
Borders = Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


@dataclass(frozen=True)
class TileLayout:
    """A ``rows`` x ``cols`` grid in tiles of ``tile`` x ``tile`` cells (the last row and column of tiles may
    be smaller)."""

    rows: int
    cols: int
    tile: int

    @property
    def shape(self) -> Tuple[int, int]:
        """(tile rows, tile columns)."""
        return -(-self.rows // self.tile), -(-self.cols // self.tile)

    @property
    def count(self) -> int:
        tr, tc = self.shape
        return tr * tc

    def tiles(self) -> Iterator[Tile]:
        tr, tc = self.shape
        for i in range(tr):
            for j in range(tc):
                yield (i, j)

    def bounds(self, t: Tile) -> Tuple[int, int, int, int]:
        """(r0, r1, c0, c1): the tile's rows r0..r1-1 and columns c0..c1-1."""
        i, j = t
        r0, c0 = i * self.tile, j * self.tile
        return r0, min(self.rows, r0 + self.tile), c0, min(self.cols, c0 + self.tile)

    def tile_of(self, r: int, c: int) -> Tile:
        return (int(r) // self.tile, int(c) // self.tile)

    def contains(self, t: Tile) -> bool:
        tr, tc = self.shape
        return 0 <= t[0] < tr and 0 <= t[1] < tc

    def neighbours(self, t: Tile):
        """The tiles around ``t`` that are on the grid (up to eight)."""
        i, j = t
        return [(i + di, j + dj) for di in (-1, 0, 1) for dj in (-1, 0, 1)
                if (di or dj) and self.contains((i + di, j + dj))]

    def halo(self, t: Tile, borders: Dict[Tile, Borders], fill: float = np.inf
             ) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The ring around tile ``t`` from the borders of its eight neighbours (``fill`` where a neighbour is off
        the grid or has no borders yet; +inf for values, NaN for elevations): (top (C + 2), bottom (C + 2),
        left (R), right (R))."""
        i, j = t
        r0, r1, c0, c1 = self.bounds(t)
        R, C = r1 - r0, c1 - c0
        inf = fill
        top, bottom = np.full(C + 2, inf), np.full(C + 2, inf)
        left, right = np.full(R, inf), np.full(R, inf)
        b = borders.get
        if (n := b((i - 1, j))) is not None:
            top[1:C + 1] = n[1]
        if (n := b((i - 1, j - 1))) is not None:
            top[0] = n[1][-1]
        if (n := b((i - 1, j + 1))) is not None:
            top[C + 1] = n[1][0]
        if (n := b((i + 1, j))) is not None:
            bottom[1:C + 1] = n[0]
        if (n := b((i + 1, j - 1))) is not None:
            bottom[0] = n[0][-1]
        if (n := b((i + 1, j + 1))) is not None:
            bottom[C + 1] = n[0][0]
        if (n := b((i, j - 1))) is not None:
            left[:] = n[3]
        if (n := b((i, j + 1))) is not None:
            right[:] = n[2]
        return top, bottom, left, right

    def woken(self, t: Tile, old: Borders, new: Borders, borders: Dict[Tile, Borders],
              step: float) -> Dict[Tile, float]:
        """The neighbours whose cells tile ``t``'s new borders may improve, each with the lowest such value (its
        priority). A border cell x can lower a neighbouring cell y only if V(x) + C(y, x) < V(y); every move
        costs at least ``step`` (alpha_d times the shorter cell side: the slope term is >= 0 and the rounded
        sum is at least the rounded distance term), so a neighbour is woken only where x changed and
        V(x) + step < V(y) for some adjacent y of the neighbour's border as last known (+inf before its first
        solve); otherwise no cell of it can change."""
        i, j = t
        out: Dict[Tile, float] = {}
        inf = np.inf

        def near(a: np.ndarray) -> np.ndarray:  # the highest of the (up to) 3 facing cells adjacent to each cell
            p = np.concatenate(([-inf], a, [-inf]))
            return np.maximum(np.maximum(p[:-2], p[1:-1]), p[2:])

        def add(n: Tile, vals: np.ndarray, changed: np.ndarray, facing) -> None:
            if not self.contains(n) or not changed.any():
                return
            nb = borders.get(n)
            if nb is None:
                sel = changed
            else:
                with np.errstate(invalid="ignore"):
                    sel = changed & (vals + step < facing(nb))
            if sel.any():
                out[n] = min(out.get(n, inf), float(vals[sel].min()))

        top, bottom, left, right = (o != n for o, n in zip(old, new))
        add((i - 1, j), new[0], top, lambda nb: near(nb[1]))
        add((i + 1, j), new[1], bottom, lambda nb: near(nb[0]))
        add((i, j - 1), new[2], left, lambda nb: near(nb[3]))
        add((i, j + 1), new[3], right, lambda nb: near(nb[2]))
        add((i - 1, j - 1), new[0][:1], top[:1], lambda nb: nb[1][-1:])
        add((i - 1, j + 1), new[0][-1:], top[-1:], lambda nb: nb[1][:1])
        add((i + 1, j - 1), new[1][:1], bottom[:1], lambda nb: nb[0][-1:])
        add((i + 1, j + 1), new[1][-1:], bottom[-1:], lambda nb: nb[0][:1])
        return out


def borders_of(values: np.ndarray) -> Borders:
    """The border values of a tile's (R, C) values (copies)."""
    return (values[0].copy(), values[-1].copy(), values[:, 0].copy(), values[:, -1].copy())


def infinite_borders(layout: TileLayout, t: Tile) -> Borders:
    r0, r1, c0, c1 = layout.bounds(t)
    return (np.full(c1 - c0, np.inf), np.full(c1 - c0, np.inf), np.full(r1 - r0, np.inf), np.full(r1 - r0, np.inf))
