"""NOAA weather records and the dry / wet decision for the route planner.

:func:`load_weather` reads one station's daily weather from four NOAA NCEI
formats, told apart by their content, and normalises it to mm (precipitation,
snowfall, snow depth), deg C and m/s:

- ``"ghcnd-cdo-csv"``: Climate Data Online GHCN-Daily CSV, current layout, in US
  "standard" units (in, deg F, mph) or metric (mm, deg C, m/s), inferred from the
  numbers (two-decimal precipitation, whole-number temperatures: US; one-decimal
  precipitation, fractional temperatures: metric) unless ``units=`` is given.
  ``<ELEMENT>_ATTRIBUTES`` columns, if exported, are honoured (T trace, a quality
  flag = missing).
- ``"ghcnd-cdo-csv-legacy"``: CDO legacy layout (``GHCND:`` station, DATE
  YYYYMMDD), GHCN-Daily metric tenths, -9999 missing.
- ``"ghcnd-dly"``: GHCN-Daily fixed-width ``.dly``, read with one
  :func:`numpy.frombuffer`. A non-blank QFLAG (failed quality check) makes the
  value missing, counted in ``quality["qflag_rejected"]``; MFLAG T is a trace;
  MFLAG P ("missing, presumed zero") keeps the published 0, counted in
  ``quality["presumed_zero"]``.
- ``"lcd-hourly-csv"``: Local Climatological Data hourly CSV, units inferred as
  above. The daily summary (REPORT_TYPE SOD) is preferred; a field the day's SOD
  lacks is aggregated from the hourly rows: precipitation as the sum of the FM-15
  routine reports only (FM-16 specials repeat the accumulation since the last
  routine report) and only when at least 20 FM-15 reports carry a value; maximum
  and minimum temperature from all hourly reports, mean temperature and wind
  from FM-15. Weather types come from every hourly report of the day plus the
  SOD ``DailyWeather``. A row belongs to the calendar day of its DATE (local
  standard time). In ``lcd_USW00014939_2023.csv`` the SOD rows are stamped
  ``T00:00:00`` (other LCD files stamp them ``T23:59:00``) yet summarise that
  same day, not the day before: 2023-01-18's SOD gives 20.8 mm as does the sum
  of that day's FM-15 reports, while 2023-01-17's is 0. The SOD of 2023-02-26
  (7.6 mm, RA TS) covers a whole day of which the file has hourly rows only up
  to 13:36, all dry.

A trace ("T", MFLAG T) is 0.0 mm, remembered in :attr:`WeatherRecord.trace`.
LCD values with the "s" (suspect) suffix are kept and counted. A record covers
every day from its first to its last date; days the file lacks are missing. A
file holding more than one station is refused.

:meth:`WeatherRecord.classify` decides a day or a window under
:class:`WeatherRules` and returns a :class:`Condition` (dry or wet, the slope
limit, the reasons). A day without a precipitation observation or any wet sign
is never taken as dry silently: :class:`WeatherDataMissing` is raised unless
``missing="nearest"`` or ``missing="dry"``.
"""
from __future__ import annotations

import csv
import dataclasses
import datetime as _dt
import io
import numbers
import re
from pathlib import Path
from typing import Dict, List, Optional, Tuple, Union

import numpy as np

from ._core import OffroadError
from .planning import DRY_SLOPE_LIMIT, WET_SLOPE_LIMIT

__all__ = ["DEFAULT_WET_FLAGS", "GHCN_WEATHER_TYPES", "Condition", "WeatherDataMissing", "WeatherRecord",
           "WeatherRules", "load_weather"]

#: GHCN-Daily weather-type element -> normalised flag name (readme.txt, section III).
GHCN_WEATHER_TYPES: Dict[str, str] = {
    "WT01": "fog", "WT02": "fog", "WT03": "thunder", "WT04": "ice_pellets", "WT05": "hail", "WT06": "glaze",
    "WT07": "dust", "WT08": "haze", "WT09": "blowing_snow", "WT10": "tornado", "WT11": "high_wind", "WT12": "spray",
    "WT13": "mist", "WT14": "drizzle", "WT15": "freezing_drizzle", "WT16": "rain", "WT17": "freezing_rain",
    "WT18": "snow", "WT19": "unknown_precipitation", "WT21": "fog", "WT22": "fog"}
_DESCRIPTORS = ("MI", "PR", "BC", "DR", "BL", "SH", "TS", "FZ")
_PHENOMENA = {  # METAR present-weather phenomena (the LCD codes)
    "DZ": "drizzle", "RA": "rain", "SN": "snow", "SG": "snow", "IC": "ice_crystals", "PL": "ice_pellets",
    "GR": "hail", "GS": "hail", "UP": "unknown_precipitation", "BR": "mist", "FG": "fog", "HZ": "haze",
    "FU": "haze", "DU": "dust", "SA": "dust", "PO": "dust", "SS": "dust", "DS": "dust", "VA": "dust",
    "PY": "spray", "SQ": "squall", "FC": "tornado"}
#: Every normalised weather flag name.
FLAG_NAMES = frozenset(GHCN_WEATHER_TYPES.values()) | frozenset(_PHENOMENA.values())
#: Weather flags that make a day wet by default: falling or frozen precipitation of any kind.
DEFAULT_WET_FLAGS = frozenset({"rain", "drizzle", "snow", "freezing_rain", "freezing_drizzle", "ice_pellets",
                               "glaze", "hail", "unknown_precipitation"})

