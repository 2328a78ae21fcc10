"""LaCAM (Okumura, AAAI-23; "Engineering LaCAM*", AAMAS-24): a depth-first search over
configurations of the whole fleet whose successors PIBT generates under constraints, as in
Kei18/lacam3.

Each high-level node is a configuration with PIBT priorities. Its low-level search is a
breadth-first tree of constraints ("robot i moves to vertex v"), grown one robot per
level in priority order; each constraint set is completed by PIBT (the best of ``pibt_runs``
runs with different random tie-breaks, by edges' sum of loss plus the sum of distances to
goal). A configuration met again is not stored twice; a revisit sometimes restarts from the
initial node (probability 0.1). Every configuration is enumerated in the end, so the search
is complete: it finds a solution or proves there is none (within the no-rotation model of
:mod:`.pibt`).

The search stops at the first solution: quality comes from :mod:`.lns`. (One PIBT run
per successor, not LaCAM3's ten: with LNS after it, the first solution comes 5-8x sooner
and the refined one is as good; measured in docs/BENCHMARKS.md.) Memory is one
configuration plus its priorities per high-level node (``8 * robots`` bytes) and 20 bytes
per low-level node, bounded by ``max_nodes``.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from ..search.moves import now
from . import hashtable as ht
from .hashtable import EMPTY
from .pibt import NONE, one_table_each, step, workspace
from .rng import rand, shuffle

FOUND, TIMED_OUT, UNSOLVABLE, OUT_OF_NODES = 0, 1, 2, 3
#: columns of a low-level node
PARENT, WHO, WHERE, DEPTH, NEXT = 0, 1, 2, 3, 4
#: probability that a revisited configuration sends the search back to the initial one
RESTART = 0.1


@njit(cache=True, nogil=True, inline="always")
def _mix(x):
    """splitmix64's finaliser (wrapping)."""
    x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


@njit(cache=True, nogil=True)
def _hash(Q, n_vertices):
    """A configuration's hash, as a non-negative key of :mod:`.hashtable`."""
    h = np.uint64(0)
    for i in range(Q.shape[0]):
        h += _mix(np.uint64(i * n_vertices + Q[i]))
    return np.int64(h >> np.uint64(1))


@njit(cache=True, nogil=True)
def _grow1(a, n):
    b = np.empty(2 * a.shape[0], a.dtype)
    b[:n] = a[:n]
    return b


@njit(cache=True, nogil=True)
def _grow2(a, n):
    b = np.empty((2 * a.shape[0], a.shape[1]), a.dtype)
    b[:n] = a[:n]
    return b


@njit(cache=True, nogil=True)
def _find(keys, nodes, cfg, h, Q):
    """The node holding configuration ``Q`` (hash ``h``) in the table (``keys``: hashes,
    ``nodes``), or ``-(free slot + 2)``."""
    s = ht.first(keys, h)
    while s >= 0:
        x = nodes[s]
        same = True
        for i in range(Q.shape[0]):
            if cfg[x, i] != Q[i]:
                same = False
                break
        if same:
            return x
        s = ht.following(keys, h, s)
    return s


@njit(cache=True, nogil=True)
def _rehash(hashes, n):
    """A table of the first ``n`` nodes' hashes, at most a quarter full."""
    size = 1024
    while size < 4 * n:
        size *= 2
    keys = np.full(size, EMPTY, np.int64)
    nodes = np.full(size, -1, np.int32)
    for x in range(n):
        s = ht.first(keys, hashes[x])
        while s >= 0:
            s = ht.following(keys, hashes[x], s)
        keys[-s - 2] = hashes[x]
        nodes[-s - 2] = x
    return keys, nodes


