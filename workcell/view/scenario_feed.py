"""``safeconfirm view --scenario NAME``: a bundled scenario run in real time behind the page.

The simulated sensors and perception adapters of ``workcell.pipeline`` are slower than real time on a small machine,
so the scenario is first simulated into an audit log. Then a fresh ``Arbiter`` runs in real time (times a speed
factor): each claim is submitted, each reset set and each decision made when the wall clock reaches its recorded
``now``, and the records the audit log would write are offered to the view (``LiveView.offer``), exactly as
``safeconfirm serve`` does from its log-writer side. The arbiter runs on the calling thread; the view on its own.
``PacedRun.lateness_ns`` records how late each decide ran against its schedule (the cycle jitter figure). Display-only
records (seed 002's 3D keypoints, ``workcell.view.keypoints3d``) are offered at their times beside the audit records.
"""
from __future__ import annotations

import heapq
import json
import time
from pathlib import Path

from kernel import Arbiter, CellConfig


def resolve(name: str) -> Path:
    """A bundled scenario by name, file stem or unique prefix of either; or a TOML file path."""
    from workcell import scenario
    path = Path(name)
    if path.suffix == ".toml" and path.exists():
        return path
    found = []
    for p in scenario.bundled():
        scen_name = scenario.load(p).name
        if name in (scen_name, p.stem):
            return p
        if scen_name.startswith(name) or p.stem.startswith(name) or p.stem.startswith(name.replace("-", "_")):
            found.append(p)
    if len(found) == 1:
        return found[0]
    names = ", ".join(sorted(p.stem for p in scenario.bundled()))
    raise LookupError(f"no single bundled scenario matches {name!r}" + (f" ({len(found)} do)" if found else "")
                      + f"; bundled: {names}")


def simulate(path: Path, out_dir: Path):
    """The scenario simulated into an audit log; and the scenario (its cell's configuration with the keys: the
    log carries only key fingerprints, C4)."""
    from workcell import pipeline, scenario
    scen = scenario.load(path)
    result = pipeline.run(scen, out_dir)
    return result.log, scen


class PacedRun:
    """``config``: the cell's configuration with its keys (its hash must be the log's); without it, the log's own
    header must carry keys (a log whose sources have no keys, or one written before keys were fingerprinted)."""

    def __init__(self, log: Path, view, speed: float = 1.0, config: CellConfig | None = None, display=()):
        if not 0 < speed <= 100:
            raise ValueError("speed must be in (0, 100]")
        self.records = [json.loads(line) for line in open(log)]
        self.display = sorted(display, key=lambda r: r["now"])   # display-only records (3D keypoints), by time
        self.view, self.speed = view, speed
        header = self.records[0]
        self.cfg = config if config is not None else CellConfig.from_dict(header["config"])
        if self.cfg.hash != header.get("config_hash"):
            raise ValueError(f"{log}: the configuration's hash differs from the log's")
        self.arbiter = Arbiter(self.cfg)
        self.lateness_ns: list[int] = []
        self.decide_ns: list[int] = []
        self.decisions: list[dict] = []

    def run(self, stop=None) -> None:
        # the view's shadow arbiter needs the keys to verify the seals, as serve's view feed gives them (in memory)
        header = {k: v for k, v in self.records[0].items() if k not in ("i", "prev")}
        header["config"] = self.cfg.raw
        self.view.offer(header)
        start = time.perf_counter_ns()
        # display-only records go to the view at their time, never to the arbiter (claims first at equal times)
        for rec in heapq.merge(self.records[1:], self.display, key=lambda r: r["now"]):
            if stop is not None and stop.is_set():
                return
            kind, now = rec.get("type"), rec.get("now")
            target = start + int(now / self.speed)
            wait = target - time.perf_counter_ns()
            if wait > 0:
                time.sleep(wait / 1e9)
            if kind == "claim":
                verdict = self.arbiter.submit(rec["claim"], now).to_json()
                self.view.offer({"type": "claim", "now": now, "claim": rec["claim"], "verdict": verdict})
            elif kind == "reset":
                self.arbiter.set_reset_input(rec["pressed"], now)
                self.view.offer({"type": "reset", "now": now, "pressed": rec["pressed"]})
            elif kind == "decision":
                t0 = time.perf_counter_ns()
                decision = self.arbiter.decide(now)
                t1 = time.perf_counter_ns()
                self.lateness_ns.append(t1 - target)
                self.decide_ns.append(t1 - t0)
                self.decisions.append({"now": now, "state": decision.state.name, "wall_ns": t1})
                self.view.offer({"type": "decision", "now": now, "decision": decision.canonical()})
            elif kind == "keypoints":
                self.view.offer(rec)
            elif kind == "note":
                self.view.offer({"type": "note", "now": now, "text": rec.get("text", "")})
