"""Optimal bidirectional A*.

Two A* searches, from the start towards the goal and from the goal towards the start, each
with its own consistent heuristic. Every time a relaxed node has been reached by the other
side, the best meeting cost μ is updated. The search stops when the smallest key of the
side about to expand is ≥ μ: any shorter path would have to run through a node of that
side's open list, whose key is a lower bound on its length (the "symmetric" stopping rule
of Goldberg & Harrelson). Stopping at the first meeting, as some papers do, is not optimal.
Steps are symmetric (a step's cost is its length times the mean multiplier of its two
cells), so the backward search uses the same moves.
"""
import numpy as np
from numba import njit

from .heap import heap_pop, heap_push
from .kernel import KernelResult, run_with_growth, trace
from .moves import (FOUND, NEED_SPACE, NO_PATH, budget_spent, grid_successor, heuristic,
                    improve, offsets, step_cost)
from .workspace import pool

#: which side's heap a kernel asks to grow
FORWARD, BACKWARD = 0, 1


@njit(cache=True, nogil=True)
def _search(moves, cost, stride, start, goal, hkind, hscale, max_expansions, deadline,
            gf, mf, pf, genf, gb, mb, pb, genb, kf, nf, kb, nb):
    off = offsets(stride)
    xs = np.array([start % stride, goal % stride])
    ys = np.array([start // stride, goal // stride])
    of, cf = np.uint32(genf), np.uint32(genf + 1)
    ob, cb = np.uint32(genb), np.uint32(genb + 1)
    gf[start] = 0.0
    mf[start] = of
    pf[start] = -1
    gb[goal] = 0.0
    mb[goal] = ob
    pb[goal] = -1
    size_f = heap_push(kf, nf, 0, 0.0, start)
    size_b = heap_push(kb, nb, 0, 0.0, goal)
    mu = np.inf
    meet = -1
    expanded = 0
    status = NO_PATH
    while True:
        # drop stale tops, then pick the side with the smaller open list
        while size_f > 0 and mf[nf[0]] == cf:
            _, _, size_f = heap_pop(kf, nf, size_f)
        while size_b > 0 and mb[nb[0]] == cb:
            _, _, size_b = heap_pop(kb, nb, size_b)
        if size_f == 0 or size_b == 0:
            break
        forward = size_f <= size_b
        top = kf[0] if forward else kb[0]
        if meet >= 0 and top >= mu - 1e-12:      # (keys may be infinite before a meeting)
            break
        if forward:
            u, _, size_f = heap_pop(kf, nf, size_f)
            g, m, p, go, mo = gf, mf, pf, gb, mb
            opened, closed, other_open, other_closed = of, cf, ob, cb
            tx, ty = xs[1], ys[1]
        else:
            u, _, size_b = heap_pop(kb, nb, size_b)
            g, m, p, go, mo = gb, mb, pb, gf, mf
            opened, closed, other_open, other_closed = ob, cb, of, cf
            tx, ty = xs[0], ys[0]
        m[u] = closed
        gu, legal = g[u], moves[u]
        expanded += 1
        spent = budget_spent(expanded, max_expansions, deadline)
        if spent != FOUND:
            status = spent
            break
        for d in range(8):
            v = grid_successor(legal, off, m, closed, u, d)
            if v < 0:
                continue
            ng = gu + step_cost(cost, u, v, d)
            if improve(g, m, p, opened, v, ng, u):
                f = ng + hscale * heuristic(hkind, v % stride, v // stride, tx, ty)
                if forward:
                    if size_f == kf.shape[0]:
                        return NEED_SPACE, expanded, FORWARD, -1
                    size_f = heap_push(kf, nf, size_f, f, v)
                else:
                    if size_b == kb.shape[0]:
                        return NEED_SPACE, expanded, BACKWARD, -1
                    size_b = heap_push(kb, nb, size_b, f, v)
                mo_v = mo[v]
                # the first meeting counts even at an infinite cost (costs near 1e308 sum
                # past the largest float), as A* still finds such a path
                if (mo_v == other_open or mo_v == other_closed) and \
                        (meet < 0 or ng + go[v] < mu):
                    mu = ng + go[v]
                    meet = v
    if status == NO_PATH and meet >= 0:
        status = FOUND
    return status, expanded, -1, meet


def bidirectional(sg, start: int, goal: int, *, connectivity: int, corner_cutting: bool,
                  hkind: int, max_expansions: int, deadline: float,
                  expanded_mask: bool = False) -> KernelResult:
    """Optimal bidirectional A* on ``sg``, like :func:`planner_core.search.kernel.search`
    (no weight: the stopping rule needs admissible keys)."""
    n = sg.blocked.shape[0]
    moves = sg.moves(connectivity, corner_cutting)
    meet = [-1]
    with pool().take(n) as fw, pool().take(n) as bw:
        def call():
            status, expanded, which, meet[0] = _search(
                moves, sg.cost, sg.stride, start, goal, hkind, sg.min_cost(), max_expansions,
                deadline, fw.g, fw.mark, fw.parent, fw.next_generation(), bw.g, bw.mark,
                bw.parent, bw.next_generation(), *fw.heap, *bw.heap)
            return status, expanded, which

        def grow(which):
            (bw if which == BACKWARD else fw).grow_heap()

        status, expanded = run_with_growth(call, grow)
        path = None
        if status == FOUND:
            head = trace(fw.parent, start, meet[0])
            # the backward search's parents lead from the meeting node to the goal
            tail = trace(bw.parent, goal, meet[0])[::-1]
            path = np.concatenate([head, tail[1:]])
        mask = (fw.expanded_mask() | bw.expanded_mask()) if expanded_mask else None
        return KernelResult(status, expanded, path, mask)
