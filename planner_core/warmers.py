"""What compiles each kernel group (:mod:`planner_core.compiled`), and :func:`warm`.

A warmer plans once with every option set that selects a distinct compiled specialisation
of its group (movement models, cost layers, clearance, goal tolerance, smoothing, the open
lists' growth), and runs one search long enough to read the kernels' clock (numba's object
mode compiles on first use, uncached). ``plan()`` and ``plan_fleet()`` call the warmer of
their group once per process before their budget starts; ``warm()`` runs them all (what
``planner warm`` and the container build do, to fill numba's cache ahead of time).

>>> from planner_core import warm
>>> sorted(warm(["grid"]))
['grid']
"""
from __future__ import annotations

from typing import Callable, Iterable

import numpy as np

from . import compiled
from .cost_matrix import cost_matrix
from .errors import InvalidRequest, PlanningError
from .fleet import FLEET_ALGORITHMS, plan_fleet
from .fleet.assign import assign_tasks
from .fleet.execution import DependencyExecutor
from .fleet.graph import fleet_grid
from .fleet.lifelong import LifelongPlanner
from .grid import Grid
from .planning import plan
from .algorithms import ALGORITHMS
from .render import render_overlay
from .search.heap import grow, new_heap
from .search.radix import grow_pool, new_pool

#: option sets that compile apart: movement models, clearance with goal tolerance
MODELS = ({}, {"connectivity": 4}, {"corner_cutting": True},
          {"inflation_radius": 1.0, "goal_tolerance": 1.0})
BUDGET = {"timeout_ms": 600_000}


def _grids() -> tuple[Grid, Grid]:
    blocked = np.zeros((12, 12), bool)
    blocked[3:9, 6] = True
    return Grid(blocked), Grid(blocked, cost=np.full((12, 12), 1.5))


def _algorithms(successors: str) -> None:
    """Every algorithm of one successor kind on every map kind and movement model, then one
    search past the kernels' first clock reading (256 expansions)."""
    algos = [a for a, spec in ALGORITHMS.items() if spec.successors == successors]
    for algo in algos:
        for g in _grids():
            for opts in MODELS:
                try:
                    plan(g, (0, 0), (11, 11), algo, smoothing="redundant_point_deletion",
                         **BUDGET, **opts)
                except InvalidRequest:           # a combination it refuses
                    pass
        plan(Grid(np.zeros((40, 40), bool)), (0, 0), (39, 39), algo, **BUDGET,
             **({} if successors in ("jump", "jump_table")
                else {"inflation_radius": 0.5, "goal_tolerance": 1.0}))


def _grid() -> None:
    _algorithms("grid")
    g = _grids()[0]
    cost_matrix(g, [(0, 0)], [(11, 11)], **BUDGET)
    render_overlay(g, [plan(g, (0, 0), (11, 11), "astar", expanded_mask=True)])
    grow(*new_heap(2))
    grow_pool(*new_pool(2))


def _fleet() -> None:
    """Every fleet solver in both robot models, the refinement and the execution graph
    once, the lifelong planner's PIBT and operations (with LNS, and LNS over paths), on
    robots that must give way to each other, the dependency executor, and a task
    assignment (the grid group's cost matrix plus scipy, which compiles nothing but takes
    150 ms to import: not in a request's budget)."""
    blocked = np.zeros((6, 12), bool)
    blocked[1:5, 3:9] = True
    robots = [(f"r{i}", (i, 0), (11 - i, 5)) for i in range(4)] + \
             [(f"s{i}", (11 - i, 5), (i, 0)) for i in range(4)]
    grid = Grid(blocked)
    for algo in FLEET_ALGORITHMS:
        for model in ("omni", "rotation"):
            try:
                plan_fleet(grid, robots, algo, time_limit_ms=600_000, refine=False,
                           model=model).execution
            except PlanningError:            # an incomplete solver may give up here
                pass
    plan_fleet(grid, robots, "lacam", time_limit_ms=300)
    assign_tasks(grid, [(0, 0)], [(11, 5)])
    cells = np.array([r[1] for r in robots])
    goals = np.array([r[2] for r in robots])
    for model in ("rotation", "omni"):
        LifelongPlanner(grid, len(robots), model, horizon=2).step(
            cells, np.zeros(len(robots)), goals, 1.0)
    # a budget that compiling cannot use up (the two LNS runs bound the work): the LNS
    # kernels must be compiled here, not first when a later step has time for them
    LifelongPlanner(grid, len(robots), operations=True, guidance="rows", rollouts=2).step(
        cells, np.zeros(len(robots)), goals, 600_000.0)
    # 8 robots on 48 free cells: sparse, so the LNS over paths runs (and compiles)
    LifelongPlanner(grid, len(robots), operations=True, rollouts=2, horizon=6).step(
        cells, np.zeros(len(robots)), goals, 600_000.0)
    fg = fleet_grid(grid)
    ex = DependencyExecutor(fg.nbrs, [fg.vertex_of(x, y) for x, y in cells],
                            np.zeros(len(robots), np.int64), window=2)
    ex.adopt(np.zeros((2, len(robots)), np.int64))          # all forward
    ex.tick(np.zeros(len(robots), np.int64))
    ex.dependencies()                                       # a following step's answer
    ex = DependencyExecutor.restore(fg.nbrs, ex.export(), 2)  # a following session's
    ex.truncate(np.zeros(len(robots), np.int64))            # state, and a map edit's cut


for _kind in ("jump", "any_angle", "two_sided", "jump_table"):
    compiled.register(_kind, lambda kind=_kind: _algorithms(kind))
compiled.register("grid", _grid)
compiled.register("fleet", _fleet)


def warm(groups: Iterable[str] | None = None,
         done: Callable[[str, float], None] | None = None) -> dict[str, float]:
    """Compile the kernels of ``groups`` (default: all of :data:`compiled.GROUPS`, commonest
    first) unless warm; returns the seconds each took here (0 when already warm), and
    tells ``done(group, seconds)`` as each one is. Raises ValueError for an unknown
    group."""
    groups = compiled.GROUPS if groups is None else tuple(groups)
    unknown = sorted(set(groups) - set(compiled.GROUPS))
    if unknown:
        raise ValueError(f"unknown kernel groups {unknown}; known: {list(compiled.GROUPS)}")
    out = {}
    for g in groups:
        out[g] = compiled.ensure(g)
        if done is not None:
            done(g, out[g])
    return out
