// The fleet mode: robots placed by hand or at random, a one-shot fleet plan, and its
// playback with a time slider.
import { $, acting, canvas, canvasPoint, ctx, errorText, FREE, MESSAGES, post, say,
         state } from "./core.js";
import { draw, mapPayload } from "./map.js";
import { failed, settled, showMetrics } from "./plan.js";

/** The metrics table's columns: metric, heading, decimals. */
const FLEET_COLUMNS = [
  ["sum_of_costs", "sum of costs", 0], ["sum_of_loss", "sum of loss", 0],
  ["lower_bound", "lower bound", 0], ["makespan", "makespan", 0],
  ["planning_time_ms", "time (ms)", 1], ["first_solution_ms", "first solution (ms)", 1],
];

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
/** A robot's radius in map pixels, for cells of ``s`` map pixels seen at zoom ``z``: at
 *  least 6 screen pixels, at most a cell's (so that it stays in its aisle when zoomed). */
const robotRadius = (s, z = 1) => Math.max(6 / z, s * 0.45);

// a heading's step (0 east, 1 south, 2 west, 3 north), in cells
const HEADINGS = [[1, 0], [0, 1], [-1, 0], [0, -1]];

export function drawFleet(s, z = 1) {
  const { robots, plan, hover } = state.fleet;
  const r = robotRadius(s, z);
  robots.forEach((rb, i) => {
    if (!rb.goal) return;
    ctx.fillStyle = robotColour(i);
    ctx.globalAlpha = 0.35;
    ctx.fillRect(rb.goal.x * s + s * 0.15, rb.goal.y * s + s * 0.15, s * 0.7, s * 0.7);
    ctx.globalAlpha = 1;
  });
  if (plan) plan.robots.forEach((rp, i) => polyline(rp.waypoints, i, Math.max(2 / z, s / 5), s));
  robots.forEach((rb, i) => {              // a live robot's committed window
    if (rb.path && rb.path.length > 1) polyline(rb.path, i, Math.max(1.5 / z, s / 6), s);
  });
  const labels = s * z >= 16 && robots.length <= 60;
  robots.forEach((rb, i) => {
    const p = robotAt(i);
    const X = (p.x + 0.5) * s, Y = (p.y + 0.5) * s;
    ctx.fillStyle = robotColour(i);
    // a late step (its budget ran out: every robot waits) rings the robots red
    ctx.strokeStyle = i === hover ? "#000" : rb.late ? "#e01010" : "#fff";
    ctx.lineWidth = (i === hover || rb.late ? 3 : 2) / z;
    ctx.beginPath();
    ctx.arc(X, Y, r, 0, 2 * Math.PI);
    ctx.fill();
    ctx.stroke();
    if (rb.heading !== undefined && rb.heading !== null) {     // a dark dot ahead
      const [dx, dy] = HEADINGS[rb.heading];
      ctx.fillStyle = "#111";
      ctx.beginPath();
      ctx.arc(X + dx * r * 0.6, Y + dy * r * 0.6, Math.max(1.5 / z, r * 0.35), 0, 2 * Math.PI);
      ctx.fill();
    }
    if (labels || i === hover) label(rb.id, X, Y - r - 3 / z, z);
  });
  canvas.dataset.robots = String(robots.length);
}

/** Cells joined through their centres in robot i's colour, ``width`` map pixels wide. */
function polyline(cells, i, width, s) {
  ctx.strokeStyle = robotColour(i);
  ctx.globalAlpha = 0.6;
  ctx.lineWidth = width;
  ctx.beginPath();
  cells.forEach((p, k) => {
    const X = (p.x + 0.5) * s, Y = (p.y + 0.5) * s;
    if (k === 0) ctx.moveTo(X, Y); else ctx.lineTo(X, Y);
  });
  ctx.stroke();
  ctx.globalAlpha = 1;
}

function label(text, X, Y, z = 1) {
  ctx.font = `bold ${12 / z}px system-ui, sans-serif`;
  ctx.textAlign = "center";
  ctx.textBaseline = "bottom";
  ctx.lineWidth = 3 / z;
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
export function robotUnder(ev) {
  const s = canvas.width / state.w;
  const { px, py } = canvasPoint(ev);
  const r = robotRadius(s, state.view.z);
  let best = null, bestD = r * r;
  state.fleet.robots.forEach((rb, i) => {
    const p = robotAt(i);
    const d = ((p.x + 0.5) * s - px) ** 2 + ((p.y + 0.5) * s - py) ** 2;
    if (d <= bestD) { best = i; bestD = d; }
  });
  return best;
}

export function fleetLegend() {
  const n = state.fleet.robots.length;
  const live = state.fleet.robots.some((r) => r.heading !== undefined);
  $("legend").innerHTML =
    `<span><i class="dot" style="background:${robotColour(0)}"></i>robot (${n}; hover for its id)</span>` +
    (live ? `<span><i class="dot" style="background:#111"></i>its heading</span>` +
            `<span><i class="dot" style="border:2px solid #e01010"></i>a late step</span>` : "") +
    `<span><i class="goal" style="background:${robotColour(0)}"></i>its goal</span>` +
    (state.fleet.plan || live ? `<span><i style="background:${robotColour(0)};opacity:.6"></i>` +
                                (live ? "its committed window" : "planned route") + "</span>"
                              : "");
}

export function clearFleet() {
  stopPlaying();
  Object.assign(state.fleet, { robots: [], pending: null, plan: null, t: 0 });
  $("player").hidden = true;
}

export function fleetChanged() {
  stopPlaying();
  state.fleet.plan = null;
  state.fleet.t = 0;
  $("player").hidden = true;
  showMetrics([]);
}

export function placeRobot(c) {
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
export function largestFreeRegion() {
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

export function randomFleet() {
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

export async function planFleet() {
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
    failed(fleetError(e));
  }
  settled();
}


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

export function showTime() {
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

export function startPlaying() {
  const f = state.fleet;
  if (!f.plan) return;
  if (f.t >= f.plan.metrics.makespan) f.t = 0;
  f.playing = true;
  lastFrame = null;
  $("play").textContent = "Pause";
  requestAnimationFrame(frame);
}

export function stopPlaying() {
  state.fleet.playing = false;
  $("play").textContent = "Play";
}

export function describeFleetSolver() {
  const a = state.fleet.solvers.find((x) => x.name === $("fleet-algorithm").value);
  $("fleet-desc").textContent = a ? `${a.summary}.${a.complete ? " Complete." : ""}` : "";
}