#: The daily fields of a record, in mm, deg C and m/s.
FIELDS = ("prcp_mm", "snow_mm", "snwd_mm", "tmax_c", "tmin_c", "tavg_c", "awnd_ms")
_ELEMENTS = dict(zip(("PRCP", "SNOW", "SNWD", "TMAX", "TMIN", "TAVG", "AWND"), FIELDS))
_LCD_COLUMNS = {  # field: (SOD column, hourly column, how the hourly rows are aggregated)
    "prcp_mm": ("DailyPrecipitation", "HourlyPrecipitation", "sum"),
    "snow_mm": ("DailySnowfall", None, None),
    "snwd_mm": ("DailySnowDepth", None, None),
    "tmax_c": ("DailyMaximumDryBulbTemperature", "HourlyDryBulbTemperature", "max"),
    "tmin_c": ("DailyMinimumDryBulbTemperature", "HourlyDryBulbTemperature", "min"),
    "tavg_c": ("DailyAverageDryBulbTemperature", "HourlyDryBulbTemperature", "mean"),
    "awnd_ms": ("DailyAverageWindSpeed", "HourlyWindSpeed", "mean"),
}
_LCD_NEEDED = ("HourlyPrecipitation", "HourlyPresentWeatherType", "DailyPrecipitation", "DailyWeather",
               "DailySnowfall", "DailySnowDepth")
_LCD_MIN_HOURS = 20
_DLY_WIDTH = 269
_US = dict(zip(FIELDS, [lambda v: v * 25.4] * 3 + [lambda v: (v - 32.0) * 5.0 / 9.0] * 3 + [lambda v: v * 0.44704]))
_TENTHS = dict(zip(FIELDS, (10.0, 1.0, 1.0, 10.0, 10.0, 10.0, 10.0)))  # divisors of the GHCN-Daily integers
_MISSING = ("error", "nearest", "dry")

DateLike = Union[str, _dt.date, np.datetime64]
_SNOWY = ("prcp_mm", "snow_mm", "snwd_mm")  # the fields that can hold a trace
Weather = Dict[str, Tuple[str, ...]]


class WeatherDataMissing(OffroadError):
    """The weather record has no observation to decide a day on.

    Raised by :meth:`WeatherRecord.classify` for a day with neither a
    precipitation value nor a wet flag (nor snow) when ``missing="error"``.
    A subclass of :class:`offroad.OffroadError`, hence of :class:`ValueError`.
    """


@dataclasses.dataclass(frozen=True)
class WeatherRules:
    """When a day counts as wet, and the slope limits for dry and wet.

    The defaults are this module's choice (the paper gives the two slope
    limits, not a rule for telling wet from dry); change any of them.

    Parameters
    ----------
    rain_mm : float
        Wet when the precipitation of the day and the ``lookback_days - 1``
        days before adds up to at least this (and more than 0). Default 2.5 mm
        (0.1 in), the usual floor of a "wetting" rain: less is mostly held by
        vegetation and litter or evaporates.
    lookback_days : int
        Days summed, the day itself included. Default 3: soil stays soft for a
        day or two after rain.
    snow_depth_mm : float
        Wet when the snow depth exceeds this. Default 0: any snow cover hides
        the ground and makes slopes slippery (a trace counts as 0).
    snowfall_mm : float
        Wet when the day's snowfall exceeds this. Default 0.
    wet_flags : frozenset of str
        Weather flags that make the day wet whatever the precipitation amount
        (even 0 or missing). Default :data:`DEFAULT_WET_FLAGS`: rain, drizzle,
        snow, freezing rain and drizzle, ice pellets, glaze, hail and unknown
        precipitation. Fog, mist, haze and thunder alone do not wet the ground.
    dry_slope_limit, wet_slope_limit : float
        The slope limit (a tangent) reported for a dry and a wet decision.
        Default the paper's :data:`~offroad.DRY_SLOPE_LIMIT` (tan 6.90 deg) and
        :data:`~offroad.WET_SLOPE_LIMIT` (tan 2.77 deg).
    """

    rain_mm: float = 2.5
    lookback_days: int = 3
    snow_depth_mm: float = 0.0
    snowfall_mm: float = 0.0
    wet_flags: frozenset = DEFAULT_WET_FLAGS
    dry_slope_limit: float = DRY_SLOPE_LIMIT
    wet_slope_limit: float = WET_SLOPE_LIMIT

    def __post_init__(self):
        for name in ("rain_mm", "snow_depth_mm", "snowfall_mm", "dry_slope_limit", "wet_slope_limit"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, numbers.Real) or not v >= 0 or not np.isfinite(v):
                raise OffroadError(f"WeatherRules.{name} must be a finite number >= 0; got {v!r}")
        if (isinstance(self.lookback_days, bool) or not isinstance(self.lookback_days, numbers.Integral)
                or self.lookback_days < 1):
            raise OffroadError(f"WeatherRules.lookback_days must be an integer >= 1; got {self.lookback_days!r}")
        flags = frozenset([self.wet_flags] if isinstance(self.wet_flags, str) else self.wet_flags)
        unknown = sorted(flags - FLAG_NAMES)
        if unknown:
            raise OffroadError(f"WeatherRules.wet_flags: unknown flag(s) {unknown}; known: {sorted(FLAG_NAMES)}")
        object.__setattr__(self, "wet_flags", flags)

    def to_dict(self) -> dict:
        """The rules as a JSON-serialisable dict (``wet_flags`` as a sorted list).

        Returns
        -------
        dict
        """
        return {**dataclasses.asdict(self), "wet_flags": sorted(self.wet_flags)}


