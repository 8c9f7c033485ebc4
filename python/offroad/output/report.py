"""One self-contained HTML report: text, tables and the PNG figures embedded as data URIs.

The page reads on a wide screen and on a phone: a viewport tag, figures that
shrink to the width, tables that scroll sideways in their own box instead of
being cut, numeric columns right-aligned and text columns left-aligned (decided
from the content), dates and numbers with their units kept on one line, and
numbers written for people (a number in the text with more than four decimals
is rounded; the files keep the full values).
"""
from __future__ import annotations

import base64
import decimal
import html
import math
import numbers
import os
import re
from pathlib import Path
from typing import Iterable, List, Mapping, Optional, Sequence, Tuple
from urllib.parse import quote

import numpy as np

from ..base.text import show

__all__ = ["Report", "human_text", "reversal_lines"]

_CSS = """
*, *::before, *::after { box-sizing: border-box; }
html { -webkit-text-size-adjust: 100%; text-size-adjust: 100%; }
body { font-family: -apple-system, "Segoe UI", Helvetica, Arial, sans-serif; margin: 2em auto; max-width: 1100px;
       color: #222; line-height: 1.5; padding: 0 1em; overflow-wrap: break-word; }
h1 { border-bottom: 2px solid #444; padding-bottom: .2em; font-size: clamp(1.45em, 4.5vw, 2em); line-height: 1.25; }
h2 { margin-top: 2em; border-bottom: 1px solid #bbb; font-size: clamp(1.2em, 3.6vw, 1.5em); line-height: 1.3; }
.table-wrap { overflow-x: auto; -webkit-overflow-scrolling: touch; margin: 1em 0; max-width: 100%; }
table { border-collapse: collapse; font-size: 0.92em; }
caption { text-align: left; font-size: .9em; color: #444; padding-bottom: .3em; }
th, td { border: 1px solid #bbb; padding: .25em .6em; vertical-align: top; }
th { background: #eee; }
.num { text-align: right; white-space: nowrap; font-variant-numeric: tabular-nums; }
.txt { text-align: left; }
.long { min-width: 16em; }
.nw { white-space: nowrap; }
figure { margin: 1.2em 0; }
figure img { display: block; max-width: 100%; height: auto; border: 1px solid #ddd; }
figcaption { font-size: .9em; color: #444; margin-top: .3em; }
code { background: #f3f3f3; padding: 0 .2em; }
.files { padding-left: 1.2em; columns: 20em; column-gap: 2.5em; }
.files li { font-family: ui-monospace, Menlo, Consolas, monospace; font-size: .9em; overflow-wrap: anywhere; }
.note { color: #555; font-size: .92em; }
.figure-note { color: #444; background: #f6f6f6; border-left: 4px solid #bbb; padding: .5em .8em; margin: 1.2em 0; }
@media (max-width: 600px) { body { margin: 1em auto; padding: 0 .7em; } table { font-size: .85em; } }
"""

# a number with more than four decimals, not part of a longer token (a version, a date)
_LONG_DECIMAL = re.compile(r"(?<![\w.])([-+]?)(\d+)\.(\d{5,})(?![\w.])")
_DATE = re.compile(r"\b\d{4}-\d{2}-\d{2}\b")
# a number and the unit after it (or 'tan' before it) stay on one line
_UNIT = re.compile(r"(?<=\d) (?=(?:m|km|s|ms|h|deg|mm|cm|m/s|rad/s|N|Hz|%|cells?|pieces?)\b)")
_TAN = re.compile(r"\btan (?=\d)")
_NUMERIC = re.compile(r"^[-+\u2212]?(\d[\d\u2009,]*(\.\d*)?|\.\d+)([eE][-+]?\d+)?( ?%)?$")
_EMPTY = ("", "N/A", "-", "\u2014", "inf", "nan")


