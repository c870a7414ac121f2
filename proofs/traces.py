"""Scripted arbiter traces on the DESIGN §7 cell, for the D1 replay check and the tests."""
from __future__ import annotations

import os

from kernel import wire

MS = 1_000_000
HERE = os.path.dirname(os.path.abspath(__file__))
DESIGN7 = os.path.join(os.path.dirname(HERE), "workcell", "cells", "design7.toml")


AUTOMATIC = ('\n[restart]\nmode = "automatic"\nautomatic_reason = "DESIGN section 7 example cell: the protected '
             'area is fully watched"\n')


def design7_config():
    """The DESIGN §7 cell, which runs with [restart] mode = "automatic" (added here if the file has no [restart])."""
    from kernel.config import CellConfig
    with open(DESIGN7, encoding="utf-8") as f:
        text = f.read()
    return CellConfig.from_toml(text if "[restart]" in text else text + AUTOMATIC)


def full_coverage(cfg) -> str:
    from models.grid import format_mask
    return format_mask(cfg.grid.full_mask)


def camera_claim(cfg, seq: int, t_ns: int, person_at: float | None = None, cls: str = "human") -> dict:
    objects = [] if person_at is None else [wire.object_entry("p1", [[person_at, 0.0]], cls, radius=0.25)]
    return wire.seal(wire.objects_claim("cam1", 0, seq, t_ns, full_coverage(cfg), objects), "crc32")


def worked_timeline():
    """DESIGN §7 as (now_ms, action, arg) events: camera samples every 100 ms, submitted 20 ms later."""
    person = {2000: 4.0, 2500: 3.0, 2600: 3.0, 2700: 3.0, 2800: 3.0, 2900: 3.0}
    events = []
    for t in range(0, 4901, 100):
        events.append((t + 20, "claim", (t, person.get(t))))
    events += [(300, "reset", True), (400, "reset", False)]
    events += [(t, "decide", None) for t in range(0, 6001, 50)]
    order = {"reset": 0, "claim": 1, "decide": 2}
    return sorted(events, key=lambda e: (e[0], order[e[1]]))


def play(events, cfg=None):
    """Feed the events to a new arbiter; after each claim and decide yield (arbiter, camera seq, now, kind, item):
    ("verdict", the verdict's JSON) or ("decision", the decision)."""
    from kernel import Arbiter
    cfg = cfg or design7_config()
    arb = Arbiter(cfg)
    seq = 0
    for now_ms, action, arg in events:
        now = now_ms * MS
        if action == "claim":
            seq += 1
            t, person = arg
            yield arb, seq, now, "verdict", arb.submit(camera_claim(cfg, seq, t * MS, person), now).to_json()
        elif action == "reset":
            arb.set_reset_input(arg, now)
        else:
            yield arb, seq, now, "decision", arb.decide(now)


def run(events, cfg=None):
    return [(kind, item) for _, _, _, kind, item in play(events, cfg)]


def canonical_runs():
    import json
    lines = []
    for kind, item in run(worked_timeline()):
        lines.append(item.canonical() if kind == "decision" else json.dumps(item, sort_keys=True))
    yield "\n".join(lines)
