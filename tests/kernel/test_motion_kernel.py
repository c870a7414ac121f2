"""The kernel on models/motion.py: layers along the velocity vector (T2, issue 11 item 10), the machine's own area
at each snapshot's sampling time (pose lag, T3, H4), and the machine's floor shadow judged by the step (H4, V1).

Oracles: the braking path and the shadow worked out by hand in each docstring (seed 000 §2.3's braking distance
v t_r + v^2 / 2a; the shadow of a prism seen from a point, k = h_c / (h_c - h_m)); the thresholds the step judges
are changed and abstract()'s output compared (DESIGN §4: abstract() measures, step judges).
"""
from __future__ import annotations

import copy
import math
import random
import re

from kernel import CellConfig, Reason, Severity, wire
from kernel.abstract import MACHINE_SHADOW, MachineLayers, abstract
from tests.models.seed000_layers import machine_blockade
from models.geometry import point_distance
from models.motion import body_rectangle
from tests.kernel.seed_cells import MS, STRAIGHT, Cell, blockade_text, box, disc, started


class MovingCell(Cell):
    """The seed-cells driver whose machine reports a velocity vector (cell frame) beside its heading."""

    velocity: tuple = (0.0, 0.0)

    def claim(self, source: str, t_ns: int | None = None) -> dict:
        if self.cfg.source(source).kind != "machine_state":
            return super().claim(source, t_ns)
        dev = self.devices[source]
        dev.seq += 1
        x, y, heading, _ = self.agv
        c = wire.machine_state_claim(source, 0, dev.seq, self.now if t_ns is None else t_ns, x, y, heading,
                                     self.velocity)
        return wire.seal(c, dev.mode, dev.key)


def holonomic_cell() -> CellConfig:
    """seed_cells' AGV (1.0 x 0.6 m, reaction 1.0 s, deceleration 0.5 m/s^2, stop margin 0.3, warning margin 0.3,
    warning time 2 s) made holonomic with a 2 m/s top speed."""
    text = blockade_text(max_yaw_rate_rps=STRAIGHT).replace("max_speed_mps = 1.0", "max_speed_mps = 2.0")
    text = text.replace("[machine]\n", "[machine]\nholonomic = true\n")
    return CellConfig.from_toml(text)


def test_a_holonomic_machine_driving_sideways_stops_for_a_person_in_its_real_braking_path():
    """Issue 11 item 10: heading +x, velocity (0, 2) m/s. Braking distance 2 x 1.0 + 2^2 / (2 x 0.5) = 6 m along +y:
    the stop layer spans y up to 0.3 (half width) + 6 + 0.3 (margin) = 6.6 m. A person (disc r 0.2) at (0, 3) is
    in it: STOP, no energy. Stretched along the heading instead, the stop layer would reach 0.6 m aside and only the
    warning layers would meet (WARN with energy), which is what the kernel gave before."""
    cell = started(holonomic_cell())
    cell.__class__ = MovingCell
    cell.velocity = (0.0, 2.0)
    assert cell.step().state == Severity.SAFE
    cell.objects["cam1"] = [disc("p", 0.0, 3.0, 0.2, "human")]
    d = cell.step()
    assert d.state == Severity.STOP and not d.energy, d.reasons
    assert any(r.reason == Reason.OVERLAP and "stopx" in r.detail for r in d.reasons), d.reasons


def test_sideways_the_path_ahead_of_the_heading_is_only_the_warning_overlap():
    """The same machine, the person at (3, 0), ahead of the heading but off the real path: the machine's layers
    reach x 0.5 + 0.3 = 0.8 (stop) and 1.1 (warning, + 0.3); the person's stop layer reaches 3.0 - 0.2 - 0.8 = 2.0
    and its warning layer 1.0 < 1.1: warning x warning only, WARN (energy on, reduced speed)."""
    cell = started(holonomic_cell())
    cell.__class__ = MovingCell
    cell.velocity = (0.0, 2.0)
    cell.objects["cam1"] = [disc("p", 3.0, 0.0, 0.2, "human")]
    d = cell.step()
    assert d.state == Severity.WARN and d.energy, d.reasons


