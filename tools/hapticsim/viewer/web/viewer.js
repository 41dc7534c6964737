// The hapticsim viewer page: the meshes, tools, contact face, patch and ring, cut edges, the force bars ([0027])
// and the rates, live from the bridge's WebSocket or replayed from a recording; and the virtual instrument.
// Binary messages are decoded as hapticsim/viewer/wire.py describes them.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

const KIND_POSITIONS = 1, KIND_TOPOLOGY = 2, KIND_POSITIONS_RAW = 3;
const $ = (id) => document.getElementById(id);

// ---- three.js scene --------------------------------------------------------------------------------------
// Software GL (SwiftShader, llvmpipe: headless browsers, machines without a GPU) rasterises on the CPU, where
// multisampling multiplies the cost of every frame: it is off there, on a GPU it is on.
function softwareGL() {
  const gl = document.createElement('canvas').getContext('webgl2');
  if (!gl) return false;
  const info = gl.getExtension('WEBGL_debug_renderer_info');
  const name = info ? String(gl.getParameter(info.UNMASKED_RENDERER_WEBGL)) : '';
  const lose = gl.getExtension('WEBGL_lose_context');
  if (lose) lose.loseContext();
  return /swiftshader|llvmpipe|softpipe|software/i.test(name);
}
const software = softwareGL();
const renderer = new THREE.WebGLRenderer({ antialias: !software, preserveDrawingBuffer: true });
renderer.setPixelRatio(1);
$('view').appendChild(renderer.domElement);
const scene = new THREE.Scene();
scene.background = new THREE.Color(0x1d2128);
const camera = new THREE.PerspectiveCamera(40, 1, 0.001, 10);
camera.up.set(0, 0, 1);
camera.position.set(0.0, -0.16, 0.12);
const controls = new OrbitControls(camera, renderer.domElement);
controls.target.set(0, 0, 0);
scene.add(new THREE.HemisphereLight(0xffffff, 0x404050, 1.6));
const sun = new THREE.DirectionalLight(0xffffff, 1.4);
sun.position.set(0.1, -0.2, 0.4);
scene.add(sun);

function resize() {
  const w = window.innerWidth, h = window.innerHeight;
  renderer.setSize(w, h);
  camera.aspect = w / h;
  camera.updateProjectionMatrix();
}
window.addEventListener('resize', resize);
resize();

// ---- state shared with the tests (window.hv) -------------------------------------------------------------
const hv = {
  mode: null, connected: false, frames: 0, renders: 0, topologies: 0, errors: [], events: [], marks: [],
  lastState: null, latencies: [], samples: [], barHistory: [], dispHistory: [], driving: false, replay: null,
  trackDisplacement: true, softwareGL: software,
  // Per-frame costs for the benchmark: decoding positions into the BufferAttribute, and the render call
  // (which uploads the attribute when it changed).
  perf: { decodeMs: 0, decoded: 0, renderMs: 0, rendered: 0 },
  patchShown: null,  // {tool, patch_id, faces, nodes, ring}: the board patch drawn now
  maxDisplacement() {
    let m = 0;
    for (const o of objects.values()) {
      if (!o.home) continue;
      const p = o.pos.array, h = o.home;
      for (let i = 0; i < h.length; i += 3) {
        const dx = p[i] - h[i], dy = p[i + 1] - h[i + 1], dz = p[i + 2] - h[i + 2];
        const d = dx * dx + dy * dy + dz * dz;
        if (d > m) m = d;
      }
    }
    return Math.sqrt(m);
  },
};
hv.overlays = () => [...objects.entries()].map(([id, o]) => ({
  id, patch: o.patch.geometry.index.count, face: o.face.geometry.index.count, ring: o.ring.geometry.index.count }));
hv.toolIds = () => [...tools.keys()].sort();
window.hv = hv;

// ---- meshes ------------------------------------------------------------------------------------------------
const objects = new Map();  // object_id -> {mesh, pos, home, tri, adj, overlays, revision}
// Lambert shading with flat (per-face, derivative) normals: no normals to recompute when the nodes move, and
// a fraction of the physically based material's per-pixel cost.
const matSurface = new THREE.MeshLambertMaterial({ color: 0xd98f86, side: THREE.DoubleSide, flatShading: true });
const matPatch = new THREE.MeshBasicMaterial({ color: 0xffb74d, transparent: true, opacity: 0.55,
                                               side: THREE.DoubleSide, polygonOffset: true, polygonOffsetFactor: -1 });
