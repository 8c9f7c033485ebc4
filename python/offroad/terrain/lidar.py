"""LiDAR point clouds (``.las``/``.laz``) to a ground DEM with obstacle reasons.

Reading
-------
laspy reads the file, ``.laz`` through lazrs: its chunks decompressed in
parallel, and for point formats 6-10 only the layers of x, y, z and the class.
The points are read ``_CHUNK`` at a time and four numbers a point are kept: the
raw integer X, Y, Z of the records (int32) and the class (uint8), 13 bytes a
point; coordinates are scaled (``X * scale + offset``, laspy's arithmetic) a
chunk at a time where they are needed, never all at once in float64.

Before laspy reads anything the header's sizes and counts are checked against
the file (version, header size, offset to the points, number of VLRs and
extended VLRs, at most ``_MAX_VLRS`` of each, point format; garbage there
makes laspy loop over billions of records), then its scales (finite, > 0) and
offsets (finite, within 1e9: no map has coordinates beyond), the point records
against the file size and, for LAZ, the chunk table (a garbage chunk count or
chunk size makes lazrs abort the whole process on an allocation it cannot
make; the parallel decoder is only used while a chunk's points take at most
``_PAR_CHUNK_BYTES``; an offset to the table of -1 means it is in the file's
last 8 bytes, LASzip's convention for a writer that could not seek back). A
LAZ file without a chunk table (its writer stopped before writing it: the
offset points at itself, or is -1 with no offset at the end) is decoded in
sequence, if the header's point count is one its size can hold (at most
``_POINTS_PER_BYTE`` points a byte of compressed data, and the same while it
is decoded). The point arrays are allocated for the header's count when the
file can hold that many (a LAZ file: ``_POINTS_PER_BYTE`` points a byte;
untouched pages cost no memory), else they grow as the points come. Any
failure while opening or reading the file (laspy's and lazrs's exceptions and
panics, numpy's, the OS's) becomes an :class:`offroad.OffroadError` naming the
file, what is wrong and, for a cut file, asking whether it is truncated; what
laspy logs meanwhile goes into the error or the terrain's warnings instead of
stderr. The grid covers the points themselves, not the header's bounds (real
files get those wrong; a warning says so when they miss points), and not the
noise points (classes 7 and 18): a stray return kilometres away does not
stretch the grid.

Gridding
--------
Points are binned by cell with the arithmetic of the grid's alignment (cells
on multiples of the resolution in the CRS's units, west from the westmost
point, north from the northmost); the ground elevation of a cell is the mean
of its ground points (ASPRS class 2) or, in a tile with no ground class, its
lowest return (noise classes 7 and 18 left out). Water (9) and building (6)
points block their cells; vegetation (3-5) blocks a cell where it stands more
than ``vegetation_height`` above the cell's ground. A grid above
``offroad.limits.max_cells`` is refused before it is allocated. Without a
resolution, the cell is the 1-2-5 value giving about 2 points (ground points
if there are any) per cell over the points' box, or along the points' line
when they lie on one.

Holes
-----
Cells without a ground point are filled by linear interpolation in the
Delaunay triangulation of the measured cells' centres, inside their convex
hull; outside it (and everywhere when the hull has no area) they stay nodata.
A plane is reproduced exactly. The triangulation of all the measured cells is
not built (over 3.5 million cells, with Qhull's point location on them, it
took minutes); it is not needed:

    A Delaunay triangle covering a hole cell p holds four lattice points, so
    its area is at least 1 (Pick) and its circumradius R at least 0.877. For
    each vertex v, the 4-neighbour of v nearest the direction of the
    circumcentre is strictly inside the circumcircle (cos 45 > 1 / (2 R)), so
    it is not a measured cell; the lattice points of the grid inside an open
    disc are 4-connected (each row's are consecutive and the rows' chords
    nest), p among them: that neighbour is a hole of p's component, or off
    the grid, and then the neighbour along the edge of the grid is. So every
    vertex of a triangle over a hole component (4-connected holes) is a
    measured 4-neighbour of the component: its *ring*.

    Conversely, a triangle of the Delaunay triangulation of a set of measured
    cells holding the ring of p's component, covering p, has no measured cell
    inside its circumcircle (the cells inside are 4-connected to p, and the
    first measured cell on a 4-path from p would be a ring cell inside it):
    it is a Delaunay triangle of all the measured cells.

Hence the triangles over a component are those of the Delaunay triangulation
of its ring, or of any set of measured cells holding the ring:

- a component of up to ``SMALL_HOLE`` cells away from the grid's edge (most
  holes: single cells and small gaps) is interpolated in the triangulation of
  its ring alone, which depends only on the component's shape: one table of
  vertices and weights per shape, computed once (and cached), applied to
  every hole of that shape at once;
- the other components (larger ones, or touching the grid's edge) in one
  triangulation of all their rings per band of rows (a band per core, in
  threads: Qhull lets go of the GIL; each band works on its own rows of a
  map of the bands, built once); its triangles are rasterised onto the
  band's holes with exact integer arithmetic (a cell on an edge belongs to
  the edge) and interpolated a batch at a time (``_RASTER_BATCH`` cells), so
  the memory the filling needs beyond a few bytes a grid cell (the labels,
  the band map, a band's running counts of holes per row) is that of a
  batch per band, however large the holes.

Weights are exact barycentric coordinates of the cell in its triangle. Where
the Delaunay triangulation is not unique (four or more cells on one circle,
common on a grid: a one-cell hole sits on a diagonal of the square of its
four neighbours, and either diagonal is Delaunay) Qhull's choice can differ
from the one a triangulation of all the cells makes: both are linear
interpolations and equal on planes, but on other surfaces they differ, and
on large symmetric holes by much. On z = 100 + 10 sin(r / 17) cos(c / 23) +
0.05 r (r, c in cells), 400 x 400 cells with 30 % random gaps and diamond
holes of 145 cells (a cell dilated 8 times; merged with the gaps around them,
up to 181), scipy's interpolation over all the measured cells and this one
differ on 15,340 of the 77,979 filled cells by more than 1e-6, on 168 (all in
holes of 157 to 181 cells) by more than 0.5 and by 0.96 at most (0.98 on
another draw of the layout), and are as far from the surface (0.176 and 0.177
RMS). On the paraboloid
z = x^2 + y^2, whose interpolant does not depend on the choice, the two agree
to rounding (tested against scipy's interpolation over all the cells).
"""
from __future__ import annotations

import io
import logging
import math
import os
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, Iterator, List, Optional, Tuple

import numpy as np

from ..base import checks
from ..base.errors import OffroadError
from ..base.limits import check_cells
from ..base.text import show
from .crs import LOCAL, crs_label, horizontal_factor, to_crs, transformer, unit_factor, vertical_factor
from .model import OBSTACLE_CODES, Terrain, combine_obstacles

__all__ = ["grid_lidar", "lidar_info", "ASPRS_CLASSES"]

#: ASPRS LAS classification codes used here (LAS 1.4 R15, table 17).
ASPRS_CLASSES: Dict[int, str] = {
    0: "never classified", 1: "unclassified", 2: "ground", 3: "low vegetation", 4: "medium vegetation",
    5: "high vegetation", 6: "building", 7: "low point (noise)", 9: "water", 10: "rail", 11: "road surface",
    12: "overlap", 17: "bridge deck", 18: "high noise",
}
_GROUND, _WATER, _BUILDING = 2, 9, 6
_VEGETATION = (3, 4, 5)
_NOISE = (7, 18)

_CHUNK = 1_000_000  # points read (and scaled) at a time: about 30 MB of point records
_HEADER_SIZE = {0: 227, 1: 227, 2: 227, 3: 235, 4: 375}  # bytes, by LAS 1.x minor version
_MAX_COORD = 1e9  # |x|, |y|, |z| and header offsets beyond this are not map coordinates
_MAX_VLRS = 10_000  # (extended) variable-length records: real files hold a handful; laspy reads each
_POINTS_PER_BYTE = 64  # a LAZ without a chunk table: at most this many points a byte of compressed data
SMALL_HOLE = 8  # hole components of up to this many cells use the per-shape tables
_PAR_CHUNK_BYTES = 1 << 28  # the parallel LAZ decoder is used while one chunk's points take at most this
_RASTER_BATCH = 1 << 18  # hole cells (and triangle rows) interpolated at a time, per thread
_THREADS: Optional[int] = None  # threads for the hole filling (None: the usable cores, at most 4)
_BAND_CELLS = 50_000  # hole cells per band (thread) at least


