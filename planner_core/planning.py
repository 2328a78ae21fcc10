"""``plan()``: validate a query, run the catalogue's kernel, smooth, measure."""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .algorithms import ALGORITHMS, Algorithm
from .errors import PlanningError
from .clearance import MAX_RADIUS, clearance
from .grid import Grid, SearchGrid
from .metrics import Metrics, path_stats
from .options import PlanOptions, parse_options
from .search import moves
from .smoothing import redundant_point_deletion

Point = tuple[int, int]
_NO_LIMIT = np.iinfo(np.int64).max


@dataclass
class PlanResult:
    """A found path.

    ``path`` are the final waypoints ``(x, y)``; ``grid_path`` the cell-by-cell path before
    smoothing; ``optimal`` says whether the grid path is guaranteed minimum-length for the
    options used, ``suboptimality_bound`` the proven length ratio (None when unproven).
    """

    algorithm: str
    options: PlanOptions
    start: Point
    goal: Point
    path: list[Point]
    grid_path: list[Point]
    metrics: Metrics
    optimal: bool
    suboptimality_bound: float | None
    #: bool ``[row, col]`` mask of the cells the search closed, when asked for
    expanded_mask: np.ndarray | None = field(repr=False, default=None)
    #: the goal asked for, when goal_tolerance replaced it by ``goal``
    requested_goal: Point | None = None


def get_algorithm(algorithm: str) -> Algorithm:
    spec = ALGORITHMS.get(algorithm) if isinstance(algorithm, str) else None
    if spec is None:
        raise PlanningError("INVALID_PLANNER", f"unknown algorithm {algorithm!r}",
                            {"algorithm": str(algorithm)[:100], "available": list(ALGORITHMS)})
    return spec


def resolve_options(spec: Algorithm, options: dict[str, Any]) -> PlanOptions:
    """The algorithm's preset overridden by ``options``, checked against what it can honour."""
    for name, value in spec.fixed.items():
        if name in options and options[name] != value:
            raise PlanningError(
                "INVALID_REQUEST", f"{spec.id} cannot use {name}={options[name]!r}",
                {"option": name, "value": options[name], "algorithm": spec.id,
                 "required": value})
    opts = parse_options(options, spec.base_options())
    if spec.needs_admissible and opts.heuristic_ratio() > 1.0:
        raise PlanningError(
            "INVALID_REQUEST",
            f"{spec.id} is optimal only with an admissible heuristic; "
            f"{opts.heuristic_name} overestimates on a {opts.connectivity}-connected grid",
            {"option": "heuristic", "value": opts.heuristic_name, "algorithm": spec.id})
    return opts


def check_point(grid: Grid, point: Any, which: str) -> Point:
    """``point`` as an ``(x, y)`` cell inside the map, or the error that says what is
    wrong with it."""
    try:
        x, y = point
    except (TypeError, ValueError):
        raise PlanningError("INVALID_REQUEST", f"{which} must be a pair (x, y)",
                            {which: repr(point)[:100]}) from None
    if type(x) is int and type(y) is int and grid.contains(x, y):
        return x, y
    for v in (x, y):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer, float)) or (
                isinstance(v, float) and (not math.isfinite(v) or v != int(v))):
            raise PlanningError("INVALID_REQUEST", f"{which} coordinates must be whole numbers",
                                {which: [repr(x)[:40], repr(y)[:40]]})
    x, y = int(x), int(y)
    if not grid.contains(x, y):
        raise PlanningError(f"{which.upper()}_OUTSIDE_MAP", f"{which} ({x}, {y}) is outside "
                            f"the {grid.width}x{grid.height} map",
                            {which: {"x": x, "y": y}, "width": grid.width, "height": grid.height})
    return x, y


def occupied_error(grid: Grid, sg: SearchGrid, p: Point, which: str,
                   allow_unknown: bool) -> PlanningError:
    """START_/GOAL_OCCUPIED for a cell the search may not enter, saying why."""
    x, y = p
    details: dict[str, Any] = {which: {"x": x, "y": y}}
    if grid.impassable(allow_unknown)[y, x]:
        unknown = grid.unknown is not None and grid.unknown[y, x] and not grid.blocked[y, x]
        reason = "unknown space" if unknown else "an obstacle"
        return PlanningError(f"{which.upper()}_OCCUPIED", f"{which} ({x}, {y}) is inside "
                             f"{reason}", details)
    details.update(clearance=clearance(grid.impassable(allow_unknown), x, y, sg.radius),
                   inflation_radius=sg.radius)
    return PlanningError(f"{which.upper()}_OCCUPIED", f"{which} ({x}, {y}) is closer than the "
                         f"robot clearance ({sg.radius:g} cells) to an obstacle", details)


def substitute_goal(sg: SearchGrid, start: Point, goal: Point, o: PlanOptions) -> Point | None:
    """The nearest free cell within ``o.goal_tolerance`` of ``goal`` that a path from
    ``start`` reaches (ties: smallest y, then x), or None."""
    labels = sg.components(o.connectivity, o.corner_cutting)
    want = labels[sg.index(*start)]
    r = int(math.floor(o.goal_tolerance))
    gx, gy = goal
    ys, xs = np.mgrid[max(0, gy - r):min(sg.height, gy + r + 1),
                      max(0, gx - r):min(sg.width, gx + r + 1)]
    xs, ys = xs.ravel(), ys.ravel()
    d = np.hypot(xs - gx, ys - gy)
    ok = (d <= o.goal_tolerance) & (labels[(ys + 1) * sg.stride + xs + 1] == want)
    if not ok.any():
        return None
    i = np.lexsort((xs[ok], ys[ok], d[ok]))[0]
    return int(xs[ok][i]), int(ys[ok][i])


