"""Cells from the seed papers for the kernel's geometry, exception and scenario tests, and a small driver that
plays a scene against an arbiter on a fake clock.

* ``blockade_text()``: seed 000's AGV cell (blockade profile): one depth camera, the AGV's own controller. The layer
  sizes are chosen so that every cell of Table 1 can be hit by a single placement (see the comment there).
* ``zones_text(...)``: seed 001's robot cell (zones profile, danger 3.2 m, warning 4.5 m) with optional interlock
  zone, masked working volume, RTLS tags and exceptions, a person detector, an entry/exit gate and a second camera.

``Cell`` holds what every source currently sees; ``step()`` advances the clock by one host cycle, lets every
source that is not silent send a fresh claim sampled at ``now``, and decides.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from kernel import Arbiter, CellConfig, Severity
from kernel import wire
from models.geometry import Shape
from models.grid import format_mask

MS = 1_000_000
KEY_HEX = "00112233445566778899aabbccddeeff"
GATE_KEY_HEX = "f0e1d2c3b4a5968778695a4b3c2d1e0f"
AGV_KEY_HEX = "26707289e82b8daa3521e2769fc9dfb42aa27322bbcc00961567b2b25f17840d"
RTLS_KEY_HEX = "3cca6ec50db434df7452554352cb7fcce66abaf31206f2e8ba654399b8a9e38a"
HOG_KEY_HEX = "f0f6e352df232ff0638091714885c94c5e01dda41b2d71cf522852fdab3851d4"
# C4: a crc32 camera keeps its integrity only by withdrawing masquerade detection explicitly.
IN_PROCESS = 'masquerade_withdrawn_reason = "test cell: claims are submitted in-process, no socket"\n'
AGV_KEY, RTLS_KEY, HOG_KEY = bytes.fromhex(AGV_KEY_HEX), bytes.fromhex(RTLS_KEY_HEX), bytes.fromhex(HOG_KEY_HEX)


def hmac_source(ident: str, role: str, key_hex: str) -> str:
    """A [[sources]] entry sealed with hmac: tag readers, person detectors, gates and machines must be (C4)."""
    return f'\n[[sources]]\nid = "{ident}"\nrole = "{role}"\nintegrity = "hmac"\nkey_hex = "{key_hex}"\n'

# --- seed 000: the AGV cell ---------------------------------------------------------------------------------------
# Layer sizes (all in metres), AGV at the origin heading +x, reporting or permitted speed v = 1.0 m/s:
#   AGV body 1.0 x 0.6                      -> object layer reaches 0.5 ahead / 0.5 behind / 0.3 aside
#   braking distance v*t_r + v^2/(2a) = 1.0*1.0 + 1.0/(2*0.5) = 2.0
#   stop    = body + 0.3, swept 2.0 ahead   -> reaches 0.5+0.3+2.0 = 2.8 ahead, 0.8 behind
#   warning = stop + 0.3, swept v*2 s ahead -> reaches 2.8+0.3+2.0 = 5.1 ahead, 1.1 behind
# People and unclassified objects: K x T = 1.6 m/s x 0.5 s = 0.8 (stop), + 1.0 warning margin.
# Class "vehicle" adds 2.0 m to its stop layer (a label may only enlarge margins).
# The layers are swept for the rotation the AGV can make while it stops (models.motion): with the default yaw rate
# bound (1 rad/s over a 3 s stop horizon) they fan out. The Table 1 placements use STRAIGHT, an AGV that barely
# turns (over the 3 s its layers sweep +-0.003 rad, a few millimetres at their far end), so that seed 000's straight
# layers and every placement hold; the yaw sweep itself is tested in test_motion_kernel.py.
STRAIGHT = 0.001
AGV_LENGTH, AGV_WIDTH = 1.0, 0.6
AGV_REACH_AHEAD = (0.5, 2.8, 5.1)
AGV_REACH_BEHIND = (0.5, 0.8, 1.1)
PERSON_STOP_M = 0.8
PERSON_WARNING_M = 1.0
VEHICLE_EXTRA_M = 2.0


# S3: the test cells restart automatically (seed 001's behaviour, which these tests check) unless a test asks for
# the manual restart mode, the default of a cell without a [restart] table.
AUTOMATIC_RESTART = """
[restart]
mode = "automatic"
automatic_reason = "test cell: the protected area is fully watched"
"""


def restart_text(restart: str) -> str:
    return AUTOMATIC_RESTART if restart == "automatic" else '\n[restart]\nmode = "manual"\n'


def blockade_text(class_margins: str = "vehicle = 2.0", people_response_ms: int = 500, safe: float = 1.0,
                  warn: float = 0.5, restart: str = "automatic", max_yaw_rate_rps: float = 1.0) -> str:
    return _blockade_text(class_margins, people_response_ms, safe, warn, max_yaw_rate_rps) + restart_text(restart)


def _blockade_text(class_margins: str, people_response_ms: int, safe: float, warn: float,
                   max_yaw_rate_rps: float) -> str:
    return f"""
