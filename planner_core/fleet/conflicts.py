"""The conflict rules of the fleet's robot model, in one place, for each structure a solver
keeps its robots in. The model (``omni``) moves each robot, per time step, to one of its
4 neighbours or lets it wait; a joint step is legal when

- no two robots share a vertex (a robot that arrived stays on its goal and holds it);
- no two robots swap (each moving into the vertex the other leaves);
- no cycle of robots rotates (each moving into the vertex another leaves at the same
  instant): robots that run late or early cannot execute it, since its action
  dependencies are circular.

The structures:

- a **configuration** step ``Q_from -> Q_to`` (per robot its vertex; ``occ_now[v]``: the
  robot on ``v`` in ``Q_from``), as PIBT and LaCAM build it robot by robot, and as CBS
  checks whole solutions step by step (:func:`step_conflicts`);
- an **occupancy** table of other robots' timed paths (:mod:`.occupancy`), as space-time A*
  searches one robot's path among them (:func:`move_meets`);
- a **collision** table counting robots that may meet, as scatter counts its paths'
  meetings (:func:`move_collisions`).

Every function is compiled and inlined where it is called. The library's validator
(:mod:`.validate`) checks answers against these rules independently.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from . import hashtable as ht
from .occupancy import robot_at

#: no robot (``occ_now``) / no vertex decided yet (``Q_to``)
NONE = -1
#: kinds of :func:`step_conflicts`' rows
VERTEX, SWAP, ROTATION = 0, 1, 2


# -- configurations --------------------------------------------------------------------

@njit(cache=True, nogil=True, inline="always")
def is_swap(a_from, a_to, b_from, b_to):
    """True when robots moving ``a_from -> a_to`` and ``b_from -> b_to`` swap. (It takes
    numbers: PIBT asks it of every candidate, and an inlined function's array arguments
    cost reference counting on every call.)"""
    return a_from != a_to and a_to == b_from and b_to == a_from


@njit(cache=True, nogil=True)
def closes_rotation(i, u, Q_from, Q_to, occ_now):
    """True when robot ``i`` moving into ``u`` closes a cycle of robots that all move, each
    into the vertex another leaves (robots not decided yet do not move)."""
    x = occ_now[u]
    for _ in range(Q_from.shape[0]):
        if x == NONE or x == i:
            return False
        y = Q_to[x]
        if y == NONE or y == Q_from[x]:
            return False
        if y == Q_from[i]:
            return True
        x = occ_now[y]
    return True


@njit(cache=True, nogil=True)
def cycle_from(s, Q_from, Q_to, occ_now, state, chain):
    """Follow robot ``s`` into the vertex of the robot it moves into, and so on, over
    robots that move and were not visited (``state`` 0); the chain's robots are then
    visited (-1). Returns the length of the cycle the chain closes (its robots in
    ``chain[:length]``, every cycle of moving robots counts, a swap included), or 0."""
    n = 0
    x = s
    while x != NONE and state[x] == 0 and Q_to[x] != Q_from[x]:
        state[x] = n + 1                     # its place in the chain, plus one
        chain[n] = x
        n += 1
        x = occ_now[Q_to[x]]
    length = n - (state[x] - 1) if x != NONE and state[x] > 0 else 0
    for k in range(n):
        state[chain[k]] = -1
    for k in range(length):
        chain[k] = chain[n - length + k]
    return length


@njit(cache=True, nogil=True)
def has_rotation(Q_from, Q_to, occ_now, state, chain):
    """True when the step ``Q_from -> Q_to`` rotates a cycle of robots. ``state`` (per
    robot, zeros) is restored; ``chain`` is scratch (per robot)."""
    n = Q_from.shape[0]
    found = False
    for s in range(n):
        if state[s] == 0 and cycle_from(s, Q_from, Q_to, occ_now, state, chain) > 0:
            found = True
            break
    state[:] = 0
    return found


@njit(cache=True, nogil=True)
def step_conflicts(col, nxt):
    """Every conflict of robots at ``col`` (vertices, step ``t``) moving to ``nxt``: rows
    ``(kind, a, b)``, vertex conflicts (robots a and b on one vertex of ``col``) in vertex
    order, then swaps (a < b), then rotating cycles of three or more robots (``a`` the
    offset of its robots in the second array, ``b`` their count). With no ``nxt`` (an empty
    array) only the vertex conflicts."""
    n = col.shape[0]
    found = []
    order = np.argsort(col, kind="mergesort")
    for k in range(n - 1):
        if col[order[k]] == col[order[k + 1]]:
            found.append((VERTEX, order[k], order[k + 1]))
    cycles = []
    if nxt.shape[0] == n:
        size = 0
        for a in range(n):
            size = max(size, col[a] + 1, nxt[a] + 1)
        occ = np.full(size, NONE, np.int64)
        for a in range(n):
            occ[col[a]] = a                  # the last robot of a shared vertex
        for a in range(n):
            if nxt[a] != col[a]:
                b = occ[nxt[a]]
                if b != NONE and b > a and nxt[b] == col[a]:
                    found.append((SWAP, a, b))
        state = np.zeros(n, np.int64)
        chain = np.empty(n, np.int64)
        for s in range(n):
            if state[s] == 0:
                length = cycle_from(s, col, nxt, occ, state, chain)
                if length > 2:
                    found.append((ROTATION, len(cycles), length))
                    for k in range(length):
                        cycles.append(chain[k])
    rows = np.empty((len(found), 3), np.int64)
    for k in range(len(found)):
        rows[k, 0], rows[k, 1], rows[k, 2] = found[k]
    robots = np.empty(len(cycles), np.int64)
    for k in range(len(cycles)):
        robots[k] = cycles[k]
    return rows, robots


# -- an occupancy table ------------------------------------------------------------------

@njit(cache=True, nogil=True, inline="always")
def move_meets(table, paths, arrivals, nv, u, v, t):
    """True when a move ``u -> v`` at step ``t -> t + 1`` meets a robot of ``table``
    (with its ``paths`` and ``arrivals``): one on ``v`` at ``t + 1``, one swapping with
    it, or a chain of robots each moving into the vertex the next leaves, back to ``u``."""
    if robot_at(table, nv, t + 1, v) >= 0:
        return True
    if v == u:
        return False
    w = v
    for _ in range(paths.shape[0]):
        j = robot_at(table, nv, t, w)
        if j < 0:
            return False
        a = arrivals[j]
        here = paths[j, t] if t <= a else paths[j, a]
        nxt = paths[j, t + 1] if t + 1 <= a else paths[j, a]
        if nxt == here:
            return False
        if nxt == u:
            return True
        w = nxt
    return False


# -- a collision table -------------------------------------------------------------------

@njit(cache=True, nogil=True, inline="always")
def move_collisions(keys, count, ids, goal_end, nv, u, v, t):
    """Robots of a collision table (:class:`.occupancy.Collisions`, its arrays) a move
    ``u -> v`` at step ``t -> t + 1`` meets: on ``v``, swapping with it, or parked on ``v``
    after their path ended."""
    c = 0
    s = ht.find(keys, (t + 1) * nv + v)
    if s >= 0:
        c = count[s]
    if goal_end[v] >= 0 and t + 1 > goal_end[v]:
        c += 1
    sa = ht.find(keys, (t + 1) * nv + u)
    if sa >= 0 and count[sa] == 1:
        sb = ht.find(keys, t * nv + v)
        if sb >= 0 and count[sb] == 1 and ids[sa] == ids[sb]:
            c += 1
    return c
