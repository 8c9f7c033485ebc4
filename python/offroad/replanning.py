"""Online replanning: obstacles sensed while driving flow back to the route planner.

The paper's abstract: "The LPP also updates the GRP with real-time sensing and
control data." :func:`drive` closes that loop. The planner knows a prior map
(the terrain and its obstacles); the true world has more obstacles (fallen
trees, standing water, a closed corridor). The vehicle drives the trajectory
planned on what it knows, senses the cells around it, and when a newly sensed
obstacle lies on what it is about to drive, the value function is repaired
from the changed cells (:class:`Replanner`, incremental, with a full solve
when that is faster) and a new trajectory is planned from the vehicle's
current position, heading and speed.

The loop, each ``sense_interval`` seconds of driving:

1. **Sense**: the cells whose centres lie within ``sensor_range`` of the
   vehicle (and, with ``field_of_view``, within half of it either side of the
   heading; the cells within half a cell are always seen) show their true
   state. There is no occlusion. Newly seen obstacle cells join the known map.
2. **Decide**: a replan is needed when a newly known obstacle lies on the
   rest of the current route (its grid cells ahead of the vehicle) or within
   1.5 ``clearance`` of the rest of the trajectory.
3. **Repair**: the cells known since the last repair are blocked in the
   :class:`Replanner`; the values and policy then equal a full solve on the
   known map with the same weights. The weights are those of the first solve
   (resolved on the prior map, e.g. the paper's rule) and stay frozen:
   the paper's rule averages over all allowed moves, so re-resolving it after
   every sensed cell would change every value of the grid. Cells sensed while
   they do not touch the plan wait and go in with the next repair (and at the
   end, so that ``result.replanner`` matches the final known map).
4. **Join**: the new trajectory starts at the vehicle's position along the
   direction of its horizontal velocity, at its speed (``TPSMConfig.v_start``):
   a straight of the braking distance ``v^2 / (2 decel_max)``, a lead-in of
   1, 2, 4 or 8 cells (the shortest that works; then the same without the
   braking straight), then the new route from the cell at the end of the
   lead-in, entered at its farthest waypoint that a straight, obstacle-free
   segment within the slope limit reaches. The closed-loop simulation
   continues from the vehicle's exact state (``simulate(initial_state=...)``),
   so position and velocity are continuous.
5. **Drive** the next stretch (the CVODE closed loop of :func:`offroad.simulate`).

If the goal cannot be reached on the known map (sealed off), the vehicle
brakes to a stop along its heading and :func:`drive` returns with
``reached == False`` and the reason.

The vehicle is its reference point (the front axle centre of the car model).
It "enters" a cell when it is more than ``clearance`` (default 1 % of a cell)
inside it: a route may pass exactly through the corner of two blocked cells (a
diagonal move of the 8-connected grid). Every planned trajectory is checked at
that resolution against the known map before it is driven, and the driven path
against the cells known blocked at each moment (``result.violations``; also
against every true obstacle, sensed or not: ``result.collisions``).
"""
from __future__ import annotations

import math
import numbers
from dataclasses import asdict, dataclass, field, replace
from typing import Any, Dict, List, Optional, Tuple

import numpy as np

from . import _core
from ._core import OffroadError
from .control import ActuatorLimits, VehicleParams, simulate
from .local_path import TPSMConfig, Trajectory, plan_local_path, route_waypoints, terrain_surface
from .planning import _cell, _slope_limit, _solver_args
from .terrain import OBSTACLE_CODES

__all__ = [
    "DriveResult",
    "RepairStats",
    "ReplanEvent",
    "Replanner",
    "Scenario",
    "demo_scenario",
    "drive",
]

#: Obstacle code given to sensed cells (the terrain's "user" reason).
SENSED_CODE = OBSTACLE_CODES["user"]


# --------------------------------------------------------------------------------------
# Replanner: a solution kept up to date as cells change
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class RepairStats:
    """What one update of a :class:`Replanner` did.

    Attributes
    ----------
    mode : str
        ``'incremental'`` (repaired from the changed cells), ``'full_solve'``
        (solved again: the repair would have touched more than
        ``max_fraction`` of the grid, or the goal is or was blocked) or
        ``'unchanged'`` (no cell changed state).
    reason : str
        Why a full solve was done ('' otherwise).
    blocked, freed : int
        Cells that changed to blocked / to free.
    reset : int
        Cells whose optimal route ran through a newly blocked cell (their
        values were recomputed).
    settled, relaxed : int
        Cells settled and moves relaxed by the repair's propagation.
    values_changed, policy_updates : int
        Cells whose value changed / whose action was recomputed (incremental only).
    seconds : float
        Wall-clock time of the repair or solve (in C++, without Python overhead).
    """

    mode: str
    reason: str
    blocked: int
    freed: int
    reset: int
    settled: int
    relaxed: int
    values_changed: int
    policy_updates: int
    seconds: float

    def to_dict(self) -> dict:
        """The fields as a dict (JSON-ready)."""
        return asdict(self)


def _cells_arg(cells, shape, name: str = "cells") -> np.ndarray:
    """(N, 2) int64 cells from pairs, an (N, 2) array or a boolean mask of the grid's shape."""
    a = np.asarray(cells)
    if a.dtype == np.bool_:
        if a.shape != tuple(shape):
            raise OffroadError(f"{name} as a mask must have the grid's shape {tuple(shape)}, got {a.shape}")
        return np.ascontiguousarray(np.argwhere(a), dtype=np.int64)
    if a.size == 0:
        return np.zeros((0, 2), dtype=np.int64)
    if a.ndim == 1 and a.shape[0] == 2:
        a = a.reshape(1, 2)
    if a.ndim != 2 or a.shape[1] != 2 or a.dtype.kind not in "iuf":
        raise OffroadError(f"{name} must be (row, col) pairs (an (N, 2) array) or a boolean mask, got shape {a.shape}"
                           f" and dtype {a.dtype}")
    if a.dtype.kind == "f":
        if not np.all(np.isfinite(a)) or not np.all(a == np.floor(a)):
            raise OffroadError(f"{name} must hold integer (row, col) pairs, got {a[:3].tolist()}...")
    a = a.astype(np.int64)
    rows, cols = shape
    bad = (a[:, 0] < 0) | (a[:, 0] >= rows) | (a[:, 1] < 0) | (a[:, 1] >= cols)
    if bad.any():
        k = int(np.argmax(bad))
        raise OffroadError(f"{name}[{k}] = {tuple(a[k].tolist())} is off the grid: rows 0..{rows - 1}, cols 0..{cols - 1}")
    return np.ascontiguousarray(a)