const matFace = new THREE.MeshBasicMaterial({ color: 0x42a5f5, side: THREE.DoubleSide, polygonOffset: true,
                                              polygonOffsetFactor: -2 });
const matRing = new THREE.PointsMaterial({ color: 0xfff176, size: 5, sizeAttenuation: false });
const matCut = new THREE.LineBasicMaterial({ color: 0x7f0000 });
const matWire = new THREE.LineBasicMaterial({ color: 0x5d3a36, transparent: true, opacity: 0.35 });

function onTopology(buf) {
  const dv = new DataView(buf);
  const oid = dv.getUint32(4, true), rev = dv.getUint32(8, true), n = dv.getUint32(12, true);
  const nf = dv.getUint32(16, true), nc = dv.getUint32(20, true);
  let off = 32;
  const tri = new Uint32Array(buf.slice(off, off + nf * 12)); off += nf * 12;
  const cuts = new Uint32Array(buf.slice(off, off + nc * 8)); off += nc * 8;
  const hasHome = buf.byteLength - off >= n * 12 && n > 0;
  const home = hasHome ? new Float32Array(buf.slice(off, off + n * 12)) : null;
  let o = objects.get(oid);
  if (o) { scene.remove(o.group); o.group.traverse((c) => c.geometry && c.geometry.dispose()); }
  const pos = new THREE.BufferAttribute(new Float32Array(n * 3), 3);
  pos.setUsage(THREE.DynamicDrawUsage);
  if (home) pos.array.set(home);
  if (o && o.pos.array.length === pos.array.length && !home) pos.array.set(o.pos.array);
  const geo = new THREE.BufferGeometry();
  geo.setAttribute('position', pos);
  geo.setIndex(new THREE.BufferAttribute(tri, 1));
  const group = new THREE.Group();
  const mesh = new THREE.Mesh(geo, matSurface);
  group.add(mesh);
  const over = (index, make) => {
    // Every overlay shares the mesh's position attribute: one upload per frame moves them all.
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', pos);
    g.setIndex(new THREE.BufferAttribute(index, 1));
    const obj = make(g);
    obj.frustumCulled = false;  // no per-frame bounding sphere over every node
    group.add(obj);
    return obj;
  };
  mesh.frustumCulled = false;
  const wire = nf < 8000 ? over(edgeIndex(tri), (g) => new THREE.LineSegments(g, matWire)) : null;
  const patch = over(new Uint32Array(0), (g) => new THREE.Mesh(g, matPatch));
  const face = over(new Uint32Array(0), (g) => new THREE.Mesh(g, matFace));
  const ring = over(new Uint32Array(0), (g) => new THREE.Points(g, matRing));
  const cut = over(cuts, (g) => new THREE.LineSegments(g, matCut));
  scene.add(group);
  o = { group, mesh, wire, pos, home, tri, n, patch, face, ring, cut, revision: rev, shownFace: -2,
        shownPatch: undefined, cutEdges: nc };
  objects.set(oid, o);
  hv.topologies++;
  if (hv.topologies === 1 && home) frameCamera(home);
}

function edgeIndex(tri) {
  // Each edge once (node pairs), for the wireframe that deforms with the mesh.
  const seen = new Set(), out = [];
  for (let f = 0; f < tri.length; f += 3) {
    for (let k = 0; k < 3; k++) {
      const a = tri[f + k], b = tri[f + (k + 1) % 3];
      const key = a < b ? a * 4294967296 + b : b * 4294967296 + a;
      if (!seen.has(key)) { seen.add(key); out.push(a, b); }
    }
  }
  return new Uint32Array(out);
}

function frameCamera(home) {
  const box = new THREE.Box3().setFromArray(home);
  const c = box.getCenter(new THREE.Vector3()), size = box.getSize(new THREE.Vector3()).length();
  controls.target.copy(c);
  camera.position.set(c.x, c.y - 0.9 * size, c.z + 0.65 * size);
  controls.update();
}

