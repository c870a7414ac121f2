"""The ``[serve]`` section of a cell file: how the live arbiter is wired (docs/SERVE.md).

The kernel's parser (kernel/config.py) never sees this section: ``split_cell`` removes it before the kernel config is
built, so the kernel's configuration hash covers exactly what the kernel judges. This parser is as strict as the
kernel's: an unknown key is refused, every value is checked, and every refusal is a ``ConfigError`` naming the key
and the rule.
"""
from __future__ import annotations

import copy
import hashlib
import json
import math
import tomllib
from dataclasses import dataclass, field
from typing import Any, Mapping

from kernel import CellConfig, ConfigError

MS = 1_000_000
UDP_MAX_PAYLOAD = 65_507
DEFAULT_PORT = 47_100


@dataclass(frozen=True)
class Address:
    host: str
    port: int

    def __str__(self) -> str:
        return f"{self.host}:{self.port}"

    def pair(self) -> tuple[str, int]:
        return (self.host, self.port)


@dataclass(frozen=True)
class IngestBudget:
    """Ingest never starves the decide loop (DESIGN §8): rate limits per source and per sender, a time budget per
    cycle, and a bounded socket buffer whose overflow the operating system counts."""

    rate_hz: float = 200.0              # per source, token bucket refill
    burst: int = 20                     # per source, bucket size
    per_source: tuple[tuple[str, float], ...] = ()
    peer_rate_hz: float = 4000.0        # per sending address, before a datagram is parsed
    peer_burst: int = 400
    max_ingest_fraction: float = 0.6    # share of each cycle that ingest may use before the decide
    socket_buffer_bytes: int = 1 << 20
    max_queue_ns: int = 50_000_000      # a datagram that waited longer in the socket buffer is dropped unread

    def rate_of(self, source: str) -> float:
        return dict(self.per_source).get(source, self.rate_hz)


@dataclass(frozen=True)
class ResetInput:
    source: str
    key: bytes


@dataclass(frozen=True)
class Heartbeat:
    send_to: tuple[Address, ...]
    key: bytes
    head_period_ns: int


@dataclass(frozen=True)
class LogPolicy:
    dir: str
    commit_ns: int
    max_lag_ns: int
    rotate_bytes: int
    queue_records: int


@dataclass(frozen=True)
class OpcUa:
    endpoint: str
    certificate: str
    private_key: str
    trusted_clients: tuple[str, ...]


@dataclass(frozen=True)
class RtlsIngress:
    """``[serve.rtls.<source>]``: how ``safeconfirm rtls-bridge`` reaches the RTLS's OPC UA server for one ``rtls``
    source (DESIGN §8). File names are relative to the cell file's folder. Every value can be overridden by the
    bridge's command line; the bound checks below apply to the values finally used."""

    source: str
    endpoint: str | None = None
    namespace: str = "urn:safeconfirm:rtls"
    folder: str | None = "tags"          # browse this folder's variables, one per tag ...
    nodes: tuple[tuple[str, str], ...] = ()   # ... or these node ids, tag -> "ns=N;s=..." / "nsu=URI;s=..."
    security: str = "sign_encrypt"       # or "none": a withdrawn guarantee, with insecure_reason
    insecure_reason: str = ""
    certificate: str | None = None       # the bridge's certificate (DER)
    private_key: str | None = None       # the bridge's private key (PEM)
    server_certificate: str | None = None   # the server's certificate (DER), pinned
    latency_ms: int | None = None        # worst-case latency: sampling + publishing + transport (required somewhere)
    publishing_ms: float = 20.0
    keepalive_count: int = 3
    rate_hz: float = 20.0
    dispersion_m: float = 0.20
    to_cell: tuple[float, float, float] = (0.0, 0.0, 0.0)    # yaw_deg, tx, ty: RTLS frame -> cell frame


@dataclass(frozen=True)
class ServeConfig:
    listen: Address
    max_datagram_bytes: int
    decide_on: str                       # "cycle" or "claim" (also decide right after accepted claims)
    masquerade_withdrawn: tuple[str, ...]
    ingest: IngestBudget
    reset: ResetInput | None
    heartbeat: Heartbeat | None
    log: LogPolicy
    opcua: OpcUa | None
    realtime_priority: int | None = None   # SCHED_FIFO priority for the arbiter's process; None: normal scheduling
    rtls: tuple[RtlsIngress, ...] = ()     # [serve.rtls.<source>]: the RTLS bridges' OPC UA settings
    raw: Mapping[str, Any] = field(repr=False, compare=False, default_factory=dict)

    @property
    def hash(self) -> str:
        """SHA-256 of the canonical JSON of the [serve] section as given (keys included, like the kernel's hash)."""
        return hashlib.sha256(_canonical(self.raw)).hexdigest()


