"""RTLS over OPC UA (seed 001 §3.1, §3.4: a Raspberry Pi reads the UWB tags and serves their positions over OPC UA):
``safeconfirm sim-rtls`` plays a scenario's tags as that server, ``safeconfirm rtls-bridge`` is the RTLS ingress.

Address space (``sim-rtls``; an integrator points the bridge at the real server's equivalent folder): namespace
``urn:safeconfirm:rtls``, folder ``ns=N;s=tags``, one variable per tag ``ns=N;s=tag/<id>`` holding a Double array
``[x, y]`` in the RTLS frame (metres); an empty array while the tag has no position. One variable per tag, both
coordinates in one value, so a reading never tears between x and y.

The bridge (its own process, on the same host as ``serve``: DESIGN §8 allows OPC UA in separate processes; it stamps
with the same monotonic host clock and sends sealed ``tags`` claims over UDP like every adapter):

- **One clock, never the remote one.** Each publish response (data change or keep-alive) that passes the checks
  below *confirms* every tag's newest value as of its arrival minus the source's configured worst-case latency
  (``--latency-ms``, which must cover the server's sampling interval, its publishing interval and the transport).
  The server's clock is never used to stamp; it is only used, relatively, to refuse late messages (below).
- **Every tag's newest reading, at a fixed rate** (``--rate-hz``): one claim holds all tags, each with its newest
  value; a parked tag stays in it (the keep-alives confirm it), one tag's change never erases another. A claim is
  sent only when a confirmation newer than the last claim exists (sampling times strictly increase).
- **The bound is enforced.** Monitored items with queue size 1 (the server keeps only the newest value; a revised
  queue size other than 1 is refused); the publish sequence is checked (a data message must carry the next sequence
  number, a keep-alive the one after the last data message: a gap means a lost change); the gap between publish
  responses must stay below keep-alive count x publishing interval + latency (a stall); a message that arrives later
  than the latency bound relative to the fastest message of the last 10 s (arrival minus the server's PublishTime,
  against its windowed minimum: the clocks' slow drift is not delay) is refused: that is the burst of queued old values after a stall. Any of these drops every
  reading (no claims: the kernel's TTL withdraws the exception, H2) until a fresh Read of all tags, whose round trip
  must itself fit the latency bound, re-synchronises the bridge.
- **Security.** SignAndEncrypt (Basic256Sha256) with the bridge's certificate and key and the server's certificate
  pinned (``--server-cert``). A server without security only with ``--insecure``, printed at start and in every
  claim's ``meta.adapter`` as a withdrawn guarantee (masquerade and corruption of tag readings undetected).
"""
from __future__ import annotations

import asyncio
import math
import sys
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

NAMESPACE = "urn:safeconfirm:rtls"
FOLDER = "tags"
WITHDRAWN_INSECURE = ("rtls OPC UA session without security: masquerade and corruption of tag readings are not "
                      "detected (--insecure)")
now_ns = time.monotonic_ns


# --- certificates ----------------------------------------------------------------------------------------------------
async def ensure_certificate(directory: Path, name: str, uri: str, server: bool) -> tuple[Path, Path]:
    """A self-signed certificate (DER) and key (PEM) in ``directory`` (made if absent) for a test or a first set-up."""
    from asyncua.crypto.cert_gen import setup_self_signed_certificate
    from cryptography.x509.oid import ExtendedKeyUsageOID
    directory.mkdir(parents=True, exist_ok=True)
    cert, key = directory / f"{name}.der", directory / f"{name}.pem"
    use = [ExtendedKeyUsageOID.SERVER_AUTH if server else ExtendedKeyUsageOID.CLIENT_AUTH]
    await setup_self_signed_certificate(key, cert, uri, "localhost", use, {"commonName": name})
    return cert, key


SERVER_URI = "urn:safeconfirm:sim-rtls"
CLIENT_URI = "urn:safeconfirm:rtls-bridge"