function showFace(o, faceIdx) {
  // The contact face under the driven tool (the board's contact face).
  if (o.shownFace === faceIdx) return;
  o.shownFace = faceIdx;
  const t = o.tri;
  const idx = faceIdx >= 0 && 3 * faceIdx + 2 < t.length ? t.slice(3 * faceIdx, 3 * faceIdx + 3) : new Uint32Array(0);
  o.face.geometry.setIndex(new THREE.BufferAttribute(idx, 1));
}

function showPatch(o, p) {
  // The board's patch as the host downloaded it (DDS topic hapticsim_board_patch): its faces and its ring
  // nodes, as mesh indices of the topology revision they name. Nothing is inferred from the topology.
  const key = p && p.revision === o.revision ? `${p.tool}/${p.seq}` : null;
  if (o.shownPatch === key) return;
  o.shownPatch = key;
  const t = o.tri, nf = t.length / 3;
  const faces = [];
  let ring = [];
  if (key !== null) {
    for (const f of p.faces) if (f < nf) faces.push(t[3 * f], t[3 * f + 1], t[3 * f + 2]);
    ring = p.ring.filter((v) => v < o.n);
    hv.patchShown = { tool: p.tool, patch_id: p.patch_id, faces: p.faces.length, nodes: p.nodes.length, ring: ring.length };
  }
  o.patch.geometry.setIndex(new THREE.BufferAttribute(new Uint32Array(faces), 1));
  o.ring.geometry.setIndex(new THREE.BufferAttribute(new Uint32Array(ring), 1));
}

let pendingStamp = null;
let unacked = 0;  // positions messages decoded and not yet acknowledged (acknowledged once drawn)
function onPositions(buf, raw) {
  const dv = new DataView(buf);
  const oid = dv.getUint32(4, true), n = dv.getUint32(12, true);
  const simT = dv.getFloat64(16, true), stamp = dv.getFloat64(24, true), sent = dv.getFloat64(32, true);
  const o = objects.get(oid);
  hv.frames++;
  if (!o || o.n !== n) { send({ type: 'ack', n: 1 }); return; }  // not drawn, but taken: the bridge may send on
  unacked++;
  const t0 = performance.now();
  const a = o.pos.array;
  if (raw) {
    a.set(new Float32Array(buf, 64, 3 * n));
  } else {
    // Planar u16 (wire.py): coordinate c of node i is lo[c] + step[c] * q[c n + i]; written in place into
    // the attribute's array (no allocation per frame).
    const qx = new Uint16Array(buf, 64, n), qy = new Uint16Array(buf, 64 + 2 * n, n);
    const qz = new Uint16Array(buf, 64 + 4 * n, n);
    const lx = dv.getFloat32(40, true), ly = dv.getFloat32(44, true), lz = dv.getFloat32(48, true);
    const sx = dv.getFloat32(52, true), sy = dv.getFloat32(56, true), sz = dv.getFloat32(60, true);
    for (let i = 0, j = 0; i < n; i++, j += 3) {
      a[j] = lx + sx * qx[i];
      a[j + 1] = ly + sy * qy[i];
      a[j + 2] = lz + sz * qz[i];
    }
  }
  o.pos.needsUpdate = true;
  hv.perf.decodeMs += performance.now() - t0;
  hv.perf.decoded++;
  pendingStamp = { stamp, sent, simT };
}

