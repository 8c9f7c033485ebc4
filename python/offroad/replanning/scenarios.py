"""A suite of replanning scenarios: what the map does not show, laid across the route.

Each builder returns an :class:`offroad.replanning.Scenario` (``scenario.drive()``
runs :func:`offroad.drive` on it). The synthetic ones share one setting:

- an 80 x 80 m grid of 1 m cells, a gentle slope rising 3 % to the north with
  low undulations (the steepest move about 0.053, well inside the dry limit
  0.121), no obstacle on the map;
- the start :data:`START` (row 74, col 30: 5 m from the south edge), the goal
  :data:`GOAL` 60 m north of it (row 14, col 30), so that the prior route is
  the straight line between them;
- a sensor of 8 m all round, ``TPSMConfig(v0=2.0, rho=3.0)``, the dry slope limit;
- the hidden obstacles in ``true_obstacles`` and, by name, in ``obstacles``.

``real_dem`` puts fallen trees across a route of the embedded LiDAR DEM.
:data:`SCENARIOS` maps each name to its builder and :func:`suite` builds
them all; :func:`full_knowledge` is the route the planner would take if it
knew the true world from the start (the benchmark a drive is compared with).
Each scenario also carries ``scenario.name``.
"""
from __future__ import annotations

import math
from typing import Callable, Dict, Tuple

import numpy as np

from ..base.constants import DRY_SLOPE_LIMIT
from ..base.errors import OffroadError
from ..base.frame import GridFrame
from ..data import embedded_dem_path
from ..local_path import TPSMConfig
from ..terrain.load import load_terrain
from ..terrain.model import Terrain
from .geometry import disc_mask, line_mask
from .replanner import Replanner
from .scenario import Scenario

__all__ = [
    "CONFIG",
    "GOAL",
    "SCENARIOS",
    "SENSOR_RANGE",
    "SHAPE",
    "START",
    "full_knowledge",
    "prior_route",
    "reachable_with_full_knowledge",
    "suite",
    "synthetic_terrain",
]

#: The synthetic grid: 80 x 80 cells of 1 m.
SHAPE: Tuple[int, int] = (80, 80)
#: Start and goal of the synthetic scenarios (row, col): 5 m from the south edge, and 60 m north of it.
START: Tuple[int, int] = (74, 30)
GOAL: Tuple[int, int] = (14, 30)
#: The sensor's range [m] and the local planner of every scenario.
SENSOR_RANGE = 8.0
CONFIG = TPSMConfig(v0=2.0, rho=3.0)
#: The wall rows of the wall scenarios: 30 m north of the start.
WALL_ROW = 44


def synthetic_terrain() -> Terrain:
    """The 80 x 80 m terrain of 1 m cells: a 3 % slope up to the north and low undulations, no obstacles."""
    rows, cols = SHAPE
    r, c = np.mgrid[:rows, :cols].astype(float)
    _, y = GridFrame.metric(SHAPE, (1.0, 1.0)).xy(r, c)  # metres north of the south row
    z = 100.0 + 0.03 * y + 0.25 * np.sin(c / 9.0) * np.cos(r / 11.0)
    return Terrain(z, (1.0, 1.0), source="offroad.scenarios synthetic slope")


def _scenario(name: str, obstacles: Dict[str, np.ndarray], description: str, *, terrain=None, start=START,
              goal=GOAL) -> Scenario:
    terrain = synthetic_terrain() if terrain is None else terrain
    true = np.zeros(terrain.shape, dtype=bool)
    for m in obstacles.values():
        true |= m
    if true[start] or true[goal]:  # a builder's mistake, not a scenario
        raise OffroadError(f"scenario {name!r}: the start {start} or the goal {goal} is a hidden obstacle")
    sc = Scenario(terrain=terrain, start=tuple(start), goal=tuple(goal), true_obstacles=true,
                  sensor_range=SENSOR_RANGE, slope_limit=DRY_SLOPE_LIMIT, config=CONFIG,
                  obstacles={k: v.copy() for k, v in obstacles.items()}, description=description)
    sc.name = name
    return sc


def _empty() -> np.ndarray:
    return np.zeros(SHAPE, dtype=bool)


def _wall_with_gap(c0: int, c1: int, row: int = WALL_ROW) -> np.ndarray:
    """A 1-cell wall across the whole map at ``row`` with a gap over cols c0..c1."""
    m = _empty()
    m[row, :] = True
    m[row, c0:c1 + 1] = False
    return m


def _wall_scenario(name: str, c0: int, c1: int, where: str) -> Callable[[], Scenario]:
    def build() -> Scenario:
        width = c1 - c0 + 1
        return _scenario(name, {"wall": _wall_with_gap(c0, c1)},
                         f"A wall across the whole map 30 m north of the start (row {WALL_ROW}), with a gap of "
                         f"{width} cells {where} (cols {c0} to {c1}); the prior route (col {START[1]}) runs into it.")

    build.__name__ = name
    build.__doc__ = f"The wall scenario {name!r}: a gap of {c1 - c0 + 1} cells {where}."
    return build


