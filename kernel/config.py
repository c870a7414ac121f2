"""Cell configuration: parsed from TOML text or a dict, checked completely before an arbiter may start (E2).

Every refusal names the key and the rule it breaks (``ConfigError``); ``CellConfig.problems(text)`` lists every
refusal of a file, section by section, and ``from_toml`` / ``from_dict`` raise the first. Every number is bounded
to a physical range before it is converted or used, so no value can overflow anything downstream (item 8 of the
hardening issue: no raw ``OverflowError``). Times are written in integer milliseconds and held in integer
nanoseconds. Keys never leave the configuration: outputs carry their SHA-256 fingerprint (C4). Nothing here reads
a file or the environment: the host passes the text.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import tomllib
from dataclasses import asdict, dataclass, field
from functools import cached_property
from typing import Any, Callable, Mapping

from kernel.severity import Severity
from kernel.tables import (ZONE_KIND_SEVERITY, Matrix, Rule, RULES, Tables, default_matrix, matrix_problems,
                           validate_tables)
from models.geometry import Shape, contains
from models.grid import Grid
from models.motion import MAX_SAGITTA_M, ROUNDING_M
from models import iso13855

SCHEMA_VERSION = 1
MS = 1_000_000  # ns per ms
ROLES = {"depth": "objects", "person_detector": "objects", "rtls": "tags", "gate": "people_count",
         "machine": "machine_state"}
ALWAYS_REQUIRED = ("depth", "gate", "machine")  # C2: their silence could hide danger
# C4 (DESIGN §3): sources whose claims can make a decision less strict other than by clearing cells they observed.
RELAXING_ROLES = {"rtls": "tag sources grant exceptions",
                  "person_detector": "a person detector's coverage makes an unclassified object eligible (H3)",
                  "gate": "people-count sources validate the people-excluded declaration and re-zero (F2)",
                  "machine": "a mobile machine's state decides what is the machine itself (H4)"}

# --- physical ranges: every number is bounded before it is converted or used (E2) ------------------------------
MAX_TIME_MS = 600_000            # 10 minutes: no arbiter time (TTL, hold, timeouts, durations) is longer
MAX_MUTING_MS = 600_000          # H2: PLCopen's muting blocks cap MaxMutingTime at 10 minutes
MAX_COORD_M = 1000.0             # a cell floor lies within +-1 km of its origin
MAX_LENGTH_M = 100.0             # radii, machine dimensions, margins
MAX_POLYGON_POINTS = 64
MAX_ZONES = 32                   # H2: zone indexes 0..31 stay clear of facts.NO_ZONE, "outside every zone"
MAX_SELF_TOLERANCE_M = 0.10      # H4: a band that cannot hide a person's torso seen from above
MIN_PERSON_DIAMETER_M = 0.2      # S3: the smallest person a cell may assume, seen from above
FIT_TOL_M = 1e-9                 # S3: a disc this close to fitting counts as fitting (sound: "a person fits")
MAX_REASON_CHARS = 512
MAX_KEY_HEX = 256                # 128-byte HMAC keys at most
# Limits: (default, upper bound). C4: validation work is bounded by these, so they are bounded too.
LIMIT_BOUNDS: dict[str, tuple[int | float, int | float]] = {
    "max_objects": (256, 4096), "max_points": (64, 1024), "max_tags": (64, 1024), "max_people": (1000, 100_000),
    "max_object_speed_mps": (10.0, 50.0), "max_id_len": (64, 256), "max_radius_m": (5.0, 100.0),
    "max_claim_bytes": (262_144, 4_194_304)}


class ConfigError(ValueError):
    """An invalid cell: ``key`` is the dotted path of the offending entry, ``rule`` the rule it breaks."""

    def __init__(self, key: str, rule: str):
        super().__init__(f"{key}: {rule}")
        self.key, self.rule = key, rule


# --- typed sections --------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Timing:
    ttl_ns: int
    loss_timeout_ns: int
    hold_ns: int
    max_cycle_ns: int
    skew_ns: int
    output_latency_ns: int
    stopping_time_ns: int
    perception_delay_ns: int
    ramp_ns: int
    cycle_ns: int = 0          # the live loop's decide period ([timing] cycle_ms); 0 here means max_cycle / 2
    max_source_ttl_ns: int = 0           # bound on a source's own ttl_ms (default: ttl_ms)
    max_source_loss_timeout_ns: int = 0  # bound on a source's own loss_timeout_ms (default: loss_timeout_ms)
    required_ttl_ns: int = 0   # the largest TTL among the required sources (set by the parser; enters ΣT)

    @property
    def sigma_ttl_ns(self) -> int:
        """The TTL term of ΣT: the largest TTL of any required source, never below the cell's ttl_ms (Z1)."""
        return max(self.ttl_ns, self.required_ttl_ns)

    @property
    def response_time_s(self) -> float:
        """Z1: ΣT = TTL + skew + max_cycle + output latency + stopping time + perception delay (DESIGN §3)."""
        return iso13855.total_response_time_s(self.sigma_ttl_ns / 1e9, self.skew_ns / 1e9, self.max_cycle_ns / 1e9,
                                              self.output_latency_ns / 1e9, self.stopping_time_ns / 1e9,
                                              self.perception_delay_ns / 1e9)


@dataclass(frozen=True)
class Source:
    id: str
    role: str
    kind: str
    required: bool
    integrity: str
    key: bytes | None = field(repr=False)   # C4: never printed; outputs carry ``key_fingerprint``
    origin: tuple[float, float] = (0.0, 0.0)
    position_error_m: float = 0.05
    position_error_per_m: float = 0.01
    ttl_ns: int = 0            # this source's TTL (C2); the parser always sets it (the cell's [timing] by default)
    loss_timeout_ns: int = 0   # this source's loss timeout (C2); the parser always sets it
    masquerade_withdrawn_reason: str = ""   # C3/C4: why a crc32 / none source may go without masquerade detection
    height_m: float | None = None   # a depth source's mounting height above the floor: the machine's shadow (H4)

    @property
    def key_fingerprint(self) -> str | None:
        """SHA-256 of the key, hex: what logs, outputs and error texts carry instead of the key (C4)."""
        return hashlib.sha256(self.key).hexdigest() if self.key is not None else None


@dataclass(frozen=True)
class Zone:
    name: str
    kind: str          # interlock | danger | warning
    shape: Shape


@dataclass(frozen=True)
class ExceptionRule:
    tag: str
    zones: tuple[str, ...]
    allow_danger: bool
    envelope_radius_m: float
    shadow_allowance_m: float
    max_duration_ns: int
    shadow_reason: str = ""    # the risk assessment that lets a person-sized shadow allowance be blind (S3)


@dataclass(frozen=True)
class MachineSpec:
    """Blockade profile: the mobile machine (seed 000's AGV)."""

    source: str
    length_m: float
    width_m: float
    max_speed_mps: float
    reaction_time_s: float
    deceleration_mps2: float
    stop_margin_m: float
    warning_margin_m: float
    warning_time_s: float
    height_m: float = 0.5               # for the machine's own shadow (DESIGN §3 "Blockade spaces")
    standstill_tolerance_mps: float = 0.02  # overspeed rule's bound for a stopped machine's reported speed (<= 0.05)
    holonomic: bool = False             # may its velocity point away from its heading (sideways motion)?
    max_yaw_rate_rps: float = 1.0       # the largest yaw rate the machine can produce


