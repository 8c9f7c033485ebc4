"""NOAA weather ingestion and the dry / wet decision (offroad.weather).

All data are real NOAA excerpts in tests/data/weather/ (see SOURCES.md there;
their paths and the helpers are in weather_data.py); bad-input cases are written
into tmp_path from those excerpts.
"""
from __future__ import annotations

import datetime as dt
import json
import math
import os

import numpy as np
import pytest

from offroad import OffroadWarning
from offroad import DRY_SLOPE_LIMIT, WET_SLOPE_LIMIT
from offroad.weather import (Condition, WeatherDataMissing, WeatherRecord, WeatherRules,
                             load_weather)
from weather_data import DLY_2000, DLY_2005, DV, LCD, SEA, SEA_2012, SEA_LEGACY, csv_rows, csv_text, write
from weather_data import sea  # noqa: F401 (a fixture, shared with the adversarial suite)


@pytest.fixture(scope="module")
def sea_legacy():
    return load_weather(SEA_LEGACY)


@pytest.fixture(scope="module")
def sea_2012():
    return load_weather(SEA_2012)


@pytest.fixture(scope="module")
def lcd():
    return load_weather(LCD)


def _any(reasons, *words):
    return any(all(w in r for w in words) for r in reasons)


# ----------------------------------------------------------------------------- formats

@pytest.mark.parametrize("path, fmt, station, units, period", [
    (SEA, "ghcnd-cdo-csv", "USW00024233", "us (inferred", ("2015-01-01", "2015-12-31")),
    (SEA_LEGACY, "ghcnd-cdo-csv-legacy", "USW00024233", "metric tenths", ("2014-11-01", "2015-09-01")),
    (SEA_2012, "ghcnd-cdo-csv-legacy", "USW00024233", "metric tenths", ("2012-01-01", "2012-03-31")),
    (DV, "ghcnd-cdo-csv", "USC00042319", "us (inferred", ("2021-01-01", "2021-12-31")),
    (DLY_2000, "ghcnd-dly", "USC00368449", "metric tenths", ("2000-01-01", "2000-12-31")),
    (DLY_2005, "ghcnd-dly", "USC00368449", "metric tenths", ("2005-01-01", "2005-12-31")),
    (LCD, "lcd-hourly-csv", "USW00014939", "metric (inferred", ("2023-01-13", "2023-01-23")),
])
def test_formats_stations_units_and_periods(path, fmt, station, units, period):
    rec = load_weather(str(path))
    assert isinstance(rec, WeatherRecord)
    assert (rec.format, rec.station, rec.path) == (fmt, station, path)
    assert rec.units_source.startswith(units)
    assert (str(rec.start), str(rec.end)) == period
    assert rec.dates.dtype == np.dtype("datetime64[D]")
    assert np.all(np.diff(rec.dates) == np.timedelta64(1, "D"))
    assert len(rec.dates) == (rec.end - rec.start).days + 1
    for field in ("prcp_mm", "snow_mm", "snwd_mm", "tmax_c", "tmin_c", "tavg_c", "awnd_ms"):
        assert getattr(rec, field) is rec.daily[field] and rec.daily[field].shape == rec.dates.shape
    summary = rec.summary()
    json.dumps(summary)
    assert summary["format"] == fmt and summary["days"] == len(rec.dates)
    c = summary["conditions"]
    assert c["wet"] + c["dry"] + c["unknown"] == summary["days"]


def test_format_detected_from_content_not_extension(tmp_path):
    (tmp_path / "a.csv").write_bytes(DLY_2005.read_bytes())
    (tmp_path / "b.txt").write_bytes(SEA_2012.read_bytes())
    assert load_weather(tmp_path / "a.csv").format == "ghcnd-dly"
    assert load_weather(tmp_path / "b.txt").format == "ghcnd-cdo-csv-legacy"


# ----------------------------------------------------------------------------- Seattle, dry / wet

def test_seattle_current_wet_day_from_prcp(sea):
    assert sea.day("2015-03-15")["prcp_mm"] == pytest.approx(2.20 * 25.4)
    c = sea.classify("2015-03-15")
    assert isinstance(c, Condition)
    assert (c.wet, c.label, c.slope_limit, c.station) == (True, "wet", WET_SLOPE_LIMIT, "USW00024233")
    assert c.date == dt.date(2015, 3, 15) and c.window == (dt.date(2015, 3, 15),) * 2
    assert "PRCP 74.9 mm on 2015-03-15 and the 2 days before (threshold 2.5 mm)" in c.reasons
    # 2015-03-17 had only 0.03 in, but 2.20 in fell two days before: still soft ground
    c = sea.classify(dt.date(2015, 3, 17))
    assert c.wet and _any(c.reasons, "PRCP 57.7 mm on 2015-03-17")
    assert sea.classify("2015-03-18").label == "dry"  # 0.04 + 0.03 + 0.00 in = 1.8 mm


