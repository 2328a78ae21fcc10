// The planner page: plain JS over the public /v1 API. The map lives here as one byte per
// cell (0 free, 1 blocked, 2 unknown) and is drawn on a canvas at one pixel per cell,
// scaled up, so large maps stay responsive.
"use strict";

const FREE = 0, BLOCKED = 1, UNKNOWN = 2;
const COLOURS = { free: [255, 255, 255], blocked: [38, 38, 46], unknown: [176, 176, 188],
                  expanded: [205, 225, 250] };
const PALETTE = ["#1457c8", "#c8328f", "#008c82", "#9a5a10", "#6e3cbe", "#be7800", "#3c783c",
                 "#787878"];
const MESSAGES = {
  START_OUTSIDE_MAP: "The start is outside the map.",
  GOAL_OUTSIDE_MAP: "The goal is outside the map.",
  START_OCCUPIED: "The start is inside an obstacle.",
  GOAL_OCCUPIED: "The goal is inside an obstacle.",
  NO_VALID_PATH: "There is no path between the start and the goal.",
  TIMEOUT: "Planning ran out of its budget before finding a path.",
  MAP_TOO_LARGE: "The map is too large for this service.",
  MAP_VERSION_CONFLICT: "Someone saved this map since you loaded it.",
  STORE_UNAVAILABLE: "The map store cannot be reached right now.",
  PAYLOAD_TOO_LARGE: "The request is too large for this service.",
  UNAUTHORIZED: "This service needs its API key: enter it at the top of the page.",
  OVERLOADED: "The planner is busy; try again in a moment.",
  UNKNOWN_MAP: "This map is not stored on the server (any more).",
  ROBOTS_SHARE_CELL: "Two robots share a start or a goal.",
  TOO_MANY_ROBOTS: "Too many robots for this service.",
  FLEET_UNSOLVED: "This solver gave up (it is incomplete); lacam is complete.",
};

const $ = (id) => document.getElementById(id);
const canvas = $("canvas");
const ctx = canvas.getContext("2d");
const state = {
  w: 0, h: 0, cells: null, mapId: null, edited: false,
  start: { x: 0, y: 0 }, goal: { x: 0, y: 0 },
  algorithms: [], paper: [], results: [], expanded: null, lastResponse: null, lastKind: null,
  drag: null,
  // the loaded map's metadata (a named map's version) and its cells as loaded
  meta: null, base: null,
  // the fleet: robots placed (start, goal), a start waiting for its goal, the plan, and
  // the animation's time (steps)
  fleet: { robots: [], pending: null, plan: null, solvers: [], t: 0, playing: false,
           hover: null },
  // the status line beside the controls of the action running now
  where: null,
};

// ---------------------------------------------------------------- messages
/** Show ``text`` above the canvas and beside the button of the action that caused it
 * (``where``: a status element id; default the current action's). */
function say(text, kind = "", where = state.where) {
  const m = $("message");
  m.textContent = text;
  m.className = kind;
  for (const el of document.querySelectorAll(".status")) {
    if (el.id !== where) { el.textContent = ""; el.className = "status"; }
  }
  if (where) {
    $(where).textContent = text;
    $(where).className = `status ${kind}`;
  }
}

/** Start an action whose messages go beside its controls. */
function acting(where) { state.where = where; }

function errorText(err) {
  if (!err) return "Unknown error.";
  const base = MESSAGES[err.code] || err.message || err.code;
  return err.code && MESSAGES[err.code] ? `${base} (${err.code})` : `${base}`;
}

/** A call of the service, with the page's API key (when one is entered) on every request. */
async function api(path, options = {}) {
  const key = $("api-key").value;
  const headers = { ...(options.headers || {}), ...(key ? { "X-API-Key": key } : {}) };
  let r;
  try {
    r = await fetch(path, { ...options, headers });
  } catch (e) {
    throw { code: "NETWORK", message: "Cannot reach the planner service." };
  }
  const type = r.headers.get("content-type") || "";
  if (!r.ok) {
    if (type.includes("json")) throw (await r.json()).error;
    throw { code: `HTTP_${r.status}`, message: `The server answered ${r.status}.` };
  }
  if (type.includes("json")) return r.json();
  return r.blob();
}

