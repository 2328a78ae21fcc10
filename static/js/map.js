// The map: loading and choosing maps, drawing the grid and its overlays (one pixel per
// cell, scaled), editing it with the mouse, saving an edit as a new version, uploads.
import { $, acting, api, BLOCKED, canvas, canvasPoint, COLOURS, ctx, errorText, FREE, PALETTE, say,
         state, UNKNOWN } from "./core.js";
import { showMetrics } from "./plan.js";
import { drawReplay, endReplay } from "./replay.js";
import { clearFleet, drawFleet, fleetChanged, fleetLegend, placeRobot,
         robotUnder } from "./fleet.js";

// ---------------------------------------------------------------- the map
function setGrid(w, h, cells, mapId = null) {
  Object.assign(state, { w, h, cells, mapId, edited: false, results: [], expanded: null });
  clearFleet();
  endReplay();
  resetView();
  const s = Math.max(1, Math.min(24, Math.floor(720 / Math.max(w, h))));
  canvas.width = w * s;
  canvas.height = h * s;
  clampMarkers();
  showMetrics([]);
  draw();
}

function clampMarkers() {
  for (const k of ["start", "goal"]) {
    state[k].x = Math.min(Math.max(0, state[k].x), state.w - 1);
    state[k].y = Math.min(Math.max(0, state[k].y), state.h - 1);
  }
}

async function loadMapImage(mapId) {
  const blob = await api(`/v1/maps/${encodeURIComponent(mapId)}/image`);
  const bmp = await createImageBitmap(blob);
  const off = document.createElement("canvas");
  off.width = bmp.width;
  off.height = bmp.height;
  const octx = off.getContext("2d");
  octx.drawImage(bmp, 0, 0);
  const px = octx.getImageData(0, 0, bmp.width, bmp.height).data;
  const cells = new Uint8Array(bmp.width * bmp.height);
  for (let i = 0; i < cells.length; i++) {
    const v = px[4 * i];           // map_saver encoding: 0 occupied, 205 unknown, 254 free
    cells[i] = v < 100 ? BLOCKED : v < 230 ? UNKNOWN : FREE;
  }
  setGrid(bmp.width, bmp.height, cells, mapId);
}

export function showVersion(label) {
  const m = state.meta;
  let text = "";
  if (label) text = `Planned on ${label}.`;
  else if (m && m.version) text = `${m.name} version ${m.version} of ${m.latest_version}.`;
  $("map-version").textContent = text;
}

export async function chooseMap(meta) {
  acting("map-status");
  say(`Loading ${meta.name || meta.map_id}…`);
  try {
    if (meta.start) state.start = { ...meta.start };
    if (meta.goal) state.goal = { ...meta.goal };
    await loadMapImage(meta.map_id);
    state.meta = meta;
    state.base = state.cells.slice();
    if (meta.version) $("save-name").value = meta.name;
    showVersion();
    if (!meta.start) {
      state.start = firstFree(0);
      state.goal = firstFree(state.w * state.h - 1, -1);
      draw();
    }
    say(`${meta.name || meta.map_id}: ${meta.width}×${meta.height}. Set start and goal, then Plan.`);
  } catch (e) {
    say(errorText(e), "error");
  }
}

function firstFree(from, step = 1) {
  for (let i = from; i >= 0 && i < state.cells.length; i += step) {
    if (state.cells[i] === FREE) return { x: i % state.w, y: Math.floor(i / state.w) };
  }
  return { x: 0, y: 0 };
}

export function mapPayload() {
  if (state.mapId && !state.edited) return { map_id: state.mapId };
  return { map: mapContent() };
}

/** The cells as drawn, as a map_saver PNG (0 occupied, 205 unknown, 254 free). */
export function mapContent() {
  const off = document.createElement("canvas");
  off.width = state.w;
  off.height = state.h;
  const octx = off.getContext("2d");
  const img = octx.createImageData(state.w, state.h);
  for (let i = 0; i < state.cells.length; i++) {
    const v = state.cells[i] === BLOCKED ? 0 : state.cells[i] === UNKNOWN ? 205 : 254;
    img.data.set([v, v, v, 255], 4 * i);
  }
  octx.putImageData(img, 0, 0);
  return { format: "png_base64", data: off.toDataURL("image/png").split(",")[1] };
}

