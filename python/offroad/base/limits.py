"""Resource limits: sizes offroad refuses up front, naming the size and the limit, instead of running out of memory.

A raster whose header claims 100000 x 100000 cells, a LiDAR tile gridded at
1 cm or a simulation sampled every 0.1 microseconds would otherwise allocate
tens of GiB and die with a ``MemoryError`` (or ``std::bad_alloc``) minutes
later. Each such request is checked against :data:`limits` before any large
allocation and refused with an :class:`offroad.OffroadError` that says what was
asked, how much memory it would take and how to raise the limit.

The limits are settings, read once from the environment when offroad is
imported and changeable at run time::

    import offroad
    offroad.limits.max_cells = 800_000_000      # or OFFROAD_MAX_CELLS=800000000 in the environment

``max_cells`` (``OFFROAD_MAX_CELLS``, default 500 million cells, a 22,360 x
22,360 grid): the largest grid read, resampled or gridded from LiDAR. The
solver needs about 25 bytes a cell (elevation included), so the default keeps
one solve within about 12.5 GB.

``max_samples`` (``OFFROAD_MAX_SAMPLES``, default 10 million): the largest
number of simulation outputs or control samples of one run (16 numbers each).

``threads`` (``OFFROAD_THREADS``, else ``OMP_NUM_THREADS``, else the
machine's): the most threads one solve may use. Value iteration and the cost
weights' sums run on two threads on grids of 2^18 cells or more when this is 2
or more. Several solves side by side (the worker processes of a sweep) should
each have one: Dask's nanny sets ``OMP_NUM_THREADS=1`` in the workers it
starts, and offroad follows it. The environment is read once, when offroad is
imported. Set ``limits.threads = 0`` to go back to that default.

``memory`` (``OFFROAD_MEMORY``, bytes; default half of this machine's memory):
the budget of one whole-grid solve. ``offroad plan`` estimates a whole-grid plan
at :data:`PLAN_BYTES_PER_CELL` bytes a cell and solves tile by tile
(:func:`offroad.solve_tiled`) when the grid would not fit, or has more than
``max_cells`` cells.

``tile`` (``OFFROAD_TILE``, default 1024): the side of a tile of a tiled solve,
in cells. A worker solves one tile at a time, in at most about 100 bytes a cell of
the tile and its one-cell halo (105 MB at 1024; :func:`offroad.tiled.tile_memory_bytes`),
so this bounds each worker's memory.

``max_tiled_cells`` (``OFFROAD_MAX_TILED_CELLS``, default 4 billion cells, a 63,245 x 63,245 grid): the
largest grid solved tile by tile. Its store takes about 8.4 bytes a cell on disk (13.5 GB for the 1.6 G-cell
benchmark grid; 34 GB at the limit); a raster header that claims more is refused up front.
"""
from __future__ import annotations

import os
from dataclasses import dataclass

from .. import _core
from .._core import OffroadError

__all__ = ["PLAN_BYTES_PER_CELL", "Limits", "limits", "check_cells", "check_tiled_cells", "check_samples", "core_max_samples"]

_DEFAULT_MAX_CELLS = 500_000_000
_DEFAULT_MAX_SAMPLES = 10_000_000
_DEFAULT_TILE = 1024
_DEFAULT_MAX_TILED_CELLS = 4_000_000_000
#: Bytes a cell of a whole-grid plan takes at its peak, an upper bound of what was measured: the peak RSS of
#: ``offroad plan --condition both`` (grids and figures) on a generated 6000 x 6000 GeoTIFF was 1218 MiB, 35.5
#: bytes a cell with the interpreter's own 150 MiB (the terrain, the solver's padded copy, values, policy, and
#: the GeoTIFFs' strips).
PLAN_BYTES_PER_CELL = 40


def _machine_memory() -> int:
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not POSIX
        return 8 * 2 ** 30
_CORE_MAX = 2 ** 63 - 1  # the compiled core takes max_samples as a 64-bit integer


def _env_int(name: str, default: int) -> int:
    raw = os.environ.get(name)
    if raw is None or not raw.strip():
        return default
    try:
        v = int(raw.strip().replace("_", ""))
    except ValueError:
        raise OffroadError(f"environment variable {name}={raw!r}: expected a positive integer") from None
    if v <= 0:
        raise OffroadError(f"environment variable {name}={raw!r}: expected a positive integer")
    return v


