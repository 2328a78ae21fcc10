// The page's live mode: a fleet session (/v1/fleets) on the map shown, its robots doing
// every step's first action here, errands that keep coming, the errands finished per
// step from the session's event stream (/v1/fleets/{id}/events), and cells blocked with
// the mouse while it runs (an edit of the named map, taken in at the next step).
import { $, acting, api, canvas, errorText, say, state } from "./core.js";
import { cellAt, chooseMap, draw, mapContent, tool } from "./map.js";
import { largestFreeRegion } from "./fleet.js";

const AHEAD = [[1, 0], [0, 1], [-1, 0], [0, -1]];
const live = { fleet: null, robots: [], step: 0, timer: null, region: [], next: 0,
               perStep: [], finished: 0, waiting: 0, reader: null, mapName: null,
               pending: [], errands: new Map(), madeMap: false, paused: false,
               startedAt: 0, watching: false };

function liveRunning() { return live.fleet !== null; }

/** The robots as the map draws them: each where it is, with its heading, its errand's
 *  cell and the cells of its committed window. */
function showLiveRobots() {
  state.fleet.robots = live.robots.map((r) => ({ id: r.id, start: { x: r.x, y: r.y },
                                                 goal: r.goal, heading: r.h, path: r.path,
                                                 errand: r.errand, late: live.late }));
  draw();
}

/** The cells a robot passes doing ``actions`` from its pose (F R C W, rotation model). */
function windowCells(r, actions) {
  let x = r.x, y = r.y, h = r.h;
  const out = [{ x, y }];
  for (const a of actions) {
    if (a === "F") { x += AHEAD[h][0]; y += AHEAD[h][1]; out.push({ x, y }); }
    else if (a === "R") h = (h + 1) % 4;
    else if (a === "C") h = (h + 3) % 4;
  }
  return out;
}

/** The status line: the step, the errands done (as the chart has them), the map. */
function showStatus() {
  if (!liveRunning()) return;
  $("live-status").textContent = `step ${live.step}: ${doneText()}, map ` +
    `${live.mapVersion}${live.late ? " (late)" : ""}`;
}

/** Errands done in all and per minute: one source (the event stream's counts). */
function doneText() {
  const minutes = Math.max(1 / 60, (performance.now() - live.startedAt) / 60000);
  return `${live.finished} errands done (${(live.finished / minutes).toFixed(1)} a minute)`;
}

function drawChart() {
  const c = $("live-chart"), g = c.getContext("2d");
  g.clearRect(0, 0, c.width, c.height);
  const per = live.perStep.slice(-c.width);
  const top = Math.max(1, ...per);
  g.fillStyle = "#1457c8";
  per.forEach((v, i) => {
    const h = (v / top) * (c.height - 14);
    g.fillRect(i, c.height - h, 1, h);
  });
  g.fillStyle = "#000";
  g.font = "11px system-ui, sans-serif";
  g.fillText(`${live.finished} errands in ${live.perStep.length} steps (max ${top}/step)`,
             4, 11);
  c.dataset.steps = String(live.perStep.length);
  c.dataset.finished = String(live.finished);
}

/** Errands at random free cells of the robots' region, ``n`` of them. */
function newErrands(n) {
  const out = [];
  for (let k = 0; k < n; k++) {
    const i = live.region[Math.floor(Math.random() * live.region.length)];
    const e = { id: `e${live.next++}`, cells: [{ x: i % state.w, y: Math.floor(i / state.w) }] };
    live.errands.set(e.id, e.cells[0]);
    out.push(e);
  }
  return out;
}

async function addErrands(n) {
  await api(`/v1/fleets/${live.fleet}/errands`, { method: "POST",
    headers: { "Content-Type": "application/json" },
    body: JSON.stringify({ errands: newErrands(n) }) });
}

/** The session's step events, read as a stream (fetch, so that the API key goes along). */
async function followEvents() {
  const key = $("api-key").value;
  const r = await fetch(`/v1/fleets/${live.fleet}/events`,
                        { headers: key ? { "X-API-Key": key } : {} });
  if (!r.ok || !r.body) return;
  live.reader = r.body.getReader();
  const text = new TextDecoder();
  let buf = "";
  for (;;) {
    const { value, done } = await live.reader.read();
    if (done) return;
    buf += text.decode(value, { stream: true });
    let cut;
    while ((cut = buf.indexOf("\n\n")) >= 0) {
      const block = buf.slice(0, cut);
      buf = buf.slice(cut + 2);
      const data = block.split("\n").filter((l) => l.startsWith("data:"))
        .map((l) => l.slice(5)).join("\n");
      if (!data || !block.includes("event: step")) continue;
      const ev = JSON.parse(data);
      if (live.watching) watched(ev);
      live.perStep.push(ev.finished.length);
      live.finished = ev.counts.done;
      live.waiting = ev.counts.waiting;
      drawChart();
      showStatus();
    }
  }
}

