"""The embedding API: ``Arbiter(config)``, ``submit``, ``set_reset_input``, ``decide`` (DESIGN §3 "Outputs").

The arbiter owns all memory (newest claim per source, sequence numbers, the reset level, the state machine, the
exception timers). Time is always an argument. ``submit`` and ``decide`` never raise (E2): a bad claim is rejected
with a reason, an internal error yields a latched INTERLOCK.
"""
from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass
from typing import Any

from kernel.abstract import Abstraction, CellGeometry, Context, abstract, layer_names, limits_of
from kernel.claims import Claim
from kernel.config import SCHEMA_VERSION, CellConfig
from kernel.facts import NO_ZONE, MachineState, StepResult, TimingInput
from kernel.severity import Reason, ReasonCode, Severity
from kernel.step import step
from kernel.tables import Tables
from kernel.validate import Rejection, SequenceMemory, check_claim, gap_of, seq_of


@dataclass(frozen=True)
class Verdict:
    """The kernel's answer to one submitted claim (C1)."""

    accepted: bool
    reason: Reason
    detail: str = ""
    source: str = ""
    seq: int | None = None
    gap: int = 0                # sequence numbers skipped before this claim (deletion, C3)

    def to_json(self) -> dict:
        return {"accepted": self.accepted, "reason": self.reason.name, "detail": self.detail,
                "source": self.source, "seq": self.seq, "gap": self.gap}


@dataclass(frozen=True)
class ActiveException:
    """An exception in force in this decision (DESIGN §3: the host's muting lamp, IEC 62046)."""

    tag: str
    object: str
    zone: str                 # the configured layer it is in ("" when outside every zone)
    time_left_ns: int         # until its maximum duration runs out

    def to_json(self) -> dict:
        return {"tag": self.tag, "object": self.object, "zone": self.zone, "time_left_ns": self.time_left_ns}


@dataclass(frozen=True)
class Decision:
    """One decision for the host: energy only while ``energy`` and before ``valid_until`` (E1, W1)."""

    state: Severity
    speed: float
    energy: bool
    reasons: tuple[ReasonCode, ...]
    counter: int           # decisions this arbiter has made, this one included: 1 for the first
    now: int
    valid_until: int
    demand: Severity
    config_hash: str
    schema_version: int = SCHEMA_VERSION
    exceptions: tuple[ActiveException, ...] = ()   # the active exceptions (H2): the muting lamp
    withdrawn: tuple[str, ...] = ()                # guarantees the configuration withdraws (S3, C3)

    def to_json(self) -> dict:
        return {"state": self.state.name, "speed": self.speed, "energy": self.energy,
                "reasons": [r.to_json() for r in self.reasons], "counter": self.counter, "now": self.now,
                "valid_until": self.valid_until, "demand": self.demand.name, "config_hash": self.config_hash,
                "schema_version": self.schema_version, "exceptions": [e.to_json() for e in self.exceptions],
                "withdrawn": list(self.withdrawn)}

    def canonical(self) -> str:
        """Byte-stable text of the decision (D1): replay compares these."""
        return json.dumps(self.to_json(), sort_keys=True, separators=(",", ":"), ensure_ascii=True)

    def reason_names(self) -> set[str]:
        return {r.reason.name for r in self.reasons}