def u_trap() -> Scenario:
    """A U open to the south (towards the start), 23 m wide inside and 20 m deep, on the route."""
    m = _empty()
    top, bottom, left, right = 32, 52, 18, 42
    m[top, left:right + 1] = True
    m[top:bottom + 1, left] = True
    m[top:bottom + 1, right] = True
    return _scenario("u_trap", {"U": m},
                     f"A U-shaped trap open towards the start: its closed end at row {top} (cols {left} to {right}), "
                     f"its arms down to row {bottom}; the prior route runs into it and the car must turn round "
                     "inside it (23 m wide: room to turn) and go round.")


#: The blind corridor's interior (rows, cols), its width in cells.
CORRIDOR_ROWS, CORRIDOR_COLS = (45, 60), (29, 31)


def blind_corridor() -> Scenario:
    """A dead-end corridor 3 cells (3 m) wide and 16 m long on the route: the car must back out of it.

    The corridor is open to the south; its walls (cols 28 and 32) and its end
    (row 44) are hidden. The sensor sees the end 8 m ahead, when the car is
    already 8 m inside; a 3 m turning radius needs 6 m to turn, so the way
    out is in reverse. ``scenario.corridor`` is the interior's mask.
    """
    (r0, r1), (c0, c1) = CORRIDOR_ROWS, CORRIDOR_COLS
    walls, end = _empty(), _empty()
    walls[r0:r1 + 1, c0 - 1] = True
    walls[r0:r1 + 1, c1 + 1] = True
    end[r0 - 1, c0 - 1:c1 + 2] = True
    sc = _scenario("blind_corridor", {"corridor walls": walls, "dead end": end},
                   f"A blind corridor on the route: {c1 - c0 + 1} cells (3 m) wide inside, open to the south at row "
                   f"{r1}, closed at row {r0 - 1}, 16 m long; none of it on the map. The sensor (8 m) sees the end "
                   "when the car is 8 m inside, too narrow to turn with a 3 m radius: the car must back out.")
    interior = _empty()
    interior[r0:r1 + 1, c0:c1 + 1] = True
    sc.corridor = interior
    return sc


def zigzag_walls() -> Scenario:
    """Three walls from alternate sides of the map: the way through zig-zags."""
    a, b, c = _empty(), _empty(), _empty()
    a[60, :46] = True  # from the west edge: the way is east of col 45
    b[46, 15:] = True  # from the east edge: the way is west of col 15
    c[32, :46] = True
    return _scenario("zigzag_walls", {"south wall": a, "middle wall": b, "north wall": c},
                     "Three walls across the route from alternate sides: row 60 from the west edge to col 45, row 46 "
                     "from col 15 to the east edge, row 32 from the west edge to col 45; the way zig-zags east, west "
                     "and east again.")


def diagonal_wall() -> Scenario:
    """A 2-cell-wide wall at about 30 degrees across the route, open at both ends."""
    m = line_mask(SHAPE, (58, 6), (30, 58), width=2)
    return _scenario("diagonal_wall", {"diagonal wall": m},
                     "A diagonal wall, 2 cells wide, from (58, 6) to (30, 58), across the route; it can be passed "
                     "round either end.")


#: The seeds of the random obstacle fields.
RANDOM_SEEDS = (11, 15, 18)


