"""Replay an audit log (docs/AUDIT_LOG.md): re-run a fresh kernel on the log's inputs at their logged times and
confirm every verdict and decision byte for byte (D1), or name the record and field of the first defect.

Inputs are the datagrams as received (serve) or the claims as submitted (simulator), the reset inputs, and the
``now`` of every decision. The configuration comes from the cell file (``cell=``), whose hash must equal the log's:
the log itself carries only key fingerprints, never keys (C4). Replay never raises: every defect is a message.
"""
from __future__ import annotations

import base64
import binascii
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from kernel import Arbiter, CellConfig, ConfigError
from workcell.audit import read_head, verify_chain


@dataclass
class ReplayResult:
    ok: bool
    decisions: int
    claims: int
    message: str
    record_index: int | None = None


class Defect(Exception):
    def __init__(self, index: Any, kind: Any, text: str):
        super().__init__(f"record {index} ({kind}): {text}")
        self.index = index if isinstance(index, int) else None


def _verdict_text(verdict) -> str:
    return json.dumps(verdict, sort_keys=True, separators=(",", ":"), ensure_ascii=True)


def _int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


_KINDS = {"int": (_int, "an integer"), "str": (lambda v: isinstance(v, str), "a string"),
          "bool": (lambda v: isinstance(v, bool), "a boolean"), "dict": (lambda v: isinstance(v, dict), "an object"),
          "any": (lambda v: True, "present")}


def need(rec: dict, name: str, kind: str = "any"):
    """The field's value, or a Defect naming the record and the field."""
    if name not in rec:
        raise Defect(rec.get("i"), rec.get("type"), f"field {name!r} is missing")
    check, what = _KINDS[kind]
    if not check(rec[name]):
        raise Defect(rec.get("i"), rec.get("type"), f"field {name!r} must be {what}, not {type(rec[name]).__name__}")
    return rec[name]


def _has_keys(value) -> tuple[bool, bool]:
    """(carries key_hex, carries key fingerprints) anywhere inside."""
    text = json.dumps(value)
    return '"key_hex"' in text, '"key_sha256"' in text


# --- the configuration ------------------------------------------------------------------------------------------------
def _configure(header: dict, cell: Path | None):
    """(CellConfig, ServeConfig or None, warnings). Defects name record 0's field."""
    from workcell.serve.config import load_cell, redact, split_cell
    warnings = []
    logged_config = need(header, "config", "dict")
    logged_hash = need(header, "config_hash", "str")
    with_keys, with_prints = _has_keys(logged_config)
    if with_keys:
        warnings.append("record 0 carries keys (key_hex): a log written before keys were fingerprinted; treat "
                        "those keys as disclosed")
    serve_cfg = None
    if cell is not None:
        try:
            text = Path(cell).read_text()
        except OSError as exc:
            raise Defect(0, "header", f"cannot read the cell file {cell}: {exc.strerror}") from None
        try:
            cfg, serve_cfg = load_cell(text)
        except ConfigError as exc:
            raise Defect(0, "header", f"the cell file {cell} is invalid: {exc.key}: {exc.rule}") from None
        if header.get("writer") != "serve":
            serve_cfg = None
        if redact(cfg.raw) != redact(logged_config):
            raise Defect(0, "header", f"field 'config' differs from the cell file {cell} (its hash "
                         f"{cfg.hash[:16]}..., the log's {logged_hash[:16]}...)")
    elif header.get("writer") == "serve":
        raise Defect(0, "header", "a serve log is replayed with its cell file: pass --cell CELL.toml (the log "
                     "holds key fingerprints, the cell the keys)")
    else:
        source = logged_config
        if with_prints:
            source = _scenario_config(header)
            if source is None:
                raise Defect(0, "header", "the configuration holds key fingerprints: pass --cell with the cell "
                             "(or the scenario's merged cell) that holds the keys")
        try:
            kernel_part, _ = split_cell(source)
            cfg = CellConfig.from_dict(kernel_part)
        except ConfigError as exc:
            raise Defect(0, "header", f"field 'config' is invalid: {exc.key}: {exc.rule}") from None
        if with_prints and redact(cfg.raw) != redact(logged_config):
            raise Defect(0, "header", "field 'config' differs from the bundled scenario's cell")
    if cfg.hash != logged_hash:
        raise Defect(0, "header", f"field 'config_hash': the configuration hashes to {cfg.hash[:16]}..., the log "
                     f"says {logged_hash[:16]}...")
    if serve_cfg is not None and header.get("serve_hash") != serve_cfg.hash:
        raise Defect(0, "header", f"field 'serve_hash': the cell's [serve] section hashes to "
                     f"{serve_cfg.hash[:16]}..., the log says {str(header.get('serve_hash'))[:16]}...")
    return cfg, serve_cfg, warnings


