"""The command line, driven as a user would: a subprocess on the embedded real DEM."""
import json
import math
import subprocess
import sys

import numpy as np
import pytest

import offroad
from offroad.demo import DEMO_GOALS, DEMO_START, embedded_dem_path, read_projected_dem


def run(*args):
    return subprocess.run([sys.executable, "-m", "offroad", *args], capture_output=True, text=True, timeout=120)


def test_demo_prints_the_route_table():
    p = run("demo")
    assert p.returncode == 0, p.stderr
    assert "| red |" in p.stdout and "| green |" in p.stdout and "| blue |" in p.stdout
    assert "minnesota_lidar_1m.tif" in p.stdout


def test_demo_json_matches_a_direct_solve():
    p = run("demo", "--json")
    assert p.returncode == 0, p.stderr
    result = json.loads(p.stdout)
    assert result["shape"] == [400, 400]
    assert result["cell_size_m"] == [1.0, 1.0]
    routes = {(r["condition"], r["path"]): r for r in result["routes"]}
    assert len(routes) == 6
    dem = read_projected_dem(embedded_dem_path())
    for (condition, name), row in routes.items():
        limit = offroad.DRY_SLOPE_LIMIT if condition == "dry" else offroad.WET_SLOPE_LIMIT
        direct = offroad.plan_route(dem.elevation, dem.cell_size, DEMO_START, DEMO_GOALS[name], slope_limit=limit,
                                    obstacles=dem.nodata, method="dijkstra")
        assert row["reachable"] == direct.reachable
        if direct.reachable:
            assert row["length_m"] == pytest.approx(direct.length_m, rel=1e-12)
            assert row["max_slope_deg"] <= math.degrees(math.atan(limit)) + 1e-9
    # dry reaches everything; the wet limit cuts blue off and lengthens the others
    assert all(routes[("dry", n)]["reachable"] for n in DEMO_GOALS)
    assert not routes[("wet", "blue")]["reachable"]
    assert routes[("wet", "blue")]["status"] == "no_connection"
    for n in ("red", "green"):
        assert routes[("wet", n)]["length_m"] >= routes[("dry", n)]["length_m"]


def test_embedded_dem_is_read_with_its_crs():
    dem = read_projected_dem(embedded_dem_path())
    assert dem.crs == "EPSG:26915"
    assert dem.elevation.dtype == np.float64
    assert not dem.nodata.any()
    assert 379 < np.nanmin(dem.elevation) < np.nanmax(dem.elevation) < 411


def test_bad_dem_exits_2_with_one_line(tmp_path):
    bad = tmp_path / "not_a_dem.tif"
    bad.write_text("this is not a raster\n")
    p = run("demo", "--dem", str(bad))
    assert p.returncode == 2
    assert p.stderr.count("\n") == 1 and "not_a_dem.tif" in p.stderr


def test_help_and_version():
    assert run("--help").returncode == 0
    assert "demo" in run("--help").stdout
    v = run("--version")
    assert v.returncode == 0 and offroad.__version__ in v.stdout
    assert run().returncode == 2


def _write_tif(path, data, crs, nodata=None):
    import rasterio
    from affine import Affine  # rasterio's from_origin warns (affine's * deprecation)

    with rasterio.open(path, "w", driver="GTiff", height=data.shape[0], width=data.shape[1], count=1,
                       dtype=data.dtype, crs=crs, transform=Affine(5, 0, 500000, 0, -5, 4000000), nodata=nodata) as ds:
        ds.write(data, 1)


def test_integer_dem_with_nodata_is_read(tmp_path):
    data = np.arange(12, dtype=np.int16).reshape(3, 4) + 100
    data[1, 2] = -32768
    path = tmp_path / "int16.tif"
    _write_tif(path, data, "EPSG:32615", nodata=-32768)
    dem = read_projected_dem(path)
    assert dem.cell_size == (5.0, 5.0)
    assert dem.nodata.sum() == 1 and dem.nodata[1, 2]
    assert np.isnan(dem.elevation[1, 2]) and dem.elevation[0, 0] == 100.0


