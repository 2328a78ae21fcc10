"""``plan_fleet()``: check a fleet query, run the catalogue's solver, measure the answer."""
from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any

import numpy as np

from .. import compiled
from ..budget import Deadline, kernel_deadline
from ..clock import stopped
from ..errors import (
    GoalOccupied,
    GoalOutsideMap,
    InvalidPlanner,
    InvalidRequest,
    NoValidPath,
    RobotsShareCell,
    StartOccupied,
    StartOutsideMap,
    Timeout,
    TooManyRobots,
)
from ..grid import Grid
from ..numbers import number
from ..option_spec import Boolean, Nullable, Number, OneOf, OptionSpec, bad_option, option
from .adg import Execution, execution_plan
from .graph import FleetGrid, distance_tables, fleet_grid
from .models import MODELS
from .solvers import FLEET_ALGORITHMS, Instance
from .turning import least_points, with_turns

Cell = tuple[int, int]
#: default of ``time_limit_ms`` (LaCAM refines until it is spent)
DEFAULT_TIME_LIMIT_MS = 1000.0
#: largest ``time_limit_ms``
MAX_TIME_LIMIT_MS = 600_000.0
#: robots a fleet query may hold unless the caller sets ``max_robots``
MAX_ROBOTS = 1000


@dataclass(frozen=True)
class FleetRobot:
    """A robot of a fleet query: ``start`` and ``goal`` are map cells ``(x, y)``;
    ``heading`` its start heading in the ``rotation`` model (0 east, 1 south, 2 west,
    3 north)."""
    id: str
    start: Cell
    goal: Cell
    heading: int = 0


@dataclass(frozen=True)
class FleetOptions:
    """Options of a fleet plan, each declared once (its default, values and help)."""
    time_limit_ms: float = option(DEFAULT_TIME_LIMIT_MS,
                                  Number(minimum=0, maximum=MAX_TIME_LIMIT_MS, above=True),
                                  "planning budget, ms: lacam refines until it is spent, "
                                  "cbs answers TIMEOUT past it")
    cell_size_m: float | None = option(None, Nullable(Number(minimum=0, above=True)),
                                       "plan on robot-sized cells of this side, metres")
    robot_radius_m: float | None = option(None, Nullable(Number(minimum=0)),
                                          "cells closer than this to an obstacle are "
                                          "blocked, metres")
    allow_unknown: bool = option(False, Boolean(), "robots may cross unknown cells")
    refine: bool = option(True, Boolean(), "lacam: improve the first solution until "
                          "time_limit_ms")
    seed: int = option(0, Number(minimum=0, maximum=2 ** 31 - 1, integer=True),
                       "random seed of the solvers")
    model: str = option("omni", OneOf(tuple(MODELS)),
                        "omni: a move to a side cell or a wait per step; rotation: robots "
                        "with a heading that move forward or turn a quarter per step "
                        "(paths carry heading)")

    def as_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


#: the fleet options' parser and JSON schema
FLEET_SPEC = OptionSpec(FleetOptions, "fleet planning options", "fleet option")
#: the fleet options by name
FLEET_OPTIONS = FLEET_SPEC.names
#: JSON schema of fleet options (the service's OpenAPI document shows it)
FLEET_OPTIONS_SCHEMA: dict[str, Any] = FLEET_SPEC.schema()


def parse_fleet_options(raw: dict[str, Any]) -> FleetOptions:
    return FLEET_SPEC.parse(raw)


@dataclass
class FleetMetrics:
    """Sums over robots, in steps (one step: a move to a side cell, a quarter turn or a
    wait); ``lower_bound`` counts moves only."""
    sum_of_costs: int
    sum_of_loss: int
    makespan: int
    lower_bound: int
    planning_time_ms: float
    first_solution_ms: float
    #: proven optimal in sum of costs (cbs, or every robot on its shortest path)
    optimal: bool
    #: sum_of_costs / lower_bound: the plan is at most this many times the optimum
    suboptimality_bound: float

    def as_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


@dataclass
class FleetPlan:
    """A conflict-free plan: ``paths[i]`` is robot i's vertex per step from t = 0 to its
    arrival (it stays on its goal after), on the graph ``fleet``; in the ``rotation``
    model ``headings[i]`` its heading per step (None in ``omni``)."""
    algorithm: str
    robots: list[FleetRobot]
    fleet: FleetGrid
    paths: list[np.ndarray]
    metrics: FleetMetrics
    options: FleetOptions
    stats: dict[str, int] = field(default_factory=dict)
    headings: list[np.ndarray] | None = None

    def cells(self, i: int) -> np.ndarray:
        """``(arrival + 1, 2)`` fleet-grid cells ``(x, y)`` of robot i per step."""
        return self.fleet.xy(self.paths[i])

    @cached_property
    def execution(self) -> Execution:
        """Waypoints and action dependencies (ADG) for robots that run late or early."""
        return execution_plan(self.fleet, self.paths)


