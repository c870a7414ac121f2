"""``safeconfirm record SCENARIO --out DIR``: the simulator's renders of a bundled scenario as a recording
(``workcell.adapters_live.recording`` describes the format) that adapter processes play.

The renders are exactly those the in-process simulator (``workcell.pipeline.run``) feeds its adapters: the same
sensor classes, seeds and sampling times, called in the same order, so a live run on the recording sees the same
frames. What the recording holds per source:

- each depth camera: its empty-room reference frames and one float32 z frame (metres) per sampling time;
- a HOG person detector (``mode = "hog"``): the RGB render of the same camera at the same instant (PNG);
- the gate: its entry and exit events (a person's appearance and departure in the script);
- the RTLS: every tag reading in the RTLS frame (seed 001 Table 3's rate, dispersion and loss), as the seed's
  embedded platform would serve it, and the RTLS -> cell transform.

Refused (``RecordError``): scenarios with a closed-loop AGV (its motion depends on the arbiter's output, so it cannot
be recorded ahead), scripted faults (inject them live: kill an adapter, the fault proxy), stereo heads and the
stated detector model (they have no frames to record).
"""
from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np

from workcell.adapters_live.recording import FORMAT, INDEX, VERSION, camera_entry

FRAME_NAME = "{:06d}"


class RecordError(ValueError):
    pass


class _Due:
    """The simulator's sampling schedule for one source (``workcell.pipeline._Source``)."""

    def __init__(self, period_ms: float, phase_ms: float = 0.0):
        self.period, self.next = period_ms, phase_ms

    def due(self, t: int) -> bool:
        if t + 1e-9 >= self.next:
            self.next += self.period
            return True
        return False


def _refuse_unrecordable(scen) -> None:
    if scen.world.agv is not None:
        raise RecordError(f"{scen.name}: a closed-loop AGV moves by the arbiter's output and cannot be recorded")
    if scen.faults:
        raise RecordError(f"{scen.name}: scripted faults are not recorded; inject them live (kill an adapter, "
                          f"the UDP fault proxy)")
    if scen.stereo:
        raise RecordError(f"{scen.name}: stereo heads are not recorded by this command")
    pd = scen.person_detector
    if pd and pd.get("mode", "model") != "hog":
        raise RecordError(f"{scen.name}: person_detector mode {pd.get('mode', 'model')!r} is a stated model with no "
                          f"frames; only mode = 'hog' can be recorded")
    if not scen.depth:
        raise RecordError(f"{scen.name}: no depth camera to record")


def tag_readings(scen) -> tuple[list[dict], dict]:
    """Every RTLS reading of the scenario in the RTLS frame, with the simulator's schedule and seed, and the
    RTLS -> cell transform: ([{"t_ms", "tag", "x", "y"}], {"yaw_rad", "tx", "ty", "dispersion_m", "rate_hz"})."""
    from workcell import sensors as S
    r = scen.rtls
    if not r:
        return [], {}
    cfg = scen.config
    origin = tuple(r.get("origin", (cfg.grid.xmin, cfg.grid.ymin)))
    sensor = S.RtlsSensor(r["source"], cfg, r.get("setting", "850/512"), r.get("point", "A"), origin, scen.seed + 9)
    due = _Due(sensor.period_ms, r.get("phase_ms", 3))
    out = []
    for t in range(0, scen.duration_ms + 1):
        if not due.due(t):
            continue
        for tag, x, y, _ in sensor.readings(scen.world.present(t), t):
            out.append({"t_ms": t, "tag": tag, "x": x - origin[0], "y": y - origin[1]})
    transform = {"yaw_rad": 0.0, "tx": float(origin[0]), "ty": float(origin[1]),
                 "dispersion_m": sensor.dispersion, "rate_hz": sensor.rate_hz}
    return out, transform


def gate_events(scen) -> list[dict]:
    """The gate's events: each person's entry when the script makes them appear, exit when they leave."""
    events = []
    for b in scen.world.bodies:
        if b.kind != "person":
            continue
        events.append({"t_ms": int(b.appear_ms or 0), "direction": "entry", "tag": b.name})
        if b.leave_ms is not None:
            events.append({"t_ms": int(b.leave_ms), "direction": "exit", "tag": b.name})
    return sorted(events, key=lambda e: (e["t_ms"], e["direction"] != "entry"))


