/* qtrack view: the page. It draws what the tool sends over the WebSocket (docs/view.md):
 * samples [seq, t, w, x, y, z, inside, margin, flags, wall], the status, the model's boundary.
 * Frames: the world is ENU (x east, y north, z up); three.js is y-up, so a world vector
 * (x, y, z) is drawn at (x, z, -y) and a quaternion (w, x, y, z) becomes (x, z, -y, w). */
"use strict";

const TRAIL_S = 5;       /* s of trail in the balls */
const KEEP_S = 62;       /* s of samples kept for the plots */
const COLORS = { bx: 0xff0000, by: 0x00ff00, bz: 0x0000ff, ring: 0x808080, point: 0xffd000,
                 inside: 0x20c040, outside: 0xe02020, strip: 0xff9040, model: 0x30a0a0 };

const $ = (id) => document.getElementById(id);
const state = { ws: null, hello: null, sources: [], controller: false, paused: false, model: null,
                recording: false, replayPaused: false, scrubbing: false, lastStatus: null };
/* what the tests and the latency benchmark read (docs/view.md, "Testing") */
window.qt = { frames: 0, drawn: [], received: 0, ready: false, modelFaces: 0 };

/* ---- quaternions ---- */
function qmul(a, b) {
  return [a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
          a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
          a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
          a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]];
}
function qrot(q, v) { /* q (0,v) q* */
  const r = qmul(qmul(q, [0, v[0], v[1], v[2]]), [q[0], -q[1], -q[2], -q[3]]);
  return [r[1], r[2], r[3]];
}
const toThree = (v) => new THREE.Vector3(v[0], v[2], -v[1]);
const quatThree = (q) => new THREE.Quaternion(q[1], q[3], -q[2], q[0]);

/* Euler angles (rad) of q for a sequence spelled as scipy and docs/conventions.md do: upper
 * case intrinsic (XYZ: q = qX(e0) qY(e1) qZ(e2)), lower case extrinsic (xyz: q = qz(e2) qy(e1)
 * qx(e0)); Bernardes and Viollet's direct method (2022). At gimbal lock the third angle is 0. */
function euler(q, seq) {
  const intrinsic = seq === seq.toUpperCase();
  let ax = seq.toLowerCase().split("").map((c) => "xyz".indexOf(c));
  if (intrinsic) ax = ax.reverse();
  let [i, j, k] = ax;
  const proper = i === k;
  if (proper) k = 3 - i - j;
  const eps = (i - j) * (j - k) * (k - i) / 2;
  const w = q[0], qi = q[1 + i], qj = q[1 + j], qk = q[1 + k];
  let a, b, c, d;
  if (proper) { a = w; b = qi; c = qj; d = qk * eps; }
  else { a = w - qj; b = qi + qk * eps; c = qj + w; d = qk * eps - qi; }
  let e1 = 2 * Math.atan2(Math.hypot(c, d), Math.hypot(a, b));
  const hp = Math.atan2(b, a), hm = Math.atan2(d, c);
  let e0, e2;
  const lock0 = Math.abs(e1) < 1e-7, lockPi = Math.abs(e1 - Math.PI) < 1e-7;
  if (lock0 || lockPi) {
    e2 = 0;
    e0 = lock0 ? 2 * hp : -2 * hm;
  } else { e0 = hp - hm; e2 = hp + hm; }
  if (!proper) { e2 *= eps; e1 -= Math.PI / 2; }
  const wrap = (x) => { while (x > Math.PI) x -= 2 * Math.PI; while (x <= -Math.PI) x += 2 * Math.PI; return x; };
  let out = [wrap(e0), e1, wrap(e2)];
  /* intrinsic: the extrinsic angles of the reversed sequence, reversed (at gimbal lock its
   * first angle is then the 0) */
  return intrinsic ? out.reverse() : out;
}
window.qtEuler = euler; /* for the tests, against scipy */

/* ---- three.js scenes ---- */
function label(text, color) {
  const c = document.createElement("canvas");
  c.width = 64; c.height = 32;
  const g = c.getContext("2d");
  g.fillStyle = color; g.font = "bold 22px sans-serif"; g.textAlign = "center"; g.textBaseline = "middle";
  g.fillText(text, 32, 16);
  const s = new THREE.Sprite(new THREE.SpriteMaterial({ map: new THREE.CanvasTexture(c), depthTest: false }));
  s.scale.set(0.32, 0.16, 1);
  s.renderOrder = 10;
  return s;
}

