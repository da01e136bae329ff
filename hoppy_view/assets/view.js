// HOPPY live view: draws the frames the server sends over /ws (JSON), sends controls back.
// Plain JavaScript and canvas, no libraries. State is exposed as window.hoppy for tests.
"use strict";

const WINDOW_S = 6;        // plot window (s of data time)
const TRACE_S = 3;         // foot trace length (s)
const KEEP_S = 8;          // samples kept in the page
const SPEED_AVG_S = 1.0;   // measured speed: boom travel over this window

const H = {
  model: null, controls: false, samples: [], hops: [], status: {},
  frames: 0, received: 0, speed: NaN, lastT: NaN, paused: false, acks: 0, connected: false,
};
window.hoppy = H;

// ---- connection ----------------------------------------------------------------------
let ws = null;
function connect() {
  ws = new WebSocket(`ws://${location.host}/ws`);
  ws.onopen = () => { H.connected = true; };
  ws.onclose = () => { H.connected = false; setTimeout(connect, 1000); };
  ws.onmessage = (ev) => {
    const m = JSON.parse(ev.data);
    if (m.type === "model") { H.model = m.model; H.controls = m.controls; setControls(); }
    else if (m.type === "frame") onFrame(m);
    else if (m.type === "ack") H.acks += 1;
  };
}
function send(obj) { if (ws && ws.readyState === 1) ws.send(JSON.stringify(obj)); }

function onFrame(m) {
  H.frames += 1;
  for (const s of m.samples) {
    // A reset or a new run goes back in time: start afresh.
    if (H.samples.length && s.t < H.samples[H.samples.length - 1].t - 0.5) H.samples = [];
    H.samples.push(s);
    H.received += 1;
  }
  for (const h of m.hops) H.hops.push(h);
  if (H.hops.length > 400) H.hops.splice(0, H.hops.length - 400);
  H.status = m.status;
  if (H.samples.length) {
    H.lastT = H.samples[H.samples.length - 1].t;
    const cut = H.lastT - KEEP_S;
    let i = 0;
    while (i < H.samples.length && H.samples[i].t < cut) i++;
    if (i) H.samples.splice(0, i);
  }
  H.speed = measuredSpeed();
}

// Forward speed (m/s) from the boom yaw over the last SPEED_AVG_S: forward is yaw decreasing.
function measuredSpeed() {
  const n = H.samples.length;
  if (!H.model || n < 2) return NaN;
  const b = H.samples[n - 1];
  let a = H.samples[0];
  for (let i = n - 1; i >= 0; i--) { if (b.t - H.samples[i].t >= SPEED_AVG_S) { a = H.samples[i]; break; } }
  if (b.t - a.t <= 0) return NaN;
  return -(b.q[0] - a.q[0]) * H.model.boom_radius / (b.t - a.t);
}

// ---- controls ------------------------------------------------------------------------
const $ = (id) => document.getElementById(id);
function setControls() {
  for (const id of ["speed", "vpeak", "kick_fwd", "kick_back", "kick_up", "pause", "reset", "kick_n"]) {
    $(id).disabled = !H.controls;
  }
}
$("speed").addEventListener("input", () => {
  const v = parseFloat($("speed").value);
  $("speed_v").textContent = v.toFixed(2);
  send({ op: "speed", value: v });
});
$("vpeak").addEventListener("change", () => {
  const v = parseFloat($("vpeak").value);
  $("vpeak_v").textContent = v.toFixed(0);
  send({ op: "vertical_peak", value: v });
});
function kick(dir) {
  const n = parseFloat($("kick_n").value) || 0;
  const s = H.samples[H.samples.length - 1];
  const yaw = s ? s.q[0] : 0;
  // Tangent of the boom circle for increasing yaw; forward is the opposite.
  const tx = -Math.sin(yaw), ty = Math.cos(yaw);
  let f = [0, 0, 0];
  if (dir === "fwd") f = [-tx * n, -ty * n, 0];
  if (dir === "back") f = [tx * n, ty * n, 0];
  if (dir === "up") f = [0, 0, n];
  send({ op: "kick", force: f });
}
$("kick_fwd").onclick = () => kick("fwd");
$("kick_back").onclick = () => kick("back");
$("kick_up").onclick = () => kick("up");
$("pause").onclick = () => {
  H.paused = !H.paused;
  $("pause").textContent = H.paused ? "resume" : "pause";
  send({ op: "pause", value: H.paused });
};
$("reset").onclick = () => send({ op: "reset" });
// Tests (and the console) drive the controls the way a user does.
H.setSpeed = (v) => { $("speed").value = v; $("speed").dispatchEvent(new Event("input")); };
H.setVerticalPeak = (v) => { $("vpeak").value = v; $("vpeak").dispatchEvent(new Event("change")); };

