"""Shared pieces of the adversarial suites: small real-looking inputs and outcome checks.

Every case of an adversarial test asserts the class of its outcome:

- ``clean_error``: exit code 2 (or the given one), exactly one line on stderr starting
  ``offroad COMMAND: error:``, naming what it must name, no traceback, and the
  results folder absent with no staging folder left beside it;
- ``correct``: a success whose results are checked against an oracle.
"""
from __future__ import annotations

import io
import os
import subprocess
import sys
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[2]
DATA = REPO / "tests" / "data"


def run_cli(*args, timeout: float = 300):
    """``python -m offroad ARGS`` as a subprocess (what a user runs), of the offroad under test."""
    import offroad

    env = dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=str(Path(offroad.__file__).resolve().parents[1]))
    return subprocess.run([sys.executable, "-m", "offroad", *map(str, args)], capture_output=True, text=True,
                          timeout=timeout, env=env)


def main_in_process(*args):
    """(exit code, stdout, stderr) of ``offroad.app.cli.main(ARGS)`` in this process (fast; a raised exception fails)."""
    from offroad.app.cli import main

    out, err = io.StringIO(), io.StringIO()
    with redirect_stdout(out), redirect_stderr(err):
        try:
            code = main([str(a) for a in args])
        except SystemExit as exc:  # argparse
            code = exc.code
    return code, out.getvalue(), err.getvalue()


def staging_left(folder: Path) -> list:
    """Hidden staging folders or temporaries left in ``folder`` (must be none)."""
    if not folder.exists():
        return []
    return [p.name for p in folder.iterdir() if p.name.startswith(".") and (p.name.endswith((".partial", ".tmp"))
                                                                          or ".tif" in p.name)]


def assert_clean_error(result, command: str, *needles, out: Path = None, code: int = 2):
    """A one-line error naming each needle; no traceback; nothing published at ``out``."""
    rc, stdout, stderr = (result.returncode, result.stdout, result.stderr) if hasattr(result, "returncode") \
        else result
    assert rc == code, f"exit {rc}, expected {code}; stderr: {stderr!r}"
    assert "Traceback" not in stderr and "Traceback" not in stdout, stderr
    lines = [ln for ln in stderr.strip().splitlines() if ln.strip()]
    errors = [ln for ln in lines if ln.startswith(f"offroad {command}: error:")]
    assert len(errors) == 1, stderr
    for needle in needles:
        assert needle in errors[0], f"{needle!r} not in {errors[0]!r}"
    if out is not None:
        assert not Path(out).exists(), f"{out} was published by a failed run: {sorted(os.listdir(out))}"
        assert staging_left(Path(out).parent) == []
    return errors[0]


def write_geotiff(path: Path, z, *, crs="EPSG:32615", cell=2.0, origin=(500000.0, 5000000.0), nodata=None,
                  dtype=None, **kw) -> Path:
    import rasterio
    from affine import Affine

    z = np.asarray(z)
    dtype = dtype or z.dtype
    transform = kw.pop("transform", Affine(cell, 0.0, origin[0], 0.0, -cell, origin[1]))
    with rasterio.open(path, "w", driver="GTiff", width=z.shape[1], height=z.shape[0], count=1, dtype=dtype, crs=crs,
                       transform=transform, nodata=nodata, **kw) as ds:
        ds.write(z.astype(dtype), 1)
    return path


def hills(rows: int = 60, cols: int = 80, cell: float = 2.0, amplitude: float = 3.0) -> np.ndarray:
    """A smooth, gentle terrain (max slope about 6 deg for the defaults)."""
    y, x = np.mgrid[0:rows, 0:cols] * cell
    return 300.0 + amplitude * np.sin(x / 25.0) * np.cos(y / 31.0) + 0.01 * x
