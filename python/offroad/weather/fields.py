"""The vocabulary of the weather records: fields, units, physical bounds, weather-type flags and days."""
from __future__ import annotations

import datetime as _dt
import re
from typing import Dict, NamedTuple, Tuple, Union

import numpy as np

from ..base.errors import OffroadError

# ----------------------------------------------------------------------------- physical bounds

class Bound(NamedTuple):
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
BOUNDS: Dict[str, Bound] = {
    "prcp_mm": Bound(0.0, 2000.0, "precipitation", "1825 mm in 24 h, Foc-Foc, La Reunion, 7-8 January 1966"),
    "hourly_prcp_mm": Bound(0.0, 450.0, "hourly precipitation",
                             "305 mm in 42 minutes, Holt, Missouri, 22 June 1947; unofficially 401 mm in 1 h, "
                             "Shangdi, Inner Mongolia, China, 3 July 1975"),
    "snow_mm": Bound(0.0, 3000.0, "snowfall", "1925 mm in 24 h, Silver Lake, Colorado, 14-15 April 1921, the US "
                      "record (NOAA NCEI State Climate Extremes Committee); unofficially 2560 mm in about 18 h, "
                      "Capracotta, Italy, 5 March 2015"),
    "snwd_mm": Bound(0.0, 13000.0, "snow depth", "11.82 m, Mount Ibuki, Japan, 14 February 1927 (Japan "
                      "Meteorological Agency)"),
    "tmax_c": Bound(-95.0, 60.0, "temperature", "-89.2 C, Vostok, Antarctica, 21 July 1983, and 56.7 C, Furnace "
                     "Creek (Death Valley), California, 10 July 1913"),
    "awnd_ms": Bound(0.0, 125.0, "wind speed", "a 113.3 m/s (408 km/h) 3-second gust, Barrow Island, Australia, "
                      "10 April 1996"),
}
BOUNDS["tmin_c"] = BOUNDS["tavg_c"] = BOUNDS["tmax_c"]

#: Largest precipitation of one day accepted, mm (also for a day summed from LCD hourly reports).
MAX_PRCP_MM = BOUNDS["prcp_mm"].hi
#: Largest precipitation of one LCD hourly report (FM-15, FM-16) accepted, mm.
MAX_HOURLY_PRCP_MM = BOUNDS["hourly_prcp_mm"].hi
#: Largest snowfall of one day accepted, mm.
MAX_SNOW_MM = BOUNDS["snow_mm"].hi
#: Largest snow depth accepted, mm.
MAX_SNWD_MM = BOUNDS["snwd_mm"].hi
#: Lowest and highest air temperature accepted, deg C.
MIN_TEMP_C, MAX_TEMP_C = BOUNDS["tmax_c"].lo, BOUNDS["tmax_c"].hi
#: Largest wind speed accepted, m/s.
MAX_WIND_MS = BOUNDS["awnd_ms"].hi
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
DESCRIPTORS = ("MI", "PR", "BC", "DR", "BL", "SH", "TS", "FZ")
PHENOMENA = {  # METAR present-weather phenomena (the LCD codes), and GL (glaze) of the LCD daily notation
    "DZ": "drizzle", "RA": "rain", "SN": "snow", "SG": "snow", "IC": "ice_crystals", "PL": "ice_pellets",
    "GR": "hail", "GS": "hail", "UP": "unknown_precipitation", "BR": "mist", "FG": "fog", "HZ": "haze",
    "FU": "haze", "DU": "dust", "SA": "dust", "PO": "dust", "SS": "dust", "DS": "dust", "VA": "dust",
    "PY": "spray", "SQ": "squall", "FC": "tornado", "GL": "glaze",
    "PE": "ice_pellets", "IP": "ice_pellets"}  # PE (METAR) and IP (US SAO): ice pellets before PL, 1998


def _ranges(*spec) -> Dict[int, Tuple[str, ...]]:
    return {c: flags for codes, flags in spec for c in codes}


