"""Outputs as GIS and data users open them: GeoJSON with null metrics, Cloud Optimized GeoTIFFs.

The COG layout is checked twice: with GDAL (through rasterio: tiles,
overviews, compression, nodata, GDAL's own ``LAYOUT=COG``) and by reading the
TIFF structure directly (every IFD before the first tile's data, overviews'
tiles before the full-resolution ones, GDAL's ghost header), independently of
GDAL.
"""
from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np
import pytest
import rasterio

import offroad
import offroad.app.demo
from adversarial import hills, main_in_process, write_geotiff

TAGS = {256: "width", 257: "length", 259: "compression", 322: "tile_width", 323: "tile_length", 324: "tile_offsets",
        339: "sample_format", 258: "bits", 254: "subfile_type", 42113: "nodata"}
TYPES = {1: ("B", 1), 2: ("s", 1), 3: ("H", 2), 4: ("I", 4), 5: ("II", 8), 12: ("d", 8), 16: ("Q", 8), 17: ("q", 8)}


def tiff_ifds(path: Path):
    """The IFDs of a TIFF or BigTIFF: [(ifd offset, {tag name: values})], plus the bytes after the header."""
    b = Path(path).read_bytes()
    end = {b"II": "<", b"MM": ">"}[b[:2]]
    magic = struct.unpack(end + "H", b[2:4])[0]
    big = magic == 43
    off = struct.unpack(end + ("Q" if big else "I"), b[8:16] if big else b[4:8])[0]
    head = b[16 if big else 8:off]
    ifds = []
    while off:
        n = struct.unpack(end + ("Q" if big else "H"), b[off:off + (8 if big else 2)])[0]
        p = off + (8 if big else 2)
        entry = 20 if big else 12
        tags = {}
        for k in range(n):
            e = b[p + k * entry:p + (k + 1) * entry]
            tag, typ = struct.unpack(end + "HH", e[:4])
            count = struct.unpack(end + ("Q" if big else "I"), e[4:12] if big else e[4:8])[0]
            fmt, size = TYPES.get(typ, ("B", 1))
            inline = 8 if big else 4
            raw = e[12:] if big else e[8:]
            if size * count > inline:
                at = struct.unpack(end + ("Q" if big else "I"), raw)[0]
                raw = b[at:at + size * count]
            if tag in TAGS and typ != 2:
                tags[TAGS[tag]] = struct.unpack(end + fmt * count, raw[:size * count])
            elif tag in TAGS:
                tags[TAGS[tag]] = raw[:count].rstrip(b"\0").decode()
        ifds.append((off, tags))
        q = p + n * entry
        off = struct.unpack(end + ("Q" if big else "I"), b[q:q + (8 if big else 4)])[0]
    return ifds, head


def assert_cog(path: Path, *, dtype: str, nodata, overviews: bool):
    with rasterio.open(path) as ds:
        assert ds.dtypes[0] == dtype
        assert ds.profile["tiled"] and ds.block_shapes[0][0] in (256, 512)
        assert ds.compression is not None and ds.compression.name.lower() == "deflate"
        s = ds.tags(ns="IMAGE_STRUCTURE")
        assert s.get("LAYOUT") == "COG", s
        if nodata is not None and np.isnan(nodata):
            assert np.isnan(ds.nodata)
        else:
            assert ds.nodata == nodata
        assert bool(ds.overviews(1)) == overviews
    ifds, head = tiff_ifds(path)
    assert b"LAYOUT=IFDS_BEFORE_DATA" in head and b"BLOCK_ORDER=ROW_MAJOR" in head  # GDAL's COG ghost area
    first_data = min(min(t["tile_offsets"]) for _, t in ifds if "tile_offsets" in t)
    assert all(off < first_data for off, _ in ifds), "an IFD comes after image data: not cloud optimized"
    widths = [t["width"][0] for _, t in ifds]
    assert widths == sorted(widths, reverse=True) and len(ifds) == (1 + len(rasterio.open(path).overviews(1)))
    if overviews:  # the smallest overview's tiles come first, the full resolution's last
        starts = [min(t["tile_offsets"]) for _, t in ifds]
        assert starts == sorted(starts, reverse=True)
    return ifds