// ---- tools -------------------------------------------------------------------------------------------------
const tools = new Map();
function toolMesh(id) {
  let t = tools.get(id);
  if (t) return t;
  const group = new THREE.Group();
  const shaftMat = new THREE.MeshStandardMaterial({ color: id === 0 ? 0xb0bec5 : 0x90caf9, metalness: 0.6, roughness: 0.3 });
  const shaft = new THREE.Mesh(new THREE.CylinderGeometry(0.0015, 0.0015, 0.06, 16), shaftMat);
  shaft.rotation.x = Math.PI / 2;
  shaft.position.z = 0.03;
  const tip = new THREE.Mesh(new THREE.SphereGeometry(0.0022, 16, 12), new THREE.MeshStandardMaterial({ color: 0x66bb6a }));
  const jawMat = new THREE.MeshStandardMaterial({ color: 0x78909c });
  const jaws = [-1, 1].map((s) => {
    const j = new THREE.Mesh(new THREE.BoxGeometry(0.0008, 0.0008, 0.008), jawMat);
    j.userData.side = s;
    group.add(j);
    return j;
  });
  group.add(shaft, tip);
  scene.add(group);
  t = { group, tip, jaws };
  tools.set(id, t);
  return t;
}
const zAxis = new THREE.Vector3(0, 0, 1);
function showTool(s) {
  const t = toolMesh(s.id);
  t.group.position.set(s.point[0], s.point[1], s.point[2]);
  const ax = new THREE.Vector3(s.axis[0], s.axis[1], s.axis[2]);
  if (ax.lengthSq() > 0) t.group.quaternion.setFromUnitVectors(zAxis, ax.normalize());
  t.tip.material.color.setHex(s.in_contact ? 0xef5350 : 0x66bb6a);
  for (const j of t.jaws) {
    const a = j.userData.side * (s.jaw || 0) * 0.5;
    j.position.set(Math.sin(a) * 0.004, 0, -Math.cos(a) * 0.004 + 0.004);
    j.rotation.y = a;
  }
}

// ---- HUD: force bars, rates, events -------------------------------------------------------------------------
const bars = new Map();
let barScale = 5;
function showBar(f) {
  let b = bars.get(f.id);
  if (!b) {
    const el = document.createElement('div');
    el.className = 'bar';
    el.innerHTML = `<div class="track"><div class="fill"></div></div><div class="val"></div><div>tool ${f.id}</div>`;
    el.id = `bar${f.id}`;
    $('bars').appendChild(el);
    b = { el, fill: el.querySelector('.fill'), val: el.querySelector('.val') };
    bars.set(f.id, b);
  }
  barScale = Math.max(barScale, f.bar * 1.2);
  b.fill.style.height = `${Math.min(100, (100 * f.bar) / barScale)}%`;
  b.val.textContent = `${f.bar.toFixed(2)} N`;
  b.el.dataset.bar = String(f.bar);
}

function pct(sorted, p) { return sorted.length ? sorted[Math.min(sorted.length - 1, Math.floor(p * sorted.length))] : NaN; }
let lastRates = 0, framesAtRates = 0, rendersAtRates = 0, fpsIn = 0, fpsRender = 0;
function showRates(st) {
  const now = performance.now();
  if (now - lastRates >= 1000) {
    fpsIn = (1000 * (hv.frames - framesAtRates)) / Math.max(1, now - lastRates);
    fpsRender = (1000 * (hv.renders - rendersAtRates)) / Math.max(1, now - lastRates);
    framesAtRates = hv.frames; rendersAtRates = hv.renders; lastRates = now;
    const lat = hv.latencies.slice(-120).sort((a, b) => a - b);
    if (ws && ws.readyState === 1 && lat.length) ws.send(JSON.stringify({ type: 'stats', latency_ms: pct(lat, 0.5), frames: hv.frames }));
  }
  const lat = hv.latencies.slice(-120).sort((a, b) => a - b);
  const d = st.device || {}, r = st.rates || {};
  const rows = [
    ['sim time', `${(st.sim_time_s || 0).toFixed(3)} s`],
    ['board loop', d.loop_hz !== undefined ? `${d.loop_hz.toFixed(0)} Hz` : '-'],
    ['state stream', d.stream_hz !== undefined ? `${d.stream_hz.toFixed(0)} Hz` : '-'],
    ['bus load', d.bus_load !== undefined ? `${(100 * d.bus_load).toFixed(1)} %` : '-'],
    ['DDS positions', `${(r.samples_hz || 0).toFixed(0)} /s`],
    ['frames in / drawn', `${fpsIn.toFixed(0)} / ${fpsRender.toFixed(0)} /s`],
    ['latency p50 / p99', lat.length ? `${pct(lat, 0.5).toFixed(1)} / ${pct(lat, 0.99).toFixed(1)} ms` : '-'],
    ['dropped for this page', `${r.dropped || 0}`],
    ['pages', `${r.pages || 0}`],
  ];
  $('rates').innerHTML = rows.map(([k, v]) => `<tr><td>${k}</td><td>${v}</td></tr>`).join('');
}

