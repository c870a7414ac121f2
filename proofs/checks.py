"""Checks run by ``python -m proofs`` beyond the property proofs and the enumeration: the arbiter's start-up (S1, z3
over a real Arbiter's memory and loaded tables), the kernel functions checked over every class of their input
(``proofs.bounded``), the D1 replay and the crosshair contracts."""
from __future__ import annotations


def run_all(args) -> list[dict]:
    lines = []
    from proofs import bounded, replay, startup
    lines.append(startup.check())
    lines += bounded.check()
    lines.append(replay.check())
    try:
        from proofs import crosshair_run
    except ImportError:
        return lines
    lines += crosshair_run.check()
    return lines
