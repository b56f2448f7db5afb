// pose2robot operator page: plain JavaScript, no build step, nothing loaded from outside this server.
// Query parameters (for demos and the browser test):
//   ?demo=1                      upload the bundled demo photo on load
//   &drag=x0,y0,x1,y1            then drag a person box on the photo (pointer events at those CSS pixels from
//                                the canvas content's top-left corner) and press "Recognise in box"
//   &slider=left_elbow.y:-60     then move that slider (joint.axis:degrees; several separated by commas)
//   &fail=1                      then upload a photo without a person (blank grey): a failed recognition
//   &robot=nao                   before the demo photo, choose that robot in the robot select (as a user does)
//   &crop=top                    upload the demo photo's top half instead (an uncertain estimate: half a person)
//   &token=T&send=1              then type the robot token and press "Send to robot"
//   &confirm=1                   then, if the pose is uncertain, press "Send the uncertain pose"
// An uncertain transfer (its verdict, shown with its reasons) is sent only after a second, separate click:
// "Send to robot" then shows the reasons and "Send the uncertain pose", which sends with confirm_uncertain.
// What the page shows always belongs to the photo on show (or to a twin set by hand on this page): nothing
// from an earlier user of the service is shown on load, and a new photo clears the previous one's results.
"use strict";

const $ = (id) => document.getElementById(id);
const AXES = ["x", "y", "z"];
const css = getComputedStyle(document.documentElement); // colours are defined once, in style.css
const SIDE_COLOUR = { left: css.getPropertyValue("--left").trim(), right: css.getPropertyValue("--right").trim() };
const state = {
  transfer: null, twin: null, health: null, viewerReady: false,
  recognisedHere: false, // a photo was recognised on this page (so "Back to recognised pose" is its pose)
  photo: null, blob: null, blobName: "", skeleton: null, scale: 1, // the shown photo and its recognised skeleton
  box: null, drag: null, // person box [x0, y0, x1, y1] in image px (drawn on the photo); the drag in progress
  usedBox: null, // the box the shown recognition was made with
  robots: null, // GET /api/robots: the robots to map onto, the chosen one and the cell's
  sending: null, // the promise of the send in progress (a click on Send or on the confirmation)
};
const MIN_BOX_PX = 8; // as the API: at least 8 px on the longer side

// ---- API ----------------------------------------------------------------------------------------
async function api(method, path, { json, form, auth = false } = {}) {
  const headers = {};
  let body;
  if (form) body = form;
  else if (json !== undefined) { headers["Content-Type"] = "application/json"; body = JSON.stringify(json); }
  if (auth) {
    const token = $("token").value.trim();
    if (token) headers["Authorization"] = "Bearer " + token;
  }
  const response = await fetch(path, { method, headers, body });
  let data = null;
  try { data = await response.json(); } catch (_) { /* not JSON */ }
  if (!response.ok) {
    const err = (data && data.error) || { type: "HTTP " + response.status, message: response.statusText };
    throw Object.assign(new Error(err.message), { type: err.type, status: response.status });
  }
  return data;
}

function showError(e) {
  const box = $("errors");
  box.textContent = (e.type || "Error") + ": " + e.message;
  box.hidden = false;
}
function clearError() { $("errors").hidden = true; $("errors").textContent = ""; }
// Fixed decimals without "-0": a value that rounds to zero is shown as 0.
const fmt = (v, nd = 2) => (v === undefined || v === null ? "–" : (Number(Number(v).toFixed(nd)) + 0).toFixed(nd));
const deg = (rad) => rad * 180 / Math.PI;

// ---- health -------------------------------------------------------------------------------------
async function loadHealth() {
  const h = await api("GET", "/api/health");
  state.health = h;
  const est = h.estimator.loaded ? `estimator ${h.estimator.backend}` : "no estimator (photo upload off)";
  const plc = h.plc.configured ? `PLC ${h.plc.address}` : "no PLC";
  const ctl = h.robot_control ? "robot control on (token)" : "robot control off";
  $("health").textContent = `${est} · ${plc} · ${ctl}`;
  for (const id of ["stop-btn", "fault-reset-btn", "state-btn"]) $(id).disabled = !h.plc.configured;
  updateRobotControls();
}

