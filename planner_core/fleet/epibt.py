"""PIBT over multi-action operations in the rotation model, then LNS over them (EPIBT:
Yukhnevich and Andreychuk 2025, lunjohnzhang/EPIBT ``src/planner/epibt/``), the step of the
lifelong planner (:mod:`.lifelong`) under the League of Robot Runners' rules.

Each robot holds an *operation*: :data:`DEPTH` actions of F/R/C/W (:func:`operations`: at
depth 3, the 17 that are not the same cells as another and end in no turn). The operations of all robots
are conflict-free at every depth: no two robots on one cell, no two crossing one edge (a
robot may follow another). A step starts from last step's operations shifted by one action
(``FRF`` becomes ``RFW``), which are still conflict-free, so whatever the budget cuts the
answer is legal. Then, robot by robot, nearest its goal first: the robot takes its best
operation whose cells and edges at most one other robot holds, evicting that one (which
must be farther from its goal) to find another in turn, as PIBT pushes. An operation's
worth is the heading-aware distance (:mod:`.goal_tables`, with a guidance's costs) from the
state it ends in, or the depth at which it stands on the goal. The rest of the budget
improves the joint operations (LNS): a random robot is replanned the same way, evicting
any robot, and the change is kept only when the robots' weighted gain does not fall. The
first action of every robot's operation is the step's joint action.

Kernels only: numba, no Python objects, the GIL released (the LNS runs on both cores).
"""
from __future__ import annotations

from functools import lru_cache
from itertools import product

import numpy as np
from numba import njit

from ..search.moves import now
from .models import C, F, R, W

#: actions per operation (EPIBT's depth), by default
DEPTH = 3


def _worth(name: str) -> int:
    """EPIBT's order of operations: moves sooner are worth more, waits and turns less."""
    n = len(name)
    return sum((n - d + 1) * 10 if a == "F" else -(n - d) * (3 if a == "W" else 2)
               for d, a in enumerate(name))


def _kept(name: str) -> bool:
    """EPIBT's pruning: no turn at the end (the worth of the state it ends in sees it), no
    turn undone before the next move, no three like turns between moves."""
    run: list[str] = []
    for a in name + "F":
        if a == "F":
            turns = [t for t in run if t != "W"]
            if len(set(turns)) > 1 or len(turns) >= 3:
                return False
            run = []
        else:
            run.append(a)
    return name.rstrip("W").endswith("F") or not name.strip("W")


def _cells(name: str) -> tuple:
    """The cells an operation visits from (0, 0) heading east, and its last heading: two
    operations alike in these hold the same cells at every depth."""
    x = y = h = 0
    out = []
    for a in name:
        if a == "F":
            x, y = x + (1, 0, -1, 0)[h], y + (0, 1, 0, -1)[h]
        elif a in "RC":
            h = (h + (1 if a == "R" else 3)) % 4
        out.append((x, y))
    return tuple(out), h


@lru_cache(maxsize=None)
def operations(depth: int = DEPTH) -> tuple[np.ndarray, np.ndarray]:
    """The operations of ``depth`` actions, ``(K, depth)`` action ids (0 all waits; the
    later ones tried first among equals), and per operation the one it becomes after its
    first action (its tail, then a wait). Depth 3 gives EPIBT's 17, and the two of one
    turn then waits (pruned by EPIBT; here for robots held to a turn)."""
    names = ["".join(p) for p in product("FRCW", repeat=depth)]
    names = [n for n in names if _kept(n)]
    seen, kept = set(), []
    for n in sorted(names, key=_worth, reverse=True):       # stable: R before C
        if _cells(n) not in seen:
            seen.add(_cells(n))
            kept.append(n)
    kept += [a + "W" * (depth - 1) for a in "RC"]       # a turn a robot is held to
    kept = ["W" * depth] + sorted((n for n in kept if n != "W" * depth), key=_worth)
    code = {"F": F, "R": R, "C": C, "W": W}
    ops = np.array([[code[a] for a in n] for n in kept], np.int64)
    nxt = np.array([kept.index(n[1:] + "W") for n in kept], np.int64)
    return ops, nxt


#: times a robot may be replanned within one robot's search (EPIBT's revisit bound)
REVISITS = 10
ACCEPTED, FAILED, REJECTED = 0, 1, 2