function rod(dir, len, radius, color, onTop) {
  /* a cylinder from the origin along dir (three.js coordinates) */
  /* it starts a little off the origin, where the three would cover one another */
  const g = new THREE.CylinderGeometry(radius, radius, len * 0.88, 12);
  g.translate(0, len * 0.56, 0);
  /* transparent (at full opacity) so that it is drawn in the transparent pass after the
   * translucent body, by renderOrder, and keeps its pure colour */
  const m = new THREE.Mesh(g, new THREE.MeshBasicMaterial({ color, depthTest: !onTop, transparent: onTop }));
  m.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), dir.clone().normalize());
  if (onTop) m.renderOrder = 5;
  return m;
}

function camera(half) {
  const c = new THREE.OrthographicCamera(-half, half, half, -half, 0.1, 50);
  return c;
}
/* the presets: where the camera stands (three.js coordinates) and its up */
const PRESETS = {
  iso: { pos: [3.2, 2.6, 4.4], up: [0, 1, 0] },
  front: { pos: [0, 0, 6], up: [0, 1, 0] },   /* from the south, looking north: right east, up up */
  top: { pos: [0, 6, 0], up: [0, 0, -1] },    /* from above: right east, up north */
  side: { pos: [6, 0, 0], up: [0, 1, 0] },    /* from the east, looking west: right north, up up */
};
function aim(cam, preset) {
  const p = PRESETS[preset] || PRESETS.iso;
  const d = new THREE.Vector3(...p.pos).normalize().multiplyScalar(6);
  cam.position.copy(d);
  cam.up.set(...p.up);
  cam.lookAt(0, 0, 0);
  cam.updateProjectionMatrix();
}

function renderer(canvas) {
  const r = new THREE.WebGLRenderer({ canvas, antialias: false, preserveDrawingBuffer: true });
  r.setPixelRatio(1);
  r.setSize(canvas.width, canvas.height, false);
  r.setClearColor(0x111317);
  return r;
}

function worldDecor(scene, withGrid) {
  if (withGrid) {
    const grid = new THREE.GridHelper(2.4, 12, 0x3a3f4a, 0x2a2e36);
    grid.position.y = -0.9;
    scene.add(grid);
  }
  /* the world's axes, muted (the body's are pure colours) */
  const axes = [[[1, 0, 0], 0x8a4a4a, "E"], [[0, 1, 0], 0x4a7a4a, "N"], [[0, 0, 1], 0x4a5a8a, "U"]];
  for (const [v, col, name] of axes) {
    const g = new THREE.BufferGeometry().setFromPoints([new THREE.Vector3(0, 0, 0), toThree(v).multiplyScalar(1.15)]);
    scene.add(new THREE.Line(g, new THREE.LineBasicMaterial({ color: col })));
    const l = label(name, "#9098a8");
    l.position.copy(toThree(v).multiplyScalar(1.25));
    scene.add(l);
  }
}

function makeBody(shape) {
  const g = new THREE.Group();
  /* the body's own axes in three.js coordinates: x -> X, y -> -Z, z -> Y */
  const ex = new THREE.Vector3(1, 0, 0), ey = new THREE.Vector3(0, 0, -1), ez = new THREE.Vector3(0, 1, 0);
  let solid;
  if (shape === "arm") { /* the humerus along the arm's +x (docs/simulator.md) */
    const c = new THREE.CylinderGeometry(0.12, 0.09, 1.0, 24);
    c.rotateZ(-Math.PI / 2);
    c.translate(0.5, 0, 0);
    solid = new THREE.Mesh(c, new THREE.MeshLambertMaterial({ color: 0xb0a890, transparent: true, opacity: 0.55 }));
  } else { /* a board 1.0 x 0.6 x 0.2 (its x, y, z) */
    solid = new THREE.Mesh(new THREE.BoxGeometry(1.0, 0.2, 0.6),
                           new THREE.MeshLambertMaterial({ color: 0x9aa0aa, transparent: true, opacity: 0.45 }));
    const e = new THREE.LineSegments(new THREE.EdgesGeometry(solid.geometry), new THREE.LineBasicMaterial({ color: 0x6a707a }));
    g.add(e);
  }
  solid.renderOrder = 1;
  g.add(solid);
  g.add(rod(ex, 1.0, 0.03, COLORS.bx, true), rod(ey, 1.0, 0.03, COLORS.by, true), rod(ez, 1.0, 0.03, COLORS.bz, true));
  for (const [v, n] of [[ex, "x"], [ey, "y"], [ez, "z"]]) {
    const l = label(n, "#e0e0e0");
    l.position.copy(v.clone().multiplyScalar(1.12));
    g.add(l);
  }
  return g;
}

