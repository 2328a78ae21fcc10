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

from dataclasses import dataclass

import numpy as np
from numba import njit

from .graph import FleetGrid


@dataclass
class Execution:
    """Per robot: ``waypoints[i]`` ``(K, 2)`` int rows ``(vertex, planned step)``, and
    ``depends_on[i][k]`` the ``(robot, waypoint)`` pairs to wait for before heading to
    waypoint ``k`` (empty for ``k = 0``, the start)."""
    waypoints: list[np.ndarray]
    depends_on: list[list[list[tuple[int, int]]]]


def _segments(cells: np.ndarray, fine: bool) -> tuple[np.ndarray, np.ndarray]:
    """For a path of flat cells: the waypoint index reached at the end of the run holding
    the move at each step (``-1`` for waits), and the step of each waypoint (the start,
    then the end of each run; a wait or a turn ends a run, every move does when ``fine``)."""
    moves = cells[1:] != cells[:-1]
    delta = np.diff(cells.astype(np.int64))
    same_run = np.zeros(len(moves), bool)
    if not fine and len(moves) > 1:
        same_run[1:] = moves[1:] & moves[:-1] & (delta[1:] == delta[:-1])
    wid = np.cumsum(moves & ~same_run)
    seg = np.where(moves, wid, -1)
    at = np.flatnonzero(moves)
    last = at[np.append(wid[at][1:] != wid[at][:-1], True)] if len(at) else at
    return seg, np.concatenate(([0], last + 1))


def _stays(path: np.ndarray, seg: np.ndarray) -> tuple[np.ndarray, ...]:
    """A path's stays (maximal runs on one vertex): their vertex, first step, the waypoint
    whose run entered it (0 at the start) and the one whose run leaves it (-1: never)."""
    T = len(path) - 1
    first = np.flatnonzero(np.concatenate(([True], path[1:] != path[:-1])))
    last = np.append(first[1:] - 1, T)
    enter = np.zeros(len(first), np.int64)
    enter[1:] = seg[first[1:] - 1]
    leave = np.full(len(first), -1, np.int64)
    leave[:-1] = seg[last[:-1]]                     # only the last stay lasts to the end
    return path[first], first, enter, leave


def _dependencies(paths: list[np.ndarray], segs: list[np.ndarray]) -> np.ndarray:
    """``(E, 4)`` rows ``(robot b, waypoint k, robot a, waypoint m)``, sorted, one per
    ``(b, k, a)``: before heading to its waypoint ``k``, ``b`` waits for ``a`` to have
    reached ``m`` — ``a`` is the robot that held a cell of that run just before ``b`` (in
    the plan's order) and ``m`` the latest waypoint at which it left one."""
    parts = [_stays(p, s) for p, s in zip(paths, segs)]
    vertex = np.concatenate([v for v, *_ in parts])
    step = np.concatenate([t for _, t, *_ in parts])
    robot = np.concatenate([np.full(len(v), i) for i, (v, *_) in enumerate(parts)])
    enter = np.concatenate([e for *_, e, _ in parts])
    leave = np.concatenate([lv for *_, lv in parts])
    o = np.lexsort((step, vertex))
    vertex, robot, enter, leave = vertex[o], robot[o], enter[o], leave[o]
    nxt = (vertex[1:] == vertex[:-1]) & (robot[1:] != robot[:-1]) & (leave[:-1] >= 0)
    b, k = robot[1:][nxt], enter[1:][nxt]
    a, m = robot[:-1][nxt], leave[:-1][nxt]
    o = np.lexsort((m, a, k, b))
    rows = np.stack([b[o], k[o], a[o], m[o]], 1)
    if len(rows) == 0:
        return rows.reshape(0, 4)
    keep = np.append(np.any(rows[1:, :3] != rows[:-1, :3], axis=1), True)   # max m per key
    return rows[keep]


@njit(cache=True, nogil=True)
def _left_by_kahn(n, src, dst):
    """Nodes ``0..n-1`` that Kahn's algorithm cannot order (those on or after a cycle) of
    the graph with edges ``src[e] -> dst[e]``."""
    indeg = np.zeros(n, np.int64)
    count = np.zeros(n + 1, np.int64)
    for e in range(src.shape[0]):
        indeg[dst[e]] += 1
        count[src[e] + 1] += 1
    start = np.cumsum(count)
    fill = start[:-1].copy()
    out = np.empty(src.shape[0], np.int64)
    for e in range(src.shape[0]):
        out[fill[src[e]]] = dst[e]
        fill[src[e]] += 1
    queue = np.empty(n, np.int64)
    head, tail = 0, 0
    for v in range(n):
        if indeg[v] == 0:
            queue[tail] = v
            tail += 1
    while head < tail:
        v = queue[head]
        head += 1
        for e in range(start[v], start[v + 1]):
            w = out[e]
            indeg[w] -= 1
            if indeg[w] == 0:
                queue[tail] = w
                tail += 1
    return indeg > 0


def _cyclic_robots(counts: np.ndarray, deps: np.ndarray) -> set[int]:
    """Robots with a waypoint on a dependency cycle (Kahn's algorithm leaves them)."""
    first = np.concatenate(([0], np.cumsum(counts)))
    n = int(first[-1])
    chain = np.setdiff1d(np.arange(n), first[:-1])            # (i, w-1) -> (i, w), w > 0
    src = np.concatenate((chain - 1, first[deps[:, 2]] + deps[:, 3]))
    dst = np.concatenate((chain, first[deps[:, 0]] + deps[:, 1]))
    left = np.flatnonzero(_left_by_kahn(n, src.astype(np.int64), dst.astype(np.int64)))
    return set(np.searchsorted(first, left, side="right").astype(int) - 1)


def execution_plan(fleet: FleetGrid, paths: list[np.ndarray]) -> Execution:
    """Waypoints and dependencies of a conflict-free plan (``paths``: vertices per step)."""
    fine: set[int] = set()
    while True:
        cut = [_segments(fleet.cells[p], i in fine) for i, p in enumerate(paths)]
        deps = _dependencies(paths, [c[0] for c in cut])
        cyclic = _cyclic_robots(np.array([len(c[1]) for c in cut], np.int64), deps)
        if not cyclic:
            break
        if cyclic <= fine:
            raise AssertionError("dependency cycle at one waypoint per move: the plan "
                                 "rotates a cycle of robots")
        fine |= cyclic
    waypoints = [np.stack([p[steps], steps], 1).astype(np.int64)
                 for p, (_, steps) in zip(paths, cut)]
    depends_on: list[list[list[tuple[int, int]]]] = [[[] for _ in w] for w in waypoints]
    for b, k, a, m in deps.tolist():
        depends_on[b][k].append((a, m))
    return Execution(waypoints, depends_on)