@njit(cache=True, nogil=True)
def operation_paths(nbrs, pos, head, ops):
    """Per robot and operation, the vertex after each action ``cells[r, k, d]``, the edge
    crossed by it ``edges[r, k, d]`` (-1: none; an edge's id is the same both ways) and the
    state it ends in ``end[r, k]`` (``v * 4 + h``; -1 when the operation leaves the free
    cells)."""
    n, k_ops, depth = pos.shape[0], ops.shape[0], ops.shape[1]
    cells = np.empty((n, k_ops, depth), np.int64)
    edges = np.full((n, k_ops, depth), -1, np.int64)
    end = np.full((n, k_ops), -1, np.int64)
    for r in range(n):
        for k in range(k_ops):
            v, h = pos[r], head[r]
            ok = True
            for d in range(depth):
                a = ops[k, d]
                if a == F:
                    u = nbrs[v, h]
                    if u < 0:
                        ok = False
                        break
                    edges[r, k, d] = v * 2 + h if h < 2 else u * 2 + (h - 2)
                    v = u
                elif a == R:
                    h = (h + 1) % 4
                elif a == C:
                    h = (h + 3) % 4
                cells[r, k, d] = v
            if ok:
                end[r, k] = v * 4 + h
    return cells, edges, end


@njit(cache=True, nogil=True)
def operation_worth(cells, end, goal, slot, slab, unreachable):
    """``sd[r, k]``: how far robot ``r`` is from its goal after operation ``k`` (lower is
    better; the table's cost from the state it ends in plus :data:`DEPTH`, or the depth at
    which it first stands on the goal), times the operation count, less ``k`` (so the
    later of equals is preferred); invalid operations get the largest value."""
    n, k_ops, depth = cells.shape
    sd = np.full((n, k_ops), np.iinfo(np.int64).max, np.int64)
    for r in range(n):
        for k in range(k_ops):
            if end[r, k] < 0:
                continue
            if slot[r] < 0:
                dist = 0
            else:
                dist = np.int64(slab[slot[r], end[r, k]])
                if dist == unreachable:
                    dist = 1 << 30
                dist += depth
                for d in range(depth):
                    if cells[r, k, d] == goal[r]:
                        dist = d
                        break
            sd[r, k] = dist * k_ops - k
    return sd


@njit(cache=True, nogil=True)
def candidates(sd, ops, fixed):
    """Per robot its valid operations but the all-wait one, best first (``cand[r, :m[r]]``);
    a robot with ``fixed[r]`` >= 0 only those that start with that action."""
    n, k_ops = sd.shape
    cand = np.empty((n, k_ops), np.int64)
    m = np.zeros(n, np.int64)
    big = np.iinfo(np.int64).max
    for r in range(n):
        order = np.argsort(sd[r])
        for k in order:
            if k != 0 and sd[r, k] != big and (fixed[r] < 0 or ops[k, 0] == fixed[r]):
                cand[r, m[r]] = k
                m[r] += 1
    return cand, m


@njit(cache=True, nogil=True, inline="always")
def _one(answer, x):
    """The holder so far with ``x`` seen too: -1 none, -2 more than one."""
    if x < 0 or answer == -2 or answer == x:
        return answer
    return x if answer == -1 else -2


@njit(cache=True, nogil=True, inline="always")
def _holder(r, k, cells, edges, used_pos, used_edge, rules):
    """The one robot whose cells or edges operation ``k`` of ``r`` would share, -1 for
    none, -2 for more than one (or a cell that cannot be freed). ``rules``: ``(occ_now,
    pos, follow)``; without ``follow`` a robot may not enter a cell another stands on the
    depth before (now: whoever stands there, who cannot be moved), nor may another enter
    the cell it leaves."""
    occ_now, pos, follow = rules
    answer = -1
    for d in range(cells.shape[2]):
        b = cells[r, k, d]
        answer = _one(answer, used_pos[b, d])
        e = edges[r, k, d]
        if e >= 0:
            answer = _one(answer, used_edge[e, d])
        if not follow:
            a = pos[r] if d == 0 else cells[r, k, d - 1]
            if a != b:
                if d == 0:
                    if occ_now[b] >= 0 and occ_now[b] != r:
                        return -2
                else:
                    answer = _one(answer, used_pos[b, d - 1])
                answer = _one(answer, used_pos[a, d])
        if answer == -2:
            return -2
    return answer


