"""Space utilisation optimisation ("scatter", LaCAM3; Okumura, AAMAS-24): before LaCAM,
every robot gets a spatial path of at most ``margin`` steps above its shortest that
crosses the others' paths as little as possible (A* on collision count, then length),
repeated in random orders while the collisions fall. PIBT then prefers the next vertex of
that path, which spreads robots over parallel corridors.

The collision table is a hash from ``(t, vertex)`` to the number of robots and the sum of
their ids (exact for the one robot an edge test needs).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from ..search.moves import now
from .rng import rand
from ..search.heap import heap_pop, heap_push
from .spacetime import EMPTY, lookup, slot

#: extra steps a scatter path may take over the robot's shortest (LaCAM3's default)
MARGIN = 10
#: another round only while the last cut collisions to this fraction or less (LaCAM3: 1)
SHRINK = 0.9


@njit(cache=True)
def empty_map():
    """A scatter map with no entries: ``(keys, next vertices)``."""
    return np.full(2, EMPTY, np.int64), np.full(2, -1, np.int32)


@njit(cache=True)
def next_vertex(smap, key):
    """The vertex after ``key = robot * V + v`` on the robot's scatter path, or -1."""
    return lookup(smap[0], smap[1], key)


@njit(cache=True)
def _find(keys, key):
    mask = keys.shape[0] - 1
    s = slot(key, mask)
    while keys[s] != EMPTY and keys[s] != key:
        s = (s + 1) & mask
    return s


@njit(cache=True)
def _count(keys, cnt, key):
    s = _find(keys, key)
    return cnt[s] if keys[s] == key else 0


@njit(cache=True)
def _collisions(keys, cnt, ids, goal_end, nv, u, v, t):
    """Robots met moving ``u -> v`` at step ``t -> t + 1``: on ``v``, swapping, or parked
    on ``v`` after their path ended."""
    c = _count(keys, cnt, (t + 1) * nv + v)
    a = _find(keys, (t + 1) * nv + u)
    b = _find(keys, t * nv + v)
    if (keys[a] != EMPTY and keys[b] != EMPTY and cnt[a] == 1 and cnt[b] == 1
            and ids[a] == ids[b]):
        c += 1
    if goal_end[v] >= 0 and t + 1 > goal_end[v]:
        c += 1
    return c


@njit(cache=True)
def _enrol(keys, cnt, ids, goal_end, nv, robot, path, length, sign):
    for t in range(length):
        s = _find(keys, t * nv + path[t])
        keys[s] = t * nv + path[t]
        cnt[s] += sign
        ids[s] += sign * robot
    goal_end[path[length - 1]] = length - 1 if sign > 0 else -1


@njit(cache=True)
def _path_collisions(keys, cnt, ids, goal_end, nv, robot, path, length):
    """Collisions of a path with the other enrolled paths."""
    _enrol(keys, cnt, ids, goal_end, nv, robot, path, length, -1)
    c = 0
    for t in range(length - 1):
        c += _collisions(keys, cnt, ids, goal_end, nv, path[t], path[t + 1], t)
    _enrol(keys, cnt, ids, goal_end, nv, robot, path, length, 1)
    return c


@njit(cache=True)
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
    keys = np.full(size, EMPTY, np.int64)
    kmask = size - 1
    cnt = np.zeros(size, np.int32)
    ids = np.zeros(size, np.int64)
    goal_end = np.full(nv, -1, np.int32)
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
        for a in range(n - 1, 0, -1):
            b = int(rand(rng) * (a + 1))
            x = order[a]
            order[a] = order[b]
            order[b] = x
        for a in range(n):
            if now() > deadline:
                expired = True
                break
            i = order[a]
            if lengths[i] > 0:
                _enrol(keys, cnt, ids, goal_end, nv, i, paths[i], lengths[i], -1)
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
                for d in range(nbrs.shape[1]):
                    u = nbrs[v, d]
                    if u < 0 or u == s0 or closed[u] != -2 or D[i, u] + g + 1 > ub:
                        continue
                    if n_pool >= pool_v.shape[0] or heap >= hk.shape[0]:
                        pool_v = np.concatenate((pool_v, pool_v))
                        pool_g = np.concatenate((pool_g, pool_g))
                        pool_c = np.concatenate((pool_c, pool_c))
                        pool_p = np.concatenate((pool_p, pool_p))
                        hk = np.concatenate((hk, hk))
                        hn = np.concatenate((hn, hn))
                    # collisions moving v -> u at step g -> g + 1 (written out: a helper
                    # taking the table's arrays costs reference counting per call)
                    c = pool_c[x]
                    if goal_end[u] >= 0 and g + 1 > goal_end[u]:
                        c += 1
                    sa = -1
                    for which in range(3):
                        q = (g + 1) * nv + (u if which == 0 else v) if which < 2 \
                            else g * nv + u
                        sl = q & kmask
                        while keys[sl] != EMPTY and keys[sl] != q:
                            sl = (sl + 1) & kmask
                        if keys[sl] == EMPTY or cnt[sl] == 0:
                            if which == 1:
                                break  # no robot on v at g + 1: no swap
                            continue
                        if which == 0:
                            c += cnt[sl]
                        elif which == 1:
                            sa = sl
                        elif cnt[sa] == 1 and cnt[sl] == 1 and ids[sa] == ids[sl]:
                            c += 1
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
                _enrol(keys, cnt, ids, goal_end, nv, i, paths[i], lengths[i], 1)
            filled += lengths[i]
            if 2 * filled > keys.shape[0]:  # drop keys whose count fell to zero
                keys[:] = EMPTY
                cnt[:] = 0
                ids[:] = 0
                goal_end[:] = -1
                filled = 0
                for j in range(n):
                    if lengths[j] > 0:
                        _enrol(keys, cnt, ids, goal_end, nv, j, paths[j], lengths[j], 1)
                        filled += lengths[j]
        if expired:
            break
        total = 0
        for i in range(n):
            if lengths[i] > 0:
                total += _path_collisions(keys, cnt, ids, goal_end, nv, i, paths[i],
                                          lengths[i])
        if loop == 1 or total < last:
            best_paths[:] = paths
            best_lengths[:] = lengths
        if total == 0:
            break
    # the map robot * V + v -> next vertex
    entries = 0
    for i in range(n):
        entries += max(best_lengths[i] - 1, 0)
    size = 2
    while size < 2 * max(entries, 1):
        size *= 2
    mkeys = np.full(size, EMPTY, np.int64)
    mvals = np.full(size, -1, np.int32)
    for i in range(n):
        for t in range(best_lengths[i] - 1):
            key = np.int64(i) * nv + best_paths[i, t]
            s = _find(mkeys, key)
            mkeys[s] = key
            mvals[s] = best_paths[i, t + 1]
    return mkeys, mvals
