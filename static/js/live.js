// The page's live mode: a fleet session (/v1/fleets) on the map shown, its robots doing
// every step's first action here, errands that keep coming, the errands finished per
// step from the session's event stream (/v1/fleets/{id}/events), and cells blocked with
// the mouse while it runs (an edit of the named map, taken in at the next step).
import { $, acting, api, canvas, errorText, say, state } from "./core.js";
import { cellAt, draw, mapContent, tool } from "./map.js";
import { largestFreeRegion } from "./fleet.js";

const AHEAD = [[1, 0], [0, 1], [-1, 0], [0, -1]];
const live = { fleet: null, robots: [], step: 0, timer: null, region: [], next: 0,
               perStep: [], finished: 0, waiting: 0, reader: null, mapName: null,
               pending: [] };

function liveRunning() { return live.fleet !== null; }

/** The robots as app.js draws them (a fleet without a plan: each at its start). */
function showLiveRobots() {
  state.fleet.robots = live.robots.map((r) => ({ id: r.id, start: { x: r.x, y: r.y },
                                                 goal: r.goal }));
  draw();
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
    out.push({ id: `e${live.next++}`, cells: [{ x: i % state.w, y: Math.floor(i / state.w) }] });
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
      live.perStep.push(ev.finished.length);
      live.finished = ev.counts.done;
      live.waiting = ev.counts.waiting;
      drawChart();
    }
  }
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
    res.robots.forEach((row, i) => {
      const r = live.robots[i], a = row.actions[0];
      if (a === "F") { r.x += AHEAD[r.h][0]; r.y += AHEAD[r.h][1]; }
      else if (a === "R") r.h = (r.h + 1) % 4;
      else if (a === "C") r.h = (r.h + 3) % 4;
    });
    for (const a of res.assigned) {
      const r = live.robots.find((x) => x.id === a.robot);
      if (r) r.goal = null;
    }
    live.step += 1;
    if (live.waiting < live.robots.length) {            // keep the pool full
      live.waiting += live.robots.length;
      await addErrands(live.robots.length);
    }
    $("live-status").textContent = `step ${live.step}: ${res.finished.length} errands done, ` +
      `map ${res.map_version}${res.late ? " (late)" : ""}`;
    showLiveRobots();
  } catch (e) {
    say(errorText(e), "error", "live-status");
    stopLive();
    return;
  }
  if (liveRunning()) live.timer = setTimeout(liveStep, Number($("live-ms").value) || 300);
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
    const cells = live.region.slice();
    for (let i = cells.length - 1; i > 0; i--) {
      const j = Math.floor(Math.random() * (i + 1));
      [cells[i], cells[j]] = [cells[j], cells[i]];
    }
    live.robots = cells.slice(0, n).map((k, i) => ({ id: `r${i + 1}`, x: k % state.w,
      y: Math.floor(k / state.w), h: 0, goal: null }));
    const made = await api("/v1/fleets", { method: "POST",
      headers: { "Content-Type": "application/json" },
      body: JSON.stringify({ map_id: live.mapName, model: "rotation",
        step_ms: Math.max(20, (Number($("live-ms").value) || 300) * 0.6),
        robots: live.robots.map((r) => ({ id: r.id, cell: { x: r.x, y: r.y }, heading: 0 })) }) });
    Object.assign(live, { fleet: made.fleet_id, step: 0, next: 0, perStep: [], finished: 0,
                          waiting: 2 * n });
    await addErrands(2 * n);
  } catch (e) {
    say(errorText(e), "error");
    live.fleet = null;
    return;
  }
  $("live-start").disabled = true;
  $("live-stop").disabled = false;
  canvas.dataset.live = live.fleet;
  say(`Live: ${n} robots on ${live.mapName}. Draw to block cells while they run.`, "ok");
  followEvents().catch(() => {});
  drawChart();
  liveStep();
}

function stopLive() {
  clearTimeout(live.timer);
  if (live.reader) live.reader.cancel().catch(() => {});
  if (live.fleet) api(`/v1/fleets/${live.fleet}`, { method: "DELETE" }).catch(() => {});
  Object.assign(live, { fleet: null, timer: null, reader: null, pending: [] });
  $("live-start").disabled = false;
  $("live-stop").disabled = true;
  delete canvas.dataset.live;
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