def _code(reason) -> int:
    from .terrain import OBSTACLE_CODES

    if isinstance(reason, str):
        if reason not in OBSTACLE_CODES:
            raise OffroadError(f"reason must be one of {sorted(OBSTACLE_CODES)} or a code 1..255, got {reason!r}")
        return OBSTACLE_CODES[reason]
    if isinstance(reason, bool) or not isinstance(reason, numbers.Integral) or not 1 <= int(reason) <= 255:
        raise OffroadError(f"reason must be an obstacle name or a code 1..255, got {reason!r}")
    return int(reason)


class Replanner:
    """A grid's value function towards one goal, kept up to date as cells are blocked or freed.

    Call as ``Replanner(elevation, cell_size, goal, ...)`` or
    ``Replanner(terrain, goal, ...)`` (the terrain's obstacles are used, plus
    any in ``obstacles``). The first solve is a full one; each later
    :meth:`update` (:meth:`block`, :meth:`free`) repairs the values from the
    changed cells: the cells whose optimal route ran through a newly blocked
    cell (a subtree of the policy tree, found by walking the policy backwards)
    are reset and recomputed, together with the freed cells, by a Dijkstra
    propagation from the cells around them. The values and the policy
    afterwards are bit for bit those of :func:`offroad.solve_grid` on the
    changed map with the same weights (the tests check this on random grids).
    Past ``max_fraction`` of the grid the repair gives way to a full solve.

    The cost weights are resolved once, on the map the Replanner starts from
    (``weights='paper'`` or ``'balanced'`` average over its allowed moves),
    and kept: ``alpha_m``, ``alpha_d``. To compare with a fresh solve, pass
    ``weights=replanner.weights`` to :func:`offroad.solve_grid`.

    Parameters
    ----------
    elevation, cell_size, goal, slope_limit, obstacles, weights, method
        As for :func:`offroad.solve_grid`.
    max_fraction : float
        Share of the grid's cells (0..1) past which an update solves again
        instead of repairing (default 0.1; measured in ``bench/bench_replan.py``).
    """

    def __init__(self, elevation, cell_size=None, goal=None, *, slope_limit, obstacles=None, weights="paper",
                 method: str = "value_iteration", max_fraction: float = 0.1):
        args = _solver_args(elevation, cell_size, goal, slope_limit, obstacles, weights, method, "Replanner")
        self._core = _core.Replanner(*args, self._fraction(max_fraction))

    @staticmethod
    def _fraction(f) -> float:
        if isinstance(f, bool) or not isinstance(f, numbers.Real) or not 0.0 <= float(f) <= 1.0:
            raise OffroadError(f"max_fraction must be a number in [0, 1] (a share of the grid's cells), got {f!r}")
        return float(f)

    def update(self, cells, codes) -> RepairStats:
        """Sets obstacle codes (0 frees a cell) and repairs.

        ``cells``: (row, col) pairs or a boolean mask; ``codes``: one code
        (0..255) for all of them or one per cell.
        """
        c = _cells_arg(cells, self.shape)
        k = np.asarray(codes)
        if k.dtype == np.bool_ or k.dtype.kind not in "iu":
            raise OffroadError(f"codes must be integers 0..255, got dtype {k.dtype}")
        if k.ndim == 0:
            k = np.full(len(c), int(k), dtype=np.int64)
        if k.shape != (len(c),):
            raise OffroadError(f"codes must be one code or one per cell ({len(c)}), got shape {k.shape}")
        if k.size and (k.min() < 0 or k.max() > 255):
            raise OffroadError(f"codes must be 0..255, got {int(k.min())}..{int(k.max())}")
        return RepairStats(**self._core.update(c, np.ascontiguousarray(k, dtype=np.uint8)))

    def block(self, cells, reason="user") -> RepairStats:
        """Blocks cells (pairs or a mask) for ``reason`` (an obstacle name or code) and repairs."""
        code = _code(reason)
        c = _cells_arg(cells, self.shape)
        return self.update(c, np.full(len(c), code, dtype=np.uint8))

    def free(self, cells) -> RepairStats:
        """Frees cells (pairs or a mask) and repairs; a cell without a finite elevation cannot be freed."""
        c = _cells_arg(cells, self.shape)
        return self.update(c, np.zeros(len(c), dtype=np.uint8))

    def solve_again(self) -> RepairStats:
        """A full solve on the current cells with the kept weights (what every repair equals)."""
        return RepairStats(**self._core.solve_again())

    def route(self, start):
        """:class:`offroad.Route` from ``start`` (row, col) along the current policy."""
        return self._core.route(_cell(start, "start", self.shape))

    def value(self, cell) -> float:
        """V of one cell (inf where the goal cannot be reached)."""
        return self._core.value(_cell(cell, "cell", self.shape))

    @property
    def values(self) -> np.ndarray:
        """(rows, cols) float64: a copy of the current cost-to-go V."""
        return self._core.values

    @property
    def policy(self) -> np.ndarray:
        """(rows, cols) uint8: a copy of the current policy (1..8 moves E, NE, ..., SE; 9 goal; 0 none)."""
        return self._core.policy

    @property
    def obstacles(self) -> np.ndarray:
        """(rows, cols) uint8: the current obstacle codes (0 = free)."""
        return self._core.obstacles

    @property
    def weights(self) -> Tuple[float, float]:
        """(alpha_m, alpha_d), resolved at the first solve and kept."""
        return self._core.alpha_m, self._core.alpha_d

    alpha_m = property(lambda self: self._core.alpha_m, doc="Slope weight, kept from the first solve.")
    alpha_d = property(lambda self: self._core.alpha_d, doc="Distance weight [per metre], kept from the first solve.")
    goal = property(lambda self: self._core.goal, doc="The goal (row, col).")
    slope_limit = property(lambda self: self._core.slope_limit, doc="Largest allowed |dz| / d of a move.")
    shape = property(lambda self: self._core.shape, doc="(rows, cols).")
    cell_size = property(lambda self: self._core.cell_size, doc="(dx, dy) in metres.")
    method = property(lambda self: self._core.method, doc="Solver of the full solves.")

    @property
    def max_fraction(self) -> float:
        """Share of the grid past which an update solves again instead of repairing."""
        return self._core.max_fraction

    @max_fraction.setter
    def max_fraction(self, f) -> None:
        self._core.max_fraction = self._fraction(f)

    @property
    def last_stats(self) -> RepairStats:
        """Statistics of the last update (or of the first solve)."""
        return RepairStats(**self._core.last_stats)

    def __repr__(self) -> str:
        rows, cols = self.shape
        return f"<Replanner {rows}x{cols} goal {self.goal}, weights ({self.alpha_m:.6g}, {self.alpha_d:.6g})>"


# --------------------------------------------------------------------------------------
# The drive: sense, repair, replan, drive a stretch
# --------------------------------------------------------------------------------------