@dataclasses.dataclass(frozen=True)
class Condition:
    """The decision for a day or a window of days.

    Attributes
    ----------
    wet : bool
        True when the ground is taken as wet.
    slope_limit : float
        The slope limit to plan with: the rules' wet or dry limit.
    reasons : tuple of str
        Human-readable grounds of the decision, including missing data and how
        it was handled.
    window : tuple of datetime.date
        First and last day decided on (the same day for a single date).
    station : str
        Station identifier of the record.
    rules : WeatherRules
        The rules applied.
    """

    wet: bool
    slope_limit: float
    reasons: Tuple[str, ...]
    window: Tuple[_dt.date, _dt.date]
    station: str
    rules: WeatherRules

    @property
    def label(self) -> str:
        """``"wet"`` or ``"dry"``."""
        return "wet" if self.wet else "dry"

    @property
    def date(self) -> Optional[_dt.date]:
        """The day decided on, or None for a window of more than one day."""
        return self.window[0] if self.window[0] == self.window[1] else None

    def to_dict(self) -> dict:
        """The condition as a JSON-serialisable dict (dates as ISO strings).

        Returns
        -------
        dict
            ``label``, ``wet``, ``slope_limit``, ``date``, ``window``, ``station``, ``reasons``, ``rules``.
        """
        return {"label": self.label, "wet": self.wet, "slope_limit": self.slope_limit,
                "date": None if self.date is None else self.date.isoformat(),
                "window": [d.isoformat() for d in self.window], "station": self.station,
                "reasons": list(self.reasons), "rules": self.rules.to_dict()}