def record(scenario, out: Path | str, progress=None) -> Path:
    """Write the recording of ``scenario`` (a name or a path) into ``out``; returns the index path."""
    from workcell import scenario as scenario_mod, sensors as S
    from workcell.sim.depth_camera import DepthCamera, Room
    scen = scenario_mod.load(scenario)
    _refuse_unrecordable(scen)
    out = Path(out)
    if (out / INDEX).exists():
        raise RecordError(f"{out}: already holds a recording (nothing is overwritten); choose another --out")
    out.mkdir(parents=True, exist_ok=True)
    cfg = scen.config
    room = Room(*scen.room)
    streams, frames = {}, []
    cameras = {}
    for i, d in enumerate(scen.depth):
        name = d["source"]
        mount = S.Mount(*d["mount"])
        seed = scen.seed * 101 + i
        sensor = S.DepthSensor(name, cfg, mount, d.get("resolution", (336, 188)), room, seed, d.get("noise"))
        (out / name).mkdir(exist_ok=True)
        # the reference frames DepthSensor rendered first from its generator: the same generator, re-run
        ref_rng = np.random.default_rng(seed)
        ref_cam = DepthCamera(sensor.intrinsics, sensor.pose, sensor.noise)
        refs = []
        for k in range(3):
            rel = f"{name}/reference-{k}.npy"
            np.save(out / rel, np.ascontiguousarray(ref_cam.render(room, [], rng=ref_rng).xyz[..., 2]))
            refs.append(rel)
        mx, my = cfg.machine_position
        streams[name] = {"kind": "depth", "feeds": name, **camera_entry(sensor.intrinsics, sensor.pose),
                         "robot_centre": [mx, my, 0.0], "reference": refs,
                         "period_ms": d.get("period_ms", 100)}
        cameras[name] = (sensor, _Due(d.get("period_ms", 100), d.get("phase_ms", 0)))
    detector = None
    pd = scen.person_detector
    if pd:
        from workcell.hog_glue import HogOnRenders
        cam_sensor = cameras[pd["camera"]][0]
        detector = HogOnRenders(pd["source"], cfg, cam_sensor, pd.get("hog_mode", "gated"),
                                float(pd.get("min_person_px", 110)), scen.seed + 5)
        rgb = f"{pd['camera']}-rgb"
        (out / rgb).mkdir(exist_ok=True)
        streams[rgb] = {"kind": "rgb", "feeds": pd["source"], "camera": pd["camera"],
                        "hog_mode": pd.get("hog_mode", "gated"), "min_person_px": float(pd.get("min_person_px", 110)),
                        "width": cam_sensor.intrinsics.width, "height": cam_sensor.intrinsics.height}
    _write_depth_and_rgb(scen, out, cameras, detector, frames, progress)
    if scen.gate:
        g = scen.gate
        streams[g["source"]] = {"kind": "gate", "feeds": g["source"], "period_ms": g.get("period_ms", 100),
                                "phase_ms": g.get("phase_ms", 7)}
        frames += [{"t_ms": e["t_ms"], "stream": g["source"],
                    "event": {"direction": e["direction"], "tag": e["tag"]}} for e in gate_events(scen)]
    if scen.rtls:
        readings, transform = tag_readings(scen)
        name = scen.rtls["source"]
        (out / name).mkdir(exist_ok=True)
        with open(out / name / "readings.jsonl", "w") as fh:
            for r in readings:
                fh.write(json.dumps(r) + "\n")
        streams[name] = {"kind": "tags", "feeds": name, "readings": f"{name}/readings.jsonl",
                         "to_cell": {k: transform[k] for k in ("yaw_rad", "tx", "ty")},
                         "dispersion_m": transform["dispersion_m"], "rate_hz": transform["rate_hz"]}
    frames.sort(key=lambda f: f["t_ms"])         # stable: the per-stream order is kept
    index = {"format": FORMAT, "version": VERSION, "scenario": scen.name, "title": scen.title,
             "cell": scen.cell_file.name, "cell_overrides": scen.raw.get("cell_overrides", {}),
             "duration_ms": scen.duration_ms, "decide_ms": scen.decide_ms, "resets_ms": scen.resets,
             "streams": streams, "frames": frames}
    _write_live_cell(scen, out)
    tmp = out / (INDEX + ".tmp")
    tmp.write_text(json.dumps(index, indent=1))
    os.replace(tmp, out / INDEX)            # the index appears only once every frame is written
    return out / INDEX


