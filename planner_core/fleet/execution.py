"""Execution by dependencies: robots that run late, without giving up following.

A planner answers a window of joint actions (:mod:`.models`: ``F``, ``R``, ``C``, ``W`` in
the rotation model, moves east, south, west, north and waits in omni), planned as if
every robot kept time. Real robots do not: an action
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

from .models import OMNI_WAIT, ROTATION, W, successor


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


@njit(cache=True, nogil=True, inline="always")
def _moves(model, a):
    """Action ``a`` enters another vertex (``F``; in omni a move east, south, west or
    north)."""
    return a == 0 if model == ROTATION else a < 4


@njit(cache=True, nogil=True, inline="always")
def _waits(model, a):
    return a == (W if model == ROTATION else OMNI_WAIT)


@njit(cache=True, nogil=True)
def _adopt(model, nbrs, pos, head, pred_pos, pred_head, staged, count, plan, window,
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
            if _waits(model, a) or dropped[i] or count[i] >= cap:
                continue
            u, hh = successor(model, nbrs, v[i], h[i], a)
            if u < 0:                        # an illegal move: the rest is dropped
                dropped[i] = True
                continue
            if _moves(model, a):
                _push(first, last, nxt, who, used, u, i)
            v[i], h[i] = u, hh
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
            u, hh = successor(model, nbrs, cur_v[i], cur_h[i], a)
            if not _moves(model, a):
                cur_h[i] = hh
                done[i] += 1
            elif _front(first, who, u) == i:
                moved[i] = cur_v[i]
                cur_v[i] = u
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
def _tick(model, nbrs, pos, head, staged, count, finished, first, last, nxt, who, go):
    """Apply the actions each robot ``finished`` (counts, at most its staged) in order,
    then write ``go``: a robot with a staged action may start it when it is a turn, or a
    move into a cell whose order has it first (or nobody)."""
    n = pos.shape[0]
    for i in range(n):
        k = finished[i]
        if k <= 0:
            continue
        for j in range(k):
            a = staged[i, j]
            u, hh = successor(model, nbrs, pos[i], head[i], a)
            if _moves(model, a):
                _pop(first, last, nxt, pos[i])
            pos[i], head[i] = u, hh
        for j in range(count[i] - k):
            staged[i, j] = staged[i, j + k]
        count[i] -= k
    for i in range(n):
        if count[i] == 0:
            go[i] = False
        elif not _moves(model, staged[i, 0]):
            go[i] = True
        else:
            u, _ = successor(model, nbrs, pos[i], head[i], staged[i, 0])
            f = _front(first, who, u)
            go[i] = f < 0 or f == i


@njit(cache=True, nogil=True)
def _export(model, nbrs, pos, head, staged, count, first, nxt, who, mark):
    """The cells' visiting orders that the robots' staged moves touch, as ``(cells,
    lengths, robots)``: each such cell, its order's length, and its robots in order."""
    n = pos.shape[0]
    cells, lens, robots = [0], [0], [0]
    cells.pop(), lens.pop(), robots.pop()
    for i in range(n):
        v, h = pos[i], head[i]
        for j in range(-1, count[i]):
            if j >= 0:
                a = staged[i, j]
                v, h = successor(model, nbrs, v, h, a)
                if not _moves(model, a):
                    continue
            if mark[v]:
                continue
            mark[v] = True
            k, m = first[v], 0
            while k >= 0:
                robots.append(who[k])
                m += 1
                k = nxt[k]
            cells.append(v)
            lens.append(m)
    for v in cells:
        mark[v] = False
    return np.array(cells, np.int64), np.array(lens, np.int64), np.array(robots, np.int64)


@njit(cache=True, nogil=True)
def _import(cells, lens, robots, first, last, nxt, who, used):
    """Rebuild the visiting orders that :func:`_export` wrote."""
    k = 0
    for c in range(cells.shape[0]):
        for _ in range(lens[c]):
            _push(first, last, nxt, who, used, cells[c], robots[k])
            k += 1


@njit(cache=True, nogil=True)
def _visits(model, nbrs, pos, head, staged, count):
    """Each robot's visits of cells in its path's order (the one it holds now first):
    their cells, the staged action that enters each (-1: held now) and the one that
    leaves it (-1: none staged), and each robot's number of visits."""
    n, cap = staged.shape
    cell = np.empty((n, cap + 1), np.int64)
    enter = np.empty((n, cap + 1), np.int64)
    leave = np.empty((n, cap + 1), np.int64)
    visits = np.zeros(n, np.int64)
    for i in range(n):
        v, h = pos[i], head[i]
        cell[i, 0], enter[i, 0], m = v, -1, 1
        for j in range(count[i]):
            a = staged[i, j]
            v, h = successor(model, nbrs, v, h, a)
            if _moves(model, a):
                leave[i, m - 1] = j
                cell[i, m], enter[i, m] = v, j
                m += 1
        leave[i, m - 1] = -1
        visits[i] = m
    return cell, enter, leave, visits


