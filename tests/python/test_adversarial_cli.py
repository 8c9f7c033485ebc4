"""The command line against hostile arguments, broken files and failures at every stage.

Each case asserts the class of its outcome (see ``adversarial.py``): a clean
one-line error with exit code 2 and no results folder, or a correct result.
Most run ``offroad.app.cli.main`` in this process (fast); the ``subprocess`` cases
run ``python -m offroad`` as a user does.
"""
from __future__ import annotations

import hashlib
import json
import os
import threading
from pathlib import Path

import numpy as np
import pytest
import rasterio

import offroad
import offroad.app.cli
from adversarial import DATA, assert_clean_error, hills, main_in_process, run_cli, staging_left, write_geotiff

import offroad.app.demo  # noqa: E402

BOULDER = offroad.app.demo.embedded("boulder_co_srtm3.asc")
MINNESOTA = offroad.app.demo.embedded("minnesota_lidar_1m.tif")
SEATTLE = DATA / "weather" / "ghcnd_cdo_USW00024233_2015.csv"


@pytest.fixture(scope="module")
def dem(tmp_path_factory) -> Path:
    """A 60 x 80 GeoTIFF of gentle hills in UTM 15N, 2 m cells, with a nodata corner and a water pond."""
    d = tmp_path_factory.mktemp("dem")
    z = hills()
    z[:5, :5] = -9999.0
    return write_geotiff(d / "hills.tif", z, nodata=-9999.0)