class Arbiter:
    def __init__(self, config: CellConfig):
        if not isinstance(config, CellConfig):
            raise TypeError("Arbiter needs a CellConfig (use CellConfig.from_toml or from_dict)")
        self.config = config
        self.geometry = CellGeometry(config)
        self.tables = decision_tables(config)
        self.limits = limits_of(config)
        self.withdrawn = withdrawn_guarantees(config)
        self._layer_names = layer_names(config)
        self._claims: dict[str, Claim] = {}
        self._sequence: dict[str, SequenceMemory] = {}
        self._gaps: dict[str, int] = {}
        self._machine = MachineState()
        self._counter = 0
        self._max_now: int | None = None
        self._clock_fault = False
        self._fault_high_water: int | None = None
        self._reset_level = False
        self._reset_edge = False
        self._exceptions: dict[str, int] = {}      # tag -> first exempt decision (H2)
        self._expired: set[str] = set()
        self._outside_since: dict[str, int] = {}
        self._permitted_prev = 0.0
        self._speed_drop_at: int | None = None
        self._last_empty = False

    # --- the clock (M1) ------------------------------------------------------------------------------------------
    def _clock(self, now: Any) -> bool:
        """Record now; False (and a latched fault) if it is not an int or went backwards. After any clock fault a
        reset is refused until now passes the largest now seen (M1, S2)."""
        if not isinstance(now, int) or isinstance(now, bool):
            self._clock_fault = True
            self._fault_high_water = self._max_now if self._max_now is not None else self._fault_high_water
            return False
        if self._max_now is not None and now < self._max_now:
            self._clock_fault = True
            self._fault_high_water = self._max_now
            return False
        self._max_now = now
        return True

    # --- inputs ----------------------------------------------------------------------------------------------------
    def submit(self, claim: Any, now_ns: int) -> Verdict:
        """Validate and keep a claim (C1, C3). Never raises."""
        try:
            if not _is_int(now_ns):
                self._clock(now_ns)
                return Verdict(False, Reason.CLOCK_NOT_INTEGER,
                               f"now must be an int of nanoseconds, got {type(now_ns).__name__} {now_ns!r:.40}")
            if not self._clock(now_ns):
                return Verdict(False, Reason.CLOCK_BACKWARDS, f"now {now_ns!r} is before {self._max_now}")
            result = check_claim(claim, now_ns, self.config, self._sequence.get(_source_of(claim)))
            if isinstance(result, Rejection):
                return Verdict(False, result.reason, result.detail, _source_of(claim), _seq_of(claim))
            return self._accept(result)
        except Exception as exc:  # E2: never raise; the claim is simply not kept
            return Verdict(False, Reason.INTERNAL_ERROR, f"{type(exc).__name__}: {exc}", _source_of(claim))

    def _accept(self, claim: Claim) -> Verdict:
        if claim.kind == "people_count" and claim.body.rezero and not self._last_empty:
            return Verdict(False, Reason.REZERO_REFUSED, "re-zeroing needs the cell observed empty", claim.source,
                           claim.seq)
        memory = self._sequence.get(claim.source)
        gap = gap_of(claim, memory)
        detail = f"epoch {claim.epoch} re-bases the sequence" if memory and claim.epoch > memory.epoch else ""
        if claim.kind == "people_count" and claim.body.rezero:
            detail = "people count re-zeroed while the cell was observed empty"
        self._sequence[claim.source] = SequenceMemory(claim.epoch, claim.seq, claim.t_ns)
        self._gaps[claim.source] = self._gaps.get(claim.source, 0) + gap
        self._claims[claim.source] = claim            # the newest accepted snapshot replaces the older ones
        return Verdict(True, Reason.ACCEPTED, detail, claim.source, claim.seq, gap)

    def set_reset_input(self, pressed: bool, now_ns: int) -> bool:
        """The reset button as a level input, reading FALSE until first set; returns whether this call registered a
        FALSE->TRUE edge (S2, S3). Never raises.

        An edge is only registered here; it is judged at the first ``decide`` at or after it, against that
        decide's demand: accepted iff the demand is at most WARN, every required source is fresh and now has
        passed the largest now seen before any clock fault. In INTERLOCK an accepted reset leads to STOP; in STOP
        (manual restart mode) it is recorded for the current clear run. A reset never grants energy by itself."""
        try:
            if not self._clock(now_ns):
                return False
            level = pressed is True
            edge = level and not self._reset_level
            if edge:
                self._reset_edge = True
            self._reset_level = level
            return edge
        except Exception:
            self._clock_fault = True   # E2: fail towards INTERLOCK
            return False

    # --- the decision ----------------------------------------------------------------------------------------------
    def decide(self, now_ns: int) -> Decision:
        """One decision at now_ns. Never raises: an internal error yields INTERLOCK (E2)."""
        self._counter += 1
        try:
            return self._decide(now_ns)
        except Exception as exc:
            return self._internal_error(now_ns, exc)

    def _decide(self, now: int) -> Decision:
        if not _is_int(now):
            self._clock(now)
            return self._clock_not_integer(now)
        self._clock(now)
        cfg = self.config
        abstraction = abstract(cfg, self.geometry, self._context(now))
        timing = TimingInput(now, self._reset_edge, self._reset_clock_ok(now), cfg.timing.hold_ns,
                             cfg.timing.max_cycle_ns, self._allowed_speed(now),
                             tuple(sorted(self._exceptions.items())), frozenset(self._expired))
        result = step(self._machine, abstraction.facts, timing, self.tables, self.limits)
        previous_state = Severity(self._machine.state)
        self._machine = result.machine
        self._reset_edge = False
        self._clock_fault = False
        self._last_empty = result.objects_judged == 0 and not abstraction.unobserved
        active = self._active_exceptions(now, result, abstraction)
        self._remember_exceptions(now, result, abstraction)
        self._remember_speed(now, previous_state, Severity(result.state))
        return self._decision(now, Severity(result.state), Severity(result.demand), result.reasons, active)

    def _context(self, now: int) -> Context:
        return Context(now, dict(self._claims), self._permitted_speed(Severity(self._machine.state)),
                       self._clock_fault)

    def _active_exceptions(self, now: int, result: StepResult, abstraction: Abstraction):
        """Each exempt object with its tag, zone and the time left of its maximum duration (H2, IEC 62046)."""
        out = []
        for ident, zone in result.exempt_zones:
            tag = abstraction.tag_of.get(ident, "")
            rule = self.config.exception_for(tag)
            if rule is None:
                continue
            started = self._exceptions.get(tag, now)
            name = self._layer_names[zone] if 0 <= zone < len(self._layer_names) else ""
            out.append(ActiveException(tag, ident, name, rule.max_duration_ns - (now - started)))
        return tuple(out)

    def _clock_not_integer(self, now: Any) -> Decision:
        """M1: a now that is not an int is a clock fault of its own kind: INTERLOCK, latched like any clock fault."""
        self._machine = MachineState(int(Severity.INTERLOCK), None, self._machine.last_decide,
                                     self._machine.ever_reset)
        self._reset_edge = False
        self._clock_fault = False
        stamp = self._max_now or 0
        reason = ReasonCode(Severity.INTERLOCK, Reason.CLOCK_NOT_INTEGER, "clock",
                            f"now must be an int of nanoseconds, got {type(now).__name__}")
        return Decision(Severity.INTERLOCK, 0.0, False, (reason,), self._counter, stamp,
                        stamp + self.config.timing.max_cycle_ns, Severity.INTERLOCK, self.config.hash,
                        withdrawn=self.withdrawn)

    def _reset_clock_ok(self, now: int) -> bool:
        return self._fault_high_water is None or now > self._fault_high_water

    def _decision(self, now: int, state: Severity, demand: Severity, reasons, active=()) -> Decision:
        speed = {Severity.SAFE: self.config.safe_speed, Severity.WARN: self.config.warn_speed}.get(state, 0.0)
        if not reasons:
            reasons = (ReasonCode(Severity.SAFE, Reason.CLEAR, "cell"),)
        return Decision(state, speed, state.energy, tuple(reasons), self._counter, now,
                        now + self.config.timing.max_cycle_ns, demand, self.config.hash,
                        exceptions=tuple(active), withdrawn=self.withdrawn)

    def _internal_error(self, now: Any, exc: Exception) -> Decision:
        """E2: latch INTERLOCK; the arbiter keeps its memory and can be reset once the cause is gone."""
        self._machine = MachineState(int(Severity.INTERLOCK), None, self._machine.last_decide,
                                     self._machine.ever_reset)
        self._reset_edge = False
        self._last_empty = False   # F2: nothing was observed at this decision: a re-zero must not rely on the last
        stamp = now if isinstance(now, int) and not isinstance(now, bool) else (self._max_now or 0)
        reason = ReasonCode(Severity.INTERLOCK, Reason.INTERNAL_ERROR, type(exc).__name__, str(exc)[:200])
        return Decision(Severity.INTERLOCK, 0.0, False, (reason,), self._counter, stamp,
                        stamp + self.config.timing.max_cycle_ns, Severity.INTERLOCK, self.config.hash,
                        withdrawn=self.withdrawn)

    # --- memories updated after each decision -----------------------------------------------------------------------
    def _remember_exceptions(self, now: int, result: StepResult, abstraction: Abstraction) -> None:
        """H2: the maximum duration runs per tag from its first exempt decision; after it, no exception until the
        tag has been seen (by a fresh tag source) outside all zones for the hold time."""
        for ident, zone in result.exempt_zones:   # the duration runs once the exempt vehicle is in a zone
            tag = abstraction.tag_of.get(ident)
            if tag and zone != NO_ZONE:
                self._exceptions.setdefault(tag, now)
        for ident in sorted(result.human):
            tag = abstraction.tag_of.get(ident)
            if tag:
                self._expired.add(tag)          # H1: a tag matched to a human loses its exception until it leaves
        for tag, started in sorted(self._exceptions.items()):
            rule = self.config.exception_for(tag)
            if rule is not None and now - started >= rule.max_duration_ns:
                self._expired.add(tag)
        read = {tag: outside for tag, (outside, source) in abstraction.tag_outside.items() if source in result.fresh}
        for tag in sorted(set(self._outside_since) - set(read)):
            del self._outside_since[tag]        # unread is not outside: the hold restarts at the next reading
        for tag, outside in sorted(read.items()):
            if not outside:
                self._outside_since.pop(tag, None)
                continue
            since = self._outside_since.setdefault(tag, now)
            if now - since >= self.config.timing.hold_ns:
                self._exceptions.pop(tag, None)
                self._expired.discard(tag)

    def _permitted_speed(self, state: Severity) -> float:
        if self.config.machine is None:
            return 0.0
        fraction = {Severity.SAFE: self.config.safe_speed, Severity.WARN: self.config.warn_speed}.get(state, 0.0)
        return fraction * self.config.machine.max_speed_mps

    def _allowed_speed(self, now: int) -> float:
        """The permitted speed, or the previous higher one while the ramp time after a lowering runs."""
        current = self._permitted_speed(Severity(self._machine.state))
        if self._speed_drop_at is not None and now - self._speed_drop_at < self.config.timing.ramp_ns:
            return max(current, self._permitted_prev)
        return current

    def _remember_speed(self, now: int, before: Severity, after: Severity) -> None:
        old, new = self._permitted_speed(before), self._permitted_speed(after)
        if new < old:
            self._permitted_prev, self._speed_drop_at = old, now

    # --- introspection for hosts, logs and tests ---------------------------------------------------------------------
    @property
    def state(self) -> Severity:
        return Severity(self._machine.state)

    def sequence_gaps(self) -> dict[str, int]:
        return dict(sorted(self._gaps.items()))


