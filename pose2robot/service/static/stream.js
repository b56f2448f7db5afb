"use strict";
// The live stream page: start/stop through /api/stream, poll the status, draw both twins (front view).
const $ = (id) => document.getElementById(id);
const BONES = [[0, 1], [1, 2], [1, 3], [3, 4], [4, 5], [1, 6], [6, 7], [7, 8], [0, 9], [9, 10], [10, 11],
  [0, 12], [12, 13], [13, 14]];

function headers() {
  const h = { "Content-Type": "application/json" };
  const token = $("token").value.trim();
  if (token) h["Authorization"] = "Bearer " + token;
  return h;
}

async function call(path, body) {
  const r = await fetch(path, { method: "POST", headers: headers(), body: JSON.stringify(body || {}) });
  const data = await r.json();
  $("error").textContent = r.ok ? "" : ((data.error && `${data.error.type}: ${data.error.message}`) || JSON.stringify(data));
  return data;
}

// The robot the stream maps onto: the one chosen on the operator page (GET /api/robots); the mapping select
// is YuMi's (InMoov and NAO use their profile's mapping, the API refuses a mapping for them).
let chosen = { name: "yumi", label: "YuMi", cell: "yumi" };
async function loadRobots() {
  try {
    const r = await (await fetch("/api/robots")).json();
    const entry = r.robots.find((x) => x.name === r.selected) || { label: r.selected };
    const cell = r.robots.find((x) => x.name === r.cell) || { label: r.cell };
    chosen = { name: r.selected, label: entry.label, cell: r.cell };
    $("mapping").disabled = r.selected !== "yumi";
    $("robot-name").textContent = `robot: maps onto ${entry.label}` + (r.selected === r.cell
      ? ` (the cell's robot)` : `; the cell's robot is ${cell.label}: choose it on the operator page to drive it`);
  } catch (e) { $("error").textContent = String(e); }
}

$("start-form").addEventListener("submit", async (e) => {
  e.preventDefault();
  await loadRobots();
  const body = { listen_host: $("host").value, listen_port: Number($("port").value), robot: $("robot").checked };
  if (chosen.name === "yumi") body.mapping = $("mapping").value;
  call("/api/stream/start", body);
});
$("stop").addEventListener("click", () => call("/api/stream/stop"));

function draw(s) {
  const c = $("twins"), g = c.getContext("2d");
  g.clearRect(0, 0, c.width, c.height);
  // front view (facing the viewer): +y (the body's left) on the viewer's right, +z up; px per metre
  const px = (p, cx, cy, scale) => [cx + p[1] * scale, cy - p[2] * scale];
  g.lineWidth = 3;
  if (s.human_twin_m) {
    const P = s.human_twin_m.map((p) => px(p, 180, 230, 150));
    g.strokeStyle = "#444";
    for (const [a, b] of BONES) { g.beginPath(); g.moveTo(...P[a]); g.lineTo(...P[b]); g.stroke(); }
  }
  if (s.robot_arms_m) {
    // fit the arms into the right half: YuMi's in yumi_body, InMoov's / NAO's in their chest frame
    // (s.robot_arms_frame), whose sizes differ (NAO is 0.58 m tall)
    const pts = [...s.robot_arms_m.left, ...s.robot_arms_m.right];
    const ys = pts.map((p) => p[1]), zs = pts.map((p) => p[2]);
    const span = Math.max(Math.max(...ys) - Math.min(...ys), Math.max(...zs) - Math.min(...zs), 0.05);
    const scale = Math.min(400, 300 / span);
    const cy = 180 + ((Math.max(...zs) + Math.min(...zs)) / 2) * scale;
    const cx = 540 - ((Math.max(...ys) + Math.min(...ys)) / 2) * scale;
    for (const [side, colour] of [["left", "#1f5fbf"], ["right", "#c0392b"]]) {
      const P = s.robot_arms_m[side].map((p) => px(p, cx, cy, scale));
      g.strokeStyle = colour;
      g.beginPath(); g.moveTo(...P[0]); for (const q of P.slice(1)) g.lineTo(...q); g.stroke();
    }
    g.fillStyle = "#444";
    g.fillText(`${(s.robot && s.robot.label) || ""} arms (${s.robot_arms_frame})`, 400, 350);
  }
}

let polls = 0;
async function poll() {
  if (++polls % 8 === 0) loadRobots();  // the robot chosen on the operator page may change meanwhile
  try {
    const s = await (await fetch("/api/stream/status")).json();
    if (s.state === "idle") { $("figures").textContent = "idle"; $("robot-status").textContent = "robot: not driven by the stream"; }
    else {
      const label = (s.robot && s.robot.label) || "";
      $("figures").textContent = `${s.state} on ${s.listen}, ${label} ${s.mapping} mapping: ${s.frame_rate_hz} frames/s, ` +
        `${s.frames} frames, ${s.missed_deadlines} missed deadlines, ${s.lost_frames} lost, ` +
        `${s.superseded_frames} superseded, latency p99 ${s.latency_ms_p99 ?? "-"} ms`;
      const r = s.robot;
      const ctrl = r && r.name === "yumi" ? "PLC" : "robot PC";
      $("robot-status").textContent = !r || !r.delivery ? `robot: ${r ? r.label : ""} not driven by the stream`
        : r.drives ? `robot: ${r.label} DRIVEN by the stream (${ctrl} ${r.address}), ${r.commands} commands acknowledged` +
          (r.name === "yumi" ? "" : `, ${r.heartbeats} heartbeats`)
        : `robot: ${r.label} released (${ctrl} ${r.address}, ${r.commands} commands sent; the robot holds)`;
      if (s.error) $("error").textContent = s.error;
      draw(s);
    }
  } catch (e) { $("error").textContent = String(e); }
  setTimeout(poll, 250);
}
loadRobots().then(poll);
