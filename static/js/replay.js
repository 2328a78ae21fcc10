// Replay of a recorded run on the map shown: the League of Robot Runners output JSON
// (what `planner bench lifelong` and the start-kits write: `start` [[row, col, "E"], ...]
// and `actualPaths`, one "F,R,C,W,..." string a robot), or a fleet session's event log
// (the text of `GET /v1/fleets/{id}/events`: each step's robots), played with a time
// slider at any speed. The map is drawn once into a bitmap; each frame draws only the
// robots (a path of squares a colour), so that 10,000 robots play at the display's rate.
import { $, canvas, ctx, say, state } from "./core.js";
import { draw } from "./map.js";
import { clearFleet } from "./fleet.js";

const AHEAD = [[1, 0], [0, 1], [-1, 0], [0, -1]];
const HEADING = { E: 0, S: 1, W: 2, N: 3 };
const CODE = { F: 0, R: 1, C: 2, W: 3 };
const COLOURS = ["#1457c8", "#c83c96", "#00968c", "#965a14", "#6e3cbe", "#be7800",
                 "#3c783c", "#d22828"];
const EVERY = 64;                 // steps between the kept snapshots (for seeking)

const rp = { n: 0, T: 0, acts: null, log: null, x: null, y: null, h: null, start: null,
             t: 0, snaps: [], playing: false, carry: 0, last: 0, frames: 0, since: 0,
             busy: 0 };

/** A session's event log (Server-Sent Events text): each step event's robots, as
 *  frames of [x, y, heading] a robot. */
function loadEvents(text) {
  const frames = [];
  for (const block of text.split("\n\n")) {
    if (!/^event: step$/m.test(block)) continue;
    const data = block.split("\n").filter((l) => l.startsWith("data:"))
      .map((l) => l.slice(5)).join("\n");
    frames.push(JSON.parse(data).robots.map((r) => [r.x, r.y, r.heading]));
  }
  if (!frames.length) throw new Error("the event log holds no step event");
  const n = frames[0].length;
  for (const [x, y] of frames.flat()) {
    if (!(x >= 0 && y >= 0 && x < state.w && y < state.h)) {
      throw new Error(`a robot at (${x}, ${y}) is off this ${state.w} × ${state.h} map ` +
                      "(open the session's map first)");
    }
  }
  const x = new Int32Array(n), y = new Int32Array(n), h = new Int32Array(n);
  Object.assign(rp, { n, T: frames.length - 1, acts: null, log: frames, x, y, h, t: 0,
                      carry: 0, snaps: [] });
  place(0);
}

function place(t) {
  rp.log[t].forEach(([x, y, h], i) => { rp.x[i] = x; rp.y[i] = y; rp.h[i] = h; });
  rp.t = t;
}

/** Parse a run: its robots' starts and actions (codes, robot-major). */
function load(run) {
  const starts = run.start, paths = run.actualPaths;
  if (!Array.isArray(starts) || !Array.isArray(paths) || starts.length !== paths.length) {
    throw new Error("not a League of Robot Runners output: it needs start and actualPaths");
  }
  const n = starts.length;
  const rows = paths.map((p) => (p ? String(p).split(",") : []));
  const T = Math.max(0, ...rows.map((r) => r.length));
  const acts = new Uint8Array(n * T).fill(CODE.W);
  rows.forEach((r, i) => r.forEach((a, t) => { acts[i * T + t] = CODE[a.trim()] ?? CODE.W; }));
  const x = new Int32Array(n), y = new Int32Array(n), h = new Int32Array(n);
  starts.forEach(([row, col, dir], i) => {
    if (!(col >= 0 && row >= 0 && col < state.w && row < state.h)) {
      throw new Error(`robot ${i} starts at row ${row}, column ${col}: off this ` +
                      `${state.w} × ${state.h} map (open the run's map first)`);
    }
    x[i] = col; y[i] = row; h[i] = HEADING[dir] ?? 0;
  });
  Object.assign(rp, { n, T, acts, log: null, x, y, h, t: 0, carry: 0,
                      start: [x.slice(), y.slice(), h.slice()], snaps: [] });
  rp.snaps[0] = rp.start;
}

/** Every robot's action of step ``t`` applied (moves are not checked: a replay). */
function advance() {
  if (rp.log) { place(rp.t + 1); return; }
  const { n, T, acts, x, y, h, t } = rp;
  for (let i = 0; i < n; i++) {
    const a = acts[i * T + t];
    if (a === CODE.F) { x[i] += AHEAD[h[i]][0]; y[i] += AHEAD[h[i]][1]; }
    else if (a === CODE.R) h[i] = (h[i] + 1) & 3;
    else if (a === CODE.C) h[i] = (h[i] + 3) & 3;
  }
  rp.t = t + 1;
  if (rp.t % EVERY === 0 && !rp.snaps[rp.t / EVERY]) {
    rp.snaps[rp.t / EVERY] = [x.slice(), y.slice(), h.slice()];
  }
}

