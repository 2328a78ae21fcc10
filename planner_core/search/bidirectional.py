"""Optimal bidirectional A*.

Two A* searches, from the start towards the goal and from the goal towards the start, each
with its own consistent heuristic. Every time a relaxed node has been reached by the other
side, the best meeting cost μ is updated. The search stops when the smallest key of the
side about to expand is ≥ μ: any shorter path would have to run through a node of that
side's open list, whose key is a lower bound on its length (the "symmetric" stopping rule
of Goldberg & Harrelson). Stopping at the first meeting, as some papers do, is not optimal.
"""
import numpy as np
from numba import njit

from .heap import heap_pop, heap_push, new_heap
from .moves import (EXPANSION_LIMIT, FOUND, NO_PATH, TIMED_OUT, can_step, heuristic, now,
                    offsets, step_cost, trace_back)


@njit(cache=True, nogil=True)
def _search(blocked, cost, stride, start, goal, n_dirs, corner_cutting, hkind, hscale,
            max_expansions, deadline, gf, sf, pf, gb, sb, pb,
            kf, tf, nf, kb, tb, nb):
    off = offsets(stride)
    xs = np.array([start % stride, goal % stride])
    ys = np.array([start // stride, goal // stride])
    gf[start] = 0.0
    sf[start] = 1
    gb[goal] = 0.0
    sb[goal] = 1
    size_f = 0
    size_b = 0
    kf, tf, nf, size_f = heap_push(kf, tf, nf, size_f, 0.0, 0.0, start)
    kb, tb, nb, size_b = heap_push(kb, tb, nb, size_b, 0.0, 0.0, goal)
    mu = np.inf
    meet = -1
    expanded = 0
    while True:
        # drop stale tops, then pick the side with the smaller open list
        while size_f > 0 and sf[nf[0]] == 2:
            _, _, size_f = heap_pop(kf, tf, nf, size_f)
        while size_b > 0 and sb[nb[0]] == 2:
            _, _, size_b = heap_pop(kb, tb, nb, size_b)
        if size_f == 0 or size_b == 0:
            break
        forward = size_f <= size_b
        top = kf[0] if forward else kb[0]
        if top >= mu - 1e-12:
            break
        if forward:
            u, _, size_f = heap_pop(kf, tf, nf, size_f)
            g, s, p, go, so = gf, sf, pf, gb, sb
            tx, ty = xs[1], ys[1]
        else:
            u, _, size_b = heap_pop(kb, tb, nb, size_b)
            g, s, p, go, so = gb, sb, pb, gf, sf
            tx, ty = xs[0], ys[0]
        s[u] = 2
        expanded += 1
        if expanded >= max_expansions:
            return EXPANSION_LIMIT, expanded, -1
        if deadline > 0.0 and (expanded & 1023) == 0 and now() > deadline:
            return TIMED_OUT, expanded, -1
        gu = g[u]
        for d in range(n_dirs):
            if not can_step(blocked, u, d, off, stride, corner_cutting):
                continue
            v = u + off[d]
            if s[v] == 2:
                continue
            ng = gu + step_cost(cost, u, v, d)
            if s[v] == 0 or ng < g[v] - 1e-12:
                g[v] = ng
                p[v] = d
                s[v] = 1
                f = ng + hscale * heuristic(hkind, v % stride, v // stride, tx, ty)
                if forward:
                    kf, tf, nf, size_f = heap_push(kf, tf, nf, size_f, f, ng, v)
                else:
                    kb, tb, nb, size_b = heap_push(kb, tb, nb, size_b, f, ng, v)
                if so[v] != 0 and ng + go[v] < mu:
                    mu = ng + go[v]
                    meet = v
    if meet < 0:
        return NO_PATH, expanded, -1
    return FOUND, expanded, meet


def bidirectional(sg, start, goal, *, n_dirs, corner_cutting, hkind, max_expansions,
                  deadline):
    """Optimal bidirectional A* on ``sg``; same return shape as ``best_first``."""
    n = sg.blocked.shape[0]
    arrays = []
    for _ in range(2):
        arrays += [np.empty(n, np.float64), np.zeros(n, np.uint8), np.empty(n, np.uint8)]
    gf, sf, pf, gb, sb, pb = arrays
    if start == goal:
        return FOUND, 0, np.array([start], np.int64), lambda: np.zeros(n, bool)
    status, expanded, meet = _search(sg.blocked, sg.cost, sg.stride, start, goal, n_dirs,
                                     corner_cutting, hkind, sg.min_cost(), max_expansions,
                                     deadline, gf, sf, pf, gb, sb, pb,
                                     *new_heap(), *new_heap())
    path = None
    if status == FOUND:
        off = offsets(sg.stride)
        head = trace_back(pf, off, start, meet)
        # the backward search's parents lead from the meeting node to the goal
        tail = trace_back(pb, off, goal, meet)[::-1]
        path = np.concatenate([head, tail[1:]])
    return status, expanded, path, lambda: (sf == 2) | (sb == 2)
