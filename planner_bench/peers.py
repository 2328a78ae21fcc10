"""``planner bench peers``: our planners beside tcod's C A*, pyastar2d and python-pathfinding
on the MovingAI maps, same queries, same process; lengths checked against the oracle of
each planner's own movement rule."""
from __future__ import annotations

import json
import math
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from planner_core.errors import PlanningError
from planner_core.formats import load_map_file
from planner_core.metrics import path_length
from planner_core.planning import plan
from . import speed
from .memory import measure as measure_memory
from .queries import CUT, CUT_UNIT, NO_CUT, movingai_queries
from .report import machine, markdown_table, median, write

MAPS = ["den520d", "brc202d", "warehouse-20-40-10-2-2", "Berlin_1_256"]
TARGET_MAPS = MAPS  # design §5: optimal A* <= 0.5x tcod on these


class Ours:
    def __init__(self, algorithm: str, label: str | None = None, **options):
        self.algorithm, self.options = algorithm, options
        self.label = label or algorithm
        self.rule = CUT if options.get("corner_cutting") else NO_CUT

    def prepare(self, grid):
        self.grid = grid
        grid.prepare()             # as a stored map: search arrays, bitsets, JPS+ table

    def query(self, s, g):
        r = plan(self.grid, s, g, self.algorithm, **self.options)
        # any-angle paths are judged by their waypoints' length (never above the oracle)
        return r.grid_path, r.metrics.expanded_nodes


class Tcod:
    label, rule = "tcod.path.AStar (C)", CUT

    def prepare(self, grid):
        import tcod.path
        self.astar = tcod.path.AStar((~grid.blocked).astype(np.int8), diagonal=math.sqrt(2))

    def query(self, s, g):
        steps = self.astar.get_path(s[1], s[0], g[1], g[0])
        return [s] + [(j, i) for i, j in steps], None


class PyAstar2d:
    label, rule = "pyastar2d (C++)", CUT_UNIT

    def prepare(self, grid):
        self.weights = np.where(grid.blocked, np.inf, 1.0).astype(np.float32)

    def query(self, s, g):
        import pyastar2d
        p = pyastar2d.astar_path(self.weights, (s[1], s[0]), (g[1], g[0]), allow_diagonal=True)
        return [(int(c), int(r)) for r, c in p], None


class PythonPathfinding:
    label, rule = "python-pathfinding (pure Python)", NO_CUT
    max_queries = 3  # about a second or more per query on these maps

    def prepare(self, grid):
        from pathfinding.core.diagonal_movement import DiagonalMovement
        from pathfinding.core.grid import Grid as PFGrid
        from pathfinding.finder.a_star import AStarFinder
        self.grid = PFGrid(matrix=(~grid.blocked).astype(int).tolist())
        self.finder = AStarFinder(diagonal_movement=DiagonalMovement.only_when_no_obstacle)

    def query(self, s, g):
        self.grid.cleanup()
        path, runs = self.finder.find_path(self.grid.node(*s), self.grid.node(*g), self.grid)
        return [(n.x, n.y) if hasattr(n, "x") else tuple(n) for n in path], runs


def rule_length(path, rule: str) -> float:
    if rule == CUT_UNIT:
        return float(len(path) - 1)
    return path_length(path)


def planners():
    return [Ours("astar"), Ours("jps"), Ours("jps_plus"), Ours("dijkstra"), Ours("bidirectional_astar"),
            Ours("adaptive_astar"), Ours("theta_star"),
            Ours("astar", "astar (corner cutting)", corner_cutting=True),
            Tcod(), PyAstar2d(), PythonPathfinding()]


