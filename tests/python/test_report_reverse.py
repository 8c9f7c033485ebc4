"""The reversals of a drive in the report: their number, the length driven in reverse, one line per cusp."""
from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pytest

import offroad
from offroad.output.report import Report, reversal_lines

from report_checks import EVIL, Page, check_page  # noqa: E402


@pytest.fixture(scope="module")
def forward():
    """The demo drive, made all forward (whatever the drive did: the report's rule is what is tested)."""
    r = offroad.replanning.demo_scenario().drive()
    return dataclasses.replace(r, direction=np.ones(len(r.path_xy), dtype=np.int8), cusps=[])


def with_reverse(r, reason="the corridor ahead is a dead end"):
    n = len(r.path_xy)
    k0, k1 = n // 4, n // 4 + 60
    d = np.ones(n, dtype=np.int8)
    d[k0:k1 + 1] = -1
    x, y = r.path_xy[k0 - 1]
    cusps = [{"t": float(r.t[k0 - 1]), "x": float(x), "y": float(y), "heading": math.radians(135.0),
              "from": "forward", "event": 2, "reason": reason},
             {"t": float(r.t[k1]), "x": float(r.path_xy[k1, 0]), "y": float(r.path_xy[k1, 1]), "heading": -0.25,
              "from": "reverse", "event": 3, "reason": "backed out far enough to turn"}]
    return dataclasses.replace(r, direction=d, cusps=cusps)


def test_the_reversals_and_each_cusp_are_reported(forward, tmp_path):
    r = with_reverse(forward)
    assert r.reversals == 2 and r.reverse_length_m > 1.0
    rep = Report("drive")
    rep.reversals(r)
    text = rep.html()
    page = check_page(text, tmp_path)
    sentence = next(p for p in page.paragraphs if p.startswith("Reversals"))
    assert "Reversals: 2 " in sentence
    assert f"{r.reverse_length_m:.1f}\u00a0m driven in reverse" in sentence
    items = re.findall(r"<li>(.*?)</li>", text)
    assert len(items) == 2
    c = r.cusps[0]
    first = items[0].replace("\u00a0", " ")
    assert first.startswith(f"Cusp 1 at t = {c['t']:.2f} s, (x, y) = ({c['x']:.2f}, {c['y']:.2f}) m")
    assert "heading 135.0 deg" in first and "forward to reverse" in first and "plan #2" in first
    assert first.endswith("reason: the corridor ahead is a dead end")
    second = items[1].replace("\u00a0", " ")
    assert second.startswith(f"Cusp 2 at t = {r.cusps[1]['t']:.2f} s") and "reverse to forward" in second
    assert "backed out far enough to turn" in second
    # the same from the plain-text helper
    s, lines = reversal_lines(r)
    assert s.startswith("Reversals: 2") and len(lines) == 2 and lines[0].startswith("Cusp 1 at t = ")


def test_the_reasons_are_escaped(forward, tmp_path):
    r = with_reverse(forward, reason=EVIL)
    rep = Report("drive")
    rep.reversals(r)
    text = rep.html()
    assert "<script>" not in text and "<img src=x" not in text
    assert "&lt;script&gt;alert(&quot;x&quot;)&lt;/script&gt;" in text
    check_page(text, tmp_path)


def test_a_drive_without_reverse_says_so(forward, tmp_path):
    assert forward.reversals == 0 and forward.reverse_length_m == 0.0
    rep = Report("drive")
    rep.reversals(forward)
    text = rep.html()
    page = check_page(text, tmp_path)
    assert [p for p in page.paragraphs if p.startswith("Reversals")] == \
        ["Reversals: none, the car drove forward all the way."]
    assert "<li>" not in text and "Cusp" not in text


def test_cusp_fields_missing_or_odd_read_as_na(forward):
    r = dataclasses.replace(forward, direction=np.ones(len(forward.path_xy), np.int8),
                            cusps=[{"t": float("nan"), "x": 1.0, "y": 2.0, "from": "reverse"}])
    s, lines = reversal_lines(r)
    assert s.startswith("Reversals: 1")
    assert lines == ["Cusp 1 at t = N/A s, (x, y) = (1.00, 2.00) m: reverse to forward"]
    page = Page(Report("x").html())
    assert page.paragraphs == []


def test_odd_cusp_fields_never_raise_but_a_cusp_that_is_no_dict_does(forward):
    odd = [{"t": 10 ** 400, "x": "east", "y": 2.0, "heading": "north", "from": None, "event": None},
           {"t": 1.0, "x": 0.0, "y": 0.0, "heading": 10 ** 400, "from": "reverse"}]
    s, lines = reversal_lines(dataclasses.replace(forward, cusps=odd))
    assert lines == ["Cusp 1 at t = N/A s, (x, y) = (N/A, 2.00) m, heading N/A deg: change of direction",
                     "Cusp 2 at t = 1.00 s, (x, y) = (0.00, 0.00) m, heading N/A deg: reverse to forward"]
    with pytest.raises(ValueError, match=r"result.cusps\[0\] must be a dict"):
        reversal_lines(dataclasses.replace(forward, cusps=[(1.0, 2.0, 3.0)]))


def test_control_characters_in_a_reason_are_shown_not_written(forward, tmp_path):
    rep = Report("drive\x07")
    rep.reversals(with_reverse(forward, reason="stuck\x00 in\x1b[31m mud\nand\tsand"))
    text = rep.html()
    assert not re.search(r"[\x00-\x08\x0b\x0c\x0e-\x1f\x7f]", text)
    assert "stuck\\x00 in\\x1b[31m mud\nand\tsand" in text and "<title>drive\\x07</title>" in text
    check_page(text, tmp_path)