@dataclasses.dataclass(eq=False, repr=False)
class WeatherRecord:
    """One station's daily weather, normalised to mm, deg C and m/s.

    Built by :func:`load_weather`. The seven daily arrays are also attributes
    (``record.prcp_mm`` is ``record.daily["prcp_mm"]``).

    Attributes
    ----------
    path : pathlib.Path
        The file read.
    station, name : str
        Station identifier (``GHCND:`` prefix removed) and name ("" when the
        format has none, as in ``.dly``).
    format : str
        ``"ghcnd-cdo-csv"``, ``"ghcnd-cdo-csv-legacy"``, ``"ghcnd-dly"`` or
        ``"lcd-hourly-csv"``.
    units : str
        Unit system of the file: ``"us"`` or ``"metric"``.
    units_source : str
        ``units`` and how it was known, e.g. ``"us (inferred: ...)"``,
        ``"metric (given)"``, ``"metric tenths (GHCN-Daily format)"``.
    dates : numpy.ndarray
        ``datetime64[D]``, every day from the first to the last, sorted.
    daily : dict of str to numpy.ndarray
        ``prcp_mm``, ``snow_mm``, ``snwd_mm``, ``tmax_c``, ``tmin_c``, ``tavg_c``,
        ``awnd_ms``: float arrays aligned with ``dates``, NaN = missing.
    trace : dict of str to numpy.ndarray
        Bool arrays for ``prcp_mm``, ``snow_mm``, ``snwd_mm``: the 0 stored that
        day was a trace.
    weather : tuple of dict
        Per day, flag name (e.g. ``"rain"``) to the source codes that set it
        (e.g. ``("WT16",)`` or ``("-RA", "DailyWeather RA")``).
    columns : tuple of str
        The source columns (elements) read.
    quality : dict
        Counts of values rejected or kept with reservations.
    """

    path: Path
    station: str
    name: str
    format: str
    units: str
    units_source: str
    dates: np.ndarray
    daily: Dict[str, np.ndarray]
    trace: Dict[str, np.ndarray]
    weather: Tuple[Weather, ...]
    columns: Tuple[str, ...]
    quality: Dict[str, object]
    _cache: dict = dataclasses.field(default_factory=dict)

    def __getattr__(self, name):
        daily = self.__dict__.get("daily")
        if daily is not None and name in daily:
            return daily[name]
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def __repr__(self) -> str:
        return f"WeatherRecord({self.format!r}, station={self.station!r}, {self.start}..{self.end}, {len(self.dates)} days)"

    @property
    def start(self) -> _dt.date:
        """First day of the record (:class:`datetime.date`)."""
        return self.dates[0].astype(object)

    @property
    def end(self) -> _dt.date:
        """Last day of the record (:class:`datetime.date`)."""
        return self.dates[-1].astype(object)

    @property
    def flags(self) -> Dict[str, np.ndarray]:
        """Per flag name present in the record, a bool array aligned with ``dates``."""
        out: Dict[str, np.ndarray] = {}
        for i, w in enumerate(self.weather):
            for f in w:
                out.setdefault(f, np.zeros(len(self.dates), bool))[i] = True
        return out

    def _index(self, date) -> int:
        d = _as_day(date)
        i = int((d - self.dates[0]).astype(int))
        if not 0 <= i < len(self.dates):
            raise OffroadError(f"{self.path.name}: {d} is outside the weather record of station "
                               f"{self.station} ({self.start}..{self.end})")
        return i

    def day(self, date: DateLike) -> dict:
        """One day's values.

        Parameters
        ----------
        date : str, datetime.date or numpy.datetime64
            The day ("YYYY-MM-DD" for a string).

        Returns
        -------
        dict
            ``date`` (ISO), the seven daily fields (float, None = missing),
            ``trace`` (field to bool) and ``weather`` (flag to list of codes).

        Raises
        ------
        OffroadError
            The date is outside the record.
        """
        i = self._index(date)
        out: dict = {"date": str(self.dates[i])}
        out.update({k: (None if np.isnan(v[i]) else float(v[i])) for k, v in self.daily.items()})
        out["trace"] = {k: bool(v[i]) for k, v in self.trace.items()}
        out["weather"] = {k: list(v) for k, v in sorted(self.weather[i].items())}
        return out

    def _evaluate(self, rules: WeatherRules) -> dict:
        if rules in self._cache:
            return self._cache[rules]
        n, L = len(self.dates), rules.lookback_days
        p = self.daily["prcp_mm"]
        have = np.isfinite(p)
        cs = np.concatenate([[0.0], np.cumsum(np.where(have, p, 0.0))])
        cn = np.concatenate([[0], np.cumsum(have)])
        i = np.arange(n)
        lo = np.maximum(i - L + 1, 0)
        acc, navail = cs[i + 1] - cs[lo], cn[i + 1] - cn[lo]
        with np.errstate(invalid="ignore"):
            ev = {"have": have, "acc": acc, "lo": lo,
                  "rain": (navail > 0) & (acc > 0) & (acc >= rules.rain_mm),
                  "snwd": self.daily["snwd_mm"] > rules.snow_depth_mm,
                  "snow": self.daily["snow_mm"] > rules.snowfall_mm,
                  "flag": np.array([bool(rules.wet_flags.intersection(w)) for w in self.weather], bool)}
        ev["wet"] = ev["rain"] | ev["snwd"] | ev["snow"] | ev["flag"]
        self._cache[rules] = ev
        return ev

    def _reasons(self, i: int, rules: WeatherRules, ev: dict) -> List[str]:
        d, L = self.dates[i], rules.lookback_days
        out = [f"{f.replace('_', ' ')} ({', '.join(self.weather[i][f])}) reported on {d}"
               for f in sorted(rules.wet_flags.intersection(self.weather[i]))]
        if ev["snwd"][i]:
            out.append(f"snow depth {self.daily['snwd_mm'][i]:.0f} mm on {d} (wet above {rules.snow_depth_mm:g} mm)")
        if ev["snow"][i]:
            out.append(f"snowfall {self.daily['snow_mm'][i]:.0f} mm on {d} (wet above {rules.snowfall_mm:g} mm)")
        window = self.dates[ev["lo"][i]:i + 1]
        have = ev["have"][ev["lo"][i]:i + 1]
        span = f"on {d}" + (f" and the {L - 1} days before" if L > 1 else "")
        if have.any():
            verdict = "(threshold" if ev["rain"][i] else "(below the threshold"
            out.append(f"PRCP {ev['acc'][i]:.1f} mm {span} {verdict} {rules.rain_mm:g} mm)")
        traced = window[self.trace["prcp_mm"][ev["lo"][i]:i + 1]]
        if traced.size:
            out.append(f"trace of precipitation on {', '.join(map(str, traced))} (counted as 0 mm)")
        lost = [str(x) for x in window[~have]]
        before = L - len(window)
        if before:
            lost.insert(0, f"{before} day(s) before the record starts ({self.start})")
        if lost:
            out.append(f"no precipitation data on {', '.join(lost)}"
                       + (f" (lookback uses {int(have.sum())} of {L} days)" if L > 1 and have.any() else ""))
        if self.trace["snwd_mm"][i]:
            out.append(f"trace of snow on the ground on {d} (counted as 0 mm)")
        if not ev["wet"][i]:
            s = self.daily["snwd_mm"][i]
            out.append(("no snow depth reported" if np.isnan(s) else f"snow depth {s:.0f} mm")
                       + f"; no wet weather type reported on {d}")
        return out

    def _nearest(self, i: int, ev: dict) -> int:
        idx = np.flatnonzero(ev["have"])
        if idx.size == 0:
            raise WeatherDataMissing(f"{self.path.name}: no day of the record has precipitation data; "
                                     "missing='nearest' cannot help")
        dist = np.abs(idx - i)
        return int(idx[np.flatnonzero(dist == dist.min())[0]])  # the earlier day on a tie

    def classify(self, date, *, rules: Optional[WeatherRules] = None, missing: str = "error") -> Condition:
        """Decide dry or wet for a day or an inclusive window of days.

        Parameters
        ----------
        date : str, datetime.date, numpy.datetime64, or a (start, end) pair of these
            The day ("YYYY-MM-DD" for a string), or a window: wet when any day
            in it is wet.
        rules : WeatherRules, optional
            Default ``WeatherRules()``.
        missing : {"error", "nearest", "dry"}
            For a day with no precipitation observation and no wet sign:
            ``"error"`` raises :class:`WeatherDataMissing`; ``"nearest"`` decides
            on the nearest day with precipitation data (the earlier on a tie);
            ``"dry"`` assumes dry. The reasons say which was done.

        Returns
        -------
        Condition

        Raises
        ------
        OffroadError
            A date outside the record (the message names it and the record's
            period), a malformed date or an unknown ``missing``.
        WeatherDataMissing
            A day cannot be decided and ``missing="error"``.
        """
        rules = WeatherRules() if rules is None else rules
        if not isinstance(rules, WeatherRules):
            raise OffroadError(f"rules must be a WeatherRules; got {type(rules).__name__}")
        if missing not in _MISSING:
            raise OffroadError(f"missing must be one of {_MISSING}; got {missing!r}")
        pair = isinstance(date, (tuple, list))
        if pair and len(date) != 2:
            raise OffroadError(f"a window is a (start, end) pair; got {len(date)} items")
        i0, i1 = (self._index(date[0]), self._index(date[1])) if pair else (self._index(date),) * 2
        if i1 < i0:
            raise OffroadError(f"window start {self.dates[i0]} is after its end {self.dates[i1]}")
        ev = self._evaluate(rules)
        days = range(i0, i1 + 1)
        wet_days = [i for i in days if ev["wet"][i]]
        reasons: List[str] = []
        if wet_days:
            for i in wet_days:
                reasons += self._reasons(i, rules, ev)
            lost = [str(self.dates[i]) for i in sorted(set(days) - set(wet_days)) if not ev["have"][i]]
            if lost:
                reasons.append(f"no precipitation data on {', '.join(lost)} (not needed: the window is wet)")
        else:
            for i in days:
                if ev["have"][i]:
                    reasons += self._reasons(i, rules, ev)
                    continue
                d = self.dates[i]
                if missing == "error":
                    raise WeatherDataMissing(
                        f"{self.path.name}: no precipitation data on {d} at station {self.station} and no "
                        f"wet weather type or snow that day (record {self.start}..{self.end}); "
                        "pass missing='nearest' or missing='dry' to decide anyway")
                if missing == "dry":
                    reasons.append(f"no precipitation data on {d}: assumed dry (missing='dry')")
                    continue
                j = self._nearest(i, ev)
                k = j - i
                reasons.append(f"no precipitation data on {d}: used the nearest day with data, "
                               f"{self.dates[j]} ({abs(k)} day(s) {'later' if k > 0 else 'earlier'}; missing='nearest')")
                reasons += self._reasons(j, rules, ev)
                wet_days += [j] if ev["wet"][j] else []
        wet = bool(wet_days)
        return Condition(wet=wet, slope_limit=rules.wet_slope_limit if wet else rules.dry_slope_limit,
                         reasons=tuple(reasons), window=(self.dates[i0].astype(object), self.dates[i1].astype(object)),
                         station=self.station, rules=rules)

    def summary(self) -> dict:
        """A JSON-serialisable overview of the record.

        Returns
        -------
        dict
            ``path``, ``format``, ``station``, ``name``, ``period`` (two ISO
            dates), ``days``, ``days_with_precipitation_data``, ``columns``,
            ``units``, ``quality`` and ``conditions``: counts of ``wet``, ``dry``
            and ``unknown`` days under the default :class:`WeatherRules`
            (unknown = no precipitation data and no wet sign).
        """
        ev = self._evaluate(WeatherRules())
        return {"path": str(self.path), "format": self.format, "station": self.station, "name": self.name,
                "period": [str(self.dates[0]), str(self.dates[-1])], "days": len(self.dates),
                "days_with_precipitation_data": int(ev["have"].sum()), "columns": list(self.columns),
                "units": self.units_source, "quality": dict(self.quality),
                "conditions": {"wet": int(ev["wet"].sum()), "dry": int((~ev["wet"] & ev["have"]).sum()),
                               "unknown": int((~ev["wet"] & ~ev["have"]).sum())}}


