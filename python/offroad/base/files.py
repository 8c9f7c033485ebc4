"""Files written whole or not at all: a temporary file in the same folder, then a rename."""
from __future__ import annotations

import csv
import io
import os
import tempfile
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

__all__ = ["UMASK", "atomic_write_bytes", "atomic_write_text", "csv_text", "publish"]

#: The process's umask, read once (reading it means setting it).
UMASK = os.umask(0)
os.umask(UMASK)


def publish(tmp: str, p: Path) -> None:
    """Gives the temporary file the usual permissions (mkstemp makes it 0600) and renames it into place."""
    os.chmod(tmp, 0o666 & ~UMASK)
    os.replace(tmp, p)


def atomic_write_bytes(path, data: bytes) -> Path:
    """Writes ``data`` to ``path`` through a temporary file and a rename."""
    p = Path(path)
    fd, tmp = tempfile.mkstemp(dir=p.parent, prefix="." + p.name + ".", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        publish(tmp, p)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return p


def atomic_write_text(path, text: str) -> Path:
    return atomic_write_bytes(path, text.encode("utf-8"))


def csv_text(header: Sequence[str], rows: Iterable[Sequence]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for row in rows:
        w.writerow(["" if v is None else (repr(float(v)) if isinstance(v, (float, np.floating)) else v) for v in row])
    return buf.getvalue()