// ---- drawing helpers -----------------------------------------------------------------
function ctx2d(id) {
  const c = $(id);
  const g = c.getContext("2d");
  g.clearRect(0, 0, c.width, c.height);
  return [c, g];
}
function line(g, pts, color, width) {
  if (pts.length < 2) return;
  g.strokeStyle = color; g.lineWidth = width || 1; g.beginPath();
  g.moveTo(pts[0][0], pts[0][1]);
  for (let i = 1; i < pts.length; i++) g.lineTo(pts[i][0], pts[i][1]);
  g.stroke();
}
function dot(g, p, r, color) { g.fillStyle = color; g.beginPath(); g.arc(p[0], p[1], r, 0, 2 * Math.PI); g.fill(); }

// ---- side view -----------------------------------------------------------------------
function drawSide() {
  const [c, g] = ctx2d("side");
  const n = H.samples.length;
  if (!H.model || !n) { g.fillText("waiting for /joint_states", 20, 20); return; }
  const cur = H.samples[n - 1];
  const hip = H.model.hip_frame, toe = cur.s.length - 1;
  const scale = c.height / 0.55;                      // px per m
  const cx = cur.s[hip][0];                           // follow the hip
  const X = (s) => c.width / 2 + (s - cx) * scale;
  const Y = (z) => c.height - 20 - z * scale;
  // ground and distance ticks
  line(g, [[0, Y(0)], [c.width, Y(0)]], "#555", 2);
  g.fillStyle = "#777";
  for (let m = Math.floor(cx - 2); m <= cx + 2; m += 0.25) {
    line(g, [[X(m), Y(0)], [X(m), Y(0) + 6]], "#777", 1);
  }
  // foot trace, stance red
  const trace = H.samples.filter((s) => s.t >= cur.t - TRACE_S);
  for (let i = 1; i < trace.length; i++) {
    const a = trace[i - 1], b = trace[i];
    line(g, [[X(a.s[toe][0]), Y(a.s[toe][1])], [X(b.s[toe][0]), Y(b.s[toe][1])]],
      b.c ? "#d32f2f" : "#90a4ae", b.c ? 3 : 1.5);
  }
  // the leg: hip -> knee -> toe, and the boom end (a block at the hip)
  const leg = cur.s.slice(hip).map((p) => [X(p[0]), Y(p[1])]);
  g.fillStyle = "#37474f"; g.fillRect(leg[0][0] - 10, leg[0][1] - 8, 20, 16);
  line(g, leg, "#1565c0", 6);
  for (const p of leg) dot(g, p, 4, "#0d47a1");
  dot(g, leg[leg.length - 1], 5, cur.c ? "#d32f2f" : "#0d47a1");
  g.fillStyle = "#222";
  g.fillText(`t = ${cur.t.toFixed(2)} s   speed ${isFinite(H.speed) ? H.speed.toFixed(2) : "-"} m/s` +
    `   ${cur.c ? "STANCE" : "flight"}   F = ${cur.f.toFixed(1)} N`, 10, 14);
}

