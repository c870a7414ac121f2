"""The read-only web server of the live view (aiohttp): the page, its static files, and one WebSocket.

Routes (GET and HEAD only; every other method gets 405, every other path 404):
``/`` the page, ``/static/...`` its files (the vendored three.js included), ``/ws`` the WebSocket,
``/api/state`` the latest frame as JSON.

Messages on the WebSocket from the page are requests for data, never commands: ``{"op": "frame", "i": n}`` asks a
replay for decision n; ``{"op": "propose", "zones": [...]}`` (only where editing is enabled, i.e. in
``safeconfirm view``) asks check-config's verdict on an edited copy of the configuration, parsed by
``kernel.config`` in this process and never handed to any arbiter.
"""
from __future__ import annotations

import asyncio
import json
import time

from aiohttp import WSMsgType, web

from workcell.view.live import MAX_MESSAGE, STATIC, TIMELINE_KEEP

ALLOWED_METHODS = ("GET", "HEAD")


class Client:
    def __init__(self, ws, transport, size: int):
        self.ws, self.transport = ws, transport
        self.queue: asyncio.Queue = asyncio.Queue(maxsize=size)
        self.dropped = False


class Hub:
    """State shared by the page's connections, owned by the view's loop."""

    def __init__(self, view):
        from workcell.view.follower import Follower
        self.view = view
        self.follower = Follower(view.kernel_config, title=view.title)
        self.clients: set[Client] = set()
        self.latest: dict | None = None
        self.latest_text = ""
        self.points: list[dict] = []          # timeline points since the last publish
        self.history: list[dict] = []         # the last TIMELINE_KEEP points, for late viewers
        self.dirty = False
        self.meta_text = ""
        self.dropped_seen = 0
        if view.kernel_config is not None:
            self.set_meta()
        if view.replay is not None:          # a replay: the log's configuration and its precomputed frames
            self.follower = view.replay.follower
            self.meta_text = json.dumps(dict(view.replay.meta, type="meta", editing=view.editing, replay=True))

    # --- records -> frames ---------------------------------------------------------------------------------------
    async def consume(self) -> None:
        """Feed offered records to the follower every 10 ms; the drawing only for the newest decision of a batch."""
        while True:
            batch = self.view.take()
            if self.view.dropped_records != self.dropped_seen:
                self.follower.lost_records(self.view.dropped_records - self.dropped_seen)
                self.dropped_seen = self.view.dropped_records
            last_decision = max((n for n, (_, r) in enumerate(batch) if r.get("type") == "decision"), default=-1)
            for n, (wall, record) in enumerate(batch):
                try:
                    frame = self.follower.feed(record, with_geometry=(n == last_decision))
                except Exception as exc:     # a bad record never stops the view; it says so
                    self.follower.out_of_step = f"record could not be followed: {type(exc).__name__}: {exc}"
                    frame = None
                if record.get("type") == "header":
                    self.set_meta()
                if frame is not None:
                    self.points.append(frame["point"])
                    self.history.append(frame["point"])
                    if n == last_decision:
                        frame["offered_wall_ms"] = wall * 1000
                        self.latest = frame
                        self.dirty = True
            del self.history[:-TIMELINE_KEEP]
            await asyncio.sleep(0.01)

    def set_meta(self) -> None:
        meta = dict(self.follower.meta or {})
        meta.update(type="meta", editing=self.view.editing, replay=self.view.replay is not None)
        self.meta_text = json.dumps(meta)
        for c in list(self.clients):
            self.send(c, self.meta_text)

    async def publish(self) -> None:
        """At most one update per min_interval (20 per second), to every client through its bounded queue."""
        while True:
            await asyncio.sleep(self.view.min_interval)
            if not self.dirty or self.latest is None:
                continue
            self.dirty = False
            frame = dict(self.latest, type="frame", points=self.points, sent_wall_ms=time.time() * 1000,
                         dropped_records=self.view.dropped_records)
            self.points = []
            self.latest_text = json.dumps(frame)
            self.view.published += 1
            for c in list(self.clients):
                self.send(c, self.latest_text)

    def send(self, client: Client, text: str) -> None:
        """Queue a message for one client; a full queue drops the client (a slow viewer is never waited for)."""
        if client.dropped:
            return
        try:
            client.queue.put_nowait(text)
        except asyncio.QueueFull:
            self.drop(client)

    def drop(self, client: Client) -> None:
        client.dropped = True
        self.clients.discard(client)
        self.view.dropped_clients += 1
        self.view.clients = len(self.clients)
        if client.transport is not None:
            client.transport.abort()           # no closing handshake: that would wait on the client too

    async def close_all(self) -> None:
        for c in list(self.clients):
            self.drop(c)

    # --- one WebSocket ------------------------------------------------------------------------------------------
    async def websocket(self, request: web.Request) -> web.StreamResponse:
        ws = web.WebSocketResponse(max_msg_size=MAX_MESSAGE, heartbeat=None)
        await ws.prepare(request)
        transport = request.transport
        sock = transport.get_extra_info("socket") if transport is not None else None
        if sock is not None and self.view.socket_sndbuf:
            import socket
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, self.view.socket_sndbuf)
        client = Client(ws, transport, self.view.client_queue)
        self.clients.add(client)
        self.view.clients = len(self.clients)
        if self.meta_text:
            self.send(client, self.meta_text)
        if self.view.replay is not None:
            self.send(client, self.view.replay.index_text)
        elif self.history:
            self.send(client, json.dumps({"type": "history", "points": self.history}))
        if self.latest_text:
            self.send(client, self.latest_text)
        sender = asyncio.create_task(self._sender(client))
        try:
            async for msg in ws:
                if msg.type != WSMsgType.TEXT:
                    continue
                reply = self.answer(msg.data)
                if reply is not None:
                    self.send(client, reply)
                if client.dropped:
                    break
        finally:
            sender.cancel()
            if not client.dropped:
                self.clients.discard(client)
                self.view.clients = len(self.clients)
        return ws

    async def _sender(self, client: Client) -> None:
        try:
            while not client.dropped:
                text = await client.queue.get()
                try:
                    await asyncio.wait_for(client.ws.send_str(text), timeout=2.0)
                except (asyncio.TimeoutError, ConnectionError, RuntimeError):
                    self.drop(client)
                    return
        except asyncio.CancelledError:
            return

    def answer(self, text: str) -> str | None:
        """A page's request: data only. Unknown requests get an error message, never an effect."""
        try:
            msg = json.loads(text)
            op = msg.get("op") if isinstance(msg, dict) else None
        except ValueError:
            return json.dumps({"type": "error", "error": "not JSON"})
        if op == "frame" and self.view.replay is not None:
            return self.view.replay.frame_text(msg.get("i"))
        if op == "propose" and self.view.editing:
            from workcell.view.editor import propose
            base = self.follower.cfg.raw if self.follower.cfg is not None else None
            return json.dumps(propose(base, msg.get("zones")))
        return json.dumps({"type": "error", "error": f"unknown or unavailable request {op!r}"})


