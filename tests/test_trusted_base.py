"""The trusted computing base stays small and self-contained (DESIGN §2).

``kernel/`` and ``models/`` import the Python standard library only; ``models/`` never imports ``kernel/``; nothing
there reads a clock, draws a random number or does I/O. Checked on the source text with ``ast``, so an import hidden
inside a function, a relative import or a dynamic ``__import__`` counts as much as one at the top of a module.
"""
from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
STDLIB = set(sys.stdlib_module_names)
ALLOWED_OWN = {"kernel": {"kernel", "models"}, "models": {"models"}}
# Standard-library modules that would read a clock, draw random numbers, touch files, processes or the network.
IMPURE = {"time", "datetime", "random", "secrets", "os", "io", "pathlib", "shutil", "subprocess", "socket",
          "threading", "multiprocessing", "asyncio", "urllib", "http", "logging", "tempfile", "glob", "signal",
          "select", "ssl", "sqlite3", "pickle", "ctypes", "uuid", "builtins", "importlib", "sys"}
IMPURE_CALLS = {"open", "print", "input", "__import__", "exec", "eval", "compile", "breakpoint"}


def imported_modules(tree: ast.AST, package: str) -> list[tuple[int, str]]:
    """(line, absolute top-level module) for every import in the tree; relative imports resolved in ``package``."""
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, alias.name.split(".")[0]) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level == 0:
                found.append((node.lineno, (node.module or "").split(".")[0]))
            elif node.level == 1:
                found.append((node.lineno, package))
            else:
                found.append((node.lineno, f"<relative import beyond {package}>"))
    return found


def problems_in(source: str, package: str, name: str = "<text>") -> list[str]:
    tree = ast.parse(source, filename=name)
    out = []
    for line, module in imported_modules(tree, package):
        if module in ALLOWED_OWN[package]:
            continue
        if module in ("kernel", "models", "perception_adapters", "proofs", "workcell", "tests"):
            out.append(f"{name}:{line}: {package}/ imports {module}/")
        elif module not in STDLIB:
            out.append(f"{name}:{line}: {package}/ imports {module!r}, which is not in the standard library")
        elif module in IMPURE:
            out.append(f"{name}:{line}: {package}/ imports {module!r} (clock, randomness or I/O)")
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in IMPURE_CALLS:
            out.append(f"{name}:{node.lineno}: {package}/ calls {node.func.id}()")
    return out


def sources(package: str) -> list[Path]:
    files = sorted((ROOT / package).rglob("*.py"))
    assert files, f"no Python files under {package}/"
    return files


@pytest.mark.parametrize("package", ["kernel", "models"])
def test_the_trusted_base_imports_only_the_standard_library(package):
    problems = []
    for path in sources(package):
        problems += problems_in(path.read_text(encoding="utf-8"), package, str(path.relative_to(ROOT)))
    assert not problems, "\n".join(problems)


@pytest.mark.parametrize("package,source", [
    ("models", "import numpy as np\n"),
    ("models", "from kernel.config import CellConfig\n"),
    ("models", "def f():\n    import kernel\n"),
    ("models", "from .. import kernel\n"),
    ("kernel", "from cv2 import imread\n"),
    ("kernel", "from workcell import audit\n"),
    ("kernel", "import time\n"),
    ("kernel", "from random import random\n"),
    ("kernel", "x = __import__('numpy')\n"),
    ("kernel", "def load(p):\n    return open(p).read()\n"),
])
def test_the_checker_catches_each_kind_of_forbidden_import(package, source):
    """Negative controls: the check above is not vacuous."""
    assert problems_in(source, package)


@pytest.mark.parametrize("package,source", [
    ("kernel", "import math\nfrom models.geometry import Shape\nfrom kernel import wire\nfrom . import tables\n"),
    ("models", "from __future__ import annotations\nimport math\nfrom models.grid import Grid\n"),
])
def test_the_checker_accepts_what_the_design_allows(package, source):
    assert problems_in(source, package) == []
