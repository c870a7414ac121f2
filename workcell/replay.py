"""Replay an audit log: re-run a fresh kernel on the log's claims, reset inputs and ``now`` values, and confirm every
verdict and decision is reproduced byte for byte (D1), or name the first record that differs or breaks the chain."""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from kernel import Arbiter, CellConfig, ConfigError
from workcell.audit import read_head, verify_chain


@dataclass
class ReplayResult:
    ok: bool
    decisions: int
    claims: int
    message: str
    record_index: int | None = None


def _verdict_text(verdict) -> str:
    return json.dumps(verdict, sort_keys=True, separators=(",", ":"), ensure_ascii=True)


def replay(log: Path, head: dict | None = None, require_head: bool = True) -> ReplayResult:
    log = Path(log)
    if head is None:
        head = read_head(log)
        if head is None and require_head:
            return ReplayResult(False, 0, 0, f"{log}: no head file {log}.head: truncation cannot be ruled out "
                                "(pass the head hash the run printed)")
    chain = verify_chain(log, head)
    if not chain.ok:
        return ReplayResult(False, 0, 0, f"{log}: chain broken at record {chain.record_index}: {chain.problem}",
                            chain.record_index)
    header = chain.records[0]
    try:
        cfg = CellConfig.from_dict(header["config"])
    except ConfigError as exc:
        return ReplayResult(False, 0, 0, f"{log}: record 0: configuration invalid: {exc.key}: {exc.rule}", 0)
    if cfg.hash != header.get("config_hash"):
        return ReplayResult(False, 0, 0, f"{log}: record 0: configuration hash {cfg.hash[:16]}... differs from "
                            f"the recorded {str(header.get('config_hash'))[:16]}...", 0)
    arb = Arbiter(cfg)
    decisions = claims = 0
    for rec in chain.records[1:]:
        kind, now = rec.get("type"), rec.get("now")
        if kind == "claim":
            verdict = arb.submit(rec["claim"], now).to_json()
            claims += 1
            if _verdict_text(verdict) != _verdict_text(rec["verdict"]):
                return ReplayResult(False, decisions, claims, f"{log}: record {rec['i']} (claim at now={now}): "
                                    f"verdict differs: logged {_verdict_text(rec['verdict'])} replayed "
                                    f"{_verdict_text(verdict)}", rec["i"])
        elif kind == "reset":
            arb.set_reset_input(rec["pressed"], now)
        elif kind == "decision":
            got = arb.decide(now).canonical()
            decisions += 1
            if got != rec["decision"]:
                return ReplayResult(False, decisions, claims, f"{log}: record {rec['i']} (decision at now={now}) "
                                    f"differs:\n  logged   {rec['decision']}\n  replayed {got}", rec["i"])
        elif kind == "note":
            continue
        else:
            return ReplayResult(False, decisions, claims, f"{log}: record {rec['i']}: unknown type {kind!r}",
                                rec["i"])
    return ReplayResult(True, decisions, claims, f"{log}: {chain.count} records, chain intact (head "
                        f"{chain.head[:16]}...), {claims} verdicts and {decisions} decisions reproduced byte for byte")
