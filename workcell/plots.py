"""Pictures of a run (the ``plot`` extra, matplotlib): a cell map at every state change and a timeline.

``write_all(result, out)`` writes ``OUT/<scenario>.map-<n>-<t>ms-<STATE>.png`` (zones or the AGV's body, the watched
floor not observed, the objects the adapters reported, the bodies' true footprints, the tag readings) and
``OUT/<scenario>.timeline.png`` (state, speed and the true nearest distance over time). Returns the paths.
"""
from __future__ import annotations

from pathlib import Path

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Circle, Polygon  # noqa: E402

STATE_COLOUR = {"SAFE": "#2e7d32", "WARN": "#f9a825", "STOP": "#c62828", "INTERLOCK": "#6a1b9a"}
MAX_MAPS = 12


def _outline(shape):
    """Points around a Shape (hull core grown by its radius), for drawing."""
    import math
    pts = list(shape.core)
    r = shape.radius
    if r <= 0:
        return pts
    out = []
    for x, y in pts:
        for k in range(16):
            a = 2 * math.pi * k / 16
            out.append((x + r * math.cos(a), y + r * math.sin(a)))
    from models.geometry import Shape
    return list(Shape.hull(out).core)


def _blockade_spaces(ax, cfg, snap) -> None:
    """Seed 000 Fig. 5: the machine's stop and warning layers and every object's, as the kernel builds them."""
    from kernel.abstract import CellGeometry, oriented_rectangle
    from models.blockade import machine_blockade
    geo = CellGeometry(cfg)
    if snap.machine is not None:
        x, y, heading, speed = snap.machine
        spec = cfg.machine
        body = oriented_rectangle(x, y, heading, spec.length_m, spec.width_m)
        stretch = max(speed, cfg.safe_speed * spec.max_speed_mps)   # as the kernel: max(reported, permitted)
        layers = machine_blockade(body, heading, stretch, spec.reaction_time_s, spec.deceleration_mps2,
                                  spec.stop_margin_m, spec.warning_margin_m, spec.warning_time_s)
        for shape, style in ((layers.stop, "-"), (layers.warning, "--")):
            ax.add_patch(Polygon(_outline(shape), closed=True, fill=False, lw=1, ls=style, color="#37474f"))
    from models.geometry import contains
    own = None
    if snap.machine is not None:
        own = body.dilate(cfg.self_tolerance_m)
    for src, shape, human in snap.objects:
        if own is not None and contains(own, shape):
            continue   # the machine's own detection: the kernel ignores it (seed 000 §2.4)
        layers = geo.person_layers(shape, "human" if human else "unknown")
        for layer, style in ((layers.stop, "-"), (layers.warning, "--")):
            ax.add_patch(Polygon(_outline(layer), closed=True, fill=False, lw=0.8, ls=style,
                                 color="#d81b60" if human else "#1565c0"))


def cell_map(result, snap, path: Path) -> Path:
    scen, cfg = result.scenario, result.scenario.config
    g = cfg.grid
    fig, ax = plt.subplots(figsize=(6, 6 * (g.ymax - g.ymin) / (g.xmax - g.xmin) + 0.6))
    for z in reversed(cfg.zones):
        ax.add_patch(Polygon(_outline(z.shape), closed=True, fill=True, alpha=0.12,
                             color="#c62828" if z.kind != "warning" else "#f9a825", label=f"zone {z.name}"))
    if cfg.mask is not None:
        ax.add_patch(Polygon(_outline(cfg.mask), closed=True, fill=True, color="grey", alpha=0.4,
                             label="robot envelope (masked)"))
    unobserved = 0
    for index in range(g.ncells):
        if not (snap.coverage >> index) & 1:
            unobserved += 1
            x0, y0, x1, y1 = g.cell_bounds(index)
            ax.add_patch(Polygon([(x0, y0), (x1, y0), (x1, y1), (x0, y1)], closed=True, color="#9e9e9e",
                                 alpha=0.25, lw=0))
    for src, shape, human in snap.objects:
        ax.add_patch(Polygon(_outline(shape), closed=True, fill=False, lw=1.5,
                             color="#d81b60" if human else "#1565c0"))
    if cfg.profile == "blockade":
        _blockade_spaces(ax, cfg, snap)
    for name, kind, shape, tag in snap.bodies:
        ax.add_patch(Polygon(_outline(shape), closed=True, fill=True, color="black", alpha=0.5))
        cx, cy = shape.centroid()
        ax.text(cx, cy, f" {name}" + (f" [{tag}]" if tag else ""), fontsize=7)
    if snap.agv is not None:
        ax.add_patch(Polygon(_outline(snap.agv), closed=True, fill=True, color="#37474f", alpha=0.8))
        cx, cy = snap.agv.centroid()
        ax.text(cx, cy, " AGV", fontsize=7)
    for tag, x, y, disp in snap.tags:
        ax.add_patch(Circle((x, y), disp, fill=False, color="#00897b", lw=1))
        ax.plot([x], [y], "+", color="#00897b")
    ax.set_xlim(g.xmin, g.xmax)
    ax.set_ylim(g.ymin, g.ymax)
    ax.set_aspect("equal")
    ax.set_title(f"{scen.name}  t = {snap.t_ms / 1000:.2f} s  {snap.state}", color=STATE_COLOUR[snap.state],
                 fontsize=9)
    ax.set_xlabel("x (m); grey: floor no fresh camera observes; blue: reported objects,\n"
                  "pink: human evidence; black: true bodies; green: tags"
                  + ("; lines: stop layer, dashes: warning layer (seed 000 Fig. 5)" if cfg.profile == "blockade"
                     else ""), fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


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
    axes[2].set_ylabel("nearest (m)", fontsize=7)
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
    for n, snap in enumerate(result.snapshots[:MAX_MAPS]):
        paths.append(cell_map(result, snap, out / f"{name}.map-{n:02d}-{snap.t_ms:06d}ms-{snap.state}.png"))
    return paths
