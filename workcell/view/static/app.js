// safeconfirm live view: draws the drawing model (workcell/view/drawing.py) the server sends over one WebSocket.
// Read-only: the page only ever asks for data (a replay frame, check-config's verdict on a proposal).
// Map coordinates: SVG user units are cell metres with y negated (x right, y up on screen): (x, y) -> (x, -y).
"use strict";

const $ = (id) => document.getElementById(id);
const SVGNS = "http://www.w3.org/2000/svg";
const COLOURS = { SAFE: "#2e7d32", WARN: "#f9a825", STOP: "#c62828", INTERLOCK: "#6a1b9a" };
const LEVEL = { SAFE: 0, WARN: 1, STOP: 2, INTERLOCK: 3 };
// figures for the benchmark (make bench-view): per frame drawn, [decision counter, wall time, objects, draw ms]
const stats = { renderMs: [], latencyMs: [], drawn: [], frames: 0 };
window.__viewStats = stats;

let meta = null, frame = null, ws = null, timeline = [], index = null, current = 0, playing = null;
let proposal = null, lastVerdict = null, proposeTimer = null, drag = null, lastFrameAt = 0, connected = false;
const STALE_MS = 1500;   // a live page without an update for this long says so: an old SAFE must not look current

const esc = (s) => String(s).replace(/[&<>"']/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;" }[c]));
const f3 = (v) => (Math.round(v * 1000) / 1000).toString();
const pts = (outline) => outline.map(([x, y]) => `${f3(x)},${f3(-y)}`).join(" ");

function shapeSvg(shape, cls, id) {
  const idAttr = id ? ` id="${esc(id)}"` : "";
  if (shape.core.length === 1 && shape.radius > 0) {
    const [x, y] = shape.core[0];
    return `<circle${idAttr} class="${cls}" cx="${f3(x)}" cy="${f3(-y)}" r="${f3(shape.radius)}"/>`;
  }
  return `<polygon${idAttr} class="${cls}" points="${pts(shape.outline)}"/>`;
}

function topOf(shape) {
  let best = shape.outline[0];
  for (const p of shape.outline) if (p[1] > best[1]) best = p;
  return best;
}

function cellsSvg(runs, cls) {
  return runs.map(([x0, y0, x1, y1]) =>
    `<rect class="cell ${cls}" x="${f3(x0)}" y="${f3(-y1)}" width="${f3(x1 - x0)}" height="${f3(y1 - y0)}"/>`).join("");
}