def test_a_non_holonomic_machine_reporting_sideways_motion_is_refused():
    """The configured kinematics cannot produce a velocity across the heading: the report is rejected (C1), not
    believed, and the machine source goes stale (STOP)."""
    cell = started(CellConfig.from_toml(blockade_text()))
    cell.__class__ = MovingCell
    cell.velocity = (0.0, 1.0)
    cell.now += 50 * MS
    verdict = cell.arb.submit(cell.claim("agv"), cell.now)
    assert not verdict.accepted and verdict.reason == Reason.BOUNDS, verdict


# --- pose lag: the own area at the camera's sampling time (T3, H4) ------------------------------------------------
LAG_MS = 150


def lagged_step(cell: Cell, blob: dict, lag_ms: int = LAG_MS):
    """One host cycle: the machine reports at now, the camera's frame was sampled ``lag_ms`` earlier."""
    cell.now += 50 * MS
    cell.objects["cam1"] = [blob]
    assert cell.arb.submit(cell.claim("agv"), cell.now).accepted
    assert cell.arb.submit(cell.claim("cam1", cell.now - lag_ms * MS), cell.now).accepted
    return cell.arb.decide(cell.now)


def forward_cell() -> Cell:
    """The AGV driving +x at 1 m/s; its camera's frames from now on sampled 150 ms before they are submitted
    (three cycles with only the machine reporting, so that the camera's sampling times keep increasing)."""
    cell = started(CellConfig.from_toml(blockade_text(max_yaw_rate_rps=STRAIGHT)), agv=(0.0, 0.0, 0.0, 1.0))
    for _ in range(3):
        cell.now += 50 * MS
        assert cell.arb.submit(cell.claim("agv"), cell.now).accepted
        assert cell.arb.decide(cell.now).state == Severity.SAFE
    return cell


def test_the_machines_own_blob_sampled_before_its_report_is_the_machine_within_a_tenth_of_a_metre():
    """DESIGN §3 "pose lag": the AGV (body x -0.5..0.5, y -0.3..0.3 at its report) drives +x at 1 m/s; the camera
    sampled it 150 ms earlier, 0.15 m further back (x -0.65..0.35). Against the reported body that reaches 0.15 m
    beyond, more than the 0.10 m band (a merge, STOP); moved to the camera's sampling time (at most 1 m/s x 0.15 s)
    it is the machine itself: SAFE."""
    cell = forward_cell()
    d = lagged_step(cell, box("agv", -0.65, -0.3, 0.35, 0.3))
    assert d.state == Severity.SAFE, d.reasons
    # control: the same blob sampled at the machine's own report time is 0.15 m beyond the body: a merge
    control = forward_cell()
    d = lagged_step(control, box("blob", -0.65, -0.3, 0.35, 0.3), lag_ms=0)
    assert d.state == Severity.STOP and any(r.reason == Reason.MERGED_DETECTION for r in d.reasons), d.reasons


def test_a_lagged_blob_with_human_evidence_is_a_merge():
    """H4: the same blob carrying the human-evidence flag is never the machine itself: a merge, STOP."""
    cell = forward_cell()
    d = lagged_step(cell, box("agv", -0.65, -0.3, 0.35, 0.3, human_evidence=True))
    assert d.state == Severity.STOP and any(r.reason == Reason.MERGED_DETECTION for r in d.reasons), d.reasons


def test_a_blob_beyond_where_the_machine_could_have_been_is_a_merge():
    """Bounded by the permitted speed: in 150 ms the body's points move at most 1 m/s x 0.15 s + its half diagonal
    (0.583 m) x the turn (0.001 rad/s x 0.15 s) = 0.15 m. A blob reaching 0.6 m behind the reported body is beyond
    that plus the 0.10 m band: a merge (T3), STOP."""
    cell = forward_cell()
    d = lagged_step(cell, box("blob", -1.1, -0.3, 0.4, 0.3))
    assert d.state == Severity.STOP and any(r.reason == Reason.MERGED_DETECTION for r in d.reasons), d.reasons


