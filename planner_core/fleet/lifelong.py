"""A lifelong fleet planner: every time step, one action per robot, for robots whose errands
keep coming (the League of Robot Runners' setting).

Each step runs PIBT (priority inheritance with backtracking, Okumura et al., AIJ 2022) over
the cells, as the 2023 winners' planners do at their core: a robot's priority grows with the
steps since it got its errand, and it takes the free neighbour cell nearest its goal (on
the goal's shared distance table, :mod:`.goal_tables`), pushing the robot there first. In
the ``rotation`` model (:mod:`.models`) a robot whose chosen cell is not ahead turns toward
it and stays, and a robot that planned to move into the cell of one that stays waits too.
Two rules keep dense fleets from locking up: a robot leaving a dead end (:func:`way_out`)
toward its goal goes before every other, since the robot bound into the pocket cannot push
it out; and robots that may not follow one another never plan a cycle of moves, which none
of them could make. Last, :func:`.models.legalise` makes the joint action legal whatever
came before, so a step never answers an invalid joint action; past its budget it answers
every robot waiting. A step may compare rollouts of several steps and commit to a window
of the best one's joint actions, kept while the robots follow it (:class:`LifelongPlanner`).

What it does not do yet, against the field's best (WPPL: guidance graphs and LNS
refinement of the window; EPIBT: multi-action operations): see docs/BENCHMARKS.md for the
gap this leaves, and for the jams of opposing streams in one-cell aisles that traffic
rules would prevent.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from numba import njit

from .. import compiled
from ..clock import clock
from ..grid import Grid
from ..search.moves import now
from .goal_tables import DEFAULT_BYTES, GoalTables
from .graph import FleetGrid, fleet_grid
from .models import (F, ROTATION, apply, legalise, model_id, successor, toward, turns,
                     wait_action)
from .rng import rand, seed_state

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


#: the priority noise of a rollout after the first, in steps of an errand's age (the
#: noise table and the long runs: docs/BENCHMARKS.md)
NOISE = 8.0
#: the priority of a robot leaving a dead end on its way, over any errand's age: a robot
#: bound into a pocket cannot push out the one that stands in it (that one's only way is
#: the pusher's cell) and would wait at its mouth for good; the leaving one goes first
LEAVING = 1e9


@dataclass
class StepReport:
    """What one step did: ``status`` DONE or TIMED_OUT (every robot waits), the moves the
    final check cancelled, the tables built, the rollouts compared, and the step's time
    in ms."""
    status: int
    cancelled: int
    tables_built: int
    ms: float
    rollouts: int = 0


class LifelongPlanner:
    """The next action of every robot, step after step, on one map.

    ``grid``: the map (or a :class:`FleetGrid`); ``model``: ``"rotation"`` or ``"omni"``;
    ``follow``: a robot may move into the cell another leaves in the same step (LoRR's
    rules; off for robots that may run late); ``table_bytes``: the bound of the shared
    distance tables. :meth:`step` takes the robots' cells ``(x, y)``, headings and goal
    cells (``(-1, -1)``: none) and answers action ids (:data:`.models.ACTIONS`).

    With ``horizon`` > 0, a step compares PIBT rollouts of that many steps (the robots'
    priorities perturbed in all but the first) for up to ``rollout_share`` of its budget
    (or exactly ``rollouts`` of them, within the whole budget: a step's answer then does
    not depend on the machine's speed) and answers the first joint action of the best one.

    With ``window`` k > 1 (at most ``horizon``) the planner commits to the best rollout's
    first k joint actions (:attr:`committed`, each legal after the one before): while the
    robots are where the window said and keep their goals, the next steps answer its next
    joint actions without planning; when one is not (it ran late) or a goal changes, the
    step plans again from the robots' observed states and commits a new window. With
    ``replan``, every step plans afresh and the window is only answered (a fleet session's
    rule: whichever replica serves a step plans it alike; docs/BENCHMARKS.md compares it
    with following the window).
    """

    def __init__(self, grid: Grid | FleetGrid, robots: int, model: str = "rotation", *,
                 seed: int = 0, follow: bool = True, table_bytes: int = DEFAULT_BYTES,
                 horizon: int = 0, rollout_share: float = 0.5, rollouts: int = 0,
                 window: int = 1, replan: bool = False):
        compiled.ensure("fleet")
        if not 1 <= window <= max(1, horizon):
            raise ValueError(f"window must be from 1 to the horizon ({horizon}), not {window}")
        self.fg = grid if isinstance(grid, FleetGrid) else fleet_grid(grid)
        self.model = model_id(model)
        self.n = int(robots)
        self.follow = bool(follow)
        self.horizon, self.rollout_share = int(horizon), float(rollout_share)
        self.rollouts = int(rollouts)
        self.window, self.replan = int(window), bool(replan)
        #: the joint actions committed from this step on, ``(k, robots)`` (k = 0: none)
        self.committed = np.empty((0, self.n), np.int64)
        self._expected: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._cancelled = self._tried = 0     # the last step's legalised moves, rollouts
        self.tables = GoalTables(self.fg.nbrs, self.n, table_bytes)
        self.rng = seed_state(seed)
        self._goal = np.full(self.n, -2, np.int64)
        self._age = np.zeros(self.n, np.float64)
        self._tie = np.random.default_rng(seed).random(self.n)
        self._way_out = way_out(self.fg.nbrs)

    def vertices(self, cells: np.ndarray) -> np.ndarray:
        """Vertices of ``(n, 2)`` cells ``(x, y)``; -1 for ``(-1, -1)`` or a blocked cell."""
        cells = np.asarray(cells, np.int64).reshape(-1, 2)
        x, y = cells[:, 0], cells[:, 1]
        ok = (x >= 0) & (y >= 0) & (x < self.fg.width) & (y < self.fg.height)
        out = np.full(len(cells), -1, np.int64)
        out[ok] = self.fg.vertex[y[ok] * self.fg.width + x[ok]]
        return out

    def step(self, cells: np.ndarray, headings: np.ndarray, goals: np.ndarray,
             budget_ms: float, fixed: np.ndarray | None = None,
             ages: np.ndarray | None = None,
             seed: int | None = None) -> tuple[np.ndarray, StepReport]:
        """Action ids for robots at ``cells`` with ``headings`` (0 east, 1 south, 2 west,
        3 north; ignored in omni) going to ``goals``, within ``budget_ms``. ``fixed``: per
        robot an action id it does whatever is answered (a move released to it before, into
        a cell no robot stands on), or -1; the answer keeps them, late or not. ``ages``:
        the steps each robot has had its goal, its priority (default: counted here, from
        the goals each step gives; a fleet session gives its own, the same on every
        replica). ``seed``: the step's random state starts from it (a fleet session's
        step number: every replica draws alike); default: it goes on from the last
        step's."""
        t0 = time.perf_counter()
        if seed is not None:
            self.rng = seed_state(seed)
        deadline = t0 + budget_ms / 1000.0
        pos = self.vertices(cells)
        if len(pos) != self.n or (pos < 0).any():
            bad = np.flatnonzero(pos < 0)[:5].tolist()
            raise ValueError(f"{len(pos)} robots for a planner of {self.n}, or robots off "
                             f"the free cells: {bad}")
        head = np.asarray(headings, np.int64) % 4
        fixed = np.full(self.n, -1, np.int64) if fixed is None else \
            np.asarray(fixed, np.int64)
        pinned = fixed >= 0
        goal = self.vertices(goals)
        fresh = goal != self._goal
        self._goal = goal
        if ages is not None:
            self._age = np.asarray(ages, np.float64).copy()
        else:
            self._age[fresh] = 0.0
            self._age[~fresh & (goal >= 0)] += 1.0
            self._age[goal == pos] = 0.0
        built = self.tables.built
        self._cancelled = self._tried = 0
        if self.replan or not self._on_window(pos, head, goal) or \
                (self.committed[0][pinned] != fixed[pinned]).any():
            self.committed = self._plan(pos, head, goal, fixed, t0, budget_ms, deadline)
        actions = self.committed[0].copy() if len(self.committed) else \
            np.full(self.n, wait_action(self.model), np.int64)
        status = DONE if len(self.committed) else TIMED_OUT
        if clock() > deadline:                   # late (or stopped): everyone waits
            actions[:] = wait_action(self.model)
            self.committed = self.committed[:0]
            status = TIMED_OUT
        actions[pinned] = fixed[pinned]
        self._advance(pos, head, goal, actions)
        return actions, StepReport(int(status), int(self._cancelled),
                                   self.tables.built - built,
                                   (time.perf_counter() - t0) * 1000.0, self._tried)

    def _on_window(self, pos, head, goal) -> bool:
        """True when a committed joint action remains and the robots stand where the window
        put them, with the goals it was planned for."""
        self._cancelled = self._tried = 0
        if len(self.committed) == 0 or self._expected is None:
            return False
        want_pos, want_head, want_goal = self._expected
        return bool((want_pos == pos).all() and (want_goal == goal).all()
                    and (self.model != ROTATION or (want_head == head).all()))

    def _advance(self, pos, head, goal, actions) -> None:
        """Where the robots will be after ``actions`` (what the next step expects), and
        the window moved on by one joint action."""
        nxt_pos, nxt_head = apply(self.model, self.fg.nbrs, pos, head, actions)
        self._expected = (nxt_pos, nxt_head, goal.copy())
        self.committed = self.committed[1:]

    def _plan(self, pos, head, goal, fixed, t0, budget_ms, deadline) -> np.ndarray:
        """A new window from the observed states: ``(k, robots)`` joint actions (none when
        the budget ran out)."""
        slot = self.tables.slots(goal, deadline - 0.25 * budget_ms / 1000.0)
        prio = self._age + self._tie + LEAVING * self._leaving(pos, slot)
        if self.horizon > 0:
            window, self._tried = self._best_rollout(
                pos, head, slot, prio, fixed, t0 + self.rollout_share * budget_ms / 1000.0,
                deadline)
            if self._tried:     # a rollout's joint actions were legalised as they were made
                return window
        actions = np.empty(self.n, np.int64)
        status, self._cancelled = step_actions(
            self.model, self.fg.nbrs, pos, head, slot, self.tables.slab,
            self.tables.unreachable, np.argsort(-prio, kind="stable"), self.rng, self.follow,
            deadline, fixed, actions)
        return actions[None] if status == DONE else np.empty((0, self.n), np.int64)

    def _leaving(self, pos, slot) -> np.ndarray:
        """The robots in a dead end whose way to their goal leads out of it."""
        out = self._way_out[pos]
        go = (out >= 0) & (slot >= 0)
        s, slab = slot[go], self.tables.slab
        go[go] = slab[s, out[go]] < slab[s, pos[go]]
        return go

    def _best_rollout(self, pos, head, slot, prio, fixed, until, deadline):
        """The first ``window`` joint actions of the best rollout started before
        ``until``, or of the best of :attr:`rollouts` (0 tried when none finished)."""
        best = np.empty((self.window, self.n), np.int64)
        best_score, tried = -np.inf, 0
        first = np.empty((self.window, self.n), np.int64)
        noise = np.random.default_rng(int(self.rng[0] % (1 << 32)))
        while (tried < self.rollouts) if self.rollouts else \
                (tried == 0 or time.perf_counter() < until):
            p = prio if tried == 0 else prio + noise.random(self.n) * NOISE
            order = np.argsort(-p, kind="stable")
            score = rollout(self.model, self.fg.nbrs, pos, head, slot, self.tables.slab,
                            self.tables.unreachable, order, self.rng, self.follow,
                            self.horizon, deadline, fixed, first)
            if score == -np.inf:
                break
            tried += 1
            if score > best_score:
                best_score = score
                best[:] = first
        return best, tried
