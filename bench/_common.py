"""What the benchmarks share: the peers' module and writing a JSON report."""
from __future__ import annotations

import importlib.util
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


def write_report(path, text: str) -> None:
    """Writes ``text`` to ``path`` whole or not at all (offroad's atomic writer), creating the folder."""
    from offroad.output.io import atomic_write_text

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, text if text.endswith("\n") else text + "\n")
