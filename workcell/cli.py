"""``safeconfirm``: demo, run, replay, prove, table, check-config (docs/CLI.md).

Exit codes: 0 success, 1 a check failed (an expectation, a replay, a configuration), 2 a usage or environment error.
Errors name the file, the key and the rule.
"""
from __future__ import annotations

import argparse
import importlib
import json
import os
import sys
import time
from pathlib import Path

from kernel import CellConfig, ConfigError


def _err(text: str) -> None:
    sys.stderr.write(f"safeconfirm: {text}\n")


def _run_one(args):
    path, out, plots, quiet = args
    from workcell import pipeline, scenario
    scen = scenario.load(path)
    progress = None if quiet else pipeline.stderr_progress(scen.name)
    result = pipeline.run(scen, out, progress)
    pictures = []
    if plots:
        pictures = _pictures(result, out)
    return _summary(result, pictures)


def _pictures(result, out) -> list[str]:
    try:
        from workcell import plots
    except ImportError:
        return []
    try:
        return [str(p) for p in plots.write_all(result, Path(out))]
    except ImportError:
        return []


def _summary(result, pictures) -> dict:
    from workcell.pipeline import timeline_text
    return {"name": result.scenario.name, "title": result.scenario.title, "passed": result.passed,
            "checks": [(c.ok, c.text) for c in result.checks], "timeline": timeline_text(result),
            "log": str(result.log) if result.log else None, "head": result.head,
            "verdicts": result.verdict_counts, "rejections": len(result.rejections),
            "detector": result.detector_mode, "detector_stats": result.detector_stats,
            "wall_s": round(result.wall_s, 2), "pictures": pictures}


def _print_summary(s: dict, verbose: bool = True) -> None:
    mark = "PASS" if s["passed"] else "FAIL"
    print(f"[{mark}] {s['name']}: {s['title']}  ({s['wall_s']} s)")
    print(s["timeline"])
    for ok, text in s["checks"]:
        if verbose or not ok:
            print(f"    {'ok  ' if ok else 'FAIL'} {text}")
    if s["detector"]:
        st = s["detector_stats"]
        rate = st["persons_detected"] / st["persons_visible"] if st["persons_visible"] else float("nan")
        print(f"    person detector: {s['detector']}: {st['persons_detected']}/{st['persons_visible']} person "
              f"views detected ({rate:.0%}), {st['false_alarms']} false alarms in {st['frames']} frames")
    if s["rejections"]:
        print(f"    claims rejected by the kernel: {s['rejections']} ({', '.join(f'{k} {v}' for k, v in sorted(s['verdicts'].items()) if k != 'ACCEPTED')})")
    if s["log"]:
        print(f"    audit log {s['log']}  head {s['head']['head']} ({s['head']['records']} records)")


def cmd_demo(ns) -> int:
    from workcell import scenario
    out = Path(ns.out)
    paths = [str(p) for p in scenario.bundled()]
    if not paths:
        _err("no bundled scenarios found")
        return 2
    start = time.perf_counter()
    jobs = [(p, str(out), not ns.no_plots, True) for p in paths]
    print(f"safeconfirm demo: {len(paths)} scenarios, sensor frames -> perception adapters -> claims -> kernel")
    results = []
    workers = max(1, min(ns.jobs, len(jobs)))
    if workers > 1:
        import multiprocessing as mp
        with mp.get_context("spawn").Pool(workers) as pool:
            for i, s in enumerate(pool.imap(_run_one, jobs)):
                sys.stderr.write(f"  [{i + 1}/{len(jobs)}] {s['name']} done\n")
                results.append(s)
    else:
        for i, job in enumerate(jobs):
            s = _run_one(job)
            sys.stderr.write(f"  [{i + 1}/{len(jobs)}] {s['name']} done\n")
            results.append(s)
    print()
    for s in results:
        _print_summary(s, verbose=ns.verbose)
        print()
    passed = sum(s["passed"] for s in results)
    wall = time.perf_counter() - start
    print(f"{passed}/{len(results)} scenarios passed in {wall:.1f} s. Audit logs, head files"
          f"{' and pictures' if not ns.no_plots else ''} in {out.resolve()}")
    print("Replay any of them: safeconfirm replay " + str(out / "<scenario>.audit.jsonl"))
    (out / "demo_summary.json").write_text(json.dumps(results, indent=1, default=str))
    return 0 if passed == len(results) else 1


