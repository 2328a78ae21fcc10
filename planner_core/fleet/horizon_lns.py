"""LNS over the robots' paths across a horizon of ``H`` actions (WPPL's windowed LNS: Jiang
et al., LoRR 2023, DiligentPanda/MAPF-LRR2023 ``src/LNS/``), in the rotation model.

Every robot holds ``H`` actions (:data:`F`/:data:`R`/:data:`C`/:data:`W`); the joint paths
are conflict-free at every time (no two robots on one cell, none crossing one edge, and
without ``follow`` none entering a cell another stood on the action before). A path's
cost, in the guidance's units (:mod:`.guidance`: a forward move its ``costs[v, h]``, a
turn or a wait 1), is what its actions cost until it first stands on the robot's goal,
or, when it never does within the horizon, all its actions plus the heading-aware table's
cost from the state it ends in (:mod:`.goal_tables`). A robot without a goal costs 0.

Each LNS iteration takes a neighbourhood of :data:`GROUP` robots, either random or those
standing nearest a robot that runs late (its cost above its table's), with the two
chosen adaptively by what they gained (Li et al., MAPF-LNS, AAAI 2021), and plans them
again one after another in a random order by space-time A* over ``(time, vertex,
heading, reached)`` against the others' paths. The new paths stand unless their total
cost is higher. Kernels only: numba, the GIL released.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from ..search.heap import heap_pop, heap_push
from ..search.moves import now
from .guidance import TURN
from .models import F, ROTATION, W, successor

#: robots replanned together per LNS iteration (WPPL's neighbour size)
GROUP = 8
#: the cost of a robot that cannot reach its goal from where it ends (any larger cost)
FAR = 1 << 20
#: how much of an iteration's gain moves a neighbourhood kind's weight (ALNS's reaction)
REACTION = 0.1
ACCEPTED, FAILED = 0, 1


@njit(cache=True, nogil=True, inline="always")
def _edge(v, h, u):
    """The id of the edge crossed moving from ``v`` heading ``h`` to ``u`` (either way)."""
    return v * 2 + h if h < 2 else u * 2 + (h - 2)


@njit(cache=True, nogil=True, inline="always")
def _left(slab, slot, unreachable, v, h):
    """The table's cost from state ``(v, h)`` to the goal of table ``slot``."""
    d = np.int64(slab[slot, v * 4 + h])
    return FAR if d == unreachable else d


@njit(cache=True, nogil=True)
def trace(nbrs, costs, pos, head, act, goal, slot, slab, unreachable, cell, edge):
    """Per robot the vertex after each of its actions ``act[r, t]`` (``cell[r, t]``) and
    the edge it crosses (``edge[r, t]``, -1: none); returns the robots' costs (``FAR`` *
    ``H`` for a path that leaves the cells)."""
    n, hz = act.shape
    cost = np.zeros(n, np.int64)
    for r in range(n):
        v, h = pos[r], head[r]
        g = np.int64(0)
        done = slot[r] < 0 or v == goal[r]
        for t in range(hz):
            a = act[r, t]
            u, h2 = successor(ROTATION, nbrs, v, h, a)
            if u < 0:
                g, done, u, h2 = FAR * hz, True, v, h
            if not done:
                g += np.int64(costs[v, h]) if a == F else (TURN if a != W else 1)
            edge[r, t] = _edge(v, h, u) if u != v else -1
            cell[r, t] = u
            v, h = u, h2
            if u == goal[r]:
                done = True
        cost[r] = g if done else g + _left(slab, slot[r], unreachable, v, h)
    return cost


@njit(cache=True, nogil=True, inline="always")
def _mark(r, cell, edge, used_pos, used_edge, who):
    """Mark (``who`` = r) or clear (``who`` = -1) robot ``r``'s cells and edges."""
    for t in range(cell.shape[1]):
        used_pos[cell[r, t], t] = who
        e = edge[r, t]
        if e >= 0:
            used_edge[e, t] = who


@njit(cache=True, nogil=True)
def occupancy(cell, edge, n_vertices):
    """``used_pos[v, t]`` and ``used_edge[e, t]``: the robot there after action t, or -1."""
    n, hz = cell.shape
    used_pos = np.full((n_vertices, hz), -1, np.int32)
    used_edge = np.full((2 * n_vertices, hz), -1, np.int32)
    for r in range(n):
        _mark(r, cell, edge, used_pos, used_edge, r)
    return used_pos, used_edge