def make_app(hub: Hub) -> web.Application:
    view = hub.view

    @web.middleware
    async def read_only(request: web.Request, handler):
        if request.method not in ALLOWED_METHODS:
            return web.Response(status=405, text="read-only: this view accepts GET only\n",
                                headers={"Allow": "GET, HEAD"})
        supplied = request.query.get("token")
        auth = request.headers.get("Authorization", "")
        if auth.startswith("Bearer "):
            supplied = auth[7:]
        if not view.check_token(supplied):
            return web.Response(status=403, text="a token is required\n")
        response = await handler(request)
        if isinstance(response, web.Response):
            response.headers.setdefault("Cache-Control", "no-store")
            response.headers.setdefault("X-Content-Type-Options", "nosniff")
        return response

    async def index(request):
        return web.FileResponse(STATIC / "index.html")

    async def static(request):
        name = request.match_info["name"]
        path = (STATIC / name).resolve()
        if STATIC not in path.parents or not path.is_file():
            raise web.HTTPNotFound()
        return web.FileResponse(path)

    async def state(request):
        return web.Response(text=hub.latest_text or "{}", content_type="application/json")

    app = web.Application(middlewares=[read_only], client_max_size=MAX_MESSAGE)
    app.router.add_get("/", index)
    app.router.add_get("/static/{name:.+}", static)
    app.router.add_get("/ws", hub.websocket)
    app.router.add_get("/api/state", state)
    return app
