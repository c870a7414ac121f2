// Seed 002's 3D view: the zones as volumes, the objects as the kernel judged their footprints, and the keypoint
// adapter's 3D keypoints when the feed carries them. three.js r169 is vendored (static/vendor); no CDN.
// Axes: three.js x = cell x, three.js z = -cell y, three.js y = height above the floor.
let THREE = null, renderer = null, scene = null, camera = null, dynamic = null, ready = false;
const ZONE_COLOUR = { danger: 0xc62828, warning: 0xf9a825, interlock: 0x6a1b9a };
const ZONE_HEIGHT_M = 2.0;

function webglAvailable() {
  try {
    const c = document.createElement("canvas");
    return !!(c.getContext("webgl2") || c.getContext("webgl"));
  } catch (e) { return false; }
}

function prism(outline, height, material) {
  const shape = new THREE.Shape(outline.map(([x, y]) => new THREE.Vector2(x, y)));
  const geom = new THREE.ExtrudeGeometry(shape, { depth: height, bevelEnabled: false, curveSegments: 4 });
  const mesh = new THREE.Mesh(geom, material);
  mesh.rotation.x = -Math.PI / 2;        // shape's (x, y) in the floor plane, extruded upwards
  return mesh;
}

export async function setup(container, note, meta) {
  if (ready || renderer) return;
  if (!webglAvailable()) { note.textContent = "3D view needs WebGL, which this browser does not offer."; return; }
  THREE = await import("./vendor/three.module.min.js");
  renderer = new THREE.WebGLRenderer({ antialias: true });
  renderer.setSize(container.clientWidth || 300, container.clientHeight || 280);
  container.appendChild(renderer.domElement);
  scene = new THREE.Scene();
  scene.background = new THREE.Color(0xeceff1);
  const [xmin, ymin, xmax, ymax] = meta.static.cell.floor;
  const cx = (xmin + xmax) / 2, cy = (ymin + ymax) / 2, span = Math.max(xmax - xmin, ymax - ymin);
  camera = new THREE.PerspectiveCamera(45, (container.clientWidth || 300) / (container.clientHeight || 280), 0.1, 100);
  camera.position.set(cx + span * 0.2, span * 0.9, -cy + span * 1.1);
  camera.lookAt(cx, 0, -cy);
  scene.add(new THREE.AmbientLight(0xffffff, 0.7));
  const sun = new THREE.DirectionalLight(0xffffff, 0.8); sun.position.set(2, 6, 3); scene.add(sun);
  const floor = new THREE.Mesh(new THREE.PlaneGeometry(xmax - xmin, ymax - ymin),
    new THREE.MeshLambertMaterial({ color: 0xffffff }));
  floor.rotation.x = -Math.PI / 2; floor.position.set(cx, 0, -cy); scene.add(floor);
  for (const layer of meta.static.layers) {
    const mat = new THREE.MeshLambertMaterial({ color: ZONE_COLOUR[layer.kind] || 0x455a64, transparent: true, opacity: 0.12, depthWrite: false });
    scene.add(prism(layer.shape.outline, ZONE_HEIGHT_M, mat));
  }
  if (meta.static.mask) scene.add(prism(meta.static.mask.shape.outline, 1.2, new THREE.MeshLambertMaterial({ color: 0x9e9e9e })));
  dynamic = new THREE.Group(); scene.add(dynamic);
  // read-only handles for inspection (the browser tests read the scene graph): nothing here feeds back
  window.__view3d = { scene, dynamic, drawn: null, draws: 0, history: [] };
  ready = true;
  note.textContent = "zones as 2 m volumes; objects as judged footprints; spheres: 3D keypoints (when the feed has them)";
  renderer.render(scene, camera);
}

let lastDrawn = 0;
export function update(frame) {
  if (!ready) return;
  const t = performance.now();
  if (t - lastDrawn < 200) return;       // 5 updates per second: software WebGL is costly, the map is the live part
  lastDrawn = t;
  for (const child of [...dynamic.children]) { dynamic.remove(child); child.geometry && child.geometry.dispose(); }
  const model = frame.drawing;
  for (const o of model.objects || []) {
    const colour = o.severity === "SAFE" ? 0x2e7d32 : o.severity === "WARN" ? 0xf9a825 : 0xc62828;
    const mesh = prism(o.footprint.outline, o.human ? 1.75 : 1.0, new THREE.MeshLambertMaterial({ color: colour, transparent: true, opacity: 0.6 }));
    mesh.name = "object"; mesh.userData.id = o.id;
    dynamic.add(mesh);
  }
  const sphere = new THREE.SphereGeometry(0.04, 8, 6);
  const kmat = new THREE.MeshLambertMaterial({ color: 0xd81b60 });
  for (const person of frame.keypoints3d || []) {
    for (const [x, y, z] of person.points) {
      const s = new THREE.Mesh(sphere, kmat); s.position.set(x, z, -y);
      s.name = "keypoint"; s.userData.person = person.person; dynamic.add(s);
    }
  }
  renderer.render(scene, camera);
  window.__view3d.drawn = { t_ns: frame.t_ns, keypoints3d: frame.keypoints3d || [], objects: (model.objects || []).length };
  window.__view3d.draws += 1;
  // every draw: its decision time, keypoints received, scene objects, the oldest keypoint frame's time (or null)
  const h = window.__view3d.history;
  const frames = (frame.keypoints3d || []).map(p => p.t_ns);
  h.push([frame.t_ns, (frame.keypoints3d || []).reduce((n, p) => n + p.points.length, 0), dynamic.children.length,
          frames.length ? Math.min(...frames) : null]);
  if (h.length > 500) h.splice(0, 100);
}