@dataclass(frozen=True)
class Limits:
    max_objects: int = 256
    max_points: int = 64
    max_tags: int = 64
    max_people: int = 1000
    max_object_speed_mps: float = 10.0
    max_id_len: int = 64
    max_radius_m: float = 5.0
    max_claim_bytes: int = 262_144      # C4: a claim's canonical size bound, checked before anything is hashed


@dataclass(frozen=True)
class CellConfig:
    name: str
    profile: str                      # "zones" (seed 001) or "blockade" (seed 000)
    timing: Timing
    safe_speed: float
    warn_speed: float
    grid: Grid
    machine_position: tuple[float, float]
    zones: tuple[Zone, ...]           # zones profile, innermost first
    mask: Shape | None                # the robot's own working volume: not watched (convex, as given)
    self_tolerance_m: float
    machine: MachineSpec | None       # blockade profile
    watched: tuple[Shape, ...]        # extra watched areas (blockade profile)
    person_speed_mps: float           # K of ISO 13855 for the people's stop layer
    person_response_s: float          # T for the people's stop layer (>= ΣT)
    person_warning_margin_m: float
    class_margins: tuple[tuple[str, float], ...]
    sources: tuple[Source, ...]
    exceptions: tuple[ExceptionRule, ...]
    tag_max_speed_mps: float
    count_error_severity: Severity
    people_excluded: bool
    limits: Limits
    tables: Tables
    approach: tuple[tuple[str, Any], ...]
    raw: Mapping[str, Any] = field(repr=False, compare=False, default_factory=dict)
    restart_mode: str = "manual"          # S3: "manual" (default) or "automatic"
    automatic_reason: str = ""            # S3: the integrator's risk assessment that allows "automatic"
    min_person_diameter_m: float = 0.3    # S3: the smallest person the cell assumes, seen from above
    min_person_height_m: float = 1.0      # H4: the smallest person's height (the machine's shadow rule)

    # -- derived -------------------------------------------------------------------------------------------------
    @cached_property
    def hash(self) -> str:
        """SHA-256 of the canonical JSON of the configuration as given: every decision carries it."""
        text = json.dumps(self.raw, sort_keys=True, separators=(",", ":"), ensure_ascii=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()

    def redacted_raw(self) -> dict[str, Any]:
        """The configuration as given, with every ``key_hex`` replaced by ``key_sha256`` (for logs and outputs, C4)."""
        out = json.loads(json.dumps(dict(self.raw), default=str))
        for entry in out.get("sources", []) if isinstance(out.get("sources"), list) else []:
            if isinstance(entry, dict) and isinstance(entry.get("key_hex"), str):
                entry["key_sha256"] = hashlib.sha256(bytes.fromhex(entry.pop("key_hex"))).hexdigest()
        return out

    def source(self, source_id: str) -> Source | None:
        return next((s for s in self.sources if s.id == source_id), None)

    @property
    def required_sources(self) -> tuple[Source, ...]:
        return tuple(s for s in self.sources if s.required)

    def class_margin(self, cls: str) -> float:
        return dict(self.class_margins).get(cls, 0.0)

    def exception_for(self, tag: str) -> ExceptionRule | None:
        return next((e for e in self.exceptions if e.tag == tag), None)

    @property
    def danger_distance_mm(self) -> float:
        """Z1: the ISO 13855 minimum distance for the declared approach and this cell's ΣT."""
        return minimum_distance_mm(dict(self.approach), self.timing.response_time_s)

    def person_hiding_places(self) -> list[str]:
        """S3: every unwatched region inside the watched area that can hold a disc of min_person_diameter_m."""
        return person_hiding_places(self)

    def withdrawn_guarantees(self) -> list[str]:
        """What check-config, the decision table header and each decision must say is not guaranteed (C3, S3, H2)."""
        out = []
        for s in self.sources:
            if s.integrity == "none":
                out.append(f"source {s.id}: integrity 'none' withdraws corruption and masquerade detection"
                           + (f" ({s.masquerade_withdrawn_reason})" if s.masquerade_withdrawn_reason else ""))
            elif s.integrity == "crc32":
                out.append(f"source {s.id}: integrity 'crc32' withdraws masquerade detection "
                           f"({s.masquerade_withdrawn_reason})")
        if self.restart_mode == "automatic" and self.automatic_reason:
            out.append(f"restart: automatic restart withdraws the restart interlock (S3) ({self.automatic_reason})")
        for e in self.exceptions:
            if e.shadow_reason:
                out.append(f"exception {e.tag}: shadow allowance {e.shadow_allowance_m} m is a blind region while "
                           f"muted (H2, S3) ({e.shadow_reason})")
        return out

    # -- loading -------------------------------------------------------------------------------------------------
    @staticmethod
    def from_toml(text: str) -> "CellConfig":
        """The checked cell, or the first ``ConfigError`` of ``problems(text)``."""
        return CellConfig.from_dict(_load_toml(text))

    @staticmethod
    def from_dict(data: Mapping[str, Any]) -> "CellConfig":
        parser = _Parser(data)
        cfg = parser.cell()
        if parser.errors or cfg is None:
            raise parser.errors[0] if parser.errors else ConfigError("<root>", "not a valid cell")
        return cfg

    @staticmethod
    def problems(text: str) -> list[ConfigError]:
        """Every refusal of a cell file (empty when it is valid): each section is checked even when an earlier one
        failed; a section that needs a failed one (sources need [timing], zones need sources) is skipped."""
        try:
            data = _load_toml(text)
        except ConfigError as exc:
            return [exc]
        return CellConfig.problems_of(data)

    @staticmethod
    def problems_of(data: Mapping[str, Any]) -> list[ConfigError]:
        parser = _Parser(data)
        parser.cell()
        return parser.errors


def _load_toml(text: str) -> Mapping[str, Any]:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError("<toml>", f"not valid TOML: {exc}") from None


def minimum_distance_mm(approach: Mapping[str, Any], response_time_s: float) -> float:
    kind = approach["kind"]
    if kind == "normal":
        return iso13855.minimum_distance_normal(response_time_s, approach["resolution_mm"])
    c_mm = max(850.0, 1200.0 - 0.4 * approach["height_mm"])  # seed 001 eq. 1, C at least 850 mm
    return iso13855.minimum_distance_seed001(approach["K_mm_s"], [response_time_s], c_mm, approach["S_R_mm"],
                                             approach["S_T_mm"], approach["S_W_mm"])


# --- S3: can a person stand unseen? --------------------------------------------------------------------------------
def region_holds_disc(region: Shape, diameter_m: float) -> bool:
    """S3: can a closed disc of ``diameter_m`` lie wholly inside the closed convex ``region``?

    Contract (the requirement, checked by crosshair and a brute-force oracle in tests/kernel/test_config_restart.py):
    if this returns False, then for every centre (x, y) the disc of radius diameter_m / 2 there is not contained
    in the region. Sound in that direction: a disc within FIT_TOL_M of fitting counts as fitting.

    Why this is exact: region = core + disc(r) with a convex core, so a disc of radius R fits iff a disc of radius
    R - r fits in the core (support functions add), i.e. iff the core eroded by R - r is not empty. The erosion of
    a convex polygon is the intersection of its edge half-planes, each moved inward by R - r; a point or a segment
    erodes to nothing for any R - r > 0.
    """
    need = diameter_m / 2 - region.radius - FIT_TOL_M
    if need <= 0:
        return True
    core = region.core
    if len(core) < 3:
        return False
    remaining = list(core)
    for a, b in zip(core, core[1:] + core[:1]):
        length = math.hypot(b[0] - a[0], b[1] - a[1])
        nx, ny = -(b[1] - a[1]) / length, (b[0] - a[0]) / length     # inward normal of a CCW polygon
        remaining = _clip_half_plane(remaining, nx, ny, nx * a[0] + ny * a[1] + need)
        if not remaining:
            return False
    return True


def _clip_half_plane(points: list[tuple[float, float]], nx: float, ny: float,
                     offset: float) -> list[tuple[float, float]]:
    """The part of a convex polygon (or point, or segment) where nx * x + ny * y >= offset (Sutherland-Hodgman)."""
    out = []
    for i, p in enumerate(points):
        q = points[(i + 1) % len(points)]
        fp, fq = nx * p[0] + ny * p[1] - offset, nx * q[0] + ny * q[1] - offset
        if fp >= 0:
            out.append(p)
        if (fp >= 0) != (fq >= 0):
            t = fp / (fp - fq)
            out.append((p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])))
    return out


