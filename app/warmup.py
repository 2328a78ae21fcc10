"""Compile (or load from numba's cache) and run every kernel a request can reach once —
each algorithm under each movement model, with and without a cost layer, clearance, goal
tolerance and smoothing, the cost matrix, the open lists' growth, rendering, every fleet
solver — so the first
real request does not pay for it; /readyz answers 200 only afterwards."""
from __future__ import annotations

import gc
import logging
import threading
import time

import numpy as np

from planner_core import ALGORITHMS, Grid, InvalidRequest, PlanningError, plan
from planner_core.cost_matrix import cost_matrix
from planner_core.fleet import FLEET_ALGORITHMS, plan_fleet
from planner_core.fleet.assign import assign_tasks
from planner_core.render import render_overlay
from planner_core.search.heap import grow, new_heap
from planner_core.search.radix import grow_pool, new_pool

log = logging.getLogger("planner")

MODELS = ({}, {"connectivity": 4}, {"corner_cutting": True},
          {"inflation_radius": 1.0, "goal_tolerance": 1.0})


def warm_fleet() -> None:
    """Every fleet solver, the refinement, the execution graph and the assignment once,
    on robots that must give way to each other."""
    blocked = np.zeros((6, 12), bool)
    blocked[1:5, 3:9] = True
    robots = [(f"r{i}", (i, 0), (11 - i, 5)) for i in range(4)] + \
             [(f"s{i}", (11 - i, 5), (i, 0)) for i in range(4)]
    grid = Grid(blocked)
    for algo in FLEET_ALGORITHMS:
        try:
            plan_fleet(grid, robots, algo, time_limit_ms=60_000, refine=False).execution
        except PlanningError:            # an incomplete solver may give up here
            pass
    plan_fleet(grid, robots, "lacam", time_limit_ms=300)
    assign_tasks(grid, [(0, 0), (11, 5)], [(5, 0), (6, 5)], timeout_ms=60_000)


def warm_up(ready: threading.Event | None = None) -> float:
    """Plan once with every algorithm, movement model and map kind; returns the seconds it
    took. Sets ``ready`` at the end even if something failed (logged): the service works
    without a warm cache, only its first requests are slower."""
    t0 = time.perf_counter()
    try:
        blocked = np.zeros((12, 12), bool)
        blocked[3:9, 6] = True
        grids = (Grid(blocked), Grid(blocked, cost=np.full((12, 12), 1.5)))
        for algo in ALGORITHMS:
            for g in grids:
                for opts in MODELS:
                    try:
                        plan(g, (0, 0), (11, 11), algo, timeout_ms=60_000,
                             smoothing="redundant_point_deletion", **opts)
                    except InvalidRequest:      # a combination it refuses
                        pass
        cost_matrix(grids[0], [(0, 0)], [(11, 11)], timeout_ms=60_000)
        render_overlay(grids[0], [plan(grids[0], (0, 0), (11, 11), "astar",
                                       expanded_mask=True)])
        grow(*new_heap(2))
        grow_pool(*new_pool(2))
        # kernels read the clock every 256 expansions through numba's object mode, which
        # compiles on first use (~0.3 s, not cached): run searches long enough to get there
        for algo in ("dijkstra", "adaptive_astar", "jps", "theta_star", "bidirectional_astar"):
            plan(Grid(np.zeros((40, 40), bool)), (0, 0), (39, 39), algo, timeout_ms=60_000,
                 inflation_radius=0.5, goal_tolerance=1.0)
        warm_fleet()
        log.info("kernels warm in %.1f s", time.perf_counter() - t0)
    except Exception:
        log.exception("kernel warm-up failed; serving anyway")
    finally:
        # what start-up made lives as long as the process: keep the garbage collector's
        # full passes from walking it again and again (each one holds every thread)
        gc.collect()
        gc.freeze()
        if ready is not None:
            ready.set()
    return time.perf_counter() - t0
