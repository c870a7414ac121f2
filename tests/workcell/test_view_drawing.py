"""The drawing model draws what the kernel judged (issue: one drawing model, two renderers; DESIGN §8).

Oracles are independent of the kernel's code: exact rectangle-to-disc distances for the cells, the configuration's
numbers for the zones, the recorded decision for the state.
"""
from __future__ import annotations

import json
import math

import pytest

from kernel import wire
from models.grid import format_mask
from tests.workcell.view_logs import MS, design7, write_log
from workcell.view.follower import Follower


def rect_disc_distance(rect, cx, cy):
    x0, y0, x1, y1 = rect
    dx = max(x0 - cx, 0.0, cx - x1)
    dy = max(y0 - cy, 0.0, cy - y1)
    return math.hypot(dx, dy)


def cells_of(runs, res=None):
    """Rectangles of runs -> the set of unit cells (rounded corners), for set comparisons."""
    out = set()
    for x0, y0, x1, y1 in runs:
        step = res or (y1 - y0)
        for k in range(round((x1 - x0) / step)):
            out.add((round(x0 + k * step, 4), round(y0, 4), round(x0 + (k + 1) * step, 4), round(y1, 4)))
    return out


def all_cells(model):
    xmin, ymin, xmax, ymax = model["cell"]["floor"]
    res = model["cell"]["res"]
    return {(round(xmin + c * res, 4), round(ymin + r * res, 4), round(xmin + (c + 1) * res, 4),
             round(ymin + (r + 1) * res, 4)) for r in range(model["cell"]["nrows"]) for c in range(model["cell"]["ncols"])}


def frames_of(path):
    follower = Follower()
    frames = []
    for line in open(path):
        frame = follower.feed(json.loads(line))
        if frame is not None:
            frames.append(frame)
    return follower, frames


@pytest.fixture(scope="module")
def cells_stop_log(tmp_path_factory):
    """A person whose footprint stays outside the 3.2 m danger zone (nearest point 3.4 m) but whose reported
    cells (its footprint and the shadow it casts towards the robot) reach into it: the kernel stops (V1, T1)."""
    cfg = design7()
    grid = cfg.grid

    def objects(t_ms):
        if t_ms < 2000:
            return []
        cells = grid.mask_of(__import__("models.geometry", fromlist=["Shape"]).Shape.rectangle(3.05, -0.2, 3.8, 0.2))
        return [wire.object_entry("p1", [[3.4, -0.2], [3.8, -0.2], [3.8, 0.2], [3.4, 0.2]], "human",
                                  cells=format_mask(cells))]
    return cfg, write_log(tmp_path_factory.mktemp("v") / "cells.audit.jsonl", cfg, objects)


def test_stop_map_shows_the_cells_that_caused_it(cells_stop_log):
    cfg, log = cells_stop_log
    follower, frames = frames_of(log)
    assert not follower.out_of_step
    stop = next(f for f in frames if f["t_ns"] >= 2100 * MS and f["drawing"]["decision"]["state"] == "STOP")
    model = stop["drawing"]
    assert model["geometry_ok"]
    person = next(o for o in model["objects"] if o["id"] == "cam1/p1")
    # the footprint itself is outside the danger disc ...
    assert min(math.hypot(x, y) for x, y in person["footprint"]["core"]) > 3.2 + 0.1
    # ... but cells attributed to it, drawn in the model, meet it: they are what stopped the machine
    inside = [r for r in person["cells"] if rect_disc_distance(r, 0.0, 0.0) < 3.2]
    assert inside, "the STOP map must show the cells that reach into the danger zone"
    assert person["zone"] == "danger" and person["severity"] == "STOP"
    assert ["danger", "body"] in person["meets"]
    assert any(r["reason"] == "OVERLAP" and r["subject"] == "cam1/p1" and "STOP" in r["text"]
               for r in model["decision"]["reasons"])


def test_zones_are_the_configured_ones_and_labelled(cells_stop_log):
    cfg, log = cells_stop_log
    _, frames = frames_of(log)
    layers = frames[-1]["drawing"]["layers"]
    assert [(l["name"], l["shape"]["core"], l["shape"]["radius"]) for l in layers] == [
        ("danger", [[0.0, 0.0]], 3.2), ("warning", [[0.0, 0.0]], 4.5)]      # design7.toml
    assert [l["label"] for l in layers] == ["danger zone (danger: STOP)", "warning zone (warning: WARN)"]
    # the outline polygon is inscribed in the circle, close to it
    for l in layers:
        r = l["shape"]["radius"]
        assert all(r * 0.995 <= math.hypot(x, y) <= r + 1e-4 for x, y in l["shape"]["outline"])   # rounded to 0.1 mm


