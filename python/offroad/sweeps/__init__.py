"""Trafficability sweeps: many sites, vehicles and days, on one machine or a Dask cluster.

:func:`sweep` reads a spec (:mod:`.spec`: the terrain, the sites, the routes, the weather and its dates, the
vehicles), decides each vehicle's condition on each day from the weather, and runs one solve per (vehicle,
condition, goal) as a task (:mod:`.tasks`): serially, on a ``LocalCluster`` of processes, or on a running
scheduler. Each worker loads the terrain once; only route rows travel back. :class:`SweepResult` expands them
to one row per date, vehicle, start and goal and writes the files (:mod:`.outputs`).
"""
from .outputs import ACCESS_FIELDS, SWEEP_FILES, write_sweep, write_sweep_files
from .result import SweepResult
from .run import decide_days, local_cluster, plan_jobs, sweep
from .sites import Site, read_sites
from .spec import SweepSpec, TerrainSource, Vehicle, WeatherSpan, load_spec
from .tasks import DRIVE_FIELDS, ROUTE_FIELDS, SolveJob, cache_info, clear_cache, preview, solve_job

__all__ = ["ACCESS_FIELDS", "DRIVE_FIELDS", "ROUTE_FIELDS", "SWEEP_FILES", "Site", "SolveJob",
           "SweepResult", "SweepSpec", "TerrainSource", "Vehicle", "WeatherSpan", "cache_info", "clear_cache",
           "decide_days", "load_spec", "local_cluster", "plan_jobs", "preview", "read_sites", "solve_job", "sweep",
           "write_sweep", "write_sweep_files"]