def live_cell_of(scen) -> tuple[dict, str]:
    """The live cell ``record`` writes for ``scen`` (a loaded scenario) and the watchdog's key, both with fresh keys:
    the scenario's cell (its overrides applied), every source hmac, a [serve] section, and for an RTLS scenario the
    bridge's [serve.rtls.<source>] settings."""
    from workcell.adapters_live.livecell import live_cell
    cell, hb_key = live_cell(scen.cell_dict)
    if scen.rtls:
        # the RTLS bridge's settings for sim-rtls on this host (docs/SERVE.md [serve.rtls.<source>]); certificates
        # come from the command line (--cert-dir), where sim-rtls writes them
        _, transform = tag_readings(scen)
        cell.setdefault("serve", {}).setdefault("rtls", {})[scen.rtls["source"]] = {
            "endpoint": "opc.tcp://127.0.0.1:4840", "latency_ms": 60, "publishing_ms": 20, "keepalive_count": 3,
            "rate_hz": 50, "dispersion_m": transform["dispersion_m"],
            "to_cell": [math.degrees(transform["yaw_rad"]), transform["tx"], transform["ty"]]}
    return cell, hb_key


def _without_keys(value):
    if isinstance(value, dict):
        return {k: _without_keys(v) for k, v in value.items() if k != "key_hex"}
    if isinstance(value, list):
        return [_without_keys(v) for v in value]
    return value


def recording_is_current(rec: Path | str, scenario) -> bool:
    """True when ``rec`` is a finished recording (its index written last) whose live cell is what ``record`` would
    write for ``scenario`` (a name or a path) today, keys aside (they are drawn per recording). A recording made
    before the bundled cell or the live cell changed (a new required key, say) is not: serve would refuse its cell
    with a ConfigError, or run another cell than this tree's. Only the cell is compared, never the frames."""
    import tomllib
    from workcell import scenario as scenario_mod
    rec = Path(rec)
    if not (rec / INDEX).exists():
        return False
    try:
        have = tomllib.loads((rec / "cell.toml").read_text())
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return False
    want, _ = live_cell_of(scenario_mod.load(scenario))
    return _without_keys(have) == _without_keys(want)


def _write_live_cell(scen, out: Path) -> None:
    """cell.toml: ``live_cell_of(scen)``; heartbeat.key: the watchdog's key. Serve and every adapter of the recording
    read the same cell file."""
    from workcell.adapters_live.livecell import toml_text
    cell, hb_key = live_cell_of(scen)
    header = (f"Live cell for the recording of {scen.name} ({scen.title}), written by safeconfirm record.\n"
              f"The kernel part is {scen.cell_file.name} with the scenario's cell_overrides; every source is sealed\n"
              f"with hmac (fresh keys: keep this file private) and [serve] wires the live arbiter (docs/SERVE.md).")
    (out / "cell.toml").write_text(toml_text(cell, header))
    (out / "heartbeat.key").write_text(hb_key + "\n")
    os.chmod(out / "cell.toml", 0o600)
    os.chmod(out / "heartbeat.key", 0o600)


def _write_depth_and_rgb(scen, out: Path, cameras: dict, detector, frames: list, progress) -> None:
    import cv2
    counts = {name: 0 for name in cameras}
    for t in range(0, scen.duration_ms + 1):
        if progress and t % 1000 == 0:
            progress(t, scen.duration_ms)
        bodies = scen.world.present(t)
        for name, (sensor, due) in cameras.items():
            if not due.due(t):
                continue
            frame, names = sensor.render(bodies, t)
            k = counts[name]
            counts[name] += 1
            rel = f"{name}/{FRAME_NAME.format(k)}.npy"
            np.save(out / rel, np.ascontiguousarray(frame.xyz[..., 2]))
            frames.append({"t_ms": t, "stream": name, "file": rel})
            if detector is not None and detector.depth is sensor:
                image, _ = detector.render(frame, names, bodies)
                rgb = f"{name}-rgb/{FRAME_NAME.format(k)}.png"
                if not cv2.imwrite(str(out / rgb), image):
                    raise RecordError(f"{out / rgb}: cannot write the RGB frame")
                frames.append({"t_ms": t, "stream": f"{name}-rgb", "file": rgb, "depth_frame": k})


def size_bytes(root: Path) -> int:
    return sum(p.stat().st_size for p in Path(root).rglob("*") if p.is_file())


def describe(index_path: Path) -> str:
    data = json.loads(Path(index_path).read_text())
    counts: dict[str, int] = {}
    for f in data["frames"]:
        counts[f["stream"]] = counts.get(f["stream"], 0) + 1
    parts = [f"{name} ({s['kind']} -> {s['feeds']}): {counts.get(name, 0)} frames" for name, s in
             data["streams"].items()]
    return f"{data['scenario']}: {data['duration_ms'] / 1000:g} s; " + "; ".join(parts)