# --- the simulated RTLS server (seed 001's Raspberry Pi) ------------------------------------------------------------
def scenario_tag_timeline(scenario) -> tuple[list[tuple[int, str, list[float]]], list[str], dict]:
    """(t_ms, tag, [x, y] or [] when the tag is gone) in time order, every tag id, and the RTLS -> cell transform."""
    from workcell import scenario as scenario_mod
    from workcell.record import tag_readings
    scen = scenario_mod.load(scenario)
    readings, transform = tag_readings(scen)
    tags = sorted({b.tag for b in scen.world.bodies if b.tag})
    events = [(r["t_ms"], r["tag"], [r["x"], r["y"]]) for r in readings]
    for b in scen.world.bodies:
        if b.tag and b.leave_ms is not None:
            events.append((int(b.leave_ms), b.tag, []))
    events.sort(key=lambda e: e[0])
    return events, tags, transform


async def serve_tags(endpoint: str, events, tags, *, cert: Path | None, key: Path | None, insecure: bool,
                     rate: str = "native", hold_s: float = 3600.0, ready=None, start_ns=None) -> None:
    """Serve ``tags`` and play ``events`` at their times, then keep serving the last values for ``hold_s``."""
    from asyncua import Server, ua
    server = Server()
    await server.init()
    server.set_endpoint(endpoint)
    server.set_server_name("safeconfirm sim-rtls")
    await server.set_application_uri(SERVER_URI)
    if insecure:
        server.set_security_policy([ua.SecurityPolicyType.NoSecurity])
    else:
        server.set_security_policy([ua.SecurityPolicyType.Basic256Sha256_SignAndEncrypt])
        await server.load_certificate(str(cert))
        await server.load_private_key(str(key))
    idx = await server.register_namespace(NAMESPACE)
    folder = await server.nodes.objects.add_folder(ua.NodeId(FOLDER, idx), "Tags")
    nodes = {}
    for tag in tags:
        nodes[tag] = await folder.add_variable(ua.NodeId(f"tag/{tag}", idx), tag,
                                               ua.Variant([], ua.VariantType.Double))
    async with server:
        if ready:
            ready()
        if start_ns == "stdin":            # a launcher sends scenario time 0 once every process is ready
            line = await asyncio.get_running_loop().run_in_executor(None, sys.stdin.readline)
            if not line.strip().isdigit():
                raise ValueError(f"--start-at stdin: expected a monotonic time in ns, got {line.strip()[:40]!r}")
            start_ns = int(line)
        start = time.monotonic() if start_ns is None else start_ns / 1e9     # monotonic_ns and monotonic: one clock
        for t_ms, tag, value in events:
            if rate == "native":
                delay = start + t_ms / 1000 - time.monotonic()
                if delay > 0:
                    await asyncio.sleep(delay)
            await nodes[tag].write_value(ua.Variant([float(v) for v in value], ua.VariantType.Double))
        await asyncio.sleep(hold_s)


# --- the bridge ------------------------------------------------------------------------------------------------------
@dataclass
class BridgeSettings:
    latency_ns: int                     # the source's worst-case latency: sampling + publishing + transport
    publishing_ms: float = 20.0
    keepalive_count: int = 3
    rate_hz: float = 20.0
    dispersion_m: float = 0.20          # seed 001 Table 3, 850 kbit/s, worst of positions A-C
    yaw_rad: float = 0.0
    tx: float = 0.0
    ty: float = 0.0
    insecure: bool = False

    def check(self, ttl_ns: int) -> None:
        if self.latency_ns <= 0:
            raise ValueError("--latency-ms must be > 0 (0 never means 'no latency')")
        if not (self.publishing_ms > 0 and self.keepalive_count >= 1 and self.rate_hz > 0 and self.dispersion_m > 0):
            raise ValueError("publishing interval, keep-alive count, rate and dispersion must be > 0")
        confirm_ns = int(self.publishing_ms * self.keepalive_count * 1e6) + self.latency_ns
        if confirm_ns >= ttl_ns:
            raise ValueError(f"a parked tag is confirmed every {confirm_ns / 1e6:.0f} ms (keep-alive x publishing "
                             f"interval + latency), not within the source's TTL {ttl_ns / 1e6:.0f} ms")