@dataclass
class ReplanEvent:
    """One (re)planning of :func:`drive`.

    Attributes
    ----------
    index : int
    kind : str
        ``'initial'`` (the plan on the prior map), ``'replan'`` or ``'stop'``
        (no route any more, or no way onto it: the vehicle brakes).
    t : float
        Time of the event [s].
    position : (x, y)
        The vehicle's reference point [m] (terrain metric frame).
    heading : float
        Direction of its horizontal velocity [rad], from +x towards +y.
    speed : float
        Its horizontal speed [m/s].
    cell : (row, col)
        Where the new route starts (the cell at the end of the lead-in).
    cells_changed : int
        Cells newly blocked in the planner by this event (sensed since the last one).
    new_cells : (k, 2) int array
        Those cells.
    repair : RepairStats
        What the planner's update did (the first solve for the initial event).
    solve_seconds : float
        ``repair.seconds``.
    route : offroad.Route
        The new route (unreachable, with its reason, on a ``'stop'`` event).
    route_length_m : float or None
    waypoints : (N, 2) array or None
        Waypoints of the new trajectory (starting at the vehicle).
    trajectory : offroad.Trajectory or None
    known_obstacles : (rows, cols) bool
        The known map at the event (prior obstacles and everything sensed).
    path_index : int
        Number of samples of ``DriveResult.path_xy`` driven before the event.
    note : str
        How the new trajectory joins the current motion (lead-in used), or why it could not.
    """

    index: int
    kind: str
    t: float
    position: Tuple[float, float]
    heading: float
    speed: float
    cell: Tuple[int, int]
    cells_changed: int
    new_cells: np.ndarray
    repair: RepairStats
    solve_seconds: float
    route: Any
    route_length_m: Optional[float]
    waypoints: Optional[np.ndarray]
    trajectory: Optional[Trajectory]
    known_obstacles: np.ndarray
    path_index: int
    note: str = ""

    def to_dict(self) -> dict:
        """The event's figures (no arrays, no trajectory) as a JSON-ready dict."""
        return {
            "index": self.index, "kind": self.kind, "t": self.t, "position": list(self.position),
            "heading": self.heading, "speed": self.speed, "cell": list(self.cell),
            "cells_changed": self.cells_changed, "repair": self.repair.to_dict(), "solve_seconds": self.solve_seconds,
            "route_reachable": bool(self.route.reachable), "route_length_m": self.route_length_m,
            "route_reason": self.route.reason, "note": self.note,
        }


@dataclass
class DriveResult:
    """What :func:`drive` did.

    Attributes
    ----------
    reached : bool
        The vehicle reached the goal cell.
    reason : str
        What happened: reached at t, or why not (goal sealed off, no way onto
        the new route, simulation failure, time limit).
    stopped : bool
        The vehicle is at rest at the end (it braked to a stop, or never moved).
    t : (n,) array
        Times of the driven samples [s].
    states : (n, 5) array
        x, y, psi, v_T, delta at those times.
    path_xy : (n, 2) array
        The driven path of the reference point [m] (terrain metric frame).
    events : list of ReplanEvent
        The initial plan and every replanning, in order.
    final_route : offroad.Route
        The route of the last plan (from the cell where it starts).
    weights : (alpha_m, alpha_d)
        The frozen cost weights (resolved on the prior map).
    known_obstacles, true_blocked, prior_obstacles, sensed : (rows, cols) bool
        At the end: the known map, the true one (terrain obstacles and
        ``true_obstacles``), the map's own obstacles, and the cells the sensor
        has seen.
    sensed_at : (rows, cols) float
        When each cell was first seen [s] (inf: never).
    violations : list of dict
        Samples at which the vehicle was inside a cell known blocked at the
        time (more than ``clearance``): t, x, y, cell. Empty when all went well.
    collisions : list of dict
        The same against every true obstacle, sensed or not.
    replanner : Replanner
        The planner at the end, synchronised with the final known map.
    """

    reached: bool
    reason: str
    stopped: bool
    t: np.ndarray
    states: np.ndarray
    path_xy: np.ndarray
    events: List[ReplanEvent]
    final_route: Any
    weights: Tuple[float, float]
    known_obstacles: np.ndarray
    true_blocked: np.ndarray
    prior_obstacles: np.ndarray
    sensed: np.ndarray
    sensed_at: np.ndarray
    violations: List[dict]
    collisions: List[dict]
    replanner: Replanner
    terrain: Any
    start: Tuple[int, int]
    goal: Tuple[int, int]
    sensor_range: float
    field_of_view: Optional[float]
    clearance: float
    config: TPSMConfig
    #: (n,) int8 at the driven samples: +1 driving forward, -1 in reverse.
    direction: Optional[np.ndarray] = None
    #: The cusps driven (where the car came to rest and changed direction), in
    #: order: dicts with t, x, y, heading (of the car's body), from ('forward' or
    #: 'reverse': the direction before the cusp), event (index of the plan it
    #: belongs to) and reason (why the plan needed it).
    cusps: List[dict] = field(default_factory=list)
    #: Whether the sensor's view was occluded by obstacles (ray casting).
    occlusion: bool = False

    @property
    def reversals(self) -> int:
        """Number of cusps driven (changes between forward and reverse)."""
        return len(self.cusps)

    @property
    def reverse_length_m(self) -> float:
        """Length driven in reverse [m]."""
        if len(self.path_xy) < 2 or self.direction is None:
            return 0.0
        step = np.hypot(*np.diff(self.path_xy, axis=0).T)
        return float(np.sum(step[self.direction[1:] < 0]))

    @property
    def speed(self) -> np.ndarray:
        """v_T at the driven samples [m/s]."""
        return self.states[:, 3] if len(self.states) else np.zeros(0)

    @property
    def replans(self) -> int:
        """Number of replanning events (initial plan not counted)."""
        return sum(e.kind == "replan" for e in self.events)

    @property
    def duration(self) -> float:
        """Driving time [s]."""
        return float(self.t[-1]) if len(self.t) else 0.0

    @property
    def driven_length_m(self) -> float:
        """Length of the driven path (horizontal) [m]."""
        if len(self.path_xy) < 2:
            return 0.0
        return float(np.sum(np.hypot(*np.diff(self.path_xy, axis=0).T)))

    def summary(self) -> dict:
        """The drive's figures as a JSON-ready dict."""
        fr = self.final_route
        return {
            "reached": self.reached, "reason": self.reason, "stopped": self.stopped,
            "start": list(self.start), "goal": list(self.goal), "duration_s": self.duration,
            "driven_length_m": self.driven_length_m, "replans": self.replans,
            "final_route_length_m": fr.length_m if fr is not None and fr.reachable else None,
            "weights": list(self.weights), "sensor_range_m": self.sensor_range,
            "field_of_view_deg": self.field_of_view, "clearance_m": self.clearance,
            "sensed_cells": int(self.sensed.sum()),
            "sensed_obstacle_cells": int((self.known_obstacles & ~self.prior_obstacles).sum()),
            "hidden_obstacle_cells": int((self.true_blocked & ~self.prior_obstacles).sum()),
            "violations": len(self.violations), "collisions": len(self.collisions),
            "events": [e.to_dict() for e in self.events],
        }

    def __repr__(self) -> str:
        return (f"<DriveResult {'reached' if self.reached else 'NOT reached'} in {self.duration:.1f} s, "
                f"{self.replans} replans, {len(self.violations)} violations: {self.reason}>")


