"""Adversarial weather files: corrupt, truncated and edge-case inputs of every format.

Every case asserts the class of its outcome, one of two:

- ``error``: a clean :class:`offroad.OffroadError` (or its subclass
  :class:`offroad.WeatherDataMissing` when deciding), one line, naming the
  file (and the line, column and value where there is one), raised without a
  chained exception from a dependency;
- ``ok``: a record whose decision on every day agrees with an independent,
  plain-Python reading of the same bytes (the oracle below: ``csv``, ``float``
  and ``math.fsum``, one value at a time), including the days it cannot decide.
  The oracle restates the documented rules (it cannot test them); the cases
  that test a rule itself (LCD hourly coverage, SOD against hourly sums) state
  their expected amounts and labels by hand.

The files are built in ``tmp_path`` from the real NOAA excerpts in
``tests/data/weather`` (see SOURCES.md there) by editing their lines, or from
scratch. "Dry" is never an accepted outcome of a corrupted wet day.
"""
from __future__ import annotations

import csv
import datetime as dt
import io
import math
import os
import random
from collections import defaultdict
from pathlib import Path
from typing import Callable, Dict, List, NamedTuple, Optional

import numpy as np
import pytest

import offroad
from offroad import OffroadError, OffroadWarning
from offroad.weather import WeatherDataMissing, WeatherRules, load_weather
from adversarial import assert_clean_error, run_cli
from weather_data import DLY_2000, DLY_2005, DV, EPS_MM, LCD, REAL, SEA, SEA_2012, SEA_LEGACY, csv_rows, csv_text, write
from weather_data import sea  # noqa: F401 (a fixture, shared with test_weather.py)

UNITS = {SEA: "us", DV: "us", SEA_LEGACY: "tenths", SEA_2012: "tenths", LCD: "metric"}  # what the files are


# ----------------------------------------------------------------------------- the oracle

class Day(NamedTuple):
    prcp: Optional[float]  # mm, the day's total
    snow: Optional[float]
    snwd: Optional[float]
    wet_sign: bool  # a wet weather type (default rules)
    lower: Optional[float] = None  # mm, what the hourly reports of a day without a total add up to, at least


WET_WT = {"WT04", "WT05", "WT06", "WT14", "WT15", "WT16", "WT17", "WT18", "WT19"}  # GHCN readme: pellets .. unknown
WET_METAR = {"RA", "DZ", "SN", "SG", "PL", "PE", "IP", "GR", "GS", "UP", "GL"}
WET_4680 = (set(range(21, 26)) | set(range(40, 49)) | set(range(50, 59)) | set(range(60, 69)) | set(range(70, 78))
            | set(range(80, 88)) | {89, 92, 93, 95, 96})
DESCRIPTORS = ("MI", "PR", "BC", "DR", "BL", "SH", "TS", "FZ")


def _scale(units):
    if units == "us":
        return {"PRCP": 25.4, "SNOW": 25.4, "SNWD": 25.4}
    return {"PRCP": 0.1, "SNOW": 1.0, "SNWD": 1.0} if units == "tenths" else {"PRCP": 1.0, "SNOW": 1.0, "SNWD": 1.0}


def _dict_rows(path: Path):
    """The rows of a CSV file as dicts, blank rows skipped (also before the header)."""
    with open(path, newline="", encoding="utf-8-sig") as f:
        rows = [r for r in csv.reader(f) if any(c.strip() for c in r)]
    return [dict(zip([h.strip() for h in rows[0]], r)) for r in rows[1:]]


def _oracle_cdo(path: Path, units: str) -> Dict[dt.date, Day]:
    scale, out = _scale(units), {}
    for row in _dict_rows(path):
        d = row["DATE"].strip().replace("-", "")
        date = dt.date(int(d[:4]), int(d[4:6]), int(d[6:]))

        def num(e):
            v = (row.get(e) or "").strip()
            return None if v in ("", "-9999") else float(v) * scale[e]
        out[date] = Day(num("PRCP"), num("SNOW"), num("SNWD"),
                        any((row.get(w) or "").strip() == "1" for w in WET_WT))
    return out


def _oracle_dly(path: Path) -> Dict[dt.date, Day]:
    values: Dict[dt.date, dict] = defaultdict(dict)
    for line in path.read_text().splitlines():
        if not line.strip():
            continue
        year, month, element = int(line[11:15]), int(line[15:17]), line[17:21]
        for k in range(31):
            group = line[21 + 8 * k: 29 + 8 * k]
            try:
                date = dt.date(year, month, k + 1)
            except ValueError:
                continue
            values[date]  # every day of a month present is in the record
            if int(group[:5]) != -9999 and group[6] == " ":
                values[date][element] = int(group[:5])
    return {d: Day(v["PRCP"] / 10 if "PRCP" in v else None, v.get("SNOW"), v.get("SNWD"),
                   any(v.get(w) == 1 for w in WET_WT)) for d, v in values.items()}


def _lcd_value(v: str) -> Optional[float]:
    v = v.strip()
    v = v[:-1] if v.endswith("s") else v
    return 0.0 if v == "T" else None if v in ("", "M", "*") else float(v)


def _wet_text(text: str, daily: bool) -> bool:
    for k, section in enumerate([text] if daily else text.split("|")):
        for tok in section.split():
            head = tok.split(":")[0]
            if head.isdigit():
                if k == 1 and int(head) in WET_4680:
                    return True
                continue
            t = head.lstrip("+-")
            if t.startswith("VC"):
                continue
            descr = []
            while t[:2] in DESCRIPTORS:
                descr.append(t[:2])
                t = t[2:]
            groups = {t[i:i + 2] for i in range(0, len(t), 2)}
            if "BL" in descr or "DR" in descr:
                groups.discard("SN")
            if groups & WET_METAR or (not groups and "SH" in descr):
                return True
    return False


def _oracle_lcd(path: Path) -> Dict[dt.date, Day]:
    days: Dict[dt.date, dict] = defaultdict(lambda: {"sod": {}, "fm15": [], "wet": False})
    for row in _dict_rows(path):
        kind = row["REPORT_TYPE"].strip()
        if kind != "SOD" and not kind.startswith("FM-"):
            continue
        when = dt.datetime.fromisoformat(row["DATE"].strip())
        day = days[when.date()]
        if kind == "SOD":
            day["sod"] = row
            day["wet"] |= _wet_text(row.get("DailyWeather") or "", daily=True)
            continue
        day["wet"] |= _wet_text(row.get("HourlyPresentWeatherType") or "", daily=False)
        v = _lcd_value(row.get("HourlyPrecipitation") or "")
        if kind == "FM-15" and v is not None:
            day["fm15"].append((when, v))
    out = {}
    for d, x in days.items():
        sod = x["sod"]
        prcp, lower = _lcd_value(sod.get("DailyPrecipitation") or ""), None
        if x["fm15"]:  # the documented rule: a total when every clock hour has a value, the larger of two totals
            summed = math.fsum(v for _, v in x["fm15"])
            if prcp is not None:
                prcp = max(prcp, summed)
            elif len({w.hour for w, _ in x["fm15"]}) == 24:
                prcp = summed
            else:
                lower = summed
        out[d] = Day(prcp, _lcd_value(sod.get("DailySnowfall") or ""), _lcd_value(sod.get("DailySnowDepth") or ""),
                     x["wet"], lower)
    return out


def _oracle(path: Path, like: Path) -> Dict[dt.date, Day]:
    """The plain reading of ``path``, a file of the same format and units as the real file ``like``."""
    if like.suffix == ".dly":
        return _oracle_dly(path)
    return _oracle_lcd(path) if like == LCD else _oracle_cdo(path, UNITS[like])


def _decide(days: Dict[dt.date, Day], d: dt.date, rain_mm=2.5, lookback=3) -> str:
    """The default rules, one day at a time: 'wet', 'dry' or 'missing'. A lower bound counts towards the
    threshold (it can prove a day wet) but does not make a day decidable."""
    today = days.get(d)
    wet = today is not None and (today.wet_sign or (today.snwd or 0) > 0 or (today.snow or 0) > 0)
    window = [days.get(d - dt.timedelta(k)) for k in range(lookback)]
    have = [w.prcp if w.prcp is not None else w.lower for w in window
            if w is not None and (w.prcp is not None or w.lower is not None)]
    total = math.fsum(have)
    wet |= bool(have) and total > EPS_MM and total >= rain_mm - EPS_MM
    if wet:
        return "wet"
    return "missing" if today is None or today.prcp is None else "dry"


def _any_reason(reasons, text) -> bool:
    return any(text in r for r in reasons)


def _label(rec, d, **kwargs) -> str:
    try:
        return rec.classify(d, **kwargs).label
    except WeatherDataMissing:
        return "missing"


def assert_agrees(path: Path, like: Path, **load):
    """Class ``ok``: the record agrees with the oracle on every day (decision and amounts)."""
    days = _oracle(path, like)
    rec = load_weather(path, **load)
    assert (rec.start, rec.end) == (min(days), max(days))
    every = [rec.start + dt.timedelta(k) for k in range((rec.end - rec.start).days + 1)]
    for d in every:
        assert _label(rec, d) == _decide(days, d), (path.name, d)
    for k, field in enumerate(("prcp_mm", "snow_mm", "snwd_mm")):
        want = [days[d][k] if d in days and days[d][k] is not None else math.nan for d in every]
        np.testing.assert_allclose(rec.daily[field], want, rtol=1e-12, atol=1e-12, equal_nan=True,
                                   err_msg=f"{path.name} {field}")
    return rec


