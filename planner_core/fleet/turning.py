"""A cell plan timed for robots that turn (the ``rotation`` model of :mod:`.models`).

The cell solvers (PIBT, LaCAM, LNS, CBS) plan moves to side cells. A robot with a heading
runs the same sequence of cells by executing the plan's dependencies, as the Action
Dependency Graph does (Hönig et al., RA-L 2019): before it enters a cell it turns to face
it (a step per quarter turn) and waits until the robot that held that cell just before it,
in the plan's order, has left it. Each robot enters a cell only when it was empty at the
start of the step and no robot later in the order can enter it first, so the timed plan
has no shared cell and no swap, whatever the turns cost; the order comes from a
conflict-free plan without rotating cycles, so it is acyclic and every robot arrives.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from .models import F, ROTATION, toward


def _visits(paths: list[np.ndarray]) -> tuple[np.ndarray, ...]:
    """The plan's visits (runs on one vertex), robot by robot: their vertex, the first
    visit of each robot (with a final end), and for each the previous visit of its vertex
    by the plan's order of time (-1: none) as its flat index."""
    vertex, step, first = [], [], [0]
    for p in paths:
        at = np.flatnonzero(np.concatenate(([True], p[1:] != p[:-1])))
        vertex.append(p[at])
        step.append(at)
        first.append(first[-1] + len(at))
    vertex = np.concatenate(vertex).astype(np.int64)
    step = np.concatenate(step).astype(np.int64)
    o = np.lexsort((step, vertex))
    prev = np.full(len(vertex), -1, np.int64)
    same = vertex[o[1:]] == vertex[o[:-1]]
    prev[o[1:][same]] = o[:-1][same]
    return vertex, np.asarray(first, np.int64), prev


@njit(cache=True, nogil=True)
def _run(nbrs, vertex, first, prev, headings, max_steps, steps):
    """Execute the visits: per step, each robot turns toward its next cell, or moves into
    it once the previous visitor had left before the step, or waits. Returns ``(vertices,
    headings)`` ``(steps + 1, robots)``, or empty arrays past ``max_steps``. The rows
    start at ``steps`` and double as needed: memory follows the timed plan's makespan, not
    the bound."""
    n = first.shape[0] - 1
    owner = np.empty(vertex.shape[0], np.int64)
    for i in range(n):
        owner[first[i]:first[i + 1]] = i
    cur = first[:-1].copy()          # the visit each robot is on
    head = headings.astype(np.int64)
    cap = min(steps, max_steps)
    out_v = np.empty((cap + 1, n), np.int32)
    out_h = np.empty((cap + 1, n), np.int8)
    for i in range(n):
        out_v[0, i] = vertex[cur[i]]
        out_h[0, i] = head[i]
    before = cur.copy()
    t = 0
    while True:
        done = True
        for i in range(n):
            if cur[i] + 1 < first[i + 1]:
                done = False
                break
        if done:
            return out_v[:t + 1].copy(), out_h[:t + 1].copy()
        if t == max_steps:
            return np.empty((0, n), np.int32), np.empty((0, n), np.int8)
        if t == cap:
            cap = min(2 * cap, max_steps)
            grown_v = np.empty((cap + 1, n), np.int32)
            grown_h = np.empty((cap + 1, n), np.int8)
            grown_v[:t + 1] = out_v[:t + 1]
            grown_h[:t + 1] = out_h[:t + 1]
            out_v, out_h = grown_v, grown_h
        before[:] = cur
        for i in range(n):
            k = cur[i]
            if k + 1 < first[i + 1]:
                u, v = vertex[k], vertex[k + 1]
                d = 0
                while nbrs[u, d] != v:
                    d += 1
                a = toward(ROTATION, head[i], d)
                if a != F:
                    head[i] = (head[i] + (1 if a != 2 else 3)) % 4
                else:
                    p = prev[k + 1]
                    if p < 0 or before[owner[p]] > p:
                        cur[i] = k + 1
            out_v[t + 1, i] = vertex[cur[i]]
            out_h[t + 1, i] = head[i]
        t += 1


def with_turns(nbrs: np.ndarray, paths: list[np.ndarray],
               headings: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """``paths`` (vertices per step, conflict-free) timed for robots starting at
    ``headings``: per robot its vertices and headings per step up to its arrival."""
    vertex, first, prev = _visits(paths)
    max_steps = 4 * sum(len(p) for p in paths) + 8
    longest = max((len(p) for p in paths), default=0)
    vs, hs = _run(nbrs, vertex, first, prev, np.asarray(headings, np.int64), max_steps,
                  2 * longest + 16)
    if len(vs) == 0:
        raise AssertionError("the plan's order of visits has a cycle")
    out_v, out_h = [], []
    for i, p in enumerate(paths):
        moved = np.flatnonzero((vs[1:, i] != vs[:-1, i]) | (hs[1:, i] != hs[:-1, i]))
        end = 0 if len(moved) == 0 else int(moved[-1]) + 1
        out_v.append(vs[:end + 1, i].copy())
        out_h.append(hs[:end + 1, i].copy())
    return out_v, out_h


def least_points(start_xy: np.ndarray, goal_xy: np.ndarray, lengths: np.ndarray,
                 headings: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """What any plan's answer holds at least, per robot: its path's points (its shortest
    length, the start, and in the rotation model, ``headings`` given, the quarter turns
    an empty map would take) and its waypoints (the start; the goal, if it moves; a
    corner, if it moves along both axes)."""
    d = goal_xy - start_xy
    # the headings (0 east, 1 south, 2 west, 3 north) the robot must face on the way
    need_x = np.where(d[:, 0] > 0, 0, 2)
    need_y = np.where(d[:, 1] > 0, 1, 3)
    moves_x, moves_y = d[:, 0] != 0, d[:, 1] != 0
    turns = np.zeros(len(d), np.int64)
    if headings is not None:
        def quarter(a, b):
            return np.minimum((a - b) % 4, (b - a) % 4)
        to_x, to_y = quarter(headings, need_x), quarter(headings, need_y)
        turns = np.where(moves_x & moves_y, np.minimum(to_x, to_y) + 1,
                         np.where(moves_x, to_x, np.where(moves_y, to_y, 0)))
    points = lengths.astype(np.int64) + 1 + turns
    waypoints = 1 + (moves_x | moves_y) + (moves_x & moves_y)
    return points, waypoints.astype(np.int64)