def _round(m: "re.Match") -> str:
    """A number of ``_LONG_DECIMAL`` for people: four significant digits (at least two decimals) from 1 up, three under 1.

    Rounded in decimal from the digits as written (half up), so that the sign,
    and the integer part of a number too long for a float, stay as they are.
    """
    sign, whole, frac = m.groups()
    x = decimal.Decimal(f"{whole}.{frac}")
    if x == 0:
        return f"{sign}0"
    digits = len(whole.lstrip("0"))
    decimals = max(2, 4 - digits) if digits else 2 - x.adjusted()  # adjusted(): the place of the first digit
    with decimal.localcontext() as ctx:
        ctx.prec = len(whole) + len(frac) + 2
        return f"{sign}{x.quantize(decimal.Decimal(1).scaleb(-decimals), rounding=decimal.ROUND_HALF_UP):f}"


def human_text(text: str) -> str:
    """``text`` with every number of more than four decimals rounded (``0.04838332158`` -> ``0.0484``, ``26.24409731`` -> ``26.24``).

    The sign is kept as written (``+1.234567`` -> ``+1.235``) and the integer
    part is never rounded, however long (a 400-digit number stays 400 digits).
    """
    return _LONG_DECIMAL.sub(_round, str(text))


#: Control characters HTML does not allow in text (tab, line feed and carriage return are whitespace there).
_CONTROL = re.compile(r"[\x00-\x08\x0b\x0c\x0e-\x1f\x7f]")


def _utf8(text: str) -> str:
    """``text`` that can be written as UTF-8 into HTML: the bytes of a name that is not UTF-8 (surrogate escapes)
    and the control characters HTML forbids (NUL, BEL, ...) as \\xNN."""
    try:
        text = text.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")
    except UnicodeEncodeError:  # a lone surrogate that is no escaped byte
        text = text.encode("utf-8", "backslashreplace").decode("utf-8")
    return _CONTROL.sub(lambda m: f"\\x{ord(m.group()):02x}", text)


def _inline(text: str) -> str:
    """Escaped HTML of a run of text: numbers rounded, dates and number-unit pairs kept on one line."""
    out = html.escape(_utf8(human_text(text)))
    out = _DATE.sub(lambda m: f'<span class="nw">{m.group(0)}</span>', out)
    out = _UNIT.sub("\u00a0", out)
    return _TAN.sub("tan\u00a0", out)


def _fmt(v) -> str:
    """A table cell's value as text."""
    if v is None:
        return "N/A"
    if isinstance(v, (bool, np.bool_)):
        return "yes" if v else "no"
    if isinstance(v, numbers.Integral):
        return str(int(v))
    if isinstance(v, numbers.Real):
        x = float(v)
        if math.isnan(x):
            return "N/A"
        if math.isinf(x):
            return "\u221e" if x > 0 else "-\u221e"
        return f"{x:.2f}" if abs(x) >= 0.01 or x == 0 else f"{x:.3g}"
    return str(v)


def _is_number(v, text: str) -> bool:
    if isinstance(v, (bool, np.bool_)):
        return False
    if isinstance(v, numbers.Real):
        return True
    return bool(_NUMERIC.match(text.strip()))


def _column_kinds(rows: Sequence[Sequence], texts: List[List[str]], ncols: int) -> List[str]:
    """'num' for a column whose filled cells are all numbers, else 'txt' (with 'long' for long text)."""
    kinds = []
    for j in range(ncols):
        filled = [(row[j] if j < len(row) else None, t[j]) for row, t in zip(rows, texts)
                  if j < len(t) and t[j].strip() not in _EMPTY]
        if filled and all(_is_number(v, t) for v, t in filled):
            kinds.append("num")
        else:
            longest = max((len(t) for _, t in filled), default=0)
            kinds.append("txt long" if longest > 40 else "txt")
    return kinds


def _quote(rel: str) -> str:
    """A relative path as a URL path: its bytes percent-encoded (a name that is not UTF-8 too), '/' between parts."""
    return quote(os.fsencode(Path(rel).as_posix()))


