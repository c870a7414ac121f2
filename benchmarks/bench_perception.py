"""make bench-perception: every perception adapter's benchmark, one after the other, in one process."""
from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
PARTS = ("bench_perception_seed001.py", "bench_perception_seeds000_003.py", "bench_perception_seeds000_002.py")


def main() -> int:
    missing = []
    for name in PARTS:
        path = HERE / name
        if not path.exists():
            missing.append(name)
            continue
        spec = importlib.util.spec_from_file_location(path.stem, path)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        print(f"\n=== {path.stem} ===", flush=True)
        module.main()
    if missing:
        print(f"missing benchmark parts: {', '.join(missing)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
