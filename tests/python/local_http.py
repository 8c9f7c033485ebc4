"""A folder served over HTTP on 127.0.0.1 by a server process started and stopped by the test (the ``with``
block); the wait for its port is bounded."""
from __future__ import annotations

import contextlib
import re
import subprocess
import sys
import time


@contextlib.contextmanager
def serve(folder, timeout: float = 30.0):
    """Yields the base URL (``http://127.0.0.1:PORT``) of ``folder``."""
    server = subprocess.Popen([sys.executable, "-u", "-m", "http.server", "--bind", "127.0.0.1", "0"],
                              cwd=folder, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        line, t0 = "", time.monotonic()
        while "port" not in line and time.monotonic() - t0 < timeout:  # "Serving HTTP on 127.0.0.1 port N ..."
            line = server.stdout.readline()
        m = re.search(r"port (\d+)", line)
        if m is None:
            raise TimeoutError(f"the HTTP server printed no port within {timeout} s")
        yield f"http://127.0.0.1:{int(m.group(1))}"
    finally:
        server.terminate()
        server.wait(timeout=20)
        server.stdout.close()