// ---- the robot to map onto (a select; the service keeps the choice: PUT /api/robots/selected) -----
const robotLabel = () => (state.robots ? state.robots.robots.find((r) => r.name === state.robots.selected).label : "YuMi");
// Only the cell's robot (pose2robot serve --robot) can be sent to; another robot is mapped and shown only.
const canSend = () => Boolean(state.health && state.health.plc.configured && state.robots &&
  state.robots.selected === state.robots.cell);

async function loadRobots() {
  state.robots = await api("GET", "/api/robots");
  const select = $("robot-select");
  select.innerHTML = "";
  for (const r of state.robots.robots) {
    const option = document.createElement("option");
    option.value = r.name;
    option.textContent = r.label + (r.name === state.robots.cell ? " (the cell's robot)" : "");
    select.appendChild(option);
  }
  select.value = state.robots.selected;
  showRobotChoice();
}

function showRobotChoice() {
  const label = robotLabel();
  for (const el of document.querySelectorAll(".robot-label")) el.textContent = label;
  const chosen = state.robots.robots.find((r) => r.name === state.robots.selected);
  const cell = state.robots.robots.find((r) => r.name === state.robots.cell);
  $("robot-info").textContent = `${chosen.joints.length} joints` +
    (chosen.name === cell.name ? "" : ` · mapped and shown only: the cell's robot is ${cell.label}`);
  document.body.dataset.robot = chosen.name;
  updateRobotControls();
}

function updateRobotControls() {
  if (!state.health) return;
  $("follow").disabled = !(canSend() && state.health.robot_control);
  if ($("follow").disabled) $("follow").checked = false;
  $("send-btn").disabled = !(state.transfer && canSend());
}

async function chooseRobot(name) {
  clearError();
  state.robots = await api("PUT", "/api/robots/selected", { json: { robot: name } });
  showRobotChoice();
  // what is on show was mapped onto the previous robot: map the twin on show again, or show nothing
  if (state.twin) await loadTwin(null, true); else forgetTransfer();
}

// ---- photo, keypoints and person box ------------------------------------------------------------
// The photo is shown as soon as it is chosen, so that when recognition fails (or finds the wrong person)
// the operator can drag a box around the person and recognise inside it (POST /api/transfers?box=...).
let uploads = 0; // number of the newest upload: the answer to an older one, arriving late, is dropped
const boxParam = (box) => box.map((v) => v.toFixed(1)).join(","); // X0,Y0,X1,Y1 as the API takes it

async function uploadBlob(blob, name, box = null) {
  clearError();
  const mine = ++uploads;
  state.blob = blob; state.blobName = name; state.skeleton = null; state.box = box; state.usedBox = null;
  forgetTransfer(); // what is on show belongs to the previous photo: nothing may be sent from it now
  let photo = null;
  try { photo = await createImageBitmap(blob); } catch (_) { /* not decodable here: the server says why */ }
  if (mine !== uploads) return;
  state.photo = photo;
  if (photo) drawPhoto(); else clearPhoto();
  $("photo").dataset.box = "";
  $("photo-info").textContent = box ? "recognising inside the box…" : "recognising…";
  const form = new FormData();
  form.append("image", blob, name);
  const query = box ? "?box=" + boxParam(box) : "";
  try {
    const t = await api("POST", "/api/transfers" + query, { form });
    if (mine !== uploads) return; // a newer photo was chosen meanwhile
    state.skeleton = t.skeleton; state.usedBox = box; state.recognisedHere = true;
    showTransfer(t);
    drawPhoto();
    $("photo").dataset.box = box ? boxParam(box) : "";
    await loadTwin(null, false); // sliders start from the recognised pose; the result stays the photo's
  } catch (e) {
    if (mine !== uploads) return;
    $("photo-info").textContent = state.photo
      ? "no result: drag a box around the person on the photo, then press “Recognise in box”"
      : "no result";
    showError(e);
    throw e;
  } finally {
    if (mine === uploads) updateBoxControls();
  }
}

