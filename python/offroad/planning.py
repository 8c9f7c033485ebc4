"""Global route planning (the paper's GRP) from NumPy arrays.

The work is done by the compiled core (:mod:`offroad._core`); this module turns
what a user passes into what the core expects, with errors that name the
argument and the value.
"""
from __future__ import annotations

import math
import numbers
from typing import Optional, Tuple, Union

import numpy as np

from . import _core

__all__ = [
    "DRY_SLOPE_LIMIT",
    "WET_SLOPE_LIMIT",
    "GridSolution",
    "Route",
    "cost_weights",
    "plan_route",
    "solve_grid",
]

#: tan(6.90 deg): the paper's slope limit |dz| / d in dry weather (a 12.10 % grade).
DRY_SLOPE_LIMIT: float = _core.DRY_SLOPE_LIMIT
#: tan(2.77 deg): the paper's slope limit |dz| / d in wet weather (a 4.84 % grade).
WET_SLOPE_LIMIT: float = _core.WET_SLOPE_LIMIT

GridSolution = _core.GridSolution
Route = _core.Route

CellSize = Union[float, Tuple[float, float]]
Weights = Union[str, Tuple[float, float]]
_METHODS = ("value_iteration", "dijkstra")


def _elevation(elevation) -> np.ndarray:
    a = np.asarray(elevation)
    if a.ndim != 2:
        raise ValueError(f"elevation must be a 2-D array (rows, cols); got a {a.ndim}-D array of shape {a.shape}")
    if a.size == 0:
        raise ValueError(f"elevation is empty (shape {a.shape}); it needs at least one row and one column")
    if a.dtype.kind not in "biuf":
        raise ValueError(f"elevation must hold real numbers (metres), got dtype {a.dtype}")
    return np.ascontiguousarray(a, dtype=np.float64)


def _cell_size(cell_size) -> Tuple[float, float]:
    from ._checks import _holds_bool, _is_bool, _real

    what = f"cell_size must be a number or a pair (dx, dy) in metres, got {cell_size!r}"
    # bools alone, as a bool array or inside a pair are refused: NumPy and float() would take True as 1 m
    if isinstance(cell_size, (str, bytes)) or _is_bool(cell_size) or _holds_bool(cell_size):
        raise ValueError(what)
    if isinstance(cell_size, np.ndarray) and cell_size.ndim == 0:
        cell_size = cell_size.item()
    if isinstance(cell_size, numbers.Real):
        pair = (cell_size, cell_size)
    else:
        try:
            pair = tuple(cell_size)
        except TypeError:
            raise ValueError(what) from None
        if len(pair) != 2 or any(isinstance(v, (str, bytes)) for v in pair):
            raise ValueError(what)
    out = []
    for name, v in zip(("dx", "dy"), pair):
        f = _real(v, f"cell_size {name}")  # an OffroadError (a ValueError) for a non-number or an int beyond float
        if not (math.isfinite(f) and f > 0):
            raise ValueError(f"cell_size {name} must be a finite number > 0 m, got {f!r} (cell_size={cell_size!r})")
        out.append(f)
    return out[0], out[1]


def _cell(value, name: str, shape: Tuple[int, int]) -> Tuple[int, int]:
    try:
        r, c = value
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a (row, col) pair of integers, got {value!r}") from None
    out = []
    for v in (r, c):
        if isinstance(v, (bool, np.bool_)):
            raise ValueError(f"{name} must be a (row, col) pair of integers, got {value!r}")
        if not isinstance(v, (numbers.Integral, np.integer)):
            if isinstance(v, numbers.Real) and float(v).is_integer():
                v = int(v)
            else:
                raise ValueError(f"{name} must be a (row, col) pair of integers, got {value!r}")
        out.append(int(v))
    rows, cols = shape
    if not (0 <= out[0] < rows and 0 <= out[1] < cols):
        raise ValueError(f"{name} {tuple(out)} is off the grid: rows 0..{rows - 1}, cols 0..{cols - 1}")
    return out[0], out[1]


def _obstacles(obstacles, shape) -> Optional[np.ndarray]:
    if obstacles is None:
        return None
    a = np.asarray(obstacles)
    if a.shape != tuple(shape):
        raise ValueError(f"obstacles must have the shape of elevation {tuple(shape)}, got {a.shape}")
    if a.dtype == np.uint8:
        return np.ascontiguousarray(a)
    if a.dtype.kind in "iu" and a.size and a.min() >= 0 and a.max() <= 255:
        return np.ascontiguousarray(a, dtype=np.uint8)  # keep reason codes
    return np.ascontiguousarray(a != 0, dtype=np.uint8)