// ---------------------------------------------------------------- drawing
export function decodeMask(m) {
  const bytes = atob(m.data);
  const out = new Uint8Array(m.width * m.height);
  for (let i = 0; i < out.length; i++) {
    out[i] = (bytes.charCodeAt(i >> 3) >> (7 - (i & 7))) & 1;
  }
  return out;
}

/** The map's cells as a bitmap (one pixel a cell), made again only when they change. */
function mapBitmap() {
  const { w, h } = state;
  const exp = $("show-expanded").checked && state.expanded ? state.expanded : null;
  const b = state.bitmap;
  if (b && b.cells === state.cells && b.exp === exp && b.w === w) return b.canvas;
  const img = new ImageData(w, h);
  for (let i = 0; i < state.cells.length; i++) {
    const c = state.cells[i];
    let rgb = c === BLOCKED ? COLOURS.blocked : c === UNKNOWN ? COLOURS.unknown : COLOURS.free;
    if (c === FREE && exp && exp[i]) rgb = COLOURS.expanded;
    img.data.set([rgb[0], rgb[1], rgb[2], 255], 4 * i);
  }
  const off = document.createElement("canvas");
  off.width = w;
  off.height = h;
  off.getContext("2d").putImageData(img, 0, 0);
  state.bitmap = { cells: state.cells, exp, w, canvas: off };
  canvas.dataset.bitmaps = String(Number(canvas.dataset.bitmaps || 0) + 1);
  return off;
}

export function draw() {
  if (!state.cells) return;
  const { w, h } = state;
  const off = mapBitmap();
  const v = state.view;
  ctx.setTransform(1, 0, 0, 1, 0, 0);
  ctx.clearRect(0, 0, canvas.width, canvas.height);
  ctx.setTransform(v.z, 0, 0, v.z, -v.x, -v.y);          // the view: all below in map px
  canvas.dataset.view = `${v.z},${v.x},${v.y}`;
  ctx.imageSmoothingEnabled = false;
  ctx.drawImage(off, 0, 0, canvas.width, canvas.height);
  const s = canvas.width / w;
  if (s * v.z >= 8) {
    ctx.strokeStyle = "rgba(0,0,0,0.07)";
    ctx.lineWidth = 1 / v.z;
    ctx.beginPath();
    for (let x = 0; x <= w; x++) { ctx.moveTo(x * s + 0.5, 0); ctx.lineTo(x * s + 0.5, h * s); }
    for (let y = 0; y <= h; y++) { ctx.moveTo(0, y * s + 0.5); ctx.lineTo(w * s, y * s + 0.5); }
    ctx.stroke();
  }
  const legend = [];
  state.results.forEach((r, k) => {
    if (r.status !== "ok") return;
    const colour = PALETTE[k % PALETTE.length];
    ctx.strokeStyle = colour;
    ctx.lineWidth = Math.max(2 / v.z, s / 3);
    ctx.lineJoin = "round";
    ctx.beginPath();
    r.path.forEach((p, i) => {
      const X = (p.x + 0.5) * s, Y = (p.y + 0.5) * s;
      if (i === 0) ctx.moveTo(X, Y); else ctx.lineTo(X, Y);
    });
    ctx.stroke();
    legend.push(`<span><i style="background:${colour}"></i>${r.algorithm}</span>`);
  });
  if (state.replay && !state.fleet.robots.length) {
    drawReplay(s, v.z);
    return;
  }
  if (state.fleet.robots.length) {
    drawFleet(s, v.z);
    fleetLegend();
    return;
  }
  for (const [k, colour] of [["start", "#1ea03c"], ["goal", "#d22828"]]) {
    const p = state[k];
    ctx.fillStyle = colour;
    ctx.strokeStyle = "#fff";
    ctx.lineWidth = 2 / v.z;
    ctx.beginPath();
    ctx.arc((p.x + 0.5) * s, (p.y + 0.5) * s, Math.max(4 / v.z, s * 0.45), 0, 2 * Math.PI);
    ctx.fill();
    ctx.stroke();
  }
  $("legend").innerHTML = legend.join("");
}