def decision_tables(cfg: CellConfig) -> Tables:
    """The tables as loaded, in the cell's restart mode (S3), with the zones' configured names in the reasons."""
    tables = cfg.tables.with_restart_mode(cfg.restart_mode)
    if cfg.profile == "zones":
        names = tuple(z.name for z in cfg.zones)
        if len(names) == len(tables.matrix.machine_layers):
            tables = dataclasses.replace(tables, matrix=dataclasses.replace(tables.matrix, machine_layers=names))
    return tables


def withdrawn_guarantees(cfg: CellConfig) -> tuple[str, ...]:
    """What the configuration withdraws, carried by every decision (S3, C3)."""
    out = list(cfg.withdrawn_guarantees())
    if cfg.restart_mode == "automatic" and cfg.automatic_reason and not any("restart" in g for g in out):
        out.append(f"restart: automatic restart withdraws the restart interlock (S3): a person who stands unseen "
                   f"in an unwatched region is not guarded against; reason: {cfg.automatic_reason}")
    return tuple(out)


def _is_int(now: Any) -> bool:
    return isinstance(now, int) and not isinstance(now, bool)


def _source_of(claim: Any) -> str:
    value = claim.get("source") if isinstance(claim, dict) else None
    return value[:64] if isinstance(value, str) else ""


def _seq_of(claim: Any) -> int | None:
    """The seq a rejected claim states (a decimal string on the wire), for its verdict; None unless well formed."""
    return seq_of(claim)
