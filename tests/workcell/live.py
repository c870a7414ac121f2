"""Helpers for the live tests: cell files with a [serve] section, real processes, real UDP sockets on 127.0.0.1."""
from __future__ import annotations

import json
import os
import re
import select
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

from kernel import CellConfig, wire
from models.grid import format_mask

ROOT = Path(__file__).resolve().parents[2]
MS = 1_000_000
CAM_KEY = "5a" * 32
RESET_KEY = "c3" * 32
HB_KEY = "7e" * 32


def cell_text(hb_port: int | None = None, extra_serve: str = "", timing: str = "", cam_integrity: str = "hmac",
              restart: str = 'mode = "automatic"\nautomatic_reason = "test cell: the envelope is fenced"',
              ingest: str = "max_queue_ms = 2000\n") -> str:
    """``ingest``: the [serve.ingest] table's lines. By default datagrams may wait 2 s in the socket buffer, so
    that a heavily loaded test machine does not shed the very datagrams a test is about."""
    """DESIGN §7's cell, its camera sealed with hmac (a socket source), plus a [serve] section."""
    base = (ROOT / "workcell" / "cells" / "design7.toml").read_text()
    # the camera's own withdrawal, where the bundled cell has one, is decided here by the test instead
    base = "\n".join(line for line in base.splitlines() if not line.startswith("masquerade_withdrawn_reason")) + "\n"
    base = base.replace('integrity = "crc32"', f'integrity = "{cam_integrity}"'
                        + (f'\nkey_hex = "{CAM_KEY}"' if cam_integrity == "hmac" else ""))
    if timing:
        base = base.replace("[timing]\n", "[timing]\n" + timing + "\n")
    if restart and "[restart]" not in base:
        base += f"\n[restart]\n{restart}\n"
    serve = '\n[serve]\nlisten = "127.0.0.1:0"\nmax_datagram_bytes = 16384\n' + extra_serve + "\n"
    if ingest:
        serve += "[serve.ingest]\n" + ingest + "\n"
    serve += f'[serve.reset]\nsource = "plc"\nkey_hex = "{RESET_KEY}"\n'
    if hb_port is not None:
        serve += f'[serve.heartbeat]\nsend_to = ["127.0.0.1:{hb_port}"]\nkey_hex = "{HB_KEY}"\nhead_period_ms = 200\n'
    return base + serve


def config_of(text: str) -> CellConfig:
    from workcell.serve.config import load_cell
    return load_cell(text)[0]


def python() -> str:
    return sys.executable


