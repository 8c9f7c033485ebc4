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
"""
from __future__ import annotations

import os
from dataclasses import dataclass

from .. import _core
from .._core import OffroadError

__all__ = ["Limits", "limits", "check_cells", "check_samples", "core_max_samples"]

_DEFAULT_MAX_CELLS = 500_000_000
_DEFAULT_MAX_SAMPLES = 10_000_000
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
                   max_samples=_env_int("OFFROAD_MAX_SAMPLES", _DEFAULT_MAX_SAMPLES))


#: The limits in force (a :class:`Limits`); its attributes may be changed.
limits = Limits.from_env()
# The core reads its default thread count from the environment once, when first asked: ask now, so that the
# default is the environment's as offroad was imported (a LocalCluster started later writes OMP_NUM_THREADS=1
# into this process's environment for the workers it spawns).
_core.max_threads()


def _gib(nbytes: float) -> str:
    return f"{nbytes / 2 ** 30:.3g} GiB"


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