def test_feet_and_geographic_crs_are_refused(tmp_path):
    data = np.ones((3, 3), dtype=np.float32)
    feet = tmp_path / "feet.tif"
    _write_tif(feet, data, "EPSG:2272")  # Pennsylvania South, US survey feet
    with pytest.raises(ValueError, match="feet.tif.*needs metres"):
        read_projected_dem(feet)
    geo = tmp_path / "geo.tif"
    _write_tif(geo, data, "EPSG:4326")
    with pytest.raises(ValueError, match="geo.tif.*not projected"):
        read_projected_dem(geo)


# --- offroad info / offroad weather on the committed real data ----------------------------------
from pathlib import Path  # noqa: E402

DATA = Path(__file__).resolve().parents[1] / "data"


def test_info_on_a_dem_lidar_and_weather_file_as_json():
    p = run("info", str(DATA / "terrain" / "fort_worth_tx_srtm3_crop.tif"), "--json")
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    assert d["kind"] == "raster" and d["shape"] == [120, 120] and d["crs"].startswith("EPSG:4326")
    assert 70 < d["cell_size_m"][0] < 80 < d["cell_size_m"][1] < 95  # metres, not degrees
    p = run("info", str(DATA / "lidar" / "mvk_thin_water_class9.las"), "--json")
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    assert d["points"] == 6280 and d["classes"]["9 water"] == 37
    assert any("suspicious CRS" in w for w in d["warnings"])
    p = run("info", str(DATA / "lidar" / "nebraska_classes_2-7.laz"), "--resolution", "2", "--json")
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    assert d["grid"]["cell_size_m"] == [2.0, 2.0] and "building" in d["grid"]["obstacles"]
    p = run("info", str(DATA / "weather" / "ghcnd_cdo_USW00024233_2015.csv"), "--json")
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    assert d["kind"] == "weather" and d["station"] == "USW00024233"


def test_info_text_output_and_missing_crs():
    p = run("info", str(DATA / "terrain" / "st_helens_wa_10m.asc"))
    assert p.returncode == 2
    assert "no CRS" in p.stderr and len(p.stderr.strip().splitlines()) == 1
    p = run("info", str(DATA / "terrain" / "st_helens_wa_10m.asc"), "--crs", "local")
    assert p.returncode == 0, p.stderr
    assert "nodata: 122" in p.stdout


def test_weather_decides_wet_and_dry_with_reasons():
    f = str(DATA / "weather" / "ghcnd_cdo_USW00024233_2015.csv")
    p = run("weather", f, "--date", "2015-03-15")
    assert p.returncode == 0, p.stderr
    assert "WET" in p.stdout and "PRCP 74.9 mm" in p.stdout
    p = run("weather", f, "--date", "2015-07-15", "--json")
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    assert d["label"] == "dry" and d["slope_limit"] == pytest.approx(offroad.DRY_SLOPE_LIMIT)
    p = run("weather", f, "--date", "2019-07-15")
    assert p.returncode == 2 and "outside the weather record" in p.stderr
    p = run("weather", f, "--date", "not-a-date")
    assert p.returncode == 2 and "not-a-date" in p.stderr


def test_readme_file_to_route_example_runs_and_prints_what_it_says(monkeypatch, capsys):
    root = Path(__file__).resolve().parents[2]
    text = (root / "README.md").read_text()
    start = text.index("From files to a route")
    block = text[text.index("```python", start) + len("```python"): text.index("```", text.index("```python", start) + 9)]
    monkeypatch.chdir(root)
    exec(compile(block, "README.md", "exec"), {})
    out = capsys.readouterr().out.splitlines()
    assert out[:2] == ["2015-03-15 wet 117.3 m, max 2.76 deg", "2015-07-15 dry 79.5 m, max 6.82 deg"]
    assert out[2] == "{'nodata': 13, 'building': 62, 'vegetation': 89}"