def test_every_frame_matches_the_recorded_decision(cells_stop_log):
    _, log = cells_stop_log
    recorded = [json.loads(json.loads(line)["decision"]) for line in open(log)
                if json.loads(line)["type"] == "decision"]
    _, frames = frames_of(log)
    assert [f["drawing"]["decision"]["state"] for f in frames] == [d["state"] for d in recorded]
    assert [f["drawing"]["decision"]["counter"] for f in frames] == [d["counter"] for d in recorded]
    assert all(f["drawing"]["geometry_ok"] for f in frames)
    states = [d["state"] for d in recorded]
    assert states[0] == "INTERLOCK" and "STOP" in states and "SAFE" in states


def test_unobserved_watched_cells_are_drawn_as_unknown(tmp_path):
    """V1: a camera that observes only half the floor leaves watched cells unobserved: drawn as the unknown object
    the kernel counts them as, each drawn cell watched (inside the 4.5 m zone's cells) and not observed."""
    cfg = design7()
    grid = cfg.grid
    from kernel import Arbiter
    from models.geometry import Shape
    left = grid.mask_of(Shape.rectangle(-6.0, -6.0, -0.01, 6.0)) & ~grid.mask_of(Shape.rectangle(0, -6, 6, 6))
    arb = Arbiter(cfg)
    claim = wire.seal(wire.objects_claim("cam1", 0, 1, 0, format_mask(left), []), "crc32")
    arb.submit(claim, 10 * MS)
    from workcell.view.kernel_adapter import judge
    from workcell.view.drawing import drawing
    judged = judge(arb, 20 * MS)
    model = drawing(cfg, judged.geometry, judged.decision, judged.exceptions)
    unknown = next(u for u in model["unknown"] if u["id"] == "unobserved")
    assert unknown["n_cells"] > 0 and unknown["severity"] == "STOP"
    for x0, y0, x1, y1 in unknown["cells"]:
        for k in range(round((x1 - x0) / grid.res)):          # each cell of the run: not observed
            index = grid.cell_index(x0 + (k + 0.5) * grid.res, (y0 + y1) / 2)
            assert not (left >> index) & 1
        assert rect_disc_distance((x0, y0, x1, y1), 0, 0) <= 4.5 + 1e-9   # only watched cells
    assert any(r["reason"] == "UNOBSERVED" for r in model["decision"]["reasons"])


def test_out_of_step_follower_draws_no_geometry(cells_stop_log):
    """A lost record makes the shadow arbiter untrustworthy: the decision is still shown, its geometry is not."""
    _, log = cells_stop_log
    follower = Follower()
    lines = [json.loads(line) for line in open(log)]
    frames = []
    dropped = False
    for rec in lines:
        if rec["type"] == "claim" and rec["now"] > 2500 * MS and not dropped:
            dropped = True
            follower.lost_records(1)
            continue
        frame = follower.feed(rec)
        if frame:
            frames.append(frame)
    late = [f for f in frames if f["t_ns"] > 2500 * MS]
    assert late and not any(f["drawing"]["geometry_ok"] for f in late)
    assert all(f["drawing"]["objects"] == [] for f in late)
    assert "out of step" in late[-1]["drawing"]["geometry_problem"]


def test_png_map_labels_every_zone(cells_stop_log):
    pytest.importorskip("matplotlib")
    from workcell.plots import draw_model
    import matplotlib.pyplot as plt
    _, log = cells_stop_log
    _, frames = frames_of(log)
    model = next(f for f in frames if f["drawing"]["decision"]["state"] == "STOP" and f["drawing"]["objects"])
    fig, ax = plt.subplots()
    draw_model(ax, model["drawing"])
    texts = [t.get_text() for t in ax.texts]
    plt.close(fig)
    assert "danger zone (danger: STOP)" in texts and "warning zone (warning: WARN)" in texts
    assert any("cam1/p1" in t and "danger: STOP" in t for t in texts)