def digest(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def plan_args(dem, out, *extra, start="10,10", goal="50,70"):
    return ["plan", dem, "--coords", "cell", "--start", start, "--goal", goal, "--out", out, "--quiet", *extra]


# --- coordinates ----------------------------------------------------------------------------------

@pytest.mark.parametrize("form", ["space", "equals", "prefix", "spaces_in_pair"])
def test_western_longitudes_after_a_space(tmp_path, form):
    start, goal = "-105.5083,40.1217", "-105.4875,40.1233"
    if form == "space":
        pts = ["--start", start, "--goal", goal]
    elif form == "equals":
        pts = [f"--start={start}", f"--goal={goal}"]
    elif form == "prefix":  # argparse's abbreviations
        pts = ["--sta", start, "--go", goal]
    else:
        pts = ["--start", "-105.5083, 40.1217", "--goal", "-105.4875 ,40.1233"]
    code, out, err = main_in_process("plan", BOULDER, "--crs", "EPSG:4326", *pts, "--out", tmp_path / "o",
                                     "--quiet", "--no-grids", "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["start"] == [106, 50] and d["goals"]["red"] == [104, 75]  # the demo's mountainous start and red goal


def test_negative_offset_and_southern_hemisphere_pairs_parse(tmp_path):
    from offroad.app.cli import _join_negative_pairs, _long_options, build_parser

    opts = _long_options(build_parser())
    argv = ["simulate", "x.tif", "--offset", "-0.3,-0.4", "--start", "-33.9,-18.4", "--goal", "-1e3,2",
            "--weights", "-1,2", "--resolution", "-1", "--v0", "-2"]
    joined = _join_negative_pairs(argv, opts)
    assert joined == ["simulate", "x.tif", "--offset=-0.3,-0.4", "--start=-33.9,-18.4", "--goal=-1e3,2",
                      "--weights=-1,2", "--resolution", "-1", "--v0", "-2"]
    assert _join_negative_pairs(["plan", "--", "--start", "-1,2"], opts) == ["plan", "--", "--start", "-1,2"]


@pytest.mark.parametrize("bad", ["abc", "1", "1,2,3", "nan,1", "1,inf", "", "1,", ",1", "1e400,2", "0x10,2",
                                 "1;2", "--"])
def test_bad_pairs_are_named(tmp_path, dem, bad):
    r = main_in_process(*plan_args(dem, tmp_path / "o", start=bad))
    assert_clean_error(r, "plan", "--start", out=tmp_path / "o")


def test_lat_lon_swap_is_pointed_out(tmp_path):
    r = main_in_process("plan", BOULDER, "--crs", "EPSG:4326", "--start", "40.1217,-105.5083", "--goal",
                        "-105.4875,40.1233", "--out", tmp_path / "o", "--quiet")
    msg = assert_clean_error(r, "plan", "--start 40.1217,-105.5083", "off the terrain", "other way round",
                             "lon,lat", out=tmp_path / "o")
    assert "-105.5083, 40.1217" in msg


def test_row_col_swap_and_off_grid_cells(tmp_path, dem):
    r = main_in_process(*plan_args(dem, tmp_path / "o", goal="70,50"))  # rows 0..59, cols 0..79
    assert_clean_error(r, "plan", "--goal 70,50", "off the grid", "other way round", out=tmp_path / "o")
    r = main_in_process(*plan_args(dem, tmp_path / "o", goal="500,500"))
    msg = assert_clean_error(r, "plan", "--goal 500,500", "off the grid", out=tmp_path / "o")
    assert "other way round" not in msg
    r = main_in_process(*plan_args(dem, tmp_path / "o", start="-1,3"))
    assert_clean_error(r, "plan", "--start -1,3", "off the grid", out=tmp_path / "o")


def test_map_coordinates_off_the_map(tmp_path, dem):
    r = main_in_process("plan", dem, "--coords", "map", "--start", "500020,4999900", "--goal", "1,2", "--out",
                        tmp_path / "o", "--quiet")
    assert_clean_error(r, "plan", "--goal 1,2", "off the terrain", out=tmp_path / "o")


@pytest.mark.parametrize("where, reason", [("2,2", "nodata")])
def test_start_or_goal_on_an_obstacle(tmp_path, dem, where, reason):
    r = main_in_process(*plan_args(dem, tmp_path / "o", start=where))
    assert_clean_error(r, "plan", f"--start {where}", "obstacle", reason, out=tmp_path / "o")
    r = main_in_process(*plan_args(dem, tmp_path / "o", goal=where))
    assert_clean_error(r, "plan", f"--goal {where}", "obstacle", reason, out=tmp_path / "o")


def test_all_nodata_goal_through_the_library_names_the_goal():
    z = np.full((6, 6), np.nan)
    t = offroad.Terrain(z, 2.0)
    with pytest.raises(offroad.OffroadError, match=r"the goal \(3, 3\) is a nodata cell"):
        offroad.solve_grid(t, (3, 3), slope_limit=offroad.DRY_SLOPE_LIMIT)


# --- numbers ------------------------------------------------------------------------------------------

@pytest.mark.parametrize("option, value, needle", [
    ("--resolution", "0", "--resolution"), ("--resolution", "-1", "--resolution"),
    ("--resolution", "nan", "--resolution"), ("--resolution", "inf", "--resolution"),
    ("--resolution", "1e-9", "--resolution"),
    ("--resolution", "0.01", "max_cells"),  # a 0.01 m grid of a 160 x 120 m DEM: 192 M cells, over a low limit
    ("--weights", "abc", "--weights"), ("--weights", "-1,2", "--weights"), ("--weights", "0.5,0", "--weights"),
    ("--weights", "nan,1", "--weights"),
])
def test_hostile_plan_numbers(tmp_path, dem, option, value, needle, monkeypatch):
    monkeypatch.setattr(offroad.limits, "max_cells", 10_000_000)
    r = main_in_process(*plan_args(dem, tmp_path / "o"), option, value)
    assert_clean_error(r, "plan", needle, out=tmp_path / "o")


def test_a_raster_header_claiming_10_billion_cells_is_refused_up_front(tmp_path):
    big = tmp_path / "big.tif"
    from affine import Affine

    with rasterio.open(big, "w", driver="GTiff", width=100_000, height=100_000, count=1, dtype="float32",
                       crs="EPSG:32615", transform=Affine(1, 0, 500000, 0, -1, 5000000), tiled=True, compress="deflate",
                       SPARSE_OK="TRUE"):
        pass  # nothing written: a small file whose header says 100000 x 100000
    assert big.stat().st_size < 10_000_000
    r = main_in_process(*plan_args(big, tmp_path / "o"))
    assert_clean_error(r, "plan", str(big), "100000 x 100000", "max_cells", "OFFROAD_MAX_CELLS", out=tmp_path / "o")


@pytest.mark.parametrize("option, value, needle", [
    ("--control-rate", "-1", "--control-rate"), ("--control-rate", "nan", "--control-rate"),
    ("--control-rate", "inf", "--control-rate"), ("--control-rate", "1e12", "max_samples"),
    ("--v0", "0", "v0"), ("--v0", "-2", "v0"), ("--v0", "nan", "v0"), ("--v0", "inf", "v0"),
    ("--rho", "0", "rho"), ("--psi-dot-max", "-1", "psi"),
    ("--offset", "abc", "--offset"), ("--offset", "nan,0", "--offset"),
])
def test_hostile_simulate_numbers(tmp_path, option, value, needle):
    r = main_in_process("simulate", MINNESOTA, "--coords", "cell", "--start", "40,330", "--goal", "5,395",
                        "--out", tmp_path / "o", "--quiet", option, value)
    assert_clean_error(r, "simulate", needle, out=tmp_path / "o")


def test_simulate_start_equal_to_goal(tmp_path):
    r = main_in_process("simulate", MINNESOTA, "--coords", "cell", "--start", "40,330", "--goal", "40,330",
                        "--out", tmp_path / "o", "--quiet")
    assert_clean_error(r, "simulate", "same cell", out=tmp_path / "o")


def test_simulate_unreachable_goal_exits_3_and_writes_nothing(tmp_path):
    r = main_in_process("simulate", MINNESOTA, "--coords", "cell", "--start", "40,330", "--goal", "200,200",
                        "--condition", "wet", "--out", tmp_path / "o", "--quiet")
    assert r[0] == 3 and "goal unreachable" in r[2] and "Traceback" not in r[2]
    assert not (tmp_path / "o").exists() and staging_left(tmp_path) == []


# --- weather, config and files -----------------------------------------------------------------------

@pytest.mark.parametrize("extra, needle", [
    (["--weather", SEATTLE], "--weather needs --date"),
    (["--date", "2015-03-15"], "--date needs --weather"),
    (["--weather", SEATTLE, "--date", "2019-01-01"], "outside the weather record"),
    (["--weather", SEATTLE, "--date", "15/03/2015"], "YYYY-MM-DD"),
    (["--weather", DATA / "weather", "--date", "2015-03-15"], "weather"),
    (["--weather", "/nonexistent.csv", "--date", "2015-03-15"], "/nonexistent.csv"),
])
def test_weather_arguments(tmp_path, dem, extra, needle):
    r = main_in_process(*plan_args(dem, tmp_path / "o"), *extra)
    assert_clean_error(r, "plan", needle, out=tmp_path / "o")


def test_weather_is_read_before_the_terrain(tmp_path, monkeypatch):
    """A bad weather file fails before a large terrain is read."""
    import offroad.terrain

    def boom(*a, **k):
        raise AssertionError("the terrain was read before the weather was checked")

    monkeypatch.setattr(offroad.terrain, "load_terrain", boom)
    r = main_in_process(*plan_args(MINNESOTA, tmp_path / "o"), "--weather", SEATTLE, "--date", "2019-01-01")
    assert_clean_error(r, "plan", "outside the weather record", out=tmp_path / "o")


@pytest.mark.parametrize("text, needle", [
    ("not toml [", "not valid TOML"), ("[tpsm]\nv0 = -1\n", "v0"), ("[tpsm]\nspeed = 2\n", "unknown TPSM setting"),
    ("[other]\nv0 = 1\n", "no [tpsm] table"), ("[tpsm]\nv0 = true\n", "v0"), ("[tpsm]\nrho = nan\n", "rho"),
])
def test_config_files(tmp_path, text, needle):
    cfg = tmp_path / "c.toml"
    cfg.write_text(text)
    r = main_in_process("simulate", MINNESOTA, "--coords", "cell", "--start", "40,330", "--goal", "5,395",
                        "--config", cfg, "--out", tmp_path / "o", "--quiet")
    assert_clean_error(r, "simulate", str(cfg), needle, out=tmp_path / "o")


def test_missing_config_file(tmp_path):
    r = main_in_process("simulate", MINNESOTA, "--coords", "cell", "--start", "40,330", "--goal", "5,395",
                        "--config", tmp_path / "none.toml", "--out", tmp_path / "o", "--quiet")
    assert_clean_error(r, "simulate", "none.toml", out=tmp_path / "o")


@pytest.mark.parametrize("make, needle", [
    (lambda d: d / "missing.tif", "no such file"),
    (lambda d: d, "is a directory"),
    (lambda d: (d / "empty.tif").write_bytes(b"") and d / "empty.tif" or d / "empty.tif", "empty"),
    (lambda d: (d / "junk.tif").write_bytes(os.urandom(4000)) and d / "junk.tif", "not a raster"),
    (lambda d: (d / "text.asc").write_text("hello world\n") and d / "text.asc", "not a raster"),
])
def test_bad_terrain_files(tmp_path, make, needle):
    path = make(tmp_path)
    r = main_in_process(*plan_args(path, tmp_path / "o"))
    assert_clean_error(r, "plan", str(path), needle, out=tmp_path / "o")


@pytest.mark.parametrize("fraction", [0.05, 0.3, 0.6, 0.9])
def test_truncated_geotiff(tmp_path, dem, fraction):
    data = Path(dem).read_bytes()
    cut = tmp_path / "cut.tif"
    cut.write_bytes(data[:int(len(data) * fraction)])
    r = main_in_process(*plan_args(cut, tmp_path / "o"))
    assert_clean_error(r, "plan", str(cut), out=tmp_path / "o")


def test_non_utf8_path(tmp_path, dem):
    odd = Path(os.fsdecode(bytes(tmp_path) + b"/hills\xff.tif"))
    odd.write_bytes(Path(dem).read_bytes())
    r = main_in_process(*plan_args(odd, tmp_path / "o"))
    assert_clean_error(r, "plan", "UTF-8", out=tmp_path / "o")
    p = run_cli(*plan_args(odd, tmp_path / "o"))  # the message prints (stderr escapes the byte)
    assert_clean_error(p, "plan", "UTF-8", out=tmp_path / "o")


# --- the results folder: whole or nothing, never an input ----------------------------------------------

def test_out_is_a_file_or_an_input(tmp_path, dem):
    f = tmp_path / "file.txt"
    f.write_text("mine")
    assert_clean_error(main_in_process(*plan_args(dem, f)), "plan", "not a folder")
    assert f.read_text() == "mine"
    before = digest(dem)
    assert_clean_error(main_in_process(*plan_args(dem, dem)), "plan", "not a folder")
    assert digest(dem) == before


@pytest.mark.parametrize("name", ["values_dry_red.tif", "routes.geojson", "report.html", "terrain.png"])
def test_an_input_inside_out_with_an_output_name_is_refused_before_any_work(tmp_path, dem, name, monkeypatch):
    """The terrain lives in --out under a name the run would write (GDAL reads a GeoTIFF by its content)."""
    out = tmp_path / "o"
    out.mkdir()
    victim = out / name
    victim.write_bytes(Path(dem).read_bytes())
    (out / "notes.txt").write_text("keep me")
    import offroad.app.study

    monkeypatch.setattr(offroad.app.study, "solve_grid", lambda *a, **k: pytest.fail("solved before refusing"))
    r = main_in_process(*plan_args(victim, out))
    assert_clean_error(r, "plan", "refusing to overwrite the input", name)
    assert victim.read_bytes() == Path(dem).read_bytes() and (out / "notes.txt").read_text() == "keep me"
    assert sorted(p.name for p in out.iterdir()) == sorted([name, "notes.txt"])
    assert staging_left(tmp_path) == []


def test_an_existing_out_folder_keeps_other_files_and_gets_the_whole_set(tmp_path, dem):
    out = tmp_path / "o"
    out.mkdir()
    (out / "mine.txt").write_text("keep me")
    (out / "routes.geojson").write_text("old")
    code, _, err = main_in_process(*plan_args(dem, out))
    assert code == 0, err
    names = {p.name for p in out.iterdir()}
    assert {"mine.txt", "routes.geojson", "table_I.csv", "summary.json", "report.html", "values_dry_red.tif",
            "policy_dry_red.tif", "routes.png"} <= names
    assert (out / "mine.txt").read_text() == "keep me"
    assert json.loads((out / "routes.geojson").read_text())["type"] == "FeatureCollection"
    assert staging_left(tmp_path) == [] and staging_left(out) == []


@pytest.mark.parametrize("stage", ["plot_routes", "plot_terrain", "write_geotiff", "route_features"])
def test_a_failure_at_any_stage_publishes_nothing(tmp_path, dem, stage, monkeypatch):
    import offroad.output.io
    import offroad.output.plots
    import offroad.app.study

    def boom(*a, **k):
        raise RuntimeError(f"injected failure in {stage}")

    target = {"plot_routes": offroad.plots, "plot_terrain": offroad.plots, "write_geotiff": offroad.output.io,
              "route_features": offroad.app.study}[stage]
    monkeypatch.setattr(target, stage, boom)
    out = tmp_path / "deep" / "er" / "o"
    with pytest.raises(RuntimeError, match="injected"):
        main_in_process(*plan_args(dem, out))
    assert not out.exists() and not (tmp_path / "deep").exists()  # parents it created are removed too
    assert staging_left(tmp_path) == []


def test_an_interrupt_publishes_nothing(tmp_path, dem, monkeypatch):
    import offroad.app.study

    def interrupt(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(offroad.app.study, "route_features", interrupt)
    code, _, err = main_in_process(*plan_args(dem, tmp_path / "o"))
    assert code == 130 and "nothing was published" in err
    assert not (tmp_path / "o").exists() and staging_left(tmp_path) == []


def test_a_simulation_that_fails_late_publishes_nothing(tmp_path, monkeypatch):
    import offroad.app.study

    monkeypatch.setattr(offroad.app.study, "simulate_study", lambda *a, **k: (_ for _ in ()).throw(
        offroad.OffroadError("injected: the path cannot be driven")))
    r = main_in_process("simulate", MINNESOTA, "--coords", "cell", "--start", "40,330", "--goal", "5,395",
                        "--out", tmp_path / "o", "--quiet")
    assert_clean_error(r, "simulate", "injected", out=tmp_path / "o")


def test_concurrent_runs_into_one_folder_leave_one_whole_set(tmp_path, dem):
    out = tmp_path / "o"
    results = [None, None]

    def go(k):
        results[k] = run_cli(*plan_args(dem, out), "--condition", "both")

    threads = [threading.Thread(target=go, args=(k,)) for k in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=600)
    assert all(r is not None and r.returncode == 0 for r in results), [r.stderr for r in results if r]
    names = {p.name for p in out.iterdir()}
    assert {"values_dry_red.tif", "values_wet_red.tif", "routes.geojson", "summary.json", "report.html"} <= names
    assert staging_left(tmp_path) == [] and staging_left(out) == []
    with rasterio.open(out / "values_wet_red.tif") as ds:
        assert ds.read(1).shape == (60, 80)


# --- subprocess: a user's shell --------------------------------------------------------------------------

def test_subprocess_negative_coordinates_and_a_clean_error(tmp_path):
    p = run_cli("plan", BOULDER, "--crs", "EPSG:4326", "--start", "-105.5083,40.1217", "--goal", "-105.4875,40.1233",
                "--out", tmp_path / "ok", "--quiet", "--no-grids")
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "ok" / "routes.geojson").exists()
    p = run_cli("plan", BOULDER, "--crs", "EPSG:4326", "--start", "-105.5083,40.1217", "--goal", "-200,40",
                "--out", tmp_path / "bad", "--quiet")
    assert_clean_error(p, "plan", "--goal -200,40", out=tmp_path / "bad")


def test_subprocess_bad_argument_types_are_argparse_errors(tmp_path, dem):
    p = run_cli(*plan_args(dem, tmp_path / "o"), "--resolution", "abc")
    assert p.returncode == 2 and "invalid float value: 'abc'" in p.stderr and "Traceback" not in p.stderr
    assert not (tmp_path / "o").exists()


# --- simulate: success means the trajectory was driven to its end --------------------------------------

def test_simulate_that_stops_short_is_a_failure_exit_4_with_its_files(tmp_path):
    """A yaw-rate cap of 0.001 rad/s on 4 m fillets allows 0.004 m/s in the turns, below min_speed."""
    out = tmp_path / "o"
    code, stdout, err = main_in_process("simulate", MINNESOTA, "--coords", "cell", "--start", "40,330", "--goal",
                                        "5,395", "--psi-dot-max", "0.001", "--out", out, "--quiet", "--json")
    assert code == 4, err
    assert "did not drive the trajectory to its end" in err and "Traceback" not in err
    d = json.loads(stdout)
    assert d["ok"] is False and 0 < d["completed_fraction"] < 0.5
    assert d["end_time_s"] < d["trajectory_duration_s"] == d["duration_s"]
    assert "turn" in d["message"] and "psi_dot_max" in d["message"]
    for name in ("simulation.csv", "trajectory.csv", "tracking.png", "summary.json", "report.html"):
        assert (out / name).stat().st_size > 0
    assert "stopped at" in (out / "report.html").read_text()


def test_simulate_v0_above_the_first_corner_starts_at_the_lower_limit(tmp_path):
    code, stdout, err = main_in_process("simulate", MINNESOTA, "--coords", "cell", "--start", "40,330", "--goal",
                                        "5,395", "--v0", "12", "--psi-dot-max", "0.5", "--out", tmp_path / "o",
                                        "--quiet", "--json")
    assert code == 0, err
    d = json.loads(stdout)
    assert d["ok"] and d["completed_fraction"] == pytest.approx(1.0)
    import csv

    with open(tmp_path / "o" / "trajectory.csv", newline="") as f:
        speeds = [float(r["speed"]) for r in csv.DictReader(f)]
    assert speeds[0] < 12.0 and max(speeds) <= 12.0 + 1e-9


# --- flat, tiny and blocked terrains through the whole job -------------------------------------------------

@pytest.mark.parametrize("name, z, start, goal, code", [
    ("flat", np.full((40, 50), 123.0), "2,3", "35,45", 0),
    ("one_by_two", np.array([[10.0, 10.01]]), "0,0", "0,1", 0),
    ("two_by_one", np.array([[10.0], [10.01]]), "0,0", "1,0", 0),
    ("one_cell", np.array([[10.0]]), "0,0", "0,0", 0),
    ("two_by_two", np.array([[1.0, 1.01], [1.02, 1.03]]), "0,0", "1,1", 0),
    ("one_by_two_steep", np.array([[10.0, 10.15]]), "0,0", "0,1", 3),  # 0.075: dry yes, wet no move anywhere
    ("no_move_at_all", np.array([[0.0, 5.0], [10.0, 15.0]]), "0,0", "1,1", 3),
    ("cliff", np.array([[0.0, 0.0, 100.0, 100.0]] * 5), "2,0", "2,3", 3),
])
def test_flat_tiny_and_cut_off_terrains_give_the_whole_set(tmp_path, name, z, start, goal, code):
    dem = write_geotiff(tmp_path / f"{name}.tif", z, dtype="float64")
    out = tmp_path / "o"
    rc, stdout, err = main_in_process("plan", dem, "--coords", "cell", "--start", start, "--goal", goal,
                                      "--condition", "both", "--out", out, "--quiet", "--json")
    assert rc == code, err
    assert "Traceback" not in err
    d = json.loads(stdout)
    for f in ("routes.geojson", "table_I.csv", "table_I.md", "summary.json", "report.html", "routes.png",
              "values_dry_red.tif", "policy_wet_red.tif", "values_dry_red.png"):
        assert (out / f).stat().st_size > 0, f
    html = (out / "report.html").read_text()
    assert "no obstacle cells" in html and not (out / "obstacles.png").exists()  # an empty map is one line
    if name == "flat":
        assert all(r["reachable"] and r["max_slope_deg"] == 0 for r in d["rows"])
    if name in ("cliff", "no_move_at_all"):
        assert not any(r["reachable"] for r in d["rows"])
    if name == "one_by_two_steep":
        dry, wet = d["rows"]
        assert dry["reachable"] and dry["alpha_m"] is not None
        assert not wet["reachable"] and wet["alpha_m"] is None and "no move at all is allowed" in wet["reason"]
    if name == "one_cell":
        assert all(r["reachable"] and r["length_m"] == 0 for r in d["rows"])


def test_a_terrain_blocked_but_for_a_corridor(tmp_path):
    z = hills(30, 40)
    blocked = np.ones((30, 40), dtype=bool)
    blocked[15, :] = False  # one free row
    z[blocked] = -9999.0
    dem = write_geotiff(tmp_path / "corridor.tif", z, nodata=-9999.0)
    rc, stdout, err = main_in_process("plan", dem, "--coords", "cell", "--start", "15,0", "--goal", "15,39",
                                      "--out", tmp_path / "o", "--quiet", "--json")
    assert rc == 0, err
    row = json.loads(stdout)["rows"][0]
    assert row["cell_count"] == 40 and row["length_m"] == pytest.approx(39 * 2.0)
    assert (tmp_path / "o" / "obstacles.png").stat().st_size > 0


def test_a_start_speed_the_path_cannot_allow_is_refused_and_nothing_is_written(tmp_path):
    cfg = tmp_path / "fast.toml"
    cfg.write_text("[tpsm]\nv0 = 3.0\nrho = 4.0\npsi_dot_max = 0.5\nv_start = 40.0\n")
    r = main_in_process("simulate", MINNESOTA, "--coords", "cell", "--start", "40,330", "--goal", "5,395",
                        "--config", cfg, "--out", tmp_path / "o", "--quiet")
    assert_clean_error(r, "simulate", "v_start", out=tmp_path / "o")
