"""``plan()``: validate a query, run the catalogue's kernel, smooth, measure."""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from functools import cached_property, lru_cache
from typing import Any

import numpy as np

from . import budget, compiled, numbers
from .budget import Deadline
from .algorithms import ALGORITHMS, Algorithm
from .clearance import MAX_RADIUS, clearance
from .errors import (GoalOccupied, GoalOutsideMap, InvalidPlanner, InvalidRequest,
                     NoValidPath, PlanningError, StartOccupied, StartOutsideMap)
from .grid import Grid
from .search_grid import SearchGrid
from .metrics import Metrics, path_stats
from .options import PlanOptions, parse_options
from .search import moves
from .smoothing import redundant_point_deletion

Point = tuple[int, int]


@dataclass
class PlanResult:
    """A found path.

    ``path_xy`` are the final waypoints and ``grid_path_xy`` the cell-by-cell path before
    smoothing, as ``(n, 2)`` int arrays of ``(x, y)``; ``path`` and ``grid_path`` are the
    same as lists of tuples. ``optimal`` says whether the grid path is guaranteed
    minimum-length for the options used, ``suboptimality_bound`` the proven length ratio
    (None when unproven).
    """

    algorithm: str
    options: PlanOptions
    start: Point
    goal: Point
    path_xy: np.ndarray
    grid_path_xy: np.ndarray
    metrics: Metrics
    optimal: bool
    suboptimality_bound: float | None
    #: bool ``[row, col]`` mask of the cells the search expanded, when asked for
    expanded_mask: np.ndarray | None = field(repr=False, default=None)
    #: the goal asked for, when goal_tolerance replaced it by ``goal``
    requested_goal: Point | None = None
    #: the start asked for, when start_tolerance replaced it by ``start``
    requested_start: Point | None = None

    @cached_property
    def path(self) -> list[Point]:
        return _points(self.path_xy)

    @cached_property
    def grid_path(self) -> list[Point]:
        return _points(self.grid_path_xy) if self.smoothed else self.path

    @property
    def smoothed(self) -> bool:
        """True when the final path differs from the grid path (smoothing, any-angle)."""
        return self.path_xy is not self.grid_path_xy


def _points(xy: np.ndarray) -> list[Point]:
    return list(zip(xy[:, 0].tolist(), xy[:, 1].tolist()))


def get_algorithm(algorithm: str | Algorithm) -> Algorithm:
    """The catalogue entry of an algorithm id (an entry is its own); INVALID_PLANNER for
    an unknown one."""
    spec = ALGORITHMS.get(algorithm) if isinstance(algorithm, str) else \
        algorithm if isinstance(algorithm, Algorithm) else None
    if spec is None:
        raise InvalidPlanner(f"unknown algorithm {str(algorithm)[:100]!r}; choose one of "
                             f"{', '.join(ALGORITHMS)}",
                             {"algorithm": str(algorithm)[:100], "available": list(ALGORITHMS)})
    return spec


def resolve_options(spec: Algorithm, options: dict[str, Any]) -> PlanOptions:
    """The algorithm's preset overridden by ``options``, checked against what it can honour
    (cached per algorithm and options: PlanOptions are immutable, and a fleet asks the
    same few option sets again and again)."""
    if not options:
        return spec.base_options()
    try:
        # the key holds each value's type too: True == 1, but only one is a valid weight
        key = tuple(sorted((k, type(v), v) for k, v in options.items()))
        return _resolved(spec.id, key)
    except TypeError:            # an unhashable value (a list, ...): parse says what is wrong
        return _resolve(spec, options)


@lru_cache(maxsize=1024)
def _resolved(algorithm: str, key: tuple) -> PlanOptions:
    return _resolve(ALGORITHMS[algorithm], {k: v for k, _, v in key})


