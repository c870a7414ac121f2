"""The finite abstract input of one decision (DESIGN §4: ``decide() = step(abstract(claims, now, config))``).

``kernel.abstract`` *measures*: it turns validated claims and geometry into these facts (cell sets become layer
pairs, shapes become distances, claims become ages and counts, tag readings become candidate matches). It compares
nothing with a configured threshold. ``kernel.step`` *judges*: every comparison of a measurement with a threshold
of ``Limits`` (TTL, loss timeout, self tolerance, reach, envelope, duration, speeds) and every boolean a
requirement speaks of (fresh, stale, lost, self, merged, near, eligible, exempt, count error, overspeed) is decided
there, where the z3 proofs and the drift check see it (docs/PROOFS.md §1).

Every measurement is named so that a missing one reads as danger: an unmeasured distance is "near", an object
with no own-area measurement is never "self", a source never heard is lost.
"""
from __future__ import annotations

from dataclasses import dataclass, field

NO_ZONE = 99  # zone index of an object that meets no machine layer (outside every zone, still in the cell)


@dataclass(frozen=True)
class SourceFacts:
    """One configured source, measured: the age of its newest accepted claim and what that claim reports."""

    ident: str
    role: str                        # depth, person_detector, rtls, gate, machine
    required: bool
    age_ns: int | None = None        # now - t_eff of its newest accepted claim; None: never heard (C2)
    count: int | None = None         # gate: the people count of its newest claim (F2)
    speed_mps: float | None = None   # machine: the speed its newest claim reports


@dataclass(frozen=True)
class ObjectFacts:
    """One detected object, or one region of watched cells that no fresh source observes (``unobserved``)."""

    ident: str
    source: str
    # (machine layer, object layer) index pairs whose shapes meet; layer 0 is the innermost (DESIGN §3, T1).
    overlaps: frozenset[tuple[int, int]] = frozenset()
    human: bool = False             # H1: the claim itself gives human evidence (class human, the flag, a detector)
    human_from: frozenset[str] = frozenset()   # H1, H4: person detectors with a detection overlapping this one
    unobserved: bool = False        # V1: unknown object standing for unobserved watched cells
    # H4, V1: these unobserved cells are the floor the mobile machine itself hides from the depth sources (its
    # floor shadow, measured from each source's pose and height): the step attributes them to the machine only
    # while the machine is lower than the smallest person (DESIGN §3 "Blockade spaces"), else they stay unknown.
    machine_shadow: bool = False
    # T3, H4: distance from the machine's own body, and how far the detection reaches beyond it (its farthest
    # point's distance). None: the cell has no own body (nothing can be "the machine itself").
    own_gap_m: float | None = None
    own_excess_m: float = 0.0
    tag: str = ""                   # H2: a configured exception tag the kernel matched to it (a candidate match)
    tag_source: str = ""            # the tag source whose reading matched
    envelope_m: float = 0.0         # H2: radius about its centroid that holds its body (the envelope fit)
    # H3: the cells a person detector must cover (never empty where measured), and what each detector covers of
    # them; covered where the fresh detectors together cover every needed cell.
    needed_cells: int = 0
    covered_by: tuple[tuple[str, int], ...] = ()
    # H1: measured distance to each other object; an object missing here counts as alongside.
    distances: tuple[tuple[str, float], ...] = ()
    # F2: labelled human or unclassified, which may account for a counted person. False for a vehicle or machine
    # label and for unobserved cells: not counting them can only raise a people count error.
    counts_as_person: bool = False

    def distance_to(self, ident: str) -> float | None:
        return dict(self.distances).get(ident)


@dataclass(frozen=True)
class AbstractInput:
    """Everything one decision depends on besides the state machine's own memory and the timing inputs."""

    objects: tuple[ObjectFacts, ...] = ()
    sources: tuple[SourceFacts, ...] = ()     # every configured source (C2, F2, H2, H3, overspeed)
    clock_fault: bool = False                 # M1: some call's now went backwards (or was no int) since the last
    people_excluded_declared: bool = False    # H3: the cell declares people excluded by other means


@dataclass(frozen=True)
class SourceLimit:
    ident: str
    ttl_ns: int
    loss_timeout_ns: int


@dataclass(frozen=True)
class ExceptionLimit:
    """H2: a configured exception: where it holds (machine layer indices), the envelope, the maximum duration."""

    tag: str
    zones: frozenset[int]
    envelope_radius_m: float
    max_duration_ns: int


@dataclass(frozen=True)
class Limits:
    """The configured thresholds the step compares measurements with (all from the configuration)."""

    sources: tuple[SourceLimit, ...] = ()
    self_tolerance_m: float = 0.0             # T3, H4: the self band around the machine's own body
    reach_m: float = 0.0                      # H1: the human stop-layer distance K x T ("alongside")
    exceptions: tuple[ExceptionLimit, ...] = ()
    standstill_tolerance_mps: float = 0.0     # overspeed: a stopped machine's reported speed may be this much
    # H4: the machine's floor shadow is the machine's only while machine_height_m < min_person_height_m (the
    # defaults, 0 and 0, keep it unknown: an incomplete configuration reads as danger)
    machine_height_m: float = 0.0
    min_person_height_m: float = 0.0

    def source(self, ident: str) -> SourceLimit | None:
        return next((s for s in self.sources if s.ident == ident), None)

    def exception(self, tag: str) -> ExceptionLimit | None:
        """The configured exception for this tag; None for no tag ("": the configuration refuses an empty tag)."""
        return next((e for e in self.exceptions if e.tag == tag), None)


@dataclass(frozen=True)
class TimingInput:
    """The integer-nanosecond times of one decision (M1, S2, W1), and the arbiter's memories it reads."""

    now: int
    reset_edge: bool = False              # a FALSE->TRUE edge of the reset input since the last decision
    reset_clock_ok: bool = True           # False until now passes the largest now seen before a clock fault
    hold_ns: int = 1
    max_cycle_ns: int = 1
    allowed_speed_mps: float = 0.0        # the permitted speed, or the previous one while the ramp time runs
    exception_started: tuple[tuple[str, int], ...] = ()   # H2: tag -> its first exempt decision
    expired_tags: frozenset[str] = frozenset()            # H2: tags past their duration, until outside for hold

    def started_at(self, tag: str) -> int | None:
        return dict(self.exception_started).get(tag)


@dataclass(frozen=True)
class MachineState:
    """The state machine's memory between decisions."""

    state: int = 3                        # Severity.INTERLOCK (S1: always start latched)
    run_start: int | None = None          # t_c: first decide of the current unbroken clear run while in STOP
    last_decide: int | None = None
    ever_reset: bool = False              # distinguishes the start-up interlock in the reasons
    reset_in_run: bool = False            # S3: a reset edge was accepted at or after t_c (of the current run)


@dataclass(frozen=True)
class StepResult:
    machine: MachineState
    state: int
    demand: int
    reasons: tuple = field(default_factory=tuple)
    exempt: frozenset[str] = frozenset()
    human: frozenset[str] = frozenset()                  # objects judged to carry human evidence (H1)
    exempt_zones: tuple[tuple[str, int], ...] = ()       # each exempt object's zone (the muting lamp)
    fresh: frozenset[str] = frozenset()                  # sources judged fresh (C2)
    objects_judged: int = 0                              # objects that are evidence and not the machine itself