def start_serve(cell: Path, log_dir: Path, *extra: str, env=None) -> tuple[subprocess.Popen, int]:
    proc = subprocess.Popen([python(), "-m", "workcell", "serve", str(cell), "--log-dir", str(log_dir), *extra],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    port = _read_port(proc, proc.stderr, r"listening on udp://127\.0\.0\.1:(\d+)")
    return proc, port


def start_watchdog(config_hash: str, key_file: Path, *extra: str) -> tuple[subprocess.Popen, int]:
    proc = subprocess.Popen([python(), "-m", "workcell", "watchdog", "--listen", "udp://127.0.0.1:0",
                             "--expect-config-hash", config_hash, "--key-file", str(key_file), *extra],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    port = _read_port(proc, proc.stdout, r"listening on udp://127\.0\.0\.1:(\d+)")
    return proc, port


def _read_port(proc, stream, pattern: str, timeout_s: float = 20.0) -> int:
    deadline = time.monotonic() + timeout_s
    seen = b""
    while time.monotonic() < deadline:
        ready, _, _ = select.select([stream], [], [], 0.2)
        if ready:
            line = stream.readline()
            seen += line
            m = re.search(pattern.encode(), line)
            if m:
                return int(m.group(1))
        if proc.poll() is not None and not ready:
            break
    proc.kill()
    raise AssertionError(f"process did not report its port: {seen.decode(errors='replace')}"
                         f"{proc.stderr.read().decode(errors='replace') if proc.stderr else ''}")


def stop(proc: subprocess.Popen, sig=signal.SIGTERM, timeout_s: float = 15.0) -> tuple[str, str]:
    if proc.poll() is None:
        proc.send_signal(sig)
    try:
        out, err = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, err = proc.communicate()
    return out.decode(errors="replace"), err.decode(errors="replace")


class Camera:
    """A fake depth camera sending sealed DESIGN §7 claims: clear, or a person at a distance."""

    def __init__(self, cfg: CellConfig, port: int, key: str = CAM_KEY, source: str = "cam1"):
        self.cfg, self.port, self.key, self.source = cfg, port, bytes.fromhex(key), source
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.seq = 0
        self.full = format_mask(cfg.grid.full_mask)

    def claim(self, person_at: float | None = None, t_ns: int | None = None) -> bytes:
        self.seq += 1
        objs = [] if person_at is None else [wire.object_entry(
            "p1", [[person_at, -0.2], [person_at + 0.4, -0.2], [person_at + 0.4, 0.2]], "human")]
        claim = wire.objects_claim(self.source, 0, self.seq, time.monotonic_ns() if t_ns is None else t_ns,
                                   self.full, objs)
        return json.dumps(wire.seal(claim, "hmac", self.key)).encode()

    def send(self, person_at: float | None = None) -> None:
        self.sock.sendto(self.claim(person_at), ("127.0.0.1", self.port))

    def send_raw(self, data: bytes) -> None:
        self.sock.sendto(data, ("127.0.0.1", self.port))


class ResetButton:
    def __init__(self, port: int, key: str = RESET_KEY, epoch: int = 1):
        from workcell.serve.messages import reset_datagram
        self._make = reset_datagram
        self.port, self.key, self.epoch, self.seq = port, bytes.fromhex(key), epoch, 0
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)

    def datagram(self, pressed: bool) -> bytes:
        self.seq += 1
        return self._make("plc", self.epoch, self.seq, pressed, self.key)

    def send(self, pressed: bool) -> bytes:
        data = self.datagram(pressed)
        self.sock.sendto(data, ("127.0.0.1", self.port))
        return data


class HeartbeatListener:
    """Receives serve's heartbeats directly (a test's own socket)."""

    def __init__(self):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.port = self.sock.getsockname()[1]
        self.raw: list[tuple[int, bytes]] = []

    def read(self, timeout_s: float) -> list[dict]:
        out = []
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            ready, _, _ = select.select([self.sock], [], [], max(0.0, deadline - time.monotonic()))
            if not ready:
                break
            data = self.sock.recv(9000)
            self.raw.append((time.monotonic_ns(), data))
            out.append(json.loads(data))
        return out

    def until(self, predicate, timeout_s: float) -> dict | None:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for hb in self.read(0.05):
                if predicate(hb):
                    return hb
        return None


def write_key(path: Path, hex_key: str = HB_KEY) -> Path:
    path.write_text(hex_key + "\n")
    return path


def env_with(**extra) -> dict:
    env = dict(os.environ)
    env.update(extra)
    return env


# --- OPC UA: certificates generated offline into a test's folder ------------------------------------------------------
SERVER_URI = "urn:safeconfirm:test:server"
CLIENT_URI = "urn:safeconfirm:test:plc"


def make_certificates(folder: Path) -> dict:
    """A server certificate, a trusted client (the PLC) and an untrusted one (a stranger), all self-signed."""
    import asyncio
    from cryptography.x509.oid import ExtendedKeyUsageOID
    from asyncua.crypto.cert_gen import setup_self_signed_certificate

    out = {}
    jobs = [("server", SERVER_URI, ExtendedKeyUsageOID.SERVER_AUTH), ("plc", CLIENT_URI, ExtendedKeyUsageOID.CLIENT_AUTH),
            ("stranger", "urn:safeconfirm:test:stranger", ExtendedKeyUsageOID.CLIENT_AUTH)]

    async def make():
        for name, uri, use in jobs:
            key, cert = folder / f"{name}.key.pem", folder / f"{name}.cert.der"
            await setup_self_signed_certificate(key, cert, uri, "localhost", [use], {"commonName": name})
            out[name] = (cert, key, uri)

    asyncio.run(make())
    return out


def opcua_serve_section(endpoint: str, certs: dict) -> str:
    return (f'[serve.opcua]\nendpoint = "{endpoint}"\ncertificate = "{certs["server"][0]}"\n'
            f'private_key = "{certs["server"][1]}"\ntrusted_clients = ["{certs["plc"][0]}"]\n')


def free_tcp_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port