schema_version = 1
name = "seed000-agv"
profile = "blockade"

[timing]
ttl_ms = 200
loss_timeout_ms = 1000
hold_ms = 1000
max_cycle_ms = 50
skew_ms = 10
output_latency_ms = 10
stopping_time_ms = 200
ramp_ms = 500

[speeds]
safe = {safe}
warn = {warn}

[cell]
floor = [-10.0, -10.0, 10.0, 10.0]
grid_resolution_m = 0.25
self_tolerance_m = 0.1

[approach]
kind = "horizontal"

[people]
approach_speed_mps = 1.6
response_time_ms = {people_response_ms}
warning_margin_m = 1.0

[class_margins]
{class_margins}

[machine]
source = "agv"
length_m = {AGV_LENGTH}
width_m = {AGV_WIDTH}
max_speed_mps = 1.0
reaction_time_ms = 1000
deceleration_mps2 = 0.5
stop_margin_m = 0.3
warning_margin_m = 0.3
warning_time_ms = 2000
max_yaw_rate_rps = {max_yaw_rate_rps}

[[sources]]
id = "cam1"
role = "depth"
integrity = "crc32"
{IN_PROCESS}
[[sources]]
id = "agv"
role = "machine"
integrity = "hmac"
key_hex = "{AGV_KEY_HEX}"
"""


def blockade_cell(**kw) -> CellConfig:
    return CellConfig.from_toml(blockade_text(**kw))


# --- seed 001: the robot cell -------------------------------------------------------------------------------------
# DESIGN §7 timing: ΣT = 0.67 s, so ISO 13855 S = 2962 mm <= the 3.2 m danger radius, and the people's stop-layer
# distance (a person "walking beside" a trolley) is K x ΣT = 1.6 x 0.67 = 1.072 m.
BESIDE_M = 1.6 * 0.67
TROLLEY_TAG = "T-17"


@dataclass
class ExceptionSpec:
    tag: str = TROLLEY_TAG
    zones: tuple[str, ...] = ("warning",)
    allow_danger: bool = False
    envelope_radius_m: float = 0.8
    shadow_allowance_m: float = 0.5
    max_duration_ms: int = 10_000
    # H2, S3: an allowance that can hold a person is accepted only with the risk assessment's reason.
    shadow_reason: str = "test cell: the trolley runs in a railed lane, nobody walks beside it"

    def toml(self) -> str:
        zones = ", ".join(f'"{z}"' for z in self.zones)
        reason = f'shadow_reason = "{self.shadow_reason}"\n' if self.shadow_allowance_m > 0 and self.shadow_reason else ""
        return (f'\n[[exceptions]]\ntag = "{self.tag}"\nzones = [{zones}]\n'
                f"allow_danger = {str(self.allow_danger).lower()}\nenvelope_radius_m = {self.envelope_radius_m}\n"
                f"shadow_allowance_m = {self.shadow_allowance_m}\nmax_duration_ms = {self.max_duration_ms}\n" + reason)


def zones_text(*, danger: float = 3.2, warning: float = 4.5, interlock: float | None = None,
               mask: float | None = None, safe: float = 1.0, warn: float = 0.5, rtls: bool = False,
               person_detector: bool = False, gate: bool = False, people_excluded: bool = False,
               cam2: bool = False, exceptions: tuple[ExceptionSpec, ...] = (), count_error: str | None = None,
               restart: str = "automatic") -> str:
    text = f"""
