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


def start_view(address: str, cfg) -> RecordFeed:
    host, port = _address(address)
    feed = RecordFeed()
    try:
        live = importlib.import_module("workcell.view.live")
    except ImportError:
        live = None
    if live is not None and hasattr(live, "start"):
        live.start(feed, host, port, cfg)
        return feed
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
