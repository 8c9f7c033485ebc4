"""Text for messages: user-given paths and names shown safely."""
from __future__ import annotations

import os
import re

__all__ = ["show"]


def show(path) -> str:
    """A path (or any text) as printable text: bytes that are not UTF-8 (a name such as
    ``os.fsdecode(b"dem\\xff.tif")``) and control characters as \\xNN. The one helper of every reader's messages."""
    text = os.fspath(path) if isinstance(path, (os.PathLike, bytes)) else str(path)
    if isinstance(text, bytes):
        text = os.fsdecode(text)
    text = text.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")
    return re.sub(r"[\x00-\x1f\x7f]", lambda m: f"\\x{ord(m.group()):02x}", text)
