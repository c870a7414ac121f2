"""The benchmarks' own cells stay valid configurations (a benchmark that no longer starts measures nothing): each
parses, and the kernel benchmark's loop reaches a decision with energy on the zones cell."""
from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

from kernel.config import CellConfig

BENCH = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_kernel.py"


def load_bench_kernel():
    spec = importlib.util.spec_from_file_location("bench_kernel_under_test", BENCH)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def test_every_kernel_benchmark_cell_parses():
    bench = load_bench_kernel()
    for name in ("ZONES", "BLOCKADE", "SUBMIT_CELL"):
        CellConfig.from_toml(getattr(bench, name))


def test_the_kernel_benchmark_loop_decides_its_claims(monkeypatch):
    bench = load_bench_kernel()
    monkeypatch.setattr(bench, "CYCLES", 60)
    samples = bench.run(bench.ZONES, 1, False)
    assert len(samples) == 10 and all(s >= 0 for s in samples)
