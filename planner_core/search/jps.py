"""Jump Point Search (Harabor & Grastien 2011) for 8-connected uniform-cost grids where a
diagonal step needs both orthogonal neighbours free (no corner cutting).

Without corner cutting the forced-neighbour rules are not the 2011 paper's: a diagonal
move has no forced neighbours of its own (it cannot pass a corner), and a straight move
east at (x, y) is forced to turn when (x, y∓1) is free but (x-1, y∓1) is blocked — the
diagonal around that corner is illegal, so the cell beside can only be reached through
(x, y). Diagonal jumps stop where a straight jump from them finds a jump point. Jump
points joined by a parent link are always on one straight or diagonal line, so the cost
between them is their octile distance and the path expands back to cells exactly. The
result is optimal (same length as A*), with far fewer heap operations.
"""
import numpy as np
from numba import njit

from .heap import grow, heap_pop, heap_push
from .moves import EXPANSION_LIMIT, FOUND, NO_PATH, SQRT2, TIMED_OUT, now
from .workspace import POOL


@njit(cache=True, inline="always")
def _octile(a, b, stride):
    dx = abs(a % stride - b % stride)
    dy = abs(a // stride - b // stride)
    return max(dx, dy) + (SQRT2 - 1.0) * min(dx, dy)


@njit(cache=True)
def _jump_straight(blocked, stride, cur, step, side, goal):
    """Scan from ``cur`` along ``step`` (±1 or ±stride); ``side`` is the perpendicular
    offset. Returns the first jump point, or -1 at a wall."""
    while True:
        nxt = cur + step
        if blocked[nxt]:
            return -1
        cur = nxt
        if cur == goal:
            return cur
        if (not blocked[cur + side] and blocked[cur + side - step]) or (
                not blocked[cur - side] and blocked[cur - side - step]):
            return cur


@njit(cache=True)
def _jump(blocked, stride, cur, dx, dy, goal):
    """Jump from ``cur`` in direction (dx, dy); -1 when nothing is found."""
    if dx != 0 and dy != 0:
        sy = dy * stride
        while True:
            if blocked[cur + dx] or blocked[cur + sy] or blocked[cur + dx + sy]:
                return -1
            cur = cur + dx + sy
            if cur == goal:
                return cur
            if (_jump_straight(blocked, stride, cur, dx, stride, goal) >= 0
                    or _jump_straight(blocked, stride, cur, sy, 1, goal) >= 0):
                return cur
    if dx != 0:
        return _jump_straight(blocked, stride, cur, dx, stride, goal)
    return _jump_straight(blocked, stride, cur, dy * stride, 1, goal)


@njit(cache=True)
def _successor_dirs(blocked, stride, u, parent, out):
    """Directions (dx, dy) worth jumping in from ``u``, pruned by the move that reached it;
    returns how many were written to ``out``."""
    n = 0
    if parent < 0:
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                if dx == 0 and dy == 0:
                    continue
                out[n, 0] = dx
                out[n, 1] = dy
                n += 1
        return n
    ddx = u % stride - parent % stride
    ddy = u // stride - parent // stride
    dx = (ddx > 0) - (ddx < 0)
    dy = (ddy > 0) - (ddy < 0)
    if dx != 0 and dy != 0:
        free_v = not blocked[u + dy * stride]
        free_h = not blocked[u + dx]
        if free_v:
            out[n, 0], out[n, 1] = 0, dy
            n += 1
        if free_h:
            out[n, 0], out[n, 1] = dx, 0
            n += 1
        if free_v and free_h:
            out[n, 0], out[n, 1] = dx, dy
            n += 1
        return n
    # straight: onwards, plus both sides and the diagonals past them (forced or not: the
    # pruning stays conservative, the jumps decide)
    if dx != 0:
        ahead = not blocked[u + dx]
        for s in (-1, 1):
            if not blocked[u + s * stride]:
                out[n, 0], out[n, 1] = 0, s
                n += 1
                if ahead:
                    out[n, 0], out[n, 1] = dx, s
                    n += 1
        if ahead:
            out[n, 0], out[n, 1] = dx, 0
            n += 1
        return n
    ahead = not blocked[u + dy * stride]
    for s in (-1, 1):
        if not blocked[u + s]:
            out[n, 0], out[n, 1] = s, 0
            n += 1
            if ahead:
                out[n, 0], out[n, 1] = s, dy
                n += 1
    if ahead:
        out[n, 0], out[n, 1] = 0, dy
        n += 1
    return n


@njit(cache=True, nogil=True)
def _search(blocked, stride, start, goal, max_expansions, deadline, g, mark, parent, gen,
            keys, nodes):
    opened = np.uint32(gen)
    closed = np.uint32(gen + 1)
    dirs = np.empty((8, 2), np.int64)
    g[start] = 0.0
    mark[start] = opened
    parent[start] = -1
    size = heap_push(keys, nodes, 0, _octile(start, goal, stride), start)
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
        if expanded >= max_expansions:
            status = EXPANSION_LIMIT
            break
        if deadline > 0.0 and (expanded & 255) == 0 and now() > deadline:
            status = TIMED_OUT
            break
        k = _successor_dirs(blocked, stride, u, parent[u], dirs)
        gu = g[u]
        for i in range(k):
            jp = _jump(blocked, stride, u, dirs[i, 0], dirs[i, 1], goal)
            if jp < 0 or mark[jp] == closed:
                continue
            ng = gu + _octile(u, jp, stride)
            if mark[jp] != opened or ng < g[jp] - 1e-12:
                g[jp] = ng
                parent[jp] = u
                mark[jp] = opened
                if size == keys.shape[0]:
                    keys, nodes = grow(keys, nodes)
                size = heap_push(keys, nodes, size, ng + _octile(jp, goal, stride), jp)
    return status, expanded, keys, nodes


@njit(cache=True)
def _expand_path(parent, stride, start, goal):
    """Cells from start to goal: the jump points and every cell on the lines between."""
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


def jps(sg, start, goal, *, max_expansions, deadline, want_closed=False):
    """JPS on ``sg`` (uniform cost, 8-connected, no corner cutting); returns like
    ``best_first``. ``expanded`` counts expanded jump points."""
    with POOL.take(sg.blocked.shape[0]) as ws:
        gen = ws.next_generation()
        parent = ws.parent
        status, expanded, *heap = _search(sg.blocked, sg.stride, start, goal, max_expansions,
                                          deadline, ws.g, ws.mark, parent, gen, *ws.heap)
        ws.heap = tuple(heap)
        path = _expand_path(parent, sg.stride, start, goal) if status == FOUND else None
        return status, expanded, path, ws.closed() if want_closed else None
