"""Robot models: what one time step of one robot may do, written once for every fleet planner
that moves robots by actions.

- ``omni`` (the MovingAI MAPF rules): the state is a vertex; the actions are a move to the
  neighbour east, south, west or north (:data:`MOVES` order, action ids 0-3) or a wait (4).
- ``rotation`` (the League of Robot Runners' MAPF_T): the state is a vertex and a heading
  (0 east, 1 south, 2 west, 3 north); the actions are ``F`` forward one cell in the heading
  (0), ``R`` a quarter turn clockwise (1), ``C`` counter-clockwise (2) and ``W`` a wait (3),
  one time step each.

A joint action is legal when no robot leaves the map or enters an obstacle, no two robots
end on one vertex, and no two swap vertices. A robot may follow another into the vertex it
leaves in the same step; with ``follow`` off (robots that may run late) it may not.
"""
from __future__ import annotations

import numpy as np
from numba import njit

OMNI, ROTATION = 0, 1
#: the model of each name
MODELS = {"omni": OMNI, "rotation": ROTATION}
#: the action names of each model, by action id
ACTIONS = {OMNI: ("east", "south", "west", "north", "wait"), ROTATION: ("F", "R", "C", "W")}
#: action ids of the rotation model
F, R, C, W = 0, 1, 2, 3
#: the omni model's wait
OMNI_WAIT = 4


def model_id(name: str) -> int:
    """The id of a model's name; ValueError names the models when it is unknown."""
    if name not in MODELS:
        raise ValueError(f"unknown robot model {str(name)[:40]!r}: one of {', '.join(MODELS)}")
    return MODELS[name]


@njit(cache=True, nogil=True, inline="always")
def wait_action(model):
    return W if model == ROTATION else OMNI_WAIT


@njit(cache=True, nogil=True, inline="always")
def successor(model, nbrs, v, h, a):
    """``(vertex, heading)`` after action ``a`` from ``(v, h)``; vertex -1 when the action
    leaves the map or enters an obstacle (``nbrs``: ``(V, 4)`` neighbours, -1 where none)."""
    if model == ROTATION:
        if a == F:
            return nbrs[v, h], h
        if a == R:
            return v, (h + 1) % 4
        if a == C:
            return v, (h + 3) % 4
        return v, h
    if a < 4:
        return nbrs[v, a], h
    return v, h


@njit(cache=True, nogil=True)
def apply(model, nbrs, pos, head, actions):
    """The robots' ``(vertices, headings)`` after a legal joint action (new arrays)."""
    out_v, out_h = pos.copy(), head.copy()
    for i in range(pos.shape[0]):
        out_v[i], out_h[i] = successor(model, nbrs, pos[i], head[i], actions[i])
    return out_v, out_h


@njit(cache=True, nogil=True, inline="always")
def turns(h, d):
    """Quarter turns from heading ``h`` to heading ``d`` (0, 1 or 2)."""
    k = (d - h) % 4
    return 2 if k == 2 else (k & 1)


@njit(cache=True, nogil=True, inline="always")
def toward(model, h, d):
    """The action that takes a robot heading ``h`` one step toward moving in direction
    ``d``: the move itself (omni, or rotation already facing ``d``) or the turn."""
    if model != ROTATION:
        return d
    if h == d:
        return F
    return C if (h - d) % 4 == 1 else R


@njit(cache=True, nogil=True)
def legalise(model, nbrs, pos, head, actions, follow):
    """Make the joint action legal in place by turning moves into waits: a move off the map
    or into an obstacle, into a vertex another robot ends on, a swap, and (``follow``
    False) a move into a vertex a robot stands on now. Waits never conflict (robots stand
    on distinct vertices), so this ends; returns the moves it cancelled."""
    n = pos.shape[0]
    nv = nbrs.shape[0]
    wait = wait_action(model)
    dest = np.empty(n, np.int64)
    occ_now = np.full(nv, -1, np.int64)
    for i in range(n):
        occ_now[pos[i]] = i
    cancelled = 0
    for i in range(n):
        v, _ = successor(model, nbrs, pos[i], head[i], actions[i])
        if v < 0:
            actions[i] = wait
            cancelled += 1
            v = pos[i]
        dest[i] = v
    occ_next = np.full(nv, -1, np.int64)
    changed = True
    while changed:
        changed = False
        occ_next[:] = -1
        for i in range(n):
            u = dest[i]
            j = occ_next[u]
            if j >= 0:                       # two end on u: the mover waits (both may)
                for k in (i, j):
                    if dest[k] != pos[k]:
                        dest[k] = pos[k]
                        actions[k] = wait
                        cancelled += 1
                        changed = True
                if changed:
                    break
            occ_next[u] = i
        if changed:
            continue
        for i in range(n):
            u = dest[i]
            if u == pos[i]:
                continue
            j = occ_now[u]
            if j < 0 or j == i:
                continue
            if dest[j] == pos[i] or not follow:   # a swap, or following when not allowed
                dest[i] = pos[i]
                actions[i] = wait
                cancelled += 1
                changed = True
    return cancelled
