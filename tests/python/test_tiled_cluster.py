"""The tiled solve on Dask equals the whole-grid solve bit for bit: on a LocalCluster of two worker processes
and on a scheduler and two workers started here as separate processes (127.0.0.1 only, stopped by the test,
every wait bounded); the workers read the GeoTIFF window by window and write their tiles to one store."""
from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import pytest

import offroad
from test_tiled import _write_dem, assert_same, maze, rolling

distributed = pytest.importorskip("distributed")
pytest.importorskip("zarr")

from dask_procs import processes  # noqa: E402,F401 - the fixture


@pytest.fixture(scope="module")
def problem(tmp_path_factory):
    """A GeoTIFF (rolling terrain, a nodata band, 10 m, UTM) and its whole-grid solves, dry and wet."""
    d = tmp_path_factory.mktemp("tiled")
    z = rolling(130, 150, seed=21) + 400.0
    z[60:63, 20:120] = np.nan
    dem = _write_dem(d / "dem.tif", z)
    t = offroad.load_terrain(dem)
    refs = {lim: offroad.solve_grid(t, (64, 75), slope_limit=lim, weights="paper")
            for lim in (offroad.DRY_SLOPE_LIMIT, offroad.WET_SLOPE_LIMIT)}
    return dem, refs


@pytest.fixture(scope="module")
def local():
    from offroad.base.cluster import local_cluster

    client, cluster = local_cluster(2)
    yield client
    client.close()
    cluster.close()


def test_local_cluster_of_two_equals_the_whole_grid(problem, local, tmp_path):
    dem, refs = problem
    pids = set(local.run(os.getpid).values())
    assert len(pids) == 2
    for lim, ref in refs.items():
        with offroad.solve_tiled(dem, (64, 75), lim, weights=(ref.alpha_m, ref.alpha_d), tile=32,
                                 client=local, store=tmp_path / f"s{lim:.3f}") as s:
            assert_same(s, ref)
            assert s.stats["mode"] == "dask" and s.stats["workers"] == 2
            assert s.stats["tile_solves"] >= s.stats["tiles_solved"] > 1


def test_rule_weights_reduced_on_the_cluster(problem, local):
    dem, refs = problem
    ref = refs[offroad.DRY_SLOPE_LIMIT]
    with offroad.solve_tiled(dem, (64, 75), offroad.DRY_SLOPE_LIMIT, weights="paper", tile=40, client=local) as s:
        assert s.alpha_m == pytest.approx(ref.alpha_m, rel=1e-14) and s.alpha_d == pytest.approx(ref.alpha_d, rel=1e-14)
        fin = np.isfinite(ref.values)
        assert np.array_equal(np.isfinite(s.values()), fin)
        assert np.allclose(s.values()[fin], ref.values[fin], rtol=1e-12, atol=0)


def test_maze_from_an_array_on_the_cluster(local):
    z, obst = maze(64, 48)
    ref = offroad.solve_grid(z, 5.0, (63, 47), slope_limit=offroad.WET_SLOPE_LIMIT, obstacles=obst,
                             weights=(0.5, 0.5))
    with offroad.solve_tiled(z, (63, 47), offroad.WET_SLOPE_LIMIT, cell_size=5.0, obstacles=obst,
                             weights=(0.5, 0.5), tile=9, client=local) as s:
        assert_same(s, ref)


def test_a_failing_tile_raises_and_leaves_no_temporary_store(problem, local, tmp_path, monkeypatch):
    import tempfile

    dem, _ = problem
    bad = tmp_path / "gone.tif"
    shutil.copy(dem, bad)
    src = offroad.tiled.RasterSource(bad)
    src.block(0, 1, 0, 1)  # open here (the goal check reads it)
    bad.unlink()  # the workers cannot open it
    made = []
    real = tempfile.mkdtemp
    monkeypatch.setattr(tempfile, "mkdtemp", lambda **kw: made.append(real(**kw)) or made[-1])
    with pytest.raises(Exception, match="gone.tif"):
        offroad.solve_tiled(src, (64, 75), offroad.DRY_SLOPE_LIMIT, weights=(0.5, 0.5), tile=32, client=local)
    assert made and not Path(made[0]).exists()


def test_scheduler_and_workers_as_separate_processes(problem, processes, tmp_path):
    dem, refs = problem
    with processes.client() as client:
        address = client.scheduler.address
    assert address.startswith("tcp://127.0.0.1:")
    ref = refs[offroad.WET_SLOPE_LIMIT]
    with offroad.solve_tiled(str(dem), (64, 75), offroad.WET_SLOPE_LIMIT, weights=(ref.alpha_m, ref.alpha_d),
                             tile=32, client=address, store=tmp_path / "store") as s:  # an address: it connects itself
        assert_same(s, ref)
        assert s.stats["workers"] == 2 and s.stats["scheduler"] == address


def test_killing_a_worker_mid_solve_gives_the_same_solve(problem, processes, tmp_path):
    """One of two worker processes killed (SIGKILL) while it solves a tile: Dask runs its task again on the other,
    and the values and policy still equal the whole grid's bit for bit."""
    import signal

    dem, refs = problem
    ref = refs[offroad.WET_SLOPE_LIMIT]
    killed = {}
    with processes.client() as client:
        by_address = client.run(os.getpid)

        def kill_one_busy_worker(p):
            if killed or p["tile_solves"] < 3:
                return
            busy = [a for a, keys in client.processing().items() if keys and a in by_address]
            if not busy:
                return
            os.kill(by_address[busy[0]], signal.SIGKILL)
            killed.update(address=busy[0], at=p["tile_solves"])

        with offroad.solve_tiled(str(dem), (64, 75), offroad.WET_SLOPE_LIMIT, weights=(ref.alpha_m, ref.alpha_d),
                                 tile=12, client=client, store=tmp_path / "store", progress=kill_one_busy_worker) as s:
            left = client.scheduler_info()["workers"]
            assert killed, "no worker was busy while the solve ran: the test killed nothing"
            assert killed["address"] not in left and len(left) == 1
            assert s.stats["tile_solves"] > killed["at"]
            assert_same(s, ref)