function onEvent(ev) {
  hv.events.push(ev);
  const lines = hv.events.slice(-8).reverse().map((e) => `${e.t.toFixed(3)} s  ${e.topic} ${e.kind.toLowerCase()} face ${e.face}`);
  $('events').textContent = '';
  for (const l of lines) { const div = document.createElement('div'); div.textContent = l; $('events').appendChild(div); }
}

function onState(st) {
  hv.lastState = st;
  for (const t of st.tools) showTool(t);
  const driven = st.tools.find((t) => t.id === 0);
  const patch = (st.patches || []).find((p) => p.tool === 0);
  for (const [oid, o] of objects) {
    showFace(o, driven && driven.in_contact && (!patch || patch.object === oid) ? driven.face : -1);
    showPatch(o, patch && patch.object === oid ? patch : null);
  }
  for (const f of st.forces) showBar(f);
  hv.barHistory.push(st.forces.length ? Math.max(...st.forces.map((f) => f.bar)) : 0);
  if (hv.barHistory.length > 5000) hv.barHistory.splice(0, 1000);
  if (st.replay) showReplay(st.replay);
  hv.driving = !!st.driving;
  showRates(st);
}

// ---- replay --------------------------------------------------------------------------------------------------
let duration = 0, sliding = false;
function setupReplay(msg) {
  duration = msg.duration || 0;
  $('replaybar').hidden = false;
  hv.marks = msg.marks || [];
  const marks = $('marks');
  for (const m of hv.marks) {
    const el = document.createElement('div');
    const cls = m.kind === 'CONTACT_LEAVING_PATCH' ? 'handoff' : m.topic;
    el.className = `mark ${cls}`;
    el.style.left = `${duration > 0 ? (100 * m.t) / duration : 0}%`;
    el.title = `${m.t.toFixed(2)} s ${m.topic} ${m.kind.toLowerCase()}`;
    el.addEventListener('click', () => seek(m.t));
    marks.appendChild(el);
  }
}
function seek(t) { send({ type: 'replay', op: 'seek', t: Math.max(0, t) }); }
function showReplay(r) {
  hv.replay = r;
  if (!sliding && duration > 0) $('slider').value = String(Math.round((1000 * r.t) / duration));
  $('rtime').textContent = `${r.t.toFixed(2)} / ${duration.toFixed(2)} s`;
  $('play').textContent = r.playing ? 'pause' : 'play';
}
$('slider').addEventListener('input', () => { sliding = true; seek((Number($('slider').value) / 1000) * duration); });
$('slider').addEventListener('change', () => { sliding = false; });
$('play').addEventListener('click', () => send({ type: 'replay', op: hv.replay && hv.replay.playing ? 'pause' : 'play' }));
$('speed').addEventListener('change', () => send({ type: 'replay', op: 'speed', speed: Number($('speed').value) }));
hv.seek = seek;
hv.pause = () => send({ type: 'replay', op: 'pause' });

// ---- the virtual instrument ---------------------------------------------------------------------------------
const token = new URLSearchParams(location.hash.slice(1)).get('token');
let workspace = null;
const target = { p: [0, 0, 0], jaw: 0, dirty: false, lastSent: 0 };
const ghost = new THREE.Mesh(new THREE.SphereGeometry(0.0018, 12, 8),
                             new THREE.MeshBasicMaterial({ color: 0xffffff, wireframe: true }));
