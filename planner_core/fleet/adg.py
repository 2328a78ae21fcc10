"""Robust execution: waypoints and an Action Dependency Graph (Hönig et al., "Persistent
and robust execution of MAPF schedules in warehouses", RA-L 2019).

Each robot's timed path becomes a waypoint list: its start, then the end of every straight
run of moves (a wait or a turn ends a run). Waypoint ``k`` lists the ``(robot, waypoint)``
pairs that must have been reached before the robot leaves waypoint ``k - 1`` for it: for
every cell the run enters, the waypoint at which the robot that held the cell just before
(in the plan's order) has left it. A robot that follows its list and waits for its
dependencies never meets another, however late or early any of them runs, and the graph is
acyclic, so no one waits forever. (Merged runs could in principle close a cycle of
dependencies; the robots on such a cycle fall back to one waypoint per move, where the
plan's order of time and the absence of rotating cycles rule cycles out.)
"""
from __future__ import annotations

import itertools
from collections import defaultdict, deque
from dataclasses import dataclass

import numpy as np

from .graph import FleetGrid


@dataclass
class Execution:
    """Per robot: ``waypoints[i]`` ``(K, 2)`` int rows ``(vertex, planned step)``, and
    ``depends_on[i][k]`` the ``(robot, waypoint)`` pairs to wait for before heading to
    waypoint ``k`` (empty for ``k = 0``, the start)."""
    waypoints: list[np.ndarray]
    depends_on: list[list[list[tuple[int, int]]]]


def _segments(cells: np.ndarray, fine: bool) -> tuple[np.ndarray, list[int]]:
    """For a path of flat cells: the waypoint index reached at the end of the run holding
    the move at each step (``-1`` for waits), and the step of each waypoint."""
    moves = cells[1:] != cells[:-1]
    seg = np.full(len(cells) - 1, -1, np.int64)
    steps = [0]
    delta = np.diff(cells.astype(np.int64))
    for t in np.flatnonzero(moves):
        t = int(t)
        same_run = (not fine and t > 0 and moves[t - 1] and delta[t - 1] == delta[t])
        if same_run:
            steps[-1] = t + 1
        else:
            steps.append(t + 1)
        seg[t] = len(steps) - 1
    return seg, steps


def _dependencies(paths: list[np.ndarray], segs: list[np.ndarray]):
    """``deps[i][k]``: robot -> latest waypoint of it that robot i's waypoint k waits for."""
    visits: dict[int, list[tuple[int, int, int, int]]] = defaultdict(list)
    for i, p in enumerate(paths):
        t = 0
        T = len(p) - 1
        while t <= T:
            u = t
            while u < T and p[u + 1] == p[t]:
                u += 1
            enter = 0 if t == 0 else int(segs[i][t - 1])
            leave = int(segs[i][u]) if u < T else -1
            visits[int(p[t])].append((t, i, enter, leave))
            t = u + 1
    deps: list[dict[int, dict[int, int]]] = [defaultdict(dict) for _ in paths]
    for cell_visits in visits.values():
        cell_visits.sort()
        for (_, a, _, a_leave), (_, b, b_enter, _) in itertools.pairwise(cell_visits):
            if a != b and a_leave >= 0:
                d = deps[b][b_enter]
                d[a] = max(d.get(a, -1), a_leave)
    return deps


def _cyclic_robots(counts: list[int], deps) -> set[int]:
    """Robots with a waypoint on a dependency cycle (Kahn's algorithm leaves them)."""
    indeg: dict[tuple[int, int], int] = {}
    out: dict[tuple[int, int], list[tuple[int, int]]] = defaultdict(list)
    for i, k in enumerate(counts):
        for w in range(k):
            indeg[(i, w)] = 1 if w > 0 else 0
            if w > 0:
                out[(i, w - 1)].append((i, w))
    for i, per in enumerate(deps):
        for w, d in per.items():
            for j, m in d.items():
                out[(j, m)].append((i, w))
                indeg[(i, w)] += 1
    queue = deque(n for n, d in indeg.items() if d == 0)
    while queue:
        n = queue.popleft()
        for m in out[n]:
            indeg[m] -= 1
            if indeg[m] == 0:
                queue.append(m)
    return {i for (i, _), d in indeg.items() if d > 0}


def execution_plan(fleet: FleetGrid, paths: list[np.ndarray]) -> Execution:
    """Waypoints and dependencies of a conflict-free plan (``paths``: vertices per step)."""
    fine: set[int] = set()
    while True:
        cut = [_segments(fleet.cells[p], i in fine) for i, p in enumerate(paths)]
        segs = [c[0] for c in cut]
        deps = _dependencies(paths, segs)
        cyclic = _cyclic_robots([len(c[1]) for c in cut], deps)
        if not cyclic:
            break
        if cyclic <= fine:
            raise AssertionError("dependency cycle at one waypoint per move: the plan "
                                 "rotates a cycle of robots")
        fine |= cyclic
    waypoints = [np.array([(int(p[t]), t) for t in steps], np.int64).reshape(-1, 2)
                 for p, (_, steps) in zip(paths, cut)]
    depends_on = [[sorted(deps[i].get(k, {}).items()) for k in range(len(w))]
                  for i, w in enumerate(waypoints)]
    return Execution(waypoints, depends_on)
