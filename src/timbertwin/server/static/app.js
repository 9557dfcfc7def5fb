// The page of `timbertwin serve`: the live stream (server-sent events) drawn as a 3D
// view (three.js, bundled in vendor/), a force plot, the plan's steps with their
// verdicts, and collaboration mode's prompt. World frame: z up, metres.
import * as THREE from "/static/vendor/three.min.js";

const token = new URLSearchParams(location.hash.slice(1)).get("token");
const $ = (id) => document.getElementById(id);

async function api(method, path, body) {
  const headers = { "Content-Type": "application/json" };
  if (token) headers.Authorization = `Bearer ${token}`;
  const r = await fetch(path, { method, headers, body: body === undefined ? undefined : JSON.stringify(body) });
  const data = await r.json().catch(() => ({}));
  if (!r.ok) { $("error").textContent = `${method} ${path}: ${data.detail || r.status}`; return null; }
  $("error").textContent = "";
  return data;
}

// --- 3D view -------------------------------------------------------------------------
const canvas = $("scene");
const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
renderer.setClearColor(0xf8f8f4);
const scene = new THREE.Scene();
const camera = new THREE.PerspectiveCamera(45, canvas.width / canvas.height, 0.05, 50);
camera.up.set(0, 0, 1);
camera.position.set(-1.5, -4, 3);
const controls = new THREE.OrbitControls(camera, canvas);
scene.add(new THREE.AmbientLight(0xffffff, 0.7));
const sun = new THREE.DirectionalLight(0xffffff, 0.9);
sun.position.set(2, -3, 5);
scene.add(sun);
const grid = new THREE.GridHelper(6, 24, 0xbbbbbb, 0xdddddd);
grid.rotation.x = Math.PI / 2;
scene.add(grid);

const COLORS = { pending: 0xcfcabf, running: 0xe8910c, done: 0x3aa655, assisted: 0x2f78d0, failed: 0xd0342c, deviating: 0xe6c229 };
const studs = new Map(); // name -> mesh at its design frame
const robots = new Map(); // name -> group of link cylinders
let moving = null;
let stepOfStud = new Map();
let plan = null;

function setPose(obj, T) {
  obj.position.set(...T.position);
  const [w, x, y, z] = T.quat_wxyz;
  obj.quaternion.set(x, y, z, w);
}

function studMesh(size, color, opacity) {
  const geo = new THREE.BoxGeometry(...size);
  const mesh = new THREE.Mesh(geo, new THREE.MeshLambertMaterial({ color, transparent: opacity < 1, opacity }));
  mesh.add(new THREE.LineSegments(new THREE.EdgesGeometry(geo), new THREE.LineBasicMaterial({ color: 0x5a4630 })));
  return mesh;
}

async function loadScene() {
  const s = await api("GET", "/api/assembly/scene");
  if (!s) return false;
  plan = s;
  for (const m of studs.values()) scene.remove(m);
  studs.clear();
  stepOfStud = new Map(s.steps.map((st) => [st.stud, st]));
  const table = s.cell.table_height_m || 0;
  for (const [x0, y0, x1, y1] of s.cell.tables_m || []) {
    const t = new THREE.Mesh(new THREE.BoxGeometry(x1 - x0, y1 - y0, 0.04), new THREE.MeshLambertMaterial({ color: 0xb9a58a }));
    t.position.set((x0 + x1) / 2, (y0 + y1) / 2, table - 0.02);
    scene.add(t);
  }
  const c = new THREE.Vector3();
  for (const st of s.studs) {
    const m = studMesh(st.size_m, COLORS.pending, 0.55);
    setPose(m, st.T_world_stud);
    c.add(m.position);
    studs.set(st.name, m);
    scene.add(m);
  }
  for (const r of s.cell.robots) c.add(new THREE.Vector3(...r.T_world_base.position));
  c.divideScalar(s.studs.length + s.cell.robots.length);
  controls.target.copy(c);
  camera.position.set(c.x - 1.2, c.y - 3.2, c.z + 2.6);
  controls.update();
  return true;
}

function drawRobots(state) {
  for (const [name, r] of Object.entries(state || {})) {
    let g = robots.get(name);
    if (!g) {
      g = new THREE.Group();
      for (let i = 0; i < 6; i++) {
        g.add(new THREE.Mesh(new THREE.CylinderGeometry(0.045, 0.045, 1, 12), new THREE.MeshLambertMaterial({ color: 0x4d6e8f })));
      }
      robots.set(name, g);
      scene.add(g);
    }
    const p = r.links_world;
    for (let i = 0; i < 6; i++) {
      const a = new THREE.Vector3(...p[i]), b = new THREE.Vector3(...p[i + 1]);
      const link = g.children[i];
      const len = Math.max(a.distanceTo(b), 1e-3);
      link.position.copy(a).add(b).multiplyScalar(0.5);
      link.scale.set(1, len, 1);
      link.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), b.clone().sub(a).normalize());
    }
  }
}

function colourStuds(steps) {
  if (!plan) return;
  for (const [name, mesh] of studs) {
    const st = stepOfStud.get(name);
    const info = st ? steps[String(st.index)] : undefined;
    let state = info ? info.state : "pending";
    const truth = info && info.ground_truth;
    if ((state === "done" || state === "assisted") && truth && truth.position_error_mm > 1.0) state = "deviating";
    mesh.material.color.setHex(COLORS[state] ?? COLORS.pending);
    mesh.material.opacity = state === "pending" ? 0.55 : 1.0;
    mesh.material.transparent = state === "pending";
  }
}