// ---- 3D view -------------------------------------------------------------------------
let az = -0.9, el = 0.45, dragging = null;
$("three").addEventListener("mousedown", (e) => { dragging = [e.clientX, e.clientY, az, el]; });
window.addEventListener("mouseup", () => { dragging = null; });
window.addEventListener("mousemove", (e) => {
  if (!dragging) return;
  az = dragging[2] + (e.clientX - dragging[0]) * 0.01;
  el = Math.max(-0.2, Math.min(1.4, dragging[3] + (e.clientY - dragging[1]) * 0.01));
});
function project(c, p) {
  // camera on a sphere around the origin looking at (0, 0, 0.1)
  const ca = Math.cos(az), sa = Math.sin(az), ce = Math.cos(el), se = Math.sin(el);
  const x = p[0], y = p[1], z = p[2] - 0.1;
  const xr = ca * x - sa * y, yr = sa * x + ca * y;       // yaw
  const depth = ce * yr + se * z, up = -se * yr + ce * z;  // pitch
  const d = 2.2 - depth;                                   // camera distance
  const f = c.height * 1.6 / Math.max(d, 0.1);
  return [c.width / 2 + xr * f, c.height / 2 - up * f];
}
function drawThree() {
  const [c, g] = ctx2d("three");
  const n = H.samples.length;
  if (!H.model || !n) return;
  const cur = H.samples[n - 1];
  const R = H.model.boom_radius;
  // floor: the circle the hip runs on, and spokes
  const circle = [];
  for (let i = 0; i <= 72; i++) { const a = i / 72 * 2 * Math.PI; circle.push(project(c, [R * Math.cos(a), R * Math.sin(a), 0])); }
  line(g, circle, "#b0bec5", 1);
  for (let i = 0; i < 8; i++) { const a = i / 8 * 2 * Math.PI; line(g, [project(c, [0, 0, 0]), project(c, [R * 1.2 * Math.cos(a), R * 1.2 * Math.sin(a), 0])], "#eceff1", 1); }
  // foot trace
  const toe = cur.p.length - 1;
  const trace = H.samples.filter((s) => s.t >= cur.t - TRACE_S);
  for (let i = 1; i < trace.length; i++) {
    line(g, [project(c, trace[i - 1].p[toe]), project(c, trace[i].p[toe])], trace[i].c ? "#d32f2f" : "#90a4ae", trace[i].c ? 3 : 1);
  }
  // gantry: post from the floor to the pitch pivot, boom to the hip; then the leg
  const hip = H.model.hip_frame;
  const pts = cur.p.map((p) => project(c, p));
  line(g, [project(c, [0, 0, 0]), ...pts.slice(0, hip + 1)], "#455a64", 5);
  line(g, pts.slice(hip), "#1565c0", 5);
  for (const p of pts.slice(hip)) dot(g, p, 3, "#0d47a1");
  dot(g, pts[toe], 4, cur.c ? "#d32f2f" : "#0d47a1");
}

