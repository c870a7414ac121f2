"""serve's OPC UA server, in a process of its own (``python -m workcell.serve.opcua_egress``; DESIGN §8).

It publishes every output of the arbiter as variables of the object ``Arbiter`` in namespace
``urn:safeconfirm:serve`` (State, Speed, Energy, Counter, DecisionCounter, ValidForMs, Exceptions, Reasons,
ServeReasons, ConfigHash, LogHead, LogHeadRecords, BootId, Trigger), read-only, and offers one writable variable,
``ResetRequest`` (ByteString): a PLC writes the sealed reset datagram there (docs/SERVE.md), which is forwarded
unchanged to the arbiter and checked like one received over UDP (seal, source, sequence).

Only the ``Basic256Sha256`` SignAndEncrypt endpoint exists, and a client certificate must be one of the configured
trusted certificates: an unsecured or anonymous client cannot open a session, so it can neither read nor write.
The arbiter feeds this process over a private datagram socketpair, lossily: if this process stalls or dies, the
arbiter and its heartbeat go on, and a PLC subscribed here sees its values stop changing (its own watchdog on
Counter and ValidForMs must then drop energy, docs/SAFETY_MANUAL.md).
"""
from __future__ import annotations

import argparse
import asyncio
import json
import logging
import os
import signal
import socket
import sys

CTL_RESET = b"R"
NAMESPACE = "urn:safeconfirm:serve"


async def _main(ns) -> int:
    from asyncua import Server, ua
    from asyncua.common.callback import CallbackType
    from asyncua.crypto import uacrypto
    from asyncua.crypto.validator import ServiceError

    ctl = socket.socket(fileno=ns.fd)
    ctl.setblocking(False)
    server = Server()
    await server.init()
    server.set_endpoint(ns.endpoint)
    server.set_server_name("safeconfirm serve")
    server.set_security_policy([ua.SecurityPolicyType.Basic256Sha256_SignAndEncrypt])
    await server.load_certificate(ns.certificate)
    await server.load_private_key(ns.private_key)
    trusted = set()
    for path in ns.trusted:
        cert = await uacrypto.load_certificate(path)
        trusted.add(cert.fingerprint(cert.signature_hash_algorithm))

    async def only_trusted(certificate, _app_description):
        if certificate.fingerprint(certificate.signature_hash_algorithm) not in trusted:
            raise ServiceError(ua.StatusCodes.BadCertificateUntrusted)

    server.set_certificate_validator(only_trusted)
    idx = await server.register_namespace(NAMESPACE)
    obj = await server.nodes.objects.add_object(idx, "Arbiter")
    V = ua.VariantType
    spec = {"State": ("", V.String), "KernelState": ("", V.String), "Speed": (0.0, V.Double),
            "Energy": (False, V.Boolean), "Counter": (0, V.UInt64), "DecisionCounter": (0, V.UInt64),
            "ValidForMs": (0, V.UInt32), "Exceptions": ("[]", V.String), "Reasons": ([], V.String),
            "ServeReasons": ([], V.String), "ConfigHash": (ns.config_hash, V.String), "LogHead": ("", V.String),
            "LogHeadRecords": (0, V.UInt64), "BootId": ("", V.String), "Trigger": ("", V.String)}
    nodes = {}
    for name, (value, vtype) in spec.items():
        nodes[name] = await obj.add_variable(idx, name, ua.Variant(value, vtype, is_array=isinstance(value, list)))
    reset_node = await obj.add_variable(idx, "ResetRequest", ua.Variant(b"", V.ByteString))
    await reset_node.set_writable(True)
    reset_id = reset_node.nodeid

    async def forward_reset_writes(event, _dispatcher):
        params, results = event.request_params, event.response_params or []
        for k, item in enumerate(params.NodesToWrite):
            ok = k < len(results) and results[k].is_good()
            if item.NodeId == reset_id and item.AttributeId == ua.AttributeIds.Value and ok:
                value = item.Value.Value.Value
                if isinstance(value, (bytes, bytearray)) and len(value) <= 1024:
                    try:
                        ctl.send(CTL_RESET + bytes(value))
                    except OSError:
                        pass

    server.subscribe_server_callback(CallbackType.PostWrite, forward_reset_writes)
    loop = asyncio.get_running_loop()
    latest: list[dict] = []
    changed = asyncio.Event()

    def readable():
        for _ in range(64):
            try:
                msg = ctl.recv(16384)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                loop.stop()
                return
            if not msg:
                loop.stop()
                return
            if msg[:1] == b"D":
                try:
                    latest[:] = [json.loads(msg[1:])]
                except ValueError:
                    continue
                changed.set()

    loop.add_reader(ctl.fileno(), readable)
    stop = asyncio.Event()
    loop.add_signal_handler(signal.SIGTERM, stop.set)
    loop.add_signal_handler(signal.SIGINT, stop.set)
    async with server:
        sys.stderr.write(f"safeconfirm serve: OPC UA server at {ns.endpoint} (SignAndEncrypt, "
                         f"{len(trusted)} trusted client certificates)\n")
        while not stop.is_set():
            try:
                await asyncio.wait_for(changed.wait(), 0.5)
            except asyncio.TimeoutError:
                continue
            changed.clear()
            if latest:
                await _update(nodes, latest[0], ua)
    return 0