@njit(cache=True, nogil=True, inline="always")
def _free(r, v, h, u, t, used_pos, used_edge, occ_now, follow):
    """Whether robot ``r`` may go from ``v`` (heading ``h``) to ``u`` at action ``t``."""
    if used_pos[u, t] >= 0 and used_pos[u, t] != r:
        return False
    if u != v:
        e = _edge(v, h, u)
        if used_edge[e, t] >= 0 and used_edge[e, t] != r:
            return False
        if not follow:
            before = occ_now[u] if t == 0 else used_pos[u, t - 1]
            if before >= 0 and before != r:
                return False
            if used_pos[v, t] >= 0 and used_pos[v, t] != r:
                return False
    return True


@njit(cache=True, nogil=True)
def astar(r, nbrs, costs, pos, head, goal, slot, slab, unreachable, used_pos, used_edge,
          occ_now, follow, fixed, ws, out, deadline):
    """Robot ``r``'s cheapest path of ``H`` actions (``out``) that the others' marks leave
    free, ``fixed[r]`` >= 0 its first action; returns its cost, or -1 when there is none
    (or its open list would outgrow ``ws``, or ``deadline`` passed: the clock's seconds,
    0 none). ``ws``: the search's arrays ``(best g, stamp, parent, action, heap keys, heap
    nodes, stamp counter)`` over ``(H + 1) * V * 8`` states (:func:`workspace`)."""
    best, seen, parent, pact, keys, nodes, counter = ws
    counter[0] += 1
    stamp = counter[0]
    hz = out.shape[0]
    nv = nbrs.shape[0]
    has_goal = slot[r] >= 0
    v0, h0 = pos[r], head[r]
    d0 = 1 if (not has_goal or v0 == goal[r]) else 0
    s0 = ((0 * nv + v0) * 4 + h0) * 2 + d0
    best[s0], seen[s0], parent[s0] = 0, stamp, -1
    h_start = 0 if d0 else _left(slab, slot[r], unreachable, v0, h0)
    size = heap_push(keys, nodes, 0, float(h_start * (hz + 1) + hz), s0)
    pops = 0
    while size > 0:
        s, key, size = heap_pop(keys, nodes, size)
        pops += 1
        if (pops & 255) == 0 and deadline > 0.0 and now() > deadline:
            return -1
        t = s // (nv * 8)
        rest = s - t * nv * 8
        v, h, done = rest // 8, (rest // 2) % 4, rest % 2
        g = np.int64(best[s])
        if t == hz:
            for k in range(hz - 1, -1, -1):
                out[k] = pact[s]
                s = parent[s]
            return g if done else g + _left(slab, slot[r], unreachable, v, h)
        lo, hi = (fixed[r], fixed[r] + 1) if (t == 0 and fixed[r] >= 0) else (0, 4)
        for a in range(lo, hi):
            u, h2 = successor(ROTATION, nbrs, v, h, a)
            if u < 0 or not _free(r, v, h, u, t, used_pos, used_edge, occ_now, follow):
                continue
            c = 0 if done else (np.int64(costs[v, h]) if a == F else (TURN if a != W else 1))
            d2 = 1 if (done or u == goal[r]) else 0
            rem = 0 if d2 else _left(slab, slot[r], unreachable, u, h2)
            if rem >= FAR:
                continue
            s2 = (((t + 1) * nv + u) * 4 + h2) * 2 + d2
            g2 = g + c
            if seen[s2] == stamp and best[s2] <= g2:
                continue
            seen[s2], best[s2], parent[s2], pact[s2] = stamp, g2, s, a
            if size == keys.shape[0]:
                return -1
            size = heap_push(keys, nodes, size, float((g2 + rem) * (hz + 1) + hz - t - 1),
                             s2)
    return -1


def workspace(n_vertices: int, horizon: int, heap: int = 1 << 16):
    """The arrays one thread's searches reuse (:func:`astar`)."""
    states = (horizon + 1) * n_vertices * 8
    keys, nodes = np.empty(heap, np.float64), np.empty(heap, np.int64)
    return (np.zeros(states, np.int32), np.zeros(states, np.int64),
            np.zeros(states, np.int32), np.zeros(states, np.int8), keys, nodes,
            np.zeros(1, np.int64))


@njit(cache=True, nogil=True, inline="always")
def _xorshift(x):
    x ^= x << np.uint64(13)
    x ^= x >> np.uint64(7)
    x ^= x << np.uint64(17)
    return x


