"""Conflict-Based Search (Sharon et al., AIJ 2015): optimal in sum of costs.

The high level is a best-first search over constraint trees (lowest sum of costs, then
fewest conflicts); each node resolves its earliest conflict by branching: one child per
robot involved, that robot forbidden the vertex or move of the conflict. The low level is
the compiled space-time A* of :mod:`.spacetime` in sum-of-costs mode, which prefers, among
its cheapest paths, the one meeting the other robots' current paths least (the conflict
avoidance table). Conflicts are the model's (:mod:`.conflicts`): shared vertices (a robot
parked on its goal included), swaps and rotating cycles.

It is exponential in the worst case: meant for small fleets, with a deadline.
"""
from __future__ import annotations

import heapq
import itertools
from dataclasses import dataclass

import numpy as np

from ..clock import clock
from . import spacetime
from .conflicts import ROTATION, SWAP, VERTEX, step_conflicts
from .hashtable import key_set
from .models import OMNI
from .occupancy import enrol, occupancy
from .paths import UNBOUNDED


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
    horizon = pos.shape[1]
    found = []
    none = np.empty(0, np.int64)
    for t in range(horizon):
        col = pos[:, t]
        nxt = pos[:, t + 1] if t + 1 < horizon else none
        rows, cycles = step_conflicts(col, nxt)
        for kind, a, b in rows.tolist():
            if kind == VERTEX:
                found.append(("vertex", t, int(col[a]), (a, b)))
            elif kind == SWAP:
                found.append(("swap", t, (int(col[a]), int(nxt[a])), (a, b)))
            elif kind == ROTATION:
                cycle = tuple(cycles[a:a + b].tolist())
                found.append(("rotation", t, tuple((int(col[r]), int(nxt[r]))
                                                   for r in cycle), cycle))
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
        table = occupancy(nv, sum(len(others[j]) for j in live) + 1)
        for j in live:
            p = others[j]
            paths[j, :len(p)] = p
            arrivals[j] = len(p) - 1
            enrol(table, nv, j, paths[j], arrivals[j], int(self.goals[j]))
        q = spacetime.Query(self.D[i], int(self.starts[i]), goal, goal_free,
                            key_set(list(vkeys)), key_set(list(ekeys)), OMNI, 0)
        lim = spacetime.Limits(max(last, width), spacetime.SOC, UNBOUNDED, self.max_states,
                               self.deadline)
        others_ = spacetime.Others(table, paths, arrivals, True)
        while True:
            before = self.ws.counters[1]
            path, _, arrival, _ = spacetime.plan(self.nbrs, q, others_, lim, self.ws)
            self.states += int(self.ws.counters[1] - before)
            if arrival != spacetime.FULL:
                break
            self.ws = spacetime.grown(self.ws)
        if arrival == spacetime.SPENT or clock() > self.deadline:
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
        if clock() > deadline:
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