// Nothing on show may outlive its photo: results, 2D and 3D views and the sliders are cleared, and Send is
// disabled, until the new photo (or a hand-set twin) gives a transfer.
function forgetTransfer() {
  state.transfer = null;
  $("send-btn").disabled = true;
  showVerdict(null);
  for (const id of ["result-id", "result-source", "acc-left", "acc-right", "acc-mean", "acc-actual-left",
    "acc-actual-right", "acc-actual-mean", "timings", "saturated"]) $(id).textContent = "–";
  for (const id of ["report-link", "viewer-link"]) $(id).hidden = true;
  $("robot-joints").tBodies[0].innerHTML = "";
  for (const v of ["human-front", "human-side", "robot-front", "robot-side"]) $(v).innerHTML = "";
  clearScene();
  forgetTwin();
}

function forgetTwin() {
  state.twin = null;
  $("sliders").innerHTML = "";
  $("twin-hint").hidden = false;
  $("reset-last").disabled = !state.recognisedHere;
}

function clearPhoto() {
  const canvas = $("photo");
  canvas.getContext("2d").clearRect(0, 0, canvas.width, canvas.height);
  canvas.dataset.keypoints = "0";
}

function drawPhoto() {
  const canvas = $("photo");
  const img = state.photo;
  const scale = state.scale = Math.min(480 / img.width, 360 / img.height, 4);
  canvas.width = Math.round(img.width * scale);
  canvas.height = Math.round(img.height * scale);
  const ctx = canvas.getContext("2d");
  ctx.drawImage(img, 0, 0, canvas.width, canvas.height);
  const box = state.drag ? dragBox() : state.box;
  if (box) {
    ctx.setLineDash([6, 4]); ctx.lineWidth = 2; ctx.strokeStyle = "#f1c40f";
    ctx.strokeRect(box[0] * scale, box[1] * scale, (box[2] - box[0]) * scale, (box[3] - box[1]) * scale);
    ctx.setLineDash([]);
  }
  const skeleton = state.skeleton;
  if (!skeleton) { canvas.dataset.keypoints = "0"; return; }
  const kp = skeleton.keypoints_2d, conf = skeleton.confidence;
  const at = (n) => [kp[n][0] * scale, kp[n][1] * scale];
  ctx.lineWidth = 3;
  for (const [a, b] of state.transfer.view.human.bones) {
    ctx.strokeStyle = SIDE_COLOUR[b.split("_")[0]] || "#f1c40f";
    ctx.beginPath(); ctx.moveTo(...at(a)); ctx.lineTo(...at(b)); ctx.stroke();
  }
  let drawn = 0;
  for (const n of Object.keys(kp)) {
    ctx.fillStyle = "#fff"; ctx.strokeStyle = "#000"; ctx.lineWidth = 1;
    ctx.beginPath(); ctx.arc(...at(n), 2 + 4 * conf[n], 0, 2 * Math.PI); ctx.fill(); ctx.stroke();
    drawn += 1;
  }
  canvas.dataset.keypoints = String(drawn);
  const used = state.usedBox ? ` · in the box ${state.usedBox.map((v) => v.toFixed(0)).join(",")} px` : "";
  $("photo-info").textContent = `${img.width}×${img.height} px${used} · person score ${fmt(skeleton.person_score)} · ` +
    `mean keypoint confidence ${fmt(Object.values(conf).reduce((s, c) => s + c, 0) / drawn)}`;
}