schema_version = 1
name = "seed001-robot"
profile = "zones"

[timing]
ttl_ms = 200
loss_timeout_ms = 1000
hold_ms = 1000
max_cycle_ms = 50
skew_ms = 10
output_latency_ms = 10
stopping_time_ms = 300
perception_delay_ms = 100

[speeds]
safe = {safe}
warn = {warn}

[cell]
floor = [-6.0, -6.0, 6.0, 6.0]
grid_resolution_m = 0.25
machine_position = [0.0, 0.0]
self_tolerance_m = 0.1

[approach]
kind = "horizontal"
height_mm = 0
K_mm_s = 1600
S_R_mm = 540
S_T_mm = 100
S_W_mm = 50
"""
    if interlock is not None:
        text += f'\n[[zones]]\nname = "interlock"\nkind = "interlock"\ncircle = [0.0, 0.0, {interlock}]\n'
    text += f'\n[[zones]]\nname = "danger"\nkind = "danger"\ncircle = [0.0, 0.0, {danger}]\n'
    text += f'\n[[zones]]\nname = "warning"\nkind = "warning"\ncircle = [0.0, 0.0, {warning}]\n'
    if mask is not None:
        text += f"\n[mask]\ncircle = [0.0, 0.0, {mask}]\n"
    text += '\n[[sources]]\nid = "cam1"\nrole = "depth"\nintegrity = "crc32"\norigin = [0.0, 0.0]\n' + IN_PROCESS
    if cam2:
        text += '\n[[sources]]\nid = "cam2"\nrole = "depth"\nintegrity = "crc32"\norigin = [0.0, 5.5]\n' + IN_PROCESS
    if rtls:
        text += f'\n[[sources]]\nid = "rtls"\nrole = "rtls"\nintegrity = "hmac"\nkey_hex = "{RTLS_KEY_HEX}"\n'
    if person_detector:
        text += f'\n[[sources]]\nid = "hog"\nrole = "person_detector"\nintegrity = "hmac"\nkey_hex = "{HOG_KEY_HEX}"\n'
    if gate:
        text += f'\n[[sources]]\nid = "gate"\nrole = "gate"\nintegrity = "hmac"\nkey_hex = "{GATE_KEY_HEX}"\n'
    for spec in exceptions:
        text += spec.toml()
    if people_excluded or count_error:
        text += "\n[people_count]\n"
        if people_excluded:
            text += "people_excluded = true\n"
        if count_error:
            text += f'error_severity = "{count_error}"\n'
    return text + restart_text(restart)


def zones_cell(**kw) -> CellConfig:
    return CellConfig.from_toml(zones_text(**kw))


def alg1_cell(**kw) -> CellConfig:
    """Seed 001 Algorithm 1: people excluded by other means (the gate reads zero), an exempt trolley tag."""
    kw.setdefault("exceptions", (ExceptionSpec(),))
    return zones_cell(rtls=True, gate=True, people_excluded=True, **kw)


def alg2_cell(**kw) -> CellConfig:
    """Seed 001 Algorithm 2: a person detector (HOG) instead of the declaration."""
    kw.setdefault("exceptions", (ExceptionSpec(),))
    return zones_cell(rtls=True, person_detector=True, **kw)


# --- scene objects ------------------------------------------------------------------------------------------------
def box(ident: str, x0: float, y0: float, x1: float, y1: float, cls: str = "unknown", **kw) -> dict:
    return wire.object_entry(ident, [[x0, y0], [x1, y0], [x1, y1], [x0, y1]], cls, **kw)


def disc(ident: str, x: float, y: float, r: float, cls: str = "unknown", **kw) -> dict:
    return wire.object_entry(ident, [[x, y]], cls, radius=r, **kw)


def person(ident: str, x: float, y: float, **kw) -> dict:
    """A person seen from above: a 0.2 m disc (0.4 m across)."""
    return disc(ident, x, y, 0.2, kw.pop("cls", "human"), **kw)


def trolley(ident: str, x: float, y: float, **kw) -> dict:
    """A 0.8 m x 0.6 m trolley centred at (x, y): half diagonal 0.5 m, inside a 0.8 m envelope."""
    return box(ident, x - 0.4, y - 0.3, x + 0.4, y + 0.3, kw.pop("cls", "unknown"), **kw)


# --- the driver -----------------------------------------------------------------------------------------------------
@dataclass
class _Device:
    source: str
    mode: str
    key: bytes | None
    seq: int = 0


@dataclass
class Cell:
    """A scene on a fake clock. Every attribute is what a source currently reports."""

    cfg: CellConfig
    now: int = 0
    objects: dict = field(default_factory=dict)        # objects source id -> list of object entries
    coverage: dict = field(default_factory=dict)       # objects source id -> int bitset (default: whole floor)
    tags: list = field(default_factory=list)           # (tag, x, y, dispersion)
    count: int = 0
    agv: tuple = (0.0, 0.0, 0.0, 0.0)                  # x, y, heading, speed
    silent: set = field(default_factory=set)
    decisions: list = field(default_factory=list)

    def __post_init__(self):
        self.arb = Arbiter(self.cfg)
        self.devices = {s.id: _Device(s.id, s.integrity, s.key) for s in self.cfg.sources}
        for s in self.cfg.sources:
            if s.kind == "objects":
                self.objects.setdefault(s.id, [])
                self.coverage.setdefault(s.id, self.cfg.grid.full_mask)

    # claims
    def claim(self, source: str, t_ns: int | None = None) -> dict:
        dev = self.devices[source]
        dev.seq += 1
        t = self.now if t_ns is None else t_ns
        kind = self.cfg.source(source).kind
        if kind == "objects":
            c = wire.objects_claim(source, 0, dev.seq, t, format_mask(self.coverage[source]),
                                   list(self.objects[source]))
        elif kind == "tags":
            c = wire.tags_claim(source, 0, dev.seq, t, list(self.tags))
        elif kind == "people_count":
            c = wire.people_count_claim(source, 0, dev.seq, t, self.count)
        else:
            x, y, heading, speed = self.agv
            c = wire.machine_state_claim(source, 0, dev.seq, t, x, y, heading, wire.along_heading(heading, speed))
        return wire.seal(c, dev.mode, dev.key)

    def send_all(self) -> None:
        for source in self.devices:
            if source not in self.silent:
                verdict = self.arb.submit(self.claim(source), self.now)
                assert verdict.accepted, verdict

    def step(self, ms: int = 50):
        self.now += ms * MS
        self.send_all()
        d = self.arb.decide(self.now)
        self.decisions.append(d)
        return d

    def run(self, ms: int, every: int = 50):
        """Advance ``ms`` milliseconds in host cycles of ``every`` ms; the decisions made."""
        out = []
        for _ in range(ms // every):
            out.append(self.step(every))
        return out

    def start(self):
        """Start-up INTERLOCK, an operator's reset with the scene as it is, and the hold: SAFE (or what the scene
        demands) at the returned decision."""
        self.send_all()
        first = self.arb.decide(self.now)
        assert first.state == Severity.INTERLOCK
        self.arb.set_reset_input(True, self.now + 50 * MS)
        self.step(50)
        self.arb.set_reset_input(False, self.now + 50 * MS)
        return self.run(self.cfg.timing.hold_ns // MS + 100)[-1]

    def mask(self, shape: Shape) -> int:
        return self.cfg.grid.mask_of(shape)


def started(cfg: CellConfig, **scene) -> Cell:
    """A cell taken through start-up, reset and hold with the scene given; a mobile machine stands still (it has
    no energy) until SAFE, then reports the speed of ``agv``."""
    agv = scene.pop("agv", (0.0, 0.0, 0.0, 0.0))
    cell = Cell(cfg, agv=agv[:3] + (0.0,), **scene)
    d = cell.start()
    assert d.state == Severity.SAFE, d.reasons
    cell.agv = agv
    return cell


def layer_pairs_of(decision, reason: str = "OVERLAP") -> set[tuple[str, str]]:
    """(machine layer, object layer) names listed by the decision's overlap reasons."""
    pairs = set()
    for r in decision.reasons:
        if r.reason.name == reason and r.detail:
            for item in r.detail.split(","):
                m, o = item.split("x")
                pairs.add((m, o))
    return pairs


def unit(heading: float) -> tuple[float, float]:
    return math.cos(heading), math.sin(heading)
