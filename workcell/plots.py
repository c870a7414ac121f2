"""Pictures of a run (the ``plot`` extra, matplotlib): a cell map at every state change and a timeline.

``write_all(result, out)`` writes ``OUT/<scenario>.map-<n>-<t>ms-<STATE>.png`` and ``OUT/<scenario>.timeline.png``
(state, speed and the true nearest distance over time) and returns the paths.

A map draws what the kernel judged at that decision, from the one drawing model the live page uses too
(``workcell.view.drawing``): the run's audit log is followed by a shadow arbiter, and at each state change the
kernel's geometry is drawn: the labelled zones or the machine's stretched layers, each object's footprint and the
grid cells attributed to it (coloured by the severity it caused), its margin layers, the unobserved watched cells and
shadows beyond their allowances (unknown objects, V1), exception envelopes and shadow allowances, tag readings and
their match radii. The simulator's true bodies are drawn on top in black, labelled as such: they are what the
sensors were shown, not what the kernel judged.
"""
from __future__ import annotations

import json
from pathlib import Path

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Circle, Polygon, Rectangle  # noqa: E402

STATE_COLOUR = {"SAFE": "#2e7d32", "WARN": "#f9a825", "STOP": "#c62828", "INTERLOCK": "#6a1b9a"}
ZONE_COLOUR = {"interlock": "#6a1b9a", "danger": "#c62828", "warning": "#f9a825", "object": "#37474f",
               "stop": "#c62828"}
MAX_MAPS = 12


def drawings_at(log: Path, times_ns, config: dict | None = None) -> dict[int, dict]:
    """The drawing model of the decisions at the given ``now`` values, from the run's audit log. ``config``: the
    run's kernel configuration with its keys (the log carries key fingerprints only, C4)."""
    from workcell.view.follower import Follower
    wanted, found = set(times_ns), {}
    follower = Follower(config)
    with open(log) as f:
        for line in f:
            record = json.loads(line)
            is_wanted = record.get("type") == "decision" and record.get("now") in wanted
            frame = follower.feed(record, with_geometry=is_wanted)
            if frame is not None and is_wanted:
                found[record["now"]] = frame["drawing"]
    return found


def _poly(ax, shape: dict, **style):
    ax.add_patch(Polygon(shape["outline"], closed=True, **style))


def _cells(ax, runs, **style):
    for x0, y0, x1, y1 in runs:
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, lw=0, **style))


def draw_model(ax, model: dict) -> None:
    """Draw one drawing model (workcell.view.drawing) on a matplotlib axis, in cell metres."""
    for layer in reversed(model["layers"]):
        colour = ZONE_COLOUR.get(layer["kind"], "#455a64")
        for x0, y0, x1, y1 in layer.get("cells", []):       # the kernel's rasterisation of the layer
            ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=True, lw=0, alpha=0.08, hatch="...",
                                   color=colour))
        _poly(ax, layer["shape"], fill=True, alpha=0.10, color=colour)
        _poly(ax, layer["shape"], fill=False, lw=1.0, color=colour)
        xs = [p[0] for p in layer["shape"]["outline"]]
        ys = [p[1] for p in layer["shape"]["outline"]]
        top = max(range(len(ys)), key=lambda i: ys[i])
        ax.text(xs[top], ys[top], layer["label"], fontsize=6, color=colour, ha="center", va="bottom")
    if model.get("mask"):
        _poly(ax, model["mask"]["shape"], fill=True, color="grey", alpha=0.4)
        cx, cy = model["mask"]["shape"]["core"][0]
        ax.text(cx, cy, "masked\nenvelope", fontsize=5, ha="center", va="center")
    for u in model.get("unknown", []):
        colour = "#424242" if u["id"] == "unobserved" else "#8e24aa"
        _cells(ax, u["cells"], color=colour, alpha=0.35)
    m = model.get("machine")
    if m:
        _poly(ax, m["body"], fill=True, color="#37474f", alpha=0.8)
        ax.text(m["pose"][0], m["pose"][1], " " + m["label"], fontsize=5)
    for o in model.get("objects", []):
        colour = STATE_COLOUR.get(o["severity"], "#1565c0")
        _cells(ax, o["cells"], color=colour, alpha=0.45)
        _cells(ax, o["shadow_beyond"], color="#8e24aa", alpha=0.25)
        edge = "#d81b60" if o["human"] else "#1565c0"
        _poly(ax, o["footprint"], fill=False, lw=1.5, color=edge)
        for layer in o["layers"]:
            _poly(ax, layer["shape"], fill=False, lw=0.7, ls="--" if layer["name"] == "warning" else "-",
                  color=edge)
        if o.get("allowance"):
            a = o["allowance"]
            ax.add_patch(Circle(a["centre"], a["envelope_r"], fill=False, ls=":", lw=0.8, color="#00897b"))
            ax.add_patch(Circle(a["centre"], a["allowance_r"], fill=False, ls="--", lw=0.6, color="#00897b"))
        cx, cy = o["centroid"]
        text = f" {o['id']} ({o['class']}{', human' if o['human'] else ''})"
        text += f" in {o['zone']}: {o['severity']}" if o["zone"] else ""
        text += " EXEMPT" if o["exempt"] else ""
        ax.text(cx, cy, text, fontsize=5, color=edge)
    for t in model.get("tags", []):
        ax.plot([t["x"]], [t["y"]], "+", color="#00897b")
        ax.add_patch(Circle((t["x"], t["y"]), t["match_radius"], fill=False, ls=":", lw=0.6, color="#00897b"))
        ax.text(t["x"], t["y"], f" tag {t['tag']}" + (f" -> {t['matched']}" if t["matched"] else ""), fontsize=5,
                color="#00897b", va="top")


