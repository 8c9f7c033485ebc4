"""A station's weather record and the dry / wet decision: :class:`WeatherRecord`, :class:`WeatherRules`, :class:`Condition`."""
from __future__ import annotations

import dataclasses
import datetime as _dt
import numbers
from pathlib import Path
from typing import Dict, List, Optional, Tuple

import numpy as np

from ..base.constants import DRY_SLOPE_LIMIT, WET_SLOPE_LIMIT
from ..base.errors import OffroadError
from ..base.text import show
from .fields import DEFAULT_WET_FLAGS, EPS_MM, FLAG_NAMES, MAX_LOOKBACK_DAYS, MISSING_RULES, DateLike, Weather, as_day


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
                unit = "mm" if name.endswith("_mm") else "(a tangent |dz| / d)"
                raise OffroadError(f"WeatherRules.{name} = {v!r}: expected a finite number >= 0 {unit} (not bool)")
        if (isinstance(self.lookback_days, bool) or not isinstance(self.lookback_days, numbers.Integral)
                or not 1 <= self.lookback_days <= MAX_LOOKBACK_DAYS):
            raise OffroadError(f"WeatherRules.lookback_days = {self.lookback_days!r}: expected an integer from 1 to "
                               f"{MAX_LOOKBACK_DAYS} (days)")
        object.__setattr__(self, "lookback_days", int(self.lookback_days))
        wf = self.wet_flags
        try:
            flags = frozenset([wf] if isinstance(wf, str) else wf)
        except TypeError:
            flags = None
        if flags is None or not all(isinstance(f, str) for f in flags):
            raise OffroadError(f"WeatherRules.wet_flags = {wf!r}: expected a set of flag names (str)")
        unknown = sorted(flags - FLAG_NAMES)
        if unknown:
            raise OffroadError(f"WeatherRules.wet_flags = {sorted(flags)}: unknown flag(s) {unknown}; expected flag names "
                               f"of {sorted(FLAG_NAMES)}")
        object.__setattr__(self, "wet_flags", flags)
        if self.wet_slope_limit > self.dry_slope_limit:
            raise OffroadError(f"WeatherRules.wet_slope_limit = {self.wet_slope_limit!r}: expected at most "
                               f"dry_slope_limit = {self.dry_slope_limit!r} (a wet day would allow steeper slopes than a dry one)")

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
        return show(self.path.name)

    @property
    def flags(self) -> Dict[str, np.ndarray]:
        """Per flag name present in the record, a bool array aligned with ``dates``."""
        out: Dict[str, np.ndarray] = {}
        for i, w in enumerate(self.weather):
            for f in w:
                out.setdefault(f, np.zeros(len(self.dates), bool))[i] = True
        return out

    def _index(self, date) -> int:
        d = as_day(date)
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
                  "rain": (navail > 0) & (acc > EPS_MM) & (acc >= rules.rain_mm - EPS_MM),
                  "snwd": self.daily["snwd_mm"] > rules.snow_depth_mm + EPS_MM,
                  "snow": self.daily["snow_mm"] > rules.snowfall_mm + EPS_MM,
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
        if missing not in MISSING_RULES:
            raise OffroadError(f"missing must be one of {MISSING_RULES}; got {missing!r}")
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