def clearance_cells(grid: Grid, o: PlanOptions) -> float:
    """The robot clearance in cells, from ``inflation_radius`` or ``robot_radius_m``."""
    if o.robot_radius_m is None:
        return o.inflation_radius
    if grid.resolution is None:
        raise PlanningError("INVALID_REQUEST", "robot_radius_m needs a map with a resolution",
                            {"option": "robot_radius_m"})
    cells = o.robot_radius_m / grid.resolution
    if cells > MAX_RADIUS:
        raise PlanningError("INVALID_REQUEST", f"robot_radius_m is {cells:g} cells on this map; "
                            f"at most {MAX_RADIUS:g} cells", {"option": "robot_radius_m",
                                                              "value": o.robot_radius_m})
    return cells


def _xy(sg: SearchGrid, flat: np.ndarray) -> np.ndarray:
    """``(n, 2)`` cell coordinates of padded flat indices."""
    return moves.cells_of(flat, sg.stride)


def _points(xy: np.ndarray) -> list[Point]:
    return list(zip(xy[:, 0].tolist(), xy[:, 1].tolist()))


def _unpad(sg: SearchGrid, mask: np.ndarray) -> np.ndarray:
    return mask.reshape(sg.height + 2, sg.width + 2)[1:-1, 1:-1]


def plan(grid: Grid, start: Point, goal: Point, algorithm: str = "adaptive_astar", *,
         record_expanded: bool = False, **options: Any) -> PlanResult:
    """Plan a path on ``grid`` from ``start`` to ``goal`` (cells ``(x, y)``).

    ``options`` are those of :class:`planner_core.options.PlanOptions`; with
    ``record_expanded`` the result carries the mask of expanded cells (for overlays).
    Raises :class:`PlanningError` (with ``.code`` and ``.details``) when no path can be
    given.
    """
    t0 = time.perf_counter()
    spec = get_algorithm(algorithm)
    opts = resolve_options(spec, options)
    start = check_point(grid, start, "start")
    requested = goal = check_point(grid, goal, "goal")
    sg = grid.search_grid(opts.allow_unknown, opts.unknown_cost, clearance_cells(grid, opts))
    spec.check(opts, sg.cost.size == 0)
    if sg.blocked[sg.index(*start)]:
        raise occupied_error(grid, sg, start, "start", opts.allow_unknown)
    if opts.goal_tolerance > 0:
        labels = sg.components(opts.connectivity, opts.corner_cutting)
        if sg.blocked[sg.index(*goal)] or labels[sg.index(*goal)] != labels[sg.index(*start)]:
            goal = substitute_goal(sg, start, goal, opts) or goal
    if sg.blocked[sg.index(*goal)]:
        raise occupied_error(grid, sg, goal, "goal", opts.allow_unknown)
    deadline = 0.0 if opts.timeout_ms is None else t0 + opts.timeout_ms / 1000.0
    limit = _NO_LIMIT if opts.max_expansions is None else opts.max_expansions
    s, g = sg.index(*start), sg.index(*goal)
    if s == g:
        status, expanded, flat, closed = moves.FOUND, 0, np.array([s], np.int64), None
    else:
        status, expanded, flat, closed = spec.run(sg, s, g, opts, limit, deadline,
                                                  record_expanded)
    if status != moves.FOUND:
        elapsed = (time.perf_counter() - t0) * 1000.0
        details = {"expanded_nodes": int(expanded), "planning_time_ms": round(elapsed, 3),
                   "algorithm": spec.id}
        if status == moves.NO_PATH:
            raise PlanningError("NO_VALID_PATH", f"no path from {start} to {goal}", details)
        reason = "max_expansions" if status == moves.EXPANSION_LIMIT else "timeout_ms"
        details.update(reason=reason, max_expansions=opts.max_expansions,
                       timeout_ms=opts.timeout_ms)
        raise PlanningError("TIMEOUT", f"planning budget spent ({reason})", details)
    final = flat
    if opts.smoothing == "redundant_point_deletion":
        final = redundant_point_deletion(sg, flat, opts.corner_cutting)
    grid_xy = _xy(sg, flat)
    final_xy = grid_xy if final is flat else _xy(sg, final)
    length, turns = path_stats(final_xy)
    grid_length = length if final is flat else path_stats(grid_xy)[0]
    grid_path = _points(grid_xy)
    path = grid_path if final is flat else _points(final_xy)
    elapsed = (time.perf_counter() - t0) * 1000.0
    metrics = Metrics(
        planning_time_ms=elapsed, length=length, grid_path_length=grid_length,
        expanded_nodes=int(expanded), waypoints=len(path), turns_ge_45=turns,
        length_m=None if grid.resolution is None else length * grid.resolution)
    mask = None
    if record_expanded:
        mask = np.zeros(grid.shape, bool) if closed is None else _unpad(sg, closed).copy()
    optimal, bound = spec.promise(opts)
    return PlanResult(spec.id, opts, start, goal, path, grid_path, metrics, optimal, bound,
                      mask, None if goal == requested else requested)
