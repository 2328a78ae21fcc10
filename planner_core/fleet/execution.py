"""Execution by dependencies: robots that run late, without giving up following.

A planner answers a window of joint actions in the rotation model (:mod:`.models`: ``F``,
``R``, ``C``, ``W``), planned as if every robot kept time. Real robots do not: an action
takes several ticks, and a robot may be held for any number of them. The executor keeps,
for every cell, the order in which the committed actions visit it (a temporal plan graph,
Hönig et al., RA-L 2019; the League of Robot Runners 2026 start-kit's default executor), and
lets a robot start a forward move only when the robots planned into that cell before it
have left it. Turns never wait. However late any robot runs, no two robots ever hold one
cell (a moving robot holds both the cell it leaves and the one it enters until the move
ends), and since the order is the plan's order of time, no one waits forever.

:class:`DependencyExecutor` holds each robot's **staged** actions (committed, not yet
done) and the cells' visiting orders. :meth:`~DependencyExecutor.adopt` appends a new
window, planned from where the staged actions end (:attr:`~DependencyExecutor.predicted`),
then keeps of the staged actions only what the robots can do within the window if no one
runs late (the rest is planned again next time, from the new prediction).
:meth:`~DependencyExecutor.tick` takes the actions each robot finished since the last tick
and answers which robots may go now. Both are compiled (numba) and linear in the robots
and their staged actions.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .models import C, F, R, W


@njit(cache=True, nogil=True)
def _push(first, last, nxt, who, used, cell, robot):
    """Append ``robot`` to ``cell``'s visiting order (a linked list in a pool)."""
    k = used[0]
    used[0] = k + 1
    who[k] = robot
    nxt[k] = -1
    if last[cell] < 0:
        first[cell] = k
    else:
        nxt[last[cell]] = k
    last[cell] = k


@njit(cache=True, nogil=True)
def _pop(first, last, nxt, cell):
    """Drop the first robot of ``cell``'s visiting order."""
    k = first[cell]
    first[cell] = nxt[k]
    if nxt[k] < 0:
        last[cell] = -1


@njit(cache=True, nogil=True, inline="always")
def _front(first, who, cell):
    k = first[cell]
    return who[k] if k >= 0 else -1


@njit(cache=True, nogil=True)
def _turn(h, a):
    if a == R:
        return (h + 1) % 4
    if a == C:
        return (h + 3) % 4
    return h


@njit(cache=True, nogil=True)
def _adopt(nbrs, pos, head, pred_pos, pred_head, staged, count, plan, window,
           first, last, nxt, who, used, out_staged, out_count):
    """Append ``plan``'s first ``window`` joint actions to the staged actions (from the
    predicted states) and to the cells' orders, then simulate ``window`` rounds without
    delays from the robots' states and keep what they reach. Returns the new orders
    ``(first, last, nxt, who, used)``; writes the kept staged actions and the new
    prediction in place."""
    n = pos.shape[0]
    cap = staged.shape[1]
    steps = min(plan.shape[0], window)
    v, h = pred_pos.copy(), pred_head.copy()
    dropped = np.zeros(n, np.bool_)
    for t in range(steps):                   # 1. stage the window, in the plan's order
        for i in range(n):
            a = plan[t, i]
            if a == W or dropped[i] or count[i] >= cap:
                continue
            if a == F:
                u = nbrs[v[i], h[i]]
                if u < 0:                    # an illegal move: the rest is dropped
                    dropped[i] = True
                    continue
                _push(first, last, nxt, who, used, u, i)
                v[i] = u
            else:
                h[i] = _turn(h[i], a)
            staged[i, count[i]] = a
            count[i] += 1
    nv = nbrs.shape[0]
    f2 = np.full(nv, -1, np.int64)
    l2 = np.full(nv, -1, np.int64)
    size = n + used[0]
    x2 = np.empty(size, np.int64)
    w2 = np.empty(size, np.int64)
    u2 = np.zeros(1, np.int64)
    cur_v, cur_h = pos.copy(), head.copy()
    done = np.zeros(n, np.int64)
    for i in range(n):                       # every robot first holds its own cell
        _push(f2, l2, x2, w2, u2, cur_v[i], i)
    moved = np.full(n, -1, np.int64)
    for _ in range(window):                  # 2. rounds without delays
        for i in range(n):
            moved[i] = -1
            if done[i] >= count[i]:
                continue
            a = staged[i, done[i]]
            if a == F:
                u = nbrs[cur_v[i], cur_h[i]]
                if _front(first, who, u) == i:
                    moved[i] = cur_v[i]
                    cur_v[i] = u
                    done[i] += 1
            else:
                cur_h[i] = _turn(cur_h[i], a)
                done[i] += 1
        for i in range(n):
            if moved[i] >= 0:
                _pop(first, last, nxt, moved[i])
                _push(f2, l2, x2, w2, u2, cur_v[i], i)
    for i in range(n):                       # 3. keep what was reached
        out_count[i] = done[i]
        for k in range(done[i]):
            out_staged[i, k] = staged[i, k]
        pred_pos[i] = cur_v[i]
        pred_head[i] = cur_h[i]
    return f2, l2, x2, w2, u2