def cmd_run(ns) -> int:
    from workcell import scenario
    try:
        scenario.load(ns.scenario)
    except scenario.ScenarioError as exc:
        _err(f"{exc.file}: {exc.key}: {exc.rule}")
        return 2
    s = _run_one((ns.scenario, ns.out, not ns.no_plots, False))
    _print_summary(s)
    if s["pictures"]:
        print(f"    pictures in {Path(ns.out).resolve()}")
    return 0 if s["passed"] else 1


def cmd_replay(ns) -> int:
    from workcell.replay import replay
    log = Path(ns.log)
    if not log.exists():
        _err(f"{log}: no such audit log")
        return 2
    head = None
    if ns.head:
        head = {"head": ns.head, "records": ns.records} if ns.records is not None else None
        if head is None:
            from workcell.audit import read_head
            stored = read_head(log) or {}
            head = {"head": ns.head, "records": stored.get("records")}
    result = replay(log, head, require_head=not ns.no_head, cell=Path(ns.cell) if ns.cell else None)
    print(("OK " if result.ok else "FAIL ") + result.message)
    return 0 if result.ok else 1


def _delegate(module: str, argv: list[str]) -> int:
    try:
        mod = importlib.import_module(module)
    except ImportError as exc:
        _err(f"{module} is not available ({exc}); it is part of the proofs package")
        return 2
    main = getattr(mod, "main", None)
    if main is None:
        _err(f"{module} has no main()")
        return 2
    old = sys.argv
    sys.argv = [module] + argv
    try:
        rc = main(argv) if main.__code__.co_argcount else main()
    except SystemExit as exc:
        rc = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    finally:
        sys.argv = old
    return int(rc or 0)


def _cell_problems(text: str):
    """Every refusal of a cell file, and its kernel part. A live cell's [serve] section is read by serve, not by the
    kernel (docs/SERVE.md): it is checked by serve's own parser and left out of the kernel's configuration and hash,
    exactly as serve does."""
    import tomllib
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError:
        return CellConfig.problems(text), None
    if not (isinstance(data, dict) and "serve" in data):
        return CellConfig.problems(text), data
    from workcell.serve.config import load_cell, split_cell
    kernel_part, _ = split_cell(data)
    problems = CellConfig.problems_of(kernel_part)
    if not problems:
        try:
            load_cell(text)
        except ConfigError as exc:
            problems = [exc]
    return problems, kernel_part


def cmd_check_config(ns) -> int:
    """Validate a cell file: every refusal (key and rule, E2), or the ISO 13855 sizing, the sources with their key
    fingerprints (never a key, C4), the restart mode (S3) and every withdrawn guarantee."""
    from kernel.config import describe
    path = Path(ns.config)
    try:
        text = path.read_text()
    except OSError as exc:
        _err(f"{path}: cannot read: {exc.strerror}")
        return 2
    problems, kernel_part = _cell_problems(text)
    if problems:
        for exc in problems:
            _err(f"{path}: {exc.key}: {exc.rule}")
        _err(f"{path}: {len(problems)} problem{'s' if len(problems) > 1 else ''}; the cell is refused")
        return 1
    cfg = CellConfig.from_dict(kernel_part)
    info = describe(cfg)
    t = cfg.timing
    print(f"{path}: valid ({cfg.profile} profile), configuration hash {cfg.hash}")
    print("ISO 13855 zone sizing (Z1):")
    print(f"  response time sum T = TTL {t.sigma_ttl_ns / 1e6:.0f} (largest required source) + skew "
          f"{t.skew_ns / 1e6:.0f} + max cycle {t.max_cycle_ns / 1e6:.0f} + output latency "
          f"{t.output_latency_ns / 1e6:.0f} + stopping {t.stopping_time_ns / 1e6:.0f} + perception "
          f"{t.perception_delay_ns / 1e6:.0f} ms = {t.response_time_s * 1000:.0f} ms")
    approach = dict(cfg.approach)
    print(f"  approach {approach}")
    print(f"  minimum distance S = {cfg.danger_distance_mm:.0f} mm"
          + (" from the masked working envelope" if cfg.mask is not None else " from the machine position"))
    for z in cfg.zones:
        x0, y0, x1, y1 = z.shape.bbox()
        print(f"  zone {z.name} ({z.kind}): extent x {x0:.2f}..{x1:.2f} m, y {y0:.2f}..{y1:.2f} m")
    if cfg.machine is not None:
        m = cfg.machine
        print(f"  machine {m.source}: {m.length_m} x {m.width_m} m, max {m.max_speed_mps} m/s, "
              f"deceleration {m.deceleration_mps2} m/s2")
    print(f"  people's stop layer K x T = {cfg.person_speed_mps * cfg.person_response_s:.2f} m")
    print(f"required sources: {', '.join(info['required_sources'])}")
    for s in info["sources"]:
        key = f", key sha256 {s['key_sha256']}" if s["key_sha256"] else ""
        print(f"source {s['id']} ({s['role']}{', required' if s['required'] else ''}): integrity "
              f"{s['integrity']}{key}, ttl {s['ttl_ms']} ms, loss timeout {s['loss_timeout_ms']} ms")
    places = cfg.person_hiding_places()
    print(f"restart mode (S3): {cfg.restart_mode}"
          + (f"; a person can stand unseen in {'; '.join(places)}" if places else
             "; no unwatched region can hold a person"))
    for e in cfg.exceptions:
        print(f"exception {e.tag}: zones {', '.join(e.zones)}{' (danger zone allowed)' if e.allow_danger else ''}, "
              f"envelope {e.envelope_radius_m} m, shadow allowance {e.shadow_allowance_m} m (a bounded blind region "
              f"attributed to the exempt object), max {e.max_duration_ns / 1e9:.0f} s")
    if cfg.people_excluded:
        print("people excluded by other means: declared (void unless every gate is fresh and reads 0, and while "
              "any human evidence exists)")
    for g in info["withdrawn_guarantees"]:
        print(f"withdrawn guarantee: {g}")
    _print_serve_section(text, info["withdrawn_guarantees"])
    return 0