// ---- plots ---------------------------------------------------------------------------
function timePlot(id, series, fixedRange) {
  const [c, g] = ctx2d(id);
  const t1 = H.lastT, t0 = t1 - WINDOW_S;
  if (!isFinite(t1)) return;
  let lo = Infinity, hi = -Infinity;
  for (const s of series) for (const [t, v] of s.pts) if (t >= t0 && isFinite(v)) { lo = Math.min(lo, v); hi = Math.max(hi, v); }
  if (fixedRange) { lo = Math.min(lo, fixedRange[0]); hi = Math.max(hi, fixedRange[1]); }
  if (!isFinite(lo)) { lo = 0; hi = 1; }
  if (hi - lo < 1e-6) { hi += 0.5; lo -= 0.5; }
  const pad = 0.08 * (hi - lo); lo -= pad; hi += pad;
  const X = (t) => 40 + (t - t0) / WINDOW_S * (c.width - 50);
  const Y = (v) => c.height - 14 - (v - lo) / (hi - lo) * (c.height - 24);
  g.fillStyle = "#666"; g.font = "10px sans-serif";
  for (const v of [lo + pad, (lo + hi) / 2, hi - pad]) { g.fillText(v.toFixed(2), 2, Y(v) + 3); line(g, [[40, Y(v)], [c.width - 10, Y(v)]], "#eee", 1); }
  if (lo < 0 && hi > 0) line(g, [[40, Y(0)], [c.width - 10, Y(0)]], "#bbb", 1);
  let lx = 46;
  for (const s of series) {
    const pts = s.pts.filter(([t, v]) => t >= t0 && isFinite(v)).map(([t, v]) => [X(t), Y(v)]);
    if (s.dots) for (const p of pts) dot(g, p, 3, s.color); else line(g, pts, s.color, s.width || 1.5);
    g.fillStyle = s.color; g.fillText(s.name, lx, 10); lx += g.measureText(s.name).width + 14;
  }
}
function stanceBands(id) {
  // shade stance phases under a time plot
  const c = $(id), g = c.getContext("2d");
  const t1 = H.lastT, t0 = t1 - WINDOW_S;
  const X = (t) => 40 + (t - t0) / WINDOW_S * (c.width - 50);
  g.fillStyle = "rgba(211,47,47,0.10)";
  let start = null;
  for (const s of H.samples) {
    if (s.t < t0) continue;
    if (s.c && start === null) start = s.t;
    if (!s.c && start !== null) { g.fillRect(X(start), 0, X(s.t) - X(start), c.height); start = null; }
  }
  if (start !== null) g.fillRect(X(start), 0, X(t1) - X(start), c.height);
}
function drawPlots() {
  if (!H.model) return;
  const R = H.model.boom_radius, hip = H.model.hip_frame;
  const inst = H.samples.map((s) => [s.t, -s.dq[0] * R]);
  const hops = H.hops.filter((h) => h.mean_speed !== null).map((h) => [h.t, -h.mean_speed]);
  const cmd = H.status.cmd_speed;
  const cmdPts = (cmd !== undefined && cmd !== null) ? [[H.lastT - WINDOW_S, cmd], [H.lastT, cmd]] : [];
  timePlot("plot_speed", [
    { name: "boom speed", pts: inst, color: "#90a4ae", width: 1 },
    { name: "per hop", pts: hops, color: "#1565c0", dots: true },
    { name: "commanded", pts: cmdPts, color: "#2e7d32", width: 2 },
  ], [0, 0]);
  stanceBands("plot_speed");
  timePlot("plot_height", [
    { name: "hip height", pts: H.samples.map((s) => [s.t, s.p[hip][2]]), color: "#6a1b9a" },
    { name: "apex", pts: H.hops.map((h) => [h.t, h.apex]), color: "#e65100", dots: true },
  ]);
  stanceBands("plot_height");
  timePlot("plot_force", [{ name: "normal force", pts: H.samples.map((s) => [s.t, s.f]), color: "#d32f2f" }], [0, 1]);
  stanceBands("plot_force");
  drawTorque();
}
function drawTorque() {
  const [c, g] = ctx2d("plot_torque");
  const polys = H.model.polygons;
  const w = c.width / polys.length;
  polys.forEach((poly, k) => {
    const vs = poly.vertices;
    if (!vs.length) return;
    let wl = Infinity, wh = -Infinity, tl = Infinity, th = -Infinity;
    for (const [a, b] of vs) { wl = Math.min(wl, a); wh = Math.max(wh, a); tl = Math.min(tl, b); th = Math.max(th, b); }
    const X = (a) => k * w + 10 + (a - wl) / (wh - wl) * (w - 20);
    const Y = (b) => c.height - 12 - (b - tl) / (th - tl) * (c.height - 26);
    g.fillStyle = "#f1f8e9"; g.beginPath(); g.moveTo(X(vs[0][0]), Y(vs[0][1]));
    for (const [a, b] of vs) g.lineTo(X(a), Y(b));
    g.closePath(); g.fill(); g.strokeStyle = "#558b2f"; g.stroke();
    line(g, [[X(wl), Y(0)], [X(wh), Y(0)]], "#ccc", 1);
    line(g, [[X(0), Y(tl)], [X(0), Y(th)]], "#ccc", 1);
    const recent = H.samples.filter((s) => s.t >= H.lastT - 0.6);
    recent.forEach((s, i) => dot(g, [X(s.dq[poly.index]), Y(s.e[poly.index])], i === recent.length - 1 ? 4 : 1.5,
      i === recent.length - 1 ? "#d84315" : "rgba(21,101,192,0.5)"));
    g.fillStyle = "#333"; g.font = "10px sans-serif";
    g.fillText(`${poly.joint}: w ${wl.toFixed(0)}..${wh.toFixed(0)} rad/s, tau ${tl.toFixed(1)}..${th.toFixed(1)} N m`, k * w + 12, 10);
  });
}

// ---- main loop -----------------------------------------------------------------------
function status() {
  const d = H.status["diag:hoppy_sim: stepping"] || {};
  const p = H.status["param:vertical_peak"];
  $("status").textContent = (H.connected ? "live" : "disconnected") +
    (H.controls ? "" : " (read-only)") +
    `  t ${isFinite(H.lastT) ? H.lastT.toFixed(2) : "-"}s  hops ${d.hops || "-"}  overruns ${d.overruns || "-"}` +
    (p ? `  vertical_peak ${p.value} ${p.ok ? "ok" : "REFUSED"}` : "");
}
// Redraw at most RENDER_HZ: software-rendered canvases are not free on a small machine.
const RENDER_HZ = 20;
function render() {
  drawSide(); drawThree(); drawPlots(); status();
  H.renders = (H.renders || 0) + 1;
  setTimeout(() => requestAnimationFrame(render), 1000 / RENDER_HZ);
}
connect();
requestAnimationFrame(render);