@njit(cache=True, nogil=True)
def _before(cell, enter, leave, visits, cells, lens, robots):
    """For every staged move that another robot is before in its cell's order: the
    robot, its action, the robot just before it and that one's action out of the cell
    (-1: not staged). A robot's m-th entry in a cell's order is its m-th visit there."""
    out_r, out_k, out_p, out_n = [0], [0], [0], [0]
    out_r.pop(), out_k.pop(), out_p.pop(), out_n.pop()
    off = 0
    for c in range(cells.shape[0]):
        v, prev, prev_leave = cells[c], -1, -1
        for e in range(lens[c]):
            r = robots[off + e]
            m = 0
            for q in range(e):
                if robots[off + q] == r:
                    m += 1
            at, seen = 0, 0
            for s in range(visits[r]):
                if cell[r, s] == v:
                    if seen == m:
                        at = s
                        break
                    seen += 1
            if prev >= 0 and enter[r, at] >= 0:
                out_r.append(r)
                out_k.append(enter[r, at])
                out_p.append(prev)
                out_n.append(prev_leave)
            prev, prev_leave = r, leave[r, at]
        off += lens[c]
    return (np.array(out_r, np.int64), np.array(out_k, np.int64),
            np.array(out_p, np.int64), np.array(out_n, np.int64))


