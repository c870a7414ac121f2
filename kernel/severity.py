"""States, severities and reason codes (DESIGN §3 "States", "Outputs"; S1, A1).

States are ordered by severity so that combining demands is ``max`` (the PX4 failsafe pattern). Reason codes are a
typed enum with stable names: the names are the wire/audit vocabulary and must never be renamed or reused.
"""
from __future__ import annotations

from dataclasses import dataclass
from enum import Enum, IntEnum


class Severity(IntEnum):
    """S1: SAFE < WARN < STOP < INTERLOCK. The zero value is the least severe; every default is INTERLOCK."""

    SAFE = 0
    WARN = 1
    STOP = 2
    INTERLOCK = 3

    @property
    def energy(self) -> bool:
        """E1 (decision part): energy only in SAFE or WARN."""
        return self <= Severity.WARN


class Reason(Enum):
    """Why a decision or a verdict is what it is. Value = the requirement it serves."""

    # --- decisions -------------------------------------------------------------------------------------
    CLEAR = "A1"                      # nothing demands more than SAFE
    STARTUP = "S1"                    # the arbiter starts latched in INTERLOCK
    AWAITING_RESET = "S2"             # INTERLOCK is latched; only an accepted reset edge leaves it
    RESET_ACCEPTED = "S2"
    RESET_REFUSED = "S2"
    HOLD_RUNNING = "S2"               # in STOP, clear demand, restart rule not yet satisfied
    SOURCE_STALE = "C2"               # a required source has no fresh claim
    SOURCE_LOST = "C2"                # a required source silent for loss_timeout
    CLOCK_BACKWARDS = "M1"
    CYCLE_GAP = "W1"
    OVERSPEED = "T2"                  # a mobile machine reports more than the permitted speed after the ramp
    OVERLAP = "T1"                    # a machine layer meets an object layer (severity from the matrix)
    MERGED_DETECTION = "T3"           # a detection extends beyond the machine's own area: object-area overlap
    UNOBSERVED = "V1"                 # watched cells no fresh source observes: an unknown object
    PEOPLE_COUNT_ERROR = "F2"
    EXCEPTION_GRANTED = "H2"
    EXCEPTION_CANCELLED_HUMAN = "H1"
    EXCEPTION_CANCELLED_PERSON_NEAR = "H1"
    EXCEPTION_CANCELLED_NO_DETECTOR = "H3"
    INTERNAL_ERROR = "E2"
    # --- claim verdicts (C1, C3) -----------------------------------------------------------------------
    ACCEPTED = "C1"
    NOT_A_CLAIM = "C1"
    SCHEMA = "C1"
    VERSION = "C1"
    UNKNOWN_SOURCE = "C3"             # masquerade by an unconfigured sender
    WRONG_KIND = "C1"
    BOUNDS = "C1"
    INTEGRITY_MISSING = "C3"
    CRC_MISMATCH = "C3"               # corruption
    HMAC_MISMATCH = "C3"              # corruption or masquerade
    EPOCH_BACKWARDS = "C3"
    SEQ_REPEATED = "C3"               # repetition
    SEQ_OUT_OF_ORDER = "C3"           # insertion / resequencing
    TIME_BACKWARDS = "C3"             # a newer sequence number with an older sampling time
    FUTURE_TIMESTAMP = "C3"           # t ahead of now beyond the skew bound
    DELAYED = "C3"                    # already stale on arrival
    REZERO_REFUSED = "F2"
    # --- added later (names are stable; appended so that no existing name moves) --------------------------
    CLOCK_NOT_INTEGER = "M1"          # a now that is not an int of nanoseconds: a clock fault of its own kind

    # Enum members with equal values would alias; make every member unique by its name.
    def __new__(cls, requirement: str):
        obj = object.__new__(cls)
        obj._value_ = f"{len(cls.__members__)}:{requirement}"
        obj.requirement = requirement
        return obj


@dataclass(frozen=True)
class ReasonCode:
    """One reason: what (``reason``), about what (``subject``: an object, zone, source or rule), and how bad."""

    severity: Severity
    reason: Reason
    subject: str = ""
    detail: str = ""

    @property
    def requirement(self) -> str:
        return self.reason.requirement

    def sort_key(self) -> tuple:
        """Most severe first, then by stable names: the order of reasons is part of the deterministic output (D1)."""
        return (-int(self.severity), self.reason.name, self.subject, self.detail)

    def to_json(self) -> dict:
        return {"severity": self.severity.name, "reason": self.reason.name, "subject": self.subject,
                "detail": self.detail, "requirement": self.requirement}