function ballDecor(scene, names) {
  /* circles of latitude and longitude, the silhouette ring, the axes of the ball */
  const pts = [];
  for (let lat = -60; lat <= 60; lat += 30) {
    const r = Math.cos(lat * Math.PI / 180), y = Math.sin(lat * Math.PI / 180);
    for (let a = 0; a < 360; a += 5) {
      const a0 = a * Math.PI / 180, a1 = (a + 5) * Math.PI / 180;
      pts.push(new THREE.Vector3(r * Math.cos(a0), y, r * Math.sin(a0)), new THREE.Vector3(r * Math.cos(a1), y, r * Math.sin(a1)));
    }
  }
  for (let lon = 0; lon < 180; lon += 30) {
    const c = Math.cos(lon * Math.PI / 180), s = Math.sin(lon * Math.PI / 180);
    for (let a = 0; a < 360; a += 5) {
      const a0 = a * Math.PI / 180, a1 = (a + 5) * Math.PI / 180;
      pts.push(new THREE.Vector3(Math.cos(a0) * c, Math.sin(a0), Math.cos(a0) * s),
               new THREE.Vector3(Math.cos(a1) * c, Math.sin(a1), Math.cos(a1) * s));
    }
  }
  scene.add(new THREE.LineSegments(new THREE.BufferGeometry().setFromPoints(pts),
                                   new THREE.LineBasicMaterial({ color: 0x2c3038 })));
  const ring = new THREE.Mesh(new THREE.RingGeometry(0.992, 1.012, 180),
                              new THREE.MeshBasicMaterial({ color: COLORS.ring, side: THREE.DoubleSide, depthTest: false }));
  ring.renderOrder = 2;
  scene.add(ring);
  const axes = [[1, 0, 0], [0, 1, 0], [0, 0, 1]];
  for (let i = 0; i < 3; i++) {
    const v = toThree(axes[i]);
    const g = new THREE.BufferGeometry().setFromPoints([v.clone().multiplyScalar(-1), v]);
    scene.add(new THREE.Line(g, new THREE.LineBasicMaterial({ color: 0x505866 })));
    const l = label(names[i], "#9098a8");
    l.position.copy(v.clone().multiplyScalar(1.13));
    scene.add(l);
  }
  return ring;
}

/* a trail (coloured by age), the frame strip along it, the w = 0 crossings and the point */
function trailParts(scene) {
  const N = 2000;
  const tg = new THREE.BufferGeometry();
  tg.setAttribute("position", new THREE.BufferAttribute(new Float32Array(3 * N), 3));
  tg.setAttribute("color", new THREE.BufferAttribute(new Float32Array(3 * N), 3));
  const trail = new THREE.Line(tg, new THREE.LineBasicMaterial({ vertexColors: true }));
  trail.frustumCulled = false;
  const sg = new THREE.BufferGeometry();
  sg.setAttribute("position", new THREE.BufferAttribute(new Float32Array(6 * 200), 3));
  const strip = new THREE.LineSegments(sg, new THREE.LineBasicMaterial({ color: COLORS.strip }));
  strip.frustumCulled = false;
  const cross = new THREE.Group();
  const point = new THREE.Mesh(new THREE.SphereGeometry(0.045, 16, 12),
                               new THREE.MeshBasicMaterial({ color: COLORS.point, depthTest: false, transparent: true }));
  point.renderOrder = 12; /* over the labels too */
  const hollow = new THREE.Mesh(new THREE.SphereGeometry(0.05, 10, 8),
                                new THREE.MeshBasicMaterial({ color: COLORS.point, wireframe: true, depthTest: false, transparent: true }));
  hollow.renderOrder = 12;
  scene.add(trail, strip, cross, point, hollow);
  return { trail, strip, cross, point, hollow, N };
}

/* coordinates of a sample in a ball: (qx, qy, qz) or (q0, qx, qz) */
const inBall = (s) => [s[3], s[4], s[5]];
const inBall2 = (s) => [s[3], -s[5], s[2]]; /* drawn with x = qx, up = q0, toward the viewer = qz */

function updateTrail(parts, samples, coord, tNow) {
  const pos = parts.trail.geometry.attributes.position, col = parts.trail.geometry.attributes.color;
  let n = 0;
  const first = samples.length ? samples.findIndex((s) => s[1] >= tNow - TRAIL_S) : -1;
  const step = first < 0 ? 1 : Math.max(1, Math.ceil((samples.length - first) / parts.N));
  for (let i = first < 0 ? samples.length : first; i < samples.length && n < parts.N; i += step) {
    const s = samples[i], v = toThree(coord(s)), age = Math.min(1, (tNow - s[1]) / TRAIL_S);
    pos.setXYZ(n, v.x, v.y, v.z);
    col.setXYZ(n, 0.3 + 0.0 * age, 0.78 - 0.6 * age, 1.0 - 0.5 * age);
    n++;
  }
  parts.trail.geometry.setDrawRange(0, n);
  pos.needsUpdate = col.needsUpdate = true;
  /* the frame strip: the body's x axis carried along the path, every 1/20 of the trail */
  const sp = parts.strip.geometry.attributes.position;
  let m = 0;
  if (first >= 0) {
    const every = Math.max(1, Math.floor((samples.length - first) / 60));
    for (let i = first; i < samples.length && m < 200; i += every) {
      const s = samples[i], p = coord(s), x = qrot([s[2], s[3], s[4], s[5]], [1, 0, 0]);
      const a = toThree(p), b = toThree([p[0] + 0.09 * x[0], p[1] + 0.09 * x[1], p[2] + 0.09 * x[2]]);
      sp.setXYZ(2 * m, a.x, a.y, a.z);
      sp.setXYZ(2 * m + 1, b.x, b.y, b.z);
      m++;
    }
  }
  parts.strip.geometry.setDrawRange(0, 2 * m);
  sp.needsUpdate = true;
}

