"""What a user building from a clone meets: the licence, the ignored outputs, CMake's message for a missing library."""
from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def test_license_file_matches_pyproject():
    text = (REPO / "LICENSE").read_text()
    assert text.startswith("MIT License") and "Permission is hereby granted" in text
    if sys.version_info >= (3, 11):
        import tomllib

        meta = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]
        assert meta["license"] == {"text": "MIT"}


def test_outputs_of_the_readme_examples_are_ignored_by_git():
    lines = (REPO / ".gitignore").read_text().split()
    assert "/out/" in lines and "/offroad-demo/" in lines


def _cmake():
    exe = Path(sys.executable).parent / "cmake"
    return str(exe) if exe.exists() else shutil.which("cmake")


@pytest.mark.skipif(_cmake() is None, reason="no cmake")
@pytest.mark.parametrize("package, debian", [("Eigen3", "libeigen3-dev"), ("SUNDIALS", "libsundials-dev")])
def test_a_missing_library_names_its_debian_package(tmp_path, package, debian):
    p = subprocess.run([_cmake(), "-S", str(REPO), "-B", str(tmp_path / "b"), f"-DCMAKE_DISABLE_FIND_PACKAGE_{package}=TRUE",
                        "-DOFFROAD_BUILD_TESTS=OFF"], capture_output=True, text=True, timeout=300)
    assert p.returncode != 0
    text = " ".join((p.stdout + p.stderr).split())
    assert f"apt-get install {debian}" in text, text[-2000:]
