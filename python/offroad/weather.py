"""NOAA weather records and the dry / wet decision for the route planner.

:func:`load_weather` reads one station's daily weather from four NOAA NCEI
formats, told apart by their content, and normalises it to mm (precipitation,
snowfall, snow depth), deg C and m/s:

- ``"ghcnd-cdo-csv"``: Climate Data Online GHCN-Daily CSV, current layout, in US
  "standard" units (in, deg F, mph) or metric (mm, deg C, m/s), inferred from the
  numbers (two-decimal precipitation, whole-number temperatures: US; one-decimal
  precipitation, fractional temperatures: metric) unless ``units=`` is given.
  Precipitation written with both one and two decimals, more decimals, or
  evidence that disagrees is refused (pass ``units=``); so is a file whose only
  evidence is its temperatures while it holds non-zero precipitation written
  without decimals (the unit of the amounts the decision uses is then unknown).
  ``<ELEMENT>_ATTRIBUTES`` columns, if exported, are honoured (T trace, a quality
  flag = missing). A blank (or -9999) is a missing value.
- ``"ghcnd-cdo-csv-legacy"``: CDO legacy layout (``GHCND:`` station, DATE
  YYYYMMDD), GHCN-Daily metric tenths, -9999 missing.
- ``"ghcnd-dly"``: GHCN-Daily fixed-width ``.dly``, read with one
  :func:`numpy.frombuffer`. A non-blank QFLAG (failed quality check) makes the
  value missing, counted in ``quality["qflag_rejected"]``; MFLAG T is a trace;
  MFLAG P ("missing, presumed zero") keeps the published 0, counted in
  ``quality["presumed_zero"]``. MFLAG and QFLAG must be codes of the GHCN-Daily
  readme, a weather type (WT**) must be 1 or -9999, and the slots of days a
  month does not have (e.g. 31 April) must be -9999.
- ``"lcd-hourly-csv"``: Local Climatological Data hourly CSV (the layout NCEI
  has written since 2019: ``REPORT_TYPE``, ``Hourly*`` / ``Daily*`` columns; the
  older one, ``REPORTTPYE``, ``HOURLY*`` / ``DAILY*``, is refused as not
  supported), units inferred as above. The daily summary (REPORT_TYPE SOD)
  gives a day's fields; a field the day's SOD lacks is aggregated from the
  hourly rows: maximum and minimum temperature from all hourly reports, mean
  temperature and wind from FM-15. Precipitation is summed from the FM-15
  routine reports only (FM-16 specials repeat the accumulation since the last
  routine report; two FM-15 reports with the same time are refused, they would
  be counted twice). Each routine report (at hh:54 here) holds what fell since
  the one before, so the sum of a day spans its 24 hours only when the day is
  *complete*: each clock hour 00..23 holds an FM-15 report whose
  ``HourlyPrecipitation`` is a value (a number or T; not blank or M). The sum of
  an incomplete day (hours lost, a file ending before the day's last hour) is
  a lower bound, not a total: it may prove the day wet
  (:meth:`WeatherRecord.classify` counts it towards the threshold) but the day
  has no total, so it is never decided dry (it is missing: ``missing="error"``
  raises). The reasons say "summed from N of 24 hourly reports" wherever an
  amount comes from hourly reports. Where the day has an SOD total as well, the
  larger of the SOD total and the sum (complete or not) is used: a sum above
  the SOD total contradicts it, and the wet reading wins (the FM-15 sum runs
  from 23:54 of the day before to 23:54, the SOD total midnight to midnight, so
  they may differ by a few tenths of a mm: in ``lcd_USW00014939_2023.csv``
  7.8 mm against 7.6 on 2023-01-02, 8.4 against 8.1 on 2023-02-14; refusing
  such a file would refuse real data). ``quality`` counts the days whose total
  comes from hourly reports (``prcp_days_from_hourly``), those with a lower
  bound only (``prcp_days_partial``) and names those whose sum exceeds the SOD
  total (``prcp_hourly_above_daily``: date to [SOD, sum] in mm). Weather types
  come from every hourly report of the day plus the SOD ``DailyWeather``: METAR
  codes (``-RA``, ``FZDZ``, ``BR``...; ``PE`` and ``IP``, the ice-pellet codes
  of before 1998, as ``PL``; ``GL`` glaze and ``FG+`` heavy fog in
  ``DailyWeather``) and, in the middle (AW) section of
  ``HourlyPresentWeatherType`` ("AU | AW | MW"), WMO code table 4680 numbers
  (e.g. 41 "precipitation, slight or moderate"); a code that is none of these
  is an error, not ignored. A row belongs to the calendar day of its DATE
  (local standard time). In ``lcd_USW00014939_2023.csv`` the SOD rows are
  stamped ``T00:00:00`` (other LCD files stamp them ``T23:59:00``) yet
  summarise that same day, not the day before: 2023-01-18's SOD gives 20.8 mm
  as does the sum of that day's FM-15 reports, while 2023-01-17's is 0. The SOD
  of 2023-02-26 (7.6 mm, RA TS) covers a whole day of which the file has hourly
  rows only up to 13:36, all dry.

A trace ("T", MFLAG T) is 0.0 mm, remembered in :attr:`WeatherRecord.trace`.
LCD values with the "s" (suspect) suffix are kept and counted, and checked as
the value without the suffix (``9999s`` is a missing-value code as ``9999``
is). A record covers every day from its first to its last date; days the file
lacks are missing. A file holding more than one station is refused.

Every file is checked before anything is decided on it. Wherever the
decision could be misled, a value that cannot be right is an error naming the
file, the line, the column and the value as written (with its unit), never a
missing value (a missing value may be decided on with ``missing="dry"``) and
never a number used as read:

- numbers must be plain decimals (``-12``, ``0.40``): no exponent, ``inf``,
  ``nan``, hexadecimal, underscores, non-ASCII digits or a second sign (in
  every column read);
- precipitation, snowfall and snow depth (the amounts the decision uses) may not
  be negative (``-0.00`` included) nor exceed :data:`MAX_PRCP_MM`,
  :data:`MAX_SNOW_MM`, :data:`MAX_SNWD_MM` (an LCD hourly report:
  :data:`MAX_HOURLY_PRCP_MM`; a day summed from hourly reports:
  :data:`MAX_PRCP_MM`): the most extreme values measured with a margin (see
  ``_BOUNDS`` in the source for each record and margin); weather types must be
  codes of their format;
- a value written only with nines, at least four of them (``9999``, ``99.99``,
  ``-999.9``), is a missing-value code of some other format, not this one's
  (the bounds alone would not catch all of them: 9999 mm of snow depth is
  within :data:`MAX_SNWD_MM`);
- temperatures must lie within :data:`MIN_TEMP_C` .. :data:`MAX_TEMP_C`, wind
  speeds within 0 .. :data:`MAX_WIND_MS`. They do not enter the decision, so
  one that cannot be right (beyond the records, negative wind, a nines code)
  is made missing rather than refusing the file: counted in
  ``quality["out_of_bounds"]``, named (line, column, value) in
  :attr:`WeatherRecord.warnings` and issued as :class:`offroad.OffroadWarning`
  (many of them usually mean wrong units, e.g. ``units="metric"`` forced on a
  file in deg F). The bounds apply after unit conversion; the messages give
  both values;
- dates must exist (no 2015-02-30), lie between :data:`EARLIEST_DATE` and
  tomorrow (UTC), and appear once (in a ``.dly`` file: every day slot holding a
  value);
- the text must be UTF-8 (a BOM is allowed; an error names the byte offset of
  the first byte that is not), hold no NUL byte, and a CSV file must end with a
  line break (a file cut after a complete-looking field is otherwise
  indistinguishable from a whole one); CRLF and CR line ends are accepted;
- a CSV header may not name a column twice, nor spell a known column
  differently (``prcp``, ``WT 16``): it would be silently ignored; nor may it
  repeat further down (two files concatenated);
- a file names one station: a blank station cell is an error naming its line.

Quality-flagged values (GHCN QFLAG) are missing before these checks, as GHCN's
own bounds check (QFLAG X) flags values beyond the world records.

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
import stat
import warnings
from pathlib import Path
from typing import Callable, Dict, List, NamedTuple, Optional, Tuple, Union

import numpy as np

from ._core import OffroadError
from .planning import DRY_SLOPE_LIMIT, WET_SLOPE_LIMIT
from .terrain import OffroadWarning, _show

__all__ = ["DEFAULT_WET_FLAGS", "GHCN_WEATHER_TYPES", "Condition", "WeatherDataMissing", "WeatherRecord",
           "WeatherRules", "load_weather"]

# ----------------------------------------------------------------------------- physical bounds

class _Bound(NamedTuple):
    lo: float
    hi: float
    what: str    # the quantity, as the messages name it
    record: str  # the most extreme value measured, which the bound stands on, as the messages quote it


# Values beyond these bounds are errors (the amounts) or made missing (temperatures, wind): see the module
# docstring. This table is the one source of the bounds, of the MAX_* / MIN_* constants and of the records the
# messages quote. Each bound lies beyond the most extreme value measured (official: the WMO World Weather and
# Climate Extremes Archive, unless said otherwise), with a margin so that a new record or a rounding does not
# refuse a real file: an error on a real file is worse than accepting a value beyond a record. Where a higher
# unofficial value is published (not in the WMO archive), the bound covers it too. The margins, as they are:
#
# - precipitation of a day: 2000 mm, 9.6 % above 1825 mm;
# - precipitation of an LCD hourly report: 450 mm, 12 % above the unofficial 401 mm of Shangdi (48 % above the
#   official 305 mm of Holt, which fell in 42 minutes);
# - snowfall of a day: 3000 mm, 17 % above the unofficial 2560 mm of Capracotta (56 % above the 1925 mm of
#   Silver Lake, the US record; WMO keeps no snowfall record);
# - snow depth: 13000 mm, 10 % above 11.82 m (Mount Ibuki, the greatest measured; 11.46 m (451 in), Tamarack,
#   California, 11 March 1911, is the North American record);
# - temperature: -95 C, 5.8 C below -89.2 C, and 60 C, 3.3 C above 56.7 C (134 F);
# - wind speed: 125 m/s, 10 % above the world-record 3-second gust, which no average (AWND, hourly speeds)
#   reaches.
#
# The bounds are not what catches another format's missing-value code: 9999 mm of snow depth, 99.99 in
# (2540 mm) of snowfall lie within them. _nines does (values written with nines only).
_BOUNDS: Dict[str, _Bound] = {
    "prcp_mm": _Bound(0.0, 2000.0, "precipitation", "1825 mm in 24 h, Foc-Foc, La Reunion, 7-8 January 1966"),
    "hourly_prcp_mm": _Bound(0.0, 450.0, "hourly precipitation",
                             "305 mm in 42 minutes, Holt, Missouri, 22 June 1947; unofficially 401 mm in 1 h, "
                             "Shangdi, Inner Mongolia, China, 3 July 1975"),
    "snow_mm": _Bound(0.0, 3000.0, "snowfall", "1925 mm in 24 h, Silver Lake, Colorado, 14-15 April 1921, the US "
                      "record (NOAA NCEI State Climate Extremes Committee); unofficially 2560 mm in about 18 h, "
                      "Capracotta, Italy, 5 March 2015"),
    "snwd_mm": _Bound(0.0, 13000.0, "snow depth", "11.82 m, Mount Ibuki, Japan, 14 February 1927 (Japan "
                      "Meteorological Agency)"),
    "tmax_c": _Bound(-95.0, 60.0, "temperature", "-89.2 C, Vostok, Antarctica, 21 July 1983, and 56.7 C, Furnace "
                     "Creek (Death Valley), California, 10 July 1913"),
    "awnd_ms": _Bound(0.0, 125.0, "wind speed", "a 113.3 m/s (408 km/h) 3-second gust, Barrow Island, Australia, "
                      "10 April 1996"),
}
_BOUNDS["tmin_c"] = _BOUNDS["tavg_c"] = _BOUNDS["tmax_c"]

#: Largest precipitation of one day accepted, mm (also for a day summed from LCD hourly reports).
MAX_PRCP_MM = _BOUNDS["prcp_mm"].hi
#: Largest precipitation of one LCD hourly report (FM-15, FM-16) accepted, mm.
MAX_HOURLY_PRCP_MM = _BOUNDS["hourly_prcp_mm"].hi
#: Largest snowfall of one day accepted, mm.
MAX_SNOW_MM = _BOUNDS["snow_mm"].hi
#: Largest snow depth accepted, mm.
MAX_SNWD_MM = _BOUNDS["snwd_mm"].hi
#: Lowest and highest air temperature accepted, deg C.
MIN_TEMP_C, MAX_TEMP_C = _BOUNDS["tmax_c"].lo, _BOUNDS["tmax_c"].hi
#: Largest wind speed accepted, m/s.
MAX_WIND_MS = _BOUNDS["awnd_ms"].hi
#: Earliest date accepted. GHCN-Daily's earliest observations are from 1763 (Milan, ITE00100554).
EARLIEST_DATE = np.datetime64("1750-01-01", "D")
#: Longest lookback accepted by :class:`WeatherRules` (days).
MAX_LOOKBACK_DAYS = 366

#: GHCN-Daily weather-type element -> normalised flag name (readme.txt, section III).
GHCN_WEATHER_TYPES: Dict[str, str] = {
    "WT01": "fog", "WT02": "fog", "WT03": "thunder", "WT04": "ice_pellets", "WT05": "hail", "WT06": "glaze",
    "WT07": "dust", "WT08": "haze", "WT09": "blowing_snow", "WT10": "tornado", "WT11": "high_wind", "WT12": "spray",
    "WT13": "mist", "WT14": "drizzle", "WT15": "freezing_drizzle", "WT16": "rain", "WT17": "freezing_rain",
    "WT18": "snow", "WT19": "unknown_precipitation", "WT21": "fog", "WT22": "fog"}
_DESCRIPTORS = ("MI", "PR", "BC", "DR", "BL", "SH", "TS", "FZ")
_PHENOMENA = {  # METAR present-weather phenomena (the LCD codes), and GL (glaze) of the LCD daily notation
    "DZ": "drizzle", "RA": "rain", "SN": "snow", "SG": "snow", "IC": "ice_crystals", "PL": "ice_pellets",
    "GR": "hail", "GS": "hail", "UP": "unknown_precipitation", "BR": "mist", "FG": "fog", "HZ": "haze",
    "FU": "haze", "DU": "dust", "SA": "dust", "PO": "dust", "SS": "dust", "DS": "dust", "VA": "dust",
    "PY": "spray", "SQ": "squall", "FC": "tornado", "GL": "glaze",
    "PE": "ice_pellets", "IP": "ice_pellets"}  # PE (METAR) and IP (US SAO): ice pellets before PL, 1998


def _ranges(*spec) -> Dict[int, Tuple[str, ...]]:
    return {c: flags for codes, flags in spec for c in codes}


#: WMO code table 4680 (present weather from an automatic station), the numbers of the AW section of
#: LCD HourlyPresentWeatherType -> flags. 20-26: at the station in the past hour, not at the time.
_WMO_4680 = _ranges(
    ((0, 1, 2, 3, 12, 27, 28, 29), ()), ((4, 5), ("haze",)), ((10,), ("mist",)), ((11, 78), ("ice_crystals",)),
    ((18,), ("squall",)), ((20, 30, 31, 32, 33, 34, 35), ("fog",)),
    ((21, 40, 41, 42, 43, 44, 45, 46, 47, 48, 80), ("unknown_precipitation",)),
    ((22, 50, 51, 52, 53), ("drizzle",)), ((54, 55, 56), ("freezing_drizzle",)), ((57, 58), ("drizzle", "rain")),
    ((23, 60, 61, 62, 63, 81, 82, 83, 84), ("rain",)), ((25, 64, 65, 66), ("freezing_rain",)),
    ((67, 68), ("rain", "snow")), ((24, 70, 71, 72, 73, 77, 85, 86, 87), ("snow",)),
    ((74, 75, 76), ("ice_pellets",)), ((89,), ("hail",)), ((26, 90, 91, 94), ("thunder",)),
    ((92, 95), ("thunder", "unknown_precipitation")), ((93, 96), ("thunder", "hail")), ((99,), ("tornado",)))
#: Every normalised weather flag name.
FLAG_NAMES = (frozenset(GHCN_WEATHER_TYPES.values()) | frozenset(_PHENOMENA.values())
              | frozenset(f for v in _WMO_4680.values() for f in v))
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
_DLY_WIDTH = 269
_DLY_MFLAGS, _DLY_QFLAGS = " BDHKLOPTW", " DGIKLMNORSTWXZ"  # GHCN-Daily readme.txt, section III
_US = dict(zip(FIELDS, [lambda v: v * 25.4] * 3 + [lambda v: (v - 32.0) * 5.0 / 9.0] * 3 + [lambda v: v * 0.44704]))
_TENTHS = dict(zip(FIELDS, (10.0, 1.0, 1.0, 10.0, 10.0, 10.0, 10.0)))  # divisors of the GHCN-Daily integers
_UNIT_NAMES = {"us": ("in",) * 3 + ("deg F",) * 3 + ("mph",), "metric": ("mm",) * 3 + ("deg C",) * 3 + ("m/s",),
               "tenths": ("tenths of mm", "mm", "mm") + ("tenths of deg C",) * 3 + ("tenths of m/s",)}
_UNIT_NAMES = {k: dict(zip(FIELDS, v)) for k, v in _UNIT_NAMES.items()}
_MISSING = ("error", "nearest", "dry")
#: Amounts within this of a threshold count as equal to it (far below the 0.1 mm resolution of any NOAA
#: amount; absorbs the rounding of unit conversion and summation).
_EPS_MM = 1e-6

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
        vegetation and litter or evaporates. The lower bound of a day without a
        total (an incomplete day of LCD hourly reports) counts towards it: it
        can make the window wet, never a day dry.
    lookback_days : int
        Days summed, the day itself included, 1 to :data:`MAX_LOOKBACK_DAYS`.
        Default 3: soil stays soft for a day or two after rain.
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
        :data:`~offroad.WET_SLOPE_LIMIT` (tan 2.77 deg). The wet limit may not
        exceed the dry one (a wet day never allows steeper slopes).

    Amounts equal to a threshold within 1e-6 mm count as equal to it (the
    rounding of unit conversion: 0.03 + 0.04 + 0.03 in reaches ``rain_mm=2.54``).

    Raises
    ------
    OffroadError
        A threshold or limit that is not a finite number >= 0 (booleans
        refused), a lookback that is not an integer in 1..366, wet flags that
        are not flag names, or a wet limit above the dry one.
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
                or not 1 <= self.lookback_days <= MAX_LOOKBACK_DAYS):
            raise OffroadError(f"WeatherRules.lookback_days must be an integer from 1 to {MAX_LOOKBACK_DAYS}; "
                               f"got {self.lookback_days!r}")
        object.__setattr__(self, "lookback_days", int(self.lookback_days))
        wf = self.wet_flags
        try:
            flags = frozenset([wf] if isinstance(wf, str) else wf)
        except TypeError:
            flags = None
        if flags is None or not all(isinstance(f, str) for f in flags):
            raise OffroadError(f"WeatherRules.wet_flags must be a set of flag names (str); got {wf!r}")
        unknown = sorted(flags - FLAG_NAMES)
        if unknown:
            raise OffroadError(f"WeatherRules.wet_flags: unknown flag(s) {unknown}; known: {sorted(FLAG_NAMES)}")
        object.__setattr__(self, "wet_flags", flags)
        if self.wet_slope_limit > self.dry_slope_limit:
            raise OffroadError(f"WeatherRules.wet_slope_limit ({self.wet_slope_limit!r}) exceeds dry_slope_limit "
                               f"({self.dry_slope_limit!r}): a wet day would allow steeper slopes than a dry one")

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
        Counts of values rejected or kept with reservations; ``out_of_bounds``:
        per column, the temperatures and wind speeds beyond the world records
        (or written as another format's missing-value code) made missing. LCD:
        ``suspect_values``, ``prcp_days_from_hourly``, ``prcp_days_partial`` and
        ``prcp_hourly_above_daily`` (see the module docstring).
    warnings : tuple of str
        What was made missing and why, naming the first value (line, column,
        value as written); also issued as :class:`offroad.OffroadWarning` by
        :func:`load_weather`.
    prcp_hours : numpy.ndarray
        int, aligned with ``dates``: where a day's precipitation (its total or
        its lower bound) is the sum of LCD hourly reports, how many of the 24
        clock hours they cover (24: complete); 0 where it comes from a daily
        total or there is none.
    prcp_lower_mm : numpy.ndarray
        float, aligned with ``dates``: the sum of the hourly reports of a day
        that has no precipitation total because its hours are incomplete, a
        lower bound of what fell (``prcp_mm`` is NaN there); NaN elsewhere.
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
    warnings: Tuple[str, ...] = ()
    prcp_hours: Optional[np.ndarray] = None
    prcp_lower_mm: Optional[np.ndarray] = None
    _cache: dict = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        n = len(self.dates)
        if self.prcp_hours is None:
            self.prcp_hours = np.zeros(n, np.int8)
        if self.prcp_lower_mm is None:
            self.prcp_lower_mm = np.full(n, np.nan)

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
    def _file(self) -> str:
        """The file's name as the messages show it."""
        return _show(self.path.name)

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
            raise OffroadError(f"{self._file}: {d} is outside the weather record of station "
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
            ``trace`` (field to bool), ``weather`` (flag to list of codes),
            ``prcp_hours`` and ``prcp_lower_mm`` (None = none; see the
            attributes).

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
        out["prcp_hours"] = int(self.prcp_hours[i])
        out["prcp_lower_mm"] = None if np.isnan(self.prcp_lower_mm[i]) else float(self.prcp_lower_mm[i])
        return out

    def _evaluate(self, rules: WeatherRules) -> dict:
        if rules in self._cache:
            return self._cache[rules]
        n, L = len(self.dates), rules.lookback_days
        p = self.daily["prcp_mm"]
        have = np.isfinite(p)  # a total: the day can be decided on
        amount = np.where(have, p, self.prcp_lower_mm)  # or a lower bound: it can prove the window wet, no more
        known = np.isfinite(amount)
        cs = np.concatenate([[0.0], np.cumsum(np.where(known, amount, 0.0))])
        cn = np.concatenate([[0], np.cumsum(known)])
        i = np.arange(n)
        lo = np.maximum(i - L + 1, 0)
        acc, navail = cs[i + 1] - cs[lo], cn[i + 1] - cn[lo]
        with np.errstate(invalid="ignore"):
            ev = {"have": have, "known": known, "acc": acc, "lo": lo,
                  "rain": (navail > 0) & (acc > _EPS_MM) & (acc >= rules.rain_mm - _EPS_MM),
                  "snwd": self.daily["snwd_mm"] > rules.snow_depth_mm + _EPS_MM,
                  "snow": self.daily["snow_mm"] > rules.snowfall_mm + _EPS_MM,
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
        lo = ev["lo"][i]
        window = self.dates[lo:i + 1]
        have, known = ev["have"][lo:i + 1], ev["known"][lo:i + 1]
        span = f"on {d}" + (f" and the {L - 1} days before" if L > 1 else "")
        if known.any():
            verdict = "(threshold" if ev["rain"][i] else "(below the threshold"
            least = "at least " if (known & ~have).any() else ""
            out.append(f"PRCP {least}{ev['acc'][i]:.1f} mm {span} {verdict} {rules.rain_mm:g} mm)")
        out += [self._hourly_note(j) for j in range(lo, i + 1) if self.prcp_hours[j]]
        traced = window[self.trace["prcp_mm"][lo:i + 1]]
        if traced.size:
            out.append(f"trace of precipitation on {', '.join(map(str, traced))} (counted as 0 mm)")
        lost = [str(x) for x in window[~known]]
        before = L - len(window)
        if before:
            lost.insert(0, f"{before} day(s) before the record starts ({self.start})")
        if lost:
            out.append(f"no precipitation data on {', '.join(lost)}"
                       + (f" (lookback uses {int(known.sum())} of {L} days)" if L > 1 and known.any() else ""))
        if self.trace["snwd_mm"][i]:
            out.append(f"trace of snow on the ground on {d} (counted as 0 mm)")
        if not ev["wet"][i]:
            s = self.daily["snwd_mm"][i]
            out.append(("no snow depth reported" if np.isnan(s) else f"snow depth {s:.0f} mm")
                       + f"; no wet weather type reported on {d}")
        return out

    def _hourly_note(self, j: int) -> str:
        """Where day ``j``'s precipitation comes from LCD hourly reports: how many, and what it is."""
        d, hours = self.dates[j], int(self.prcp_hours[j])
        said = f"PRCP of {d} summed from {hours} of 24 hourly reports"
        if np.isnan(self.daily["prcp_mm"][j]):
            return (f"{said}: {self.prcp_lower_mm[j]:.1f} mm, a lower bound, not a total ({24 - hours} clock hour(s) "
                    "without a report)")
        daily = self.quality.get("prcp_hourly_above_daily", {}).get(str(d))
        return said + ("" if daily is None else f", above the daily summary's {daily[0]:.1f} mm (the larger is used)")

    def _nearest(self, i: int, ev: dict) -> int:
        idx = np.flatnonzero(ev["have"])
        if idx.size == 0:
            raise WeatherDataMissing(f"{self._file}: no day of the record has precipitation data; "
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
            For a day with no precipitation total (none observed, or only an
            incomplete day of LCD hourly reports below the threshold) and no
            wet sign:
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
                whole, partial = (" for the whole day", [self._hourly_note(i)]) if self.prcp_hours[i] else ("", [])
                if missing == "error":
                    raise WeatherDataMissing(
                        f"{self._file}: no precipitation data on {d}{whole} at station {self.station} and no "
                        f"wet weather type or snow that day (record {self.start}..{self.end}); "
                        + "".join(f"{x}; " for x in partial)
                        + "pass missing='nearest' or missing='dry' to decide anyway")
                if missing == "dry":
                    reasons += [f"no precipitation data on {d}{whole}: assumed dry (missing='dry')"] + partial
                    continue
                j = self._nearest(i, ev)
                k = j - i
                reasons += [f"no precipitation data on {d}{whole}: used the nearest day with data, {self.dates[j]} "
                            f"({abs(k)} day(s) {'later' if k > 0 else 'earlier'}; missing='nearest')"] + partial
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
            ``units``, ``quality``, ``warnings`` and ``conditions``: counts of ``wet``, ``dry``
            and ``unknown`` days under the default :class:`WeatherRules`
            (unknown = no precipitation data and no wet sign).
        """
        ev = self._evaluate(WeatherRules())
        return {"path": str(self.path), "format": self.format, "station": self.station, "name": self.name,
                "period": [str(self.dates[0]), str(self.dates[-1])], "days": len(self.dates),
                "days_with_precipitation_data": int(ev["have"].sum()), "columns": list(self.columns),
                "units": self.units_source, "quality": dict(self.quality), "warnings": list(self.warnings),
                "conditions": {"wet": int(ev["wet"].sum()), "dry": int((~ev["wet"] & ev["have"]).sum()),
                               "unknown": int((~ev["wet"] & ~ev["have"]).sum())}}


# ----------------------------------------------------------------------------- helpers

def _as_day(x) -> np.datetime64:
    if isinstance(x, _dt.date):  # datetime.datetime too (and pandas.Timestamp; NaT falls through)
        try:
            return np.datetime64(f"{x.year:04d}-{x.month:02d}-{x.day:02d}", "D")
        except (TypeError, ValueError):
            pass
    if isinstance(x, np.datetime64) and not np.isnat(x):
        unit = np.datetime_data(x.dtype)[0]
        if unit in ("Y", "M", "W", "generic"):
            raise OffroadError(f"date must name a day; got {x!r}, a numpy.datetime64 in units of {unit!r}")
        return x.astype("datetime64[D]")
    if isinstance(x, str) and re.fullmatch(r"[0-9]{4}-[0-9]{2}-[0-9]{2}", x.strip()):
        try:
            return np.datetime64(_dt.date.fromisoformat(x.strip()).isoformat(), "D")
        except ValueError:
            pass
    raise OffroadError(f"date must be a 'YYYY-MM-DD' string, a datetime.date or a numpy.datetime64; got {x!r}")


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
                  raw=None, nines=None, bounds: Optional[_Bound] = None, column: str = "",
                  notes: Optional[List[str]] = None) -> np.ndarray:
    """Impossible values (see the module docstring): ``v`` the values in mm, deg C or m/s (NaN = missing), ``text``
    the same values as written (an LCD "s" suffix removed), ``raw`` as written for the messages (default ``text``),
    ``nines`` their :func:`_nines` mask if known, ``where(k)`` the place of the k-th. Vectorised. For the fields the
    decision uses, an error naming the first; for temperatures and wind (``notes`` given), the mask of the
    impossible values (which the caller makes missing) and a note naming how many and the first."""
    lo, hi, what, record = _BOUNDS[field] if bounds is None else bounds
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
    std = _UNIT_NAMES["metric"][field]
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
        return _US[field](v)
    if units == "tenths":
        return v / _TENTHS[field]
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
        if not aw or len(head) > 2 or int(head) not in _WMO_4680:
            raise ValueError(repr(tok))
        return f"AW {head}", frozenset(_WMO_4680[int(head)])
    t = head[:-1] if head == "FG+" else head  # FG+: heavy fog (LCD daily notation)
    t = t[1:] if t[:1] in ("+", "-") else t
    vicinity = t.startswith("VC")
    t = t[2:] if vicinity else t
    descr = set()
    while t[:2] in _DESCRIPTORS:
        descr.add(t[:2])
        t = t[2:]
    groups = [t[k:k + 2] for k in range(0, len(t), 2)]
    if len(t) % 2 or not (groups or descr) or any(g not in _PHENOMENA for g in groups):
        raise ValueError(repr(tok))
    if vicinity:  # not at the station
        return head, frozenset()
    flags = {"thunder"} if "TS" in descr else set()
    if "SH" in descr and not groups:  # showers of an unreported kind
        flags.add("unknown_precipitation")
    for g in groups:
        f = _PHENOMENA[g]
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
    daily, tr = {f: np.full(n, np.nan) for f in FIELDS}, {f: np.zeros(n, bool) for f in _SNOWY}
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

_KNOWN_COLUMNS = (["STATION", "NAME", "STATION_NAME", "DATE", "REPORT_TYPE"] + list(_ELEMENTS)
                  + [f"{e}_ATTRIBUTES" for e in _ELEMENTS] + list(GHCN_WEATHER_TYPES)
                  + [c for spec in _LCD_COLUMNS.values() for c in spec[:2] if c] + list(_LCD_NEEDED))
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
    elements = [e for e in _ELEMENTS if e in header]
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
        v, f = parsed[e].values.copy(), _ELEMENTS[e]
        attr = f"{e}_ATTRIBUTES"
        if attr in header:  # "mflag,qflag,sflag[,time]"
            a = np.char.strip(col(attr))
            mflag, _, rest = np.char.partition(a, ",").T
            qflag = np.char.partition(rest, ",")[:, 0]
            mflag, qflag = np.char.strip(mflag), np.char.strip(qflag)
            for flag, name_, allowed in ((mflag, "MFLAG", _DLY_MFLAGS), (qflag, "QFLAG", _DLY_QFLAGS)):
                _fail_at(path, lines, ~np.isin(flag, [""] + list(allowed.strip())),
                         lambda k: f"column {attr}: {str(col(attr)[k])!r}: {name_} {str(flag[k])!r} is not a "
                                   f"GHCN-Daily {name_}; expected blank or one of {', '.join(allowed.strip())}")
            q = (qflag != "") & np.isfinite(v)
            v[q] = np.nan
            quality.setdefault("qflag_rejected", {})[e] = int(q.sum())
            if f in _SNOWY:
                trace[f] = (mflag == "T") & np.isfinite(v)
        values[f] = _convert(f, v, u)
        bad = _check_values(path, f, values[f], parsed[e].text, _at(lines, e), _UNIT_NAMES[u][f], missing_text,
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
    above = np.isfinite(daily) & (summed > daily + _EPS_MM)  # NaN compares false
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
    found = [c for c in _LCD_NEEDED if c in header]
    if not found or "REPORT_TYPE" not in header:
        raise OffroadError(f"{path}: none of the needed columns: expected REPORT_TYPE and one of {', '.join(_LCD_NEEDED)}")
    station = _one(path, "station", col("STATION"), _at(lines, "STATION")) if "STATION" in header else ""
    name = _one(path, "station name", col("NAME"), _at(lines, "NAME")) if "NAME" in header else ""
    when = _parse_dates(path, col("DATE"), lines, 19)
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
    di, n = np.searchsorted(days, day), len(days)
    field_of = {c: f for f, spec in _LCD_COLUMNS.items() for c in spec[:2] if c}
    cols = sorted(c for c in field_of if c in header)
    num = {c: _numbers(path, c, col(c), lines, missing=("", "M", "*"), lcd=True) for c in cols}
    quality: Dict[str, object] = {"suspect_values": sum(x.suspect for x in num.values())}
    notes: List[str] = []
    u, usrc = _units(path, units,
                     [num[c].evidence for c in ("HourlyPrecipitation", "DailyPrecipitation") if c in num],
                     [num[c].evidence for c in ("HourlyDryBulbTemperature", "DailyMaximumDryBulbTemperature",
                                                "DailyMinimumDryBulbTemperature") if c in num])
    per_hour = fm15 | (rtype == "FM-16")  # a routine or special report: its precipitation is of one hour at most
    for c in cols:  # every value, before aggregation
        f, x = field_of[c], num[c]
        v, unit, where = _convert(f, x.values, u), _UNIT_NAMES[u][f], _at(lines, c)
        if c == "HourlyPrecipitation":  # an error if any is wrong: nothing to make missing
            for rows, bounds in ((per_hour, _BOUNDS["hourly_prcp_mm"]), (~per_hour, None)):
                at = np.flatnonzero(rows)
                _check_values(path, f, v[at], x.text[at], lambda k: where(at[k]), unit, "a blank or M",
                              raw=x.raw[at], nines=x.nines[at], bounds=bounds)
            continue
        bad = _check_values(path, f, v, x.text, where, unit, "a blank or M", raw=x.raw, nines=x.nines, column=c,
                            notes=notes)
        if bad.any():
            x.values[bad] = np.nan
            quality.setdefault("out_of_bounds", {})[c] = int(bad.sum())
    hour = ((when - day) // np.timedelta64(1, "h")).astype(int)  # the clock hour of each row
    values, trace, nothing = {}, {}, np.full(n, np.nan)
    hours, summed_trace = np.zeros(n, np.int8), np.zeros(n, bool)
    for f, (dcol, hcol, how) in _LCD_COLUMNS.items():
        out = nothing
        if hcol in num:
            v = num[hcol].values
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
            if how == "sum":
                covered = np.zeros((n, 24), bool)
                covered[di[m], hour[m]] = True
                hours = covered.sum(1).astype(np.int8)
                summed_trace = np.bincount(di[m & num[hcol].trace], minlength=n).astype(bool) & (out == 0)
                mm = _convert(f, out, u)
                big = np.flatnonzero(mm > MAX_PRCP_MM)
                if big.size:
                    raise OffroadError(f"{path}: the FM-15 {hcol} reports of {days[big[0]]} add up to "
                                       f"{mm[big[0]]:.1f} mm, above {MAX_PRCP_MM:g} mm, beyond the world record "
                                       f"({_BOUNDS[f].record}); expected at most {MAX_PRCP_MM:g} mm in a day")
        dv, dt = nothing, np.zeros(n, bool)
        if dcol in num:
            dv, dt = np.full(n, np.nan), np.zeros(n, bool)
            dv[di[sod]], dt[di[sod]] = num[dcol].values[sod], num[dcol].trace[sod]
        if f == "prcp_mm":
            values[f], trace[f], hours, lower = _lcd_precipitation(days, _convert(f, dv, u), dt, _convert(f, out, u),
                                                                   summed_trace, hours, quality)
            continue
        values[f] = _convert(f, np.where(np.isfinite(dv), dv, out), u)
        if f in _SNOWY:
            trace[f] = dt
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
    used = [c for c in header if c in num or c in found]
    return _build(path, "lcd-hourly-csv", station, name, u, usrc, days, values, trace, weather, used, quality,
                  notes=notes, prcp_hours=hours, prcp_lower_mm=lower)


def _read_dly(path, text, units) -> WeatherRecord:
    if units == "us":
        raise OffroadError(f"{path}: a GHCN-Daily .dly file is in metric tenths; units='us' does not apply")
    raw = np.array(text.split("\n"), dtype=str)
    keep = np.flatnonzero(np.char.str_len(np.char.strip(raw)) > 0)
    lines, body = keep + 1, raw[keep]
    width = np.char.str_len(body)
    short = np.flatnonzero(width != _DLY_WIDTH)
    if short.size:
        k = short[0]
        raise OffroadError(f"{path}, line {lines[k]}: {width[k]} characters, a GHCN-Daily .dly line has {_DLY_WIDTH} "
                           "(truncated file?)")
    buf = "".join(body.tolist())
    if not buf.isascii():
        k = next(k for k, s in enumerate(body) if not s.isascii())
        c = next(j for j, ch in enumerate(body[k]) if not ch.isascii())
        raise OffroadError(f"{path}, line {lines[k]}, character {c + 1}: {body[k][c]!r} is not ASCII; "
                           "a GHCN-Daily .dly file is ASCII text")
    group = [("value", "S5"), ("mflag", "S1"), ("qflag", "S1"), ("sflag", "S1")]
    a = np.frombuffer(buf.encode("ascii"), dtype=[("id", "S11"), ("year", "S4"), ("month", "S2"), ("element", "S4"),
                                                  ("days", group, (31,))])
    station = _one(path, "station", a["id"].astype(str), lambda k: f"line {lines[k]}, ID (characters 1-11)")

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
    value, value_text = _ints(path, lines, a["days"]["value"], "VALUE")
    ndays = ((months + 1).astype("datetime64[D]") - first).astype(int)
    in_month = np.arange(31) < ndays[:, None]

    def slot(r, c):
        return f"{element[r]} day {c + 1} (characters {22 + 8 * c}-{29 + 8 * c})"

    _fail_at(path, lines, ~in_month & (value != -9999), lambda r, c: f"{slot(r, c)}: {year[r]:04d}-{month[r]:02d} "
             f"has no day {c + 1}, yet the slot holds {value[r, c]}; expected -9999")
    flags = a["days"]
    for name, allowed in (("mflag", _DLY_MFLAGS), ("qflag", _DLY_QFLAGS)):
        _fail_at(path, lines, ~np.isin(flags[name], [ch.encode() for ch in allowed]),
                 lambda r, c: f"{slot(r, c)}: {name.upper()} {flags[name][r, c].decode()!r} is not a GHCN-Daily "
                              f"{name.upper()}; expected blank or one of {', '.join(allowed.strip())}")
    sf = flags["sflag"].view(np.uint8).reshape(value.shape)
    _fail_at(path, lines, ~((sf == 32) | ((sf >= 48) & (sf <= 57)) | ((sf | 32) >= 97) & ((sf | 32) <= 122)),
             lambda r, c: f"{slot(r, c)}: SFLAG {chr(sf[r, c])!r} is not a GHCN-Daily source flag; expected blank, "
                          "a letter or a digit")
    held = in_month & (value != -9999)
    dates = first[:, None] + np.arange(31)
    rr, cc = np.nonzero(held)
    _check_dates(path, dates[rr, cc], lambda k: f"line {lines[rr[k]]}, {slot(rr[k], cc[k])}")  # each day's own date
    qbad = held & (flags["qflag"] != b" ")
    valid = held & ~qbad
    mflag = flags["mflag"]
    is_wt = np.isin(element, list(GHCN_WEATHER_TYPES))[:, None]
    _fail_at(path, lines, valid & is_wt & (value != 1), lambda r, c: f"{slot(r, c)}: {value[r, c]}; a weather type "
             "is 1 when present, -9999 when absent")
    start, end = first.min(), (months.max() + 1).astype("datetime64[D]") - 1
    all_days = np.arange(start, end + 1)
    values, trace, notes, out_of_bounds = {}, {}, [], {}
    for e, f in _ELEMENTS.items():
        v, t = np.full(len(all_days), np.nan), np.zeros(len(all_days), bool)
        m = valid & (element == e)[:, None]
        rr, cc = np.nonzero(m)
        got = value[m] / _TENTHS[f]
        bad = _check_values(path, f, got, value_text[m], lambda k: f"line {lines[rr[k]]}, {slot(rr[k], cc[k])}",
                            _UNIT_NAMES["tenths"][f], "-9999", column=e, notes=notes)
        if bad.any():
            got[bad] = np.nan
            out_of_bounds[e] = int(bad.sum())
        idx = (dates[m] - start).astype(int)
        v[idx] = got
        t[idx] = mflag[m] == b"T"
        values[f] = v
        if f in _SNOWY:
            trace[f] = t
    weather: List[Weather] = [{} for _ in all_days]
    wt = valid & is_wt & (value == 1)
    for r, c in zip(*np.nonzero(wt)):
        _merge(weather[int((dates[r, c] - start).astype(int))], GHCN_WEATHER_TYPES[element[r]], str(element[r]))
    quality = {k: dict(zip(*(x.tolist() for x in np.unique(np.repeat(element, 31)[m.ravel()], return_counts=True))))
               for k, m in (("qflag_rejected", qbad), ("presumed_zero", valid & (mflag == b"P")))}
    if out_of_bounds:
        quality["out_of_bounds"] = out_of_bounds
    present = [e for e in dict.fromkeys(element.tolist()) if e in _ELEMENTS or e in GHCN_WEATHER_TYPES]
    return _build(path, "ghcnd-dly", station, "", "metric", "metric tenths (GHCN-Daily format)", all_days,
                  values, trace, weather, present, quality, notes=notes)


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
    shown = _show(path)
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