// Box dragging on the canvas: pointer position -> image pixels (inside the canvas's border; the canvas
// may be shown scaled by CSS).
function imagePoint(ev) {
  const canvas = $("photo"), r = canvas.getBoundingClientRect();
  const x = (ev.clientX - r.left - canvas.clientLeft) * (canvas.width / canvas.clientWidth) / state.scale;
  const y = (ev.clientY - r.top - canvas.clientTop) * (canvas.height / canvas.clientHeight) / state.scale;
  return [Math.min(Math.max(x, 0), state.photo.width), Math.min(Math.max(y, 0), state.photo.height)];
}
function dragBox() {
  const [a, b] = [state.drag.from, state.drag.to];
  return [Math.min(a[0], b[0]), Math.min(a[1], b[1]), Math.max(a[0], b[0]), Math.max(a[1], b[1])];
}
function updateBoxControls() {
  const ready = Boolean(state.photo && state.blob && state.box);
  $("box-btn").disabled = !ready;
  $("box-clear").disabled = !state.box;
  $("box-info").textContent = state.box
    ? `person box ${state.box.map((v) => v.toFixed(0)).join(", ")} px`
    : (state.photo ? "drag on the photo to box the person (optional)" : "");
}
function setupBoxDrawing() {
  const canvas = $("photo");
  canvas.addEventListener("pointerdown", (ev) => {
    if (!state.photo || ev.button !== 0) return; // the primary button (or touch, pen) drags
    const p = imagePoint(ev);
    state.drag = { from: p, to: p };
    try { canvas.setPointerCapture(ev.pointerId); } catch (_) { /* not an active pointer (scripted) */ }
  });
  canvas.addEventListener("pointermove", (ev) => {
    if (!state.drag) return;
    state.drag.to = imagePoint(ev);
    drawPhoto();
  });
  const finish = (ev) => {
    if (!state.drag) return;
    state.drag.to = imagePoint(ev);
    const box = dragBox();
    state.drag = null;
    if (Math.max(box[2] - box[0], box[3] - box[1]) >= MIN_BOX_PX) state.box = box; // a click is no box
    drawPhoto();
    updateBoxControls();
  };
  canvas.addEventListener("pointerup", finish);
  canvas.addEventListener("pointercancel", () => { state.drag = null; drawPhoto(); });
  $("box-btn").addEventListener("click", () => uploadBlob(state.blob, state.blobName, state.box).catch(() => {}));
  $("box-clear").addEventListener("click", () => { state.box = null; drawPhoto(); updateBoxControls(); });
}

// ---- result -------------------------------------------------------------------------------------
function showTransfer(t) {
  if (!state.transfer || state.transfer.id !== t.id) hideConfirm(); // a confirmation is for one transfer
  state.transfer = t;
  showVerdict(t.verdict);
  $("result-id").textContent = t.id;
  $("result-source").textContent = t.source;
  for (const [id, url] of [["report-link", t.report_url], ["viewer-link", `/api/transfers/${t.id}/viewer`]]) {
    $(id).href = url; $(id).hidden = false;
  }
  const acc = t.accuracy.type_ii;
  $("acc-left").textContent = fmt(acc.left) + " %";
  $("acc-right").textContent = fmt(acc.right) + " %";
  $("acc-mean").textContent = fmt(acc.mean) + " %";
  const actual = t.accuracy.type_ii_robot_actual;
  for (const k of ["left", "right", "mean"]) $(`acc-actual-${k}`).textContent = actual ? fmt(actual[k]) + " %" : "–";
  $("timings").textContent = Object.entries(t.timings_ms).map(([k, v]) => `${k} ${fmt(v, 1)} ms`).join(", ");
  $("saturated").textContent = t.saturated.length ? t.saturated.join(", ") : "none";
  fillJoints(t.robot.joints, t.plc ? t.plc.actual : null);
  updateRobotControls();
  drawViews(t.view);
  showScene(t.id);
}