// --- the map ---------------------------------------------------------------------------------------------------
function drawMap(model) {
  const svg = $("map");
  const [xmin, ymin, xmax, ymax] = model.cell.floor;
  svg.setAttribute("viewBox", `${xmin} ${-ymax} ${xmax - xmin} ${ymax - ymin}`);
  svg.dataset.now = model.decision ? model.decision.now : "";
  svg.dataset.state = model.decision ? model.decision.state : "";
  const out = [`<rect x="${xmin}" y="${-ymax}" width="${xmax - xmin}" height="${ymax - ymin}" fill="#fff"/>`];
  const labels = [];
  for (const layer of [...model.layers].reverse()) {
    const cls = model.cell.profile === "zones" ? `zone zone-${layer.kind}` : "zone layer-machine";
    out.push(shapeSvg(layer.shape, cls, `zone-${layer.name}`));
    if (layer.cells) out.push(`<g class="zonecells zonecells-${esc(layer.kind)}" data-zone="${esc(layer.name)}">${cellsSvg(layer.cells, "zonecell")}</g>`);
    const [tx, ty] = topOf(layer.shape);
    labels.push(`<text class="label" data-zone="${esc(layer.name)}" x="${f3(tx)}" y="${f3(-ty - 0.05)}" text-anchor="middle">${esc(layer.label)}</text>`);
  }
  if (model.mask) {
    out.push(shapeSvg(model.mask.shape, "mask", "mask"));
  }
  for (const u of model.unknown || []) out.push(`<g class="unknownobj" data-id="${esc(u.id)}">${cellsSvg(u.cells, u.id === "unobserved" ? "unknown" : "shadow")}</g>`);
  if (model.machine) {
    const m = model.machine;
    out.push(shapeSvg(m.body, "machine", "machine"));
    labels.push(`<text class="objlabel" x="${f3(m.pose[0])}" y="${f3(-m.pose[1])}">${esc(m.label)}</text>`);
  }
  const placed = [];
  for (const o of model.objects || []) {
    const who = o.human ? "human" : "other";
    const g = [`<g class="object" data-id="${esc(o.id)}" data-severity="${o.severity}">`,
      cellsSvg(o.cells, "sev-" + o.severity), cellsSvg(o.shadow_beyond, "shadow"),
      shapeSvg(o.footprint, `footprint ${who}`)];
    for (const l of o.layers) g.push(shapeSvg(l.shape, `objlayer ${who}`));
    if (o.allowance) {
      const [cx, cy] = o.allowance.centre;
      g.push(`<circle class="allow" cx="${f3(cx)}" cy="${f3(-cy)}" r="${f3(o.allowance.envelope_r)}"/>`);
      g.push(`<circle class="allow" cx="${f3(cx)}" cy="${f3(-cy)}" r="${f3(o.allowance.allowance_r)}"/>`);
    }
    g.push(`<circle class="marker ${who}" data-id="${esc(o.id)}" cx="${f3(o.centroid[0])}" cy="${f3(-o.centroid[1])}" r="0.08"/>`);
    g.push("</g>");
    out.push(g.join(""));
    const [lx, ly] = freeSpot(placed, o.centroid[0] + 0.12, o.centroid[1]);
    labels.push(`<text class="objlabel" x="${f3(lx)}" y="${f3(-ly)}">${esc(o.id)} ${o.zone ? "in " + esc(o.zone) + ": " : ""}${o.severity}${o.exempt ? " EXEMPT" : ""}</text>`);
  }
  for (const t of model.tags || []) {
    out.push(`<circle class="tagr" cx="${f3(t.x)}" cy="${f3(-t.y)}" r="${f3(t.match_radius)}"/>`);
    out.push(`<circle class="tag" data-tag="${esc(t.tag)}" cx="${f3(t.x)}" cy="${f3(-t.y)}" r="0.05"/>`);
    labels.push(`<text class="objlabel" x="${f3(t.x + 0.08)}" y="${f3(-t.y + 0.2)}" fill="#00897b">tag ${esc(t.tag)}${t.matched ? " → " + esc(t.matched) : ""}</text>`);
  }
  // everything is clipped to the cell floor: the viewport's letterbox around it shows nothing
  const clip = `<defs><clipPath id="floorclip"><rect x="${xmin}" y="${-ymax}" width="${xmax - xmin}" height="${ymax - ymin}"/></clipPath></defs>`;
  svg.innerHTML = `${clip}<g clip-path="url(#floorclip)">${out.join("")}${labels.join("")}</g>` + (proposal ? proposalSvg() : "");
}

// object labels at the same place (two sources seeing one person) are stacked, not overprinted
function freeSpot(placed, x, y) {
  while (placed.some(([px, py]) => Math.abs(px - x) < 1.0 && Math.abs(py - y) < 0.18)) y -= 0.2;
  placed.push([x, y]);
  return [x, y];
}

// --- banner, reasons, muting, sources, configuration ------------------------------------------------------------
function drawPanels(f) {
  const d = f.drawing.decision;
  const banner = $("banner");
  banner.dataset.state = d.state;
  $("state").textContent = d.state;
  $("speed").textContent = `speed ${Math.round(d.speed * 100)} %`;
  $("energy").textContent = d.energy ? "energy ON" : "energy OFF";
  const out = f.drawing.output;
  const withheld = out && out.energy !== d.energy ? ` · published: energy ${out.energy ? "ON" : "OFF"} (${out.serve_reasons.join(", ")})` : "";
  $("statewords").textContent = d.state_words + (d.demand !== d.state ? ` (demand ${d.demand})` : "") + withheld;
  $("reasons").innerHTML = d.reasons.map((r) => `<li class="sev-${r.severity}" data-reason="${esc(r.reason)}">${esc(r.text)} <small>${esc(r.requirement)}</small></li>`).join("");
  const problem = $("geometry-problem");
  const chain = meta && meta.replay && meta.chain_ok === false ? `Audit log hash chain broken (${meta.chain_problem}). ` : "";
  problem.hidden = f.drawing.geometry_ok && !chain;
  problem.textContent = chain + (f.drawing.geometry_ok ? "" : "Drawing limited: " + f.drawing.geometry_problem);
  const ex = f.drawing.exceptions || [];
  $("muting").dataset.active = ex.length ? "true" : "false";
  $("muting-none").hidden = ex.length > 0;
  $("exceptions").innerHTML = ex.map((e) => `<li class="exception" data-tag="${esc(e.tag)}" data-left-ms="${Math.round(e.left_ns / 1e6)}">tag ${esc(e.tag)} on ${esc(e.object)}${e.zone ? " in " + esc(e.zone) : ""}: <b>${(e.left_ns / 1e9).toFixed(1)} s</b> left</li>`).join("");
  const rows = (f.sources || []).map((s) => {
    const age = s.age_ms === null ? "never heard" : `${s.age_ms} ms`;
    const scale = s.loss_timeout_ms * 1.2;
    const w = s.age_ms === null ? 100 : Math.min(100, (100 * s.age_ms) / scale);
    const rej = Object.entries(s.rejected).map(([k, v]) => `${esc(k)} ${v}`).join(", ") || "—";
    return `<tr data-source="${esc(s.id)}"><td>${esc(s.id)}<br><small>${esc(s.role)}${s.required ? ", required" : ""}</small></td>
      <td>${age} / ${s.ttl_ms} / ${s.loss_timeout_ms}<div class="agebar"><i style="width:${w}px"></i><b style="left:${(100 * s.ttl_ms) / scale}px"></b><b class="loss" style="left:${(100 * s.loss_timeout_ms) / scale}px"></b></div></td>
      <td class="${s.status}">${s.status}</td><td>${s.epoch ?? "—"}</td><td>${rej}</td></tr>`;
  });
  $("sources").tBodies[0].innerHTML = rows.join("");
}