function modelMesh(msg) {
  /* the voxel faces between accepted and refused voxels (view.c host_view_mesh) */
  const n = msg.n, h = 2 / n, f = msg.faces, nf = f.length / 4;
  const pos = new Float32Array(nf * 18);
  const corner = (i, j, k) => [-1 + i * h, -1 + j * h, -1 + k * h];
  let o = 0;
  for (let q = 0; q < nf; q++) {
    const i = f[4 * q], j = f[4 * q + 1], k = f[4 * q + 2], d = f[4 * q + 3];
    const axis = d >> 1, plus = (d & 1) === 0;
    const base = [i, j, k];
    if (plus) base[axis] += 1;
    const u = (axis + 1) % 3, w = (axis + 2) % 3;
    const c = [];
    for (const [du, dw] of [[0, 0], [1, 0], [1, 1], [0, 0], [1, 1], [0, 1]]) {
      const b = base.slice();
      b[u] += du; b[w] += dw;
      c.push(toThree(corner(b[0], b[1], b[2])));
    }
    for (const v of c) { pos[o++] = v.x; pos[o++] = v.y; pos[o++] = v.z; }
  }
  const g = new THREE.BufferGeometry();
  g.setAttribute("position", new THREE.BufferAttribute(pos, 3));
  const mesh = new THREE.Mesh(g, new THREE.MeshBasicMaterial({ color: COLORS.model, transparent: true, opacity: 0.22,
                                                               side: THREE.DoubleSide, depthWrite: false }));
  mesh.renderOrder = 3;
  return mesh;
}

/* ---- one source's panels ---- */
function makeSource(info) {
  const el = $("src-tpl").content.firstElementChild.cloneNode(true);
  el.dataset.src = info.id;
  el.querySelector(".name").textContent = "source " + info.id + ": " + info.name;
  $("sources").appendChild(el);
  /* --relative: the third source is the joint's pose (no device: no tare), the model its own */
  const src = { id: info.id, el, samples: [], last: null, lastW: null, crossings: [], usesModel: info.model !== false };
  if (info.relative) {
    el.querySelector(".tare").disabled = el.querySelector(".untare").disabled = true;
    el.querySelector(".bodycap").textContent = "source 1's body in source 0's frame";
  }
  const body = el.querySelector("canvas.body"), ball = el.querySelector("canvas.ball"), ball2 = el.querySelector("canvas.ball2");
  src.body = { r: renderer(body), scene: new THREE.Scene(), cam: camera(1.35) };
  src.body.scene.add(new THREE.AmbientLight(0xffffff, 0.6));
  const sun = new THREE.DirectionalLight(0xffffff, 0.6);
  sun.position.set(2, 4, 3);
  src.body.scene.add(sun);
  worldDecor(src.body.scene, true);
  src.bodyObj = makeBody($("shape").value);
  src.body.scene.add(src.bodyObj);
  src.ball = { r: renderer(ball), scene: new THREE.Scene(), cam: camera(1.25) };
  src.ball.ring = ballDecor(src.ball.scene, ["qx", "qy", "qz"]);
  src.ball.parts = trailParts(src.ball.scene);
  src.ball2 = { r: renderer(ball2), scene: new THREE.Scene(), cam: camera(1.25) };
  src.ball2.ring = ballDecor(src.ball2.scene, ["qx", "-qz", "q0"]);
  src.ball2.parts = trailParts(src.ball2.scene);
  src.series = el.querySelector("canvas.series").getContext("2d");
  el.querySelector(".tare").onclick = () => send({ t: "tare", d: info.id });
  el.querySelector(".untare").onclick = () => send({ t: "untare", d: info.id });
  for (const v of [src.body, src.ball, src.ball2]) aim(v.cam, $("preset").value);
  return src;
}