@njit(cache=True, nogil=True, inline="always")
def _mark(r, k, cells, edges, used_pos, used_edge, who):
    """Mark (``who`` = r) or clear (``who`` = -1) the cells and edges of ``r``'s ``k``."""
    for d in range(cells.shape[2]):
        used_pos[cells[r, k, d], d] = who
        e = edges[r, k, d]
        if e >= 0:
            used_edge[e, d] = who


@njit(cache=True, nogil=True)
def _place(r, k, desires, cells, edges, used_pos, used_edge, sd, power, score, sign):
    """Give robot ``r`` operation ``k`` (``sign`` 1) or take it away (-1): its cells and
    edges marked or cleared, and ``score[0]`` (the weighted gain over all waiting) moved."""
    if sign > 0:
        desires[r] = k
        _mark(r, k, cells, edges, used_pos, used_edge, r)
    else:
        _mark(r, k, cells, edges, used_pos, used_edge, -1)
    score[0] += sign * power[r] * float(sd[r, 0] - sd[r, k])


@njit(cache=True, nogil=True, inline="always")
def _enter(r, stamp, visited, visits, on_stack, cursor, old, desires):
    """Robot ``r`` joins the search's stack: a visit counted (this search's, ``stamp``),
    its candidates from the first, its operation kept to undo to."""
    if visited[r] != stamp:
        visits[r] = 0
    visits[r] += 1
    visited[r] = stamp
    on_stack[r] = stamp
    cursor[r] = 0
    old[r] = desires[r]


@njit(cache=True, nogil=True)
def _search(root, lns, desires, cells, edges, used_pos, used_edge, sd, cand, m, power,
            prio, score, marks, stamp, deadline, stack, child, cursor, old, rules):
    """Replan robot ``root`` (its operation already removed), evicting one robot at a time
    (Okumura et al.'s PIBT recursion over operations, on an explicit stack). Without
    ``lns`` only robots of lower priority (``prio`` above the root's) are evicted; with it
    any robot may be, and the result stands only when ``score`` did not fall below
    ``score[1]`` (the score before). ``marks``: per robot the stamp of its last visit, its
    visits within that stamp, and the stamp while it is on the stack (placed by this
    search). Returns ACCEPTED, FAILED (every robot as before) or
    REJECTED (past ``deadline``, or the LNS change was worse; every robot as before)."""
    visited, visits, on_stack = marks[0], marks[1], marks[2]
    limit = prio[root]
    top = 0
    stack[0] = root
    calls = 0
    result = -1                               # -1: the frame on top tries its next
    _enter(root, stamp, visited, visits, on_stack, cursor, old, desires)
    while True:
        r = stack[top]
        if result == FAILED:                  # the evicted child found nothing: undo
            c = child[top]
            _place(r, desires[r], desires, cells, edges, used_pos, used_edge, sd, power,
                   score, -1)
            _place(c, desires[c], desires, cells, edges, used_pos, used_edge, sd, power,
                   score, 1)
            result = -1
        elif result == REJECTED:
            c = child[top]
            _place(r, desires[r], desires, cells, edges, used_pos, used_edge, sd, power,
                   score, -1)
            _place(c, desires[c], desires, cells, edges, used_pos, used_edge, sd, power,
                   score, 1)
            desires[r] = old[r]
            if top == 0:
                return REJECTED
            top -= 1
            continue
        pushed = False
        while cursor[r] < m[r]:
            k = cand[r, cursor[r]]
            cursor[r] += 1
            to = _holder(r, k, cells, edges, used_pos, used_edge, rules)
            if to == -1:
                _place(r, k, desires, cells, edges, used_pos, used_edge, sd, power, score, 1)
                if lns and score[0] < score[1] - 1e-6:
                    _place(r, k, desires, cells, edges, used_pos, used_edge, sd, power,
                           score, -1)
                    desires[r] = old[r]
                    result = REJECTED
                else:
                    return ACCEPTED
                break
            if to == -2:
                continue
            if on_stack[to] == stamp or (visited[to] == stamp and visits[to] >= REVISITS) \
                    or (not lns and prio[to] <= limit):
                continue
            _place(to, desires[to], desires, cells, edges, used_pos, used_edge, sd, power,
                   score, -1)
            _place(r, k, desires, cells, edges, used_pos, used_edge, sd, power, score, 1)
            child[top] = to
            top += 1
            stack[top] = to
            _enter(to, stamp, visited, visits, on_stack, cursor, old, desires)
            calls += 1
            pushed = True
            break
        if result == REJECTED:                # the LNS change was worse: unwind
            if top == 0:
                return REJECTED
            top -= 1
            continue
        if pushed:
            if (calls & 3) == 0 and deadline > 0.0 and now() > deadline:
                top -= 1                      # the child never started: undo at its parent
                result = REJECTED
            continue
        desires[r] = old[r]                   # no operation: as before, and back
        on_stack[r] = 0
        if top == 0:
            return FAILED
        top -= 1
        result = FAILED