# --- messages ---------------------------------------------------------------------------------------------
def _why(exc: BaseException) -> str:
    """A dependency's exception as one printable line: its type and message."""
    msg = " ".join(str(exc).split()) or "no message"
    if len(msg) > 300:
        msg = msg[:300] + "..."
    return show(f"{type(exc).__module__.split('.')[0]}.{type(exc).__name__}: {msg}"
                 if type(exc).__module__ not in ("builtins",) else f"{type(exc).__name__}: {msg}")


def _count(k: int, word: str) -> str:
    return f"{k:,} {word}{'' if k == 1 else 's'}"


def _error(path, text: str) -> OffroadError:
    return OffroadError(show(f"{show(path)}: {text}"))


def _arg(name: str, value, expected: str) -> OffroadError:
    """A bad argument's error, on one line whatever the value's repr (a 2-D array's spans several)."""
    return OffroadError(" ".join(f"{name}={value!r}: expected {expected}".split()))


def _decimals(*vals: float) -> int:
    """The fewest decimals (up to 9) that write each of ``vals`` as it was given."""
    for d in range(10):
        if all(float(f"{v:.{d}f}") == v for v in vals):
            return d
    return 9


# --- reading ----------------------------------------------------------------------------------------------
@dataclass
class _Cloud:
    """The points of a tile as raw record integers, with what is needed to scale them."""

    X: np.ndarray
    Y: np.ndarray
    Z: np.ndarray
    cls: np.ndarray
    scales: Tuple[float, float, float]
    offsets: Tuple[float, float, float]
    format: str
    header_mins: Tuple[float, float, float]
    header_maxs: Tuple[float, float, float]
    crs: object
    crs_error: Optional[str]
    notes: List[str] = field(default_factory=list)
    _extents: Dict[int, Tuple[float, float]] = field(default_factory=dict, repr=False)

    def __len__(self) -> int:
        return len(self.cls)

    def scaled(self, axis: int, lo: int = 0, hi: Optional[int] = None) -> np.ndarray:
        """Coordinates ``axis`` (0 x, 1 y, 2 z) of points lo:hi in the file's units, as laspy scales them."""
        raw = (self.X, self.Y, self.Z)[axis][lo:hi]
        return raw * self.scales[axis] + self.offsets[axis]

    def extent(self, axis: int, where: Optional[np.ndarray] = None) -> Tuple[float, float]:
        """The smallest and largest coordinate ``axis`` of the points (of those ``where`` is True), scaled.

        The extent of all the points is computed once (until :meth:`take`)."""
        if where is None and axis in self._extents:
            return self._extents[axis]
        raw = (self.X, self.Y, self.Z)[axis]
        s, o = self.scales[axis], self.offsets[axis]
        if where is None:
            lo, hi = raw.min(), raw.max()
        else:
            lo = raw.min(where=where, initial=np.iinfo(raw.dtype).max)
            hi = raw.max(where=where, initial=np.iinfo(raw.dtype).min)
        got = float(lo * s + o), float(hi * s + o)
        if where is None:
            self._extents[axis] = got
        return got

    def take(self, keep: np.ndarray) -> None:
        self.X, self.Y, self.Z, self.cls = self.X[keep], self.Y[keep], self.Z[keep], self.cls[keep]
        self._extents.clear()


def _check_header(p: Path, h, size: int) -> None:
    """Refuses header values that cannot describe points, naming the field, the value and what was expected.

    (The offset to the points against the file size was checked by :func:`_precheck`.)"""
    for i, axis in enumerate("xyz"):
        s, o = float(h.scales[i]), float(h.offsets[i])
        if not (math.isfinite(s) and s > 0):
            raise _error(p, f"the header's {axis} scale factor is {s!r}; expected a finite number > 0 "
                            "(typically 0.01 or 0.001); the header is corrupt")
        if not (math.isfinite(o) and abs(o) <= _MAX_COORD):
            raise _error(p, f"the header's {axis} offset is {o!r}; expected a finite number within "
                            f"+-{_MAX_COORD:.0e} (map coordinates); the header is corrupt")
    start = int(h.offset_to_point_data)
    n = int(h.point_count)
    if n == 0:
        raise _error(p, "the LiDAR file holds no points (the header's point count is 0)")
    if h.are_points_compressed:
        if size < start + 8:
            raise _error(p, f"the file ends at byte {size:,}, inside the LAZ chunk-table offset at byte {start:,}; "
                            "is it truncated?")
    else:
        record = int(h.point_format.size)
        need = start + n * record
        if size < need:
            raise _error(p, f"the header announces {n:,} points of {record} bytes from byte {start:,} "
                            f"({need:,} bytes in all) but the file holds {size:,} bytes "
                            f"(room for {max(size - start, 0) // record:,} points); is it truncated?")