// ---------------------------------------------------------------- mouse
export function cellAt(ev) {
  const { px, py } = canvasPoint(ev);
  const x = Math.floor((px / canvas.width) * state.w);
  const y = Math.floor((py / canvas.height) * state.h);
  return x >= 0 && y >= 0 && x < state.w && y < state.h ? { x, y } : null;
}

/** The view zoomed by ``factor`` about canvas pixel (cx, cy), kept on the map. */
function zoomView(factor, cx, cy) {
  const v = state.view, s = canvas.width / Math.max(1, state.w);
  const z = Math.min(Math.max(1, 48 / s), Math.max(1, v.z * factor));
  const ux = (cx + v.x) / v.z, uy = (cy + v.y) / v.z;      // the map point under it
  Object.assign(v, { z, x: ux * z - cx, y: uy * z - cy });
  clampView();
}

function clampView() {
  const v = state.view;
  v.x = Math.min(Math.max(0, v.x), canvas.width * (v.z - 1));
  v.y = Math.min(Math.max(0, v.y), canvas.height * (v.z - 1));
}

export function resetView() {
  Object.assign(state.view, { z: 1, x: 0, y: 0 });
}

canvas.addEventListener("wheel", (ev) => {
  if (!state.cells) return;
  ev.preventDefault();
  const r = canvas.getBoundingClientRect();
  zoomView(Math.exp(-ev.deltaY * 0.002), (ev.clientX - r.left) * (canvas.width / r.width),
           (ev.clientY - r.top) * (canvas.height / r.height));
  draw();
}, { passive: false });
canvas.addEventListener("mousedown", (ev) => {          // shift-drag or the middle button
  if (!ev.shiftKey && ev.button !== 1) return;
  ev.preventDefault();
  state.pan = { sx: ev.clientX, sy: ev.clientY, x: state.view.x, y: state.view.y };
});
window.addEventListener("mousemove", (ev) => {
  if (!state.pan) return;
  const r = canvas.getBoundingClientRect(), k = canvas.width / r.width;
  state.view.x = state.pan.x - (ev.clientX - state.pan.sx) * k;
  state.view.y = state.pan.y - (ev.clientY - state.pan.sy) * k;
  clampView();
  draw();
});
window.addEventListener("mouseup", () => { state.pan = null; });
canvas.addEventListener("dblclick", () => { resetView(); draw(); });

export function tool() {
  return document.querySelector("input[name=tool]:checked").value;
}

function apply(c) {
  const t = state.drag || tool();
  if (t === "robot") {
    state.drag = null;
    placeRobot(c);
    return;
  }
  if (t === "start" || t === "goal") {
    state[t] = c;
  } else {
    const v = t === "draw" ? BLOCKED : FREE;
    const i = c.y * state.w + c.x;
    if (state.cells[i] === v) return;
    state.cells[i] = v;
    state.bitmap = null;
    state.edited = true;
    if (state.fleet.plan) fleetChanged();
  }
  state.results = [];
  state.expanded = null;
  draw();
}

canvas.addEventListener("mousedown", (ev) => {
  if (ev.shiftKey || ev.button !== 0) return;            // a pan, not the tool
  const c = cellAt(ev);
  if (!c || !state.cells) return;
  for (const k of ["start", "goal"]) {
    if (state[k].x === c.x && state[k].y === c.y) state.drag = k;
  }
  state.drag = state.drag || tool();
  apply(c);
});
canvas.addEventListener("mousemove", (ev) => {
  if (!state.drag || state.pan) return;
  const c = cellAt(ev);
  if (c) apply(c);
});
window.addEventListener("mouseup", () => { state.drag = null; });
canvas.addEventListener("mousemove", (ev) => {
  if (!state.fleet.robots.length || state.drag) return;
  const i = robotUnder(ev);
  if (i === state.fleet.hover) return;
  state.fleet.hover = i;
  const rb = i === null ? null : state.fleet.robots[i];
  canvas.title = rb === null ? "" : rb.heading === undefined ? rb.id :
    `${rb.id}: ${rb.errand ? `errand ${rb.errand}` : "no errand"}, heading ` +
    `${["east", "south", "west", "north"][rb.heading]}`;
  draw();
});