// The verdict: "ok", or "uncertain" with each reason (what was measured against which threshold).
function reasonItems(list, reasons) {
  list.innerHTML = "";
  for (const r of reasons) {
    const li = document.createElement("li");
    li.dataset.cause = r.cause;
    li.textContent = r.message;
    list.appendChild(li);
  }
}
function showVerdict(v) {
  $("verdict").dataset.status = v ? v.status : "";
  $("verdict-status").textContent = v ? v.status : "–";
  $("verdict-basis").textContent = v ? `(judged: ${v.basis})` : "";
  reasonItems($("verdict-reasons"), v ? v.reasons : []);
}
function hideConfirm() {
  $("confirm-box").hidden = true;
  $("confirm-reasons").innerHTML = "";
}

function fillJoints(target, actual) {
  const body = $("robot-joints").tBodies[0];
  body.innerHTML = "";
  for (const [name, q] of Object.entries(target)) {
    const row = body.insertRow();
    row.dataset.joint = name;
    row.insertCell().textContent = name;
    const cell = row.insertCell(); cell.textContent = fmt(deg(q)); cell.dataset.rad = String(q);
    row.insertCell().textContent = actual && name in actual ? fmt(deg(actual[name])) : "–";
  }
}

// ---- 2D views (orthographic SVG): front = seen from +x (screen right = +y), side = seen from -y ------
function svgLines(svg, lines, view) {
  const ax = view === "front" ? 1 : 0;
  const pts = lines.flatMap((l) => l.points);
  const lo = [0, 1, 2].map((i) => Math.min(...pts.map((p) => p[i])));
  const hi = [0, 1, 2].map((i) => Math.max(...pts.map((p) => p[i])));
  const span = Math.max(hi[ax] - lo[ax], hi[2] - lo[2], 1e-6) * 1.15;
  const c = [(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2];
  const xy = (p) => `${(100 + (p[ax] - c[ax]) * 200 / span).toFixed(1)},${(100 - (p[2] - c[2]) * 200 / span).toFixed(1)}`;
  svg.innerHTML = lines.map((l) => `<polyline points="${l.points.map(xy).join(" ")}" fill="none" ` +
    `stroke="${l.colour}" stroke-width="4" stroke-linecap="round" stroke-linejoin="round"/>`).join("");
}

function drawViews(view) {
  const pts = view.human.points_body_m;
  const human = view.human.bones.map(([a, b]) => ({ points: [pts[a], pts[b]],
    colour: SIDE_COLOUR[b.split("_")[0]] || "#555" }));
  const arms = view.robot.arms_m;
  const robot = [{ points: [arms.left[0], [0, 0, 0], arms.right[0]], colour: "#777" },
    { points: arms.left, colour: SIDE_COLOUR.left }, { points: arms.right, colour: SIDE_COLOUR.right }];
  for (const v of ["front", "side"]) {
    svgLines($(`human-${v}`), human, v);
    svgLines($(`robot-${v}`), robot, v);
  }
}

// ---- 3D view: the project's meshcat scene in an iframe (static/viewer.html) ------------------------
function showScene(id) {
  if (state.viewerReady) $("meshcat-frame").contentWindow.showTransferScene(id);
}
function clearScene() {
  $("meshcat-frame").dataset.scene = "";
  $("meshcat-info").textContent = "";
  if (state.viewerReady) $("meshcat-frame").contentWindow.clearScene();
}

window.onViewerEvent = (msg) => { // called by the frame (static/viewer.js)
  if (msg.type === "viewer-ready") {
    state.viewerReady = true;
    if (state.transfer) showScene(state.transfer.id);
  } else if (msg.type === "scene-shown") {
    $("meshcat-frame").dataset.scene = msg.id;
    $("meshcat-info").textContent = `3D: ${msg.nodes} nodes (drag to orbit, scroll to zoom)`;
  } else if (msg.type === "scene-error") {
    $("meshcat-info").textContent = "3D view: " + msg.message;
  }
};

// ---- semi-automatic mode ------------------------------------------------------------------------
async function loadTwin(out, show = true) {
  out = out || await api("GET", "/api/twin");
  state.twin = out;
  buildSliders(out.slider_ranges_deg, out.twin.euler_deg, out.slider_labels);
  $("twin-hint").hidden = true;
  $("reset-last").disabled = !(out.has_recognised && state.recognisedHere);
  if (show) showTransfer(out.transfer);
}

// One fieldset per person's joint, named by its motion ("left elbow"), with the YuMi joints that follow
// and a place for a refused edit; one slider per Euler axis, named by what it does ("bend / straighten").
const shortJoint = (urdf) => urdf.replace("yumi_joint_", "").replace(/_joint$/, "");
function buildSliders(ranges, euler, labels) {
  const box = $("sliders");
  box.innerHTML = "";
  for (const [joint, axes] of Object.entries(ranges)) {
    const info = labels[joint];
    const fs = document.createElement("fieldset");
    fs.dataset.joint = joint;
    const follow = info.robot_joints.length
      ? `${robotLabel()} follows: ${info.robot_joints.map(shortJoint).join(", ")}`
      : `${robotLabel()} does not follow (${robotLabel() === "YuMi" ? "only the arms are mapped" : "not mapped"})`;
    fs.innerHTML = `<legend id="m-${joint}">${info.motion}</legend><p class="follow" id="f-${joint}">${follow}` +
      ` <span class="muted">(twin joint ${joint})</span></p>`;
    axes.forEach(([lo, hi], i) => {
      const value = euler[joint][i];
      const label = document.createElement("label");
      const id = `s-${joint}-${AXES[i]}`;
      label.innerHTML = `<span title="Euler ${AXES[i]}">${info.axes[i]}</span><input type="range" id="${id}"` +
        ` step="1" min="${Math.floor(Math.min(lo, value))}" max="${Math.ceil(Math.max(hi, value))}"` +
        ` value="${value}" data-joint="${joint}" aria-label="${info.motion}: ${info.axes[i]}">` +
        `<output id="o-${joint}-${AXES[i]}" for="${id}">${fmt(value, 0)}</output>`;
      fs.appendChild(label);
    });
    const refused = document.createElement("p");
    refused.className = "refused"; refused.id = `r-${joint}`; refused.hidden = true; refused.setAttribute("role", "alert");
    fs.appendChild(refused);
    box.appendChild(fs);
  }
  box.querySelectorAll("input[type=range]").forEach((el) => el.addEventListener("input", () => {
    el.nextElementSibling.textContent = fmt(el.value, 0);
    queueJoint(el.dataset.joint);
  }));
}

const sliderValues = (joint) => AXES.map((a) => Number($(`s-${joint}-${a}`).value));
let pending = null, inflight = false;

function queueJoint(joint) {
  pending = pending || {};
  pending[joint] = { euler_deg: sliderValues(joint) };
  if (!inflight) flushTwin();
}

async function flushTwin() {
  if (!pending) return;
  const joints = pending;
  pending = null;
  inflight = true;
  const send = $("follow").checked;
  try {
    const out = await api("PUT", "/api/twin" + (send ? "?send=true" : ""), { json: { joints }, auth: send });
    state.twin = out;
    clearError();
    for (const joint of Object.keys(joints)) $(`r-${joint}`).hidden = true;
    showTransfer(out.transfer);
    const box = $("sliders");
    box.dataset.updates = String(Number(box.dataset.updates) + 1);
  } catch (e) {
    // a refused edit is said next to its sliders (the banner at the top may be out of view)
    for (const joint of Object.keys(joints)) {
      const where = $(`r-${joint}`);
      if (where) { where.textContent = "refused: " + e.message; where.hidden = false; }
    }
    if (e.status !== 422) showError(e); // not a refused angle (PLC, token...): also in the banner
    const box = $("sliders");
    box.dataset.refused = String(Number(box.dataset.refused || 0) + 1);
    for (const joint of Object.keys(joints)) { // back to the last accepted angles
      AXES.forEach((a, i) => {
        const el = $(`s-${joint}-${a}`);
        el.value = state.twin.twin.euler_deg[joint][i];
        el.nextElementSibling.textContent = fmt(el.value, 0);
      });
    }
  } finally {
    inflight = false;
    if (pending) flushTwin();
  }
}

async function resetTwin(from) {
  clearError();
  try { await loadTwin(await api("POST", "/api/twin/reset", { json: { from } })); } catch (e) { showError(e); }
}

// ---- robot --------------------------------------------------------------------------------------
function showRobotState(s) {
  const fault = s.fault ? ` · fault: ${s.fault.text}` : "";
  $("robot-status").textContent = `${s.plc}: ${s.state}${fault}`;
  const rows = $("robot-joints").tBodies[0].rows;
  for (const row of rows) if (row.dataset.joint in s.actual) row.cells[2].textContent = fmt(deg(s.actual[row.dataset.joint]));
}

async function robotCall(method, path, json) {
  clearError();
  try {
    const out = await api(method, path, { json, auth: method !== "GET" });
    if (out.human_twin) { showTransfer(out); showRobotState({ ...out.plc, plc: state.health.plc.address }); }
    else showRobotState(out);
  } catch (e) { showError(e); }
}

// "Send to robot": an ok transfer is sent; an uncertain one is not: its reasons and a separate confirmation
// button are shown, and only that button sends it (with confirm_uncertain; the server refuses it otherwise).
function sendClicked() {
  const t = state.transfer;
  if (!t) return;
  if (t.verdict.status !== "ok") {
    reasonItems($("confirm-reasons"), t.verdict.reasons);
    $("confirm-box").hidden = false;
    $("robot-status").textContent = `transfer ${t.id} is uncertain: not sent; confirm below or cancel`;
    return;
  }
  state.sending = robotCall("POST", "/api/robot/send", { transfer_id: t.id });
}
function confirmClicked() {
  const t = state.transfer;
  hideConfirm();
  if (t) state.sending = robotCall("POST", "/api/robot/send", { transfer_id: t.id, confirm_uncertain: true });
}

// ---- start --------------------------------------------------------------------------------------
async function demo(params) {
  if (params.get("robot")) {
    const select = $("robot-select");
    select.value = params.get("robot");
    if (select.value !== params.get("robot")) throw new Error(`no robot ${params.get("robot")} to choose`);
    select.dispatchEvent(new Event("change"));
    while (document.body.dataset.robot !== params.get("robot") && $("errors").hidden) {
      await new Promise((r) => setTimeout(r, 20));
    }
  }
  // &crop=top: the demo photo's top half as a committed file (static/demo_top.png, rows 0-159 of demo.jpg),
  // not cut by a canvas here: headless Chromium's virtual time does not wait for canvas.toBlob, and on a
  // loaded machine the page stayed "loading" (the verdict browser tests failed 2 of 7 runs at load 4)
  const top = params.get("crop") === "top";
  const blob = await (await fetch(top ? "/static/demo_top.png" : "/static/demo.jpg")).blob();
  await uploadBlob(blob, top ? "demo_top.png" : "demo.jpg");
  document.body.dataset.demo = "done";
  if (params.get("drag")) await demoDrag(params.get("drag").split(",").map(Number));
  for (const item of (params.get("slider") || "").split(",").filter(Boolean)) {
    const [key, value] = item.split(":");
    const [joint, axis] = key.split(".");
    const el = $(`s-${joint}-${axis}`);
    if (!el) throw new Error(`no slider ${key}`);
    const sliders = $("sliders");
    const before = [sliders.dataset.updates, sliders.dataset.refused];
    el.value = value;
    el.dispatchEvent(new Event("input"));
    while (sliders.dataset.updates === before[0] && sliders.dataset.refused === before[1] && $("errors").hidden) {
      await new Promise((r) => setTimeout(r, 20));
    }
    document.body.dataset.slider = key + ":" + $(`s-${joint}-${axis}`).value;
  }
  if (params.get("fail") === "1") await demoFail();
  if (params.get("send") === "1") await demoSend(params);
}

// Type the token, press "Send to robot" as a user does, and (&confirm=1) then the confirmation button.
async function demoSend(params) {
  $("token").value = params.get("token") || "";
  if ($("send-btn").disabled) throw new Error("Send to robot is disabled (no PLC, or not the cell's robot)");
  state.sending = null;
  $("send-btn").click();
  if (state.sending) await state.sending;
  document.body.dataset.send = $("confirm-box").hidden ? "sent" : "needs-confirm";
  if (params.get("confirm") === "1" && !$("confirm-box").hidden) {
    $("confirm-send-btn").click();
    if (state.sending) await state.sending;
    document.body.dataset.confirm = "done";
  }
}

// A photo without a person (blank grey, 64 x 64) after the demo: recognition fails, nothing of the demo
// photo's results may stay on show.
async function demoFail() {
  const canvas = document.createElement("canvas");
  canvas.width = canvas.height = 64;
  const ctx = canvas.getContext("2d");
  ctx.fillStyle = "#808080"; ctx.fillRect(0, 0, 64, 64);
  const blob = await new Promise((r) => canvas.toBlob(r, "image/png"));
  try { await uploadBlob(blob, "blank.png"); } catch (_) { /* expected: no person */ }
  document.body.dataset.fail = "done";
}

// The drag of a person box as a user makes it, then "Recognise in box": pointer events at ``css``
// (x0, y0, x1, y1): CSS pixels from the top-left corner of the canvas's content (inside its border).
async function demoDrag(css) {
  const canvas = $("photo"), r = canvas.getBoundingClientRect();
  const at = (x, y) => ({ clientX: r.left + canvas.clientLeft + x, clientY: r.top + canvas.clientTop + y,
    pointerId: 1, bubbles: true, button: 0 });
  canvas.dispatchEvent(new PointerEvent("pointerdown", at(css[0], css[1])));
  canvas.dispatchEvent(new PointerEvent("pointermove", at((css[0] + css[2]) / 2, (css[1] + css[3]) / 2)));
  canvas.dispatchEvent(new PointerEvent("pointerup", at(css[2], css[3])));
  if ($("box-btn").disabled) throw new Error(`the drag ${css} gave no person box`);
  await uploadBlob(state.blob, state.blobName, state.box);
  document.body.dataset.drag = "done";
}

async function main() {
  setupBoxDrawing();
  $("file").addEventListener("change", (ev) => {
    const f = ev.target.files[0];
    if (f) uploadBlob(f, f.name).catch(() => {});
  });
  $("demo-btn").addEventListener("click", () => fetch("/static/demo.jpg").then((r) => r.blob())
    .then((b) => uploadBlob(b, "demo.jpg")).catch(() => {}));
  $("reset-last").addEventListener("click", () => resetTwin("last"));
  $("reset-neutral").addEventListener("click", () => resetTwin("neutral"));
  $("send-btn").addEventListener("click", sendClicked);
  $("confirm-send-btn").addEventListener("click", confirmClicked);
  $("confirm-cancel-btn").addEventListener("click", hideConfirm);
  $("stop-btn").addEventListener("click", () => robotCall("POST", "/api/robot/stop"));
  $("fault-reset-btn").addEventListener("click", () => robotCall("POST", "/api/robot/reset"));
  $("state-btn").addEventListener("click", () => robotCall("GET", "/api/robot/state"));
  $("robot-select").addEventListener("change", (ev) => chooseRobot(ev.target.value).catch(showError));
  const frame = $("meshcat-frame").contentWindow;
  if (frame && frame.showTransferScene) state.viewerReady = true; // the frame was ready before this script
  try {
    await loadHealth(); // nothing else on load: the service's current twin may be an earlier user's
    await loadRobots();
    forgetTransfer();
    const params = new URLSearchParams(location.search);
    if (params.get("demo") === "1") await demo(params);
    document.body.dataset.state = "ready";
  } catch (e) {
    showError(e);
    document.body.dataset.state = "error";
  }
}

main();