class _LaspyLog(logging.Handler):
    """Collects what laspy logs while a file is read (it would otherwise print to stderr with no handler set)."""

    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.messages: List[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        try:
            msg = " ".join(record.getMessage().split())
        except Exception:  # noqa: BLE001 - a log record that cannot be formatted is dropped
            return
        if msg not in self.messages and len(self.messages) < 5:
            self.messages.append(show(msg[:300]))

    def __enter__(self) -> "_LaspyLog":
        logging.getLogger("laspy").addHandler(self)
        return self

    def __exit__(self, *exc) -> None:
        logging.getLogger("laspy").removeHandler(self)


def _read_cloud(p: Path) -> _Cloud:
    """The points of a LAS/LAZ file; every failure is an OffroadError naming the file.

    What laspy logs while reading (a VLR it cannot parse, say) becomes part of the error, or a warning of
    the cloud (``_Cloud.notes``).
    """
    with _LaspyLog() as log:
        try:
            cloud = _read_cloud_logged(p)
        except OffroadError as exc:
            if log.messages:
                raise OffroadError(f"{exc} [laspy: {'; '.join(log.messages)}]") from None
            raise
    cloud.notes = [f"{show(p)}: laspy: {m}" for m in log.messages]
    return cloud


def _failure(exc: BaseException) -> bool:
    """Whether ``exc`` is a dependency failing on bad data (lazrs panics are BaseExceptions), not an interrupt."""
    return not isinstance(exc, (KeyboardInterrupt, SystemExit, GeneratorExit))


def _precheck(p: Path, f, size: int) -> None:
    """The header's sizes and counts against the file, before laspy reads them (garbage there makes it loop
    over billions of records or read past the end)."""
    f.seek(0)
    head = f.read(375)
    major, minor = head[24], head[25]
    if major != 1 or minor not in _HEADER_SIZE:
        raise _error(p, f"the header says LAS version {major}.{minor}; expected 1.0 to 1.4 (a corrupt header?)")
    header_size, start, n_vlrs = struct.unpack_from("<HII", head, 94)
    fmt_id = head[104] & 0x3F  # bits 6 and 7 flag compression
    if header_size < _HEADER_SIZE[minor]:
        raise _error(p, f"the header's size field is {header_size} bytes; expected at least {_HEADER_SIZE[minor]} for "
                        f"LAS 1.{minor} (a corrupt header?)")
    if size < header_size:
        raise _error(p, f"the file holds {size} bytes, fewer than its {header_size}-byte header; is it truncated?")
    if start < header_size:
        raise _error(p, f"the header's offset to the point data is {start}, inside the {header_size}-byte header; "
                        "expected at least the header's size (a corrupt header?)")
    if size < start:
        raise _error(p, f"the file ends at byte {size:,}, before its point records, which the header says start at "
                        f"byte {start:,}; is it truncated?")
    if n_vlrs * 54 > start - header_size:
        raise _error(p, f"the header announces {n_vlrs:,} variable-length records; the {start - header_size:,} bytes "
                        f"between the header and the point data hold at most {(start - header_size) // 54:,} "
                        "(a corrupt header?)")
    if n_vlrs > _MAX_VLRS:
        raise _error(p, f"the header announces {n_vlrs:,} variable-length records; expected at most {_MAX_VLRS:,} "
                        "(real files hold a few; a corrupt header?)")
    if fmt_id > 10:
        raise _error(p, f"the header's point format is {fmt_id}; expected 0 to 10 (a corrupt header?)")
    if minor >= 4:
        evlr_start, n_evlrs = struct.unpack_from("<QI", head, 235)
        if n_evlrs and (evlr_start < start or evlr_start > size or n_evlrs * 60 > size - evlr_start):
            raise _error(p, f"the header announces {n_evlrs:,} extended VLRs from byte {evlr_start:,}; the file "
                            f"holds {size:,} bytes (from byte {start:,} on) and each takes 60 or more; is it truncated?")
        if n_evlrs > _MAX_VLRS:
            raise _error(p, f"the header announces {n_evlrs:,} extended VLRs; expected at most {_MAX_VLRS:,} "
                            "(real files hold a few; a corrupt header?)")
        pos = evlr_start
        for i in range(n_evlrs):
            f.seek(pos + 20)
            raw = f.read(8)
            length = struct.unpack("<Q", raw)[0] if len(raw) == 8 else size
            pos += 60 + length
            if pos > size:
                raise _error(p, f"extended VLR {i + 1} of {n_evlrs} runs past the end of the file (to byte {pos:,} of "
                                f"{size:,}); is it truncated?")


def _laz_backend(p: Path, f, h, size: int):
    """The lazrs decoder to use, after checking the LAZ chunk table against the file (a garbage chunk count or
    size makes lazrs abort the process on an allocation it cannot make, which no exception handler catches);
    None for a file without a chunk table, to be read by :func:`_points_without_table`.

    The parallel decoder takes one buffer of a chunk's points per chunk, so it is used only when a chunk
    holds at most ``_PAR_CHUNK_BYTES``; the sequential one streams.
    """
    import laspy
    import lazrs

    n = int(h.point_count)
    try:
        record = h.vlrs[h.vlrs.index("LasZipVlr")].record_data
        vlr = lazrs.LazVlr(record)
        chunk_size, item_size, variable = int(vlr.chunk_size()), int(vlr.item_size()), bool(vlr.uses_variable_size_chunks())
    except BaseException as exc:  # noqa: BLE001
        if not _failure(exc):
            raise
        raise _error(p, f"the LAZ compression record (laszip VLR) is missing or corrupt ({_why(exc)})") from None
    if item_size != int(h.point_format.size):
        raise _error(p, f"the LAZ compression record describes points of {item_size} bytes, the header of "
                        f"{int(h.point_format.size)}; expected the same (a corrupt file)")
    if not variable and chunk_size == 0:
        raise _error(p, "the LAZ compression record's chunk size is 0; expected a positive number of points")
    start = int(h.offset_to_point_data)
    f.seek(start)
    table_at = struct.unpack("<q", f.read(8))[0]
    if table_at == -1 and size >= start + 16:  # written at the end of the file by a writer that could not seek
        f.seek(size - 8)
        at_end = struct.unpack("<q", f.read(8))[0]
        table_at = at_end if start + 8 <= at_end <= size - 16 else None
    elif table_at in (-1, start):  # LASzip's mark of a writer stopped before it wrote the table
        table_at = None
    if table_at is None:  # no chunk table: lazrs reads the chunks one after another
        room = size - start - 8
        if variable and int(h.point_format.id) < 6:
            raise _error(p, "the LAZ file has variable-size chunks but no chunk table; is it truncated?")
        if n > _POINTS_PER_BYTE * room:
            raise _error(p, f"the header announces {n:,} points, but the LAZ file has no chunk table and "
                            f"{room:,} bytes of compressed points, room for at most {_POINTS_PER_BYTE * room:,} "
                            "(a corrupt header or a truncated file?)")
        return None
    if not (start + 8 <= table_at <= size - 8):
        raise _error(p, f"the LAZ chunk table is said to start at byte {table_at:,}, outside the file's point data "
                        f"(bytes {start + 8:,} to {size - 8:,}); is the file truncated?")
    f.seek(table_at)
    _, n_chunks = struct.unpack("<II", f.read(8))
    room = table_at - start - 8
    if n_chunks == 0 or n_chunks > room // max(item_size, 1) + 1:
        raise _error(p, f"the LAZ chunk table announces {n_chunks:,} chunks; the {room:,} bytes of compressed "
                        f"points can hold 1 to {room // max(item_size, 1) + 1:,} (a corrupt or truncated file?)")
    try:
        f.seek(start)
        table = lazrs.read_chunk_table(f, vlr)
    except BaseException as exc:  # noqa: BLE001
        if not _failure(exc):
            raise
        raise _error(p, f"the LAZ chunk table cannot be read; is the file truncated? ({_why(exc)})") from None
    counts = [int(c) for c, _ in table]
    nbytes = sum(int(b) for _, b in table)
    if nbytes > room or any(b <= 0 for _, b in table):
        raise _error(p, f"the LAZ chunk table gives {_count(len(table), 'chunk')} of {nbytes:,} bytes in all; the compressed "
                        f"points take {room:,} (a corrupt file?)")
    if sum(counts) < n:
        raise _error(p, f"the LAZ chunk table holds {_count(len(table), 'chunk')} of {sum(counts):,} points; the header "
                        f"announces {n:,} (is the file truncated?)")
    biggest = max(counts) if variable else chunk_size
    if variable and biggest > n:
        raise _error(p, f"the LAZ chunk table has a chunk of {biggest:,} points, more than the {n:,} of the file "
                        "(a corrupt file?)")
    return laspy.LazBackend.LazrsParallel if biggest * item_size <= _PAR_CHUNK_BYTES else laspy.LazBackend.Lazrs


class _Unseekable(io.RawIOBase):
    """A file read as a stream that cannot seek. lazrs looks for the chunk table first; on a seekable file
    without one it loses its place, on a stream it skips the table's offset and decodes the chunks in turn."""

    def __init__(self, f) -> None:
        super().__init__()
        self._f = f

    def readable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return False

    def readinto(self, b) -> int:
        data = self._f.read(len(b))
        b[:len(data)] = data
        return len(data)

    def seek(self, *args) -> int:
        raise io.UnsupportedOperation("the LAZ points are read as a stream")

    def tell(self) -> int:
        raise io.UnsupportedOperation("the LAZ points are read as a stream")


def _points_without_table(p: Path, f, h, selection) -> Iterator:
    """The points of a LAZ file with no chunk table, ``_CHUNK`` at a time, decoded in sequence by lazrs.

    A decoder fed garbage (zeros, say) can turn a few bytes into millions of points: more than
    ``_POINTS_PER_BYTE`` points a byte read so far ends the reading."""
    import laspy
    import lazrs

    start, n = int(h.offset_to_point_data), int(h.point_count)
    record = h.vlrs[h.vlrs.index("LasZipVlr")].record_data
    fmt = h.point_format
    f.seek(start)
    decoder = lazrs.LasZipDecompressor(_Unseekable(f), record, selection.to_lazrs())
    got = 0
    while got < n:
        k = min(_CHUNK, n - got)
        buf = bytearray(k * fmt.size)
        decoder.decompress_many(buf)
        got += k
        used = f.tell() - start
        if got > _POINTS_PER_BYTE * used + _CHUNK:
            raise _error(p, f"the LAZ file has no chunk table and its first {used:,} bytes of compressed points "
                            f"decode to {got:,} points, more than {_POINTS_PER_BYTE} a byte: they are not points "
                            "(a corrupt file?)")
        yield laspy.PackedPointRecord.from_buffer(buf, fmt, k)


def _read_cloud_logged(p: Path) -> _Cloud:
    try:
        size = p.stat().st_size
        f = open(p, "rb")
    except OSError as exc:
        raise _error(p, f"cannot be read ({_why(exc)})") from None
    with f:
        return _read_open(p, f, size)


def _gather(p: Path, chunks, n: int, cap: int):
    """The raw X, Y, Z and class of the ``n`` points ``chunks`` yields, in arrays of ``cap`` points at first,
    grown as the points come."""
    got = 0
    try:
        X, Y, Z = (np.empty(cap, np.int32) for _ in range(3))  # pages are only taken as the points arrive
        cls = np.empty(cap, np.uint8)
        for chunk in chunks:
            k = len(chunk)
            if got + k > len(cls):
                grow = max(got + k, min(2 * len(cls), n))
                X, Y, Z = (np.concatenate([a[:got], np.empty(grow - got, np.int32)]) for a in (X, Y, Z))
                cls = np.concatenate([cls[:got], np.empty(grow - got, np.uint8)])
            a = chunk.array
            X[got:got + k] = a["X"]
            Y[got:got + k] = a["Y"]
            Z[got:got + k] = a["Z"]
            cls[got:got + k] = chunk.classification
            got += k
    except OffroadError:
        raise
    except BaseException as exc:  # noqa: BLE001
        if not _failure(exc):
            raise
        raise _error(p, f"the point records could not be read whole ({got:,} of the {n:,} points the header "
                        f"announces were read); is the file truncated? ({_why(exc)})") from None
    if got != n:
        raise _error(p, f"the header announces {n:,} points but only {got:,} could be read; is the file truncated?")
    if got < len(cls):
        X, Y, Z, cls = X[:got], Y[:got], Z[:got], cls[:got]
    return X, Y, Z, cls


def _read_open(p: Path, f, size: int) -> _Cloud:
    magic = f.read(4)
    if size == 0:
        raise _error(p, "the file is empty")
    if magic != b"LASF" and not (len(magic) < 4 and b"LASF".startswith(magic)):
        raise _error(p, f"not a LAS/LAZ file laspy can read (it starts with {magic!r}, not the LAS signature b'LASF')")
    if size < _HEADER_SIZE[0]:
        raise _error(p, f"the file holds {size} bytes, fewer than the {_HEADER_SIZE[0]} of the smallest LAS header; "
                        "is it truncated?")
    _precheck(p, f, size)
    import laspy

    try:
        f.seek(0)
        selection = laspy.DecompressionSelection.base().decompress_z().decompress_classification()
        reader = laspy.open(f, closefd=False, decompression_selection=selection)
    except BaseException as exc:  # noqa: BLE001 - any failure of a dependency on a bad file is the file's fault
        if not _failure(exc):
            raise
        raise _error(p, f"not a LAS/LAZ file laspy can read: the header or its variable-length records are "
                        f"corrupt or the file is truncated? ({_why(exc)})") from None
    with reader:
        h = reader.header
        try:
            _check_header(p, h, size)
            n = int(h.point_count)
            fmt = f"LAS {h.version.major}.{h.version.minor} point format {h.point_format.id}"
            scales = tuple(float(v) for v in h.scales)
            offsets = tuple(float(v) for v in h.offsets)
            mins = tuple(float(v) for v in h.mins)
            maxs = tuple(float(v) for v in h.maxs)
            compressed = bool(h.are_points_compressed)
        except OffroadError:
            raise
        except BaseException as exc:  # noqa: BLE001
            if not _failure(exc):
                raise
            raise _error(p, f"the LAS header is corrupt ({_why(exc)})") from None
        chunks = None
        if compressed:
            here = f.tell()
            backend = _laz_backend(p, f, h, size)
            f.seek(here)
            if backend is None:
                chunks = _points_without_table(p, f, h, selection)
            else:
                reader.laz_backend = backend
        try:
            crs, crs_error = h.parse_crs(), None
        except Exception as exc:  # noqa: BLE001 - a broken CRS record is reported, not fatal
            crs, crs_error = None, _why(exc)
        if crs is None and crs_error is None:
            records = [v for v in list(h.vlrs) + list(h.evlrs or []) if getattr(v, "user_id", "") == "LASF_Projection"]
            if records:
                crs_error = (f"its {len(records)} LASF_Projection record{'s' if len(records) > 1 else ''} "
                             f"(record id {', '.join(str(v.record_id) for v in records)}) {'hold' if len(records) > 1 else 'holds'} "
                             "no CRS laspy understands")
        # a LAS file's count was checked against its size; a LAZ file's is taken for the allocation while a
        # file of this size can hold that many (it costs address space, not memory), else the arrays grow
        cap = n if not compressed or n <= _POINTS_PER_BYTE * size else min(n, _CHUNK)
        X, Y, Z, cls = _gather(p, chunks if chunks is not None else reader.chunk_iterator(_CHUNK), n, cap)
    cloud = _Cloud(X, Y, Z, cls, scales, offsets, fmt, mins, maxs, crs, crs_error)
    for axis, name in enumerate("xyz"):
        lo, hi = cloud.extent(axis)
        if not (math.isfinite(lo) and math.isfinite(hi) and abs(lo) <= _MAX_COORD and abs(hi) <= _MAX_COORD):
            raw = (X, Y, Z)[axis]
            raise _error(p, f"the points' {name} coordinates run from {lo:.6g} to {hi:.6g} (raw {int(raw.min())} to "
                            f"{int(raw.max())} times the header's scale {scales[axis]!r} plus offset {offsets[axis]!r}); "
                            f"expected map coordinates within +-{_MAX_COORD:.0e}; the header's scale is wrong")
    return cloud


def _bounds_warning(p: Path, cloud: _Cloud) -> Optional[str]:
    """A warning when the header's bounds do not hold the points (the grid follows the points)."""
    bad = []
    for axis, name in enumerate("xyz"):
        lo, hi = cloud.extent(axis)
        hlo, hhi = cloud.header_mins[axis], cloud.header_maxs[axis]
        tol = cloud.scales[axis] + 1e-9 * max(abs(lo), abs(hi))
        if not (math.isfinite(hlo) and math.isfinite(hhi) and hlo - tol <= lo and hi <= hhi + tol):
            bad.append(f"{name} {lo:.6g}..{hi:.6g} (header {hlo:.6g}..{hhi:.6g})")
    if not bad:
        return None
    return (f"{show(p)}: the header's bounds do not hold all the points: " + ", ".join(bad)
            + "; the grid covers the points")


def _given_crs(crs):
    """``crs=`` resolved once, before the file is read (a bad one is refused first): None when not given,
    else a 1-tuple of the pyproj CRS, or of None for 'local'."""
    if crs is None:
        return None
    if isinstance(crs, str) and crs.lower() == LOCAL:
        return (None,)
    return (to_crs(crs),)


def _file_crs(path: Path, cloud: _Cloud, given):
    if given is not None:
        return given[0], "given by the caller"
    if cloud.crs is None:
        err = cloud.crs_error
        raise _error(path,
                     f"the LiDAR file has no CRS record{f' that can be read ({err})' if err else ''}; pass crs= "
                     f"(--crs on the command line; e.g. 'EPSG:6339', or '{LOCAL}' for metre coordinates with no known CRS)")
    try:
        return to_crs(cloud.crs), "from the file"
    except Exception as exc:  # noqa: BLE001
        raise _error(path, f"the LiDAR file's CRS record cannot be used ({_why(exc)}); pass crs=") from None


def _crs_check(crs, x: float, y: float) -> Optional[str]:
    """A warning when the points' centre (x, y) falls outside the CRS's area of use (a wrong CRS tag)."""
    if crs is None or crs.is_geographic:
        return None
    import pyproj

    xc, yc = float(x), float(y)
    try:
        lon, lat = transformer(crs, to_crs("EPSG:4326")).transform(xc, yc)
    except pyproj.exceptions.ProjError:
        return f"the centre of the points ({xc:.1f}, {yc:.1f}) cannot be converted to lon/lat in {crs_label(crs)}"
    if not (math.isfinite(lon) and math.isfinite(lat)):
        return f"the centre of the points ({xc:.1f}, {yc:.1f}) has no lon/lat in {crs_label(crs)}"
    area = crs.area_of_use
    if area is None:
        return None
    margin = 1.0  # degrees: tiles near a zone edge are fine
    w, s, e, n = area.bounds
    if not (w - margin <= lon <= e + margin and s - margin <= lat <= n + margin):
        return (f"suspicious CRS: under {crs_label(crs)} the points' centre lies at lon {lon:.3f}, lat {lat:.3f}, "
                f"outside that CRS's area of use ({' - '.join(area.name.split(' - ')[:2])}: lon {w:g}..{e:g}, lat {s:g}..{n:g}); "
                "the file's CRS tag is probably wrong. Pass crs= with the right one.")
    return None


def _centre(cloud: _Cloud) -> Tuple[float, float]:
    (x0, x1), (y0, y1) = cloud.extent(0), cloud.extent(1)
    return (x0 + x1) / 2, (y0 + y1) / 2


def lidar_info(path) -> dict:
    """A JSON-ready summary of a LAS/LAZ file without gridding it: header, CRS, units, class counts.

    ``bounds`` and ``z_range`` are those of the points (a warning tells when
    the header's differ).
    """
    p = Path(path)
    if not p.exists():
        raise _error(p, "no such file")
    cloud = _read_cloud(p)
    try:
        crs = to_crs(cloud.crs)
    except Exception:  # noqa: BLE001
        crs = None
    counts = np.bincount(cloud.cls, minlength=256)
    (x0, x1), (y0, y1), (z0, z1) = cloud.extent(0), cloud.extent(1), cloud.extent(2)
    warns = list(cloud.notes) + [w for w in [_crs_check(crs, *_centre(cloud)), _bounds_warning(p, cloud)] if w]
    return {
        "source": str(p),
        "format": cloud.format.replace(" point format", ", point format"),
        "points": int(len(cloud)),
        "crs": crs_label(crs),
        "horizontal_unit": crs.axis_info[0].unit_name if crs is not None and crs.axis_info else None,
        "bounds": [x0, y0, x1, y1],
        "z_range": [z0, z1],
        "classes": {f"{c} {ASPRS_CLASSES.get(c, 'other')}": int(counts[c]) for c in np.flatnonzero(counts).tolist()},
        "warnings": warns,
    }


# --- arguments --------------------------------------------------------------------------------------------
def _resolution(resolution) -> Tuple[float, float]:
    try:
        return checks.cell_size(resolution)
    except (ValueError, TypeError) as exc:
        raise _arg("resolution", resolution,
                   f"a finite number of metres > 0 or a pair (dx, dy) of them ({exc})") from None


def _finite(v, what: str) -> float:
    """A real number (offroad's rule: no bools, no strings, ints beyond float refused) that is finite, else NaN."""
    try:
        f = checks.real(v, what)
    except OffroadError:
        return math.nan
    return f if math.isfinite(f) else math.nan


def _check_args(vegetation_height, fill_holes, bounds):
    """vegetation_height as a float and the window (west, south, east, north) or None."""
    vh = _finite(vegetation_height, "vegetation_height")
    if not vh >= 0:
        raise _arg("vegetation_height", vegetation_height, "a finite number of metres >= 0")
    if not isinstance(fill_holes, (bool, np.bool_)):
        raise _arg("fill_holes", fill_holes, "True or False")
    if bounds is None:
        return vh, None
    try:
        vals = [] if isinstance(bounds, (str, bytes)) else list(bounds)
    except TypeError:
        vals = []
    vals = [_finite(v, "bounds") for v in vals]
    if len(vals) != 4 or not all(math.isfinite(v) for v in vals):
        raise _arg("bounds", bounds, "four finite numbers (west, south, east, north) in the file's CRS units")
    w, s, e, n = vals
    if not (w < e and s < n):
        raise _arg("bounds", bounds, "west < east and south < north (west, south, east, north)")
    return vh, (w, s, e, n)


def _nice(v: float) -> float:
    """The 1-2-5 value nearest above v."""
    e = math.floor(math.log10(v))
    for m in (1, 2, 5):
        if m * 10 ** e >= v * (1 - 1e-9):
            return float(m * 10 ** e)
    return float(10 ** (e + 1))


# --- gridding ---------------------------------------------------------------------------------------------
def grid_lidar(
    path,
    *,
    resolution=None,
    crs=None,
    z_unit=None,
    vegetation_height: float = 1.0,
    fill_holes: bool = True,
    bounds: Optional[Tuple[float, float, float, float]] = None,
) -> Terrain:
    """Grids a LAS/LAZ tile to a ground DEM with water, building and vegetation obstacles.

    See :func:`offroad.load_terrain` for the parameters and the module's
    docstring for the method. The grid's cells are aligned on multiples of the
    resolution in the file's CRS units; elevation and cell size come out in
    metres whatever the file's units (feet and US survey feet are converted
    from the CRS; z takes the CRS's vertical unit, or its horizontal one when it
    has none, the usual case for LAS files). The grid covers the points other
    than noise (classes 7 and 18).

    ``terrain.info`` records the ground source, the filled fraction, the number
    of points used and the points per class.

    Raises
    ------
    OffroadError
        A file that cannot be read (naming it and what is wrong), no CRS, a
        geographic CRS, no usable points, a bad argument (naming it and its
        value), a grid above ``offroad.limits.max_cells``.
    """
    p = Path(path)
    res = None if resolution is None else _resolution(resolution)
    vegetation_height, window = _check_args(vegetation_height, fill_holes, bounds)
    zf_given = unit_factor(z_unit, "z_unit") if z_unit is not None else None
    given = _given_crs(crs)
    cloud = _read_cloud(p)
    the_crs, crs_source, hf, zf, z_note = _grid_units(p, cloud, given, zf_given)
    warns = _grid_warnings(p, cloud, the_crs)
    if window is not None:
        _crop_to_window(p, cloud, window)
    has_ground, src_pts, n_src, box = _ground_points(p, cloud)
    rx, ry, res_note = _grid_resolution(res, box, hf, n_src, has_ground)
    sx, sy, x_lo, y_hi, rows, cols = _grid_layout(p, resolution, rx, ry, hf, box)
    cell = _bin(cloud, x_lo, y_hi, sx, sy, rows, cols)
    elev, measured, filled = _ground_dem(cloud, cell, src_pts, has_ground, rows, cols, zf, fill_holes)
    del src_pts
    from affine import Affine

    transform = Affine(sx, 0.0, x_lo, 0.0, -sy, y_hi)
    obst = _grid_obstacles(cloud, cell, elev, zf, vegetation_height)
    del cell
    info = _grid_info(cloud, has_ground, measured, filled, (rx, ry), res_note, crs_source, zf, z_note,
                      vegetation_height)
    if not has_ground:
        warns.append(f"{show(p)}: the tile has no ground class (2); the DEM uses the lowest return per cell")
    return Terrain(elev, (rx, ry), obstacles=obst, crs=the_crs, transform=transform, source=str(p),
                   warnings=tuple(warns), info=info)


def _grid_units(p: Path, cloud: _Cloud, given, zf_given):
    """The grid's CRS and its source, the horizontal factor to metres and the z factor with its note."""
    the_crs, crs_source = _file_crs(p, cloud, given)
    hf = 1.0
    if the_crs is not None:
        if the_crs.is_geographic:
            raise _error(p, f"LiDAR in a geographic CRS ({crs_label(the_crs)}) is not supported; reproject it "
                            "to a projected CRS (or pass crs= if the file's CRS tag is wrong)")
        hf = horizontal_factor(the_crs)
    if zf_given is not None:
        zf, z_note = zf_given, "given by the caller"
    else:
        vf = vertical_factor(the_crs)
        zf, z_note = (vf, "the CRS's vertical unit") if vf else (hf, "the horizontal unit (no vertical CRS)")
    return the_crs, crs_source, hf, zf, z_note


def _grid_warnings(p: Path, cloud: _Cloud, the_crs) -> List[str]:
    """laspy's notes, a suspicious CRS and header bounds that miss points (all the points, before any window)."""
    warns = list(cloud.notes) + [f"{show(p)}: {w}" for w in [_crs_check(the_crs, *_centre(cloud))] if w]
    bw = _bounds_warning(p, cloud)
    if bw:
        warns.append(bw)
    return warns


def _crop_to_window(p: Path, cloud: _Cloud, window: Tuple[float, float, float, float]) -> None:
    """Keeps the points inside ``window`` (west, south, east, north); none there is an error."""
    w, s, e, n = window
    keep = np.empty(len(cloud), dtype=bool)
    for i in range(0, len(cloud), _CHUNK):
        x, y = cloud.scaled(0, i, i + _CHUNK), cloud.scaled(1, i, i + _CHUNK)
        keep[i:i + _CHUNK] = (x >= w) & (x <= e) & (y >= s) & (y <= n)
    if not keep.any():
        (x0, x1), (y0, y1) = cloud.extent(0), cloud.extent(1)
        d = _decimals(*window)
        q = 10 ** d
        raise _error(p, f"no points in the requested area x {w:.{d}f}..{e:.{d}f}, y {s:.{d}f}..{n:.{d}f} "
                        f"(the file covers x {math.floor(x0 * q) / q:.{d}f}..{math.ceil(x1 * q) / q:.{d}f}, "
                        f"y {math.floor(y0 * q) / q:.{d}f}..{math.ceil(y1 * q) / q:.{d}f})")
    if not keep.all():
        cloud.take(keep)


def _ground_points(p: Path, cloud: _Cloud):
    """Whether the tile has a ground class, the mask and count of the points the ground is taken from, and the
    box (x_min, x_max, y_min, y_max) of the points other than noise."""
    cls = cloud.cls
    noise = (cls == _NOISE[0]) | (cls == _NOISE[1])
    ground = cls == _GROUND
    has_ground = bool(ground.any())
    src_pts = ground if has_ground else ~noise
    n_src = int(np.count_nonzero(src_pts))
    if n_src == 0:
        raise _error(p, f"no ground or usable points (all {len(cls)} are noise, classes 7 and 18)")
    usable = ~noise if noise.any() else None  # the grid covers the points other than noise
    del noise
    (x_min, x_max), (y_min, y_max) = cloud.extent(0, usable), cloud.extent(1, usable)
    return has_ground, src_pts, n_src, (x_min, x_max, y_min, y_max)


def _grid_resolution(res, box, hf: float, n_src: int, has_ground: bool) -> Tuple[float, float, str]:
    """The cell size (rx, ry) in metres, the caller's or about 2 source points a cell, and how it was chosen."""
    if res is not None:
        rx, ry = res
        return rx, ry, "given by the caller"
    x_min, x_max, y_min, y_max = box
    dx, dy = (x_max - x_min) * hf, (y_max - y_min) * hf  # metres
    line = 2.0 * (dx + dy) ** 2 / n_src  # points on a line: the area giving 2 a cell along it
    area = max(dx * dy, line, 1e-9)
    res_m = _nice(math.sqrt(2.0 / (n_src / area)))
    rx = ry = res_m
    kind = "ground " if has_ground else ""
    res_note = (f"chosen: about 2 {kind}points per cell ({n_src / area:.3g} per m^2)" if dx * dy >= line else
                f"chosen: about 2 {kind}points per cell along the points' line ({n_src / (dx + dy):.3g} per m)")
    return rx, ry, res_note


def _grid_layout(p: Path, resolution, rx: float, ry: float, hf: float, box):
    """The cell in map units (sx, sy), the grid's west and north edges and its rows and columns, checked
    against ``offroad.limits.max_cells``."""
    x_min, x_max, y_min, y_max = box
    what = f"{show(p)}: a {rx:g} x {ry:g} m grid over these points"
    sx, sy = rx / hf, ry / hf  # map units
    # the origin in cells and the span in cells, finite (Python's float division overflows to inf, and the
    # floor of inf is an OverflowError)
    layout = (x_min / sx, y_max / sy, (x_max - x_min) / sx, (y_max - y_min) / sy) if sx > 0 and sy > 0 else (math.nan,)
    if not all(math.isfinite(v) for v in layout):
        raise OffroadError(f"{what} cannot be laid out (cell {sx!r} x {sy!r} map units for coordinates up to "
                           f"{max(abs(x_min), abs(x_max), abs(y_min), abs(y_max)):.6g} spanning "
                           f"{x_max - x_min:.6g} x {y_max - y_min:.6g}); resolution={resolution!r} is out of range")
    x_lo = math.floor(x_min / sx) * sx
    if x_lo > x_min:  # rounding of the product (a cell far smaller than the coordinates)
        x_lo -= sx
    y_hi = math.ceil(y_max / sy) * sy
    if y_hi <= y_max:  # a point on the north edge belongs to the cell below it; or rounding
        y_hi += sy
    cols = int(math.floor((x_max - x_lo) / sx)) + 1
    rows = int(math.floor((y_hi - y_min) / sy)) + 1
    check_cells(rows, cols, what)
    return sx, sy, x_lo, y_hi, rows, cols


def _ground_dem(cloud: _Cloud, cell: np.ndarray, src_pts: np.ndarray, has_ground: bool, rows: int, cols: int,
                zf: float, fill_holes: bool) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The ground elevation grid (NaN where unknown), the mask of its measured cells and of its filled ones."""
    n = rows * cols
    # the ground: mean of the class-2 points per cell, or the lowest usable return
    ci = cell[src_pts]
    count = np.bincount(ci, minlength=n)
    sz, oz = cloud.scales[2], cloud.offsets[2]
    if has_ground:
        sums = np.bincount(ci, weights=cloud.Z[src_pts], minlength=n)  # exact: sums of integers below 2**53
        with np.errstate(invalid="ignore", divide="ignore"):
            elev = (sums / count * sz + oz) * zf
        del sums
    else:
        low = np.full(n, np.iinfo(np.int32).max, dtype=np.int32)
        np.minimum.at(low, ci, cloud.Z[src_pts])
        elev = (low * sz + oz) * zf
        del low
    del ci
    measured = count > 0
    del count
    elev[~measured] = np.nan
    elev = elev.reshape(rows, cols)
    measured = measured.reshape(rows, cols)
    filled = np.zeros((rows, cols), dtype=bool)
    if fill_holes and not measured.all() and np.count_nonzero(measured) >= 3:
        elev, filled = _fill(elev, measured, out=elev)
    return elev, measured, filled


def _grid_obstacles(cloud: _Cloud, cell: np.ndarray, elev: np.ndarray, zf: float,
                    vegetation_height: float) -> np.ndarray:
    """The obstacle codes: nodata, water and building points, vegetation above ``vegetation_height``."""
    rows, cols = elev.shape
    n = rows * cols
    cls = cloud.cls
    sz, oz = cloud.scales[2], cloud.offsets[2]
    obst = np.zeros((rows, cols), dtype=np.uint8)
    combine_obstacles(obst, ~np.isfinite(elev), OBSTACLE_CODES["nodata"])
    flat = elev.ravel()
    for code, c in (("water", _WATER), ("building", _BUILDING)):
        hit = np.zeros(n, dtype=bool)
        hit[cell[cls == c]] = True
        combine_obstacles(obst, hit.reshape(rows, cols), OBSTACLE_CODES[code])
    veg = (cls >= _VEGETATION[0]) & (cls <= _VEGETATION[-1])
    vc = cell[veg]
    above = (cloud.Z[veg] * sz + oz) * zf - flat[vc]
    tall = above > vegetation_height  # False where the ground is nodata (NaN)
    hit = np.zeros(n, dtype=bool)
    hit[vc[tall]] = True
    combine_obstacles(obst, hit.reshape(rows, cols), OBSTACLE_CODES["vegetation"])
    return obst


def _grid_info(cloud: _Cloud, has_ground: bool, measured: np.ndarray, filled: np.ndarray, res: Tuple[float, float],
               res_note: str, crs_source: str, zf: float, z_note: str, vegetation_height: float) -> dict:
    """``terrain.info`` of a gridded tile."""
    rx, ry = res
    cls = cloud.cls
    per_class = np.bincount(cls, minlength=256)
    return {
        "format": cloud.format,
        "points": int(len(cls)),
        "points_per_class": {int(c): int(per_class[c]) for c in np.flatnonzero(per_class)},
        "ground_source": "class 2 (ground), mean per cell" if has_ground
        else "no ground class in the tile: lowest return per cell (noise classes 7, 18 left out)",
        "measured_fraction": float(measured.mean()),
        "filled_fraction": float(filled.mean()),
        "resolution_m": [rx, ry],
        "resolution_note": res_note,
        "crs_source": crs_source,
        "z_unit_m": zf,
        "z_unit_note": z_note,
        "vegetation_height_m": vegetation_height,
    }


def _bin(cloud: _Cloud, x_lo: float, y_hi: float, sx: float, sy: float, rows: int, cols: int) -> np.ndarray:
    """The cell (row * cols + col) of every point, a chunk at a time (the float64 coordinates never whole).

    Points off the grid (noise, which does not set the grid's extent) go to its nearest edge cell."""
    n = len(cloud)
    cell = np.empty(n, dtype=np.int32 if rows * cols < 2 ** 31 else np.int64)
    for i in range(0, n, _CHUNK):
        col = (cloud.scaled(0, i, i + _CHUNK) - x_lo) / sx
        np.clip(col, 0, cols - 1, out=col)  # before the cast: a far noise point is no integer overflow
        row = (y_hi - cloud.scaled(1, i, i + _CHUNK)) / sy
        np.clip(row, 0, rows - 1, out=row)
        col, row = col.astype(np.int64), row.astype(np.int64)
        row *= cols
        row += col
        cell[i:i + _CHUNK] = row
    return cell


# --- hole filling (see the module's docstring) ------------------------------------------------------------
def _ragged(starts: np.ndarray, lens: np.ndarray) -> np.ndarray:
    """``concatenate([arange(s, s + k) for s, k in zip(starts, lens)])`` without a Python loop (int64)."""
    lens = np.asarray(lens, dtype=np.int64)
    ends = np.cumsum(lens)
    total = int(ends[-1]) if len(ends) else 0
    return np.repeat(np.asarray(starts, dtype=np.int64) - (ends - lens), lens) + np.arange(total)


def _batches(cells: np.ndarray, per: int) -> Iterator[Tuple[int, int]]:
    """Consecutive slices (a, b) of items whose ``cells`` add up to at most ``per`` (or one item alone)."""
    ends = np.cumsum(cells)
    a = 0
    while a < len(cells):
        base = int(ends[a - 1]) if a else 0
        b = max(int(np.searchsorted(ends, base + per, side="right")), a + 1)
        yield a, b
        a = b


def _ring4(mask: np.ndarray) -> np.ndarray:
    """Cells 4-adjacent to ``mask`` and not in it."""
    out = np.zeros_like(mask)
    out[1:, :] |= mask[:-1, :]
    out[:-1, :] |= mask[1:, :]
    out[:, 1:] |= mask[:, :-1]
    out[:, :-1] |= mask[:, 1:]
    out &= ~mask
    return out


def _span(t, r, tr, tc):
    """Per (triangle t, row r) pair: the first and last integer column of the closed triangle on that row."""
    lo = np.full(len(t), np.iinfo(np.int64).max)
    hi = np.full(len(t), np.iinfo(np.int64).min)
    for a, b in ((0, 1), (1, 2), (2, 0)):
        ra, rb, ca, cb = tr[t, a], tr[t, b], tc[t, a], tc[t, b]
        on = (r >= np.minimum(ra, rb)) & (r <= np.maximum(ra, rb))
        flat = ra == rb
        den = rb - ra  # the edge crosses the row at column ca + (r - ra) (cb - ca) / den = num / den
        num = ca * den + (r - ra) * (cb - ca)
        neg = den < 0
        den = np.where(neg, -den, den)
        num = np.where(neg, -num, num)
        den[flat] = 1
        first = np.where(flat, np.minimum(ca, cb), -((-num) // den))  # ceil
        last = np.where(flat, np.maximum(ca, cb), num // den)  # floor
        np.minimum(lo, np.where(on, first, lo), out=lo)
        np.maximum(hi, np.where(on, last, hi), out=hi)
    return lo, hi


def _raster(tr: np.ndarray, tc: np.ndarray, target: np.ndarray) -> Iterator[Tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """The cells of ``target`` in closed triangles with integer vertex rows ``tr`` and columns ``tc`` (T, 3).

    Yields them a batch of at most ``_RASTER_BATCH`` cells (and triangle rows) at a time: rows, columns and
    the triangle (its index in ``tr``) of each, int32 where the grid allows (a cell on a shared edge once per
    triangle, in the order of the triangles). Exact: integer arithmetic throughout. Zero-area triangles are
    skipped.
    """
    rows, cols = target.shape
    it = np.int32 if max(rows, cols, len(tr)) < 2 ** 31 - 1 else np.int64
    tr = tr.astype(np.int64)
    tc = tc.astype(np.int64)
    area2 = (tr[:, 1] - tr[:, 0]) * (tc[:, 2] - tc[:, 0]) - (tr[:, 2] - tr[:, 0]) * (tc[:, 1] - tc[:, 0])
    tids = np.flatnonzero(area2 != 0)
    if not len(tids):
        return
    tr, tc = tr[tids], tc[tids]
    cum = np.zeros((rows, cols + 1), dtype=np.int32 if cols < 2 ** 31 - 1 else np.int64)  # targets up to a column
    np.cumsum(target, axis=1, out=cum[:, 1:])
    rlo = np.maximum(tr.min(axis=1), 0)
    height = np.maximum(np.minimum(tr.max(axis=1), rows - 1) - rlo + 1, 0)
    per = _RASTER_BATCH
    for a, b in _batches(height, per):  # (triangle, row) pairs
        h = height[a:b]
        t = np.repeat(np.arange(a, b), h)
        r = _ragged(rlo[a:b], h)
        lo, hi = _span(t, r, tr, tc)
        np.maximum(lo, 0, out=lo)
        np.minimum(hi, cols - 1, out=hi)
        ok = lo <= hi
        t, r, lo, hi = t[ok], r[ok], lo[ok], hi[ok]
        ok = cum[r, hi + 1] > cum[r, lo]  # spans with a target in them
        t, r, lo, hi = t[ok], r[ok], lo[ok], hi[ok]
        k = hi - lo + 1
        if len(k) and int(k.max()) > per:  # spans longer than a batch, in pieces
            pieces = (k + per - 1) // per
            piece = _ragged(np.zeros(len(k), np.int64), pieces)
            sel = np.repeat(np.arange(len(k)), pieces)
            t, r, lo, hi = t[sel], r[sel], lo[sel] + piece * per, hi[sel]
            hi = np.minimum(hi, lo + per - 1)
            k = hi - lo + 1
        for c, d in _batches(k, per):  # cells
            kk = k[c:d]
            tt, rr = np.repeat(t[c:d], kk), np.repeat(r[c:d], kk)
            cc = _ragged(lo[c:d], kk)
            inside = target[rr, cc]
            yield rr[inside].astype(it), cc[inside].astype(it), tids[tt[inside]].astype(it)


def _weights(r, c, vr, vc) -> np.ndarray:
    """Barycentric weights (n, 3) of cells (r, c) in triangles with integer vertices (vr, vc) (n, 3)."""
    r, c, vr, vc = (np.asarray(a, dtype=np.int64) for a in (r, c, vr, vc))  # exact products
    r1, r2, r3 = vr[:, 0], vr[:, 1], vr[:, 2]
    c1, c2, c3 = vc[:, 0], vc[:, 1], vc[:, 2]
    d = (r2 - r1) * (c3 - c1) - (r3 - r1) * (c2 - c1)
    n2 = (r - r1) * (c3 - c1) - (r3 - r1) * (c - c1)
    n3 = (r2 - r1) * (c - c1) - (r - r1) * (c2 - c1)
    n1 = d - n2 - n3
    return np.stack([n1, n2, n3], axis=1).astype(np.float64) / d[:, None].astype(np.float64)


def _interpolate(elev: np.ndarray, vr: np.ndarray, vc: np.ndarray, wts: np.ndarray) -> np.ndarray:
    vz = elev[vr, vc]
    vals = np.einsum("ij,ij->i", vz, wts)
    return np.clip(vals, vz.min(axis=1), vz.max(axis=1))  # a convex combination: no rounding past its vertices


#: hole shape key -> (cell rows, cell cols, vertex rows, vertex cols, weights), relative to the shape's box
_SHAPES: Dict[int, Tuple[np.ndarray, ...]] = {}


def _shape_key(h, w, mask):
    return (mask << 6) | ((h - 1) << 3) | (w - 1)


def _shape_table(key: int) -> Tuple[np.ndarray, ...]:
    """The interpolation of a small hole shape from the Delaunay triangulation of its ring."""
    got = _SHAPES.get(key)
    if got is not None:
        return got
    from scipy.spatial import Delaunay

    h, w, mask = ((key >> 3) & 7) + 1, (key & 7) + 1, key >> 6
    hole = np.zeros((h + 2, w + 2), dtype=bool)
    hole[1:-1, 1:-1] = np.array([(mask >> k) & 1 for k in range(h * w)], dtype=bool).reshape(h, w)
    rr, rc = np.nonzero(_ring4(hole))
    simp = Delaunay(np.column_stack([rr, rc]).astype(np.float64)).simplices
    pr, pc, pt = (np.concatenate(a).astype(np.int64) for a in zip(*_raster(rr[simp], rc[simp], hole)))
    _, first = np.unique(pr * (w + 2) + pc, return_index=True)  # a cell on a shared edge: its first triangle
    pr, pc, pt = pr[first], pc[first], pt[first]
    if len(pr) != int(hole.sum()):  # cannot happen: a ring's hull holds what it encloses
        raise AssertionError(f"hole shape {h} x {w} ({mask:#x}) is not covered by its ring's triangulation")
    vr, vc = rr[simp[pt]], rc[simp[pt]]
    got = (pr - 1, pc - 1, vr - 1, vc - 1, _weights(pr, pc, vr, vc))
    _SHAPES[key] = got
    return got


def _hole_cells(labels: np.ndarray) -> Iterator[Tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Rows, columns and labels of the labelled cells, in row-major order, about ``_RASTER_BATCH`` at a time."""
    rows, cols = labels.shape
    step = max(1, _RASTER_BATCH // max(cols, 1))
    for r0 in range(0, rows, step):
        block = labels[r0:r0 + step]
        hr, hc = np.nonzero(block)
        lab = block[hr, hc]
        hr += r0
        yield hr, hc, lab


def _fill(elev: np.ndarray, measured: np.ndarray, out: Optional[np.ndarray] = None) -> Tuple[np.ndarray, np.ndarray]:
    """Linear interpolation of the holes inside the convex hull of the measured cells (see the docstring).

    Returns the filled elevation (``out``, which may be ``elev`` itself: only holes are written, only measured
    cells read; by default a copy) and the mask of the filled cells."""
    from scipy import ndimage

    rows, cols = measured.shape
    if out is None:
        out = elev.copy()
    filled = np.zeros_like(measured)
    labels, ncomp = ndimage.label(~measured)  # 4-connected components
    size = np.zeros(ncomp + 1, dtype=np.int64)
    rmin = np.full(ncomp + 1, rows, dtype=np.int64)
    rmax = np.full(ncomp + 1, -1, dtype=np.int64)
    cmin = np.full(ncomp + 1, cols, dtype=np.int64)
    cmax = np.full(ncomp + 1, -1, dtype=np.int64)
    for hr, hc, lab in _hole_cells(labels):
        np.add.at(size, lab, 1)
        np.minimum.at(rmin, lab, hr)
        np.maximum.at(rmax, lab, hr)
        np.minimum.at(cmin, lab, hc)
        np.maximum.at(cmax, lab, hc)
    small = (size <= SMALL_HOLE) & (rmin > 0) & (cmin > 0) & (rmax < rows - 1) & (cmax < cols - 1)
    small[0] = False
    if small.any():
        _fill_small(elev, labels, small, rmin, rmax, cmin, cmax, out, filled)
    # the other components: triangulations of their rings, one per band of rows, in threads (Qhull lets go of
    # the GIL); a component goes with the band of its first row, and its ring is all its triangles need
    large = np.flatnonzero(~small[1:]) + 1
    if len(large):
        bands = _bands(rmin[large], size[large], rows)
        nb = int(bands.max()) + 1
        comp_band = np.full(ncomp + 1, -1, dtype=np.int8 if nb < 128 else np.int32)
        comp_band[large] = bands
        band_map = comp_band[labels]  # the band of every cell of a large component, -1 elsewhere
        del labels, comp_band
        first = np.full(nb, rows, dtype=np.int64)
        last = np.full(nb, -1, dtype=np.int64)
        np.minimum.at(first, bands, rmin[large])
        np.maximum.at(last, bands, rmax[large])
        jobs = [(g, max(int(first[g]) - 1, 0), min(int(last[g]) + 2, rows)) for g in range(nb)]  # rows with the ring

        def job(args):
            _fill_band(elev, measured, band_map, *args, out, filled)

        if len(jobs) > 1:
            from concurrent.futures import ThreadPoolExecutor

            with ThreadPoolExecutor(len(jobs)) as pool:
                list(pool.map(job, jobs))
        else:
            job(jobs[0])
    return out, filled


def _fill_small(elev, labels, small, rmin, rmax, cmin, cmax, out, filled) -> None:
    """The small enclosed components: one table per shape (the box of up to 8 cells is at most 4 x 5: 20 bits),
    applied to ``_RASTER_BATCH`` cells at a time."""
    h, w = rmax - rmin + 1, cmax - cmin + 1
    bits = np.zeros(len(small), dtype=np.int64)
    for hr, hc, lab in _hole_cells(labels):
        sel = small[lab]
        ls = lab[sel]
        np.bitwise_or.at(bits, ls, np.int64(1) << ((hr[sel] - rmin[ls]) * w[ls] + (hc[sel] - cmin[ls])))
    comps = np.flatnonzero(small)
    keys, inv = np.unique(_shape_key(h[comps], w[comps], bits[comps]), return_inverse=True)
    tables = [_shape_table(int(k)) for k in keys]
    lens = np.array([len(t[0]) for t in tables])
    starts = np.cumsum(lens) - lens
    cat = [np.concatenate([t[i] for t in tables]) for i in range(5)]
    k = lens[inv]  # cells of each component
    for a, b in _batches(k, _RASTER_BATCH):
        kk = k[a:b]
        idx = _ragged(starts[inv[a:b]], kk)
        r0, c0 = np.repeat(rmin[comps[a:b]], kk), np.repeat(cmin[comps[a:b]], kk)
        pr, pc = r0 + cat[0][idx], c0 + cat[1][idx]
        out[pr, pc] = _interpolate(elev, r0[:, None] + cat[2][idx], c0[:, None] + cat[3][idx], cat[4][idx])
        filled[pr, pc] = True


def _bands(first_row: np.ndarray, cells: np.ndarray, rows: int) -> np.ndarray:
    """Band (0, 1, ...) of each large component: as many bands of rows as cores to use, about equal in cells."""
    cores = _THREADS
    if cores is None:
        try:
            cores = len(os.sched_getaffinity(0))
        except (AttributeError, OSError):
            cores = os.cpu_count() or 1
        cores = min(cores, 4)
    k = max(1, min(cores, int(cells.sum()) // _BAND_CELLS))  # small jobs are not worth a thread
    if k == 1:
        return np.zeros(len(first_row), dtype=np.int64)
    per_row = np.bincount(first_row, weights=cells, minlength=rows)
    edges = np.searchsorted(np.cumsum(per_row), per_row.sum() * np.arange(1, k) / k)
    return np.searchsorted(edges, first_row, side="right")


def _fill_band(elev, measured, band_map, g: int, r0: int, r1: int, out, filled) -> None:
    """Fills the holes of the large components in band ``g``, which lie with their ring in rows r0:r1, writing
    ``out`` and ``filled`` a batch at a time (the other bands write other cells)."""
    target = band_map[r0:r1] == g
    rr, rc = np.nonzero(_ring4(target) & measured[r0:r1])
    tri = _delaunay(rr + r0, rc)  # the grid's own rows: Qhull breaks ties (cocircular cells) by the coordinates
    if tri is None:
        return
    tr, tc = rr[tri.simplices], rc[tri.simplices]
    del tri, rr, rc
    for pr, pc, pt in _raster(tr, tc, target):
        vr, vc = tr[pt], tc[pt]
        vals = _interpolate(elev, vr + r0, vc, _weights(pr, pc, vr, vc))
        pr += r0
        out[pr, pc] = vals
        filled[pr, pc] = True


def _delaunay(rr: np.ndarray, rc: np.ndarray):
    """scipy's Delaunay of the cells (rr, rc), or None when they span no area (fewer than 3, or on a line)."""
    from scipy.spatial import Delaunay, QhullError

    if len(rr) < 3:
        return None
    try:
        return Delaunay(np.column_stack([rr, rc]).astype(np.float64))
    except (QhullError, ValueError):  # all on a line: nothing inside
        return None