ghost.visible = false;
scene.add(ghost);
function clampTarget() {
  if (!workspace) return;
  for (let i = 0; i < 3; i++) {
    target.p[i] = Math.min(workspace.centre[i] + workspace.half, Math.max(workspace.centre[i] - workspace.half, target.p[i]));
  }
}
function moveTarget(dx, dy, dz) {
  // Screen-aligned: drag right moves along the camera's right vector projected onto the horizontal plane.
  const right = new THREE.Vector3().setFromMatrixColumn(camera.matrixWorld, 0).setZ(0).normalize();
  const fwd = new THREE.Vector3(-right.y, right.x, 0);
  target.p[0] += dx * right.x + dy * fwd.x;
  target.p[1] += dx * right.y + dy * fwd.y;
  target.p[2] += dz;
  clampTarget();
  target.dirty = true;
}
function surfaceZ() { return workspace ? workspace.centre[2] - 0.01 : 0; }
function setDepth(z) { target.p[2] = z; clampTarget(); target.dirty = true; }
// The grasper's jaws: a closing fraction 0 (open) .. 1 (closed), continuous. Held G closes and held F opens
// at JAW_RATE per second, Shift + wheel steps it, a gamepad's left trigger sets it. The bridge clamps it and
// limits its rate again; the emulator turns it into the jaw angle of its tool state.
const JAW_RATE = 1.5;
function setJaw(v) {
  const j = Math.min(1, Math.max(0, v));
  if (j !== target.jaw) { target.jaw = j; target.dirty = true; }
  $('jaw').textContent = `jaw ${(100 * target.jaw).toFixed(0)} % closed`;
}
const held = new Set();
window.addEventListener('keyup', (e) => held.delete(e.key));
window.addEventListener('blur', () => held.clear());
function stepJaw(dt) {
  if (held.has('g')) setJaw(target.jaw + JAW_RATE * dt);
  if (held.has('f')) setJaw(target.jaw - JAW_RATE * dt);
}
hv.target = target;
function startDriving() {
  if (!token) return;
  send({ type: 'drive', token });
}
$('drive').disabled = !token;
$('drive').addEventListener('click', () => (hv.driving ? send({ type: 'release' }) : startDriving()));
hv.drive = startDriving;

let dragging = null;
renderer.domElement.addEventListener('pointerdown', (e) => {
  if (!hv.driving || e.button !== 0) return;
  dragging = { x: e.clientX, y: e.clientY };
  renderer.domElement.setPointerCapture(e.pointerId);
});
renderer.domElement.addEventListener('pointermove', (e) => {
  if (!dragging) return;
  const k = 0.0001;  // m per pixel
  moveTarget((e.clientX - dragging.x) * k, -(e.clientY - dragging.y) * k, 0);
  dragging = { x: e.clientX, y: e.clientY };
});
renderer.domElement.addEventListener('pointerup', () => { dragging = null; });
renderer.domElement.addEventListener('wheel', (e) => {
  if (!hv.driving) return;
  e.preventDefault();
  if (e.shiftKey) setJaw(target.jaw - Math.sign(e.deltaY || e.deltaX) * 0.1);
  else moveTarget(0, 0, -Math.sign(e.deltaY) * 0.0005);
}, { passive: false });
window.addEventListener('keydown', (e) => {
  if (!hv.driving) return;
  const s = 0.001;
  const keys = {
    ArrowLeft: () => moveTarget(-s, 0, 0), ArrowRight: () => moveTarget(s, 0, 0),
    ArrowUp: () => moveTarget(0, s, 0), ArrowDown: () => moveTarget(0, -s, 0),
    q: () => moveTarget(0, 0, s), e: () => moveTarget(0, 0, -s),
    p: () => setDepth(surfaceZ() - 0.003), c: () => setDepth(surfaceZ() - 0.008), l: () => setDepth(surfaceZ() + 0.01),
  };
  if (e.key === 'g' || e.key === 'f') { held.add(e.key); e.preventDefault(); return; }
  const f = keys[e.key];
  if (f) { f(); e.preventDefault(); }
});
let lastLt = 0;
function pollGamepad(dt) {
  if (!hv.driving || !navigator.getGamepads) return;
  for (const gp of navigator.getGamepads()) {
    if (!gp) continue;
    const dead = (v) => (Math.abs(v) < 0.12 ? 0 : v);
    const v = 0.03 * dt;  // m/s at full deflection
    const ax = dead(gp.axes[0] || 0), ay = dead(gp.axes[1] || 0), az = dead(gp.axes[3] || 0);
    if (ax || ay || az) moveTarget(ax * v, -ay * v, -az * v);
    const lt = gp.buttons[6] ? gp.buttons[6].value : 0;  // analog left trigger: how far the jaws close
    if (lt > 0.02 || lastLt > 0.02) setJaw(lt);  // the trigger sets the jaw while pressed and on release
    lastLt = lt;
    const rt = gp.buttons[7] ? gp.buttons[7].value : 0;
    if (rt > 0.05) setDepth(surfaceZ() - 0.008 * rt);
    break;
  }
}
function sendTarget(now) {
  if (!hv.driving) return;
  if (target.dirty || now - target.lastSent > 100) {
    if (now - target.lastSent < 16) return;  // at most display rate
    send({ type: 'hand', p: target.p, jaw: target.jaw, buttons: 0 });
    target.dirty = false;
    target.lastSent = now;
  }
}