def assert_error(path, *parts, date=None, kind=OffroadError) -> str:
    """Class ``error``: a clean OffroadError naming the file and every part; returns the message."""
    try:
        rec = load_weather(path)
        if date is not None:
            rec.classify(date)
    except OffroadError as e:
        assert type(e) is kind, (type(e), e)
        assert e.__cause__ is None and (e.__context__ is None or e.__suppress_context__), "a chained exception"
        msg = str(e)
        shown = os.fsencode(Path(path).name).decode("utf-8", "backslashreplace")
        assert shown in msg and "\n" not in msg, msg
        for p in parts:
            assert p in msg, (p, msg)
        return msg
    pytest.fail(f"{Path(path).name}: no error" + (f"; classify({date}) = {rec.classify(date).label}" if date else ""))


# ----------------------------------------------------------------------------- building the files

def _edit(path, date_prefix, column, value, *, n=1):
    """The rows of ``path`` with ``column`` set to ``value`` on the first ``n`` rows whose DATE starts with
    ``date_prefix``, and the line number (1-based) of the first row edited."""
    rows = csv_rows(path)
    c, r0 = rows[0].index(column), None
    for i, r in enumerate(rows[1:], start=2):
        if r[rows[0].index("DATE")].startswith(date_prefix) and n:
            r[c], n = value, n - 1
            r0 = r0 or i
    assert r0, (path, date_prefix)
    return rows, r0


def _edited(tmp_path, path, date_prefix, column, value, name=None, **kw):
    rows, line = _edit(path, date_prefix, column, value, **kw)
    return write(tmp_path, name or f"edit{path.suffix}", csv_text(rows, path)), line


def _dly_lines(path) -> List[str]:
    return path.read_text().splitlines(True)


def _dly_line_of(lines, ym_element) -> int:
    return next(k for k, s in enumerate(lines) if s[11:21] == ym_element)


def _dly_set(line: str, day: int, group: str) -> str:
    """Replace the 8-character group (value + MFLAG + QFLAG + SFLAG) of ``day`` (1-based)."""
    k = 21 + 8 * (day - 1)
    return line[:k] + group + line[k + 8:]


# ----------------------------------------------------------------------------- real files agree with the oracle

@pytest.mark.parametrize("name", REAL)
def test_ok_real_file_agrees_with_the_oracle(name):
    assert_agrees(REAL[name], REAL[name])


# ----------------------------------------------------------------------------- truncation at many offsets