@dataclass
class BridgeState:
    """The tags' newest values and what confirms them. Pure bookkeeping: no I/O, no clock (times are arguments)."""

    settings: BridgeSettings
    interval_ns: int = 0                              # revised publishing interval
    keepalive_count: int = 1                          # revised
    values: dict = field(default_factory=dict)        # tag -> (x, y) RTLS frame
    synced: bool = False
    confirmed_ns: int | None = None                   # newest confirmation: arrival - latency
    last_arrival: int | None = None
    next_seq: int | None = None                       # the sequence number the next data message must carry
    offsets: deque = field(default_factory=lambda: deque(maxlen=4096))   # (arrival, arrival - PublishTime)
    losses: dict = field(default_factory=dict)        # reason -> count
    OFFSET_WINDOW_NS = 10_000_000_000                 # the baseline is the fastest message of the last 10 s

    def lose(self, reason: str) -> None:
        """Any doubt drops every reading until a fresh read re-synchronises (never 'keep the old ones')."""
        self.losses[reason] = self.losses.get(reason, 0) + 1
        self.synced, self.values, self.confirmed_ns = False, {}, None

    def stall_bound_ns(self) -> int:
        return self.interval_ns * self.keepalive_count + self.settings.latency_ns

    def check_stall(self, now: int) -> None:
        if self.synced and self.last_arrival is not None and now - self.last_arrival > self.stall_bound_ns():
            self.lose("stall")

    def resync(self, values: dict, sent_ns: int, arrival: int) -> bool:
        """A Read of every tag: accepted only if its round trip fits the latency bound."""
        if arrival - sent_ns > self.settings.latency_ns:
            self.losses["slow_read"] = self.losses.get("slow_read", 0) + 1
            return False
        self.values, self.synced = dict(values), True
        self.confirmed_ns, self.last_arrival = arrival - self.settings.latency_ns, arrival
        return True

    def publish_response(self, arrival: int, seq: int, publish_time_ns: int | None, changes: dict | None,
                         status_change: bool = False) -> None:
        """One publish response: ``changes`` is {tag: (x, y) or None} for a data message, None for a keep-alive."""
        self.check_stall(arrival)
        late = False
        if publish_time_ns is not None:
            # relative use of the server's clock only: how much later than the fastest recent message did this one
            # arrive? A window (not the all-time minimum) so that the two clocks' slow drift is not read as delay.
            offset = arrival - publish_time_ns
            while self.offsets and self.offsets[0][0] < arrival - self.OFFSET_WINDOW_NS:
                self.offsets.popleft()
            self.offsets.append((arrival, offset))
            late = offset - min(o for _, o in self.offsets) > self.settings.latency_ns
        expected = self.next_seq
        if changes is not None:
            self.next_seq = seq + 1
        else:
            self.next_seq = seq if self.next_seq is None else self.next_seq
        self.last_arrival = arrival
        if status_change:
            self.lose("status_change")
            return
        if late:
            self.lose("late_message")
            return
        if expected is not None and seq != expected:
            self.lose("sequence_gap")
            return
        if not self.synced:
            return                                     # waiting for the resync read
        if changes:
            for tag, xy in changes.items():
                if xy is None:
                    self.values.pop(tag, None)
                else:
                    self.values[tag] = xy
        self.confirmed_ns = arrival - self.settings.latency_ns

    def readings(self, to_cell, grid) -> list[tuple[str, float, float, float]]:
        out = []
        for tag in sorted(self.values):
            x, y = to_cell.apply(*self.values[tag])
            if grid.cell_index(x, y) is None:
                continue                               # outside the cell floor: not ours to report
            out.append((tag, x, y, self.settings.dispersion_m))
        return out


def _xy(value) -> tuple[float, float] | None:
    """A tag variable's value -> (x, y), or None (no position, or anything malformed)."""
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        return None
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value):
        return None
    return (float(value[0]), float(value[1]))


async def _resolve_node_id(client, text: str) -> str:
    """'nsu=URI;s=...' -> 'ns=<the server's index of URI>;s=...' (indices are the server's, URIs are stable)."""
    if text.startswith("nsu="):
        uri, _, rest = text[4:].partition(";")
        return f"ns={await client.get_namespace_index(uri)};{rest}"
    return text


