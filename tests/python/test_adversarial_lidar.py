"""Corrupt and edge-case LAS/LAZ files and hostile arguments to the LiDAR gridding.

Every case asserts the class of its outcome: a clean :class:`offroad.OffroadError`
(not a dependency's exception) whose one-line, printable message names the file
or the argument and the bad value, or a correct result, checked against a
plain-Python gridding of the points laspy reads (an independent reader path:
``laspy.read`` of the whole file, one point at a time in Python).
"""
from __future__ import annotations

import io
import math
import os
import re
import struct
import subprocess
import sys
import warnings
from collections import defaultdict
from pathlib import Path

import laspy
import numpy as np
import pyproj
import pytest

import offroad

CRS = "EPSG:6339"  # NAD83(2011) / UTM zone 10N, metres
X0, Y0 = 500_000.0, 4_870_000.0
REPO = Path(__file__).resolve().parents[2]

# byte offsets of LAS header fields (LAS 1.4 R15, table 3; the same in 1.0-1.3 up to byte 227)
OFF_POINT_COUNT_LEGACY = 107
OFF_SCALES, OFF_OFFSETS, OFF_BOUNDS = 131, 155, 179  # 3 doubles each; bounds: max x, min x, max y, min y, max z, min z
OFF_POINT_COUNT_14 = 247  # uint64, LAS 1.4


# --- files ------------------------------------------------------------------------------------------------
def points(n=600, seed=0, size=20.0, classes=(2, 2, 2, 3, 4, 5, 6, 9, 7, 18)):
    rng = np.random.default_rng(seed)
    x = X0 + rng.uniform(0, size, n)
    y = Y0 + rng.uniform(0, size, n)
    cls = rng.choice(np.array(classes, dtype=np.uint8), n)
    z = 100.0 + 0.05 * (x - X0) - 0.02 * (y - Y0) + np.where(np.isin(cls, (3, 4, 5, 6)), rng.uniform(0, 6, n), 0.0)
    return x, y, z, cls


def write_tile(path: Path, x, y, z, cls, *, point_format=6, version="1.4", crs=CRS, vlrs=()) -> Path:
    h = laspy.LasHeader(point_format=point_format, version=version)
    h.scales = np.array([0.01, 0.01, 0.01])
    h.offsets = np.array([X0, Y0, 0.0])
    if crs is not None:
        h.add_crs(pyproj.CRS.from_user_input(crs))
    for v in vlrs:
        h.vlrs.append(v)
    las = laspy.LasData(h)
    las.x, las.y, las.z = np.asarray(x, float), np.asarray(y, float), np.asarray(z, float)
    las.classification = np.asarray(cls, np.uint8)
    las.write(path)
    return path


def patch(path: Path, offset: int, fmt: str, *values) -> Path:
    data = bytearray(path.read_bytes())
    struct.pack_into(fmt, data, offset, *values)
    path.write_bytes(bytes(data))
    return path


KINDS = {"las14": (".las", 6, "1.4"), "laz14": (".laz", 6, "1.4"), "las12": (".las", 1, "1.2"), "laz12": (".laz", 1, "1.2")}


@pytest.fixture(scope="module")
def base(tmp_path_factory):
    """One small tile per kind (LAS/LAZ, point format 6 in LAS 1.4 and 1 in LAS 1.2), with its terrain."""
    d = tmp_path_factory.mktemp("base")
    out = {}
    for name, (suffix, fmt, ver) in KINDS.items():
        path = write_tile(d / f"tile_{name}{suffix}", *points(), point_format=fmt, version=ver)
        out[name] = (path, offroad.load_terrain(path, resolution=1.0))
    return out