def _random_field(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    m = _empty()
    for _ in range(24):  # boulders and ponds
        r, c, rad = rng.integers(22, 67), rng.integers(4, 76), rng.uniform(0.8, 2.6)
        m |= disc_mask(SHAPE, (r, c), rad)
    for _ in range(8):  # fallen trees: 2-cell-wide lines 5 to 10 m long
        r, c = rng.integers(24, 65), rng.integers(6, 74)
        ang, half = rng.uniform(0, math.pi), rng.uniform(2.5, 5.0)
        a = (r - half * math.sin(ang), c - half * math.cos(ang))
        b = (r + half * math.sin(ang), c + half * math.cos(ang))
        m |= line_mask(SHAPE, a, b, width=2)
    for cell in (START, GOAL):  # keep 3 m round the start and the goal clear
        m &= ~disc_mask(SHAPE, cell, 3)
    return m


def _random_scenario(k: int) -> Callable[[], Scenario]:
    seed = RANDOM_SEEDS[k]
    name = f"random_field_{k + 1}"

    def build() -> Scenario:
        return _scenario(name, {"obstacle field": _random_field(seed)},
                         f"A random obstacle field (seed {seed}): 24 boulders and ponds of radius 0.8 to 2.6 m and 8 "
                         "fallen trees (2 cells wide, 5 to 10 m long) between rows 22 and 66, none of them on the map.")

    build.__name__ = name
    build.__doc__ = f"Random obstacle field number {k + 1} (seed {seed})."
    return build


def sealed_goal() -> Scenario:
    """A closed fence round the goal: no route exists even with full knowledge."""
    m = _empty()
    r0, r1, c0, c1 = GOAL[0] - 6, GOAL[0] + 6, GOAL[1] - 6, GOAL[1] + 6
    m[r0, c0:c1 + 1] = m[r1, c0:c1 + 1] = True
    m[r0:r1 + 1, c0] = m[r0:r1 + 1, c1] = True
    return _scenario("sealed_goal", {"fence": m},
                     f"A closed fence (a 13 x 13 m square, rows {r0} to {r1}, cols {c0} to {c1}) round the goal: the "
                     "goal cannot be reached, even knowing everything; the car must find out and stop.")


#: The real-DEM scenario: start and goal (row, col) on the embedded DEM, 64 m apart.
DEM_START: Tuple[int, int] = (245, 245)
DEM_GOAL: Tuple[int, int] = (200, 200)


def real_dem(terrain=None) -> Scenario:
    """Fallen trees across a 65 m route of the embedded Minnesota LiDAR DEM (1 m cells).

    From (245, 245) to (200, 200), north-west across the middle of the tile,
    on ground the dry slope limit allows (the prior route's steepest move is
    6.2 deg). Two fallen trees, 2 cells wide and 15 to 17 m long, lie across
    the route; none of them is on the map.
    """
    terrain = load_terrain(embedded_dem_path()) if terrain is None else terrain
    if not isinstance(terrain, Terrain) or terrain.shape != (400, 400) or tuple(terrain.cell_size) != (1.0, 1.0):
        got = (f"a terrain of {terrain.shape} cells of {tuple(terrain.cell_size)} m" if isinstance(terrain, Terrain)
               else repr(terrain))
        raise OffroadError(f"real_dem is laid out on the embedded 400 x 400 DEM of 1 m cells (an offroad.Terrain); "
                           f"got {got}"[:300])
    shape = terrain.shape
    trees = {
        "fallen tree 1": line_mask(shape, (225, 236), (237, 224), width=2),
        "fallen tree 2": line_mask(shape, (207, 218), (218, 207), width=2),
    }
    return _scenario("real_dem", trees,
                     f"The embedded LiDAR DEM (1 m), from {DEM_START} to {DEM_GOAL} (64 m north-west, dry): two "
                     "fallen trees, 2 cells wide and 15 to 17 m long, across the route, not on the map.",
                     terrain=terrain, start=DEM_START, goal=DEM_GOAL)


#: name -> builder (no arguments) of every scenario of the suite.
SCENARIOS: Dict[str, Callable[[], Scenario]] = {
    "wall_gap_left_edge": _wall_scenario("wall_gap_left_edge", 0, 3, "at the left (west) map edge"),
    "wall_gap_right_edge": _wall_scenario("wall_gap_right_edge", 76, 79, "at the right (east) map edge"),
    "wall_gap_middle": _wall_scenario("wall_gap_middle", 38, 41, "in the middle of the map"),
    "wall_gap_off_centre": _wall_scenario("wall_gap_off_centre", 14, 17, "off-centre, west of the route"),
    "wall_gap_3": _wall_scenario("wall_gap_3", 45, 47, "east of the route"),
    "wall_gap_5": _wall_scenario("wall_gap_5", 54, 58, "east of the route"),
    "u_trap": u_trap,
    "blind_corridor": blind_corridor,
    "zigzag_walls": zigzag_walls,
    "diagonal_wall": diagonal_wall,
    "random_field_1": _random_scenario(0),
    "random_field_2": _random_scenario(1),
    "random_field_3": _random_scenario(2),
    "sealed_goal": sealed_goal,
    "real_dem": real_dem,
}


def suite() -> Dict[str, Scenario]:
    """Every scenario of :data:`SCENARIOS`, built (name -> Scenario, in order)."""
    return {name: build() for name, build in SCENARIOS.items()}


def _replanner(scenario: Scenario, weights, method) -> Replanner:
    """The planner :func:`offroad.drive` starts with: the prior map, the weights resolved on it."""
    return Replanner(scenario.terrain, scenario.goal, slope_limit=scenario.slope_limit, weights=weights,
                     method=method)


def prior_route(scenario: Scenario, weights="paper", method: str = "value_iteration"):
    """The route on the prior map (what the car sets out on): :class:`offroad.Route`."""
    return _replanner(scenario, weights, method).route(scenario.start)


def full_knowledge(scenario: Scenario, weights="paper", method: str = "value_iteration"):
    """The route from the start if the planner knew the true world: :class:`offroad.Route`.

    The true map is the terrain's obstacles plus ``true_obstacles``, under the
    scenario's slope limit. The cost weights are those :func:`offroad.drive`
    freezes: resolved on the prior map (a :class:`Replanner` on it, as the
    drive builds), then the hidden cells are blocked in that planner, so the
    values equal a full solve on the true map with those weights. ``weights``
    and ``method`` are the drive's (default ``'paper'``, ``'value_iteration'``).
    """
    rp = _replanner(scenario, weights, method)
    hidden = np.asarray(scenario.true_obstacles, dtype=bool) & (scenario.terrain.obstacles == 0)
    if hidden.any():
        rp.block(hidden, "user")
    return rp.route(scenario.start)


def reachable_with_full_knowledge(scenario: Scenario, weights="paper", method: str = "value_iteration") -> bool:
    """Whether the goal can be reached at all in the true world (:func:`full_knowledge` finds a route)."""
    return bool(full_knowledge(scenario, weights, method).reachable)