def test_outline_points_lie_on_the_shape_boundary():
    """Every outline point is exactly the radius away from the core (on the Minkowski sum's boundary), and the
    polygon's area approaches the exact area A_core + perimeter x r + pi r^2."""
    from models.geometry import Shape, point_distance
    from workcell.view.drawing import outline
    for shape in (Shape.circle(1, 2, 0.5), Shape.capsule(0, 0, 2, 1, 0.3),
                  Shape.hull([(0, 0), (1, 0), (1, 1), (0, 1)], 0.2), Shape.hull([(0, 0), (3, 0.1), (1, 2)], 0.7)):
        pts = outline(shape)
        core = Shape(shape.core, 0.0)
        assert max(abs(point_distance(core, x, y) - shape.radius) for x, y in pts) < 1e-9
        area = 0.5 * abs(sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in zip(pts, pts[1:] + pts[:1])))
        c = list(shape.core)
        perimeter = sum(math.dist(a, b) for a, b in zip(c, c[1:] + c[:1])) if len(c) > 1 else 0.0
        core_area = 0.5 * abs(sum(x0 * y1 - x1 * y0 for (x0, y0), (x1, y1) in zip(c, c[1:] + c[:1])))
        exact = core_area + perimeter * shape.radius + math.pi * shape.radius ** 2
        assert exact * 0.995 <= area <= exact


def test_s001_2b_stop_map_draws_the_cells_that_caused_the_stop(tmp_path):
    """The demo's scenario 2b (a tagged person walks in): at the STOP the reported footprint is still outside the
    3.2 m danger zone, and the map draws the person's grid cells that reach into it (issue: the old map showed the
    person 3.40 m out with nothing inside the zone)."""
    pytest.importorskip("matplotlib")
    from workcell import pipeline, plots, scenario
    result = pipeline.run(scenario.load(scenario.SCENARIOS / "s001_2b_tagged_person.toml"), tmp_path)
    paths = plots.write_all(result, tmp_path)
    stop = next(s for s in result.snapshots if s.state == "STOP" and s.t_ms > 2500)      # the person, not the reset
    assert any(p.name.endswith(f"{stop.t_ms:06d}ms-STOP.png") for p in paths)
    model = plots.drawings_at(result.log, [stop.t_ms * MS], result.scenario.config.raw)[stop.t_ms * MS]
    assert model["geometry_ok"] and model["decision"]["state"] == "STOP"
    cause = [r["subject"] for r in model["decision"]["reasons"] if r["reason"] == "OVERLAP" and r["severity"] == "STOP"]
    person = next(o for o in model["objects"] if o["id"] in cause)
    nearest = min(math.hypot(x, y) for x, y in person["footprint"]["outline"])
    assert nearest > 3.2                                  # the footprint alone would not stop the robot ...
    danger = next(l for l in model["layers"] if l["name"] == "danger")
    # the kernel's cells of the danger zone cover the disc (every cell whose square meets it: an independent check)
    assert cells_of(danger["cells"]) >= {c for c in all_cells(model) if rect_disc_distance(c, 0.0, 0.0) <= 3.2}
    assert cells_of(person["cells"]) & cells_of(danger["cells"])       # ... its cells meeting the zone's cells do
    labels = [l["label"] for l in model["layers"]]
    assert labels == ["danger zone (danger: STOP)", "warning zone (warning: WARN)"]


def test_keypoint_records_are_display_only_and_bounded(cells_stop_log):
    """Seed 002's 3D keypoints ride along to the page; they never reach the arbiter (the decisions stay those
    recorded), malformed points are dropped, and they expire with the TTL."""
    _, log = cells_stop_log
    follower = Follower()
    frames = []
    for line in open(log):
        rec = json.loads(line)
        if rec["type"] == "decision" and rec["now"] == 2000 * MS:
            follower.feed({"type": "keypoints", "now": 1990 * MS, "source": "kp1",
                           "persons": [{"person": "a", "points": [[1.0, 2.0, 1.6], [1, "x", 0], [1e9, 0, 0]]}]})
        frame = follower.feed(rec)
        if frame:
            frames.append(frame)
    assert not follower.out_of_step
    at = {f["t_ns"]: f["keypoints3d"] for f in frames}
    # each drawn person says which frame its points come from (1990 ms), not only the decision it rides with
    assert at[2000 * MS] == [{"person": "a", "points": [[1.0, 2.0, 1.6]], "t_ns": 1990 * MS}]
    assert at[2150 * MS] == [{"person": "a", "points": [[1.0, 2.0, 1.6]], "t_ns": 1990 * MS}]
    assert at[2200 * MS] == []                         # 210 ms old: past the 200 ms TTL


