"""Space-time A*: one robot's timed path among other robots' timed paths, compiled.

Other robots live in an occupancy table (:mod:`.occupancy`). A path may be searched
against it as hard obstacles (prioritized planning, LNS), against constraints (CBS:
forbidden vertices and moves of this robot at given steps) and, as a tie-break only,
counting its meetings with the table as soft obstacles (CBS's conflict-avoidance table).
What a meeting is comes from :mod:`.conflicts`.

A robot moves by its model's actions (:mod:`.models`): in ``omni`` a state is a vertex, in
``rotation`` a vertex and a heading (turns take a step; the goal is reached at any
heading). Costs are unit steps; in ``LOSS`` mode a wait on the goal is free (sum of
loss), in ``SOC`` mode every step until the final arrival counts (sum of costs). After the
last step any table or constraint mentions, the world is static and states differing only
in time are merged, so a search ends; it also ends at ``max_states`` or the deadline.
"""
from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

from ..search.heap import heap_pop, heap_push
from ..search.moves import now
from . import hashtable as ht
from .conflicts import move_meets
from .hashtable import EMPTY
from .models import ROTATION, successor

LOSS, SOC = 0, 1

#: one robot's search: its distance to goal per vertex, start and goal vertices, the first
#: step from which it may stay on its goal for good, its constraints (hash sets of
#: forbidden ``t * V + v`` and :func:`move_key` keys), its robot model and start heading
Query = namedtuple("Query", ["dist", "start", "goal", "goal_free", "cons_v", "cons_e",
                             "model", "heading"])
#: the other robots: their occupancy table, paths and arrivals; ``soft``: meetings are a
#: tie-break (fewer first) rather than forbidden
Others = namedtuple("Others", ["table", "paths", "arrivals", "soft"])
#: ``horizon``: the step after which nothing changes; ``mode``: LOSS or SOC; ``bound``: the
#: largest cost accepted; ``max_states`` and ``deadline`` (perf_counter, 0: none)
Limits = namedtuple("Limits", ["horizon", "mode", "bound", "max_states", "deadline"])
#: reusable arrays of :func:`plan`: the state table (keys, stamps, best node or CLOSED),
#: the node pool (vertex, heading, step, cost, soft conflicts, parent), the heap (keys,
#: nodes), and counters (the stamp, the states expanded so far)
Scratch = namedtuple("Scratch", ["keys", "stamps", "best", "node_v", "node_h", "node_t",
                                 "node_g", "node_c", "node_p", "heap_keys", "heap_nodes",
                                 "counters"])

#: what :func:`plan` returns for arrival: no path within the bound, budget spent, out of
#: scratch (grow it and search again)
NO_PATH, SPENT, FULL = -1, -2, -3
#: a state's entry once it is expanded
CLOSED = -2


@njit(cache=True, nogil=True)
def scratch(size=4096):
    """A :class:`Scratch` of ``size`` entries."""
    return Scratch(np.full(size, EMPTY, np.int64), np.zeros(size, np.int64),
                   np.empty(size, np.int32), np.empty(size, np.int32), np.empty(size, np.int8),
                   np.empty(size, np.int32), np.empty(size, np.int64), np.empty(size, np.int32),
                   np.empty(size, np.int32), np.empty(size, np.int64), np.empty(size, np.int32),
                   np.zeros(2, np.int64))


@njit(cache=True, nogil=True)
def grown(ws):
    """A scratch twice the size of ``ws``, its counters carried over."""
    out = scratch(2 * ws.keys.shape[0])
    out.counters[:] = ws.counters
    return out


@njit(cache=True, nogil=True)
def no_constraints():
    """The constraint sets of an unconstrained search: vertex keys and move keys."""
    return (np.full(2, EMPTY, np.int64), np.full(2, EMPTY, np.int64))


@njit(cache=True, nogil=True, inline="always")
def move_key(t, u, d):
    """The constraint key of a move from ``u`` in direction ``d`` at step ``t -> t+1``."""
    return ((t * 2 ** 32 + u) << 3) | d