def _canonical(value: Any) -> bytes:
    return json.dumps(value, sort_keys=True, separators=(",", ":"), ensure_ascii=True, default=str).encode()


# --- reading --------------------------------------------------------------------------------------------------------
def split_cell(data: Mapping[str, Any]) -> tuple[dict, dict]:
    """The kernel's part of a cell file and its [serve] section (empty when absent)."""
    if not isinstance(data, Mapping):
        raise ConfigError("<root>", "configuration must be a table")
    kernel_part = {k: v for k, v in data.items() if k != "serve"}
    return kernel_part, data.get("serve", {})


def load_cell(text: str) -> tuple[CellConfig, ServeConfig]:
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError("<toml>", f"not valid TOML: {exc}") from None
    kernel_part, serve_part = split_cell(data)
    cfg = CellConfig.from_dict(kernel_part)
    return cfg, parse_serve(serve_part, cfg)


def _table(data: Any, key: str, allowed: set[str]) -> Mapping[str, Any]:
    if not isinstance(data, Mapping):
        raise ConfigError(key, "must be a table")
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise ConfigError(f"{key}.{unknown[0]}", f"unknown key (allowed: {', '.join(sorted(allowed))})")
    return data


def _get(data: Mapping, key: str, path: str, kind, default=..., check=None, rule=""):
    if key not in data:
        if default is ...:
            raise ConfigError(f"{path}.{key}", "is required")
        return default
    value = data[key]
    ok = isinstance(value, kind) and not (isinstance(value, bool) and kind is not bool)
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        value, ok = float(value), True
    if not ok:
        raise ConfigError(f"{path}.{key}", f"must be {getattr(kind, '__name__', kind)}")
    if isinstance(value, float) and not math.isfinite(value):
        raise ConfigError(f"{path}.{key}", "must be finite")
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) > 2 ** 53:
        raise ConfigError(f"{path}.{key}", "must be at most 2**53 in magnitude")
    if check is not None and not check(value):
        raise ConfigError(f"{path}.{key}", rule)
    return value


def _ms(data, key, path, default, upper=3_600_000) -> int:
    # No 0 = disabled (DESIGN §3): every time here is > 0.
    return _get(data, key, path, int, default, lambda v: 0 < v <= upper,
                f"must be 1..{upper} ms (0 never means disabled)") * MS


def _address(value: Any, path: str, any_port: bool = False) -> Address:
    if not isinstance(value, str) or value.count(":") != 1:
        raise ConfigError(path, "must be 'HOST:PORT' (an IPv4 address or a host name, and a port)")
    host, port_text = value.rsplit(":", 1)
    low = 0 if any_port else 1
    if not host or len(host) > 253 or not port_text.isdigit() or not low <= int(port_text) < 65536:
        raise ConfigError(path, f"must be 'HOST:PORT' with a port {low}..65535"
                          + (" (0: any free port, printed at start)" if any_port else ""))
    return Address(host, int(port_text))


def _key(data: Mapping, path: str) -> bytes:
    text = _get(data, "key_hex", path, str, check=lambda v: len(v) >= 32 and len(v) % 2 == 0
                and all(c in "0123456789abcdefABCDEF" for c in v), rule="must be >= 32 hex digits, even count")
    return bytes.fromhex(text)