def _utc_ns(dt) -> int | None:
    try:
        return int(dt.timestamp() * 1e9) if dt is not None else None
    except (AttributeError, OverflowError, ValueError, OSError):
        return None


class Bridge:
    def __init__(self, cfg, source_id: str, endpoint: str, send, settings: BridgeSettings, *,
                 cert: Path | None = None, key: Path | None = None, server_cert: Path | None = None,
                 epoch: int | None = None, log=None, namespace: str = NAMESPACE, folder: str | None = FOLDER,
                 node_ids: tuple[tuple[str, str], ...] = ()):
        from perception_adapters.rtls import RtlsToCell
        from workcell.adapters_live.transport import ClaimStamper, UdpSender, new_epoch
        src = cfg.source(source_id)
        if src is None or src.kind != "tags":
            raise ValueError(f"--source {source_id!r} must be an rtls (tags) source of the cell")
        settings.check(src.ttl_ns)
        if not settings.insecure and not (cert and key and server_cert):
            raise ValueError("SignAndEncrypt needs the bridge's certificate and key and the server's certificate "
                             "(serve.rtls.<source> certificate, private_key, server_certificate; or --cert, --key "
                             "and --server-cert, or --cert-dir; or --insecure, a withdrawn guarantee)")
        self.cfg, self.endpoint, self.settings = cfg, endpoint, settings
        self.namespace, self.folder, self.node_ids = namespace, folder, tuple(node_ids)
        self.cert, self.key, self.server_cert = cert, key, server_cert
        self.to_cell = RtlsToCell(settings.yaw_rad, settings.tx, settings.ty)
        self.sender = UdpSender(send)
        self.stamper = ClaimStamper(cfg, source_id, new_epoch() if epoch is None else epoch, "tags")
        self.state = BridgeState(settings)
        self.log = log or (lambda text: None)
        self.handles: dict[int, str] = {}
        self.nodes: dict[str, object] = {}
        self.last_claim_t: int | None = None
        self.claims_sent = 0
        self.adapter_name = "rtls-opcua" + ("/insecure" if settings.insecure else "/sign-encrypt")

    # -- connection -----------------------------------------------------------------------------------------------
    async def _connect(self):
        from asyncua import Client, ua
        from asyncua.crypto.security_policies import SecurityPolicyBasic256Sha256
        client = Client(self.endpoint, timeout=2)
        client.application_uri = CLIENT_URI
        client.session_timeout = 10_000
        if not self.settings.insecure:
            await client.set_security(SecurityPolicyBasic256Sha256, str(self.cert), str(self.key),
                                      server_certificate=str(self.server_cert),
                                      mode=ua.MessageSecurityMode.SignAndEncrypt)
        await client.connect()
        return client

    async def _subscribe(self, client) -> None:
        from asyncua import ua
        from asyncua.common.subscription import Subscription
        if self.node_ids:                    # configured node ids, one per tag
            self.nodes = {tag: client.get_node(await _resolve_node_id(client, text)) for tag, text in self.node_ids}
        else:                                # every variable of the configured folder is a tag
            idx = await client.get_namespace_index(self.namespace)
            folder = client.get_node(ua.NodeId(self.folder, idx))
            children = await folder.get_children()
            self.nodes = {(await n.read_browse_name()).Name: n for n in children}
        if not self.nodes:
            raise ValueError(f"{self.endpoint}: the folder {self.folder!r} has no tag variables")
        bridge = self

        class Watched(Subscription):
            async def publish_callback(self, publish_result):      # every response, keep-alives included
                bridge._on_publish(now_ns(), publish_result)

        params = ua.CreateSubscriptionParameters(RequestedPublishingInterval=self.settings.publishing_ms,
                                                 RequestedLifetimeCount=10_000,
                                                 RequestedMaxKeepAliveCount=self.settings.keepalive_count,
                                                 MaxNotificationsPerPublish=0, PublishingEnabled=True, Priority=0)
        sub = Watched(client.uaclient.session, params, None)
        result = await sub.init()
        self.state.interval_ns = int(result.RevisedPublishingInterval * 1e6)
        self.state.keepalive_count = int(result.RevisedMaxKeepAliveCount)
        bound = self.state.stall_bound_ns()
        if bound >= self.stamper.source.ttl_ns:
            raise ValueError(f"the server revised the subscription to {result.RevisedPublishingInterval} ms x "
                             f"{result.RevisedMaxKeepAliveCount}: parked tags could not stay fresh within the TTL")
        requests = []
        for tag, node in self.nodes.items():
            req = sub._make_monitored_item_request(node, ua.AttributeIds.Value, None, 1, ua.MonitoringMode.Reporting,
                                                   self.settings.publishing_ms)
            self.handles[req.RequestedParameters.ClientHandle] = tag
            requests.append(req)
        mp = ua.CreateMonitoredItemsParameters(SubscriptionId=sub.subscription_id, ItemsToCreate=requests,
                                               TimestampsToReturn=ua.TimestampsToReturn.Both)
        results = await sub.server.create_monitored_items(mp)
        for tag_req, res in zip(requests, results):
            if not res.StatusCode.is_good():
                raise ValueError(f"monitoring tag {self.handles[tag_req.RequestedParameters.ClientHandle]!r} "
                                 f"failed: {res.StatusCode}")
            if res.RevisedQueueSize != 1:
                raise ValueError(f"the server revised a tag's queue size to {res.RevisedQueueSize}; the bound "
                                 f"needs queue size 1")
            if res.RevisedSamplingInterval * 1e6 + self.state.interval_ns > self.settings.latency_ns:
                raise ValueError(f"sampling {res.RevisedSamplingInterval} ms + publishing "
                                 f"{self.state.interval_ns / 1e6} ms exceed --latency-ms "
                                 f"{self.settings.latency_ns / 1e6}: the latency must cover both")
        self.sub = sub

    def _on_publish(self, arrival: int, result) -> None:
        from asyncua import ua
        msg = result.NotificationMessage
        data = msg.NotificationData or []
        changes, status = ({} if data else None), False
        for notif in data:
            if isinstance(notif, ua.DataChangeNotification):
                for item in notif.MonitoredItems:
                    tag = self.handles.get(item.ClientHandle)
                    if tag is not None:
                        good = item.Value.StatusCode is None or item.Value.StatusCode.is_good()
                        changes[tag] = _xy(item.Value.Value.Value if item.Value.Value else None) if good else None
            elif isinstance(notif, ua.StatusChangeNotification):
                status = True
        self.state.publish_response(arrival, int(msg.SequenceNumber), _utc_ns(msg.PublishTime), changes, status)

    async def _read_all(self, client) -> bool:
        tags = sorted(self.nodes)
        sent = now_ns()
        values = await client.read_values([self.nodes[t] for t in tags])
        arrival = now_ns()
        read = {t: xy for t, v in zip(tags, values) if (xy := _xy(v)) is not None}
        ok = self.state.resync(read, sent, arrival)
        self.log(f"resync read: {len(read)} tags, round trip {(arrival - sent) / 1e6:.1f} ms, "
                 f"{'accepted' if ok else 'refused (over the latency bound)'}")
        return ok

    # -- claims ---------------------------------------------------------------------------------------------------
    def _send_claim(self) -> bool:
        from kernel import wire
        st = self.state
        st.check_stall(now_ns())
        t = st.confirmed_ns
        if not st.synced or t is None or (self.last_claim_t is not None and t <= self.last_claim_t):
            return False
        claim = wire.tags_claim(self.stamper.source.id, 0, 0, t, st.readings(self.to_cell, self.cfg.grid),
                                meta={"adapter": self.adapter_name})
        self.sender.send(self.stamper.stamp(claim))
        self.last_claim_t = t
        self.claims_sent += 1
        return True

    async def run(self, duration_s: float = 1e9) -> None:
        """Connect, subscribe, re-synchronise whenever needed, send claims at the fixed rate; reconnect after a
        lost session (every second), for at most ``duration_s``."""
        end = time.monotonic() + duration_s
        period = 1.0 / self.settings.rate_hz
        while time.monotonic() < end:
            try:
                client = await self._connect()
            except (OSError, asyncio.TimeoutError, Exception) as exc:   # the server is down: no claims
                self.state.lose("connect_failed")
                self.log(f"cannot connect to {self.endpoint}: {type(exc).__name__} {exc}")
                await asyncio.sleep(1.0)
                continue
            try:
                await self._subscribe(client)
                self.log(f"subscribed to {len(self.nodes)} tags on {self.endpoint} at "
                         f"{self.state.interval_ns / 1e6:g} ms x {self.state.keepalive_count} keep-alive; sending to "
                         f"{self.sender.address}")
                await self._session_loop(client, period, end)
            except ValueError:
                raise
            except Exception as exc:                                     # session lost: drop everything
                self.state.lose("session_lost")
                self.log(f"session lost: {type(exc).__name__} {exc}")
            finally:
                try:
                    await asyncio.wait_for(client.disconnect(), 2)
                except Exception:
                    pass
            await asyncio.sleep(1.0)

    async def _session_loop(self, client, period: float, end: float) -> None:
        next_tick = time.monotonic()
        while time.monotonic() < end:
            if not self.state.synced:
                await self._read_all(client)
            self._send_claim()
            next_tick += period
            await asyncio.sleep(max(0.0, next_tick - time.monotonic()))
            if self.state.losses.get("stall", 0) and not self.state.synced:
                # a stalled session may be dead: a read proves it alive (it raises when the session is gone)
                await asyncio.wait_for(client.read_values([next(iter(self.nodes.values()))]), 2)


