"""Space-time A*: one robot's timed path among other robots' timed paths, compiled.

Other robots live in an :func:`occupancy` table: a hash from ``(t, vertex)`` to robot over
their paths (memory linear in robots x makespan), with each robot's goal held from its
arrival on (an arrived robot stays and still blocks it). A path may be searched against
that table as hard obstacles (prioritized planning, LNS), against constraints (CBS:
forbidden vertices and moves of this robot at given steps) and, as a tie-break only,
against another table of soft obstacles (CBS's conflict-avoidance table).

Costs are unit steps; in ``LOSS`` mode a wait on the goal is free (sum of loss), in ``SOC``
mode every step until the final arrival counts (sum of costs). After the last step any
table or constraint mentions, the world is static and states differing only in time are
merged, so a search ends; it also ends at ``max_states`` or the deadline.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from ..search.heap import heap_pop, heap_push
from ..search.moves import now

LOSS, SOC = 0, 1
EMPTY, TOMB = -1, -2
#: a robot's goal held "from never"
NEVER = 2 ** 62


# -- the occupancy table -------------------------------------------------------------

@njit(cache=True)
def occupancy(n_vertices, entries):
    """An empty table for ``entries`` (t, vertex) pairs: ``(keys, robots, used, goal_from,
    goal_owner)``; ``used[0]`` counts live and deleted slots."""
    size = 1024
    while size < 2 * entries:
        size *= 2
    return (np.full(size, EMPTY, np.int64), np.full(size, -1, np.int32),
            np.zeros(1, np.int64), np.full(n_vertices, NEVER, np.int64),
            np.full(n_vertices, -1, np.int32))


@njit(cache=True, inline="always")
def slot(key, mask):
    """The home slot of ``key``: its low bits. Keys ``t * V + v`` of neighbouring cells and
    steps then share cache lines, and a table at most half full is loaded evenly (keys of
    one step fill a run of slots no denser than robots fill the graph)."""
    return key & mask


@njit(cache=True, inline="always")
def lookup(keys, values, key):
    """The value stored under ``key`` in an open-addressing table (``keys``, ``values``),
    or -1."""
    return _get(keys, values, key)


@njit(cache=True, inline="always")
def _find(keys, key):
    """The slot holding ``key``, or -1."""
    mask = keys.shape[0] - 1
    s = slot(key, mask)
    while True:
        k = keys[s]
        if k == key:
            return s
        if k == EMPTY:
            return -1
        s = (s + 1) & mask


@njit(cache=True, inline="always")
def _get(keys, robots, key):
    s = _find(keys, key)
    return robots[s] if s >= 0 else -1


@njit(cache=True)
def _put(keys, robots, used, key, robot):
    mask = keys.shape[0] - 1
    s = slot(key, mask)
    while keys[s] != EMPTY and keys[s] != TOMB and keys[s] != key:
        s = (s + 1) & mask
    if keys[s] == EMPTY:
        used[0] += 1
    keys[s] = key
    robots[s] = robot


@njit(cache=True)
def _delete(keys, robots, key):
    s = _find(keys, key)
    if s >= 0:
        keys[s] = TOMB
        robots[s] = -1


@njit(cache=True, inline="always")
def _at(keys, robots, goal_from, goal_owner, nv, t, v):
    a = _get(keys, robots, t * nv + v)
    if a >= 0:
        return a
    if goal_from[v] <= t:
        return goal_owner[v]
    return -1


@njit(cache=True)
def at(table, nv, t, v):
    """The robot at vertex ``v`` at step ``t`` (on its path or arrived on its goal), or
    -1."""
    return _at(table[0], table[1], table[3], table[4], nv, t, v)


@njit(cache=True)
def enrol(table, nv, robot, path, arrival, goal):
    """Add ``path[0..arrival]`` of ``robot`` (it then stays on ``goal``). The table must
    have room (:func:`room`)."""
    keys, robots, used = table[0], table[1], table[2]
    for t in range(arrival + 1):
        _put(keys, robots, used, t * nv + path[t], robot)
    table[3][goal] = arrival
    table[4][goal] = robot


@njit(cache=True)
def withdraw(table, nv, path, arrival, goal):
    """Remove a path :func:`enrol` added."""
    keys, robots = table[0], table[1]
    for t in range(arrival + 1):
        _delete(keys, robots, t * nv + path[t])
    table[3][goal] = NEVER
    table[4][goal] = -1


@njit(cache=True)
def room(table, extra):
    """True when ``extra`` more entries keep the table at most half full."""
    return 2 * (table[2][0] + extra) <= table[0].shape[0]


@njit(cache=True)
def rebuilt(nv, paths, arrivals, goals, members, extra):
    """A new table with room for ``extra`` more entries, holding the paths of the robots
    flagged in ``members``."""
    live = 0
    for i in range(paths.shape[0]):
        if members[i]:
            live += arrivals[i] + 1
    out = occupancy(nv, live + extra)
    for i in range(paths.shape[0]):
        if members[i]:
            enrol(out, nv, i, paths[i], arrivals[i], goals[i])
    return out


@njit(cache=True)
def last_visit(table, nv, v, horizon):
    """The last step up to ``horizon`` at which a robot of ``table`` is on ``v`` (-1:
    none)."""
    for t in range(horizon, -1, -1):
        if at(table, nv, t, v) >= 0:
            return t
    return -1


# -- the search ------------------------------------------------------------------------

#: what :func:`plan` returns for arrival: no path within the bound, budget spent, out of
#: scratch (grow it and search again)
NO_PATH, SPENT, FULL = -1, -2, -3


@njit(cache=True)
def scratch(size=4096):
    """Reusable arrays of :func:`plan`: the state table (keys, stamps, best node or
    CLOSED), node pool (vertex, step, cost, soft conflicts, parent), heap (keys, nodes),
    and counters (the stamp, the states expanded so far)."""
    return (np.full(size, EMPTY, np.int64), np.zeros(size, np.int64), np.empty(size, np.int32),
            np.empty(size, np.int32), np.empty(size, np.int32), np.empty(size, np.int64),
            np.empty(size, np.int32), np.empty(size, np.int32), np.empty(size, np.int64),
            np.empty(size, np.int32), np.zeros(2, np.int64))


@njit(cache=True)
def no_constraints():
    """The constraint sets of an unconstrained search: vertex keys and move keys."""
    return (np.full(2, EMPTY, np.int64), np.full(2, EMPTY, np.int64))


def constraint_set(keys) -> np.ndarray:
    """A hash set of int64 ``keys`` (for :func:`plan`'s constraints)."""
    size = 2
    while size < 2 * max(1, len(keys)):
        size *= 2
    out = np.full(size, EMPTY, np.int64)
    _fill_set(out, np.asarray(keys, np.int64))
    return out


@njit(cache=True)
def _fill_set(out, keys):
    mask = out.shape[0] - 1
    for k in keys:
        s = slot(k, mask)
        while out[s] != EMPTY and out[s] != k:
            s = (s + 1) & mask
        out[s] = k


@njit(cache=True, inline="always")
def in_set(keys, key):
    mask = keys.shape[0] - 1
    s = slot(key, mask)
    while True:
        k = keys[s]
        if k == key:
            return True
        if k == EMPTY:
            return False
        s = (s + 1) & mask


@njit(cache=True, inline="always")
def move_key(t, u, d):
    """The constraint key of a move from ``u`` in direction ``d`` at step ``t -> t+1``."""
    return ((t * 2 ** 32 + u) << 3) | d


@njit(cache=True, inline="always")
def _pos(paths, arrivals, j, t):
    return paths[j, t] if t <= arrivals[j] else paths[j, arrivals[j]]


@njit(cache=True, inline="always")
def _order_key(f, conflicts, t):
    """Heap order: lower f, then fewer soft conflicts, then later steps."""
    return ((np.int64(f) << 40) | (np.int64(min(conflicts, 4095)) << 28)
            | np.int64((1 << 28) - 1 - min(t, (1 << 28) - 1)))


#: a state's entry once it is expanded
CLOSED = -2


@njit(cache=True, inline="always")
def _state_slot(ck, cs, st, mask, key):
    """The slot of ``key`` in the search's state table (stamped ``st``), or the free slot
    where it goes."""
    s = slot(key, mask)
    while cs[s] == st and ck[s] != key:
        s = (s + 1) & mask
    return s


@njit(cache=True)
def plan(nbrs, dist, start, goal, table, paths, arrivals, soft, cons_v, cons_e, goal_free,
         horizon, mode, bound, max_states, deadline, ws):
    """The cheapest timed path of one robot from ``start`` (t = 0) to ``goal``.

    ``dist``: its distance to goal per vertex; ``table``: the occupancy of the other
    robots, with their ``paths`` and ``arrivals``: obstacles, or with ``soft`` only a
    tie-break (fewer meetings first); ``cons_v``/``cons_e``: forbidden ``t * V + v`` and
    :func:`move_key` keys; ``goal_free``: first step from which it may stay on its goal
    for good; ``horizon``: the step after which nothing changes; ``bound``: the largest
    cost accepted.

    Returns ``(path, arrival, cost)``, ``arrival`` NO_PATH, SPENT or FULL when there is no
    path.
    """
    nv = nbrs.shape[0]
    o_keys, o_robots, _, o_from, o_owner = table
    o_mask = o_keys.shape[0] - 1
    n_paths = paths.shape[0]
    ck, cs, cn, node_v, node_t, node_g, node_c, node_p, hk, hn, stamp = ws
    stamp[0] += 1
    st = stamp[0]
    mask = ck.shape[0] - 1
    constrained = False
    for key in cons_v:
        constrained |= key != EMPTY
    for key in cons_e:
        constrained |= key != EMPTY
    k = nbrs.shape[1]
    node_v[0] = start
    node_t[0] = 0
    node_g[0] = 0
    node_c[0] = 0
    node_p[0] = -1
    n_nodes = 1
    s = _state_slot(ck, cs, st, mask, start)
    ck[s] = start
    cs[s] = st
    cn[s] = 0
    hk[0] = _order_key(dist[start], 0, 0)
    hn[0] = 0
    size = 1
    result = NO_PATH
    expanded = 0
    while size > 0:
        x, _, size = heap_pop(hk, hn, size)
        u = node_v[x]
        t = node_t[x]
        key = min(t, horizon + 1) * nv + u
        s = key & mask
        while cs[s] == st and ck[s] != key:
            s = (s + 1) & mask
        if cn[s] != x:  # a better node reached this state, or it is closed
            continue
        cn[s] = CLOSED
        expanded += 1
        if u == goal and t >= goal_free:
            result = x
            break
        if expanded >= max_states or (
                deadline > 0.0 and (expanded & 1023) == 0 and now() > deadline):
            result = SPENT
            break
        if 2 * (n_nodes + k + 1) > ck.shape[0] or n_nodes + k + 1 > node_v.shape[0] \
                or size + k + 1 > hk.shape[0]:
            result = FULL
            break
        g = node_g[x]
        tn = min(t + 1, horizon + 1)
        for d in range(k + 1):
            v = u if d == k else nbrs[u, d]
            if v < 0:
                continue
            ng = g + (0 if (mode == LOSS and u == goal and v == goal) else 1)
            f = ng + dist[v]
            if f > bound:
                continue
            key = tn * nv + v
            s = key & mask
            while cs[s] == st and ck[s] != key:
                s = (s + 1) & mask
            y = cn[s] if cs[s] == st else -1
            if y == CLOSED:
                continue
            if y >= 0 and node_g[y] < ng:
                continue
            if constrained and (in_set(cons_v, (t + 1) * nv + v)
                                or in_set(cons_e, move_key(t, u, d))):
                continue
            # Does the move meet a robot of the table: one on v at t + 1, one swapping
            # with us, or a chain of robots moving into each other's cells back to u?
            # (The table lookups are written out here: a helper taking the arrays costs
            # reference counting on every call, more than the lookup.)
            meets = False
            w = v
            tw = t + 1
            for _ in range(n_paths + 1):
                q = tw * nv + w
                sl = q & o_mask
                j = -1
                while True:
                    e = o_keys[sl]
                    if e == q:
                        j = o_robots[sl]
                        break
                    if e == EMPTY:
                        break
                    sl = (sl + 1) & o_mask
                if j < 0 and o_from[w] <= tw:
                    j = o_owner[w]
                if tw == t + 1:  # the vertex test, then the chain from v at step t
                    if j >= 0:
                        meets = True
                        break
                    if v == u:
                        break
                    tw = t
                    continue
                if j < 0:
                    break
                here = paths[j, t] if t <= arrivals[j] else paths[j, arrivals[j]]
                nxt = paths[j, t + 1] if t + 1 <= arrivals[j] else paths[j, arrivals[j]]
                if nxt == here:
                    break
                if nxt == u:
                    meets = True
                    break
                w = nxt
            c = node_c[x]
            if meets:
                if not soft:
                    continue
                c += 1
            if y >= 0 and node_g[y] == ng and node_c[y] <= c:
                continue
            ck[s] = key
            cs[s] = st
            cn[s] = n_nodes
            node_v[n_nodes] = v
            node_t[n_nodes] = t + 1
            node_g[n_nodes] = ng
            node_c[n_nodes] = c
            node_p[n_nodes] = x
            size = heap_push(hk, hn, size, _order_key(f, c, t + 1), n_nodes)
            n_nodes += 1
    stamp[1] += expanded
    if result < 0:
        return np.empty(0, np.int32), result, 0
    arrival = node_t[result]
    out = np.empty(arrival + 1, np.int32)
    x = result
    while x >= 0:
        out[node_t[x]] = node_v[x]
        x = node_p[x]
    return out, arrival, node_g[result]
