"""decide() latency with 1, 8, 32 and 128 objects from 4 sources (make bench).

Each run builds a seed-001-like zones cell and a seed-000-like blockade (AGV) cell with four depth cameras, feeds
fresh claims every cycle and times decide() alone. It prints p50 and p99 per object count, the ratio against the
1-object run of the same profile (measured in the same process), and what the p99 costs in danger-zone radius at
ISO 13855's K = 1600 mm/s (1.6 mm per ms of response time).
"""
from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from kernel import Arbiter, CellConfig  # noqa: E402
from kernel import wire  # noqa: E402
from models.grid import format_mask  # noqa: E402

MS = 1_000_000
CYCLES = 400
SOURCES = ("cam1", "cam2", "cam3", "cam4")

COMMON = """
schema_version = 1
[timing]
ttl_ms = 200
loss_timeout_ms = 1000
hold_ms = 1000
max_cycle_ms = 50
skew_ms = 10
stopping_time_ms = 300
perception_delay_ms = 100
[speeds]
safe = 1.0
warn = 0.5
[approach]
kind = "horizontal"
S_R_mm = 540
S_T_mm = 100
S_W_mm = 50
""" + "".join(f'[[sources]]\nid = "{s}"\nrole = "depth"\nintegrity = "crc32"\n' for s in SOURCES)

ZONES = 'name = "bench-zones"\nprofile = "zones"\n' + COMMON + """
[cell]
floor = [-8.0, -8.0, 8.0, 8.0]
grid_resolution_m = 0.1
[[zones]]
name = "danger"
kind = "danger"
circle = [0.0, 0.0, 3.2]
[[zones]]
name = "warning"
kind = "warning"
circle = [0.0, 0.0, 4.5]
"""

BLOCKADE = 'name = "bench-blockade"\nprofile = "blockade"\n' + COMMON + """
[cell]
floor = [0.0, 0.0, 20.0, 12.0]
grid_resolution_m = 0.1
[machine]
source = "agv"
length_m = 1.2
width_m = 0.8
max_speed_mps = 1.0
reaction_time_ms = 100
deceleration_mps2 = 1.0
[[sources]]
id = "agv"
role = "machine"
integrity = "crc32"
"""


def objects_for(n_total: int, source_index: int, t_ms: int):
    """People spread around the cell, outside the zones (so every object is fully evaluated)."""
    out = []
    for k in range(source_index, n_total, len(SOURCES)):
        x = 5.0 + (k % 8) * 0.35 + (t_ms % 7) * 0.001
        y = -6.0 + (k // 8) * 0.45 if n_total > 1 else 5.5
        out.append(wire.object_entry(f"o{k}", [[x, y], [x + 0.3, y], [x + 0.3, y + 0.3], [x, y + 0.3]], "unknown"))
    return out


def shift(objs, dx, dy):
    for o in objs:
        o["footprint"] = [[x + dx, y + dy] for x, y in o["footprint"]]
    return objs


def run(text: str, n_objects: int, blockade: bool) -> list[float]:
    cfg = CellConfig.from_toml(text)
    arb = Arbiter(cfg)
    cover = format_mask(cfg.grid.full_mask)
    seqs = {s: 0 for s in SOURCES + ("agv",)}
    samples = []
    for cycle in range(CYCLES):
        t = cycle * 50 * MS
        for i, src in enumerate(SOURCES):
            seqs[src] += 1
            objs = objects_for(n_objects, i, cycle)
            if blockade:
                objs = shift(objs, 8.0, 6.5)
            arb.submit(wire.seal(wire.objects_claim(src, 0, seqs[src], t, cover, objs), "crc32"), t)
        if blockade:
            seqs["agv"] += 1
            arb.submit(wire.seal(wire.machine_state_claim("agv", 0, seqs["agv"], t, 3.0, 3.0, 0.0, (0.5, 0.0)), "crc32"), t)
        if cycle == 2:
            arb.set_reset_input(True, t)
        start = time.perf_counter_ns()
        arb.decide(t)
        samples.append((time.perf_counter_ns() - start) / 1e6)
    return samples[50:]


def percentile(samples: list[float], q: float) -> float:
    ordered = sorted(samples)
    return ordered[min(len(ordered) - 1, int(round(q * (len(ordered) - 1))))]


def main() -> None:
    print(f"decide() latency, {CYCLES - 50} timed cycles each, 4 depth sources, full coverage")
    print(f"{'profile':<9} {'objects':>7} {'p50 ms':>8} {'p99 ms':>8} {'x p50(1)':>9} {'p99 cost mm':>12}")
    for name, text, blockade in (("zones", ZONES, False), ("blockade", BLOCKADE, True)):
        base = None
        for n in (1, 8, 32, 128):
            samples = run(text, n, blockade)
            p50, p99 = statistics.median(samples), percentile(samples, 0.99)
            base = base or p50
            print(f"{name:<9} {n:>7} {p50:>8.3f} {p99:>8.3f} {p50 / base:>9.1f} {1.6 * p99:>12.2f}")


if __name__ == "__main__":
    main()