class _Grid:
    """Cell geometry of a terrain in its metric frame (cell (row, col) centred at (col dx, (rows - 1 - row) dy))."""

    def __init__(self, terrain):
        self.rows, self.cols = terrain.shape
        self.dx, self.dy = terrain.cell_size
        self.z = terrain.elevation

    def rc(self, x, y):
        col = np.floor(np.asarray(x, dtype=float) / self.dx + 0.5).astype(np.int64)
        row = self.rows - 1 - np.floor(np.asarray(y, dtype=float) / self.dy + 0.5).astype(np.int64)
        return row, col

    def cell(self, xy) -> Tuple[int, int]:
        r, c = self.rc(xy[0], xy[1])
        return int(r), int(c)

    def inside(self, r, c):
        return (r >= 0) & (r < self.rows) & (c >= 0) & (c < self.cols)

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
        return np.array([cell[1] * self.dx, (self.rows - 1 - cell[0]) * self.dy], dtype=float)

    def bilinear(self, x, y):
        """Elevation between cell centres (NaN next to a cell without one)."""
        fc = np.asarray(x, dtype=float) / self.dx
        fr = (self.rows - 1) - np.asarray(y, dtype=float) / self.dy
        c0 = np.clip(np.floor(fc).astype(np.int64), 0, max(0, self.cols - 2))
        r0 = np.clip(np.floor(fr).astype(np.int64), 0, max(0, self.rows - 2))
        c1 = np.minimum(c0 + 1, self.cols - 1)
        r1 = np.minimum(r0 + 1, self.rows - 1)
        tc, tr = np.clip(fc - c0, 0, 1), np.clip(fr - r0, 0, 1)
        z = self.z
        top = z[r0, c0] * (1 - tc) + z[r0, c1] * tc
        bottom = z[r1, c0] * (1 - tc) + z[r1, c1] * tc
        return top * (1 - tr) + bottom * tr