@njit(cache=True, nogil=True)
def _near(r0, nbrs, pos, occ_now, group, queue, seen, stamp):
    """Up to ``group`` robots standing nearest robot ``r0`` (breadth-first over the cells
    from its own, itself first), into ``group``; returns how many."""
    n_found, head, tail = 0, 0, 1
    queue[0] = pos[r0]
    seen[pos[r0]] = stamp
    while head < tail and n_found < group.shape[0]:
        v = queue[head]
        head += 1
        if occ_now[v] >= 0:
            group[n_found] = occ_now[v]
            n_found += 1
        for d in range(4):
            u = nbrs[v, d]
            if u >= 0 and seen[u] != stamp:
                seen[u] = stamp
                queue[tail] = u
                tail += 1
    return n_found


@njit(cache=True, nogil=True)
def improve(seed, iterations, nbrs, costs, pos, head, goal, slot, slab, unreachable, act,
            cell, edge, cost, used_pos, used_edge, occ_now, follow, fixed, late, ws,
            deadline):
    """Up to ``iterations`` LNS iterations on the joint paths ``act`` (and their ``cell``,
    ``edge``, ``cost``, marks), each kept unless the group's cost rises; ``late``:
    each robot's cost above its table's now (the neighbourhoods around a late robot pick
    it by this). Stops at ``deadline``; returns the iterations made."""
    n, hz = act.shape
    x = np.uint64(seed) * np.uint64(2654435761) + np.uint64(1)
    weight = np.ones(2, np.float64)
    group = np.empty(min(GROUP, n), np.int64)
    old = np.empty((group.shape[0], hz), np.int64)
    queue = np.empty(nbrs.shape[0], np.int64)
    seen = np.zeros(nbrs.shape[0], np.int64)
    path = np.empty(hz, np.int64)
    new_cost = np.empty(group.shape[0], np.int64)
    taken = np.zeros(n, np.int64)
    for it in range(iterations):
        if deadline > 0.0 and now() > deadline:
            return it
        x = _xorshift(x)
        kind = 0 if float(x % np.uint64(1 << 20)) / (1 << 20) * (weight[0] + weight[1]) \
            < weight[0] else 1
        if kind == 0:                                  # random robots, distinct
            m = 0
            while m < group.shape[0]:
                x = _xorshift(x)
                r = np.int64(x % np.uint64(n))
                if taken[r] != it + 1:
                    taken[r] = it + 1
                    group[m] = r
                    m += 1
        else:                                          # around the later of two robots
            x = _xorshift(x)
            a = np.int64(x % np.uint64(n))
            x = _xorshift(x)
            b = np.int64(x % np.uint64(n))
            m = _near(a if late[a] >= late[b] else b, nbrs, pos, occ_now, group, queue,
                      seen, it + 1)
        for i in range(m - 1, 0, -1):                  # a random order
            x = _xorshift(x)
            j = np.int64(x % np.uint64(i + 1))
            group[i], group[j] = group[j], group[i]
        before = np.int64(0)
        for i in range(m):
            r = group[i]
            before += cost[r]
            old[i] = act[r]
            _mark(r, cell, edge, used_pos, used_edge, -1)
        after = np.int64(0)
        ok = True
        placed = 0
        for i in range(m):
            r = group[i]
            c = astar(r, nbrs, costs, pos, head, goal, slot, slab, unreachable, used_pos,
                      used_edge, occ_now, follow, fixed, ws, path, deadline)
            if c < 0:
                ok = False
                break
            act[r] = path
            _retrace(r, nbrs, pos, head, act, cell, edge)
            _mark(r, cell, edge, used_pos, used_edge, r)
            new_cost[i] = c
            after += c
            placed += 1
            if after > before:                     # ties stand: moves on a plateau
                ok = False
                break
        if ok:
            for i in range(m):
                cost[group[i]] = new_cost[i]
        else:
            for i in range(placed):
                _mark(group[i], cell, edge, used_pos, used_edge, -1)
            for i in range(m):
                r = group[i]
                act[r] = old[i]
                _retrace(r, nbrs, pos, head, act, cell, edge)
                _mark(r, cell, edge, used_pos, used_edge, r)
        gain = float(before - after) if ok else 0.0
        weight[kind] = (1.0 - REACTION) * weight[kind] + REACTION * gain
        weight[kind] = max(weight[kind], 1e-3)
    return iterations


@njit(cache=True, nogil=True)
def _retrace(r, nbrs, pos, head, act, cell, edge):
    """Robot ``r``'s cells and edges again from its actions."""
    v, h = pos[r], head[r]
    for t in range(act.shape[1]):
        u, h2 = successor(ROTATION, nbrs, v, h, act[r, t])
        edge[r, t] = _edge(v, h, u) if u != v else -1
        cell[r, t] = u
        v, h = u, h2