def parse_serve(data: Any, cfg: CellConfig) -> ServeConfig:
    d = _table(data, "serve", {"listen", "max_datagram_bytes", "decide_on", "masquerade_withdrawn", "ingest",
                               "reset", "heartbeat", "log", "opcua", "realtime_priority", "rtls"})
    listen = _address(d.get("listen", f"127.0.0.1:{DEFAULT_PORT}"), "serve.listen", any_port=True)
    default_size = min(UDP_MAX_PAYLOAD, cfg.limits.max_claim_bytes + 1024)
    max_bytes = _get(d, "max_datagram_bytes", "serve", int, default_size, lambda v: 256 <= v <= UDP_MAX_PAYLOAD,
                     f"must be 256..{UDP_MAX_PAYLOAD} bytes (one claim per UDP datagram)")
    decide_on = _get(d, "decide_on", "serve", str, "cycle", lambda v: v in ("cycle", "claim"),
                     "must be 'cycle' or 'claim'")
    withdrawn = _get(d, "masquerade_withdrawn", "serve", list, [])
    for i, sid in enumerate(withdrawn):
        if not isinstance(sid, str) or cfg.source(sid) is None:
            raise ConfigError(f"serve.masquerade_withdrawn[{i}]", "must name a configured source")
    check_socket_integrity(cfg, tuple(withdrawn))
    ingest = _ingest(d.get("ingest", {}), cfg)
    reset = None
    if "reset" in d:
        r = _table(d["reset"], "serve.reset", {"source", "key_hex"})
        sid = _get(r, "source", "serve.reset", str, check=lambda v: 0 < len(v) <= 64, rule="1..64 characters")
        if cfg.source(sid) is not None:
            raise ConfigError("serve.reset.source", "must not be a claim source's id (the reset has its own key)")
        reset = ResetInput(sid, _key(r, "serve.reset"))
    heartbeat = None
    if "heartbeat" in d:
        h = _table(d["heartbeat"], "serve.heartbeat", {"send_to", "key_hex", "head_period_ms"})
        targets = _get(h, "send_to", "serve.heartbeat", list, check=lambda v: 0 < len(v) <= 8,
                       rule="must list 1..8 'HOST:PORT' addresses")
        heartbeat = Heartbeat(tuple(_address(t, f"serve.heartbeat.send_to[{i}]") for i, t in enumerate(targets)),
                              _key(h, "serve.heartbeat"), _ms(h, "head_period_ms", "serve.heartbeat", 1000))
    lg = _table(d.get("log", {}), "serve.log", {"dir", "commit_ms", "max_lag_ms", "rotate_bytes", "queue_records"})
    commit = _ms(lg, "commit_ms", "serve.log", 100, 10_000)
    max_lag = _ms(lg, "max_lag_ms", "serve.log", 500, 60_000)
    if max_lag < commit:
        raise ConfigError("serve.log.max_lag_ms", "must be >= serve.log.commit_ms")
    log = LogPolicy(_get(lg, "dir", "serve.log", str, "serve-log", lambda v: 0 < len(v) <= 4096, "1..4096 chars"),
                    commit, max_lag,
                    _get(lg, "rotate_bytes", "serve.log", int, 64 << 20, lambda v: 1 << 16 <= v <= 1 << 40,
                         "must be 65536..2**40 bytes"),
                    _get(lg, "queue_records", "serve.log", int, 200_000, lambda v: 1000 <= v <= 10_000_000,
                         "must be 1000..10000000"))
    opcua = None
    if "opcua" in d:
        o = _table(d["opcua"], "serve.opcua", {"endpoint", "certificate", "private_key", "trusted_clients"})
        endpoint = _get(o, "endpoint", "serve.opcua", str, check=lambda v: v.startswith("opc.tcp://"),
                        rule="must start with opc.tcp://")
        trusted = _get(o, "trusted_clients", "serve.opcua", list, check=lambda v: 0 < len(v) <= 64,
                       rule="must list 1..64 client certificate files (inputs need a trusted certificate)")
        if not all(isinstance(t, str) and t for t in trusted):
            raise ConfigError("serve.opcua.trusted_clients", "must list file names")
        opcua = OpcUa(endpoint, _get(o, "certificate", "serve.opcua", str), _get(o, "private_key", "serve.opcua", str),
                      tuple(trusted))
    rt = _get(d, "realtime_priority", "serve", int, None, lambda v: 1 <= v <= 50,
              "must be 1..50 (SCHED_FIFO; leave it out for normal scheduling)")
    rtls = _rtls_ingresses(d.get("rtls", {}), cfg)
    return ServeConfig(listen, max_bytes, decide_on, tuple(withdrawn), ingest, reset, heartbeat, log, opcua, rt,
                       rtls=rtls, raw=json.loads(json.dumps(dict(d), default=str)))


RTLS_KEYS = {"endpoint", "namespace", "folder", "nodes", "security", "insecure_reason", "certificate", "private_key",
             "server_certificate", "latency_ms", "publishing_ms", "keepalive_count", "rate_hz", "dispersion_m",
             "to_cell"}


