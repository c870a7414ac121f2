"""A scenario's cell made ready for a live run: every socket source sealed with ``hmac`` (DESIGN §3: over a socket
every source must, or withdraw masquerade detection explicitly), and a ``[serve]`` section (docs/SERVE.md) with the
claim ingress, the reset input, the heartbeat to a watchdog and the audit log. Keys are fresh random 256-bit keys,
written only into this cell file and the watchdog's key file, never printed.

``toml_text`` is a small TOML writer for the shapes a cell file has (tables, arrays of tables, scalars, arrays);
the result is parsed back with ``tomllib`` and compared before it is returned, so a value it cannot write is an
error here, never a silently different cell.
"""
from __future__ import annotations

import copy
import json
import math
import secrets
import tomllib

LISTEN = "127.0.0.1:47100"
HEARTBEAT_TO = "127.0.0.1:47200"
RESET_SOURCE = "plc"


def live_cell(cell_dict: dict, listen: str = LISTEN, heartbeat_to: str = HEARTBEAT_TO, log_dir: str = "serve-log",
              decide_on: str = "cycle", keys: dict | None = None) -> tuple[dict, str]:
    """(cell dict with [serve], heartbeat key hex). ``keys`` (source -> hex) fixes keys instead of drawing them."""
    keys = dict(keys or {})
    cell = copy.deepcopy(cell_dict)
    cell.pop("serve", None)
    for s in cell.get("sources", []):
        if s.get("integrity") != "hmac":
            s["integrity"] = "hmac"
            s["key_hex"] = keys.get(s["id"]) or secrets.token_hex(32)
    heartbeat_key = keys.get("<heartbeat>") or secrets.token_hex(32)
    cell["serve"] = {"listen": listen, "decide_on": decide_on,
                     "reset": {"source": RESET_SOURCE, "key_hex": keys.get("<reset>") or secrets.token_hex(32)},
                     "heartbeat": {"send_to": [heartbeat_to], "key_hex": heartbeat_key, "head_period_ms": 1000},
                     "log": {"dir": log_dir}}
    return cell, heartbeat_key


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"cannot write the non-finite number {v!r} to a cell file")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=True)
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_value(x)}" for k, x in v.items()) + " }"
    raise ValueError(f"cannot write {type(v).__name__} to a cell file")


def _is_table_array(v) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def _emit(table: dict, path: list[str], out: list[str]) -> None:
    scalars = {k: v for k, v in table.items() if not isinstance(v, dict) and not _is_table_array(v)}
    for k, v in scalars.items():
        out.append(f"{k} = {_value(v)}")
    for k, v in table.items():
        if isinstance(v, dict):
            out.append("")
            out.append(f"[{'.'.join(path + [k])}]")
            _emit(v, path + [k], out)
    for k, v in table.items():
        if _is_table_array(v):
            for item in v:
                out.append("")
                out.append(f"[[{'.'.join(path + [k])}]]")
                _emit(item, path + [k], out)


def toml_text(data: dict, header: str = "") -> str:
    out = [f"# {line}" if line else "#" for line in header.splitlines()]
    _emit(data, [], out)
    text = "\n".join(out) + "\n"
    if tomllib.loads(text) != json.loads(json.dumps(data)):
        raise ValueError("the cell file written does not read back as the same cell")
    return text