# The AGV cell with a yaw-rate bound near zero, as the kernel's Table 1 tests use it (tests/kernel/seed_cells.py
# STRAIGHT): over the 1.5 s stop horizon its layers turn by +-0.0015 rad, so seed 000's straight layers apply to
# within that sweep (a corner 0.47 m from the centre moves 0.7 mm).
STRAIGHT_YAW_RPS = 0.001


def _agv_cell_judged(max_yaw_rate_rps=None):
    """seed000_agv.toml (its default yaw-rate bound, or ``max_yaw_rate_rps``), the AGV at (2, 2) heading +x reporting
    0.3 m/s and a person ahead; the view's drawing of the kernel's judgement at 10 ms."""
    from kernel import Arbiter, CellConfig
    from workcell.scenario import CELLS
    from workcell.view.drawing import drawing
    from workcell.view.kernel_adapter import judge
    text = (CELLS / "seed000_agv.toml").read_text()
    if max_yaw_rate_rps is not None:
        assert "\n[machine]\n" in text
        text = text.replace("\n[machine]\n", f"\n[machine]\nmax_yaw_rate_rps = {max_yaw_rate_rps}\n")
    cfg = CellConfig.from_toml(text)
    arb = Arbiter(cfg)
    machine = wire.seal(wire.machine_state_claim("agvc", 0, 1, 0, 2.0, 2.0, 0.0, (0.3, 0.0)), "hmac",
                        cfg.source("agvc").key)
    person = wire.object_entry("p", [[5.0, 1.8], [5.4, 1.8], [5.4, 2.2], [5.0, 2.2]], "human")
    camera = wire.seal(wire.objects_claim("ceiling", 0, 1, 0, format_mask(cfg.grid.full_mask), [person]), "hmac",
                       cfg.source("ceiling").key)
    assert arb.submit(machine, 5 * MS).accepted and arb.submit(camera, 5 * MS).accepted
    judged = judge(arb, 10 * MS)
    return cfg, drawing(cfg, judged.geometry, judged.decision, judged.exceptions)


def _braking(cfg):
    """Seed 000 §2.3 at the permitted speed max(reported 0.3, SAFE's 1.0 m/s): d = v t_r + v^2 / 2a, T = t_r + v / a."""
    speed = max(0.3, cfg.safe_speed * cfg.machine.max_speed_mps)
    return speed * 0.5 + speed ** 2 / (2 * 1.0), 0.5 + speed / 1.0          # 1.0 m, 1.5 s


def test_blockade_machine_and_its_stretched_layers():
    """Seed 000 §2.3: the AGV's stop layer is its body dilated by the stop margin and stretched along the heading by
    the braking distance at max(reported, permitted) speed; the drawing carries the kernel's layers and says so.
    The AGV barely turns here (STRAIGHT_YAW_RPS), so the straight braking distance is the oracle."""
    cfg, model = _agv_cell_judged(STRAIGHT_YAW_RPS)
    brake, horizon = _braking(cfg)
    sweep = STRAIGHT_YAW_RPS * horizon * math.hypot(0.4, 0.25)              # a body corner's arc over the horizon
    m = model["machine"]
    assert m["stop_stretch_m"] == pytest.approx(brake, abs=sweep + 1e-4)    # read off the kernel's own layers
    body_front = max(x for x, _ in m["body"]["core"])
    assert body_front == pytest.approx(2.0 + 0.4)
    stop = next(l for l in model["layers"] if l["name"] == "stop")
    assert max(x for x, _ in stop["shape"]["core"]) == pytest.approx(body_front + brake, abs=sweep + 1e-4)
    assert stop["shape"]["radius"] == pytest.approx(0.2, abs=1e-6)         # the stop margin
    assert min(x for x, _ in stop["shape"]["core"]) == pytest.approx(2.0 - 0.4, abs=sweep)   # not stretched backwards
    assert [l["label"] for l in model["layers"]] == ["machine body (STOP)", "machine stop layer (STOP)",
                                                     "machine warning layer (STOP)"]
    p = next(o for o in model["objects"] if o["id"] == "ceiling/p")
    k_t = cfg.person_speed_mps * cfg.person_response_s                      # K x T (T2)
    assert [l["name"] for l in p["layers"]] == ["stop", "warning"]
    assert p["margins_m"][1] == pytest.approx(k_t)
    assert p["layers"][0]["shape"]["radius"] == pytest.approx(k_t)


