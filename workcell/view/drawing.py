"""One drawing model for every picture of a decision (DESIGN §8 "Live view").

``drawing(cfg, geometry, decision, exceptions)`` turns (configuration, the kernel's geometry for one decision, the
decision) into a plain JSON-able dict of what to draw. The PNG maps of ``make demo`` (``workcell.plots``) and the web
page both draw from it, so a picture can no longer disagree with the decision it shows: the zones and layers are the
kernel's shapes, each object carries the footprint, margins and grid cells the kernel judged it by, and the
unobserved watched cells are drawn as the unknown objects they count as (V1).

Shapes are ``{"core": [[x, y], ...], "radius": r, "outline": [[x, y], ...]}`` in cell metres (a core point with a
radius is a circle; ``outline`` is a polygon around the whole shape for renderers without rounded joins). Cell sets
are lists of ``[x0, y0, x1, y1]`` rectangles, one per run of adjacent cells in a grid row. Each machine layer also
carries ``cells``: the kernel's rasterisation of it (every cell whose square meets it, widened row by row: an
over-approximation), which is what cells attributed to an object are judged against. An object's cells can stop the
machine where they meet a zone's cells though its footprint is outside the zone's shape.
"""
from __future__ import annotations

import math

FORMAT_VERSION = 1
OUTLINE_STEPS = 72

STATE_WORDS = {"SAFE": "full configured speed", "WARN": "reduced speed", "STOP": "protective stop, no energy",
               "INTERLOCK": "latched: no energy until an accepted reset"}

REASON_WORDS = {
    "CLEAR": "nothing demands more than SAFE",
    "STARTUP": "the arbiter starts latched; an operator must reset",
    "AWAITING_RESET": "latched; waiting for an accepted reset",
    "RESET_ACCEPTED": "reset accepted: into STOP, the restart rule applies",
    "RESET_REFUSED": "reset refused",
    "HOLD_RUNNING": "clear, but the hold time with new evidence has not passed yet",
    "SOURCE_STALE": "no fresh claim from required source(s)",
    "SOURCE_LOST": "required source(s) silent for the loss timeout, or never heard",
    "CLOCK_BACKWARDS": "the host clock went backwards",
    "CYCLE_GAP": "the gap between decisions exceeded max_cycle",
    "OVERSPEED": "the machine reports more than the permitted speed",
    "OVERLAP": "an object meets a machine layer",
    "MERGED_DETECTION": "a detection extends beyond the machine's own area (counted as object-area overlap)",
    "UNOBSERVED": "watched cells no fresh source observes count as an unknown object",
    "PEOPLE_COUNT_ERROR": "the people count is above the persons seen",
    "EXCEPTION_GRANTED": "exception granted (muting)",
    "EXCEPTION_CANCELLED_HUMAN": "exception cancelled: human evidence or a merged detection",
    "EXCEPTION_CANCELLED_PERSON_NEAR": "exception cancelled: a possible person in the same or a nearer zone, "
                                       "or alongside",
    "EXCEPTION_CANCELLED_NO_DETECTOR": "exception cancelled: no fresh person detector covers it and no valid "
                                       "people-excluded declaration",
    "INTERNAL_ERROR": "internal error: latched",
}


def reason_text(reason: dict) -> str:
    """A reason (Decision JSON) in words: what, about what, how bad."""
    words = REASON_WORDS.get(reason.get("reason", ""), reason.get("reason", "?"))
    subject, detail = reason.get("subject", ""), reason.get("detail", "")
    text = f"{reason.get('severity', '?')}: {words}"
    if subject:
        text += f" [{subject}]"
    if detail:
        text += f" ({detail})"
    return text


# --- primitives ----------------------------------------------------------------------------------------------------
def shape_json(shape) -> dict:
    return {"core": [[round(x, 4), round(y, 4)] for x, y in shape.core], "radius": round(shape.radius, 4),
            "outline": [[round(x, 4), round(y, 4)] for x, y in outline(shape)]}


def outline(shape) -> list[tuple[float, float]]:
    """Points around a shape (its convex core grown by its radius), counter-clockwise, for polygon renderers: the
    core's edges pushed out by the radius, joined by arcs around each vertex. Every point lies on the true boundary,
    so the polygon is inscribed (it can only look smaller, by at most r(1 - cos(pi / OUTLINE_STEPS)))."""
    core, r = list(shape.core), shape.radius
    if r <= 0:
        return core
    if len(core) == 1:
        x, y = core[0]
        step = 2 * math.pi / OUTLINE_STEPS
        return [(x + r * math.cos(k * step), y + r * math.sin(k * step)) for k in range(OUTLINE_STEPS)]
    n, pts = len(core), []
    for i in range(n):                       # the core is counter-clockwise (a segment: both of its sides)
        px, py = core[i - 1]
        x, y = core[i]
        nx, ny = core[(i + 1) % n]
        a0 = math.atan2(-(x - px), y - py)   # outward normal of the edge arriving at this vertex
        a1 = math.atan2(-(nx - x), ny - y)   # outward normal of the edge leaving it
        while a1 < a0 - 1e-12:
            a1 += 2 * math.pi
        steps = max(1, math.ceil(OUTLINE_STEPS * (a1 - a0) / (2 * math.pi)))
        for k in range(steps + 1):
            a = a0 + (a1 - a0) * k / steps
            pts.append((x + r * math.cos(a), y + r * math.sin(a)))
    return pts


