"""The independent oracle of the route-planning tests: the grid as a scipy graph, solved by scipy's Dijkstra."""
from __future__ import annotations

from typing import NamedTuple, Optional

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra


RTOL = 1e-12


class Edges(NamedTuple):
    """All allowed directed moves: linear indices, rise |dz|, slope |dz| / d, length d, action."""

    src: np.ndarray
    dst: np.ndarray
    rise: np.ndarray
    slope: np.ndarray
    length: np.ndarray
    action: np.ndarray


def move_length(action: int, dx: float, dy: float) -> float:
    dr, dc = MOVES[action - 1]
    if dr == 0:
        return float(dx)
    if dc == 0:
        return float(dy)
    return float(np.hypot(dx, dy))


def free_cells(z: np.ndarray, blocked: Optional[np.ndarray]) -> np.ndarray:
    free = np.isfinite(z)
    if blocked is not None:
        free &= ~np.asarray(blocked, dtype=bool)
    return free


def build_edges(z, dx, dy, limit, blocked=None) -> Edges:
    z = np.asarray(z, dtype=np.float64)
    rows, cols = z.shape
    free = free_cells(z, blocked)
    zf = np.where(free, z, 0.0)  # no NaN arithmetic (and no warnings)
    index = np.arange(rows * cols).reshape(rows, cols)
    parts = []
    for action, (dr, dc) in enumerate(MOVES, start=1):
        d = move_length(action, dx, dy)
        rs = slice(max(0, -dr), rows - max(0, dr))
        cs = slice(max(0, -dc), cols - max(0, dc))
        rd = slice(max(0, dr), rows - max(0, -dr))
        cd = slice(max(0, dc), cols - max(0, -dc))
        rise = np.abs(zf[rd, cd] - zf[rs, cs])
        slope = rise / d
        ok = free[rs, cs] & free[rd, cd] & (slope <= limit)
        n = int(ok.sum())
        parts.append(
            (index[rs, cs][ok], index[rd, cd][ok], rise[ok], slope[ok], np.full(n, d), np.full(n, action))
        )
    return Edges(*(np.concatenate([p[k] for p in parts]) for k in range(6)))


def reference_values(e: Edges, shape, goal, alpha_m, alpha_d) -> np.ndarray:
    """Cost-to-go to `goal`: Dijkstra from the goal on the reversed graph."""
    n = shape[0] * shape[1]
    reversed_graph = csr_matrix((edge_costs(e, alpha_m, alpha_d), (e.dst, e.src)), shape=(n, n))
    dist = dijkstra(reversed_graph, directed=True, indices=goal[0] * shape[1] + goal[1])
    return np.asarray(dist).reshape(shape)


def assert_same_values(actual, expected, rtol=RTOL):
    actual = np.asarray(actual)
    expected = np.asarray(expected)
    assert actual.shape == expected.shape
    fin_a, fin_e = np.isfinite(actual), np.isfinite(expected)
    differ = np.argwhere(fin_a != fin_e)
    assert differ.size == 0, f"inf pattern differs at cells {differ[:10].tolist()}"
    assert np.all(actual[~fin_a] == np.inf)
    np.testing.assert_allclose(actual[fin_a], expected[fin_e], rtol=rtol, atol=0)


# (d_row, d_col) of actions 1..8; row 0 is north, so N is row - 1.
MOVES = ((0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1), (1, 0), (1, 1))


def edge_costs(e: Edges, alpha_m: float, alpha_d: float) -> np.ndarray:
    return alpha_m * e.slope + alpha_d * e.length
