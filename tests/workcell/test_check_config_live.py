"""check-config on a live cell: the [serve] section is checked by serve's parser and left out of the kernel's
configuration and hash, as serve does (docs/SERVE.md), so the hash check-config prints is the one serve's decisions
and heartbeats carry."""
from __future__ import annotations

from workcell import cli
from workcell.scenario import CELLS
from workcell.serve.config import load_cell


def _run(tmp_path, text, capsys):
    path = tmp_path / "cell.toml"
    path.write_text(text)
    rc = cli.main(["check-config", str(path)])
    return rc, capsys.readouterr()


def test_a_live_cell_is_checked_and_its_hash_is_the_one_serve_carries(tmp_path, capsys):
    text = (CELLS / "seed001.toml").read_text() + '\n[serve]\nlisten = "127.0.0.1:47100"\n'
    rc, out = _run(tmp_path, text, capsys)
    kernel_cfg, _ = load_cell(text)
    assert rc == 0 and f"configuration hash {kernel_cfg.hash}" in out.out


def test_a_bad_serve_key_is_refused_naming_it(tmp_path, capsys):
    text = (CELLS / "seed001.toml").read_text() + '\n[serve]\nlisten = "127.0.0.1:47100"\nlisen = 1\n'
    rc, out = _run(tmp_path, text, capsys)
    assert rc == 1 and "serve.lisen" in out.err