class _Drive:
    """State of one drive (see :func:`drive`)."""

    def __init__(self, terrain, start, goal, true_blocked, sensor_range, fov, slope_limit, config, weights, method,
                 max_fraction, vehicle, gains, control_rate, limits, surface, shortcut, clearance, sense_interval,
                 output_dt, rtol, atol, min_speed):
        self.terrain, self.start, self.goal = terrain, start, goal
        self.grid = _Grid(terrain)
        self.prior = terrain.obstacles != 0
        self.true_blocked = true_blocked
        self.known = self.prior.copy()
        self.sensed = np.zeros(terrain.shape, dtype=bool)
        self.sensed_at = np.full(terrain.shape, np.inf)
        self.sensor_range, self.fov = sensor_range, fov
        self.slope_limit, self.config = slope_limit, config
        self.vehicle, self.gains, self.control_rate, self.limits = vehicle, gains, control_rate, limits
        self.surface, self.shortcut, self.clearance = surface, shortcut, clearance
        self.sense_interval, self.output_dt, self.rtol, self.atol = sense_interval, output_dt, rtol, atol
        self.min_speed = min_speed
        self.replanner = Replanner(terrain, goal, slope_limit=slope_limit, weights=weights, method=method,
                                   max_fraction=max_fraction)
        self.pending: List[Tuple[int, int]] = []
        self.events: List[ReplanEvent] = []
        self.ts: List[np.ndarray] = []
        self.xs: List[np.ndarray] = []
        self.n_samples = 0
        self.violations: List[dict] = []
        self.collisions: List[dict] = []
        # cell centres, for sensing
        self.cy_of_row = (self.grid.rows - 1 - np.arange(self.grid.rows)) * self.grid.dy
        self.cx_of_col = np.arange(self.grid.cols) * self.grid.dx

    # --- maps ---------------------------------------------------------------------------------
    def known_terrain(self):
        extra = self.known & ~self.prior
        return self.terrain.with_obstacles(extra, reason="user") if extra.any() else self.terrain

    def sense(self, p, heading, t) -> np.ndarray:
        """Cells newly known blocked from position p at time t (and heading, with a field of view)."""
        g, R = self.grid, self.sensor_range
        r, c = g.cell(p)
        nr, nc = int(math.ceil(R / g.dy)) + 1, int(math.ceil(R / g.dx)) + 1
        r0, r1 = max(0, r - nr), min(g.rows, r + nr + 1)
        c0, c1 = max(0, c - nc), min(g.cols, c + nc + 1)
        if r0 >= r1 or c0 >= c1:
            return np.zeros((0, 2), dtype=np.int64)
        ddx = self.cx_of_col[c0:c1][None, :] - p[0]
        ddy = self.cy_of_row[r0:r1][:, None] - p[1]
        d2 = ddx * ddx + ddy * ddy
        seen = d2 <= R * R
        if self.fov is not None:
            ang = np.arctan2(ddy, ddx) - heading
            ang = (ang + np.pi) % (2 * np.pi) - np.pi
            near = d2 <= (0.5 * max(g.dx, g.dy)) ** 2
            seen &= (np.abs(ang) <= 0.5 * self.fov) | near
        self.sensed[r0:r1, c0:c1] |= seen
        window = self.sensed_at[r0:r1, c0:c1]
        window[seen & np.isinf(window)] = t
        new = seen & self.true_blocked[r0:r1, c0:c1] & ~self.known[r0:r1, c0:c1]
        cells = np.argwhere(new) + np.array([r0, c0])
        if len(cells):
            self.known[cells[:, 0], cells[:, 1]] = True
            self.pending.extend(map(tuple, cells.tolist()))
        return cells

    # --- checks ---------------------------------------------------------------------------------
    def segment_ok(self, a, b) -> bool:
        """Straight a -> b: no point inside a known obstacle (beyond the clearance) and within the slope limit."""
        length = float(np.hypot(*(b - a)))
        if length == 0.0:
            return True
        h = 0.5 * self.clearance
        n = int(math.ceil(length / h)) + 1
        u = np.linspace(0.0, 1.0, n)[:, None]
        pts = a + u * (b - a)
        if self.grid.intrudes(self.known, pts, 0.25 * self.clearance).any():
            return False
        m = int(math.ceil(length / min(self.grid.dx, self.grid.dy))) + 1
        u = np.linspace(0.0, 1.0, m + 1)
        z = self.grid.bilinear(a[0] + u * (b[0] - a[0]), a[1] + u * (b[1] - a[1]))
        if not np.all(np.isfinite(z)):
            return False
        return bool(np.all(np.abs(np.diff(z)) <= self.slope_limit * length / m * (1 + 1e-12)))

    def path_samples(self, traj: Trajectory):
        s = np.linspace(0.0, traj.length, int(math.ceil(traj.length / self.clearance)) + 1)
        pos, _, _ = traj.evaluate(s)
        return s, pos

    def path_ok(self, traj: Trajectory) -> bool:
        _, pos = self.path_samples(traj)
        return not self.grid.intrudes(self.known, pos, 0.25 * self.clearance).any()

    def corridor(self, traj: Trajectory):
        """(cells, last s) of the cells within 1.5 clearance of the path: what a new obstacle must miss."""
        s, pos = self.path_samples(traj)
        cells = self.grid.box_cells(pos, 1.5 * self.clearance)
        ss = np.repeat(s, 4)
        flat = cells.ravel()
        ok = flat >= 0
        flat, ss = flat[ok], ss[ok]
        order = np.lexsort((ss, flat))
        flat, ss = flat[order], ss[order]
        last = np.r_[flat[1:] != flat[:-1], True]
        return flat[last], ss[last]

    def check_driven(self, t, xy):
        tol = self.clearance
        bad_known = self.grid.intrudes(self.known, xy, tol)
        bad_true = self.grid.intrudes(self.true_blocked, xy, tol)
        for mask, out in ((bad_known, self.violations), (bad_true, self.collisions)):
            for k in np.flatnonzero(mask):
                out.append({"t": float(t[k]), "x": float(xy[k, 0]), "y": float(xy[k, 1]),
                            "cell": self.grid.cell(xy[k])})

    # --- planning ---------------------------------------------------------------------------------
    def heading_speed(self, state):
        k = _core.vehicle_kinematics(float(state[0]), float(state[1]), float(state[2]), float(state[3]),
                                     float(state[4]), self.surface, self.vehicle.wheelbase, self.vehicle.mass,
                                     self.vehicle.gravity)
        vx, vy = k["velocity"][0], k["velocity"][1]
        return math.atan2(vy, vx), math.hypot(vx, vy)

    def trajectory(self, waypoints, known_terrain, v_start, v_end="config"):
        cfg = self.config if v_start is None else replace(self.config, v_start=float(v_start))
        if v_end != "config":
            cfg = replace(cfg, v_end=v_end)
        last_error = None
        for rho in (cfg.rho, cfg.rho / 2, cfg.rho / 4):
            try:
                traj = plan_local_path(waypoints, replace(cfg, rho=rho), known_terrain, surface=self.surface,
                                       arc_sample_step=0.5 * self.clearance)
            except ValueError as exc:  # OffroadError, or a refused reversal
                last_error = str(exc)
                continue
            if self.path_ok(traj):
                return traj, None
            last_error = "the path enters a known obstacle"
        return None, last_error

    def route_waypoints(self, route, known_terrain):
        return route_waypoints(route, known_terrain, shortcut=self.shortcut, slope_limit=self.slope_limit)

    def plan_initial(self):
        route = self.replanner.route(self.start)
        if not route.reachable:
            return route, None, None, f"no route on the prior map: {route.reason}"
        if route.cell_count < 2:
            return route, None, None, "start == goal: there is nothing to drive"
        kt = self.known_terrain()
        w = self.route_waypoints(route, kt)
        traj, err = self.trajectory(w, kt, None)
        if traj is None:
            return route, w, None, f"no trajectory along the first route: {err}"
        return route, w, traj, "the first plan, from the start cell centre"

    def plan_from(self, state):
        """(route, waypoints, trajectory, note) of a new plan joined to the current motion; trajectory None if none."""
        g = self.grid
        p = np.array([float(state[0]), float(state[1])])
        heading, speed = self.heading_speed(state)
        u = np.array([math.cos(heading), math.sin(heading)])
        here = g.cell(p)
        route_here = self.replanner.route(here)
        if not route_here.reachable:
            return route_here, None, None, f"the goal is sealed off: {route_here.reason}"
        v_start = min(speed, self.config.v0)
        brake = v_start * v_start / (2 * self.config.decel_max)
        kt = self.known_terrain()
        tried = []
        # first with a straight of the braking distance before the lead-in, then without (the first
        # corner's arc may then start at once, if its radius allows the current speed)
        for lead_cells, braking in [(k, b) for b in (True, False) for k in (1, 2, 4, 8)]:
            lead = lead_cells * max(g.dx, g.dy)
            what = f"a {lead_cells}-cell lead-in" + (" after the braking distance" if braking else "")
            m = p + (brake if braking else 0.0) * u
            q = m + lead * u
            qc = g.cell(q)
            if not (0 <= qc[0] < g.rows and 0 <= qc[1] < g.cols):
                tried.append(f"{what} leaves the grid")
                continue
            if not self.segment_ok(p, q):
                tried.append(f"{what} is blocked or too steep")
                continue
            route = self.replanner.route(qc)
            if not route.reachable:
                tried.append(f"no route from the end of {what} {qc}")
                continue
            w = self.route_waypoints(route, kt) if route.cell_count > 1 else g.centre(qc)[None, :]
            # enter the route at its farthest waypoint a clear straight from q reaches (scanning forward)
            k = 0
            for j in range(1, len(w)):
                if self.segment_ok(q, w[j]):
                    k = j
                else:
                    break
            pts = [p] + ([m] if braking and brake > 1e-3 * lead else []) + [q] + list(w[k:])
            wps = [pts[0]]
            for pt in pts[1:]:
                if np.hypot(*(pt - wps[-1])) > 1e-6 * lead:
                    wps.append(pt)
            if len(wps) < 2:
                tried.append(f"{what}: degenerate waypoints")
                continue
            wps = np.array(wps)
            traj, err = self.trajectory(wps, kt, v_start)
            if traj is None:
                tried.append(f"{what}: {err}")
                continue
            note = (f"joined at speed {v_start:.3g} m/s: " + (f"straight {brake:.3g} m (braking distance) + " if braking
                                                               else "") +
                    f"lead-in {lead:.3g} m along the heading, then the route from {qc} at its waypoint {k}")
            return route, wps, traj, note
        return route_here, None, None, "no trajectory joins the new route to the current motion (" + "; ".join(tried) + ")"

    def brake_trajectory(self, state):
        heading, speed = self.heading_speed(state)
        v = min(max(speed, self.min_speed), self.config.v0 * 1.5)
        d = 1.02 * v * v / (2 * self.config.decel_max) + 1e-3
        p = np.array([float(state[0]), float(state[1])])
        w = np.array([p, p + d * np.array([math.cos(heading), math.sin(heading)])])
        cfg = replace(self.config, v_start=v, v_end=0.0, v0=max(self.config.v0, v))
        return plan_local_path(w, cfg, surface=self.surface)

    # --- driving ---------------------------------------------------------------------------------
    def run(self, traj, state, t_start, t_end):
        return simulate(traj, self.surface, vehicle=self.vehicle, gains=self.gains, control_rate=self.control_rate,
                        limits=self.limits, rtol=self.rtol, atol=self.atol, output_dt=self.output_dt,
                        t_start=t_start, t_end=t_end, initial_state=state, min_speed=self.min_speed)

    def record(self, t_offset, run, first: bool):
        t = np.asarray(run.t) + t_offset
        x = np.asarray(run.state)
        if not first and len(t):
            t, x = t[1:], x[1:]  # the first sample repeats the last one of the stretch before
        if len(t):
            self.check_driven(t, x[:, :2])
            self.ts.append(t)
            self.xs.append(x)
            self.n_samples += len(t)

    def event(self, kind, t, state_xy, heading, speed, cell, new_cells, stats, route, waypoints, traj, note):
        self.events.append(ReplanEvent(
            index=len(self.events), kind=kind, t=float(t), position=(float(state_xy[0]), float(state_xy[1])),
            heading=float(heading), speed=float(speed), cell=tuple(int(v) for v in cell),
            cells_changed=len(new_cells), new_cells=np.asarray(new_cells, dtype=np.int64).reshape(-1, 2),
            repair=stats, solve_seconds=stats.seconds, route=route,
            route_length_m=route.length_m if route.reachable else None,
            waypoints=None if waypoints is None else np.asarray(waypoints), trajectory=traj,
            known_obstacles=self.known.copy(), path_index=self.n_samples, note=note))

    def apply_pending(self) -> Tuple[RepairStats, np.ndarray]:
        cells = np.array(self.pending, dtype=np.int64).reshape(-1, 2)
        self.pending = []
        return self.replanner.block(cells, SENSED_CODE), cells


