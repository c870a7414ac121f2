"""The view's feed: a bounded, lossy copy of the audit log's records, offered by the log writer thread (never by
the decide loop). ``serve --http HOST:PORT`` hands it to ``workcell.view.live`` when that module is present, else
to the small read-only JSON endpoint below (GET /records?after=N), which is also what the tests read."""
from __future__ import annotations

import collections
import importlib
import json
import threading
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from urllib.parse import parse_qs, urlparse


class RecordFeed:
    def __init__(self, capacity: int = 4096):
        self._records: collections.deque = collections.deque(maxlen=capacity)   # oldest dropped: lossy
        self.offered = 0

    def offer(self, record: dict) -> None:
        """Never blocks, never raises into the writer."""
        self.offered += 1
        self._records.append(record)

    def since(self, after: int, limit: int = 1000) -> list[dict]:
        out = [r for r in list(self._records) if isinstance(r.get("i"), int) and r["i"] > after]
        return out[:limit]


def _address(text: str) -> tuple[str, int]:
    host, _, port = text.rpartition(":")
    if not host or not port.isdigit() or not 0 <= int(port) < 65536:
        raise ValueError("must be HOST:PORT")
    return host, int(port)


class ViewFeed:
    """Hands serve's records to ``workcell.view.live.LiveView`` in the form it follows (docs/VIEW.md): a claim
    datagram becomes a ``claim`` record with the parsed claim, and the header carries the configuration the view's
    shadow arbiter needs (in memory only: the page shows key fingerprints). Runs on the log writer's thread."""

    def __init__(self, view, cfg, cell_name: str = ""):
        self.view, self.cfg, self.cell_name = view, cfg, cell_name

    def offer(self, record: dict) -> None:
        kind = record.get("type")
        if kind == "header":
            record = {**record, "config": self.cfg.raw, "scenario": self.cell_name or record.get("cell", "")}
        elif kind == "datagram" and record.get("kind") == "claim":
            import base64
            try:
                claim = json.loads(base64.b64decode(record["raw"]))
            except (ValueError, KeyError):
                return
            record = {"type": "claim", "i": record.get("i"), "now": record["now"], "claim": claim,
                      "verdict": record.get("verdict")}
        self.view.offer(record)

    def stop(self) -> None:
        try:
            self.view.stop()
        except Exception:
            pass


def start_view(address: str, cfg, cell_name: str = ""):
    """The live view when ``workcell.view.live`` is installed, else the read-only JSON endpoint below."""
    host, port = _address(address)
    try:
        live = importlib.import_module("workcell.view.live")
    except ImportError:
        live = None
    if live is not None and hasattr(live, "LiveView"):
        view = live.LiveView(host, port, process=True, title=cell_name)
        view.start()
        return ViewFeed(view, cfg, cell_name)
    feed = RecordFeed()
    serve_json(feed, host, port)
    return feed


def serve_json(feed: RecordFeed, host: str, port: int) -> ThreadingHTTPServer:
    class Handler(BaseHTTPRequestHandler):
        def do_GET(self):  # noqa: N802 (http.server's name)
            url = urlparse(self.path)
            if url.path != "/records":
                self.send_error(404, "GET /records?after=N")
                return
            try:
                after = int(parse_qs(url.query).get("after", ["-1"])[0])
            except ValueError:
                self.send_error(400, "after must be an integer")
                return
            body = json.dumps(feed.since(after)).encode()
            self.send_response(200)
            self.send_header("Content-Type", "application/json")
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)

        def do_POST(self):  # noqa: N802 — read-only: nothing on the view can change a decision
            self.send_error(405, "read-only")

        def log_message(self, *args):
            pass

    server = ThreadingHTTPServer((host, port), Handler)
    server.daemon_threads = True
    threading.Thread(target=server.serve_forever, name="view-feed", daemon=True).start()
    return server