/** A watched session's step event: its robots where the session saw them. */
function watched(ev) {
  live.robots = ev.robots.map((r) => ({ id: r.id, x: r.x, y: r.y, h: r.heading,
                                        errand: r.errand, goal: null, path: null }));
  Object.assign(live, { step: ev.step + 1, mapVersion: ev.map_version, late: ev.late });
  showLiveRobots();
}

/** The key's running sessions, each with a button that watches it here. */
async function listSessions() {
  acting("live-status");
  try {
    const { fleets } = await api("/v1/fleets");
    $("live-sessions").innerHTML = fleets.length ? fleets.map((f) =>
      `<li data-fleet="${f.fleet_id}">${f.fleet_id} on ${f.map_id}: ${f.robots} robots, ` +
      `step ${f.step}, ${f.errands_per_minute} errands a minute, last change ` +
      `${f.last_change_s.toFixed(1)} s ago <button type="button">Watch</button></li>`).join("")
      : "<li>No session is running for this key.</li>";
    say(`${fleets.length} running session${fleets.length === 1 ? "" : "s"}.`, "ok",
        "live-status");
  } catch (e) {
    say(errorText(e), "error", "live-status");
  }
}

/** Watch a running session: its map, its robots and errands from its event stream; Stop
 *  stops watching (the session goes on). */
async function watchSession(fid) {
  if (liveRunning()) stopLive();
  try {
    const info = await api(`/v1/fleets/${fid}`);
    const maps = await api(`/v1/maps/${encodeURIComponent(info.map_id)}`);
    await chooseMap(maps);
    live.robots = info.robots.map((r) => ({ id: r.id, x: r.cell.x, y: r.cell.y,
                                            h: r.heading, errand: r.errand, goal: null,
                                            path: null }));
    Object.assign(live, { fleet: fid, watching: true, step: info.step, perStep: [],
                          finished: info.counts.done, mapVersion: info.map_version,
                          late: false, startedAt: performance.now() - 1000 *
                            Math.max(1, Date.now() / 1000 - info.created_at),
                          madeMap: false });
  } catch (e) {
    say(errorText(e), "error", "live-status");
    return;
  }
  $("live-start").disabled = true;
  $("live-stop").disabled = false;
  canvas.dataset.live = fid;
  canvas.dataset.watching = "true";
  showLiveRobots();
  showStatus();
  followEvents().catch(() => {});
}

async function liveStep() {
  const body = { step: live.step, robots: live.robots.map((r) => ({
    id: r.id, cell: { x: r.x, y: r.y }, heading: r.h })) };
  try {
    if (live.pending.length) {              // cells blocked with the mouse: one edit
      const ops = live.pending.splice(0).map((c) => ({ op: "block",
        rect: { x0: c.x, y0: c.y, x1: c.x, y1: c.y } }));
      await api(`/v1/maps/${encodeURIComponent(live.mapName)}`, { method: "PATCH",
        headers: { "Content-Type": "application/json" },
        body: JSON.stringify({ operations: ops }) });
    }
    const res = await api(`/v1/fleets/${live.fleet}/step`, { method: "POST",
      headers: { "Content-Type": "application/json" }, body: JSON.stringify(body) });
    if (!liveRunning()) return;                     // stopped while it planned
    res.robots.forEach((row, i) => {
      const r = live.robots[i], a = row.actions[0];
      if (a === "F") { r.x += AHEAD[r.h][0]; r.y += AHEAD[r.h][1]; }
      else if (a === "R") r.h = (r.h + 1) % 4;
      else if (a === "C") r.h = (r.h + 3) % 4;
      r.path = windowCells(r, row.actions.slice(1));      // the rest of its window
    });
    const byId = new Map(live.robots.map((r) => [r.id, r]));
    for (const f of res.finished) {
      const r = byId.get(f.robot);
      if (r && r.errand === f.errand) Object.assign(r, { goal: null, errand: null });
      live.errands.delete(f.errand);
    }
    for (const a of res.assigned) {
      const r = byId.get(a.robot);
      if (r) Object.assign(r, { goal: live.errands.get(a.errand) || null, errand: a.errand });
    }
    live.step += 1;
    if (live.waiting < live.robots.length) {            // keep the pool full
      live.waiting += live.robots.length;
      await addErrands(live.robots.length);
    }
    canvas.dataset.poses = JSON.stringify(live.robots.map((r) => [r.x, r.y, r.h]));
    Object.assign(live, { mapVersion: res.map_version, late: res.late });
    canvas.dataset.late = String(res.late);
    showStatus();
    showLiveRobots();
  } catch (e) {
    if (!liveRunning()) return;                     // stopped: nothing went wrong
    say(errorText(e), "error", "live-status");
    stopLive();
    return;
  }
  schedule();
}

function schedule() {
  if (liveRunning() && !live.paused) {
    live.timer = setTimeout(liveStep, Number($("live-ms").value) || 300);
  }
}

