"""Entry/exit gate people count (seed 000 §3.4, Fig. 12-13) -> ``people_count`` claims for the kernel's check F2.

Seed 000 §3.4: short-range IC tags at the entry/exit count the people entering and leaving; the host verifies the
vision detections against that count and issues "Error people count" when they disagree. Here the gate describes,
the kernel judges (F2: a count above the persons seen -> at least WARN).

Counting rule, chosen so that a missed or doubled event can only raise the count (over-counting makes the kernel
stricter; under-counting would hide a person):

* tagged entry of a tag not inside: the tag is inside;  tagged exit of a tag inside: it is not;
* tagged entry of a tag already inside (doubled read, a missed exit then re-entry, or two people on one tag) and
  tagged exit of a tag not inside (doubled read, or a missed entry): an *anomaly*; the tag's state follows the
  event and the count keeps one extra possible person per anomaly, so the kernel sees "count > persons seen" until
  an authenticated re-zero while the cell is observed empty;
* untagged passages (a beam gate, an unreadable tag) are counted +1 / -1; an untagged exit with no untagged person
  inside would make the count negative, and that is an *error state*, not zero: no claim is produced until
  re-zero, so the required source falls silent and the kernel demands STOP, then INTERLOCK (DESIGN §3 C2).

A missed entry with no later exit is invisible to the gate itself; the cameras see that person. Claims are sealed
with ``hmac`` (the kernel refuses people-count sources without it).
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field

from kernel.wire import people_count_claim, seal

ADAPTER_NAME = "people-gate/seed000-3.4"
ENTRY, EXIT = "entry", "exit"


class GateCountError(ValueError):
    """The gate's count is not defined (it would be negative): an error state until re-zero."""


@dataclass(frozen=True)
class GateEvent:
    t_ns: int
    direction: str                 # "entry" or "exit"
    tag: str | None = None         # None: an untagged passage

    def __post_init__(self) -> None:
        if isinstance(self.t_ns, bool) or not isinstance(self.t_ns, int) or self.t_ns < 0:
            raise ValueError(f"gate event t_ns must be a non-negative integer, got {self.t_ns!r}")
        if self.direction not in (ENTRY, EXIT):
            raise ValueError(f"gate event direction must be 'entry' or 'exit', got {self.direction!r}")
        if self.tag is not None and (not isinstance(self.tag, str) or not self.tag):
            raise ValueError("gate event tag must be a non-empty string or None")


@dataclass(frozen=True)
class Anomaly:
    t_ns: int
    kind: str                      # "entry of a tag already inside" / "exit of a tag not inside"
    tag: str


@dataclass
class PeopleGate:
    source: str
    key: bytes
    max_people: int = 100
    epoch: int = 0
    _inside: set = field(default_factory=set, init=False)
    _untagged: int = field(default=0, init=False)
    _anomalies: list = field(default_factory=list, init=False)
    _error: str | None = field(default=None, init=False)
    _last_t: int = field(default=-1, init=False)
    _seq: int = field(default=0, init=False)
    _events: int = field(default=0, init=False)

    def __post_init__(self) -> None:
        if not isinstance(self.key, bytes) or not self.key:
            raise ValueError("a people-count source needs a non-empty hmac key (bytes)")
        if self.max_people < 1:
            raise ValueError("max_people must be >= 1")

    # -- events -------------------------------------------------------------------------------------------------

    def record(self, event: GateEvent) -> None:
        if event.t_ns < self._last_t:
            raise ValueError(f"gate event at {event.t_ns} ns is older than the last one ({self._last_t} ns)")
        self._last_t = event.t_ns
        self._events += 1
        if event.tag is None:
            self._record_untagged(event)
        elif event.direction == ENTRY:
            if event.tag in self._inside:
                self._anomalies.append(Anomaly(event.t_ns, "entry of a tag already inside", event.tag))
            self._inside.add(event.tag)
        else:
            if event.tag not in self._inside:
                self._anomalies.append(Anomaly(event.t_ns, "exit of a tag not inside", event.tag))
            self._inside.discard(event.tag)

    def _record_untagged(self, event: GateEvent) -> None:
        if event.direction == ENTRY:
            self._untagged += 1
        elif self._untagged == 0:
            self._error = f"untagged exit at {event.t_ns} ns with no untagged person inside: count below zero"
        else:
            self._untagged -= 1

    # -- state --------------------------------------------------------------------------------------------------

    @property
    def anomalies(self) -> tuple[Anomaly, ...]:
        return tuple(self._anomalies)

    @property
    def error(self) -> str | None:
        return self._error

    def count(self) -> int:
        """People inside: tags inside + untagged inside + one possible person per anomaly (GateCountError if the
        count is undefined)."""
        if self._error:
            raise GateCountError(self._error)
        total = len(self._inside) + self._untagged + len(self._anomalies)
        if total > self.max_people:
            raise GateCountError(f"count {total} exceeds max_people {self.max_people}")
        return total

    # -- claims -------------------------------------------------------------------------------------------------

    def claim(self, t_ns: int) -> dict:
        """The sealed ``people_count`` claim at ``t_ns`` (GateCountError in the error state: no claim at all)."""
        start = time.perf_counter_ns()
        count = self.count()
        return self._sealed(t_ns, count, False, start)

    def rezero_claim(self, t_ns: int) -> dict:
        """An operator's re-zero (seed 000 §3.4 via DESIGN §3): clears tags, anomalies and the error state and asks
        the kernel to re-zero; the kernel accepts it only while the cell is observed empty, and logs it."""
        start = time.perf_counter_ns()
        self._inside.clear()
        self._untagged = 0
        self._anomalies.clear()
        self._error = None
        return self._sealed(t_ns, 0, True, start)

    def _sealed(self, t_ns: int, count: int, rezero: bool, start: int) -> dict:
        self._seq += 1
        meta = {"processing_ns": time.perf_counter_ns() - start, "adapter": ADAPTER_NAME, "frame": self._events}
        claim = people_count_claim(self.source, self.epoch, self._seq, t_ns, count, rezero, meta)
        return seal(claim, "hmac", self.key)