function drawMoving(m) {
  if (!m) { if (moving) moving.visible = false; return; }
  const st = plan && plan.studs.find((s) => s.name === m.stud);
  if (!st) return;
  if (!moving || moving.userData.stud !== m.stud) {
    if (moving) scene.remove(moving);
    moving = studMesh(st.size_m, COLORS.running, 1.0);
    moving.userData.stud = m.stud;
    scene.add(moving);
  }
  moving.visible = true;
  setPose(moving, m.T);
}

function render() {
  controls.update();
  renderer.render(scene, camera);
  requestAnimationFrame(render);
}

// --- force plot ----------------------------------------------------------------------
const force = [];
function plotForce(w, t) {
  if (w) force.push([t, Math.hypot(w[0], w[1], w[2])]);
  while (force.length && force[0][0] < t - 10) force.shift();
  const cv = $("force"), g = cv.getContext("2d");
  g.clearRect(0, 0, cv.width, cv.height);
  const fmax = Math.max(20, ...force.map((f) => f[1]));
  g.strokeStyle = "#ccc"; g.fillStyle = "#666"; g.font = "11px sans-serif";
  for (const f of [0, fmax / 2, fmax]) {
    const y = cv.height - 15 - (f / fmax) * (cv.height - 25);
    g.beginPath(); g.moveTo(30, y); g.lineTo(cv.width, y); g.stroke();
    g.fillText(f.toFixed(0), 2, y + 4);
  }
  g.fillText("last 10 s", cv.width - 55, cv.height - 2);
  g.strokeStyle = "#c0392b"; g.beginPath();
  force.forEach(([tt, f], i) => {
    const x = 30 + ((tt - (t - 10)) / 10) * (cv.width - 30);
    const y = cv.height - 15 - (f / fmax) * (cv.height - 25);
    i ? g.lineTo(x, y) : g.moveTo(x, y);
  });
  g.stroke();
}

// --- steps, prompt, status -----------------------------------------------------------
function showAssembly(a) {
  const badge = $("status");
  badge.textContent = a ? a.status : "idle";
  badge.className = `badge ${a ? a.status : ""}`;
  $("current").textContent = a && a.current ? `${a.current.label}${a.current.service ? " · " + a.current.service : ""}` : "";
  const p = a && a.prompt;
  $("prompt").hidden = !p;
  if (p) {
    $("prompt-label").textContent = p.label;
    $("prompt-reason").textContent = p.reason;
    $("prompt-instructions").textContent = p.instructions;
  }
  if (!a) return;
  const body = $("steps-table").tBodies[0];
  const rows = Object.entries(a.steps).map(([i, s]) => {
    const st = plan && plan.steps[Number(i)];
    const v = s.verdict || {};
    const peak = v.metrics && v.metrics.peak_force_n !== undefined ? v.metrics.peak_force_n.toFixed(1) : "";
    const label = `step ${Number(i) + 1}${st ? " (stud " + st.stud + ")" : ""}`;
    return `<tr class="${s.state}" data-index="${i}"><td>${label}</td><td>${st ? st.mode : ""}</td><td>${s.state}</td><td>${v.outcome || ""}</td><td>${peak}</td></tr>`;
  });
  const html = rows.join("");
  if (body.dataset.html !== html) { body.innerHTML = html; body.dataset.html = html; }
  colourStuds(a.steps);
}

let sceneName = null;
function connect() {
  const es = new EventSource("/api/stream");
  es.onmessage = async (ev) => {
    const s = JSON.parse(ev.data);
    const a = s.assembly;
    if (a && a.name !== sceneName) { sceneName = a.name; await loadScene(); }
    drawRobots(s.robots);
    drawMoving(s.moving);
    plotForce(s.wrench_ext, s.t_wall);
    showAssembly(a);
    document.body.dataset.frames = String((Number(document.body.dataset.frames) || 0) + 1);
  };
  es.onerror = () => { $("status").textContent = "reconnecting"; };
}

async function loadLists() {
  const designs = await api("GET", "/api/designs");
  if (designs) $("design").innerHTML = designs.map((d) => `<option value="${d.id}">${d.id}: ${d.name}</option>`).join("");
  const cs = await api("GET", "/api/campaigns");
  if (cs) $("campaigns").innerHTML = cs.map((c) => {
    const s = c.summary || {};
    const arms = Object.entries(s.arms || {}).map(([k, v]) => `${k} ${v.successes ?? "?"}/${v.n ?? "?"}`).join(", ");
    return `<li>${c.name}: ${c.status || ""} ${arms}</li>`;
  }).join("") || "<li>none stored</li>";
}

$("start").onclick = () => {
  const steps = Number($("steps").value) || null;
  api("POST", "/api/assembly", { design_id: Number($("design").value), skill_id: Number($("skill").value), steps });
};
$("pause").onclick = () => api("POST", "/api/assembly/pause");
$("resume").onclick = () => api("POST", "/api/assembly/resume");
$("abort").onclick = () => api("POST", "/api/assembly/abort");
$("confirm").onclick = () => api("POST", "/api/assembly/answer", { confirm: true });
$("reject").onclick = () => api("POST", "/api/assembly/answer", { confirm: false });

loadLists();
connect();
render();