#: WMO code table 4680 (present weather from an automatic station), the numbers of the AW section of
#: LCD HourlyPresentWeatherType -> flags. 20-26: at the station in the past hour, not at the time.
WMO_4680 = _ranges(
    ((0, 1, 2, 3, 12, 27, 28, 29), ()), ((4, 5), ("haze",)), ((10,), ("mist",)), ((11, 78), ("ice_crystals",)),
    ((18,), ("squall",)), ((20, 30, 31, 32, 33, 34, 35), ("fog",)),
    ((21, 40, 41, 42, 43, 44, 45, 46, 47, 48, 80), ("unknown_precipitation",)),
    ((22, 50, 51, 52, 53), ("drizzle",)), ((54, 55, 56), ("freezing_drizzle",)), ((57, 58), ("drizzle", "rain")),
    ((23, 60, 61, 62, 63, 81, 82, 83, 84), ("rain",)), ((25, 64, 65, 66), ("freezing_rain",)),
    ((67, 68), ("rain", "snow")), ((24, 70, 71, 72, 73, 77, 85, 86, 87), ("snow",)),
    ((74, 75, 76), ("ice_pellets",)), ((89,), ("hail",)), ((26, 90, 91, 94), ("thunder",)),
    ((92, 95), ("thunder", "unknown_precipitation")), ((93, 96), ("thunder", "hail")), ((99,), ("tornado",)))
#: Every normalised weather flag name.
FLAG_NAMES = (frozenset(GHCN_WEATHER_TYPES.values()) | frozenset(PHENOMENA.values())
              | frozenset(f for v in WMO_4680.values() for f in v))
#: Weather flags that make a day wet by default: falling or frozen precipitation of any kind.
DEFAULT_WET_FLAGS = frozenset({"rain", "drizzle", "snow", "freezing_rain", "freezing_drizzle", "ice_pellets",
                               "glaze", "hail", "unknown_precipitation"})

#: The daily fields of a record, in mm, deg C and m/s.
FIELDS = ("prcp_mm", "snow_mm", "snwd_mm", "tmax_c", "tmin_c", "tavg_c", "awnd_ms")
ELEMENTS = dict(zip(("PRCP", "SNOW", "SNWD", "TMAX", "TMIN", "TAVG", "AWND"), FIELDS))
LCD_COLUMNS = {  # field: (SOD column, hourly column, how the hourly rows are aggregated)
    "prcp_mm": ("DailyPrecipitation", "HourlyPrecipitation", "sum"),
    "snow_mm": ("DailySnowfall", None, None),
    "snwd_mm": ("DailySnowDepth", None, None),
    "tmax_c": ("DailyMaximumDryBulbTemperature", "HourlyDryBulbTemperature", "max"),
    "tmin_c": ("DailyMinimumDryBulbTemperature", "HourlyDryBulbTemperature", "min"),
    "tavg_c": ("DailyAverageDryBulbTemperature", "HourlyDryBulbTemperature", "mean"),
    "awnd_ms": ("DailyAverageWindSpeed", "HourlyWindSpeed", "mean"),
}
LCD_NEEDED = ("HourlyPrecipitation", "HourlyPresentWeatherType", "DailyPrecipitation", "DailyWeather",
               "DailySnowfall", "DailySnowDepth")
DLY_WIDTH = 269
DLY_MFLAGS, DLY_QFLAGS = " BDHKLOPTW", " DGIKLMNORSTWXZ"  # GHCN-Daily readme.txt, section III
US = dict(zip(FIELDS, [lambda v: v * 25.4] * 3 + [lambda v: (v - 32.0) * 5.0 / 9.0] * 3 + [lambda v: v * 0.44704]))
TENTHS = dict(zip(FIELDS, (10.0, 1.0, 1.0, 10.0, 10.0, 10.0, 10.0)))  # divisors of the GHCN-Daily integers
UNIT_NAMES = {"us": ("in",) * 3 + ("deg F",) * 3 + ("mph",), "metric": ("mm",) * 3 + ("deg C",) * 3 + ("m/s",),
               "tenths": ("tenths of mm", "mm", "mm") + ("tenths of deg C",) * 3 + ("tenths of m/s",)}
UNIT_NAMES = {k: dict(zip(FIELDS, v)) for k, v in UNIT_NAMES.items()}
MISSING_RULES = ("error", "nearest", "dry")
#: Amounts within this of a threshold count as equal to it (far below the 0.1 mm resolution of any NOAA
#: amount; absorbs the rounding of unit conversion and summation).
EPS_MM = 1e-6

DateLike = Union[str, _dt.date, np.datetime64]
SNOWY = ("prcp_mm", "snow_mm", "snwd_mm")  # the fields that can hold a trace
Weather = Dict[str, Tuple[str, ...]]


def as_day(x) -> np.datetime64:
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