# --- the machine's floor shadow (H4, V1) ---------------------------------------------------------------------------
def shadow_text(machine_height: float, person_height: float = 1.0) -> str:
    """seed_cells' AGV cell with its camera at (-3, 0), 3 m above the floor, and the machine's height given."""
    text = blockade_text(max_yaw_rate_rps=STRAIGHT)
    text = text.replace('id = "cam1"\nrole = "depth"\n', 'id = "cam1"\nrole = "depth"\norigin = [-3.0, 0.0]\n'
                        'height_m = 3.0\n', 1)
    text = text.replace("[machine]\n", f"[machine]\nheight_m = {machine_height}\n")
    return re.sub(r"(?m)^warning_margin_m = 1.0$", f"warning_margin_m = 1.0\nmin_person_height_m = {person_height}",
                  text, count=1)


# The cell x 0.75..1.0, y 0..0.25 (0.25 m grid): beyond the AGV's front (x 0.5) but within its shadow from the
# camera at (-3, 0, 3 m): a 0.5 m tall body's top outline is scaled by k = 3 / 2.5 = 1.2 about the camera, so
# the shadow reaches x -3 + 1.2 x 3.5 = 1.2 and, at x = 1.0, |y| up to 0.36 (the hull of body and top outline).
SHADOW_CELL = (0.8, 0.1)


def test_a_low_machines_floor_shadow_is_the_machine():
    """DESIGN §3: the floor the 0.5 m AGV hides from the camera is attributed to the machine (0.5 < 1.0 m, the
    smallest person): the camera reports that cell unobserved, yet nothing unknown stands there: SAFE."""
    cfg = CellConfig.from_toml(shadow_text(0.5))
    cell = started(cfg, agv=(0.0, 0.0, 0.0, 0.1))
    cell.coverage["cam1"] = cfg.grid.full_mask & ~(1 << cfg.grid.cell_index(*SHADOW_CELL))
    d = cell.step()
    assert d.state == Severity.SAFE, d.reasons


def test_a_tall_machines_floor_shadow_stays_unknown_whatever_the_coverage_says():
    """A 1.2 m machine (not lower than the 1.0 m person): a person can stand wholly in its shadow, so the floor
    it hides stays unknown (V1) even though the camera's coverage claims it (its view ended on the machine): STOP,
    the machine shadow named. With the smallest person assumed 1.5 m tall, the same measurement is the machine's."""
    cfg = CellConfig.from_toml(shadow_text(1.2))
    cell = started_or_stopped(cfg)
    d = cell.step()
    assert d.state >= Severity.STOP and not d.energy, d.reasons
    assert any(r.reason == Reason.UNOBSERVED and r.subject == MACHINE_SHADOW for r in d.reasons), d.reasons
    taller = CellConfig.from_toml(shadow_text(1.2, person_height=1.5))
    assert started(taller, agv=(0.0, 0.0, 0.0, 0.1)).step().state == Severity.SAFE


def started_or_stopped(cfg: CellConfig) -> Cell:
    """Start-up and reset with the whole floor covered; the tall machine's shadow keeps it in STOP."""
    cell = Cell(cfg, agv=(0.0, 0.0, 0.0, 0.0))
    cell.send_all()
    cell.arb.decide(cell.now)
    cell.arb.set_reset_input(True, cell.now + 50 * MS)
    cell.step(50)
    return cell


