"""decide() latency with 1, 8, 32 and 128 objects from 4 sources, and submit() cost on hostile claims (make bench).

Each decide run builds a seed-001-like zones cell and a seed-000-like blockade (AGV) cell with four depth cameras, feeds
fresh claims every cycle and times decide() alone. It prints p50 and p99 per object count, the ratio against the
1-object run of the same profile (measured in the same process), and what the p99 costs in danger-zone radius at
ISO 13855's K = 1600 mm/s (1.6 mm per ms of response time).

The submit part (C4, bounded work) times ``submit`` on a fixed set of hostile claims (oversized lists, 1 MB
strings, deep nesting, huge integers, ...) sent to sources with each integrity mode (hmac: keyed; crc32 and none:
no key), beside a valid claim of the configured maximum size (``[limits] max_claim_bytes``). It prints median and
p99 per case (wall clock, and thread CPU time: the work itself, without the preemptions of a shared machine) and
the worst p99 over the hostile set. ``--submit`` runs only this part, ``--repeats N`` sets the repeats per case,
``--valid-only`` times only the valid claims.
"""
from __future__ import annotations

import gc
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
# Every source hmac, as a real cell has them (crc32 / none need a withdrawn guarantee, DESIGN §3).
BENCH_KEY = bytes(range(32))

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
""" + "".join(f'[[sources]]\nid = "{s}"\nrole = "depth"\nintegrity = "hmac"\nkey_hex = "{BENCH_KEY.hex()}"\n'
              for s in SOURCES)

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
integrity = "hmac"
key_hex = "KEY"
""".replace("KEY", BENCH_KEY.hex())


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
            arb.submit(wire.seal(wire.objects_claim(src, 0, seqs[src], t, cover, objs), "hmac", BENCH_KEY), t)
        if blockade:
            seqs["agv"] += 1
            claim = wire.machine_state_claim("agv", 0, seqs["agv"], t, 3.0, 3.0, 0.0, (0.5, 0.0))
            arb.submit(wire.seal(claim, "hmac", BENCH_KEY), t)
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


# --- submit() on hostile input (C4) ----------------------------------------------------------------------------
SUBMIT_REPEATS = 100
NOW = 10**12
HOSTILE_KEY = "5c" * 16

SUBMIT_CELL = """
schema_version = 1
name = "bench-submit"
profile = "zones"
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
[[sources]]
id = "cam_h"
role = "depth"
integrity = "hmac"
key_hex = "KEY"
[[sources]]
id = "cam_c"
role = "depth"
integrity = "crc32"
masquerade_withdrawn_reason = "benchmark: the hostile set is also sent to a crc32 source"
[[sources]]
id = "cam_n"
role = "depth"
integrity = "none"
masquerade_withdrawn_reason = "benchmark: the hostile set is also sent to a source without integrity"
""".replace("KEY", HOSTILE_KEY)
MODES = (("cam_h", "hmac"), ("cam_c", "crc32"), ("cam_n", "none"))


def _nested(depth: int):
    value: list = []
    for _ in range(depth):
        value = [value]
    return value