# --- command line ----------------------------------------------------------------------------------------------------
def add_parsers(sub) -> None:
    s = sub.add_parser("sim-rtls", help="serve a scenario's RTLS tag positions over OPC UA (seed 001's Pi)")
    s.add_argument("scenario")
    s.add_argument("--endpoint", required=True, help="opc.tcp://127.0.0.1:PORT")
    s.add_argument("--cert-dir", help="server certificate and key (server.der, server.pem; made if absent)")
    s.add_argument("--insecure", action="store_true", help="no security (a withdrawn guarantee)")
    s.add_argument("--rate", default="native", choices=("native", "max"))
    s.add_argument("--hold-s", type=float, default=3600.0, help="keep serving the last values this long")
    s.add_argument("--start-at", help="monotonic ns at which scenario time 0 begins, or 'stdin' (read it once "
                                      "the server is up)")
    s.set_defaults(fn=cmd_sim_rtls)
    b = sub.add_parser("rtls-bridge", help="RTLS OPC UA ingress: subscribe to tag nodes, send tags claims over UDP",
                       description="Settings come from the cell's [serve.rtls.<source>] table (docs/SERVE.md); "
                                   "each flag given here overrides that key.")
    b.add_argument("--cell", required=True)
    b.add_argument("--source", required=True)
    b.add_argument("--send", required=True, help="udp://HOST:PORT of serve's claim ingress")
    b.add_argument("--endpoint", help="opc.tcp://HOST:PORT (cell: endpoint)")
    b.add_argument("--latency-ms", type=int,
                   help="the source's worst-case latency: sampling + publishing + transport (readings are stamped "
                        "at arrival minus this; cell: latency_ms)")
    b.add_argument("--namespace", help="namespace URI of the tag folder (cell: namespace)")
    b.add_argument("--folder", help="string id of the folder whose variables are the tags (cell: folder)")
    b.add_argument("--cert", help="the bridge's certificate (DER; cell: certificate)")
    b.add_argument("--key", help="the bridge's private key (PEM; cell: private_key)")
    b.add_argument("--server-cert", help="the server's certificate (DER), pinned (cell: server_certificate)")
    b.add_argument("--cert-dir", help="instead of --cert/--key/--server-cert: DIR/bridge.der and bridge.pem (made if "
                                      "absent) and the server's DIR/server.der (as sim-rtls --cert-dir writes it)")
    b.add_argument("--insecure", action="store_true",
                   help="no security (a withdrawn guarantee, printed; cell: security = 'none')")
    b.add_argument("--publishing-ms", type=float, help="cell: publishing_ms (default 20)")
    b.add_argument("--keepalive-count", type=int, help="cell: keepalive_count (default 3)")
    b.add_argument("--rate-hz", type=float, help="claims per second (cell: rate_hz, default 20)")
    b.add_argument("--dispersion-m", type=float, help="seed 001 Table 3 dispersion (cell: dispersion_m, default 0.2)")
    b.add_argument("--to-cell", help="RTLS -> cell transform: yaw_deg,tx,ty (cell: to_cell, default 0,0,0)")
    b.add_argument("--scenario", help="take --to-cell and --dispersion-m from a bundled scenario's [rtls]")
    b.add_argument("--duration-s", type=float, default=1e9)
    b.set_defaults(fn=cmd_rtls_bridge)


