"""The finite abstract input of one decision (DESIGN §4: ``decide() = step(abstract(claims, now, config))``).

``kernel.abstract`` turns validated claims and geometry into these facts; ``kernel.step`` reads nothing else. Every
field is named so that its zero value is the *safe* reading for a proof of safety: e.g. ``detector_covers=False``
withholds an exception, ``human=False`` is only ever reached when no source reported human evidence.
"""
from __future__ import annotations

from dataclasses import dataclass, field

NO_ZONE = 99  # zone index of an object that meets no machine layer (outside every zone, still in the cell)


@dataclass(frozen=True)
class ObjectFacts:
    """One detected object, or one region of watched cells that no fresh source observes (``unobserved``)."""

    ident: str
    source: str
    # (machine layer, object layer) index pairs whose shapes meet; layer 0 is the innermost (DESIGN §3, T1).
    overlaps: frozenset[tuple[int, int]] = frozenset()
    merged: bool = False            # T3: detection extends beyond the machine's own area
    human: bool = False             # H1: human evidence from any fresh source
    unobserved: bool = False        # V1: unknown object standing for unobserved watched cells
    candidate: bool = False         # H2: a configured exception tag matched to it (zone, envelope, duration checked)
    tag: str = ""                   # the matched exception tag, if any
    detector_covers: bool = False   # H3: a fresh person detector covers its cells
    near: frozenset[str] = frozenset()  # H1: objects within the human stop-layer distance of it
    # F2: a human or unclassified detection, which may account for a counted person. False for a vehicle or machine
    # label and for unobserved cells: not counting them can only raise a people count error.
    counts_as_person: bool = False


@dataclass(frozen=True)
class AbstractInput:
    """Everything one decision depends on besides the state machine's own memory and the timing inputs."""

    objects: tuple[ObjectFacts, ...] = ()
    stale_sources: tuple[str, ...] = ()   # required sources with no fresh claim (C2)
    lost_sources: tuple[str, ...] = ()    # required sources silent for loss_timeout, or never heard (C2)
    clock_fault: bool = False             # M1: some call's now went backwards since the last decision
    overspeed: bool = False               # a mobile machine reports more than permitted after the ramp
    people_count: int | None = None       # F2: the highest fresh people count, None if no count source is fresh
    counts_fresh_zero: bool = False       # every people-count source fresh and reading zero (at least one exists)
    people_excluded_declared: bool = False  # H3: the cell declares people excluded by other means


@dataclass(frozen=True)
class TimingInput:
    """The integer-nanosecond times of one decision (M1, S2, W1)."""

    now: int
    reset_edge: bool = False              # a FALSE->TRUE edge of the reset input since the last decision
    reset_clock_ok: bool = True           # False until now passes the largest now seen before a clock fault
    evidence_since: int | None = None     # oldest of the required sources' newest fresh t_eff (None: some lacks one)
    hold_ns: int = 1
    max_cycle_ns: int = 1


@dataclass(frozen=True)
class MachineState:
    """The state machine's memory between decisions."""

    state: int = 3                        # Severity.INTERLOCK (S1: always start latched)
    run_start: int | None = None          # t_c: first decide of the current unbroken clear run while in STOP
    last_decide: int | None = None
    ever_reset: bool = False              # distinguishes the start-up interlock in the reasons


@dataclass(frozen=True)
class StepResult:
    machine: MachineState
    state: int
    demand: int
    reasons: tuple = field(default_factory=tuple)
    exempt: frozenset[str] = frozenset()