def test_seattle_summer_2015_dry_spell(sea, sea_legacy):
    for rec in (sea, sea_legacy):
        c = rec.classify(("2015-06-10", "2015-08-10"))
        assert (c.wet, c.label, c.slope_limit) == (False, "dry", DRY_SLOPE_LIMIT)
        assert c.date is None and c.window == (dt.date(2015, 6, 10), dt.date(2015, 8, 10))
        assert len([r for r in c.reasons if r.startswith("PRCP")]) == 62
        assert _any(c.reasons, "PRCP 0.0 mm on 2015-07-04", "below the threshold 2.5 mm")
    assert sea.classify(("2015-06-10", "2015-08-14")).wet  # 1.20 in on 2015-08-14


def test_seattle_legacy_wt16_rain_flag_makes_a_zero_prcp_day_wet(sea_2012):
    day = sea_2012.day("2012-03-04")
    assert day["prcp_mm"] == 0.0 and day["weather"]["rain"] == ["WT16"]
    c = sea_2012.classify("2012-03-04")
    assert c.wet and c.slope_limit == WET_SLOPE_LIMIT
    assert "rain (WT16) reported on 2012-03-04" in c.reasons
    assert _any(c.reasons, "PRCP 2.0 mm", "below the threshold")  # 0.2 + 0 + 0 cm ... not enough alone
    no_flags = sea_2012.classify("2012-03-04", rules=WeatherRules(wet_flags=frozenset()))
    assert no_flags.label == "dry" and not _any(no_flags.reasons, "WT16")


def test_seattle_legacy_snow_and_freezing_rain_2012_01_18(sea_2012):
    day = sea_2012.day("2012-01-18")
    assert (day["prcp_mm"], day["snow_mm"], day["snwd_mm"]) == (19.8, 173.0, 25.0)
    assert (day["tmax_c"], day["tmin_c"], day["awnd_ms"]) == (0.0, -2.8, 5.0)  # 0, -28, 50 tenths
    c = sea_2012.classify("2012-01-18")
    assert c.wet
    for reason in ("freezing rain (WT17) reported on 2012-01-18", "snow (WT18) reported on 2012-01-18",
                   "snow depth 25 mm on 2012-01-18 (wet above 0 mm)", "snowfall 173 mm on 2012-01-18 (wet above 0 mm)"):
        assert reason in c.reasons


def test_seattle_legacy_dry_days(sea_2012):
    for d in ("2012-01-13", "2012-02-05", "2012-03-08"):
        c = sea_2012.classify(d)
        assert (c.wet, c.slope_limit) == (False, DRY_SLOPE_LIMIT), c.reasons
        assert _any(c.reasons, "PRCP", d, "below the threshold") and _any(c.reasons, "snow depth 0 mm")


def test_legacy_and_current_seattle_layouts_agree_on_the_overlap(sea, sea_legacy):
    """2015-01-01..2015-09-01 in both. Tolerances are the sum of the two roundings:
    the current layout rounds to 0.01 in (PRCP, half a unit 0.127 mm), 0.1 in (SNOW, SNWD:
    1.27 mm), 1 deg F (0.278 C) and 0.01 mph (0.0022 m/s); the legacy one to 0.1 mm, 1 mm,
    0.1 C and 0.1 m/s (half units 0.05, 0.5, 0.05, 0.05)."""
    i0 = sea_legacy.dates.searchsorted(np.datetime64("2015-01-01"))
    n = len(sea_legacy.dates) - i0
    assert n == 244 and sea.dates[n - 1] == np.datetime64("2015-09-01")
    tol = {"prcp_mm": 0.127 + 0.05, "snow_mm": 1.27 + 0.5, "snwd_mm": 1.27 + 0.5,
           "tmax_c": 0.5 * 5 / 9 + 0.05, "tmin_c": 0.5 * 5 / 9 + 0.05, "awnd_ms": 0.005 * 0.44704 + 0.05}
    for field, t in tol.items():
        a, b = sea.daily[field][:n], sea_legacy.daily[field][i0:]
        both = np.isfinite(a) & np.isfinite(b)
        assert both.sum() >= 243, field
        np.testing.assert_allclose(a[both], b[both], rtol=0, atol=t, err_msg=field)
    # a converted value, not a coincidence of zeros: 0.38 in against 97 tenths of mm
    assert sea.day("2015-01-15")["prcp_mm"] == pytest.approx(9.652)
    assert sea_legacy.day("2015-01-15")["prcp_mm"] == pytest.approx(9.7)
    assert sea.day("2015-01-01")["tmin_c"] == pytest.approx((26 - 32) * 5 / 9)
    assert sea_legacy.day("2015-01-01")["tmin_c"] == pytest.approx(-3.2)
    # weather types both layouts carry agree except on 2015-09-01, the legacy file's last
    # and incomplete day (AWND, WDF2... and WT01 all missing there)
    for code, flag in (("WT01", "fog"), ("WT03", "thunder"), ("WT05", "hail"), ("WT08", "haze")):
        a = np.array([code in w.get(flag, ()) for w in sea.weather[:n - 1]])
        b = np.array([code in w.get(flag, ()) for w in sea_legacy.weather[i0:-1]])
        assert a.any() and np.array_equal(a, b), code
    assert "fog" in sea.weather[n - 1] and "fog" not in sea_legacy.weather[-1]
    # and so do the decisions, day by day
    for d in sea.dates[:n]:
        assert sea.classify(d).wet == sea_legacy.classify(d).wet, d