async def _update(nodes, f: dict, ua) -> None:
    V = ua.VariantType
    head = f.get("log_head") or {}
    values = {"State": (f.get("state", ""), V.String), "KernelState": (f.get("kernel_state", ""), V.String),
              "Speed": (float(f.get("speed", 0.0)), V.Double), "Energy": (f.get("energy") is True, V.Boolean),
              "Counter": (int(f.get("counter", 0)), V.UInt64),
              "DecisionCounter": (int(f.get("decision_counter", 0)), V.UInt64),
              "ValidForMs": (min(int(f.get("valid_for_ms", 0)), 2 ** 32 - 1), V.UInt32),
              "Exceptions": (json.dumps(f.get("exceptions", []), sort_keys=True), V.String),
              "Reasons": ([str(r) for r in f.get("reasons", [])], V.String),
              "ServeReasons": ([str(r) for r in f.get("serve_reasons", [])], V.String),
              "LogHead": (str(head.get("head") or ""), V.String),
              "LogHeadRecords": (int(head.get("records") or 0), V.UInt64),
              "BootId": (str(f.get("boot_id", "")), V.String), "Trigger": (str(f.get("trigger", "")), V.String)}
    # Counter last: a PLC that sees the counter advance reads values at least as new (same process, in order)
    for name in [n for n in values if n != "Counter"] + ["Counter"]:
        value, vtype = values[name]
        await nodes[name].write_value(ua.Variant(value, vtype, is_array=isinstance(value, list)))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="workcell.serve.opcua_egress")
    p.add_argument("--fd", type=int, required=True)
    p.add_argument("--endpoint", required=True)
    p.add_argument("--certificate", required=True)
    p.add_argument("--private-key", required=True)
    p.add_argument("--trusted", action="append", default=[])
    p.add_argument("--config-hash", required=True)
    ns = p.parse_args(argv)
    logging.basicConfig(level=logging.ERROR)
    for noisy in ("asyncua", "asyncua.server"):
        logging.getLogger(noisy).setLevel(logging.ERROR)
    try:
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))   # never inherit the arbiter's realtime policy
    except (OSError, AttributeError):
        pass
    try:
        os.nice(5)          # below the arbiter's process: OPC UA never competes with the decide loop first
    except OSError:
        pass
    try:
        return asyncio.run(_main(ns))
    except Exception as exc:     # the arbiter's heartbeat goes on; say why this output stopped
        sys.stderr.write(f"safeconfirm serve: OPC UA server stopped: {type(exc).__name__}: {exc}\n")
        return 1


if __name__ == "__main__":
    sys.exit(main())
