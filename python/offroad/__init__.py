"""offroad: data-driven route planning, path planning and control for off-road driving.

The global route planner of Rastgoftar, Zhang and Atkins (ACC 2018): value
iteration over an 8-connected grid built from a DEM, with obstacles, a slope
limit set by the weather and a cost that mixes slope and distance; the
terrain surfaces z = f(x, y), with first and second derivatives, that the
vehicle model drives on (:class:`Surface`); and online replanning, where
obstacles sensed while driving are repaired into the value function
(:class:`Replanner`, :func:`drive`).

The package is layered, and data flows one way (``tests/python/test_architecture.py``
checks it): :mod:`.base` (errors, constants, checks, limits, grid frames) ->
:mod:`.terrain` and :mod:`.weather` (ingestion) -> :mod:`.planning` ->
:mod:`.local_path` -> :mod:`.control` and :mod:`.vehicles` (profiles) -> :mod:`.replanning` -> :mod:`.output`
(files, figures, report) -> :mod:`.tiled` (tiled solves of grids too large for memory) -> :mod:`.sweeps`
(trafficability sweeps, on Dask) -> :mod:`.app`
(command line, studies, demo). A module
imports only from its own layer or the layers before it.
"""
from ._core import Surface, __version__, eigen_version, set_kernels, simd_level, simd_supported, sundials_version
from .base.constants import DRY_SLOPE_LIMIT, WET_SLOPE_LIMIT
from .base.errors import OffroadError, OffroadWarning
from .base.limits import limits
from .terrain import NLCD_OBSTACLES, OBSTACLE_CODES, OBSTACLE_REASONS, Terrain, grid_lidar, lidar_info, load_terrain
from .weather import Condition, WeatherDataMissing, WeatherRecord, WeatherRules, load_weather
from . import planning
from .planning import GridSolution, Route, allowed_moves, cost_weights, plan_route, solve_grid
from . import local_path
from .local_path import TPSMConfig, Trajectory, plan_local_path, route_waypoints, trajectory_from_route
from . import control
from .control import ActuatorLimits, SimulationResult, VehicleParams, simulate
from . import vehicles
from .vehicles import Vehicle, example_vehicles, load_vehicles
from . import replanning
from .replanning import DriveResult, RepairStats, ReplanEvent, Replanner, drive
from .output import plots
from . import tiled
from .tiled import TiledSolution, solve_tiled
from . import sweeps
from .sweeps import SweepResult, load_spec, sweep

__all__ = [
    "ActuatorLimits",
    "DriveResult",
    "RepairStats",
    "ReplanEvent",
    "Replanner",
    "drive",
    "SweepResult",
    "load_spec",
    "sweep",
    "sweeps",
    "TiledSolution",
    "solve_tiled",
    "tiled",
    "replanning",
    "SimulationResult",
    "VehicleParams",
    "simulate",
    "Vehicle",
    "example_vehicles",
    "load_vehicles",
    "vehicles",
    "Condition",
    "DRY_SLOPE_LIMIT",
    "NLCD_OBSTACLES",
    "OBSTACLE_CODES",
    "OBSTACLE_REASONS",
    "OffroadWarning",
    "TPSMConfig",
    "Terrain",
    "Trajectory",
    "WeatherDataMissing",
    "WeatherRecord",
    "WeatherRules",
    "grid_lidar",
    "lidar_info",
    "limits",
    "load_terrain",
    "load_weather",
    "WET_SLOPE_LIMIT",
    "GridSolution",
    "OffroadError",
    "Route",
    "Surface",
    "__version__",
    "allowed_moves",
    "cost_weights",
    "eigen_version",
    "plan_local_path",
    "plan_route",
    "route_waypoints",
    "set_kernels",
    "simd_level",
    "simd_supported",
    "solve_grid",
    "sundials_version",
    "trajectory_from_route",
]
