// The page's shared parts: the map's cell codes and colours, the page state, messages
// and the one call of the service (with the page's API key).

export const FREE = 0, BLOCKED = 1, UNKNOWN = 2;
export const COLOURS = { free: [255, 255, 255], blocked: [38, 38, 46], unknown: [176, 176, 188],
                  expanded: [205, 225, 250] };
export const PALETTE = ["#1457c8", "#c8328f", "#008c82", "#9a5a10", "#6e3cbe", "#be7800", "#3c783c",
                 "#787878"];
export const MESSAGES = {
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

export const $ = (id) => document.getElementById(id);
export const canvas = $("canvas");
export const ctx = canvas.getContext("2d");

/** A mouse event's point in the map's unzoomed canvas pixels (the view undone). */
export function canvasPoint(ev) {
  const r = canvas.getBoundingClientRect(), v = state.view;
  const px = (ev.clientX - r.left) * (canvas.width / r.width);
  const py = (ev.clientY - r.top) * (canvas.height / r.height);
  return { px: (px + v.x) / v.z, py: (py + v.y) / v.z };
}
export const state = {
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
  // the map's view: zoom (1: the whole map) and the offset of its top-left corner, in
  // canvas pixels; a pan in progress (shift-drag or the middle button)
  view: { z: 1, x: 0, y: 0 }, pan: null,
  // a recorded run is shown instead of the fleet (replay.js draws its robots)
  replay: false, bitmap: null,
  // the status line beside the controls of the action running now
  where: null,
};

// ---------------------------------------------------------------- messages
/** Show ``text`` above the canvas and beside the button of the action that caused it
 * (``where``: a status element id; default the current action's). */
export function say(text, kind = "", where = state.where) {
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
export function acting(where) { state.where = where; }

export function errorText(err) {
  if (!err) return "Unknown error.";
  const base = MESSAGES[err.code] || err.message || err.code;
  return err.code && MESSAGES[err.code] ? `${base} (${err.code})` : `${base}`;
}

/** A call of the service, with the page's API key (when one is entered) on every request. */
export async function api(path, options = {}) {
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

export const post = (path, b, headers = {}) => api(path, {
  method: "POST", headers: { "Content-Type": "application/json", ...headers }, body: b });
