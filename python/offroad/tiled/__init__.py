"""Tiled solves for grids too large for one machine's memory: :func:`solve_tiled` computes the whole-grid value
function tile by tile (Dask or this process), reading the DEM window by window and writing the values and
policy to a Zarr store; routes read only the tiles they cross."""
from .layout import TileLayout
from .solve import BYTES_PER_TILE_CELL, TiledSolution, solve_tiled, tile_memory_bytes
from .source import ArraySource, RasterSource, as_source
from .store import TileStore

__all__ = ["ArraySource", "BYTES_PER_TILE_CELL", "RasterSource", "TileLayout", "TileStore", "TiledSolution",
           "as_source", "solve_tiled", "tile_memory_bytes"]