def run(out: Path, movingai: Path, queries: int | None, quick: bool) -> int:
    n = queries or (4 if quick else 60)
    repeats = 1 if quick else 3
    maps = MAPS[:2] if quick else MAPS
    results = {"machine": machine(), "queries_per_map": n, "repeats": repeats, "maps": {}}
    lines = [f"### Peers: {n} queries per map, median of {repeats} runs per query (ms)", ""]
    qs_lengths = {}
    for name in maps:
        qs = movingai_queries(movingai / f"{name}.map", n, seed=1)
        qs_lengths[name] = qs.optimal[NO_CUT]
        ps = planners()
        times = {p.label: [] for p in ps}
        rows = {}
        for p in ps:
            p.prepare(qs.grid)
            p.query(*qs.pairs[0])  # warm-up (compilation, caches)
            rows[p.label] = {"rule": p.rule, "expanded": [], "excess": [], "failed": 0}
        for qi, (s, g) in enumerate(tqdm(qs.pairs, desc=name, leave=False)):
            for p in ps:
                if qi >= getattr(p, "max_queries", n):
                    continue
                row = rows[p.label]
                ts = []
                for _ in range(repeats):
                    t0 = time.perf_counter()
                    try:
                        path, expanded = p.query(s, g)
                    except PlanningError:
                        path, expanded = None, None
                    ts.append((time.perf_counter() - t0) * 1000.0)
                times[p.label].append(median(ts))
                if not path or tuple(path[-1]) != tuple(g):
                    row["failed"] += 1
                    continue
                opt = qs.optimal[p.rule][qi]
                row["excess"].append(rule_length(path, p.rule) - opt)
                if expanded is not None:
                    row["expanded"].append(expanded)
        tcod_t = times[Tcod.label]
        table = []
        for p in ps:
            row, ts = rows[p.label], times[p.label]
            ratios = [a / b for a, b in zip(ts, tcod_t)]
            exc = np.array(row["excess"])
            row.update(
                queries=len(ts), median_ms=median(ts), mean_ms=float(np.mean(ts)),
                mean_expanded=float(np.mean(row["expanded"])) if row["expanded"] else None,
                optimal_lengths=int((np.abs(exc) < 1e-6).sum()),
                mean_excess_cells=float(exc.mean()) if len(exc) else None,
                median_ratio_vs_tcod=median(ratios), times_ms=ts)
            del row["expanded"], row["excess"]
            table.append([p.label, p.rule, row["queries"], row["median_ms"], row["mean_ms"],
                          row["mean_expanded"], f"{row['optimal_lengths']}/{row['queries']}",
                          row["mean_excess_cells"], row["median_ratio_vs_tcod"]])
        results["maps"][name] = {"width": qs.grid.width, "height": qs.grid.height,
                                 "rows": rows}
        lines += [f"#### {name} ({qs.grid.width}×{qs.grid.height})", "",
                  markdown_table(["planner", "movement rule (oracle)", "queries", "median ms",
                                  "mean ms", "mean expanded", "oracle-length paths",
                                  "mean excess (cells)", "median time ratio vs tcod"], table), ""]
    summary = []
    for name in maps:
        r = results["maps"][name]["rows"]
        a, t = r["astar"], r["theta_star"]
        opt_len = np.array(qs_lengths[name])
        shortening = -t["mean_excess_cells"] / float(opt_len.mean()) * 100.0
        summary.append([name, a["median_ratio_vs_tcod"], r["jps"]["median_ratio_vs_tcod"],
                        r["jps_plus"]["median_ratio_vs_tcod"],
                        r["astar (corner cutting)"]["median_ratio_vs_tcod"],
                        f"{a['optimal_lengths']}/{a['queries']}",
                        f"{r['jps']['optimal_lengths']}/{r['jps']['queries']}",
                        f"{r['jps_plus']['optimal_lengths']}/{r['jps_plus']['queries']}",
                        shortening])
        results["maps"][name]["theta_star_shortening_pct"] = shortening
    lines += ["#### Targets: optimal A* (no corner cutting) ≤ 0.5× tcod, JPS ≤ 0.1× tcod, "
              "JPS+ on a stored map ≤ 0.05× tcod (median of per-query time ratios)", "",
              markdown_table(["map", "astar / tcod", "jps / tcod", "jps_plus / tcod",
                              "astar (corner cutting) / tcod", "astar oracle-length",
                              "jps oracle-length", "jps_plus oracle-length",
                              "Theta* shorter than grid-optimal (%)"], summary)]
    size = 1024 if quick else 4096
    mem = [measure_memory(size, a) for a in ("dijkstra", "astar", "jps", "theta_star")]
    results["memory"] = mem
    lines += ["", f"#### Peak memory of one search, {size}×{size} random map (20% blocked), "
              "corner to corner (rise of peak RSS in a fresh process; target ≤ 32 B/cell)", "",
              markdown_table(["algorithm", "peak MB", "bytes per cell", "seconds", "expanded",
                              "length"],
                             [[m["algorithm"], m["peak_bytes"] / 2 ** 20, m["bytes_per_cell"],
                               m["seconds"], m["expanded_nodes"], m["length"]] for m in mem])]
    results["speed"], more = _speed(movingai, maps, quick)
    lines += more
    results["targets"] = _targets(results, maps)
    lines += ["", "#### Each target: met, or the measured gap", "",
              markdown_table(["target", "measured", "met", "gap (measured ÷ target)"],
                             [[t["target"], t["measured"], "yes" if t["met"] else "no",
                               t["gap"]] for t in results["targets"]])]
    write(out, "peers", results, "\n".join(lines))
    return 0


