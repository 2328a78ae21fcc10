"""The paper reproduction's measurements: the rows compared (the paper's, the ablation and
the fair extra rows), the bundled maps of its kinds, seeded start-goal pairs, and timed
plans (median of repeated runs)."""
from __future__ import annotations


import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from planner_core.errors import PlanningError
from planner_core.formats.image import decode_image
from planner_core.grid import Grid
from planner_core.planning import plan
from .report import median

MAPS_DIR = Path(__file__).resolve().parents[1] / "maps"

#: the paper's headline claims for adaptive A* against traditional A* (abstract)
PAPER_CLAIMS = {"time_reduction_pct": 69.0, "length_reduction_m": 2.66,
                "turn_reduction_pct": 38.1}
NOT_REPRODUCIBLE = "not reproducible (reference not given)"


@dataclass(frozen=True)
class Row:
    """One algorithm row: a catalogue id with explicit options."""
    label: str
    algorithm: str
    options: dict = field(default_factory=dict)

    def key(self) -> str:
        return self.label


BASELINE = Row("A* (Euclidean, paper's baseline)", "astar", {"heuristic": "euclidean"})
ABLATION = [
    BASELINE,
    Row("+ adaptive estimation function", "astar",
        {"heuristic": "euclidean", "weight": "adaptive"}),
    Row("+ distance model", "astar", {"heuristic": "mean_euclid_manhattan"}),
    Row("+ redundant point deletion", "astar",
        {"heuristic": "euclidean", "smoothing": "redundant_point_deletion"}),
    Row("adaptive A* (all three)", "adaptive_astar", {}),
]
PAPER_ROWS = [BASELINE, Row("Dijkstra", "dijkstra"),
              Row("Bidirectional A* (optimal stopping rule)", "bidirectional_astar"),
              Row("Adaptive A* (the paper)", "adaptive_astar")]
FAIR_ROWS = [Row("A* (Euclidean) + redundant point deletion", "astar",
                 {"heuristic": "euclidean", "smoothing": "redundant_point_deletion"}),
             Row("A* (octile)", "astar"), Row("Weighted A* (w = 1.5)", "weighted_astar"),
             Row("JPS", "jps"), Row("Theta*", "theta_star")]
COMPARISON = PAPER_ROWS + FAIR_ROWS
PHANTOMS = ["Chen et al. [29]", "Zhang et al. [31]"]
METRICS = ("time_ms", "length", "grid_path_length", "expanded_nodes", "turns_ge_45",
           "waypoints")


@dataclass
class PaperMap:
    id: str
    name: str
    grid: Grid
    start: tuple[int, int]
    goal: tuple[int, int]


def bundled_maps(maps_dir: Path = MAPS_DIR) -> dict[str, PaperMap]:
    out = {}
    for meta_path in sorted(maps_dir.glob("*.json")):
        meta = json.loads(meta_path.read_text())
        grid = decode_image((maps_dir / meta["image"]).read_bytes(),
                            resolution=meta.get("resolution"))
        out[meta["id"]] = PaperMap(meta["id"], meta["name"], grid,
                                   (meta["start"]["x"], meta["start"]["y"]),
                                   (meta["goal"]["x"], meta["goal"]["y"]))
    return out


def measure(grid: Grid, start, goal, row: Row, repeats: int) -> dict[str, Any]:
    """One row on one query: metrics of the path, time as the median of ``repeats`` runs
    after one warm-up run."""
    try:
        res = plan(grid, start, goal, row.algorithm, **row.options)
    except PlanningError as e:
        return {"status": e.code}
    times = [res.metrics.planning_time_ms]
    for _ in range(repeats - 1):
        times.append(plan(grid, start, goal, row.algorithm, **row.options).metrics.planning_time_ms)
    m = res.metrics
    return {"status": "ok", "time_ms": median(times), "length": m.length,
            "grid_path_length": m.grid_path_length, "expanded_nodes": m.expanded_nodes,
            "turns_ge_45": m.turns_ge_45, "waypoints": m.waypoints}


def random_pairs(grid: Grid, n: int, seed: int) -> list[tuple[tuple[int, int], tuple[int, int]]]:
    """``n`` seeded start-goal pairs of free cells joined by a path (any algorithm here)."""
    sg = grid.search_grid()
    labels = sg.components(8, False)
    rng = np.random.default_rng(seed)
    ys, xs = np.nonzero(~grid.blocked)
    pairs = []
    while len(pairs) < n:
        i, j = rng.integers(len(xs), size=2)
        a, b = (int(xs[i]), int(ys[i])), (int(xs[j]), int(ys[j]))
        if a != b and labels[sg.index(*a)] == labels[sg.index(*b)]:
            pairs.append((a, b))
    return pairs


def nearest_free(grid: Grid, p: tuple[int, int], other: tuple[int, int]) -> tuple[int, int]:
    """``p`` if it is free, else the nearest free cell (Euclidean; ties: smallest y, then x)
    that a path joins to ``other`` when ``other`` is free."""
    x, y = min(max(p[0], 0), grid.width - 1), min(max(p[1], 0), grid.height - 1)
    if not grid.blocked[y, x]:
        return x, y
    free = ~grid.blocked
    if not grid.blocked[other[1], other[0]]:
        sg = grid.search_grid()
        labels = sg.components(8, False)
        inner = labels.reshape(sg.height + 2, sg.width + 2)[1:-1, 1:-1]
        free &= inner == labels[sg.index(*other)]
    ys, xs = np.nonzero(free)
    i = np.lexsort((xs, ys, (xs - x) ** 2 + (ys - y) ** 2))[0]
    return int(xs[i]), int(ys[i])


class Runner:
    def __init__(self, repeats: int):
        self.repeats = repeats
        self.rows: list[dict] = []
        #: (map, pair name, row label) -> measurement, for the paper's figures
        self.measured: dict[tuple[str, str, str], dict] = {}

    def table(self, table: str, pm_name: str, grid: Grid, pairs, rows: list[Row],
              progress: str, names: list[str] | None = None) -> dict[str, list[dict]]:
        """Measure ``rows`` on every pair; returns label -> per-pair results. With
        ``names`` (one per pair), the paper's figures can look the measurements up."""
        out: dict[str, list[dict]] = {r.label: [] for r in rows}
        for k, (s, g) in enumerate(tqdm(pairs, desc=progress, leave=False)):
            for r in rows:
                key = (pm_name, names[k], r.label) if names else None
                m = self.measured.get(key) if key else None
                if m is None:
                    m = measure(grid, s, g, r, self.repeats)
                if key:
                    self.measured[key] = m
                out[r.label].append(m)
                rec = {"table": table, "map": pm_name, "start": list(s), "goal": list(g),
                       "label": r.label, "algorithm": r.algorithm, "options": r.options,
                       **m}
                self.rows.append(rec)
        return out