function setModel(msg) {
  state.model = msg.none ? null : msg;
  $("model").textContent = msg.none ? "no model" :
    "model: " + msg.desc + " — " + msg.pose + (msg.share >= 0 ? ", " + (100 * msg.share).toFixed(1) + "% of rotation space" : "");
  for (const s of state.sources) {
    if (s.modelMesh) { s.ball.scene.remove(s.modelMesh); s.modelMesh.geometry.dispose(); s.modelMesh = null; }
    if (!msg.none && s.usesModel) { s.modelMesh = modelMesh(msg); s.ball.scene.add(s.modelMesh); }
  }
  window.qt.modelFaces = msg.none ? 0 : msg.faces.length / 4;
}

/* ---- drawing ---- */
function drawSeries(src) {
  const g = src.series, W = g.canvas.width, H = g.canvas.height;
  g.fillStyle = "#111317"; g.fillRect(0, 0, W, H);
  const win = +$("win").value, mode = $("series").value, seq = $("seq").value;
  const s = src.samples;
  if (!s.length) return;
  const tEnd = s[s.length - 1][1], t0 = tEnd - win;
  const L = 40, R = W - 10, T = 10, B = H - 20;
  const lim = mode === "euler" ? 180 : 1;
  const yOf = (v) => T + (B - T) * (1 - (v + lim) / (2 * lim));
  g.strokeStyle = "#2c3038"; g.lineWidth = 1; g.fillStyle = "#8a90a0"; g.font = "11px sans-serif";
  const ticks = mode === "euler" ? [-180, -90, 0, 90, 180] : [-1, -0.5, 0, 0.5, 1];
  for (const v of ticks) {
    g.beginPath(); g.moveTo(L, yOf(v)); g.lineTo(R, yOf(v)); g.stroke();
    g.fillText(String(v), 4, yOf(v) + 4);
  }
  g.fillText((-win) + " s", L, H - 5); g.fillText("now (" + tEnd.toFixed(2) + " s)", R - 90, H - 5);
  const names = mode === "euler" ? seq.split("") : ["w", "x", "y", "z"];
  const cols = ["#e0e0e0", "#ff5050", "#50e050", "#5080ff"];
  const first = s.findIndex((x) => x[1] >= t0);
  const cols3 = mode === "euler" ? cols.slice(1) : cols;
  for (let c = 0; c < names.length; c++) {
    g.strokeStyle = cols3[c]; g.beginPath();
    let lastPx = -1, prev = null;
    for (let i = Math.max(0, first); i < s.length; i++) {
      const px = L + (R - L) * (s[i][1] - t0) / win;
      if (Math.floor(px) === lastPx && i !== s.length - 1) continue; /* one point a pixel column */
      lastPx = Math.floor(px);
      let v = mode === "euler" ? euler([s[i][2], s[i][3], s[i][4], s[i][5]], seq)[c] * 180 / Math.PI : s[i][2 + c];
      const y = yOf(v);
      if (prev === null || (mode === "euler" && Math.abs(v - prev) > 180)) g.moveTo(px, y); else g.lineTo(px, y);
      prev = v;
    }
    g.stroke();
    g.fillStyle = cols3[c]; g.fillText(names[c], R - 20 * (names.length - c), T + 10);
  }
}

function drawSource(src) {
  const s = src.last;
  if (!s) return;
  const q = [s[2], s[3], s[4], s[5]];
  src.bodyObj.quaternion.copy(quatThree(q));
  const tNow = s[1];
  updateTrail(src.ball.parts, src.samples, inBall, tNow);
  updateTrail(src.ball2.parts, src.samples, inBall2, tNow);
  const colour = s[6] < 0 ? COLORS.point : s[6] ? COLORS.inside : COLORS.outside;
  for (const [b, coord] of [[src.ball, inBall], [src.ball2, inBall2]]) {
    const p = toThree(coord(s));
    const solid = s[2] >= 0; /* the hemisphere: solid for w >= 0, hollow for w < 0 */
    b.parts.point.visible = solid; b.parts.hollow.visible = !solid;
    b.parts.point.position.copy(p); b.parts.hollow.position.copy(p);
    b.parts.point.material.color.setHex(colour); b.parts.hollow.material.color.setHex(colour);
    b.ring.quaternion.copy(b.cam.quaternion);
  }
  /* the boundary is drawn in the hemisphere of the pose (q and -q are one rotation) */
  if (src.modelMesh) src.modelMesh.scale.setScalar(s[2] >= 0 ? 1 : -1);
  /* crossings of w = 0: a marker where the path left one hemisphere */
  for (const c of src.newCrossings.splice(0)) {
    for (const [b, coord] of [[src.ball, inBall], [src.ball2, inBall2]]) {
      const m = new THREE.Mesh(new THREE.OctahedronGeometry(0.04), new THREE.MeshBasicMaterial({ color: 0xffffff }));
      m.position.copy(toThree(coord(c)));
      m.userData.t = c[1];
      b.parts.cross.add(m);
    }
  }
  for (const b of [src.ball, src.ball2])
    for (const m of b.parts.cross.children.slice()) if (m.userData.t < tNow - TRAIL_S || m.userData.t > tNow) b.parts.cross.remove(m);
  src.body.r.render(src.body.scene, src.body.cam);
  src.ball.r.render(src.ball.scene, src.ball.cam);
  src.ball2.r.render(src.ball2.scene, src.ball2.cam);
  drawSeries(src);
  /* the side panel */
  const el = src.el, badge = el.querySelector(".badge");
  badge.className = "badge " + (s[6] < 0 ? "none" : s[6] ? "in" : "out");
  badge.textContent = s[6] < 0 ? "no model" : s[6] ? "INSIDE" : "OUTSIDE";
  const m = s[7];
  el.querySelector(".needle").style.left = (50 + 50 * Math.max(-30, Math.min(30, m)) / 30) + "%";
  el.querySelector(".mval").textContent = s[6] < 0 ? "margin —" : "margin " + (m >= 0 ? "+" : "") + m.toFixed(1) + "°";
  el.querySelector(".q").textContent = q.map((x) => (x >= 0 ? "+" : "") + x.toFixed(4)).join(" ");
  window.qt.drawn.push([src.id, s[0], performance.timeOrigin + performance.now()]);
  if (window.qt.drawn.length > 50000) window.qt.drawn.splice(0, 10000);
}

