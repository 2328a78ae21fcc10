"""PIBT: one step of priority inheritance with backtracking (Okumura et al., AIJ 2022), with
LaCAM3's swap emulation, compiled.

:func:`step` gives every robot its next vertex from a configuration ``Q_from`` (robots'
vertices), honouring robots whose next vertex is already fixed in ``Q_to`` (LaCAM's
constraints) and the priority ``order``. Robots in order take their best free vertex by
distance to goal (random tie-breaks) and push the robot standing there, which must move
first or the vertex is given up. With a scatter map (:mod:`.scatter`) a robot tries the
next vertex of its scatter path first.

Beyond the MovingAI rules (no shared vertex, no swap), a step never rotates a cycle of
robots (each moving into the cell another leaves at the same instant): such a step cannot
be executed by robots that run late or early (its action dependencies are circular).

The rules a step obeys are :mod:`.conflicts`'; its scratch arrays (:class:`Workspace`)
are reused from step to step.
"""
from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

from ..search.moves import now
from .conflicts import NONE, closes_rotation, has_rotation, is_swap
from .rng import rand
from .scatter import next_vertex

#: scratch of :func:`step`: occupancy now and next (per vertex), per robot its candidates,
#: their count and cursor, the recursion stack, tie-breakers (per vertex), the swap
#: partner, and the rotation check's state and chain
Workspace = namedtuple("Workspace", ["occ_now", "occ_next", "cand", "clen", "cursor",
                                     "stack", "tie", "swap", "state", "chain"])


@njit(cache=True, nogil=True)
def workspace(n_robots, n_vertices):
    """A :class:`Workspace` for a fleet."""
    return Workspace(np.full(n_vertices, NONE, np.int32), np.full(n_vertices, NONE, np.int32),
                     np.empty((n_robots, 5), np.int32), np.zeros(n_robots, np.int32),
                     np.zeros(n_robots, np.int32), np.empty(n_robots, np.int32),
                     np.zeros(n_vertices, np.float32), np.full(n_robots, NONE, np.int32),
                     np.zeros(n_robots, np.int32), np.empty(n_robots, np.int32))


@njit(cache=True, nogil=True)
def _way_on(v_puller, v_pusher, nbrs, goals, occ_now):
    """From ``v_puller``, the neighbours a pull could continue to: not ``v_pusher`` and
    not a dead end held by a robot on its goal. Returns ``(count, one of them)``."""
    n = 0
    last = NONE
    for k in range(nbrs.shape[1]):
        u = nbrs[v_puller, k]
        if u < 0:
            continue
        a = occ_now[u]
        if u == v_pusher or (_degree(nbrs, u) == 1 and a != NONE and goals[a] == u):
            continue
        n += 1
        last = u
    return n, last


@njit(cache=True, nogil=True)
def _swap_required(pusher, puller, v_pusher, v_puller, nbrs, D, goals, occ_now):
    while D[pusher, v_puller] < D[pusher, v_pusher]:
        n, nxt = _way_on(v_puller, v_pusher, nbrs, goals, occ_now)
        if n >= 2:
            return False
        if n <= 0:
            break
        v_pusher = v_puller
        v_puller = nxt
    return (D[puller, v_pusher] < D[puller, v_puller]
            and (D[pusher, v_pusher] == 0 or D[pusher, v_puller] < D[pusher, v_pusher]))


@njit(cache=True, nogil=True)
def _swap_possible(v_pusher_origin, v_puller_origin, nbrs, goals, occ_now):
    v_pusher = v_pusher_origin
    v_puller = v_puller_origin
    while v_puller != v_pusher_origin:
        n, nxt = _way_on(v_puller, v_pusher, nbrs, goals, occ_now)
        if n >= 2:
            return True
        if n <= 0:
            return False
        v_pusher = v_puller
        v_puller = nxt
    return False


@njit(cache=True, nogil=True, inline="always")
def _degree(nbrs, v):
    d = 0
    for k in range(nbrs.shape[1]):
        if nbrs[v, k] >= 0:
            d += 1
    return d