def _robots(robots: Sequence[Any]) -> list[FleetRobot]:
    out = []
    for k, r in enumerate(robots):
        if isinstance(r, FleetRobot):
            out.append(r)
            continue
        try:
            if isinstance(r, dict):
                rid, start, goal, heading = r["id"], r["start"], r["goal"], r.get("heading", 0)
            else:
                rid, start, goal, heading = (*r, 0) if len(r) == 3 else r
            heading = number(heading, "heading", minimum=0, maximum=3, integer=True,
                             refuse=bad_option)
            out.append(FleetRobot(str(rid), (int(start[0]), int(start[1])),
                                  (int(goal[0]), int(goal[1])), int(heading)))
        except (KeyError, TypeError, ValueError, IndexError):
            raise InvalidRequest(f"robot {k} must be (id, (x, y), (x, y)) or (id, (x, y), "
                                 "(x, y), heading)", {"robot": k}) from None
    return out


def _vertices(fg: FleetGrid, grid: Grid, robots: list[FleetRobot]) -> tuple[np.ndarray,
                                                                              np.ndarray]:
    ids: dict[str, int] = {}
    for r in robots:
        if r.id in ids:
            raise InvalidRequest(f"two robots have the id {r.id!r}", {"robot": r.id})
        ids[r.id] = 1
    out = []
    for which, outside, occupied in (("start", StartOutsideMap, StartOccupied),
                                     ("goal", GoalOutsideMap, GoalOccupied)):
        seen: dict[int, str] = {}
        vs = np.empty(len(robots), np.int64)      # (64-bit ids: 32-bit keys are slower)
        for k, r in enumerate(robots):
            x, y = getattr(r, which)
            cell = {"x": x, "y": y}
            if not (0 <= x < grid.width and 0 <= y < grid.height):
                raise outside(f"robot {r.id!r}: {which} {(x, y)} is outside the "
                              f"{grid.width}x{grid.height} map",
                              {"robot": r.id, which: cell, "width": grid.width,
                               "height": grid.height})
            v = fg.vertex_of(x // fg.factor, y // fg.factor)
            if v < 0:
                raise _occupied(occupied, fg, grid, r.id, which, x, y)
            if v in seen:
                raise RobotsShareCell(f"robots {seen[v]!r} and {r.id!r} share a {which} cell",
                                      {"robots": [seen[v], r.id], "which": which,
                                       "cell": cell})
            seen[v] = r.id
            vs[k] = v
        out.append(vs)
    return out[0], out[1]


def _occupied(error, fg: FleetGrid, grid: Grid, rid: str, which: str, x: int, y: int):
    """START_OCCUPIED or GOAL_OCCUPIED for robot ``rid``, naming the nearest map cell
    whose (robot-sized) cell is free and that sending it instead would plan from."""
    f = fg.factor
    details: dict[str, Any] = {"robot": rid, which: {"x": x, "y": y}}
    message = f"robot {rid!r}: {which} {(x, y)} is blocked" + \
        (" (its robot-sized cell is)" if f > 1 else "")
    free = np.flatnonzero(fg.vertex >= 0)
    if len(free):
        fx, fy = free % fg.width, free // fg.width
        cx = np.minimum(fx * f + f // 2, grid.width - 1)      # a map cell inside each
        cy = np.minimum(fy * f + f // 2, grid.height - 1)
        d = np.hypot(cx - x, cy - y)
        i = np.lexsort((cx, cy, d))[0]
        near = {"x": int(cx[i]), "y": int(cy[i])}
        details.update(nearest_free=near, distance=round(float(d[i]), 3),
                       use={which: near})
        message += (f"; the nearest free cell is ({near['x']}, {near['y']}): send it "
                    f"as its {which}")
    return error(message, details)


def _metrics(paths: list[np.ndarray], goals: np.ndarray, lower_bound: int, began: float,
             first_ms: float, proven: bool) -> FleetMetrics:
    soc = sum(len(p) - 1 for p in paths)
    loss = 0
    for p, g in zip(paths, goals):
        loss += int(np.count_nonzero(~((p[:-1] == g) & (p[1:] == g))))
    return FleetMetrics(
        sum_of_costs=soc, sum_of_loss=loss, makespan=max((len(p) - 1 for p in paths),
                                                          default=0),
        lower_bound=lower_bound, planning_time_ms=(time.perf_counter() - began) * 1000.0,
        first_solution_ms=first_ms, optimal=proven or soc == lower_bound,
        suboptimality_bound=1.0 if proven or lower_bound == 0 else soc / lower_bound)


def plan_fleet(grid: Grid, robots: Sequence[Any], algorithm: str = "lacam", *,
               time_limit_ms: float | None = None, max_robots: int = MAX_ROBOTS,
               reserve_s_per_step: float = 0.0, deadline: Deadline | None = None,
               admit: Callable[[np.ndarray, np.ndarray], None] | None = None, **options: Any) -> FleetPlan:
    """Conflict-free timed paths for ``robots`` (:class:`FleetRobot` or ``(id, (x, y),
    (x, y))`` in map cells) on ``grid``.

    Robots move on 4 neighbours, one step or a wait per time step; no two share a cell or
    swap, no cycle of them rotates, and an arrived robot stays on its goal. ``options``:
    see :data:`FLEET_OPTIONS` (``cell_size_m`` plans on robot-sized cells; ``model``
    ``rotation`` gives robots a heading: ``prioritized`` searches their turns, the other
    solvers plan cells and time them with turns, :mod:`.turning`).

    Raises the library's errors naming the robot (START_OCCUPIED, NO_VALID_PATH, ...),
    ROBOTS_SHARE_CELL, TOO_MANY_ROBOTS, TIMEOUT (``reason: deadline``), or FLEET_UNSOLVED
    from an incomplete solver. ``time_limit_ms`` (from this call) or ``deadline``, whichever
    comes first, bounds it; compiling the fleet kernels (once per process) comes before. ``reserve_s_per_step``: seconds per path step the caller will spend after
    planning (the execution graph, an answer); LaCAM's refinement stops that much before
    ``time_limit_ms`` so that the whole answer comes within it. ``admit(points,
    waypoints)``, when given, sees the path points and waypoints each robot's answer
    holds at least (:func:`.turning.least_points`) before any solving, and may refuse
    the fleet (an answer that would be too large) by raising.
    """
    compiled.ensure("grid")
    compiled.ensure("fleet")
    began = time.perf_counter()
    solver = FLEET_ALGORITHMS.get(algorithm) if isinstance(algorithm, str) else None
    if solver is None:
        raise InvalidPlanner(f"unknown fleet algorithm {str(algorithm)[:100]!r}",
                             {"algorithm": str(algorithm)[:100],
                              "available": list(FLEET_ALGORITHMS)})
    if time_limit_ms is not None:
        options["time_limit_ms"] = time_limit_ms
    opts = parse_fleet_options(options)
    robots = _robots(robots)
    if not robots:
        raise InvalidRequest("a fleet needs at least one robot", {"robots": 0})
    if len(robots) > max_robots:
        raise TooManyRobots(f"{len(robots)} robots, more than the {max_robots} allowed",
                            {"robots": len(robots), "max_robots": max_robots})
    end = kernel_deadline(deadline, opts.time_limit_ms, began)
    fg = fleet_grid(grid, cell_size_m=opts.cell_size_m, robot_radius_m=opts.robot_radius_m,
                    allow_unknown=opts.allow_unknown, deadline=end)
    starts, goals = _vertices(fg, grid, robots)
    D, unreachable_entry = distance_tables(fg, goals, end)
    lengths = D[np.arange(len(robots)), starts]
    unreachable = np.flatnonzero(lengths >= unreachable_entry)
    if len(unreachable):
        r = robots[int(unreachable[0])]
        raise NoValidPath(f"robot {r.id!r} cannot reach its goal",
                          {"robot": r.id, "start": {"x": r.start[0], "y": r.start[1]},
                           "goal": {"x": r.goal[0], "y": r.goal[1]}})
    headings = np.array([r.heading for r in robots], np.int64)
    if admit is not None:
        admit(*least_points(fg.xy(starts), fg.xy(goals), lengths,
                            headings if opts.model == "rotation" else None))
    ins = Instance(fg.nbrs.astype(np.int32), D, starts, goals, began, end, opts.seed,
                   opts.refine, reserve_s_per_step, MODELS[opts.model], headings)
    outcome = solver.run(ins)
    if stopped():
        raise Timeout("the fleet plan was stopped (its job was cancelled)",
                      {"reason": "stopped"})
    paths, heads, proven = outcome.paths, outcome.headings, outcome.optimal
    if opts.model == "rotation" and heads is None:
        paths, heads = with_turns(ins.nbrs, paths, headings)
        proven = False
    metrics = _metrics(paths, goals, int(lengths.sum()), began, outcome.first_solution_ms,
                       proven)
    return FleetPlan(solver.name, robots, fg, paths, metrics, opts, outcome.stats, heads)
