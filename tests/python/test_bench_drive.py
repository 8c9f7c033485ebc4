"""bench/bench_drive.py runs and reports what it says (a small grid: the figures themselves live in the benchmark)."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import offroad

ROOT = Path(__file__).resolve().parents[2]


def test_bench_drive_latency_part_on_a_small_grid(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(Path(offroad.__file__).resolve().parents[1]))
    out = tmp_path / "drive.json"
    p = subprocess.run([sys.executable, str(ROOT / "bench" / "bench_drive.py"), "--n", "160", "--skip-scenarios",
                        "--limit", "wet", "--out", str(out)], capture_output=True, text=True, env=env, timeout=600)
    assert p.returncode == 0, p.stderr
    report = json.loads(p.stdout)
    assert json.loads(out.read_text()) == report
    lat = report["latency"]
    assert lat["n"] == 160 and lat["limit"] == "wet" and lat["reached"] and lat["collisions"] == 0
    assert lat["events"] > 0 and 0 < lat["event_p50_ms"] <= lat["event_p99_ms"] <= lat["event_max_ms"]
    assert "latency (160 x 160, wet" in p.stderr