function drawMeta(m) {
  if (m.error) {
    const p = $("geometry-problem");
    p.hidden = false;
    p.textContent = m.error;
    $("cellname").textContent = m.title || "?";
    return;
  }
  $("cellname").textContent = `${m.name}${m.title ? " — " + m.title : ""}`;
  $("hash").textContent = m.config_hash;
  $("restart").textContent = m.restart_mode;
  $("sdist").textContent = m.danger_distance_mm ? `${m.danger_distance_mm} mm (ΣT ${m.response_time_ms} ms)` : `ΣT ${m.response_time_ms} ms`;
  const w = m.withdrawn_guarantees || [];
  $("withdrawn").innerHTML = w.length ? w.map((g) => `<li>${esc(g)}</li>`).join("") : "<li>none</li>";
  $("replay").hidden = !m.replay;
  if (m.replay && m.chain_ok === false) {
    const p = $("geometry-problem");
    p.hidden = false;
    p.textContent = `Audit log ${m.log}: hash chain broken (${m.chain_problem}); only the records before the break are shown.`;
  }
  $("editor").hidden = !m.editing || m.profile !== "zones";
  if (m.editing) setupEditor(m);
  if (!frame && m.static) drawMap(Object.assign({ objects: [], unknown: [], tags: [] }, m.static));
  import("./view3d.js").then((mod) => mod.setup($("view3d"), $("view3d-note"), m)).catch((e) => { $("view3d-note").textContent = "3D view unavailable: " + e.message; });
}

// --- the timeline: state band, speed, nearest distance (last 30 s) ----------------------------------------------
function drawTimeline() {
  const c = $("timeline"), g = c.getContext("2d");
  const W = c.width, H = c.height;
  g.clearRect(0, 0, W, H);
  if (!timeline.length) return;
  const tEnd = timeline[timeline.length - 1].t_ns, span = 30e9, tStart = tEnd - span;
  const X = (t) => ((t - tStart) / span) * (W - 40) + 30;
  const pts = timeline.filter((p) => p.t_ns >= tStart);
  for (let i = 0; i < pts.length; i++) {
    const x0 = X(pts[i].t_ns), x1 = i + 1 < pts.length ? X(pts[i + 1].t_ns) : W - 10;
    g.fillStyle = COLOURS[pts[i].state];
    g.fillRect(x0, 4, Math.max(1, x1 - x0), 16);
  }
  g.strokeStyle = "#1565c0"; g.beginPath();
  pts.forEach((p, i) => { const y = 140 - p.speed * 100; i ? g.lineTo(X(p.t_ns), y) : g.moveTo(X(p.t_ns), y); });
  g.stroke();
  g.strokeStyle = "#c62828"; g.beginPath(); let pen = false;
  for (const p of pts) {
    if (p.nearest_m === null || p.nearest_m === undefined) { pen = false; continue; }
    const y = 140 - Math.min(p.nearest_m, 6) / 6 * 100;
    pen ? g.lineTo(X(p.t_ns), y) : g.moveTo(X(p.t_ns), y); pen = true;
  }
  g.stroke();
  g.fillStyle = "#000"; g.font = "10px sans-serif";
  g.fillText("state", 0, 16); g.fillText("speed (blue) / nearest 0-6 m (red)", 34, 34);
  g.fillText(`${(tEnd / 1e9).toFixed(1)} s`, W - 45, H - 4);
}

