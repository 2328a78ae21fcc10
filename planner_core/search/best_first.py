"""Best-first grid search: Dijkstra, A*, weighted A* and the paper's adaptive A*.

One kernel, parameterised: f(n) = g(n) + w(n)·s·h(n), with ``h`` one of the heuristics of
:mod:`.moves`, ``s`` the smallest cell-cost multiplier (so scaled heuristics stay
admissible) and ``w`` either a constant or the adaptive ω(n) = ln(1 + e^(d/D)).
"""
import numpy as np
from numba import njit

from .heap import heap_pop, heap_push, new_heap
from .moves import (EXPANSION_LIMIT, FOUND, NO_PATH, TIMED_OUT, adaptive_weight,
                    can_step, heuristic, now, offsets, step_cost, trace_back)


@njit(cache=True, nogil=True)
def _search(blocked, cost, stride, start, goal, n_dirs, corner_cutting, hkind, weight,
            adaptive, hscale, max_expansions, deadline, g, state, pdir, keys, ties, nodes):
    off = offsets(stride)
    gx, gy = goal % stride, goal // stride
    sx, sy = start % stride, start // stride
    span = np.sqrt((sx - gx) ** 2 + (sy - gy) ** 2)
    g[start] = 0.0
    state[start] = 1
    size = 0
    keys, ties, nodes, size = heap_push(keys, ties, nodes, size, 0.0, 0.0, start)
    expanded = 0
    while size > 0:
        u, _, size = heap_pop(keys, ties, nodes, size)
        if state[u] == 2:
            continue
        state[u] = 2
        if u == goal:
            return FOUND, expanded
        expanded += 1
        if expanded >= max_expansions:
            return EXPANSION_LIMIT, expanded
        if deadline > 0.0 and (expanded & 1023) == 0 and now() > deadline:
            return TIMED_OUT, expanded
        gu = g[u]
        for d in range(n_dirs):
            if not can_step(blocked, u, d, off, stride, corner_cutting):
                continue
            v = u + off[d]
            if state[v] == 2:
                continue
            ng = gu + step_cost(cost, u, v, d)
            if state[v] == 0 or ng < g[v] - 1e-12:
                g[v] = ng
                pdir[v] = d
                state[v] = 1
                vx, vy = v % stride, v // stride
                w = adaptive_weight(vx, vy, gx, gy, span) if adaptive else weight
                f = ng + w * hscale * heuristic(hkind, vx, vy, gx, gy)
                keys, ties, nodes, size = heap_push(keys, ties, nodes, size, f, ng, v)
    return NO_PATH, expanded


def best_first(sg, start, goal, *, n_dirs, corner_cutting, hkind, weight, adaptive,
               max_expansions, deadline):
    """Search ``sg`` (a SearchGrid) from flat index ``start`` to ``goal``.

    Returns ``(status, expanded, path, closed)``: a status of :mod:`.moves`, the number of
    expanded nodes, the flat indices of the path (None unless FOUND) and a function giving
    the bool mask of closed cells (padded, flat; computed only when asked for).
    ``deadline`` is a ``time.perf_counter()`` value, or 0.
    """
    n = sg.blocked.shape[0]
    g = np.empty(n, np.float64)
    state = np.zeros(n, np.uint8)      # 0 unseen, 1 open, 2 closed; calloc'd lazily
    pdir = np.empty(n, np.uint8)
    status, expanded = _search(sg.blocked, sg.cost, sg.stride, start, goal, n_dirs,
                               corner_cutting, hkind, weight, adaptive, sg.min_cost(),
                               max_expansions, deadline, g, state, pdir, *new_heap())
    path = None
    if status == FOUND:
        path = trace_back(pdir, offsets(sg.stride), start, goal)
    return status, expanded, path, lambda: state == 2