def _num(v, fmt: str, scale: float = 1.0) -> str:
    """``v`` times ``scale`` formatted, or N/A for anything that is not a finite number."""
    try:
        x = float(v) * scale
    except (TypeError, ValueError, OverflowError):  # OverflowError: an int beyond float
        return "N/A"
    return format(x, fmt) if math.isfinite(x) else "N/A"


def reversal_lines(result) -> Tuple[str, List[str]]:
    """The reversals of a drive (:class:`offroad.DriveResult`) in words: (a sentence, one line per cusp).

    The sentence gives the number of reversals (``result.reversals``) and the
    length driven in reverse (``result.reverse_length_m``); each line a cusp
    of ``result.cusps``: its time, place, the car's heading, the change of
    direction, the plan it belongs to and the reason. Plain text: the
    :class:`Report` escapes it (see :meth:`Report.reversals`).
    """
    cusps = list(getattr(result, "cusps", None) or [])
    n = int(getattr(result, "reversals", len(cusps)))
    length = getattr(result, "reverse_length_m", 0.0) or 0.0
    if n == 0 and length == 0.0:
        sentence = "Reversals: none, the car drove forward all the way."
    else:
        sentence = (f"Reversals: {n} (a cusp is where the car came to rest and changed direction); "
                    f"{_num(length, '.1f')} m driven in reverse.")
    lines = []
    for k, c in enumerate(cusps, 1):
        if not isinstance(c, Mapping):
            raise ValueError(f"result.cusps[{k - 1}] must be a dict of the cusp's t, x, y, ..., got {c!r}"[:300])
        before = str(c.get("from") or "")
        after = {"forward": "reverse", "reverse": "forward"}.get(before, "")
        change = f"{before} to {after}" if after else (before or "change of direction")
        heading = c.get("heading")
        head = f", heading {_num(heading, '.1f', 180.0 / math.pi)} deg" if heading is not None else ""
        event = c.get("event")
        plan = f", plan #{event}" if event is not None else ""
        reason = str(c.get("reason", "") or "").strip()
        lines.append(f"Cusp {k} at t = {_num(c.get('t'), '.2f')} s, (x, y) = ({_num(c.get('x'), '.2f')}, "
                     f"{_num(c.get('y'), '.2f')}) m{head}: {change}{plan}" + (f"; reason: {reason}" if reason else ""))
    return sentence, lines