def _targets(results: dict, maps: list[str]) -> list[dict]:
    """The targets of design §5 and issue 14 against this run: the worst measured value
    of each, whether it is within the target, and by what factor it is not."""
    rows, sp = results["maps"], results["speed"]

    def worst(label: str) -> float:
        return max(rows[m]["rows"][label]["median_ratio_vs_tcod"] for m in maps)
    cold = [r["ratio"] for r in sp["cold_first_plan"]["rows"] if not r["options"]]
    found = [("optimal A* ≤ 0.5× tcod", worst("astar"), 0.5),
             ("JPS ≤ 0.1× tcod", worst("jps"), 0.1),
             ("JPS+ on a stored map ≤ 0.05× tcod", worst("jps_plus"), 0.05),
             ("fixed cost of a query ≤ 5 µs", median([sp["fixed_cost_us"][a] for a in
                                                     ("astar", "jps", "jps_plus")]), 5.0),
             ("Theta* with a robot radius ≤ 3× without", sp["theta_clearance"]["max_ratio"],
              3.0),
             ("first plan on a newly stored map ≤ 2× warm", max(cold), 2.0),
             ("cost matrix on all cores ≤ 0.6× one core", sp["cost_matrix"]["ratio"], 0.6)]
    return [{"target": name, "measured": value, "met": value <= limit + 1e-9,
             "gap": None if value <= limit + 1e-9 else value / limit}
            for name, value, limit in found]


def _speed(movingai: Path, maps: list[str], quick: bool) -> tuple[dict, list[str]]:
    """The figures of :mod:`.speed`, as results and markdown."""
    fixed = speed.fixed_cost(2000 if quick else 20000)
    index = {name: speed.index_cost(load_map_file(movingai / f"{name}.map")) for name in maps}
    big = speed.warehouse(2 if quick else 5)
    index["warehouse ×5"] = speed.index_cost(big)
    theta = speed.theta_clearance(big, 3 if quick else 20)
    cold = speed.cold_first_plan(big, 2 if quick else 5)
    matrix = speed.cost_matrix_cores(big, *((4, 10) if quick else (20, 50)))
    queue = speed.adaptive_queue(movingai, ["random-64-64-20"] if quick else
                                 ["maze-128-128-1", "den520d", "brc202d", "room-64-64-8",
                                  "warehouse-20-40-10-2-2"])
    lines = ["", "#### Fixed cost of a query: an empty 2×2 map, corner to corner (µs per "
             "plan(), median of 5 rounds)", "",
             markdown_table(["astar", "jps", "jps_plus", "dijkstra", "the compiled search alone"],
                            [[fixed["astar"], fixed["jps"], fixed["jps_plus"],
                              fixed["dijkstra"], fixed["kernel_only"]]]),
             "", "#### The JPS+ index: built once per stored map (16-bit jump distances, 8 "
             "directions)", "",
             markdown_table(["map", "cells", "build ms", "MB", "bytes per cell"],
                            [[k, int(v["bytes"] / v["bytes_per_cell"]), v["build_ms"],
                              v["bytes"] / 2 ** 20, v["bytes_per_cell"]]
                             for k, v in index.items()]),
             "", f"#### Theta* with robot_radius_m {speed.ROBOT_RADIUS_M} against Theta* "
             f"without, {theta['map']} warehouse at {speed.RESOLUTION} m "
             f"(target ≤ 3×; best of 3 per query)", "",
             markdown_table(["queries", "median ratio", "max ratio",
                             "median ms without", "median ms with"],
                            [[theta["queries"], theta["median_ratio"], theta["max_ratio"],
                              median([r["plain_ms"] for r in theta["rows"]]),
                              median([r["radius_ms"] for r in theta["rows"]])]]),
             "", f"#### First plan on a newly stored {cold['map']} map, fresh `planner serve` "
             f"(ready in {cold['ready_s']:.1f} s; PUT {cold['put_ms']:.0f} ms; target ≤ 2× warm)",
             "",
             markdown_table(["algorithm", "options", "first ms", "warm ms (median)", "ratio"],
                            [[r["algorithm"], json.dumps(r["options"]) if r["options"] else "",
                              r["first_ms"], r["warm_ms"], r["ratio"]] for r in cold["rows"]]),
             "", f"#### Cost matrix {matrix['sources']}×{matrix['targets']} on the "
             f"{matrix['map']} warehouse, {matrix['cores']} cores (target ≤ 0.6× one core)", "",
             markdown_table(["rows one after another (ms)", "rows on all cores (ms)", "ratio"],
                            [[matrix["serial_ms"], matrix["parallel_ms"], matrix["ratio"]]]),
             "", "#### Adaptive A*'s open list: binary heap against a 4-ary heap (40 queries "
             "per map, best of 3; \"same order\": equal expansions and lengths)", "",
             markdown_table(["map", "binary median ms", "4-ary median ms",
                             "4-ary ÷ binary (total)", "expanded (binary)", "expanded (4-ary)",
                             "same order"],
                            [[r["map"], r["binary_median_ms"], r["quaternary_median_ms"],
                              r["total_ratio"], r["binary_expanded"], r["quaternary_expanded"],
                              "yes" if r["same_order"] else "no"] for r in queue["rows"]])]
    return {"fixed_cost_us": fixed, "jps_plus_index": index, "theta_clearance": theta,
            "cold_first_plan": cold, "cost_matrix": matrix, "adaptive_queue": queue}, lines
