"""Conflict-Based Search (Sharon et al., AIJ 2015): optimal in sum of costs.

The high level is a best-first search over constraint trees (lowest sum of costs, then
fewest conflicts); each node resolves its earliest conflict by branching: one child per
robot involved, that robot forbidden the vertex or move of the conflict. The low level is
the compiled space-time A* of :mod:`.spacetime` in sum-of-costs mode, which prefers, among
its cheapest paths, the one meeting the other robots' current paths least (the conflict
avoidance table). Conflicts are vertices (a robot parked on its goal included), swaps and
rotating cycles (the no-rotation model of :mod:`.pibt`).

It is exponential in the worst case: meant for small fleets, with a deadline.
"""
from __future__ import annotations

import heapq
import itertools
import time
from dataclasses import dataclass

import numpy as np

from . import spacetime
from .refine import UNBOUNDED


class Spent(Exception):
    """The deadline or the state budget ran out."""


@dataclass
class _Node:
    cost: int
    conflicts: int
    paths: list[np.ndarray]
    #: per robot: (vertex constraint keys, move constraint keys), shared with the parent
    constraints: list[tuple[tuple[int, ...], tuple[int, ...]]]


def _positions(paths: list[np.ndarray]) -> np.ndarray:
    """``(robots, makespan + 1)`` vertices, each robot parked on its goal after arrival."""
    horizon = max(len(p) for p in paths)
    out = np.empty((len(paths), horizon), np.int64)
    for i, p in enumerate(paths):
        out[i, :len(p)] = p
        out[i, len(p):] = p[-1]
    return out


def conflicts(paths: list[np.ndarray]) -> list[tuple]:
    """Every conflict, earliest first: ``("vertex", t, v, (a, b))``, ``("swap", t, (u, v),
    (a, b))`` for a swap during ``t -> t + 1``, ``("rotation", t, moves, robots)``."""
    pos = _positions(paths)
    n, horizon = pos.shape
    found = []
    for t in range(horizon):
        col = pos[:, t]
        order = np.argsort(col, kind="stable")
        same = np.flatnonzero(col[order][1:] == col[order][:-1])
        for k in same:
            found.append(("vertex", t, int(col[order[k]]), (int(order[k]), int(order[k + 1]))))
        if t + 1 >= horizon:
            continue
        nxt = pos[:, t + 1]
        who = {int(v): i for i, v in enumerate(col)}
        for a in range(n):
            if nxt[a] == col[a]:
                continue
            b = who.get(int(nxt[a]))
            if b is not None and b > a and nxt[b] == col[a]:
                found.append(("swap", t, (int(col[a]), int(nxt[a])), (a, b)))
        # rotating cycles: follow "moves into the cell of" among moving robots
        state = [0] * n
        for s in range(n):
            chain = []
            x = s
            while x is not None and state[x] == 0 and nxt[x] != col[x]:
                state[x] = 1
                chain.append(x)
                x = who.get(int(nxt[x]))
            if x is not None and state[x] == 1 and x in chain:
                cycle = chain[chain.index(x):]
                if len(cycle) > 2:
                    found.append(("rotation", t, tuple((int(col[r]), int(nxt[r])) for r in cycle),
                                  tuple(cycle)))
            for r in chain:
                state[r] = 2
    found.sort(key=lambda c: c[1])
    return found


def _direction(nbrs: np.ndarray, u: int, v: int) -> int:
    return int(np.flatnonzero(nbrs[u] == v)[0])


def _children(conflict, nbrs: np.ndarray, nv: int):
    """``(robot, vertex key | None, move key | None)`` per child of a conflict."""
    kind, t = conflict[0], conflict[1]
    if kind == "vertex":
        v, robots = conflict[2], conflict[3]
        return [(r, t * nv + v, None) for r in robots]
    if kind == "swap":
        (u, v), (a, b) = conflict[2], conflict[3]
        return [(a, None, int(spacetime.move_key(t, u, _direction(nbrs, u, v)))),
                (b, None, int(spacetime.move_key(t, v, _direction(nbrs, v, u))))]
    moves, robots = conflict[2], conflict[3]
    return [(r, None, int(spacetime.move_key(t, u, _direction(nbrs, u, v))))
            for r, (u, v) in zip(robots, moves)]


