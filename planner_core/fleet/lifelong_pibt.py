"""The lifelong planner's compiled step (:mod:`.lifelong`): PIBT over the cells with each
robot's candidates ranked on its goal's distance table, the rotation model's turns, the
dead-end and no-cycle rules, and rollouts of several steps scored by the progress made.
Kernels only: numba, no Python objects, the GIL released."""
from __future__ import annotations

import numpy as np
from numba import njit

from ..search.moves import now
from .models import F, ROTATION, apply, legalise, successor, toward, turns, wait_action
from .rng import rand

DONE, TIMED_OUT = 0, 1


@njit(cache=True, nogil=True, inline="always")
def _dist(slab, slot, u, unreachable):
    """Steps from ``u`` to the goal of table ``slot`` (0 without one, 1e9 unreachable)."""
    if slot < 0:
        return 0.0
    d = slab[slot, u]
    return 1e9 if d == unreachable else float(d)


@njit(cache=True, nogil=True)
def _candidates(i, model, nbrs, pos, head, slot, slab, unreachable, rng, cand, clen):
    """Robot ``i``'s next cells, best first, into ``cand[i]`` (``clen[i]`` of them): its
    neighbours by steps to its goal (plus the turns to face them), staying last among
    equals, random tie-breaks."""
    v = pos[i]
    h = head[i]
    key = np.empty(5, np.float64)
    n = 0
    for d in range(4):
        u = nbrs[v, d]
        if u < 0:
            continue
        cand[i, n] = u
        if slot[i] < 0:
            key[n] = 1.0
        else:
            key[n] = _dist(slab, slot[i], u, unreachable)
            if model == ROTATION:
                key[n] += turns(h, d)
        key[n] += 0.5 * rand(rng)
        n += 1
    cand[i, n] = v
    key[n] = (0.0 if slot[i] < 0 else _dist(slab, slot[i], v, unreachable)
              + (1.0 if model == ROTATION else 0.0)) + 0.5 * rand(rng)
    n += 1
    for a in range(1, n):                    # insertion sort by key
        c, k = cand[i, a], key[a]
        b = a - 1
        while b >= 0 and key[b] > k:
            cand[i, b + 1], key[b + 1] = cand[i, b], key[b]
            b -= 1
        cand[i, b + 1], key[b + 1] = c, k
    clen[i] = n


@njit(cache=True, nogil=True)
def way_out(nbrs):
    """Per vertex in a dead end, its neighbour on the way out, else -1. Dead ends are the
    cells that removing cells with one neighbour, over and over, removes: a pocket with
    one way in, and the corridors and trees of cells that lead only to pockets. (A map
    that is all tree has no way out of its last vertex.)"""
    n = nbrs.shape[0]
    degree = np.zeros(n, np.int64)
    for v in range(n):
        for k in range(4):
            degree[v] += nbrs[v, k] >= 0
    out = np.full(n, -1, np.int64)
    pruned = np.zeros(n, np.bool_)
    queue = np.empty(n, np.int64)
    tail = 0
    for v in range(n):
        if degree[v] <= 1:
            queue[tail] = v
            tail += 1
    for head in range(n):
        if head == tail:
            break
        v = queue[head]
        pruned[v] = True
        for k in range(4):
            u = nbrs[v, k]
            if u >= 0 and not pruned[u]:
                out[v] = u
                degree[u] -= 1
                if degree[u] == 1:
                    queue[tail] = u
                    tail += 1
    return out


@njit(cache=True, nogil=True)
def _closes_cycle(i, u, pos, nxt, occ_now):
    """True when robot ``i`` moving into ``u`` closes a cycle of robots each moving into
    the cell the next one leaves (robots not placed yet stay)."""
    x = occ_now[u]
    for _ in range(pos.shape[0]):
        if x < 0 or x == i or nxt[x] < 0 or nxt[x] == pos[x]:
            return False
        if nxt[x] == pos[i]:
            return True
        x = occ_now[nxt[x]]
    return True


@njit(cache=True, nogil=True)
def _pibt(root, model, nbrs, pos, head, slot, slab, unreachable, rng, follow, occ_now,
          occ_next, nxt, cand, clen, cursor, stack, parent_of):
    """PIBT from robot ``root`` (Okumura et al.'s recursion, on an explicit stack): each
    robot takes its best cell not taken and not its pusher's, pushing the robot there,
    which must find a cell in turn or the cell is given up; a robot with none stays.
    Without ``follow`` no cell closes a cycle of robots moving into one another's cells:
    none of them could move (each would follow the next), and the next step would plan
    the same cycle again."""
    top = 0
    stack[0] = root
    parent_of[root] = -1
    _candidates(root, model, nbrs, pos, head, slot, slab, unreachable, rng, cand, clen)
    cursor[root] = 0
    while top >= 0:                           # robot i tries its next cell
        i = stack[top]
        parent = parent_of[i]
        found = False
        pushed = False
        while cursor[i] < clen[i]:
            u = cand[i, cursor[i]]
            cursor[i] += 1
            if occ_next[u] >= 0 or (parent >= 0 and u == pos[parent]) or (
                    not follow and u != pos[i] and _closes_cycle(i, u, pos, nxt, occ_now)):
                continue
            occ_next[u] = i
            nxt[i] = u
            k = occ_now[u]
            if k >= 0 and k != i and nxt[k] < 0:
                parent_of[k] = i
                _candidates(k, model, nbrs, pos, head, slot, slab, unreachable, rng, cand,
                            clen)
                cursor[k] = 0
                top += 1
                stack[top] = k
                pushed = True
                break
            found = True
            break
        if pushed:
            continue
        if not found:                         # no cell: stay, and the pusher tries on
            occ_next[pos[i]] = i
            nxt[i] = pos[i]
            top -= 1
            continue
        top -= 1                              # found: every robot below it is placed
        while top >= 0:
            top -= 1
        return True
    return False


