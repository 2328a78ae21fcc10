"""Theta* (Nash, Daniel, Koenig, Felner 2007): any-angle paths on the grid.

A* over grid moves, except that a relaxed node may take its parent's parent as its own when
the segment between them passes the same line-of-sight test as smoothing (strict as the
movement model, honouring robot clearance). Costs are Euclidean segment lengths and the
heuristic is the Euclidean distance. Each node's g never exceeds its grid-optimal
distance (the grid move is always a candidate and the heuristic is consistent), so the
path is never longer than the grid-optimal one; it is not the shortest any-angle path.
"""
import math

import numpy as np
from numba import njit

from .heap import heap_pop, heap_push
from .line_of_sight import visible_kernel
from .moves import FOUND, NEED_SPACE, NO_PATH, budget_spent, offsets
from .workspace import POOL


@njit(cache=True, inline="always")
def _dist(a, b, stride):
    dx = a % stride - b % stride
    dy = a // stride - b // stride
    return math.sqrt(dx * dx + dy * dy)


@njit(cache=True, nogil=True)
def _search(moves, blocked, obstacles, radius, stride, corner_cutting, start, goal,
            max_expansions, deadline, g, mark, parent, gen, keys, nodes):
    opened = np.uint32(gen)
    closed = np.uint32(gen + 1)
    off = offsets(stride)
    g[start] = 0.0
    mark[start] = opened
    parent[start] = start
    size = heap_push(keys, nodes, 0, _dist(start, goal, stride), start)
    expanded = 0
    status = NO_PATH
    while size > 0:
        u, _, size = heap_pop(keys, nodes, size)
        if mark[u] == closed:
            continue
        mark[u] = closed
        if u == goal:
            status = FOUND
            break
        expanded += 1
        spent = budget_spent(expanded, max_expansions, deadline)
        if spent != FOUND:
            status = spent
            break
        pu = parent[u]
        m = moves[u]
        for d in range(8):
            if not (m >> d) & 1:
                continue
            v = u + off[d]
            if mark[v] == closed:
                continue
            if pu != u and visible_kernel(blocked, obstacles, radius, stride, pu, v,
                                          corner_cutting):
                par = pu
                ng = g[pu] + _dist(pu, v, stride)
            else:
                par = u
                ng = g[u] + _dist(u, v, stride)
            if mark[v] != opened or ng < g[v] - 1e-12:
                g[v] = ng
                parent[v] = par
                mark[v] = opened
                if size == keys.shape[0]:
                    return NEED_SPACE, expanded
                size = heap_push(keys, nodes, size, ng + _dist(v, goal, stride), v)
    return status, expanded


@njit(cache=True)
def _trace(parent, start, goal):
    n = 1
    v = goal
    while v != start:
        v = parent[v]
        n += 1
    out = np.empty(n, np.int64)
    v = goal
    for i in range(n - 1, -1, -1):
        out[i] = v
        v = parent[v]
    return out


def theta_star(sg, start, goal, *, n_dirs, corner_cutting, max_expansions, deadline,
               want_closed=False):
    """Theta* on ``sg``; returns like ``best_first``, the path being the any-angle
    waypoints."""
    with POOL.take(sg.blocked.shape[0]) as ws:
        gen = ws.next_generation()
        parent = ws.parent
        while True:
            status, expanded = _search(
                sg.moves(n_dirs, corner_cutting), sg.blocked, sg.obstacles, sg.radius,
                sg.stride, corner_cutting, start, goal, max_expansions, deadline, ws.g,
                ws.mark, parent, gen, *ws.heap)
            if status != NEED_SPACE:
                break
            ws.grow_heap()
            gen = ws.next_generation()
        path = _trace(parent, start, goal) if status == FOUND else None
        return status, expanded, path, ws.closed() if want_closed else None