@pytest.fixture(scope="module")
def big_dem(tmp_path_factory):
    """A 600 x 700 DEM (more than one 512-cell tile a side, so the grids get overviews), with a lake."""
    d = tmp_path_factory.mktemp("big")
    z = hills(600, 700, amplitude=2.0)
    z[250:330, 300:380] = -9999.0  # nodata
    return write_geotiff(d / "dem.tif", z, nodata=-9999.0, dtype="float32")


def test_grids_are_cloud_optimized_geotiffs(tmp_path, big_dem):
    code, _, err = main_in_process("plan", big_dem, "--coords", "cell", "--start", "20,20", "--goal", "580,680",
                                   "--condition", "both", "--out", tmp_path / "o", "--quiet")
    assert code in (0, 3), err  # the wet limit may cut the goal off: the grids are written all the same
    t = offroad.load_terrain(big_dem)
    for cond, limit in (("dry", offroad.DRY_SLOPE_LIMIT), ("wet", offroad.WET_SLOPE_LIMIT)):
        v_path, p_path = tmp_path / "o" / f"values_{cond}_red.tif", tmp_path / "o" / f"policy_{cond}_red.tif"
        assert_cog(v_path, dtype="float32", nodata=float("nan"), overviews=True)
        assert_cog(p_path, dtype="uint8", nodata=0, overviews=True)
        sol = offroad.solve_grid(t, (580, 680), slope_limit=limit)
        with rasterio.open(v_path) as ds:
            assert ds.crs == rasterio.crs.CRS.from_epsg(32615) and ds.transform == t.transform
            v = ds.read(1)
            ovr = ds.read(1, out_shape=(300, 350))  # the first overview, averaged
            assert "cost to go" in (ds.descriptions[0] or "")
        finite = np.isfinite(sol.values)
        np.testing.assert_array_equal(np.isnan(v), ~finite)
        np.testing.assert_array_equal(v[finite], sol.values[finite].astype(np.float32))
        blocks = sol.values.reshape(300, 2, 350, 2).transpose(0, 2, 1, 3).reshape(300, 350, 4)
        full = np.isfinite(blocks).all(axis=2)
        np.testing.assert_allclose(ovr[full], blocks[full].mean(axis=1), rtol=1e-5)
        with rasterio.open(p_path) as ds:
            np.testing.assert_array_equal(ds.read(1), sol.policy)


def test_float64_grids_on_request(tmp_path, big_dem):
    code, _, err = main_in_process("plan", big_dem, "--coords", "cell", "--start", "20,20", "--goal", "580,680",
                                   "--grid-dtype", "float64", "--out", tmp_path / "o", "--quiet")
    assert code == 0, err
    assert_cog(tmp_path / "o" / "values_dry_red.tif", dtype="float64", nodata=float("nan"), overviews=True)
    sol = offroad.solve_grid(offroad.load_terrain(big_dem), (580, 680), slope_limit=offroad.DRY_SLOPE_LIMIT)
    with rasterio.open(tmp_path / "o" / "values_dry_red.tif") as ds:
        v = ds.read(1)
    np.testing.assert_array_equal(v[np.isfinite(v)], sol.values[np.isfinite(sol.values)])  # bit for bit


@pytest.mark.parametrize("shape", [(1, 1), (1, 2), (3, 700), (700, 3), (513, 1025)])
def test_cog_writer_on_odd_shapes(tmp_path, shape):
    from offroad.output.io import write_geotiff as write_cog

    t = offroad.Terrain(np.zeros(shape), 1.0)
    a = np.arange(shape[0] * shape[1], dtype=np.float64).reshape(shape)
    a[0, 0] = np.inf
    write_cog(tmp_path / "a.tif", a, t, nodata=float("nan"), dtype="float32",
              convert=lambda s: np.where(np.isfinite(s), s, np.nan))
    with rasterio.open(tmp_path / "a.tif") as ds:
        b = ds.read(1)
        assert ds.tags(ns="IMAGE_STRUCTURE").get("LAYOUT") == "COG"
    assert np.isnan(b[0, 0]) and np.array_equal(b.ravel()[1:], a.ravel()[1:].astype(np.float32))
    assert [p.name for p in tmp_path.iterdir()] == ["a.tif"]  # no temporaries left


