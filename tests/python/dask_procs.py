"""``dask scheduler`` and ``dask worker`` as separate processes on 127.0.0.1 for the tests that need a real
cluster (the sweep, the tiled solve); every wait is bounded, every process stopped on close."""
from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import distributed
import pytest

WAIT_S = 60.0


def _dask_command() -> list:
    exe = Path(sys.executable).parent / "dask"
    return [str(exe)] if exe.exists() else [sys.executable, "-m", "dask"]


class Cluster:
    """``dask scheduler`` and ``dask worker`` processes on 127.0.0.1, stopped on exit."""

    def __init__(self, folder: Path, workers: int):
        self.file = folder / "scheduler.json"
        self.procs = []
        self.log = open(folder / "dask.log", "w")
        dask = _dask_command()
        self.scheduler = self._start(dask + ["scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                                             "--scheduler-file", str(self.file)])
        self._wait(lambda: self.file.exists() and self.file.stat().st_size > 0, "the scheduler file")
        self.workers = [self._start(dask + ["worker", "--scheduler-file", str(self.file), "--host", "127.0.0.1",
                                            "--nthreads", "1", "--no-nanny", "--no-dashboard"])
                        for _ in range(workers)]

    def _start(self, cmd):
        p = subprocess.Popen(cmd, stdout=self.log, stderr=subprocess.STDOUT, start_new_session=True)
        self.procs.append(p)
        return p

    def _wait(self, ok, what):
        t0 = time.monotonic()
        while not ok():
            if time.monotonic() - t0 > WAIT_S:
                raise TimeoutError(f"{what} did not appear within {WAIT_S} s")
            if self.scheduler.poll() is not None:
                raise RuntimeError(f"the scheduler exited ({self.scheduler.returncode})")
            time.sleep(0.1)

    def client(self):
        c = distributed.Client(scheduler_file=str(self.file), timeout=WAIT_S)
        c.wait_for_workers(len(self.workers), timeout=WAIT_S)
        return c

    def close(self):
        for p in reversed(self.procs):
            if p.poll() is None:
                p.terminate()
        for p in self.procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=20)
        self.log.close()




@pytest.fixture
def processes(tmp_path):
    """A scheduler and two one-thread workers (``--no-nanny``) as separate processes, stopped after the test."""
    import shutil

    if not shutil.which(_dask_command()[0]) and not Path(_dask_command()[0]).exists():
        pytest.skip("the dask command is not installed")
    c = Cluster(tmp_path, 2)
    yield c
    c.close()
