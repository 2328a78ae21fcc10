"""Timed paths as the compiled solvers keep them: ``int32 [robot, step]`` arrays with each
robot's ``arrival`` (it stays on its goal after it), and one robot's path planned among
an occupancy table's robots."""
from __future__ import annotations

import numpy as np
from numba import njit

from .models import OMNI
from .occupancy import last_visit
from .spacetime import FULL, LOSS, Limits, Others, Query, grown, no_constraints, plan

#: largest cost a search accepts when unbounded (beyond any distance table entry)
UNBOUNDED = 2 ** 30 - 1


@njit(cache=True, nogil=True)
def path_loss(path, arrival, goal):
    """Steps of ``path[0..arrival]`` that are not waits on the goal."""
    loss = 0
    for t in range(arrival):
        if not (path[t] == goal and path[t + 1] == goal):
            loss += 1
    return loss


@njit(cache=True, nogil=True)
def grow_paths(paths, length):
    """``paths`` with room for ``length`` steps (the width doubled as needed)."""
    size = paths.shape[1]
    while size < length:
        size *= 2
    out = np.empty((paths.shape[0], size), paths.dtype)
    out[:, :paths.shape[1]] = paths
    return out


@njit(cache=True, nogil=True)
def replan(nbrs, dist, start, goal, table, paths, arrivals, horizon, bound, max_states,
           deadline, ws, model=OMNI, heading=0):
    """One robot's loss-optimal path among ``table``'s robots, as hard obstacles (the
    scratch ``ws`` grown as needed), moving by ``model`` from ``heading``. Returns
    ``(path, headings, arrival, cost, ws)``."""
    cons_v, cons_e = no_constraints()
    goal_free = last_visit(table, nbrs.shape[0], goal, horizon) + 1
    q = Query(dist, start, goal, goal_free, cons_v, cons_e, model, heading)
    others = Others(table, paths, arrivals, False)
    lim = Limits(horizon, LOSS, bound, max_states, deadline)
    while True:
        path, heads, arrival, cost = plan(nbrs, q, others, lim, ws)
        if arrival != FULL:
            return path, heads, arrival, cost, ws
        ws = grown(ws)