def _rtls_ingresses(data: Any, cfg: CellConfig) -> tuple[RtlsIngress, ...]:
    if not isinstance(data, Mapping):
        raise ConfigError("serve.rtls", "must be a table of [serve.rtls.<source>] tables")
    out = []
    for sid in sorted(data):
        path = f"serve.rtls.{sid}"
        src = cfg.source(sid)
        if src is None or src.kind != "tags":
            raise ConfigError(path, "must name a configured source with role 'rtls'")
        out.append(parse_rtls_ingress(_table(data[sid], path, RTLS_KEYS), sid, path, src.ttl_ns))
    return tuple(out)


def parse_rtls_ingress(r: Mapping[str, Any], sid: str, path: str, ttl_ns: int) -> RtlsIngress:
    """One bridge's settings, checked: the cell's table, or the cell's table with the command line's overrides
    merged in (the same rules either way)."""
    text = lambda v: isinstance(v, str) and 0 < len(v) <= 4096     # noqa: E731
    endpoint = _get(r, "endpoint", path, str, None, lambda v: v.startswith("opc.tcp://") and len(v) <= 4096,
                    "must start with opc.tcp://")
    namespace = _get(r, "namespace", path, str, "urn:safeconfirm:rtls", text, "1..4096 characters")
    nodes_table = r.get("nodes")
    if nodes_table is not None:
        if "folder" in r:
            raise ConfigError(f"{path}.nodes", "give either folder (browse its variables) or nodes, not both")
        nodes_table = _table(nodes_table, f"{path}.nodes", set(nodes_table) if isinstance(nodes_table, Mapping)
                             else set())
        if not 0 < len(nodes_table) <= 256:
            raise ConfigError(f"{path}.nodes", "must map 1..256 tag ids to OPC UA node ids")
        for tag, node in nodes_table.items():
            if not (isinstance(node, str) and node.split(";", 1)[0].startswith(("ns=", "nsu=", "i=", "s="))):
                raise ConfigError(f"{path}.nodes.{tag}", "must be an OPC UA node id ('ns=2;s=...' or "
                                  "'nsu=URI;s=...')")
        folder = None
    else:
        folder = _get(r, "folder", path, str, "tags", text, "1..4096 characters")
    security = _get(r, "security", path, str, "sign_encrypt", lambda v: v in ("sign_encrypt", "none"),
                    "must be 'sign_encrypt' (Basic256Sha256) or 'none' (a withdrawn guarantee)")
    reason = _get(r, "insecure_reason", path, str, "", lambda v: len(v) <= 500, "at most 500 characters")
    if security == "none" and not reason.strip():
        raise ConfigError(f"{path}.insecure_reason", "security = 'none' withdraws masquerade and corruption "
                          "detection of the tag readings: say why (shown as a withdrawn guarantee)")
    files = {k: _get(r, k, path, str, None, text, "must be a file name")
             for k in ("certificate", "private_key", "server_certificate")}
    latency = _get(r, "latency_ms", path, int, None, lambda v: 0 < v <= 10_000,
                   "must be 1..10000 ms (0 never means 'no latency')")
    publishing = _get(r, "publishing_ms", path, float, 20.0, lambda v: 1.0 <= v <= 10_000, "must be 1..10000 ms")
    keepalive = _get(r, "keepalive_count", path, int, 3, lambda v: 1 <= v <= 1000, "must be 1..1000")
    rate = _get(r, "rate_hz", path, float, 20.0, lambda v: 0.1 <= v <= 1000, "must be 0.1..1000 Hz")
    dispersion = _get(r, "dispersion_m", path, float, 0.20, lambda v: 0 < v <= 100, "must be > 0 and <= 100 m")
    to_cell = _get(r, "to_cell", path, list, [0.0, 0.0, 0.0], lambda v: len(v) == 3 and all(
        isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in v),
        "must be [yaw_deg, tx, ty] (finite numbers)")
    if latency is not None:
        # a parked tag is confirmed only by keep-alives: that bound must fit in the source's TTL (H2)
        confirm_ns = int(publishing * keepalive * MS) + latency * MS
        if confirm_ns >= ttl_ns:
            raise ConfigError(f"{path}.keepalive_count", f"a parked tag is confirmed every {confirm_ns / MS:.0f} ms "
                              f"(keepalive_count x publishing_ms + latency_ms), not within the source's TTL "
                              f"{ttl_ns / MS:.0f} ms")
        if publishing * MS > latency * MS:
            raise ConfigError(f"{path}.latency_ms", "must cover at least one publishing interval (publishing_ms)")
    return RtlsIngress(sid, endpoint, namespace, folder,
                       tuple(sorted(nodes_table.items())) if nodes_table is not None else (), security, reason,
                       files["certificate"], files["private_key"], files["server_certificate"], latency, publishing,
                       keepalive, rate, dispersion, tuple(float(x) for x in to_cell))


