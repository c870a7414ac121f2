"""Zone editing as a *proposal* (seed 002's interactive zones; DESIGN §8): check-config's verdict on an edited copy.

``propose(base, zones)`` takes the running configuration's parsed TOML (``CellConfig.raw``) and the page's edited
zone geometry, writes the edited configuration as TOML, parses it with ``kernel.config`` exactly as check-config
does, and returns the verdict: valid with the ISO 13855 distance S and ΣT, or the refusal (key and rule). It runs in
the view's process on a copy; nothing here can reach an arbiter. A new configuration means a restart, a new hash
and a reset. The TOML handed back for download carries key fingerprints in place of keys (C4): paste the keys back
before use.
"""
from __future__ import annotations

import copy
import json
import math

from kernel import CellConfig, ConfigError
from workcell.view.follower import redact

MAX_ZONES = 16
MAX_VERTICES = 64


def toml_text(data: dict) -> str:
    """A configuration dict as TOML (tables, arrays of tables, scalars, arrays); enough for cell files."""
    lines: list[str] = []
    _table(lines, data, "")
    return "\n".join(lines).strip() + "\n"


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        if isinstance(v, float) and not math.isfinite(v):
            raise ValueError("not a finite number")
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + " }"
    raise ValueError(f"cannot write {type(v).__name__} as TOML")


def _key(k: str) -> str:
    return k if k.replace("_", "").replace("-", "").isalnum() else json.dumps(k)


def _table(lines: list[str], data: dict, prefix: str) -> None:
    def is_table_array(v):
        return isinstance(v, list) and v and all(isinstance(x, dict) for x in v)
    for k, v in data.items():
        if not isinstance(v, dict) and not is_table_array(v):
            lines.append(f"{_key(k)} = {_value(v)}")
    for k, v in data.items():
        name = f"{prefix}{_key(k)}"
        if isinstance(v, dict):
            lines += ["", f"[{name}]"]
            _table(lines, v, name + ".")
        elif is_table_array(v):
            for item in v:
                lines += ["", f"[[{name}]]"]
                _table(lines, item, name + ".")


def _number(v) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ValueError("coordinates must be finite numbers")
    return round(float(v), 4)


def edited(base: dict, zones) -> dict:
    """A copy of ``base`` with the zones' geometry replaced; names must be the configuration's own."""
    if not isinstance(zones, list) or len(zones) > MAX_ZONES:
        raise ValueError(f"zones must be a list of at most {MAX_ZONES}")
    out = copy.deepcopy(base)
    by_name = {z.get("name"): z for z in out.get("zones", []) if isinstance(z, dict)}
    for z in zones:
        if not isinstance(z, dict) or z.get("name") not in by_name:
            raise ValueError(f"unknown zone {z.get('name') if isinstance(z, dict) else z!r}")
        target = by_name[z["name"]]
        target.pop("circle", None)
        target.pop("polygon", None)
        if "circle" in z:
            c = z["circle"]
            if not isinstance(c, list) or len(c) != 3:
                raise ValueError("circle must be [x, y, r]")
            target["circle"] = [_number(v) for v in c]
        elif "polygon" in z:
            p = z["polygon"]
            if not isinstance(p, list) or not 3 <= len(p) <= MAX_VERTICES:
                raise ValueError(f"polygon must have 3..{MAX_VERTICES} vertices")
            target["polygon"] = [[_number(x), _number(y)] for x, y in p]
        else:
            raise ValueError("a zone needs circle or polygon")
    return out


def propose(base: dict | None, zones) -> dict:
    """check-config's verdict on the edited configuration, and its TOML (keys as fingerprints)."""
    if base is None:
        return {"type": "verdict", "valid": False, "key": "<view>", "rule": "no configuration loaded yet"}
    try:
        data = edited(base, zones)
        text = toml_text(data)
    except ValueError as exc:
        return {"type": "verdict", "valid": False, "key": "zones", "rule": str(exc)}
    shown = "# A proposal from the live view: check-config's verdict is in the page. Keys appear as fingerprints;\n" \
            "# paste the keys back before use. A new configuration means a restart, a new hash and a reset.\n" \
            + toml_text(redact(data))
    try:
        cfg = CellConfig.from_toml(text)
    except ConfigError as exc:
        return {"type": "verdict", "valid": False, "key": exc.key, "rule": exc.rule, "toml": shown,
                "zones": data.get("zones", [])}
    return {"type": "verdict", "valid": True, "config_hash": cfg.hash,
            "danger_distance_mm": round(cfg.danger_distance_mm, 1) if cfg.profile == "zones" else None,
            "response_time_ms": round(cfg.timing.response_time_s * 1000, 1),
            "withdrawn_guarantees": cfg.withdrawn_guarantees(), "toml": shown, "zones": data.get("zones", [])}