def _square(i: int, n_points: int = 4):
    x, y = -7.5 + (i % 50) * 0.3, -7.5 + (i // 50) * 0.3
    return [[x + 0.1 * (k % 2), y + 0.1 * (k // 2 % 2)] for k in range(n_points)]


def hostile_cases(source: str) -> dict:
    """name -> claim dict. Each case is what the issue or an attacker would send; none of them is valid."""
    def base(**changes):
        claim = wire.objects_claim(source, 0, 1, NOW, "0", [])
        claim.update(changes)
        return claim

    def body(**changes):
        b = {"coverage": "0", "objects": []}
        b.update(changes)
        return base(body=b)

    entry = wire.object_entry("o", _square(0))
    mb = 2**20
    return {
        "10^5 objects": body(objects=[dict(entry, id=f"o{i}") for i in range(10**5)]),
        "10^5 empty objects": body(objects=[{}] * 10**5),
        "10^5 footprint points": body(objects=[dict(entry, footprint=[[0.0, 0.0]] * 10**5)]),
        "10^5 keys in body": base(body={f"k{i}": 0 for i in range(10**5)}),
        "source [0]*10^6 (issue)": {"schema": "safeconfirm.claim", "version": 1, "source": [0] * 10**6},
        "source 1 MB string": base(source="s" * mb),
        "object id 1 MB": body(objects=[dict(entry, id="i" * mb)]),
        "coverage 1 MB": body(coverage="f" * mb),
        "unknown field 1 MB": base(extra="x" * mb),
        "lists nested 1,000 deep": body(objects=_nested(1000)),
        "meta nested 1,000 deep": base(meta={"adapter": _nested(1000)}),
        "seq of 5,000 digits": base(seq=10**4999),
        "radius of 5,000 digits": body(objects=[dict(entry, radius=10**4999)]),
        "radius 10**400": body(objects=[dict(entry, radius=10**400)]),
        "meta null": base(meta=None),
    }


def _seal_or_forge(claim: dict, mode: str) -> dict:
    """Seal like an adapter would; where the claim has no canonical form, carry a well-formed but wrong value."""
    if mode == "none":
        return claim
    try:
        return wire.seal(claim, mode, bytes.fromhex(HOSTILE_KEY))
    except (ValueError, TypeError, RecursionError):
        return dict(claim, **{mode: "0" * (8 if mode == "crc32" else 64)})


def largest_valid_claim(cfg, source: str, seq: int, mode: str, _count: dict = {}) -> dict:
    """A valid objects claim as close to max_claim_bytes as max_objects and max_points allow."""
    lim = cfg.limits

    def build(n: int) -> dict:
        objects = [wire.object_entry(f"o{i}", _square(i, lim.max_points), radius=0.05) for i in range(n)]
        return wire.objects_claim(source, 0, seq, NOW - 50 * MS + seq, "0", objects)   # sampling times increase

    if source not in _count:
        one = len(wire.canonical_bytes(build(1))) - len(wire.canonical_bytes(build(0)))
        n = min(lim.max_objects, (lim.max_claim_bytes - 200) // one)
        while n > 0 and len(wire.canonical_bytes(build(n))) > lim.max_claim_bytes - 64:
            n -= 1
        _count[source] = n
    return wire.seal(build(_count[source]), mode, bytes.fromhex(HOSTILE_KEY))


def _time_submit(arb, claim) -> tuple[float, float, object]:
    """(wall ms, thread CPU ms, verdict): CPU time is the work itself, without the shared machine's preemptions."""
    wall, cpu = time.perf_counter_ns(), time.thread_time_ns()
    verdict = arb.submit(claim, NOW)
    return (time.perf_counter_ns() - wall) / 1e6, (time.thread_time_ns() - cpu) / 1e6, verdict


def _repeats() -> int:
    args = sys.argv[1:]
    return int(args[args.index("--repeats") + 1]) if "--repeats" in args else SUBMIT_REPEATS


def submit_main() -> None:
    cfg = CellConfig.from_toml(SUBMIT_CELL)
    repeats = _repeats()
    if "--valid-only" not in sys.argv[1:]:
        hostile_main(cfg, repeats)
    valid_main(cfg, repeats)


def hostile_main(cfg, repeats: int) -> None:
    cases = {source: {name: _seal_or_forge(c, mode) for name, c in hostile_cases(source).items()}
             for source, mode in MODES}
    print(f"submit() on hostile claims, {repeats} repeats per case and source: wall-clock median / p99 and thread "
          f"CPU p99 (ms)")
    print(f"{'case':<26} " + " ".join(f"{m + ' wall':>17} {'cpu':>7}" for _, m in MODES) + "  reason")
    worst_wall, worst_cpu, walls = (0.0, ""), (0.0, ""), []
    for name in cases["cam_h"]:
        cells, reasons = [], set()
        for source, mode in MODES:
            claim = cases[source][name]
            arb = Arbiter(cfg)
            gc.collect()
            wall, cpu = [], []
            for _ in range(repeats):
                w, c, verdict = _time_submit(arb, claim)
                wall.append(w)
                cpu.append(c)
                reasons.add("accepted" if verdict.accepted else verdict.reason.name)
            walls += wall
            p99, cpu99 = percentile(wall, 0.99), percentile(cpu, 0.99)
            worst_wall = max(worst_wall, (p99, f"{name} ({mode})"))
            worst_cpu = max(worst_cpu, (cpu99, f"{name} ({mode})"))
            cells.append(f"{statistics.median(wall):>8.3f} {p99:>8.3f} {cpu99:>7.3f}")
        print(f"{name:<26} " + " ".join(cells) + "  " + ",".join(sorted(reasons)))
    print(f"worst hostile p99: wall {worst_wall[0]:.3f} ms ({worst_wall[1]}), thread CPU {worst_cpu[0]:.3f} ms "
          f"({worst_cpu[1]}); over all {len(walls)} hostile submits: median {statistics.median(walls):.3f} ms, "
          f"p99 {percentile(walls, 0.99):.3f} ms")


def valid_main(cfg, repeats: int) -> None:
    gc.collect()
    for source, mode in MODES:
        arb = Arbiter(cfg)
        wall, cpu, sizes, reasons = [], [], set(), set()
        for seq in range(1, min(repeats, 25) + 1):
            claim = largest_valid_claim(cfg, source, seq, mode)
            sizes.add(len(wire.canonical_bytes(claim)))
            w, c, verdict = _time_submit(arb, claim)
            wall.append(w)
            cpu.append(c)
            reasons.add("accepted" if verdict.accepted else verdict.reason.name)
        print(f"valid claim of {max(sizes)} canonical bytes (max_claim_bytes {cfg.limits.max_claim_bytes}), {mode}: "
              f"wall median {statistics.median(wall):.3f} ms, p99 {percentile(wall, 0.99):.3f} ms, thread CPU "
              f"median {statistics.median(cpu):.3f} ms ({','.join(sorted(reasons))})")


if __name__ == "__main__":
    if "--submit" not in sys.argv[1:]:
        main()
    submit_main()