async function startLive() {
  acting("live-status");
  if (!state.cells) return;
  const n = Math.max(1, Math.min(1000, Number($("live-n").value) || 1));
  live.region = largestFreeRegion();
  if (live.region.length < n) {
    say(`Only ${live.region.length} connected free cells for ${n} robots.`, "error");
    return;
  }
  try {
    // a named map the session follows (and the mouse edits): the one loaded, or the
    // cells as shown stored under a new name (a bundled map is read-only)
    const named = state.meta && state.meta.version && state.meta.name && !state.edited;
    live.mapName = named ? state.meta.name : `live-${Date.now().toString(36)}`;
    if (!named) {
      const map = mapContent();
      if (state.meta && state.meta.resolution) {
        Object.assign(map, { resolution: state.meta.resolution, origin: state.meta.origin });
      }
      state.meta = await api(`/v1/maps/${encodeURIComponent(live.mapName)}`, { method: "PUT",
        headers: { "Content-Type": "application/json" }, body: JSON.stringify({ map }) });
      state.edited = false;
    }
    live.madeMap = !named;
    const cells = live.region.slice();
    for (let i = cells.length - 1; i > 0; i--) {
      const j = Math.floor(Math.random() * (i + 1));
      [cells[i], cells[j]] = [cells[j], cells[i]];
    }
    live.robots = cells.slice(0, n).map((k, i) => ({ id: `r${i + 1}`, x: k % state.w,
      y: Math.floor(k / state.w), h: 0, goal: null, errand: null, path: null }));
    const made = await api("/v1/fleets", { method: "POST",
      headers: { "Content-Type": "application/json" },
      body: JSON.stringify({ map_id: live.mapName, model: "rotation",
        step_ms: Math.max(20, (Number($("live-ms").value) || 300) * 0.6),
        robots: live.robots.map((r) => ({ id: r.id, cell: { x: r.x, y: r.y }, heading: 0 })) }) });
    Object.assign(live, { fleet: made.fleet_id, step: 0, next: 0, perStep: [], finished: 0,
                          waiting: 2 * n, errands: new Map(), paused: false,
                          startedAt: performance.now() });
    await addErrands(2 * n);
  } catch (e) {
    say(errorText(e), "error");
    live.fleet = null;
    return;
  }
  $("live-start").disabled = true;
  $("live-stop").disabled = false;
  $("live-pause").disabled = false;
  $("live-pause").textContent = "Pause";
  canvas.dataset.live = live.fleet;
  say(`Live: ${n} robots on ${live.mapName}. Draw to block cells while they run.`, "ok");
  followEvents().catch(() => {});
  drawChart();
  liveStep();
}

/** End the session (and the map Start stored for it), saying what it did. */
function stopLive() {
  clearTimeout(live.timer);
  if (live.reader) live.reader.cancel().catch(() => {});
  const { fleet, madeMap, mapName, watching } = live;
  if (fleet && watching) {
    say(`Stopped watching ${fleet} (it goes on).`, "ok", "live-status");
  } else if (fleet) {
    api(`/v1/fleets/${fleet}`, { method: "DELETE" }).catch(() => {})
      .then(() => madeMap ? api(`/v1/maps/${encodeURIComponent(mapName)}`,
                                { method: "DELETE" }).catch(() => {}) : null);
    say(`Stopped after ${live.step} steps: ${doneText()}.`, "ok", "live-status");
  }
  Object.assign(live, { fleet: null, timer: null, reader: null, pending: [], paused: false,
                        madeMap: false, watching: false });
  delete canvas.dataset.watching;
  $("live-start").disabled = false;
  $("live-stop").disabled = true;
  $("live-pause").disabled = true;
  delete canvas.dataset.live;
}

function pauseLive() {
  live.paused = !live.paused;
  $("live-pause").textContent = live.paused ? "Resume" : "Pause";
  canvas.dataset.paused = String(live.paused);
  if (live.paused) clearTimeout(live.timer);
  else schedule();
}

// while live, the draw tool blocks cells of the named map (never a robot's cell)
canvas.addEventListener("mousedown", (ev) => {
  if (!liveRunning() || tool() !== "draw") return;
  const c = cellAt(ev);
  if (c && !live.robots.some((r) => r.x === c.x && r.y === c.y)) live.pending.push(c);
});
canvas.addEventListener("mousemove", (ev) => {
  if (!liveRunning() || !state.drag || tool() !== "draw") return;
  const c = cellAt(ev);
  if (c && !live.robots.some((r) => r.x === c.x && r.y === c.y)) live.pending.push(c);
});
$("live-start").addEventListener("click", startLive);
$("live-stop").addEventListener("click", stopLive);
$("live-pause").addEventListener("click", pauseLive);
$("live-list").addEventListener("click", listSessions);
$("live-sessions").addEventListener("click", (ev) => {
  const li = ev.target.closest("li[data-fleet]");
  if (ev.target.tagName === "BUTTON" && li) watchSession(li.dataset.fleet);
});