def test_abstract_measures_the_shadow_and_the_step_judges_it():
    """DESIGN §4: changing min_person_height_m (the step's threshold) leaves abstract()'s facts unchanged; the
    shadow region is measured, marked as the machine's shadow, in both."""
    facts = []
    for person_height in (1.0, 1.5):
        cell = Cell(CellConfig.from_toml(shadow_text(1.2, person_height)), agv=(0.0, 0.0, 0.0, 0.1))
        cell.now = 100 * MS
        cell.send_all()
        facts.append(abstract(cell.cfg, cell.arb.geometry, cell.arb._context(cell.now)).facts)
    assert facts[0] == facts[1]
    assert any(o.machine_shadow and o.unobserved and o.ident == MACHINE_SHADOW for o in facts[0].objects)


def test_a_tall_machine_needs_every_depth_sources_height_and_a_camera_above_it():
    """check-config (H4): without the camera's height the tall machine's shadow cannot be found; a camera at or
    below the machine's top would see an unbounded shadow."""
    from kernel import ConfigError
    import pytest
    text = shadow_text(1.2).replace("height_m = 3.0\n", "", 1)
    with pytest.raises(ConfigError) as info:
        CellConfig.from_toml(text)
    assert info.value.key == "sources[0].height_m" and "H4" in info.value.rule
    with pytest.raises(ConfigError) as info:
        CellConfig.from_toml(shadow_text(1.2).replace("height_m = 3.0\n", "height_m = 1.2\n", 1))
    assert info.value.key == "sources[0].height_m"


# --- the yaw sweep: brute force over true braking trajectories (T2) ----------------------------------------------
def braking_trajectory_points(v: float, reaction: float, decel: float, yaw_rate: float, length: float,
                              width: float, steps: int = 300):
    """The body's corners and edge midpoints along one true stopping manoeuvre from the origin heading +x: speed v
    for the reaction time, then decelerating at ``decel`` to 0, turning at a constant ``yaw_rate`` meanwhile
    (Euler integration in small steps, independent of models.motion)."""
    horizon = reaction + v / decel
    dt = horizon / steps
    x = y = heading = 0.0
    out = []
    for k in range(steps + 1):
        t = k * dt
        ux, uy = math.cos(heading), math.sin(heading)
        for a, b in ((1, 1), (1, -1), (-1, 1), (-1, -1), (1, 0), (0, 1), (0, -1)):
            out.append((x + a * length / 2 * ux - b * width / 2 * uy, y + a * length / 2 * uy + b * width / 2 * ux))
        speed = v if t < reaction else max(0.0, v - decel * (t - reaction))
        x, y = x + speed * ux * dt, y + speed * uy * dt
        heading += yaw_rate * dt
    return out


def test_the_stop_layer_holds_every_true_stopping_manoeuvre_within_the_yaw_rate_bound():
    """T2 (DESIGN §3, seed 000 §2.3): the stop layer the kernel builds must contain the body along every way the
    machine can stop: here 40 random constant yaw rates within +-0.6 rad/s (the configured bound) at the permitted
    1 m/s (reaction 1 s, deceleration 0.5 m/s^2: 2 m of braking). Negative control: the straight stretch along the
    heading (seed 000's layers without the sweep) misses part of them."""
    text = blockade_text(max_yaw_rate_rps=0.6)
    cell = started(CellConfig.from_toml(text), agv=(0.0, 0.0, 0.0, 1.0))
    cell.step()
    layers = MachineLayers(cell.arb.geometry, cell.arb._context(cell.now))
    stop = layers.shapes[1]
    straight = machine_blockade(body_rectangle(0.0, 0.0, 0.0, 1.0, 0.6), 0.0, 1.0, 1.0, 0.5, 0.3, 0.3, 2.0).stop
    rng = random.Random(11)
    missed_by_straight = 0
    for _ in range(40):
        w = rng.uniform(-0.6, 0.6)
        points = braking_trajectory_points(1.0, 1.0, 0.5, w, 1.0, 0.6)
        worst = max(point_distance(stop, px, py) for px, py in points)
        assert worst <= 1e-9, (w, worst)
        missed_by_straight += any(point_distance(straight, px, py) > 1e-6 for px, py in points)
    assert missed_by_straight > 20


