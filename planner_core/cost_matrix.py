"""Cost matrices for dispatchers: path cost from every source to every target on one map,
one search per source (``search.multi_target``), so task allocation needs one call."""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from .errors import PlanningError
from .grid import Grid
from .options import parse_options, PlanOptions
from .planning import Point, check_point, clearance_cells, occupied_error
from .search import moves
from .search.multi_target import distances_to

_NO_LIMIT = np.iinfo(np.int64).max
#: options a cost matrix honours (it is always an optimal Dijkstra)
MATRIX_OPTIONS = ("connectivity", "corner_cutting", "allow_unknown", "unknown_cost",
                  "inflation_radius", "robot_radius_m", "max_expansions", "timeout_ms")


@dataclass
class CostMatrix:
    """``costs[i][j]``: optimal path cost (cells; × resolution = metres when the map has no
    cost layer) from ``sources[i]`` to ``targets[j]``, None where unreachable."""
    sources: list[Point]
    targets: list[Point]
    costs: list[list[float | None]]
    expanded_nodes: int
    planning_time_ms: float


def row(grid: Grid, sg, opts: PlanOptions, source: Point, targets: list[Point],
        deadline: float) -> tuple[list[float | None], int]:
    """One source's row of the matrix and the nodes it expanded."""
    limit = _NO_LIMIT if opts.max_expansions is None else opts.max_expansions
    status, expanded, dist = distances_to(
        sg, sg.index(*source), [sg.index(*t) for t in targets], n_dirs=opts.connectivity,
        corner_cutting=opts.corner_cutting, max_expansions=limit, deadline=deadline)
    if status != moves.FOUND:
        reason = "max_expansions" if status == moves.EXPANSION_LIMIT else "timeout_ms"
        raise PlanningError("TIMEOUT", f"planning budget spent ({reason})",
                            {"source": {"x": source[0], "y": source[1]}, "reason": reason,
                             "expanded_nodes": int(expanded)})
    return [None if math.isinf(d) else float(d) for d in dist], int(expanded)


def prepare(grid: Grid, sources: Sequence, targets: Sequence, options: dict[str, Any]):
    """Checked options, search grid and points for a matrix (errors name the index)."""
    unknown = sorted(set(options) - set(MATRIX_OPTIONS))
    if unknown:
        raise PlanningError("INVALID_REQUEST", f"a cost matrix cannot use {', '.join(unknown)}",
                            {"unsupported": unknown, "supported": list(MATRIX_OPTIONS)})
    opts = parse_options(options, PlanOptions())
    sg = grid.search_grid(opts.allow_unknown, opts.unknown_cost, clearance_cells(grid, opts))
    pts = {}
    for which, items in (("start", sources), ("goal", targets)):
        out = []
        for i, p in enumerate(items):
            try:
                c = check_point(grid, p, which)
                if sg.blocked[sg.index(*c)]:
                    raise occupied_error(grid, sg, c, which, opts.allow_unknown)
            except PlanningError as e:
                e.details["index"] = i
                e.details["list"] = "sources" if which == "start" else "targets"
                raise
            out.append(c)
        pts[which] = out
    return opts, sg, pts["start"], pts["goal"]


def cost_matrix(grid: Grid, sources: Sequence, targets: Sequence, **options) -> CostMatrix:
    """The full matrix, sequentially (the service runs rows in parallel)."""
    t0 = time.perf_counter()
    opts, sg, srcs, tgts = prepare(grid, sources, targets, options)
    deadline = 0.0 if opts.timeout_ms is None else t0 + opts.timeout_ms / 1000.0
    rows, total = [], 0
    for s in srcs:
        r, e = row(grid, sg, opts, s, tgts, deadline)
        rows.append(r)
        total += e
    return CostMatrix(srcs, tgts, rows, total, (time.perf_counter() - t0) * 1000.0)