@njit(cache=True, nogil=True, inline="always")
def _order_key(f, conflicts, t):
    """Heap order: lower f, then fewer soft conflicts, then later steps."""
    return ((np.int64(f) << 40) | (np.int64(min(conflicts, 4095)) << 28)
            | np.int64((1 << 28) - 1 - min(t, (1 << 28) - 1)))


@njit(cache=True, nogil=True)
def plan(nbrs, q, others, lim, ws):
    """The cheapest timed path of one robot (:class:`Query` ``q``) from its start (t = 0)
    to its goal among ``others`` (:class:`Others`), within ``lim`` (:class:`Limits`), on
    the scratch ``ws``.

    Returns ``(path, headings, arrival, cost)`` (headings all 0 in ``omni``), ``arrival``
    NO_PATH, SPENT or FULL when there is no path.
    """
    nv = nbrs.shape[0]
    dist, start, goal, goal_free, cons_v, cons_e, model, h0 = q
    table, paths, arrivals, soft = others
    horizon, mode, bound, max_states, deadline = lim
    ck, cs, cn = ws.keys, ws.stamps, ws.best
    node_v, node_h, node_t = ws.node_v, ws.node_h, ws.node_t
    node_g, node_c, node_p = ws.node_g, ws.node_c, ws.node_p
    hk, hn = ws.heap_keys, ws.heap_nodes
    ws.counters[0] += 1
    st = ws.counters[0]
    constrained = False
    for key in cons_v:
        constrained |= key != EMPTY
    for key in cons_e:
        constrained |= key != EMPTY
    rotation = model == ROTATION
    k = 3 if rotation else nbrs.shape[1]       # actions besides the wait
    nh = 4 if rotation else 1                  # headings a state may have
    node_v[0] = start
    node_h[0] = h0 if rotation else 0
    node_t[0] = 0
    node_g[0] = 0
    node_c[0] = 0
    node_p[0] = -1
    n_nodes = 1
    key0 = np.int64(start) * nh + node_h[0]
    s = ht.stamped_slot(ck, cs, st, key0)
    ck[s] = key0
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
        h = node_h[x]
        t = node_t[x]
        s = ht.stamped_slot(ck, cs, st, (min(t, horizon + 1) * nv + u) * nh + h)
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
            if rotation:
                v, hv = successor(model, nbrs, u, h, d)
            else:
                v, hv = (u if d == k else nbrs[u, d]), 0
            if v < 0:
                continue
            ng = g + (0 if (mode == LOSS and u == goal and v == goal) else 1)
            f = ng + dist[v]
            if f > bound:
                continue
            key = (tn * nv + v) * nh + hv
            s = ht.stamped_slot(ck, cs, st, key)
            y = cn[s] if cs[s] == st else -1
            if y == CLOSED:
                continue
            if y >= 0 and node_g[y] < ng:
                continue
            if constrained and (ht.contains(cons_v, (t + 1) * nv + v)
                                or ht.contains(cons_e, move_key(t, u, d))):
                continue
            c = node_c[x]
            if move_meets(table, paths, arrivals, nv, u, v, t):
                if not soft:
                    continue
                c += 1
            if y >= 0 and node_g[y] == ng and node_c[y] <= c:
                continue
            ck[s] = key
            cs[s] = st
            cn[s] = n_nodes
            node_v[n_nodes] = v
            node_h[n_nodes] = hv
            node_t[n_nodes] = t + 1
            node_g[n_nodes] = ng
            node_c[n_nodes] = c
            node_p[n_nodes] = x
            size = heap_push(hk, hn, size, _order_key(f, c, t + 1), n_nodes)
            n_nodes += 1
    ws.counters[1] += expanded
    if result < 0:
        return np.empty(0, np.int32), np.empty(0, np.int8), result, 0
    arrival = node_t[result]
    out = np.empty(arrival + 1, np.int32)
    heads = np.empty(arrival + 1, np.int8)
    x = result
    while x >= 0:
        out[node_t[x]] = node_v[x]
        heads[node_t[x]] = node_h[x]
        x = node_p[x]
    return out, heads, arrival, node_g[result]