# ----------------------------------------------------------------------------- helpers

def _as_day(x) -> np.datetime64:
    if isinstance(x, _dt.date):  # datetime.datetime too
        return np.datetime64(x.strftime("%Y-%m-%d"), "D")
    if isinstance(x, np.datetime64) and not np.isnat(x):
        return x.astype("datetime64[D]")
    if isinstance(x, str) and re.fullmatch(r"\d{4}-\d{2}-\d{2}", x.strip()):
        try:
            return np.datetime64(_dt.date.fromisoformat(x.strip()).isoformat(), "D")
        except ValueError:
            pass
    raise OffroadError(f"date must be a 'YYYY-MM-DD' string, a datetime.date or a numpy.datetime64; got {x!r}")


def _numbers(path, column, raw, lines, missing=("", "-9999"), lcd=False):
    """Strings -> floats (NaN missing), trace mask, suspect count, the numeric strings; vectorised."""
    s = np.char.strip(np.asarray(raw, dtype=str))
    trace = (s == "T") if lcd else np.zeros(s.shape, bool)
    suspect = np.char.endswith(s, "s") if lcd else trace
    s = np.where(suspect, np.char.rstrip(s, "s"), s)
    ok = ~(np.isin(s, missing) | trace)
    out = np.full(s.shape, np.nan)
    try:
        out[ok] = s[ok].astype(float)
    except ValueError:
        pass
    if not np.isfinite(out[ok]).all():  # find the first bad value (slow path, errors only)
        for k in np.flatnonzero(ok):
            try:
                bad = not np.isfinite(float(s[k]))
            except ValueError:
                bad = True
            if bad:
                raise OffroadError(f"{path}, line {lines[k]}, column {column}: cannot read {str(raw[k])!r} "
                                   "as a number")
    out[trace] = 0.0
    return out, trace, int(suspect.sum()), s[ok]


def _decimals(s: np.ndarray) -> np.ndarray:
    return np.char.str_len(np.char.partition(s, ".")[:, 2]) if s.size else np.zeros(0, int)


def _units(path, units, precip: List[np.ndarray], temps: List[np.ndarray]) -> Tuple[str, str]:
    if units is not None:
        return units, f"{units} (given)"
    ev = []
    p = _decimals(np.concatenate(precip)) if precip else np.zeros(0, int)
    if (p == 2).any():
        ev.append(("us", "two-decimal precipitation (inches)"))
    elif (p == 1).any():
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
    return kinds.pop(), f"{ev[0][0]} (inferred: {', '.join(why for _, why in ev)})"


def _convert(field: str, v: np.ndarray, units: str) -> np.ndarray:
    if units == "us":
        return _US[field](v)
    if units == "tenths":
        return v / _TENTHS[field]
    return v


def _one(path, what, values) -> str:
    u = sorted({v.strip() for v in values})
    if len(u) > 1:
        raise OffroadError(f"{path}: more than one {what} in one file ({', '.join(u[:5])}"
                           f"{', ...' if len(u) > 5 else ''}); load one station per file")
    return u[0] if u else ""


def _merge(weather: Weather, flag: str, code: str) -> None:
    codes = weather.get(flag, ())
    if code not in codes:
        weather[flag] = codes + (code,)


def _present_weather(text: str) -> List[Tuple[str, str]]:
    """METAR-style present weather ('-SN:03 BR:1 |SN BR |SN', 'FZRA') -> [(flag, code)]."""
    out = []
    for tok in {t.split(":")[0] for t in text.replace("|", " ").split()}:
        t = tok.lstrip("+-")
        if not t or t.startswith("VC"):  # vicinity: not at the station
            continue
        descr = set()
        while t[:2] in _DESCRIPTORS:
            descr.add(t[:2])
            t = t[2:]
        flags = {"thunder"} if "TS" in descr else set()
        for k in range(0, len(t) - 1, 2):
            f = _PHENOMENA.get(t[k:k + 2])
            if f in ("rain", "drizzle") and "FZ" in descr:
                f = "freezing_" + f
            elif f == "snow" and descr & {"BL", "DR"}:
                f = "blowing_snow"
            if f:
                flags.add(f)
        out += [(f, tok) for f in sorted(flags)]
    return sorted(out)