@dataclass
class Limits:
    """The resource limits (see the module docstring); change the attributes of :data:`limits`."""

    max_cells: int = _DEFAULT_MAX_CELLS
    max_samples: int = _DEFAULT_MAX_SAMPLES
    memory: int = 0
    tile: int = _DEFAULT_TILE
    max_tiled_cells: int = _DEFAULT_MAX_TILED_CELLS

    def __post_init__(self) -> None:
        if not self.memory:
            self.memory = _machine_memory() // 2

    def whole_grid_fits(self, rows: int, cols: int) -> bool:
        """Whether a whole-grid plan of rows x cols cells fits :attr:`memory` and :attr:`max_cells`."""
        n = int(rows) * int(cols)
        return n <= self.max_cells and n * PLAN_BYTES_PER_CELL <= self.memory

    @property
    def threads(self) -> int:
        """The most threads a solve may use (kept by the compiled core, for every solve of this process)."""
        return _core.max_threads()

    @threads.setter
    def threads(self, n) -> None:
        import numbers

        if isinstance(n, bool) or not isinstance(n, numbers.Integral) or n < 0:
            raise OffroadError(f"limits.threads = {n!r}: expected an integer >= 1, or 0 for the environment's default")
        _core.set_max_threads(int(n))

    @classmethod
    def from_env(cls) -> "Limits":
        return cls(max_cells=_env_int("OFFROAD_MAX_CELLS", _DEFAULT_MAX_CELLS),
                   max_samples=_env_int("OFFROAD_MAX_SAMPLES", _DEFAULT_MAX_SAMPLES),
                   memory=_env_int("OFFROAD_MEMORY", _machine_memory() // 2),
                   tile=_env_int("OFFROAD_TILE", _DEFAULT_TILE),
                   max_tiled_cells=_env_int("OFFROAD_MAX_TILED_CELLS", _DEFAULT_MAX_TILED_CELLS))


#: The limits in force (a :class:`Limits`); its attributes may be changed.
limits = Limits.from_env()
# The core reads its default thread count from the environment once, when first asked: ask now, so that the
# default is the environment's as offroad was imported (a LocalCluster started later writes OMP_NUM_THREADS=1
# into this process's environment for the workers it spawns).
_core.max_threads()


def _gib(nbytes: float) -> str:
    return f"{nbytes / 2 ** 30:.3g} GiB"


def check_tiled_cells(rows, cols, what: str) -> None:
    """Refuses a grid above :attr:`Limits.max_tiled_cells` for a tiled solve, naming both limits."""
    n = int(rows) * int(cols)
    if n > limits.max_tiled_cells:
        raise OffroadError(
            f"{what} is {int(rows)} x {int(cols)} = {n:,} cells: above offroad.limits.max_cells "
            f"({limits.max_cells:,}, environment OFFROAD_MAX_CELLS) for a whole-grid solve and above "
            f"limits.max_tiled_cells ({limits.max_tiled_cells:,}, environment OFFROAD_MAX_TILED_CELLS) for a tiled "
            f"one (its store alone would take {_gib(9 * n)} of disk); raise a limit if you mean it")


def check_cells(rows, cols, what: str) -> None:
    """Raises OffroadError when a grid of ``rows`` x ``cols`` cells exceeds ``limits.max_cells``.

    ``what`` names the request (e.g. ``"dem.tif: the raster"``).
    """
    r, c = int(rows), int(cols)
    n = r * c
    cap = int(limits.max_cells)
    if n > cap:
        from decimal import Decimal

        def count(k: int, sep: str) -> str:  # exact up to 1e15; beyond (no machine holds it), 3 digits
            return format(k, sep) if k < 10 ** 15 else format(Decimal(k), ".3g")

        def size(per_cell: int) -> str:
            return _gib(per_cell * float(n)) if n < 10 ** 300 else f"{Decimal(per_cell * n) / 2 ** 30:.3g} GiB"

        raise OffroadError(
            f"{what}: {count(r, '')} x {count(c, '')} = {count(n, ',')} cells is above the limit of {cap:,} cells "
            f"(offroad.limits.max_cells, environment OFFROAD_MAX_CELLS); the elevation alone would take {size(8)} "
            f"and a solve about {size(25)}. Crop or coarsen the grid, or raise the limit if the machine has the memory."
        )


def core_max_samples() -> int:
    """``limits.max_samples`` as the compiled core takes it, a 64-bit integer: clamped to +-(2**63 - 1).

    No run comes near 2**63 samples, so a larger limit means the same; a limit that is not
    positive is passed on, for the core to refuse naming it.
    """
    return max(-_CORE_MAX, min(int(limits.max_samples), _CORE_MAX))


def check_samples(n, what: str) -> None:
    """Raises OffroadError when ``n`` samples of a run exceed ``limits.max_samples``."""
    cap = int(limits.max_samples)
    if not n <= cap:
        raise OffroadError(
            f"{what}: {n:,.0f} samples is above the limit of {cap:,} (offroad.limits.max_samples, environment "
            f"OFFROAD_MAX_SAMPLES); they would take about {_gib(16 * 8.0 * float(n))}."
        )
