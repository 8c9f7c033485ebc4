"""The values and policy of a tiled solve, tile by tile, in a Zarr store (one chunk per tile): written by the
workers as each tile is solved, read back window by window. The store is a directory; for workers on other
machines, one they can all write (a shared file system)."""
from __future__ import annotations

import os
from pathlib import Path
from typing import Dict, Tuple

import numpy as np

from ..base.errors import OffroadError
from ..base.text import show
from .layout import Tile, TileLayout

__all__ = ["TileStore"]

_OPEN: Dict[Tuple[str, int], object] = {}  # per process: the store's arrays, opened once


class TileStore:
    """A Zarr group at ``path`` with ``values`` (float64, +inf where no goal is reached) and ``policy``
    (uint8 actions) arrays, chunked by tile. Picklable: each process opens it once."""

    def __init__(self, path, layout: TileLayout):
        self.path = str(path)
        self.layout = layout

    @classmethod
    def create(cls, path, layout: TileLayout, attrs: dict) -> "TileStore":
        import zarr

        p = Path(path)
        if p.exists() and not p.is_dir():
            raise OffroadError(f"{show(p)}: the store must be a directory, and this is a file (give a new path)")
        if p.exists() and any(p.iterdir()):
            raise OffroadError(f"{show(p)}: the store directory exists and is not empty; a tiled solve writes a "
                               "new store (give a new path, or remove it)")
        g = zarr.open_group(str(p), mode="w")
        shape, chunks = (layout.rows, layout.cols), (layout.tile, layout.tile)
        # values uncompressed: float64 costs that barely compress (by a quarter) took twice as long to write
        # and read compressed (8 MB tiles, Blosc lz4 or zstd); the policy compresses well
        if int(zarr.__version__.split(".")[0]) >= 3:
            g.create_array("values", shape=shape, chunks=chunks, dtype="float64", fill_value=np.inf, compressors=None)
            g.create_array("policy", shape=shape, chunks=chunks, dtype="uint8", fill_value=0)
        else:  # zarr 2 (Python < 3.11)
            g.create_dataset("values", shape=shape, chunks=chunks, dtype="float64", fill_value=np.inf, compressor=None)
            g.create_dataset("policy", shape=shape, chunks=chunks, dtype="uint8", fill_value=0)
        g.attrs.update(attrs)
        return cls(p, layout)

    def _arrays(self):
        key = (self.path, os.getpid())
        got = _OPEN.get(key)
        if got is None:
            import zarr

            g = zarr.open_group(self.path, mode="r+")
            got = _OPEN[key] = (g["values"], g["policy"])
        return got

    def write(self, t: Tile, values: np.ndarray, policy: np.ndarray) -> None:
        """The tile's values and policy, the policy first: a worker lost between the two writes leaves the new
        policy with the old values, and the task run again from those lowers the same cells again, so that the
        policy around each is read off again (the other order would leave a stale policy beside new values).
        Each chunk is written whole (zarr's local store writes a temporary file and renames it)."""
        r0, r1, c0, c1 = self.layout.bounds(t)
        v, p = self._arrays()
        p[r0:r1, c0:c1] = policy
        v[r0:r1, c0:c1] = values

    def values(self, r0: int, r1: int, c0: int, c1: int) -> np.ndarray:
        return np.asarray(self._arrays()[0][r0:r1, c0:c1])

    def policy(self, r0: int, r1: int, c0: int, c1: int) -> np.ndarray:
        return np.asarray(self._arrays()[1][r0:r1, c0:c1])

    def tile_values(self, t: Tile) -> np.ndarray:
        return self.values(*self.layout.bounds(t))

    def tile_policy(self, t: Tile) -> np.ndarray:
        return self.policy(*self.layout.bounds(t))

    def forget(self) -> None:
        """Drops this process's open arrays (before the directory is removed)."""
        for k in [k for k in _OPEN if k[0] == self.path]:
            del _OPEN[k]

    def disk_bytes(self) -> int:
        return sum(f.stat().st_size for f in Path(self.path).rglob("*") if f.is_file())