@njit(cache=True, nogil=True)
def _direction(nbrs, v, u):
    for d in range(4):
        if nbrs[v, d] == u:
            return d
    return -1


@njit(cache=True, nogil=True)
def step_actions(model, nbrs, pos, head, slot, slab, unreachable, order, rng, follow,
                 deadline, fixed, actions):
    """One step's joint action into ``actions``; returns ``(status, moves cancelled by
    the final check)``. ``fixed[i]`` >= 0 is robot i's action whatever the others do (a
    move released to it before, into a cell no robot stands on: the others plan around
    it); past ``deadline`` every other robot waits (TIMED_OUT)."""
    n = pos.shape[0]
    nv = nbrs.shape[0]
    wait = wait_action(model)
    occ_now = np.full(nv, -1, np.int64)
    occ_next = np.full(nv, -1, np.int64)
    nxt = np.full(n, -1, np.int64)
    for i in range(n):
        occ_now[pos[i]] = i
    for i in range(n):
        if fixed[i] >= 0:
            u, _ = successor(model, nbrs, pos[i], head[i], fixed[i])
            nxt[i] = u
            occ_next[u] = i
    cand = np.empty((n, 5), np.int64)
    clen = np.zeros(n, np.int64)
    cursor = np.zeros(n, np.int64)
    stack = np.empty(n, np.int64)
    parent_of = np.full(n, -1, np.int64)
    for r in range(n):
        if deadline > 0.0 and (r & 63) == 0 and now() > deadline:
            for k in range(n):
                actions[k] = fixed[k] if fixed[k] >= 0 else wait
            return TIMED_OUT, 0
        i = order[r]
        if nxt[i] < 0:
            _pibt(i, model, nbrs, pos, head, slot, slab, unreachable, rng, follow, occ_now,
                  occ_next, nxt, cand, clen, cursor, stack, parent_of)
    stays = np.empty(n, np.int64)
    top = 0
    into = np.full(nv, -1, np.int64)          # the robot planned to move into a cell
    for i in range(n):
        v, u = pos[i], nxt[i]
        if fixed[i] >= 0:
            actions[i] = fixed[i]
            if u == v or (model == ROTATION and fixed[i] != F):
                stays[top] = i
                top += 1
            else:
                into[u] = i
            continue
        if u == v:
            actions[i] = wait
            if model == ROTATION and slot[i] >= 0:     # turn toward the best way on
                best, dv = -1, _dist(slab, slot[i], v, unreachable)
                for d in range(4):
                    w = nbrs[v, d]
                    if w >= 0 and _dist(slab, slot[i], w, unreachable) < dv:
                        dv = _dist(slab, slot[i], w, unreachable)
                        best = d
                if best >= 0 and best != head[i]:
                    actions[i] = toward(model, head[i], best)
            stays[top] = i
            top += 1
            continue
        d = _direction(nbrs, v, u)
        a = toward(model, head[i], d)
        actions[i] = a
        if model == ROTATION and a != F:
            stays[top] = i
            top += 1
        else:
            into[u] = i
    while top > 0:                            # who moves into a staying robot's cell waits
        top -= 1
        s = stays[top]
        j = into[pos[s]]
        if j >= 0 and j != s:
            into[pos[s]] = -1
            actions[j] = wait
            stays[top] = j
            top += 1
    return DONE, legalise(model, nbrs, pos, head, actions, follow)


@njit(cache=True, nogil=True)
def rollout(model, nbrs, pos0, head0, slot, slab, unreachable, order, rng, follow, horizon,
            deadline, fixed, first):
    """Steps ``horizon`` joint actions ahead from ``(pos0, head0)`` (goals held, the first
    one's ``fixed`` actions kept), the first ``len(first)`` of them into ``first``
    (``(k, robots)``); returns the score: steps of distance gained by every robot, and
    each goal reached worth the steps left (below 0 when robots were pushed away from
    their goals); ``-inf``: the deadline passed."""
    n = pos0.shape[0]
    free = np.full(n, -1, np.int64)
    pos = pos0.copy()
    head = head0.copy()
    acts = np.empty(n, np.int64)
    done = np.zeros(n, np.bool_)
    score = 0.0
    for t in range(horizon):
        status, _ = step_actions(model, nbrs, pos, head, slot, slab, unreachable, order, rng,
                                 follow, deadline, fixed if t == 0 else free, acts)
        if status != DONE:
            return -np.inf
        if t < first.shape[0]:
            first[t] = acts
        pos, head = apply(model, nbrs, pos, head, acts)
        for i in range(n):
            if not done[i] and slot[i] >= 0 and _dist(slab, slot[i], pos[i], unreachable) == 0.0:
                done[i] = True
                score += horizon - t
    for i in range(n):
        if slot[i] >= 0 and not done[i]:
            score += _dist(slab, slot[i], pos0[i], unreachable) - \
                _dist(slab, slot[i], pos[i], unreachable)
    return score