function frame() {
  window.qt.frames++;
  let any = false;
  for (const src of state.sources)
    if (src.dirty) { src.dirty = false; drawSource(src); any = true; }
  const two = state.sources.length === 2 || (state.sources.length === 3 && state.hello.sources[2].relative);
  if (any && two && state.sources[0].last && state.sources[1].last) drawSkeleton();
  requestAnimationFrame(frame);
}

/* ---- two sources: one skeleton ---- */
let skel = null;
function drawSkeleton() {
  if (!skel) {
    $("skeleton").classList.remove("hidden");
    skel = { r: renderer($("skel")), scene: new THREE.Scene(), cam: camera(1.1) };
    skel.scene.add(new THREE.AmbientLight(0xffffff, 0.6));
    const sun = new THREE.DirectionalLight(0xffffff, 0.6);
    sun.position.set(2, 4, 3);
    skel.scene.add(sun);
    worldDecor(skel.scene, true);
    /* the thorax (x left, y up, z forward, docs/simulator.md) and the humerus along the arm's +x */
    skel.thorax = new THREE.Group();
    const t = new THREE.Mesh(new THREE.BoxGeometry(0.55, 0.18, 0.7), new THREE.MeshLambertMaterial({ color: 0x8890a0 }));
    /* in its own frame mapped like the body (x -> X, y -> -Z, z -> Y): 0.55 wide (x), 0.7 tall
     * (y), 0.18 deep (z), its top at the shoulders (y = 0.25) */
    t.position.set(0, 0, 0.1);
    skel.thorax.add(t);
    skel.scene.add(skel.thorax);
    skel.arm = makeBody("arm");
    skel.arm.scale.setScalar(0.5); /* a humerus about 0.7 of the thorax's height */
    skel.scene.add(skel.arm);
    aim(skel.cam, "iso");
  }
  const a = state.sources[0].last, b = state.sources[1].last;
  const qa = [a[2], a[3], a[4], a[5]], qb = [b[2], b[3], b[4], b[5]];
  skel.thorax.quaternion.copy(quatThree(qa));
  const shoulder = qrot(qa, [0.3, 0.25, 0]); /* the lateral side of the thorax, near its top */
  skel.arm.position.copy(toThree(shoulder));
  skel.arm.quaternion.copy(quatThree(qb));
  skel.r.render(skel.scene, skel.cam);
}

/* ---- the link ---- */
function send(o) {
  if (state.ws && state.ws.readyState === 1) state.ws.send(JSON.stringify(o));
}

function note(level, msg) {
  const li = document.createElement("li");
  li.className = level;
  li.textContent = new Date().toLocaleTimeString() + "  " + msg;
  $("notes").prepend(li);
  while ($("notes").children.length > 30) $("notes").lastChild.remove();
}