def _resolve(spec: Algorithm, options: dict[str, Any]) -> PlanOptions:
    opts = parse_options(options, spec.base_options())
    for name, value in spec.fixed.items():
        if name in options and getattr(opts, name) != value:
            raise InvalidRequest(
                f"{spec.id} cannot use {name}={options[name]!r}",
                {"option": name, "value": options[name], "algorithm": spec.id,
                 "required": value})
    if spec.needs_admissible and opts.heuristic_ratio() > 1.0:
        raise InvalidRequest(
            f"{spec.id} is optimal only with an admissible heuristic; "
            f"{opts.heuristic_name} overestimates on a {opts.connectivity}-connected grid",
            {"option": "heuristic", "value": opts.heuristic_name, "algorithm": spec.id})
    return opts


def check_point(grid: Grid, point: Any, which: str) -> Point:
    """``point`` as an ``(x, y)`` cell inside the map, or the error that says what is
    wrong with it (``which`` is "start" or "goal")."""
    try:
        x, y = point
    except (TypeError, ValueError):
        raise InvalidRequest(f"{which} must be a pair (x, y)",
                             {which: repr(point)[:100]}) from None
    if type(x) is int and type(y) is int and grid.contains(x, y):
        return x, y

    def refuse(field: str, value, reason: str) -> InvalidRequest:
        return InvalidRequest(f"{which} coordinates must be whole numbers ({field} {reason})",
                              {which: [numbers.shown(x), numbers.shown(y)], "reason": reason})
    x, y = (numbers.number(v, f"{which}.{k}", integer=True, refuse=refuse)
            for v, k in ((x, "x"), (y, "y")))
    if not grid.contains(x, y):
        outside = StartOutsideMap if which == "start" else GoalOutsideMap
        raise outside(f"{which} ({x}, {y}) is outside the {grid.width}x{grid.height} map",
                      {which: {"x": x, "y": y}, "width": grid.width, "height": grid.height})
    return x, y


def occupied_error(grid: Grid, sg: SearchGrid, p: Point, which: str,
                   allow_unknown: bool) -> PlanningError:
    """START_OCCUPIED or GOAL_OCCUPIED for a cell the search may not enter, saying why,
    and the nearest cell it may enter with the option that would use it (``details``:
    ``nearest_free``, ``distance`` in cells, ``use``)."""
    x, y = p
    occupied = StartOccupied if which == "start" else GoalOccupied
    details: dict[str, Any] = {which: {"x": x, "y": y}}
    inside = bool(grid.impassable(allow_unknown)[y, x])
    near = nearest_free(sg, p)
    hint = ""
    if near is not None:
        (nx, ny), d = near
        # a start inside an obstacle is no tolerance's to move (the robot is not there)
        use = {f"{which}_tolerance": math.ceil(d * 100) / 100} \
            if which == "goal" or not inside else {which: {"x": nx, "y": ny}}
        details.update(nearest_free={"x": nx, "y": ny}, distance=round(d, 3), use=use)
        option = next(iter(use))
        hint = (f"; the nearest free cell is ({nx}, {ny}), {d:.2f} cells away: "
                + (f"{option}: {use[option]} plans from it" if option.endswith("tolerance")
                   else f"send it as the {which}"))
    if inside:
        unknown = grid.unknown is not None and grid.unknown[y, x] and not grid.blocked[y, x]
        reason = "unknown space" if unknown else "an obstacle"
        return occupied(f"{which} ({x}, {y}) is inside {reason}{hint}", details)
    details.update(clearance=clearance(grid.impassable(allow_unknown), x, y, sg.radius),
                   inflation_radius=sg.radius)
    return occupied(f"{which} ({x}, {y}) is closer than the robot clearance "
                    f"({sg.radius:g} cells) to an obstacle{hint}", details)


