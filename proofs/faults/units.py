"""``python -m proofs`` cut into units that run alone: ``python -m proofs.faults.units [--list] [UNIT...]``.

The units are exactly the lines of ``python -m proofs``, computed by the same functions:

* ``prop:<name>``: one z3 property on every profile it is run on, with its non-vacuity check and its negative
  controls on the first profile (as ``proofs.__main__.run_properties`` does);
* ``enum:<part>:<profile>``: one part of the drift check (``DRIFT.step_matches_spec_everywhere`` and
  ``A1.reasons_explain_every_decision`` over that part); ``enum:<part>:<profile>@3,17`` runs only those blocks
  of ``proofs.enumerate.BLOCK`` points (the fault campaign's statement reach);
* ``S1.startup``: a real Arbiter's start memory and loaded tables (``proofs.startup.check``);
* ``BOUNDED:<check>``: one line of ``proofs.bounded`` (kernel functions over every class of their input), made by
  the function of that name in ``proofs.bounded.CHECKS``; ``BOUNDED`` alone runs them all;
* ``D1.replay``: the replay under four PYTHONHASHSEED values (``proofs.replay.check``);
* ``CROSSHAIR``: the crosshair contracts (``proofs.crosshair_run.check``).

The union of the units is ``python -m proofs`` (without ``--quick``); a unit is "proved" exactly when its lines
would be. The named units run in the order given; the first that does not prove ends the run with exit status 1.
"""
from __future__ import annotations

import sys
import time


def unit_names() -> list[str]:
    from proofs import bounded
    from proofs import enumerate as en
    from proofs import properties as P
    return ([f"prop:{p.name}" for p in P.ALL_PROPS] + [f"enum:{part}:{profile}" for part, profile in en.PLAN]
            + ["S1.startup"] + [f"BOUNDED:{make.__name__}" for make in bounded.CHECKS] + ["D1.replay", "CROSSHAIR"])


def run_prop(name: str) -> tuple[bool, str]:
    from proofs import enumerate as en
    from proofs import properties as P
    from proofs.__main__ import PROFILES
    prop = next((p for p in P.ALL_PROPS if p.name == name), None)
    if prop is None:
        return False, f"no property {name!r}"
    if not prop.breaks:
        return False, "no negative control"
    profiles = [p for p in (PROFILES if prop.kind != "fresh" else PROFILES[:1])
                if P.applies(prop, en.tables_for(p)[0])]     # the profiles python -m proofs proves it on
    for i, profile in enumerate(profiles):
        tables, sm = en.tables_for(profile)
        out = P.prove(prop, tables, sm)
        if out.status != "proved":
            return False, f"{profile}: {out.status}: {(out.counterexample or out.detail)[:300]}"
        if i == 0:
            missed = [label for label, caught in P.negative_controls(prop, tables, sm) if not caught]
            if missed:
                return False, f"{profile}: negative control not caught: {missed[0]}"
    return True, ""


def run_enum(part: str, profile: str, blocks: frozenset[int] | None = None) -> tuple[bool, str]:
    from proofs import enumerate as en
    r = en.run_part(part, profile, workers=1, blocks=blocks)
    if r.failures:
        return False, f"{r.points:,} points; drift: {r.failures[0][0]}"
    if r.reason_failures:
        return False, f"{r.points:,} points; reasons (A1): {r.reason_failures[0][0]}"
    return True, f"{r.points:,} points"


def run_line(line: dict) -> tuple[bool, str]:
    return line["status"] == "proved", (line.get("failure") or line.get("detail", ""))[:300]


def run_lines(lines: list[dict]) -> tuple[bool, str]:
    """A unit of several lines proves when all do; the first that does not is the one reported."""
    bad = [line for line in lines if line["status"] != "proved"]
    return run_line(bad[0] if bad else lines[0])


def run_unit(name: str) -> tuple[bool, str]:
    if name.startswith("prop:"):
        return run_prop(name[5:])
    if name.startswith("enum:"):
        name, _, listed = name.partition("@")     # "enum:joint:zones-3@3,17": those blocks of points only
        _, part, profile = name.split(":")
        return run_enum(part, profile, frozenset(int(b) for b in listed.split(",")) if listed else None)
    if name == "S1.startup":
        from proofs import startup
        return run_line(startup.check())
    if name == "BOUNDED":
        from proofs import bounded
        return run_lines(bounded.check())
    if name.startswith("BOUNDED:"):
        from proofs import bounded
        make = next((m for m in bounded.CHECKS if m.__name__ == name[len("BOUNDED:"):]), None)
        return run_line(make()) if make else (False, f"no bounded check {name[8:]!r}")
    if name == "D1.replay":
        from proofs import replay
        return run_line(replay.check())
    if name == "CROSSHAIR":
        from proofs import crosshair_run
        return run_lines(crosshair_run.check())
    return False, f"unknown unit {name!r}"


def main(argv: list[str]) -> int:
    if argv == ["--list"]:
        print("\n".join(unit_names()))
        return 0
    for name in argv:
        t0 = time.perf_counter()
        ok, detail = run_unit(name)
        print(f"{'proved' if ok else 'failed'} {name} {time.perf_counter() - t0:.1f}s {detail}", flush=True)
        if not ok:
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