def _positive(name, v, allow_none=False) -> Optional[float]:
    if v is None and allow_none:
        return None
    if isinstance(v, bool) or not isinstance(v, numbers.Real) or not (math.isfinite(v) and v > 0):
        raise OffroadError(f"{name} must be a finite number > 0, got {v!r}")
    return float(v)


def drive(
    terrain,
    start,
    goal,
    *,
    true_obstacles,
    sensor_range: float,
    slope_limit,
    config: Optional[TPSMConfig] = None,
    field_of_view: Optional[float] = None,
    sense_interval: float = 0.5,
    weights="paper",
    method: str = "value_iteration",
    max_fraction: float = 0.1,
    vehicle: Optional[VehicleParams] = None,
    gains=(10.0, 20.0),
    control_rate: Optional[float] = None,
    limits: Optional[ActuatorLimits] = None,
    surface=None,
    shortcut: bool = True,
    clearance: Optional[float] = None,
    max_time: Optional[float] = None,
    output_dt: float = 0.02,
    rtol: float = 1e-9,
    atol: float = 1e-9,
    min_speed: float = 0.05,
) -> DriveResult:
    """Drives from ``start`` to ``goal``, sensing obstacles the map did not have and replanning around them.

    See the module docstring for the loop (sense, decide, repair, join, drive).

    Parameters
    ----------
    terrain : offroad.Terrain
        The prior map: elevation and the obstacles the planner knows.
    start, goal : (row, col)
        Free cells of the terrain.
    true_obstacles : (rows, cols) array_like of bool
        Cells blocked in the true world beyond the terrain's own obstacles
        (fallen trees, standing water, a closed corridor...).
    sensor_range : float
        The sensor sees the cells whose centres lie within this distance [m].
    slope_limit : float or Condition
        As for :func:`offroad.solve_grid`.
    config : TPSMConfig, optional
        The local path planner (fillet radius, speeds, limits). ``v_start``
        (the speed at the start, None = v0) must be None or at least
        ``min_speed``; ``v_end`` applies to the end of every trajectory (None
        leaves it free, 0 stops at the goal).
    field_of_view : float, optional
        Opening of the sensor in degrees, centred on the heading (None: all round).
    sense_interval : float
        Seconds of driving between two sensings (and replanning decisions).
    weights : 'paper', 'balanced' or (alpha_m, alpha_d)
        Resolved on the prior map at the first solve, then frozen (see :class:`Replanner`).
    method, max_fraction
        The planner's full-solve method and its fall-back rule (:class:`Replanner`).
    vehicle, gains, control_rate, limits, rtol, atol, min_speed
        The closed loop (:func:`offroad.simulate`).
    surface : optional
        The surface the car drives on; default the terrain's (:func:`offroad.local_path.terrain_surface`).
    shortcut : bool
        Line-of-sight shortcuts of the routes (:func:`offroad.route_waypoints`).
    clearance : float, optional
        How far [m] the vehicle's reference point may be inside a blocked cell
        before it counts as having entered it; default 1 % of the smaller cell
        side. Planned paths are checked at this resolution.
    max_time : float, optional
        Give up after this much driving [s]; default 60 s plus ten times the
        first route's length over v0.
    output_dt : float
        Spacing of the driven samples [s].

    Returns
    -------
    DriveResult
        ``.reached``, ``.reason``, ``.path_xy``, ``.events`` (each replanning:
        time, cells changed, new route length, solve time), ``.final_route``,
        ``.violations`` (empty: the vehicle never entered a cell known to be
        blocked) and more; ``.summary()`` for JSON.
    """
    from .terrain import Terrain

    if not isinstance(terrain, Terrain):
        raise OffroadError(f"terrain must be an offroad.Terrain, got {type(terrain).__name__}")
    shape = terrain.shape
    start = _cell(start, "start", shape)
    goal = _cell(goal, "goal", shape)
    true_extra = np.asarray(true_obstacles)
    if true_extra.shape != shape:
        raise OffroadError(f"true_obstacles must have the terrain's shape {shape}, got {true_extra.shape}")
    true_extra = true_extra.astype(bool)
    sensor_range = _positive("sensor_range", sensor_range)
    fov = None
    if field_of_view is not None:
        f = _positive("field_of_view", field_of_view)
        if f > 360:
            raise OffroadError(f"field_of_view must be at most 360 degrees, got {field_of_view!r}")
        fov = math.radians(f)
    sense_interval = _positive("sense_interval", sense_interval)
    output_dt = _positive("output_dt", output_dt)
    min_speed = _positive("min_speed", min_speed)
    limit = _slope_limit(slope_limit)
    config = TPSMConfig() if config is None else config
    if not isinstance(config, TPSMConfig):
        raise OffroadError(f"config must be an offroad.TPSMConfig, got {type(config).__name__}")
    if config.v_start is not None and config.v_start < min_speed:
        raise OffroadError(f"config.v_start must be None or at least min_speed = {min_speed} m/s (the car model "
                           f"cannot start from rest: its control law is singular at v = 0), got {config.v_start}")
    vehicle = VehicleParams() if vehicle is None else vehicle
    dx, dy = terrain.cell_size
    clearance = 0.01 * min(dx, dy) if clearance is None else _positive("clearance", clearance)
    if clearance >= 0.5 * min(dx, dy):
        raise OffroadError(f"clearance must be under half a cell ({0.5 * min(dx, dy)} m), got {clearance}")
    if terrain.obstacles[start] != 0 or true_extra[start]:
        raise OffroadError(f"start {start} is an obstacle cell (in the map or in the true world)")
    if terrain.obstacles[goal] != 0:
        raise OffroadError(f"goal {goal} is an obstacle cell of the map; choose a free cell")
    surface = terrain_surface(terrain) if surface is None else surface

    d = _Drive(terrain, start, goal, (terrain.obstacles != 0) | true_extra, sensor_range, fov, limit, config, weights,
               method, max_fraction, vehicle, gains, control_rate, limits, surface, shortcut, clearance,
               sense_interval, output_dt, rtol, atol, min_speed)
    g = d.grid
    p0 = g.centre(start)

    def finish(reached, reason, stopped, final_route):
        if d.pending:  # the planner ends in step with the known map
            d.apply_pending()
        t = np.concatenate(d.ts) if d.ts else np.zeros(1)
        x = np.concatenate(d.xs) if d.xs else np.array([[p0[0], p0[1], 0.0, 0.0, 0.0]])
        return DriveResult(
            reached=reached, reason=reason, stopped=stopped, t=t, states=x, path_xy=x[:, :2].copy(),
            events=d.events, final_route=final_route, weights=d.replanner.weights, known_obstacles=d.known.copy(),
            true_blocked=d.true_blocked, prior_obstacles=d.prior, sensed=d.sensed, sensed_at=d.sensed_at,
            violations=d.violations,
            collisions=d.collisions, replanner=d.replanner, terrain=terrain, start=start, goal=goal,
            sensor_range=sensor_range, field_of_view=field_of_view, clearance=clearance, config=config,
            direction=np.ones(len(t), dtype=np.int8), cusps=[], occlusion=False)

    first = d.replanner.last_stats
    route, w, traj, note = d.plan_initial()
    heading0 = 0.0
    if traj is not None:
        _, tan, _ = traj.evaluate([0.0])
        heading0 = math.atan2(tan[0, 1], tan[0, 0])
    v_init = config.v0 if config.v_start is None else config.v_start
    d.event("initial" if traj is not None else "stop", 0.0, p0, heading0, v_init if traj is not None else 0.0, start,
            [], first, route, w, traj, note)
    if traj is None:
        return finish(False, note, True, route)
    if max_time is None:
        max_time = 60.0 + 10.0 * route.length_m / config.v0

    final_route = route
    state = None  # None: the first stretch starts matched to the first trajectory
    t_global, t_traj, t_offset = 0.0, 0.0, 0.0
    p, heading = p0, heading0
    corridor = d.corridor(traj)
    route_cells = np.asarray(route.cells)
    route_k = 0
    while True:
        # 1. sense
        new = d.sense(p, heading, t_global)
        # 2. decide: does a newly known obstacle lie on what is ahead?
        if len(new):
            s_now = float(traj.sample([t_traj]).s[0])
            flat = new[:, 0] * g.cols + new[:, 1]
            pos = np.searchsorted(corridor[0], flat)
            pos = np.minimum(pos, max(0, len(corridor[0]) - 1))
            hit = len(corridor[0]) > 0 and bool(np.any((corridor[0][pos] == flat) & (corridor[1][pos] >= s_now - 1e-9)))
            if len(route_cells):
                ahead = route_cells[route_k:]
                hit = hit or bool(np.any((ahead[:, None, 0] == new[None, :, 0]) & (ahead[:, None, 1] == new[None, :, 1])))
            if hit:
                # 3. repair, 4. join
                stats, cells = d.apply_pending()
                if state is None:  # not moved yet: plan again from the start, as at first
                    hd, sp = heading, float(traj.sample([0.0]).speed[0])
                    new_route, wps, new_traj, note = d.plan_initial()
                    note = "before moving: " + note
                else:
                    hd, sp = d.heading_speed(state)
                    new_route, wps, new_traj, note = d.plan_from(state)
                if new_traj is None:
                    # the goal is sealed off, or there is no way onto the new route: brake to a stop
                    d.event("stop", t_global, p, hd, sp, g.cell(p), cells, stats, new_route, None, None, note)
                    stopped, stop_note = True, ""
                    if state is None:
                        stop_note = "; the vehicle did not move"
                    else:
                        try:
                            bt = d.brake_trajectory(state)
                        except ValueError as exc:
                            return finish(False, f"{note}; braking along the heading is not possible ({exc})",
                                          False, new_route)
                        run = d.run(bt, np.asarray(state), 0.0, bt.duration)
                        d.record(t_global, run, first=False)
                        v_end = float(run.state[-1, 3])
                        stopped = v_end <= 2 * min_speed
                        t_global += float(run.t[-1])
                        stop_note = (f"; the vehicle braked to {v_end:.3g} m/s at ({run.state[-1, 0]:.2f}, "
                                     f"{run.state[-1, 1]:.2f}), t = {t_global:.2f} s")
                    return finish(False, note + stop_note, stopped, new_route)
                d.event("replan", t_global, p, hd, sp, new_route.cells[0], cells, stats, new_route, wps, new_traj,
                        note)
                final_route, traj, t_traj, t_offset = new_route, new_traj, 0.0, t_global
                corridor = d.corridor(traj)
                route_cells, route_k = np.asarray(new_route.cells), 0
        # 5. drive a stretch
        t_end = min(t_traj + sense_interval, traj.duration)
        if traj.duration - t_end < 1e-9 * (1 + traj.duration):
            t_end = traj.duration
        run = d.run(traj, None if state is None else np.asarray(state), t_traj, t_end)
        d.record(t_offset, run, first=state is None)
        if run.stopped:  # the trajectory brought the car to rest (v_end = 0): its end, for what follows
            t_end = traj.duration
        if not run.ok:
            last = np.asarray(run.state[-1])
            return finish(False, f"the simulation stopped at t = {t_offset + run.t[-1]:.2f} s: {run.message}",
                          bool(last[3] < 2 * min_speed), final_route)
        state = np.asarray(run.state[-1])
        t_global = t_offset + t_end
        t_traj = t_end
        p = state[:2].copy()
        heading, _ = d.heading_speed(state)
        if len(route_cells):  # progress along the route: the nearest of the next route cells
            look = route_cells[route_k:route_k + 64]
            cen = np.column_stack([look[:, 1] * dx, (g.rows - 1 - look[:, 0]) * dy])
            route_k += int(np.argmin(np.hypot(cen[:, 0] - p[0], cen[:, 1] - p[1])))
        if t_traj >= traj.duration:
            end_cell = g.cell(p)
            if end_cell == goal or np.hypot(*(p - g.centre(goal))) <= 0.5 * max(dx, dy):
                return finish(True, f"reached the goal {goal} at t = {t_global:.2f} s after "
                                    f"{sum(e.kind == 'replan' for e in d.events)} replans",
                              bool(state[3] < 2 * min_speed), final_route)
            return finish(False, f"the trajectory ended at {end_cell}, not at the goal {goal}", False, final_route)
        if t_global > max_time:
            return finish(False, f"gave up after {t_global:.1f} s of driving (max_time {max_time:.1f} s)", False,
                          final_route)