def test_a_person_on_a_turning_machines_path_stops_it_where_the_straight_layers_only_warn():
    """The AGV (yaw bound 0.6 rad/s) at 1 m/s, heading +x. Turning left at 0.6 rad/s while it stops (3 s), its
    centre ends near (1.47, 1.10) heading 1.8 rad, its front edge centred near (1.35, 1.59) (the oracle's
    integration above). A person (disc r 0.1) at (1.35, 2.65) is 1.06 m from that edge: its stop layer (0.1 +
    K x T 0.8 = 0.9 m) meets the machine's stop layer (that body + 0.3 m): STOP. The straight layers of a machine
    that barely turns reach y 0.6 (stop) and 0.9 (warning) aside: 1.95 m and 1.65 m from the person's disc, beyond
    its warning layer's 1.8 m from the stop layer, within it from the warning layer: WARN (the control below)."""
    for yaw_bound, state in (("0.6", Severity.STOP), ("0.001", Severity.WARN)):
        text = blockade_text(max_yaw_rate_rps=float(yaw_bound))
        cell = started(CellConfig.from_toml(text), agv=(0.0, 0.0, 0.0, 1.0))
        cell.objects["cam1"] = [disc("p", 1.35, 2.65, 0.1, "human")]
        d = cell.step()
        assert d.state == state, (yaw_bound, d.reasons)


