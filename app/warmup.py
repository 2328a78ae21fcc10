"""Compile (or load from numba's cache) and run every kernel once, so the first real
request does not pay for it; /readyz answers 200 only afterwards."""
from __future__ import annotations

import logging
import threading
import time

import numpy as np

from planner_core import ALGORITHMS, Grid, plan
from planner_core.render import render_overlay

log = logging.getLogger("planner")


def warm_up(ready: threading.Event | None = None) -> float:
    """Plan once with every algorithm and movement model; returns the seconds it took."""
    t0 = time.perf_counter()
    blocked = np.zeros((12, 12), bool)
    blocked[3:9, 6] = True
    grid = Grid(blocked, cost=np.ones((12, 12)))
    plain = Grid(blocked)
    for algo in ALGORITHMS:
        for g in (plain, grid):
            for opts in ({}, {"connectivity": 4}, {"corner_cutting": True}):
                if algo == "bidirectional_astar" and opts.get("connectivity") != 4:
                    opts = {**opts, "heuristic": "octile"}
                plan(g, (0, 0), (11, 11), algo, timeout_ms=60_000,
                     smoothing="redundant_point_deletion", **opts)
    render_overlay(plain, [plan(plain, (0, 0), (11, 11), "astar", record_expanded=True)])
    dt = time.perf_counter() - t0
    log.info("kernels warm in %.1f s", dt)
    if ready is not None:
        ready.set()
    return dt
