"""check-config on a live cell: the [serve] section is checked by serve's parser and left out of the kernel's
configuration and hash, as serve does (docs/SERVE.md), so the hash check-config prints is the one serve's decisions
and heartbeats carry."""
from __future__ import annotations

import pytest

from kernel import ConfigError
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


# --- [serve.rtls.<source>]: the RTLS bridge's OPC UA settings (issue 13 §1 RTLS ingress) ---------------------------
RTLS_OK = '''
[serve]
listen = "127.0.0.1:47100"

[serve.rtls.rtls1]
endpoint = "opc.tcp://192.168.10.20:4840"
namespace = "urn:example:uwb"
folder = "positions"
certificate = "pki/bridge.der"
private_key = "pki/bridge.pem"
server_certificate = "pki/pi.der"
latency_ms = 60
publishing_ms = 20
keepalive_count = 3
rate_hz = 20
to_cell = [0.0, -4.5, 0.0]
'''


def test_the_rtls_bridge_settings_come_from_the_cell_and_check_config_shows_them(tmp_path, capsys):
    text = (CELLS / "seed001.toml").read_text() + RTLS_OK
    _, scfg = load_cell(text)
    (r,) = scfg.rtls
    assert (r.source, r.endpoint, r.namespace, r.folder, r.latency_ms, r.to_cell) == \
        ("rtls1", "opc.tcp://192.168.10.20:4840", "urn:example:uwb", "positions", 60, (0.0, -4.5, 0.0))
    rc, out = _run(tmp_path, text, capsys)
    assert rc == 0 and "rtls bridge rtls1: opc.tcp://192.168.10.20:4840, folder 'positions'" in out.out


@pytest.mark.parametrize("change, key, needle", [
    (("latency_ms = 60", "latency_ms = 0"), "serve.rtls.rtls1.latency_ms", "never means"),
    (("keepalive_count = 3", "keepalive_count = 10"), "serve.rtls.rtls1.keepalive_count", "within the source's TTL"),
    (("latency_ms = 60", "latency_ms = 15"), "serve.rtls.rtls1.latency_ms", "publishing interval"),
    (('endpoint = "opc.tcp://192.168.10.20:4840"', 'endpoint = "http://pi:4840"'), "serve.rtls.rtls1.endpoint",
     "opc.tcp://"),
    (("rate_hz = 20", "rate_hz = 20\nsampling = 5"), "serve.rtls.rtls1.sampling", "unknown key"),
    (("[serve.rtls.rtls1]", "[serve.rtls.cam1]"), "serve.rtls.cam1", "role 'rtls'"),
    (('folder = "positions"', 'folder = "positions"\nnodes = { A = "ns=2;s=A" }'), "serve.rtls.rtls1.nodes",
     "not both"),
    (('folder = "positions"', 'nodes = { A = "tag A" }'), "serve.rtls.rtls1.nodes.A", "node id"),
    (("rate_hz = 20", 'rate_hz = 20\nsecurity = "none"'), "serve.rtls.rtls1.insecure_reason", "say why"),
    (("to_cell = [0.0, -4.5, 0.0]", "to_cell = [0.0, -4.5]"), "serve.rtls.rtls1.to_cell", "yaw_deg"),
])
def test_bad_rtls_bridge_settings_are_refused_naming_the_key(tmp_path, capsys, change, key, needle):
    text = (CELLS / "seed001.toml").read_text() + RTLS_OK.replace(*change)
    with pytest.raises(ConfigError) as exc:
        load_cell(text)
    assert exc.value.key == key and needle in exc.value.rule, (exc.value.key, exc.value.rule)
    rc, out = _run(tmp_path, text, capsys)
    assert rc == 1 and key in out.err


def test_an_rtls_session_without_security_is_a_withdrawn_guarantee_check_config_shows(tmp_path, capsys):
    text = (CELLS / "seed001.toml").read_text() + RTLS_OK.replace(
        "rate_hz = 20", 'rate_hz = 20\nsecurity = "none"\ninsecure_reason = "commissioning only"')
    rc, out = _run(tmp_path, text, capsys)
    assert rc == 0
    assert "withdrawn guarantee: source rtls1: OPC UA session without security" in out.out
    assert "commissioning only" in out.out
