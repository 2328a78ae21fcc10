// The page's start: the catalogue into the controls, the first map, and the controls'
// wiring. The page's modules, by concern: core, map, plan, fleet, live, replay (no build
// step).
import { $, api, errorText, say, state } from "./core.js";
import { chooseMap, draw, newGrid, refreshMaps, saveVersion, uploadMap } from "./map.js";
import { describeAlgorithm, runCompare, runPlan, showMetrics } from "./plan.js";
import { clearFleet, describeFleetSolver, planFleet, randomFleet, showTime,
         startPlaying, stopPlaying } from "./fleet.js";
import "./live.js";
import "./replay.js";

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