@njit(cache=True, nogil=True)
def search(nbrs, D, starts, goals, rngs, flg_swap, smap, deadline, max_nodes):
    """LaCAM from ``starts`` to ``goals`` (vertices). ``D[i, v]``: robot i's distance
    to goal from ``v``; ``rngs`` ``(runs, 1)`` PIBT random states (the first also drives
    the search); ``smap`` a scatter map (:mod:`.scatter`); ``deadline`` a perf_counter
    value (0: none).

    Returns ``(status, configs, high-level nodes, low-level nodes)``, ``configs`` the
    ``(steps + 1, robots)`` solution when FOUND.
    """
    n = starts.shape[0]
    nv = nbrs.shape[0]
    cap = 256
    cfg = np.empty((cap, n), np.int32)
    pri = np.empty((cap, n), np.float32)
    parent = np.empty(cap, np.int32)
    hval = np.empty(cap, np.int64)
    hashes = np.empty(cap, np.int64)
    lq_head = np.empty(cap, np.int32)
    lq_tail = np.empty(cap, np.int32)
    # low-level nodes: parent, robot constrained, its vertex, depth, next in H's queue
    lnode = np.empty((1024, 5), np.int32)
    stack = np.empty(cap, np.int32)

    ws = workspace(n, nv)
    rank = one_table_each(D, smap)
    Q_con = np.empty(n, np.int32)
    Q_try = np.empty(n, np.int32)
    Q_best = np.empty(n, np.int32)
    cands = np.empty(5, np.int32)
    order = np.empty(n, np.int64)
    order_of = -1
    srng = rngs[0]

    # the initial node and its root low-level node
    n_nodes = 1
    cfg[0] = starts
    h0 = 0
    for i in range(n):
        pri[0, i] = D[i, starts[i]] / 10000.0
        h0 += D[i, starts[i]]
    parent[0] = -1
    hval[0] = h0
    hashes[0] = _hash(starts, nv)
    keys, nodes = _rehash(hashes, 1)
    n_l = 1
    lnode[0, PARENT] = -1
    lnode[0, DEPTH] = 0
    lnode[0, NEXT] = -1
    lq_head[0] = 0
    lq_tail[0] = 0
    stack[0] = 0
    sp = 1
    status = UNSOLVABLE
    goal_node = -1
    it = 0
    while sp > 0:
        it += 1
        if deadline > 0.0 and (it & 15) == 0 and now() > deadline:
            status = TIMED_OUT
            break
        H = stack[sp - 1]
        if hval[H] == 0:
            status = FOUND
            goal_node = H
            break
        L = lq_head[H]
        if L < 0:
            sp -= 1
            continue
        lq_head[H] = lnode[L, NEXT]
        if order_of != H:
            order = np.argsort(-pri[H])
            order_of = H
        depth = lnode[L, DEPTH]
        if depth < n:  # grow the constraint tree by the next robot in priority order
            i = order[depth]
            v = cfg[H, i]
            k = 0
            for d in range(nbrs.shape[1]):
                if nbrs[v, d] >= 0:
                    cands[k] = nbrs[v, d]
                    k += 1
            cands[k] = v
            k += 1
            shuffle(cands, k, srng)
            if n_l + k > lnode.shape[0]:
                lnode = _grow2(lnode, n_l)
            for a in range(k):
                c = n_l
                n_l += 1
                lnode[c, PARENT] = L
                lnode[c, WHO] = i
                lnode[c, WHERE] = cands[a]
                lnode[c, DEPTH] = depth + 1
                lnode[c, NEXT] = -1
                if lq_head[H] < 0:
                    lq_head[H] = c
                else:
                    lnode[lq_tail[H], NEXT] = c
                lq_tail[H] = c
        # the constraints of L, then the best PIBT completion
        Q_con[:] = NONE
        x = L
        while x >= 0 and lnode[x, DEPTH] > 0:
            Q_con[lnode[x, WHO]] = lnode[x, WHERE]
            x = lnode[x, PARENT]
        best_f = -1
        for r in range(rngs.shape[0]):
            Q_try[:] = Q_con
            if step(cfg[H], Q_try, order, nbrs, rank, goals, ws, rngs[r], flg_swap):
                f = 0
                for a in range(n):
                    f += D[a, Q_try[a]]
                    if cfg[H, a] != goals[a] or Q_try[a] != goals[a]:
                        f += 1
                if best_f < 0 or f < best_f:
                    best_f = f
                    Q_best[:] = Q_try
        if best_f < 0:
            continue
        h = _hash(Q_best, nv)
        found = _find(keys, nodes, cfg, h, Q_best)
        if sp >= stack.shape[0]:
            stack = _grow1(stack, sp)
        if found >= 0:
            stack[sp] = 0 if rand(srng) < RESTART else found
            sp += 1
            continue
        if n_nodes >= max_nodes:
            status = OUT_OF_NODES
            break
        if n_nodes >= cfg.shape[0]:
            cfg = _grow2(cfg, n_nodes)
            pri = _grow2(pri, n_nodes)
            parent = _grow1(parent, n_nodes)
            hval = _grow1(hval, n_nodes)
            hashes = _grow1(hashes, n_nodes)
            lq_head = _grow1(lq_head, n_nodes)
            lq_tail = _grow1(lq_tail, n_nodes)
        X = n_nodes
        n_nodes += 1
        cfg[X] = Q_best
        hv = 0
        for a in range(n):
            d = D[a, Q_best[a]]
            hv += d
            p = pri[H, a]
            pri[X, a] = p + 1.0 if d != 0 else p - np.floor(p)
        parent[X] = H
        hval[X] = hv
        hashes[X] = h
        if n_l >= lnode.shape[0]:
            lnode = _grow2(lnode, n_l)
        lnode[n_l, PARENT] = -1
        lnode[n_l, DEPTH] = 0
        lnode[n_l, NEXT] = -1
        lq_head[X] = n_l
        lq_tail[X] = n_l
        n_l += 1
        if 2 * n_nodes > keys.shape[0]:
            keys, nodes = _rehash(hashes, n_nodes)
        else:
            keys[-found - 2] = h
            nodes[-found - 2] = X
        stack[sp] = X
        sp += 1
    if goal_node < 0:
        return status, np.empty((0, n), np.int32), n_nodes, n_l
    steps = 0
    x = goal_node
    while x >= 0:
        steps += 1
        x = parent[x]
    out = np.empty((steps, n), np.int32)
    x = goal_node
    for t in range(steps - 1, -1, -1):
        out[t] = cfg[x]
        x = parent[x]
    return status, out, n_nodes, n_l