def nearest_free(sg: SearchGrid, p: Point) -> tuple[Point, float] | None:
    """The nearest cell to ``p`` the search may enter and its distance (cells; ties:
    smallest y, then x), in windows growing fourfold; None on a map with none."""
    x, y = p
    r = 8
    while True:
        x0, x1 = max(0, x - r), min(sg.width, x + r + 1)
        y0, y1 = max(0, y - r), min(sg.height, y + r + 1)
        ys, xs = np.mgrid[y0:y1, x0:x1]
        xs, ys = xs.ravel(), ys.ravel()
        ok = ~sg.blocked[(ys + 1) * sg.stride + xs + 1].astype(bool)
        whole = x0 == 0 and y0 == 0 and x1 == sg.width and y1 == sg.height
        if ok.any():
            d = np.hypot(xs[ok] - x, ys[ok] - y)
            i = np.lexsort((xs[ok], ys[ok], d))[0]
            if d[i] <= r or whole:          # nothing outside the window is nearer
                return (int(xs[ok][i]), int(ys[ok][i])), float(d[i])
        if whole:
            return None
        r *= 4


def substitute_start(grid: Grid, sg: SearchGrid, start: Point, tolerance: float,
                     allow_unknown: bool) -> Point | None:
    """The nearest cell within ``tolerance`` of a ``start`` that only the robot clearance
    blocks (ties: smallest y, then x) that the search may enter, or None (also for a start
    on an obstacle or in unknown space, which no tolerance excuses)."""
    x, y = start
    if grid.impassable(allow_unknown)[y, x]:
        return None
    r = int(math.floor(tolerance))
    ys, xs = np.mgrid[max(0, y - r):min(sg.height, y + r + 1),
                      max(0, x - r):min(sg.width, x + r + 1)]
    xs, ys = xs.ravel(), ys.ravel()
    d = np.hypot(xs - x, ys - y)
    ok = (d <= tolerance) & ~sg.blocked[(ys + 1) * sg.stride + xs + 1].astype(bool)
    if not ok.any():
        return None
    i = np.lexsort((xs[ok], ys[ok], d[ok]))[0]
    return int(xs[ok][i]), int(ys[ok][i])


def substitute_goal(sg: SearchGrid, labels: np.ndarray, start: Point, goal: Point,
                    tolerance: float) -> Point | None:
    """The nearest free cell within ``tolerance`` of ``goal`` that a path from ``start``
    reaches (``labels``: the grid's connected regions; ties: smallest y, then x), or None."""
    want = labels[sg.index(*start)]
    r = int(math.floor(tolerance))
    gx, gy = goal
    ys, xs = np.mgrid[max(0, gy - r):min(sg.height, gy + r + 1),
                      max(0, gx - r):min(sg.width, gx + r + 1)]
    xs, ys = xs.ravel(), ys.ravel()
    d = np.hypot(xs - gx, ys - gy)
    ok = (d <= tolerance) & (labels[(ys + 1) * sg.stride + xs + 1] == want)
    if not ok.any():
        return None
    i = np.lexsort((xs[ok], ys[ok], d[ok]))[0]
    return int(xs[ok][i]), int(ys[ok][i])


def clearance_cells(grid: Grid, o: PlanOptions) -> float:
    """The robot clearance in cells, from ``inflation_radius`` or ``robot_radius_m``."""
    if o.robot_radius_m is None:
        return o.inflation_radius
    if grid.resolution is None:
        raise InvalidRequest("robot_radius_m needs a map with a resolution",
                             {"option": "robot_radius_m"})
    cells = o.robot_radius_m / grid.resolution
    if cells > MAX_RADIUS:
        raise InvalidRequest(f"robot_radius_m is {cells:g} cells on this map; at most "
                             f"{MAX_RADIUS:g} cells",
                             {"option": "robot_radius_m", "value": o.robot_radius_m})
    return cells


def search_grid(grid: Grid, o: PlanOptions, end: float) -> SearchGrid:
    """The kernel arrays for options ``o``, built (within the deadline ``end``) or cached."""
    return grid.search_grid(o.allow_unknown, o.unknown_cost, clearance_cells(grid, o), end)