def _build(path, fmt, station, name, units, units_source, dates, values, trace, weather,
           columns, quality, lines=None) -> WeatherRecord:
    """Scatter per-date values (dates unique) onto every day from first to last."""
    order = np.argsort(dates, kind="stable")
    ds = dates[order]
    dup = np.flatnonzero(ds[1:] == ds[:-1])
    if dup.size:
        where = f" (line {lines[order[dup[0] + 1]]})" if lines is not None else ""
        raise OffroadError(f"{path}: date {ds[dup[0]]} appears twice{where}; expected one row per day")
    n, idx = int((ds[-1] - ds[0]).astype(int)) + 1, (dates - ds[0]).astype(int)
    daily, tr = {f: np.full(n, np.nan) for f in FIELDS}, {f: np.zeros(n, bool) for f in _SNOWY}
    for target, source in ((daily, values), (tr, trace)):
        for f, v in source.items():
            target[f][idx] = v
    wx: List[Weather] = [{} for _ in range(n)]
    for k, w in zip(idx, weather):
        wx[k] = w
    return WeatherRecord(path=path, station=station, name=name, format=fmt, units=units, units_source=units_source,
                         dates=ds[0] + np.arange(n), daily=daily, trace=tr, weather=tuple(wx), columns=tuple(columns),
                         quality=quality)


def _parse_dates(path, raw, lines, width) -> np.ndarray:
    """DATE strings (YYYYMMDD, YYYY-MM-DD or YYYY-MM-DDThh:mm:ss) -> datetime64, vectorised."""
    s = np.char.strip(np.asarray(raw, dtype=str))
    unit = "s" if width == 19 else "D"
    iso = np.array([f"{v[:4]}-{v[4:6]}-{v[6:]}" for v in s]) if width == 8 else s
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
                                   f"date; expected {form}")
    return out


def _fail_at(path, lines, bad: np.ndarray, what) -> None:
    """Raise naming the line of the first true entry of ``bad``; ``what(k)`` says what is wrong."""
    k = np.flatnonzero(bad)
    if k.size:
        raise OffroadError(f"{path}, line {lines[k[0]]}, {what(k[0])}")


def _ints(path, lines, field: np.ndarray, what: str) -> np.ndarray:
    """Fixed-width byte fields -> int64, vectorised; the error names the line (and day)."""
    s = np.char.strip(field.astype(str)).reshape(len(field), -1)
    digits = np.char.lstrip(s, "-")
    ok = np.char.isdigit(digits) & (np.char.str_len(s) - np.char.str_len(digits) <= 1)
    if not ok.all():
        r, c = np.argwhere(~ok)[0]
        day = f", day {c + 1}" if s.shape[1] > 1 else ""
        raise OffroadError(f"{path}, line {lines[r]}, {what}{day}: cannot read "
                           f"{field.reshape(len(field), -1)[r, c].decode()!r} as an integer")
    return s.astype(np.int64).reshape(field.shape)


# ----------------------------------------------------------------------------- readers

def _read_csv(path: Path, text: str):
    reader = csv.reader(io.StringIO(text))
    header = [h.strip() for h in next(reader)]
    rows, lines = [], []
    try:
        for row in reader:
            if not any(c.strip() for c in row):
                continue
            if len(row) != len(header):
                raise OffroadError(f"{path}, line {reader.line_num}: {len(row)} fields where the header has "
                                   f"{len(header)} (truncated or malformed file?)")
            rows.append(row)
            lines.append(reader.line_num)
    except csv.Error as e:
        raise OffroadError(f"{path}, line {reader.line_num}: malformed CSV ({e}); truncated file?") from None
    if not rows:
        raise OffroadError(f"{path}: a header but no data rows")
    pos = {h: k for k, h in enumerate(header)}
    return header, (lambda c: np.array([r[pos[c]] for r in rows], dtype=str)), np.array(lines)


def _read_cdo(path, header, col, lines, fmt, units) -> WeatherRecord:
    wts = [c for c in header if c in GHCN_WEATHER_TYPES]
    elements = [e for e in _ELEMENTS if e in header]
    if "PRCP" not in header and not wts:
        raise OffroadError(f"{path}: none of the needed columns: expected PRCP or weather-type columns "
                           f"WT01..WT22; the header has {', '.join(header)}")
    legacy = fmt == "ghcnd-cdo-csv-legacy"
    station = _one(path, "station", col("STATION")) if "STATION" in header else ""
    station = station[6:] if station.startswith("GHCND:") else station
    name_col = "STATION_NAME" if "STATION_NAME" in header else "NAME"
    name = _one(path, "station name", col(name_col)) if name_col in header else ""
    dates = _parse_dates(path, col("DATE"), lines, 8 if legacy else 10)
    parsed = {e: _numbers(path, e, col(e), lines) for e in elements}
    quality: Dict[str, object] = {}
    if legacy:
        if units == "us":
            raise OffroadError(f"{path}: a legacy CDO CSV is in GHCN-Daily metric tenths; units='us' does not apply")
        u, usrc = "tenths", "metric tenths (GHCN-Daily format)"
        for e, (v, *_) in parsed.items():
            _fail_at(path, lines, np.isfinite(v) & (v != np.round(v)), lambda k: f"column {e}: {str(col(e)[k])!r} "
                     "is not an integer; the legacy layout holds GHCN-Daily tenths (standard units are not supported)")
    else:
        u, usrc = _units(path, units, [parsed["PRCP"][3]] if "PRCP" in parsed else [],
                         [parsed[e][3] for e in ("TMAX", "TMIN", "TAVG") if e in parsed])
    values, trace = {}, {}
    for e in elements:
        v, f = parsed[e][0].copy(), _ELEMENTS[e]
        attr = f"{e}_ATTRIBUTES"
        if attr in header:  # "mflag,qflag,sflag[,time]"
            a = [x.split(",") + ["", ""] for x in col(attr)]
            q = np.array([x[1].strip() != "" for x in a]) & np.isfinite(v)
            v[q] = np.nan
            quality.setdefault("qflag_rejected", {})[e] = int(q.sum())
            if f in _SNOWY:
                trace[f] = np.array([x[0].strip() == "T" for x in a]) & np.isfinite(v)
        values[f] = _convert(f, v, u)
    weather: List[Weather] = [{} for _ in dates]
    for c in wts:
        s = np.char.strip(col(c))
        present = s == "1"
        _fail_at(path, lines, ~(present | np.isin(s, ("", "-9999"))), lambda k: f"column {c}: {str(col(c)[k])!r}; "
                 "a weather type is '1' when present, empty or -9999 when absent")
        for k in np.flatnonzero(present):
            _merge(weather[k], GHCN_WEATHER_TYPES[c], c)
    return _build(path, fmt, station, name, "metric" if u == "tenths" else u, usrc, dates, values, trace,
                  weather, elements + wts, quality, lines)