def test_death_valley_mostly_dry(tmp_path):
    rec = load_weather(DV)
    assert rec.name == "DEATH VALLEY NATIONAL PARK, CA US"
    assert rec.summary()["conditions"] == {"wet": 15, "dry": 350, "unknown": 0}
    assert rec.classify("2021-06-15").label == "dry"
    assert rec.classify(("2021-01-01", "2021-01-24")).label == "dry"
    c = rec.classify("2021-07-26")
    assert c.wet and "PRCP 15.7 mm on 2021-07-26 and the 2 days before (threshold 2.5 mm)" in c.reasons
    assert rec.day("2021-01-01")["tmax_c"] == pytest.approx((71 - 32) * 5 / 9)
    assert np.isnan(rec.awnd_ms).all() and "AWND" not in rec.columns  # no AWND column in this file
    with pytest.warns(OffroadWarning, match="that cannot be right made missing") as caught:
        metric = load_weather(DV, units="metric")  # deg F read as deg C: 71 "deg C" is beyond any record
    assert [str(w.message) for w in caught] == list(metric.warnings)
    assert any(f"{DV}: {metric.quality['out_of_bounds']['TMAX']} value(s) of TMAX that cannot be right made missing "
               "(are the units right?); the first: line 2, column TMAX: '71' deg C is above 60 deg C" in w
               for w in metric.warnings)
    assert metric.units_source == "metric (given)"
    assert metric.day("2021-07-26")["prcp_mm"] == pytest.approx(0.62)
    hot = rec.tmax_c * 9 / 5 + 32 > 60  # the days whose deg F value, read as deg C, exceeds 60
    assert metric.quality["out_of_bounds"]["TMAX"] == int(hot.sum()) > 100
    assert np.isnan(metric.tmax_c[hot]).all() and np.isfinite(metric.tmax_c[~hot & np.isfinite(rec.tmax_c)]).all()
    assert len(metric.warnings) == len(metric.quality["out_of_bounds"]) and metric.summary()["warnings"]


# ----------------------------------------------------------------------------- .dly

def _reference_dly(path, months):
    """Slow, plain reading of the .dly layout, one value at a time."""
    out = {}
    for line in path.read_text().splitlines():
        year, month, element = int(line[11:15]), int(line[15:17]), line[17:21]
        if (year, month) not in months:
            continue
        for day in range(31):
            group = line[21 + 8 * day: 29 + 8 * day]
            value, mflag, qflag = int(group[:5]), group[5], group[6]
            try:
                date = dt.date(year, month, day + 1)
            except ValueError:
                continue
            scale = 1 if element in ("SNOW", "SNWD") else 10
            ok = value != -9999 and qflag == " "
            out[(element, date)] = (value / scale if ok else math.nan, mflag == "T" and ok)
    return out


@pytest.mark.parametrize("path, months", [(DLY_2005, [(2005, m) for m in range(1, 5)]),
                                          (DLY_2000, [(2000, 4), (2000, 6)])])
def test_dly_reader_matches_a_line_by_line_reference(path, months):
    rec = load_weather(path)
    ref = _reference_dly(path, set(months))
    fields = {"PRCP": "prcp_mm", "SNOW": "snow_mm", "SNWD": "snwd_mm", "TMAX": "tmax_c", "TMIN": "tmin_c"}
    checked = 0
    for (element, date), (value, trace) in ref.items():
        if element not in fields:
            continue
        got = rec.day(date)
        v = got[fields[element]]
        assert (math.nan if v is None else v) == pytest.approx(value, nan_ok=True), (element, date)
        if element in ("PRCP", "SNOW", "SNWD"):
            assert got["trace"][fields[element]] == trace, (element, date)
        checked += 1
    assert checked == 5 * sum(30 if m in (4, 6) else 31 if m in (1, 3) else 28 for _, m in months)


def test_dly_units_tenths_to_mm_and_c():
    rec = load_weather(DLY_2000)
    # line 1: USC00368449200001TMAX   67  0  111 ... ; line 4 PRCP: 0, 0, 3, 30, 10, 0T
    day = rec.day("2000-01-01")
    assert (day["tmax_c"], day["tmin_c"]) == (6.7, -5.0)
    assert [rec.day(f"2000-01-0{k}")["prcp_mm"] for k in range(1, 7)] == [0.0, 0.0, 0.3, 3.0, 1.0, 0.0]
    assert rec.day("2000-01-06")["trace"]["prcp_mm"] and not rec.day("2000-01-05")["trace"]["prcp_mm"]
    assert rec.day("2000-01-20")["snow_mm"] == 51.0  # SNOW is whole mm
    assert rec.summary()["quality"]["presumed_zero"]["PRCP"] == 8


def test_dly_qflag_values_are_missing_and_counted():
    rec = load_weather(DLY_2005)
    lines = DLY_2005.read_text().splitlines()
    snwd_feb = next(s for s in lines if s[11:21] == "200502SNWD")
    assert snwd_feb[21:29] == "   76 I0"  # the raw value is there, flagged I (internal consistency)
    assert rec.day("2005-02-01")["snwd_mm"] is None and rec.day("2005-02-02")["snwd_mm"] is not None
    assert rec.day("2005-02-01")["snow_mm"] is None and rec.day("2005-01-31")["snwd_mm"] is None
    assert rec.quality["qflag_rejected"] == {"SNOW": 1, "SNWD": 2}


