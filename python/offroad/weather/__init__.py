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
  ``BOUNDS`` in the source for each record and margin); weather types must be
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
from .fields import (DEFAULT_WET_FLAGS, EARLIEST_DATE, FIELDS, FLAG_NAMES, GHCN_WEATHER_TYPES, MAX_HOURLY_PRCP_MM,
                     MAX_LOOKBACK_DAYS, MAX_PRCP_MM, MAX_SNOW_MM, MAX_SNWD_MM, MAX_WIND_MS)
from .readers import load_weather
from .record import Condition, WeatherDataMissing, WeatherRecord, WeatherRules

__all__ = ["DEFAULT_WET_FLAGS", "EARLIEST_DATE", "FIELDS", "FLAG_NAMES", "GHCN_WEATHER_TYPES", "MAX_HOURLY_PRCP_MM",
           "MAX_LOOKBACK_DAYS", "MAX_PRCP_MM", "MAX_SNOW_MM", "MAX_SNWD_MM", "MAX_WIND_MS", "Condition",
           "WeatherDataMissing", "WeatherRecord", "WeatherRules", "load_weather"]