@njit(cache=True, nogil=True)
def _scratch(n):
    return (np.empty(n + 1, np.int64), np.empty(n + 1, np.int64), np.zeros(n, np.int64),
            np.zeros(n, np.int64))


@njit(cache=True, nogil=True)
def start(desires, cells, edges, sd, power, n_vertices):
    """Mark the robots' ``desires`` (conflict-free) into new ``used_pos``/``used_edge``;
    returns them and the score."""
    n, _, depth = cells.shape
    used_pos = np.full((n_vertices, depth), -1, np.int64)
    used_edge = np.full((2 * n_vertices, depth), -1, np.int64)
    score = np.zeros(2, np.float64)
    for r in range(n):
        _place(r, desires[r], desires, cells, edges, used_pos, used_edge, sd, power, score, 1)
    return used_pos, used_edge, score


@njit(cache=True, nogil=True)
def pibt(order, desires, cells, edges, used_pos, used_edge, sd, cand, m, power, prio, score,
         deadline, rules):
    """EPIBT's pass: each robot in ``order`` not yet replanned in it is, PIBT-style;
    stops at ``deadline`` (the rest keep their operations). Returns the robots done."""
    n = order.shape[0]
    marks = np.zeros((3, n), np.int64)
    stack, child, cursor, old = _scratch(n)
    for idx in range(n):
        if deadline > 0.0 and now() > deadline:
            return idx
        r = order[idx]
        if marks[0, r] == 1:
            continue
        _place(r, desires[r], desires, cells, edges, used_pos, used_edge, sd, power, score, -1)
        score[1] = score[0]
        if _search(r, False, desires, cells, edges, used_pos, used_edge, sd, cand, m, power,
                   prio, score, marks, 1, deadline, stack, child, cursor, old, rules) != ACCEPTED:
            _place(r, desires[r], desires, cells, edges, used_pos, used_edge, sd, power,
                   score, 1)
    return n


@njit(cache=True, nogil=True)
def lns(seed, tries, desires, cells, edges, used_pos, used_edge, sd, cand, m, power, prio,
        score, deadline, rules):
    """Up to ``tries`` replans of random robots (xorshift from ``seed``), each kept only
    when the score does not fall; stops at ``deadline``. Returns the tries made."""
    n = desires.shape[0]
    marks = np.zeros((3, n), np.int64)
    stack, child, cursor, old = _scratch(n)
    x = np.uint64(seed) * np.uint64(2654435761) + np.uint64(1)
    for t in range(tries):
        if deadline > 0.0 and (t & 15) == 0 and now() > deadline:
            return t
        x ^= x << np.uint64(13)
        x ^= x >> np.uint64(7)
        x ^= x << np.uint64(17)
        r = np.int64(x % np.uint64(n))
        _place(r, desires[r], desires, cells, edges, used_pos, used_edge, sd, power, score, -1)
        score[1] = score[0] + power[r] * float(sd[r, 0] - sd[r, desires[r]])
        if _search(r, True, desires, cells, edges, used_pos, used_edge, sd, cand, m, power,
                   prio, score, marks, t + 1, deadline, stack, child, cursor, old, rules) \
                != ACCEPTED:
            _place(r, desires[r], desires, cells, edges, used_pos, used_edge, sd, power,
                   score, 1)
    return tries
