"""Follow the records of an audit log or a live feed with a shadow arbiter (DESIGN §8 "Live view").

Records are those the audit log writes (docs/AUDIT_LOG.md): ``header`` (the configuration and its hash), ``claim``
(arrival ``now``, the claim as submitted, the kernel's verdict; the simulator), ``datagram`` (arrival ``now``, the
bytes as received in ``raw``, the verdict; ``safeconfirm serve``, format version 2), ``reset``, ``decision``
(canonical JSON, with serve's published ``output``) and ``note``; other types are ignored. A version 2 header
carries key fingerprints, not keys: the follower then needs the cell's kernel configuration (``config=``), whose
hash must equal the header's. The follower feeds claims, resets and decides to its own ``Arbiter`` at the recorded times, as replay
does, and so can ask the kernel for the geometry of each decision (``kernel_adapter.judge``).

The recorded decision is the truth shown on the page. The shadow arbiter's decision must equal it byte for byte; if
it ever differs (a record was lost on the way, a different kernel, a different configuration) the follower is *out
of step*: from then on it draws no per-object geometry, only the recorded decisions, and says why.
"""
from __future__ import annotations

import base64
import binascii
import json
from dataclasses import dataclass, field

from kernel import Arbiter, CellConfig, ConfigError
from kernel.arbiter import withdrawn_guarantees
from workcell.view.drawing import drawing, nearest_distance, static_drawing
from workcell.view.kernel_adapter import judge


def _no_constant(name: str):
    raise ValueError(f"{name} is not JSON")


def redact(config: dict) -> dict:
    """The configuration without key material: a key is shown only as its SHA-256 fingerprint (C4)."""
    import hashlib

    def walk(value):
        if isinstance(value, dict):
            out = {}
            for k, v in value.items():
                if k == "key_hex" and isinstance(v, str):
                    try:
                        out[k] = "sha256:" + hashlib.sha256(bytes.fromhex(v)).hexdigest()[:16]
                    except ValueError:
                        out[k] = "sha256:?"
                else:
                    out[k] = walk(v)
            return out
        if isinstance(value, list):
            return [walk(v) for v in value]
        return value
    return walk(config)


def meta_of(cfg: CellConfig, title: str = "") -> dict:
    """What the page shows about the configuration: hash, restart mode, withdrawn guarantees, sources."""
    withdrawn = list(withdrawn_guarantees(cfg))     # the kernel's list, the one every Decision carries (S3, C3)
    return {"name": cfg.name, "title": title, "profile": cfg.profile, "config_hash": cfg.hash,
            "restart_mode": cfg.restart_mode, "withdrawn_guarantees": withdrawn,
            "danger_distance_mm": round(cfg.danger_distance_mm, 1) if cfg.profile == "zones" else None,
            "response_time_ms": round(cfg.timing.response_time_s * 1000, 1),
            "sources": [{"id": s.id, "role": s.role, "required": s.required, "integrity": s.integrity,
                         "ttl_ms": (s.ttl_ns or cfg.timing.ttl_ns) / 1e6,
                         "loss_timeout_ms": (s.loss_timeout_ns or cfg.timing.loss_timeout_ns) / 1e6}
                        for s in cfg.sources],
            "exceptions": [{"tag": e.tag, "zones": list(e.zones), "max_duration_ms": e.max_duration_ns / 1e6}
                           for e in cfg.exceptions],
            "static": static_drawing(cfg)}


@dataclass
class SourceStats:
    newest_t_eff: int | None = None
    epoch: int | None = None
    seq: int | None = None
    accepted: int = 0
    rejected: dict = field(default_factory=dict)      # reason -> count


