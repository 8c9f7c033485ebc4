"""Terrains: the elevation grid with its frame, georeference and obstacles, and the readers that make one.

:mod:`.model` (the :class:`Terrain`, obstacle codes, resampling), :mod:`.crs`
(coordinate reference systems), :mod:`.raster` (GeoTIFF / ASCII DEMs and land
cover), :mod:`.lidar` (LAS / LAZ point clouds gridded into a DEM) and
:mod:`.load` (:func:`load_terrain`, which picks the reader).
"""
from ..base.errors import OffroadWarning
from .crs import geodesic_cell_size
from .lidar import ASPRS_CLASSES, grid_lidar, lidar_info
from .load import load_terrain
from .model import NLCD_OBSTACLES, OBSTACLE_CODES, OBSTACLE_REASONS, Terrain, horn_gradient
from .raster import EARTH_ELEVATION_RANGE_M

__all__ = [
    "ASPRS_CLASSES",
    "EARTH_ELEVATION_RANGE_M",
    "NLCD_OBSTACLES",
    "OBSTACLE_CODES",
    "OBSTACLE_REASONS",
    "OffroadWarning",
    "Terrain",
    "geodesic_cell_size",
    "grid_lidar",
    "horn_gradient",
    "lidar_info",
    "load_terrain",
]