def _read_lcd(path, header, col, lines, units) -> WeatherRecord:
    found = [c for c in _LCD_NEEDED if c in header]
    if not found or "REPORT_TYPE" not in header:
        raise OffroadError(f"{path}: none of the needed columns: expected REPORT_TYPE and one of {', '.join(_LCD_NEEDED)}")
    station = _one(path, "station", col("STATION")) if "STATION" in header else ""
    name = _one(path, "station name", col("NAME")) if "NAME" in header else ""
    when = _parse_dates(path, col("DATE"), lines, 19)
    rtype = np.char.strip(col("REPORT_TYPE"))
    day = when.astype("datetime64[D]")
    sod, hourly, fm15 = rtype == "SOD", np.char.startswith(rtype, "FM-"), rtype == "FM-15"
    days = np.unique(day[sod | hourly])
    if days.size == 0:
        raise OffroadError(f"{path}: no SOD or FM-* report rows")
    sod_days = day[sod]
    dup = np.flatnonzero(np.unique(sod_days, return_counts=True)[1] > 1)
    if dup.size:
        raise OffroadError(f"{path}: two SOD rows for {np.unique(sod_days)[dup[0]]}; expected one per day")
    di, n = np.searchsorted(days, day), len(days)
    cols = {c for spec in _LCD_COLUMNS.values() for c in spec[:2] if c and c in header}
    num = {c: _numbers(path, c, col(c), lines, missing=("", "M", "*"), lcd=True) for c in sorted(cols)}
    quality: Dict[str, object] = {"suspect_values": sum(x[2] for x in num.values()), "prcp_days_from_hourly": 0}
    u, usrc = _units(path, units,
                     [num[c][3] for c in ("HourlyPrecipitation", "DailyPrecipitation") if c in num],
                     [num[c][3] for c in ("HourlyDryBulbTemperature", "DailyMaximumDryBulbTemperature",
                                          "DailyMinimumDryBulbTemperature") if c in num])
    values, trace = {}, {}
    for f, (dcol, hcol, how) in _LCD_COLUMNS.items():
        out, tr = np.full(n, np.nan), np.zeros(n, bool)
        if hcol in num:
            v, t = num[hcol][0], num[hcol][1]
            m = (fm15 if how in ("sum", "mean") else hourly) & np.isfinite(v)
            cnt = np.bincount(di[m], minlength=n)
            if how in ("sum", "mean"):
                tot = np.bincount(di[m], v[m], minlength=n)
                with np.errstate(invalid="ignore", divide="ignore"):
                    out = tot if how == "sum" else tot / cnt
                if how == "sum":
                    out = np.where(cnt >= _LCD_MIN_HOURS, out, np.nan)
                    tr = np.bincount(di[m & t], minlength=n).astype(bool) & (out == 0)
            else:
                acc = np.full(n, -np.inf if how == "max" else np.inf)
                (np.maximum if how == "max" else np.minimum).at(acc, di[m], v[m])
                out = np.where(cnt > 0, acc, np.nan)
        if dcol in num:
            v, t = np.full(n, np.nan), np.zeros(n, bool)
            v[di[sod]], t[di[sod]] = num[dcol][0][sod], num[dcol][1][sod]
            if f == "prcp_mm":
                quality["prcp_days_from_hourly"] = int((np.isnan(v) & np.isfinite(out)).sum())
            tr = np.where(np.isfinite(v), t, tr)
            out = np.where(np.isfinite(v), v, out)
        values[f] = _convert(f, out, u)
        if f in _SNOWY:
            trace[f] = tr
    weather: List[Weather] = [{} for _ in days]
    for c, rows, label in (("HourlyPresentWeatherType", hourly, ""), ("DailyWeather", sod, "DailyWeather ")):
        if c in header:
            text = col(c)
            for k in np.flatnonzero(rows & (np.char.strip(text) != "")):
                for flag, code in _present_weather(text[k]):
                    _merge(weather[di[k]], flag, label + code)
    used = [c for c in header if c in cols or c in found]
    return _build(path, "lcd-hourly-csv", station, name, u, usrc, days, values, trace, weather, used, quality)