# --- the reference: a plain-Python gridding of what laspy reads ------------------------------------------
def reference(path: Path, t: offroad.Terrain, vegetation_height=1.0, keep=None):
    """Expected elevation (no hole filling) and obstacles on ``t``'s grid, binned point by point in Python."""
    las = laspy.read(path, laz_backend=laspy.LazBackend.Lazrs)  # the sequential decoder: no abort on garbage
    sx, sy = t.map_cell_size
    west, north = t.transform.c, t.transform.f
    rows, cols = t.shape
    pts = list(zip(np.asarray(las.x).tolist(), np.asarray(las.y).tolist(), np.asarray(las.z).tolist(),
                   np.asarray(las.classification).tolist()))
    if keep is not None:
        pts = [q for q in pts if keep(q[0], q[1])]
    cells = defaultdict(list)
    for x, y, z, c in pts:
        r, k = int((north - y) // sy), int((x - west) // sx)
        assert 0 <= r <= rows and 0 <= k <= cols  # every point lands on the grid (the last row/col: the edge)
        cells[(min(r, rows - 1), min(k, cols - 1))].append((c, z))
    has_ground = any(c == 2 for _, _, _, c in pts)
    elev = np.full((rows, cols), np.nan)
    for rc, cz in cells.items():
        g = [z for c, z in cz if c == 2] if has_ground else [z for c, z in cz if c not in (7, 18)]
        if g:
            elev[rc] = sum(g) / len(g) if has_ground else min(g)
    return elev, cells, len(pts)


def assert_matches_reference(t, path, vegetation_height=1.0, keep=None, z_factor=1.0):
    """Measured cells, nodata and every obstacle code as the reference has them (``t`` built without filling
    or with it: the filled cells are checked to be holes of the reference)."""
    elev, cells, n = reference(path, t, vegetation_height, keep)
    elev = elev * z_factor
    assert t.info["points"] == n
    measured = np.isfinite(elev)
    np.testing.assert_allclose(t.elevation[measured], elev[measured], rtol=1e-12, atol=0)
    filled = np.isfinite(t.elevation) & ~measured
    assert t.info["filled_fraction"] == pytest.approx(filled.mean())
    assert t.info["measured_fraction"] == pytest.approx(measured.mean())
    expect = np.where(np.isfinite(t.elevation), 0, 1).astype(np.uint8)
    for (r, c), cz in cells.items():
        codes = [expect[r, c]] if expect[r, c] else []
        if any(k == 9 for k, _ in cz):
            codes.append(2)
        if any(k == 6 for k, _ in cz):
            codes.append(3)
        if np.isfinite(t.elevation[r, c]) and any(k in (3, 4, 5) and z * z_factor - t.elevation[r, c] > vegetation_height
                                                  for k, z in cz):
            codes.append(4)
        expect[r, c] = min(codes) if codes else 0
    np.testing.assert_array_equal(t.obstacles, expect)


def assert_alignment(t, path, res):
    """The documented grid: west on a multiple of the cell at or below the points, north at or above."""
    las = laspy.read(path)
    x, y = np.asarray(las.x), np.asarray(las.y)
    sx, sy = t.map_cell_size
    assert (sx, sy) == (res, res)
    assert t.transform.c == math.floor(x.min() / sx) * sx
    north = math.ceil(y.max() / sy) * sy
    assert t.transform.f == (north + sy if north == y.max() else north)
    assert t.transform.c + t.shape[1] * sx > x.max() and t.transform.f - t.shape[0] * sy <= y.min()


def clean_error(raised, *needles):
    """The exception (or ``pytest.raises``' ExceptionInfo of it) is offroad's own, on one printable line, naming
    each of ``needles`` (regexes)."""
    e = raised.value if isinstance(raised, pytest.ExceptionInfo) else raised
    assert type(e) is offroad.OffroadError, f"{type(e).__module__}.{type(e).__name__}: {e}"
    msg = str(e)
    msg.encode("utf-8")  # printable: no lone surrogates
    assert "\n" not in msg and "Traceback" not in msg
    for n in needles:
        assert re.search(n, msg), f"{n!r} not in {msg!r}"
    return msg


def name_of(path: Path) -> str:
    return re.escape(path.name)


# --- truncation -------------------------------------------------------------------------------------------
def cut_offsets(path: Path):
    """Offsets inside the header, the VLRs, the point records and (LAZ) the chunk table."""
    with laspy.open(path) as r:
        h = r.header
    size = path.stat().st_size
    start = h.offset_to_point_data
    header_size = 375 if h.version.minor >= 4 else 227
    record = h.point_format.size
    cuts = {1, 3, 4, 50, 100, 130, 226, header_size - 1, header_size, header_size + 30, (header_size + start) // 2,
            start - 1, start, start + 1, start + record // 2, start + record, (start + size) // 2, size - record - 1,
            size - 1}
    if h.are_points_compressed:  # the chunk-table offset (8 bytes at the start of the points) and the table at the end
        cuts |= {start + 4, start + 7, start + 8, start + 9, size - 4, size - 8, size - 9, size - 16}
    return sorted(c for c in cuts if 0 < c < size)


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_truncated_files_end_in_a_clean_error_naming_the_file(base, kind, tmp_path):
    path, full = base[kind]
    data = path.read_bytes()
    n_err = 0
    for cut in cut_offsets(path):
        p = tmp_path / f"cut_{cut}{path.suffix}"
        p.write_bytes(data[:cut])
        try:
            t = offroad.load_terrain(p, resolution=1.0)
        except Exception as exc:  # noqa: BLE001 - classified below
            clean_error(exc, name_of(p), r"truncated|not a LAS/LAZ file")
            with pytest.raises(Exception) as again:
                offroad.lidar_info(p)
            clean_error(again, name_of(p))
            n_err += 1
        else:  # only a whole copy may load, and then as the file does
            np.testing.assert_array_equal(t.elevation, full.elevation)
            np.testing.assert_array_equal(t.obstacles, full.obstacles)
    assert n_err == len(cut_offsets(path))  # every cut loses points or the LAZ chunk table


def test_zero_byte_and_random_files(tmp_path):
    rng = np.random.default_rng(3)
    cases = {"empty.laz": b"", "empty.las": b"", "random.laz": rng.bytes(5000), "random.las": rng.bytes(300),
             "signature_only.las": b"LASF", "signature_zeros.laz": b"LASF" + bytes(400),
             "signature_random.laz": b"LASF" + rng.bytes(2000), "text.las": b"x,y,z\n1,2,3\n" * 40}
    for name, data in cases.items():
        p = tmp_path / name
        p.write_bytes(data)
        with pytest.raises(Exception) as e:
            offroad.load_terrain(p)
        clean_error(e, name_of(p), r"empty|not a LAS/LAZ file|truncated|header")
        with pytest.raises(Exception) as e:
            offroad.terrain.lidar.grid_lidar(p)
        clean_error(e, name_of(p))


@pytest.mark.parametrize("seed", range(12))
def test_fuzzed_headers_end_in_a_clean_error_or_the_points_laspy_reads(base, seed, tmp_path):
    """Random bytes of the header and VLRs changed: offroad either refuses the file cleanly or grids exactly
    the points laspy reads from it."""
    rng = np.random.default_rng(seed)
    path, _ = base[sorted(KINDS)[seed % 4]]
    data = bytearray(path.read_bytes())
    with laspy.open(path) as r:
        start = r.header.offset_to_point_data
    for i in rng.integers(4, start, size=int(rng.integers(1, 6))):  # the signature stays
        data[i] = int(rng.integers(0, 256))
    p = tmp_path / f"fuzz{path.suffix}"
    p.write_bytes(bytes(data))
    with warnings.catch_warnings(record=True) as caught:  # what laspy could not parse is reported, not fatal
        warnings.simplefilter("always")
        try:
            t = offroad.load_terrain(p, resolution=1.0, crs=CRS, fill_holes=False)
        except Exception as exc:  # noqa: BLE001
            clean_error(exc, name_of(p))
            t = None
    assert all(issubclass(w.category, offroad.OffroadWarning) and p.name in str(w.message) for w in caught)
    if t is not None:
        assert_matches_reference(t, p)


# --- header fields ----------------------------------------------------------------------------------------
BAD_SCALES = [math.nan, math.inf, -math.inf, 0.0, -0.01, 1e300]
BAD_OFFSETS = [math.nan, math.inf, -math.inf, 1e300, -2e9]


@pytest.mark.parametrize("kind", ["las14", "laz12"])
def test_garbage_scales_and_offsets_are_refused_naming_the_field_and_value(base, kind, tmp_path):
    path, _ = base[kind]
    n = 0
    for axis in range(3):
        name = "xyz"[axis]
        for field, offset, values in (("scale", OFF_SCALES, BAD_SCALES), ("offset", OFF_OFFSETS, BAD_OFFSETS)):
            for v in values:
                p = tmp_path / f"bad_{field}_{name}{path.suffix}"
                p.write_bytes(path.read_bytes())
                patch(p, offset + 8 * axis, "<d", v)
                with pytest.raises(Exception) as e:
                    offroad.load_terrain(p, resolution=1.0)
                if field == "scale" and v == 1e300:  # finite and > 0, but the coordinates it makes are not
                    clean_error(e, name_of(p), rf"{name} coordinates", r"scale 1e\+300", "expected map coordinates")
                else:
                    clean_error(e, name_of(p), rf"header's {name} {field}", re.escape(repr(v)), "expected")
                with pytest.raises(Exception) as e:
                    offroad.lidar_info(p)
                clean_error(e, name_of(p))
                n += 1
    assert n == 3 * (len(BAD_SCALES) + len(BAD_OFFSETS))


@pytest.mark.parametrize("kind", sorted(KINDS))
def test_point_count_larger_than_the_data(base, kind, tmp_path):
    path, _ = base[kind]
    with laspy.open(path) as r:
        h = r.header
    for factor in (2, 1000):
        p = tmp_path / f"count{path.suffix}"
        p.write_bytes(path.read_bytes())
        count = h.point_count * factor + 1
        if h.version.minor >= 4:
            patch(p, OFF_POINT_COUNT_14, "<Q", count)
        else:
            patch(p, OFF_POINT_COUNT_LEGACY, "<I", count)
        with pytest.raises(Exception) as e:
            offroad.load_terrain(p, resolution=1.0)
        clean_error(e, name_of(p), "truncated", f"{count:,}")


def no_chunk_table(path: Path, out: Path, how: str) -> Path:
    """A copy of a LAZ file as a writer leaves it when it cannot write the chunk table where it belongs:
    "self" (stopped before writing it: the offset to the table points at itself, LASzip's mark), "-1" (writing
    to a stream: offset -1 and, as here, no table), "-1 at end" (offset -1, the table and its offset at the end)."""
    with laspy.open(path) as r:
        start = r.header.offset_to_point_data
    data = bytearray(path.read_bytes())
    table_at = struct.unpack_from("<q", data, start)[0]
    if how == "-1 at end":
        struct.pack_into("<q", data, start, -1)
        data += struct.pack("<q", table_at)
    else:
        del data[table_at:]
        struct.pack_into("<q", data, start, start if how == "self" else -1)
    out.write_bytes(bytes(data))
    return out


@pytest.mark.parametrize("kind", ["laz14", "laz12"])
@pytest.mark.parametrize("how", ["self", "-1", "-1 at end"])
def test_a_laz_without_a_chunk_table_is_read_in_sequence(base, kind, how, tmp_path):
    path, full = base[kind]
    p = no_chunk_table(path, tmp_path / "notable.laz", how)
    t = offroad.load_terrain(p, resolution=1.0)
    np.testing.assert_array_equal(t.elevation, full.elevation)
    np.testing.assert_array_equal(t.obstacles, full.obstacles)
    assert offroad.lidar_info(p)["points"] == full.info["points"]
    if how != "-1 at end":  # cut inside the points: a clean error, not a lazrs one
        cut = tmp_path / "notable_cut.laz"
        cut.write_bytes(p.read_bytes()[:-200])
        with pytest.raises(Exception) as e:
            offroad.load_terrain(cut, resolution=1.0)
        clean_error(e, name_of(cut), "truncated")


@pytest.mark.parametrize("kind", ["laz14", "laz12"])
def test_laz_point_arrays_grow_when_the_count_is_not_trusted(base, kind, monkeypatch):
    """A LAZ header's count is taken for the allocation only while the file could hold that many points;
    otherwise the arrays start at one chunk and grow (here: chunks of 64 points, no count trusted)."""
    path, full = base[kind]
    monkeypatch.setattr(offroad.terrain.lidar, "_POINTS_PER_BYTE", 0)
    monkeypatch.setattr(offroad.terrain.lidar, "_CHUNK", 64)
    caps = []
    gather = offroad.terrain.lidar._gather

    def spy(p, chunks, n, cap):
        caps.append((n, cap))
        return gather(p, chunks, n, cap)

    monkeypatch.setattr(offroad.terrain.lidar, "_gather", spy)
    t = offroad.load_terrain(path, resolution=1.0)
    assert caps == [(full.info["points"], 64)] and t.info["points"] == full.info["points"] > 4 * 64
    np.testing.assert_array_equal(t.elevation, full.elevation)
    np.testing.assert_array_equal(t.obstacles, full.obstacles)


@pytest.mark.parametrize("kind", ["laz14", "laz12"])
def test_a_garbage_point_count_without_a_chunk_table_is_refused_not_allocated(base, kind, tmp_path):
    """No chunk table to check the header's count against: a count no file of this size can hold is refused
    before any allocation (no numpy MemoryError), and garbage after the points (zeros, which lazrs decodes to
    points by the million) ends in a clean error."""
    path, _ = base[kind]
    p = no_chunk_table(path, tmp_path / "count.laz", "-1")
    with laspy.open(path) as r:
        n = r.header.point_count
    for count in (2 ** 62, 2 ** 40):
        if kind == "laz14":
            patch(p, OFF_POINT_COUNT_14, "<Q", count)
        else:
            patch(p, OFF_POINT_COUNT_LEGACY, "<I", min(count, 2 ** 32 - 1))
        with pytest.raises(Exception) as e:
            offroad.load_terrain(p, resolution=1.0)
        clean_error(e, name_of(p), "no chunk table", f"{min(count, 2 ** 32 - 1) if kind == 'laz12' else count:,}")
    q = tmp_path / "zeros.laz"  # a plausible count over a zero tail
    q.write_bytes(p.read_bytes() + bytes(200_000))
    if kind == "laz14":
        patch(q, OFF_POINT_COUNT_14, "<Q", 5_000_000)
    else:
        patch(q, OFF_POINT_COUNT_LEGACY, "<I", 5_000_000)
    with pytest.raises(Exception) as e:
        offroad.load_terrain(q, resolution=1.0)
    clean_error(e, name_of(q), r"truncated|not points")
    assert n < 5_000_000


def test_garbage_vlr_counts_over_a_zero_tail_are_refused_at_once(base, tmp_path):
    """Counts of (extended) VLRs the file's size allows at their smallest, over zeros: laspy would read each
    (minutes); more than offroad's cap is refused before laspy reads any."""
    import time

    path, _ = base["las14"]
    size = path.stat().st_size
    p = tmp_path / "evlrs.las"
    p.write_bytes(path.read_bytes())
    n = 200_000
    os.truncate(p, size + 60 * n)  # sparse zeros: 200,000 empty extended VLRs
    patch(p, 235, "<QI", size, n)
    t0 = time.perf_counter()
    with pytest.raises(Exception) as e:
        offroad.load_terrain(p, resolution=1.0)
    clean_error(e, name_of(p), f"{n:,} extended VLRs", "at most 10,000")
    q = tmp_path / "vlrs.las"  # the same with VLRs: the points moved past 200,000 empty ones
    with laspy.open(path) as r:
        start, header_size = r.header.offset_to_point_data, 375
    data = path.read_bytes()
    q.write_bytes(data[:header_size] + bytes(54 * n) + data[start:])
    patch(q, 96, "<II", header_size + 54 * n, n)
    with pytest.raises(Exception) as e:
        offroad.load_terrain(q, resolution=1.0)
    clean_error(e, name_of(q), f"{n:,} variable-length records", "at most 10,000")
    assert time.perf_counter() - t0 < 10


@pytest.mark.parametrize("kind", ["las12", "laz14"])
def test_point_count_smaller_than_the_data_grids_the_announced_points(base, kind, tmp_path):
    path, _ = base[kind]
    with laspy.open(path) as r:
        h = r.header
    p = tmp_path / f"fewer{path.suffix}"
    p.write_bytes(path.read_bytes())
    if h.version.minor >= 4:
        patch(p, OFF_POINT_COUNT_14, "<Q", h.point_count - 100)
    else:
        patch(p, OFF_POINT_COUNT_LEGACY, "<I", h.point_count - 100)
    t = offroad.load_terrain(p, resolution=1.0, fill_holes=False)
    assert t.info["points"] == h.point_count - 100
    assert_matches_reference(t, p)


def test_points_outside_the_header_bounds_are_gridded_and_reported(base, tmp_path):
    path, full = base["laz14"]
    p = tmp_path / "bounds.laz"
    p.write_bytes(path.read_bytes())
    # header box: the middle of the tile only (max x, min x, max y, min y, max z, min z)
    patch(p, OFF_BOUNDS, "<6d", X0 + 12, X0 + 8, Y0 + 12, Y0 + 8, 100.5, 100.4)
    with pytest.warns(offroad.OffroadWarning, match=r"bounds\.laz: the header's bounds do not hold all the points"):
        t = offroad.load_terrain(p, resolution=1.0)
    np.testing.assert_array_equal(t.elevation, full.elevation)
    np.testing.assert_array_equal(t.obstacles, full.obstacles)
    assert t.transform == full.transform
    info = offroad.lidar_info(p)
    assert any("header's bounds" in w for w in info["warnings"])
    las = laspy.read(p)
    assert info["bounds"] == [float(np.min(las.x)), float(np.min(las.y)), float(np.max(las.x)), float(np.max(las.y))]
    patch(p, OFF_BOUNDS, "<6d", *([math.nan] * 6))  # NaN bounds: the same
    with pytest.warns(offroad.OffroadWarning, match="header's bounds"):
        t = offroad.load_terrain(p, resolution=1.0)
    np.testing.assert_array_equal(t.elevation, full.elevation)


# --- degenerate point sets --------------------------------------------------------------------------------
def test_zero_points(tmp_path):
    p = write_tile(tmp_path / "none.laz", [], [], [], [])
    with pytest.raises(Exception) as e:
        offroad.load_terrain(p)
    clean_error(e, name_of(p), "holds no points")


def test_all_noise(tmp_path):
    x, y, z, _ = points(300)
    p = write_tile(tmp_path / "noise.las", x, y, z, np.where(np.arange(300) % 2, 7, 18))
    with pytest.raises(Exception) as e:
        offroad.load_terrain(p, resolution=1.0)
    clean_error(e, name_of(p), "no ground or usable points", "300", "noise")


@pytest.mark.parametrize("resolution", [None, 1.0])
def test_single_point(tmp_path, resolution):
    p = write_tile(tmp_path / "one.laz", [X0 + 3.3], [Y0 + 4.4], [123.45], [2])
    t = offroad.load_terrain(p, resolution=resolution)
    assert np.count_nonzero(np.isfinite(t.elevation)) == 1
    assert np.nanmax(t.elevation) == pytest.approx(123.45, abs=1e-9)
    assert_matches_reference(t, p)
    if resolution:
        assert_alignment(t, p, resolution)


def test_all_points_at_the_same_place(tmp_path):
    p = write_tile(tmp_path / "same.las", [X0 + 5.0] * 40, [Y0 + 5.0] * 40, np.linspace(10, 20, 40), [2] * 30 + [5] * 10)
    z = np.asarray(laspy.read(p).z)  # as stored: to the centimetre
    for res in (None, 0.5):
        t = offroad.load_terrain(p, resolution=res)
        assert np.count_nonzero(np.isfinite(t.elevation)) == 1
        assert np.nanmax(t.elevation) == pytest.approx(np.mean(z[:30]), rel=1e-12)
        assert_matches_reference(t, p)


def test_noise_far_away_does_not_stretch_the_grid(tmp_path):
    """One high-noise point 20 km east and one low-noise point 5 km south: the grid is the one of the other
    points (the noise is counted, not gridded)."""
    x, y, z, cls = points(600, classes=(2, 2, 3, 6, 9))
    clean = write_tile(tmp_path / "clean.laz", x, y, z, cls)
    x2, y2 = np.r_[x, X0 + 20_000.0, X0 + 5.0], np.r_[y, Y0 + 7.0, Y0 - 5_000.0]
    noisy = write_tile(tmp_path / "noisy.laz", x2, y2, np.r_[z, 900.0, -50.0], np.r_[cls, 18, 7])
    a = offroad.load_terrain(clean, resolution=1.0)
    b = offroad.load_terrain(noisy, resolution=1.0)
    assert b.shape == a.shape and b.transform == a.transform
    np.testing.assert_array_equal(b.elevation, a.elevation)
    np.testing.assert_array_equal(b.obstacles, a.obstacles)
    assert b.info["points_per_class"][18] == 1 and b.info["points_per_class"][7] == 1
    auto_a, auto_b = offroad.load_terrain(clean), offroad.load_terrain(noisy)  # the density of the same area
    assert auto_b.cell_size == auto_a.cell_size and auto_b.shape == auto_a.shape
    assert offroad.lidar_info(noisy)["bounds"][2] == pytest.approx(X0 + 20_000.0)  # the file's own extent


@pytest.mark.parametrize("axis", ["x", "y"])
def test_automatic_resolution_on_a_line_of_points(tmp_path, axis):
    """A 1 km profile line (its box has no area): about 2 points a cell along it, not a refusal."""
    k = np.arange(2000)
    along, across = k * 0.5 + 0.25, np.full(2000, 5.3)
    x, y = (X0 + along, Y0 + across) if axis == "x" else (X0 + across, Y0 + along)
    p = write_tile(tmp_path / "line.laz", x, y, 100 + 0.01 * along, [2] * 2000)
    t = offroad.load_terrain(p)
    assert t.cell_size == (1.0, 1.0)
    assert "along the points' line" in t.info["resolution_note"]
    per_cell = 2000 / np.count_nonzero(np.isfinite(t.elevation))
    assert 1.9 <= per_cell <= 2.1
    assert_matches_reference(t, p)


@pytest.mark.parametrize("step", [(1, 1), (1, 0), (0, 1), (2, 1)])
def test_collinear_cells_fill_nothing(tmp_path, step):
    """Points whose cells' centres lie on one line: a hull of no area holds no holes."""
    k = np.arange(30)
    x = X0 + step[0] * k + 0.5 + np.where(k % 2, 0.2, -0.2)
    y = Y0 + step[1] * k + 0.5 + np.where(k % 3, 0.1, -0.3)
    p = write_tile(tmp_path / "line.laz", x, y, 50 + 0.1 * k, [2] * 30)
    t = offroad.load_terrain(p, resolution=1.0)
    assert t.info["filled_fraction"] == 0.0
    assert np.count_nonzero(np.isfinite(t.elevation)) == 30
    assert_matches_reference(t, p)
    assert_alignment(t, p, 1.0)


def test_a_staircase_line_fills_inside_its_hull(tmp_path):
    """A line of points at a slope the cells cannot follow: the measured cells span an area, and the holes
    inside their hull are filled with the linear interpolant of the measured cells (each cell's value is the
    mean of its points, so the filled cells are not on the line's plane: they are off it by up to 5 cm)."""
    from scipy.interpolate import LinearNDInterpolator

    s = np.linspace(0, 30, 200)
    p = write_tile(tmp_path / "stairs.laz", X0 + s, Y0 + 0.5 * s, 50 + 0.1 * s, [2] * 200)
    raw = offroad.load_terrain(p, resolution=1.0, fill_holes=False)
    t = offroad.load_terrain(p, resolution=1.0)
    assert_matches_reference(raw, p)
    measured = np.isfinite(raw.elevation)
    filled = np.isfinite(t.elevation) & ~measured
    assert 0 < filled.sum() == round(t.info["filled_fraction"] * t.elevation.size)
    r, c = np.nonzero(measured)
    rr, cc = np.mgrid[0:t.shape[0], 0:t.shape[1]]
    ref = LinearNDInterpolator(np.column_stack([r, c]).astype(float), raw.elevation[r, c])(
        np.column_stack([rr.ravel(), cc.ravel()]).astype(float)).reshape(t.shape)
    np.testing.assert_array_equal(filled, ~measured & np.isfinite(ref))
    np.testing.assert_allclose(t.elevation[filled], ref[filled], rtol=0, atol=1e-9)
    np.testing.assert_array_equal(t.elevation[measured], raw.elevation[measured])


def test_only_water_points_use_the_lowest_return_and_block_every_cell(tmp_path):
    x, y, z, _ = points(400, seed=4)
    p = write_tile(tmp_path / "water.las", x, y, z, [9] * 400)
    with pytest.warns(offroad.OffroadWarning, match="no ground class"):
        t = offroad.load_terrain(p, resolution=2.0, fill_holes=False)
    assert "lowest return" in t.info["ground_source"]
    assert_matches_reference(t, p)
    assert t.obstacle_counts().get("water", 0) == np.count_nonzero(np.isfinite(t.elevation)) > 0


# --- CRS --------------------------------------------------------------------------------------------------
def test_no_crs_asks_for_one(tmp_path):
    p = write_tile(tmp_path / "nocrs.laz", *points(), crs=None)
    with pytest.raises(Exception) as e:
        offroad.load_terrain(p)
    clean_error(e, name_of(p), "no CRS record", "crs=")
    t = offroad.load_terrain(p, resolution=1.0, crs="local")
    assert t.crs is None
    assert_matches_reference(t, p)


@pytest.mark.parametrize("record_id, data, logged", [
    (2112, b"\xff\xfe PROJCS[garbage", "Failed to parse"),  # laspy logs that it cannot decode the WKT
    (34735, b"\x01\x00\x01\x00\x00\x00\x05\x00" + b"\x00\xff" * 10, None),  # laspy logs nothing
])
def test_garbage_crs_record_asks_for_one(tmp_path, record_id, data, logged):
    vlr = laspy.VLR(user_id="LASF_Projection", record_id=record_id, description="garbage", record_data=data)
    fmt, ver = (6, "1.4") if record_id == 2112 else (1, "1.2")
    p = write_tile(tmp_path / "badcrs.las", *points(), crs=None, vlrs=[vlr], point_format=fmt, version=ver)
    with pytest.raises(Exception) as e:
        offroad.load_terrain(p)
    clean_error(e, name_of(p), "no CRS record that can be read", "LASF_Projection", str(record_id), "crs=")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        t = offroad.load_terrain(p, resolution=1.0, crs=CRS)
    assert t.crs.to_epsg() == 6339
    # what laspy logged on the record (it cannot decode the bytes) is a warning naming the file, not stderr noise
    assert all(issubclass(w.category, offroad.OffroadWarning) and "badcrs.las: laspy: " in str(w.message)
               for w in caught)
    if logged:
        assert caught and any(logged in str(w.message) for w in caught)
        assert any(logged in w for w in t.warnings)
    else:
        assert not caught


def test_geographic_crs_is_refused(tmp_path):
    rng = np.random.default_rng(5)
    lon, lat = -123.0 + rng.uniform(0, 1e-3, 200), 44.0 + rng.uniform(0, 1e-3, 200)
    h = laspy.LasHeader(point_format=6, version="1.4")
    h.scales, h.offsets = np.array([1e-7, 1e-7, 0.01]), np.array([-123.0, 44.0, 0.0])
    h.add_crs(pyproj.CRS.from_epsg(4326))
    las = laspy.LasData(h)
    las.x, las.y, las.z, las.classification = lon, lat, np.full(200, 10.0), np.full(200, 2, np.uint8)
    p = tmp_path / "lonlat.laz"
    las.write(p)
    with pytest.raises(Exception) as e:
        offroad.load_terrain(p, resolution=1.0)
    clean_error(e, name_of(p), "geographic CRS", "EPSG:4326", "reproject")


def test_bad_crs_argument(base):
    path, _ = base["las14"]
    for bad in ("EPSG:99999999", "not a crs"):
        with pytest.raises(Exception) as e:
            offroad.load_terrain(path, crs=bad)
        clean_error(e, re.escape(repr(bad)))


# --- limits and arguments ---------------------------------------------------------------------------------
def test_a_grid_over_the_cell_limit_is_refused_before_it_is_allocated(base, monkeypatch):
    path, full = base["laz14"]
    monkeypatch.setattr(offroad.limits, "max_cells", full.elevation.size - 1)
    with pytest.raises(Exception) as e:
        offroad.load_terrain(path, resolution=1.0)
    rows, cols = full.shape
    clean_error(e, name_of(path), f"{rows} x {cols}", "offroad.limits.max_cells", f"{full.elevation.size - 1:,}")
    monkeypatch.setattr(offroad.limits, "max_cells", full.elevation.size)
    assert offroad.load_terrain(path, resolution=1.0).shape == full.shape


HOSTILE = [("resolution", bad) for bad in (
    0, 0.0, -1.0, math.nan, math.inf, -math.inf, True, False, "1", "abc", b"1", [1.0], (1.0, 2.0, 3.0), (1.0, math.nan),
    (True, 1.0), {}, object(), 10 ** 400, -(10 ** 400), (1, 10 ** 400), np.array([True, True]), [np.True_, 1.0],
    ("1", 2.0), np.array([1.0, 2.0, 3.0]), np.zeros((2, 2)))
] + [("vegetation_height", bad) for bad in (
    math.nan, -1.0, math.inf, "1", True, None, [1.0], 10 ** 400, -(10 ** 400), np.array([1.0]), np.bool_(False))
] + [("bounds", bad) for bad in (
    (X0 + 10, Y0, X0, Y0 + 10), (X0, Y0 + 10, X0 + 10, Y0), (X0, Y0, X0, Y0 + 10), (math.nan, Y0, X0 + 10, Y0 + 10),
    (X0, Y0, math.inf, Y0 + 10), (X0, Y0, X0 + 10), ("a", "b", "c", "d"), (X0, Y0, X0 + 10, True), 5, "bounds",
    (X0, Y0, 10 ** 400, Y0 + 10), (-(10 ** 400), Y0, X0 + 10, Y0 + 10), "wsen", (X0, Y0, X0 + 10, "4870010"))
] + [("fill_holes", bad) for bad in ("no", None, 1.5, 1, np.array([True]))]


@pytest.mark.parametrize("arg, bad", HOSTILE, ids=[f"{a}-{i}" for i, (a, _) in enumerate(HOSTILE)])
def test_hostile_arguments(base, arg, bad):
    """A bad argument is refused before the file is read, naming the argument and its value: ints beyond
    float's range and bools inside pairs and arrays too (no OverflowError, no True taken as 1 m)."""
    path, _ = base["las14"]
    with pytest.raises(Exception) as e:
        offroad.load_terrain(path, **{arg: bad})
    clean_error(e, f"{arg}=", re.escape(" ".join(repr(bad).split())), "expected")  # the repr on one line


@pytest.mark.parametrize("arg, good", [("resolution", np.array(2.0)), ("resolution", np.array([1.0, 2.0])),
                                       ("resolution", (np.int64(1), 2)), ("vegetation_height", np.array(2.5)),
                                       ("bounds", np.array([X0, Y0, X0 + 10, Y0 + 10])),
                                       ("bounds", (int(X0), int(Y0), np.float32(X0 + 10), Y0 + 10))])
def test_numeric_arguments_of_every_kind_are_taken(base, arg, good):
    path, _ = base["las14"]
    t = offroad.load_terrain(path, fill_holes=False, **({"resolution": 1.0} | {arg: good}))
    if arg == "resolution":
        assert t.cell_size == tuple(float(v) for v in np.broadcast_to(good, 2))
    if arg == "vegetation_height":
        assert t.info["vegetation_height_m"] == 2.5
        assert_matches_reference(t, path, vegetation_height=2.5)
    if arg == "bounds":
        w, s_, e_, n = (float(v) for v in good)
        assert_matches_reference(t, path, keep=lambda x, y: w <= x <= e_ and s_ <= y <= n)


def test_extreme_resolutions(base):
    path, _ = base["las14"]
    with pytest.raises(Exception) as e:  # a micrometre grid: far over the cell limit
        offroad.load_terrain(path, resolution=1e-6)
    clean_error(e, name_of(path), "offroad.limits.max_cells")
    with pytest.raises(Exception) as e:  # so fine the cell count overflows
        offroad.load_terrain(path, resolution=1e-300)
    clean_error(e, name_of(path), "offroad.limits.max_cells|cannot be laid out")
    # a count no machine holds, in 3 digits (not a 300-digit integer), with its memory
    clean_error(e, r": \d\.\d\de\+30\d x \d\.\d\de\+30\d = \d\.\d\de\+60\d cells is above the limit of 500,000,000 cells",
                r"would take \d\.\d\de\+59\d GiB")
    for tiny in (1e-320, 5e-324):  # cells of a denormal size: the origin itself overflows
        with pytest.raises(Exception) as e:
            offroad.load_terrain(path, resolution=tiny)
        clean_error(e, name_of(path), "cannot be laid out", re.escape(f"resolution={tiny!r}"))
    with pytest.raises(Exception) as e:  # a grid beyond the limit by a little: exact counts
        offroad.load_terrain(path, resolution=5e-4)
    msg = clean_error(e, name_of(path), r"\d+ x \d+ = \d{1,3}(,\d{3})+ cells is above the limit of 500,000,000 cells")
    assert "e+" not in msg
    t = offroad.load_terrain(path, resolution=1000.0)  # one cell holds the whole tile
    assert t.shape in ((1, 1), (2, 1))
    assert_matches_reference(t, path)


@pytest.mark.parametrize("vh", [0, 0.0, 2.5, np.float32(4.0)])
def test_vegetation_height_values(base, vh):
    path, _ = base["laz12"]
    t = offroad.load_terrain(path, resolution=1.0, vegetation_height=vh, fill_holes=False)
    assert_matches_reference(t, path, vegetation_height=float(vh))


def test_bounds_outside_and_inside_the_data(base):
    path, _ = base["laz14"]
    with pytest.raises(Exception) as e:
        offroad.load_terrain(path, bounds=(0, 0, 10, 10))
    clean_error(e, name_of(path), r"no points in the requested area x 0\.\.10, y 0\.\.10", r"the file covers x 500000\.\.500020")
    with pytest.raises(Exception) as e:  # a 1 mm window between the points: written to the millimetre
        offroad.load_terrain(path, bounds=(X0 + 5.0, Y0 + 5.0, X0 + 5.001, Y0 + 5.001), resolution=1.0)
    clean_error(e, r"no points in the requested area x 500005\.000\.\.500005\.001, y 4870005\.000\.\.4870005\.001",
                r"the file covers x 500000\.\d{3}\.\.5000(19|20)\.\d{3}")
    w, s, e_, n = X0 + 4.3, Y0 + 2.7, X0 + 13.1, Y0 + 11.9
    t = offroad.load_terrain(path, bounds=(w, s, e_, n), resolution=1.0, fill_holes=False)
    assert_matches_reference(t, path, keep=lambda x, y: w <= x <= e_ and s <= y <= n)


def test_z_unit_is_applied(base):
    path, _ = base["las12"]
    t = offroad.load_terrain(path, resolution=1.0, z_unit="ft", fill_holes=False)
    assert_matches_reference(t, path, z_factor=0.3048)
    with pytest.raises(Exception) as e:
        offroad.load_terrain(path, z_unit="furlong")
    clean_error(e, "z_unit", "furlong")


# --- file names -------------------------------------------------------------------------------------------
def test_a_non_utf8_file_name_is_named_printably(base, tmp_path):
    path, full = base["laz14"]
    name = os.fsdecode(b"tile\xff.laz")
    good = tmp_path / name
    good.write_bytes(path.read_bytes())
    t = offroad.load_terrain(good, resolution=1.0)
    np.testing.assert_array_equal(t.elevation, full.elevation)
    bad = tmp_path / os.fsdecode(b"cut\xfe.laz")
    bad.write_bytes(path.read_bytes()[:-100])
    empty = tmp_path / os.fsdecode(b"empty\xfd.laz")
    empty.write_bytes(b"")
    for p, call, what in ((bad, offroad.load_terrain, "truncated"), (bad, offroad.lidar_info, "truncated"),
                          (empty, offroad.terrain.lidar.grid_lidar, "empty")):
        with pytest.raises(Exception) as e:
            call(p)
        msg = clean_error(e, re.escape(p.name.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")),
                          what)
        out = io.TextIOWrapper(io.BytesIO(), encoding="utf-8")
        print(msg, file=out)  # a strict UTF-8 stream takes it
        out.flush()


# --- the command line -------------------------------------------------------------------------------------
def test_cli_info_on_a_truncated_laz_is_a_one_line_error(base, tmp_path):
    path, _ = base["laz14"]
    p = tmp_path / "cut.laz"
    p.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    env = dict(os.environ, PYTHONPATH=str(Path(offroad.__file__).resolve().parents[1]))  # the offroad under test
    proc = subprocess.run([sys.executable, "-m", "offroad", "info", str(p)], capture_output=True, text=True, env=env,
                          timeout=120)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("offroad info: error: ") and str(p) in lines[0] and "truncated" in lines[0]
    assert "Traceback" not in proc.stderr and proc.stdout == ""