def cell_map(result, snap, path: Path, model: dict | None = None) -> Path:
    fig = map_figure(result, snap, model)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def map_figure(result, snap, model: dict | None):
    scen, cfg = result.scenario, result.scenario.config
    g = cfg.grid
    fig, ax = plt.subplots(figsize=(6.4, 6.4 * (g.ymax - g.ymin) / (g.xmax - g.xmin) + 1.0))
    if model is None:
        from workcell.view.drawing import static_drawing
        model = static_drawing(cfg) | {"geometry_ok": False}
    draw_model(ax, model)
    for name, kind, shape, tag in snap.bodies:
        from workcell.view.drawing import outline
        ax.add_patch(Polygon(outline(shape), closed=True, fill=False, lw=0.8, ls="-.", color="black"))
        cx, cy = shape.centroid()
        ax.text(cx, cy, f"{name} (true)" + (f" [{tag}]" if tag else "") + " ", fontsize=5, ha="right", va="top")
    ax.set_xlim(g.xmin, g.xmax)
    ax.set_ylim(g.ymin, g.ymax)
    ax.set_aspect("equal")
    reasons = ""
    if model.get("decision"):
        worst = [r for r in model["decision"]["reasons"] if r["severity"] == model["decision"]["demand"]]
        reasons = "; ".join(sorted({f"{r['reason']} {r['subject']}" for r in worst}))[:110]
    ax.set_title(f"{scen.name}  t = {snap.t_ms / 1000:.2f} s  {snap.state}\n{reasons}",
                 color=STATE_COLOUR[snap.state], fontsize=7)
    note = "" if model.get("geometry_ok") else f"\nno kernel geometry: {model.get('geometry_problem', '')}"
    ax.set_xlabel("x (m). Filled cells: grid cells the kernel attributed to an object, coloured by the severity it"
                  " caused; stippled: each zone's cells as the kernel rasterises it;\ndark grey: watched cells no fresh source observes (unknown); purple: shadow beyond the"
                  " allowance;\npink/blue outlines: reported footprints (human evidence / other); teal: exception"
                  " envelope, allowance, tags;\nblack dash-dot: the simulator's true bodies" + note, fontsize=5)
    fig.tight_layout()
    return fig


def timeline(result, path: Path) -> Path:
    ts = [t / 1000 for t, _ in result.decisions]
    order = ["SAFE", "WARN", "STOP", "INTERLOCK"]
    states = [order.index(d.state.name) for _, d in result.decisions]
    speeds = [d.speed for _, d in result.decisions]
    near = [n if n is not None else float("nan") for _, n in result.nearest]
    fig, axes = plt.subplots(3, 1, figsize=(8, 5), sharex=True)
    axes[0].step(ts, states, where="post", color="black")
    axes[0].set_yticks(range(4), order, fontsize=7)
    axes[0].set_title(result.scenario.title, fontsize=9)
    axes[1].step(ts, speeds, where="post", color="#1565c0")
    axes[1].set_ylabel("speed", fontsize=7)
    axes[1].set_ylim(-0.05, 1.05)
    axes[2].plot(ts, near, color="#c62828")
    axes[2].set_ylabel("true nearest (m)", fontsize=7)
    axes[2].set_xlabel("time (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def write_all(result, out: Path) -> list[Path]:
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    name = result.scenario.name
    for stale in out.glob(f"{name}.map-*.png"):   # a previous run's state changes would mislead
        stale.unlink()
    paths = [timeline(result, out / f"{name}.timeline.png")]
    snaps = result.snapshots[:MAX_MAPS]
    models = (drawings_at(result.log, [s.t_ms * 1_000_000 for s in snaps], result.scenario.config.raw)
              if result.log else {})
    for n, snap in enumerate(snaps):
        paths.append(cell_map(result, snap, out / f"{name}.map-{n:02d}-{snap.t_ms:06d}ms-{snap.state}.png",
                              models.get(snap.t_ms * 1_000_000)))
    return paths
