"""What the benchmarks share: the peers' module, a median timer and writing a JSON report."""
from __future__ import annotations

import importlib.util
import statistics
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
#: The shared reference problem and peer baselines.
DEFAULT_PEERS = REPO.parent / "shared" / "bench" / "peers.py"


def load_peers(path: Path):
    """The peers.py module at ``path``."""
    spec = importlib.util.spec_from_file_location("peers", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def peers_or_none(path: Path, prog: str, what: str = "the reference problem"):
    """The peers.py module at ``path``, or None after saying on stderr that it is missing (exit code 2)."""
    import sys

    path = Path(path).resolve()
    if not path.is_file():
        print(f"{prog}: peers.py not found at {path}\n  (it defines {what}; pass --peers PATH)", file=sys.stderr)
        return None
    return load_peers(path)


def median_time(f, repeat: int) -> float:
    """The median of ``repeat`` wall-clock timings of ``f()`` [s]."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def write_report(path, text: str) -> None:
    """Writes ``text`` to ``path`` whole or not at all (offroad's atomic writer), creating the folder."""
    from offroad.base.files import atomic_write_text

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, text if text.endswith("\n") else text + "\n")
