"""The live view's feed and web server, off the decision path (DESIGN §8 "Live view", "Isolation").

``LiveView.offer(record)`` takes the records the audit log writes (header / claim / reset / decision / note) and
never blocks its caller: it appends to a bounded in-memory inbox and returns at once; when the inbox is full the
record is dropped and counted (the page then says its drawing is out of step). Everything else runs on the view's own
thread and asyncio loop: a ``Follower`` keeps a shadow arbiter in step with the records and builds the drawing model
of each decision; a publisher sends at most ``max_rate_hz`` (20) updates per second over WebSockets, each client
through a bounded queue: a client whose queue overflows, or whose socket does not drain, is dropped, never waited for.

Read-only: the server answers GET (and HEAD) only; every other method is refused with 405, an unknown path with 404.
Nothing it serves can reset, reconfigure or touch a decision. It binds to 127.0.0.1 unless ``allow_remote`` is given
together with a ``token`` that every request must carry (``?token=`` or ``Authorization: Bearer``).
"""
from __future__ import annotations

import asyncio
import collections
import hmac
import ipaddress
import json
import threading
import time
from pathlib import Path

STATIC = Path(__file__).resolve().parent / "static"
TIMELINE_KEEP = 4000        # decisions the server keeps for a page that connects late
MAX_MESSAGE = 1 << 18       # bytes of one message from a page (a proposed configuration's zones)


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