# ----------------------------------------------------------------------------- LCD

def test_lcd_daily_values_units_and_flags(lcd):
    assert lcd.units == "metric" and lcd.units_source.startswith("metric (inferred")
    assert "fractional temperatures" in lcd.units_source
    rain = lcd.day("2023-01-18")
    assert (rain["prcp_mm"], rain["snow_mm"], rain["snwd_mm"]) == (20.8, 30.0, 30.0)
    assert (rain["tmax_c"], rain["tmin_c"], rain["awnd_ms"]) == (1.1, -2.7, 5.5)
    assert {"rain", "freezing_rain", "snow", "mist"} <= set(rain["weather"])
    assert "DailyWeather FZRA" in rain["weather"]["freezing_rain"] and "+RA" in rain["weather"]["rain"]
    c = lcd.classify("2023-01-18")
    assert c.wet and _any(c.reasons, "PRCP 20.8 mm") and _any(c.reasons, "freezing rain", "FZRA")
    snow = lcd.day("2023-01-21")
    assert (snow["prcp_mm"], snow["snow_mm"], snow["snwd_mm"]) == (1.8, 13.0, 30.0)
    assert "fog" in snow["weather"] and "snow" in snow["weather"]  # FZFG is fog, not freezing rain
    assert "freezing_rain" not in snow["weather"]
    c = lcd.classify("2023-01-22")  # no precipitation, 30 mm of snow on the ground
    assert c.wet and "snow depth 30 mm on 2023-01-22 (wet above 0 mm)" in c.reasons
    c = lcd.classify("2023-01-15")
    assert c.label == "dry" and lcd.day("2023-01-15")["weather"] == {}
    assert "PRCP 0.0 mm on 2023-01-15 and the 2 days before (below the threshold 2.5 mm)" in c.reasons


def test_lcd_trace(lcd):
    day = lcd.day("2023-01-16")  # DailyPrecipitation "T", DailyWeather "BR RA"
    assert day["prcp_mm"] == 0.0 and day["trace"]["prcp_mm"]
    c = lcd.classify("2023-01-16")
    assert c.wet and _any(c.reasons, "rain", "DailyWeather RA", "2023-01-16")
    assert "trace of precipitation on 2023-01-16 (counted as 0 mm)" in c.reasons
    c = lcd.classify("2023-01-17")  # the trace does not carry over as rain
    assert c.label == "dry" and _any(c.reasons, "trace of precipitation on 2023-01-16")
    day = lcd.day("2023-01-23")  # DailySnowDepth "T"
    assert day["snwd_mm"] == 0.0 and day["trace"]["snwd_mm"]
    assert lcd.classify("2023-01-23").label == "dry"


def test_lcd_units_override(lcd):
    us = load_weather(LCD, units="us")
    assert us.units_source == "us (given)"
    assert us.day("2023-01-18")["prcp_mm"] == pytest.approx(20.8 * 25.4)
    assert us.day("2023-01-18")["tmax_c"] == pytest.approx((1.1 - 32) * 5 / 9)


def test_lcd_sod_row_summarises_its_own_calendar_day(tmp_path, lcd):
    """The SOD rows are stamped T00:00:00 of day D and summarise D, not D-1: with the SOD
    rows removed, the FM-15 hourly sums of D reproduce the SOD totals stamped D."""
    rows = csv_rows(LCD)
    col = {h: k for k, h in enumerate(rows[0])}
    sod = [r for r in rows[1:] if r[col["REPORT_TYPE"]].strip() == "SOD"]
    assert len(sod) == 11 and all(r[col["DATE"]].endswith("T00:00:00") for r in sod)
    no_sod = write(tmp_path, "no_sod.csv", csv_text([rows[0]] + [r for r in rows[1:] if r not in sod], LCD))
    hourly = load_weather(no_sod)
    assert hourly.quality["prcp_days_from_hourly"] == 11 and lcd.quality["prcp_days_from_hourly"] == 0
    assert hourly.quality["prcp_days_partial"] == 0 and hourly.quality["prcp_hourly_above_daily"] == {}
    # the SOD totals and the hourly sums agree on every day of the real excerpt: nothing is raised
    assert lcd.quality["prcp_hourly_above_daily"] == {} and not lcd.prcp_hours.any()
    assert (hourly.prcp_hours == 24).all() and np.isnan(hourly.prcp_lower_mm).all()
    for d, mm in (("2023-01-18", 20.8), ("2023-01-19", 0.5), ("2023-01-21", 1.8), ("2023-01-15", 0.0)):
        assert hourly.day(d)["prcp_mm"] == pytest.approx(mm, abs=1e-9), d  # a sum of floats, not rounded
        assert lcd.day(d)["prcp_mm"] == mm
        assert (hourly.day(d)["prcp_hours"], lcd.day(d)["prcp_hours"]) == (24, 0)
    assert "PRCP of 2023-01-18 summed from 24 of 24 hourly reports" in hourly.classify("2023-01-18").reasons
    assert not _any(lcd.classify("2023-01-18").reasons, "hourly reports")  # the SOD total
    assert hourly.day("2023-01-17")["prcp_mm"] == 0.0  # the day before the 20.8 mm: dry hours
    assert hourly.day("2023-01-19")["trace"]["prcp_mm"] is False
    # FM-16 specials repeat the accumulation: adding them would double count
    fm = [r for r in rows[1:] if r[col["DATE"]].startswith("2023-01-18") and r[col["REPORT_TYPE"]] == "FM-16"]
    assert sum(float(r[col["HourlyPrecipitation"]]) for r in fm if r[col["HourlyPrecipitation"]] not in ("", "T")) > 5
    # snowfall and snow depth exist only in the SOD rows; weather codes come from the hourly rows too
    assert hourly.day("2023-01-18")["snwd_mm"] is None and "freezing_rain" in hourly.day("2023-01-18")["weather"]
    assert hourly.day("2023-01-18")["tmax_c"] == 1.0  # hourly max, the SOD's 1.1 comes from 5-minute data
    assert hourly.classify("2023-01-18").wet and hourly.classify("2023-01-14").label == "dry"


