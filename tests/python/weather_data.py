"""Shared pieces of the weather suites (test_weather.py, test_adversarial_weather.py).

The real NOAA excerpts in ``tests/data/weather`` (see SOURCES.md there), the fixture
loading the Seattle 2015 file, and helpers that write edited copies into ``tmp_path``.
"""
from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import List, Union

import pytest

from offroad.weather import load_weather

DATA = Path(__file__).resolve().parent.parent / "data" / "weather"
SEA = DATA / "ghcnd_cdo_USW00024233_2015.csv"
SEA_LEGACY = DATA / "ghcnd_cdo_legacy_USW00024233_2014-11_2015-09.csv"
SEA_2012 = DATA / "ghcnd_cdo_legacy_USW00024233_2012-01_2012-03.csv"
DV = DATA / "ghcnd_cdo_USC00042319_2021.csv"
DLY_2000 = DATA / "USC00368449_2000.dly"
DLY_2005 = DATA / "USC00368449_2005.dly"
LCD = DATA / "lcd_USW00014939_2023-01-13_2023-01-23.csv"
REAL = {"cdo": SEA, "cdo-dv": DV, "legacy": SEA_LEGACY, "legacy-2012": SEA_2012, "dly-2000": DLY_2000,
        "dly-2005": DLY_2005, "lcd": LCD}

#: Amounts within this of a threshold count as equal to it: the tolerance WeatherRules documents ("within
#: 1e-6 mm"), stated here, not read from the module, so that a test notices if the module's changes.
EPS_MM = 1e-6


@pytest.fixture(scope="module")
def sea():
    return load_weather(SEA)


def csv_rows(path) -> List[List[str]]:
    """The rows of a CSV file, as ``csv.reader`` gives them."""
    with open(path, newline="") as f:
        return list(csv.reader(f))


def csv_text(rows, like: Path) -> str:
    """``rows`` as CSV text quoted as the real file ``like`` is (every field in the current CDO layout)."""
    out = io.StringIO()
    quoting = csv.QUOTE_ALL if like in (SEA, DV) else csv.QUOTE_MINIMAL
    csv.writer(out, quoting=quoting, lineterminator="\n").writerows(rows)
    return out.getvalue()


def write(tmp_path: Path, name: str, data: Union[str, bytes]) -> Path:
    """``data`` (text is written as UTF-8, line ends as given) into ``tmp_path / name``."""
    p = tmp_path / name
    p.write_bytes(data if isinstance(data, bytes) else data.encode())
    return p
