"""The crosshair runner must not be fooled by skipped functions or a clean exit with nothing checked."""
from __future__ import annotations

import textwrap

from proofs import crosshair_run


def write(tmp_path, body: str) -> str:
    p = tmp_path / "contracts_case.py"
    p.write_text(textwrap.dedent(body))
    return str(p)


def test_a_skipped_contract_fails_the_run(tmp_path):
    path = write(tmp_path, '''
        def contract_checked(x: int) -> int:
            assert 0 <= x <= 10
            y = x + 1
            assert y > x
            return y

        def contract_skipped(x: int) -> int:
            y = x + 1          # does not start with an assert: crosshair skips it and still exits 0
            assert y > x
            return y
    ''')
    r = crosshair_run.analyse(path, per_condition_timeout=3)
    assert r["exit"] == 0
    assert r["skipped"] == ["contract_skipped"]
    assert not crosshair_run.ok(r)


def test_a_planted_bug_is_a_counterexample(tmp_path):
    path = write(tmp_path, '''
        def contract_buggy(x: int) -> int:
            assert 0 <= x <= 100
            y = x if x != 42 else -1
            assert y >= 0
            return y
    ''')
    r = crosshair_run.analyse(path, per_condition_timeout=5)
    assert r["counterexamples"] and not crosshair_run.ok(r)


def test_nothing_to_check_fails(tmp_path):
    path = write(tmp_path, "X = 1\n")
    r = crosshair_run.analyse(path, per_condition_timeout=1)
    assert not crosshair_run.ok(r)
