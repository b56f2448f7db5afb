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

$("start-form").addEventListener("submit", (e) => {
  e.preventDefault();
  call("/api/stream/start", { listen_host: $("host").value, listen_port: Number($("port").value),
    mapping: $("mapping").value, robot: $("robot").checked });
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
    for (const [side, colour] of [["left", "#1f5fbf"], ["right", "#c0392b"]]) {
      const P = s.robot_arms_m[side].map((p) => px(p, 540, 340, 400));
      g.strokeStyle = colour;
      g.beginPath(); g.moveTo(...P[0]); g.lineTo(...P[1]); g.lineTo(...P[2]); g.stroke();
    }
  }
}

async function poll() {
  try {
    const s = await (await fetch("/api/stream/status")).json();
    if (s.state === "idle") { $("figures").textContent = "idle"; $("robot-status").textContent = "robot: not driven by the stream"; }
    else {
      $("figures").textContent = `${s.state} on ${s.listen}, ${s.mapping}: ${s.frame_rate_hz} frames/s, ` +
        `${s.frames} frames, ${s.missed_deadlines} missed deadlines, ${s.lost_frames} lost, ` +
        `${s.superseded_frames} superseded, latency p99 ${s.latency_ms_p99 ?? "-"} ms`;
      const r = s.robot;
      $("robot-status").textContent = !r || !r.delivery ? "robot: not driven by the stream"
        : r.drives ? `robot: DRIVEN by the stream (PLC ${r.address}), ${r.commands} commands acknowledged`
        : `robot: released (PLC ${r.address}, ${r.commands} commands sent; the robot holds)`;
      if (s.error) $("error").textContent = s.error;
      draw(s);
    }
  } catch (e) { $("error").textContent = String(e); }
  setTimeout(poll, 250);
}
poll();
