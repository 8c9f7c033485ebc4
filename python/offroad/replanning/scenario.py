"""A replanning scenario (terrain, hidden obstacles, sensor, vehicle) and the one on the embedded DEM."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Dict, Optional, Tuple

import numpy as np

from ..base.constants import DRY_SLOPE_LIMIT
from ..base.errors import OffroadError
from ..data import LIDAR_GOALS, LIDAR_START, embedded_dem_path
from ..local_path import TPSMConfig
from ..terrain.load import load_terrain
from .drive import drive
from .geometry import disc_mask, line_mask
from .result import DriveResult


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

    if terrain is None:
        terrain = load_terrain(embedded_dem_path())
    if terrain.shape != (400, 400):
        raise OffroadError(f"demo_scenario is laid out on the embedded 400 x 400 DEM; got a terrain of {terrain.shape}")
    shape = terrain.shape
    fence = line_mask(shape, (0, 379), (45, 379), width=1)
    gates = {"north gate": (1, 3), "track gate": (8, 13)}
    for r0, r1 in gates.values():
        fence[r0:r1 + 1, 379] = False
    gate = np.zeros(shape, dtype=bool)
    gate[8:14, 379] = True
    obstacles = {
        "fallen tree line": line_mask(shape, (24, 338), (38, 349), width=2),
        "pond": disc_mask(shape, (27, 362), 4.5),
        "closed corridor": gate,
    }
    start, goal = LIDAR_START, LIDAR_GOALS["red"]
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