class Report:
    """Builds the report section by section; :meth:`html` gives the page.

    Parameters
    ----------
    title, intro : str
    base : path, optional
        The folder the report will be written to: figure captions then link to
        their PNG (a figure outside it is shown, not linked), and :meth:`files`
        refuses a name that resolves outside it.
    """

    def __init__(self, title: str, intro: str = "", *, base=None):
        self.title = title
        self.base = Path(base) if base is not None else None
        self.parts: List[str] = [f"<h1>{_inline(title)}</h1>"]
        if intro:
            self.paragraph(intro)

    def heading(self, text: str) -> None:
        self.parts.append(f"<h2>{_inline(text)}</h2>")

    def paragraph(self, text: str, css: str = "") -> None:
        cls = f' class="{html.escape(css)}"' if css else ""
        self.parts.append(f"<p{cls}>{_inline(text)}</p>")

    def note(self, text: str) -> None:
        """One line in place of a figure that would show nothing (an obstacle map without obstacles, ...)."""
        self.parts.append(f'<p class="figure-note">{_inline(text)}</p>')

    def bullets(self, items: Sequence[str]) -> None:
        self.parts.append("<ul>" + "".join(f"<li>{_inline(i)}</li>" for i in items) + "</ul>")

    def reversals(self, result) -> None:
        """A drive's reversals, for its replanning section: a paragraph, a list of the cusps (:func:`reversal_lines`)."""
        sentence, lines = reversal_lines(result)
        self.paragraph(sentence)
        if lines:
            self.bullets(lines)

    def table(self, header: Sequence[str], rows: Sequence[Sequence], caption: Optional[str] = None) -> None:
        """A table in a box that scrolls sideways when it is wider than the page.

        Cells: None and NaN print as N/A, floats with two decimals (three
        significant digits under 0.01), text with long numbers rounded. A column
        whose filled cells are all numbers is right-aligned, any other left-aligned.
        """
        texts = [[_fmt(v) for v in row] for row in rows]
        ncols = max([len(header)] + [len(r) for r in rows])
        kinds = _column_kinds(rows, texts, ncols)
        out = ['<div class="table-wrap"><table>']
        if caption:
            out.append(f"<caption>{_inline(caption)}</caption>")
        out.append("<thead><tr>" + "".join(f'<th class="{kinds[j].split()[0]}">{_inline(str(h))}</th>'
                                           for j, h in enumerate(header)) + "</tr></thead><tbody>")
        for t in texts:
            out.append("<tr>" + "".join(f'<td class="{kinds[j]}">{_inline(c)}</td>' for j, c in enumerate(t)) + "</tr>")
        out.append("</tbody></table></div>")
        self.parts.append("".join(out))

    def _href(self, path) -> Optional[str]:
        """The link from the report (in ``base``) to ``path``; None without a base or for a path outside it."""
        if self.base is None:
            return None
        try:
            rel = os.path.relpath(Path(path).resolve(), self.base.resolve())
        except ValueError:  # another drive
            return None
        if rel == os.pardir or rel.startswith(os.pardir + os.sep):  # "..hidden.png" is inside
            return None
        return _quote(rel)

    def figure(self, png, caption: str) -> None:
        """The PNG embedded as a data URI, with its caption and its file's name (a link with ``base``)."""
        png = Path(png)
        data = base64.b64encode(png.read_bytes()).decode("ascii")
        href = self._href(png)
        name = html.escape(show(png.name))
        ref = f'<a href="{href}"><code>{name}</code></a>' if href else f"<code>{name}</code>"
        img = f'<img alt="{html.escape(_utf8(human_text(caption)))}" src="data:image/png;base64,{data}">'
        if href:  # a tap on a phone opens the picture at full size
            img = f'<a href="{href}">{img}</a>'
        self.parts.append(f"<figure>{img}<figcaption>{_inline(caption)} ({ref})</figcaption></figure>")

    def figures(self, items: Iterable[Tuple[Optional[Path], str]]) -> None:
        """Figures from (png, caption) pairs; a pair with png None is a :meth:`note` (its caption the line)."""
        for png, caption in items:
            if png is None:
                self.note(caption)
            else:
                self.figure(png, caption)

    def files(self, names: Sequence[str]) -> None:
        """The files of the report's folder as links (names relative to it: the report sits in that folder).

        A name that leaves the folder (absolute, through ``..``, or, with
        ``base``, resolving outside it) raises ValueError. The files are not
        required to exist yet (the report lists itself before it is written).
        """
        items = []
        for n in names:
            text = os.fspath(n) if isinstance(n, os.PathLike) else str(n)
            rel = os.path.normpath(text)
            inside = text != "" and not os.path.isabs(text) and rel != os.pardir \
                and not rel.startswith(os.pardir + os.sep)
            href = (self._href(self.base / rel) if self.base is not None else _quote(rel)) if inside else None
            if href is None:
                raise ValueError(f"{show(text)!r} is not a file of the report's folder")
            items.append(f'<li><a href="{href}">{html.escape(show(text))}</a></li>')
        self.parts.append(f'<ul class="files">{"".join(items)}</ul>')

    def html(self) -> str:
        body = "\n".join(self.parts)
        return ('<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
                '<meta name="viewport" content="width=device-width, initial-scale=1">'
                f"<title>{html.escape(_utf8(self.title))}</title><style>{_CSS}</style></head><body>\n{body}\n</body></html>\n")