def _cuts(path: Path, seed: int):
    data = path.read_bytes()
    ends = [k + 1 for k, b in enumerate(data) if b == 10]
    first = ends[0]
    rng = random.Random(seed)
    mid_line = {1, first // 2, first - 1, first + 1, first + 3, ends[1] - 2, len(data) - 1}
    mid_line |= {rng.randrange(first + 1, len(data)) for _ in range(6)}
    mid_line -= set(ends)
    at_line = {first, ends[1], ends[-2]} | {rng.choice(ends[2:-2]) for _ in range(2)}
    return [(k, "mid-line") for k in sorted(mid_line)] + [(k, "line end") for k in sorted(at_line)]


TRUNCATIONS = [(name, off, where) for s, name in enumerate(REAL) for off, where in _cuts(REAL[name], s)]


@pytest.mark.parametrize("name, offset, where", TRUNCATIONS, ids=[f"{n}-{o}-{w}" for n, o, w in TRUNCATIONS])
def test_truncated(tmp_path, name, offset, where):
    """Class ok when what remains is a whole, shorter file (it ends at a line end; a .dly line is whole at 269
    characters, with or without its line break) holding data; class error otherwise."""
    real = REAL[name]
    data = real.read_bytes()[:offset]
    p = write(tmp_path, f"cut{real.suffix}", data)
    tail = data[data.rfind(b"\n") + 1:]
    if real.suffix == ".dly":
        whole = len(tail) in (0, 269)
        needed = any(s[17:21] == "PRCP" or s[17:19] == "WT" for s in data.decode().splitlines() if len(s) == 269)
        ok = whole and needed
    else:
        ok = tail == b"" and data.count(b"\n") >= 2
    if ok:
        assert_agrees(p, real)
    else:
        assert_error(p)


@pytest.mark.parametrize("data", [b"", b"   ", b"\n\n", b" \t\r\n \n", " \u3000\n".encode()])
def test_error_empty_and_whitespace_only(tmp_path, data):
    """The format is told from the content, so the name (.csv, .dly) does not matter: each input once."""
    assert_error(write(tmp_path, "empty.csv", data), "empty")


# ----------------------------------------------------------------------------- encodings, line ends, bytes

@pytest.mark.parametrize("name", REAL)
@pytest.mark.parametrize("how", ["bom", "crlf", "cr", "blank lines", "leading blank lines"])
def test_ok_encodings_and_line_ends(tmp_path, name, how):
    text = REAL[name].read_text()
    lines = text.splitlines(True)
    if how == "bom":
        data = b"\xef\xbb\xbf" + text.encode()
    elif how in ("crlf", "cr"):
        data = text.replace("\n", "\r\n" if how == "crlf" else "\r").encode()
    elif how == "blank lines":
        data = "".join(s + ("\n" if k % 7 == 3 else "") for k, s in enumerate(lines)).encode()
    else:
        data = ("\n  \n" + text).encode()
    assert_agrees(write(tmp_path, f"x{REAL[name].suffix}", data), REAL[name])


@pytest.mark.parametrize("name, line, char", [("cdo", 3, 30), ("dly-2005", 0, 0), ("lcd", -1, 5)])
def test_error_nul_byte(tmp_path, name, line, char):
    """Refused before the format is told (so one file of each kind, not every file): a data line, the first
    byte, the last line."""
    lines = REAL[name].read_text().splitlines(True)
    lines[line] = lines[line][:char] + "\x00" + lines[line][char + 1:]
    data = "".join(lines)
    assert_error(write(tmp_path, f"nul{REAL[name].suffix}", data),
                 f"line {line % len(lines) + 1}: a NUL byte at offset {data.index(chr(0))}")


@pytest.mark.parametrize("encoding, parts", [
    ("utf-16", ["not UTF-8 text: byte 0xff at offset 0 (line 1", "UTF-16 byte-order mark"]),  # little-endian, BOM
    ("utf-16-be", ["line 1: a NUL byte at offset 0"]),  # no BOM: ASCII as UTF-16 is valid UTF-8 with NUL bytes
])
def test_error_utf16(tmp_path, encoding, parts):
    """The bytes of the file decide the outcome, not its format: one case per distinct first bytes."""
    p = write(tmp_path, "u16.csv", SEA.read_text().encode(encoding))
    assert_error(p, *parts)
    big_endian_bom = write(tmp_path, "u16be.csv", b"\xfe\xff" + SEA.read_text().encode("utf-16-be"))
    assert_error(big_endian_bom, "byte 0xfe at offset 0 (line 1", "UTF-16 byte-order mark")


def test_error_latin1_station_name(tmp_path):
    """Decision: no guessing of encodings. A Latin-1 name is an error naming the byte, its offset and line."""
    text = DV.read_text().replace("DEATH VALLEY", "VALL\xc9E DE LA MORT")
    data = text.encode("latin-1")
    off = data.index(b"\xc9")
    assert_error(write(tmp_path, "latin1.csv", data), f"byte 0xc9 at offset {off} (line 2,", "iconv")
    # the same text in UTF-8 is read, name and all
    rec = load_weather(write(tmp_path, "utf8.csv", text.encode()))
    assert rec.name == "VALL\xc9E DE LA MORT NATIONAL PARK, CA US"
    assert rec.summary()["conditions"] == load_weather(DV).summary()["conditions"]


def test_error_non_ascii_in_dly(tmp_path):
    lines = _dly_lines(DLY_2005)
    lines[2] = lines[2][:40] + "\xe9" + lines[2][41:]
    assert_error(write(tmp_path, "accent.dly", "".join(lines)), "line 3, character 41: '\xe9' is not ASCII")


def _bytes_name(tmp_path, data: bytes) -> Path:
    raw = os.fsencode(tmp_path) + b"/wx\xff.csv"
    with open(raw, "wb") as f:
        f.write(data)
    return Path(os.fsdecode(raw))


def test_non_utf8_file_name(tmp_path):
    p = _bytes_name(tmp_path, SEA.read_bytes())
    rec = load_weather(p)  # class ok: read, and the record keeps the path
    assert rec.path == p and rec.classify("2015-03-15").wet
    msg = assert_error(Path(os.fsdecode(os.fsencode(tmp_path) + b"/no\xfe.csv")), "no\\xfe.csv: weather file not found")
    msg.encode("utf-8")  # no lone surrogate: printable and encodable anywhere
    with pytest.raises(OffroadError, match=r"^wx\\xff\.csv: 2016-01-01 is outside the weather record") as e:
        rec.classify("2016-01-01")
    str(e.value).encode("utf-8")
    lines = SEA.read_text().splitlines(True)
    lines[74] = lines[74].replace('"2.20"', '"-9.99"')
    os.remove(os.fsencode(p))
    p = _bytes_name(tmp_path, "".join(lines).encode())
    msg = assert_error(p, "wx\\xff.csv, line 75, column PRCP: '-9.99' in (= -253.7 mm) is negative")
    msg.encode("utf-8")


# ----------------------------------------------------------------------------- structure

@pytest.mark.parametrize("like", [SEA, SEA_LEGACY, LCD])
def test_ok_quoting_changed(tmp_path, like):
    """Every field quoted, or only where needed: the same record."""
    for k, quoting in enumerate((csv.QUOTE_ALL, csv.QUOTE_MINIMAL)):
        out = io.StringIO()
        csv.writer(out, quoting=quoting, lineterminator="\n").writerows(csv_rows(like))
        assert_agrees(write(tmp_path, f"q{k}.csv", out.getvalue()), like)


def test_error_unbalanced_quote(tmp_path):
    lines = SEA.read_text().splitlines(True)
    for k in (10, len(lines) - 3):  # an opening quote without its end swallows what follows
        cut = lines[:k] + [lines[k].replace('"0.0"', '"0.0', 1)] + lines[k + 1:]
        assert cut[k] != lines[k]
        assert_error(write(tmp_path, "quote.csv", "".join(cut)), f"line {k + 1}")


def _drop_columns(tmp_path, like, drop, name="drop.csv"):
    rows = csv_rows(like)
    keep = [k for k, h in enumerate(rows[0]) if not drop(h)]
    return write(tmp_path, name, csv_text([[r[k] for k in keep] for r in rows], like))


@pytest.mark.parametrize("like, drop, parts", [
    (SEA, lambda h: h == "PRCP" or h.startswith("WT"), ["none of the needed columns: expected PRCP"]),
    (SEA_LEGACY, lambda h: h == "PRCP" or h.startswith("WT"), ["none of the needed columns"]),
    (SEA, lambda h: h == "DATE", ["no DATE column"]),
    (LCD, lambda h: h == "REPORT_TYPE", ["expected REPORT_TYPE"]),
    (LCD, lambda h: h in ("DATE",), ["no DATE column"]),
])
def test_error_missing_needed_columns(tmp_path, like, drop, parts):
    assert_error(_drop_columns(tmp_path, like, drop), *parts)


def test_error_dly_without_needed_elements(tmp_path):
    keep = [s for s in _dly_lines(DLY_2005) if s[17:21] in ("TMAX", "TMIN")]
    assert_error(write(tmp_path, "temps.dly", "".join(keep)), "none of the needed elements")


def test_missing_column_is_never_dry(tmp_path):
    """PRCP dropped from the 2012 legacy file, its weather types kept: wet where a wet type is reported,
    'no precipitation data' (an error) elsewhere, dry nowhere."""
    p = _drop_columns(tmp_path, SEA_2012, lambda h: h == "PRCP")
    assert_agrees(p, SEA_2012)
    rec = load_weather(p)
    labels = {_label(rec, d) for d in rec.dates}
    assert labels == {"wet", "missing"}
    assert_error(p, "no precipitation data on 2012-02-05", date="2012-02-05", kind=WeatherDataMissing)


@pytest.mark.parametrize("like, column, twin", [(SEA, "PRCP", "SNWD"), (SEA_LEGACY, "WT16", "WT03"),
                                                (LCD, "DailyPrecipitation", "DailySnowfall"),
                                                (SEA, "AWND", "TAVG")])
def test_error_duplicated_column(tmp_path, like, column, twin):
    rows = csv_rows(like)
    k, j = rows[0].index(column), rows[0].index(twin)
    rows[0][j] = column
    assert_error(write(tmp_path, "twice.csv", csv_text(rows, like)),
                 f"line 1: column {column} appears twice (fields {min(k, j) + 1} and {max(k, j) + 1})")


@pytest.mark.parametrize("like, column, other", [(SEA, "PRCP", "prcp"), (SEA, "WT01", "WT 01"),
                                                 (SEA_LEGACY, "WT16", "wt16"), (SEA, "DATE", "Date"),
                                                 (LCD, "DailyPrecipitation", "Daily Precipitation"),
                                                 (LCD, "HourlyPresentWeatherType", "HOURLYPRESENTWEATHERTYPE")])
def test_error_column_spelled_otherwise(tmp_path, like, column, other):
    rows = csv_rows(like)
    k = rows[0].index(column)
    rows[0][k] = other
    assert_error(write(tmp_path, "renamed.csv", csv_text(rows, like)),
                 f"line 1, field {k + 1}: column {other!r} is not spelled as NOAA writes it", f"expected {column!r}")


def test_ok_column_with_an_unknown_name(tmp_path):
    """WT16 renamed to RAIN_FLAG (no NOAA name): ignored as any unknown column is; the decision then stands on
    PRCP alone and the oracle, reading WT16 too, shows which days lose a wet sign: 2012-03-04 (0 mm, WT16)
    becomes dry. This is why a near miss of a known name is an error (test above); a wholly different name
    cannot be told from an extra column."""
    rows = csv_rows(SEA_2012)
    rows[0][rows[0].index("WT16")] = "RAIN_FLAG"
    p = write(tmp_path, "other.csv", csv_text(rows, SEA_2012))
    assert_agrees(p, SEA_2012)
    assert load_weather(SEA_2012).classify("2012-03-04").wet and not load_weather(p).classify("2012-03-04").wet


# ----------------------------------------------------------------------------- dates

@pytest.mark.parametrize("like, prefix", [(SEA, "2015-01-03"), (SEA_LEGACY, "20141103"), (DV, "2021-06-01")])
def test_error_duplicate_date(tmp_path, like, prefix):
    lines = like.read_text().splitlines(True)
    k = next(i for i, s in enumerate(lines) if prefix in s)
    assert_error(write(tmp_path, "dup.csv", "".join(lines[:k + 1] + [lines[k]] + lines[k + 1:])),
                 f"appears twice (line {k + 2}), first on line {k + 1}")


def test_error_duplicate_dly_month_and_lcd_reports(tmp_path):
    lines = _dly_lines(DLY_2005)
    k = _dly_line_of(lines, "200503PRCP")
    assert_error(write(tmp_path, "dup.dly", "".join(lines + [lines[k]])),
                 f"PRCP200503 appear on two lines (lines {k + 1} and {len(lines) + 1})")
    lines = LCD.read_text().splitlines(True)
    sod = next(i for i, s in enumerate(lines) if ",SOD," in s and "2023-01-18" in s)
    assert_error(write(tmp_path, "sod.csv", "".join(lines + [lines[sod]])),
                 f"two SOD rows for 2023-01-18 (lines {sod + 1} and {len(lines) + 1})")
    fm = next(i for i, s in enumerate(lines) if ",FM-15," in s and "2023-01-18T05" in s)
    assert_error(write(tmp_path, "fm15.csv", "".join(lines[:fm + 1] + [lines[fm]] + lines[fm + 1:])),
                 f"two FM-15 reports at 2023-01-18T05:54:00 (lines {fm + 1} and {fm + 2})")


@pytest.mark.parametrize("name", REAL)
def test_ok_dates_out_of_order(tmp_path, name):
    real = REAL[name]
    lines = real.read_text().splitlines(True)
    head, body = ([], lines) if real.suffix == ".dly" else (lines[:1], lines[1:])
    random.Random(7).shuffle(body)
    assert_agrees(write(tmp_path, f"shuffled{real.suffix}", "".join(head + body)), real)


@pytest.mark.parametrize("like, prefix, bad", [
    (SEA, "2015-02-28", "2015-02-30"), (SEA, "2015-01-13", "2015-13-01"), (SEA, "2015-01-13", "2015-1-13"),
    (SEA, "2015-01-13", "13/01/2015"), (SEA, "2015-01-13", "2015-01-13T00:00:00"), (SEA, "2015-01-13", ""),
    (SEA_LEGACY, "20150228", "20150229"), (SEA_LEGACY, "20150228", "2015022"),
    (LCD, "2023-01-18T05:54", "2023-01-32T05:54:00"), (LCD, "2023-01-18T05:54", "2023-01-18T25:54:00"),
    (LCD, "2023-01-18T05:54", "2023-01-18"),
])
def test_error_impossible_dates(tmp_path, like, prefix, bad):
    p, line = _edited(tmp_path, like, prefix, "DATE", bad)
    assert_error(p, f"line {line}, column DATE: cannot read {bad!r} as a date")


@pytest.mark.parametrize("like, prefix, bad, when", [
    (SEA, "2015-03-01", "0001-03-01", "before 1750-01-01"), (SEA, "2015-03-01", "9999-03-01", "in the future"),
    (SEA_LEGACY, "20150301", "00010301", "before 1750"), (SEA_LEGACY, "20150301", "99990301", "in the future"),
    (LCD, "2023-01-18T05:54", "0001-01-18T05:54:00", "before 1750"),
    (LCD, "2023-01-18T05:54", "9999-01-18T05:54:00", "in the future"),
])
def test_error_years_0001_and_9999(tmp_path, like, prefix, bad, when):
    p, line = _edited(tmp_path, like, prefix, "DATE", bad)
    assert_error(p, f"line {line}, column DATE: the date {bad[:4]}-", when)


@pytest.mark.parametrize("year, month, parts", [("0001", "03", ["line 4, YEAR and MONTH", "before 1750"]),
                                                ("9999", "03", ["in the future"]),
                                                ("2005", "13", ["line 4, MONTH: 13 is not 1..12"]),
                                                ("2005", "00", ["MONTH: 0 is not 1..12"]),
                                                ("20x5", "03", ["line 4, YEAR: cannot read '20x5'"])])
def test_error_dly_dates(tmp_path, year, month, parts):
    lines = _dly_lines(DLY_2005)
    lines[3] = lines[3][:11] + year + month + lines[3][17:]
    assert_error(write(tmp_path, "date.dly", "".join(lines)), *parts)


@pytest.mark.parametrize("like, column, value", [(SEA, "STATION", "USW00024234"), (SEA_LEGACY, "STATION",
                                                 "GHCND:USW00099999"), (LCD, "STATION", "USW00014940"),
                                                 (DV, "NAME", "DEATH VALLEY 2")])
def test_error_two_stations(tmp_path, like, column, value):
    rows = csv_rows(like)
    rows[9][rows[0].index(column)] = value
    assert_error(write(tmp_path, "two.csv", csv_text(rows, like)), "more than one station", value.strip())


def test_error_two_stations_dly(tmp_path):
    lines = _dly_lines(DLY_2005)
    lines[20] = "USC00368450" + lines[20][11:]
    assert_error(write(tmp_path, "two.dly", "".join(lines)), "more than one station", "USC00368450")


# ----------------------------------------------------------------------------- values that are not numbers

NOT_NUMBERS = ["nan", "NaN", "inf", "-inf", "1e400", "1e1", "0x10", "--1", "+5", "1_0", "\u0661\u0662", "0.4.1",
               ".5", "5.", "-", "abc", "1,5"]


@pytest.mark.parametrize("like, prefix, column", [(SEA, "2015-03-15", "PRCP"), (SEA, "2015-03-15", "TMAX"),
                                                  (SEA_LEGACY, "20150315", "SNWD"), (LCD, "2023-01-18T00:00",
                                                                                     "DailyPrecipitation"),
                                                  (LCD, "2023-01-18T05:54", "HourlyDryBulbTemperature")])
@pytest.mark.parametrize("bad", NOT_NUMBERS)
def test_error_not_a_number(tmp_path, like, prefix, column, bad):
    if like == LCD and column == "DailyPrecipitation":  # the SOD row of the day
        rows = csv_rows(like)
        line = next(i for i, r in enumerate(rows[1:], start=2) if r[1].startswith(prefix) and r[6] == "SOD")
        rows[line - 1][rows[0].index(column)] = bad
        p = write(tmp_path, "nan.csv", csv_text(rows, like))
    else:
        p, line = _edited(tmp_path, like, prefix, column, bad)
    assert_error(p, f"line {line}, column {column}: cannot read {bad!r} as a number")


@pytest.mark.parametrize("bad", ["  nan", "1e400", " 0x10", "  --1", "  1_0", "  +5 ", "   1.", "\t  12"])
def test_error_dly_value_not_an_integer(tmp_path, bad):
    lines = _dly_lines(DLY_2005)
    lines[3] = lines[3][:29] + bad[:5] + lines[3][34:]
    assert_error(write(tmp_path, "bad.dly", "".join(lines)), "line 4, VALUE, day 2: cannot read")


def test_blank_value_is_missing_never_dry(tmp_path):
    """' ' (a blank) is the documented missing marker: on a dry day the day becomes undecidable (an error),
    the lookback of the next days uses the days that remain (oracle)."""
    p, _ = _edited(tmp_path, SEA, "2015-07-15", "PRCP", " ")
    rec = assert_agrees(p, SEA)
    assert_error(p, "no precipitation data on 2015-07-15", date="2015-07-15", kind=WeatherDataMissing)
    assert rec.classify("2015-07-15", missing="dry").label == "dry"  # only when asked for


# ----------------------------------------------------------------------------- impossible values, every field

IMPOSSIBLE_CDO = [  # column, value as written, what the message says (current layout, US units)
    ("PRCP", "-0.01", "is negative"), ("PRCP", "-0.00", "is negative"), ("PRCP", "-9.99", "(= -253.7 mm) is negative"),
    ("PRCP", "80.00", "(= 2032 mm) is above 2000 mm"), ("PRCP", "99.99", "looks like a missing-value code"),
    ("PRCP", "-99.99", "looks like a missing-value code"), ("PRCP", "9999", "looks like a missing-value code"),
    ("PRCP", "-9999.0", "looks like a missing-value code"), ("PRCP", "-9999.00", "looks like a missing-value code"),
    ("SNOW", "-1.0", "is negative"), ("SNOW", "120.0", "(= 3048 mm) is above 3000 mm"),
    ("SNWD", "-0.1", "is negative"), ("SNWD", "600.0", "(= 1.524e+04 mm) is above 13000 mm"),
    ("SNWD", "999.9", "looks like a missing-value code"),
]


@pytest.mark.parametrize("column, value, says", IMPOSSIBLE_CDO)
def test_error_impossible_cdo_amount(tmp_path, column, value, says):
    p, line = _edited(tmp_path, SEA, "2015-06-20", column, value)
    assert_error(p, f"line {line}, column {column}: {value!r} in ", says)


@pytest.mark.parametrize("column, value, says", [("PRCP", "-1", "is negative"), ("PRCP", "25000", "above 2000 mm"),
                                                 ("PRCP", "99999", "missing-value code"),
                                                 ("SNOW", "-5", "is negative"), ("SNWD", "9999", "missing-value code"),
                                                 ("SNWD", "14000", "above 13000 mm")])
def test_error_impossible_legacy_amount(tmp_path, column, value, says):
    p, line = _edited(tmp_path, SEA_LEGACY, "20150620", column, value)
    unit = "tenths of mm" if column == "PRCP" else "mm"
    assert_error(p, f"line {line}, column {column}: {value!r} {unit}", says, "(-9999)" if "code" in says else "")


@pytest.mark.parametrize("element, group, says", [
    ("PRCP", "  -12  0", "'-12' tenths of mm (= -1.2 mm) is negative"), ("PRCP", " 9999  0", "missing-value code"),
    ("PRCP", "25000  0", "above 2000 mm"), ("SNOW", "   -5  0", "is negative"),
    ("SNOW", "99999  0", "missing-value code"), ("SNWD", "14000  0", "above 13000 mm"),
])
def test_error_impossible_dly_amount(tmp_path, element, group, says):
    lines = _dly_lines(DLY_2005)
    k = _dly_line_of(lines, f"200506{element}")
    lines[k] = _dly_set(lines[k], 9, group)
    assert_error(write(tmp_path, "bad.dly", "".join(lines)), f"line {k + 1}, {element} day 9 (characters 86-93)",
                 says)


@pytest.mark.parametrize("column, value, says, hourly", [
    ("HourlyPrecipitation", "-0.3", "is negative", True), ("HourlyPrecipitation", "460.0", "above 450 mm", True),
    ("HourlyPrecipitation", "9999", "missing-value code", True), ("HourlyPrecipitation", "9999s", "code", True),
    ("HourlyPrecipitation", "-0.3s", "is negative", True), ("DailyPrecipitation", "-1.0", "is negative", False),
    ("DailyPrecipitation", "99.99s", "missing-value code", False), ("DailySnowDepth", "9999s", "code", False),
    ("DailySnowfall", "-0s", "is negative", False),
    ("DailyPrecipitation", "2100.0", "above 2000 mm", False), ("DailySnowfall", "-5", "is negative", False),
    ("DailySnowDepth", "99999", "missing-value code", False), ("DailySnowDepth", "-0.0", "is negative", False),
])
def test_error_impossible_lcd_amount(tmp_path, column, value, says, hourly):
    rows = csv_rows(LCD)
    h = rows[0]
    line = next(i for i, r in enumerate(rows[1:], start=2) if r[1].startswith("2023-01-19")
                and r[h.index("REPORT_TYPE")] == ("FM-15" if hourly else "SOD"))
    rows[line - 1][h.index(column)] = value
    assert_error(write(tmp_path, "bad.csv", csv_text(rows, LCD)), f"line {line}, column {column}: {value!r} mm",
                 says)


def test_error_lcd_hourly_sum_beyond_a_day(tmp_path):
    """Each report below the hourly bound, their sum above the daily one."""
    rows = csv_rows(LCD)
    h = rows[0]
    for r in rows[1:]:
        if r[1].startswith("2023-01-19") and r[h.index("REPORT_TYPE")] == "FM-15":
            r[h.index("HourlyPrecipitation")] = "300.0"
    assert_error(write(tmp_path, "sum.csv", csv_text(rows, LCD)), "FM-15 HourlyPrecipitation reports of 2023-01-19 "
                 "add up to 7200.0 mm, above 2000 mm")


@pytest.mark.parametrize("like, day, column, value, field, mm", [
    (LCD, "2023-01-19T05:54", "HourlyPrecipitation", "401.0", "prcp_mm", 401.5),  # Shangdi; the day: + 0.5 mm
    (LCD, "2023-01-19", "DailySnowfall", "2560", "snow_mm", 2560.0),  # Capracotta
    (SEA, "2015-06-20", "SNOW", "100.8", "snow_mm", 100.8 * 25.4),  # 2560.3 mm
    (SEA, "2015-06-20", "PRCP", "78.70", "prcp_mm", 78.7 * 25.4),  # 1999 mm, above Foc-Foc's 1825
])
def test_ok_values_beyond_the_official_records_within_the_bounds(tmp_path, like, day, column, value, field, mm):
    """The bounds cover the unofficial records too (an error on a real file is worse than accepting a record)."""
    rows = csv_rows(like)
    h = rows[0]
    kind = "SOD" if column.startswith("Daily") else "FM-15"
    r = next(r for r in rows[1:] if r[h.index("DATE")].startswith(day) and (like != LCD or r[6] == kind))
    r[h.index(column)] = value
    rec = assert_agrees(write(tmp_path, "record.csv", csv_text(rows, like)), like)
    assert rec.day(day[:10])[field] == pytest.approx(mm)


SOFT = [  # temperatures and wind: made missing, counted and warned (they do not enter the decision)
    (SEA, "2015-06-20", "TMAX", "200", "'200' deg F (= 93.33 deg C) is above 60 deg C"),
    (SEA, "2015-06-20", "TMIN", "-200", "is below -95 deg C"),
    (SEA, "2015-06-20", "TAVG", "-99.99", "looks like a missing-value code"),
    (SEA, "2015-06-20", "AWND", "-1.00", "is negative"), (SEA, "2015-06-20", "AWND", "300.00", "above 125 m/s"),
    (SEA_LEGACY, "20150620", "TMAX", "9999", "missing-value code, not this format's (-9999)"),
    (SEA_LEGACY, "20150620", "AWND", "-5", "'-5' tenths of m/s (= -0.5 m/s) is negative"),
    (LCD, "2023-01-19T05:54", "HourlyDryBulbTemperature", "99.9", "'99.9' deg C is above 60 deg C"),
    (LCD, "2023-01-19T05:54", "HourlyWindSpeed", "-1", "is negative"),
]


@pytest.mark.parametrize("like, prefix, column, value, says", SOFT)
def test_ok_impossible_temperature_or_wind_is_missing_and_warned(tmp_path, like, prefix, column, value, says):
    p, line = _edited(tmp_path, like, prefix, column, value)
    with pytest.warns(OffroadWarning) as caught:
        rec = assert_agrees(p, like)
    assert len(caught) == 1 and str(caught[0].message) == rec.warnings[0]
    assert f"{p}: 1 value(s) of {column} that cannot be right made missing" in rec.warnings[0]
    assert f"line {line}, column {column}: {value!r}" in rec.warnings[0] and says in rec.warnings[0]
    assert rec.quality["out_of_bounds"] == {column: 1} and rec.summary()["warnings"] == list(rec.warnings)
    blank = load_weather(_edited(tmp_path, like, prefix, column, "", name="blank.csv")[0])
    for f in ("tmax_c", "tmin_c", "tavg_c", "awnd_ms"):  # the same as a blank there
        np.testing.assert_array_equal(rec.daily[f], blank.daily[f], err_msg=f)


@pytest.mark.parametrize("element, group", [("TMAX", " 9999  0"), ("TMIN", "-2000  0")])
def test_ok_impossible_dly_temperature_is_missing(tmp_path, element, group):
    lines = _dly_lines(DLY_2005)
    k = _dly_line_of(lines, f"200506{element}")
    lines[k] = _dly_set(lines[k], 9, group)
    with pytest.warns(OffroadWarning, match=f"line {k + 1}, {element} day 9"):
        rec = assert_agrees(write(tmp_path, "t.dly", "".join(lines)), DLY_2005)
    assert rec.day("2005-06-09")["tmax_c" if element == "TMAX" else "tmin_c"] is None
    assert rec.quality["out_of_bounds"] == {element: 1}


# ----------------------------------------------------------------------------- a wet day whose evidence is corrupted

@pytest.mark.parametrize("value", ["2.2O", "-2.20", "2.20x", "22.0.", "nan", "99.99", "1e2", "2,20", "2.20 2"])
def test_error_corrupted_rain_of_a_wet_day(tmp_path, value):
    """2015-03-15, 2.20 in (74.9 mm): the day's only wet evidence corrupted is an error, never dry."""
    p, line = _edited(tmp_path, SEA, "2015-03-15", "PRCP", value)
    assert_error(p, f"line {line}, column PRCP: ", repr(value))


def test_lost_rain_of_a_wet_day_is_never_dry(tmp_path):
    """The same day blank (missing) or quality-flagged: not decidable from its own data. 2015-03-14 had
    0.38 in, so the lookback keeps the day wet; with lookback 1 it is an error, never dry."""
    p, _ = _edited(tmp_path, SEA, "2015-03-15", "PRCP", "")
    rec = assert_agrees(p, SEA)
    assert rec.classify("2015-03-15").wet
    with pytest.raises(WeatherDataMissing, match="no precipitation data on 2015-03-15"):
        rec.classify("2015-03-15", rules=WeatherRules(lookback_days=1))


def test_error_corrupted_weather_type_of_a_wet_day(tmp_path):
    """2012-03-04: 0 mm, wet by WT16 (rain) alone."""
    for value in ("l", "2", "11", "0", "-1", "yes"):
        p, line = _edited(tmp_path, SEA_2012, "20120304", "WT16", value)
        assert_error(p, f"line {line}, column WT16: {value!r}; a weather type is '1' when present")


@pytest.mark.parametrize("column, value, says", [
    ("DailyPrecipitation", "20.8x", "cannot read '20.8x'"), ("DailyPrecipitation", "-20.8", "is negative"),
    ("DailyWeather", "BR FZRX SN RA", "'FZRX' is not a present-weather code"),
    ("DailyWeather", "BR FZRA SN R A", "'R' is not a present-weather code"),
])
def test_error_corrupted_lcd_wet_day(tmp_path, column, value, says):
    rows = csv_rows(LCD)
    line = next(i for i, r in enumerate(rows[1:], start=2) if r[1].startswith("2023-01-18") and r[6] == "SOD")
    rows[line - 1][rows[0].index(column)] = value
    assert_error(write(tmp_path, "wet.csv", csv_text(rows, LCD)), f"line {line}, column {column}", says)


@pytest.mark.parametrize("code", ["-RX:02 |RA |RA", "-RA:0x |RA |RA", "-RA:02 |R |RA", "|61 |XX", "-RA:02 |RA |RA|RA",
                                  "41 ||", "|RA |61", "|100 |", "|49 |", "+ ||", "RAA"])
def test_error_corrupted_present_weather(tmp_path, code):
    p, line = _edited(tmp_path, LCD, "2023-01-18T05:54", "HourlyPresentWeatherType", code)
    assert_error(p, f"line {line}, column HourlyPresentWeatherType: {code!r}", "is not a present-weather code")


@pytest.mark.parametrize("code, flags", [("|61 |", {"rain"}), ("|41 |", {"unknown_precipitation"}),
                                         ("|12 |", set()), ("|66 |", {"freezing_rain"}), ("|95 |",
                                                                                           {"thunder",
                                                                                            "unknown_precipitation"}),
                                         ("VCSH ||", set()), ("SH ||", {"unknown_precipitation"}),
                                         ("GL", {"glaze"}), ("FG+", {"fog"})])
def test_ok_present_weather_numbers_and_daily_notation(tmp_path, code, flags):
    """WMO 4680 numbers in the AW section; GL (glaze) and FG+ (heavy fog) of the LCD daily notation."""
    rows = csv_rows(LCD)
    h = rows[0]
    daily = code in ("GL", "FG+")
    for r in rows[1:]:
        if r[1].startswith("2023-01-15"):
            r[h.index("HourlyPresentWeatherType")] = r[h.index("DailyWeather")] = ""
    line = next(i for i, r in enumerate(rows[1:], start=2) if r[1].startswith("2023-01-15")
                and r[6] == ("SOD" if daily else "FM-15"))
    rows[line - 1][h.index("DailyWeather" if daily else "HourlyPresentWeatherType")] = code
    p = write(tmp_path, "codes.csv", csv_text(rows, LCD))
    rec = assert_agrees(p, LCD)
    assert set(rec.day("2023-01-15")["weather"]) == flags


@pytest.mark.parametrize("flag, says", [("Q", "QFLAG 'Q' is not a GHCN-Daily QFLAG"),
                                        ("?", "QFLAG '?' is not")])
def test_error_dly_bad_qflag(tmp_path, flag, says):
    lines = _dly_lines(DLY_2005)
    k = _dly_line_of(lines, "200501PRCP")
    lines[k] = _dly_set(lines[k], 4, f"  206 {flag}0")
    assert_error(write(tmp_path, "q.dly", "".join(lines)), f"line {k + 1}, PRCP day 4", says)


@pytest.mark.parametrize("flag", ["t", "Z", "1", "*"])
def test_error_dly_bad_mflag(tmp_path, flag):
    lines = _dly_lines(DLY_2005)
    k = _dly_line_of(lines, "200501PRCP")
    lines[k] = _dly_set(lines[k], 4, f"  206{flag} 0")
    assert_error(write(tmp_path, "m.dly", "".join(lines)), f"line {k + 1}, PRCP day 4",
                 f"MFLAG {flag!r} is not a GHCN-Daily MFLAG")


def test_error_dly_bad_sflag(tmp_path):
    lines = _dly_lines(DLY_2005)
    k = _dly_line_of(lines, "200501PRCP")
    lines[k] = _dly_set(lines[k], 4, "  206  #")
    assert_error(write(tmp_path, "s.dly", "".join(lines)), f"line {k + 1}, PRCP day 4", "SFLAG '#'")


def test_ok_dly_valid_qflag_makes_the_wet_day_missing(tmp_path):
    """2005-01-04: 20.6 mm, the wet day; a QFLAG X (bounds) makes it missing: undecidable, never dry."""
    lines = _dly_lines(DLY_2005)
    k = _dly_line_of(lines, "200501PRCP")
    lines[k] = _dly_set(lines[k], 4, "  206 X0")
    p = write(tmp_path, "x.dly", "".join(lines))
    rec = assert_agrees(p, DLY_2005)
    assert rec.quality["qflag_rejected"]["PRCP"] == 1 and _label(rec, "2005-01-04") != "dry"


def test_error_dly_weather_type_and_month_slots(tmp_path):
    lines = _dly_lines(DLY_2000)
    k = _dly_line_of(lines, "200002WT01")
    day = next(d for d in range(1, 30) if lines[k][21 + 8 * (d - 1): 26 + 8 * (d - 1)].strip() == "1")
    lines[k] = _dly_set(lines[k], day, "    7  0")
    assert_error(write(tmp_path, "wt.dly", "".join(lines)), f"line {k + 1}, WT01 day {day}", "7; a weather type is 1")
    lines = _dly_lines(DLY_2000)
    k = _dly_line_of(lines, "200002PRCP")
    lines[k] = _dly_set(lines[k], 31, "   25  0")
    assert_error(write(tmp_path, "feb31.dly", "".join(lines)), f"line {k + 1}, PRCP day 31",
                 "2000-02 has no day 31, yet the slot holds 25; expected -9999")


def test_error_dly_value_after_tomorrow(tmp_path):
    """January 2005 relabelled as the month of the day after tomorrow (UTC): every slot holding a value is
    checked, not only the month's first day; the slots after tomorrow must be -9999."""
    late = dt.datetime.now(dt.timezone.utc).date() + dt.timedelta(2)
    days = ((late.replace(day=28) + dt.timedelta(4)).replace(day=1) - dt.timedelta(1)).day  # in that month
    lines = []
    for s in _dly_lines(DLY_2005):
        if s[11:17] == "200501":
            s = f"{s[:11]}{late.year:04d}{late.month:02d}{s[17:]}"
            for d in range(days + 1, 32):
                s = _dly_set(s, d, "-9999   ")
            lines.append(s)
    k, d = next((k, d) for k, s in enumerate(lines) for d in range(late.day, days + 1)
                if s[21 + 8 * (d - 1):26 + 8 * (d - 1)] != "-9999")
    says = (["YEAR and MONTH", f"the date {late} is in the future"] if late.day == 1 else  # the month begins then
            [f"line {k + 1}, {lines[k][17:21]} day {d} (characters {14 + 8 * d}-{21 + 8 * d}): the date "
             f"{late.replace(day=d)} is in the future"])
    assert_error(write(tmp_path, "late.dly", "".join(lines)), *says)
    if late.day > 1:  # -9999 from the day after tomorrow on: read
        lines = [s[:21 + 8 * (late.day - 1)] + "-9999   " * (32 - late.day) + s[21 + 8 * 31:] for s in lines]
        rec = load_weather(write(tmp_path, "ok.dly", "".join(lines)))
        assert rec.end == late.replace(day=days) and np.isnan(rec.prcp_mm[-(days - late.day + 1):]).all()


@pytest.mark.parametrize("width", [268, 270, 100, 22, 1])
def test_error_dly_wrong_width(tmp_path, width):
    lines = _dly_lines(DLY_2005)
    line = lines[10].rstrip("\n")
    lines[10] = (line + "  ")[:width] + "\n"
    assert_error(write(tmp_path, "w.dly", "".join(lines)), f"line 11: {width} characters, a GHCN-Daily .dly line has "
                 "269")


# ----------------------------------------------------------------------------- LCD hourly aggregation

def _lcd_without_sod(drop: Callable[[List[str]], bool] = lambda r: False):
    rows = csv_rows(LCD)
    return [rows[0]] + [r for r in rows[1:] if r[6] != "SOD" and not drop(r)]


HOURS = [f"{h:02d}" for h in range(24)]
#: The amount alone decides: one day, no weather types, snow far above any.
AMOUNT_ONLY = WeatherRules(lookback_days=1, wet_flags=frozenset(), snow_depth_mm=1e6, snowfall_mm=1e6)


def _fm15(day, hours):
    return lambda r: r[1].startswith(day) and r[6] == "FM-15" and r[1][11:13] in hours


# The FM-15 HourlyPrecipitation of 2023-01-18 (mm), hour by hour: 0 from 00:54 to 08:54, then 1, 1.5, 2.5, 3.3,
# 3.6, 2.8, 1.8, 1.5, 0.5 (09:54..17:54), 0, 0.3, 0.5, 0.5, 0.5, 0.5 (18:54..23:54): 20.8 in all. 2023-01-15: 0 in
# each of its 24 hours. The expected outcomes below are stated by hand from these, not computed by a rule.
COVERAGE = [  # case, day, rows dropped, FM-15 rows set to M; expected prcp_mm, prcp_lower_mm, prcp_hours, label
    ("every hour", "2023-01-18", None, None, 20.8, None, 24, "wet"),
    ("19 reports, 00..04 lost", "2023-01-18", _fm15("2023-01-18", HOURS[:5]), None, None, 20.8, 19, "wet"),
    ("cut at 21:59", "2023-01-18", lambda r: r[1].startswith("2023-01-18T2") and r[1][11:13] >= "22", None,
     None, 19.8, 22, "wet"),
    ("starts at 02:54", "2023-01-18", lambda r: r[1].startswith("2023-01-18T0") and r[1][11:13] < "02", None,
     None, 20.8, 22, "wet"),
    ("4 hours lost in the middle", "2023-01-18", _fm15("2023-01-18", HOURS[10:14]), None, None, 9.9, 20, "wet"),
    ("09..17 M, 2.3 mm left", "2023-01-18", None, _fm15("2023-01-18", HOURS[9:18]), None, 2.3, 15, "missing"),
    ("09..16 M, 2.8 mm left", "2023-01-18", None, _fm15("2023-01-18", HOURS[9:17]), None, 2.8, 16, "wet"),
    ("dry, every hour", "2023-01-15", None, None, 0.0, None, 24, "dry"),
    ("dry, 23:54 lost", "2023-01-15", _fm15("2023-01-15", ["23"]), None, None, 0.0, 23, "missing"),
    ("dry, 12:54 M", "2023-01-15", None, _fm15("2023-01-15", ["12"]), None, 0.0, 23, "missing"),
    ("dry, 20 of 24, 10..13 M", "2023-01-15", None, _fm15("2023-01-15", HOURS[10:14]), None, 0.0, 20, "missing"),
    ("the file ends at 22:54", "2023-01-23", lambda r: r[1].startswith("2023-01-23T23"), None, None, 0.0, 23,
     "missing"),
]


def _approx(got, want):
    return got is None if want is None else got == pytest.approx(want, abs=1e-9)


@pytest.mark.parametrize("case, day, drop, blank, prcp, lower, hours, label", COVERAGE, ids=[c[0] for c in COVERAGE])
def test_lcd_hourly_totals_need_every_clock_hour(tmp_path, case, day, drop, blank, prcp, lower, hours, label):
    """No SOD rows: a day's total is the sum of its FM-15 reports only when each clock hour 00..23 has one with a
    value; otherwise the sum is a lower bound, which can prove the day wet but never dry."""
    rows = _lcd_without_sod(drop or (lambda r: False))
    for r in rows[1:]:
        if blank is not None and blank(r):
            r[11] = "M"
    rec = assert_agrees(write(tmp_path, "hourly.csv", csv_text(rows, LCD)), LCD)  # every day: the oracle
    got = rec.day(day)
    assert _approx(got["prcp_mm"], prcp) and _approx(got["prcp_lower_mm"], lower), got
    assert got["prcp_hours"] == hours and _label(rec, day, rules=AMOUNT_ONLY) == label
    said = f"PRCP of {day} summed from {hours} of 24 hourly reports"
    if label == "missing":
        with pytest.raises(WeatherDataMissing, match=f"no precipitation data on {day} for the whole day") as e:
            rec.classify(day, rules=AMOUNT_ONLY)
        assert f"{said}: {lower:.1f} mm, a lower bound, not a total ({24 - hours} clock hour(s)" in str(e.value)
    else:
        assert _any_reason(rec.classify(day, rules=AMOUNT_ONLY).reasons, said)


def test_lcd_coverage_counts_clock_hours_not_reports(tmp_path):
    """24 FM-15 reports on 2023-01-15, but two in the 04 hour (05:54 moved to 04:30) and none in the 05: not
    complete. And a trace in one hour keeps a complete day whole: 0 mm, a trace, dry."""
    rows = _lcd_without_sod()
    moved = next(r for r in rows[1:] if r[1] == "2023-01-15T05:54:00" and r[6] == "FM-15")
    moved[1] = "2023-01-15T04:30:00"
    rec = assert_agrees(write(tmp_path, "moved.csv", csv_text(rows, LCD)), LCD)
    day = rec.day("2023-01-15")
    assert (day["prcp_mm"], day["prcp_lower_mm"], day["prcp_hours"]) == (None, 0.0, 23)
    assert _label(rec, "2023-01-15", rules=AMOUNT_ONLY) == "missing"
    rows = _lcd_without_sod()
    next(r for r in rows[1:] if r[1] == "2023-01-15T12:54:00" and r[6] == "FM-15")[11] = "T"
    rec = assert_agrees(write(tmp_path, "trace.csv", csv_text(rows, LCD)), LCD)
    day = rec.day("2023-01-15")
    assert (day["prcp_mm"], day["trace"]["prcp_mm"], day["prcp_hours"]) == (0.0, True, 24)
    assert _label(rec, "2023-01-15", rules=AMOUNT_ONLY) == "dry"


SOD_AGAINST_HOURS = [  # case, day, the SOD's DailyPrecipitation (None: as written), FM-15 rows dropped;
    # expected prcp_mm, prcp_hours, label, prcp_hourly_above_daily
    ("as written, equal", "2023-01-18", None, None, 20.8, 0, "wet", {}),
    ("SOD 0, the hours 20.8", "2023-01-18", "0", None, 20.8, 24, "wet", {"2023-01-18": [0.0, 20.8]}),
    ("SOD 0, 19 hours 20.8", "2023-01-18", "0", _fm15("2023-01-18", HOURS[:5]), 20.8, 19, "wet",
     {"2023-01-18": [0.0, 20.8]}),
    ("SOD 30.0, above the hours", "2023-01-18", "30.0", None, 30.0, 0, "wet", {}),
    ("SOD T, the hours 0.5", "2023-01-19", "T", None, 0.5, 24, "dry", {"2023-01-19": [0.0, 0.5]}),
    ("SOD 0.4, the hours 0.5", "2023-01-19", "0.4", None, 0.5, 24, "dry", {"2023-01-19": [0.4, 0.5]}),
    ("SOD 0, a dry day with 23 hours", "2023-01-15", "0", _fm15("2023-01-15", ["12"]), 0.0, 0, "dry", {}),
]


@pytest.mark.parametrize("case, day, daily, drop, prcp, hours, label, above", SOD_AGAINST_HOURS,
                         ids=[c[0] for c in SOD_AGAINST_HOURS])
def test_lcd_hourly_sum_above_the_sod_total_wins(tmp_path, case, day, daily, drop, prcp, hours, label, above):
    """An SOD total below the day's FM-15 sum is contradicted by it: the larger is used (and said), so a daily 0
    cannot hide 20.8 mm of reported rain. An SOD total covers the whole day: no hourly coverage needed."""
    rows = [csv_rows(LCD)[0]] + [r for r in csv_rows(LCD)[1:] if drop is None or not drop(r)]
    if daily is not None:
        next(r for r in rows[1:] if r[1].startswith(day) and r[6] == "SOD")[rows[0].index("DailyPrecipitation")] = daily
    rec = assert_agrees(write(tmp_path, "sod.csv", csv_text(rows, LCD)), LCD)
    got = rec.day(day)
    assert _approx(got["prcp_mm"], prcp) and got["prcp_hours"] == hours and not got["trace"]["prcp_mm"]
    assert _label(rec, day, rules=AMOUNT_ONLY) == label and rec.quality["prcp_hourly_above_daily"] == above
    reasons = rec.classify(day, rules=AMOUNT_ONLY).reasons
    if above:
        assert f"PRCP of {day} summed from {hours} of 24 hourly reports, above the daily summary's " \
               f"{above[day][0]:.1f} mm (the larger is used)" in reasons, reasons
    else:
        assert not _any_reason(reasons, "hourly reports")


def test_lcd_days_from_hourly_counted_without_a_daily_column(tmp_path):
    """No DailyPrecipitation column at all: every day's total comes from the hourly reports, and is counted so."""
    rows = csv_rows(LCD)
    k = rows[0].index("DailyPrecipitation")
    rec = assert_agrees(write(tmp_path, "nodaily.csv", csv_text([r[:k] + r[k + 1:] for r in rows], LCD)), LCD)
    assert rec.quality["prcp_days_from_hourly"] == 11 and (rec.prcp_hours == 24).all()


def test_lcd_too_few_reports_is_never_dry(tmp_path):
    """2023-01-15 (dry, no weather codes): with only 19 FM-15 reports and no SOD it cannot be decided."""
    drop = (lambda r: r[1].startswith("2023-01-15T0") and r[6] == "FM-15" and r[1][11:13] < "05")
    p = write(tmp_path, "few.csv", csv_text(_lcd_without_sod(drop), LCD))
    assert_error(p, "no precipitation data on 2023-01-15", "summed from 19 of 24 hourly reports: 0.0 mm, a lower "
                 "bound", date="2023-01-15", kind=WeatherDataMissing)


# ----------------------------------------------------------------------------- units

def _sea_with(tmp_path, edit: Callable[[List[str], List[str]], None], name="u.csv"):
    rows = csv_rows(SEA)
    for r in rows[1:]:
        edit(rows[0], r)
    return write(tmp_path, name, csv_text(rows, SEA))


def test_units_ambiguity(tmp_path):
    # Excel drops trailing zeros: 0.40 -> 0.4, 2.20 -> 2.2 (one decimal where others keep two)
    p = _sea_with(tmp_path, lambda h, r: r.__setitem__(h.index("PRCP"), r[h.index("PRCP")].rstrip("0")
                                                        if r[h.index("PRCP")] != "0.00" else "0"))
    assert_error(p, "cannot tell the units", "written with 1 and 2 decimals")
    assert_agrees(p, SEA, units="us")  # told, it is read
    # fractional temperatures with two-decimal precipitation
    p = _sea_with(tmp_path, lambda h, r: r.__setitem__(h.index("TMAX"), r[h.index("TMAX")] + ".0"), "t.csv")
    assert_error(p, "cannot tell the units", "two-decimal precipitation (inches) says us",
                 "fractional temperatures (deg C) says metric")
    # precipitation without decimals, only temperatures to go by
    p = _sea_with(tmp_path, lambda h, r: r.__setitem__(h.index("PRCP"), str(round(float(r[h.index("PRCP")])))),
                  "int.csv")
    assert_error(p, "cannot tell the units (us or metric) of the precipitation: it is written without decimals")
    # three decimals
    p = _sea_with(tmp_path, lambda h, r: r.__setitem__(h.index("PRCP"), r[h.index("PRCP")] + "0"), "three.csv")
    assert_error(p, "written with 3 decimals")
    # all zero and without decimals: the unit does not matter for the amounts, the temperatures decide
    p = _sea_with(tmp_path, lambda h, r: r.__setitem__(h.index("PRCP"), "0"), "zero.csv")
    rec = assert_agrees(p, SEA)
    assert rec.units_source.startswith("us (inferred: whole-number temperatures")


# ----------------------------------------------------------------------------- classify, hostile arguments

HOSTILE_DATES = ["2015-02-30", "2015-3-15", "\uff12\uff10\uff11\uff15-03-15", "2015-03-15T00:00", "", None, 20150315,
                 b"2015-03-15", np.datetime64("2015-03"), np.datetime64("NaT"), np.datetime64("2015"), float("nan"),
                 dt.date(1, 1, 1), dt.date.max, dt.datetime.max, np.datetime64("1750-01-01"), True, {"2015-03-15"},
                 ["2015-03-15"], ("2015-03-15",), ("2015-03-15", "2015-03-16", "2015-03-17"),
                 ("2015-03-16", "2015-03-15"), ("2015-03-15", None), ("2014-12-31", "2015-01-02"), ("2015-12-31", "2016-01-01")]


@pytest.mark.parametrize("date", HOSTILE_DATES, ids=[repr(d)[:30] for d in HOSTILE_DATES])
def test_error_hostile_dates(sea, date):
    with pytest.raises(OffroadError) as e:
        sea.classify(date)
    assert type(e.value) is OffroadError and "\n" not in str(e.value)
    assert e.value.__cause__ is None


@pytest.mark.parametrize("date, day", [(np.datetime64("2015-03-15T23:59:59.999"), "2015-03-15"),
                                       (" 2015-03-15 ", "2015-03-15"), (dt.datetime(2015, 3, 15, 23, 59), "2015-03-15"),
                                       (np.datetime64("2015-01-01", "D"), "2015-01-01")])
def test_ok_odd_but_valid_dates(sea, date, day):
    c = sea.classify(date)
    days = _oracle_cdo(SEA, "us")
    assert str(c.date) == day and c.label == _decide(days, dt.date.fromisoformat(day))


HOSTILE_RULES = [{"rain_mm": True}, {"rain_mm": math.nan}, {"rain_mm": math.inf}, {"rain_mm": -1}, {"rain_mm": "2.5"},
                 {"rain_mm": None}, {"rain_mm": 1j}, {"snow_depth_mm": -math.inf}, {"snowfall_mm": np.nan},
                 {"lookback_days": 0}, {"lookback_days": -3}, {"lookback_days": True}, {"lookback_days": 2.0},
                 {"lookback_days": 10 ** 30}, {"lookback_days": 367}, {"lookback_days": "3"},
                 {"wet_flags": None}, {"wet_flags": 5}, {"wet_flags": {1, "rain"}}, {"wet_flags": {"rian"}},
                 {"wet_flags": b"rain"}, {"wet_flags": {"RAIN"}},
                 {"dry_slope_limit": math.nan}, {"wet_slope_limit": -0.1}, {"wet_slope_limit": math.inf},
                 {"wet_slope_limit": 0.2, "dry_slope_limit": 0.1}]


@pytest.mark.parametrize("kwargs", HOSTILE_RULES, ids=[repr(k)[:40] for k in HOSTILE_RULES])
def test_error_hostile_rules(kwargs):
    with pytest.raises(OffroadError) as e:
        WeatherRules(**kwargs)
    assert type(e.value) is OffroadError and next(iter(kwargs)) in str(e.value)


@pytest.mark.parametrize("kwargs", [{"missing": None}, {"missing": "DRY"}, {"missing": ["dry"]}, {"rules": "wet"},
                                    {"rules": {"rain_mm": 1}}])
def test_error_hostile_classify_arguments(sea, kwargs):
    with pytest.raises(OffroadError):
        sea.classify("2015-03-15", **kwargs)


@pytest.mark.parametrize("rules", [{"rain_mm": 0}, {"rain_mm": 1e300}, {"lookback_days": 1}, {"lookback_days": 366},
                                   {"lookback_days": np.int64(7)}, {"rain_mm": 10, "lookback_days": 30}])
def test_ok_extreme_rules_agree_with_the_oracle(sea, rules):
    r = WeatherRules(**rules)
    days = _oracle_cdo(SEA, "us")
    for d in sea.dates[::5]:
        day = d.astype(object)
        assert _label(sea, day, rules=r) == _decide(days, day, r.rain_mm, r.lookback_days), (rules, day)


def test_ok_threshold_reached_through_rounding(tmp_path):
    """0.03 + 0.04 + 0.03 in = 0.10 in = 2.54 mm exactly: wet under rain_mm=2.54 (0.1 in), however the sum of
    the converted amounts rounds; after a long wet prefix the running sums the reader uses are large."""
    rows = csv_rows(SEA)
    h = rows[0]
    for r in rows[1:]:
        r[h.index("PRCP")] = "0.50" if r[2] < "2015-12-01" else "0.00"
        for w in ("WT01", "WT02", "WT03", "WT05", "WT08"):
            r[h.index(w)] = ""
    for day, v in (("2015-12-10", "0.03"), ("2015-12-11", "0.04"), ("2015-12-12", "0.03")):
        next(r for r in rows if r[2] == day)[h.index("PRCP")] = v
    rec = load_weather(write(tmp_path, "round.csv", csv_text(rows, SEA)))
    for thr in (2.54, 0.1 * 25.4, 0.03 * 25.4 + 0.04 * 25.4 + 0.03 * 25.4):
        c = rec.classify("2015-12-12", rules=WeatherRules(rain_mm=thr))
        assert c.wet, (thr, c.reasons)
    assert not rec.classify("2015-12-12", rules=WeatherRules(rain_mm=2.55)).wet
    assert not rec.classify("2015-12-13", rules=WeatherRules(rain_mm=2.54)).wet  # 0.04 + 0.03 in
    assert rec.classify("2015-12-20", rules=WeatherRules(rain_mm=0)).label == "dry"  # zeros stay zero
    # the tolerance is the documented 1e-6 mm, not more: 2.54 mm reaches a threshold 0.9e-6 above it, not 1.1e-6
    for above, wet in ((0.9 * EPS_MM, True), (1.1 * EPS_MM, False)):
        assert rec.classify("2015-12-12", rules=WeatherRules(rain_mm=2.54 + above)).wet is wet, above


# ----------------------------------------------------------------------------- the command line

@pytest.fixture
def under_test(monkeypatch):
    """run_cli's subprocess imports the offroad under test (this process's), whatever PYTHONPATH was."""
    monkeypatch.setenv("PYTHONPATH", str(Path(offroad.__file__).resolve().parents[1]))


def test_cli_negative_precipitation_exits_2_with_one_line(tmp_path, under_test):
    lines = SEA.read_text().splitlines(True)
    lines[74] = lines[74].replace('"2.20"', '"-9.99"')
    p = write(tmp_path, "neg.csv", "".join(lines))
    r = run_cli("weather", p, "--date", "2015-03-15", timeout=120)
    error = assert_clean_error(r, "weather", f"{p}, line 75, column PRCP: '-9.99' in (= -253.7 mm) is negative")
    assert r.stdout == "" and r.stderr == error + "\n"
    assert error.startswith(f"offroad weather: error: {p}, line 75")


def test_cli_good_file_exits_0(under_test):
    r = run_cli("weather", SEA, "--date", "2015-03-15", timeout=120)
    assert r.returncode == 0 and "Traceback" not in r.stderr and r.stderr == ""
    assert "WET" in r.stdout and "PRCP 74.9 mm on 2015-03-15" in r.stdout


def test_cli_partial_lcd_day_is_an_error_not_dry(tmp_path, under_test):
    """The command line's default (missing='error') on a day with a lower bound only."""
    p = write(tmp_path, "partial.csv", csv_text(_lcd_without_sod(lambda r: r[1].startswith("2023-01-15T23")), LCD))
    r = run_cli("weather", p, "--date", "2023-01-15", timeout=120)
    assert_clean_error(r, "weather", "no precipitation data on 2023-01-15 for the whole day",
                       "summed from 23 of 24 hourly reports: 0.0 mm, a lower bound")
    assert "DRY" not in r.stdout


# ----------------------------------------------------------------------------- flags in CSV files

def _with_attributes(tmp_path, flags: List[str]) -> Path:
    """The first rows of the Death Valley file with a PRCP_ATTRIBUTES column ("mflag,qflag,sflag,time")."""
    rows = csv_rows(DV)[:len(flags) + 1]
    k = rows[0].index("PRCP") + 1
    for r, a in zip(rows, ["PRCP_ATTRIBUTES"] + flags):
        r.insert(k, a)
    return write(tmp_path, "attrs.csv", csv_text(rows, DV))


@pytest.mark.parametrize("flag, says", [("?,,7,0800", "MFLAG '?' is not a GHCN-Daily MFLAG"),
                                        (",q,7,0800", "QFLAG 'q' is not a GHCN-Daily QFLAG")])
def test_error_bad_attribute_flag(tmp_path, flag, says):
    p = _with_attributes(tmp_path, [",,7,0800", flag, ",,7,0800"])
    assert_error(p, f"line 3, column PRCP_ATTRIBUTES: {flag!r}", says)


def test_ok_attribute_qflag_and_lcd_suspect_trace(tmp_path):
    rec = load_weather(_with_attributes(tmp_path, [",,7,0800", ",X,7,0800", "T,,7,0800"]))
    assert rec.day("2021-01-02")["prcp_mm"] is None and rec.quality["qflag_rejected"] == {"PRCP": 1}
    assert rec.day("2021-01-03")["trace"]["prcp_mm"] and _label(rec, "2021-01-02") == "missing"
    rows = csv_rows(LCD)
    for day in ("2023-01-17", "2023-01-19"):  # hourly reports: 0 mm and 0.5 mm
        line = next(i for i, r in enumerate(rows[1:], start=2) if r[1].startswith(day) and r[6] == "SOD")
        rows[line - 1][rows[0].index("DailyPrecipitation")] = "Ts"  # a suspect trace
    p = write(tmp_path, "ts.csv", csv_text(rows, LCD))
    rec = assert_agrees(p, LCD)
    assert rec.day("2023-01-17")["prcp_mm"] == 0.0 and rec.day("2023-01-17")["trace"]["prcp_mm"]
    # the 0.5 mm the FM-15 reports of 2023-01-19 add up to is more than a trace: the larger wins
    assert rec.day("2023-01-19")["prcp_mm"] == 0.5 and not rec.day("2023-01-19")["trace"]["prcp_mm"]
    assert rec.quality["suspect_values"] == load_weather(LCD).quality["suspect_values"] + 2
