"""Space utilisation optimisation ("scatter", LaCAM3; Okumura, AAMAS-24): before LaCAM,
every robot gets a spatial path of at most ``margin`` steps above its shortest that
crosses the others' paths as little as possible (A* on collision count, then length),
repeated in random orders while the collisions fall. PIBT then prefers the next vertex of
that path, which spreads robots over parallel corridors.

Paths are counted in a collision table (:mod:`.occupancy`), and a move's meetings are
the model's conflict rules (:func:`.conflicts.move_collisions`).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from ..search.heap import heap_pop, heap_push
from ..search.moves import now
from . import hashtable as ht
from .conflicts import move_collisions
from .hashtable import EMPTY
from .occupancy import add_path, clear, collisions
from .rng import shuffle

#: extra steps a scatter path may take over the robot's shortest (LaCAM3's default)
MARGIN = 10
#: another round only while the last cut collisions to this fraction or less (LaCAM3: 1)
SHRINK = 0.9


@njit(cache=True, nogil=True)
def none():
    """A scatter map without paths: every robot follows its distance table alone."""
    return np.full(2, -1, np.int64), np.full(2, -1, np.int32)


@njit(cache=True, nogil=True)
def next_vertex(smap, key):
    """The vertex after ``key = robot * V + v`` on the robot's scatter path, or -1."""
    return ht.get(smap[0], smap[1], key)


@njit(cache=True, nogil=True)
def _path_collisions(table, nv, robot, path, length):
    """Collisions of a path with the other counted paths."""
    add_path(table, nv, robot, path, length, -1)
    c = 0
    for t in range(length - 1):
        c += move_collisions(table.keys, table.count, table.ids, table.goal_end, nv, path[t],
                             path[t + 1], t)
    add_path(table, nv, robot, path, length, 1)
    return c


@njit(cache=True, nogil=True)
def build(nbrs, D, starts, goals, rng, deadline, margin):
    """Scatter paths of every robot; returns the map of :func:`next_vertex`."""
    n = starts.shape[0]
    nv = nbrs.shape[0]
    longest = 0
    for i in range(n):
        longest = max(longest, D[i, starts[i]])
    cap = longest + margin + 1
    size = 1024
    while size < 4 * n * cap:
        size *= 2
    filled = 0
    table = collisions(size, nv)
    keys, count, ids, goal_end = table
    paths = np.empty((n, cap), np.int32)
    lengths = np.zeros(n, np.int32)
    best_paths = np.empty((n, cap), np.int32)
    best_lengths = np.zeros(n, np.int32)
    closed = np.full(nv, -2, np.int32)
    used = np.empty(nv, np.int32)
    pool_v = np.empty(4096, np.int32)
    pool_g = np.empty(4096, np.int32)
    pool_c = np.empty(4096, np.int32)
    pool_p = np.empty(4096, np.int32)
    hk = np.empty(4096, np.int64)
    hn = np.empty(4096, np.int32)
    order = np.arange(n)
    last = -1
    total = 0
    loop = 0
    expired = False
    while loop < 2 or total < last * SHRINK:
        loop += 1
        last = total
        shuffle(order, n, rng)
        for a in range(n):
            if now() > deadline:
                expired = True
                break
            i = order[a]
            if lengths[i] > 0:
                add_path(table, nv, i, paths[i], lengths[i], -1)
            s0 = starts[i]
            ub = D[i, s0] + margin
            n_used = 0
            n_pool = 1
            pool_v[0] = s0
            pool_g[0] = 0
            pool_c[0] = 0
            pool_p[0] = -1
            hk[0] = np.int64(D[i, s0]) << 22
            hn[0] = 0
            heap = 1
            found = -1
            while heap > 0:
                x, _, heap = heap_pop(hk, hn, heap)
                v = pool_v[x]
                if closed[v] != -2:
                    continue
                closed[v] = pool_p[x]
                used[n_used] = v
                n_used += 1
                if v == goals[i]:
                    found = x
                    break
                g = pool_g[x]
                k = nbrs.shape[1]
                if n_pool + k > pool_v.shape[0] or heap + k > hk.shape[0]:
                    pool_v = np.concatenate((pool_v, pool_v))
                    pool_g = np.concatenate((pool_g, pool_g))
                    pool_c = np.concatenate((pool_c, pool_c))
                    pool_p = np.concatenate((pool_p, pool_p))
                    hk = np.concatenate((hk, hk))
                    hn = np.concatenate((hn, hn))
                for d in range(k):
                    u = nbrs[v, d]
                    if u < 0 or u == s0 or closed[u] != -2 or D[i, u] + g + 1 > ub:
                        continue
                    c = pool_c[x] + move_collisions(keys, count, ids, goal_end, nv, v, u, g)
                    pool_v[n_pool] = u
                    pool_g[n_pool] = g + 1
                    pool_c[n_pool] = c
                    pool_p[n_pool] = v
                    heap = heap_push(hk, hn, heap, (np.int64(min(c, 1 << 20)) << 42)
                                     | (np.int64(g + 1 + D[i, u]) << 22), n_pool)
                    n_pool += 1
            if found >= 0:
                length = pool_g[found] + 1
                v = goals[i]
                for t in range(length - 1, -1, -1):
                    paths[i, t] = v
                    v = closed[v]
                lengths[i] = length
            for k in range(n_used):
                closed[used[k]] = -2
            if lengths[i] > 0:
                add_path(table, nv, i, paths[i], lengths[i], 1)
            filled += lengths[i]
            if 2 * filled > table.keys.shape[0]:  # drop keys whose count fell to zero
                clear(table)
                filled = 0
                for j in range(n):
                    if lengths[j] > 0:
                        add_path(table, nv, j, paths[j], lengths[j], 1)
                        filled += lengths[j]
        if expired:
            break
        total = 0
        for i in range(n):
            if lengths[i] > 0:
                total += _path_collisions(table, nv, i, paths[i], lengths[i])
        if loop == 1 or total < last:
            best_paths[:] = paths
            best_lengths[:] = lengths
        if total == 0:
            break
    # the map robot * V + v -> next vertex
    entries = 0
    for i in range(n):
        entries += max(best_lengths[i] - 1, 0)
    size = ht.size_for(entries)
    mkeys = np.full(size, EMPTY, np.int64)
    mvals = np.full(size, -1, np.int32)
    for i in range(n):
        for t in range(best_lengths[i] - 1):
            key = np.int64(i) * nv + best_paths[i, t]
            s = ht.slot_for(mkeys, key)
            mkeys[s] = key
            mvals[s] = best_paths[i, t + 1]
    return mkeys, mvals
