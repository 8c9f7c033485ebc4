"""Where the tiled solve plugs in: ``offroad plan`` (chosen by itself when the grid would not fit the memory
budget, said on stderr; the same routes, Table I and GeoTIFFs as a whole-grid plan) and ``offroad sweep`` (the
same rows as a whole-grid sweep). The whole-grid runs are the oracles."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import rasterio

import offroad
import sweep_data

pytest.importorskip("zarr")

DATA = Path(__file__).resolve().parents[1] / "data"
FORT_WORTH = DATA / "terrain" / "fort_worth_tx_srtm3_crop.tif"  # real SRTM, geographic CRS
PLAN = ["--start=-97.3929,32.7296", "--goal=-97.3096,32.6463", "--goal=-97.3513,32.6879", "--condition", "both"]


def run(*args, env=None):
    e = dict(os.environ, **(env or {}))
    return subprocess.run([sys.executable, "-m", "offroad", *args], capture_output=True, text=True, timeout=600, env=e)


@pytest.fixture(scope="module")
def plans(tmp_path_factory):
    """The same plan on the real Fort Worth DEM: whole grid, and tiled by itself under a tiny memory budget."""
    d = tmp_path_factory.mktemp("plans")
    whole = run("plan", str(FORT_WORTH), *PLAN, "--out", str(d / "whole"))
    tiled = run("plan", str(FORT_WORTH), *PLAN, "--out", str(d / "tiled"), "--tile", "32", "--workers", "0",
                env={"OFFROAD_MEMORY": "100000"})
    return d, whole, tiled


def test_plan_tiles_by_itself_when_the_grid_does_not_fit_and_says_so(plans):
    d, whole, tiled = plans
    assert whole.returncode in (0, 3), whole.stderr
    assert tiled.returncode == whole.returncode, tiled.stderr
    assert "tile by tile" not in whole.stderr
    assert "solving tile by tile (the grid of 120 x 120 cells needs about" in tiled.stderr
    assert "above offroad.limits.memory" in tiled.stderr and "tiles of 32 x 32 cells, in this process" in tiled.stderr


def test_tiled_plan_writes_the_same_routes_table_and_grids(plans):
    d, _, _ = plans
    w, t = d / "whole", d / "tiled"
    assert (w / "table_I.csv").read_text() == (t / "table_I.csv").read_text()
    assert (w / "table_I.md").read_text() == (t / "table_I.md").read_text()
    assert json.loads((w / "routes.geojson").read_text()) == json.loads((t / "routes.geojson").read_text())
    tifs = sorted(p.name for p in w.glob("*.tif"))
    assert tifs and tifs == sorted(p.name for p in t.glob("*.tif"))
    for name in tifs:
        with rasterio.open(w / name) as a, rasterio.open(t / name) as b:
            assert a.crs == b.crs and a.transform == b.transform and a.dtypes == b.dtypes
            assert np.array_equal(a.read(1), b.read(1), equal_nan=True), name
            assert b.profile["tiled"]
    summary = json.loads((t / "summary.json").read_text())
    assert summary["tiled"] and all(s["tiles"] == 16 for s in summary["tiled"])
    assert (t / "routes.png").stat().st_size > 0 and (t / "report.html").read_text().count("tile by tile") >= 1


def test_tiled_plan_on_a_local_cluster(tmp_path):
    r = run("plan", str(FORT_WORTH), *PLAN[:3], "--out", str(tmp_path / "o"), "--tiled", "--tile", "40",
            "--workers", "2", "--no-grids", "--quiet")
    assert r.returncode in (0, 3), r.stderr
    whole = offroad.load_terrain(FORT_WORTH)
    s = whole.to_cell((-97.3929, 32.7296), "lonlat")
    g = whole.to_cell((-97.3096, 32.6463), "lonlat")
    ref = offroad.solve_grid(whole, g, slope_limit=offroad.DRY_SLOPE_LIMIT).route(s)
    got = json.loads((tmp_path / "o" / "routes.geojson").read_text())["features"][0]["properties"]
    assert got["cells"] == np.asarray(ref.cells).tolist() and got["cost"] == ref.cost
    assert not list((tmp_path / "o").glob("*.tif"))


@pytest.mark.parametrize("extra, match", [
    (["--nearest"], "--nearest is not available for a tiled plan"),
    (["--landcover", str(FORT_WORTH)], "--landcover is not available for a tiled plan"),
    (["--workers", "-1"], "--workers must be >= 0"),
])
def test_tiled_plan_refuses_what_it_cannot_do(tmp_path, extra, match):
    r = run("plan", str(FORT_WORTH), *PLAN, "--out", str(tmp_path / "o"), "--tiled", *extra)
    assert r.returncode == 2 and match in r.stderr, r.stderr
    assert not (tmp_path / "o").exists()


def test_tiled_options_on_a_grid_that_fits_are_refused(tmp_path):
    r = run("plan", str(FORT_WORTH), *PLAN, "--out", str(tmp_path / "o"), "--workers", "2")
    assert r.returncode == 2 and "add --tiled" in r.stderr, r.stderr


def test_tiled_plan_refuses_a_start_on_nodata(tmp_path):
    import affine

    z = np.full((40, 40), 50.0)
    z[:10, :10] = -9999.0
    with rasterio.open(tmp_path / "d.tif", "w", driver="GTiff", height=40, width=40, count=1, dtype="float32",
                       nodata=-9999.0, crs="EPSG:32615", transform=affine.Affine(5, 0, 500000, 0, -5, 4400000)) as ds:
        ds.write(z.astype(np.float32), 1)
    r = run("plan", str(tmp_path / "d.tif"), "--coords", "cell", "--start", "3,3", "--goal", "30,30", "--out",
            str(tmp_path / "o"), "--tiled", "--workers", "0")
    assert r.returncode == 2 and "--start 3,3 (row,col) is cell (3, 3), a nodata cell" in r.stderr, r.stderr


# --- the sweep ------------------------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def sweeps(tmp_path_factory):
    d = tmp_path_factory.mktemp("sweep")
    spec = sweep_data.make(d)
    whole = offroad.sweep(spec, workers=0)
    tiled_spec = d / "tiled.toml"
    tiled_spec.write_text(spec.read_text().replace('path = "dem.tif"', 'path = "dem.tif"\ntiled = true\ntile = 16', 1))
    return d, whole, tiled_spec


def test_tiled_sweep_rows_equal_the_whole_grid_sweep(sweeps):
    d, whole, spec = sweeps
    tiled = offroad.sweep(spec, workers=0)
    assert tiled.info["tiled"] == "[terrain] tiled = true"
    assert tiled.routes().equals(whole.routes())
    assert tiled.access() == whole.access()
    out = tiled.write(d / "out")
    assert (Path(out) / "routes.parquet").exists() and (Path(out) / "access_map.png").exists()


def test_sweep_tiles_by_itself_when_the_grid_does_not_fit(sweeps, monkeypatch):
    d, whole, _ = sweeps
    monkeypatch.setattr(offroad.limits, "memory", 1000)
    got = offroad.sweep(d / "sweep.toml", workers=0)
    assert "above offroad.limits.memory" in got.info["tiled"]
    assert got.routes().equals(whole.routes())


def test_tiled_sweep_on_a_local_cluster(sweeps):
    d, whole, spec = sweeps
    got = offroad.sweep(spec, workers=2)
    assert got.info["mode"] == "dask" and got.info["workers"] == 2
    assert got.routes().equals(whole.routes())


def test_tiled_sweep_refuses_drives_and_grid_options(tmp_path):
    spec = sweep_data.make(tmp_path / "a", vehicles='[[vehicles]]\nname = "car"\ntpsm = { v0 = 2.0 }\n')
    spec.write_text(spec.read_text().replace('path = "dem.tif"', 'path = "dem.tif"\ntiled = true', 1))
    with pytest.raises(offroad.OffroadError, match=r"TPSM drive of vehicles 'car'"):
        offroad.sweep(spec, workers=0)
    spec = sweep_data.make(tmp_path / "b")
    spec.write_text(spec.read_text().replace('path = "dem.tif"', 'path = "dem.tif"\ntiled = true\nresolution = 20', 1))
    with pytest.raises(offroad.OffroadError, match=r"cannot apply \[terrain\] resolution"):
        offroad.sweep(spec, workers=0)


@pytest.mark.parametrize("line, match", [
    ("tiled = 1", r"\[terrain\].tiled = 1: expected true, false or \"auto\""),
    ("tile = 0", r"\[terrain\].tile = 0: expected an integer >= 1"),
    ("store = 5", r"\[terrain\].store = 5: expected a folder path"),
])
def test_tiled_keys_are_checked(tmp_path, line, match):
    spec = sweep_data.make(tmp_path)
    spec.write_text(spec.read_text().replace('path = "dem.tif"', f'path = "dem.tif"\n{line}', 1))
    with pytest.raises(offroad.OffroadError, match=match):
        offroad.load_spec(spec)