function onStatus(st) {
  state.controller = st.controller;
  $("role").textContent = st.controller ? "this page has the controls" : "watching (another page has the controls)";
  let rec = false;
  st.src.forEach((x, i) => {
    const src = state.sources[i];
    if (!src) return;
    const el = src.el;
    el.querySelector(".rate").textContent = x.rate.toFixed(1) + " Hz";
    el.querySelector(".n").textContent = x.n;
    el.querySelector(".lost").textContent = x.lost;
    el.querySelector(".bad").textContent = x.bad;
    el.querySelector(".devt").textContent = x.dev_t.toFixed(2) + " s";
    el.querySelector(".mode").textContent = x.mode;
    el.querySelector(".cal").textContent = x.cal;
    if (!state.hello.sources[i].relative) el.querySelector(".bodycap").textContent = x.mount ?
      "body x y z = chip " + x.mount.replace(/(.)(.)/g, "$1$2 ").trim() + (x.mount === "+x+y+z" ? " (mount identity)" : " (config --mount)") + ", world ENU" :
      "body frame as logged, world ENU";
    el.querySelector(".viol").textContent = x.viol + (x.host_checked ? " (" + x.host_checked + " samples checked by the tool: the device had no model)" : "");
    el.querySelector(".recst").textContent = x.rec ? x.rec + " (" + x.rec_rows + ")" : "off";
    rec = rec || !!x.rec;
    if (x.ended && x.err && !src.endNoted) { src.endNoted = true; note("err", "source " + i + ": " + x.err); }
    if (state.hello && state.hello.replay) {
      state.replayPaused = x.paused;
      $("play").textContent = x.paused ? "play" : "pause";
      if (!state.scrubbing) $("scrub").value = x.pos;
      $("pos").textContent = x.pos.toFixed(2) + " / " + state.hello.duration.toFixed(2) + " s";
    }
  });
  state.recording = rec;
  $("rec").textContent = rec ? "stop recording" : "record";
  $("rec").classList.toggle("on", rec);
  state.lastStatus = st;
}

function onSamples(m) {
  const src = state.sources[m.d];
  if (!src) return;
  window.qt.received += m.s.length;
  if (state.paused && !(state.hello && state.hello.replay)) {
    /* a live stream goes on while the drawing is frozen: its samples wait (the tool logs them) */
    src.held.push(...m.s);
    if (src.held.length > 200000) src.held.splice(0, src.held.length - 200000);
    return;
  }
  addSamples(src, m.s);
}

function addSamples(src, list) {
  if (!list.length) return;
  for (const s of list) {
    if (src.last && s[1] < src.last[1]) { src.samples = []; src.last = null; } /* a replay sought back */
    if (src.last && (src.last[2] >= 0) !== (s[2] >= 0)) src.newCrossings.push(s);
    src.samples.push(s);
    src.last = s;
  }
  /* keep the last KEEP_S seconds */
  const tEnd = src.last[1];
  let cut = 0;
  while (cut < src.samples.length && src.samples[cut][1] < tEnd - KEEP_S) cut++;
  if (cut) src.samples.splice(0, cut);
  src.dirty = true;
}

/* The tool's messages are checked before use (docs/view.md, "Messages"): a message of the
 * wrong shape is dropped with a note, never half drawn. Returns null or what is wrong. */
const isNum = (x) => typeof x === "number" && Number.isFinite(x);
const isInt = (x, lo, hi) => Number.isInteger(x) && x >= lo && x <= hi;
function checkMessage(m) {
  if (!m || typeof m !== "object" || Array.isArray(m) || typeof m.t !== "string") return "not an object with a type";
  const nsrc = state.sources.length;
  switch (m.t) {
  case "hello":
    if (!Array.isArray(m.sources) || m.sources.length < 1 || m.sources.length > 4) return "hello: 1 to 4 sources";
    if (!m.sources.every((x, i) => x && x.id === i && typeof x.name === "string")) return "hello: a source without id or name";
    if (typeof m.replay !== "boolean" || !isNum(m.duration) || m.duration < 0) return "hello: replay and duration";
    return null;
  case "model":
    if (m.none === true) return null;
    if (!isInt(m.n, 2, 255) || !Array.isArray(m.faces) || m.faces.length % 4) return "model: n and faces";
    for (let i = 0; i < m.faces.length; i++)
      if (!isInt(m.faces[i], 0, i % 4 === 3 ? 5 : m.n - 1)) return "model: face " + (i >> 2) + " out of range";
    if (typeof m.desc !== "string" || typeof m.pose !== "string" || !isNum(m.share)) return "model: description";
    return null;
  case "s":
    if (!isInt(m.d, 0, nsrc - 1)) return "samples of an unknown source";
    if (!Array.isArray(m.s)) return "samples: not a list";
    for (const x of m.s) {
      if (!Array.isArray(x) || x.length !== 10 || !x.every(isNum)) return "a sample of the wrong shape";
      const n = Math.hypot(x[2], x[3], x[4], x[5]);
      if (Math.abs(n - 1) > 0.01 || !isInt(x[0], 0, 65535) || !isInt(x[6], -1, 1) || !isInt(x[8], 0, 255))
        return "a sample out of range (seq, |q|, inside, flags)";
    }
    return null;
  case "st":
    if (!Array.isArray(m.src) || m.src.length !== nsrc) return "status: one entry a source";
    for (const x of m.src)
      if (!x || !["rate", "n", "lost", "bad", "dev_t", "viol", "pos"].every((k) => isNum(x[k])) ||
          typeof x.mode !== "string" || typeof x.cal !== "string") return "status: a source's fields";
    return null;
  case "note":
    return typeof m.msg === "string" ? null : "note without text";
  }
  return "unknown message type";
}
window.qtCheckMessage = checkMessage; /* for the tests */
let droppedMsgs = 0;

