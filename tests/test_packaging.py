"""The wheel's top-level import names are exactly the intended ones, and ``tests`` stays out (DESIGN §2).

The generic names (``kernel``, ``models``, ...) would collide with other distributions in a shared environment, so
what the wheel installs is pinned here. The wheel is built from a copy of the source tree (tests included, so that
leaving them out is the build's doing), within a 60 s budget.
"""
from __future__ import annotations

import importlib.util
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXPECTED = {"kernel", "models", "perception_adapters", "proofs", "workcell"}
BUILD_TIMEOUT_S = 60
SKIP = shutil.ignore_patterns(".git", ".venv", "venv", "build", "dist", "*.egg-info", "__pycache__", ".hypothesis",
                              ".pytest_cache", "*.pyc", "out", "mutants",
                              ".benchmarks")


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    assert (ROOT / "pyproject.toml").exists()
    assert (ROOT / "README.md").exists(), "pyproject.toml names readme = 'README.md', which does not exist"
    src = tmp_path_factory.mktemp("src") / "safeconfirm"
    shutil.copytree(ROOT, src, ignore=SKIP)
    out = tmp_path_factory.mktemp("dist")
    cmd = [sys.executable, "-m", "pip", "wheel", str(src), "--no-deps", "-q", "-w", str(out)]
    if importlib.util.find_spec("wheel") and importlib.util.find_spec("setuptools"):
        cmd.append("--no-build-isolation")          # offline and fast when the build backend is at hand
    try:
        run = subprocess.run(cmd, capture_output=True, text=True, timeout=BUILD_TIMEOUT_S, cwd=src)
    except subprocess.TimeoutExpired:
        pytest.fail(f"building the wheel took more than {BUILD_TIMEOUT_S} s")
    assert run.returncode == 0, f"pip wheel failed:\n{run.stdout[-3000:]}\n{run.stderr[-3000:]}"
    wheels = sorted(out.glob("safeconfirm-*.whl"))
    assert len(wheels) == 1, list(out.iterdir())
    return wheels[0]


def names(wheel: Path) -> list[str]:
    with zipfile.ZipFile(wheel) as z:
        return z.namelist()


def test_the_wheel_installs_exactly_the_intended_top_level_packages(wheel):
    top = {n.split("/")[0] for n in names(wheel)}
    meta = {t for t in top if t.endswith(".dist-info") or t.endswith(".data")}
    assert top - meta == EXPECTED
    assert all(not n.endswith(".py") or "/" in n for n in names(wheel)), "a top-level module in the wheel"


def test_the_wheel_carries_no_tests(wheel):
    leaked = [n for n in names(wheel) if "tests/" in n or n.split("/")[-1].startswith("test_")
              or n.endswith("conftest.py")]
    assert leaked == []


def test_the_wheel_declares_the_top_level_names(wheel):
    with zipfile.ZipFile(wheel) as z:
        listed = [n for n in z.namelist() if n.endswith(".dist-info/top_level.txt")]
        if listed:
            assert set(z.read(listed[0]).decode().split()) == EXPECTED