def cell_runs(grid, mask: int) -> list[list[float]]:
    """A cell set as rectangles, one per run of adjacent cells in a row."""
    runs, start, prev = [], None, None
    for index in grid.cells_of(mask):
        if start is not None and index == prev + 1 and index // grid.ncols == prev // grid.ncols:
            prev = index
            continue
        if start is not None:
            runs.append(_run_rect(grid, start, prev))
        start = prev = index
    if start is not None:
        runs.append(_run_rect(grid, start, prev))
    return runs


def _run_rect(grid, first: int, last: int) -> list[float]:
    x0, y0, _, _ = grid.cell_bounds(first)
    _, _, x1, y1 = grid.cell_bounds(last)
    return [round(x0, 4), round(y0, 4), round(x1, 4), round(y1, 4)]


# --- the model -------------------------------------------------------------------------------------------------------
def layer_label(cfg, index: int, name: str) -> str:
    """A machine layer's label: its name, kind and what meeting it means (the matrix entry)."""
    matrix = cfg.tables.matrix
    worst = max(matrix.severity(index, o) for o in range(len(matrix.object_layers)))
    if cfg.profile == "zones":
        zone = cfg.zones[index]
        return f"{zone.name} zone ({zone.kind}: {worst.name})"
    words = {"object": "machine body", "stop": "machine stop layer", "warning": "machine warning layer"}
    return f"{words.get(name, name)} ({worst.name})"


_STATIC_CACHE: dict = {}


def static_drawing(cfg) -> dict:
    """What the configuration alone says: the cell floor, the zones, the masked envelope (for the editor, and
    whenever no geometry is available). Cached per configuration hash; callers get a fresh top-level dict."""
    key = cfg.hash
    if key not in _STATIC_CACHE:
        _STATIC_CACHE.clear()
        _STATIC_CACHE[key] = _static_drawing(cfg)
    return dict(_STATIC_CACHE[key])


def _static_drawing(cfg) -> dict:
    g = cfg.grid
    out = {"version": FORMAT_VERSION, "cell": {"name": cfg.name, "profile": cfg.profile,
                                                "floor": [g.xmin, g.ymin, g.xmax, g.ymax], "res": g.res,
                                                "ncols": g.ncols, "nrows": g.nrows,
                                                "machine_position": list(cfg.machine_position)},
           "layers": [], "mask": None}
    if cfg.profile == "zones":
        out["layers"] = [{"id": f"zone:{z.name}", "name": z.name, "kind": z.kind, "index": i,
                          "label": layer_label(cfg, i, z.name), "shape": shape_json(z.shape)}
                         for i, z in enumerate(cfg.zones)]
    if cfg.mask is not None:
        out["mask"] = {"label": "robot working envelope (masked: not watched)", "shape": shape_json(cfg.mask)}
    out["watched_areas"] = [shape_json(s) for s in cfg.watched]
    return out