def _weights(weights) -> Tuple[str, float, float]:
    if isinstance(weights, str):
        if weights not in ("paper", "balanced"):
            raise ValueError(f"weights must be 'paper', 'balanced' or a pair (alpha_m, alpha_d), got {weights!r}")
        return weights, 0.0, 1.0
    try:
        alpha_m, alpha_d = (float(v) for v in weights)
    except (TypeError, ValueError):
        raise ValueError(f"weights must be 'paper', 'balanced' or a pair (alpha_m, alpha_d), got {weights!r}") from None
    return "explicit", alpha_m, alpha_d


def _slope_limit(slope_limit) -> float:
    if hasattr(slope_limit, "slope_limit") and not isinstance(slope_limit, numbers.Real):
        slope_limit = slope_limit.slope_limit  # a weather Condition
    if isinstance(slope_limit, (bool, np.bool_, str, bytes)):
        raise ValueError(f"slope_limit must be a number (a tangent |dz| / d, e.g. offroad.DRY_SLOPE_LIMIT), "
                         f"got {slope_limit!r}")
    try:
        v = float(slope_limit)
    except (TypeError, ValueError):
        raise ValueError(f"slope_limit must be a number (a tangent |dz| / d), got {slope_limit!r}") from None
    if math.isnan(v) or v < 0:
        raise ValueError(
            f"slope_limit must be >= 0: it is a tangent |dz| / d, e.g. offroad.DRY_SLOPE_LIMIT = tan(6.90 deg); got {v!r}"
        )
    return v


def _from_terrain(elevation, cell_size, goal, obstacles, what: str):
    """(elevation, cell_size, goal, obstacles) when ``elevation`` is a Terrain (its grid, its obstacles)."""
    from .terrain import Terrain

    if not isinstance(elevation, Terrain):  # the argument checks name what is missing
        return elevation, cell_size, goal, obstacles
    t = elevation
    if goal is None:
        goal, cell_size = cell_size, None
    if cell_size is not None:
        raise ValueError(f"{what}: a Terrain carries its cell size; pass the terrain and the cells only, "
                         f"got an extra argument {cell_size!r}")
    if goal is None:
        raise ValueError(f"{what}: the goal is missing")
    obst = t.obstacles
    if obstacles is not None:
        extra = _obstacles(obstacles, t.shape)
        from .terrain import OBSTACLE_CODES

        user = np.uint8(OBSTACLE_CODES["user"])
        obst = np.where(obst != 0, obst, np.where(extra != 0, user, np.uint8(0))).astype(np.uint8)
    return t.elevation, t.cell_size, goal, obst


def _solver_args(elevation, cell_size, goal, slope_limit, obstacles, weights, method, what: str) -> tuple:
    """The checked arguments of the core's solvers: (z, dx, dy, goal, limit, mask, rule, alpha_m, alpha_d, method)."""
    elevation, cell_size, goal, obstacles = _from_terrain(elevation, cell_size, goal, obstacles, what)
    z = _elevation(elevation)
    dx, dy = _cell_size(cell_size)
    g = _cell(goal, "goal", z.shape)
    mask = _obstacles(obstacles, z.shape)
    rule, alpha_m, alpha_d = _weights(weights)
    limit = _slope_limit(slope_limit)
    if method not in _METHODS:
        raise ValueError(f"method must be 'value_iteration' or 'dijkstra', got {method!r}")
    return z, dx, dy, g, limit, mask, rule, alpha_m, alpha_d, method


