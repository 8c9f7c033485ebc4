"""bench/bench_sweep.py runs and reports what it says, on a small grid (the figures themselves live in the
benchmark: no timing is asserted here). Needs the shared peers.py (the reference problem); skipped without it."""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

import offroad

ROOT = Path(__file__).resolve().parents[2]
PEERS = ROOT.parent / "shared" / "bench" / "peers.py"
KINDS = ("pure_threads_1", "serial_threads_1", "pure_threads_default", "serial_threads_default", "dask_1", "dask_2")

pytest.importorskip("distributed")
pytest.importorskip("pyarrow")
pytest.importorskip("rasterio")


def _positive(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) and x > 0


@pytest.mark.skipif(not PEERS.is_file(), reason=f"no shared reference problem at {PEERS}")
def test_bench_sweep_runs_on_a_small_grid(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(Path(offroad.__file__).resolve().parents[1]))
    out = tmp_path / "sweep.json"
    p = subprocess.run([sys.executable, str(ROOT / "bench" / "bench_sweep.py"), "--n", "200", "--repeat", "1",
                        "--goals", "4", "--peers", str(PEERS), "--out", str(out)],
                       capture_output=True, text=True, env=env, timeout=300)
    assert p.returncode == 0, p.stderr[-4000:]
    report = json.loads(p.stdout)
    assert json.loads(out.read_text()) == report
    assert report["n"] == 200 and report["goals"] == 4 and report["solves"] == 2 * 4 * 1
    assert report["routes_equal"] is True and report["ok"] is True
    assert set(report["routes_equal_each_run"]) == {k for k in KINDS if not k.startswith("pure")}
    assert all(v == [True] for v in report["routes_equal_each_run"].values())
    assert report["iterations_match_serial"] == {"threads_1": True, "threads_default": True}
    assert set(report["times_s"]) >= set(KINDS) and all(len(report["times_s"][k]) == 1 for k in KINDS)

    f = report["figures"]
    for label in ("threads_1", "threads_default"):
        for k in (f"pure_{label}_s", f"pure_{label}_per_solve_s", f"serial_{label}_s",
                  f"serial_{label}_stats_solve_s"):
            assert _positive(f[k]), (k, f[k])
        for k in (f"overhead_{label}_per_solve_s", f"overhead_{label}_fraction"):  # a difference: any sign
            assert math.isfinite(f[k]), (k, f[k])
    for k in ("dask_1_s", "dask_2_s", "speedup", "dask_2_vs_serial_default", "solve_threads_speedup"):
        assert _positive(f[k]), (k, f[k])
    for name in ("overhead_fraction", "speedup"):
        t = report["targets"][name]
        assert {"target", "value", "met"} <= set(t) and isinstance(t["met"], bool)
    assert report["targets"]["overhead_fraction"]["value"] == f["overhead_threads_1_fraction"]

    # the thread settings: 1 in the pure/serial runs asked for it, the default elsewhere, 1 in every Dask worker
    # (the nanny's OMP_NUM_THREADS=1) unless OFFROAD_THREADS says otherwise
    th = report["threads"]
    assert th["this_process"]["threads_1"] == 1
    assert th["this_process"]["threads_default"] == th["this_process"]["at_start"] >= 1
    assert set(th["workers"]) == {"dask_1", "dask_2"}
    assert [len(v) for v in th["workers"].values()] == [1, 2]
    if not os.environ.get("OFFROAD_THREADS"):
        assert th["workers_all_one"] is True
        assert all(w["OMP_NUM_THREADS"] == "1" for v in th["workers"].values() for w in v.values())

    for label in ("threads_1", "threads_default"):
        assert report["serial"][label]["stats"]["solves"] == report["solves"]
        assert report["serial"][label]["stats"]["mode"] == "serial"
    for k, d in report["dask"].items():
        assert d["stats"]["solves"] == report["solves"] and d["stats"]["mode"] == "dask"
        assert d["stats"]["workers"] == int(k.split("_")[1])
        assert sum(w["tasks"] for w in d["per_worker"]) == report["solves"]
        assert all(w["terrain_loads"] >= (1 if w["tasks"] else 0) for w in d["per_worker"])
    assert "disturbed_runs" in report["machine_load"]
    assert "offroad sweep benchmark  n=200" in p.stderr
