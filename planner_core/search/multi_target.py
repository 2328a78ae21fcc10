"""One-to-many Dijkstra: distances from one source to a set of targets, stopping as soon
as every reachable target is settled (the row of a cost matrix)."""
import numpy as np
from numba import njit

from .heap import heap_pop, heap_push
from .moves import FOUND, NEED_SPACE, budget_spent, offsets, step_cost
from .workspace import POOL


@njit(cache=True, nogil=True)
def _search(moves, cost, stride, source, targets, max_expansions, deadline, g, mark, gen,
            keys, nodes):
    """``targets`` sorted and unique; returns (status, expanded, distances per target)."""
    opened = np.uint32(gen)
    closed = np.uint32(gen + 1)
    off = offsets(stride)
    out = np.full(targets.shape[0], np.inf)
    left = targets.shape[0]
    g[source] = 0.0
    mark[source] = opened
    size = heap_push(keys, nodes, 0, 0.0, source)
    expanded = 0
    status = FOUND
    while size > 0 and left > 0:
        u, _, size = heap_pop(keys, nodes, size)
        if mark[u] == closed:
            continue
        mark[u] = closed
        i = np.searchsorted(targets, u)
        if i < targets.shape[0] and targets[i] == u:
            out[i] = g[u]
            left -= 1
        expanded += 1
        spent = budget_spent(expanded, max_expansions, deadline)
        if spent != FOUND:
            status = spent
            break
        gu = g[u]
        m = moves[u]
        for d in range(8):
            if not (m >> d) & 1:
                continue
            v = u + off[d]
            mv = mark[v]
            if mv == closed:
                continue
            ng = gu + step_cost(cost, u, v, d)
            if mv != opened or ng < g[v] - 1e-12:
                g[v] = ng
                mark[v] = opened
                if size == keys.shape[0]:
                    return NEED_SPACE, expanded, out
                size = heap_push(keys, nodes, size, ng, v)
    return status, expanded, out


def distances_to(sg, source, targets, *, n_dirs, corner_cutting, max_expansions, deadline):
    """``(status, expanded, distances)``: the shortest path cost from flat ``source`` to
    each flat index of ``targets`` (inf where unreachable)."""
    targets = np.asarray(targets, np.int64)
    uniq, inverse = np.unique(targets, return_inverse=True)
    with POOL.take(sg.blocked.shape[0]) as ws:
        while True:
            status, expanded, dist = _search(
                sg.moves(n_dirs, corner_cutting), sg.cost, sg.stride, source, uniq,
                max_expansions, deadline, ws.g, ws.mark, ws.next_generation(), *ws.heap)
            if status != NEED_SPACE:
                break
            ws.grow_heap()
    return status, expanded, dist[inverse]