# --- S3: the pose-lag band is a hiding place when it can hold a person (check-config) -------------------------
def lag_probe(cell: Cell, blob: dict, lag_ms: int, camera_late: bool = True):
    """One decision on a copy of ``cell`` (standing still, SAFE): the camera's frame sampled ``lag_ms`` before the
    machine's report, or the machine's report ``lag_ms`` before the frame (``camera_late=False``). The host decides
    every 50 ms; until the lagging source's sampling time has passed its previous one (item 4) only the other
    source reports."""
    probe = copy.deepcopy(cell)
    lagging, current = ("cam1", "agv") if camera_late else ("agv", "cam1")
    for _ in range(lag_ms // 50):
        probe.now += 50 * MS
        assert probe.arb.submit(probe.claim(current), probe.now).accepted
        assert probe.arb.decide(probe.now).state == Severity.SAFE
    probe.now += 50 * MS
    probe.objects["cam1"] = [blob]
    assert probe.arb.submit(probe.claim(current), probe.now).accepted
    assert probe.arb.submit(probe.claim(lagging, probe.now - lag_ms * MS), probe.now).accepted
    return probe.arb.decide(probe.now)


def positions_beside_the_body(diameter: float, gaps: list[float]):
    """Disc centres beside the AGV's body (x -0.5..0.5, y -0.3..0.3) on each side and at each corner, the disc's
    edge ``gap`` from the body."""
    r = diameter / 2
    for g in gaps:
        k = (r + g) / math.sqrt(2)
        yield from ((0.0, 0.3 + r + g), (0.0, -0.3 - r - g), (0.5 + r + g, 0.0), (-0.5 - r - g, 0.0),
                    (0.5 + k, 0.3 + k))


def hiding_text(ttl_ms: int, diameter: float) -> str:
    text = blockade_text(max_yaw_rate_rps=STRAIGHT).replace("ttl_ms = 200", f"ttl_ms = {ttl_ms}")
    return text.replace("warning_margin_m = 1.0", f"warning_margin_m = 1.0\nmin_person_diameter_m = {diameter}", 1)


def person_blob(ident: str, x: float, y: float, diameter: float, visible_half: bool) -> dict:
    """An unlabelled blob of a person's size; with ``visible_half`` the adapter reports as seen directly only the
    half facing the machine (a camera on the machine's side), the rest being hidden depth (H4)."""
    r = diameter / 2
    if not visible_half:
        return disc(ident, x, y, r)
    toward = math.atan2(-y, -x)
    arc = [(x + r * math.cos(toward + math.radians(a)), y + r * math.sin(toward + math.radians(a)))
           for a in range(-90, 91, 15)]
    return disc(ident, x, y, r, visible=arc)


def test_a_person_sized_pose_lag_band_is_an_s3_hiding_place():
    """The kernel hides an unlabelled 0.24 m blob 1 cm beside the AGV's side when the camera's frame is 150 ms
    older than the machine's report: the machine could have been there (1 m/s permitted x 0.15 s + the 0.10 m band
    = 0.25 m). check-config must then list the machine's band as a place a person can stand unseen (S3); it listed
    only the 0.10 m band, which no 0.24 m person fits."""
    cfg = CellConfig.from_toml(hiding_text(200, 0.24))
    cell = started(cfg)
    hidden = lag_probe(cell, disc("p", 0.0, 0.3 + 0.12 + 0.01, 0.12), 150)
    assert hidden.state == Severity.SAFE, hidden.reasons            # the kernel takes the blob for the machine
    control = lag_probe(cell, disc("p", 0.0, 0.3 + 0.12 + 0.01, 0.12), 0)
    assert control.state == Severity.STOP, control.reasons           # without lag it is a merge beside the machine
    places = cfg.person_hiding_places()
    assert any("self band" in p and "pose lag" in p for p in places), places


def test_the_visible_half_of_a_person_is_what_must_fit_the_band():
    """H4 judges "the machine itself" on the part a camera saw directly. A 0.2 m person 1 cm beside the AGV, its
    machine-facing half visible, the frame 49 ms older than the report (TTL 50 ms): the visible half (0.1 m deep)
    lies within the 0.10 m band plus 0.049 m of lag, so the kernel takes it for the machine, though the whole disc
    (0.2 m) would not fit. check-config must list the band for that person, and did not."""
    cfg = CellConfig.from_toml(hiding_text(50, 0.2))
    cell = started(cfg)
    y = 0.3 + 0.1 + 0.01
    assert lag_probe(cell, person_blob("p", 0.0, y, 0.2, visible_half=True), 49).state == Severity.SAFE
    assert lag_probe(cell, person_blob("p", 0.0, y, 0.2, visible_half=False), 49).state == Severity.STOP
    assert any("self band" in p for p in cfg.person_hiding_places()), cfg.person_hiding_places()


def test_where_check_config_lists_no_hiding_place_no_person_beside_the_machine_is_taken_for_it():
    """Brute force over the bound: TTL 20 ms, skew 10 ms, a barely turning AGV, persons of 0.3 m: the band is at
    most 0.10 + 1 m/s x 0.03 s + the arc allowance = 0.135 m, less than the visible half of a person (0.15 m), so
    check-config lists nothing. Then no 0.3 m blob placed around the body, at any gap, wholly visible or with only
    its machine-facing half visible, with the frame up to 19 ms older or younger than the report, is the machine:
    each gives STOP (a merge or the stop layer), never SAFE."""
    cfg = CellConfig.from_toml(hiding_text(20, 0.3))
    assert cfg.person_hiding_places() == []
    cell = started(cfg)
    gaps = [g / 100 for g in range(0, 21, 2)]
    for n, (x, y) in enumerate(positions_beside_the_body(0.3, gaps)):
        for lag, camera_late in ((0, True), (19, True), (19, False)):
            for half in (False, True):
                d = lag_probe(cell, person_blob(f"p{n}", x, y, 0.3, half), lag, camera_late)
                assert d.state != Severity.SAFE, (x, y, lag, camera_late, half)
    # control: the same probes find the hiding place where TTL 200 ms lets the band reach 0.315 m
    wide = started(CellConfig.from_toml(hiding_text(200, 0.3)))
    assert wide.cfg.person_hiding_places()
    assert any(lag_probe(wide, person_blob(f"p{n}", x, y, 0.3, True), 150).state == Severity.SAFE
               for n, (x, y) in enumerate(positions_beside_the_body(0.3, gaps)))