def solve_grid(
    elevation,
    cell_size: Optional[CellSize] = None,
    goal: Optional[Tuple[int, int]] = None,
    *,
    slope_limit: float,
    obstacles=None,
    weights: Weights = "paper",
    method: str = "value_iteration",
) -> GridSolution:
    """Cost-to-go of every cell towards ``goal`` on an 8-connected grid.

    Call as ``solve_grid(elevation, cell_size, goal, ...)`` or
    ``solve_grid(terrain, goal, ...)`` with an :class:`offroad.Terrain`, whose
    obstacles are used (plus any given in ``obstacles``).

    Parameters
    ----------
    elevation : (rows, cols) array_like of float, or Terrain
        Elevation in metres, row 0 = north. Non-finite cells must be marked in
        ``obstacles``.
    cell_size : float or (dx, dy)
        Spacing of column centres (dx, east-west) and row centres (dy,
        north-south) in metres.
    goal : (row, col)
        The destination cell; it must be on the grid and free.
    slope_limit : float or Condition
        Largest allowed |dz| / d of a move (a tangent): ``DRY_SLOPE_LIMIT``,
        ``WET_SLOPE_LIMIT`` or your own; ``math.inf`` for none. A weather
        condition (:meth:`offroad.WeatherRecord.classify`) gives its own limit.
    obstacles : (rows, cols) array_like, optional
        Nonzero = blocked (reason codes are kept).
    weights : 'paper', 'balanced' or (alpha_m, alpha_d)
        Move cost ``alpha_m * |dz| / d + alpha_d * d``. ``'paper'`` solves the
        paper's 2 x 2 system over all allowed moves (alpha_m * mean slope +
        alpha_d * mean length = 1, alpha_m + alpha_d = 1); it depends on the
        length unit and is refused (OffroadError, a ValueError) where it gives a
        negative weight, i.e. with a mean move under 1 m. ``'balanced'`` is
        unit-free: alpha_m * mean slope = alpha_d * mean length = 1/2, so each
        term is half of the average move cost. An explicit pair needs
        alpha_m >= 0 and alpha_d > 0.
    method : 'value_iteration' or 'dijkstra'
        Value iteration (Gauss-Seidel sweeps over tiles in alternating orders,
        run until a full pass changes nothing) or label-setting Dijkstra on the
        same implicit graph. Both give the same values.

    Returns
    -------
    GridSolution
        ``.values`` (inf where the goal cannot be reached), ``.policy``
        (actions 1..9, 0 where unreachable), ``.iterations``, ``.alpha_m``,
        ``.alpha_d`` and ``.route(start)``.

    Raises
    ------
    ValueError
        For a bad argument, naming it and its value. The solver releases the GIL.
    """
    reasons = getattr(elevation, "obstacle_reasons", None)
    args = _solver_args(elevation, cell_size, goal, slope_limit, obstacles, weights, method, "solve_grid")
    try:
        return _core.solve_grid(*args)
    except _core.OffroadError as exc:
        blocked = _blocked_reason(args[0], args[5], args[3], reasons)
        if blocked is None:
            raise
        raise _core.OffroadError(f"the goal {args[3]} is {blocked}, so nothing can reach it ({exc})") from None


def _blocked_reason(z, mask, cell, reasons=None) -> Optional[str]:
    """Why ``cell`` is blocked ('a nodata cell', 'an obstacle (water)', ...), or None when it is free."""
    r, c = cell
    if not math.isfinite(float(z[r, c])):
        return "a nodata cell (no finite elevation)"
    if mask is not None and mask[r, c]:
        code = int(mask[r, c])
        if reasons is None:
            return "an obstacle cell"
        name = reasons.get(code, f"code {code}")
        return "a nodata cell" if name == "nodata" else f"an obstacle cell ({name})"
    return None


def plan_route(
    elevation,
    cell_size: Optional[CellSize] = None,
    start: Optional[Tuple[int, int]] = None,
    goal: Optional[Tuple[int, int]] = None,
    *,
    slope_limit: float,
    obstacles=None,
    weights: Weights = "paper",
    method: str = "value_iteration",
) -> Route:
    """One route from ``start`` to ``goal``: :func:`solve_grid` then ``.route(start)``.

    Takes the arguments of :func:`solve_grid`, as ``plan_route(elevation,
    cell_size, start, goal, ...)`` or ``plan_route(terrain, start, goal, ...)``;
    to plan from many starts to one goal, call :func:`solve_grid` once and
    ``.route()`` for each start.
    """
    from .terrain import Terrain

    if isinstance(elevation, Terrain) and goal is None:
        cell_size, start, goal = None, cell_size, start
    elevation, cell_size, goal, obstacles = _from_terrain(elevation, cell_size, goal, obstacles, "plan_route")
    z = _elevation(elevation)
    s = _cell(start, "start", z.shape)
    solution = solve_grid(
        z, cell_size, goal, slope_limit=slope_limit, obstacles=obstacles, weights=weights, method=method
    )
    return solution.route(s)


def cost_weights(
    elevation, cell_size: Optional[CellSize] = None, *, slope_limit: float, obstacles=None, rule: str = "paper"
) -> Tuple[float, float]:
    """(alpha_m, alpha_d) that the weight rule ``'paper'`` or ``'balanced'`` gives on this grid (or Terrain)."""
    from .terrain import Terrain

    if isinstance(elevation, Terrain):
        # (0, 0): a stand-in goal, so that an extra cell_size is refused as by solve_grid
        elevation, cell_size, _, obstacles = _from_terrain(elevation, cell_size, (0, 0), obstacles, "cost_weights")
    elif cell_size is None:
        raise ValueError("cost_weights needs cell_size with an elevation array")
    z = _elevation(elevation)
    dx, dy = _cell_size(cell_size)
    r, _, _ = _weights(rule)
    if r == "explicit":
        raise ValueError(f"rule must be 'paper' or 'balanced', got {rule!r}")
    return _core.cost_weights(z, dx, dy, _slope_limit(slope_limit), _obstacles(obstacles, z.shape), r)
