"""One-to-many Dijkstra: distances from one source to a set of targets, stopping as soon
as every reachable target is settled (the row of a cost matrix). Keys are distances, which
never decrease: the open list is the radix heap."""
import numpy as np
from numba import njit

from .moves import FOUND, NEED_SPACE, budget_spent, offsets, step_cost
from .radix import BUCKETS, radix_pop, radix_push
from .workspace import POOL


@njit(cache=True, nogil=True)
def _search(moves, cost, stride, source, targets, max_expansions, deadline, g, mark, gen,
            rk, rn, rx):
    """``targets`` sorted and unique; returns (status, expanded, distances per target)."""
    opened = np.uint32(gen)
    closed = np.uint32(gen + 1)
    off = offsets(stride)
    out = np.full(targets.shape[0], np.inf)
    left = targets.shape[0]
    head = np.full(BUCKETS, -1, np.int64)
    count = np.zeros(BUCKETS, np.int64)
    fbuf = np.zeros(1, np.float64)
    bits = fbuf.view(np.uint64)
    last = np.uint64(0)
    g[source] = 0.0
    mark[source] = opened
    free, used = radix_push(rk, rn, rx, head, count, -1, 0, last, np.uint64(0), source)
    live = 1
    expanded = 0
    status = FOUND
    while live > 0 and left > 0:
        u, free, last = radix_pop(rk, rn, rx, head, count, free, last)
        live -= 1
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
                if free < 0 and used == rk.shape[0]:
                    return NEED_SPACE, expanded, out
                fbuf[0] = ng
                free, used = radix_push(rk, rn, rx, head, count, free, used, last, bits[0], v)
                live += 1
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
                max_expansions, deadline, ws.g, ws.mark, ws.next_generation(), *ws.radix)
            if status != NEED_SPACE:
                break
            ws.grow_radix()
    return status, expanded, dist[inverse]