class DependencyExecutor:
    """GO or STOP for every robot at every tick, from the committed plan's visiting order.

    ``nbrs``: ``(V, 4)`` neighbour vertices (-1 where none; :class:`.graph.FleetGrid`);
    ``pos``, ``head``: the robots' vertices and headings now (0 east, 1 south, 2 west,
    3 north; ignored in omni); ``window``: the joint actions of a plan that are staged
    (the rest is planned again); ``capacity``: staged actions a robot may hold;
    ``model``: :data:`.models.ROTATION` or :data:`.models.OMNI`. :attr:`done` counts each
    robot's finished actions since the start.
    """

    def __init__(self, nbrs: np.ndarray, pos: np.ndarray, head: np.ndarray, window: int,
                 capacity: int = 16, model: int = ROTATION):
        if window < 1 or capacity < window:
            raise ValueError(f"window {window} must be from 1 to the capacity {capacity}")
        self.model = int(model)
        self.nbrs = np.ascontiguousarray(nbrs, np.int64)
        self.pos = np.array(pos, np.int64)
        self.head = np.array(head, np.int64) % 4
        self.n, self.window = len(self.pos), int(window)
        #: where each robot's staged actions end, if no one runs late: the next plan's start
        self.predicted = (self.pos.copy(), self.head.copy())
        self.staged = np.zeros((self.n, capacity), np.int64)
        self.count = np.zeros(self.n, np.int64)
        self.done = np.zeros(self.n, np.int64)
        self._orders(np.array(self.pos), np.ones(self.n, np.int64), np.arange(self.n))
        self._go = np.zeros(self.n, np.bool_)

    def _orders(self, cells: np.ndarray, lens: np.ndarray, robots: np.ndarray) -> None:
        """Set the cells' visiting orders (as :meth:`export` gives them)."""
        nv = len(self.nbrs)
        self._first = np.full(nv, -1, np.int64)
        self._last = np.full(nv, -1, np.int64)
        self._nxt = np.empty(max(self.n, len(robots)), np.int64)
        self._who = np.empty_like(self._nxt)
        self._used = np.zeros(1, np.int64)
        _import(np.asarray(cells, np.int64), np.asarray(lens, np.int64),
                np.asarray(robots, np.int64), self._first, self._last, self._nxt,
                self._who, self._used)

    def actions(self, i: int) -> np.ndarray:
        """Robot ``i``'s staged actions, the one under way (or next) first."""
        return self.staged[i, :self.count[i]].copy()

    def path(self, i: int, k: int | None = None) -> list[tuple[int, int]]:
        """Robot ``i``'s ``(vertex, heading)`` now and after each of its first ``k``
        staged actions (default all)."""
        v, h = int(self.pos[i]), int(self.head[i])
        out = [(v, h)]
        for a in self.staged[i, :self.count[i] if k is None else k].tolist():
            v, h = successor(self.model, self.nbrs, v, h, a)
            out.append((int(v), int(h)))
        return out

    def adopt(self, plan: np.ndarray) -> np.ndarray:
        """Stage ``plan`` (``(k, robots)`` action ids, planned from :attr:`predicted`) and
        keep what the robots reach in :attr:`window` rounds without delays; returns each
        robot's staged count (the staged actions before it stay a prefix)."""
        plan = np.ascontiguousarray(plan, np.int64).reshape(-1, self.n)
        head = plan[:self.window]
        grow = int((head == 0).sum() if self.model == ROTATION else (head < 4).sum())
        if self._used[0] + grow > len(self._who):
            size = self._used[0] + grow + self.n
            self._nxt = np.resize(self._nxt, size)
            self._who = np.resize(self._who, size)
        out_staged = np.zeros_like(self.staged)
        out_count = np.zeros_like(self.count)
        pp, ph = self.predicted
        self._first, self._last, self._nxt, self._who, self._used = _adopt(
            self.model, self.nbrs, self.pos, self.head, pp, ph, self.staged, self.count,
            plan, self.window, self._first, self._last, self._nxt, self._who, self._used,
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
        _tick(self.model, self.nbrs, self.pos, self.head, self.staged, self.count, f,
              self._first, self._last, self._nxt, self._who, self._go)
        self.done += f
        return self._go.copy()

    def truncate(self, keep: np.ndarray) -> None:
        """Keep of each robot's staged actions only its first ``keep[i]`` (the others
        leave the cells' orders: the robots behind go sooner); :attr:`predicted` becomes
        where what is kept ends."""
        keep = np.minimum(np.asarray(keep, np.int64), self.count)
        state = self.export()
        cut = [self.path(i, int(keep[i])) for i in range(self.n)]
        visits: dict[tuple[int, int], int] = {}      # (cell, robot) -> kept visits
        for i, p in enumerate(cut):
            v0 = p[0][0]
            visits[v0, i] = visits.get((v0, i), 0) + 1
            for (v, _), a in zip(p[1:], self.staged[i, :keep[i]].tolist()):
                if _moves(self.model, a):
                    visits[v, i] = visits.get((v, i), 0) + 1
        cells, lens, robots = [], [], []
        k = 0
        for v, m in zip(state["cells"].tolist(), state["lens"].tolist()):
            seen: dict[int, int] = {}
            row = []
            for r in state["robots"][k:k + m].tolist():
                seen[r] = seen.get(r, 0) + 1
                if seen[r] <= visits.get((v, r), 0):
                    row.append(r)
            k += m
            if row:
                cells.append(v)
                lens.append(len(row))
                robots += row
        self.count = keep.copy()
        self._orders(np.array(cells, np.int64), np.array(lens, np.int64),
                     np.array(robots, np.int64))
        ends = [p[-1] for p in cut]
        self.predicted = (np.array([v for v, _ in ends], np.int64),
                          np.array([h for _, h in ends], np.int64))

    def dependencies(self) -> list[list[tuple[int, int, int | None]]]:
        """Per robot, what each staged move into an occupied or awaited cell waits for:
        ``(k, p, n)``, its ``k``-th staged action may start once robot ``p`` has finished
        ``n`` more actions (the one that takes it out of the cell; None: not staged yet).
        The robot just before it in the cell's order is the one: it leaves only after
        those before it have. Turns, and moves into cells nobody is before them in, wait
        for nobody."""
        state = self.export()
        visits = _visits(self.model, self.nbrs, self.pos, self.head, self.staged,
                         self.count)
        r, k, p, m = _before(*visits, state["cells"], state["lens"], state["robots"])
        order = np.lexsort((k, r))
        out: list[list[tuple[int, int, int | None]]] = [[] for _ in range(self.n)]
        for i, kk, pp, mm in zip(r[order].tolist(), k[order].tolist(), p[order].tolist(),
                                 m[order].tolist()):
            out[i].append((kk, pp, None if mm < 0 else mm))
        return out

    def export(self) -> dict[str, np.ndarray]:
        """The executor's state as plain arrays (vertices of ``nbrs``): the robots'
        ``pos``, ``head``, ``done``, the ``predicted`` ``pred_pos`` and ``pred_head``,
        ``count`` and the ``staged`` actions one robot after another, and the visiting
        orders of the cells they touch (``cells``, ``lens``, ``robots``)."""
        mark = np.zeros(len(self.nbrs), np.bool_)
        cells, lens, robots = _export(self.model, self.nbrs, self.pos, self.head,
                                      self.staged, self.count, self._first, self._nxt,
                                      self._who, mark)
        keep = np.arange(self.staged.shape[1]) < self.count[:, None]
        return {"pos": self.pos.copy(), "head": self.head.copy(), "done": self.done.copy(),
                "pred_pos": self.predicted[0].copy(), "pred_head": self.predicted[1].copy(),
                "count": self.count.copy(), "staged": self.staged[keep],
                "cells": cells, "lens": lens, "robots": robots}

    @classmethod
    def restore(cls, nbrs: np.ndarray, state: dict, window: int, capacity: int = 16,
                model: int = ROTATION) -> "DependencyExecutor":
        """The executor that :meth:`export` wrote ``state`` of (arrays or lists)."""
        a = {k: np.asarray(v, np.int64) for k, v in state.items()}
        ex = cls(nbrs, a["pos"], a["head"], window, capacity, model)
        ex.done = a["done"].copy()
        ex.predicted = (a["pred_pos"].copy(), a["pred_head"].copy())
        ex.count = a["count"].copy()
        keep = np.arange(capacity) < ex.count[:, None]
        ex.staged[keep] = a["staged"]
        ex._orders(a["cells"], a["lens"], a["robots"])
        return ex
