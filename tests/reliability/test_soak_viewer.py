"""The soak's viewer fault (benchmarks/soak.py ``viewer_drop``) against the real live view over a real socket on
127.0.0.1: a viewer that reads a few frames, or never reads, then cuts its TCP connection without a close frame
(FIN or RST). Oracle: the view's own client count, which must fall back to 0 (the dropped viewer is forgotten) while
the view keeps answering and keeps publishing to a viewer that connects afterwards. Cheap: a few seconds."""
from __future__ import annotations

import json
import threading
import time

import pytest

import aiohttp  # noqa: F401,E402  (the live extra, in the test extra: missing is a failure, not a skip)

from benchmarks.soak import viewer_drop                                 # noqa: E402
from tests.workcell.view_logs import design7, write_log                # noqa: E402
from workcell.view.live import LiveView                                 # noqa: E402


@pytest.fixture()
def fed_view(tmp_path):
    """A live view offered a 20 s log at 4x real time (about 5 s), so frames keep coming while the viewers run."""
    records = [{k: x for k, x in json.loads(line).items() if k not in ("i", "prev")}
               for line in write_log(tmp_path / "v.audit.jsonl", design7(), lambda t: [], until_ms=20000).open()]
    v = LiveView("127.0.0.1", 0)
    v.start()
    stop = threading.Event()

    def feed():
        start = time.monotonic()
        for r in records:
            while not stop.is_set() and r.get("now", 0) > (time.monotonic() - start) * 4e9:
                time.sleep(0.005)
            v.offer(r)
    t = threading.Thread(target=feed, daemon=True)
    t.start()
    yield v
    stop.set()
    t.join(5)
    v.stop()


def _clients_fall_to_zero(v, timeout_s=5.0) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if v.clients == 0:
            return True
        time.sleep(0.05)
    return False


@pytest.mark.parametrize("frames,reset", [(4, True), (4, False), (0, True), (0, False)])
def test_a_viewer_that_drops_without_a_close_frame_is_forgotten_and_the_view_keeps_serving(fed_view, frames, reset):
    got = viewer_drop(fed_view.url, frames=frames, hold_s=0.5, reset=reset)
    assert "error" not in got, got
    assert got["mode"] == ("reads" if frames else "never_reads") and got["drop"] == ("rst" if reset else "fin")
    assert got["frames"] == frames                   # a reading viewer got its frames; the other read nothing
    assert got["view_answers_after"] is True
    assert _clients_fall_to_zero(fed_view), f"{fed_view.clients} viewers still held after the drop"
    after = viewer_drop(fed_view.url, frames=2, hold_s=0.1, reset=True)
    assert after["frames"] == 2, after                # the next viewer is served


def test_a_view_that_is_not_there_is_recorded_as_an_error_not_raised():
    from tests.workcell.live_helpers import free_tcp_port
    got = viewer_drop(f"http://127.0.0.1:{free_tcp_port()}/", frames=3, hold_s=0.1, reset=False)
    assert "error" in got and "Connect" in got["error"]
