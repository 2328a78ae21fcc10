"""PIBT: one step of priority inheritance with backtracking (Okumura et al., AIJ 2022), with
LaCAM3's swap emulation, compiled: the fleet layer's one PIBT.

:func:`step` gives every robot its next vertex from a configuration ``Q_from`` (robots'
vertices), honouring robots whose next vertex is already fixed in ``Q_to`` (LaCAM's
constraints) and the priority ``order``; :func:`fill` is the lifelong planner's form of it
(a robot with no vertex stays, and the others go on, until a deadline). Robots in order
take their best free vertex and push the robot standing there, which must move first or
the vertex is given up.

A :class:`Ranking` is the candidate scorer: each robot's neighbours and its own vertex by
its distance table's steps to goal, plus, in the rotation model (:mod:`.models`), the
quarter turns to face a neighbour (and one for staying); random tie-breaks; with a scatter
map (:mod:`.scatter`) the next vertex of its scatter path first. A robot without a table
stays rather than moves.

The rules of a step are :mod:`.conflicts`': no shared vertex, no swap, and (``no_cycles``)
no rotating cycle of robots (each moving into the cell another leaves at the same
instant), which robots that run late or early cannot execute. Its scratch arrays
(:class:`Workspace`) are reused from step to step.
"""
from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

from ..search.moves import now
from .conflicts import NONE, closes_rotation, has_rotation, is_swap
from .models import OMNI, ROTATION, turns
from .rng import rand
from .scatter import next_vertex, none

#: scratch of a step: occupancy now and next (per vertex), per robot its candidates, their
#: count and cursor, the keys of the candidates being ranked, the recursion stack, the swap partner, and the rotation check's
#: state and chain
Workspace = namedtuple("Workspace", ["occ_now", "occ_next", "cand", "clen", "cursor", "key",
                                     "stack", "swap", "state", "chain"])

#: the candidate scorer: ``table[slot[i], v]`` robot i's steps from ``v`` to its goal
#: (``slot[i]`` < 0: no goal), ``unreachable`` the entry of a vertex with no way there (-1:
#: none), the robot ``model`` with the robots' ``head``\ ings (rotation), a scatter ``smap``
Ranking = namedtuple("Ranking", ["table", "slot", "unreachable", "model", "head", "smap"])


@njit(cache=True, nogil=True)
def workspace(n_robots, n_vertices):
    """A :class:`Workspace` for a fleet."""
    return Workspace(np.full(n_vertices, NONE, np.int32), np.full(n_vertices, NONE, np.int32),
                     np.empty((n_robots, 5), np.int32),
                     np.zeros(n_robots, np.int32), np.zeros(n_robots, np.int32),
                     np.empty(5, np.float64), np.empty(n_robots, np.int32),
                     np.full(n_robots, NONE, np.int32),
                     np.zeros(n_robots, np.int32), np.empty(n_robots, np.int32))


@njit(cache=True, nogil=True)
def one_table_each(D, smap):
    """The :class:`Ranking` of the one-shot solvers: ``D[i]`` robot i's table (one
    component: no entry is unreachable), the omni model."""
    n = D.shape[0]
    return Ranking(D, np.arange(n), -1, OMNI, np.zeros(n, np.int64), smap)


@njit(cache=True, nogil=True, inline="always")
def _steps(table, s, u, unreachable):
    """The steps from ``u`` to the goal of ``table[s]`` (0 without one, ``s`` < 0; 1e9
    unreachable). (It takes one array: see :func:`.conflicts.is_swap`.)"""
    if s < 0:
        return 0.0
    d = table[s, u]
    return 1e9 if d == unreachable else float(d)