class Follower:
    """Feed records one at a time; ``feed`` returns a frame for every decision record."""

    def __init__(self, config: dict | None = None, title: str = ""):
        self.cfg: CellConfig | None = None
        self.arbiter: Arbiter | None = None
        self.title = title
        self.sources: dict[str, SourceStats] = {}
        self.out_of_step = ""
        self.records = 0
        self.meta: dict | None = None
        self.keypoints: dict = {}          # source -> the newest 3D keypoints record (seed 002's 3D view)
        self.fixed = config is not None    # the host gave the configuration (with keys): headers are only checked
        self.problem = ""
        if config is not None:
            self._configure(config, None)

    def _configure(self, config: dict, recorded_hash: str | None) -> None:
        self.cfg = CellConfig.from_dict(config)
        if recorded_hash is not None and self.cfg.hash != recorded_hash:
            raise ConfigError("header.config_hash", "the configuration's hash differs from the recorded one")
        self.arbiter = Arbiter(self.cfg)
        self.sources = {s.id: SourceStats() for s in self.cfg.sources}
        self.out_of_step = ""
        self.meta = meta_of(self.cfg, self.title)

    def lost_records(self, count: int) -> None:
        """Records were dropped before they reached the follower: its arbiter can no longer be trusted to match."""
        if count and not self.out_of_step:
            self.out_of_step = f"{count} records were dropped before reaching the view"

    def feed(self, record: dict, with_geometry: bool = True) -> dict | None:
        self.records += 1
        kind = record.get("type")
        if kind == "header":
            self.title = record.get("scenario") or record.get("cell") or self.title
            self._header(record)
            return None
        if self.arbiter is None:
            return None
        now = record.get("now")
        if kind == "claim":
            self._claim(record, now)
        elif kind == "reset":
            if not self.out_of_step:
                self.arbiter.set_reset_input(bool(record.get("pressed")), now)
        elif kind == "decision":
            return self._decision(record, now, with_geometry)
        elif kind == "datagram":
            self._datagram(record, now)
        elif kind == "keypoints":
            self._keypoints(record)
        elif kind == "gap":                            # serve lost records: the shadow can no longer follow
            self.lost_records(int(record.get("lost", 1)) if isinstance(record.get("lost"), int) else 1)
        return None

    def _header(self, record: dict) -> None:
        recorded_hash = record.get("config_hash")
        if self.fixed:
            if recorded_hash is not None and recorded_hash != self.cfg.hash:
                self.out_of_step = "the log's configuration hash differs from the configuration given to the view"
            self.meta = meta_of(self.cfg, self.title)
            return
        try:
            self._configure(record["config"], recorded_hash)
        except (ConfigError, KeyError, TypeError) as exc:
            self.cfg = self.arbiter = None
            self.problem = (f"the log's configuration cannot be loaded ({exc}); a version 2 log carries key "
                            "fingerprints: give the cell file (--cell)")
            self.meta = {"name": "?", "title": self.title, "error": self.problem, "withdrawn_guarantees": [],
                         "config_hash": recorded_hash, "restart_mode": "?", "static": None}

    def _datagram(self, record: dict, now: int) -> None:
        """serve's record of a received datagram: a claim is parsed from the bytes as received and submitted; other
        kinds (a reset, which a ``reset`` record follows, or bytes that did not parse) are only counted."""
        verdict = record.get("verdict") or {}
        if record.get("kind") != "claim":
            if not verdict.get("accepted"):
                stats = self.sources.setdefault("(unparsed)", SourceStats())
                reason = verdict.get("reason", "?")
                stats.rejected[reason] = stats.rejected.get(reason, 0) + 1
            return
        try:
            claim = json.loads(base64.b64decode(record.get("raw", ""), validate=True), parse_constant=_no_constant)
        except (binascii.Error, ValueError, TypeError):
            self.out_of_step = f"a claim datagram at now={now} does not parse as the claim serve accepted"
            return
        self._claim({"claim": claim, "verdict": verdict}, now)

    def _keypoints(self, record: dict) -> None:
        """Display only (never given to the arbiter): a keypoint adapter's 3D keypoints, bounded in size."""
        persons = record.get("persons")
        if not isinstance(persons, list) or len(persons) > 16:
            return
        clean = []
        for p in persons:
            pts = p.get("points") if isinstance(p, dict) else None
            if not isinstance(pts, list) or len(pts) > 64:
                continue
            good = [[float(v) for v in q] for q in pts if isinstance(q, list) and len(q) == 3
                    and all(isinstance(v, (int, float)) and not isinstance(v, bool) and abs(v) < 1e3 for v in q)]
            clean.append({"person": str(p.get("person", ""))[:64], "points": good})
        self.keypoints[str(record.get("source", ""))[:64]] = {"now": record.get("now"), "persons": clean}

    def _claim(self, record: dict, now: int) -> None:
        claim, verdict = record.get("claim"), record.get("verdict") or {}
        source = verdict.get("source") or (claim.get("source") if isinstance(claim, dict) else "") or "?"
        stats = self.sources.setdefault(source, SourceStats())
        if verdict.get("accepted"):
            stats.accepted += 1
            t = claim.get("t_ns") if isinstance(claim, dict) else None
            if isinstance(t, str) and t.lstrip("-").isdigit() and len(t.lstrip("-")) <= 19:   # the wire's decimal
                t = int(t)                                                                    # string (may be < 0)
            if isinstance(t, int):
                stats.newest_t_eff = min(t, now)
            stats.epoch, stats.seq = claim.get("epoch"), claim.get("seq")
        else:
            reason = verdict.get("reason", "?")
            stats.rejected[reason] = stats.rejected.get(reason, 0) + 1
        if not self.out_of_step:
            ours = self.arbiter.submit(claim, now).to_json()
            if json.dumps(ours, sort_keys=True) != json.dumps(verdict, sort_keys=True):
                self.out_of_step = f"verdict at now={now} differs from the recorded one"

    def _decision(self, record: dict, now: int, with_geometry: bool) -> dict:
        recorded = json.loads(record["decision"])
        model = health = None
        if not self.out_of_step:
            judged = judge(self.arbiter, now, with_geometry)
            health = judged.health
            if judged.decision.canonical() != record["decision"]:
                self.out_of_step = f"decision {recorded.get('counter')} at now={now} differs from the recorded one"
            elif with_geometry:
                model = drawing(self.cfg, judged.geometry, recorded, judged.exceptions)
        if model is None:
            model = drawing(self.cfg, None, recorded, ())
            if self.out_of_step:
                model["geometry_problem"] = "view out of step with the arbiter: " + self.out_of_step
        if isinstance(record.get("output"), dict):     # what serve published (it may withhold energy, e.g. LOG_BEHIND)
            out = record["output"]
            model["output"] = {"energy": out.get("energy") is True, "state": str(out.get("state", "")),
                               "serve_reasons": [str(r) for r in out.get("serve_reasons", [])][:16]}
        near = nearest_distance(self.cfg, model) if model["geometry_ok"] else None
        # each person's keypoints carry the time of the frame they come from (held while younger than the TTL, so
        # up to a TTL older than this decision): the page says which frame it draws, not only which decision
        keypoints = [{**p, "t_ns": k["now"]} for k in self.keypoints.values() for p in k["persons"]
                     if isinstance(k["now"], int) and 0 <= now - k["now"] < self.cfg.timing.ttl_ns]
        return {"t_ns": now, "record": record.get("i"), "drawing": model, "nearest_m": near, "keypoints3d": keypoints,
                "sources": self.source_table(now, None if self.out_of_step else health), "point": {"t_ns": now, "state": recorded["state"],
                                                             "speed": recorded["speed"], "nearest_m": near}}

    def source_table(self, now: int, health=None) -> list[dict]:
        """Per source: its age (now - t_eff of its newest accepted claim, as the follower saw it), epoch, sequence
        and rejections; its status is the kernel's judgement (``kernel.step.source_health``, C2), "unknown" when
        the view has none (out of step)."""
        rows = []
        for s in self.cfg.sources:
            st = self.sources.get(s.id, SourceStats())
            ttl = s.ttl_ns or self.cfg.timing.ttl_ns
            loss = s.loss_timeout_ns or self.cfg.timing.loss_timeout_ns
            age = None if st.newest_t_eff is None else now - st.newest_t_eff
            if health is None:
                status = "unknown"
            elif s.id in health.fresh:
                status = "fresh"
            elif s.id in health.lost:
                status = "lost"
            elif s.id in health.stale:
                status = "stale"
            else:
                status = "not-fresh"          # an optional source: the kernel judges only its freshness
            rows.append({"id": s.id, "role": s.role, "required": s.required,
                         "age_ms": None if age is None else round(age / 1e6, 1), "ttl_ms": ttl / 1e6,
                         "loss_timeout_ms": loss / 1e6, "status": status, "epoch": st.epoch, "seq": st.seq,
                         "accepted": st.accepted, "rejected": dict(sorted(st.rejected.items()))})
        return rows