# --------------------------------------------------------------------------------------
# A scenario on the embedded DEM
# --------------------------------------------------------------------------------------


@dataclass
class Scenario:
    """Everything :func:`drive` needs for one replanning scenario.

    ``scenario.drive(**overrides)`` runs it; ``scenario.kwargs()`` gives the
    keyword arguments. ``obstacles`` names the hidden obstacles (each a
    boolean mask), ``description`` says what they are.
    """

    terrain: Any
    start: Tuple[int, int]
    goal: Tuple[int, int]
    true_obstacles: np.ndarray
    sensor_range: float
    slope_limit: float
    config: TPSMConfig
    field_of_view: Optional[float] = None
    obstacles: Dict[str, np.ndarray] = field(default_factory=dict)
    description: str = ""

    def kwargs(self) -> dict:
        """The arguments of :func:`drive`."""
        return dict(terrain=self.terrain, start=self.start, goal=self.goal, true_obstacles=self.true_obstacles,
                    sensor_range=self.sensor_range, slope_limit=self.slope_limit, config=self.config,
                    field_of_view=self.field_of_view)

    def drive(self, **overrides) -> DriveResult:
        """:func:`drive` on this scenario (keyword arguments override or add to :meth:`kwargs`)."""
        kw = self.kwargs()
        kw.update(overrides)
        return drive(**kw)


