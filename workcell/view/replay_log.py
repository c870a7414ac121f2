"""``safeconfirm view LOG``: the same page over an audit log, with a scrubber (DESIGN §8 "Live view").

The log's chain is checked (``workcell.audit.verify_chain``); every record before the first break is followed by a
shadow arbiter (a link broken at record n leaves record n - 1 out too: it may be the edited one), and the drawing of every decision is built up front, so the page can step, play and jump to the next
state change. A log whose header carries key fingerprints instead of keys needs the configuration with the keys:
``--cell CELL.toml`` (its hash must equal the recorded one), or, for a simulator log, the bundled scenario the
header names, whose merged cell is rebuilt as ``safeconfirm replay`` does.
"""
from __future__ import annotations

import json
from pathlib import Path

from workcell.audit import read_head, verify_chain
from workcell.view.follower import Follower

MAX_DECISIONS = 100_000


class LogError(ValueError):
    pass


def self_frames_ok(frames) -> bool:
    """Some decisions could be followed before the view fell out of step: they are still worth showing."""
    return bool(frames)


class LogReplay:
    def __init__(self, log: Path, cell_text: str | None = None):
        log = Path(log)
        chain = verify_chain(log, read_head(log))
        records = chain.records
        if not chain.ok and "incomplete" not in chain.problem and records:
            records = records[:-1]     # a broken link at record n: record n - 1 may be the edited one
        if not records:
            raise LogError(f"{log}: {chain.problem or 'no records'}")
        header = records[0]
        config = None
        if cell_text is not None:
            import tomllib
            config = {k: v for k, v in tomllib.loads(cell_text).items() if k != "serve"}   # the kernel's part
        elif header.get("writer") == "simulator" and '"key_sha256"' in json.dumps(header.get("config")):
            from workcell.replay import _scenario_config
            merged = _scenario_config(header)
            if merged is not None:
                config = {k: v for k, v in merged.items() if k != "serve"}
        follower = Follower(config, title=header.get("scenario") or header.get("cell") or log.name)
        self.frames: list[dict] = []
        for record in records:
            frame = follower.feed(record)
            if frame is not None:
                self.frames.append(frame)
                if len(self.frames) >= MAX_DECISIONS:
                    break
        if follower.cfg is None:
            raise LogError(f"{log}: {follower.problem or 'no configuration in the log'}")
        if follower.out_of_step and not self_frames_ok(self.frames):
            raise LogError(f"{log}: {follower.out_of_step}")
        self.follower = follower
        self.meta = dict(follower.meta, log=log.name, chain_ok=chain.ok,
                         chain_problem=chain.problem if not chain.ok else "",
                         records=chain.count, head=chain.head)
        index = [{"n": n, "t_ns": f["t_ns"], "state": f["drawing"]["decision"]["state"],
                  "speed": f["drawing"]["decision"]["speed"], "counter": f["drawing"]["decision"]["counter"],
                  "nearest_m": f["nearest_m"]} for n, f in enumerate(self.frames)]
        self.index_text = json.dumps({"type": "index", "decisions": index})

    def frame_text(self, n) -> str:
        if not isinstance(n, int) or isinstance(n, bool) or not 0 <= n < len(self.frames):
            return json.dumps({"type": "error", "error": f"no decision {n!r} in this log"})
        return json.dumps(dict(self.frames[n], type="frame", n=n, points=[]))
