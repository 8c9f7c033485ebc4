"""What a drive returns: its events (:class:`ReplanEvent`) and the whole run (:class:`DriveResult`)."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, List, Optional, Tuple

import numpy as np

from ..local_path import TPSMConfig, Trajectory
from .replanner import RepairStats, Replanner


@dataclass
class ReplanEvent:
    """One (re)planning of :func:`drive`.

    Attributes
    ----------
    index : int
    kind : str
        ``'initial'`` (the plan on the prior map), ``'replan'`` (newly sensed
        obstacles on the plan), ``'extend'`` (the planned path ends ahead,
        short of the goal: the route is planned on) or ``'stop'`` (no route
        any more, or no way onto it: the vehicle brakes).
    t : float
        Time of the event [s].
    position : (x, y)
        The vehicle's reference point [m] (terrain metric frame).
    heading : float
        Direction of its horizontal velocity [rad], from +x towards +y.
    speed : float
        Its horizontal speed [m/s].
    cell : (row, col)
        Where the new route starts (the car's cell when it was planned).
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
        How the new plan joins the current motion (the state-space path, its cusps), or why it could not.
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
    #: The plan's legs as (trajectory, direction): +1 forward, -1 reverse, a cusp between two.
    legs: List[Tuple[Any, int]] = field(default_factory=list)
    #: Why each cusp of the plan was needed (one per cusp).
    cusp_reasons: List[str] = field(default_factory=list)
    #: The state-space join search's figures (None for the initial plan).
    join: Optional[dict] = None
    #: Wall-clock time of the event: repair, join search and trajectories [s].
    seconds: float = 0.0

    def to_dict(self) -> dict:
        """The event's figures (no arrays, no trajectory) as a JSON-ready dict."""
        return {
            "index": self.index, "kind": self.kind, "t": self.t, "position": list(self.position),
            "heading": self.heading, "speed": self.speed, "cell": list(self.cell),
            "cells_changed": self.cells_changed, "repair": self.repair.to_dict(), "solve_seconds": self.solve_seconds,
            "route_reachable": bool(self.route.reachable), "route_length_m": self.route_length_m,
            "route_reason": self.route.reason, "note": self.note, "seconds": self.seconds,
            "directions": [int(d) for _, d in self.legs], "cusp_reasons": list(self.cusp_reasons),
            "join": self.join,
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
    #: Times the speed profile was planned again on the same path as the known ground grew.
    retimes: int = 0
    #: (rows, cols) bool: cells the car stopped before without the sensor ever seeing them (hidden behind
    #: the corner between two obstacles even from next to them), then treated as obstacles.
    unseen_blocked: Optional[np.ndarray] = None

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
            "occlusion": self.occlusion, "reversals": self.reversals, "reverse_length_m": self.reverse_length_m,
            "retimes": self.retimes, "cusps": [dict(c) for c in self.cusps],
            "unseen_blocked_cells": int(self.unseen_blocked.sum()) if self.unseen_blocked is not None else 0,
            "events": [e.to_dict() for e in self.events],
        }

    def __repr__(self) -> str:
        return (f"<DriveResult {'reached' if self.reached else 'NOT reached'} in {self.duration:.1f} s, "
                f"{self.replans} replans, {self.reversals} reversals, {len(self.violations)} violations: "
                f"{self.reason}>")
