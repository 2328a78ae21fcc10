// Planning: one algorithm, or several side by side, with the page's options; the
// metrics table and the downloads.
import { $, acting, canvas, errorText, PALETTE, post, say, state } from "./core.js";
import { decodeMask, draw, mapPayload, showVersion } from "./map.js";
import { clearFleet } from "./fleet.js";

/** The metrics table's columns: metric, heading, decimals. */
const COLUMNS = [
  ["planning_time_ms", "time (ms)", 3], ["length", "length (cells)", 2],
  ["grid_path_length", "grid length", 2], ["expanded_nodes", "expanded", 0],
  ["turns_ge_45", "turns ≥45°", 0], ["waypoints", "waypoints", 0],
];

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


export async function runPlan() {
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
    failed(errorText(e));
  }
  settled();
}

export async function runCompare() {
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
    failed(errorText(e));
  }
  settled();
}


export function showMetrics(rows) {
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

/** An action failed: no metrics, and why in words. */
export function failed(text) {
  showMetrics([]);
  say(text, "error");
}

/** An action ended (answered or failed): the downloads and the canvas brought up to date. */
export function settled() {
  enableDownloads();
  draw();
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

export function describeAlgorithm() {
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