def test_geojson_unreachable_routes_have_null_metrics_and_every_end_is_located(tmp_path):
    minnesota = offroad.app.demo.embedded("minnesota_lidar_1m.tif")
    code, _, err = main_in_process("plan", minnesota, "--coords", "cell", "--start", "40,330", "--goal", "5,395",
                                   "--goal", "200,200", "--condition", "both", "--no-grids", "--out", tmp_path / "o",
                                   "--quiet")
    assert code == 3, err
    fc = json.loads((tmp_path / "o" / "routes.geojson").read_text())
    t = offroad.load_terrain(minnesota)
    by = {(f["properties"]["name"], f["properties"]["condition"]): f for f in fc["features"]}
    blue_wet = by[("green", "wet")]["properties"]  # (200, 200) is the second goal: named green
    assert blue_wet["reachable"] is False and by[("green", "wet")]["geometry"] is None
    for k in ("length_m", "cost", "mean_slope_deg", "max_slope_deg", "elevation_gain_m", "elevation_loss_m",
              "cell_count"):
        assert blue_wet[k] is None, k
    assert blue_wet["reason"] and "no connection" in blue_wet["reason"]
    red = by[("red", "dry")]
    assert red["properties"]["reachable"] is True and red["properties"]["length_m"] > 0
    for f in fc["features"]:
        p = f["properties"]
        for end in ("start", "goal"):
            r, c = p[end]
            lon, lat = t.lonlat_of(r, c)
            x, y = t.xy_of(r, c)
            assert p[f"{end}_lonlat"] == pytest.approx([float(lon), float(lat)], abs=1e-12)
            assert p[f"{end}_xy"] == pytest.approx([float(x), float(y)], abs=1e-9)
        if f["geometry"]:
            assert f["geometry"]["coordinates"][0] == pytest.approx(p["start_lonlat"], abs=1e-12)
            assert f["geometry"]["coordinates"][-1] == pytest.approx(p["goal_lonlat"], abs=1e-12)
    # a filter on cost never picks an unreachable route
    cheap = [f for f in fc["features"] if f["properties"]["cost"] is not None and f["properties"]["cost"] < 1e9]
    assert all(f["properties"]["reachable"] for f in cheap) and len(cheap) == 3


def test_geojson_of_a_terrain_without_crs_gives_map_coordinates(tmp_path):
    z = hills(30, 40)
    t = offroad.Terrain(z, 2.0)
    sol = offroad.solve_grid(t, (25, 35), slope_limit=offroad.DRY_SLOPE_LIMIT)
    from offroad.output.io import route_features

    fc = route_features(t, [{"route": sol.route((2, 3)), "start": [2, 3], "goal": [25, 35]}])
    p = fc["features"][0]["properties"]
    assert fc["terrain_crs"] is None and "map x, y" in fc["coordinates"]
    assert p["start_lonlat"] is None and p["start_xy"] == [6.0, -4.0]


def test_the_layout_check_tells_a_plain_geotiff_from_a_cog(tmp_path):
    """The oracle can fail: a tiled GeoTIFF written band by band (not by the COG driver) is refused."""
    p = write_geotiff(tmp_path / "plain.tif", hills(600, 700), tiled=True, blockxsize=512, blockysize=512,
                      compress="deflate")
    with rasterio.open(p, "r+") as ds:
        ds.build_overviews([2], rasterio.enums.Resampling.average)
    with pytest.raises(AssertionError):
        assert_cog(p, dtype="float64", nodata=None, overviews=True)
    ifds, head = tiff_ifds(p)
    assert b"LAYOUT=IFDS_BEFORE_DATA" not in head