def _err(what: str, text: str) -> int:
    sys.stderr.write(f"safeconfirm {what}: {text}\n")
    return 2


def cmd_sim_rtls(ns) -> int:
    from workcell import scenario as scenario_mod
    from workcell.record import RecordError
    if not ns.endpoint.startswith("opc.tcp://"):
        return _err("sim-rtls", f"--endpoint {ns.endpoint!r} must be opc.tcp://HOST:PORT")
    if ns.start_at is not None and ns.start_at != "stdin":
        if not ns.start_at.isdigit():
            return _err("sim-rtls", "--start-at must be a monotonic time in ns or 'stdin'")
        ns.start_at = int(ns.start_at)
    try:
        events, tags, _ = scenario_tag_timeline(ns.scenario)
    except (scenario_mod.ScenarioError, RecordError) as exc:
        return _err("sim-rtls", str(exc))
    if not tags:
        return _err("sim-rtls", f"{ns.scenario}: no tagged body to serve")

    async def main():
        cert = key = None
        if not ns.insecure:
            if not ns.cert_dir:
                raise ValueError("--cert-dir DIR is required (or --insecure)")
            cert, key = await ensure_certificate(Path(ns.cert_dir), "server", SERVER_URI, server=True)
        else:
            sys.stderr.write(f"safeconfirm sim-rtls: warning: {WITHDRAWN_INSECURE}\n")

        def ready():
            sys.stderr.write(f"safeconfirm sim-rtls: serving {len(tags)} tags ({', '.join(tags)}) on {ns.endpoint}"
                             f" ({'no security' if ns.insecure else 'Basic256Sha256 SignAndEncrypt'})\n")
            sys.stderr.flush()
        await serve_tags(ns.endpoint, events, tags, cert=cert, key=key, insecure=ns.insecure, rate=ns.rate,
                         hold_s=ns.hold_s, ready=ready, start_ns=ns.start_at)
    try:
        asyncio.run(main())
    except ValueError as exc:
        return _err("sim-rtls", str(exc))
    except KeyboardInterrupt:
        pass
    return 0


