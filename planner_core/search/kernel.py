"""The one best-first search skeleton of the grid kernels, and the Python wrapper around it.

Every unidirectional search here — Dijkstra, A*, weighted and the paper's adaptive A*, JPS,
Theta*, and the rows of a cost matrix — is the same loop: pop the best open node, skip it if
closed, close it, stop at the goal (or when every target is settled), count the expansion
and check the budget, then relax its successors: f(v) = g(v) + w(v)·s·h(v) with ``h`` one of
the heuristics of :mod:`.moves`, ``s`` the smallest cell-cost multiplier (so scaled
heuristics stay admissible) and ``w`` a constant or the adaptive ω(v) = ln(1 + e^(d/D)).
What differs is given by two compile-time constants, so each combination compiles to its
own straight-line code (numba inlines :func:`_loop` into each entry, and the branches on the
constants fold away):

- the **successors**: ``GRID`` (the legal moves of the cell, from the grid's move mask),
  ``JUMP`` (jump points, :mod:`.jumps`), ``JUMP_TABLE`` (the same jump points read from a
  precomputed table, :mod:`.jump_table`; ``rows`` carries the table) or ``ANY_ANGLE``
  (Theta*: a successor takes its grandparent as parent when the segment has line of sight,
  :mod:`.line_of_sight`; ``rows`` carries the clearance edges);
- the **open list**: ``RADIX`` (:mod:`.radix`) when keys never decrease (weight 1 and a
  consistent heuristic), several times faster than a binary heap, popping equal keys newest
  first; or ``HEAP`` (:mod:`.heap`) plus a LIFO stack for successors whose f equals that of
  the node being expanded (within 1e-9): they are next in line anyway, so they skip the
  heap, which is still consulted first whenever its top is smaller. Both break ties towards
  deeper nodes.

Parents are flat indices (``int32``), so one trace serves every kernel. Open lists do not
grow inside the loop (numba ran every iteration several times slower when arrays could be
reassigned in it): a full list returns ``NEED_SPACE`` with which array to grow, and
:func:`run_with_growth` grows it and searches again.
"""
from __future__ import annotations

from typing import Callable, NamedTuple

import numpy as np
from numba import njit

from .heap import EPS, heap_pop, heap_push
from .jump_table import jump_plus
from .jumps import jump, successor_dirs, octile
from .line_of_sight import visible_kernel
from .moves import (DX, DY, FOUND, H_EUCLIDEAN, H_OCTILE, H_ZERO, NEED_SPACE, NO_PATH,
                    adaptive_weight, budget_spent, distance, grid_successor, heuristic, improve,
                    offsets, step_cost)
from .radix import BUCKETS, radix_pop, radix_push
from .workspace import Workspace, pool

GRID, JUMP, ANY_ANGLE, JUMP_TABLE = 0, 1, 2, 3
RADIX, HEAP = 0, 1
#: which array a kernel asks :func:`run_with_growth` to grow
GROW_QUEUE, GROW_STACK = 0, 1

_NO_TARGETS = np.empty(0, np.int64)
_NO_FLOATS = np.empty(0, np.float64)


class KernelResult(NamedTuple):
    """What a search returns: a status of :mod:`.moves`, the number of expanded nodes, the
    flat indices of the path (None unless FOUND) and, when asked for, the bool mask of
    the cells the search closed (padded, flat)."""
    status: int
    expanded: int
    path: np.ndarray | None
    expanded_mask: np.ndarray | None


def run_with_growth(call: Callable[[], tuple[int, int, int]],
                    grow: Callable[[int], None]) -> tuple[int, int]:
    """``call()`` until its kernel stops asking for space; ``grow(which)`` enlarges the
    array it named. Returns ``(status, expanded)``."""
    while True:
        status, expanded, which = call()
        if status != NEED_SPACE:
            return status, expanded
        grow(which)