def drawing(cfg, geometry, decision, exceptions=()) -> dict:
    """The drawing of one decision. ``geometry`` is ``kernel_adapter.KernelGeometry`` (or None: only the
    configuration and the decision are drawn, and ``geometry_ok`` says why)."""
    out = static_drawing(cfg)
    d = decision.to_json() if hasattr(decision, "to_json") else dict(decision)
    out["decision"] = {"state": d["state"], "speed": d["speed"], "energy": d["energy"], "demand": d["demand"],
                       "counter": d["counter"], "now": d["now"], "valid_until": d["valid_until"],
                       "config_hash": d["config_hash"], "state_words": STATE_WORDS.get(d["state"], ""),
                       "reasons": [dict(r, text=reason_text(r)) for r in d["reasons"]]}
    out["exceptions"] = [{"tag": e.tag, "object": e.object, "zone": e.zone, "started_ns": e.started_ns,
                          "left_ns": e.left_ns} for e in exceptions]
    out["objects"], out["unknown"], out["tags"], out["self_detections"], out["machine"] = [], [], [], [], None
    out["geometry_ok"] = bool(geometry is not None and geometry.consistent)
    out["geometry_problem"] = "" if out["geometry_ok"] else (geometry.problem if geometry is not None else
                                                             "no kernel geometry for this decision")
    if not out["geometry_ok"]:
        return out
    severity_of = _severity_by_subject(d["reasons"])
    grid = cfg.grid
    for layer, cells in zip(out["layers"], geometry.layer_cells):
        layer["cells"] = cell_runs(grid, cells)
    if cfg.profile == "blockade":
        out["layers"] = [{"id": f"machine:{name}", "name": name, "kind": name, "index": i,
                          "label": layer_label(cfg, i, name), "shape": shape_json(shape),
                          "cells": cell_runs(grid, cells)}
                         for i, (name, shape, cells) in enumerate(zip(geometry.layer_names, geometry.layer_shapes,
                                                                      geometry.layer_cells))]
        if geometry.machine_pose is not None:
            x, y, heading, speed = geometry.machine_pose
            out["machine"] = {"pose": [x, y, heading], "reported_speed_mps": speed,
                              "stop_stretch_m": round(geometry.stop_stretch_m, 4),
                              "label": f"machine (reported {speed:.2f} m/s; stop layer reaches "
                                       f"{geometry.stop_stretch_m:.2f} m ahead of the body)",
                              "body": shape_json(geometry.machine_body),
                              "own_area": shape_json(geometry.own_area) if geometry.own_area else None}
    elif geometry.own_area is not None:
        out["own_area"] = {"label": "machine's own area (+ self tolerance)", "shape": shape_json(geometry.own_area)}
    names, obj_names = geometry.layer_names, geometry.object_layer_names
    for o in geometry.objects:
        exempt = o.ident in geometry.exempt
        zone = o.zone if 0 <= o.zone < len(names) else None       # the kernel's zone_of (NO_ZONE: none)
        layers = [{"name": n, "margin_m": round(m, 4), "shape": shape_json(s)}
                  for n, m, s in zip(obj_names, o.margins_m, o.object_layers)][1:]   # [0] is the footprint
        out["objects"].append({
            "id": o.ident, "source": o.source, "class": o.cls, "human": o.human, "merged": o.merged,
            "footprint": shape_json(o.body), "centroid": [round(v, 4) for v in o.body.centroid()],
            "margins_m": [round(m, 4) for m in o.margins_m], "layers": layers,
            "cells": cell_runs(grid, o.cells), "n_cells": bin(o.cells).count("1"),
            "shadow_beyond": cell_runs(grid, o.shadow_beyond),
            "zone": names[zone] if zone is not None else None,
            "meets": [[names[m], obj_names[k]] for m, k in sorted(o.pairs)],
            "severity": "SAFE" if exempt else severity_of.get(o.ident, "SAFE"),
            "tag": o.tag, "candidate": o.candidate, "exempt": exempt, "near": sorted(o.near),
            "detector_covers": o.detector_covers,
            "allowance": None if o.allowance is None else {
                "centre": [round(o.allowance[0], 4), round(o.allowance[1], 4)],
                "envelope_r": o.allowance[2], "allowance_r": o.allowance[3],
                "envelope_needed_m": round(o.envelope_needed_m, 4),
                "label": f"tag {o.tag}: envelope {o.allowance[2]} m, shadow allowance to {o.allowance[3]} m"},
        })
    for ident, mask, pairs in geometry.unknown:
        out["unknown"].append({"id": ident, "cells": cell_runs(grid, mask), "n_cells": bin(mask).count("1"),
                               "meets": [[names[m], obj_names[k]] for m, k in sorted(pairs)],
                               "severity": severity_of.get(ident, "SAFE"),
                               "label": "unobserved watched cells (unknown object)" if ident == "unobserved"
                               else f"shadow beyond the allowance of {ident.split(':', 1)[-1]} (unknown)"})
    for t in geometry.tags:
        out["tags"].append({"tag": t.tag, "x": round(t.x, 4), "y": round(t.y, 4), "dispersion": t.dispersion,
                            "match_radius": round(t.match_radius, 4), "matched": t.matched,
                            "exception": t.has_exception})
    out["self_detections"] = [{"id": i, "source": s, "footprint": shape_json(b)} for i, s, b in
                              geometry.self_detections]
    out["not_fresh"] = [{"id": i, "source": s, "footprint": shape_json(b),
                         "label": f"{i}: its source is not fresh (no evidence; the source's staleness decides)"}
                        for i, s, b in geometry.not_fresh]
    out["stale_sources"], out["lost_sources"] = list(geometry.stale), list(geometry.lost)
    return out


def _severity_by_subject(reasons) -> dict:
    order = ["SAFE", "WARN", "STOP", "INTERLOCK"]
    worst: dict = {}
    for r in reasons:
        if r["reason"] in ("OVERLAP", "MERGED_DETECTION", "UNOBSERVED"):
            s = r["subject"]
            if order.index(r["severity"]) > order.index(worst.get(s, "SAFE")):
                worst[s] = r["severity"]
    return worst


def nearest_distance(cfg, model: dict) -> float | None:
    """The nearest reported object to the machine (its masked envelope, position or body), as drawn: the distance
    the page's timeline plots. Uses models.geometry on the drawn footprints."""
    from models.geometry import Shape, distance
    if cfg.profile == "zones":
        hazard = cfg.mask if cfg.mask is not None else Shape.circle(*cfg.machine_position, 0.0)
    elif model.get("machine"):
        hazard = Shape(tuple(tuple(p) for p in model["machine"]["body"]["core"]), model["machine"]["body"]["radius"])
    else:
        return None
    ds = [distance(hazard, Shape(tuple(tuple(p) for p in o["footprint"]["core"]), o["footprint"]["radius"]))
          for o in model.get("objects", [])]
    return round(min(ds), 3) if ds else None