@njit(cache=True, nogil=True)
def dist(rank, i, u):
    """Robot ``i``'s steps from ``u`` to its goal (0 without one, 1e9 unreachable)."""
    return _steps(rank.table, rank.slot[i], u, rank.unreachable)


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
def _swap_required(pusher, puller, v_pusher, v_puller, nbrs, table, slot, no, goals, occ_now):
    sp, sq = slot[pusher], slot[puller]
    while _steps(table, sp, v_puller, no) < _steps(table, sp, v_pusher, no):
        n, nxt = _way_on(v_puller, v_pusher, nbrs, goals, occ_now)
        if n >= 2:
            return False
        if n <= 0:
            break
        v_pusher = v_puller
        v_puller = nxt
    return (_steps(table, sq, v_pusher, no) < _steps(table, sq, v_puller, no)
            and (_steps(table, sp, v_pusher, no) == 0
                 or _steps(table, sp, v_puller, no) < _steps(table, sp, v_pusher, no)))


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
def _swap_partner(i, Q_from, Q_to, nbrs, table, slot, no, goals, occ_now, cand):
    """LaCAM3's test: the robot ``i`` should swap with (pulling it into i's vertex), or
    NONE (``table``, ``slot``, ``no``: a :class:`Ranking`'s)."""
    best = cand[i, 0]
    j = occ_now[best]
    if (j != NONE and j != i and Q_to[j] == NONE
            and _swap_required(i, j, Q_from[i], Q_from[j], nbrs, table, slot, no, goals, occ_now)
            and _swap_possible(Q_from[j], Q_from[i], nbrs, goals, occ_now)):
        return j
    if best != Q_from[i]:
        for k in range(nbrs.shape[1]):
            u = nbrs[Q_from[i], k]
            if u < 0:
                continue
            a = occ_now[u]
            if (a != NONE and best != Q_from[a]
                    and _swap_required(a, i, Q_from[i], best, nbrs, table, slot, no, goals,
                                       occ_now)
                    and _swap_possible(best, Q_from[i], nbrs, goals, occ_now)):
                return a
    return NONE


@njit(cache=True, nogil=True)
def _pull_swap_partner(i, Q_from, Q_to, occ_now, occ_next, swap):
    s = swap[i]
    if (s != NONE and Q_to[s] == NONE and occ_next[Q_from[i]] == NONE
            and not closes_rotation(s, Q_from[i], Q_from, Q_to, occ_now)):
        occ_next[Q_from[i]] = s
        Q_to[s] = Q_from[i]


@njit(cache=True, nogil=True)
def _decide(i0, Q_from, Q_to, nbrs, rank, goals, ws, rng, flg_swap, no_cycles):
    """funcPIBT(i0) without recursion: True when robot ``i0`` (and everyone it pushed)
    found a vertex it may move to, False when it must stay. A robot on top of the stack
    first ranks its candidates (neighbours, then itself) by :class:`Ranking`, reversed
    when it should swap. (One function: each call of another would count references to
    every array it takes.)"""
    occ_now, occ_next, cand, clen, cursor = ws.occ_now, ws.occ_next, ws.cand, ws.clen, ws.cursor
    stack, swap, key = ws.stack, ws.swap, ws.key
    table, slot, no, head = rank.table, rank.slot, rank.unreachable, rank.head
    turning = rank.model == ROTATION
    sp = 0
    stack[0] = i0
    fresh = True                             # the robot on top has not ranked yet
    result = False
    returning = False
    while sp >= 0:
        i = stack[sp]
        if fresh:
            fresh = False
            s, v = slot[i], Q_from[i]
            h = head[i] if turning else 0
            preferred = next_vertex(rank.smap, np.int64(i) * nbrs.shape[0] + v)
            n = 0
            for d in range(nbrs.shape[1]):
                u = nbrs[v, d]
                if u < 0:
                    continue
                cand[i, n] = u
                k = 1.0 if s < 0 else _steps(table, s, u, no) + (turns(h, d) if turning else 0)
                r = rand(rng)
                key[n] = k + (-1e9 if u == preferred else r)
                n += 1
            cand[i, n] = v
            k = 0.0 if s < 0 else _steps(table, s, v, no) + (1.0 if turning else 0.0)
            r = rand(rng)
            key[n] = k + (-1e9 if v == preferred else r)
            n += 1
            for a in range(1, n):            # insertion sort by key
                c, k = cand[i, a], key[a]
                b = a - 1
                while b >= 0 and key[b] > k:
                    cand[i, b + 1], key[b + 1] = cand[i, b], key[b]
                    b -= 1
                cand[i, b + 1], key[b + 1] = c, k
            clen[i] = n
            cursor[i] = 0
            swap[i] = NONE
            if flg_swap:
                j = _swap_partner(i, Q_from, Q_to, nbrs, table, slot, no, goals, occ_now, cand)
                if j != NONE:
                    swap[i] = j
                    for a in range(n // 2):
                        t = cand[i, a]
                        cand[i, a] = cand[i, n - 1 - a]
                        cand[i, n - 1 - a] = t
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
                    no_cycles and u != Q_from[i]
                    and closes_rotation(i, u, Q_from, Q_to, occ_now)):
                cursor[i] += 1
                continue
            occ_next[u] = i
            Q_to[i] = u
            if j != NONE and u != Q_from[i] and Q_to[j] == NONE:
                sp += 1
                stack[sp] = j
                fresh = True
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
def _restore(Q_from, Q_to, ws):
    for i in range(Q_from.shape[0]):
        ws.occ_now[Q_from[i]] = NONE
        if Q_to[i] != NONE:
            ws.occ_next[Q_to[i]] = NONE