def region_holds_visible_half(region: Shape, diameter_m: float) -> bool:
    """S3, H4: can the part of a person a depth camera sees lie wholly inside the closed convex ``region``? The
    kernel judges "the machine itself" on a detection's visible part (``kernel.abstract.own_measurement``); of a
    person of diameter d a camera sees at least the half facing it, a half-disc of width d and depth d / 2. Two
    necessary conditions for it to fit, so that False means it never fits (an upper bound: it may say True where it
    does not quite fit): the region holds the half-disc's inscribed disc (diameter d / 2), and its diameter (the
    largest distance between two of its points) reaches the half-disc's width d."""
    core = region.core
    span = max((math.hypot(p[0] - q[0], p[1] - q[1]) for p in core for q in core), default=0.0) + 2 * region.radius
    return region_holds_disc(region, diameter_m / 2) and span + FIT_TOL_M >= diameter_m


def band_holds_visible_half(width_m: float, diameter_m: float) -> bool:
    """S3, H4: the visible half of a person (depth d / 2) fits a band of constant width beside the machine's body
    iff the band is at least d / 2 wide (the band runs along the whole perimeter, longer than any person's width)."""
    return diameter_m / 2 <= width_m + FIT_TOL_M


def band_holds_disc(width_m: float, diameter_m: float) -> bool:
    """S3: a band of constant width around a convex shape (the self band, a shadow allowance beyond an envelope)
    holds a disc iff the disc is no wider than the band."""
    return diameter_m <= width_m + FIT_TOL_M


def pose_lag_reach_m(cfg: CellConfig) -> float:
    """S3, H4 (DESIGN §3 "pose lag"): how far beyond the reported body the machine's own area can reach while every
    source is fresh. A detection is compared with the body moved to the detection's sampling time
    (``MachineLayers.own_area``, ``models.motion.pose_region``); both sampling times lie in (now - TTL, now + skew]
    of their sources, so they differ by less than the largest TTL among the machine and object sources plus the
    skew. Over that lag no point of the body moves further than the speed bound (the machine's maximum speed, which
    is at least the permitted one the kernel uses) times the lag, plus its half diagonal times the turn at the yaw
    rate bound, plus the region's arc and rounding allowances. An upper bound: it may list a hiding place the
    region cannot quite hold, never miss one (a wider band only asks for a reason or a manual restart)."""
    spec = cfg.machine
    involved = [s.ttl_ns for s in cfg.sources if s.id == spec.source or s.role in ("depth", "person_detector")]
    lag_s = (max(involved, default=cfg.timing.ttl_ns) + cfg.timing.skew_ns) / 1e9
    speed = max(spec.max_speed_mps, cfg.safe_speed * spec.max_speed_mps, spec.standstill_tolerance_mps)
    turn = min(spec.max_yaw_rate_rps * lag_s, math.pi)
    return speed * lag_s + math.hypot(spec.length_m, spec.width_m) / 2 * turn + MAX_SAGITTA_M + ROUNDING_M


def person_hiding_places(cfg: CellConfig) -> list[str]:
    """S3: the unwatched regions inside the watched area that can hold a person (a disc of min_person_diameter_m).

    * the masked envelope with its self band (zones profile): a detection whose visible part lies inside mask +
      self_tolerance_m is the robot itself, and the cells inside the mask are not watched at all;
    * the self band around a mobile machine's body (blockade profile), of width self_tolerance_m plus the pose lag
      (``pose_lag_reach_m``): a detection without human evidence wholly inside it is the machine itself (H4);
    * each exception's shadow allowance: the band of width shadow_allowance_m beyond the vehicle's envelope, blind
      while the exception holds.
    """
    d = cfg.min_person_diameter_m
    places = []
    # The self judgement reads a detection's visible part (H4): what must fit is the half of a person a camera sees.
    if cfg.mask is not None and region_holds_visible_half(cfg.mask.dilate(cfg.self_tolerance_m), d):
        places.append(f"the masked envelope with its {cfg.self_tolerance_m} m self band")
    if cfg.machine is not None:
        lag = pose_lag_reach_m(cfg)
        if band_holds_visible_half(cfg.self_tolerance_m + lag, d):
            places.append(f"the machine's {cfg.self_tolerance_m} m self band, widened by up to {lag:.3f} m of pose "
                          f"lag")
    for e in cfg.exceptions:
        if band_holds_disc(e.shadow_allowance_m, d):
            places.append(f"exception {e.tag}'s {e.shadow_allowance_m} m shadow allowance")
    return places


# --- the parser: strict, every key known, every value checked ---------------------------------------------------
_FAILED = object()   # a section that could not be parsed: sections that need it are skipped (problems())


def _is_mm(value: float) -> bool:
    """Is value (metres) an exact multiple of a millimetre, as written in decimal? (WIRE_FORMAT grid rule). The
    grid's own formula (``models.grid.whole_millimetres``: the double nearest to a whole number of millimetres;
    the grid also bounds the floor, which the parser reports as a range error), so that the parser refuses, under
    the key at fault, exactly what the grid would: a tolerance here once passed 0.2000000001 and left the grid to
    refuse it naming ``cell.floor``."""
    return isinstance(value, (int, float)) and math.isfinite(value) and round(value * 1000) / 1000 == value


