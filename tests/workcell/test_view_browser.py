"""The live view in a real headless Chromium (Debian's ``chromium`` driven by playwright; DESIGN §8 "Live view").

``safeconfirm view --scenario`` runs as a real process; the page is loaded from it and checked against the audit
log that process wrote (the independent record of what the arbiter decided). Screenshots of each checked state go
to ``out/view-tests/``. These tests never skip: without chromium they fail and say how to install it.
"""
from __future__ import annotations

import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SHOTS = ROOT / "out" / "view-tests"
FLAGS = ["--no-sandbox", "--headless", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"]
SPEED = 2.0          # scenario seconds per wall-clock second
EXPECTED_2A = ["INTERLOCK", "STOP", "SAFE", "WARN", "STOP", "SAFE"]


def chromium() -> str:
    path = shutil.which("chromium")
    if path is None:
        pytest.fail("chromium is not on PATH: the live view's browser tests need it (as root: apt-get update && "
                    "apt-get install -y chromium; `make test` does this where it can)")
    return path


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright
    exe = chromium()
    with sync_playwright() as p:
        profile = tempfile.mkdtemp(prefix="safeconfirm-chromium-")
        context = p.chromium.launch_persistent_context(profile, executable_path=exe, args=FLAGS, headless=True,
                                                       viewport={"width": 1500, "height": 950})
        yield context
        context.close()
        shutil.rmtree(profile, ignore_errors=True)


class ViewProcess:
    """``safeconfirm view ...`` as a real process; its URL read from its first line."""

    def __init__(self, args: list[str], timeout_s: float = 60.0):
        self.proc = subprocess.Popen([sys.executable, "-m", "workcell", "view", "--port", "0", *args],
                                     cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        self.lines: list[str] = []
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            line = self.proc.stdout.readline()
            if not line:
                break
            self.lines.append(line)
            m = re.search(r"serving (http://\S+)", line)
            if m:
                self.url = m.group(1)
                return
        self.stop()
        raise AssertionError("safeconfirm view did not start:\n" + "".join(self.lines))

    def wait_for(self, text: str, timeout_s: float) -> str:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            line = self.proc.stdout.readline()
            if not line:
                break
            self.lines.append(line)
            if text in line:
                return line
        raise AssertionError(f"no {text!r} from safeconfirm view:\n" + "".join(self.lines))

    def stop(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                self.proc.kill()


def open_page(browser, url):
    page = browser.new_page()
    problems: list[str] = []
    page.on("console", lambda m: problems.append(f"console {m.type}: {m.text}") if m.type == "error" else None)
    page.on("pageerror", lambda e: problems.append(f"page error: {e}"))
    page.goto(url)
    page.wait_for_selector("#conn[data-state=open]", timeout=15000)
    return page, problems


def shot(page, name: str) -> None:
    SHOTS.mkdir(parents=True, exist_ok=True)
    page.screenshot(path=str(SHOTS / f"{name}.png"))


def records(log: Path) -> list[dict]:
    return [json.loads(line) for line in open(log)]


def collapsed(states):
    out = []
    for s in states:
        if not out or out[-1] != s:
            out.append(s)
    return out


def hull_centroid(points):
    """Area centroid of the convex hull of footprint points (an independent oracle: monotone chain + shoelace)."""
    pts = sorted(set(map(tuple, points)))

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    hull = lower[:-1] + upper[:-1]
    a = cx = cy = 0.0
    for (x0, y0), (x1, y1) in zip(hull, hull[1:] + hull[:1]):
        w = x0 * y1 - x1 * y0
        a += w
        cx += (x0 + x1) * w
        cy += (y0 + y1) * w
    return cx / (3 * a), cy / (3 * a)


@pytest.fixture(scope="module")
def live_2a(browser, tmp_path_factory):
    """Scenario 2a served live at 2x real time; the page watches the banner from before the first decision."""
    out = tmp_path_factory.mktemp("view2a")
    view = ViewProcess(["--scenario", "s001-2a", "--speed", str(SPEED), "--out", str(out), "--exit-when-done",
                        "--wait-viewer-s", "120"])
    page, problems = open_page(browser, view.url)
    page.evaluate("""() => { window.__states = []; const b = document.getElementById('banner');
        new MutationObserver(() => { const s = b.dataset.state;
          if (s && window.__states[window.__states.length - 1] !== s) window.__states.push(s); })
          .observe(b, {attributes: true}); }""")
    seen, samples = [], []
    view.wait_for("running", 180)
    deadline = time.monotonic() + 12.0 / SPEED + 30
    finished = False
    while time.monotonic() < deadline:
        sample = page.evaluate("""() => { const svg = document.getElementById('map');
            const markers = [...svg.querySelectorAll('circle.marker')].map(m => ({id: m.dataset.id,
              cx: +m.getAttribute('cx'), cy: +m.getAttribute('cy')}));
            const z = document.getElementById('zone-danger');
            return {now: svg.dataset.now, state: svg.dataset.state, markers,
                    danger: z ? {tag: z.tagName, cx: +z.getAttribute('cx'), cy: +z.getAttribute('cy'),
                                 r: +z.getAttribute('r')} : null,
                    banner: document.getElementById('banner').dataset.state,
                    view3d: window.__view3d && window.__view3d.drawn ? {
                      drawn: window.__view3d.drawn, draws: window.__view3d.draws,
                      children: window.__view3d.dynamic.children.length,
                      objects: window.__view3d.dynamic.children.filter(c => c.name === 'object').length,
                      spheres: window.__view3d.dynamic.children.filter(c => c.name === 'keypoint')
                        .map(c => [c.position.x, -c.position.z, c.position.y])} : null,
                    note3d: document.getElementById('view3d-note').textContent}; }""")
        samples.append(sample)
        state = sample["banner"]
        if state and (not seen or seen[-1] != state):
            seen.append(state)
            shot(page, f"2a-{len(seen):02d}-{state}")       # each checked state
        if sample["view3d"] and sample["view3d"]["spheres"] and not any(s["view3d"] and s["view3d"]["spheres"]
                                                                         for s in samples[:-1]):
            page.locator("#panel3d").screenshot(path=str(SHOTS / "2a-3d-keypoints.png"))
        if not finished and any("scenario finished" in line for line in view.lines):
            finished = True
            deadline = min(deadline, time.monotonic() + 2.0)
        if view.proc.poll() is not None and not finished:     # the scenario ran and the process exited
            try:
                while True:
                    line = view.proc.stdout.readline()
                    if not line:
                        break
                    view.lines.append(line)
            except ValueError:
                pass
            finished = True
            deadline = min(deadline, time.monotonic() + 2.0)    # the page's last frames
        page.wait_for_timeout(100)
    log = out / "s001-2a-person-in-out.audit.jsonl"
    states = page.evaluate("window.__states")
    history3d = page.evaluate("window.__view3d ? window.__view3d.history : []")
    shot(page, "2a-end")
    yield {"states": states, "samples": samples, "log": log, "page": page, "problems": problems, "out": out,
           "history3d": history3d}
    page.close()
    view.stop()


def test_banner_follows_the_decisions_of_scenario_2a(live_2a):
    recorded = [json.loads(r["decision"])["state"] for r in records(live_2a["log"]) if r["type"] == "decision"]
    assert collapsed(recorded) == EXPECTED_2A          # the scenario's own decisions (seed 001 sc. 2)
    assert collapsed(live_2a["states"]) == EXPECTED_2A, live_2a["states"]


def test_danger_zone_and_person_marker_in_map_coordinates(live_2a):
    """The danger zone's SVG circle has the configured 3.2 m radius at the robot (seed001.toml); the person's marker
    stands at the centroid of the footprint the camera's claim put it at, for the decision the map shows."""
    recs = records(live_2a["log"])
    cfg = recs[0]["config"]
    danger = next(z for z in cfg["zones"] if z["name"] == "danger")["circle"]
    with_marker = [s for s in live_2a["samples"] if s["markers"] and s["state"] in ("WARN", "STOP") and s["now"]]
    assert with_marker, "the person's marker was never drawn while the person was in the zones"
    for s in live_2a["samples"]:
        if s["danger"]:
            assert s["danger"]["tag"] == "circle"
            assert (s["danger"]["cx"], -s["danger"]["cy"], s["danger"]["r"]) == (danger[0], danger[1], danger[2])
    checked = 0
    for s in with_marker:
        now = int(s["now"])
        claims = [r for r in recs if r["type"] == "claim" and r["now"] <= now and r["verdict"]["accepted"]
                  and r["claim"]["source"] == "cam1"]
        newest = claims[-1]["claim"]
        for marker in s["markers"]:
            if not marker["id"].startswith("cam1/"):
                continue
            obj = next(o for o in newest["body"]["objects"] if o["id"] == marker["id"].split("/", 1)[1])
            x, y = hull_centroid(obj["footprint"])
            assert math.hypot(marker["cx"] - x, -marker["cy"] - y) < 0.002, (marker, x, y)
            checked += 1
    assert checked >= 1


def test_no_console_errors_in_the_live_page(live_2a):
    assert live_2a["problems"] == []


def test_3d_panel_draws_the_keypoint_adapters_3d_keypoints(live_2a):
    """Seed 002's 3D view: the page's three.js scene holds one sphere per 3D keypoint the keypoint fusion adapter
    produced for the frame it drew, at that keypoint's position (three.js x, y, z = cell x, height, -y), beside one
    extruded footprint per judged object. Oracle for the keypoints themselves: the scenario's scripted path of the
    worker (seed 001 sc. 2, x = 0.5 m) and the skeleton's heights; no keypoints before the worker comes in."""
    from workcell import scenario
    worker = scenario.load(scenario.SCENARIOS / "s001_2a_person_in_out.toml").world.body("worker")
    drawn = [s["view3d"] for s in live_2a["samples"] if s["view3d"]]
    assert drawn, "the 3D panel never drew a frame: " + (live_2a["samples"][-1]["note3d"] if live_2a["samples"] else "")
    assert all(s["note3d"].startswith("zones as 2 m volumes") for s in live_2a["samples"] if s["view3d"]), \
        {s["note3d"] for s in live_2a["samples"]}                    # set up without an error, WebGL present
    with_points = [d for d in drawn if d["spheres"]]
    assert with_points, "no sampled frame of the 3D panel held keypoints"
    # the panel kept drawing (at most 5 times a second) while the worker was in the cell: every draw with
    # keypoints holds them beside the objects, and every keypoint frame it drew was rendered while the worker was
    # in the cell. A draw's decision may be up to the TTL younger than its keypoints' frame (docs/VIEW.md: they are
    # shown while younger than the TTL), so the frame's own time is the oracle's time, never ahead of the decision.
    ttl_ns = 200 * 1_000_000                                        # seed001.toml [timing] ttl_ms
    history = live_2a["history3d"]
    assert len([h for h in history if h[1]]) >= 5, history
    assert all(h[3] is not None and worker.present(h[3] / 1e6) and 0 <= h[0] - h[3] < ttl_ns
               for h in history if h[1]), history
    assert all(h[1] == 0 for h in history if not any(worker.present((h[0] - dt) / 1e6) for dt in (0, ttl_ns - 1))), \
        history                                                     # the cell empty for a whole TTL: nothing drawn
    assert all(h[2] >= h[1] for h in history)
    for d in drawn:
        sent = [p for person in d["drawn"]["keypoints3d"] for p in person["points"]]
        assert len(d["spheres"]) == len(sent) and d["objects"] == d["drawn"]["objects"]
        assert d["children"] == len(sent) + d["objects"]
        for sphere, point in zip(d["spheres"], sent):
            assert max(abs(a - b) for a, b in zip(sphere, point)) < 1e-6, (sphere, point)
        for person in d["drawn"]["keypoints3d"]:
            assert 0 <= d["drawn"]["t_ns"] - person["t_ns"] < ttl_ns, (d["drawn"]["t_ns"], person["t_ns"])
            assert worker.present(person["t_ns"] / 1e6), f"keypoints of a frame at {person['t_ns']} ns: nobody in"
    for d in with_points:
        frame_ns = {person["t_ns"] for person in d["drawn"]["keypoints3d"]}
        assert len(frame_ns) == 1                                     # one keypoint source: one frame per draw
        pose = worker.pose(frame_ns.pop() / 1e6)                      # where the worker was in that frame
        xs, ys, zs = zip(*d["spheres"])
        centre = (sorted(xs)[len(xs) // 2], sorted(ys)[len(ys) // 2])
        assert math.hypot(centre[0] - pose.x, centre[1] - pose.y) < 0.3, (centre, pose)
        assert min(zs) < 0.3 and 1.4 < max(zs) < 1.9                 # feet at 0.08 m, head at 1.66 m
    assert live_2a["problems"] == []


def test_replay_scrubber_reaches_a_decision_and_shows_its_reasons(browser, live_2a):
    log = live_2a["log"]
    decisions = [json.loads(r["decision"]) for r in records(log) if r["type"] == "decision"]
    target = next(n for n, d in enumerate(decisions) if d["state"] == "STOP"
                  and any(r["reason"] == "OVERLAP" for r in d["reasons"]) and n > 0
                  and decisions[n - 1]["state"] == "WARN")                      # the person reaches the danger zone
    view = ViewProcess([str(log)])
    try:
        page, problems = open_page(browser, view.url)
        page.wait_for_selector("#replay:not([hidden])", timeout=15000)
        page.wait_for_function("document.getElementById('position').textContent.startsWith('decision 1 ')")
        changes = 0
        while page.evaluate("+document.getElementById('scrub').value") < target and changes < 10:
            page.click("#nextchange")
            changes += 1
            page.wait_for_timeout(300)
        assert page.evaluate("+document.getElementById('scrub').value") == target
        page.wait_for_function(f"document.getElementById('position').textContent.startsWith('decision {target + 1} ')")
        assert page.eval_on_selector("#banner", "e => e.dataset.state") == "STOP"
        shown = page.eval_on_selector_all("#reasons li", "els => els.map(e => [e.dataset.reason, e.textContent])")
        for r in decisions[target]["reasons"]:
            assert any(reason == r["reason"] and (r["subject"] in text) for reason, text in shown), (r, shown)
        assert any(reason == "OVERLAP" and "meets a machine layer" in text for reason, text in shown)
        shot(page, "replay-first-stop")
        page.click("#prev")
        page.wait_for_function(f"document.getElementById('position').textContent.startsWith('decision {target} ')")
        assert page.eval_on_selector("#banner", "e => e.dataset.state") == decisions[target - 1]["state"]
        # a proposal: a danger zone below ISO 13855's S is refused, one above it accepted (check-config)
        page.fill("input[data-zone='0']", "2.5")
        page.wait_for_selector("#verdict[data-valid=false]", timeout=10000)
        refusal = page.inner_text("#verdict")
        assert "zones.danger" in refusal and "S = 2422 mm" in refusal, refusal
        page.fill("input[data-zone='0']", "3.4")
        page.wait_for_selector("#verdict[data-valid=true]", timeout=10000)
        assert "S = 2422 mm" in page.inner_text("#verdict")
        shot(page, "replay-proposal")
        # dragging the danger zone's handle to a 2.6 m radius proposes it: refused (below S + the 0.54 m envelope)
        page.check("#editmode")
        handle = page.wait_for_selector(".handle[data-zone='0']")
        box = handle.bounding_box()
        target_px = page.evaluate("""() => { const svg = document.getElementById('map'); const p = svg.createSVGPoint();
            p.x = 0; p.y = -2.6; const q = p.matrixTransform(svg.getScreenCTM()); return [q.x, q.y]; }""")
        page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
        page.mouse.down()
        page.mouse.move(target_px[0], target_px[1], steps=5)
        page.mouse.up()
        page.wait_for_selector("#verdict[data-valid=false]", timeout=10000)
        radius = float(page.input_value("input[data-zone='0']"))
        assert abs(radius - 2.6) <= 0.05
        drawn = float(page.get_attribute("circle.proposal[data-proposal='danger']", "r"))
        assert abs(drawn - radius) < 1e-3
        shot(page, "replay-proposal-dragged")
        assert problems == []
        page.close()
    finally:
        view.stop()


def test_muting_indicator_counts_down_in_scenario_1a(browser, tmp_path):
    """Seed 001 sc. 1: the tagged trolley's exception is active and its time left (max 30 s) decreases."""
    view = ViewProcess(["--scenario", "s001-1a", "--speed", str(SPEED), "--out", str(tmp_path), "--exit-when-done",
                        "--wait-viewer-s", "120"])
    try:
        page, problems = open_page(browser, view.url)
        view.wait_for("running", 180)
        page.wait_for_selector("#muting[data-active=true] li.exception", timeout=int(17000 / SPEED) + 20000)
        read = """() => { const e = document.querySelector('#muting[data-active=true] li.exception');
            return e ? [e.dataset.tag, +e.dataset.leftMs, +document.getElementById('map').dataset.now / 1e6] : null; }"""
        samples = []
        assert page.eval_on_selector("#banner", "e => e.dataset.stale") == "false"     # updates are arriving
        shot(page, "1a-muting-1")
        for _ in range(40):                         # about 4 s of wall time, 8 s of scenario time
            sample = page.evaluate(read)
            if sample and (not samples or sample[2] > samples[-1][2]):
                samples.append(sample)
            page.wait_for_timeout(100)
        shot(page, "1a-muting-2")
        assert samples and all(tag == "T-PASS" for tag, _, _ in samples)
        assert all(0 < left <= 30000 for _, left, _ in samples)
        # While the trolley is in the zones the kernel's timer runs from its first exempt decision there (H2): the
        # time left falls by exactly the scenario time between two decisions. Before it enters and after it leaves,
        # no timer runs and the full duration is shown; so the test looks for the longest consistent run.
        best, run = [], samples[:1]
        for earlier, later in zip(samples, samples[1:]):
            if earlier[1] > later[1] and earlier[1] - later[1] == pytest.approx(later[2] - earlier[2], abs=1):
                run.append(later)
            else:
                run = [later]
            best = max(best, run, key=len)
        run = best
        assert len(run) >= 3 and run[-1][2] - run[0][2] >= 1000, samples
        assert page.inner_text("#banner #state") == "SAFE"
        assert problems == []
        view.stop()          # the feed dies: the page must not keep showing SAFE as if it were current
        page.wait_for_selector("#banner[data-stale=true]", timeout=5000)
        assert "NO UPDATE" in page.inner_text("#stalenote")
        shot(page, "1a-feed-lost")
        assert [p for p in problems if "WebSocket" not in p] == []    # a closed socket may be reported
        page.close()
    finally:
        view.stop()


def is_subsequence(short, long) -> bool:
    it = iter(long)
    return all(any(x == y for y in it) for x in short)


def test_banner_follows_serves_live_decisions(browser, tmp_path):
    """``safeconfirm serve CELL --http 127.0.0.1:PORT`` as a real process, fed over UDP by a sealed camera and the
    reset button (DESIGN §7's cell, automatic restart): the page's banner goes INTERLOCK -> STOP (reset) -> SAFE
    (after the hold) -> WARN (a person at 3.9 m) -> STOP (at 3.0 m) -> SAFE (gone, after the hold), as serve's
    logged decisions do. The banner never shows a state serve did not decide, in that order, and shows every state
    serve held for 300 ms or more (the page is updated at most 20 times a second; a loaded machine adds transient
    STOPs for a late cycle or a stale camera, which the banner may or may not catch)."""
    from tests.workcell import live
    hb = live.HeartbeatListener()
    cell = tmp_path / "cell.toml"
    cell.write_text(live.cell_text(hb.port))
    http_port = live.free_tcp_port()
    proc, udp_port = live.start_serve(cell, tmp_path / "log", "--http", f"127.0.0.1:{http_port}")
    page = None
    camera = {"person_at": None, "stop": threading.Event()}
    try:
        cam, button = live.Camera(live.config_of(cell.read_text()), udp_port), live.ResetButton(udp_port)
        page, problems = open_page(browser, f"http://127.0.0.1:{http_port}/")
        page.evaluate("""() => { window.__states = []; const b = document.getElementById('banner');
            const note = () => { const s = b.dataset.state;
              if (s && window.__states[window.__states.length - 1] !== s) window.__states.push(s); };
            note(); new MutationObserver(note).observe(b, {attributes: true}); }""")

        def send_claims() -> None:              # the camera, every 40 ms, whatever the test's thread is doing
            deadline = time.monotonic() + 120
            while not camera["stop"].is_set() and time.monotonic() < deadline:
                cam.send(camera["person_at"])
                camera["stop"].wait(0.04)
        sender = threading.Thread(target=send_claims, daemon=True)
        sender.start()

        def drive(person_at, state: str, timeout_s: float) -> None:
            """Show the camera a person at ``person_at`` (None: nobody) until serve's heartbeats say the kernel
            decided ``state``, then until the banner shows it."""
            camera["person_at"] = person_at
            if not hb.until(lambda h: h.get("kernel_state") == state, timeout_s):
                raise AssertionError(f"serve never decided {state}")
            page.wait_for_function(f"document.getElementById('banner').dataset.state === '{state}'", timeout=5000)
            shot(page, f"serve-{len(page.evaluate('window.__states')):02d}-{state}")

        page.wait_for_function("document.getElementById('banner').dataset.state === 'INTERLOCK'", timeout=15000)
        drive(None, "INTERLOCK", 5)
        # an operator presses again when a press is refused (a reset is judged at the next decide and needs every
        # required source fresh, which a loaded machine can miss for a cycle) or lost (UDP)
        for _ in range(10):
            button.send(False)
            button.send(True)
            if hb.until(lambda h: h.get("kernel_state") == "STOP", 0.5):
                break
        drive(None, "STOP", 5)
        button.send(False)
        drive(None, "SAFE", 8)                  # automatic restart once the 1 s hold with fresh evidence passed
        drive(3.9, "WARN", 5)                   # the warning zone is 4.5 m, the danger zone 3.2 m (design7.toml)
        drive(3.0, "STOP", 5)
        drive(None, "SAFE", 8)
        # one read: the map's decision and the banner's states up to it (a frame arriving between two reads would
        # add a state after the decision the comparison is clipped to; a loaded machine's late cycle can do that)
        shown_now, shown_state, states = page.evaluate(
            "() => [document.getElementById('map').dataset.now, document.getElementById('map').dataset.state,"
            " [...window.__states]]")
        console = list(problems)
    finally:
        camera["stop"].set()
        if page is not None:
            page.close()
        live.stop(proc)
    logged = [json.loads(r["decision"]) for r in records(next((tmp_path / "log").glob("serve-*.audit.jsonl")))
              if r["type"] == "decision"]
    assert next(d["state"] for d in logged if str(d["now"]) == shown_now) == shown_state    # the map's decision
    logged = [d for d in logged if d["now"] <= int(shown_now)]      # up to the decision the page showed last
    runs = []                                    # [state, first now, last now] of serve's logged decisions
    for d in logged:
        if runs and runs[-1][0] == d["state"]:
            runs[-1][2] = d["now"]
        else:
            runs.append([d["state"], d["now"], d["now"]])
    held = [s for s, first, last in runs if last - first >= 300_000_000]      # held for 300 ms or more
    shown = collapsed(states)
    assert is_subsequence(EXPECTED_2A, shown), shown
    assert is_subsequence(shown, [s for s, _, _ in runs]), (shown, runs)
    assert is_subsequence(collapsed(held), shown), (shown, runs)
    assert console == []
