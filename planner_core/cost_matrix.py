"""Cost matrices for dispatchers: the optimal path cost from every source to every target on
one map, one search per source (:func:`planner_core.search.kernel.distances_to`), the rows in
parallel (the kernels release the GIL), so task allocation needs one call.

A matrix is tolerant: a source or target that is outside the map or in an obstacle (or
inside the robot clearance) gets an error of its own, and the cells it takes part in are
``None`` with a reason (``"source_outside"``, ``"source_occupied"``, ``"target_outside"``,
``"target_occupied"``, ``"unreachable"``). Only a malformed request, or a spent budget,
fails the whole matrix.
"""
from __future__ import annotations

import math
import os
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any, Callable, Sequence

from . import budget, compiled
from .budget import Deadline
from .errors import InvalidRequest, PlanningError
from .grid import Grid
from .search_grid import SearchGrid
from .options import PlanOptions, parse_options
from .planning import Point, check_point, occupied_error, search_grid
from .search import moves
from .search.kernel import distances_to

#: options a cost matrix honours (it is always an optimal Dijkstra)
MATRIX_OPTIONS = ("connectivity", "corner_cutting", "allow_unknown", "unknown_cost",
                  "inflation_radius", "robot_radius_m", "max_expansions", "timeout_ms")
#: ``map_rows(row, sources)``: runs ``row`` over ``sources``, possibly in parallel, and
#: returns the results in order
RowMapper = Callable[[Callable[[int], Any], Sequence[int]], list]


@dataclass
class CostMatrix:
    """``costs[i][j]``: optimal path cost (cells; × resolution = metres when the map has no
    cost layer) from ``sources[i]`` to ``targets[j]``, or None with ``reasons[i][j]``
    saying why. ``source_errors[i]`` / ``target_errors[j]`` are the error of a point that
    cannot take part (None for the others); ``sources`` / ``targets`` hold the points as
    given, None where they were not cells."""
    sources: list[Point | None]
    targets: list[Point | None]
    costs: list[list[float | None]]
    reasons: list[list[str | None]]
    source_errors: list[PlanningError | None]
    target_errors: list[PlanningError | None]
    expanded_nodes: int
    planning_time_ms: float


def _check(grid: Grid, sg: SearchGrid, opts: PlanOptions, items: Sequence, which: str,
           name: str) -> tuple[list[Point | None], list[PlanningError | None]]:
    """The points as cells and, per point, the error that keeps it out (or None)."""
    cells: list[Point | None] = []
    errors: list[PlanningError | None] = []
    for i, p in enumerate(items):
        try:
            c = check_point(grid, p, which)
            cells.append(c)
            if sg.blocked[sg.index(*c)]:
                raise occupied_error(grid, sg, c, which, opts.allow_unknown)
            errors.append(None)
        except InvalidRequest as e:           # not a point at all: the request is malformed
            e.details.update(index=i, list=name)
            raise
        except PlanningError as e:
            if len(cells) == i:
                cells.append(None)
            e.details.update(index=i, list=name)
            errors.append(e)
    return cells, errors


def _reason(error: PlanningError, side: str) -> str:
    return f"{side}_outside" if error.code.endswith("OUTSIDE_MAP") else f"{side}_occupied"


def _threads(row: Callable[[int], Any], items: Sequence[int]) -> list:
    with ThreadPoolExecutor(max_workers=max(1, min(len(items), os.cpu_count() or 1))) as pool:
        return list(pool.map(row, items))


def cost_matrix(grid: Grid, sources: Sequence, targets: Sequence, *,
                map_rows: RowMapper | None = None, deadline: Deadline | None = None,
                **options: Any) -> CostMatrix:
    """The matrix from every source to every target (cells ``(x, y)``).

    ``options`` are a subset of the planning options (:data:`MATRIX_OPTIONS`);
    ``timeout_ms`` (or ``deadline``, whichever comes first) bounds the whole matrix. Rows
    run on a thread per core, or through
    ``map_rows`` (a service passes its own scheduler). Raises TIMEOUT when the budget is
    spent and INVALID_REQUEST for a malformed request. Compiling the kernels (once per
    process) comes before the budget starts.
    """
    compiled.ensure("grid")
    t0 = time.perf_counter()
    unsupported = sorted(set(options) - set(MATRIX_OPTIONS))
    if unsupported:
        raise InvalidRequest(f"a cost matrix cannot use {', '.join(unsupported)}",
                             {"unsupported": unsupported, "supported": list(MATRIX_OPTIONS)})
    opts = parse_options(options, PlanOptions())
    end = budget.kernel_deadline(deadline, opts.timeout_ms, t0)
    sg = search_grid(grid, opts, end)
    srcs, src_err = _check(grid, sg, opts, sources, "start", "sources")
    tgts, tgt_err = _check(grid, sg, opts, targets, "goal", "targets")
    ok_targets = [j for j, e in enumerate(tgt_err) if e is None]
    flat_targets = [sg.index(*tgts[j]) for j in ok_targets]
    limit = budget.expansion_limit(opts.max_expansions)

    def row(i: int) -> tuple[list, list, int]:
        if src_err[i] is not None:
            why = _reason(src_err[i], "source")
            return [None] * len(tgts), [why] * len(tgts), 0
        costs: list[float | None] = [None] * len(tgts)
        reasons: list[str | None] = [_reason(e, "target") if e else None for e in tgt_err]
        if not flat_targets:
            return costs, reasons, 0
        status, expanded, dist = distances_to(
            sg, sg.index(*srcs[i]), flat_targets, connectivity=opts.connectivity,
            corner_cutting=opts.corner_cutting, max_expansions=limit, deadline=end)
        if status != moves.FOUND:
            raise budget.spent(status, {"source": {"x": srcs[i][0], "y": srcs[i][1]},
                                        "index": i, "expanded_nodes": int(expanded)})
        for j, d in zip(ok_targets, dist.tolist()):
            if math.isinf(d):
                reasons[j] = "unreachable"
            else:
                costs[j] = d
        return costs, reasons, int(expanded)

    rows = (map_rows or _threads)(row, range(len(srcs)))
    return CostMatrix(srcs, tgts, [r[0] for r in rows], [r[1] for r in rows], src_err,
                      tgt_err, sum(r[2] for r in rows), (time.perf_counter() - t0) * 1000.0)