def _print_serve_section(text: str, shown: list[str]) -> None:
    """A live cell's [serve] parts that check-config can show: the RTLS bridges' OPC UA settings and serve's own
    withdrawn guarantees (those the kernel's list does not already hold)."""
    import tomllib
    if "serve" not in tomllib.loads(text):
        return
    from workcell.serve.config import load_cell, withdrawn_guarantees
    cfg, scfg = load_cell(text)
    for r in scfg.rtls:
        where = (f"folder {r.folder!r} in {r.namespace}" if r.folder else f"{len(r.nodes)} configured tag nodes")
        print(f"rtls bridge {r.source}: {r.endpoint or '(endpoint on the command line)'}, {where}, security "
              f"{r.security}, latency {r.latency_ms if r.latency_ms is not None else '(command line)'} ms, "
              f"publishing {r.publishing_ms:g} ms x {r.keepalive_count} keep-alive, {r.rate_hz:g} claims/s")
    for g in withdrawn_guarantees(cfg, scfg):
        if g not in shown:
            print(f"withdrawn guarantee: {g}")


# --- live cell: adapters as processes, recordings, the simulated RTLS and its OPC UA bridge ------------------------
def cmd_record(ns) -> int:
    from workcell import scenario
    from workcell.record import RecordError, describe, record, size_bytes
    try:
        index = record(ns.scenario, ns.out)
    except (RecordError, scenario.ScenarioError) as exc:
        _err(str(exc))
        return 2
    print(f"{describe(index)}; {size_bytes(Path(ns.out)) / 1e6:.1f} MB in {Path(ns.out).resolve()}")
    from workcell.serve.config import load_cell
    cfg, scfg = load_cell((Path(ns.out) / "cell.toml").read_text())
    print(f"live cell {Path(ns.out) / 'cell.toml'}: config hash {cfg.hash}; serve listens on udp://{scfg.listen}, "
          f"heartbeats to {', '.join(str(a) for a in scfg.heartbeat.send_to)} (key in {Path(ns.out) / 'heartbeat.key'})")
    return 0


def cmd_press_reset(ns) -> int:
    """The operator's reset button as the PLC forwards it (DESIGN §8): a sealed reset datagram pressed, then
    released after --hold-ms, with the cell's [serve.reset] source and key and a new epoch per invocation."""
    import socket
    from workcell.adapters_live.transport import TransportError, new_epoch, parse_udp
    from workcell.serve.config import load_cell
    from workcell.serve.messages import reset_datagram
    try:
        _, scfg = load_cell(Path(ns.cell).read_text())
        address = parse_udp(ns.send)
    except (OSError, ConfigError, TransportError) as exc:
        _err(f"press-reset: {exc}")
        return 2
    if scfg.reset is None:
        _err(f"press-reset: {ns.cell} has no [serve.reset] input")
        return 2
    epoch = new_epoch()
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        for seq, pressed in ((0, True), (1, False)):
            s.sendto(reset_datagram(scfg.reset.source, epoch, seq, pressed, scfg.reset.key),
                     (address.host, address.port))
            if pressed:
                time.sleep(ns.hold_ms / 1000)
    print(f"reset pressed and released ({scfg.reset.source}, epoch {epoch}) -> {address}")
    return 0