function connect() {
  const ws = new WebSocket((location.protocol === "https:" ? "wss://" : "ws://") + location.host + "/ws", "qtrack-view");
  state.ws = ws;
  ws.onopen = () => { $("conn").textContent = "connected"; $("conn").className = "conn up"; };
  ws.onclose = () => {
    $("conn").textContent = "disconnected: the tool ended or the link broke (reload to reconnect)";
    $("conn").className = "conn down";
  };
  ws.onmessage = (ev) => {
    let m;
    try { m = JSON.parse(ev.data); } catch (e) { note("err", "a message from the tool that is not JSON"); return; }
    const bad = checkMessage(m);
    if (bad) {
      droppedMsgs++;
      window.qt.dropped = droppedMsgs;
      if (droppedMsgs <= 5) note("err", "a message from the tool was dropped: " + bad);
      return;
    }
    if (m.t === "hello") {
      state.hello = m;
      $("sources").textContent = "";
      state.sources = m.sources.map((x) => Object.assign(makeSource(x), { newCrossings: [], held: [] }));
      if (m.replay) {
        $("replay").classList.remove("hidden");
        $("scrub").max = m.duration;
      }
      if (m.replay) for (const el of document.querySelectorAll(".tare, .untare")) el.disabled = true;
      if (state.model) setModel(state.model);
      window.qt.ready = true;
    } else if (m.t === "model") setModel(m);
    else if (m.t === "s" && Array.isArray(m.s)) onSamples(m);
    else if (m.t === "st" && Array.isArray(m.src)) onStatus(m);
    else if (m.t === "note") note(m.level === "err" ? "err" : "ok", String(m.msg));
  };
}

function setup() {
  const seqs = ["ZYX", "XYZ", "ZXY", "YXZ", "ZXZ", "XYX", "zyx", "xyz"];
  for (const s of seqs) {
    const o = document.createElement("option");
    o.value = o.textContent = s;
    $("seq").appendChild(o);
  }
  $("preset").onchange = () => {
    for (const s of state.sources) for (const v of [s.body, s.ball, s.ball2]) aim(v.cam, $("preset").value);
    for (const s of state.sources) s.dirty = true;
  };
  $("shape").onchange = () => {
    for (const s of state.sources) {
      s.body.scene.remove(s.bodyObj);
      s.bodyObj = makeBody($("shape").value);
      s.body.scene.add(s.bodyObj);
      s.dirty = true;
    }
  };
  for (const id of ["series", "seq", "win"]) $(id).onchange = () => { for (const s of state.sources) s.dirty = true; };
  $("pause").onclick = () => {
    state.paused = !state.paused;
    if (!state.paused) for (const s of state.sources) addSamples(s, s.held.splice(0));
    $("pause").textContent = state.paused ? "resume" : "pause";
    $("pause").classList.toggle("on", state.paused);
    if (state.hello && state.hello.replay) send({ t: "pause", on: state.paused });
  };
  $("play").onclick = () => send({ t: "pause", on: !state.replayPaused });
  $("scrub").oninput = () => { state.scrubbing = true; send({ t: "seek", s: +$("scrub").value }); };
  $("scrub").onchange = () => { state.scrubbing = false; };
  $("rec").onclick = () => send({ t: "rec", on: !state.recording });
  $("upload").onchange = () => {
    const f = $("upload").files[0];
    if (!f) return;
    const r = new FileReader();
    r.onload = () => {
      const bytes = new Uint8Array(r.result);
      let bin = "";
      for (let i = 0; i < bytes.length; i++) bin += String.fromCharCode(bytes[i]);
      send({ t: "upload", d: 0, model: btoa(bin) });
      $("upload").value = "";
    };
    r.readAsArrayBuffer(f);
  };
  /* the test and the README's screenshot set the view from the URL: ?preset=top&shape=arm */
  const u = new URLSearchParams(location.search);
  for (const k of ["preset", "shape", "series", "seq", "win"]) if (u.get(k)) $(k).value = u.get(k);
  connect();
  requestAnimationFrame(frame);
}
setup();