def _disc(shape, centre, radius):
    rr, cc = np.ogrid[:shape[0], :shape[1]]
    return (rr - centre[0]) ** 2 + (cc - centre[1]) ** 2 <= radius * radius


def _line(shape, a, b, width=1):
    """Cells within width/2 of the segment between cells a and b (row, col)."""
    rr, cc = np.mgrid[:shape[0], :shape[1]]
    a, b = np.asarray(a, float), np.asarray(b, float)
    ab = b - a
    t = np.clip(((rr - a[0]) * ab[0] + (cc - a[1]) * ab[1]) / float(ab @ ab), 0.0, 1.0)
    d2 = (rr - a[0] - t * ab[0]) ** 2 + (cc - a[1] - t * ab[1]) ** 2
    return d2 <= (0.5 * width) ** 2 + 0.25


def demo_scenario(terrain=None) -> Scenario:
    """The replanning scenario of the demo on the embedded Minnesota 1 m LiDAR DEM.

    The vehicle drives from the demo's start (40, 330) to its red goal
    (5, 395) under the dry slope limit, an 80 m route along the edge of a
    plateau. The map (``scenario.terrain``) is the DEM with a fence on it: a
    line of obstacle cells running north-south at column 379 with two gates,
    the one the route takes (rows 8 to 13) and a narrower one further north
    (rows 1 to 3). The true world (``scenario.true_obstacles``) adds, none of
    them on the map:

    - a fallen tree line: a 2-cell-wide trunk lying across the route about
      16 m from the start;
    - a pond: standing water of radius 4.5 m on the route further on;
    - a closed corridor: the route's gate in the fence is shut, so the vehicle
      has to go round by the northern gate.

    Parameters
    ----------
    terrain : offroad.Terrain, optional
        The embedded DEM (``python/offroad/data/minnesota_lidar_1m.tif``) by
        default; a terrain of the same 400 x 400 shape can be given.

    Returns
    -------
    Scenario
        ``scenario.drive()`` runs :func:`drive` with a 12 m all-round sensor and
        ``TPSMConfig(v0=2.0, rho=4.0)``; ``scenario.obstacles`` has each hidden
        obstacle's mask and ``scenario.obstacles_on_map`` the fence.
    """
    from .demo import DEMO_GOALS, DEMO_START, embedded_dem_path
    from .planning import DRY_SLOPE_LIMIT
    from .terrain import load_terrain

    if terrain is None:
        terrain = load_terrain(embedded_dem_path())
    if terrain.shape != (400, 400):
        raise OffroadError(f"demo_scenario is laid out on the embedded 400 x 400 DEM; got a terrain of {terrain.shape}")
    shape = terrain.shape
    fence = _line(shape, (0, 379), (45, 379), width=1)
    gates = {"north gate": (1, 3), "track gate": (8, 13)}
    for r0, r1 in gates.values():
        fence[r0:r1 + 1, 379] = False
    gate = np.zeros(shape, dtype=bool)
    gate[8:14, 379] = True
    obstacles = {
        "fallen tree line": _line(shape, (24, 338), (38, 349), width=2),
        "pond": _disc(shape, (27, 362), 4.5),
        "closed corridor": gate,
    }
    start, goal = DEMO_START, DEMO_GOALS["red"]
    true = np.zeros(shape, dtype=bool)
    for m in obstacles.values():
        true |= m
    true[start] = False
    true[goal] = False
    mapped = terrain.with_obstacles(fence, reason="user")
    true &= mapped.obstacles == 0
    sc = Scenario(
        terrain=mapped, start=start, goal=goal, true_obstacles=true, sensor_range=12.0,
        slope_limit=DRY_SLOPE_LIMIT, config=TPSMConfig(v0=2.0, rho=4.0), obstacles=obstacles,
        description=("From the demo start (40, 330) to the red goal (5, 395), dry, 80 m: a fallen tree line "
                     "across the route, a pond on it further on and, at the end, the gate the route takes through "
                     "a mapped fence is shut (the northern gate is open); none of them is on the map. A 12 m "
                     "all-round sensor, v0 = 2 m/s."))
    sc.obstacles_on_map = {"fence": fence}
    return sc