// --- frames --------------------------------------------------------------------------------------------------------
function onFrame(f) {
  const t0 = performance.now();
  lastFrameAt = Date.now();
  frame = f;
  if (f.points && f.points.length) { timeline.push(...f.points); if (timeline.length > 4000) timeline.splice(0, timeline.length - 4000); }
  drawMap(f.drawing);
  drawPanels(f);
  drawTimeline();
  import("./view3d.js").then((mod) => mod.update(f)).catch(() => {});
  const t1 = performance.now();
  stats.renderMs.push(t1 - t0);
  if (f.offered_wall_ms) stats.latencyMs.push(Date.now() - f.offered_wall_ms);
  if (f.drawing.decision) stats.drawn.push([f.drawing.decision.counter, Date.now(), (f.drawing.objects || []).length, t1 - t0]);
  for (const k of ["renderMs", "latencyMs", "drawn"]) if (stats[k].length > 20000) stats[k].splice(0, 10000);
  stats.frames += 1;
  stats.lastObjects = (f.drawing.objects || []).length;
  if (index) {
    $("position").textContent = `decision ${f.n + 1} of ${index.length}, t = ${(f.t_ns / 1e9).toFixed(2)} s`;
    $("scrub").value = f.n;
    current = f.n;
  }
}

function onMessage(ev) {
  const msg = JSON.parse(ev.data);
  if (msg.type === "meta") { meta = msg; drawMeta(msg); }
  else if (msg.type === "frame") onFrame(msg);
  else if (msg.type === "history") { timeline = msg.points.slice(-4000); drawTimeline(); }
  else if (msg.type === "index") setupReplay(msg.decisions);
  else if (msg.type === "verdict") showVerdict(msg);
  else if (msg.type === "error") console.warn("view:", msg.error);
}

function connect() {
  const url = new URL("ws", location.href);
  url.protocol = location.protocol === "https:" ? "wss:" : "ws:";
  url.search = location.search;
  ws = new WebSocket(url);
  ws.onopen = () => { connected = true; $("conn").dataset.state = "open"; $("conn").textContent = "live"; };
  ws.onclose = () => { connected = false; $("conn").dataset.state = "closed"; $("conn").textContent = "disconnected (reload to retry)"; checkStale(); };
  ws.onmessage = onMessage;
}

// --- replay: scrubber, step, play, next state change ---------------------------------------------------------------
function request(n) { if (ws && ws.readyState === 1 && index && n >= 0 && n < index.length) ws.send(JSON.stringify({ op: "frame", i: n })); }
function setupReplay(decisions) {
  index = decisions;
  timeline = decisions.map((d) => ({ t_ns: d.t_ns, state: d.state, speed: d.speed, nearest_m: d.nearest_m }));
  $("replay").hidden = false;
  const scrub = $("scrub");
  scrub.max = Math.max(0, decisions.length - 1);
  scrub.oninput = () => request(Number(scrub.value));
  $("prev").onclick = () => request(current - 1);
  $("next").onclick = () => request(current + 1);
  $("nextchange").onclick = () => {
    const here = index[current].state;
    const k = index.findIndex((d, i) => i > current && d.state !== here);
    if (k >= 0) request(k);
  };
  $("play").onclick = () => {
    if (playing) { clearInterval(playing); playing = null; $("play").textContent = "▶ play"; return; }
    $("play").textContent = "❚❚ pause";
    playing = setInterval(() => { if (current + 1 >= index.length) { clearInterval(playing); playing = null; $("play").textContent = "▶ play"; } else request(current + 1); }, 50);
  };
  request(0);
}