def _ingest(data: Any, cfg: CellConfig) -> IngestBudget:
    g = _table(data, "serve.ingest", {"rate_hz", "burst", "per_source", "peer_rate_hz", "peer_burst",
                                     "max_ingest_fraction", "socket_buffer_bytes", "max_queue_ms"})
    positive = (lambda v: 0 < v <= 1e6, "must be > 0 and <= 1e6 (0 never means unlimited)")
    per = _table(g.get("per_source", {}), "serve.ingest.per_source", {s.id for s in cfg.sources})
    return IngestBudget(
        _get(g, "rate_hz", "serve.ingest", float, 200.0, *positive),
        _get(g, "burst", "serve.ingest", int, 20, lambda v: 1 <= v <= 100_000, "must be 1..100000"),
        tuple(sorted((k, _get(per, k, "serve.ingest.per_source", float, check=positive[0], rule=positive[1]))
                     for k in per)),
        _get(g, "peer_rate_hz", "serve.ingest", float, 4000.0, *positive),
        _get(g, "peer_burst", "serve.ingest", int, 400, lambda v: 1 <= v <= 1_000_000, "must be 1..1000000"),
        _get(g, "max_ingest_fraction", "serve.ingest", float, 0.6, lambda v: 0.05 <= v <= 0.9,
             "must be 0.05..0.9 (the rest of each cycle belongs to the decide)"),
        _get(g, "socket_buffer_bytes", "serve.ingest", int, 1 << 20, lambda v: 1 << 14 <= v <= 1 << 28,
             "must be 16384..2**28"),
        _ms(g, "max_queue_ms", "serve.ingest", 50, 10_000))


def check_socket_integrity(cfg: CellConfig, withdrawn: tuple[str, ...]) -> None:
    """DESIGN §3: over a socket every source must use hmac; crc32 detects corruption, not masquerade, and a forged
    'clear' is the most relaxing claim there is. A cell keeps crc32/none for a socket source only by withdrawing
    masquerade detection for it explicitly in serve.masquerade_withdrawn (shown as a withdrawn guarantee)."""
    for i, s in enumerate(cfg.sources):
        # the kernel's own per-source withdrawal (sources[].masquerade_withdrawn_reason), where it has one, counts
        if s.integrity != "hmac" and s.id not in withdrawn and not getattr(s, "masquerade_withdrawn_reason", ""):
            raise ConfigError(f"sources[{i}].integrity", f"source {s.id!r} arrives over a UDP socket and must use "
                              "'hmac' (C3 masquerade), or be listed in serve.masquerade_withdrawn")


def withdrawn_guarantees(cfg: CellConfig, serve: ServeConfig) -> list[str]:
    out = list(cfg.withdrawn_guarantees())
    out += [f"source {sid}: masquerade detection withdrawn over the UDP socket (serve.masquerade_withdrawn)"
            for sid in serve.masquerade_withdrawn]
    if serve.reset is None:
        out.append("no reset input is configured: the arbiter stays in INTERLOCK")
    out += [f"source {r.source}: OPC UA session without security: masquerade and corruption of tag readings are "
            f"not detected (serve.rtls.{r.source}.security = 'none': {r.insecure_reason})"
            for r in serve.rtls if r.security == "none"]
    return out


# --- keys never leave the configuration (C4, issue 11 item 7) ---------------------------------------------------------
def fingerprint(key_text: str) -> str:
    try:
        material = bytes.fromhex(key_text)
    except (ValueError, TypeError):
        material = str(key_text).encode("utf-8", "replace")
    return hashlib.sha256(material).hexdigest()


def redact(value: Any) -> Any:
    """A copy with every ``key_hex`` replaced by ``key_sha256`` (its SHA-256 fingerprint)."""
    if isinstance(value, Mapping):
        out = {}
        for k, v in value.items():
            if k == "key_hex":
                out["key_sha256"] = fingerprint(v)
            else:
                out[k] = redact(v)
        return out
    if isinstance(value, list):
        return [redact(v) for v in value]
    return copy.copy(value)
