"""serve's OPC UA output and reset input against a real asyncua client over SignAndEncrypt, with certificates made
offline in the test's folder: the decision variables follow the arbiter, a subscription sees the counter advance,
the sealed reset written over OPC UA resets, a forged one is refused and logged, read-only variables refuse writes,
and neither an unsecured client nor one with an untrusted certificate gets a session."""
import asyncio
import base64
import glob
import json
import time

import pytest

from tests.workcell import live

asyncua = pytest.importorskip("asyncua")


async def _connect(endpoint, cert, key, uri, server_cert, timeout_s=90.0):
    from asyncua import Client
    from asyncua.crypto.security_policies import SecurityPolicyBasic256Sha256
    deadline = time.monotonic() + timeout_s
    last = None
    while time.monotonic() < deadline:           # the server process takes a while to start on a busy machine
        client = Client(endpoint, timeout=10)
        client.application_uri = uri
        await client.set_security(SecurityPolicyBasic256Sha256, str(cert), str(key), server_certificate=str(server_cert))
        try:
            await client.connect()
            return client
        except (ConnectionError, OSError, asyncio.TimeoutError) as exc:
            last = exc
            await asyncio.sleep(0.3)
    raise AssertionError(f"no OPC UA session: {last!r}")


def test_opcua_output_and_authenticated_reset(tmp_path):
    from asyncua import Client, ua
    certs = live.make_certificates(tmp_path)
    endpoint = f"opc.tcp://127.0.0.1:{live.free_tcp_port()}/safeconfirm"
    hb = live.HeartbeatListener()
    cell = tmp_path / "cell.toml"
    cell.write_text(live.cell_text(hb.port, extra_serve="\n" + live.opcua_serve_section(endpoint, certs)))
    proc, port = live.start_serve(cell, tmp_path / "log")
    cam, button = live.Camera(live.config_of(cell.read_text()), port), live.ResetButton(port)
    report = {}

    async def plc():
        client = await _connect(endpoint, *certs["plc"][:2], live.CLIENT_URI, certs["server"][0])
        try:
            idx = await client.get_namespace_index("urn:safeconfirm:serve")
            arbiter = await client.nodes.objects.get_child(f"{idx}:Arbiter")
            node = {name: await arbiter.get_child(f"{idx}:{name}") for name in
                    ("State", "Energy", "Counter", "ValidForMs", "ConfigHash", "LogHead", "Reasons", "ResetRequest")}
            changes = []

            class Handler:
                def datachange_notification(self, _node, value, _data):
                    changes.append(value)
            sub = await client.create_subscription(10, Handler())
            await sub.subscribe_data_change(node["Counter"])
            for _ in range(20):
                cam.send()
                await asyncio.sleep(0.05)
            report["first_state"] = await node["State"].read_value()
            report["config_hash"] = await node["ConfigHash"].read_value()
            # a forged reset written over the secure session: forwarded, and refused by its seal
            forged = live.ResetButton(port, key="11" * 32)
            await node["ResetRequest"].write_value(ua.Variant(forged.datagram(True), ua.VariantType.ByteString))
            for _ in range(10):
                cam.send()
                await asyncio.sleep(0.05)
            report["after_forged"] = await node["State"].read_value()
            # the genuine press and release
            await node["ResetRequest"].write_value(ua.Variant(button.datagram(True), ua.VariantType.ByteString))
            await node["ResetRequest"].write_value(ua.Variant(button.datagram(False), ua.VariantType.ByteString))
            deadline = time.monotonic() + 6
            while time.monotonic() < deadline and not await node["Energy"].read_value():
                cam.send()
                await asyncio.sleep(0.05)
            report["energy"] = await node["Energy"].read_value()
            report["state"] = await node["State"].read_value()
            report["valid_for_ms"] = await node["ValidForMs"].read_value()
            report["log_head"] = await node["LogHead"].read_value()
            report["counter_changes"] = len(changes)
            try:
                await node["State"].write_value("SAFE")
                report["state_write"] = "accepted"
            except ua.UaStatusCodeError as exc:
                report["state_write"] = type(exc).__name__
        finally:
            await client.disconnect()
        # an unsecured client: no such endpoint
        stranger = Client(endpoint, timeout=10)
        try:
            await stranger.connect()
            report["unsecured"] = "connected"
            await stranger.disconnect()
        except Exception as exc:    # any refusal will do; a connection would be the failure
            report["unsecured"] = type(exc).__name__
        try:
            c = await _connect(endpoint, *certs["stranger"][:2], certs["stranger"][2], certs["server"][0], 10)
            report["untrusted"] = "connected"
            await c.disconnect()
        except Exception as exc:
            report["untrusted"] = str(exc)

    try:
        asyncio.run(plc())
    finally:
        live.stop(proc)
    cfg = live.config_of(cell.read_text())
    assert report["first_state"] == "INTERLOCK" and report["config_hash"] == cfg.hash
    assert report["after_forged"] == "INTERLOCK"
    assert report["energy"] is True and report["state"] == "SAFE" and 0 < report["valid_for_ms"] <= 50
    assert len(report["log_head"]) == 64
    assert report["counter_changes"] >= 10
    assert report["state_write"] != "accepted"
    assert report["unsecured"] != "connected"
    assert report["untrusted"] != "connected" and "Untrusted" in report["untrusted"]
    log = glob.glob(str(tmp_path / "log" / "serve-*.audit.jsonl"))[0]
    records = [json.loads(line) for line in open(log)]
    opcua = [r for r in records if r["type"] == "datagram" and r["channel"] == "opcua"]
    assert [r["verdict"]["reason"] for r in opcua] == ["RESET_HMAC_MISMATCH", "RESET_INPUT", "RESET_INPUT"]
    assert base64.b64decode(opcua[1]["raw"]).startswith(b'{"epoch":1')