// --- zone editing: a proposal, checked by check-config, never applied ----------------------------------------------
function setupEditor(m) {
  const layers = m.static.layers;
  proposal = layers.map((l) => l.shape.core.length === 1 ? { name: l.name, circle: [l.shape.core[0][0], l.shape.core[0][1], l.shape.radius] }
    : { name: l.name, polygon: l.shape.core.map((p) => [p[0], p[1]]) });
  const fields = proposal.map((z, i) => z.circle
    ? `<label>${esc(z.name)} radius (m) <input type="number" step="0.05" min="0.05" data-zone="${i}" value="${z.circle[2]}"></label><br>`
    : `<div>${esc(z.name)}: drag its vertices</div>`);
  $("zonefields").innerHTML = fields.join("");
  for (const input of $("zonefields").querySelectorAll("input")) {
    input.oninput = () => { const z = proposal[Number(input.dataset.zone)]; z.circle[2] = Number(input.value); changed(); };
  }
  $("editmode").onchange = () => { if (frame) drawMap(frame.drawing); else drawMap(Object.assign({ objects: [], unknown: [], tags: [] }, m.static)); };
  $("download").onclick = () => {
    if (!lastVerdict || !lastVerdict.toml) return;
    const a = document.createElement("a");
    a.href = URL.createObjectURL(new Blob([lastVerdict.toml], { type: "application/toml" }));
    a.download = `${m.name}.proposal.toml`;
    a.click();
  };
  const svg = $("map");
  svg.onpointerdown = (ev) => {
    const h = ev.target.closest(".handle");
    if (!h) return;
    drag = { zone: Number(h.dataset.zone), vertex: Number(h.dataset.vertex) };
    svg.setPointerCapture(ev.pointerId);
  };
  svg.onpointermove = (ev) => {
    if (!drag) return;
    const p = svg.createSVGPoint(); p.x = ev.clientX; p.y = ev.clientY;
    const q = p.matrixTransform(svg.getScreenCTM().inverse());
    const x = q.x, y = -q.y, z = proposal[drag.zone];
    if (z.circle) { z.circle[2] = Math.max(0.05, Math.round(Math.hypot(x - z.circle[0], y - z.circle[1]) * 100) / 100); const inp = $("zonefields").querySelector(`input[data-zone="${drag.zone}"]`); if (inp) inp.value = z.circle[2]; }
    else z.polygon[drag.vertex] = [Math.round(x * 100) / 100, Math.round(y * 100) / 100];
    changed();
  };
  svg.onpointerup = () => { drag = null; };
}

function proposalSvg() {
  if (!$("editmode") || !$("editmode").checked) return "";
  const out = [];
  proposal.forEach((z, i) => {
    if (z.circle) {
      const [cx, cy, r] = z.circle;
      out.push(`<circle class="proposal" data-proposal="${esc(z.name)}" cx="${f3(cx)}" cy="${f3(-cy)}" r="${f3(r)}"/>`);
      out.push(`<circle class="handle" data-zone="${i}" data-vertex="0" cx="${f3(cx)}" cy="${f3(-(cy + r))}" r="0.12"/>`);
    } else {
      out.push(`<polygon class="proposal" data-proposal="${esc(z.name)}" points="${z.polygon.map(([x, y]) => `${f3(x)},${f3(-y)}`).join(" ")}"/>`);
      z.polygon.forEach(([x, y], k) => out.push(`<circle class="handle" data-zone="${i}" data-vertex="${k}" cx="${f3(x)}" cy="${f3(-y)}" r="0.12"/>`));
    }
  });
  return out.join("");
}

function changed() {
  if (frame) drawMap(frame.drawing); else if (meta) drawMap(Object.assign({ objects: [], unknown: [], tags: [] }, meta.static));
  clearTimeout(proposeTimer);
  proposeTimer = setTimeout(() => { if (ws && ws.readyState === 1) ws.send(JSON.stringify({ op: "propose", zones: proposal })); }, 150);
}

function showVerdict(v) {
  lastVerdict = v;
  const el = $("verdict");
  el.dataset.valid = v.valid ? "true" : "false";
  el.textContent = v.valid
    ? `check-config: valid. ISO 13855 S = ${v.danger_distance_mm} mm for ΣT = ${v.response_time_ms} ms.\nnew hash ${v.config_hash.slice(0, 16)}… (a restart and a reset would be needed)`
    : `check-config refuses: ${v.key}: ${v.rule}`;
  $("download").disabled = !v.toml;
}

// A live page that stops receiving updates marks the banner stale (it keeps the last state, struck through):
// the page is not a safety device, but it must never let an old SAFE look current.
function checkStale() {
  if (index || !frame) return;                      // a replay is never "stale"; nothing shown yet
  const age = Date.now() - lastFrameAt;
  const stale = !connected || age > STALE_MS;
  const banner = $("banner");
  banner.dataset.stale = stale ? "true" : "false";
  $("stalenote").hidden = !stale;
  $("stalenote").textContent = stale ? `NO UPDATE for ${(age / 1000).toFixed(1)} s${connected ? "" : " (disconnected)"}: the state shown is old` : "";
}
setInterval(checkStale, 250);

connect();