@njit(cache=True, nogil=True)
def _tick(nbrs, pos, head, staged, count, finished, first, last, nxt, who, go):
    """Apply the actions each robot ``finished`` (counts, at most its staged) in order,
    then write ``go``: a robot with a staged action may start it when it is a turn, or a
    forward move into a cell whose order has it first (or nobody)."""
    n = pos.shape[0]
    for i in range(n):
        k = finished[i]
        if k <= 0:
            continue
        for j in range(k):
            a = staged[i, j]
            if a == F:
                _pop(first, last, nxt, pos[i])
                pos[i] = nbrs[pos[i], head[i]]
            else:
                head[i] = _turn(head[i], a)
        for j in range(count[i] - k):
            staged[i, j] = staged[i, j + k]
        count[i] -= k
    for i in range(n):
        if count[i] == 0:
            go[i] = False
        elif staged[i, 0] != F:
            go[i] = True
        else:
            f = _front(first, who, nbrs[pos[i], head[i]])
            go[i] = f < 0 or f == i


class DependencyExecutor:
    """GO or STOP for every robot at every tick, from the committed plan's visiting order.

    ``nbrs``: ``(V, 4)`` neighbour vertices (-1 where none; :class:`.graph.FleetGrid`);
    ``pos``, ``head``: the robots' vertices and headings now (0 east, 1 south, 2 west,
    3 north); ``window``: the joint actions of a plan that are staged (the rest is
    planned again); ``capacity``: staged actions a robot may hold.
    """

    def __init__(self, nbrs: np.ndarray, pos: np.ndarray, head: np.ndarray, window: int,
                 capacity: int = 16):
        if window < 1 or capacity < window:
            raise ValueError(f"window {window} must be from 1 to the capacity {capacity}")
        self.nbrs = np.ascontiguousarray(nbrs, np.int64)
        self.pos = np.array(pos, np.int64)
        self.head = np.array(head, np.int64) % 4
        self.n, self.window = len(self.pos), int(window)
        #: where each robot's staged actions end, if no one runs late: the next plan's start
        self.predicted = (self.pos.copy(), self.head.copy())
        self.staged = np.zeros((self.n, capacity), np.int64)
        self.count = np.zeros(self.n, np.int64)
        nv = len(self.nbrs)
        self._first = np.full(nv, -1, np.int64)
        self._last = np.full(nv, -1, np.int64)
        self._nxt = np.empty(self.n, np.int64)
        self._who = np.empty(self.n, np.int64)
        self._used = np.zeros(1, np.int64)
        for i, v in enumerate(self.pos):
            _push(self._first, self._last, self._nxt, self._who, self._used, v, i)
        self._go = np.zeros(self.n, np.bool_)

    def actions(self, i: int) -> np.ndarray:
        """Robot ``i``'s staged actions, the one under way (or next) first."""
        return self.staged[i, :self.count[i]].copy()

    def adopt(self, plan: np.ndarray) -> np.ndarray:
        """Stage ``plan`` (``(k, robots)`` action ids, planned from :attr:`predicted`) and
        keep what the robots reach in :attr:`window` rounds without delays; returns each
        robot's staged count (the staged actions before it stay a prefix)."""
        plan = np.ascontiguousarray(plan, np.int64).reshape(-1, self.n)
        grow = int((plan[:self.window] == F).sum())
        if self._used[0] + grow > len(self._who):
            size = self._used[0] + grow + self.n
            self._nxt = np.resize(self._nxt, size)
            self._who = np.resize(self._who, size)
        out_staged = np.zeros_like(self.staged)
        out_count = np.zeros_like(self.count)
        pp, ph = self.predicted
        self._first, self._last, self._nxt, self._who, self._used = _adopt(
            self.nbrs, self.pos, self.head, pp, ph, self.staged, self.count, plan,
            self.window, self._first, self._last, self._nxt, self._who, self._used,
            out_staged, out_count)
        self.staged, self.count = out_staged, out_count
        return self.count.copy()

    def tick(self, finished: np.ndarray | None = None) -> np.ndarray:
        """``finished``: per robot, the staged actions it completed since the last tick
        (default none). Returns per robot True (GO: start or go on with its next staged
        action) or False (STOP); ValueError when a robot finished more than it had."""
        f = np.zeros(self.n, np.int64) if finished is None else \
            np.ascontiguousarray(finished, np.int64)
        over = np.flatnonzero((f < 0) | (f > self.count)) if len(f) == self.n else [-1]
        if len(over):
            i = int(over[0])
            raise ValueError(f"{len(f)} finished counts for {self.n} robots" if i < 0 else
                             f"robot {i} finished {int(f[i])} actions of "
                             f"{int(self.count[i])} staged")
        _tick(self.nbrs, self.pos, self.head, self.staged, self.count, f,
              self._first, self._last, self._nxt, self._who, self._go)
        return self._go.copy()
