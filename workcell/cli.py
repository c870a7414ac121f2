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
    result = replay(log, head, require_head=not ns.no_head)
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
    problems = CellConfig.problems(text)
    if problems:
        for exc in problems:
            _err(f"{path}: {exc.key}: {exc.rule}")
        _err(f"{path}: {len(problems)} problem{'s' if len(problems) > 1 else ''}; the cell is refused")
        return 1
    cfg = CellConfig.from_toml(text)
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
    return 0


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
    return p


def main(argv: list[str] | None = None) -> int:
    ns = build_parser().parse_args(argv)
    return ns.fn(ns)


if __name__ == "__main__":
    sys.exit(main())
