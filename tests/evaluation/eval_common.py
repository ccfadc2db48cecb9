"""Paths and helpers shared by the evaluation tests (a module of its own name, so that it never
clashes with another folder's conftest)."""
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
LIB = REPO / "scripts" / "lib"
for p in (str(LIB), str(Path(__file__).resolve().parent)):
    if p not in sys.path:
        sys.path.insert(0, p)
SHARED = REPO.parent / "shared"
DATA = SHARED / "data"
PCKT = SHARED / "tools" / "pckt.py"
CHECK_BUNDLE = SHARED / "tools" / "check_bundle.py"
PY = "/usr/bin/python3"


def need(path, what):
    if not Path(path).exists():
        pytest.skip(f"{what} is absent ({path}); this test needs ../shared")


def need_blender():
    if not shutil.which("blender"):
        pytest.skip("Blender is not installed ('blender' not on PATH); scripts/setup installs it")


def run(cmd, **kw):
    return subprocess.run([str(c) for c in cmd], capture_output=True, text=True, **kw)
