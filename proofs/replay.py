"""D1: the same inputs and times give the same decisions, byte for byte, whatever PYTHONHASHSEED is.

``python -m proofs.replay`` drives a fixed scripted trace (the worked timeline of DESIGN §7 when the example cell
is available, plus a scan of the kernel's step over the transition space) and prints a SHA-256 of the canonical
decisions. ``check()`` runs it under several hash seeds in fresh interpreters and compares the digests.
"""
from __future__ import annotations

import hashlib
import itertools
import json
import os
import subprocess
import sys
import time

SEEDS = ("0", "1", "12345", "4294967295")


def step_digest() -> str:
    from proofs import enumerate as en
    from kernel.step import step
    h = hashlib.sha256()
    for profile in ("zones-3", "blockade"):
        tables, _ = en.tables_for(profile)
        _, sm = en.tables_for(profile)
        for i, (machine, facts, timing, *limits) in enumerate(en.transition_points(profile)):
            if i % 7:
                continue
            r = step(machine, facts, timing, tables, limits[0] if limits else en.limits_for(sm))
            h.update(json.dumps([r.state, r.demand, sorted(r.exempt), [x.to_json() for x in r.reasons],
                                 [r.machine.state, r.machine.run_start, r.machine.last_decide,
                                  r.machine.ever_reset]], sort_keys=True).encode())
        for machine, facts, timing, *limits in itertools.islice(en.joint_points(profile), 0, 60_000, 97):
            r = step(machine, facts, timing, tables, limits[0] if limits else en.limits_for(sm))
            h.update(json.dumps([r.state, r.demand, sorted(r.exempt), [x.to_json() for x in r.reasons]],
                                sort_keys=True).encode())
    return h.hexdigest()


def arbiter_digest() -> str:
    """Canonical decisions of scripted arbiter traces (tests/proofs/traces.py builds them)."""
    try:
        from proofs import traces
    except ImportError:
        return "unavailable"
    h = hashlib.sha256()
    for text in traces.canonical_runs():
        h.update(text.encode())
    return h.hexdigest()


def main() -> None:
    print(json.dumps({"step": step_digest(), "arbiter": arbiter_digest()}, sort_keys=True))


def check() -> dict:
    t0 = time.perf_counter()
    digests, errors = {}, []
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    for seed in SEEDS:
        env = dict(os.environ, PYTHONHASHSEED=seed)
        p = subprocess.run([sys.executable, "-m", "proofs.replay"], capture_output=True, text=True, env=env,
                           cwd=root, timeout=300)
        if p.returncode != 0:
            errors.append(f"seed {seed}: exit {p.returncode}: {p.stderr[-500:]}")
            continue
        digests[seed] = p.stdout.strip()
    same = len(set(digests.values())) == 1 and not errors
    status = "proved" if same else "failed"
    first = json.loads(next(iter(digests.values()))) if digests else {}
    detail = (f"PYTHONHASHSEED in {{{','.join(SEEDS)}}}: step and arbiter decisions byte-identical "
              f"(arbiter replay {'on' if first.get('arbiter') not in (None, 'unavailable') else 'unavailable'})  (D1)")
    return {"name": "D1.replay_independent_of_hash_seed", "status": status, "seconds": time.perf_counter() - t0,
            "detail": detail, "reqs": ("D1",), "reach": "tested", "failure": "\n".join(errors + [f"{k}: {v}" for k, v in digests.items()]
                                                                     if not same else [])}


if __name__ == "__main__":
    main()
