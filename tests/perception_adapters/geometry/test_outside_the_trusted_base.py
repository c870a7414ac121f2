"""The trusted base is what the kernel uses (DESIGN §2): every module of models/ is imported, directly or through
another models/ module, by kernel/; the adapters' own geometry lives here, outside it."""
from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]


def imported_models(path: Path) -> set[str]:
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module:
            if node.module == "models":
                found |= {f"models.{a.name}" for a in node.names}
            elif node.module.startswith("models."):
                found.add(node.module)
        elif isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("models.")}
    return found


def test_models_holds_exactly_what_the_kernel_imports():
    reached, todo = set(), [p for p in (ROOT / "kernel").glob("*.py")]
    while todo:
        for name in imported_models(todo.pop()) - reached:
            reached.add(name)
            todo.append(ROOT / (name.replace(".", "/") + ".py"))
    present = {f"models.{p.stem}" for p in (ROOT / "models").glob("*.py") if p.stem != "__init__"}
    assert reached == present, (sorted(present - reached), sorted(reached - present))


def test_the_adapter_geometry_is_not_in_models():
    for stem in ("omni_geometry", "stereo_geometry", "scanline_geometry"):
        assert not (ROOT / "models" / f"{stem}.py").exists()
        assert (ROOT / "perception_adapters" / "geometry" / f"{stem}.py").exists()