@njit(cache=True, nogil=True)
def _swap_partner(i, Q_from, Q_to, nbrs, D, goals, occ_now, cand):
    """LaCAM3's test: the robot ``i`` should swap with (pulling it into i's vertex), or
    NONE."""
    best = cand[i, 0]
    j = occ_now[best]
    if (j != NONE and j != i and Q_to[j] == NONE
            and _swap_required(i, j, Q_from[i], Q_from[j], nbrs, D, goals, occ_now)
            and _swap_possible(Q_from[j], Q_from[i], nbrs, goals, occ_now)):
        return j
    if best != Q_from[i]:
        for k in range(nbrs.shape[1]):
            u = nbrs[Q_from[i], k]
            if u < 0:
                continue
            a = occ_now[u]
            if (a != NONE and best != Q_from[a]
                    and _swap_required(a, i, Q_from[i], best, nbrs, D, goals, occ_now)
                    and _swap_possible(best, Q_from[i], nbrs, goals, occ_now)):
                return a
    return NONE


@njit(cache=True, nogil=True)
def _prepare(i, Q_from, Q_to, nbrs, D, goals, ws, rng, flg_swap, smap):
    """Robot ``i``'s candidates (neighbours and itself): its scatter vertex first, then by
    distance to goal with random tie-breaks; reversed when it should swap."""
    occ_now, cand, clen, cursor, tie, swap = ws.occ_now, ws.cand, ws.clen, ws.cursor, ws.tie, ws.swap
    v = Q_from[i]
    n = 0
    for k in range(nbrs.shape[1]):
        u = nbrs[v, k]
        if u >= 0:
            cand[i, n] = u
            tie[u] = rand(rng)
            n += 1
    cand[i, n] = v
    tie[v] = rand(rng)
    n += 1
    preferred = next_vertex(smap, np.int64(i) * nbrs.shape[0] + v)
    if preferred >= 0:
        tie[preferred] = -1e9
    for a in range(1, n):  # insertion sort on distance + tie-breaker
        u = cand[i, a]
        key = D[i, u] + tie[u]
        b = a - 1
        while b >= 0 and D[i, cand[i, b]] + tie[cand[i, b]] > key:
            cand[i, b + 1] = cand[i, b]
            b -= 1
        cand[i, b + 1] = u
    clen[i] = n
    cursor[i] = 0
    swap[i] = NONE
    if flg_swap:
        s = _swap_partner(i, Q_from, Q_to, nbrs, D, goals, occ_now, cand)
        if s != NONE:
            swap[i] = s
            for a in range(n // 2):
                t = cand[i, a]
                cand[i, a] = cand[i, n - 1 - a]
                cand[i, n - 1 - a] = t


@njit(cache=True, nogil=True)
def _pull_swap_partner(i, Q_from, Q_to, occ_now, occ_next, swap):
    s = swap[i]
    if (s != NONE and Q_to[s] == NONE and occ_next[Q_from[i]] == NONE
            and not closes_rotation(s, Q_from[i], Q_from, Q_to, occ_now)):
        occ_next[Q_from[i]] = s
        Q_to[s] = Q_from[i]


@njit(cache=True, nogil=True)
def _decide(i0, Q_from, Q_to, nbrs, D, goals, ws, rng, flg_swap, smap):
    """funcPIBT(i0) without recursion: True when robot ``i0`` (and everyone it pushed)
    found a vertex it may move to, False when it must stay."""
    occ_now, occ_next, cand, clen, cursor = ws.occ_now, ws.occ_next, ws.cand, ws.clen, ws.cursor
    stack, swap = ws.stack, ws.swap
    sp = 0
    stack[0] = i0
    _prepare(i0, Q_from, Q_to, nbrs, D, goals, ws, rng, flg_swap, smap)
    result = False
    returning = False
    while sp >= 0:
        i = stack[sp]
        if returning:
            returning = False
            if result:
                if flg_swap and cursor[i] == 0:
                    _pull_swap_partner(i, Q_from, Q_to, occ_now, occ_next, swap)
                sp -= 1
                returning = True
                continue
            cursor[i] += 1
        outcome = 2  # 0: pushed a robot, 1: success, 2: no vertex
        while cursor[i] < clen[i]:
            u = cand[i, cursor[i]]
            j = occ_now[u]
            if occ_next[u] != NONE or (j != NONE and j != i and Q_to[j] != NONE and is_swap(
                    Q_from[i], u, Q_from[j], Q_to[j])) or (
                    u != Q_from[i] and closes_rotation(i, u, Q_from, Q_to, occ_now)):
                cursor[i] += 1
                continue
            occ_next[u] = i
            Q_to[i] = u
            if j != NONE and u != Q_from[i] and Q_to[j] == NONE:
                sp += 1
                stack[sp] = j
                _prepare(j, Q_from, Q_to, nbrs, D, goals, ws, rng, flg_swap, smap)
                outcome = 0
            else:
                outcome = 1
            break
        if outcome == 0:
            continue
        if outcome == 1:
            if flg_swap and cursor[i] == 0:
                _pull_swap_partner(i, Q_from, Q_to, occ_now, occ_next, swap)
            result = True
        else:
            occ_next[Q_from[i]] = i
            Q_to[i] = Q_from[i]
            result = False
        sp -= 1
        returning = True
    return result


@njit(cache=True, nogil=True)
def step(Q_from, Q_to, order, nbrs, D, goals, ws, rng, flg_swap, smap):
    """Fill the undecided entries (NONE) of ``Q_to`` so that ``Q_from -> Q_to`` is a legal
    step; False when that fails (a constraint conflicts, a robot with priority could not
    move, or the step would rotate a cycle). ``ws`` is restored for the next call."""
    occ_now, occ_next = ws.occ_now, ws.occ_next
    n = Q_from.shape[0]
    ok = True
    for i in range(n):
        occ_now[Q_from[i]] = i
    for i in range(n):
        u = Q_to[i]
        if u != NONE:
            j = occ_now[u]
            if occ_next[u] != NONE or (j != NONE and j != i and Q_to[j] != NONE and is_swap(
                    Q_from[i], u, Q_from[j], Q_to[j])):
                ok = False
                break
            occ_next[u] = i
    if ok:
        for i in order:
            if Q_to[i] == NONE and not _decide(i, Q_from, Q_to, nbrs, D, goals, ws, rng,
                                               flg_swap, smap):
                ok = False
                break
    if ok:
        ok = not has_rotation(Q_from, Q_to, occ_now, ws.state, ws.chain)
    for i in range(n):
        occ_now[Q_from[i]] = NONE
        if Q_to[i] != NONE:
            occ_next[Q_to[i]] = NONE
    return ok


@njit(cache=True, nogil=True)
def solve(nbrs, D, starts, goals, rng, max_steps, deadline):
    """PIBT alone: one step at a time with dynamic priorities (a robot's priority grows
    while it is away from its goal) until every robot is on its goal.

    Returns ``(solved, configs)``: ``configs`` ``(steps + 1, robots)``; unsolved when
    ``max_steps`` or the deadline ran out, or a step failed.
    """
    n = starts.shape[0]
    nv = nbrs.shape[0]
    ws = workspace(n, nv)
    no_scatter = (np.full(2, -1, np.int64), np.full(2, -1, np.int32))
    out = np.empty((min(max_steps, 64) + 1, n), np.int32)
    out[0] = starts
    pri = np.empty(n, np.float64)
    for i in range(n):
        pri[i] = D[i, starts[i]] / 10000.0
    t = 0
    while True:
        at_goal = True
        for i in range(n):
            if out[t, i] != goals[i]:
                at_goal = False
                break
        if at_goal:
            return True, out[:t + 1].copy()
        if t >= max_steps or (deadline > 0.0 and (t & 15) == 0 and now() > deadline):
            return False, out[:t + 1].copy()
        if t + 1 >= out.shape[0]:
            grown = np.empty((2 * out.shape[0], n), np.int32)
            grown[:t + 1] = out[:t + 1]
            out = grown
        order = np.argsort(-pri)
        Q_to = np.full(n, NONE, np.int32)
        if not step(out[t], Q_to, order, nbrs, D, goals, ws, rng, True, no_scatter):
            return False, out[:t + 1].copy()
        out[t + 1] = Q_to
        for i in range(n):
            if D[i, Q_to[i]] != 0:
                pri[i] += 1.0
            else:
                pri[i] -= np.floor(pri[i])
        t += 1