// ---------------------------------------------------------------- saving a version
/** The changed cells as operations: runs of one row with one new state each. */
function editOperations() {
  const ops = [];
  const op = { [BLOCKED]: "block", [FREE]: "clear", [UNKNOWN]: "unknown" };
  for (let y = 0; y < state.h; y++) {
    let x = 0;
    while (x < state.w) {
      const i = y * state.w + x;
      if (state.cells[i] === state.base[i]) { x++; continue; }
      let x1 = x;
      while (x1 + 1 < state.w && state.cells[i + x1 + 1 - x] === state.cells[i] &&
             state.cells[i + x1 + 1 - x] !== state.base[i + x1 + 1 - x]) x1++;
      ops.push({ op: op[state.cells[i]], rect: { x0: x, y0: y, x1, y1: y } });
      x = x1 + 1;
    }
  }
  return ops;
}

export async function saveVersion() {
  acting("save-status");
  const name = $("save-name").value.trim();
  if (!name || !state.cells) { say("Give the map a name.", "error"); return; }
  const headers = { "Content-Type": "application/json" };
  const m = state.meta;
  const editing = m && m.version && m.name === name && state.base && state.base.length ===
    state.cells.length;
  const ops = editing ? editOperations() : null;
  try {
    let res;
    if (editing && ops.length === 0) { say("Nothing changed since this version."); return; }
    if (editing && ops.length <= 1000) {
      res = await api(`/v1/maps/${encodeURIComponent(name)}`, { method: "PATCH", headers,
        body: JSON.stringify({ operations: ops, if_version: m.version }) });
    } else {
      const map = mapContent();
      if (m && m.resolution) Object.assign(map, { resolution: m.resolution, origin: m.origin });
      res = await api(`/v1/maps/${encodeURIComponent(name)}`, { method: "PUT", headers,
        body: JSON.stringify({ map }) });
    }
    Object.assign(state, { meta: res, mapId: name, edited: false, base: state.cells.slice() });
    await refreshMaps(name);
    showVersion();
    say(`Saved ${name} version ${res.version}.`, "ok");
  } catch (e) {
    say(errorText(e), "error");
  }
}

export async function refreshMaps(selected, extra = null) {
  const { maps } = await api("/v1/maps?limit=1000");
  if (extra && !maps.some((m) => m.map_id === extra.map_id)) maps.push(extra);
  const select = $("map-select");
  select.innerHTML = maps.map((m) => {
    const v = m.version ? ` v${m.version}` : "";
    return `<option value="${m.map_id}">${m.name || m.map_id}${v} (${m.width}×${m.height})</option>`;
  }).join("");
  select.onchange = () => chooseMap(maps.find((m) => m.map_id === select.value));
  if (selected) select.value = selected;
  return maps;
}

// ---------------------------------------------------------------- setup
/** Upload a map file (with the ROS YAML attached beside it, if any) and select it. */
export async function uploadMap(file) {
  acting("map-status");
  const form = new FormData();
  form.append("map", file, file.name);
  const yaml = $("map-yaml").files[0];
  if (yaml) form.append("map_yaml", yaml, yaml.name);
  say(`Uploading ${file.name}${yaml ? ` with ${yaml.name}` : ""}…`);
  try {
    const meta = await api("/v1/maps/upload", { method: "POST", body: form });
    const named = { ...meta, name: meta.name || file.name };
    await refreshMaps(meta.map_id, named);
    await chooseMap(named);
  } catch (e) {
    say(errorText(e), "error");
  }
}

export function newGrid() {
  acting("map-status");
  const w = Math.max(2, Math.min(1024, Number($("new-w").value) || 40));
  const h = Math.max(2, Math.min(1024, Number($("new-h").value) || 30));
  state.start = { x: 0, y: 0 };
  state.goal = { x: w - 1, y: h - 1 };
  setGrid(w, h, new Uint8Array(w * h));
  Object.assign(state, { edited: true, meta: null, base: null });
  showVersion();
  say(`Empty ${w}×${h} grid: draw obstacles with the mouse.`);
}
