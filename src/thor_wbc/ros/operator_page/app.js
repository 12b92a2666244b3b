// Live operator page: draws the JSON snapshots pushed on /ws (thor_wbc/ros/operator_page.py) and
// sends the operator's commands back. Plain JS, no library: it must work with no internet.
"use strict";

const SCALE = 320;          // px per m in the floor view
const HISTORY = 10.0;       // s of DCM/VRP history in the plots
const floor = document.getElementById("floor");
const ctx = floor.getContext("2d");
const view = { cx: 0.5, cy: 0.0, set: false };   // world point at the canvas centre
const history = [];                          // [t, dcm x, dcm y, vrp x, vrp y]
let last = null;
let ws = null;
let drag = null;

// exposed for tests and the console: frames drawn, the last snapshot, world <-> canvas mapping, and
// timing [ms from navigation start]: script run, socket open, first snapshot, robot first drawn
// (and that moment as a Unix time in ms)
window.__thor = { frames: 0, snapshot: null, toCanvas, toWorld, timing: { script: performance.now() } };

function toCanvas(x, y) {                   // world x forward = canvas up, world y left = canvas left
  return [floor.width / 2 - (y - view.cy) * SCALE, floor.height / 2 - (x - view.cx) * SCALE];
}
function toWorld(px, py) {
  return [view.cx + (floor.height / 2 - py) / SCALE, view.cy + (floor.width / 2 - px) / SCALE];
}

