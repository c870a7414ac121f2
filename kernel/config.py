"""Cell configuration: parsed from TOML text or a dict, checked completely before an arbiter may start (E2).

Every refusal names the key and the rule it breaks (``ConfigError``). Times are written in integer milliseconds
and held in integer nanoseconds. Nothing here reads a file or the environment: the host passes the text.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import tomllib
from dataclasses import asdict, dataclass, field
from functools import cached_property
from typing import Any, Mapping

from kernel.severity import Severity
from kernel.tables import (ZONE_KIND_SEVERITY, Matrix, Rule, RULES, Tables, default_matrix, matrix_problems,
                           validate_tables)
from models.geometry import Shape, contains, distance
from models.grid import Grid
from models import iso13855

SCHEMA_VERSION = 1
MS = 1_000_000  # ns per ms
ROLES = {"depth": "objects", "person_detector": "objects", "rtls": "tags", "gate": "people_count",
         "machine": "machine_state"}
ALWAYS_REQUIRED = ("depth", "gate", "machine")  # C2: their silence could hide danger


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

    @property
    def response_time_s(self) -> float:
        """Z1: ΣT = TTL + skew + max_cycle + output latency + stopping time + perception delay (DESIGN §3)."""
        return iso13855.total_response_time_s(self.ttl_ns / 1e9, self.skew_ns / 1e9, self.max_cycle_ns / 1e9,
                                              self.output_latency_ns / 1e9, self.stopping_time_ns / 1e9,
                                              self.perception_delay_ns / 1e9)


@dataclass(frozen=True)
class Source:
    id: str
    role: str
    kind: str
    required: bool
    integrity: str
    key: bytes | None
    origin: tuple[float, float]
    position_error_m: float
    position_error_per_m: float
    ttl_ns: int = 0            # this source's TTL (C2); the parser always sets it (the cell's [timing] by default)
    loss_timeout_ns: int = 0   # this source's loss timeout (C2); the parser always sets it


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
    mask: Shape | None                # the robot's own working volume: not watched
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

    def withdrawn_guarantees(self) -> list[str]:
        """What check-config and the decision table must say about sources without integrity (C3)."""
        return [f"source {s.id}: integrity 'none' withdraws corruption and masquerade detection"
                for s in self.sources if s.integrity == "none"]

    # -- loading -------------------------------------------------------------------------------------------------
    @staticmethod
    def from_toml(text: str) -> "CellConfig":
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError("<toml>", f"not valid TOML: {exc}") from None
        return CellConfig.from_dict(data)

    @staticmethod
    def from_dict(data: Mapping[str, Any]) -> "CellConfig":
        return _Parser(data).cell()


def minimum_distance_mm(approach: Mapping[str, Any], response_time_s: float) -> float:
    kind = approach["kind"]
    if kind == "normal":
        return iso13855.minimum_distance_normal(response_time_s, approach["resolution_mm"])
    c_mm = max(850.0, 1200.0 - 0.4 * approach["height_mm"])  # seed 001 eq. 1, C at least 850 mm
    return iso13855.minimum_distance_seed001(approach["K_mm_s"], [response_time_s], c_mm, approach["S_R_mm"],
                                             approach["S_T_mm"], approach["S_W_mm"])


# --- the parser: strict, every key known, every value checked ---------------------------------------------------
class _Parser:
    def __init__(self, data: Mapping[str, Any]):
        if not isinstance(data, Mapping):
            raise ConfigError("<root>", "configuration must be a table")
        self.data = data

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
        ok_type = isinstance(value, kind) and not (isinstance(value, bool) and kind is not bool)
        if kind is float and isinstance(value, int) and not isinstance(value, bool):
            value, ok_type = float(value), True
        if not ok_type:
            raise ConfigError(f"{path}.{key}", f"must be {getattr(kind, '__name__', kind)}")
        if isinstance(value, float) and not math.isfinite(value):
            raise ConfigError(f"{path}.{key}", "must be finite")
        if check is not None and not check(value):
            raise ConfigError(f"{path}.{key}", rule)
        return value

    def ms(self, data, key, path, default=..., positive=True):
        # No 0 = disabled: a time of 0 or less is a configuration error (DESIGN §3 "Freshness").
        value = self.get(data, key, path, int, default, (lambda v: v > 0) if positive else (lambda v: v >= 0),
                         "must be > 0 (0 never means disabled)" if positive else "must be >= 0")
        return value * MS

    def point(self, value, path) -> tuple[float, float]:
        if (not isinstance(value, list) or len(value) != 2
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
                           for v in value)):
            raise ConfigError(path, "must be [x, y] with finite numbers")
        return (float(value[0]), float(value[1]))

    def shape(self, data: Mapping, path: str) -> Shape:
        if "circle" in data:
            c = data["circle"]
            if not isinstance(c, list) or len(c) != 3:
                raise ConfigError(f"{path}.circle", "must be [x, y, radius]")
            x, y = self.point(c[:2], f"{path}.circle")
            r = self.get({"r": c[2]}, "r", f"{path}.circle", float, check=lambda v: v > 0, rule="radius must be > 0")
            return Shape.circle(x, y, r)
        if "polygon" in data:
            pts = data["polygon"]
            if not isinstance(pts, list) or len(pts) < 3:
                raise ConfigError(f"{path}.polygon", "must list at least 3 [x, y] points")
            return Shape.hull([self.point(p, f"{path}.polygon[{i}]") for i, p in enumerate(pts)])
        raise ConfigError(path, "needs a shape: circle = [x, y, r] or polygon = [[x, y], ...]")

    # sections
    def cell(self) -> CellConfig:
        d = self.table(self.data, "<root>", {"schema_version", "name", "profile", "timing", "speeds", "cell",
                                             "approach", "people", "class_margins", "zones", "mask", "machine",
                                             "watched", "sources", "exceptions", "people_count", "limits",
                                             "matrix", "restart"})
        self.get(d, "schema_version", "<root>", int, check=lambda v: v == SCHEMA_VERSION,
                 rule=f"must be {SCHEMA_VERSION}")
        name = self.get(d, "name", "<root>", str, check=lambda v: 0 < len(v) <= 128, rule="1..128 characters")
        profile = self.get(d, "profile", "<root>", str, check=lambda v: v in ("zones", "blockade"),
                           rule="must be 'zones' or 'blockade'")
        timing = self.timing(d.get("timing"))
        safe, warn = self.speeds(d.get("speeds"))
        grid, machine_position, self_tol = self.floor(d.get("cell"))
        approach = self.approach(d.get("approach"))
        people = self.table(d.get("people", {}), "people", {"approach_speed_mps", "response_time_ms",
                                                            "warning_margin_m", "min_person_diameter_m",
                                                            "min_person_height_m"})
        person_speed = self.get(people, "approach_speed_mps", "people", float, 1.6, lambda v: v >= 1.6,
                                "must be >= 1.6 m/s (ISO 13855 walking speed)")
        person_response = self.get(people, "response_time_ms", "people", int, 0, lambda v: v >= 0, "must be >= 0")
        person_response_s = max(person_response / 1000, timing.response_time_s)
        if person_response and person_response / 1000 < timing.response_time_s:
            raise ConfigError("people.response_time_ms", f"must be >= ΣT = {timing.response_time_s * 1000:.0f} ms (Z1)")
        warn_margin = self.get(people, "warning_margin_m", "people", float, 1.0, lambda v: v >= 0, "must be >= 0")
        margins = self.table(d.get("class_margins", {}), "class_margins", {"human", "vehicle", "machine", "unknown"})
        class_margins = tuple(sorted((k, self.get(margins, k, "class_margins", float, check=lambda v: v >= 0,
                                                  rule="must be >= 0 (a class can only enlarge margins)"))
                                     for k in margins))
        person_diameter = self.get(people, "min_person_diameter_m", "people", float, 0.3, lambda v: 0.2 <= v <= 1.0,
                                   "must be 0.2..1.0 m (S3)")
        person_height = self.get(people, "min_person_height_m", "people", float, 1.0, lambda v: 0.5 <= v <= 2.5,
                                 "must be 0.5..2.5 m (H4)")
        restart_mode, automatic_reason = self.restart(d.get("restart", {}))
        sources = self.sources(d.get("sources"), profile, timing)
        zones, mask, machine, watched = self.geometry(d, profile, sources)
        exceptions, tag_speed = self.exceptions(d.get("exceptions", []), zones, profile)
        count = self.table(d.get("people_count", {}), "people_count", {"error_severity", "people_excluded"})
        severity = self.get(count, "error_severity", "people_count", str, "WARN", lambda v: v in ("WARN", "STOP"),
                            "must be 'WARN' or 'STOP'")
        excluded = self.get(count, "people_excluded", "people_count", bool, False)
        if excluded and not any(s.role == "gate" for s in sources):
            raise ConfigError("people_count.people_excluded", "the declaration needs at least one gate source "
                              "that reads zero (H3)")
        limits = self.limits(d.get("limits", {}))
        zone_kinds = tuple(z.kind for z in zones)
        default = default_matrix(profile, zone_kinds) if profile == "zones" else default_matrix(profile)
        matrix = self.matrix(d.get("matrix"), default)
        rules = tuple(Rule(r.condition, Severity[severity], r.reason, r.requirement)
                      if r.condition == "count_error" else r for r in RULES)
        tables = Tables(matrix, rules)
        try:
            validate_tables(tables, default)
        except ValueError as exc:
            raise ConfigError("matrix", str(exc)) from None
        cfg = CellConfig(name, profile, timing, safe, warn, grid, machine_position, zones, mask, self_tol, machine,
                         watched, person_speed, person_response_s, warn_margin, class_margins, sources, exceptions,
                         tag_speed, Severity[severity], excluded, limits, tables, tuple(sorted(approach.items())),
                         raw=json.loads(json.dumps(dict(self.data), default=str)), restart_mode=restart_mode,
                         automatic_reason=automatic_reason, min_person_diameter_m=person_diameter,
                         min_person_height_m=person_height)
        self.check_danger_zone(cfg)
        return cfg

    def timing(self, data) -> Timing:
        t = self.table(data if data is not None else {}, "timing",
                       {"ttl_ms", "loss_timeout_ms", "hold_ms", "max_cycle_ms", "skew_ms", "output_latency_ms",
                        "stopping_time_ms", "perception_delay_ms", "ramp_ms", "cycle_ms"})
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
        return dataclasses.replace(timing, cycle_ns=cycle_ns)

    def restart(self, data) -> tuple[str, str]:
        """S3: the restart mode; 'automatic' needs the geometry check of check-config or an explicit reason."""
        r = self.table(data, "restart", {"mode", "automatic_reason"})
        mode = self.get(r, "mode", "restart", str, "manual", lambda v: v in ("manual", "automatic"),
                        "must be 'manual' or 'automatic'")
        reason = self.get(r, "automatic_reason", "restart", str, "", lambda v: len(v) <= 512, "0..512 characters")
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
        res = self.get(c, "grid_resolution_m", "cell", float, 0.1, lambda v: 0.01 <= v <= 1.0, "must be 0.01..1.0 m")
        try:
            grid = Grid(lo[0], lo[1], hi[0], hi[1], res)
        except ValueError as exc:
            raise ConfigError("cell.floor", str(exc)) from None
        pos = self.point(c.get("machine_position", [0.0, 0.0]), "cell.machine_position")
        tol = self.get(c, "self_tolerance_m", "cell", float, 0.1, lambda v: 0 <= v <= 1, "must be 0..1 m")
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
            out["K_mm_s"] = self.get(a, "K_mm_s", "approach", float, 1600.0, lambda v: v >= 1600,
                                     "must be >= 1600 mm/s")
            for key in ("S_R_mm", "S_T_mm", "S_W_mm"):
                out[key] = self.get(a, key, "approach", float, 0.0, lambda v: v >= 0, "must be >= 0")
        else:
            out["resolution_mm"] = self.get(a, "resolution_mm", "approach", float, check=lambda v: 0 < v <= 40,
                                            rule="must be 0 < d <= 40 mm")
        return out

    def sources(self, data, profile, timing: Timing) -> tuple[Source, ...]:
        if not isinstance(data, list) or not data:
            raise ConfigError("sources", "must list at least one [[sources]] entry")
        out, seen = [], set()
        for i, raw in enumerate(data):
            path = f"sources[{i}]"
            s = self.table(raw, path, {"id", "role", "required", "integrity", "key_hex", "origin",
                                       "position_error_m", "position_error_per_m", "ttl_ms", "loss_timeout_ms"})
            sid = self.get(s, "id", path, str, check=lambda v: 0 < len(v) <= 64, rule="1..64 characters")
            if sid in seen:
                raise ConfigError(f"{path}.id", f"duplicate source id {sid!r}")
            seen.add(sid)
            role = self.get(s, "role", path, str, check=lambda v: v in ROLES, rule=f"must be one of {sorted(ROLES)}")
            required = self.get(s, "required", path, bool, role in ALWAYS_REQUIRED)
            if role in ALWAYS_REQUIRED and not required:
                raise ConfigError(f"{path}.required", f"a {role} source is always required (C2)")
            integrity = self.get(s, "integrity", path, str, check=lambda v: v in ("hmac", "crc32", "none"),
                                 rule="is mandatory: 'hmac', 'crc32' or 'none'")
            key = None
            if integrity == "hmac":
                hexkey = self.get(s, "key_hex", path, str, check=_is_key_hex, rule="must be >= 32 hex digits")
                key = bytes.fromhex(hexkey)
            elif "key_hex" in s:
                raise ConfigError(f"{path}.key_hex", "a key only goes with integrity = 'hmac'")
            if role == "gate" and integrity != "hmac":
                raise ConfigError(f"{path}.integrity", "people-count sources must use 'hmac' (F2 re-zeroing)")
            origin = self.point(s.get("origin", [0.0, 0.0]), f"{path}.origin")
            err = self.get(s, "position_error_m", path, float, 0.05, lambda v: v >= 0, "must be >= 0")
            err_per = self.get(s, "position_error_per_m", path, float, 0.01, lambda v: v >= 0, "must be >= 0")
            ttl = self.ms(s, "ttl_ms", path, timing.ttl_ns // MS)
            loss = self.ms(s, "loss_timeout_ms", path, timing.loss_timeout_ns // MS)
            if loss <= ttl:
                raise ConfigError(f"{path}.loss_timeout_ms", "must be > this source's ttl_ms (C2)")
            out.append(Source(sid, role, ROLES[role], required, integrity, key, origin, err, err_per, ttl, loss))
        if not any(s.role == "depth" for s in out):
            raise ConfigError("sources", "at least one depth (object) source must watch the cell")
        machines = [s for s in out if s.role == "machine"]
        if profile == "blockade" and len(machines) != 1:
            raise ConfigError("sources", "the blockade profile needs exactly one machine source")
        return tuple(out)

    def geometry(self, d, profile, sources):
        zones, mask, machine, watched = (), None, None, ()
        if profile == "zones":
            raw = d.get("zones")
            if not isinstance(raw, list) or not raw:
                raise ConfigError("zones", "the zones profile needs at least one [[zones]] entry")
            zones = tuple(self.zone(z, f"zones[{i}]") for i, z in enumerate(raw))
            self.check_zones(zones)
            if "mask" in d:
                m = self.table(d["mask"], "mask", {"circle", "polygon"})
                mask = self.shape(m, "mask")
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
        pos = lambda v: v > 0  # noqa: E731
        nonneg = lambda v: v >= 0  # noqa: E731
        return MachineSpec(src, self.get(m, "length_m", "machine", float, check=pos, rule="must be > 0"),
                           self.get(m, "width_m", "machine", float, check=pos, rule="must be > 0"),
                           self.get(m, "max_speed_mps", "machine", float, check=pos, rule="must be > 0"),
                           self.ms(m, "reaction_time_ms", "machine") / 1e9,
                           self.get(m, "deceleration_mps2", "machine", float, check=pos, rule="must be > 0"),
                           self.get(m, "stop_margin_m", "machine", float, 0.2, nonneg, "must be >= 0"),
                           self.get(m, "warning_margin_m", "machine", float, 1.0, nonneg, "must be >= 0"),
                           self.ms(m, "warning_time_ms", "machine", 1000) / 1e9,
                           self.get(m, "height_m", "machine", float, 0.5, pos, "must be > 0"),
                           self.get(m, "standstill_tolerance_mps", "machine", float, 0.02, lambda v: 0 <= v <= 0.05,
                                    "must be 0..0.05 m/s"),
                           self.get(m, "holonomic", "machine", bool, False),
                           self.get(m, "max_yaw_rate_rps", "machine", float, 1.0, lambda v: 0 < v <= 10,
                                    "must be 0 < rate <= 10 rad/s"))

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
            names = self.get(e, "zones", path, list, check=lambda v: len(v) > 0, rule="must name at least one zone")
            allow_danger = self.get(e, "allow_danger", path, bool, False)
            for name in names:
                if name not in layer_names:
                    raise ConfigError(f"{path}.zones", f"unknown zone {name!r}")
                if name in innermost_forbidden:
                    raise ConfigError(f"{path}.zones", f"an exception never holds in {name!r} (H2)")
                if name in danger_like and not allow_danger:
                    raise ConfigError(f"{path}.zones", f"{name!r} needs allow_danger = true (H2)")
            env = self.get(e, "envelope_radius_m", path, float, check=lambda v: 0 < v <= 5, rule="must be 0..5 m")
            shadow = self.get(e, "shadow_allowance_m", path, float, 0.0, lambda v: 0 <= v <= 5, "must be 0..5 m")
            duration = self.ms(e, "max_duration_ms", path)
            tag_speed = max(tag_speed, self.get(e, "max_speed_mps", path, float, 0.65, lambda v: v > 0,
                                                "must be > 0"))
            if any(x.tag == tag for x in out):
                raise ConfigError(f"{path}.tag", f"duplicate exception for tag {tag!r}")
            shadow_reason = self.get(e, "shadow_reason", path, str, "", lambda v: len(v) <= 512, "0..512 characters")
            out.append(ExceptionRule(tag, tuple(names), allow_danger, env, shadow, duration, shadow_reason))
        return tuple(out), tag_speed

    def limits(self, data) -> Limits:
        lim = self.table(data, "limits", set(Limits.__dataclass_fields__))
        base = Limits()
        values = {}
        for key in Limits.__dataclass_fields__:
            default = getattr(base, key)
            kind = float if isinstance(default, float) else int
            values[key] = self.get(lim, key, "limits", kind, default, lambda v: v > 0, "must be > 0")
        return Limits(**values)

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
        if not _contains_dilated(danger.shape, hazard, needed_m):
            raise ConfigError("zones.danger", f"smaller than the ISO 13855 distance S = {needed_m * 1000:.0f} mm "
                              f"around the machine for ΣT = {cfg.timing.response_time_s:.3f} s (Z1)")


def _contains_dilated(zone: Shape, hazard: Shape, margin_m: float) -> bool:
    """Is every point within margin_m of the hazard inside the zone? Sound: False when unsure."""
    grown = hazard.dilate(margin_m)
    if contains(zone, grown):
        return True
    # A disc-free zone (a polygon) can still contain a grown hazard: each hazard core vertex inside the polygon
    # and at least (margin + hazard radius) from every edge.
    if zone.radius > 0 or len(zone.core) < 3:
        return False
    edges = [Shape.capsule(*zone.core[i], *zone.core[(i + 1) % len(zone.core)], 0.0) for i in range(len(zone.core))]
    need = margin_m + hazard.radius
    return all(zone.contains_point(x, y) and
               all(distance(Shape.circle(x, y, 0.0), e) >= need for e in edges) for x, y in hazard.core)


def _is_key_hex(value: str) -> bool:
    return len(value) >= 32 and len(value) % 2 == 0 and all(c in "0123456789abcdefABCDEF" for c in value)


def describe(cfg: CellConfig) -> dict[str, Any]:
    """A plain summary for check-config and the decision table header."""
    return {"name": cfg.name, "profile": cfg.profile, "config_hash": cfg.hash,
            "response_time_s": round(cfg.timing.response_time_s, 6),
            "danger_distance_mm": round(cfg.danger_distance_mm, 1),
            "required_sources": [s.id for s in cfg.required_sources],
            "withdrawn_guarantees": cfg.withdrawn_guarantees(),
            "exceptions": [asdict(e) | {"max_duration_ns": e.max_duration_ns} for e in cfg.exceptions],
            "people_excluded_declared": cfg.people_excluded}