def _scenario_config(header: dict):
    """A simulator log names its bundled scenario: its merged cell (keys included) is rebuilt from it."""
    name = header.get("scenario_file")
    if not isinstance(name, str):
        return None
    try:
        from workcell import scenario
        for path in scenario.bundled():
            if Path(path).name == name:
                return scenario.load(str(path)).cell_dict
    except Exception:      # a scenario that no longer loads cannot supply the keys
        return None
    return None


# --- the replay ---------------------------------------------------------------------------------------------------------
class _Replayer:
    def __init__(self, cfg, serve_cfg, writer: str):
        from workcell.serve import messages
        self.messages = messages
        self.arb = Arbiter(cfg)
        self.serve_cfg = serve_cfg
        self.writer = writer
        self.decisions = self.claims = 0
        self.reset_memory = messages.ResetMemory()
        self.pending_reset: bool | None = None
        self.last_counter = 0
        self.shut_down = False

    def record(self, rec: dict) -> None:
        kind = need(rec, "type", "str")
        if self.shut_down and kind not in ("log_status", "drops", "segment", "note"):
            raise Defect(rec["i"], kind, "a record after the shutdown record")
        handler = getattr(self, "_" + kind, None)
        if handler is None or kind.startswith("_"):
            raise Defect(rec["i"], kind, f"field 'type': unknown record type {kind!r}")
        handler(rec)

    # simulator records
    def _claim(self, rec):
        now = need(rec, "now", "int")
        if "claim" not in rec:
            if "unencodable" in rec:
                raise Defect(rec["i"], "claim", "field 'claim' could not be written as JSON (kept as base64 text in "
                             "'unencodable'): this input cannot be replayed")
            need(rec, "claim")
        verdict = self.arb.submit(rec["claim"], now).to_json()
        self._compare_verdict(rec, verdict)

    def _reset(self, rec):
        now = need(rec, "now", "int")
        pressed = need(rec, "pressed", "bool")
        if self.writer == "serve":
            if self.pending_reset is None or self.pending_reset != pressed:
                raise Defect(rec["i"], "reset", "field 'pressed' does not follow from the preceding reset datagram")
            self.pending_reset = None
        self.arb.set_reset_input(pressed, now)

    def _decision(self, rec):
        now = need(rec, "now", "int")
        logged = need(rec, "decision", "str")
        got = self.arb.decide(now).canonical()
        self.decisions += 1
        if got != logged:
            raise Defect(rec["i"], "decision", f"field 'decision' differs at now={now}:\n  logged   {logged}\n"
                         f"  replayed {got}")
        if self.writer == "serve":
            self._check_output(rec, json.loads(got).get("energy") is True)

    def _check_output(self, rec, kernel_energy: bool):
        out = need(rec, "output", "dict")
        for name, kind in (("counter", "int"), ("energy", "bool"), ("state", "str")):
            check, what = _KINDS[kind]
            if name not in out:
                raise Defect(rec["i"], rec["type"], f"field 'output.{name}' is missing")
            if not check(out[name]):
                raise Defect(rec["i"], rec["type"], f"field 'output.{name}' must be {what}")
        reasons = out.get("serve_reasons")
        if not isinstance(reasons, list):
            raise Defect(rec["i"], rec["type"], "field 'output.serve_reasons' must be a list")
        if out["energy"] and not kernel_energy:
            raise Defect(rec["i"], rec["type"], "field 'output.energy': energy published without the kernel's permit")
        if kernel_energy and not out["energy"] and not reasons:
            raise Defect(rec["i"], rec["type"], "field 'output.energy': energy withheld without a serve reason")
        if out["counter"] <= self.last_counter:
            raise Defect(rec["i"], rec["type"], f"field 'output.counter' {out['counter']} does not advance")
        self.last_counter = out["counter"]

    def _note(self, rec):
        need(rec, "text", "str")

    # serve records
    def _datagram(self, rec):
        now = need(rec, "now", "int")
        kind = need(rec, "kind", "str")
        verdict = need(rec, "verdict", "dict")
        try:
            raw = base64.b64decode(need(rec, "raw", "str"), validate=True)
        except (binascii.Error, ValueError):
            raise Defect(rec["i"], "datagram", "field 'raw' is not base64") from None
        m, limit = self.messages, self.serve_cfg.max_datagram_bytes if self.serve_cfg else 65507
        if kind == "claim":
            obj, why = m.parse_claim(raw, limit)
            if obj is None:
                raise Defect(rec["i"], "datagram", f"field 'raw' does not parse as the claim serve accepted ({why})")
            self._compare_verdict(rec, self.arb.submit(obj, now).to_json())
        elif kind == "reset":
            if self.serve_cfg is None or self.serve_cfg.reset is None:
                replayed, why = None, "RESET_NOT_CONFIGURED"
            else:
                replayed, why = m.check_reset(raw, self.serve_cfg.reset.source, self.serve_cfg.reset.key,
                                              self.reset_memory)
            if (replayed is not None) != (verdict.get("accepted") is True) or \
                    (replayed is None and not str(verdict.get("reason", "")).startswith(why.partition(":")[0])):
                raise Defect(rec["i"], "datagram", f"field 'verdict': logged {_verdict_text(verdict)}, replayed "
                             f"{'accepted' if replayed is not None else why}")
            self.pending_reset = replayed
        elif kind == "unparsed":
            if rec.get("raw_truncated"):
                if not _int(rec.get("raw_len")) or rec["raw_len"] <= limit:
                    raise Defect(rec["i"], "datagram", "field 'raw_len' does not exceed the datagram bound")
                return
            obj, why = m.parse_claim(raw, limit)
            if obj is not None or not why.startswith(str(verdict.get("reason"))):
                raise Defect(rec["i"], "datagram", f"field 'verdict': logged {verdict.get('reason')}, replayed "
                             f"{why or 'parses'}")
        else:
            raise Defect(rec["i"], "datagram", f"field 'kind': unknown kind {kind!r}")

    def _compare_verdict(self, rec, verdict):
        logged = need(rec, "verdict", "dict")
        self.claims += 1
        if _verdict_text(verdict) != _verdict_text(logged):
            raise Defect(rec["i"], rec["type"], f"field 'verdict' differs at now={rec['now']}: logged "
                         f"{_verdict_text(logged)} replayed {_verdict_text(verdict)}")

    def _shutdown(self, rec):
        need(rec, "now", "int")
        out = need(rec, "output", "dict")
        if out.get("energy") is not False:
            raise Defect(rec["i"], "shutdown", "field 'output.energy' must be false")
        self._check_output(rec, False)
        self.shut_down = True

    def _gap(self, rec):
        lost = rec.get("lost")
        raise Defect(rec["i"], "gap", f"{lost} records were lost ({rec.get('reason')}) between now="
                     f"{rec.get('first_now')} and now={rec.get('last_now')}: the decisions after it cannot be "
                     "reproduced (energy was withheld while the log was unavailable)")

    def _log_status(self, rec):
        need(rec, "now", "int")

    def _drops(self, rec):
        need(rec, "counts", "dict")

    def _segment(self, rec):
        need(rec, "segment", "int")


