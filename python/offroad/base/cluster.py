"""Dask clusters as offroad's parallel work starts them (sweeps, tiled solves): a ``LocalCluster`` of one-thread
worker processes on 127.0.0.1, a scheduler address or a ``Client`` the caller made. Dask is imported only here,
when a cluster is asked for."""
from __future__ import annotations

import contextlib
import os
from typing import Optional

from .errors import OffroadError

__all__ = ["CONNECT_TIMEOUT", "DROPPED_WORKER_ENV", "connect", "environment_kept", "local_cluster"]

#: How long to try to reach a scheduler given by address.
CONNECT_TIMEOUT = "30s"

#: What Dask's nannies set in the workers' environment that the clusters offroad starts do without:
#: MALLOC_TRIM_THRESHOLD_ turns off glibc's adaptive mmap threshold, so each solve's arrays (tens of MB) are
#: mapped and faulted in afresh; solves of the reference problem took 6 % longer with it.
DROPPED_WORKER_ENV = ("MALLOC_TRIM_THRESHOLD_",)


def local_cluster(workers: Optional[int] = None, *, memory_limit="auto"):
    """(Client, LocalCluster): ``workers`` processes (default one per core) of one thread each, on 127.0.0.1
    (the dashboard too, on a free port), with Dask's worker environment but :data:`DROPPED_WORKER_ENV`.
    Close both when done."""
    import dask
    from distributed import Client, LocalCluster

    n = workers or os.cpu_count() or 1
    dask_env = dask.config.get("distributed.nanny.pre-spawn-environ", {}) or {}
    env = {k: v for k, v in dask_env.items() if k not in DROPPED_WORKER_ENV}  # OMP_NUM_THREADS=1 stays
    # an earlier cluster's nannies may have left Dask's value in this process's environment, which the workers
    # would inherit: hidden while they spawn
    left = {k: os.environ.pop(k) for k in DROPPED_WORKER_ENV
            if k in dask_env and os.environ.get(k) == str(dask_env[k])}
    try:
        with dask.config.set({"distributed.nanny.pre-spawn-environ": env}):
            # the dashboard (bokeh) on a free port of 127.0.0.1 only, like the scheduler and the workers
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                                   dashboard_address="127.0.0.1:0", memory_limit=memory_limit)
    finally:
        os.environ.update(left)
    return Client(cluster), cluster


@contextlib.contextmanager
def environment_kept():
    """Undoes what a LocalCluster's nannies write into this process's environment (``OMP_NUM_THREADS=1`` and
    the rest of Dask's ``distributed.nanny.pre-spawn-environ``, set here before each worker is spawned), so
    that the caller's own later child processes do not inherit it."""
    import dask

    keys = set(dask.config.get("distributed.nanny.pre-spawn-environ", {}) or {})
    keys |= set(dask.config.get("distributed.nanny.environ", {}) or {})
    before = {k: os.environ.get(k) for k in keys}
    try:
        yield
    finally:
        for k, v in before.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def connect(client, workers, *, timeout: str = CONNECT_TIMEOUT, memory_limit="auto"):
    """(client, owned cluster or None, whether this call made the client): None starts a local cluster of
    ``workers`` processes, a string is a scheduler address, anything with ``submit`` is used as given."""
    if client is None:
        c, cluster = local_cluster(workers, memory_limit=memory_limit)
        return c, cluster, True
    if isinstance(client, str):
        from distributed import Client

        try:
            return Client(client, timeout=timeout), None, True
        except (OSError, TimeoutError) as exc:
            raise OffroadError(f"cannot reach the Dask scheduler at {client}: {exc}") from None
    if not hasattr(client, "submit"):
        raise OffroadError(f"client must be a distributed.Client, a scheduler address or None, got {client!r}"[:300])
    return client, None, False
