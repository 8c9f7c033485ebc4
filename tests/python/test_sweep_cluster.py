"""The sweep on Dask equals the serial sweep row for row: on a LocalCluster of two worker processes, on a
scheduler and two workers started here as separate processes, and with one of those workers killed mid-sweep.

Every server listens on 127.0.0.1 and is stopped by the test that started it; every wait is bounded.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest

import offroad
import sweep_data
from dask_procs import processes  # noqa: F401 - the fixture

distributed = pytest.importorskip("distributed")
pytest.importorskip("pyarrow")

WAIT_S = 60.0


@pytest.fixture(scope="module")
def case(tmp_path_factory):
    """A sweep slow enough to kill a worker or interrupt it in the middle (1.25 m cells: 720 x 960, and six
    vehicles: 72 solves), and its serial rows."""
    folder = tmp_path_factory.mktemp("cluster")
    vehicles = "".join(f'[[vehicles]]\nname = "v{k}"\ndry_slope_deg = {6.0 + 0.5 * k}\nwet_slope_deg = {2.5 + 0.25 * k}\n\n'
                       for k in range(6))
    spec = sweep_data.make(folder, vehicles=vehicles)
    spec.write_text(spec.read_text().replace('path = "dem.tif"', 'path = "dem.tif"\nresolution = 1.25', 1))
    offroad.sweeps.clear_cache()
    return spec, offroad.sweep(spec, workers=0).routes()


def _local_cluster(n):
    return distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                                    dashboard_address="127.0.0.1:0")


def test_local_cluster_of_two_equals_serial_and_loads_the_terrain_once_per_worker(case):
    spec, serial = case
    with _local_cluster(2) as cluster, distributed.Client(cluster) as client:
        res = offroad.sweep(spec, client)
        assert res.routes().equals(serial)
        info = client.run(offroad.sweeps.cache_info)
        threads = client.run(lambda: offroad.limits.threads)
        stats = res.stats()
    assert stats["mode"] == "dask" and stats["workers"] == 2 and len(stats["worker_pids"]) == 2
    assert os.getpid() not in stats["worker_pids"]  # the solves ran in the workers, not here
    assert sorted(i["loads"] for i in info.values()) == [1, 1]
    assert set(threads.values()) == {1}  # Dask's nanny sets OMP_NUM_THREADS=1: one solver thread per worker
    assert res.preview["elevation"].size <= 480 * 480  # what came back is a picture, not the grid


def test_workers_option_starts_and_closes_its_own_cluster(case):
    spec, serial = case
    env = {k: os.environ.get(k) for k in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "MALLOC_TRIM_THRESHOLD_")}
    threads = offroad.limits.threads
    res = offroad.sweep(spec, workers=2)
    assert res.routes().equals(serial)
    assert res.info["workers"] == 2 and res.info["scheduler"].startswith("tcp://127.0.0.1:")
    # the nannies' OMP_NUM_THREADS=1 (written into this process's environment to spawn the workers) is undone,
    # and this process's own solves keep their threads
    assert {k: os.environ.get(k) for k in env} == env and offroad.limits.threads == threads


def test_the_cluster_a_sweep_starts_keeps_one_thread_and_drops_the_malloc_trim(case):
    spec, serial = case
    client, cluster = offroad.sweeps.local_cluster(2)
    try:
        env = client.run(lambda: (os.environ.get("OMP_NUM_THREADS"), os.environ.get("MALLOC_TRIM_THRESHOLD_"),
                                  offroad.limits.threads))
        assert set(env.values()) == {("1", None, 1)} and len(env) == 2
        assert all(a.startswith("tcp://127.0.0.1:") for a in env)
        assert client.dashboard_link.startswith("http://127.0.0.1:")
        assert offroad.sweep(spec, client).routes().equals(serial)
    finally:
        client.close()
        cluster.close()


def test_scheduler_and_workers_as_separate_processes_equal_serial(case, processes):
    spec, serial = case
    with processes.client() as client:
        address = client.scheduler.address
        pids = set(client.run(os.getpid).values())
    assert address.startswith("tcp://127.0.0.1:")
    res = offroad.sweep(spec, address)  # an address: the sweep connects and disconnects itself
    assert res.routes().equals(serial)
    assert set(res.stats()["worker_pids"]) <= pids and res.info["workers"] == 2


def test_cli_sweep_on_a_scheduler(case, processes, tmp_path):
    spec, serial = case
    with processes.client() as client:
        address = client.scheduler.address
    p = subprocess.run([sys.executable, "-m", "offroad", "sweep", str(spec), "--out", str(tmp_path / "out"),
                        "--scheduler", address], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert f"the Dask scheduler {address}" in p.stderr
    import pyarrow.parquet as pq

    assert pq.read_table(tmp_path / "out" / "routes.parquet").equals(serial)


def test_killing_a_worker_mid_sweep_gives_the_same_rows(case, processes):
    spec, serial = case
    killed = {}
    with processes.client() as client:
        by_address = client.run(os.getpid)

        def kill_one_busy_worker(done, total):
            if killed or done < 2:
                return
            busy = [a for a, keys in client.processing().items() if keys and a in by_address]
            if not busy:
                return
            pid = by_address[busy[0]]
            os.kill(pid, signal.SIGKILL)
            killed.update(pid=pid, done=done, total=total, address=busy[0])

        res = offroad.sweep(spec, client, progress=kill_one_busy_worker)
        left = client.scheduler_info()["workers"]
    assert killed, "no worker was busy while the sweep ran: the test did not kill anything"
    assert killed["done"] < killed["total"]
    assert killed["address"] not in left and len(left) == 1
    assert res.routes().equals(serial)


def test_an_unreachable_scheduler_is_a_clear_error(case, monkeypatch):
    spec, _ = case
    import socket

    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    monkeypatch.setattr(offroad.sweeps.run, "CONNECT_TIMEOUT", "2s")
    with pytest.raises(offroad.OffroadError, match=f"cannot reach the Dask scheduler at tcp://127.0.0.1:{port}"):
        offroad.sweep(spec, f"tcp://127.0.0.1:{port}")


def test_a_local_worker_killed_mid_sweep_is_restarted_by_its_nanny_and_the_rows_are_the_same(case):
    spec, serial = case
    client, cluster = offroad.sweeps.local_cluster(2)
    killed = {}
    try:
        pids = client.run(os.getpid)

        def kill_one(done, total):
            if killed or done < 2:
                return
            busy = [a for a, keys in client.processing().items() if keys and a in pids]
            if busy:
                os.kill(pids[busy[0]], signal.SIGKILL)
                killed.update(address=busy[0], done=done, total=total)

        res = offroad.sweep(spec, client, progress=kill_one)
    finally:
        client.close()
        cluster.close()
    assert killed and killed["done"] < killed["total"]
    assert res.routes().equals(serial)


def test_ctrl_c_during_a_cli_sweep_publishes_nothing_and_leaves_no_worker(case, tmp_path):
    spec, _ = case
    out = tmp_path / "out"
    # SIGINT's default action in the child even when this process was started with it ignored (a background
    # job of a shell without job control): Python then raises KeyboardInterrupt on Ctrl-C, as at a terminal
    p = subprocess.Popen([sys.executable, "-m", "offroad", "sweep", str(spec), "--out", str(out), "--workers", "2"],
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        t0 = time.monotonic()
        seen = ""
        while "solves" not in seen and time.monotonic() - t0 < WAIT_S:  # the first progress line
            line = p.stderr.readline()
            if not line:
                break
            seen += line
        assert "solves" in seen, seen
        assert "a local Dask cluster of 2 worker process(es)" in seen
        assert "Dask dashboard at http://127.0.0.1:" in seen  # printed as the sweep starts, on 127.0.0.1
        import psutil

        children = psutil.Process(p.pid).children(recursive=True)  # the cluster's worker processes among them
        assert len(children) >= 2
        p.send_signal(signal.SIGINT)
        rest = p.communicate(timeout=WAIT_S)[1]
    finally:
        if p.poll() is None:
            p.kill()
            p.wait(timeout=20)
        p.stderr.close()
    assert p.returncode == 130, seen + rest
    assert "interrupted; nothing was published" in rest
    assert not out.exists() and list(tmp_path.iterdir()) == []
    t0 = time.monotonic()  # the cluster's processes were children of the CLI: none may outlive it
    while any(_alive(c) for c in children):
        assert time.monotonic() - t0 < WAIT_S, f"processes outlived the interrupted sweep: {children}"
        time.sleep(0.2)


def _alive(proc) -> bool:
    import psutil

    try:
        return proc.is_running() and proc.status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False
