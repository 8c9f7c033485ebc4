"""Checks of the HTML report shared by the report tests: a parser of the page and what every page must hold."""
from __future__ import annotations

import re
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote


class Page(HTMLParser):
    """The parts of a page the tests look at: tables and their parents, cells, links, images, notes, paragraphs."""

    def __init__(self, text):
        super().__init__(convert_charrefs=True)
        self.stack, self.tables, self.cells, self.links, self.images, self.notes, self.paragraphs = \
            [], [], [], [], [], [], []
        self.metas, self._text, self._cell = [], None, None
        self.feed(text)

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "table":
            self.tables.append(self.stack[-1] if self.stack else None)
        if tag in ("td", "th"):
            self._cell = [tag, a.get("class", ""), ""]
        if tag == "a":
            self.links.append(a.get("href"))
        if tag == "img":
            self.images.append(a.get("src", ""))
        if tag == "meta":
            self.metas.append(a)
        if tag == "p":
            self._text = [a.get("class", ""), ""]
        if tag not in ("meta", "img", "br"):
            self.stack.append((tag, a.get("class", "")))

    def handle_endtag(self, tag):
        if tag in ("td", "th") and self._cell:
            self.cells.append(tuple(self._cell))
            self._cell = None
        if tag == "p" and self._text:
            (self.notes if self._text[0] == "figure-note" else self.paragraphs).append(self._text[1])
            self._text = None
        while self.stack:
            if self.stack.pop()[0] == tag:
                break

    def handle_data(self, data):
        if self._cell is not None:
            self._cell[2] += data
        if self._text is not None:
            self._text[1] += data


def check_page(text, folder: Path):
    """What every report must satisfy; returns the parsed page."""
    page = Page(text)
    assert {"name": "viewport", "content": "width=device-width, initial-scale=1"} in page.metas
    assert all(parent == ("div", "table-wrap") for parent in page.tables)
    for tag, cls, cell in page.cells:
        assert not LONG_FLOAT.search(cell), f"unrounded number in a table cell: {cell!r}"
    for src in page.images:  # self-contained: every picture inside the page
        assert src.startswith("data:image/png;base64,")
    for href in page.links:  # every link is relative and reaches a file of the report's folder
        assert href and "://" not in href and not href.startswith("/"), href
        assert (folder / unquote(href, errors="surrogateescape")).is_file(), href  # the bytes of the name
    for p in page.paragraphs + page.notes:
        m = re.search(r"\b(\w+(?:\W+\w+){1,5})\W+\1\b", p)
        assert m is None, f"repeated words {m.group(0)!r} in {p!r}"
    return page


EVIL = '<script>alert("x")</script> & \'q\' "dq" </p><img src=x onerror=alert(1)>'


LONG_FLOAT = re.compile(r"\d\.0*[1-9]\d{4,}")  # more than four significant decimals: 0.04838332, 26.24409