/** The robots at step ``t``: from the nearest snapshot before it. */
function seek(t) {
  t = Math.max(0, Math.min(rp.T, t));
  if (rp.log) { place(t); return; }
  if (t < rp.t || Math.floor(t / EVERY) > Math.floor(rp.t / EVERY)) {
    let k = Math.floor(t / EVERY);
    while (!rp.snaps[k]) k--;
    const [x, y, h] = rp.snaps[k];
    rp.x.set(x); rp.y.set(y); rp.h.set(h);
    rp.t = k * EVERY;
  }
  while (rp.t < t) advance();
}

/** The robots of the replay (map.js calls this after the map, in its view). */
export function drawReplay(s, z) {
  const { n, x, y, h } = rp;
  const side = Math.max(1.5 / z, s * 0.8), off = (s - side) / 2;
  for (let c = 0; c < COLOURS.length; c++) {
    ctx.fillStyle = COLOURS[c];
    ctx.beginPath();
    for (let i = c; i < n; i += COLOURS.length) {
      ctx.rect(x[i] * s + off, y[i] * s + off, side, side);
    }
    ctx.fill();
  }
  if (s * z >= 6) {                                       // headings, when cells are big
    const m = side / 3;
    ctx.fillStyle = "#111";
    ctx.beginPath();
    for (let i = 0; i < n; i++) {
      const [dx, dy] = AHEAD[h[i]];
      ctx.rect((x[i] + 0.5 + dx * 0.28) * s - m / 2, (y[i] + 0.5 + dy * 0.28) * s - m / 2, m, m);
    }
    ctx.fill();
  }
  canvas.dataset.replayStep = String(rp.t);
  canvas.dataset.replaySample = JSON.stringify(
    Array.from({ length: Math.min(5, n) }, (_, i) => [x[i], y[i], h[i]]));
}

function show() {
  $("replay-t").value = String(rp.t);
  $("replay-label").textContent = `step ${rp.t} of ${rp.T}, ${rp.n} robots`;
  draw();
}

function frame(now) {
  if (!rp.playing) return;
  const dt = Math.min(0.25, (now - rp.last) / 1000);
  rp.last = now;
  rp.carry += dt * Number($("replay-speed").value);
  const t0 = performance.now();
  while (rp.carry >= 1 && rp.t < rp.T) { advance(); rp.carry -= 1; }
  show();
  rp.busy += performance.now() - t0;
  rp.frames += 1;
  if (now - rp.since >= 1000) {      // frames a second, and the ms each one took to make
    canvas.dataset.fps = String(Math.round((rp.frames * 1000) / (now - rp.since)));
    canvas.dataset.frameMs = (rp.busy / rp.frames).toFixed(2);
    $("replay-fps").textContent = `${canvas.dataset.fps} frames/s, ` +
      `${canvas.dataset.frameMs} ms a frame`;
    rp.frames = 0;
    rp.busy = 0;
    rp.since = now;
  }
  if (rp.t >= rp.T && !$("replay-loop").checked) { stop(); return; }
  if (rp.t >= rp.T) seek(0);
  requestAnimationFrame(frame);
}

function play() {
  if (!state.replay) return;
  if (rp.playing) { stop(); return; }
  rp.playing = true;
  $("replay-play").textContent = "Pause";
  rp.last = rp.since = performance.now();
  rp.frames = rp.busy = 0;
  requestAnimationFrame(frame);
}

function stop() {
  rp.playing = false;
  $("replay-play").textContent = "Play";
}

/** Leave the replay (another map, a fleet): the map is the page's again. */
export function endReplay() {
  stop();
  state.replay = false;
  $("replay-play").disabled = true;
  $("replay-t").disabled = true;
  delete canvas.dataset.replayStep;
}

$("replay-file").addEventListener("change", async (ev) => {
  const file = ev.target.files[0];
  if (!file || !state.cells) return;
  try {
    const text = await file.text();
    if (/^\s*[{[]/.test(text)) load(JSON.parse(text)); else loadEvents(text);
  } catch (e) {
    say(`Replay: ${e.message}`, "error", "replay-status");
    return;
  }
  clearFleet();
  state.replay = true;
  state.results = [];
  $("replay-t").max = String(rp.T);
  $("replay-t").disabled = false;
  $("replay-play").disabled = false;
  say(`Replay: ${rp.n} robots, ${rp.T} steps on this map.`, "ok", "replay-status");
  $("legend").innerHTML = `<span><i style="background:${COLOURS[0]}"></i>robot (a colour ` +
    "a robot; a dark mark ahead of it when zoomed in: its heading)</span>";
  show();
});
$("replay-t").addEventListener("input", () => { seek(Number($("replay-t").value)); show(); });
$("replay-play").addEventListener("click", play);