def test_lcd_partial_day_of_hourly_reports_has_no_total(tmp_path):
    """Without an SOD row, a day whose FM-15 reports cover only some clock hours (here the file ends at 11:54 of
    2023-01-23: 12 of 24) has no daily total, only a lower bound; it is never decided dry."""
    rows = csv_rows(LCD)
    col = {h: k for k, h in enumerate(rows[0])}
    keep = [r for r in rows[1:] if r[col["REPORT_TYPE"]] != "SOD"
            and not (r[col["DATE"]].startswith("2023-01-23") and r[col["DATE"]][11:13] >= "12")]
    p = write(tmp_path, "partial.csv", csv_text([rows[0]] + keep, LCD))
    rec = load_weather(p)
    assert rec.day("2023-01-22")["prcp_mm"] == 0.0 and rec.day("2023-01-23")["prcp_mm"] is None
    assert rec.day("2023-01-23")["tmax_c"] is not None  # temperatures need only one report
    assert (rec.day("2023-01-23")["prcp_hours"], rec.day("2023-01-23")["prcp_lower_mm"]) == (12, 0.0)
    assert rec.quality["prcp_days_partial"] == 1 and rec.quality["prcp_days_from_hourly"] == 10
    note = "PRCP of 2023-01-23 summed from 12 of 24 hourly reports: 0.0 mm, a lower bound, not a total"
    with pytest.raises(WeatherDataMissing, match="2023-01-23") as e:
        rec.classify("2023-01-23")
    assert "no precipitation data on 2023-01-23 for the whole day" in str(e.value) and note in str(e.value)
    c = rec.classify("2023-01-23", missing="dry")
    assert c.label == "dry" and "no precipitation data on 2023-01-23 for the whole day: assumed dry " \
        "(missing='dry')" in c.reasons and _any(c.reasons, note)
    c = rec.classify("2023-01-23", missing="nearest")
    assert _any(c.reasons, "nearest day with data, 2023-01-22") and _any(c.reasons, note)
    assert rec.summary()["conditions"]["unknown"] == 1


@pytest.mark.parametrize("text, flags", [
    ("-SN:03 BR:1 |SN BR |SN", {"snow", "mist"}), ("-RA:02 |RA |RA", {"rain"}), ("FZFG:2 |FG |", {"fog"}),
    ("-FZRA:02 BR:1 |FZRA BR |", {"freezing_rain", "mist"}), ("||FZRA", {"freezing_rain"}),
    ("UP:09", {"unknown_precipitation"}),
    ("VCTS", set()), ("VCSH", set()), ("TSRA", {"thunder", "rain"}), ("-SHRA", {"rain"}), ("BLSN", {"blowing_snow"}),
    ("-FZDZ", {"freezing_drizzle"}), ("+PL", {"ice_pellets"}), ("GS", {"hail"}), ("RASN", {"rain", "snow"}),
    ("PE", {"ice_pellets"}), ("-IP", {"ice_pellets"}), ("SHPE", {"ice_pellets"}),  # ice pellets before 1998
])
def test_lcd_present_weather_codes(tmp_path, text, flags):
    rows = csv_rows(LCD)[:40]
    col = {h: k for k, h in enumerate(rows[0])}
    for r in rows[1:]:
        r[col["HourlyPresentWeatherType"]] = ""
        r[col["DailyWeather"]] = ""
    rows[5][col["HourlyPresentWeatherType"]] = text
    p = write(tmp_path, "codes.csv", csv_text(rows, LCD))
    assert set(load_weather(p).day("2023-01-13")["weather"]) == flags


# ----------------------------------------------------------------------------- missing data, windows

