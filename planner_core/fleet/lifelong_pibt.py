"""The lifelong planner's compiled step (:mod:`.lifelong`): the fleet layer's PIBT
(:mod:`.pibt`) over the cells, each robot's candidates ranked on its goal's distance table
and the rotation model's turns, turned into actions; the dead-end rule; and rollouts of
several steps scored by the progress made. Kernels only: numba, no Python objects, the GIL
released."""
from __future__ import annotations

import numpy as np
from numba import njit

from .conflicts import NONE
from .models import F, ROTATION, apply, legalise, successor, toward, wait_action
from .pibt import Ranking, dist, fill, workspace
from .scatter import none

DONE, TIMED_OUT = 0, 1


@njit(cache=True, nogil=True)
def ranking(model, pos, head, slot, slab, unreachable):
    """The :class:`.pibt.Ranking` of robots at ``pos`` with ``head`` on the tables of
    ``slab`` (``slot[i]``: robot i's row, -1 none; ``unreachable`` its no-way entry)."""
    return Ranking(slab, slot, unreachable, model, head, none())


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
    rank = ranking(model, pos, head, slot, slab, unreachable)
    nxt = np.full(n, NONE, np.int64)
    for i in range(n):
        if fixed[i] >= 0:
            u, _ = successor(model, nbrs, pos[i], head[i], fixed[i])
            nxt[i] = u
    if not fill(pos, nxt, order, nbrs, rank, workspace(n, nv), rng, not follow, deadline):
        for k in range(n):
            actions[k] = fixed[k] if fixed[k] >= 0 else wait
        return TIMED_OUT, 0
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
                best, dv = -1, dist(rank, i, v)
                for d in range(4):
                    w = nbrs[v, d]
                    if w >= 0 and dist(rank, i, w) < dv:
                        dv = dist(rank, i, w)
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
    rank = ranking(model, pos0, head0, slot, slab, unreachable)     # its tables, not heads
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
            if not done[i] and slot[i] >= 0 and dist(rank, i, pos[i]) == 0.0:
                done[i] = True
                score += horizon - t
    for i in range(n):
        if slot[i] >= 0 and not done[i]:
            score += dist(rank, i, pos0[i]) - dist(rank, i, pos[i])
    return score