def _swept_reach(half_length, half_width, turn, brake, samples=3001):
    """Brute force, independent of models.motion: how far ahead (+) and behind (-) of the AGV's centre, along its
    reported heading, the stop layer's swept body reaches without the margin: the body turned by any angle in
    [-turn, turn] about its centre, moved by any path of length <= brake whose direction stays within turn of the
    heading (a path's displacement is a point of that sector, apex included). Sampled: a lower bound of the truth."""
    corners = [(sx * half_length, sy * half_width) for sx in (-1, 1) for sy in (-1, 1)]
    angles = [-turn + 2 * turn * i / (samples - 1) for i in range(samples)]
    body_ahead = max(cx * math.cos(a) - cy * math.sin(a) for a in angles for cx, cy in corners)
    path_ahead = max(max(brake * math.cos(a) for a in angles), 0.0)
    return body_ahead + path_ahead, -body_ahead           # the path's apex (no displacement) reaches behind


def test_blockade_machine_turning_stop_layer_against_a_brute_force_sweep():
    """T2 with the cell's default yaw-rate bound (1 rad/s): the kernel sweeps the stop layer for the turn the AGV can
    make while it stops, so it reaches past the straight braking distance. The view's reach figure is read off the
    kernel's layer; the oracle is a sampled sweep of the body and of its paths. The kernel's core may fall short of
    the true sweep only by its chord allowance, the part of the layer's radius beyond the stop margin."""
    cfg, model = _agv_cell_judged()
    assert cfg.machine.max_yaw_rate_rps == 1.0                              # the default bound (kernel/config.py)
    brake, horizon = _braking(cfg)
    ahead, behind = _swept_reach(0.4, 0.25, min(math.pi, 1.0 * horizon), brake)
    m = model["machine"]
    stop = next(l for l in model["layers"] if l["name"] == "stop")
    allowance = stop["shape"]["radius"] - 0.2                               # beyond the stop margin
    assert 0.0 <= allowance <= 0.05                                         # the kernel's chord target is 0.02 m
    stretch_true = ahead - 0.4                                              # beyond the body's front (0.4 m)
    assert stretch_true > brake + 0.05                                      # the turn matters here
    assert stretch_true - allowance - 1e-3 <= m["stop_stretch_m"] <= stretch_true + 1e-3
    core_xs = [x for x, _ in stop["shape"]["core"]]
    assert 2.0 + ahead - allowance - 1e-3 <= max(core_xs) <= 2.0 + ahead + 1e-3
    assert 2.0 + behind - 1e-3 <= min(core_xs) <= 2.0 + behind + allowance + 1e-3   # the turning body, behind


def test_geometry_is_withheld_when_the_views_step_differs_from_the_decision(monkeypatch):
    """The view draws per-object geometry only if the kernel's step, run on the inputs the view read, gives the
    decision's state, demand and reasons exactly. Here the view is made to miss the reset edge (as a changed
    arbiter could): the decision leaves INTERLOCK, the view's step would not, so nothing per object is drawn."""
    from kernel import Arbiter
    from workcell.view import kernel_adapter
    from workcell.view.drawing import drawing
    cfg = design7()
    arb = Arbiter(cfg)
    person = wire.object_entry("p1", [[4.0, -0.2], [4.4, -0.2], [4.4, 0.2], [4.0, 0.2]], "human")
    claim = wire.seal(wire.objects_claim("cam1", 0, 1, 0, format_mask(cfg.grid.full_mask), [person]), "crc32")
    assert arb.submit(claim, 10 * MS).accepted
    honest = kernel_adapter._timing
    monkeypatch.setattr(kernel_adapter, "_timing",
                        lambda a, now: __import__("dataclasses").replace(honest(a, now), reset_edge=False))
    arb.set_reset_input(True, 20 * MS)
    judged = kernel_adapter.judge(arb, 30 * MS)
    assert judged.decision.state.name == "STOP"                     # the reset was accepted by the arbiter
    model = drawing(cfg, judged.geometry, judged.decision, judged.exceptions)
    assert not model["geometry_ok"] and model["objects"] == []
    assert "differs from the decision" in model["geometry_problem"]
    monkeypatch.setattr(kernel_adapter, "_timing", honest)
    judged = kernel_adapter.judge(arb, 80 * MS)                     # honest again: drawn
    model = drawing(cfg, judged.geometry, judged.decision, judged.exceptions)
    assert model["geometry_ok"] and [o["id"] for o in model["objects"]] == ["cam1/p1"]
    assert model["objects"][0]["zone"] == "warning" and model["objects"][0]["severity"] == "WARN"