def test_date_outside_the_record(sea):
    with pytest.raises(ValueError, match=r"2016-01-01 is outside .*USW00024233 \(2015-01-01\.\.2015-12-31\)"):
        sea.classify("2016-01-01")
    with pytest.raises(ValueError, match="2014-12-31 is outside"):
        sea.classify(("2014-12-31", "2015-01-03"))
    with pytest.raises(ValueError, match="2016-02-01 is outside"):
        sea.day(np.datetime64("2016-02-01"))


def test_day_without_precipitation_data():
    rec = load_weather(DLY_2000)  # May 2000 is absent from the .dly file
    assert rec.day("2000-05-15")["prcp_mm"] is None
    with pytest.raises(WeatherDataMissing, match=r"no precipitation data on 2000-05-15 .*2000-01-01\.\.2000-12-31"):
        rec.classify("2000-05-15")
    with pytest.raises(ValueError, match="missing='nearest'"):
        rec.classify("2000-05-15", missing="error")
    c = rec.classify("2000-05-15", missing="dry")
    assert c.label == "dry" and "no precipitation data on 2000-05-15: assumed dry (missing='dry')" in c.reasons
    c = rec.classify("2000-05-15", missing="nearest")
    assert c.label == "dry" and _any(c.reasons, "nearest day with data, 2000-04-30", "15 day(s) earlier")
    c = rec.classify("2000-05-16", missing="nearest")  # 16 days from 04-30 and from 06-01: the earlier
    assert _any(c.reasons, "nearest day with data, 2000-04-30")
    c = rec.classify("2000-05-31", missing="nearest")
    assert _any(c.reasons, "nearest day with data, 2000-06-01", "1 day(s) later")
    assert rec.summary()["conditions"]["unknown"] == 31
    # partial lookback: 2000-06-01 has data, 05-30 and 05-31 do not
    c = rec.classify("2000-06-01")
    assert c.label == "dry" and "no precipitation data on 2000-05-30, 2000-05-31 (lookback uses 1 of 3 days)" in c.reasons
    with pytest.raises(ValueError, match="missing must be one of"):
        rec.classify("2000-06-01", missing="ignore")


def test_partial_lookback_at_the_record_start(lcd):
    c = lcd.classify("2023-01-13")
    assert c.label == "dry" and _any(c.reasons, "2 day(s) before the record starts (2023-01-13)")


def test_window_classification(sea_2012):
    dry = sea_2012.classify(("2012-02-04", "2012-02-06"))
    assert dry.label == "dry" and dry.window == (dt.date(2012, 2, 4), dt.date(2012, 2, 6))
    assert len([r for r in dry.reasons if r.startswith("PRCP")]) == 3
    wet = sea_2012.classify([dt.date(2012, 2, 4), np.datetime64("2012-02-07")])
    assert wet.wet and wet.slope_limit == WET_SLOPE_LIMIT
    assert wet.reasons[0] == "rain (WT16) reported on 2012-02-07"
    d = wet.to_dict()
    assert json.loads(json.dumps(d)) == d
    assert d["label"] == "wet" and d["window"] == ["2012-02-04", "2012-02-07"] and d["date"] is None
    with pytest.raises(ValueError, match="after its end"):
        sea_2012.classify(("2012-02-07", "2012-02-04"))
    with pytest.raises(ValueError, match=r"\(start, end\) pair"):
        sea_2012.classify(("2012-02-04", "2012-02-05", "2012-02-06"))


def test_window_with_missing_days():
    rec = load_weather(DLY_2000)
    with pytest.raises(WeatherDataMissing, match="2000-05-01"):
        rec.classify(("2000-04-28", "2000-05-03"))
    c = rec.classify(("2000-04-28", "2000-05-03"), missing="dry")
    assert c.label == "dry" and sum("assumed dry" in r for r in c.reasons) == 3
    # a wet day makes the window wet whatever the missing days
    c = rec.classify(("2000-05-25", "2000-06-03"))  # 3.8 mm on 06-03
    assert c.wet and "PRCP 3.8 mm on 2000-06-03 and the 2 days before (threshold 2.5 mm)" in c.reasons
    assert _any(c.reasons, "no precipitation data on 2000-05-25, ", "2000-05-31 (not needed: the window is wet)")


@pytest.mark.parametrize("date", ["2012-01-18", dt.date(2012, 1, 18), dt.datetime(2012, 1, 18, 15, 30),
                                  np.datetime64("2012-01-18"), np.datetime64("2012-01-18T23:00")])
def test_date_types(sea_2012, date):
    assert sea_2012.classify(date).date == dt.date(2012, 1, 18)


@pytest.mark.parametrize("date", ["2012/01/18", "18-01-2012", "2012-02-30", 20120118, None])
def test_bad_dates(sea_2012, date):
    with pytest.raises(ValueError, match="date must be"):
        sea_2012.classify(date)


# ----------------------------------------------------------------------------- rules