// ---------------------------------------------------------------- the map
function setGrid(w, h, cells, mapId = null) {
  Object.assign(state, { w, h, cells, mapId, edited: false, results: [], expanded: null });
  clearFleet();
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

function showVersion(label) {
  const m = state.meta;
  let text = "";
  if (label) text = `Planned on ${label}.`;
  else if (m && m.version) text = `${m.name} version ${m.version} of ${m.latest_version}.`;
  $("map-version").textContent = text;
}

async function chooseMap(meta) {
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

function mapPayload() {
  if (state.mapId && !state.edited) return { map_id: state.mapId };
  return { map: mapContent() };
}

/** The cells as drawn, as a map_saver PNG (0 occupied, 205 unknown, 254 free). */
function mapContent() {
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
function decodeMask(m) {
  const bytes = atob(m.data);
  const out = new Uint8Array(m.width * m.height);
  for (let i = 0; i < out.length; i++) {
    out[i] = (bytes.charCodeAt(i >> 3) >> (7 - (i & 7))) & 1;
  }
  return out;
}

function draw() {
  if (!state.cells) return;
  const { w, h } = state;
  const img = new ImageData(w, h);
  const showExp = $("show-expanded").checked && state.expanded;
  for (let i = 0; i < state.cells.length; i++) {
    const c = state.cells[i];
    let rgb = c === BLOCKED ? COLOURS.blocked : c === UNKNOWN ? COLOURS.unknown : COLOURS.free;
    if (c === FREE && showExp && state.expanded[i]) rgb = COLOURS.expanded;
    img.data.set([rgb[0], rgb[1], rgb[2], 255], 4 * i);
  }
  const off = document.createElement("canvas");
  off.width = w;
  off.height = h;
  off.getContext("2d").putImageData(img, 0, 0);
  ctx.imageSmoothingEnabled = false;
  ctx.drawImage(off, 0, 0, canvas.width, canvas.height);
  const s = canvas.width / w;
  if (s >= 8) {
    ctx.strokeStyle = "rgba(0,0,0,0.07)";
    ctx.lineWidth = 1;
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
    ctx.lineWidth = Math.max(2, s / 3);
    ctx.lineJoin = "round";
    ctx.beginPath();
    r.path.forEach((p, i) => {
      const X = (p.x + 0.5) * s, Y = (p.y + 0.5) * s;
      if (i === 0) ctx.moveTo(X, Y); else ctx.lineTo(X, Y);
    });
    ctx.stroke();
    legend.push(`<span><i style="background:${colour}"></i>${r.algorithm}</span>`);
  });
  if (state.fleet.robots.length) {
    drawFleet(s);
    fleetLegend();
    return;
  }
  for (const [k, colour] of [["start", "#1ea03c"], ["goal", "#d22828"]]) {
    const p = state[k];
    ctx.fillStyle = colour;
    ctx.strokeStyle = "#fff";
    ctx.lineWidth = 2;
    ctx.beginPath();
    ctx.arc((p.x + 0.5) * s, (p.y + 0.5) * s, Math.max(4, s * 0.45), 0, 2 * Math.PI);
    ctx.fill();
    ctx.stroke();
  }
  $("legend").innerHTML = legend.join("");
}

// ---------------------------------------------------------------- the fleet
const robotColour = (i) => `hsl(${(i * 137.508) % 360}, 72%, 42%)`;

/** Where a planned robot is at (fractional) step t: its waypoints are the ends of
 * straight runs at one cell per step, and it waits only at waypoints. */
function positionAt(rp, t) {
  const w = rp.waypoints;
  if (t >= w[w.length - 1].t) return w[w.length - 1];
  let k = 1;
  while (w[k].t < t) k++;
  const a = w[k - 1], b = w[k];
  const run = Math.abs(b.x - a.x) + Math.abs(b.y - a.y);
  const from = b.t - run;
  if (t <= from || run === 0) return a;
  const f = (t - from) / run;
  return { x: a.x + f * (b.x - a.x), y: a.y + f * (b.y - a.y) };
}

/** Each robot's radius in canvas pixels: at least 6, so small cells still show robots. */
const robotRadius = (s) => Math.max(6, s * 0.45);

function drawFleet(s) {
  const { robots, plan, hover } = state.fleet;
  const r = robotRadius(s);
  robots.forEach((rb, i) => {
    if (!rb.goal) return;
    ctx.fillStyle = robotColour(i);
    ctx.globalAlpha = 0.35;
    ctx.fillRect(rb.goal.x * s + s * 0.15, rb.goal.y * s + s * 0.15, s * 0.7, s * 0.7);
    ctx.globalAlpha = 1;
  });
  if (plan) {
    plan.robots.forEach((rp, i) => {
      ctx.strokeStyle = robotColour(i);
      ctx.globalAlpha = 0.6;
      ctx.lineWidth = Math.max(2, s / 5);
      ctx.beginPath();
      rp.waypoints.forEach((p, k) => {
        const X = (p.x + 0.5) * s, Y = (p.y + 0.5) * s;
        if (k === 0) ctx.moveTo(X, Y); else ctx.lineTo(X, Y);
      });
      ctx.stroke();
      ctx.globalAlpha = 1;
    });
  }
  const labels = s >= 16 && robots.length <= 60;
  robots.forEach((rb, i) => {
    const p = robotAt(i);
    const X = (p.x + 0.5) * s, Y = (p.y + 0.5) * s;
    ctx.fillStyle = robotColour(i);
    ctx.strokeStyle = i === hover ? "#000" : "#fff";
    ctx.lineWidth = i === hover ? 3 : 2;
    ctx.beginPath();
    ctx.arc(X, Y, r, 0, 2 * Math.PI);
    ctx.fill();
    ctx.stroke();
    if (labels || i === hover) label(rb.id, X, Y - r - 3);
  });
  canvas.dataset.robots = String(robots.length);
}

function label(text, X, Y) {
  ctx.font = "bold 12px system-ui, sans-serif";
  ctx.textAlign = "center";
  ctx.textBaseline = "bottom";
  ctx.lineWidth = 3;
  ctx.strokeStyle = "#fff";
  ctx.strokeText(text, X, Y);
  ctx.fillStyle = "#000";
  ctx.fillText(text, X, Y);
}

/** Robot i's cell now: on its plan at the animation's time, else its start. */
function robotAt(i) {
  const f = state.fleet;
  return f.plan ? positionAt(f.plan.robots[i], f.t) : f.robots[i].start;
}

/** The robot under the mouse (within its radius), or null. */
function robotUnder(ev) {
  const rect = canvas.getBoundingClientRect();
  const s = canvas.width / state.w;
  const px = (ev.clientX - rect.left) * (canvas.width / rect.width);
  const py = (ev.clientY - rect.top) * (canvas.height / rect.height);
  const r = robotRadius(s);
  let best = null, bestD = r * r;
  state.fleet.robots.forEach((rb, i) => {
    const p = robotAt(i);
    const d = ((p.x + 0.5) * s - px) ** 2 + ((p.y + 0.5) * s - py) ** 2;
    if (d <= bestD) { best = i; bestD = d; }
  });
  return best;
}

function fleetLegend() {
  const n = state.fleet.robots.length;
  $("legend").innerHTML =
    `<span><i class="dot" style="background:${robotColour(0)}"></i>robot (${n}; hover for its id)</span>` +
    `<span><i class="goal" style="background:${robotColour(0)}"></i>its goal</span>` +
    (state.fleet.plan ? `<span><i style="background:${robotColour(0)};opacity:.6"></i>` +
                        "planned route</span>" : "");
}

function clearFleet() {
  stopPlaying();
  Object.assign(state.fleet, { robots: [], pending: null, plan: null, t: 0 });
  $("player").hidden = true;
}

function fleetChanged() {
  stopPlaying();
  state.fleet.plan = null;
  state.fleet.t = 0;
  $("player").hidden = true;
  showMetrics([]);
}

function placeRobot(c) {
  acting("fleet-status");
  const f = state.fleet;
  if (state.cells[c.y * state.w + c.x] !== FREE) {
    say("Robots start and end on free cells.", "error");
    return;
  }
  if (f.pending === null) {
    f.robots.push({ id: `r${f.robots.length + 1}`, start: c, goal: null });
    f.pending = f.robots.length - 1;
    say(`Robot ${f.robots.length}: now click its goal.`);
  } else {
    f.robots[f.pending].goal = c;
    f.pending = null;
    say(`${f.robots.length} robot(s). Place more, or Plan fleet.`);
  }
  fleetChanged();
  draw();
}

/** The free cells of the largest region robots can cross (4 neighbours, as fleets move):
 * random robots elsewhere, in a pocket cut off from it, could never reach their goals. */
function largestFreeRegion() {
  const { w, cells } = state;
  const seen = new Uint8Array(cells.length);
  let best = [];
  for (let s = 0; s < cells.length; s++) {
    if (seen[s] || cells[s] !== FREE) continue;
    const region = [s];
    seen[s] = 1;
    for (let k = 0; k < region.length; k++) {
      const i = region[k], x = i % w;
      for (const j of [x > 0 ? i - 1 : -1, x < w - 1 ? i + 1 : -1, i - w, i + w]) {
        if (j >= 0 && j < cells.length && !seen[j] && cells[j] === FREE) {
          seen[j] = 1;
          region.push(j);
        }
      }
    }
    if (region.length > best.length) best = region;
  }
  return best;
}

function randomFleet() {
  if (!state.cells) return;
  acting("fleet-status");
  const n = Math.max(1, Math.min(1000, Number($("fleet-n").value) || 1));
  const free = largestFreeRegion();
  if (free.length < n) {
    say(`Only ${free.length} connected free cells for ${n} robots.`, "error");
    return;
  }
  const pick = () => {
    const a = free.slice();
    for (let i = a.length - 1; i > 0; i--) {
      const j = Math.floor(Math.random() * (i + 1));
      [a[i], a[j]] = [a[j], a[i]];
    }
    return a.slice(0, n).map((k) => ({ x: k % state.w, y: Math.floor(k / state.w) }));
  };
  const starts = pick(), goals = pick();
  clearFleet();
  state.fleet.robots = starts.map((st, i) => ({ id: `r${i + 1}`, start: st, goal: goals[i] }));
  say(`${n} robots placed at random. Plan fleet to move them.`);
  draw();
}

function fleetError(e) {
  const known = e && MESSAGES[e.code];
  return known && e.message ? `${known} ${e.message} (${e.code})` : errorText(e);
}

async function planFleet() {
  acting("fleet-status");
  const f = state.fleet;
  const robots = f.robots.filter((r) => r.goal);
  if (!robots.length) {
    say("Place robots first (the fleet robot tool, or Random).", "error");
    return;
  }
  f.robots = robots;
  f.pending = null;
  const algorithm = $("fleet-algorithm").value;
  say(`Planning ${robots.length} robots with ${algorithm}…`);
  try {
    const res = await post("/v1/fleet/plan", JSON.stringify({
      ...mapPayload(), algorithm, robots, include_paths: false,
      options: { time_limit_ms: Number($("fleet-time").value) || 1000 } }));
    f.plan = res;
    f.t = 0;
    state.lastResponse = res;
    state.lastKind = "fleet";
    showFleetMetrics(res);
    const m = res.metrics;
    $("player").hidden = false;
    $("time").max = String(m.makespan);
    $("time").value = "0";
    showTime();
    say(`Planned ${robots.length} robots: no conflicts, makespan ${m.makespan} steps, ` +
        `sum of costs ${m.sum_of_costs} (lower bound ${m.lower_bound}).`, "ok");
  } catch (e) {
    f.plan = null;
    showMetrics([]);
    say(fleetError(e), "error");
  }
  enableDownloads();
  draw();
}

const FLEET_COLUMNS = [
  ["sum_of_costs", "sum of costs", 0], ["sum_of_loss", "sum of loss", 0],
  ["lower_bound", "lower bound", 0], ["makespan", "makespan", 0],
  ["planning_time_ms", "time (ms)", 1], ["first_solution_ms", "first solution (ms)", 1],
];

function showFleetMetrics(res) {
  const m = res.metrics;
  const ratio = m.lower_bound ? m.sum_of_loss / m.lower_bound : 1;
  $("metrics").innerHTML =
    "<tr><th>solver</th><th>robots</th>" + FLEET_COLUMNS.map((c) => `<th>${c[1]}</th>`).join("") +
    "<th>loss ÷ bound</th><th>optimal</th></tr>" +
    `<tr data-algorithm="${res.algorithm}"><td>${res.algorithm}</td>` +
    `<td data-metric="robots">${res.robots.length}</td>` +
    FLEET_COLUMNS.map(([k, , d]) => `<td data-metric="${k}">${m[k].toFixed(d)}</td>`).join("") +
    `<td data-metric="ratio">${ratio.toFixed(3)}</td><td>${m.optimal ? "yes" : "no"}</td></tr>`;
}

function showTime() {
  const f = state.fleet;
  const T = f.plan ? f.plan.metrics.makespan : 0;
  $("time-label").textContent = `t = ${f.t.toFixed(1)} / ${T}`;
  $("time").value = String(f.t);
}

let lastFrame = null;
function frame(now) {
  const f = state.fleet;
  if (!f.playing || !f.plan) return;
  const T = f.plan.metrics.makespan;
  const speed = Math.max(3, T / 12);          // steps per second: a run lasts ~12 s at most
  if (lastFrame !== null) f.t = Math.min(T, f.t + ((now - lastFrame) / 1000) * speed);
  lastFrame = now;
  showTime();
  draw();
  if (f.t >= T) stopPlaying(); else requestAnimationFrame(frame);
}

function startPlaying() {
  const f = state.fleet;
  if (!f.plan) return;
  if (f.t >= f.plan.metrics.makespan) f.t = 0;
  f.playing = true;
  lastFrame = null;
  $("play").textContent = "Pause";
  requestAnimationFrame(frame);
}

function stopPlaying() {
  state.fleet.playing = false;
  $("play").textContent = "Play";
}

// ---------------------------------------------------------------- mouse
function cellAt(ev) {
  const r = canvas.getBoundingClientRect();
  const x = Math.floor(((ev.clientX - r.left) / r.width) * state.w);
  const y = Math.floor(((ev.clientY - r.top) / r.height) * state.h);
  return x >= 0 && y >= 0 && x < state.w && y < state.h ? { x, y } : null;
}

function tool() {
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
    state.edited = true;
    if (state.fleet.plan) fleetChanged();
  }
  state.results = [];
  state.expanded = null;
  draw();
}

canvas.addEventListener("mousedown", (ev) => {
  const c = cellAt(ev);
  if (!c || !state.cells) return;
  for (const k of ["start", "goal"]) {
    if (state[k].x === c.x && state[k].y === c.y) state.drag = k;
  }
  state.drag = state.drag || tool();
  apply(c);
});
canvas.addEventListener("mousemove", (ev) => {
  if (!state.drag) return;
  const c = cellAt(ev);
  if (c) apply(c);
});
window.addEventListener("mouseup", () => { state.drag = null; });
canvas.addEventListener("mousemove", (ev) => {
  if (!state.fleet.robots.length || state.drag) return;
  const i = robotUnder(ev);
  if (i === state.fleet.hover) return;
  state.fleet.hover = i;
  canvas.title = i === null ? "" : state.fleet.robots[i].id;
  draw();
});

// ---------------------------------------------------------------- planning
function options() {
  const o = { connectivity: Number($("opt-connectivity").value) };
  if (o.connectivity === 8 && !$("opt-corner").disabled) o.corner_cutting = $("opt-corner").checked;
  const h = $("opt-heuristic").value;
  if (h) o.heuristic = h;
  const w = $("opt-weight").value.trim();
  if (w) o.weight = w === "adaptive" ? "adaptive" : Number(w);
  const sm = $("opt-smoothing").value;
  if (sm) o.smoothing = sm;
  const inf = Number($("opt-inflation").value);
  if (inf > 0) o.inflation_radius = inf;
  return o;
}

function body(extra) {
  return JSON.stringify({ ...mapPayload(), start: state.start, goal: state.goal,
                          options: options(), ...extra });
}

const post = (path, b, headers = {}) => api(path, {
  method: "POST", headers: { "Content-Type": "application/json", ...headers }, body: b });

async function runPlan() {
  if (!state.cells) return;
  acting("plan-status");
  clearFleet();
  const algorithm = $("algorithm").value;
  say(`Planning with ${algorithm}…`);
  try {
    const res = await post("/v1/plan", body({ algorithm, include_expanded: true }));
    state.results = [res];
    showVersion(res.map_version);
    state.expanded = res.expanded ? decodeMask(res.expanded) : null;
    state.lastResponse = res;
    state.lastKind = "plan";
    showMetrics([res]);
    say(`Found a path of ${res.metrics.length.toFixed(2)} cells in ` +
        `${res.metrics.planning_time_ms.toFixed(2)} ms.`, "ok");
  } catch (e) {
    state.results = [];
    state.expanded = null;
    showMetrics([]);
    say(errorText(e), "error");
  }
  enableDownloads();
  draw();
}

async function runCompare() {
  if (!state.cells) return;
  acting("plan-status");
  clearFleet();
  const algorithms = [...document.querySelectorAll("#compare-list input:checked")]
    .map((el) => el.value);
  say(`Comparing ${algorithms.length} algorithms…`);
  try {
    const res = await post("/v1/compare", body({ algorithms }));
    state.results = res.results;
    state.expanded = null;
    state.lastResponse = res;
    state.lastKind = "compare";
    showMetrics(res.results);
    const failed = res.results.filter((r) => r.status !== "ok");
    say(failed.length ? `${failed.length} of ${res.results.length} failed: ` +
        failed.map((r) => `${r.algorithm}: ${errorText(r.error)}`).join("; ")
        : `Compared ${res.results.length} algorithms.`, failed.length ? "error" : "ok");
  } catch (e) {
    state.results = [];
    showMetrics([]);
    say(errorText(e), "error");
  }
  enableDownloads();
  draw();
}

const COLUMNS = [
  ["planning_time_ms", "time (ms)", 3], ["length", "length (cells)", 2],
  ["grid_path_length", "grid length", 2], ["expanded_nodes", "expanded", 0],
  ["turns_ge_45", "turns ≥45°", 0], ["waypoints", "waypoints", 0],
];

function showMetrics(rows) {
  const t = $("metrics");
  if (!rows.length) { t.innerHTML = ""; return; }
  const ok = rows.filter((r) => r.status === "ok");
  const best = {};
  for (const [k] of COLUMNS) best[k] = Math.min(...ok.map((r) => r.metrics[k]));
  let html = "<tr><th>algorithm</th>" + COLUMNS.map((c) => `<th>${c[1]}</th>`).join("") +
             "<th>optimal</th></tr>";
  rows.forEach((r, k) => {
    const swatch = `<i style="display:inline-block;width:.8em;height:.8em;margin-right:.4em;` +
                   `background:${PALETTE[k % PALETTE.length]}"></i>`;
    if (r.status !== "ok") {
      html += `<tr data-algorithm="${r.algorithm}"><td>${swatch}${r.algorithm}</td>` +
              `<td class="err" colspan="${COLUMNS.length + 1}">${errorText(r.error)}</td></tr>`;
      return;
    }
    html += `<tr data-algorithm="${r.algorithm}"><td>${swatch}${r.algorithm}</td>`;
    for (const [key, , digits] of COLUMNS) {
      const v = r.metrics[key];
      const cls = ok.length > 1 && Math.abs(v - best[key]) < 1e-9 ? ' class="best"' : "";
      html += `<td data-metric="${key}"${cls}>${v.toFixed(digits)}</td>`;
    }
    html += `<td>${r.optimal ? "yes" : "no"}</td></tr>`;
  });
  t.innerHTML = html;
}

// ---------------------------------------------------------------- downloads
function enableDownloads() {
  $("dl-json").disabled = !state.lastResponse;
  $("dl-png").disabled = !state.lastResponse;
}

function save(blob, name) {
  const a = document.createElement("a");
  a.href = URL.createObjectURL(blob);
  a.download = name;
  a.click();
  setTimeout(() => URL.revokeObjectURL(a.href), 1000);
}

$("dl-json").addEventListener("click", () => {
  save(new Blob([JSON.stringify(state.lastResponse, null, 1)], { type: "application/json" }),
       `${state.lastKind}.json`);
});
$("dl-png").addEventListener("click", async () => {
  try {
    if (state.lastKind === "fleet") {          // the picture as shown, at this moment
      canvas.toBlob((png) => save(png, "fleet.png"), "image/png");
    } else if (state.lastKind === "compare") {
      const algorithms = state.results.map((r) => r.algorithm);
      const res = await post("/v1/compare", body({ algorithms, render: true }));
      const bin = Uint8Array.from(atob(res.overlay_png), (ch) => ch.charCodeAt(0));
      save(new Blob([bin], { type: "image/png" }), "compare.png");
    } else {
      const png = await post("/v1/plan", body({ algorithm: $("algorithm").value }),
                             { Accept: "image/png" });
      save(png, "plan.png");
    }
  } catch (e) {
    say(errorText(e), "error");
  }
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

async function saveVersion() {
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

async function refreshMaps(selected, extra = null) {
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
async function uploadMap(file) {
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

function newGrid() {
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

function describeAlgorithm() {
  const a = state.algorithms.find((x) => x.id === $("algorithm").value);
  $("algo-desc").textContent = a ? `${a.description} ${a.optimal ? "Optimal." : "Not optimal."}` : "";
  // options the algorithm fixes or requires cannot be changed here
  const fixed = (a && a.fixed) || {};
  const req = (a && a.requires) || {};
  const lock = (id, locked, value) => {
    const el = $(id);
    el.disabled = locked;
    if (locked && value !== undefined) {
      if (el.type === "checkbox") el.checked = value; else el.value = value;
    }
  };
  lock("opt-heuristic", "heuristic" in fixed, "");
  lock("opt-weight", "weight" in fixed, "");
  lock("opt-connectivity", "connectivity" in req, String(req.connectivity));
  lock("opt-corner", "corner_cutting" in req, req.corner_cutting);
}

function describeFleetSolver() {
  const a = state.fleet.solvers.find((x) => x.name === $("fleet-algorithm").value);
  $("fleet-desc").textContent = a ? `${a.summary}.${a.complete ? " Complete." : ""}` : "";
}

async function init() {
  try {
    const cat = await api("/v1/algorithms");
    state.algorithms = cat.algorithms;
    state.paper = cat.paper_algorithms;
    $("algorithm").innerHTML = cat.algorithms
      .map((a) => `<option value="${a.id}">${a.name}</option>`).join("");
    $("opt-heuristic").innerHTML += cat.options.heuristics
      .map((h) => `<option value="${h}">${h}</option>`).join("");
    $("opt-smoothing").innerHTML += cat.options.smoothing
      .map((s) => `<option value="${s}">${s}</option>`).join("");
    $("compare-list").innerHTML = cat.algorithms.map((a) =>
      `<label><input type="checkbox" value="${a.id}" ${cat.paper_algorithms.includes(a.id) ?
        "checked" : ""}> ${a.name}</label>`).join("");
    describeAlgorithm();
    state.fleet.solvers = cat.fleet_algorithms;
    $("fleet-algorithm").innerHTML = cat.fleet_algorithms
      .map((a) => `<option value="${a.name}">${a.name}</option>`).join("");
    describeFleetSolver();
    const maps = await refreshMaps();
    if (maps.length) await chooseMap(maps[0]); else newGrid();
  } catch (e) {
    say(errorText(e), "error");
    newGrid();
  }
}

$("algorithm").addEventListener("change", describeAlgorithm);
$("plan").addEventListener("click", runPlan);
$("compare").addEventListener("click", runCompare);
$("new-grid").addEventListener("click", newGrid);
$("map-file").addEventListener("change", (ev) => ev.target.files[0] && uploadMap(ev.target.files[0]));
$("map-yaml").addEventListener("change", () => {   // attached after the image: upload again
  const image = $("map-file").files[0];
  if (image) uploadMap(image);
});
$("show-expanded").addEventListener("change", draw);
$("fleet-algorithm").addEventListener("change", describeFleetSolver);
$("fleet-random").addEventListener("click", randomFleet);
$("fleet-clear").addEventListener("click", () => { clearFleet(); showMetrics([]); draw(); });
$("fleet-plan").addEventListener("click", planFleet);
$("save").addEventListener("click", saveVersion);
$("api-key").addEventListener("change", init);
$("play").addEventListener("click", () => (state.fleet.playing ? stopPlaying() : startPlaying()));
$("time").addEventListener("input", () => {
  stopPlaying();
  state.fleet.t = Number($("time").value);
  showTime();
  draw();
});
init();
