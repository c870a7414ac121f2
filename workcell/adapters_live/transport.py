"""UDP transport for adapter processes: ``udp://HOST:PORT``, one claim per datagram, epochs and sealing.

The datagram is the claim's JSON (docs/WIRE_FORMAT.md) encoded as UTF-8: the canonical bytes plus the integrity
field. ``serve`` validates every field (C1); this module only makes honest claims.
"""
from __future__ import annotations

import json
import socket
import time
from dataclasses import dataclass
from urllib.parse import urlsplit

from kernel import wire

MAX_DATAGRAM_BYTES = 65_507          # the largest UDP payload over IPv4
MAX_EPOCH = 2 ** 31 - 1              # docs/WIRE_FORMAT.md: epoch 0 .. 2^31-1


class TransportError(ValueError):
    """A bad transport address or a claim that cannot be sent (names what is wrong)."""


@dataclass(frozen=True)
class UdpAddress:
    host: str
    port: int

    def __str__(self) -> str:
        return f"udp://{self.host}:{self.port}"


def parse_udp(url: str, what: str = "--send") -> UdpAddress:
    """``udp://HOST:PORT`` -> UdpAddress; anything else is a TransportError naming the option and the rule."""
    if not isinstance(url, str) or not url.startswith("udp://"):
        raise TransportError(f"{what}: {url!r} is not a udp://HOST:PORT address")
    parts = urlsplit(url)
    try:
        port = parts.port
    except ValueError:
        port = None
    if not parts.hostname or port is None or not 0 < port < 65536 or parts.path not in ("", "/"):
        raise TransportError(f"{what}: {url!r} needs a host and a port 1..65535 (udp://127.0.0.1:5005)")
    return UdpAddress(parts.hostname, port)


def new_epoch(clock=time.monotonic_ns, sleep=time.sleep) -> int:
    """A new epoch for this process start: floor(monotonic seconds) + 1, returned once the clock has reached it.

    Why wait: a process only sends claims after its epoch's second has begun, so any later start on this host
    (necessarily after that moment) gets floor(now) + 1 > that epoch. Strictly increasing across restarts without a
    state file; at most one second of start-up delay; whole seconds fit the wire's 31-bit epoch for 68 years of
    uptime. (After a host reboot the monotonic clock restarts, and so does ``serve`` with an empty memory.)"""
    epoch = clock() // 1_000_000_000 + 1
    if epoch > MAX_EPOCH:
        raise TransportError(f"the monotonic clock ({clock()} ns) is past the wire format's epoch range")
    deadline = epoch * 1_000_000_000
    for _ in range(10_000):                    # bounded; sleeps of at most 10 ms cover the one second
        remaining = deadline - clock()
        if remaining <= 0:
            return epoch
        sleep(min(remaining / 1e9, 0.01))
    raise TransportError("the monotonic clock did not reach the new epoch's second")


class ClaimStamper:
    """Gives each claim of one source its epoch, its sequence number (from 0) and its seal (the source's
    configured integrity and key, from the cell file). The sampling time ``t_ns`` is the adapter's, set when the
    frame was read."""

    def __init__(self, cfg, source_id: str, epoch: int, expected_kind: str | None = None):
        src = cfg.source(source_id)
        if src is None:
            known = ", ".join(s.id for s in cfg.sources)
            raise TransportError(f"--source {source_id!r} is not a source of cell {cfg.name!r} (known: {known})")
        if expected_kind is not None and src.kind != expected_kind:
            raise TransportError(f"source {source_id!r} has role {src.role!r} ({src.kind} claims); this adapter "
                                 f"produces {expected_kind} claims")
        if not 0 <= epoch <= MAX_EPOCH:
            raise TransportError(f"epoch {epoch} outside 0..{MAX_EPOCH}")
        self.source, self.epoch, self.seq = src, epoch, 0
        self.withdrawn = (f"source {src.id}: integrity 'none' withdraws corruption and masquerade detection"
                          if src.integrity == "none" else None)

    def stamp(self, claim: dict) -> dict:
        claim = dict(claim)
        # seq travels as a decimal string (docs/WIRE_FORMAT.md "64-bit integers")
        claim["source"], claim["epoch"], claim["seq"] = self.source.id, self.epoch, str(self.seq)
        self.seq += 1
        return wire.seal(claim, self.source.integrity, self.source.key)


def encode(claim: dict) -> bytes:
    """The datagram for one sealed claim; refuses NaN/inf (the wire has none) and oversize claims."""
    try:
        data = json.dumps(claim, sort_keys=True, separators=(",", ":"), ensure_ascii=True,
                          allow_nan=False).encode()
    except ValueError as exc:
        raise TransportError(f"claim of {claim.get('source')!r} is not valid wire JSON: {exc}") from None
    if len(data) > MAX_DATAGRAM_BYTES:
        raise TransportError(f"claim of {claim.get('source')!r} is {len(data)} bytes, over one UDP datagram "
                             f"({MAX_DATAGRAM_BYTES})")
    return data


class UdpSender:
    """One socket, one destination; ``send`` never blocks the adapter loop for long (a full socket buffer drops the
    datagram and counts it: the kernel reads the gap as loss, C3)."""

    def __init__(self, address: UdpAddress):
        self.address = address
        family = socket.AF_INET6 if ":" in address.host else socket.AF_INET
        self.sock = socket.socket(family, socket.SOCK_DGRAM)
        self.sock.setblocking(False)
        self.sent = self.dropped = 0

    def send_bytes(self, data: bytes) -> bool:
        try:
            self.sock.sendto(data, (self.address.host, self.address.port))
        except (BlockingIOError, ConnectionRefusedError, OSError):
            self.dropped += 1
            return False
        self.sent += 1
        return True

    def send(self, claim: dict) -> bool:
        return self.send_bytes(encode(claim))

    def close(self) -> None:
        self.sock.close()