class LiveView:
    """The page's backend. ``start()`` binds and returns the URL; ``offer()`` from any thread; ``stop()``."""

    def __init__(self, host: str = "127.0.0.1", port: int = 8080, *, token: str | None = None,
                 allow_remote: bool = False, max_rate_hz: float = 20.0, client_queue: int = 16,
                 inbox_capacity: int = 65536, editing: bool = False, replay=None, title: str = "",
                 socket_sndbuf: int = 65536, process: bool = False, kernel_config: dict | None = None):
        if not is_loopback(host) and not allow_remote:
            raise ValueError(f"refusing to bind the view to {host}: not a loopback address (pass allow_remote and "
                             "a token to serve other hosts)")
        if allow_remote and not is_loopback(host) and not token:
            raise ValueError("a view bound to a non-loopback address needs a token")
        if not 0 < max_rate_hz <= 20:
            raise ValueError("max_rate_hz must be in (0, 20]")
        self.host, self.port, self.token = host, port, token
        self.min_interval = 1.0 / max_rate_hz
        self.client_queue, self.inbox_capacity = client_queue, inbox_capacity
        self.editing, self.replay, self.title = editing, replay, title
        self.socket_sndbuf = socket_sndbuf
        self.kernel_config = kernel_config        # the cell's kernel configuration with keys (serve's logs have none)
        self.process = process
        if process and replay is not None:
            raise ValueError("a replay view runs in-process (it has no arbiter to protect)")
        self._child = None
        self._settings = dict(host=host, port=port, token=token, allow_remote=allow_remote, max_rate_hz=max_rate_hz,
                              client_queue=client_queue, inbox_capacity=inbox_capacity, editing=editing, title=title,
                              socket_sndbuf=socket_sndbuf, kernel_config=kernel_config)
        self._inbox: collections.deque = collections.deque()
        self.dropped_records = 0
        self.dropped_clients = 0
        self.published = 0
        self.clients = 0
        self._thread: threading.Thread | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._ready = threading.Event()
        self._stop: asyncio.Event | None = None
        self._error: BaseException | None = None
        self.url = ""

    # --- the caller's side: never blocks ---------------------------------------------------------------------
    def offer(self, record: dict) -> bool:
        """Queue one audit record for the view; False (and counted) when the inbox is full. Never blocks, never
        raises: the caller is the arbiter's side."""
        try:
            if len(self._inbox) >= self.inbox_capacity:
                self.dropped_records += 1
                return False
            self._inbox.append((time.time(), record))     # deque.append is atomic in CPython
            return True
        except Exception:
            return False

    # --- lifecycle ----------------------------------------------------------------------------------------------
    def start(self, timeout_s: float = 15.0) -> str:
        if self.process:
            return self._start_process(timeout_s)
        self._thread = threading.Thread(target=self._run, name="safeconfirm-view", daemon=True)
        self._thread.start()
        if not self._ready.wait(timeout_s):
            raise RuntimeError("the view did not start in time")
        if self._error is not None:
            raise RuntimeError(f"the view could not start: {self._error}")
        return self.url

    def stop(self, timeout_s: float = 5.0) -> None:
        if self.process:
            self._stop_process(timeout_s)
            return
        if self._loop is not None and self._stop is not None:
            self._loop.call_soon_threadsafe(self._stop.set)
        if self._thread is not None:
            self._thread.join(timeout_s)

    def _run(self) -> None:
        try:
            asyncio.run(self._main())
        except BaseException as exc:   # reported to start(); the caller's arbiter is unaffected
            self._error = exc
            self._ready.set()

    async def _main(self) -> None:
        from aiohttp import web
        from workcell.view.server import Hub, make_app
        self._loop = asyncio.get_running_loop()
        self._stop = asyncio.Event()
        hub = Hub(self)
        app = make_app(hub)
        runner = web.AppRunner(app, access_log=None)
        await runner.setup()
        site = web.TCPSite(runner, self.host, self.port)
        await site.start()
        port = site._server.sockets[0].getsockname()[1]
        self.port = port
        self.url = f"http://{self.host}:{port}/" + (f"?token={self.token}" if self.token else "")
        self._ready.set()
        tasks = [asyncio.create_task(hub.consume()), asyncio.create_task(hub.publish())]
        await self._stop.wait()
        for t in tasks:
            t.cancel()
        await hub.close_all()
        await runner.cleanup()

    def take(self, limit: int = 10000) -> list:
        out = []
        while self._inbox and len(out) < limit:
            out.append(self._inbox.popleft())
        return out

    def check_token(self, supplied: str | None) -> bool:
        if not self.token:
            return True
        return supplied is not None and hmac.compare_digest(supplied.encode(), self.token.encode())

    # --- process mode: the follower, the drawing and the web server in a child process ------------------------
    # The caller's process keeps only offer() (a deque append) and one feeder thread that serialises each record
    # to JSON and writes it to a pipe (the write releases the GIL). A child that dies or stalls never blocks the
    # caller: the inbox fills and records are dropped and counted.
    def _start_process(self, timeout_s: float) -> str:
        import multiprocessing as mp
        ctx = mp.get_context("spawn")
        records_out, records_in = ctx.Pipe(duplex=False)
        status_out, status_in = ctx.Pipe(duplex=False)
        self._child = ctx.Process(target=_child_main, args=(records_out, status_in, self._settings),
                                  name="safeconfirm-view", daemon=True)
        self._child.start()
        records_out.close()
        status_in.close()
        self._records_in, self._status_out = records_in, status_out
        if not status_out.poll(timeout_s):
            self._child.kill()
            raise RuntimeError("the view process did not start in time")
        first = json.loads(status_out.recv_bytes())
        if "error" in first:
            raise RuntimeError(f"the view could not start: {first['error']}")
        self.url, self.port = first["url"], first["port"]
        self._running = True
        threading.Thread(target=self._feed_child, name="safeconfirm-view-feed", daemon=True).start()
        threading.Thread(target=self._read_status, name="safeconfirm-view-status", daemon=True).start()
        return self.url

    def _feed_child(self) -> None:
        while self._running:
            if not self._inbox:
                time.sleep(0.005)
                continue
            wall, record = self._inbox.popleft()
            try:
                self._records_in.send_bytes(json.dumps([wall, record]).encode())
            except (OSError, ValueError, TypeError):
                if not self._child.is_alive():
                    return
                self.dropped_records += 1

    def _read_status(self) -> None:
        while self._running:
            try:
                if self._status_out.poll(0.5):
                    status = json.loads(self._status_out.recv_bytes())
                    self.clients = status["clients"]
                    self.dropped_clients = status["dropped_clients"]
                    self.published = status["published"]
            except (EOFError, OSError):
                return

    def _stop_process(self, timeout_s: float) -> None:
        self._running = False
        if self._child is not None:
            self._child.terminate()
            self._child.join(timeout_s)
            if self._child.is_alive():
                self._child.kill()


def _child_main(records_out, status_in, settings: dict) -> None:
    """The view process: a thread-mode LiveView fed from the pipe; its status sent back twice a second."""
    view = LiveView(**settings)
    try:
        view.start()
    except Exception as exc:
        status_in.send_bytes(json.dumps({"error": str(exc)}).encode())
        return
    status_in.send_bytes(json.dumps({"url": view.url, "port": view.port}).encode())

    def report():
        while True:
            time.sleep(0.5)
            status_in.send_bytes(json.dumps({"clients": view.clients, "dropped_clients": view.dropped_clients,
                                             "published": view.published}).encode())
    threading.Thread(target=report, daemon=True).start()
    while True:
        try:
            wall, record = json.loads(records_out.recv_bytes())
        except (EOFError, OSError):
            view.stop()
            return
        if len(view._inbox) >= view.inbox_capacity:
            view.dropped_records += 1
            continue
        view._inbox.append((wall, record))