def _read_dly(path, text, units) -> WeatherRecord:
    if units == "us":
        raise OffroadError(f"{path}: a GHCN-Daily .dly file is in metric tenths; units='us' does not apply")
    raw = text.split("\n")
    numbered = [(k + 1, s.rstrip("\r")) for k, s in enumerate(raw) if s.strip()]
    for ln, s in numbered:
        if len(s) != _DLY_WIDTH:
            raise OffroadError(f"{path}, line {ln}: {len(s)} characters, a GHCN-Daily .dly line has "
                               f"{_DLY_WIDTH} (truncated file?)")
    lines = np.array([ln for ln, _ in numbered])
    try:
        buf = "".join(s for _, s in numbered).encode("ascii")
    except UnicodeEncodeError:
        raise OffroadError(f"{path}: non-ASCII characters in a .dly file") from None
    group = [("value", "S5"), ("mflag", "S1"), ("qflag", "S1"), ("sflag", "S1")]
    a = np.frombuffer(buf, dtype=[("id", "S11"), ("year", "S4"), ("month", "S2"), ("element", "S4"),
                                  ("days", group, (31,))])
    station = _one(path, "station", [x.decode() for x in np.unique(a["id"])])

    year, month = _ints(path, lines, a["year"], "YEAR"), _ints(path, lines, a["month"], "MONTH")
    _fail_at(path, lines, (month < 1) | (month > 12), lambda k: f"MONTH: {month[k]} is not 1..12")
    element = np.char.strip(a["element"].astype(str))
    key = np.char.add(element, np.char.add(a["year"].astype(str), a["month"].astype(str)))
    u_key, counts = np.unique(key, return_counts=True)
    if (counts > 1).any():
        raise OffroadError(f"{path}: element and month {u_key[counts > 1][0]} appear on two lines")
    if not np.isin(element, ["PRCP"] + list(GHCN_WEATHER_TYPES)).any():
        raise OffroadError(f"{path}: none of the needed elements: expected PRCP or WT01..WT22; "
                           f"found {', '.join(sorted(set(element)))}")
    value = _ints(path, lines, a["days"]["value"], "VALUE")
    months = ((year - 1970) * 12 + month - 1).astype("datetime64[M]")
    first = months.astype("datetime64[D]")
    ndays = ((months + 1).astype("datetime64[D]") - first).astype(int)
    valid = (np.arange(31) < ndays[:, None]) & (value != -9999)
    qbad = valid & (a["days"]["qflag"] != b" ")
    valid &= ~qbad
    mflag = a["days"]["mflag"]
    dates = first[:, None] + np.arange(31)
    start, end = first.min(), (months.max() + 1).astype("datetime64[D]") - 1
    all_days = np.arange(start, end + 1)
    values, trace = {}, {}
    for e, f in _ELEMENTS.items():
        v, t = np.full(len(all_days), np.nan), np.zeros(len(all_days), bool)
        m = valid & (element == e)[:, None]
        idx = (dates[m] - start).astype(int)
        v[idx] = value[m] / _TENTHS[f]
        t[idx] = mflag[m] == b"T"
        values[f] = v
        if f in _SNOWY:
            trace[f] = t
    weather: List[Weather] = [{} for _ in all_days]
    wt = valid & np.isin(element, list(GHCN_WEATHER_TYPES))[:, None] & (value == 1)
    for r, c in zip(*np.nonzero(wt)):
        _merge(weather[int((dates[r, c] - start).astype(int))], GHCN_WEATHER_TYPES[element[r]], str(element[r]))
    quality = {k: dict(zip(*(x.tolist() for x in np.unique(np.repeat(element, 31)[m.ravel()], return_counts=True))))
               for k, m in (("qflag_rejected", qbad), ("presumed_zero", valid & (mflag == b"P")))}
    present = [e for e in dict.fromkeys(element.tolist()) if e in _ELEMENTS or e in GHCN_WEATHER_TYPES]
    return _build(path, "ghcnd-dly", station, "", "metric", "metric tenths (GHCN-Daily format)", all_days,
                  values, trace, weather, present, quality)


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
        (a :class:`ValueError`) The file is missing, empty, truncated or of an
        unknown format; it has no DATE column or none of the needed columns; a
        value cannot be read (the message names the line, the column and the
        value); it holds more than one station; the units cannot be inferred.
    """
    path = Path(path)
    if units is not None and units not in ("us", "metric"):
        raise OffroadError(f"units must be 'us', 'metric' or None; got {units!r}")
    if not path.is_file():
        raise OffroadError(f"{path}: weather file not found" + (" (a directory)" if path.is_dir() else ""))
    data = path.read_bytes()
    if not data.strip():
        raise OffroadError(f"{path}: the weather file is empty")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise OffroadError(f"{path}: unknown weather file format: not UTF-8 text") from None
    first = text.lstrip("\r\n").split("\n", 1)[0].rstrip("\r")
    if re.match(r"[A-Z0-9]{11}\d{6}[A-Z0-9]{4}[ \d-]{5}", first) and "," not in first[:21]:
        return _read_dly(path, text, units)
    header = [h.strip() for h in next(csv.reader([first]))] if "," in first else []
    lcd = "REPORT_TYPE" in header or any(h.startswith(("Hourly", "Daily")) for h in header)
    if "STATION" in header or "DATE" in header or lcd:
        if "DATE" not in header:
            raise OffroadError(f"{path}: no DATE column in the header ({first[:80]}...)")
        header, col, lines = _read_csv(path, text)
        if lcd:
            return _read_lcd(path, header, col, lines, units)
        legacy = "STATION_NAME" in header or re.fullmatch(r"\d{8}", col("DATE")[0].strip()) is not None
        return _read_cdo(path, header, col, lines, "ghcnd-cdo-csv-legacy" if legacy else "ghcnd-cdo-csv", units)
    raise OffroadError(f"{path}: unknown weather file format: expected a NOAA CDO GHCN-Daily CSV (header with "
                       "STATION and DATE), an LCD hourly CSV (REPORT_TYPE, Hourly*/Daily* columns) or a GHCN-Daily "
                       f".dly fixed-width file; the first line starts {first[:60]!r}")