def _convex_as_given(points: list[tuple[float, float]]) -> bool:
    """Is the polygon, in the order given, a simple convex polygon (either orientation; collinear points allowed)?
    Every turn has the same sign and the turning adds up to one full circle."""
    n = len(points)
    signs, total = set(), 0.0
    for i in range(n):
        a, b, c = points[i], points[(i + 1) % n], points[(i + 2) % n]
        e1, e2 = (b[0] - a[0], b[1] - a[1]), (c[0] - b[0], c[1] - b[1])
        if e1 == (0.0, 0.0) or e2 == (0.0, 0.0):
            return False   # a repeated point
        cross = e1[0] * e2[1] - e1[1] * e2[0]
        if cross:
            signs.add(cross > 0)
        total += math.atan2(cross, e1[0] * e2[0] + e1[1] * e2[1])
    return len(signs) == 1 and abs(abs(total) - 2 * math.pi) < 1e-6


class _Parser:
    def __init__(self, data: Mapping[str, Any]):
        self.data = data
        self.errors: list[ConfigError] = []

    def attempt(self, read: Callable[..., Any], *args) -> Any:
        """Run one section's reader; record its ConfigError and carry on (problems() reports every section)."""
        if any(a is _FAILED for a in args):
            return _FAILED
        try:
            return read(*args)
        except ConfigError as exc:
            self.errors.append(exc)
            return _FAILED

    # generic readers
    @staticmethod
    def table(data: Any, key: str, allowed: set[str]) -> Mapping[str, Any]:
        if not isinstance(data, Mapping):
            raise ConfigError(key, "must be a table")
        unknown = sorted(set(data) - allowed)
        if unknown:
            raise ConfigError(f"{key}.{unknown[0]}", f"unknown key (allowed: {', '.join(sorted(allowed))})")
        return data

    @staticmethod
    def get(data: Mapping, key: str, path: str, kind, default=..., check=None, rule=""):
        if key not in data:
            if default is ...:
                raise ConfigError(f"{path}.{key}", "is required")
            return default
        value = data[key]
        is_number = isinstance(value, (int, float)) and not isinstance(value, bool)
        if kind is float and is_number and isinstance(value, int):
            if abs(value) > 10 ** 15:   # before float(): a 400-digit int would overflow (E2)
                raise ConfigError(f"{path}.{key}", rule or "out of range")
            value = float(value)
        ok_type = isinstance(value, kind) and not (isinstance(value, bool) and kind is not bool)
        if not ok_type:
            raise ConfigError(f"{path}.{key}", f"must be {getattr(kind, '__name__', kind)}")
        if isinstance(value, float) and not math.isfinite(value):
            raise ConfigError(f"{path}.{key}", "must be finite")
        if check is not None and not check(value):
            raise ConfigError(f"{path}.{key}", rule)
        return value

    def number(self, data, key, path, lo, hi, default=..., *, lo_open=False, unit="m"):
        """A float in [lo, hi] (or (lo, hi] with lo_open): every physical quantity is read through here."""
        low = f"{lo} < value" if lo_open else f"{lo}"
        rule = f"must be {low} <= {hi} {unit}" if lo_open else f"must be {lo}..{hi} {unit}"
        ok = (lambda v: lo < v <= hi) if lo_open else (lambda v: lo <= v <= hi)
        return self.get(data, key, path, float, default, ok, rule)

    def ms(self, data, key, path, default=..., positive=True, most=MAX_TIME_MS):
        # No 0 = disabled: a time of 0 or less is a configuration error (DESIGN §3 "Freshness").
        if positive:
            rule = f"must be > 0 (0 never means disabled) and <= {most} ms"
            check = lambda v: 0 < v <= most  # noqa: E731
        else:
            rule = f"must be 0..{most} ms"
            check = lambda v: 0 <= v <= most  # noqa: E731
        return self.get(data, key, path, int, default, check, rule) * MS

    def point(self, value, path) -> tuple[float, float]:
        if (not isinstance(value, list) or len(value) != 2
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and abs(v) <= MAX_COORD_M
                           for v in value)):   # abs first: isfinite() of a 400-digit int overflows; NaN fails it
            raise ConfigError(path, f"must be [x, y] with finite numbers within +-{MAX_COORD_M:.0f} m")
        return (float(value[0]), float(value[1]))

    def shape(self, data: Mapping, path: str, convex_only: bool = False) -> Shape:
        if "circle" in data:
            c = data["circle"]
            if not isinstance(c, list) or len(c) != 3:
                raise ConfigError(f"{path}.circle", "must be [x, y, radius]")
            x, y = self.point(c[:2], f"{path}.circle")
            r = self.get({"r": c[2]}, "r", f"{path}.circle", float, check=lambda v: 0 < v <= MAX_LENGTH_M,
                         rule=f"radius must be 0 < r <= {MAX_LENGTH_M:.0f} m")
            return Shape.circle(x, y, r)
        if "polygon" in data:
            pts = data["polygon"]
            if not isinstance(pts, list) or not 3 <= len(pts) <= MAX_POLYGON_POINTS:
                raise ConfigError(f"{path}.polygon", f"must list 3..{MAX_POLYGON_POINTS} [x, y] points")
            points = [self.point(p, f"{path}.polygon[{i}]") for i, p in enumerate(pts)]
            if convex_only and not _convex_as_given(points):
                # Hulling a mask would enlarge the unwatched region: a person in its notch would be ignored.
                raise ConfigError(f"{path}.polygon", "must be a convex polygon, its points in order (a non-convex "
                                  "mask is never replaced by its hull: that would stop watching its notches, V1)")
            shape = Shape.hull(points)
            if len(shape.core) < 3:
                raise ConfigError(f"{path}.polygon", "must enclose an area (its points are collinear)")
            return shape
        raise ConfigError(path, "needs a shape: circle = [x, y, r] or polygon = [[x, y], ...]")

    # sections
    def cell(self) -> CellConfig | None:
        if not isinstance(self.data, Mapping):
            self.errors.append(ConfigError("<root>", "configuration must be a table"))
            return None
        d = self.attempt(self.table, self.data, "<root>",
                         {"schema_version", "name", "profile", "timing", "speeds", "cell", "approach", "people",
                          "class_margins", "zones", "mask", "machine", "watched", "sources", "exceptions",
                          "people_count", "limits", "matrix", "restart"})
        if d is _FAILED:
            d = {k: v for k, v in self.data.items() if isinstance(k, str)}
        top = self.attempt(self.top, d)
        profile = top[1] if top is not _FAILED else _FAILED
        timing = self.attempt(self.timing, d.get("timing"))
        speeds = self.attempt(self.speeds, d.get("speeds"))
        floor = self.attempt(self.floor, d.get("cell"))
        approach = self.attempt(self.approach, d.get("approach"))
        margins = self.attempt(self.class_margins, d.get("class_margins", {}))
        restart = self.attempt(self.restart, d.get("restart", {}))
        sources = self.attempt(self.sources, d.get("sources"), profile, timing)
        if timing is not _FAILED and sources is not _FAILED:
            # Z1: ΣT takes the largest TTL among the required sources (per-source ttl_ms).
            required = [s.ttl_ns for s in sources if s.required]
            timing = dataclasses.replace(timing, required_ttl_ns=max(required, default=0))
        people = self.attempt(self.people, d.get("people", {}), timing)   # the people's T >= ΣT (Z1)
        geometry = self.attempt(self.geometry, d, profile, sources)
        zones = geometry[0] if geometry is not _FAILED else _FAILED
        exceptions = self.attempt(self.exceptions, d.get("exceptions", []), zones, profile)
        count = self.attempt(self.people_count, d.get("people_count", {}), sources)
        limits = self.attempt(self.limits, d.get("limits", {}))
        tables = self.attempt(self.decision_tables, d.get("matrix"), profile, zones, count)
        parts = (top, timing, speeds, floor, approach, people, margins, restart, sources, geometry, exceptions, count,
                 limits, tables)
        if any(p is _FAILED for p in parts):
            return None
        (name, profile), (safe, warn), (grid, machine_position, self_tol) = top, speeds, floor
        person_speed, person_response_s, warn_margin, person_diameter, person_height = people
        zones, mask, machine, watched = geometry
        (exception_rules, tag_speed), (severity, excluded) = exceptions, count
        cfg = CellConfig(name, profile, timing, safe, warn, grid, machine_position, zones, mask, self_tol, machine,
                         watched, person_speed, person_response_s, warn_margin, margins, sources, exception_rules,
                         tag_speed, Severity[severity], excluded, limits, tables, tuple(sorted(approach.items())),
                         raw=json.loads(json.dumps(dict(self.data), default=str)), restart_mode=restart[0],
                         automatic_reason=restart[1], min_person_diameter_m=person_diameter,
                         min_person_height_m=person_height)
        for check in (self.check_danger_zone, self.check_shadow_allowances, self.check_restart_mode,
                      self.check_machine_shadow):
            self.attempt(check, cfg)
        return None if self.errors else cfg

    def top(self, d) -> tuple[str, str]:
        self.get(d, "schema_version", "<root>", int, check=lambda v: v == SCHEMA_VERSION,
                 rule=f"must be {SCHEMA_VERSION}")
        name = self.get(d, "name", "<root>", str, check=lambda v: 0 < len(v) <= 128, rule="1..128 characters")
        profile = self.get(d, "profile", "<root>", str, check=lambda v: v in ("zones", "blockade"),
                           rule="must be 'zones' or 'blockade'")
        return name, profile

    def people(self, data, timing: Timing):
        people = self.table(data, "people", {"approach_speed_mps", "response_time_ms", "warning_margin_m",
                                             "min_person_diameter_m", "min_person_height_m"})
        person_speed = self.get(people, "approach_speed_mps", "people", float, 1.6, lambda v: 1.6 <= v <= 10.0,
                                "must be 1.6..10.0 m/s (ISO 13855 walking speed at least)")
        # No time is 0: the default is ΣT; a given response time is > 0 and at least ΣT (Z1).
        person_response = self.get(people, "response_time_ms", "people", int, None,
                                   lambda v: 0 < v <= MAX_TIME_MS,
                                   f"must be > 0 (0 never means disabled) and <= {MAX_TIME_MS} ms")
        sigma_t_s = timing.response_time_s
        if person_response is not None and person_response / 1000 < sigma_t_s:
            raise ConfigError("people.response_time_ms", f"must be >= ΣT = {sigma_t_s * 1000:.0f} ms (Z1)")
        person_response_s = max(person_response / 1000, sigma_t_s) if person_response is not None else sigma_t_s
        warn_margin = self.number(people, "warning_margin_m", "people", 0.0, 20.0, 1.0)
        person_diameter = self.number(people, "min_person_diameter_m", "people", MIN_PERSON_DIAMETER_M, 1.0, 0.3,
                                      unit="m (S3)")
        person_height = self.number(people, "min_person_height_m", "people", 0.5, 2.5, 1.0, unit="m (H4)")
        return person_speed, person_response_s, warn_margin, person_diameter, person_height

    def class_margins(self, data):
        margins = self.table(data, "class_margins", {"human", "vehicle", "machine", "unknown"})
        return tuple(sorted((k, self.get(margins, k, "class_margins", float, check=lambda v: 0 <= v <= 20.0,
                                         rule="must be 0..20.0 m (a class can only enlarge margins)"))
                            for k in margins))

    def timing(self, data) -> Timing:
        t = self.table(data if data is not None else {}, "timing",
                       {"ttl_ms", "loss_timeout_ms", "hold_ms", "max_cycle_ms", "skew_ms", "output_latency_ms",
                        "stopping_time_ms", "perception_delay_ms", "ramp_ms", "cycle_ms", "max_source_ttl_ms",
                        "max_source_loss_timeout_ms"})
        timing = Timing(self.ms(t, "ttl_ms", "timing"), self.ms(t, "loss_timeout_ms", "timing"),
                        self.ms(t, "hold_ms", "timing"), self.ms(t, "max_cycle_ms", "timing"),
                        self.ms(t, "skew_ms", "timing", positive=False),
                        self.ms(t, "output_latency_ms", "timing", 0, positive=False),
                        self.ms(t, "stopping_time_ms", "timing"),
                        self.ms(t, "perception_delay_ms", "timing", 0, positive=False),
                        self.ms(t, "ramp_ms", "timing", 500))
        if timing.loss_timeout_ns <= timing.ttl_ns:
            raise ConfigError("timing.loss_timeout_ms", "must be > timing.ttl_ms")
        cycle_ns = self.ms(t, "cycle_ms", "timing", max(timing.max_cycle_ns // (2 * MS), 1))
        if 2 * cycle_ns > timing.max_cycle_ns:
            raise ConfigError("timing.cycle_ms", "must be at most half of timing.max_cycle_ms (W1)")
        max_ttl = self.ms(t, "max_source_ttl_ms", "timing", timing.ttl_ns // MS)
        if max_ttl < timing.ttl_ns:
            raise ConfigError("timing.max_source_ttl_ms", "must be >= timing.ttl_ms")
        max_loss = self.ms(t, "max_source_loss_timeout_ms", "timing", timing.loss_timeout_ns // MS)
        if max_loss < timing.loss_timeout_ns:
            raise ConfigError("timing.max_source_loss_timeout_ms", "must be >= timing.loss_timeout_ms")
        return dataclasses.replace(timing, cycle_ns=cycle_ns, max_source_ttl_ns=max_ttl,
                                   max_source_loss_timeout_ns=max_loss)

    def restart(self, data) -> tuple[str, str]:
        """S3: the restart mode; 'automatic' needs the geometry check (check_restart_mode) or an explicit reason."""
        r = self.table(data, "restart", {"mode", "automatic_reason"})
        mode = self.get(r, "mode", "restart", str, "manual", lambda v: v in ("manual", "automatic"),
                        "must be 'manual' or 'automatic'")
        reason = self.get(r, "automatic_reason", "restart", str, "", lambda v: 0 < len(v.strip()) and
                          len(v) <= MAX_REASON_CHARS, f"1..{MAX_REASON_CHARS} characters")
        if reason and mode != "automatic":
            raise ConfigError("restart.automatic_reason", "only goes with mode = 'automatic'")
        return mode, reason

    def speeds(self, data) -> tuple[float, float]:
        s = self.table(data if data is not None else {}, "speeds", {"safe", "warn"})
        safe = self.get(s, "safe", "speeds", float, check=lambda v: 0 < v <= 1, rule="must satisfy 0 < safe <= 1")
        warn = self.get(s, "warn", "speeds", float, check=lambda v: 0 < v <= safe,
                        rule="must satisfy 0 < warn <= safe (S1)")
        return safe, warn

    def floor(self, data):
        c = self.table(data if data is not None else {}, "cell",
                       {"floor", "grid_resolution_m", "machine_position", "self_tolerance_m"})
        f = self.get(c, "floor", "cell", list, check=lambda v: len(v) == 4, rule="must be [xmin, ymin, xmax, ymax]")
        lo, hi = self.point(f[:2], "cell.floor"), self.point(f[2:], "cell.floor")
        if not all(_is_mm(v) for v in lo + hi):
            raise ConfigError("cell.floor", "bounds must be exact multiples of 1 mm (docs/WIRE_FORMAT.md grid)")
        res = self.get(c, "grid_resolution_m", "cell", float, 0.1, lambda v: 0.01 <= v <= 1.0, "must be 0.01..1.0 m")
        if not _is_mm(res):
            raise ConfigError("cell.grid_resolution_m", "must be an exact multiple of 1 mm (docs/WIRE_FORMAT.md grid)")
        try:
            grid = Grid(lo[0], lo[1], hi[0], hi[1], res)
        except ValueError as exc:
            raise ConfigError("cell.floor", str(exc)) from None
        pos = self.point(c.get("machine_position", [0.0, 0.0]), "cell.machine_position")
        tol = self.get(c, "self_tolerance_m", "cell", float, 0.1, lambda v: 0 <= v <= MAX_SELF_TOLERANCE_M,
                       f"must be 0..{MAX_SELF_TOLERANCE_M} m: a wider band could hide a person's torso (H4)")
        return grid, pos, tol

    def approach(self, data) -> dict:
        a = self.table(data if data is not None else {}, "approach",
                       {"kind", "height_mm", "resolution_mm", "K_mm_s", "S_R_mm", "S_T_mm", "S_W_mm"})
        kind = self.get(a, "kind", "approach", str, check=lambda v: v in ("horizontal", "normal"),
                        rule="must be 'horizontal' or 'normal'")
        out = {"kind": kind}
        foreign = sorted(set(a) & ({"resolution_mm"} if kind == "horizontal" else
                                   {"height_mm", "K_mm_s", "S_R_mm", "S_T_mm", "S_W_mm"}))
        if foreign:  # E2: a key the declared approach never reads is refused, not ignored
            raise ConfigError(f"approach.{foreign[0]}", f"only a {'normal' if kind == 'horizontal' else 'horizontal'} "
                              "approach has this key")
        if kind == "horizontal":
            out["height_mm"] = self.get(a, "height_mm", "approach", float, 0.0, lambda v: 0 <= v <= 1000,
                                        "must be 0..1000 mm")
            out["K_mm_s"] = self.get(a, "K_mm_s", "approach", float, 1600.0, lambda v: 1600 <= v <= 10_000,
                                     "must be 1600..10000 mm/s")
            for key in ("S_R_mm", "S_T_mm", "S_W_mm"):
                out[key] = self.get(a, key, "approach", float, 0.0, lambda v: 0 <= v <= 10_000, "must be 0..10000 mm")
        else:
            out["resolution_mm"] = self.get(a, "resolution_mm", "approach", float, check=lambda v: 0 < v <= 40,
                                            rule="must be 0 < d <= 40 mm")
        return out

    def sources(self, data, profile, timing: Timing) -> tuple[Source, ...]:
        if not isinstance(data, list) or not data:
            raise ConfigError("sources", "must list at least one [[sources]] entry")
        out, seen = [], set()
        entries = [self.attempt(self.source, raw, f"sources[{i}]", timing, seen) for i, raw in enumerate(data)]
        if any(e is _FAILED for e in entries):
            return _FAILED   # each entry's refusal is recorded; problems() lists them all
        out = list(entries)
        if not any(s.role == "depth" for s in out):
            raise ConfigError("sources", "at least one depth (object) source must watch the cell")
        machines = [s for s in out if s.role == "machine"]
        if profile == "blockade" and len(machines) != 1:
            raise ConfigError("sources", "the blockade profile needs exactly one machine source")
        return tuple(out)

    def source(self, raw, path, timing: Timing, seen: set) -> Source:
        s = self.table(raw, path, {"id", "role", "required", "integrity", "key_hex", "origin", "position_error_m",
                                   "position_error_per_m", "ttl_ms", "loss_timeout_ms",
                                   "masquerade_withdrawn_reason", "height_m"})
        sid = self.get(s, "id", path, str, check=lambda v: 0 < len(v) <= 64, rule="1..64 characters")
        if sid in seen:
            raise ConfigError(f"{path}.id", f"duplicate source id {sid!r}")
        seen.add(sid)
        role = self.get(s, "role", path, str, check=lambda v: v in ROLES, rule=f"must be one of {sorted(ROLES)}")
        required = self.get(s, "required", path, bool, role in ALWAYS_REQUIRED)
        if role in ALWAYS_REQUIRED and not required:
            raise ConfigError(f"{path}.required", f"a {role} source is always required (C2)")
        integrity, key, withdrawn = self.integrity(s, path, role)
        origin = self.point(s.get("origin", [0.0, 0.0]), f"{path}.origin")
        err = self.number(s, "position_error_m", path, 0.0, 5.0, 0.05)
        err_per = self.number(s, "position_error_per_m", path, 0.0, 1.0, 0.01, unit="m per m")
        ttl = self.ms(s, "ttl_ms", path, timing.ttl_ns // MS, most=timing.max_source_ttl_ns // MS)
        loss = self.ms(s, "loss_timeout_ms", path, timing.loss_timeout_ns // MS,
                       most=timing.max_source_loss_timeout_ns // MS)
        if loss <= ttl:
            raise ConfigError(f"{path}.loss_timeout_ms", "must be > this source's ttl_ms (C2)")
        height = None
        if "height_m" in s:
            if role != "depth":
                raise ConfigError(f"{path}.height_m", "only a depth source has a mounting height (H4)")
            height = self.number(s, "height_m", path, 0, 50.0, lo_open=True)
        return Source(sid, role, ROLES[role], required, integrity, key, origin, err, err_per, ttl, loss, withdrawn,
                      height)

    def integrity(self, s, path, role) -> tuple[str, bytes | None, str]:
        """C3, C4: the configured integrity; hmac for sources that can relax a decision; crc32 / none only with an
        explicit masquerade withdrawal. Error texts never show a key."""
        integrity = self.get(s, "integrity", path, str, check=lambda v: v in ("hmac", "crc32", "none"),
                             rule="is mandatory: 'hmac', 'crc32' or 'none'")
        withdrawn = self.get(s, "masquerade_withdrawn_reason", path, str, "",
                             lambda v: 0 < len(v.strip()) and len(v) <= MAX_REASON_CHARS,
                             f"1..{MAX_REASON_CHARS} characters")
        if integrity == "hmac":
            hexkey = self.get(s, "key_hex", path, str, check=_is_key_hex,
                              rule=f"must be 32..{MAX_KEY_HEX} hex digits (an even number)")
            if withdrawn:
                raise ConfigError(f"{path}.masquerade_withdrawn_reason", "an hmac source detects masquerade: "
                                  "nothing to withdraw")
            return integrity, bytes.fromhex(hexkey), ""
        if "key_hex" in s:
            raise ConfigError(f"{path}.key_hex", "a key only goes with integrity = 'hmac'")
        if role in RELAXING_ROLES:
            raise ConfigError(f"{path}.integrity", f"a {role} source must use 'hmac': {RELAXING_ROLES[role]} (C4)")
        if not withdrawn:
            raise ConfigError(f"{path}.integrity", f"'{integrity}' does not detect masquerade: use 'hmac', or withdraw "
                              "masquerade detection explicitly with masquerade_withdrawn_reason (C4)")
        return integrity, None, withdrawn

    def geometry(self, d, profile, sources):
        zones, mask, machine, watched = (), None, None, ()
        if profile == "zones":
            raw = d.get("zones")
            if not isinstance(raw, list) or not raw:
                raise ConfigError("zones", "the zones profile needs at least one [[zones]] entry")
            if len(raw) > MAX_ZONES:   # H2: a zone index must never equal NO_ZONE ("outside every zone")
                raise ConfigError("zones", f"at most {MAX_ZONES} [[zones]] entries")
            zones = tuple(self.zone(z, f"zones[{i}]") for i, z in enumerate(raw))
            self.check_zones(zones)
            if "mask" in d:
                m = self.table(d["mask"], "mask", {"circle", "polygon"})
                mask = self.shape(m, "mask", convex_only=True)
            if "machine" in d:
                raise ConfigError("machine", "only the blockade profile has a [machine]")
            if "watched" in d:
                raise ConfigError("watched", "only the blockade profile has [[watched]] areas")
        else:
            if "zones" in d:
                raise ConfigError("zones", "the blockade profile's layers come from [machine], not [[zones]]")
            if "mask" in d:
                raise ConfigError("mask", "only the zones profile has a [mask]")
            if not isinstance(d.get("watched", []), list):
                raise ConfigError("watched", "must be a list of [[watched]] areas")
            machine = self.machine(d.get("machine"), sources)
            watched = tuple(self.shape(self.table(w, f"watched[{i}]", {"circle", "polygon"}), f"watched[{i}]")
                            for i, w in enumerate(d.get("watched", [])))
        return zones, mask, machine, watched

    def zone(self, data, path) -> Zone:
        z = self.table(data, path, {"name", "kind", "circle", "polygon"})
        name = self.get(z, "name", path, str, check=lambda v: 0 < len(v) <= 32, rule="1..32 characters")
        kind = self.get(z, "kind", path, str, check=lambda v: v in ZONE_KIND_SEVERITY,
                        rule="must be 'interlock', 'danger' or 'warning'")
        return Zone(name, kind, self.shape(z, path))

    @staticmethod
    def check_zones(zones) -> None:
        order = ("interlock", "danger", "warning")
        kinds = [z.kind for z in zones]
        if kinds != sorted(kinds, key=order.index) or len(set(z.name for z in zones)) != len(zones):
            raise ConfigError("zones", "list zones innermost first (interlock, danger, warning), names unique")
        if "danger" not in kinds:
            raise ConfigError("zones", "a danger zone is required (Z1)")
        for i in range(1, len(zones)):
            if not contains(zones[i].shape, zones[i - 1].shape):
                raise ConfigError(f"zones[{i}]", f"must contain zone {zones[i - 1].name!r} (layers nest, T2)")

    def machine(self, data, sources) -> MachineSpec:
        m = self.table(data if data is not None else {}, "machine",
                       {"source", "length_m", "width_m", "max_speed_mps", "reaction_time_ms", "deceleration_mps2",
                        "stop_margin_m", "warning_margin_m", "warning_time_ms", "height_m",
                        "standstill_tolerance_mps", "holonomic", "max_yaw_rate_rps"})
        src = self.get(m, "source", "machine", str)
        if not any(s.id == src and s.role == "machine" for s in sources):
            raise ConfigError("machine.source", f"{src!r} is not a configured machine source")
        return MachineSpec(src, self.number(m, "length_m", "machine", 0, 50.0, lo_open=True),
                           self.number(m, "width_m", "machine", 0, 50.0, lo_open=True),
                           self.number(m, "max_speed_mps", "machine", 0, 20.0, lo_open=True, unit="m/s"),
                           self.ms(m, "reaction_time_ms", "machine") / 1e9,
                           self.number(m, "deceleration_mps2", "machine", 0, 50.0, lo_open=True, unit="m/s2"),
                           self.number(m, "stop_margin_m", "machine", 0.0, 20.0, 0.2),
                           self.number(m, "warning_margin_m", "machine", 0.0, 20.0, 1.0),
                           self.ms(m, "warning_time_ms", "machine", 1000) / 1e9,
                           self.number(m, "height_m", "machine", 0, 20.0, 0.5, lo_open=True),
                           self.number(m, "standstill_tolerance_mps", "machine", 0.0, 0.05, 0.02, unit="m/s"),
                           self.get(m, "holonomic", "machine", bool, False),
                           self.number(m, "max_yaw_rate_rps", "machine", 0, 10.0, 1.0, lo_open=True, unit="rad/s"))

    def exceptions(self, data, zones, profile):
        if not isinstance(data, list):
            raise ConfigError("exceptions", "must be a list of [[exceptions]]")
        layer_names = [z.name for z in zones] if profile == "zones" else ["object", "stop", "warning"]
        innermost_forbidden = {z.name for z in zones if z.kind == "interlock"} | ({"object"} if profile ==
                                                                                   "blockade" else set())
        danger_like = {z.name for z in zones if z.kind == "danger"} | ({"stop"} if profile == "blockade" else set())
        out, tag_speed = [], 0.65
        for i, raw in enumerate(data):
            path = f"exceptions[{i}]"
            e = self.table(raw, path, {"tag", "zones", "allow_danger", "envelope_radius_m", "shadow_allowance_m",
                                       "max_duration_ms", "max_speed_mps", "shadow_reason"})
            tag = self.get(e, "tag", path, str, check=lambda v: 0 < len(v) <= 64, rule="1..64 characters")
            names = self.get(e, "zones", path, list, check=lambda v: 0 < len(v) <= 16,
                             rule="must name 1..16 zones")
            allow_danger = self.get(e, "allow_danger", path, bool, False)
            for name in names:
                if not isinstance(name, str) or name not in layer_names:
                    raise ConfigError(f"{path}.zones", f"unknown zone {name!r}"[:120])
                if name in innermost_forbidden:
                    raise ConfigError(f"{path}.zones", f"an exception never holds in {name!r} (H2)")
                if name in danger_like and not allow_danger:
                    raise ConfigError(f"{path}.zones", f"{name!r} needs allow_danger = true (H2)")
            env = self.get(e, "envelope_radius_m", path, float, check=lambda v: 0 < v <= 5, rule="must be 0..5 m")
            shadow = self.get(e, "shadow_allowance_m", path, float, 0.0, lambda v: 0 <= v <= 5, "must be 0..5 m")
            # H2: PLCopen's muting blocks cap MaxMutingTime at 10 minutes.
            duration = self.ms(e, "max_duration_ms", path, most=MAX_MUTING_MS)
            tag_speed = max(tag_speed, self.number(e, "max_speed_mps", path, 0, 10.0, 0.65, lo_open=True,
                                                   unit="m/s"))
            if any(x.tag == tag for x in out):
                raise ConfigError(f"{path}.tag", f"duplicate exception for tag {tag!r}")
            shadow_reason = self.get(e, "shadow_reason", path, str, "", lambda v: 0 < len(v.strip()) and
                                     len(v) <= MAX_REASON_CHARS, f"1..{MAX_REASON_CHARS} characters")
            out.append(ExceptionRule(tag, tuple(names), allow_danger, env, shadow, duration, shadow_reason))
        return tuple(out), tag_speed

    def people_count(self, data, sources):
        count = self.table(data, "people_count", {"error_severity", "people_excluded"})
        severity = self.get(count, "error_severity", "people_count", str, "WARN", lambda v: v in ("WARN", "STOP"),
                            "must be 'WARN' or 'STOP'")
        excluded = self.get(count, "people_excluded", "people_count", bool, False)
        if excluded and (sources is _FAILED or not any(s.role == "gate" for s in sources)):
            if sources is _FAILED:
                return _FAILED
            raise ConfigError("people_count.people_excluded", "the declaration needs at least one gate source "
                              "that reads zero (H3)")
        return severity, excluded

    def limits(self, data) -> Limits:
        lim = self.table(data, "limits", set(LIMIT_BOUNDS))
        values = {}
        for key, (default, most) in LIMIT_BOUNDS.items():
            kind = float if isinstance(default, float) else int
            values[key] = self.get(lim, key, "limits", kind, default, lambda v, most=most: 0 < v <= most,
                                   f"must be > 0 and <= {most} (C4: validation work is bounded)")
        return Limits(**values)

    def decision_tables(self, data, profile, zones, count) -> Tables:
        zone_kinds = tuple(z.kind for z in zones)
        default = default_matrix(profile, zone_kinds) if profile == "zones" else default_matrix(profile)
        matrix = self.matrix(data, default)
        rules = tuple(Rule(r.condition, Severity[count[0]], r.reason, r.requirement)
                      if r.condition == "count_error" else r for r in RULES)
        tables = Tables(matrix, rules)
        validate_tables(tables, default)   # the parser's checks make this pass; a failure is a kernel bug (E2)
        return tables

    def matrix(self, data, default: Matrix) -> Matrix:
        if data is None:
            return default
        m = self.table(data, "matrix", {"rows"})
        rows = m.get("rows")
        try:
            parsed = tuple(tuple(Severity[v] for v in row) for row in rows)
        except (KeyError, TypeError):
            raise ConfigError("matrix.rows", "must be rows of 'SAFE' | 'WARN' | 'STOP' | 'INTERLOCK'") from None
        matrix = Matrix(default.machine_layers, default.object_layers, parsed)
        problems = matrix_problems(matrix, default)
        if problems:
            raise ConfigError("matrix.rows", problems[0] + " (T1)")
        return matrix

    @staticmethod
    def check_danger_zone(cfg: CellConfig) -> None:
        """Z1: refuse a danger zone smaller than the ISO 13855 distance for this cell's ΣT."""
        if cfg.profile != "zones":
            return
        needed_m = cfg.danger_distance_mm / 1000.0
        hazard = cfg.mask if cfg.mask is not None else Shape.circle(*cfg.machine_position, 0.0)
        danger = next(z for z in cfg.zones if z.kind == "danger")
        if not contains(danger.shape, hazard.dilate(needed_m)):
            raise ConfigError("zones.danger", f"smaller than the ISO 13855 distance S = {needed_m * 1000:.0f} mm "
                              f"around the machine for ΣT = {cfg.timing.response_time_s:.3f} s (Z1)")

    @staticmethod
    def check_shadow_allowances(cfg: CellConfig) -> None:
        """H2, S3: a shadow allowance that can hold a person is a blind region while muted: only with a reason."""
        for i, e in enumerate(cfg.exceptions):
            if band_holds_disc(e.shadow_allowance_m, cfg.min_person_diameter_m) and not e.shadow_reason:
                raise ConfigError(f"exceptions[{i}].shadow_allowance_m",
                                  f"{e.shadow_allowance_m} m can hold a person (a {cfg.min_person_diameter_m} m disc) "
                                  "unseen while muted: give shadow_reason (the risk assessment), or less than "
                                  "people.min_person_diameter_m (H2, S3)")

    @staticmethod
    def check_machine_shadow(cfg: CellConfig) -> None:
        """H4, V1: the floor a mobile machine hides from a depth source is bounded only from a mounting height above
        the machine's own. A machine at least as tall as the smallest person needs every depth source's height:
        its shadow stays unknown, and the kernel can only find it from the source's pose (DESIGN §3)."""
        if cfg.machine is None:
            return
        for i, src in enumerate(cfg.sources):
            if src.role != "depth":
                continue
            if src.height_m is not None and src.height_m <= cfg.machine.height_m:
                raise ConfigError(f"sources[{i}].height_m", f"{src.height_m} m must be above the machine's "
                                  f"{cfg.machine.height_m} m: its floor shadow would be unbounded (H4)")
            if src.height_m is None and cfg.machine.height_m >= cfg.min_person_height_m:
                raise ConfigError(f"sources[{i}].height_m", f"required: the machine ({cfg.machine.height_m} m) is not "
                                  f"lower than the smallest person ({cfg.min_person_height_m} m), so the floor it "
                                  "hides from this source stays unknown and the kernel must know where it is (H4)")

    @staticmethod
    def check_restart_mode(cfg: CellConfig) -> None:
        """S3: automatic restart only where no person can stand unseen, or with an explicit reason."""
        if cfg.restart_mode != "automatic" or cfg.automatic_reason:
            return
        places = person_hiding_places(cfg)
        if places:
            raise ConfigError("restart.mode", f"'automatic' needs restart.automatic_reason: a person (a "
                              f"{cfg.min_person_diameter_m} m disc) fits unseen in {'; '.join(places)} (S3)")


def _is_key_hex(value: str) -> bool:
    return 32 <= len(value) <= MAX_KEY_HEX and len(value) % 2 == 0 and all(c in "0123456789abcdefABCDEF"
                                                                           for c in value)


def describe(cfg: CellConfig) -> dict[str, Any]:
    """A plain summary for check-config and the decision table header. Keys appear only as SHA-256 fingerprints."""
    return {"name": cfg.name, "profile": cfg.profile, "config_hash": cfg.hash,
            "response_time_s": round(cfg.timing.response_time_s, 6),
            "danger_distance_mm": round(cfg.danger_distance_mm, 1),
            "required_sources": [s.id for s in cfg.required_sources],
            "sources": [{"id": s.id, "role": s.role, "required": s.required, "integrity": s.integrity,
                         "key_sha256": s.key_fingerprint, "ttl_ms": s.ttl_ns // MS,
                         "loss_timeout_ms": s.loss_timeout_ns // MS} for s in cfg.sources],
            "restart_mode": cfg.restart_mode,
            "withdrawn_guarantees": cfg.withdrawn_guarantees(),
            "exceptions": [asdict(e) | {"max_duration_ns": e.max_duration_ns} for e in cfg.exceptions],
            "people_excluded_declared": cfg.people_excluded}
