"""Mutated cells: every bad value is a ConfigError naming key and rule, never a raw exception (E2, issue item 8).

``mutated_cells(seed, n)`` takes the bundled cells and the test fixtures, replaces one, two or three leaves (or
deletes one) with hostile values (huge integers, 1e308, -1e308, 0, negative numbers, non-finite floats, wrong types,
long strings, deep lists) and yields the mutated tables. For each one, ``outcome()`` parses it and, when the parser
accepts it, builds an ``Arbiter`` and runs one ``decide``: anything raised other than ``ConfigError`` by the parser,
or anything raised at all after acceptance, is a finding.

``python -m tests.kernel.test_config_fuzz N [SEED]`` runs a longer campaign and prints the findings per place.
"""
from __future__ import annotations

import copy
import math
import random
import sys
import tomllib
import traceback
from collections import Counter
from pathlib import Path

from kernel import Arbiter, CellConfig, ConfigError
from tests.kernel import seed_cells

ROOT = Path(__file__).resolve().parents[2]

HOSTILE = [0, -1, 1, 2, 10 ** 400, -(10 ** 400), 2 ** 64, 2 ** 63 - 1, 1e308, -1e308, 1e-308, 5e-324, math.inf,
           -math.inf, math.nan, 0.0, -0.0, 0.5, 0.1000001, 1e300, True, False, "", "x" * 5000, "WARN", "hmac", [],
           [0], [1e308, 1e308], [[0, 0], [1, 0], [0, 1]], [[[[[]]]]], {}, {"a": 1}, [-1e308, -1e308, 1e308, 1e308]]


def base_cells() -> list[dict]:
    texts = [p.read_text() for p in sorted((ROOT / "workcell" / "cells").glob("*.toml"))]
    texts += [seed_cells.blockade_text(), seed_cells.zones_text(),
              seed_cells.zones_text(interlock=1.0, mask=0.2, rtls=True, person_detector=True, gate=True,
                                    people_excluded=True, cam2=True, exceptions=(seed_cells.ExceptionSpec(),),
                                    count_error="STOP")]
    out = []
    for text in texts:
        data = tomllib.loads(text)
        # The bundled AGV cell's 0.45 m self band is refused since H4 until its scenarios pass with 0.10 m; mutate
        # it from a valid cell.
        if data.get("cell", {}).get("self_tolerance_m", 0) > 0.10:
            data["cell"]["self_tolerance_m"] = 0.10
        out.append(data)
    return out


def _leaves(node, path=()):
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _leaves(v, path + (k,))
    elif isinstance(node, list) and node and all(isinstance(v, (dict, list)) for v in node):
        for i, v in enumerate(node):
            yield from _leaves(v, path + (i,))
    else:
        yield path


def _set(root, path, value, delete=False):
    node = root
    for k in path[:-1]:
        node = node[k]
    if delete and isinstance(node, dict):
        del node[path[-1]]
    else:
        node[path[-1]] = value


def mutated_cells(seed: int, n: int):
    rng = random.Random(seed)
    bases = base_cells()
    for _ in range(n):
        cell = copy.deepcopy(rng.choice(bases))
        for _ in range(rng.choice((1, 1, 2, 3))):
            leaves = list(_leaves(cell))
            if not leaves:
                break
            path = rng.choice(leaves)
            if not path:
                break
            roll = rng.random()
            if roll < 0.08:
                _set(cell, path, None, delete=True)
            elif roll < 0.3:
                # A scaled version of a numeric leaf: near the real value, far beyond it, or negated.
                node = cell
                for k in path[:-1]:
                    node = node[k]
                old = node[path[-1]]
                if isinstance(old, (int, float)) and not isinstance(old, bool) and abs(old) < 1e300:
                    factor = rng.choice((0, -1, 10, 1000, 1e6, 1e300, 0.5, 1.0000001))
                    new = old * factor
                    node[path[-1]] = int(new) if isinstance(old, int) and math.isfinite(new) else new
                else:
                    node[path[-1]] = rng.choice(HOSTILE)
            else:
                _set(cell, path, copy.deepcopy(rng.choice(HOSTILE)))
        yield cell


def outcome(cell: dict) -> str:
    """'refused', 'accepted', or a finding naming the exception type and the place it was raised."""
    try:
        cfg = CellConfig.from_dict(cell)
    except ConfigError:
        return "refused"
    except Exception as exc:  # noqa: BLE001 - the point is to catch everything
        return "parser raised " + _where(exc)
    try:
        Arbiter(cfg).decide(0)
    except Exception as exc:  # noqa: BLE001
        return "accepted, then Arbiter raised " + _where(exc)
    return "accepted"


def _where(exc: BaseException) -> str:
    frame = traceback.extract_tb(exc.__traceback__)[-1]
    return f"{type(exc).__name__} at {Path(frame.filename).name}:{frame.lineno}"


def campaign(seed: int, n: int) -> Counter:
    return Counter(outcome(c) for c in mutated_cells(seed, n))


def test_the_generator_starts_from_valid_cells():
    for cell in base_cells():
        CellConfig.from_dict(cell)


def test_mutated_cells_raise_nothing_but_config_error():
    results = campaign(seed=11, n=400)
    findings = {k: v for k, v in results.items() if k not in ("refused", "accepted")}
    assert results["refused"] > 200          # the generator does reach the checks
    assert not findings, findings


if __name__ == "__main__":
    count = int(sys.argv[1]) if len(sys.argv) > 1 else 2000
    seed = int(sys.argv[2]) if len(sys.argv) > 2 else 1
    res = campaign(seed, count)
    bad = sum(v for k, v in res.items() if k not in ("refused", "accepted"))
    for k, v in res.most_common():
        print(f"{v:6d}  {k}")
    print(f"{bad} of {count} mutated cells raised something other than ConfigError")
