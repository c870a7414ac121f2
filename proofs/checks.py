"""Checks run by ``python -m proofs`` beyond z3 and enumeration: D1 replay and the crosshair contracts."""
from __future__ import annotations


def run_all(args) -> list[dict]:
    lines = []
    from proofs import replay
    lines.append(replay.check())
    try:
        from proofs import crosshair_run
    except ImportError:
        return lines
    lines += crosshair_run.check()
    return lines
