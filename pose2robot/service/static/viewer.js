// The 3D view inside the operator page's iframe: meshcat's viewer (served by this app from the installed
// meshcat package) fed with the project's scenes (/api/transfers/{id}/scene). The page (same origin)
// calls showTransferScene(id); this frame reports {type: "viewer-ready" | "scene-shown" | "scene-error"}
// through the page's onViewerEvent(msg). (Direct calls, not postMessage: headless Chromium's virtual time
// stalls on postMessage.)
"use strict";

const tell = (msg) => { if (parent !== window && parent.onViewerEvent) parent.onViewerEvent(msg); };
let viewer = null, meshKey = null, paths = [], wanted = null, busy = false;
let generation = 0; // bumped by clearScene(): a scene fetched before it is dropped

function bytes(b64) {
  const bin = atob(b64);
  const out = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) out[i] = bin.charCodeAt(i);
  return out;
}

async function show(id) {
  const mine = generation;
  const q = meshKey ? `?mesh_key=${encodeURIComponent(meshKey)}` : "";
  const response = await fetch(`/api/transfers/${id}/scene${q}`);
  const scene = await response.json();
  if (mine !== generation) return; // cleared meanwhile
  if (!response.ok) throw new Error(scene.error ? scene.error.message : response.statusText);
  const keep = new Set(scene.paths);
  for (const path of paths) if (!keep.has(path)) viewer.handle_command({ type: "delete", path });
  for (const b64 of scene.commands) viewer.handle_command_bytearray(bytes(b64));
  meshKey = scene.mesh_key;
  paths = scene.paths;
  document.body.dataset.scene = id;
  tell({ type: "scene-shown", id, nodes: paths.length });
}

async function drain() {
  if (busy) return;
  busy = true;
  try {
    while (wanted) {
      const id = wanted;
      wanted = null;
      try { await show(id); } catch (e) { tell({ type: "scene-error", message: e.message }); }
    }
  } finally { busy = false; }
}

// Remove every node of the shown scene (the next scene is then sent in full, meshes included).
window.clearScene = () => {
  generation += 1;
  wanted = null;
  if (viewer) for (const path of paths) viewer.handle_command({ type: "delete", path });
  paths = [];
  meshKey = null;
  document.body.dataset.scene = "";
};

window.showTransferScene = (id) => {
  wanted = id; // only the newest scene matters
  drain();
};

try {
  viewer = new MeshCat.Viewer(document.getElementById("pane"));
  tell({ type: "viewer-ready" });
} catch (e) {
  tell({ type: "scene-error", message: "3D viewer unavailable: " + e.message });
}