def bridge_settings(cell_path: str, source: str, ns):
    """The bridge's settings: the cell's [serve.rtls.<source>] table (file names relative to the cell file), each
    key the command line gives replaced by it, checked by serve's own parser (the rules check-config applies).
    Returns (RtlsIngress, kernel CellConfig); raises ValueError naming the key."""
    import tomllib
    from kernel import ConfigError
    from workcell.adapters_live.main import _load_cell
    from workcell.serve.config import parse_rtls_ingress
    cfg = _load_cell(cell_path)
    src = cfg.source(source)
    if src is None or src.kind != "tags":
        raise ValueError(f"--source {source!r} must be an rtls (tags) source of the cell")
    data = tomllib.loads(Path(cell_path).read_text())
    serve = data.get("serve", {}) if isinstance(data, dict) else {}
    table = serve.get("rtls", {}).get(source, {}) if isinstance(serve, dict) and isinstance(
        serve.get("rtls", {}), dict) else {}
    table = dict(table) if isinstance(table, dict) else {}
    base = Path(cell_path).resolve().parent
    for k in ("certificate", "private_key", "server_certificate"):
        if isinstance(table.get(k), str):
            table[k] = str(base / table[k])
    overrides = {"endpoint": ns.endpoint, "latency_ms": ns.latency_ms, "namespace": ns.namespace,
                 "folder": ns.folder, "certificate": ns.cert, "private_key": ns.key,
                 "server_certificate": ns.server_cert, "publishing_ms": ns.publishing_ms,
                 "keepalive_count": ns.keepalive_count, "rate_hz": ns.rate_hz, "dispersion_m": ns.dispersion_m}
    for k, v in overrides.items():
        if v is not None:
            table[k] = v
    if ns.folder is not None:
        table.pop("nodes", None)
    if ns.insecure:
        table["security"], table["insecure_reason"] = "none", "--insecure on the command line"
    if ns.to_cell is not None:
        try:
            table["to_cell"] = [float(v) for v in ns.to_cell.split(",")]
        except ValueError:
            raise ValueError(f"--to-cell {ns.to_cell!r} must be yaw_deg,tx,ty") from None
    if ns.scenario:
        from workcell import scenario as scenario_mod
        from workcell.record import tag_readings
        _, transform = tag_readings(scenario_mod.load(ns.scenario))
        table["to_cell"] = [math.degrees(transform["yaw_rad"]), transform["tx"], transform["ty"]]
        table["dispersion_m"] = transform["dispersion_m"]
    path = f"serve.rtls.{source}"
    try:
        ingress = parse_rtls_ingress(table, source, path, src.ttl_ns)
    except ConfigError as exc:
        raise ValueError(f"{exc.key}: {exc.rule}") from None
    if ingress.endpoint is None:
        raise ValueError(f"{path}.endpoint: no OPC UA endpoint (give it in the cell or as --endpoint)")
    if ingress.latency_ms is None:
        raise ValueError(f"{path}.latency_ms: the source's worst-case latency must be declared (in the cell or as "
                         f"--latency-ms; 0 never means 'no latency')")
    return ingress, cfg


