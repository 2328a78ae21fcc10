"""Best-first grid search: Dijkstra, A*, weighted A* and the paper's adaptive A*.

f(n) = g(n) + w(n)·s·h(n), with ``h`` one of the heuristics of :mod:`.moves`, ``s`` the
smallest cell-cost multiplier (so scaled heuristics stay admissible) and ``w`` either a
constant or the adaptive ω(n) = ln(1 + e^(d/D)). Two kernels, one per open list:

When the keys cannot decrease (weight 1 and a consistent heuristic: Dijkstra and optimal
A*) the open list is a radix heap (:mod:`.radix`), several times faster than a binary
heap; it pops equal keys newest first, which breaks ties towards deeper nodes. Otherwise
(weighted and adaptive A*, inconsistent heuristics) it is a binary heap plus a LIFO stack
for neighbours whose f equals that of the node being expanded (within 1e-9): they are
next in line anyway, so they skip the heap, which is still consulted first whenever its
top is smaller.
"""
import numpy as np
from numba import njit

from .heap import EPS, heap_pop, heap_push
from .moves import (DX, DY, FOUND, NEED_SPACE, NO_PATH, adaptive_weight, budget_spent,
                    heuristic, offsets, step_cost, trace_back)
from .radix import BUCKETS, radix_pop, radix_push
from .workspace import POOL

_NO_TARGETS = np.empty(0, np.int64)
_NO_TARGETS_OUT = np.empty(0, np.float64)


@njit(cache=True, nogil=True)
def _search(moves, cost, stride, start, goal, hkind, weight,
            adaptive, hscale, max_expansions, deadline, g, mark, pdir, gen,
            keys, nodes, stack):
    opened = np.uint32(gen)
    closed = np.uint32(gen + 1)
    off = offsets(stride)
    gx, gy = goal % stride, goal // stride
    sx, sy = start % stride, start // stride
    span = np.sqrt((sx - gx) ** 2 + (sy - gy) ** 2)
    g[start] = 0.0
    mark[start] = opened
    size = heap_push(keys, nodes, 0, 0.0, start)
    top = 0
    stack_f = 0.0
    fu = 0.0
    expanded = 0
    status = NO_PATH
    while size > 0 or top > 0:
        if top > 0 and (size == 0 or stack_f <= keys[0] + EPS):
            top -= 1
            u = stack[top]
            fu = stack_f
        else:
            u, fu, size = heap_pop(keys, nodes, size)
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
        gu = g[u]
        ux, uy = u % stride, u // stride
        mu_ = moves[u]
        for d in range(8):
            if not (mu_ >> d) & 1:
                continue
            v = u + off[d]
            mv = mark[v]
            if mv == closed:
                continue
            ng = gu + step_cost(cost, u, v, d)
            if mv != opened or ng < g[v] - 1e-12:
                g[v] = ng
                pdir[v] = d
                mark[v] = opened
                vx, vy = ux + DX[d], uy + DY[d]
                w = adaptive_weight(vx, vy, gx, gy, span) if adaptive else weight
                f = ng + w * hscale * heuristic(hkind, vx, vy, gx, gy)
                if abs(f - fu) <= EPS and (top == 0 or abs(f - stack_f) <= EPS):
                    if top == stack.shape[0]:
                        return NEED_SPACE, expanded, 1
                    stack[top] = v
                    top += 1
                    stack_f = fu
                else:
                    if size == keys.shape[0]:
                        return NEED_SPACE, expanded, 0
                    size = heap_push(keys, nodes, size, f, v)
    return status, expanded, 0


@njit(cache=True, nogil=True)
def _search_monotone(moves, cost, stride, start, goal, targets, out, hkind, hscale,
                     max_expansions, deadline, g, mark, pdir, gen, rk, rn, rx):
    """The same search for keys that never decrease (weight 1, consistent heuristic), on
    the radix heap of :mod:`.radix`. With an empty ``targets`` it stops at ``goal``;
    otherwise (``hkind`` zero: Dijkstra) it stops once every cell of the sorted
    ``targets`` is settled, writing each one's distance to ``out``."""
    opened = np.uint32(gen)
    closed = np.uint32(gen + 1)
    off = offsets(stride)
    gx, gy = goal % stride, goal // stride
    head = np.full(BUCKETS, -1, np.int64)
    count = np.zeros(BUCKETS, np.int64)
    fbuf = np.zeros(1, np.float64)
    bits = fbuf.view(np.uint64)
    last = np.uint64(0)
    g[start] = 0.0
    mark[start] = opened
    free, used = radix_push(rk, rn, rx, head, count, -1, 0, last, np.uint64(0), start)
    live = 1
    left = targets.shape[0]
    expanded = 0
    status = NO_PATH if left == 0 else FOUND   # targets left unreached stay at inf
    while live > 0:
        u, free, last = radix_pop(rk, rn, rx, head, count, free, last)
        live -= 1
        if mark[u] == closed:
            continue
        mark[u] = closed
        if left == 0:
            if u == goal:
                status = FOUND
                break
        else:
            i = np.searchsorted(targets, u)
            if i < targets.shape[0] and targets[i] == u:
                out[i] = g[u]
                left -= 1
                if left == 0:
                    status = FOUND
                    break
        expanded += 1
        spent = budget_spent(expanded, max_expansions, deadline)
        if spent != FOUND:
            status = spent
            break
        gu = g[u]
        ux, uy = u % stride, u // stride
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
                pdir[v] = d
                mark[v] = opened
                fbuf[0] = ng + hscale * heuristic(hkind, ux + DX[d], uy + DY[d], gx, gy)
                if free < 0 and used == rk.shape[0]:
                    return NEED_SPACE, expanded
                free, used = radix_push(rk, rn, rx, head, count, free, used, last, bits[0], v)
                live += 1
    return status, expanded


def best_first(sg, start, goal, *, n_dirs, corner_cutting, hkind, weight, adaptive,
               max_expansions, deadline, monotone=False, want_closed=False):
    """Search ``sg`` (a SearchGrid) from flat index ``start`` to ``goal``.

    Returns ``(status, expanded, path, closed)``: a status of :mod:`.moves`, the number of
    expanded nodes, the flat indices of the path (None unless FOUND) and, with
    ``want_closed``, the bool mask of closed cells (padded, flat), else None.
    ``deadline`` is a ``time.perf_counter()`` value, or 0 for none. ``monotone`` (keys
    never decrease: weight 1 with a consistent heuristic) selects the radix heap.
    """
    with POOL.take(sg.blocked.shape[0]) as ws:
        gen = ws.next_generation()
        moves = sg.moves(n_dirs, corner_cutting)
        while True:
            if monotone:
                status, expanded = _search_monotone(
                    moves, sg.cost, sg.stride, start, goal, _NO_TARGETS, _NO_TARGETS_OUT,
                    hkind, sg.min_cost(), max_expansions, deadline, ws.g, ws.mark, ws.pdir,
                    gen, *ws.radix)
                if status != NEED_SPACE:
                    break
                ws.grow_radix()
            else:
                status, expanded, which = _search(
                    moves, sg.cost, sg.stride, start, goal, hkind, weight, adaptive,
                    sg.min_cost(), max_expansions, deadline, ws.g, ws.mark, ws.pdir, gen,
                    *ws.heap, ws.stack)
                if status != NEED_SPACE:
                    break
                if which:
                    ws.grow_stack()
                else:
                    ws.grow_heap()
            gen = ws.next_generation()
        path = trace_back(ws.pdir, offsets(sg.stride), start, goal) if status == FOUND else None
        return status, expanded, path, ws.closed() if want_closed else None
