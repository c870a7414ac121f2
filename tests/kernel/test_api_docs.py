"""The README's embedding example runs as written (DESIGN §1: the README is the host engineer's entry point).

The example is the first ```python block under a heading whose text contains "Embedding". It is run as a separate
program from the repository root, so that it can use only what a host would: the installed packages and the files
it names.
"""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
HEADING = re.compile(r"^(#{1,6})\s+(.*\S)\s*$")
FENCE = re.compile(r"^\s*(`{3,}|~{3,})\s*([\w+-]*)")


def embedding_example(text: str) -> str | None:
    """The first python fence under the first heading that mentions Embedding (before a heading of its rank)."""
    lines = text.splitlines()
    level, inside, fence, block = None, False, None, []
    for line in lines:
        if fence is None:
            heading = HEADING.match(line)
            if heading:
                rank = len(heading.group(1))
                if level is not None and rank <= level:
                    return None                   # left the Embedding section without a python block
                if level is None and "embedding" in heading.group(2).lower():
                    level = rank
                continue
            opened = FENCE.match(line)
            if opened:
                fence = opened.group(1)
                inside = level is not None and opened.group(2).lower() in ("python", "py", "python3")
                block = []
            continue
        if line.strip().startswith(fence[0] * len(fence)) and line.strip().strip(fence[0]) == "":
            if inside:
                return "\n".join(block) + "\n"
            fence, inside = None, False
            continue
        block.append(line)
    return None


def test_the_extractor_finds_the_first_python_block_under_embedding():
    text = ("# safeconfirm\n```python\nnot_this()\n```\n## Embedding the arbiter\ntext\n```toml\nx = 1\n```\n"
            "```python\nthis()\n```\n```python\nnor_this()\n```\n## Next\n")
    assert embedding_example(text) == "this()\n"
    assert embedding_example("## Embedding\n## Other\n```python\nx()\n```\n") is None


def test_the_readme_embedding_example_runs():
    if not README.exists():
        pytest.fail("README.md does not exist yet: the embedding example cannot be checked")
    code = embedding_example(README.read_text(encoding="utf-8"))
    if code is None:
        pytest.fail('README.md has no ```python block under a heading containing "Embedding"')
    assert "Arbiter" in code and "decide" in code, "the embedding example should build an Arbiter and decide"
    env = dict(os.environ, PYTHONPATH=str(ROOT), PYTHONHASHSEED="0")
    run = subprocess.run([sys.executable, "-c", code], cwd=ROOT, env=env, capture_output=True, text=True,
                         timeout=60)
    assert run.returncode == 0, f"the README's embedding example failed:\n{run.stdout[-2000:]}\n{run.stderr[-3000:]}"