def cmd_rtls_bridge(ns) -> int:
    import signal
    from workcell.adapters_live.transport import TransportError, parse_udp
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(0))
    try:
        ingress, cfg = bridge_settings(ns.cell, ns.source, ns)
        insecure = ingress.security == "none"
        cert, key, server_cert = ingress.certificate, ingress.private_key, ingress.server_certificate
        if ns.cert_dir and not insecure:
            d = Path(ns.cert_dir)
            if not (d / "server.der").exists():
                raise ValueError(f"{d / 'server.der'}: the server's certificate is needed (sim-rtls --cert-dir "
                                 f"writes it; for a real server, copy its certificate there)")
            cert, key = (str(p) for p in asyncio.run(ensure_certificate(d, "bridge", CLIENT_URI, False)))
            server_cert = str(d / "server.der")
        yaw_deg, tx, ty = ingress.to_cell
        settings = BridgeSettings(ingress.latency_ms * 1_000_000, ingress.publishing_ms, ingress.keepalive_count,
                                  ingress.rate_hz, ingress.dispersion_m, math.radians(yaw_deg), tx, ty, insecure)
        log = lambda text: sys.stderr.write(f"safeconfirm rtls-bridge: {text}\n")   # noqa: E731
        bridge = Bridge(cfg, ns.source, ingress.endpoint, parse_udp(ns.send), settings,
                        cert=Path(cert) if cert else None, key=Path(key) if key else None,
                        server_cert=Path(server_cert) if server_cert else None, log=log,
                        namespace=ingress.namespace, folder=ingress.folder, node_ids=ingress.nodes)
    except (ValueError, TransportError) as exc:
        return _err("rtls-bridge", str(exc))
    if insecure:
        log(f"warning: withdrawn guarantee: {WITHDRAWN_INSECURE}")
    try:
        asyncio.run(bridge.run(ns.duration_s))
    except ValueError as exc:
        return _err("rtls-bridge", str(exc))
    except KeyboardInterrupt:
        pass
    finally:
        log(f"{bridge.claims_sent} claims sent; synchronisation lost: {bridge.state.losses or 'never'}")
    return 0
