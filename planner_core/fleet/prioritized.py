"""Prioritized planning on space-time A* (:mod:`.spacetime`), compiled: robots are planned
one by one among those already planned (the caller tries orders: longest first, then
random ones until the deadline). It is incomplete: it fails when a robot finds no path.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .occupancy import enrol, occupancy, rebuilt, room
from .paths import grow_paths, replan
from .spacetime import scratch


@njit(cache=True, nogil=True)
def prioritized(nbrs, D, starts, goals, order, max_steps, max_states, deadline, model,
                headings):
    """Plan robots one by one in ``order``, each among the paths of those before it, moving
    by ``model`` (:mod:`.models`) from their start ``headings``.

    Returns ``(status, paths, heads, arrivals)``: 0 solved, 1 a robot found no path, 2
    budget spent; ``heads`` the headings per step (0 in ``omni``).
    """
    n = starts.shape[0]
    nv = nbrs.shape[0]
    paths = np.empty((n, 64), np.int32)
    heads = np.zeros((n, 64), np.int8)
    arrivals = np.zeros(n, np.int32)
    members = np.zeros(n, np.bool_)
    table = occupancy(nv, 64 * n)
    ws = scratch(4096)
    horizon = 0
    for a in range(n):
        i = order[a]
        path, hs, arrival, _cost, ws = replan(nbrs, D[i], starts[i], goals[i], table, paths,
                                              arrivals, horizon, max_steps, max_states,
                                              deadline, ws, model, headings[i])
        if arrival < 0:
            return (1 if arrival == -1 else 2), paths, heads, arrivals
        if arrival >= paths.shape[1]:
            paths = grow_paths(paths, arrival + 1)
            heads = grow_paths(heads, arrival + 1)
        paths[i, :arrival + 1] = path
        heads[i, :arrival + 1] = hs
        arrivals[i] = arrival
        if not room(table, arrival + 1):
            table = rebuilt(nv, paths, arrivals, goals, members, 2 * (arrival + 1) * n)
        enrol(table, nv, i, path, arrival, goals[i])
        members[i] = True
        horizon = max(horizon, arrival)
    return 0, paths, heads, arrivals