def test_source_status_is_the_kernels_judgement(cells_stop_log):
    """C2: the page's per-source status is kernel.step's (fresh below the TTL, stale, lost at the loss timeout), and
    "unknown" once the view is out of step, never "fresh" by the view's own reckoning."""
    cfg, log = cells_stop_log
    follower = Follower()
    rows = {}
    for line in open(log):
        frame = follower.feed(json.loads(line))
        if frame:
            rows[frame["t_ns"]] = frame["sources"][0]
    assert rows[0]["status"] == "lost"                       # never heard (the first claim is submitted at 20 ms)
    assert rows[50 * MS]["status"] == "fresh"                # sampled at 0 ms, 50 ms old: below the 200 ms TTL
    follower.lost_records(1)
    rec = {"type": "decision", "now": 5000 * MS, "decision": json.dumps({"state": "INTERLOCK", "speed": 0.0,
           "energy": False, "reasons": [], "counter": 999, "now": 5000 * MS, "valid_until": 0,
           "demand": "INTERLOCK", "config_hash": cfg.hash})}
    assert follower.feed(rec)["sources"][0]["status"] == "unknown"


def test_a_silent_camera_goes_stale_then_lost_as_the_kernel_judges(tmp_path):
    """The camera reports until 1000 ms and falls silent: fresh while its newest claim is younger than the 200 ms
    TTL, stale after, lost once 1000 ms old (design7.toml's TTL and loss timeout)."""
    from kernel import Arbiter
    from workcell.audit import AuditWriter
    cfg = design7()
    arb, writer = Arbiter(cfg), AuditWriter(tmp_path / "silent.audit.jsonl")
    writer.header("test", cfg.raw, cfg.hash)
    for t in range(0, 2501, 50):
        if t % 100 == 0 and t <= 1000:
            claim = wire.seal(wire.objects_claim("cam1", 0, t // 100 + 1, t * MS, format_mask(cfg.grid.full_mask),
                                                 []), "crc32")
            writer.claim(t * MS, claim, arb.submit(claim, t * MS).to_json())
        writer.decision(t * MS, arb.decide(t * MS).canonical())
    writer.close()
    _, frames = frames_of(tmp_path / "silent.audit.jsonl")
    status = {f["t_ns"] // MS: f["sources"][0]["status"] for f in frames}
    assert status[1150] == "fresh" and status[1200] == "stale"      # sampled at 1000 ms: 150 ms, then 200 ms old
    assert status[1950] == "stale" and status[2000] == "lost"


def test_geometry_is_withheld_when_the_views_measurement_differs_from_the_abstraction(monkeypatch):
    """Per-object drawings are attributed to abstract()'s facts by position: a measurement that names other
    objects (here one detection lost, as a changed abstract() could make happen) draws no object at all."""
    from kernel import Arbiter
    from workcell.view import kernel_adapter
    from workcell.view.drawing import drawing
    cfg = design7()
    arb = Arbiter(cfg)
    people = [wire.object_entry(f"p{k}", [[x, -0.2], [x + 0.4, -0.2], [x + 0.4, 0.2], [x, 0.2]], "human")
              for k, x in enumerate((3.9, -4.2))]
    claim = wire.seal(wire.objects_claim("cam1", 0, 1, 0, format_mask(cfg.grid.full_mask), people), "crc32")
    assert arb.submit(claim, 10 * MS).accepted
    honest = kernel_adapter._measure

    def one_lost(*args):
        layers, seen, tags, observed, regions = honest(*args)
        return layers, seen[1:], tags, observed, regions
    monkeypatch.setattr(kernel_adapter, "_measure", one_lost)
    judged = kernel_adapter.judge(arb, 20 * MS)
    model = drawing(cfg, judged.geometry, judged.decision, judged.exceptions)
    assert not model["geometry_ok"] and model["objects"] == []
    assert "measurement differs" in model["geometry_problem"]
    assert {r["subject"] for r in model["decision"]["reasons"] if r["reason"] == "OVERLAP"} == {"cam1/p0", "cam1/p1"}
