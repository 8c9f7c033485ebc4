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
   direction of travel; the cells within half a cell are always seen) show
   their true state. With ``occlusion=True`` a cell is seen only if the line
   of sight to its centre (for an obstacle, or to the middle of one of its
   faces turned to the sensor) crosses no obstacle: ray casting on the grid,
   :func:`offroad.sensing.visible_window` with ``faces=True``; a line through
   the corner between two diagonal obstacles is blocked. The default,
   ``False``, sees through walls. Newly seen obstacle cells join the known map.
2. **Decide**: a replan is needed when a newly known obstacle lies on the
   rest of the current route (its grid cells ahead of the vehicle) or within
   1.5 ``clearance`` of the rest of the plan (every leg still to drive).
3. **Repair**: the cells known since the last repair are blocked in the
   :class:`Replanner`; the values and policy then equal a full solve on the
   known map with the same weights. The weights are those of the first solve
   (resolved on the prior map, e.g. the paper's rule) and stay frozen:
   the paper's rule averages over all allowed moves, so re-resolving it after
   every sensed cell would change every value of the grid. Cells sensed while
   they do not touch the plan wait and go in with the next repair (and at the
   end, so that ``result.replanner`` matches the final known map).
4. **Join in the vehicle's state space**: from the car's pose (position,
   direction of its front wheel, rolling forward or in reverse, speed) a
   hybrid-A* search in (x, y, heading, direction) with arcs of the minimum
   turning radius ``config.rho`` forward and reverse (C++,
   ``offroad._core.join_search``; reverse length costs twice, each cusp
   ``rho`` more) reaches, by a Reeds-Shepp expansion whose last segment is
   forward, a pose on the new grid route (points about a cell apart along its
   shortcut polyline, heading along it). The value function of the repaired
   route planner is the search's heuristic and the cost-to-go of each target.
   The first stretch keeps its direction for at least the braking distance of
   the current speed. The plan is a list of legs, one per direction, each a
   TPSM trajectory through fillet waypoints that reproduce the search's arcs:
   a leg ending in a cusp brakes to rest (``v_end = 0``), the next starts from
   rest the other way (the model cannot stand still: the car restarts at 2
   ``min_speed``, the integrator restarted there) and is driven with
   ``simulate(reverse=True)`` when it backs up (at most ``reverse_speed``).
   Each cusp carries the reason it was needed (what a forward probe of the
   three arcs at the minimum radius found, or that backing up was cheaper).
5. **Speed that respects what is known** (``known_space=True``): the
   trajectory driven ends at rest before the first point of its path within
   half a cell of ground the sensor has not seen (at least the braking
   distance ahead: a new plan that would need unseen ground within it is
   refused), and within a cell of obstacles sensed during the drive the car
   keeps to ``near_obstacle_speed``. As the seen ground grows ahead, the
   profile is planned again on the same path (``Trajectory.retimed``: a
   *retime*, counted in ``result.retimes``), so the car does not crawl;
   ground still unseen when the car stands next to it (behind the corner
   between two obstacles) counts as blocked (``result.unseen_blocked``).
   Routes are planned ``max(60 m, 8 sensor ranges, 12 rho)`` ahead and
   extended as the car goes (events of kind ``'extend'``).
6. **Drive** the next stretch (the CVODE closed loop of :func:`offroad.simulate`).

If the goal cannot be reached on the known map (sealed off), the vehicle
brakes to rest along its current path (known to be free) and :func:`drive`
returns with ``reached == False``, ``stopped`` and the reason. When no join is
found it brakes to rest the same way, senses again and plans from rest; if
that fails it backs out the way it came (:meth:`_Drive.retrace_plan`, once)
and plans again where that ends; only then does it stop.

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
import time
from dataclasses import dataclass, replace
from typing import Any, List, Optional, Tuple

import numpy as np

from .. import _core
from ..base import checks
from ..base.errors import OffroadError
from ..control import ActuatorLimits, VehicleParams, simulate
from ..local_path import TPSMConfig, Trajectory, plan_local_path, terrain_surface
from ..terrain.model import Terrain
from .geometry import DriveGrid
from .replanner import SENSED_CODE, RepairStats, Replanner
from .result import DriveResult, ReplanEvent
from .sensing import visible_window

__all__ = ["drive"]




# --------------------------------------------------------------------------------------
# The drive: sense, repair, replan, drive a stretch
# --------------------------------------------------------------------------------------








class _KnownMap:
    """What :func:`offroad.plan_local_path` reads of a terrain (its obstacles and cell size), for the known map."""

    def __init__(self, known, cell_size, terrain):
        self.obstacles, self.cell_size, self._terrain = known, cell_size, terrain

    def __getattr__(self, name):  # everything else as the terrain's
        return getattr(self._terrain, name)


@dataclass
class _Leg:
    """One directional stretch of a plan: driven forward (+1) or in reverse (-1), from rest to rest at a cusp."""

    path: Trajectory           # the whole leg (its geometry; arc length s along it)
    traj: Trajectory           # what is driven: the leg from s = offset, to rest at the horizon if there is one
    direction: int
    corridor: Tuple[np.ndarray, np.ndarray]  # in the path's arc length
    offset: float = 0.0        # the path's s where traj starts
    horizon: float = math.inf  # the path's s before which the car stops: ground not yet seen (inf: none)
    v_end: Optional[float] = None  # the leg's end speed (0 before a cusp)
    reason: str = ""           # why the cusp at its end was needed ('' for the last leg)
    truncated: bool = False    # the path ends short of the goal (the route beyond is planned later)
    replan_at_end: bool = False  # a way out backed along, short of the goal: plan again where it ends

    @property
    def stops_short(self) -> bool:
        """traj stops at the horizon, before the end of the leg."""
        return self.offset + self.traj.length < self.path.length * (1 - 1e-12) - 1e-9


@dataclass
class _Plan:
    legs: List[_Leg]
    route: Any
    waypoints: Optional[np.ndarray]
    note: str
    join: Optional[dict] = None
    sealed: bool = False

    @property
    def ok(self) -> bool:
        return bool(self.legs)

@dataclass
class _Loop:
    """What the loop of :func:`drive` carries from one stretch to the next."""

    plan: _Plan
    final_route: Any
    p: np.ndarray              # the car's position
    heading: float             # its direction of travel
    carry: np.ndarray          # cells to decide on at the next sensing (known before it)
    max_time: float
    look_ahead: float          # how far ahead the end of a plan or a horizon calls for planning on [m]
    route_cells: np.ndarray
    route_k: int = 0           # progress along the route: index into route_cells
    state: Optional[np.ndarray] = None  # None: the first stretch starts matched to the first trajectory
    t_global: float = 0.0
    t_traj: float = 0.0        # time along the trajectory of the leg being driven
    t_offset: float = 0.0      # t_global where that trajectory starts
    li: int = 0                # the leg being driven
    force: bool = False        # replan whatever was sensed (the car stopped before ground it cannot see)
    extend: bool = False       # the replan extends a plan that ends short of the goal
    s_now: float = 0.0         # arc length along the leg's trajectory at the last sensing
    last_run: Any = None       # the last stretch simulated


class _Drive:
    """State of one drive (see :func:`drive`)."""

    def __init__(self, terrain, start, goal, true_blocked, sensor_range, fov, slope_limit, config, weights, method,
                 max_fraction, vehicle, gains, control_rate, limits, surface, shortcut, clearance, sense_interval,
                 output_dt, rtol, atol, min_speed, occlusion, allow_reverse, reverse_speed, near_obstacle_speed,
                 known_space, join_expansions, field_of_view=None):
        self.terrain, self.start, self.goal = terrain, start, goal
        self.grid = DriveGrid(terrain)
        self.prior = terrain.obstacles != 0
        self.true_blocked = true_blocked
        self.known = self.prior.copy()
        self.sensed = np.zeros(terrain.shape, dtype=bool)
        self.sensed_at = np.full(terrain.shape, np.inf)
        self.sensor_range, self.fov, self.occlusion = sensor_range, fov, occlusion
        self.field_of_view = field_of_view  # as given (fov: in radians)
        self.slope_limit, self.config = slope_limit, config
        self.vehicle, self.gains, self.control_rate, self.limits = vehicle, gains, control_rate, limits
        self.surface, self.shortcut, self.clearance = surface, shortcut, clearance
        self.sense_interval, self.output_dt, self.rtol, self.atol = sense_interval, output_dt, rtol, atol
        self.min_speed = min_speed
        self.allow_reverse, self.reverse_speed = allow_reverse, reverse_speed
        self.near_obstacle_speed, self.known_space = near_obstacle_speed, known_space
        self.join_expansions = join_expansions
        self.analytic_targets = 8  # Reeds-Shepp expansions tried per node (the cheapest-looking targets first)
        self.reverse_factor = 2.0  # reverse length costs twice (Nav2's default); each cusp rho more
        #: metres of route planned ahead each time (extended as the car goes): at least 60 m, 8 sensor ranges
        self.path_horizon = max(60.0, 8.0 * sensor_range, 12.0 * config.rho)
        # reverse legs are short (reverse costs twice, each cusp rho more): the exact front-axle law keeps the
        # position on the checked path; the mirror point needs its psi* from the end of a leg and stalls on
        # legs shorter than a turn (seen on the blind corridor)
        self.reverse_point = "front"
        self.replanner = Replanner(terrain, goal, slope_limit=slope_limit, weights=weights, method=method,
                                   max_fraction=max_fraction)
        self.pending: List[Tuple[int, int]] = []
        self.events: List[ReplanEvent] = []
        self.ts: List[np.ndarray] = []
        self.xs: List[np.ndarray] = []
        self.dirs: List[np.ndarray] = []
        self.n_samples = 0
        self.violations: List[dict] = []
        self.collisions: List[dict] = []
        self.cusps: List[dict] = []
        self.retimes = 0
        self.elevation = np.ascontiguousarray(terrain.elevation, dtype=np.float64)
        self.margin = 0.1 * min(self.grid.dx, self.grid.dy)
        # masks kept up to date as cells become known (no whole-grid pass per event)
        k = self.prior
        near = k.copy()
        near[1:, :] |= k[:-1, :]
        near[:-1, :] |= k[1:, :]
        near2 = near.copy()
        near2[:, 1:] |= near[:, :-1]
        near2[:, :-1] |= near[:, 1:]
        self.near_known = near2  # known obstacle within one cell (8-neighbourhood)
        self.unknown = ~self.prior  # not seen by the sensor and not known blocked
        self.sensed_obstacles = np.zeros(terrain.shape, dtype=bool)
        self.any_sensed_obstacle = False
        self.unseen_blocked = np.zeros(terrain.shape, dtype=bool)  # see block_unseen
        self.lp: Optional[_Loop] = None  # the loop's state (see begin)
        self.result: Optional[DriveResult] = None  # set by finish

    # --- maps ---------------------------------------------------------------------------------
    def known_terrain(self):
        """The known map as plan_local_path reads it (obstacles, cell size): no copy of the terrain."""
        return _KnownMap(self.known, self.terrain.cell_size, self.terrain)

    def sense(self, p, heading, t) -> np.ndarray:
        """Cells newly known blocked from position p at time t (and heading, with a field of view)."""
        g = self.grid
        r0, c0, seen = visible_window(self.true_blocked, (g.dx, g.dy), p, self.sensor_range, heading=heading,
                                      field_of_view=self.fov, occlusion=self.occlusion, faces=True)
        if seen.size == 0:
            return np.zeros((0, 2), dtype=np.int64)
        h, w = seen.shape
        self.sensed[r0:r0 + h, c0:c0 + w] |= seen
        self.unknown[r0:r0 + h, c0:c0 + w] &= ~seen
        window = self.sensed_at[r0:r0 + h, c0:c0 + w]
        window[seen & np.isinf(window)] = t
        new = seen & self.true_blocked[r0:r0 + h, c0:c0 + w] & ~self.known[r0:r0 + h, c0:c0 + w]
        cells = np.argwhere(new) + np.array([r0, c0])
        if len(cells):
            self.known[cells[:, 0], cells[:, 1]] = True
            self.mark_known(cells)
            self.pending.extend(map(tuple, cells.tolist()))
        return cells

    # --- checks ---------------------------------------------------------------------------------
    def path_samples(self, traj: Trajectory, step: Optional[float] = None):
        step = self.clearance if step is None else step
        s = np.linspace(0.0, traj.length, int(math.ceil(traj.length / step)) + 1)
        pos, _, _ = traj.evaluate(s)
        return s, pos

    def path_ok(self, traj: Trajectory) -> bool:
        """No point of the path more than a quarter clearance inside a known obstacle, nor off the grid.

        Samples a quarter cell apart where no known obstacle is within a cell (every point of the
        path is within an eighth of a cell of one of them, so in a free cell), and the clearance
        apart around the others (as :meth:`DriveGrid.intrudes` wants).
        """
        g = self.grid
        h = 0.25 * min(g.dx, g.dy)
        s, pos = self.path_samples(traj, h)
        r, c = g.rc(pos[:, 0], pos[:, 1])
        inside = g.inside(r, c)
        if not inside.all():
            return False
        flag = self.near_known[r, c]
        if not flag.any():
            return True
        ks = np.flatnonzero(flag)
        m = int(math.ceil(2 * h / self.clearance)) + 1
        fine = np.clip((s[ks][:, None] + np.linspace(-h, h, m)[None, :]).ravel(), 0.0, traj.length)
        pos_f, _, _ = traj.evaluate(fine)
        return not g.intrudes(self.known, pos_f, 0.25 * self.clearance).any()

    def corridor(self, traj: Trajectory):
        """(cells, last s) of the cells within 1.5 clearance of the path (a superset: samples a quarter cell
        apart, each with a box of 1.5 clearance plus half the spacing): what a new obstacle must miss."""
        g = self.grid
        h = 0.25 * min(g.dx, g.dy)
        s, pos = self.path_samples(traj, h)
        cells = g.box_cells(pos, 1.5 * self.clearance + 0.5 * h)
        ss = np.repeat(s, 4)
        flat = cells.ravel()
        ok = flat >= 0
        flat, ss = flat[ok], ss[ok]
        order = np.lexsort((ss, flat))
        flat, ss = flat[order], ss[order]
        last = np.r_[flat[1:] != flat[:-1], True]
        return flat[last], ss[last]

    def mark_known(self, cells):
        """Book-keeping of newly known obstacle cells: the near-obstacle mask and the sensed-obstacle mask."""
        rows, cols = self.grid.rows, self.grid.cols
        for dr in (-1, 0, 1):
            for dc in (-1, 0, 1):
                r = np.clip(cells[:, 0] + dr, 0, rows - 1)
                c = np.clip(cells[:, 1] + dc, 0, cols - 1)
                self.near_known[r, c] = True
        self.sensed_obstacles[cells[:, 0], cells[:, 1]] = True
        self.any_sensed_obstacle = True

    def check_driven(self, t, xy):
        tol = self.clearance
        bad_known = self.grid.intrudes(self.known, xy, tol)
        bad_true = self.grid.intrudes(self.true_blocked, xy, tol)
        for mask, out in ((bad_known, self.violations), (bad_true, self.collisions)):
            for k in np.flatnonzero(mask):
                out.append({"t": float(t[k]), "x": float(xy[k, 0]), "y": float(xy[k, 1]),
                            "cell": self.grid.cell(xy[k])})

    # --- speed that respects what is known --------------------------------------------------------------
    def _touches(self, mask, pos, half):
        """Samples whose box of half-width ``half`` touches a cell of mask (off the grid: not)."""
        out = np.zeros(len(pos), dtype=bool)
        for r, c, ok in self.grid.box_probe(pos, half):
            out[ok] |= mask[r[ok], c[ok]]
        return out

    def known_limits(self, path: Trajectory, s_from: float, v_start: Optional[float]):
        """(speed_limits, horizon, seen) of the known-space rule on a leg's path from arc length s_from.

        The horizon is the arc length of the first point whose neighbourhood (half a
        cell) holds ground the sensor has not seen: the car is to come to rest
        before it (never faster than it can stop on ground known free), at least the
        braking distance of ``v_start`` ahead. Within a cell of an obstacle sensed
        during the drive, at most ``near_obstacle_speed``. ``seen`` is where unseen ground begins,
        before the braking distance is taken into account (inf: none). Arc lengths are the path's.
        """
        if not self.known_space or path.length - s_from <= 0:
            return [], math.inf, math.inf
        g = self.grid
        h = 0.25 * min(g.dx, g.dy)
        s = np.linspace(s_from, path.length, int(math.ceil((path.length - s_from) / h)) + 1)
        pos, _, _ = path.evaluate(s)
        limits = []
        unknown = self._touches(self.unknown, pos, 0.5 * min(g.dx, g.dy))
        horizon = seen = math.inf
        brake = 0.0 if v_start is None else 1.05 * v_start * v_start / (2.0 * self.config.decel_max) + 1e-3
        if unknown.any():
            seen = float(s[int(np.argmax(unknown))])
            horizon = max(seen, s_from + brake, s_from + 1e-2)
            if horizon >= path.length:
                horizon = math.inf
        if self.any_sensed_obstacle:
            near = self._touches(self.sensed_obstacles, pos, max(g.dx, g.dy))
            if near.any():
                edges = np.flatnonzero(np.diff(np.r_[0, near.astype(np.int8), 0]))
                for a, b in zip(edges[::2], edges[1::2]):
                    s0, s1 = float(s[a]), float(s[min(b, len(s) - 1)])
                    if s0 < s_from + brake:
                        continue  # too close to brake for: the car is already there
                    if s1 > s0:
                        limits.append((s0, s1, self.near_obstacle_speed))
        return limits, horizon, seen  # the TPSM takes the lowest where limits overlap

    def driven(self, path: Trajectory, s_from: float, v_start, v_end, truncated=False):
        """(trajectory to drive, horizon, seen): the path from s_from under the known-space rule (to rest at
        the horizon, or at the end of a path that stops short of the goal); see :meth:`known_limits`."""
        limits, horizon, seen = self.known_limits(path, s_from, v_start)
        if truncated and not math.isfinite(horizon):
            horizon = path.length
        if math.isfinite(horizon):
            end = None if horizon >= path.length else horizon
            return path.retimed(s_from, end, v_start=v_start, v_end=0.0, speed_limits=limits), horizon, seen
        if not limits and s_from == 0.0:
            return path, horizon, seen
        return path.retimed(s_from, None, v_start=v_start, v_end=v_end, speed_limits=limits), horizon, seen

    def unseen_ahead(self, leg: _Leg) -> np.ndarray:
        """Cells not yet seen within half a cell of the leg's path around its horizon (the car is at rest before it)."""
        g = self.grid
        cell = min(g.dx, g.dy)
        a, b = max(0.0, leg.horizon - 0.5 * cell), min(leg.path.length, leg.horizon + cell)
        s = np.linspace(a, b, int(math.ceil((b - a) / (0.25 * cell))) + 1)
        pos, _, _ = leg.path.evaluate(s)
        out = []
        for r, c, ok in g.box_probe(pos, 0.5 * cell):
            r, c = r[ok], c[ok]
            hit = self.unknown[r, c]
            out.append(np.column_stack([r[hit], c[hit]]))
        return np.unique(np.vstack(out), axis=0).astype(np.int64).reshape(-1, 2)

    def block_unseen(self, cells: np.ndarray) -> None:
        """Ground the sensor cannot see even from next to it (behind a corner between two obstacles) is
        treated as an obstacle: the car does not drive onto ground it has not seen."""
        if not len(cells):
            return
        self.known[cells[:, 0], cells[:, 1]] = True
        self.unknown[cells[:, 0], cells[:, 1]] = False
        self.unseen_blocked[cells[:, 0], cells[:, 1]] = True
        self.mark_known(cells)
        self.pending.extend(map(tuple, cells.tolist()))

    # --- planning ---------------------------------------------------------------------------------
    def heading_speed(self, state):
        """Direction of the reference point's horizontal velocity and its (unsigned) horizontal speed."""
        k = _core.vehicle_kinematics(float(state[0]), float(state[1]), float(state[2]), float(state[3]),
                                     float(state[4]), self.surface, self.vehicle.to_core())
        vx, vy = k["velocity"][0], k["velocity"][1]
        return math.atan2(vy, vx), math.hypot(vx, vy)

    def leg_config(self, direction, v_start, v_end):
        v0 = self.config.v0 if direction > 0 else min(self.config.v0, self.reverse_speed)
        if v_start is not None:
            v0 = max(v0, v_start)
        return replace(self.config, v0=v0, v_start=v_start, v_end=v_end)

    def make_leg(self, waypoints, direction, v_start, v_end, known_terrain, reason="", truncated=False):
        """(leg, None) for the waypoints driven in one direction, or (None, why not)."""
        cfg = self.leg_config(direction, v_start, v_end)
        try:
            traj = plan_local_path(waypoints, cfg, known_terrain, surface=self.surface,
                                   arc_sample_step=0.5 * self.clearance)
            if not self.path_ok(traj):
                return None, "the path enters a known obstacle"
            driven, horizon, seen = self.driven(traj, 0.0, v_start, v_end, truncated)
        except ValueError as exc:  # OffroadError
            return None, str(exc)
        if v_start is not None and v_start > 2 * self.min_speed:
            brake = v_start * v_start / (2.0 * self.config.decel_max)
            if seen < brake:
                return None, (f"ground not yet seen {seen:.2g} m ahead, within the braking distance "
                              f"{brake:.2g} m of {v_start:.3g} m/s")
        return _Leg(traj, driven, int(direction), self.corridor(traj), 0.0, horizon, v_end, reason,
                    truncated), None

    def route_waypoints(self, route):
        """(waypoints, truncated): the route's first ``path_horizon`` metres as a shortcut polyline.

        Shortcut on a window of the grid around those cells only (the work does not grow with
        the grid or the route); ``truncated`` when the route goes on beyond (the plan is then
        extended before the car gets there: a trajectory never reaches beyond ground seen).
        """
        cells = np.asarray(route.cells, dtype=np.int64)
        g = self.grid
        steps = np.diff(cells, axis=0)
        lengths = np.hypot(steps[:, 0] * g.dy, steps[:, 1] * g.dx)
        along = np.r_[0.0, np.cumsum(lengths)]
        n = int(np.searchsorted(along, self.path_horizon, side="right"))
        truncated = n < len(cells)
        cells = np.ascontiguousarray(cells[:max(n, 2)])
        if self.shortcut and len(cells) > 2:
            r0, c0 = np.maximum(cells.min(axis=0) - 2, 0)
            r1, c1 = np.minimum(cells.max(axis=0) + 3, [g.rows, g.cols])
            keep = _core.shortcut_route(np.ascontiguousarray(self.elevation[r0:r1, c0:c1]), g.dx, g.dy,
                                        np.ascontiguousarray(self.known[r0:r1, c0:c1], dtype=np.uint8),
                                        np.ascontiguousarray(cells - [r0, c0]), self.slope_limit) + [r0, c0]
        else:
            keep = _core.merge_straight_moves(cells)
        xy = g.centres(keep)
        return xy, truncated

    def plan_initial(self):
        route = self.replanner.route(self.start)
        if not route.reachable:
            return _Plan([], route, None, f"no route on the prior map: {route.reason}", sealed=True)
        if route.cell_count < 2:
            return _Plan([], route, None, "start == goal: there is nothing to drive")
        kt = self.known_terrain()
        w, truncated = self.route_waypoints(route)
        leg, err = self.make_leg(w, +1, self.config.v_start, self.config.v_end, kt, truncated=truncated)
        if leg is None:
            return _Plan([], route, w, f"no trajectory along the first route: {err}")
        return _Plan([leg], route, w, "the first plan, from the start cell centre")

    def targets(self, W, V, horizon_m):
        """Poses along the route polyline W about a cell apart (the join search's goals), their cost-to-go
        (from the values V) and leg."""
        g = self.grid
        h = min(g.dx, g.dy)
        ad = self.replanner.alpha_d
        seg = np.diff(W, axis=0)
        L = np.hypot(seg[:, 0], seg[:, 1])
        if len(L) == 0:
            return np.zeros((0, 3)), np.zeros(0), np.zeros(0, dtype=np.int64)
        before = np.r_[0.0, np.cumsum(L)[:-1]]
        keep = before <= horizon_m
        idx = np.flatnonzero(keep)
        n = np.maximum(1, np.ceil(L[idx] / h).astype(np.int64))
        leg = np.repeat(idx, n)
        u = np.concatenate([np.arange(k) / k for k in n])  # few legs (shortcut polyline): fine
        pts = W[leg] + u[:, None] * seg[leg]
        heading = np.arctan2(seg[leg, 1], seg[leg, 0])
        rr, cc = g.rc(W[leg + 1, 0], W[leg + 1, 1])
        cost = V[rr, cc] + ad * (1.0 - u) * L[leg]
        if keep.all():  # the goal itself, arrived at along the last leg
            rg, cg = g.rc(W[-1, 0], W[-1, 1])
            pts = np.vstack([pts, W[-1]])
            heading = np.r_[heading, heading[-1]]
            cost = np.r_[cost, V[rg, cg]]
            leg = np.r_[leg, len(L) - 1]
        poses = np.column_stack([pts, heading])
        return np.ascontiguousarray(poses), np.ascontiguousarray(cost, dtype=np.float64), leg

    def cusp_reason(self, pose, before_dir) -> str:
        """Why the car turns back at a cusp: how far it could go on in its direction at the turning radius."""
        g = self.grid
        rho = self.config.rho
        look = 2.0 * rho
        runs = []
        for name, k in (("left", 1.0 / rho), ("straight", 0.0), ("right", -1.0 / rho)):
            runs.append((name, _core.free_run(self.known.view(np.uint8), self.elevation, (g.dx, g.dy),
                                              self.slope_limit, (float(pose[0]), float(pose[1]), float(pose[2])),
                                              int(before_dir), k, look, self.margin)))
        way = "forward" if before_dir > 0 else "in reverse"
        free = ", ".join(f"{n} {r:.2g} m" for n, r in runs)
        if max(r for _, r in runs) < look - 1e-9:
            return (f"going on {way} is blocked within {look:.3g} m at the {rho:.3g} m turning radius ({free} free "
                    f"before a known obstacle, the map edge or a slope over the limit)")
        if before_dir < 0:
            return (f"the car has backed far enough: backing on is open ({free} free), but from here it turns "
                    f"onto the route forward")
        return (f"going on forward is open ({free} free) but longer: backing up and turning was cheaper (reverse "
                f"counts {self.reverse_factor:g}x its length, each cusp {rho:.3g} m more)")

    def plan_from(self, state, direction):
        """A new plan joined to the car's current motion (legs with cusps), or one with no legs and the reason."""
        g = self.grid
        p = np.array([float(state[0]), float(state[1])])
        travel, speed = self.heading_speed(state)
        rolling = direction if direction != 0 else (1 if state[3] >= 0 else -1)
        pose_heading = travel if rolling > 0 else travel + math.pi  # the front wheel's direction
        here = g.cell(p)
        route_here = self.replanner.route(here)
        if not route_here.reachable:
            return _Plan([], route_here, None, f"the goal is sealed off: {route_here.reason}", sealed=True)
        values = self.replanner.values
        kt = self.known_terrain()
        truncated = False
        if route_here.cell_count > 1:
            W, truncated = self.route_waypoints(route_here)
        else:
            W = np.array([g.centre(here), g.centre(here) + 1e-3 * np.array([math.cos(travel), math.sin(travel)])])
        rho = self.config.rho
        targets, costs, legs_of = self.targets(W, values, horizon_m=max(40.0, 12.0 * rho))
        cap = self.config.v0 if direction >= 0 else min(self.config.v0, self.reverse_speed)
        v_start = min(speed, cap) if direction != 0 else 2.0 * self.min_speed
        first = 1.05 * v_start * v_start / (2.0 * self.config.decel_max) + 1e-3 if direction != 0 else 0.0
        def search(pose, start_direction, first_min):
            return _core.join_search(self.known.view(np.uint8), self.elevation, (g.dx, g.dy), self.slope_limit,
                                     values, self.replanner.alpha_m, self.replanner.alpha_d,
                                     (float(pose[0]), float(pose[1]), float(pose[2])), targets, costs,
                                     turning_radius=rho, start_direction=int(start_direction),
                                     first_cusp_min=first_min, allow_reverse=self.allow_reverse,
                                     reverse_factor=self.reverse_factor, margin=self.margin,
                                     max_expansions=self.join_expansions, analytic_targets=self.analytic_targets)

        # the search itself keeps the clearance a car close by an obstacle has, and lets a slow car stop
        # within its braking distance before it turns back (JoinOptions.margin, first_cusp_min)
        res = search((p[0], p[1], pose_heading), direction, first)
        if not res["ok"]:
            return _Plan([], route_here, None, f"no join onto the new route: {res['reason']}", join=res)
        k = int(legs_of[int(res["target"])])
        segs = res["segments"]  # one per direction: a cusp between two
        cusp_poses = np.asarray(res["cusps"], dtype=float).reshape(-1, 3)
        legs: List[_Leg] = []
        for i, seg in enumerate(segs):
            w = np.asarray(seg["waypoints"], dtype=float)
            last = i == len(segs) - 1
            if last:
                w = _dedupe(np.vstack([w, W[k + 1:]]))
            else:
                w = _dedupe(w)
            if len(w) < 2:
                return _Plan([], route_here, None, f"the join search returned a degenerate segment {i}", join=res)
            d = int(seg["direction"])
            vs = (v_start if v_start > self.min_speed else 2.0 * self.min_speed) if not legs else 2.0 * self.min_speed
            ve = self.config.v_end if last else 0.0
            reason = "" if last else self.cusp_reason(cusp_poses[i], d)
            leg, err = self.make_leg(w, d, vs, ve, kt, reason, truncated=truncated and last)
            if leg is None:
                return _Plan([], route_here, None, f"the joined path has no trajectory ({err})", join=res)
            legs.append(leg)
        if not legs:
            return _Plan([], route_here, None, "the join search returned an empty path", join=res)
        wps = np.vstack([np.asarray(s["waypoints"], dtype=float) for s in segs] + [W[k + 1:]])
        n_cusps = len(legs) - 1
        note = (f"joined at {v_start:.3g} m/s by a {res['length']:.3g} m state-space path"
                + (f" with {n_cusps} cusp{'s' if n_cusps != 1 else ''} ({res['reverse_length']:.3g} m in reverse)"
                   if n_cusps else "")
                + f" onto the route from {here} ({res['expansions']} search nodes)")
        return _Plan(legs, route_here, wps, note, join=res)

    def retrace_plan(self, state, failed: _Plan) -> _Plan:
        """When no join is found from rest: back out along the way the car came (its last run in one
        direction, up to two turning radii: driven, so free of what was known then, and checked again),
        then plan from rest where it ends. Not in reverse without ``allow_reverse``; the drive does not
        retrace a retrace."""
        if not self.xs:
            return failed
        xy = np.concatenate([x[:, :2] for x in self.xs])[::-1]  # newest first
        dirs = np.concatenate(self.dirs)[::-1]
        run = int(np.argmax(dirs != dirs[0])) if (dirs != dirs[0]).any() else len(dirs)
        xy = xy[:run]
        along = np.r_[0.0, np.cumsum(np.hypot(*np.diff(xy, axis=0).T))]
        cell = min(self.grid.dx, self.grid.dy)
        back = min(2.0 * self.config.rho, float(along[-1]))
        if back < 0.5 * cell:
            return failed
        marks = np.searchsorted(along, np.arange(0.0, back, 0.25 * cell))
        w = _dedupe(np.vstack([state[:2], xy[marks[1:]], xy[np.searchsorted(along, back)]]))
        if len(w) < 2:
            return failed
        direction = -int(dirs[0])
        if direction < 0 and not self.allow_reverse:
            return failed
        leg, err = self.make_leg(w, direction, 2.0 * self.min_speed, 0.0, self.known_terrain())
        if leg is None:
            return failed
        return _Plan([replace(leg, replan_at_end=True)], failed.route, w, f"no join from rest ({failed.note}); backing out {back:.2g} m the way "
                     f"it came, to plan again from there", join=failed.join)

    # --- driving ---------------------------------------------------------------------------------
    def run(self, traj, state, t_start, t_end, direction):
        return simulate(traj, self.surface, vehicle=self.vehicle, gains=self.gains, control_rate=self.control_rate,
                        limits=self.limits, rtol=self.rtol, atol=self.atol, output_dt=self.output_dt,
                        t_start=t_start, t_end=t_end, initial_state=state, min_speed=self.min_speed,
                        reverse=direction < 0, reverse_point=self.reverse_point)

    def record(self, t_offset, run, first: bool, direction: int):
        t = np.asarray(run.t) + t_offset
        x = np.asarray(run.state)
        if not first and len(t):
            t, x = t[1:], x[1:]  # the first sample repeats the last one of the stretch before
        if len(t):
            self.check_driven(t, x[:, :2])
            self.ts.append(t)
            self.xs.append(x)
            self.dirs.append(np.full(len(t), direction, dtype=np.int8))
            self.n_samples += len(t)

    def event(self, kind, t, state_xy, heading, speed, cell, new_cells, stats, plan: _Plan, seconds=None):
        legs = plan.legs
        self.events.append(ReplanEvent(
            index=len(self.events), kind=kind, t=float(t), position=(float(state_xy[0]), float(state_xy[1])),
            heading=float(heading), speed=float(speed), cell=tuple(int(v) for v in cell),
            cells_changed=len(new_cells), new_cells=np.asarray(new_cells, dtype=np.int64).reshape(-1, 2),
            repair=stats, solve_seconds=stats.seconds, route=plan.route,
            route_length_m=plan.route.length_m if plan.route.reachable else None,
            waypoints=None if plan.waypoints is None else np.asarray(plan.waypoints),
            trajectory=legs[0].traj if legs else None,
            known_obstacles=self.known.copy(), path_index=self.n_samples, note=plan.note,
            legs=[(leg.path, leg.direction) for leg in legs], cusp_reasons=[leg.reason for leg in legs[:-1]],
            join=None if plan.join is None else {k: plan.join[k] for k in
                                                 ("ok", "reason", "length", "reverse_length", "expansions",
                                                  "seconds", "cost")},
            seconds=float(stats.seconds if seconds is None else seconds)))

    def apply_pending(self) -> Tuple[RepairStats, np.ndarray]:
        cells = np.array(self.pending, dtype=np.int64).reshape(-1, 2)
        self.pending = []
        return self.replanner.block(cells, SENSED_CODE), cells

    def brake_on(self, leg: _Leg, t_traj: float, state):
        """(trajectory, t0, t1) braking to rest along the current leg (its path is known free): within the
        braking distance, or the leg's own trajectory to its end when that comes to rest sooner (before a
        cusp or unseen ground); else, past the end of a leg that does not stop, along the heading."""
        smp = leg.traj.sample([t_traj])
        s0, v = leg.offset + float(smp.s[0]), float(smp.speed[0])
        d = 1.05 * v * v / (2 * self.config.decel_max) + 1e-3
        end = leg.offset + leg.traj.length
        if v > self.min_speed and s0 + d <= end:
            try:
                return leg.path.retimed(s0, s0 + d, v_start=v, v_end=0.0, speed_limits=[]), 0.0, None
            except ValueError:
                pass
        if leg.stops_short or (leg.v_end is not None and leg.v_end <= 2 * self.min_speed):
            if t_traj >= leg.traj.duration * (1 - 1e-12):
                return None, t_traj, t_traj  # already at rest at its end
            return leg.traj, t_traj, leg.traj.duration  # it comes to rest at its end, within the braking distance
        return self.brake_trajectory(state), 0.0, None

    def brake_trajectory(self, state):
        """Braking to rest along the direction of travel (in travel order, for either direction)."""
        heading, speed = self.heading_speed(state)
        v = min(max(speed, 2 * self.min_speed), self.config.v0 * 1.5)
        d = 1.02 * v * v / (2 * self.config.decel_max) + 1e-3
        p = np.array([float(state[0]), float(state[1])])
        w = np.array([p, p + d * np.array([math.cos(heading), math.sin(heading)])])
        cfg = replace(self.config, v_start=v, v_end=0.0, v0=max(self.config.v0, v))
        return plan_local_path(w, cfg, surface=self.surface)

    # --- the loop of drive(): sense, decide, repair and join, drive a stretch ----------------------------
    def finish(self, reached, reason, stopped, final_route) -> DriveResult:
        """The drive is over: its result (also ``self.result``)."""
        if self.pending:  # the planner ends in step with the known map
            self.apply_pending()
        p0 = self.grid.centre(self.start)
        t = np.concatenate(self.ts) if self.ts else np.zeros(1)
        x = np.concatenate(self.xs) if self.xs else np.array([[p0[0], p0[1], 0.0, 0.0, 0.0]])
        direction = np.concatenate(self.dirs) if self.dirs else np.ones(1, dtype=np.int8)
        self.result = DriveResult(
            reached=reached, reason=reason, stopped=stopped, t=t, states=x, path_xy=x[:, :2].copy(),
            events=self.events, final_route=final_route, weights=self.replanner.weights,
            known_obstacles=self.known.copy(), true_blocked=self.true_blocked, prior_obstacles=self.prior,
            sensed=self.sensed, sensed_at=self.sensed_at, violations=self.violations,
            collisions=self.collisions, replanner=self.replanner, terrain=self.terrain, start=self.start,
            goal=self.goal, sensor_range=self.sensor_range, field_of_view=self.field_of_view,
            clearance=self.clearance, config=self.config, direction=direction, cusps=self.cusps,
            occlusion=self.occlusion, retimes=self.retimes, unseen_blocked=self.unseen_blocked)
        return self.result

    def begin(self, max_time: Optional[float]) -> None:
        """The first plan, from the start cell, and the loop's state; without one the drive is over at once."""
        config = self.config
        p0 = self.grid.centre(self.start)
        first = self.replanner.last_stats
        plan = self.plan_initial()
        heading0 = 0.0
        carry = np.zeros((0, 2), dtype=np.int64)
        if plan.ok:
            _, tan, _ = plan.legs[0].traj.evaluate([0.0])
            heading0 = math.atan2(tan[0, 1], tan[0, 0])
            carry = self.sense(p0, heading0, 0.0)  # decided on in the loop's first pass
            if not self.pending:  # what the sensor sees at the start sets the first trajectory's speed
                leg0 = plan.legs[0]
                traj0, hz, _ = self.driven(leg0.path, 0.0, config.v_start, config.v_end, leg0.truncated)
                plan.legs[0] = replace(leg0, traj=traj0, horizon=hz)
        v_init = config.v0 if config.v_start is None else config.v_start
        self.event("initial" if plan.ok else "stop", 0.0, p0, heading0, v_init if plan.ok else 0.0, self.start, [],
                   first, plan)
        if not plan.ok:
            self.finish(False, plan.note, True, plan.route)
            return
        if max_time is None:
            max_time = 60.0 + 10.0 * plan.route.length_m / config.v0
        g = self.grid
        look_ahead = (config.v0 * config.v0 / (2 * config.decel_max) + config.v0 * self.sense_interval
                      + max(g.dx, g.dy))
        self.lp = _Loop(plan=plan, final_route=plan.route, p=p0, heading=heading0, carry=carry, max_time=max_time,
                        look_ahead=look_ahead, route_cells=np.asarray(plan.route.cells))

    def adopt(self, plan: _Plan) -> None:
        """Drive ``plan`` from now on, from the start of its first leg."""
        lp = self.lp
        lp.plan, lp.li, lp.t_traj, lp.t_offset = plan, 0, 0.0, lp.t_global
        lp.final_route = plan.route
        lp.route_cells, lp.route_k = np.asarray(plan.route.cells), 0

    def resume(self, leg: _Leg, s_path: float, tail: Trajectory, hz: float) -> _Leg:
        """Drive on along the same leg from its arc length s_path with the new trajectory ``tail`` (a retime)."""
        lp = self.lp
        lp.plan.legs[lp.li] = leg = replace(leg, traj=tail, offset=s_path, horizon=hz)
        lp.t_traj, lp.t_offset = 0.0, lp.t_global
        return leg

    def add_cusp(self, direction_from: int, reason: str) -> None:
        lp = self.lp
        self.cusps.append({"t": lp.t_global, "x": float(lp.p[0]), "y": float(lp.p[1]),
                           "heading": float(lp.state[2]),
                           "from": "forward" if direction_from > 0 else "reverse",
                           "event": len(self.events) - 1, "reason": reason})

    def at_rest(self, state) -> bool:
        return abs(float(state[3])) <= 2.0 * self.min_speed * (1 + 1e-9)

    def sense_and_decide(self) -> bool:
        """1. sense, 2. decide: whether to plan again now (a newly known obstacle on what is ahead, the end of
        a plan short of the goal drawing near, or a replan forced at the last stretch)."""
        lp = self.lp
        leg = lp.plan.legs[lp.li]
        new = self.sense(lp.p, lp.heading, lp.t_global)
        if len(lp.carry):
            new, lp.carry = np.vstack([lp.carry, new]), lp.carry[:0]
        lp.s_now = s_now = float(leg.traj.sample([lp.t_traj]).s[0])
        hit = self.blocks_ahead(new, leg, s_now)
        if not hit and not lp.force and lp.state is not None and leg.truncated and lp.li == len(lp.plan.legs) - 1 \
                and leg.path.length - (leg.offset + s_now) <= lp.look_ahead + max(self.grid.dx, self.grid.dy):
            lp.force, lp.extend = True, True  # the planned path ends ahead, short of the goal: plan the route on
        if hit or lp.force:
            lp.force = False
            return True
        return False

    def blocks_ahead(self, new: np.ndarray, leg: _Leg, s_now: float) -> bool:
        """Whether one of the newly known cells lies on the rest of the plan (the corridor of every leg still
        to drive) or on the route ahead."""
        if not len(new):
            return False
        lp = self.lp
        flat = new[:, 0] * self.grid.cols + new[:, 1]
        for j in range(lp.li, len(lp.plan.legs)):
            cells, last_s = lp.plan.legs[j].corridor
            if not len(cells):
                continue
            pos = np.minimum(np.searchsorted(cells, flat), len(cells) - 1)
            on = cells[pos] == flat
            if j == lp.li:
                on &= last_s[pos] >= leg.offset + s_now - 1e-9
            if on.any():
                return True
        if len(lp.route_cells):
            ahead = lp.route_cells[lp.route_k:]
            return bool(np.any((ahead[:, None, 0] == new[None, :, 0]) & (ahead[:, None, 1] == new[None, :, 1])))
        return False

    def replan(self) -> bool:
        """3. repair, 4. join: a new plan from where the car is. False when there is none to drive on at once:
        the drive is over, or the car braked to rest and planned again from there (the loop starts over)."""
        lp = self.lp
        leg = lp.plan.legs[lp.li]
        tic = time.perf_counter()
        stats, cells = self.apply_pending()
        if lp.state is None:  # not moved yet: plan again from the start, as at first
            hd, sp = lp.heading, float(leg.traj.sample([0.0]).speed[0])
            new_plan = self.plan_initial()
            new_plan.note = "before moving: " + new_plan.note
        else:
            hd, sp = self.heading_speed(lp.state)
            new_plan = self.plan_from(lp.state, 0 if self.at_rest(lp.state) else leg.direction)
        seconds = time.perf_counter() - tic
        if not new_plan.ok:
            # the goal is sealed off, or there is no way onto the new route: brake to a stop on the path
            self.event("stop", lp.t_global, lp.p, hd, sp, self.grid.cell(lp.p), cells, stats, new_plan, seconds)
            self.stop_or_plan_from_rest(leg, new_plan)
            return False
        self.event("extend" if lp.extend and not len(cells) else "replan", lp.t_global, lp.p, hd, sp,
                   new_plan.route.cells[0], cells, stats, new_plan, seconds)
        lp.extend = False
        self.adopt(new_plan)
        if lp.state is not None and self.at_rest(lp.state):
            lp.state[3] = 2.0 * self.min_speed * new_plan.legs[0].direction  # from rest, the way the plan starts
        return True

    def stop_or_plan_from_rest(self, leg: _Leg, failed: _Plan) -> None:
        """No new plan: brake to rest along the current leg; at rest, plan again from there (or back out the way
        the car came), else the drive stops with the reason."""
        if self.lp.state is None:
            self.finish(False, failed.note + "; the vehicle did not move", True, failed.route)
            return
        braked = self.brake_to_rest(leg, failed)
        if braked is None:  # braking is not possible: the drive is over
            return
        run, stopped, stop_note = braked
        if not failed.sealed and stopped and (run is None or run.ok or run.stopped):
            # at rest on the known path: plan again from rest (any direction, no braking distance)
            self.plan_from_rest(leg, failed, run, stop_note)
            return
        self.finish(False, failed.note + stop_note, stopped, failed.route)

    def brake_to_rest(self, leg: _Leg, failed: _Plan):
        """(last run or None, stopped, note) of braking along the leg; None when braking is not possible (the
        drive is then over)."""
        lp = self.lp
        state = lp.state
        try:
            bt, b0, b1 = self.brake_on(leg, lp.t_traj, state)
        except ValueError as exc:
            self.finish(False, f"{failed.note}; braking is not possible ({exc})", False, failed.route)
            return None
        if bt is None:  # at rest already
            run = None
            v_end = float(abs(state[3]))
            last_xy = (float(state[0]), float(state[1]))
        else:
            b1 = bt.duration if b1 is None else b1
            run = self.run(bt, np.asarray(state), b0, b1, leg.direction)
            self.record(lp.t_global - b0, run, first=False, direction=leg.direction)
            v_end = float(abs(run.state[-1, 3]))
            lp.t_global += float(run.t[-1]) - b0
            last_xy = (float(run.state[-1, 0]), float(run.state[-1, 1]))
        stopped = v_end <= 2 * self.min_speed
        stop_note = (f"; the vehicle braked to {v_end:.3g} m/s at ({last_xy[0]:.2f}, "
                     f"{last_xy[1]:.2f}), t = {lp.t_global:.2f} s")
        return run, stopped, stop_note

    def plan_from_rest(self, leg: _Leg, failed: _Plan, run, stop_note: str) -> None:
        """At rest after braking: sense, plan from rest (else back out the way the car came, once) and drive
        that plan; else the drive stops with the reason."""
        lp = self.lp
        lp.state = state = np.array(lp.state if run is None else run.state[-1], dtype=float)
        lp.p = p = state[:2].copy()
        tic = time.perf_counter()
        hd, _ = self.heading_speed(state)
        self.sense(p, hd, lp.t_global)  # what the car sees from where it came to rest
        rest_cells = np.array(self.pending, dtype=np.int64).reshape(-1, 2)
        rest_stats = self.apply_pending()[0] if len(rest_cells) else self.replanner.last_stats
        rest_plan = self.plan_from(state, 0)
        if not rest_plan.ok and not rest_plan.sealed and not leg.replan_at_end:
            rest_plan = self.retrace_plan(state, rest_plan)  # once: not back and forth
        if rest_plan.ok:
            rest_plan.note = f"from rest, after braking ({failed.note}): {rest_plan.note}"
            hd, _ = self.heading_speed(state)
            self.event("replan", lp.t_global, p, hd, 0.0, rest_plan.route.cells[0], rest_cells, rest_stats,
                       rest_plan, time.perf_counter() - tic)
            if rest_plan.legs[0].direction != leg.direction:  # at rest, it starts the other way
                self.add_cusp(leg.direction, rest_plan.note)
            self.adopt(rest_plan)
            state[3] = 2.0 * self.min_speed * rest_plan.legs[0].direction
            lp.heading = hd
            return
        stop_note += f"; from rest: {rest_plan.note}"
        if rest_plan.sealed:  # the goal turned out sealed off: that is the reason
            self.event("stop", lp.t_global, p, hd, 0.0, self.grid.cell(p), rest_cells, rest_stats, rest_plan,
                       time.perf_counter() - tic)
            self.finish(False, rest_plan.note + f"; the vehicle is at rest at ({p[0]:.2f}, "
                        f"{p[1]:.2f}), t = {lp.t_global:.2f} s", True, rest_plan.route)
            return
        self.finish(False, rest_plan.note + stop_note, True, rest_plan.route)

    def retime_if_seen_ahead(self) -> None:
        """5. the ground seen ahead has grown: plan the speed again on the same path, to a farther horizon."""
        lp = self.lp
        leg = lp.plan.legs[lp.li]
        if not (self.known_space and lp.state is not None and math.isfinite(leg.horizon)
                and leg.horizon - (leg.offset + lp.s_now) <= lp.look_ahead):
            return
        v_ref = float(leg.traj.sample([lp.t_traj]).speed[0])
        s_path = leg.offset + lp.s_now
        try:
            _, hz, _ = self.known_limits(leg.path, s_path, v_ref)
            if hz > leg.horizon + 0.25 * min(self.grid.dx, self.grid.dy):
                tail, hz, _ = self.driven(leg.path, s_path, v_ref, leg.v_end, leg.truncated)
            else:
                tail = None
        except ValueError:
            tail = None
        if tail is not None:
            self.retimes += 1
            self.resume(leg, s_path, tail, hz)

    def drive_stretch(self) -> bool:
        """6. drive the next ``sense_interval`` seconds of the leg (or to its end); False when the simulation
        failed (the drive is then over)."""
        lp = self.lp
        g = self.grid
        leg = lp.plan.legs[lp.li]
        t_end = min(lp.t_traj + self.sense_interval, leg.traj.duration)
        if leg.traj.duration - t_end < 1e-9 * (1 + leg.traj.duration):
            t_end = leg.traj.duration
        run = self.run(leg.traj, None if lp.state is None else np.asarray(lp.state), lp.t_traj, t_end, leg.direction)
        self.record(lp.t_offset, run, first=lp.state is None, direction=leg.direction)
        lp.last_run = run
        if run.stopped:  # the trajectory brought the car to rest (v_end = 0): its end, for what follows
            t_end = leg.traj.duration
        if not run.ok:
            last = np.asarray(run.state[-1])
            self.finish(False, f"the simulation stopped at t = {lp.t_offset + run.t[-1]:.2f} s: {run.message}",
                        bool(abs(last[3]) < 2 * self.min_speed), lp.final_route)
            return False
        lp.state = np.array(run.state[-1], dtype=float)
        lp.t_global = lp.t_offset + float(run.t[-1]) if run.stopped else lp.t_offset + t_end
        lp.t_traj = t_end
        lp.p = lp.state[:2].copy()
        lp.heading, _ = self.heading_speed(lp.state)
        if len(lp.route_cells):  # progress along the route: the nearest of the next route cells
            look = lp.route_cells[lp.route_k:lp.route_k + 64]
            cen = g.centres(look)
            lp.route_k += int(np.argmin(np.hypot(cen[:, 0] - lp.p[0], cen[:, 1] - lp.p[1])))
        return True

    def handle_end_of_leg(self) -> bool:
        """At the end of the leg's trajectory: wait for unseen ground, plan on, turn at a cusp or end the drive.
        False when the leg goes on."""
        lp = self.lp
        leg = lp.plan.legs[lp.li]
        if lp.t_traj < leg.traj.duration:
            return False
        last_leg = lp.li == len(lp.plan.legs) - 1
        if leg.stops_short:
            self.at_horizon(leg)
        elif (leg.truncated or leg.replan_at_end) and last_leg:
            lp.force, lp.extend = True, True  # at rest at the end of a plan short of the goal: plan the route on
            lp.state[3] = 2.0 * self.min_speed * leg.direction
        elif not last_leg:  # at rest at the end of a leg: a cusp, the car starts the other way
            nxt = lp.plan.legs[lp.li + 1]
            self.add_cusp(leg.direction, leg.reason)
            lp.state[3] = 2.0 * self.min_speed * nxt.direction
            lp.li, lp.t_traj, lp.t_offset = lp.li + 1, 0.0, lp.t_global
        else:
            self.end_of_plan()
        return True

    def at_horizon(self, leg: _Leg) -> None:
        """At rest before ground not yet seen: on when it has been seen since, else it counts as blocked."""
        lp = self.lp
        s_path = leg.offset + leg.traj.length
        lp.state[3] = 2.0 * self.min_speed * leg.direction
        _, hz, _ = self.known_limits(leg.path, s_path, None)
        if hz > leg.horizon + 0.25 * min(self.grid.dx, self.grid.dy):
            tail, hz, _ = self.driven(leg.path, s_path, 2.0 * self.min_speed, leg.v_end, leg.truncated)
            self.retimes += 1
            self.resume(leg, s_path, tail, hz)
            return
        lp.carry = self.unseen_ahead(leg)
        self.block_unseen(lp.carry)
        lp.force = bool(len(lp.carry))
        if not len(lp.carry):  # nothing unseen after all (numerical edge): drive on
            tail, hz, _ = self.driven(leg.path, s_path, 2.0 * self.min_speed, leg.v_end, leg.truncated)
            self.resume(leg, s_path, tail, hz)
        lp.state[3] = 2.0 * self.min_speed * leg.direction

    def end_of_plan(self) -> None:
        """The end of the plan's last leg: at the goal, or short of it (the drive is over either way)."""
        lp = self.lp
        g = self.grid
        p, goal = lp.p, self.goal
        end_cell = g.cell(p)
        if end_cell == goal or np.hypot(*(p - g.centre(goal))) <= 0.5 * max(g.dx, g.dy):
            self.finish(True, f"reached the goal {goal} at t = {lp.t_global:.2f} s after "
                              f"{sum(e.kind == 'replan' for e in self.events)} replans and {len(self.cusps)} "
                              f"reversal{'s' if len(self.cusps) != 1 else ''}",
                        bool(abs(lp.state[3]) < 2 * self.min_speed), lp.final_route)
        elif lp.last_run.stopped:
            self.finish(False, f"the car came to rest at {end_cell}, short of the goal {goal}", True,
                        lp.final_route)
        else:
            self.finish(False, f"the trajectory ended at {end_cell}, not at the goal {goal}", False, lp.final_route)

    def give_up_if_late(self) -> None:
        lp = self.lp
        if lp.t_global > lp.max_time:
            self.finish(False, f"gave up after {lp.t_global:.1f} s of driving (max_time {lp.max_time:.1f} s)",
                        False, lp.final_route)


def _dedupe(w: np.ndarray) -> np.ndarray:
    """Waypoints without consecutive near-duplicates (closer than 1e-6 m)."""
    if len(w) < 2:
        return w
    keep = np.r_[True, np.hypot(*np.diff(w, axis=0).T) > 1e-6]
    return w[keep]


def _positive(name, v, allow_none=False) -> Optional[float]:
    if v is None and allow_none:
        return None
    if isinstance(v, bool) or not isinstance(v, numbers.Real) or not (math.isfinite(v) and v > 0):
        raise OffroadError(f"drive.{name} = {v!r}: expected a finite number > 0")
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
    occlusion: bool = False,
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
    allow_reverse: bool = True,
    reverse_speed: float = 1.0,
    near_obstacle_speed: Optional[float] = None,
    known_space: bool = True,
    join_expansions: int = 20000,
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
        The local path planner (fillet radius = the car's minimum turning
        radius ``rho``, speeds, limits). ``v_start`` (the speed at the start,
        None = v0) must be None or at least ``min_speed``; ``v_end`` applies to
        the end of every trajectory (None leaves it free, 0 stops at the goal).
    field_of_view : float, optional
        Opening of the sensor in degrees, centred on the direction of travel (None: all round).
    occlusion : bool
        False (the default): the sensor sees every cell in range. True: it sees
        as a sensor does, a cell only when the line of sight to its centre
        crosses no obstacle of the true world (:func:`offroad.sensing.visible_window`).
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
    allow_reverse : bool
        Whether joins may back up (cusps); default True.
    reverse_speed : float
        Top speed in reverse [m/s] (and at most v0).
    near_obstacle_speed : float, optional
        Top speed within a cell of an obstacle sensed during the drive; default half of v0.
    known_space : bool
        The known-space speed rule (default True): never faster than the car
        can stop before ground its sensor has not seen.
    join_expansions : int
        Most nodes the state-space join search expands per replanning.

    Returns
    -------
    DriveResult
        ``.reached``, ``.reason``, ``.path_xy``, ``.direction``, ``.cusps``,
        ``.events`` (each replanning: time, cells changed, new route length,
        the join, timings), ``.final_route``, ``.violations`` (empty: the
        vehicle never entered a cell known to be blocked) and more;
        ``.summary()`` for JSON.
    """

    if not isinstance(terrain, Terrain):
        raise OffroadError(f"terrain must be an offroad.Terrain, got {type(terrain).__name__}")
    shape = terrain.shape
    start = checks.grid_cell(start, "start", shape)
    goal = checks.grid_cell(goal, "goal", shape)
    true_extra = np.asarray(true_obstacles)
    if true_extra.shape != shape:
        raise OffroadError(f"true_obstacles must have the terrain's shape {shape}, got {true_extra.shape}")
    true_extra = true_extra.astype(bool)
    sensor_range = _positive("sensor_range", sensor_range)
    fov = None
    if field_of_view is not None:
        f = _positive("field_of_view", field_of_view)
        if f > 360:
            raise OffroadError(f"drive.field_of_view = {field_of_view!r}: expected at most 360 degrees")
        fov = math.radians(f)
    for name, flag in (("occlusion", occlusion), ("allow_reverse", allow_reverse), ("known_space", known_space)):
        if not isinstance(flag, (bool, np.bool_)):
            raise OffroadError(f"drive.{name} = {flag!r}: expected True or False")
    sense_interval = _positive("sense_interval", sense_interval)
    if max_time is not None and (isinstance(max_time, bool) or not isinstance(max_time, numbers.Real)
                                 or not max_time > 0):  # NaN fails too
        raise OffroadError(f"drive.max_time = {max_time!r}: expected None or a number > 0 [s] (inf: no limit)")
    output_dt = _positive("output_dt", output_dt)
    min_speed = _positive("min_speed", min_speed)
    reverse_speed = _positive("reverse_speed", reverse_speed)
    if isinstance(join_expansions, bool) or not isinstance(join_expansions, numbers.Integral) or join_expansions < 1:
        raise OffroadError(f"drive.join_expansions = {join_expansions!r}: expected an integer >= 1")
    limit = checks.slope_limit(slope_limit)
    config = TPSMConfig() if config is None else config
    if not isinstance(config, TPSMConfig):
        raise OffroadError(f"drive.config = a {type(config).__name__}: expected an offroad.TPSMConfig")
    if config.v_start is not None and config.v_start < min_speed:
        raise OffroadError(f"drive.config.v_start = {config.v_start}: expected None or at least min_speed = {min_speed} "
                           "m/s (the car model cannot start from rest: its control law is singular at v = 0)")
    near_obstacle_speed = (0.5 * config.v0 if near_obstacle_speed is None
                           else _positive("near_obstacle_speed", near_obstacle_speed))
    if reverse_speed <= 2 * min_speed or near_obstacle_speed <= 2 * min_speed:
        name, v = (("reverse_speed", reverse_speed) if reverse_speed <= 2 * min_speed
                   else ("near_obstacle_speed", near_obstacle_speed))
        raise OffroadError(f"drive.{name} = {v}: expected more than 2 min_speed = {2 * min_speed} m/s "
                           "(reverse_speed and near_obstacle_speed both)")
    vehicle = VehicleParams() if vehicle is None else vehicle
    dx, dy = terrain.cell_size
    clearance = 0.01 * min(dx, dy) if clearance is None else _positive("clearance", clearance)
    if clearance >= 0.5 * min(dx, dy):
        raise OffroadError(f"drive.clearance = {clearance}: expected under half a cell ({0.5 * min(dx, dy)} m)")
    if terrain.obstacles[start] != 0 or true_extra[start]:
        raise OffroadError(f"start {start} is an obstacle cell (in the map or in the true world)")
    if terrain.obstacles[goal] != 0:
        raise OffroadError(f"goal {goal} is an obstacle cell of the map; choose a free cell")
    surface = terrain_surface(terrain) if surface is None else surface

    d = _Drive(terrain, start, goal, (terrain.obstacles != 0) | true_extra, sensor_range, fov, limit, config, weights,
               method, max_fraction, vehicle, gains, control_rate, limits, surface, shortcut, clearance,
               sense_interval, output_dt, rtol, atol, min_speed, bool(occlusion), bool(allow_reverse), reverse_speed,
               near_obstacle_speed, bool(known_space), int(join_expansions), field_of_view)
    d.begin(max_time)  # the first plan (without one the drive is over at once)
    while d.result is None:
        if d.sense_and_decide():  # 1. sense, 2. decide
            if not d.replan():  # 3. repair, 4. join; none to drive on: over, or planned again from rest
                continue
        else:
            d.retime_if_seen_ahead()  # 5. speed that respects what is known
        if d.drive_stretch() and not d.handle_end_of_leg():  # 6. drive a stretch
            d.give_up_if_late()
    return d.result