@njit(cache=True, nogil=True, inline="always")
def _loop(queue, succ, moves, blocked, cost, field, rows, cols, stride, radius,
          corner_cutting, start, goal, targets, out, hkind, weight, adaptive, hscale,
          max_expansions, deadline, g, mark, parent, gen, heap, radix):
    # (numba inlines functions of at most 30 arguments: the open lists come as tuples)
    hkeys, hnodes, stack = heap
    rkeys, rnodes, rnexts = radix
    opened = np.uint32(gen)
    closed = np.uint32(gen + 1)
    off = offsets(stride)
    gx, gy = goal % stride, goal // stride
    sx, sy = start % stride, start // stride
    span = np.sqrt((sx - gx) ** 2 + (sy - gy) ** 2)
    dirs = np.empty((8, 2), np.int64)
    head = np.full(BUCKETS, -1, np.int64)
    count = np.zeros(BUCKETS, np.int64)
    fbuf = np.zeros(1, np.float64)
    bits = fbuf.view(np.uint64)
    last = np.uint64(0)
    free, used, live = -1, 0, 0
    size, top, stack_f, fu = 0, 0, 0.0, 0.0
    g[start] = 0.0
    mark[start] = opened
    parent[start] = -1
    if queue == RADIX:
        free, used = radix_push(rkeys, rnodes, rnexts, head, count, free, used, last,
                                np.uint64(0), start)
        live = 1
    else:
        size = heap_push(hkeys, hnodes, 0, 0.0, start)
    left = targets.shape[0]
    expanded = 0
    status = NO_PATH if left == 0 else FOUND   # targets left unreached stay at inf
    while True:
        if queue == RADIX:
            if live == 0:
                break
            u, free, last = radix_pop(rkeys, rnodes, rnexts, head, count, free, last)
            live -= 1
        elif top > 0 and (size == 0 or stack_f <= hkeys[0] + EPS):
            top -= 1
            u = stack[top]
            fu = stack_f
        elif size > 0:
            u, fu, size = heap_pop(hkeys, hnodes, size)
        else:
            break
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
                    break
        expanded += 1
        spent = budget_spent(expanded, max_expansions, deadline)
        if spent != FOUND:
            status = spent
            break
        gu = g[u]
        ux, uy = u % stride, u // stride
        pu = parent[u]
        legal = moves[u]
        n = 8
        if succ == JUMP or succ == JUMP_TABLE:
            n = successor_dirs(blocked, stride, u, pu, dirs)
        for k in range(n):
            if succ == JUMP or succ == JUMP_TABLE:
                if succ == JUMP:
                    v = jump(blocked, rows, cols, stride, u, dirs[k, 0], dirs[k, 1], goal)
                else:
                    v = jump_plus(rows, stride, u, dirs[k, 0], dirs[k, 1], goal)
                if v < 0 or mark[v] == closed:
                    continue
                vx, vy = v % stride, v // stride
                ng = gu + octile(ux, uy, vx, vy)
                par = u
            else:
                v = grid_successor(legal, off, mark, closed, u, k)
                if v < 0:
                    continue
                vx, vy = ux + DX[k], uy + DY[k]
                par = u
                if succ == ANY_ANGLE:
                    if pu >= 0 and visible_kernel(blocked, field, rows, radius, stride, pu, v,
                                                  corner_cutting):
                        par = pu
                        ng = g[pu] + distance(pu % stride, pu // stride, vx, vy)
                    else:
                        ng = gu + distance(ux, uy, vx, vy)
                else:
                    ng = gu + step_cost(cost, u, v, k)
            if improve(g, mark, parent, opened, v, ng, par):
                w = adaptive_weight(vx, vy, gx, gy, span) if adaptive else weight
                f = ng + w * hscale * heuristic(hkind, vx, vy, gx, gy)
                # push (written out here: a helper taking the queue arrays cost a call
                # per push, which made the radix searches ten times slower)
                if queue == RADIX:
                    if free < 0 and used == rkeys.shape[0]:
                        return NEED_SPACE, expanded, GROW_QUEUE
                    fbuf[0] = f
                    free, used = radix_push(rkeys, rnodes, rnexts, head, count, free, used,
                                            last, bits[0], v)
                    live += 1
                elif abs(f - fu) <= EPS and (top == 0 or abs(f - stack_f) <= EPS):
                    if top == stack.shape[0]:
                        return NEED_SPACE, expanded, GROW_STACK
                    stack[top] = v
                    top += 1
                    stack_f = fu
                else:
                    if size == hkeys.shape[0]:
                        return NEED_SPACE, expanded, GROW_QUEUE
                    size = heap_push(hkeys, hnodes, size, f, v)
    return status, expanded, -1


# One compiled entry per (open list, successors) combination in use; the arrays a
# combination does not use are empty (allocated here: numba's global arrays are read-only).
@njit(cache=True, nogil=True)
def _grid_radix(moves, cost, stride, start, goal, targets, out, hkind, hscale,
                max_expansions, deadline, g, mark, parent, gen, rkeys, rnodes, rnexts):
    bits, no_f, no_i = np.empty((0, 0), np.uint64), np.empty(0, np.float64), np.empty(0, np.int64)
    return _loop(RADIX, GRID, moves, moves, cost, moves, bits, bits, stride, 0.0, False,
                 start, goal, targets, out, hkind, 1.0, False, hscale, max_expansions,
                 deadline, g, mark, parent, gen, (no_f, no_i, no_i), (rkeys, rnodes, rnexts))


@njit(cache=True, nogil=True)
def _grid_heap(moves, cost, stride, start, goal, hkind, weight, adaptive, hscale,
               max_expansions, deadline, g, mark, parent, gen, hkeys, hnodes, stack):
    bits, no_f, no_i = np.empty((0, 0), np.uint64), np.empty(0, np.float64), np.empty(0, np.int64)
    return _loop(HEAP, GRID, moves, moves, cost, moves, bits, bits, stride, 0.0, False, start,
                 goal, no_i, no_f, hkind, weight, adaptive, hscale, max_expansions, deadline,
                 g, mark, parent, gen, (hkeys, hnodes, stack), (np.empty(0, np.uint64), no_i, no_i))


@njit(cache=True, nogil=True)
def _jump_radix(blocked, rows, cols, stride, start, goal, max_expansions, deadline, g, mark,
                parent, gen, rkeys, rnodes, rnexts):
    no_f, no_i = np.empty(0, np.float64), np.empty(0, np.int64)
    return _loop(RADIX, JUMP, blocked, blocked, no_f, blocked, rows, cols, stride, 0.0, False,
                 start, goal, no_i, no_f, H_OCTILE, 1.0, False, 1.0, max_expansions, deadline,
                 g, mark, parent, gen, (no_f, no_i, no_i), (rkeys, rnodes, rnexts))


@njit(cache=True, nogil=True)
def _jump_table_radix(blocked, table, stride, start, goal, max_expansions, deadline, g, mark,
                      parent, gen, rkeys, rnodes, rnexts):
    no_f, no_i = np.empty(0, np.float64), np.empty(0, np.int64)
    return _loop(RADIX, JUMP_TABLE, blocked, blocked, no_f, blocked, table, table, stride, 0.0,
                 False, start, goal, no_i, no_f, H_OCTILE, 1.0, False, 1.0, max_expansions,
                 deadline, g, mark, parent, gen, (no_f, no_i, no_i), (rkeys, rnodes, rnexts))


@njit(cache=True, nogil=True)
def _any_angle_heap(moves, blocked, field, edges, radius, stride, corner_cutting, start, goal,
                    max_expansions, deadline, g, mark, parent, gen, hkeys, hnodes, stack):
    bits, no_f, no_i = np.empty((0, 0), np.uint64), np.empty(0, np.float64), np.empty(0, np.int64)
    return _loop(HEAP, ANY_ANGLE, moves, blocked, no_f, field, edges, bits, stride, radius,
                 corner_cutting, start, goal, no_i, no_f, H_EUCLIDEAN, 1.0, False, 1.0,
                 max_expansions, deadline, g, mark, parent, gen, (hkeys, hnodes, stack),
                 (np.empty(0, np.uint64), no_i, no_i))


@njit(cache=True, nogil=True)
def trace(parent, start, goal):
    """Flat indices from ``start`` to ``goal`` following ``parent`` links."""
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


@njit(cache=True, nogil=True)
def trace_lines(parent, stride, start, goal):
    """Cells from start to goal when parent links join points on one straight or diagonal
    line (jump points): every cell on the lines between them."""
    count = 1
    v = goal
    while v != start:
        p = parent[v]
        count += max(abs(v % stride - p % stride), abs(v // stride - p // stride))
        v = p
    out = np.empty(count, np.int64)
    i = count - 1
    v = goal
    out[i] = v
    while v != start:
        p = parent[v]
        ddx, ddy = v % stride - p % stride, v // stride - p // stride
        step = ((ddx > 0) - (ddx < 0)) + ((ddy > 0) - (ddy < 0)) * stride
        c = v
        while c != p:
            c -= step
            i -= 1
            out[i] = c
        v = p
    return out


def _grower(ws: Workspace, queue: int) -> Callable[[int], None]:
    def grow(which: int) -> None:
        if which == GROW_STACK:
            ws.grow_stack()
        elif queue == RADIX:
            ws.grow_radix()
        else:
            ws.grow_heap()
    return grow


def search(sg, start: int, goal: int, *, succ: int, queue: int, connectivity: int = 8,
           corner_cutting: bool = False, hkind: int = H_OCTILE, weight: float = 1.0,
           adaptive: bool = False, max_expansions: int, deadline: float,
           expanded_mask: bool = False) -> KernelResult:
    """Search ``sg`` (a :class:`planner_core.search_grid.SearchGrid`) from flat index ``start`` to
    ``goal``. ``deadline`` is a ``time.perf_counter()`` value, or 0 for none."""
    with pool().take(sg.blocked.shape[0]) as ws:
        if succ == JUMP:
            rows, cols = sg.bitsets()

            def call():
                return _jump_radix(sg.blocked, rows, cols, sg.stride, start, goal,
                                   max_expansions, deadline, ws.g, ws.mark, ws.parent,
                                   ws.next_generation(), *ws.radix)
        elif succ == JUMP_TABLE:
            table = sg.jump_table()

            def call():
                return _jump_table_radix(sg.blocked, table, sg.stride, start, goal,
                                         max_expansions, deadline, ws.g, ws.mark, ws.parent,
                                         ws.next_generation(), *ws.radix)
        elif succ == ANY_ANGLE:
            moves = sg.moves(connectivity, corner_cutting)
            field, edges = sg.clearance_field(), sg.clearance_edges()

            def call():
                return _any_angle_heap(moves, sg.blocked, field, edges, sg.radius, sg.stride,
                                       corner_cutting, start, goal, max_expansions, deadline,
                                       ws.g, ws.mark, ws.parent, ws.next_generation(),
                                       *ws.heap, ws.stack)
        elif queue == RADIX:
            moves = sg.moves(connectivity, corner_cutting)

            def call():
                return _grid_radix(moves, sg.cost, sg.stride, start, goal, _NO_TARGETS,
                                   _NO_FLOATS, hkind, sg.min_cost(), max_expansions, deadline,
                                   ws.g, ws.mark, ws.parent, ws.next_generation(), *ws.radix)
        else:
            moves = sg.moves(connectivity, corner_cutting)

            def call():
                return _grid_heap(moves, sg.cost, sg.stride, start, goal, hkind, weight,
                                  adaptive, sg.min_cost(), max_expansions, deadline, ws.g,
                                  ws.mark, ws.parent, ws.next_generation(), *ws.heap,
                                  ws.stack)
        status, expanded = run_with_growth(call, _grower(ws, queue))
        path = None
        if status == FOUND:
            path = (trace_lines(ws.parent, sg.stride, start, goal)
                    if succ in (JUMP, JUMP_TABLE)
                    else trace(ws.parent, start, goal))
        return KernelResult(status, expanded, path, ws.expanded_mask() if expanded_mask else None)


def distances_to(sg, source: int, targets, *, connectivity: int, corner_cutting: bool,
                 max_expansions: int, deadline: float) -> tuple[int, int, np.ndarray]:
    """``(status, expanded, distances)``: the shortest path cost from flat ``source`` to
    each flat index of ``targets`` (inf where unreachable), one Dijkstra that stops once
    every target is settled (a row of a cost matrix)."""
    targets = np.asarray(targets, np.int64)
    uniq, inverse = np.unique(targets, return_inverse=True)
    dist = np.full(uniq.shape[0], np.inf)
    moves = sg.moves(connectivity, corner_cutting)
    with pool().take(sg.blocked.shape[0]) as ws:
        def call():
            dist[:] = np.inf
            return _grid_radix(moves, sg.cost, sg.stride, source, -1, uniq, dist, H_ZERO, 1.0,
                               max_expansions, deadline, ws.g, ws.mark, ws.parent,
                               ws.next_generation(), *ws.radix)
        status, expanded = run_with_growth(call, _grower(ws, RADIX))
    return status, expanded, dist[inverse]