def plan(grid: Grid, start: Point, goal: Point,
         algorithm: str | Algorithm = "adaptive_astar", *, deadline: Deadline | None = None,
         expanded_mask: bool = False, **options: Any) -> PlanResult:
    """Plan a path on ``grid`` from ``start`` to ``goal`` (cells ``(x, y)``) with an
    algorithm id or catalogue entry.

    ``options`` are those of :class:`planner_core.options.PlanOptions`; with
    ``expanded_mask`` the result carries the mask of expanded cells (for overlays).
    ``timeout_ms`` (from this call) or ``deadline``, whichever comes first, bounds all of
    it: building the search arrays for a new option set (robot clearance, connected regions
    for goal tolerance), the search and the smoothing; compiling the kernels (the first
    plan of a process, :mod:`.compiled`) comes before it. Raises a :class:`PlanningError`
    subclass (``.code``, ``.details``) when no path can be given.
    """
    spec = get_algorithm(algorithm)
    compiled.ensure("grid")                  # inflation, labels, smoothing: every plan's
    compiled.ensure(spec.successors)
    t0 = time.perf_counter()
    opts = resolve_options(spec, options)
    asked_start = start = check_point(grid, start, "start")
    requested = goal = check_point(grid, goal, "goal")
    end = budget.kernel_deadline(deadline, opts.timeout_ms, t0)
    sg = search_grid(grid, opts, end)
    spec.check(opts, sg.cost.size == 0)
    if sg.blocked[sg.index(*start)] and opts.start_tolerance > 0:
        start = substitute_start(grid, sg, start, opts.start_tolerance,
                                 opts.allow_unknown) or start
    if sg.blocked[sg.index(*start)]:
        raise occupied_error(grid, sg, start, "start", opts.allow_unknown)
    if opts.goal_tolerance > 0:
        labels = sg.components(opts.connectivity, opts.corner_cutting, end)
        if sg.blocked[sg.index(*goal)] or labels[sg.index(*goal)] != labels[sg.index(*start)]:
            goal = substitute_goal(sg, labels, start, goal, opts.goal_tolerance) or goal
    if sg.blocked[sg.index(*goal)]:
        raise occupied_error(grid, sg, goal, "goal", opts.allow_unknown)
    s, g = sg.index(*start), sg.index(*goal)
    if s == g:
        status, expanded, flat, closed = moves.FOUND, 0, np.array([s], np.int64), None
    else:
        status, expanded, flat, closed = spec.run(
            sg, s, g, opts, budget.expansion_limit(opts.max_expansions), end, expanded_mask)
    if status != moves.FOUND:
        details = {"expanded_nodes": int(expanded), "algorithm": spec.id,
                   "planning_time_ms": round((time.perf_counter() - t0) * 1000.0, 3)}
        if status == moves.NO_PATH:
            raise NoValidPath(f"no path from {start} to {goal}", details)
        raise budget.spent(status, {**details, "max_expansions": opts.max_expansions,
                                    "timeout_ms": opts.timeout_ms})
    final = flat
    if opts.smoothing == "redundant_point_deletion":
        final = redundant_point_deletion(sg, flat, opts.corner_cutting, end)
    grid_xy = moves.cells_of(flat, sg.stride)
    final_xy = grid_xy if final is flat else moves.cells_of(final, sg.stride)
    length, turns = path_stats(final_xy)
    grid_length = length if final is flat else path_stats(grid_xy)[0]
    metrics = Metrics(
        planning_time_ms=(time.perf_counter() - t0) * 1000.0, length=length,
        grid_path_length=grid_length, expanded_nodes=int(expanded), waypoints=len(final_xy),
        turns_ge_45=turns, length_m=None if grid.resolution is None else length * grid.resolution)
    mask = None
    if expanded_mask:
        mask = (np.zeros(grid.shape, bool) if closed is None else
                closed.reshape(sg.height + 2, sg.width + 2)[1:-1, 1:-1].copy())
    optimal, bound = spec.promise(opts)
    return PlanResult(spec.id, opts, start, goal, final_xy, grid_xy, metrics, optimal, bound,
                      mask, None if goal == requested else requested,
                      None if start == asked_start else asked_start)