// ---- the connection -----------------------------------------------------------------------------------------
let ws = null;
function send(obj) { if (ws && ws.readyState === 1) ws.send(JSON.stringify(obj)); }
hv.send = send;
function connect() {
  ws = new WebSocket(`ws://${location.host}/ws`);
  ws.binaryType = 'arraybuffer';
  ws.onopen = () => { hv.connected = true; $('conn').textContent = 'connected'; };
  ws.onclose = () => {
    hv.connected = false;
    $('conn').textContent = 'disconnected: retrying';
    setTimeout(connect, 1000);
  };
  ws.onmessage = (m) => {
    if (typeof m.data !== 'string') {
      const kind = new DataView(m.data).getUint8(0);
      if (kind === KIND_TOPOLOGY) onTopology(m.data);
      else if (kind === KIND_POSITIONS || kind === KIND_POSITIONS_RAW) onPositions(m.data, kind === KIND_POSITIONS_RAW);
      return;
    }
    const msg = JSON.parse(m.data);
    if (msg.type === 'hello') {
      hv.mode = msg.mode;
      $('mode').textContent = msg.mode;
      if (msg.workspace) {
        workspace = msg.workspace;
        target.p = [...workspace.centre];
      }
      if (msg.mode === 'replay') setupReplay(msg);
    } else if (msg.type === 'state') onState(msg);
    else if (msg.type === 'event') onEvent(msg);
    else if (msg.type === 'drive') {
      hv.driving = msg.granted;
      controls.enabled = !msg.granted;
      ghost.visible = msg.granted;
      $('drivestate').textContent = msg.granted ? 'driving' : 'watching';
      $('drive').textContent = msg.granted ? 'Release' : 'Drive';
    } else if (msg.type === 'error') {
      hv.errors.push(msg.error);
      $('drivestate').textContent = msg.error;
    } else if (msg.type === 'replay') showReplay(msg);
  };
}
connect();

// ---- the render loop ----------------------------------------------------------------------------------------
let lastT = performance.now();
function frame(now) {
  const dt = Math.min(0.1, (now - lastT) / 1000);
  lastT = now;
  pollGamepad(dt);
  if (hv.driving) stepJaw(dt);
  sendTarget(now);
  if (hv.driving) { ghost.position.set(...target.p); }
  controls.update();
  const r0 = performance.now();
  renderer.render(scene, camera);
  if (pendingStamp) { hv.perf.renderMs += performance.now() - r0; hv.perf.rendered++; }
  if (unacked > 0) { send({ type: 'ack', n: unacked }); unacked = 0; }
  hv.renders++;
  if (pendingStamp) {
    if (pendingStamp.stamp > 0) {
      // DDS sample taken by the bridge -> this render callback (both wall clocks of this machine).
      const wall = performance.timeOrigin + now;
      hv.latencies.push(wall - pendingStamp.stamp);
      hv.samples.push({ render: wall, stamp: pendingStamp.stamp, sent: pendingStamp.sent, sim: pendingStamp.simT });
      if (hv.latencies.length > 5000) { hv.latencies.splice(0, 1000); hv.samples.splice(0, 1000); }
    }
    if (hv.trackDisplacement) hv.dispHistory.push(hv.maxDisplacement());
    if (hv.dispHistory.length > 5000) hv.dispHistory.splice(0, 1000);
  }
  pendingStamp = null;
  requestAnimationFrame(frame);
}
requestAnimationFrame(frame);