@njit(cache=True, nogil=True)
def step(Q_from, Q_to, order, nbrs, rank, goals, ws, rng, flg_swap):
    """Fill the undecided entries (NONE) of ``Q_to`` so that ``Q_from -> Q_to`` is a legal
    step without rotating cycles; False when that fails (a constraint conflicts, a robot
    with priority could not move, or the step would rotate a cycle). ``ws`` is restored
    for the next call."""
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
            if Q_to[i] == NONE and not _decide(i, Q_from, Q_to, nbrs, rank, goals, ws, rng,
                                               flg_swap, True):
                ok = False
                break
    if ok:
        ok = not has_rotation(Q_from, Q_to, occ_now, ws.state, ws.chain)
    _restore(Q_from, Q_to, ws)
    return ok


@njit(cache=True, nogil=True)
def fill(Q_from, Q_to, order, nbrs, rank, ws, rng, no_cycles, deadline):
    """The lifelong planner's step: every robot in ``order`` whose entry of ``Q_to`` is
    undecided takes a vertex by PIBT, and one that finds none stays while the others go
    on (the decided entries are moves into cells no robot stands on). False when
    ``deadline`` (a perf_counter value, 0: none) passed first, with ``Q_to`` unfinished.
    ``ws`` is restored for the next call."""
    n = Q_from.shape[0]
    for i in range(n):
        ws.occ_now[Q_from[i]] = i
    for i in range(n):
        if Q_to[i] != NONE:
            ws.occ_next[Q_to[i]] = i
    ok = True
    for r in range(n):
        if deadline > 0.0 and (r & 63) == 0 and now() > deadline:
            ok = False
            break
        i = order[r]
        if Q_to[i] == NONE:                  # (goals: only the swap emulation reads them)
            _decide(i, Q_from, Q_to, nbrs, rank, Q_from, ws, rng, False, no_cycles)
    _restore(Q_from, Q_to, ws)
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
    rank = one_table_each(D, none())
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
        if not step(out[t], Q_to, order, nbrs, rank, goals, ws, rng, True):
            return False, out[:t + 1].copy()
        out[t + 1] = Q_to
        for i in range(n):
            if D[i, Q_to[i]] != 0:
                pri[i] += 1.0
            else:
                pri[i] -= np.floor(pri[i])
        t += 1