def test_rules_configurable(sea, sea_2012):
    assert sea.classify("2015-03-15").wet
    c = sea.classify("2015-03-15", rules=WeatherRules(rain_mm=80))
    assert c.label == "dry" and "PRCP 74.9 mm on 2015-03-15 and the 2 days before (below the threshold 80 mm)" in c.reasons
    one_day = WeatherRules(lookback_days=1)
    assert sea.classify("2015-03-17").wet and not sea.classify("2015-03-17", rules=one_day).wet
    assert "PRCP 0.8 mm on 2015-03-17 (below the threshold 2.5 mm)" in sea.classify("2015-03-17", rules=one_day).reasons
    deep = WeatherRules(snow_depth_mm=100, snowfall_mm=200, wet_flags=frozenset({"freezing_rain"}))
    c = sea_2012.classify("2012-01-18", rules=deep)
    assert c.wet and not _any(c.reasons, "snow depth") and _any(c.reasons, "WT17")
    own = WeatherRules(dry_slope_limit=0.2, wet_slope_limit=0.01)
    assert sea.classify("2015-03-15", rules=own).slope_limit == 0.01
    assert sea.classify("2015-07-04", rules=own).slope_limit == 0.2
    assert sea.classify("2015-07-04").to_dict()["rules"]["rain_mm"] == 2.5


@pytest.mark.parametrize("kwargs, match", [({"rain_mm": -1}, "rain_mm"), ({"lookback_days": 0}, "lookback_days"),
                                           ({"lookback_days": 2.5}, "lookback_days"),
                                           ({"wet_flags": frozenset({"rian"})}, "unknown flag"),
                                           ({"wet_slope_limit": math.nan}, "wet_slope_limit"),
                                           ({"lookback_days": 367}, "lookback_days = 367: expected an integer from 1 to 366"),
                                           ({"wet_flags": None}, "wet_flags = None: expected a set of flag names"),
                                           ({"wet_slope_limit": 0.2}, "a wet day would allow steeper slopes")])
def test_bad_rules(kwargs, match):
    with pytest.raises(ValueError, match=match):
        WeatherRules(**kwargs)


# ----------------------------------------------------------------------------- bad input

def test_missing_and_empty_files(tmp_path):
    with pytest.raises(ValueError, match="nowhere.csv: weather file not found"):
        load_weather(tmp_path / "nowhere.csv")
    with pytest.raises(ValueError, match=r"not a regular file \(a directory\)"):
        load_weather(tmp_path)
    os.mkfifo(tmp_path / "pipe.csv")  # reading it would wait for a writer
    with pytest.raises(ValueError, match=r"pipe\.csv: not a regular file \(a FIFO \(named pipe\)\)"):
        load_weather(tmp_path / "pipe.csv")
    with pytest.raises(ValueError, match="empty"):
        load_weather(write(tmp_path, "empty.csv", ""))
    with pytest.raises(ValueError, match="header but no data rows"):
        load_weather(write(tmp_path, "header.csv", SEA.read_text().splitlines()[0] + "\n"))


def test_truncated_files(tmp_path):
    text = SEA.read_text()
    cut = text[: text.index('"2015-02-01"') + 30]
    with pytest.raises(ValueError, match=r"cut\.csv, line 33: .* fields where the header has 15 \(truncated"):
        load_weather(write(tmp_path, "cut.csv", cut))
    text = DLY_2005.read_text()
    with pytest.raises(ValueError, match=r"cut\.dly, line 5: 100 characters, .* 269 \(truncated"):
        load_weather(write(tmp_path, "cut.dly", text[: 4 * 270 + 100]))


def test_csv_without_the_needed_columns(tmp_path):
    rows = csv_rows(DV)
    keep = [rows[0].index(c) for c in ("STATION", "NAME", "DATE", "TMAX", "TMIN")]
    p = write(tmp_path, "temps_only.csv", csv_text([[r[k] for k in keep] for r in rows], DV))
    with pytest.raises(ValueError, match=r"temps_only\.csv: none of the needed columns: expected PRCP or .*WT01"):
        load_weather(p)
    lcd_rows = csv_rows(LCD)
    keep = [k for k, h in enumerate(lcd_rows[0]) if not (h.startswith("Daily") or h.startswith("HourlyPre"))]
    p = write(tmp_path, "lcd.csv", csv_text([[r[k] for k in keep] for r in lcd_rows[:50]], LCD))
    with pytest.raises(ValueError, match=r"lcd\.csv: none of the needed columns: .*HourlyPrecipitation"):
        load_weather(p)


def test_no_date_column(tmp_path):
    text = SEA.read_text().replace('"DATE"', '"DAY"', 1)
    with pytest.raises(ValueError, match="no DATE column"):
        load_weather(write(tmp_path, "nodate.csv", text))