function hull(points) {                      // convex hull (monotone chain) of [x, y] points
  const p = points.slice().sort((a, b) => a[0] - b[0] || a[1] - b[1]);
  if (p.length < 3) return p;
  const cross = (o, a, b) => (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
  const lower = [], upper = [];
  for (const q of p) { while (lower.length >= 2 && cross(lower[lower.length - 2], lower[lower.length - 1], q) <= 0) lower.pop(); lower.push(q); }
  for (const q of p.slice().reverse()) { while (upper.length >= 2 && cross(upper[upper.length - 2], upper[upper.length - 1], q) <= 0) upper.pop(); upper.push(q); }
  return lower.slice(0, -1).concat(upper.slice(0, -1));
}

function polygon(points, stroke, fill, dashed) {
  if (points.length < 2) return;
  ctx.beginPath();
  points.forEach((p, i) => { const [u, v] = toCanvas(p[0], p[1]); i ? ctx.lineTo(u, v) : ctx.moveTo(u, v); });
  ctx.closePath();
  ctx.setLineDash(dashed ? [5, 4] : []);
  if (fill) { ctx.fillStyle = fill; ctx.fill(); }
  ctx.strokeStyle = stroke; ctx.stroke();
  ctx.setLineDash([]);
}

function dot(p, color, r) {
  if (!p) return;
  const [u, v] = toCanvas(p[0], p[1]);
  ctx.beginPath(); ctx.arc(u, v, r || 5, 0, 2 * Math.PI); ctx.fillStyle = color; ctx.fill();
}

function sole(x, y, yaw) {                   // sole outline 0.25 x 0.125 m (params/planner.yaml)
  const c = Math.cos(yaw), s = Math.sin(yaw);
  return [[0.125, 0.0625], [0.125, -0.0625], [-0.125, -0.0625], [-0.125, 0.0625]]
    .map(([a, b]) => [x + c * a - s * b, y + s * a + c * b]);
}

function arrow(x, y, yaw, color) {
  const [u, v] = toCanvas(x, y), [u2, v2] = toCanvas(x + 0.2 * Math.cos(yaw), y + 0.2 * Math.sin(yaw));
  ctx.strokeStyle = color; ctx.lineWidth = 2;
  ctx.beginPath(); ctx.moveTo(u, v); ctx.lineTo(u2, v2); ctx.stroke(); ctx.lineWidth = 1;
  dot([x, y], color, 4);
}

function grid() {
  ctx.strokeStyle = "#eee";
  const [x0, y0] = toWorld(floor.width, floor.height), [x1, y1] = toWorld(0, 0);
  for (let x = Math.floor(x0 * 2) / 2; x <= x1; x += 0.5) {
    const [, v] = toCanvas(x, 0); ctx.beginPath(); ctx.moveTo(0, v); ctx.lineTo(floor.width, v); ctx.stroke();
  }
  for (let y = Math.floor(y0 * 2) / 2; y <= y1; y += 0.5) {
    const [u] = toCanvas(0, y); ctx.beginPath(); ctx.moveTo(u, 0); ctx.lineTo(u, floor.height); ctx.stroke();
  }
}

function drawFloor(s) {
  ctx.clearRect(0, 0, floor.width, floor.height);
  grid();
  // the view jumps to the robot when it comes near the edge (a still view: a click lands where it points)
  if (s.pelvis && (!view.set || Math.abs(s.pelvis[0] - view.cx) > 0.55 || Math.abs(s.pelvis[1] - view.cy) > 0.65)) {
    view.cx = s.pelvis[0] + 0.3; view.cy = s.pelvis[1]; view.set = true;
  }
  for (const [side, x, y, yaw] of s.plan || []) polygon(sole(x, y, yaw), side === "left" ? "#69c" : "#c96", null, true);
  if (s.goal) arrow(s.goal[0], s.goal[1], s.goal[2], "#93c");
  (s.targets || []).forEach(([x, y, yaw], i) => {            // the active goal's waypoints, numbered
    arrow(x, y, yaw, "#c6c");
    const [u, v] = toCanvas(x, y);
    ctx.fillStyle = "#939"; ctx.fillText(String(i + 1), u + 6, v - 6);
  });
  const active = [];
  for (const side of ["left", "right"]) {
    const pts = (s.feet || {})[side] || [];
    const on = pts.filter((p) => p[2]);
    on.forEach((p) => active.push([p[0], p[1]]));
    polygon(hull(pts.map((p) => [p[0], p[1]])), side === "left" ? "#36c" : "#c63",
            on.length ? "rgba(120,120,120,0.15)" : null, on.length === 0);
  }
  polygon(hull(active), "#999", "rgba(150,150,150,0.18)", false);
  dot(s.com, "#2a7"); dot(s.dcm_ref, "#f90", 4); dot(s.dcm, "#d33"); dot(s.vrp, "#36c", 4); dot(s.cop, "#000", 3);
  if (drag) {
    const [x, y] = toWorld(drag.u0, drag.v0);
    arrow(x, y, drag.yaw, "#93c");
  }
}

function drawPlot(canvas, k, title) {
  const c = canvas.getContext("2d"), w = canvas.width, h = canvas.height;
  c.clearRect(0, 0, w, h); c.fillStyle = "#fff"; c.fillRect(0, 0, w, h);
  c.fillStyle = "#222"; c.fillText(title, 6, 14);
  if (history.length < 2) return;
  const t1 = history[history.length - 1][0], t0 = t1 - HISTORY;
  let lo = Infinity, hi = -Infinity;
  for (const r of history) for (const j of [k, k + 2]) { lo = Math.min(lo, r[j]); hi = Math.max(hi, r[j]); }
  const pad = Math.max(0.02, 0.1 * (hi - lo)); lo -= pad; hi += pad;
  c.fillText(`${hi.toFixed(2)} m`, w - 60, 14); c.fillText(`${lo.toFixed(2)} m`, w - 60, h - 6);
  for (const [j, color] of [[k, "#d33"], [k + 2, "#36c"]]) {
    c.strokeStyle = color; c.beginPath();
    history.forEach((r, i) => {
      const u = (r[0] - t0) / HISTORY * w, v = h - (r[j] - lo) / (hi - lo) * h;
      i ? c.lineTo(u, v) : c.moveTo(u, v);
    });
    c.stroke();
  }
}

function render() {
  const s = last;
  if (s) {
    drawFloor(s);
    drawPlot(document.getElementById("plot_x"), 1, "x: DCM (red), VRP (blue)");
    drawPlot(document.getElementById("plot_y"), 2, "y: DCM (red), VRP (blue)");
    window.__thor.frames += 1;
    if (!window.__thor.timing.drawn && s.feet && s.dcm) {
      window.__thor.timing.drawn = performance.now();
      window.__thor.timing.drawn_epoch_ms = Date.now();
    }
  }
  requestAnimationFrame(render);
}

function onSnapshot(s) {
  if (!last) window.__thor.timing.first = performance.now();
  last = s; window.__thor.snapshot = s;
  const state = document.getElementById("state");
  state.textContent = s.state || "no status";
  state.className = "state" + (s.ok ? "" : " fault");
  document.getElementById("time").textContent = s.t != null ? `t = ${s.t.toFixed(2)} s` : "";
  document.getElementById("message").textContent = s.message || "";
  document.getElementById("feedback").textContent = s.feedback || "";
  if (s.t != null && s.dcm && s.vrp) {
    if (history.length && s.t < history[history.length - 1][0]) history.length = 0;   // sim reset
    history.push([s.t, s.dcm[0], s.dcm[1], s.vrp[0], s.vrp[1]]);
    while (history.length && history[0][0] < s.t - HISTORY) history.shift();
  }
}

function send(msg) {
  if (ws && ws.readyState === WebSocket.OPEN) ws.send(JSON.stringify(msg));
}

function connect() {
  ws = new WebSocket(`ws://${location.host}/ws`);
  ws.onopen = () => { window.__thor.timing.open = window.__thor.timing.open || performance.now(); };
  ws.onmessage = (e) => {
    const m = JSON.parse(e.data);
    if (m.answer !== undefined) document.getElementById("answer").textContent = m.answer;
    else onSnapshot(m);
  };
  ws.onclose = () => {
    document.getElementById("state").textContent = "disconnected: retrying";
    setTimeout(connect, 1000);
  };
}

floor.addEventListener("mousedown", (e) => { drag = { u0: e.offsetX, v0: e.offsetY, yaw: last && last.pelvis ? last.pelvis[2] : 0 }; });
floor.addEventListener("mousemove", (e) => {
  if (!drag) return;
  const [x0, y0] = toWorld(drag.u0, drag.v0), [x, y] = toWorld(e.offsetX, e.offsetY);
  if (Math.hypot(x - x0, y - y0) > 0.03) drag.yaw = Math.atan2(y - y0, x - x0);
});
floor.addEventListener("mouseup", () => {
  if (!drag) return;
  const [x, y] = toWorld(drag.u0, drag.v0);
  const step = parseFloat(document.getElementById("step").value) || 0;
  send({ cmd: "walk_to", x, y, yaw: drag.yaw, step_duration: step });
  drag = null;
});
document.querySelectorAll("button[data-behavior]").forEach((b) =>
  b.addEventListener("click", () => send({ cmd: "behavior", behavior: b.dataset.behavior })));
document.getElementById("push").addEventListener("click", () => send({ cmd: "push", force: [0, 150, 0] }));

connect();
requestAnimationFrame(render);
