"""The NOAA NCEI readers behind :func:`load_weather`: GHCN-Daily CSV (current and legacy), .dly and LCD hourly CSV."""
from __future__ import annotations

import csv
import datetime as _dt
import io
import re
import stat
import warnings
from pathlib import Path
from typing import Callable, Dict, List, NamedTuple, Optional, Tuple, Union

import numpy as np

from ..base.errors import OffroadError, OffroadWarning
from ..base.text import show
from .fields import (BOUNDS, DESCRIPTORS, DLY_MFLAGS, DLY_QFLAGS, DLY_WIDTH, EARLIEST_DATE, ELEMENTS, EPS_MM, FIELDS,
                     GHCN_WEATHER_TYPES, LCD_COLUMNS, LCD_NEEDED, MAX_PRCP_MM, PHENOMENA, SNOWY, TENTHS, UNIT_NAMES, US,
                     WMO_4680, Bound, Weather)
from .record import WeatherRecord

# ----------------------------------------------------------------------------- helpers



def _codepoints(s: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """(n, width) code points of a 1-D str array and a mask of the positions inside each string."""
    width = max(s.dtype.itemsize // 4, 1)
    cp = np.ascontiguousarray(s, dtype=f"<U{width}").view(np.uint32).reshape(len(s), width)
    return cp, np.arange(width) < np.char.str_len(s)[:, None]


def _plain_decimal(s: np.ndarray) -> np.ndarray:
    """Mask of the strings written as a plain decimal, ``-?[0-9]+(\\.[0-9]+)?`` in ASCII; vectorised."""
    if s.size == 0:
        return np.zeros(0, bool)
    cp, inside = _codepoints(s)
    digit = (cp >= 48) & (cp <= 57) & inside
    dot, minus = (cp == 46) & inside, (cp == 45) & inside
    n = inside.sum(1)
    ok = (n > 0) & ((digit | dot | minus) == inside).all(1) & (minus.sum(1) == minus[:, 0]) & (dot.sum(1) <= 1)
    at = np.argmax(dot, 1)  # position of the dot (0 when there is none)
    rows = np.arange(len(s))
    before = digit[rows, np.maximum(at - 1, 0)] & (at > 0)
    after = digit[rows, np.minimum(at + 1, cp.shape[1] - 1)] & (at + 1 < n)
    return ok & (digit.sum(1) > 0) & (~dot.any(1) | (before & after))


class _Numbers(NamedTuple):
    values: np.ndarray   # floats in the file's units, NaN = missing, 0 = trace
    trace: np.ndarray    # bool
    suspect: int         # LCD "s" suffixes
    raw: np.ndarray      # the stripped strings as written (for the messages)
    text: np.ndarray     # the same without the LCD "s" suffix (what the checks read)
    nines: np.ndarray    # bool: a number written with nines only, another format's missing-value code (_nines)

    @property
    def evidence(self) -> np.ndarray:
        """The numbers as written, missing-value codes of other formats aside (for the units inference)."""
        return self.text[np.isfinite(self.values) & ~self.trace & ~self.nines]


def _numbers(path, column, raw, lines, missing=("", "-9999"), lcd=False) -> _Numbers:
    """Strings -> floats (NaN missing), trace mask, suspect count, the strings; vectorised. A value that is
    not a plain decimal is an error naming the line, the column and the value."""
    raw = np.char.strip(np.asarray(raw, dtype=str))
    suspect = np.char.endswith(raw, "s") if lcd else np.zeros(raw.shape, bool)
    s = np.where(suspect, np.char.rstrip(raw, "s"), raw) if suspect.any() else raw
    trace = (s == "T") if lcd else np.zeros(s.shape, bool)
    ok = ~(np.isin(s, missing) | trace)
    good = _plain_decimal(s[ok])
    if not good.all():
        k = np.flatnonzero(ok)[np.argmin(good)]
        raise OffroadError(f"{path}, line {lines[k]}, column {column}: cannot read {str(raw[k])!r} as a number; "
                           "expected a plain decimal such as 12 or -0.5" + (", T (trace), M or blank" if lcd else
                                                                             " or a blank"))
    out, nines = np.full(s.shape, np.nan), np.zeros(s.shape, bool)
    out[ok], nines[ok] = s[ok].astype(float), _nines(s[ok])
    out[trace] = 0.0
    return _Numbers(out, trace, int(suspect.sum()), raw, s, nines)


def _nines(raw: np.ndarray) -> np.ndarray:
    """Values written with nines only, at least four, decimal zeros aside (9999, -99.99, 999.9, -9999.0):
    missing-value codes of some format."""
    if raw.size == 0:
        return np.zeros(0, bool)
    whole, _, frac = np.char.partition(np.char.lstrip(raw, "-"), ".").T
    digits = np.char.add(whole, np.char.rstrip(frac, "0"))
    return (np.char.str_len(digits) >= 4) & (np.char.strip(digits, "9") == "")


_SOFT = ("tmax_c", "tmin_c", "tavg_c", "awnd_ms")  # not used by the decision: impossible values are made missing


def _check_values(path, field, v, text, where: Callable[[int], str], unit: str, missing_text: str, *,
                  raw=None, nines=None, bounds: Optional[Bound] = None, column: str = "",
                  notes: Optional[List[str]] = None) -> np.ndarray:
    """Impossible values (see the module docstring): ``v`` the values in mm, deg C or m/s (NaN = missing), ``text``
    the same values as written (an LCD "s" suffix removed), ``raw`` as written for the messages (default ``text``),
    ``nines`` their :func:`_nines` mask if known, ``where(k)`` the place of the k-th. Vectorised. For the fields the
    decision uses, an error naming the first; for temperatures and wind (``notes`` given), the mask of the
    impossible values (which the caller makes missing) and a note naming how many and the first."""
    lo, hi, what, record = BOUNDS[field] if bounds is None else bounds
    v = np.asarray(v, float).ravel()
    have = np.isfinite(v)
    if not have.any():
        return np.zeros(v.shape, bool)
    text = np.asarray(text, dtype=str).ravel()
    raw = text if raw is None else np.asarray(raw, dtype=str).ravel()
    sentinel = have & (_nines(text) if nines is None else np.asarray(nines, bool).ravel())
    negative = have & (lo == 0) & np.char.startswith(text, "-")
    with np.errstate(invalid="ignore"):
        out = have & ((v < lo) | (v > hi))
    bad = sentinel | negative | out
    if not bad.any():
        return bad
    k = int(np.flatnonzero(bad)[0])
    std = UNIT_NAMES["metric"][field]
    shown = f"{str(raw[k])!r} {unit}" + ("" if unit == std else f" (= {v[k]:.4g} {std})")
    if sentinel[k]:
        why = f"looks like a missing-value code, not this format's ({missing_text})"
    elif negative[k]:
        why = f"is negative, which {what} cannot be"
    elif v[k] < lo:
        why = f"is below {lo:g} {std}, beyond the world record ({record})"
    else:
        why = f"is above {hi:g} {std}, beyond the world record ({record})"
    msg = f"{where(k)}: {shown} {why}; expected {what} from {lo:g} to {hi:g} {std}, or a missing value ({missing_text})"
    if notes is None or field not in _SOFT:
        raise OffroadError(f"{path}, {msg}")
    notes.append(f"{path}: {int(bad.sum())} value(s) of {column} that cannot be right made missing (are the units "
                 f"right?); the first: {msg}")
    return bad


def _check_dates(path, dates: np.ndarray, where: Callable[[int], str]) -> None:
    """Dates (datetime64[D], 1-D) between EARLIEST_DATE and tomorrow (UTC)."""
    latest = np.datetime64(_dt.datetime.now(_dt.timezone.utc).date().isoformat(), "D") + 1
    bad = (dates < EARLIEST_DATE) | (dates > latest)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise OffroadError(f"{path}, {where(k)}: the date {dates[k]} is "
                           + (f"before {EARLIEST_DATE}, older than any weather record" if dates[k] < EARLIEST_DATE
                              else "in the future") + f"; expected a date from {EARLIEST_DATE} to {latest}")


def _decimals(s: np.ndarray) -> np.ndarray:
    return np.char.str_len(np.char.partition(s, ".")[:, 2]) if s.size else np.zeros(0, int)


def _units(path, units, precip: List[np.ndarray], temps: List[np.ndarray]) -> Tuple[str, str]:
    if units is not None:
        return units, f"{units} (given)"
    ev = []
    # the numbers as written, other formats' missing-value codes aside (refused later, with their line)
    p = np.concatenate(precip) if precip else np.zeros(0, str)
    decimals = set(np.unique(_decimals(p)).tolist()) - {0}
    if len(decimals) > 1 or decimals - {1, 2}:
        raise OffroadError(f"{path}: cannot tell the units (us or metric): precipitation is written with "
                           f"{' and '.join(map(str, sorted(decimals)))} decimals (US files use 2, metric 1); "
                           "pass units='us' or units='metric'")
    if decimals == {2}:
        ev.append(("us", "two-decimal precipitation (inches)"))
    elif decimals == {1}:
        ev.append(("metric", "one-decimal precipitation (mm)"))
    t = np.concatenate(temps) if temps else np.zeros(0, str)
    if np.char.find(t, ".").max(initial=-1) >= 0:
        ev.append(("metric", "fractional temperatures (deg C)"))
    elif t.size:
        ev.append(("us", "whole-number temperatures (deg F)"))
    kinds = {k for k, _ in ev}
    if len(kinds) != 1:
        found = "; ".join(f"{why} says {k}" for k, why in ev) or "no precipitation or temperature values"
        raise OffroadError(f"{path}: cannot tell the units (us or metric): {found}; "
                           "pass units='us' or units='metric'")
    if not decimals and p.size and (p.astype(float) != 0).any():
        raise OffroadError(f"{path}: cannot tell the units (us or metric) of the precipitation: it is written "
                           f"without decimals (e.g. {p[p.astype(float) != 0][0]!r}) and only the temperatures "
                           f"suggest {ev[0][0]}; pass units='us' or units='metric'")
    return kinds.pop(), f"{ev[0][0]} (inferred: {', '.join(why for _, why in ev)})"


def _convert(field: str, v: np.ndarray, units: str) -> np.ndarray:
    if units == "us":
        return US[field](v)
    if units == "tenths":
        return v / TENTHS[field]
    return v


def _one(path, what, values, where: Callable[[int], str]) -> str:
    """The one value of a column that names the station (or its name) on every row; ``where(k)`` the place of
    the k-th. A blank cell among named ones, or a second value, is an error naming its line."""
    s = np.char.strip(np.asarray(values, dtype=str))
    if s.size == 0 or (s == s[0]).all():
        return str(s[0]) if s.size else ""
    named = s[s != ""]
    if named.size < s.size and (named == named[0]).all():
        k = int(np.flatnonzero(s == "")[0])
        raise OffroadError(f"{path}, {where(k)}: blank, where the other rows name the {what} {named[0]}; "
                           f"expected the {what} on every row")
    u = np.unique(named)
    k = int(np.flatnonzero(s != s[0])[0])
    raise OffroadError(f"{path}, {where(k)}: {str(s[k])!r} after {str(s[0])!r}: more than one {what} in one file "
                       f"({', '.join(u[:5].tolist())}{', ...' if len(u) > 5 else ''}); load one station per file")


def _merge(weather: Weather, flag: str, code: str) -> None:
    codes = weather.get(flag, ())
    if code not in codes:
        weather[flag] = codes + (code,)


def _digits(s: str) -> bool:
    return s.isascii() and s.isdigit()


def _weather_code(tok: str, aw: bool) -> Tuple[str, frozenset]:
    """One present-weather token -> (code, flags); ValueError when it is not a code."""
    head, colon, num = tok.partition(":")
    if colon and not _digits(num):
        raise ValueError(repr(tok))
    if _digits(head):  # WMO code table 4680, in the AW section only
        if not aw or len(head) > 2 or int(head) not in WMO_4680:
            raise ValueError(repr(tok))
        return f"AW {head}", frozenset(WMO_4680[int(head)])
    t = head[:-1] if head == "FG+" else head  # FG+: heavy fog (LCD daily notation)
    t = t[1:] if t[:1] in ("+", "-") else t
    vicinity = t.startswith("VC")
    t = t[2:] if vicinity else t
    descr = set()
    while t[:2] in DESCRIPTORS:
        descr.add(t[:2])
        t = t[2:]
    groups = [t[k:k + 2] for k in range(0, len(t), 2)]
    if len(t) % 2 or not (groups or descr) or any(g not in PHENOMENA for g in groups):
        raise ValueError(repr(tok))
    if vicinity:  # not at the station
        return head, frozenset()
    flags = {"thunder"} if "TS" in descr else set()
    if "SH" in descr and not groups:  # showers of an unreported kind
        flags.add("unknown_precipitation")
    for g in groups:
        f = PHENOMENA[g]
        if f in ("rain", "drizzle") and "FZ" in descr:
            f = "freezing_" + f
        elif f == "snow" and descr & {"BL", "DR"}:
            f = "blowing_snow"
        flags.add(f)
    return head, frozenset(flags)


def _present_weather(text: str, daily: bool = False) -> List[Tuple[str, str]]:
    """METAR-style present weather ('-SN:03 BR:1 |SN BR |SN', 'FZRA') -> [(flag, code)]; ValueError naming the
    token that is not a code. ``HourlyPresentWeatherType`` has up to three sections, AU | AW | MW, the AW one
    may hold WMO 4680 numbers; ``DailyWeather`` (``daily``) has one."""
    sections = [text] if daily else text.split("|")
    if len(sections) > 3:
        raise ValueError(f"{text.strip()!r} (more than the three sections AU | AW | MW)")
    out = set()
    for k, section in enumerate(sections):
        for tok in section.split():
            code, flags = _weather_code(tok, aw=k == 1)
            out |= {(f, code) for f in flags}
    return sorted(out)


def _first_duplicate(keys: np.ndarray) -> Optional[Tuple[int, int]]:
    """Positions ``(i, j)``, ``i < j``, of the first two occurrences of the smallest key that occurs twice, or
    None."""
    order = np.argsort(keys, kind="stable")
    dup = np.flatnonzero(keys[order][1:] == keys[order][:-1])
    return (int(order[dup[0]]), int(order[dup[0] + 1])) if dup.size else None


class _File(NamedTuple):
    """The file read (``path``) and its name as the messages show it (``str()``, as in ``f"{file}: ..."``)."""
    path: Path
    shown: str

    def __str__(self) -> str:
        return self.shown


def _build(file: _File, fmt, station, name, units, units_source, dates, values, trace, weather,
           columns, quality, lines=None, notes=(), prcp_hours=None, prcp_lower_mm=None) -> WeatherRecord:
    """Scatter per-date values (dates unique) onto every day from first to last."""
    dup = _first_duplicate(dates)
    if dup is not None:
        i, j = dup
        where = f" (line {lines[j]}), first on line {lines[i]}" if lines is not None else ""
        raise OffroadError(f"{file}: date {dates[i]} appears twice{where}; expected one row per day")
    first = dates.min()
    n, idx = int((dates.max() - first).astype(int)) + 1, (dates - first).astype(int)
    daily, tr = {f: np.full(n, np.nan) for f in FIELDS}, {f: np.zeros(n, bool) for f in SNOWY}
    for target, source in ((daily, values), (tr, trace)):
        for f, v in source.items():
            target[f][idx] = v
    hours, lower = np.zeros(n, np.int8), np.full(n, np.nan)
    if prcp_hours is not None:  # LCD
        hours[idx], lower[idx] = prcp_hours, prcp_lower_mm
    wx: List[Weather] = [{} for _ in range(n)]
    for k, w in zip(idx, weather):
        wx[k] = w
    return WeatherRecord(path=file.path, station=station, name=name, format=fmt, units=units,
                         units_source=units_source, dates=first + np.arange(n), daily=daily, trace=tr,
                         weather=tuple(wx), columns=tuple(columns), quality=quality, warnings=tuple(notes),
                         prcp_hours=hours, prcp_lower_mm=lower)


def _parse_dates(path, raw, lines, width) -> np.ndarray:
    """DATE strings (YYYYMMDD, YYYY-MM-DD or YYYY-MM-DDThh:mm:ss) -> datetime64, vectorised; the dates must
    exist and lie between EARLIEST_DATE and tomorrow."""
    s = np.char.strip(np.asarray(raw, dtype=str))
    unit = "s" if width == 19 else "D"
    if width == 8:  # YYYYMMDD -> YYYY-MM-DD through a view of the characters
        c = np.ascontiguousarray(s, dtype="<U8").view("<U1").reshape(len(s), 8)
        iso = np.full((len(s), 10), "-", dtype="<U1")
        iso[:, [0, 1, 2, 3, 5, 6, 8, 9]] = c
        iso = iso.view("<U10").ravel()
    else:
        iso = s
    try:
        out = iso.astype(f"datetime64[{unit}]")
        ok = ~np.isnat(out) & (np.datetime_as_string(out, unit=unit) == iso) & (np.char.str_len(s) == width)
    except ValueError:
        out, ok = None, np.zeros(s.shape, bool)
    if not ok.all():
        for k, v in enumerate(iso):
            try:
                good = len(s[k]) == width and np.datetime_as_string(np.datetime64(v, unit), unit=unit) == v
            except ValueError:
                good = False
            if not good:
                form = {8: "YYYYMMDD", 10: "YYYY-MM-DD", 19: "YYYY-MM-DDThh:mm:ss"}[width]
                raise OffroadError(f"{path}, line {lines[k]}, column DATE: cannot read {str(raw[k])!r} as a "
                                   f"date; expected {form}, a day that exists")
    _check_dates(path, out.astype("datetime64[D]"), lambda k: f"line {lines[k]}, column DATE")
    return out


def _fail_at(path, lines, bad: np.ndarray, what) -> None:
    """Raise naming the line of the first true entry of ``bad`` (per line, or per line and column for a 2-D
    ``bad``: the first in reading order); ``what(k)`` (2-D: ``what(r, c)``) says what is wrong."""
    if bad.ndim == 1:
        k = np.flatnonzero(bad)
        if k.size:
            raise OffroadError(f"{path}, line {lines[k[0]]}, {what(k[0])}")
    elif bad.any():
        r, c = np.argwhere(bad)[0]
        raise OffroadError(f"{path}, line {lines[r]}, {what(r, c)}")


def _ints(path, lines, field: np.ndarray, what: str) -> Tuple[np.ndarray, np.ndarray]:
    """Fixed-width byte fields -> (int64, the stripped text), vectorised; the error names the line (and day)."""
    s = np.char.strip(field.astype(str), " ").reshape(len(field), -1)  # fixed width: padded with spaces only
    ok = _plain_decimal(s.ravel()).reshape(s.shape) & (np.char.find(s, ".") < 0)
    _fail_at(path, lines, ~ok, lambda r, c: f"{what}{f', day {c + 1}' if s.shape[1] > 1 else ''}: cannot read "
                                            f"{field.reshape(len(field), -1)[r, c].decode()!r} as an integer")
    return s.astype(np.int64).reshape(field.shape), s.reshape(field.shape)


# ----------------------------------------------------------------------------- readers

_KNOWN_COLUMNS = (["STATION", "NAME", "STATION_NAME", "DATE", "REPORT_TYPE"] + list(ELEMENTS)
                  + [f"{e}_ATTRIBUTES" for e in ELEMENTS] + list(GHCN_WEATHER_TYPES)
                  + [c for spec in LCD_COLUMNS.values() for c in spec[:2] if c] + list(LCD_NEEDED))
_KNOWN_BY_KEY = {re.sub("[^A-Z0-9]", "", c.upper()): c for c in _KNOWN_COLUMNS}


def _check_header(path, header: List[str], line: int) -> None:
    """No column twice; no known column spelled otherwise (it would be ignored)."""
    seen: Dict[str, int] = {}
    for k, h in enumerate(header):
        if h and h in seen:
            raise OffroadError(f"{path}, line {line}: column {h} appears twice (fields {seen[h] + 1} and {k + 1}); "
                               "expected each column once")
        seen[h] = k
        known = _KNOWN_BY_KEY.get(re.sub("[^A-Z0-9]", "", h.upper()))
        if known is not None and known != h:
            raise OffroadError(f"{path}, line {line}, field {k + 1}: column {h!r} is not spelled as NOAA writes it "
                               f"and would be ignored; expected {known!r}")


def _read_csv(path, text: str):
    """(header, col, lines): the stripped header, ``col(name)`` the column as a str array, the line of each row."""
    reader = csv.reader(io.StringIO(text))
    header, rows, lines, header_line = None, [], [], 0

    def repeated(line):
        raise OffroadError(f"{path}, line {line}: the header repeats (first on line {header_line}): two files "
                           "concatenated? load them one at a time, or delete the repeated header")
    try:
        for row in reader:
            if not (row and row[0].strip()) and not any(c.strip() for c in row):  # a blank line
                continue
            if header is None:
                header, header_line = [h.strip() for h in row], reader.line_num
                continue
            if len(row) != len(header):
                if "DATE" in (c.strip() for c in row):
                    repeated(reader.line_num)  # that of a file with other columns
                raise OffroadError(f"{path}, line {reader.line_num}: {len(row)} fields where the header has "
                                   f"{len(header)} (truncated or malformed file?)")
            rows.append(row)
            lines.append(reader.line_num)
    except csv.Error as e:
        raise OffroadError(f"{path}, line {reader.line_num}: malformed CSV ({e}); truncated file?") from None
    if not rows:
        raise OffroadError(f"{path}: a header but no data rows")
    if text[text.rfind("\n") + 1:].strip():
        raise OffroadError(f"{path}, line {lines[-1]}: the file ends without a line break after its last line: "
                           "truncated? (a whole NOAA file ends with one; add it if the file is complete)")
    pos = {h: k for k, h in enumerate(header)}
    columns, cache = list(zip(*rows)), {}

    def col(c):
        if c not in cache:
            cache[c] = np.array(columns[pos[c]], dtype=str)
        return cache[c]
    lines = np.array(lines)
    again = np.flatnonzero(np.char.strip(col("DATE")) == "DATE")
    if again.size:
        repeated(lines[again[0]])
    return header, col, lines


def _at(lines, column):
    """``where(k)`` for the k-th row of a CSV column."""
    return lambda k: f"line {lines[k]}, column {column}"


def _read_cdo(path, header, col, lines, fmt, units) -> WeatherRecord:
    wts = [c for c in header if c in GHCN_WEATHER_TYPES]
    elements = [e for e in ELEMENTS if e in header]
    if "PRCP" not in header and not wts:
        raise OffroadError(f"{path}: none of the needed columns: expected PRCP or weather-type columns "
                           f"WT01..WT22; the header has {', '.join(header)}")
    legacy = fmt == "ghcnd-cdo-csv-legacy"
    station = _one(path, "station", col("STATION"), _at(lines, "STATION")) if "STATION" in header else ""
    station = station[6:] if station.startswith("GHCND:") else station
    name_col = "STATION_NAME" if "STATION_NAME" in header else "NAME"
    name = _one(path, "station name", col(name_col), _at(lines, name_col)) if name_col in header else ""
    dates = _parse_dates(path, col("DATE"), lines, 8 if legacy else 10)
    parsed = {e: _numbers(path, e, col(e), lines) for e in elements}
    quality: Dict[str, object] = {}
    notes: List[str] = []
    if legacy:
        if units == "us":
            raise OffroadError(f"{path}: a legacy CDO CSV is in GHCN-Daily metric tenths; units='us' does not apply")
        u, usrc = "tenths", "metric tenths (GHCN-Daily format)"
        for e, p in parsed.items():
            v = p.values
            _fail_at(path, lines, np.isfinite(v) & (v != np.round(v)), lambda k: f"column {e}: {str(col(e)[k])!r} "
                     "is not an integer; the legacy layout holds GHCN-Daily tenths (standard units are not supported)")
    else:
        u, usrc = _units(path, units, [parsed["PRCP"].evidence] if "PRCP" in parsed else [],
                         [parsed[e].evidence for e in ("TMAX", "TMIN", "TAVG") if e in parsed])
    missing_text = "-9999" if legacy else "a blank"
    values, trace = {}, {}
    for e in elements:
        v, f = parsed[e].values.copy(), ELEMENTS[e]
        attr = f"{e}_ATTRIBUTES"
        if attr in header:  # "mflag,qflag,sflag[,time]"
            a = np.char.strip(col(attr))
            mflag, _, rest = np.char.partition(a, ",").T
            qflag = np.char.partition(rest, ",")[:, 0]
            mflag, qflag = np.char.strip(mflag), np.char.strip(qflag)
            for flag, name_, allowed in ((mflag, "MFLAG", DLY_MFLAGS), (qflag, "QFLAG", DLY_QFLAGS)):
                _fail_at(path, lines, ~np.isin(flag, [""] + list(allowed.strip())),
                         lambda k: f"column {attr}: {str(col(attr)[k])!r}: {name_} {str(flag[k])!r} is not a "
                                   f"GHCN-Daily {name_}; expected blank or one of {', '.join(allowed.strip())}")
            q = (qflag != "") & np.isfinite(v)
            v[q] = np.nan
            quality.setdefault("qflag_rejected", {})[e] = int(q.sum())
            if f in SNOWY:
                trace[f] = (mflag == "T") & np.isfinite(v)
        values[f] = _convert(f, v, u)
        bad = _check_values(path, f, values[f], parsed[e].text, _at(lines, e), UNIT_NAMES[u][f], missing_text,
                            nines=parsed[e].nines, column=e, notes=notes)
        if bad.any():
            values[f][bad] = np.nan
            quality.setdefault("out_of_bounds", {})[e] = int(bad.sum())
    weather: List[Weather] = [{} for _ in dates]
    for c in wts:
        s = np.char.strip(col(c))
        present = s == "1"
        _fail_at(path, lines, ~(present | np.isin(s, ("", "-9999"))), lambda k: f"column {c}: {str(col(c)[k])!r}; "
                 "a weather type is '1' when present, empty or -9999 when absent")
        for k in np.flatnonzero(present):
            _merge(weather[k], GHCN_WEATHER_TYPES[c], c)
    return _build(path, fmt, station, name, "metric" if u == "tenths" else u, usrc, dates, values, trace,
                  weather, elements + wts, quality, lines, notes)


def _lcd_precipitation(days, daily, daily_trace, summed, summed_trace, hours, quality):
    """A day's precipitation, mm, from its SOD total ``daily`` and the sum ``summed`` of its FM-15 reports, which
    cover ``hours`` of the 24 clock hours (see the module docstring): the total (NaN: none), its trace flag, the
    hours behind an amount summed from hourly reports (0: none) and the lower bound of a day without a total."""
    above = np.isfinite(daily) & (summed > daily + EPS_MM)  # NaN compares false
    from_hourly = above | (np.isnan(daily) & (hours == 24))
    total = np.where(from_hourly, summed, daily)
    lower = np.where(np.isnan(total), summed, np.nan)
    quality["prcp_days_from_hourly"] = int(from_hourly.sum())
    quality["prcp_days_partial"] = int(np.isfinite(lower).sum())
    quality["prcp_hourly_above_daily"] = {str(d): [round(float(x), 3), round(float(y), 3)]
                                          for d, x, y in zip(days[above], daily[above], summed[above])}
    return (total, np.where(from_hourly, summed_trace, daily_trace),
            np.where(from_hourly | np.isfinite(lower), hours, 0).astype(np.int8), lower)


def _read_lcd(path, header, col, lines, units) -> WeatherRecord:
    found = [c for c in LCD_NEEDED if c in header]
    if not found or "REPORT_TYPE" not in header:
        raise OffroadError(f"{path}: none of the needed columns: expected REPORT_TYPE and one of {', '.join(LCD_NEEDED)}")
    station = _one(path, "station", col("STATION"), _at(lines, "STATION")) if "STATION" in header else ""
    name = _one(path, "station name", col("NAME"), _at(lines, "NAME")) if "NAME" in header else ""
    when = _parse_dates(path, col("DATE"), lines, 19)
    rtype, day, sod, hourly, fm15, days = _lcd_reports(path, col, lines, when)
    di = np.searchsorted(days, day)
    field_of, cols, num, u, usrc = _lcd_numbers(path, header, col, lines, units)
    quality: Dict[str, object] = {"suspect_values": sum(x.suspect for x in num.values())}
    notes: List[str] = []
    per_hour = fm15 | (rtype == "FM-16")  # a routine or special report: its precipitation is of one hour at most
    _lcd_check_values(path, lines, field_of, cols, num, u, per_hour, quality, notes)
    values, trace, hours, lower = _lcd_daily(path, num, u, when, day, days, di, sod, hourly, fm15, quality)
    weather = _lcd_weather(path, header, col, lines, days, di, sod, hourly)
    used = [c for c in header if c in num or c in found]
    return _build(path, "lcd-hourly-csv", station, name, u, usrc, days, values, trace, weather, used, quality,
                  notes=notes, prcp_hours=hours, prcp_lower_mm=lower)


def _lcd_reports(path, col, lines, when):
    """The report type of each row, its day, the masks of the SOD, FM-* and FM-15 rows and the days reported
    (sorted); no day, or two SOD rows of a day or two FM-15 reports at one time, is an error."""
    rtype = np.char.strip(col("REPORT_TYPE"))
    day = when.astype("datetime64[D]")
    sod, hourly, fm15 = rtype == "SOD", np.char.startswith(rtype, "FM-"), rtype == "FM-15"
    days = np.unique(day[sod | hourly])
    if days.size == 0:
        raise OffroadError(f"{path}: no SOD or FM-* report rows")
    for rows, key, what, expected in ((sod, day, "SOD rows for", "one per day"),
                                      (fm15, when, "FM-15 reports at", "one routine report at a time")):
        at = np.flatnonzero(rows)
        dup = _first_duplicate(key[at])
        if dup is not None:
            i, j = at[dup[0]], at[dup[1]]
            raise OffroadError(f"{path}: two {what} {key[i]} (lines {lines[i]} and {lines[j]}); expected {expected}")
    return rtype, day, sod, hourly, fm15, days


def _lcd_numbers(path, header, col, lines, units):
    """The field of each LCD value column, the columns present (sorted), their numbers and the units with
    their source."""
    field_of = {c: f for f, spec in LCD_COLUMNS.items() for c in spec[:2] if c}
    cols = sorted(c for c in field_of if c in header)
    num = {c: _numbers(path, c, col(c), lines, missing=("", "M", "*"), lcd=True) for c in cols}
    u, usrc = _units(path, units,
                     [num[c].evidence for c in ("HourlyPrecipitation", "DailyPrecipitation") if c in num],
                     [num[c].evidence for c in ("HourlyDryBulbTemperature", "DailyMaximumDryBulbTemperature",
                                                "DailyMinimumDryBulbTemperature") if c in num])
    return field_of, cols, num, u, usrc


def _lcd_check_values(path, lines, field_of, cols, num, u, per_hour, quality, notes) -> None:
    """Every value checked before aggregation: impossible precipitation is an error, impossible temperatures and
    wind are made missing (in ``num``) and counted in ``quality``."""
    for c in cols:  # every value, before aggregation
        f, x = field_of[c], num[c]
        v, unit, where = _convert(f, x.values, u), UNIT_NAMES[u][f], _at(lines, c)
        if c == "HourlyPrecipitation":  # an error if any is wrong: nothing to make missing
            for rows, bounds in ((per_hour, BOUNDS["hourly_prcp_mm"]), (~per_hour, None)):
                at = np.flatnonzero(rows)
                _check_values(path, f, v[at], x.text[at], lambda k: where(at[k]), unit, "a blank or M",
                              raw=x.raw[at], nines=x.nines[at], bounds=bounds)
            continue
        bad = _check_values(path, f, v, x.text, where, unit, "a blank or M", raw=x.raw, nines=x.nines, column=c,
                            notes=notes)
        if bad.any():
            x.values[bad] = np.nan
            quality.setdefault("out_of_bounds", {})[c] = int(bad.sum())


def _lcd_daily(path, num, u, when, day, days, di, sod, hourly, fm15, quality):
    """The daily values and trace flags of each field from the SOD rows and the hourly reports, the hours behind
    a precipitation summed from hourly reports and the lower bound of a day without a total."""
    n = len(days)
    hour = ((when - day) // np.timedelta64(1, "h")).astype(int)  # the clock hour of each row
    values, trace, nothing = {}, {}, np.full(n, np.nan)
    hours, summed_trace = np.zeros(n, np.int8), np.zeros(n, bool)
    for f, (dcol, hcol, how) in LCD_COLUMNS.items():
        out = nothing
        if hcol in num:
            out, m = _lcd_from_reports(num[hcol].values, how, fm15, hourly, di, n)
            if how == "sum":
                hours, summed_trace = _lcd_summed(path, f, hcol, out, m, num[hcol].trace, di, hour, days, u)
        dv, dt = nothing, np.zeros(n, bool)
        if dcol in num:
            dv, dt = np.full(n, np.nan), np.zeros(n, bool)
            dv[di[sod]], dt[di[sod]] = num[dcol].values[sod], num[dcol].trace[sod]
        if f == "prcp_mm":
            values[f], trace[f], hours, lower = _lcd_precipitation(days, _convert(f, dv, u), dt, _convert(f, out, u),
                                                                   summed_trace, hours, quality)
            continue
        values[f] = _convert(f, np.where(np.isfinite(dv), dv, out), u)
        if f in SNOWY:
            trace[f] = dt
    return values, trace, hours, lower


def _lcd_from_reports(v, how, fm15, hourly, di, n):
    """A field per day from its hourly reports ``v`` aggregated ``how`` (NaN: no report) and the mask of the
    reports used."""
    m = (fm15 if how in ("sum", "mean") else hourly) & np.isfinite(v)
    cnt = np.bincount(di[m], minlength=n)
    if how in ("sum", "mean"):
        tot = np.bincount(di[m], v[m], minlength=n)
        with np.errstate(invalid="ignore", divide="ignore"):
            out = np.where(cnt > 0, tot if how == "sum" else tot / cnt, np.nan)
    else:
        acc = np.full(n, -np.inf if how == "max" else np.inf)
        (np.maximum if how == "max" else np.minimum).at(acc, di[m], v[m])
        out = np.where(cnt > 0, acc, np.nan)
    return out, m


def _lcd_summed(path, f, hcol, out, m, reported_trace, di, hour, days, u):
    """The clock hours each day's summed reports ``m`` cover and whether its sum ``out`` is a trace; a sum above
    ``MAX_PRCP_MM`` is an error."""
    n = len(days)
    covered = np.zeros((n, 24), bool)
    covered[di[m], hour[m]] = True
    hours = covered.sum(1).astype(np.int8)
    summed_trace = np.bincount(di[m & reported_trace], minlength=n).astype(bool) & (out == 0)
    mm = _convert(f, out, u)
    big = np.flatnonzero(mm > MAX_PRCP_MM)
    if big.size:
        raise OffroadError(f"{path}: the FM-15 {hcol} reports of {days[big[0]]} add up to "
                           f"{mm[big[0]]:.1f} mm, above {MAX_PRCP_MM:g} mm, beyond the world record "
                           f"({BOUNDS[f].record}); expected at most {MAX_PRCP_MM:g} mm in a day")
    return hours, summed_trace


def _lcd_weather(path, header, col, lines, days, di, sod, hourly) -> List[Weather]:
    """The weather flags of each day from the hourly present weather and the SOD rows' daily weather."""
    weather: List[Weather] = [{} for _ in days]
    for c, rows, label in (("HourlyPresentWeatherType", hourly, ""), ("DailyWeather", sod, "DailyWeather ")):
        if c not in header:
            continue
        text = col(c)
        at = np.flatnonzero(rows & (np.char.strip(text) != ""))
        distinct, first, inverse = np.unique(text[at], return_index=True, return_inverse=True)
        codes = []  # each distinct text parsed once
        for t in distinct.tolist():
            try:
                codes.append(_present_weather(t, daily=bool(label)))
            except ValueError as e:
                codes.append(e)
        bad = [first[j] for j, x in enumerate(codes) if isinstance(x, ValueError)]
        if bad:
            k = at[min(bad)]  # the first line with a text that is not a code
            raise OffroadError(f"{path}, line {lines[k]}, column {c}: {str(text[k])!r}: {codes[inverse[min(bad)]]} "
                               "is not a present-weather code; expected METAR codes such as -RA, FZDZ, BR, VCTS"
                               + ("" if label else " (WMO 4680 numbers in the AW section, the second of "
                                                   "AU | AW | MW)"))
        _, once = np.unique(di[at].astype(np.int64) * len(distinct) + inverse, return_index=True)
        for j in np.sort(once):  # each text once a day, in the order of the rows
            w = weather[di[at[j]]]
            for flag, code in codes[inverse[j]]:
                _merge(w, flag, label + code)
    return weather


def _read_dly(path, text, units) -> WeatherRecord:
    if units == "us":
        raise OffroadError(f"{path}: a GHCN-Daily .dly file is in metric tenths; units='us' does not apply")
    lines, body, buf = _dly_lines(path, text)
    group = [("value", "S5"), ("mflag", "S1"), ("qflag", "S1"), ("sflag", "S1")]
    a = np.frombuffer(buf.encode("ascii"), dtype=[("id", "S11"), ("year", "S4"), ("month", "S2"), ("element", "S4"),
                                                  ("days", group, (31,))])
    station = _one(path, "station", a["id"].astype(str), lambda k: f"line {lines[k]}, ID (characters 1-11)")
    year, month, months, first, element = _dly_months(path, lines, a)
    value, value_text = _ints(path, lines, a["days"]["value"], "VALUE")
    flags = a["days"]
    in_month = _dly_check_slots(path, lines, element, year, month, months, first, value, flags)
    dates, qbad, valid, mflag, is_wt = _dly_valid(path, lines, element, first, value, flags, in_month)
    start, end = first.min(), (months.max() + 1).astype("datetime64[D]") - 1
    all_days = np.arange(start, end + 1)
    values, trace, notes, out_of_bounds = _dly_values(path, lines, element, value, value_text, valid, mflag, dates,
                                                      start, all_days)
    weather = _dly_weather(element, value, valid, is_wt, dates, start, all_days)
    quality = {k: dict(zip(*(x.tolist() for x in np.unique(np.repeat(element, 31)[m.ravel()], return_counts=True))))
               for k, m in (("qflag_rejected", qbad), ("presumed_zero", valid & (mflag == b"P")))}
    if out_of_bounds:
        quality["out_of_bounds"] = out_of_bounds
    present = [e for e in dict.fromkeys(element.tolist()) if e in ELEMENTS or e in GHCN_WEATHER_TYPES]
    return _build(path, "ghcnd-dly", station, "", "metric", "metric tenths (GHCN-Daily format)", all_days,
                  values, trace, weather, present, quality, notes=notes)


def _dly_lines(path, text):
    """The line numbers and text of the lines that are not blank and the text of them all joined; a line that
    is not of the .dly width, or not ASCII, is an error."""
    raw = np.array(text.split("\n"), dtype=str)
    keep = np.flatnonzero(np.char.str_len(np.char.strip(raw)) > 0)
    lines, body = keep + 1, raw[keep]
    width = np.char.str_len(body)
    short = np.flatnonzero(width != DLY_WIDTH)
    if short.size:
        k = short[0]
        raise OffroadError(f"{path}, line {lines[k]}: {width[k]} characters, a GHCN-Daily .dly line has {DLY_WIDTH} "
                           "(truncated file?)")
    buf = "".join(body.tolist())
    if not buf.isascii():
        k = next(k for k, s in enumerate(body) if not s.isascii())
        c = next(j for j, ch in enumerate(body[k]) if not ch.isascii())
        raise OffroadError(f"{path}, line {lines[k]}, character {c + 1}: {body[k][c]!r} is not ASCII; "
                           "a GHCN-Daily .dly file is ASCII text")
    return lines, body, buf


def _dly_months(path, lines, a):
    """Each line's year, month, month (datetime64[M]), first day and element, after checking the months and
    dates, that no element and month appears twice and that a needed element is there."""
    year, month = _ints(path, lines, a["year"], "YEAR")[0], _ints(path, lines, a["month"], "MONTH")[0]
    _fail_at(path, lines, (month < 1) | (month > 12), lambda k: f"MONTH: {month[k]} is not 1..12")
    months = ((year - 1970) * 12 + month - 1).astype("datetime64[M]")
    first = months.astype("datetime64[D]")
    _check_dates(path, first, lambda k: f"line {lines[k]}, YEAR and MONTH (characters 12-17)")
    element = np.char.strip(a["element"].astype(str))
    key = np.char.add(element, np.char.add(a["year"].astype(str), a["month"].astype(str)))
    dup = _first_duplicate(key)
    if dup is not None:
        raise OffroadError(f"{path}: element and month {key[dup[0]]} appear on two lines (lines "
                           f"{lines[dup[0]]} and {lines[dup[1]]})")
    if not np.isin(element, ["PRCP"] + list(GHCN_WEATHER_TYPES)).any():
        raise OffroadError(f"{path}: none of the needed elements: expected PRCP or WT01..WT22; "
                           f"found {', '.join(sorted(set(element)))}")
    return year, month, months, first, element


def _dly_slot(element, r, c) -> str:
    """Day slot ``c`` of line ``r``, as the messages name it."""
    return f"{element[r]} day {c + 1} (characters {22 + 8 * c}-{29 + 8 * c})"


def _dly_check_slots(path, lines, element, year, month, months, first, value, flags) -> np.ndarray:
    """The mask of the day slots inside their month, after checking that the others hold -9999 and that the
    flags are GHCN-Daily ones."""
    ndays = ((months + 1).astype("datetime64[D]") - first).astype(int)
    in_month = np.arange(31) < ndays[:, None]

    def slot(r, c):
        return _dly_slot(element, r, c)

    _fail_at(path, lines, ~in_month & (value != -9999), lambda r, c: f"{slot(r, c)}: {year[r]:04d}-{month[r]:02d} "
             f"has no day {c + 1}, yet the slot holds {value[r, c]}; expected -9999")
    for name, allowed in (("mflag", DLY_MFLAGS), ("qflag", DLY_QFLAGS)):
        _fail_at(path, lines, ~np.isin(flags[name], [ch.encode() for ch in allowed]),
                 lambda r, c: f"{slot(r, c)}: {name.upper()} {flags[name][r, c].decode()!r} is not a GHCN-Daily "
                              f"{name.upper()}; expected blank or one of {', '.join(allowed.strip())}")
    sf = flags["sflag"].view(np.uint8).reshape(value.shape)
    _fail_at(path, lines, ~((sf == 32) | ((sf >= 48) & (sf <= 57)) | ((sf | 32) >= 97) & ((sf | 32) <= 122)),
             lambda r, c: f"{slot(r, c)}: SFLAG {chr(sf[r, c])!r} is not a GHCN-Daily source flag; expected blank, "
                          "a letter or a digit")
    return in_month


def _dly_valid(path, lines, element, first, value, flags, in_month):
    """The date of each slot, the masks of the values rejected by their QFLAG and of the valid ones, the MFLAGs
    and the mask of the weather-type lines, after checking each day's date and the weather-type values."""
    held = in_month & (value != -9999)
    dates = first[:, None] + np.arange(31)
    rr, cc = np.nonzero(held)
    _check_dates(path, dates[rr, cc],  # each day's own date
                 lambda k: f"line {lines[rr[k]]}, {_dly_slot(element, rr[k], cc[k])}")
    qbad = held & (flags["qflag"] != b" ")
    valid = held & ~qbad
    mflag = flags["mflag"]
    is_wt = np.isin(element, list(GHCN_WEATHER_TYPES))[:, None]
    _fail_at(path, lines, valid & is_wt & (value != 1), lambda r, c: f"{_dly_slot(element, r, c)}: {value[r, c]}; a "
             "weather type is 1 when present, -9999 when absent")
    return dates, qbad, valid, mflag, is_wt


def _dly_values(path, lines, element, value, value_text, valid, mflag, dates, start, all_days):
    """Each element's values on every day (NaN missing, impossible ones made missing with a note) and trace
    flags, the notes and the count of impossible values per element."""
    values, trace, notes, out_of_bounds = {}, {}, [], {}
    for e, f in ELEMENTS.items():
        v, t = np.full(len(all_days), np.nan), np.zeros(len(all_days), bool)
        m = valid & (element == e)[:, None]
        rr, cc = np.nonzero(m)
        got = value[m] / TENTHS[f]
        bad = _check_values(path, f, got, value_text[m],
                            lambda k: f"line {lines[rr[k]]}, {_dly_slot(element, rr[k], cc[k])}",
                            UNIT_NAMES["tenths"][f], "-9999", column=e, notes=notes)
        if bad.any():
            got[bad] = np.nan
            out_of_bounds[e] = int(bad.sum())
        idx = (dates[m] - start).astype(int)
        v[idx] = got
        t[idx] = mflag[m] == b"T"
        values[f] = v
        if f in SNOWY:
            trace[f] = t
    return values, trace, notes, out_of_bounds


def _dly_weather(element, value, valid, is_wt, dates, start, all_days) -> List[Weather]:
    """The weather flags of every day from the weather-type lines."""
    weather: List[Weather] = [{} for _ in all_days]
    wt = valid & is_wt & (value == 1)
    for r, c in zip(*np.nonzero(wt)):
        _merge(weather[int((dates[r, c] - start).astype(int))], GHCN_WEATHER_TYPES[element[r]], str(element[r]))
    return weather


def _decode(path, data: bytes) -> str:
    """UTF-8 (a BOM allowed), no NUL byte; CRLF and CR line ends made LF."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        off = e.start
        line, char = data.count(b"\n", 0, off) + 1, off - data.rfind(b"\n", 0, off)
        bom = (" (it starts with a UTF-16 byte-order mark: save it as UTF-8)"
               if data.startswith((b"\xff\xfe", b"\xfe\xff")) else "")
        raise OffroadError(f"{path}: unknown weather file format: not UTF-8 text: byte 0x{data[off]:02x} at offset "
                           f"{off} (line {line}, byte {char} of the line) is not UTF-8{bom}; NOAA weather files are "
                           "ASCII: re-encode it as UTF-8 (e.g. iconv -f latin1 -t utf-8)") from None
    nul = data.find(b"\x00")
    if nul >= 0:
        line = data.count(b"\n", 0, nul) + 1
        raise OffroadError(f"{path}, line {line}: a NUL byte at offset {nul}; a NOAA weather file is text (corrupt "
                           "or not a weather file?)")
    text = text[1:] if text.startswith("\ufeff") else text
    return text.replace("\r\n", "\n").replace("\r", "\n")


#: Columns of the LCD CSV layout NCEI wrote before 2019 (``REPORTTPYE`` is NOAA's spelling), not supported.
_OLD_LCD_COLUMNS = frozenset({"REPORTTPYE", "HOURLYPrecip", "HOURLYPRSENTWEATHERTYPE", "DAILYPrecip",
                              "DAILYSnowfall", "DAILYSnowDepth", "DAILYWeather"})
_FILE_KINDS = ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a FIFO (named pipe)"),
               (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))


def load_weather(path: Union[str, Path], *, units: Optional[str] = None) -> WeatherRecord:
    """Read one station's daily weather from a NOAA file.

    Parameters
    ----------
    path : str or pathlib.Path
        A CDO GHCN-Daily CSV (current or legacy layout), a GHCN-Daily ``.dly``
        file or an LCD hourly CSV; the format is told from the content.
    units : {"us", "metric"}, optional
        Unit system of a current-layout CDO CSV or an LCD CSV; inferred from
        the numbers when omitted (see the module docstring). Legacy CDO and
        ``.dly`` files are always GHCN-Daily metric tenths.

    Returns
    -------
    WeatherRecord

    Raises
    ------
    OffroadError
        (a :class:`ValueError`) The file is missing, not a regular file,
        unreadable, empty, truncated, not UTF-8 text or of an unknown format
        (or an LCD CSV of the layout before 2019); it has no DATE column or
        none of the needed columns, a column twice or its header twice; a value
        cannot be read or cannot be right (negative precipitation, beyond the
        world records, a missing-value code of another format, a date that does
        not exist: the message names the line, the column and the value as
        written); it holds more than one station (or a blank station cell); the
        units cannot be inferred. The message names the file (bytes of its name
        that are not UTF-8 as ``\\xNN``).
    """
    if units is not None and units not in ("us", "metric"):
        raise OffroadError(f"units must be 'us', 'metric' or None; got {units!r}")
    try:
        path = Path(path)
    except TypeError:
        raise OffroadError(f"path must be a str or an os.PathLike; got {type(path).__name__}") from None
    shown = show(path)
    try:
        mode = path.stat().st_mode
    except (FileNotFoundError, NotADirectoryError, ValueError):  # ValueError: a NUL in the path
        raise OffroadError(f"{shown}: weather file not found") from None
    except OSError as e:
        raise OffroadError(f"{shown}: cannot read the weather file: {e.strerror or e}") from None
    if not stat.S_ISREG(mode):  # reading a FIFO would wait for a writer
        kind = next((k for test, k in _FILE_KINDS if test(mode)), "not a file")
        raise OffroadError(f"{shown}: not a regular file ({kind}); expected a weather file")
    try:
        data = path.read_bytes()
    except OSError as e:
        raise OffroadError(f"{shown}: cannot read the weather file: {e.strerror or e}") from None
    text = _decode(shown, data) if data.strip() else ""
    start = re.search(r"\S", text)
    if start is None:
        raise OffroadError(f"{shown}: the weather file is empty")
    file = _File(path, shown)
    begin = text.rfind("\n", 0, start.start()) + 1  # the first line that is not blank, and its number
    end = text.find("\n", begin)
    first, first_line = text[begin:len(text) if end < 0 else end], text.count("\n", 0, begin) + 1
    if re.match(r"[A-Z0-9]{11}[0-9]{6}[A-Z0-9]{4}[ 0-9-]{5}", first) and "," not in first[:21]:
        return _warned(_read_dly(file, text, units))
    header = [h.strip() for h in next(csv.reader([first]))] if "," in first else []
    old = _OLD_LCD_COLUMNS.intersection(header)
    if "REPORTTPYE" in old or (old and "REPORT_TYPE" not in header):
        raise OffroadError(f"{file}, line {first_line}: an LCD CSV in the layout NCEI wrote before 2019 (columns "
                           f"{', '.join(sorted(old))}), which is not supported; download the station's LCD CSV "
                           "again from NCEI, in the current layout (REPORT_TYPE, Hourly*/Daily* columns)")
    lcd = "REPORT_TYPE" in header or any(h.startswith(("Hourly", "Daily")) for h in header)
    if not ("STATION" in header or "DATE" in header or lcd):
        raise OffroadError(f"{file}: unknown weather file format: expected a NOAA CDO GHCN-Daily CSV (header "
                           "with STATION and DATE), an LCD hourly CSV (REPORT_TYPE, Hourly*/Daily* columns) or a "
                           f"GHCN-Daily .dly fixed-width file; the first line starts {first[:60]!r}")
    _check_header(file, header, first_line)  # before the DATE test: 'Date' is a misspelling
    if "DATE" not in header:
        raise OffroadError(f"{file}: no DATE column in the header ({first[:80]}...)")
    header, col, lines = _read_csv(file, text)
    if lcd:
        return _warned(_read_lcd(file, header, col, lines, units))
    legacy = "STATION_NAME" in header or re.fullmatch(r"[0-9]{8}", col("DATE")[0].strip()) is not None
    return _warned(_read_cdo(file, header, col, lines, "ghcnd-cdo-csv-legacy" if legacy else "ghcnd-cdo-csv", units))


def _warned(record: WeatherRecord) -> WeatherRecord:
    """The record, its warnings issued (as from the caller of :func:`load_weather`)."""
    for w in record.warnings:
        warnings.warn(w, OffroadWarning, stacklevel=3)
    return record
