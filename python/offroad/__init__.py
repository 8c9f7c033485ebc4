"""offroad: data-driven route planning, path planning and control for off-road driving.

The global route planner of Rastgoftar, Zhang and Atkins (ACC 2018): value
iteration over an 8-connected grid built from a DEM, with obstacles, a slope
limit set by the weather and a cost that mixes slope and distance; the
terrain surfaces z = f(x, y), with first and second derivatives, that the
vehicle model drives on (:class:`Surface`); and online replanning, where
obstacles sensed while driving are repaired into the value function
(:class:`Replanner`, :func:`drive`).
"""
from ._core import OffroadError, Surface, __version__, eigen_version, sundials_version
from . import control, plots
from .control import ActuatorLimits, SimulationResult, VehicleParams, simulate
from .lidar import grid_lidar, lidar_info
from .local_path import TPSMConfig, Trajectory, plan_local_path, route_waypoints, trajectory_from_route
from . import replanning
from .replanning import DriveResult, RepairStats, ReplanEvent, Replanner, drive
from .planning import (
    DRY_SLOPE_LIMIT,
    WET_SLOPE_LIMIT,
    GridSolution,
    Route,
    cost_weights,
    plan_route,
    solve_grid,
)
from ._limits import limits
from .weather import Condition, WeatherDataMissing, WeatherRecord, WeatherRules, load_weather
from .terrain import NLCD_OBSTACLES, OBSTACLE_CODES, OBSTACLE_REASONS, OffroadWarning, Terrain, load_terrain

__all__ = [
    "ActuatorLimits",
    "DriveResult",
    "RepairStats",
    "ReplanEvent",
    "Replanner",
    "drive",
    "replanning",
    "SimulationResult",
    "VehicleParams",
    "simulate",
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
    "cost_weights",
    "eigen_version",
    "plan_local_path",
    "plan_route",
    "route_waypoints",
    "solve_grid",
    "sundials_version",
    "trajectory_from_route",
]