def test_garbage_values(tmp_path):
    lines = SEA.read_text().splitlines(True)
    lines[4] = lines[4].replace('"0.40"', '"abc"', 1)  # 2015-01-04, PRCP
    with pytest.raises(ValueError, match=r"garbage\.csv, line 5, column PRCP: cannot read 'abc' as a number"):
        load_weather(write(tmp_path, "garbage.csv", "".join(lines)))
    lines = SEA.read_text().splitlines(True)
    lines[7] = lines[7].replace('"2015-01-07"', '"2015-13-07"')
    with pytest.raises(ValueError, match=r"line 8, column DATE: cannot read '2015-13-07' as a date"):
        load_weather(write(tmp_path, "baddate.csv", "".join(lines)))
    lines = SEA.read_text().splitlines(True)
    lines[3] = lines[3].replace('"    1"', '"    7"', 1)
    with pytest.raises(ValueError, match=r"line 4, column WT01: '    7'"):
        load_weather(write(tmp_path, "badwt.csv", "".join(lines)))
    lines = SEA_2012.read_text().splitlines(True)
    lines[2] = lines[2].replace(",109,", ",10.9,", 1)
    with pytest.raises(ValueError, match=r"line 3, column PRCP: '10.9' is not an integer"):
        load_weather(write(tmp_path, "legacy.csv", "".join(lines)))
    lines = DLY_2005.read_text().splitlines(True)
    lines[3] = lines[3][:29] + "  x12" + lines[3][34:]
    with pytest.raises(ValueError, match=r"bad\.dly, line 4, VALUE, day 2: cannot read '  x12'"):
        load_weather(write(tmp_path, "bad.dly", "".join(lines)))


def test_unknown_format_and_units(tmp_path):
    with pytest.raises(ValueError, match="unknown weather file format"):
        load_weather(write(tmp_path, "notes.txt", "hello, world\n1,2\n"))
    with pytest.raises(ValueError, match="unknown weather file format: not UTF-8"):
        p = tmp_path / "binary.dat"
        p.write_bytes(b"\xff\xfe\x00\x01garbage")
        load_weather(p)
    with pytest.raises(ValueError, match="units must be"):
        load_weather(SEA, units="imperial")
    with pytest.raises(ValueError, match="units='us' does not apply"):
        load_weather(DLY_2000, units="us")


def test_more_than_one_station_is_refused(tmp_path):
    lines = SEA_2012.read_text().splitlines(True)
    lines[5] = lines[5].replace("GHCND:USW00024233", "GHCND:USW00024234")
    with pytest.raises(ValueError, match="more than one station in one file .*USW00024234"):
        load_weather(write(tmp_path, "two.csv", "".join(lines)))
    lines[5] = lines[5].replace("GHCND:USW00024234", "")  # a blank cell: named, not listed as a station
    with pytest.raises(ValueError, match=r"blank\.csv, line 6, column STATION: blank, where the other rows name the "
                                         "station GHCND:USW00024233; expected the station on every row"):
        load_weather(write(tmp_path, "blank.csv", "".join(lines)))


def test_header_repeated_and_old_lcd_layout(tmp_path):
    lines = SEA.read_text().splitlines(True)
    with pytest.raises(ValueError, match=r"twice\.csv, line 101: the header repeats \(first on line 1\): two files "
                                         "concatenated"):
        load_weather(write(tmp_path, "twice.csv", "".join(lines[:100] + lines[:1] + lines[100:])))
    lcd = LCD.read_text().splitlines(True)  # another file's header (other columns) after the rows
    with pytest.raises(ValueError, match=r"line 41: the header repeats"):
        load_weather(write(tmp_path, "two.csv", "".join(lcd[:40] + lines[:1] + lcd[40:])))
    # the LCD layout of before 2019 (NOAA's own REPORTTPYE spelling): not taken for a misspelt current one
    rows = csv_rows(LCD)
    old = {"REPORT_TYPE": "REPORTTPYE", "DailySnowfall": "DAILYSnowfall", "DailyPrecipitation": "DAILYPrecip",
           "HourlyPrecipitation": "HOURLYPrecip"}
    rows[0] = [old.get(h, h) for h in rows[0]]
    with pytest.raises(ValueError, match=r"old\.csv, line 1: an LCD CSV in the layout NCEI wrote before 2019 .*"
                                         "REPORTTPYE.*not supported"):
        load_weather(write(tmp_path, "old.csv", csv_text(rows[:30], LCD)))


def test_duplicate_date_is_refused(tmp_path):
    lines = SEA.read_text().splitlines(True)
    with pytest.raises(ValueError, match=r"date 2015-01-03 appears twice \(line 5\)"):
        load_weather(write(tmp_path, "dup.csv", "".join(lines[:4] + lines[3:10])))


def test_cdo_attributes_columns(tmp_path):
    """CDO 'include data flags' exports add <ELEMENT>_ATTRIBUTES = "mflag,qflag,sflag,time"."""
    rows = csv_rows(DV)[:6]
    k = rows[0].index("PRCP") + 1
    attrs = ["PRCP_ATTRIBUTES", ",,7,0800", "T,,7,0800", ",X,7,0800", ",,7,0800", ",,7,0800"]
    for r, a in zip(rows, attrs):
        r.insert(k, a)
    p = write(tmp_path, "attrs.csv", csv_text(rows, DV))
    rec = load_weather(p)
    assert rec.day("2021-01-02")["trace"]["prcp_mm"] and rec.day("2021-01-02")["prcp_mm"] == 0.0
    assert rec.day("2021-01-03")["prcp_mm"] is None and rec.quality["qflag_rejected"] == {"PRCP": 1}
    assert not rec.day("2021-01-01")["trace"]["prcp_mm"]


def test_rules_take_numpy_numbers():
    import numpy as np

    rules = WeatherRules(rain_mm=np.float64(5.0), lookback_days=np.int64(2))
    assert rules.rain_mm == 5.0 and rules.lookback_days == 2