def replay(log: Path, head: dict | None = None, require_head: bool = True, cell: Path | None = None) -> ReplayResult:
    log = Path(log)
    try:
        return _replay(log, head, require_head, cell)
    except Defect as exc:
        return ReplayResult(False, 0, 0, f"{log}: {exc}", exc.index)
    except Exception as exc:    # a defect replay did not foresee is still a message, never a traceback
        return ReplayResult(False, 0, 0, f"{log}: cannot replay: {type(exc).__name__}: {exc}")


def _replay(log: Path, head, require_head, cell) -> ReplayResult:
    if head is None:
        head = read_head(log)
        if head is None and require_head:
            return ReplayResult(False, 0, 0, f"{log}: no head file {log}.head: truncation cannot be ruled out "
                                "(pass the head hash the run printed or published)")
    chain = verify_chain(log, head)
    if not chain.ok:
        return ReplayResult(False, 0, 0, f"{log}: chain broken at record {chain.record_index}: {chain.problem}",
                            chain.record_index)
    header = chain.records[0]
    cfg, serve_cfg, warnings = _configure(header, cell)
    r = _Replayer(cfg, serve_cfg, header.get("writer", "simulator"))
    for rec in chain.records[1:]:
        try:
            r.record(rec)
        except Defect as exc:
            return ReplayResult(False, r.decisions, r.claims, f"{log}: {exc}", exc.index)
    notes = list(warnings)
    if chain.uncommitted:
        notes.append(f"{chain.uncommitted} records were written after the last commit (replayed too)")
    if header.get("writer") == "serve" and not r.shut_down:
        notes.append("no shutdown record: the log ends where serve stopped abruptly (crash or kill -9); what "
                     "followed the last commit is lost")
    return ReplayResult(True, r.decisions, r.claims, f"{log}: {chain.count} records, chain intact (head "
                        f"{chain.head[:16]}...), {r.claims} verdicts and {r.decisions} decisions reproduced byte "
                        "for byte" + "".join(f"; {n}" for n in notes))