def _add_live_parsers(sub) -> None:
    from workcell.adapters_live import main as adapters_main
    adapters_main.add_parser(sub)
    rec = sub.add_parser("record", help="write a bundled scenario's sensor renders as a recording for adapters")
    rec.add_argument("scenario")
    rec.add_argument("--out", required=True, help="a new directory (an existing recording is never overwritten)")
    rec.set_defaults(fn=cmd_record)
    pr = sub.add_parser("press-reset", help="send the operator's reset (pressed, then released) to serve")
    pr.add_argument("--cell", required=True, help="the cell file with the [serve.reset] source and key")
    pr.add_argument("--send", default="udp://127.0.0.1:47100", help="serve's udp://HOST:PORT")
    pr.add_argument("--hold-ms", type=int, default=200)
    pr.set_defaults(fn=cmd_press_reset)
    try:
        from workcell import rtls_opcua
    except ImportError:
        return
    rtls_opcua.add_parsers(sub)

def cmd_view(ns) -> int:
    """The live view (docs/VIEW.md): a bundled scenario in real time, or an audit log with a scrubber."""
    import threading
    try:
        from workcell.view.live import LiveView
    except ImportError as exc:
        _err(f"the live view needs the 'live' extra (aiohttp): {exc}")
        return 2
    if (ns.log is None) == (ns.scenario is None):
        _err("view: give either an audit LOG or --scenario NAME")
        return 2
    replay = None
    if ns.log is not None:
        from workcell.view.replay_log import LogError, LogReplay
        try:
            replay = LogReplay(Path(ns.log), Path(ns.cell).read_text() if ns.cell else None)
        except (OSError, LogError, ConfigError) as exc:
            _err(f"{ns.log}: {exc}")
            return 2
    try:
        view = LiveView(ns.host, ns.port, token=ns.token, allow_remote=ns.allow_remote, editing=True,
                        replay=replay, process=replay is None and not ns.view_thread)
        url = view.start()
    except (ValueError, RuntimeError) as exc:
        _err(f"view: {exc}")
        return 2
    print(f"safeconfirm view: serving {url} (read-only; Ctrl-C to stop)", flush=True)
    stop = threading.Event()
    try:
        if ns.scenario is not None:
            from workcell.view import scenario_feed
            try:
                path = scenario_feed.resolve(ns.scenario)
            except LookupError as exc:
                _err(f"view: {exc}")
                return 2
            out = Path(ns.out)
            print(f"safeconfirm view: simulating {path.stem} into {out} ...", flush=True)
            log, scen = scenario_feed.simulate(path, out)
            from workcell.view.keypoints3d import scenario_keypoints
            keypoints = scenario_keypoints(scen)      # seed 002's 3D keypoints for the 3D panel (display only)
            deadline = time.monotonic() + ns.wait_viewer_s
            while ns.wait_viewer_s > 0 and view.clients == 0 and time.monotonic() < deadline:
                time.sleep(0.05)
            print(f"safeconfirm view: running {path.stem} at {ns.speed}x real time; log {log}", flush=True)
            run = scenario_feed.PacedRun(log, view, ns.speed, scen.config, keypoints)
            run.run(stop)
            if ns.stats:
                Path(ns.stats).write_text(json.dumps({"lateness_ns": run.lateness_ns, "decide_ns": run.decide_ns,
                                                      "clients": view.clients, "published": view.published,
                                                      "dropped_clients": view.dropped_clients,
                                                      "dropped_records": view.dropped_records}))
            print("safeconfirm view: scenario finished", flush=True)
        if ns.exit_when_done:
            time.sleep(1.0)
            return 0
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        return 0
    finally:
        stop.set()
        view.stop()


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="safeconfirm", description="safety-confirmation arbiter: simulated cells, "
                                "audit logs, replay, proofs")
    sub = p.add_subparsers(dest="cmd", required=True)
    d = sub.add_parser("demo", help="run every bundled scenario and check its expected outcome")
    d.add_argument("--out", default="out", help="output folder (default: out/)")
    d.add_argument("--jobs", type=int, default=min(2, os.cpu_count() or 1), help="parallel scenario runs")
    d.add_argument("--no-plots", action="store_true", help="skip the PNG pictures")
    d.add_argument("--verbose", action="store_true", help="list every expectation, not only failures")
    d.set_defaults(fn=cmd_demo)
    r = sub.add_parser("run", help="run one scenario (a bundled name or a TOML file)")
    r.add_argument("scenario")
    r.add_argument("--out", default="out")
    r.add_argument("--no-plots", action="store_true")
    r.set_defaults(fn=cmd_run)
    rp = sub.add_parser("replay", help="re-run the kernel from an audit log and compare every decision")
    rp.add_argument("log")
    rp.add_argument("--head", help="the head hash the run printed (default: the LOG.head file)")
    rp.add_argument("--records", type=int, help="the record count the run printed")
    rp.add_argument("--no-head", action="store_true", help="accept a log without a head (truncation undetected)")
    rp.add_argument("--cell", help="the cell file: its hash must match the log's, its keys verify the seals")
    rp.set_defaults(fn=cmd_replay)
    pr = sub.add_parser("prove", help="run the proofs (proofs/)")
    pr.add_argument("rest", nargs=argparse.REMAINDER)
    pr.set_defaults(fn=lambda ns: _delegate("proofs.__main__", ns.rest))
    t = sub.add_parser("table", help="print the decision table (proofs.table)")
    t.add_argument("rest", nargs=argparse.REMAINDER)
    t.set_defaults(fn=lambda ns: _delegate("proofs.table", ns.rest))
    c = sub.add_parser("check-config", help="validate a cell configuration and print its ISO 13855 zone sizing")
    c.add_argument("config")
    c.set_defaults(fn=cmd_check_config)
    _add_live_commands(sub)
    _add_live_parsers(sub)

    v = sub.add_parser("view", help="the read-only live view: a bundled scenario in real time, or an audit log")
    v.add_argument("log", nargs="?", help="an audit log to replay with a scrubber")
    v.add_argument("--scenario", help="run a bundled scenario (name or unique prefix) in real time behind the page")
    v.add_argument("--cell", help="the cell TOML, for a log whose header carries key fingerprints")
    v.add_argument("--host", default="127.0.0.1", help="bind address (default 127.0.0.1)")
    v.add_argument("--port", type=int, default=8080, help="port (0: any free port)")
    v.add_argument("--allow-remote", action="store_true", help="allow a non-loopback --host (needs --token)")
    v.add_argument("--token", help="a token every request must carry (?token= or Authorization: Bearer)")
    v.add_argument("--speed", type=float, default=1.0, help="scenario time per wall-clock time (default 1)")
    v.add_argument("--out", default="out/view", help="where the simulated scenario's audit log goes")
    v.add_argument("--wait-viewer-s", type=float, default=30.0, help="wait this long for a first viewer")
    v.add_argument("--exit-when-done", action="store_true", help="exit once the scenario has run")
    v.add_argument("--stats", help="write the arbiter's cycle lateness (JSON) here after the scenario")
    v.add_argument("--view-thread", action="store_true", help="run the view on a thread of the arbiter's process "
                   "instead of its own process (for comparison)")
    v.set_defaults(fn=cmd_view)
    return p


def _add_live_commands(sub) -> None:
    """The live arbiter and its reference watchdog (docs/SERVE.md)."""
    from workcell import watchdog
    s = sub.add_parser("serve", help="run the arbiter live: UDP claims in; heartbeat, OPC UA and audit log out")
    s.add_argument("cell", help="the cell file (TOML, with an optional [serve] section)")
    s.add_argument("--log-dir", help="audit log folder (default: the cell's [serve.log] dir)")
    s.add_argument("--http", help="HOST:PORT for the read-only live view")
    s.add_argument("--max-cycles", type=int, default=None, help=argparse.SUPPRESS)
    s.set_defaults(fn=lambda ns: importlib.import_module("workcell.serve.main").cmd_serve(ns))
    watchdog.add_parser(sub)


def main(argv: list[str] | None = None) -> int:
    ns = build_parser().parse_args(argv)
    return ns.fn(ns)


if __name__ == "__main__":
    sys.exit(main())