class _LowLevel:
    """Space-time A* of one robot under its constraints, avoiding the others' paths as a
    tie-break."""

    def __init__(self, nbrs, D, starts, goals, deadline: float, max_states: int):
        self.nbrs, self.D, self.starts, self.goals = nbrs, D, starts, goals
        self.deadline, self.max_states = deadline, max_states
        self.nv = nbrs.shape[0]
        self.ws = spacetime.scratch(1 << 14)
        self.states = 0

    def plan(self, i: int, cons: tuple[tuple[int, ...], tuple[int, ...]],
             others: list[np.ndarray | None]) -> np.ndarray | None:
        nv = self.nv
        vkeys, ekeys = cons
        goal = int(self.goals[i])
        goal_free = 1 + max((k // nv for k in vkeys if k % nv == goal), default=-1)
        last = max((k // nv for k in vkeys), default=0)
        last = max(last, max(((k >> 3) >> 32 for k in ekeys), default=0))
        live = [j for j, p in enumerate(others) if p is not None and j != i]
        width = max([len(others[j]) for j in live], default=1)
        paths = np.zeros((len(others), width), np.int32)
        arrivals = np.zeros(len(others), np.int32)
        table = spacetime.occupancy(nv, sum(len(others[j]) for j in live) + 1)
        for j in live:
            p = others[j]
            paths[j, :len(p)] = p
            arrivals[j] = len(p) - 1
            spacetime.enrol(table, nv, j, paths[j], arrivals[j], int(self.goals[j]))
        horizon = max(last, width)
        cons_v = spacetime.constraint_set(list(vkeys))
        cons_e = spacetime.constraint_set(list(ekeys))
        while True:
            before = self.ws[-1][1]
            path, arrival, _ = spacetime.plan(
                self.nbrs, self.D[i], int(self.starts[i]), goal, table, paths, arrivals, True,
                cons_v, cons_e, goal_free, horizon, spacetime.SOC, UNBOUNDED,
                self.max_states, self.deadline, self.ws)
            self.states += int(self.ws[-1][1] - before)
            if arrival != spacetime.FULL:
                break
            self.ws = spacetime.scratch(2 * self.ws[0].shape[0])
        if arrival == spacetime.SPENT or time.perf_counter() > self.deadline:
            raise Spent()
        return None if arrival < 0 else path


def solve(nbrs: np.ndarray, D: np.ndarray, starts: np.ndarray, goals: np.ndarray,
          deadline: float, max_states: int = 10 ** 6) -> tuple[list[np.ndarray], int]:
    """Sum-of-costs optimal paths (vertex arrays from t = 0 to each arrival) and the number
    of constraint-tree nodes expanded. Raises :class:`Spent` past ``deadline``, and
    ValueError when a robot has no path at all."""
    n = len(starts)
    nv = nbrs.shape[0]
    low = _LowLevel(nbrs, D, starts, goals, deadline, max_states)
    empty: tuple[tuple[int, ...], tuple[int, ...]] = ((), ())
    paths: list[np.ndarray | None] = [None] * n
    for i in range(n):
        paths[i] = low.plan(i, empty, paths)
        if paths[i] is None:
            raise ValueError(f"robot {i} has no path")
    root = _Node(sum(len(p) - 1 for p in paths), len(conflicts(paths)), paths, [empty] * n)
    tie = itertools.count()
    open_ = [(root.cost, root.conflicts, next(tie), root)]
    expanded = 0
    while open_:
        if time.perf_counter() > deadline:
            raise Spent()
        node = heapq.heappop(open_)[3]
        found = conflicts(node.paths)
        if not found:
            return node.paths, expanded
        expanded += 1
        for robot, vkey, ekey in _children(found[0], nbrs, nv):
            vkeys, ekeys = node.constraints[robot]
            cons = (vkeys + ((vkey,) if vkey is not None else ()),
                    ekeys + ((ekey,) if ekey is not None else ()))
            path = low.plan(robot, cons, node.paths)
            if path is None:
                continue
            child_paths = list(node.paths)
            child_paths[robot] = path
            child_cons = list(node.constraints)
            child_cons[robot] = cons
            cost = node.cost - (len(node.paths[robot]) - 1) + (len(path) - 1)
            child = _Node(cost, len(conflicts(child_paths)), child_paths, child_cons)
            heapq.heappush(open_, (child.cost, child.conflicts, next(tie), child))
    raise ValueError("no conflict-free plan exists")
