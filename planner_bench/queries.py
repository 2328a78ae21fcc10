"""Seeded query sets on MovingAI maps, with oracle lengths for each movement rule."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.sparse.csgraph import dijkstra

from planner_core.formats import load_map_file
from planner_core.grid import Grid
from .oracle import graph

#: movement rule name -> (connectivity, corner_cutting, diagonal step cost)
RULES = {
    "8-conn, no corner cutting, diagonal √2": (8, False, math.sqrt(2)),
    "8-conn, corner cutting, diagonal √2": (8, True, math.sqrt(2)),
    "8-conn, corner cutting, diagonal 1": (8, True, 1.0),
}
NO_CUT, CUT, CUT_UNIT = RULES


@dataclass
class QuerySet:
    name: str
    grid: Grid
    pairs: list[tuple[tuple[int, int], tuple[int, int]]]
    #: rule -> oracle length of each pair
    optimal: dict[str, list[float]] = field(default_factory=dict)


def movingai_queries(path: Path, n: int, seed: int = 0, starts: int = 4) -> QuerySet:
    """``n`` start-goal pairs, connected under the strictest rule, from ``starts`` starts."""
    grid = load_map_file(path)
    h, w = grid.shape
    rng = np.random.default_rng(seed)
    graphs = {r: graph(grid.blocked, c, cc, diagonal=d) for r, (c, cc, d) in RULES.items()}
    free = np.flatnonzero(~grid.blocked.ravel())
    qs = QuerySet(path.stem, grid, [], {r: [] for r in RULES})
    per_start = math.ceil(n / starts)
    while len(qs.pairs) < n:
        s = int(rng.choice(free))
        dist = {r: dijkstra(g, indices=s) for r, g in graphs.items()}
        reach = np.flatnonzero(np.isfinite(dist[NO_CUT]))
        reach = reach[dist[NO_CUT][reach] > 0]
        if len(reach) < per_start:
            continue
        for t in rng.choice(reach, size=min(per_start, n - len(qs.pairs)), replace=False):
            qs.pairs.append(((s % w, s // w), (int(t) % w, int(t) // w)))
            for r in RULES:
                qs.optimal[r].append(float(dist[r][t]))
    return qs
