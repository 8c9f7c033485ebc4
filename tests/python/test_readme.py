"""Every command-line example of the README runs as documented, with its documented exit code.

The examples are the ``.venv/bin/offroad ...`` commands of the README's ``sh``
blocks (continuation lines joined). The comment line just above a command says
``exits N`` when its exit code is not 0. Each command runs from the
repository's root as written, with ``.venv/bin/offroad`` replaced by this
interpreter's ``-m offroad`` and its ``--out`` folder moved into a temporary
folder (so that the test writes nothing into the clone).
"""
from __future__ import annotations

import json
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
README = REPO / "README.md"


def examples():
    text = README.read_text()
    out = []
    for block in re.findall(r"```sh\n(.*?)```", text, flags=re.S):
        lines = block.splitlines()
        k = 0
        while k < len(lines):
            line = lines[k]
            if line.startswith(".venv/bin/offroad "):
                first, cmd = k, line
                while cmd.rstrip().endswith("\\"):
                    k += 1
                    cmd = cmd.rstrip()[:-1] + " " + lines[k].strip()
                cmd = cmd.split("  #")[0].strip()
                comment, back = "", first - 1
                while back >= 0 and lines[back].startswith("#"):  # the comment lines right above it
                    comment = lines[back] + " " + comment
                    back -= 1
                m = re.search(r"exits (\d+)", comment)
                out.append((cmd, int(m.group(1)) if m else 0))
            k += 1
    return out


EXAMPLES = examples()


def test_the_readme_has_command_examples():
    assert len(EXAMPLES) >= 8
    assert any(code == 3 for _, code in EXAMPLES)  # the unreachable-goal examples say so
    assert any(" --start -105" in cmd for cmd, _ in EXAMPLES)  # a western longitude after a space, as typed


@pytest.mark.parametrize("cmd, code", EXAMPLES, ids=[c[:60] for c, _ in EXAMPLES])
def test_readme_example(cmd, code, tmp_path):
    argv = shlex.split(cmd)
    assert argv[0] == ".venv/bin/offroad"
    for k, a in enumerate(argv):
        if a == "--out":
            argv[k + 1] = str(tmp_path / argv[k + 1])
    env = dict(os.environ, MPLBACKEND="Agg")
    p = subprocess.run([sys.executable, "-m", "offroad", *argv[1:]], cwd=REPO, capture_output=True, text=True,
                       timeout=600, env=env)
    assert p.returncode == code, f"{cmd}\nexit {p.returncode}, README says {code}\n{p.stderr[-3000:]}"
    assert "Traceback" not in p.stderr
    if "--out" in argv:
        out = Path(argv[argv.index("--out") + 1])
        if code in (0, 3, 4):
            summary = json.loads((out / "summary.json").read_text())
            assert summary and (out / "report.html").stat().st_size > 1000
    if code == 3:
        assert "unreachable" in p.stderr
