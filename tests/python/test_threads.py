"""offroad.limits.threads: the most threads one solve may use, from OFFROAD_THREADS, else OMP_NUM_THREADS (which
Dask's nanny sets to 1 in its workers), else the machine's; one thread and two give the same values."""
from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

import offroad


@pytest.fixture
def restore_threads():
    yield
    offroad.limits.threads = 0


def test_one_thread_and_two_give_the_same_solution(restore_threads):
    rng = np.random.default_rng(5)
    z = np.cumsum(np.cumsum(rng.normal(size=(600, 600)), 0), 1) * 0.002  # >= 2^18 cells: the solve splits
    offroad.limits.threads = 1
    assert offroad.limits.threads == 1
    one = offroad.solve_grid(z, 2.0, (300, 200), slope_limit=offroad.WET_SLOPE_LIMIT)
    offroad.limits.threads = 2
    two = offroad.solve_grid(z, 2.0, (300, 200), slope_limit=offroad.WET_SLOPE_LIMIT)
    assert np.isfinite(one.values).mean() > 0.2
    np.testing.assert_array_equal(one.values, two.values)
    np.testing.assert_array_equal(one.policy, two.policy)
    assert (one.alpha_m, one.alpha_d) == (two.alpha_m, two.alpha_d)


@pytest.mark.parametrize("bad", [-1, 1.5, True, "2", None])
def test_bad_thread_counts_are_refused(bad, restore_threads):
    before = offroad.limits.threads
    with pytest.raises(offroad.OffroadError, match=r"limits.threads = .*expected an integer >= 1"):
        offroad.limits.threads = bad
    assert offroad.limits.threads == before


@pytest.mark.parametrize("env, expected", [
    ({"OFFROAD_THREADS": "1"}, 1),
    ({"OMP_NUM_THREADS": "1"}, 1),
    ({"OFFROAD_THREADS": "2", "OMP_NUM_THREADS": "1"}, min(2, os.cpu_count() or 1)),
    ({"OFFROAD_THREADS": "lots", "OMP_NUM_THREADS": "1"}, 1),  # not a positive integer: ignored
    ({"OFFROAD_THREADS": "0"}, os.cpu_count() or 1),
    ({"OFFROAD_THREADS": "999999"}, os.cpu_count() or 1),  # never more than the machine's
])
def test_the_default_comes_from_the_environment(env, expected):
    clean = {k: v for k, v in os.environ.items() if k not in ("OFFROAD_THREADS", "OMP_NUM_THREADS")}
    p = subprocess.run([sys.executable, "-c", "import offroad; print(offroad.limits.threads)"],
                       env={**clean, **env}, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert int(p.stdout) == expected
