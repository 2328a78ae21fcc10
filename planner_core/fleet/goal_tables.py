"""Distance tables per goal, shared by every robot with that goal and bounded in bytes.

A table holds, for each vertex, the steps to the goal on the fleet's graph (a breadth-first
search from the goal; moves cost one, turns are counted by the planner that reads it). With
move costs (a guidance, :mod:`.guidance`) it holds instead, for each state ``(vertex,
heading)`` at entry ``vertex * 4 + heading``, the cost of the cheapest way to the goal in
the rotation model (moves at their guidance cost, quarter turns at ``guidance.TURN``): a
reverse Dijkstra search from the goal over the real actions, on Dial's buckets. The tables
live in one slab, ``uint16 [slot, entry]`` (``int32`` when an entry could reach 65,535: a
bound on a shortest path's moves, :func:`path_moves`, times the dearest move); a goal's
slot is made on first use and the least recently used slot is given to the next goal once
the slab is full. A planner asks for the slots of all its robots' goals at once
(:meth:`GoalTables.slots`), so a slot in use this step is never given away; the tables
one call builds are shared out among threads.
"""
from __future__ import annotations

import os
from collections import OrderedDict
from concurrent.futures import ThreadPoolExecutor

import numpy as np
from numba import njit

from ..search.moves import now
from .guidance import TURN

#: the default bound of a slab, bytes
DEFAULT_BYTES = 1 << 30


def cores(threads: int | None = None) -> int:
    """``threads``, or by default the machine's cores up to two (the 2 threads the
    League of Robot Runners' machines and the bench give a planner)."""
    return max(1, threads or min(2, os.cpu_count() or 1))


@njit(cache=True, nogil=True)
def _fill(nbrs, goals, slots, slab, unreachable, deadline):
    """The breadth-first distances from each of ``goals`` into its row ``slots`` of
    ``slab``; returns the count done (fewer once ``deadline`` passed, 0: none: a row
    left part-done is not counted)."""
    nv = nbrs.shape[0]
    queue = np.empty(nv, np.int64)
    for k in range(goals.shape[0]):
        if deadline > 0.0 and now() > deadline:
            return k
        row = slab[slots[k]]
        row[:] = unreachable
        g = goals[k]
        row[g] = 0
        queue[0] = g
        head, tail = 0, 1
        while head < tail:
            if deadline > 0.0 and (head & 65535) == 65535 and now() > deadline:
                return k
            u = queue[head]
            head += 1
            du = row[u] + 1
            for d in range(4):
                v = nbrs[u, d]
                if v >= 0 and row[v] == unreachable:
                    row[v] = du
                    queue[tail] = v
                    tail += 1
    return goals.shape[0]


@njit(cache=True, nogil=True)
def _fill_headings(nbrs, costs, goals, slots, slab, unreachable, deadline):
    """Per goal, the cost from every state ``(v, h)`` (entry ``v * 4 + h``) to stand on
    the goal, into row ``slots[k]`` of ``slab``: Dijkstra backwards from the goal's four
    headings, over F (``costs[v, h]``) and the two quarter turns (:data:`TURN`); returns
    the count done, as :func:`_fill`. The queue is Dial's buckets (the costs are small
    integers): bucket ``c % span`` holds the states queued at cost ``c``, each a linked
    list in ``item``/``link``; a state is queued at most once per action after it."""
    nv = nbrs.shape[0]
    ns = 4 * nv
    span = max(int(costs.max()), TURN) + 1      # every queued cost is within [c, c + span)
    first = np.empty(span, np.int64)
    item = np.empty(3 * ns + 4, np.int64)
    link = np.empty(3 * ns + 4, np.int64)
    for k in range(goals.shape[0]):
        if deadline > 0.0 and now() > deadline:
            return k
        row = slab[slots[k]]
        row[:] = unreachable
        first[:] = -1
        used = 0
        for h in range(4):
            s = goals[k] * 4 + h
            row[s] = 0
            item[used], link[used], first[0] = s, first[0], used
            used += 1
        queued, cost, pops = 4, 0, 0
        while queued > 0:
            b = cost % span
            top = first[b]
            if top < 0:
                cost += 1
                continue
            first[b] = link[top]
            queued -= 1
            s = item[top]
            if row[s] != cost:                  # queued again since, cheaper
                continue
            pops += 1
            if deadline > 0.0 and (pops & 65535) == 65535 and now() > deadline:
                return k
            v, h = s // 4, s % 4
            for p in range(3):                  # the states one action before s
                if p == 0:                      # F from the cell behind, same heading
                    u = nbrs[v, (h + 2) % 4]
                    if u < 0:
                        continue
                    q, c2 = u * 4 + h, cost + costs[u, h]
                elif p == 1:                    # R from heading h - 1
                    q, c2 = v * 4 + (h + 3) % 4, cost + TURN
                else:                           # C from heading h + 1
                    q, c2 = v * 4 + (h + 1) % 4, cost + TURN
                if c2 < row[q]:
                    row[q] = c2
                    b2 = c2 % span
                    item[used], link[used], first[b2] = q, first[b2], used
                    used += 1
                    queued += 1
    return goals.shape[0]


@njit(cache=True, nogil=True)
def path_moves(nbrs) -> int:
    """At most the moves of a shortest path between two vertices of the graph ``nbrs``:
    twice the deepest breadth-first search from the first vertex of each connected part
    (two vertices of a part are no farther apart than their distances from any third)."""
    nv = nbrs.shape[0]
    depth = np.full(nv, -1, np.int64)
    queue = np.empty(nv, np.int64)
    deepest = 0
    for root in range(nv):
        if depth[root] >= 0:
            continue
        depth[root] = 0
        queue[0] = root
        head, tail = 0, 1
        while head < tail:
            u = queue[head]
            head += 1
            deepest = max(deepest, depth[u])
            for d in range(4):
                v = nbrs[u, d]
                if v >= 0 and depth[v] < 0:
                    depth[v] = depth[u] + 1
                    queue[tail] = v
                    tail += 1
    return 2 * deepest


def bytes_needed(vertices: int, robots: int, costs: np.ndarray | None = None,
                 moves: int | None = None) -> int:
    """Bytes of one table per robot on a graph of ``vertices`` (with ``costs``: of the
    heading-aware tables); ``moves``: at most the moves of a shortest path
    (:func:`path_moves`; default ``vertices - 1``), which bounds the entries and so their
    dtype (:func:`entry_dtype`)."""
    entries = vertices if costs is None else 4 * vertices
    return robots * entries * np.dtype(entry_dtype(vertices, costs, moves)).itemsize


def entry_dtype(vertices: int, costs: np.ndarray | None = None,
                moves: int | None = None) -> type:
    """uint16 while the largest entry a table can hold stays below 65,535, else int32: a
    shortest path's ``moves`` (default ``vertices - 1``) times the dearest move (with
    ``costs``: its cost and two quarter turns before it, else one step)."""
    per_move = 1 if costs is None else int(costs.max(initial=1)) + 2 * TURN
    most = (max(vertices - 1, 0) if moves is None else moves) * per_move
    return np.uint16 if most < 65535 else np.int32


class GoalTables:
    """Distance tables by goal vertex in a slab of at most ``max_bytes`` (at least one table
    per robot must fit: ValueError says how many bytes that needs). With ``costs`` (a
    guidance's ``(V, 4)`` move costs) the tables are heading-aware. ``threads``: the
    tables one call builds are shared out among that many (the kernels release the GIL)."""

    def __init__(self, nbrs: np.ndarray, robots: int, max_bytes: int = DEFAULT_BYTES,
                 costs: np.ndarray | None = None, threads: int = 1):
        self.nbrs = nbrs
        self.costs = costs
        self.threads = max(1, int(threads))
        self._pool = ThreadPoolExecutor(self.threads) if self.threads > 1 else None
        nv = nbrs.shape[0]
        moves = path_moves(nbrs)
        self.dtype = entry_dtype(nv, costs, moves)
        self.unreachable = int(np.iinfo(self.dtype).max)
        row = bytes_needed(nv, 1, costs, moves)
        capacity = max(1, max_bytes // max(row, 1))
        if capacity < robots:
            raise ValueError(f"{robots} robots need {bytes_needed(nv, robots, costs, moves)} "
                             f"bytes of distance tables on {nv} vertices, more than the "
                             f"{max_bytes} allowed")
        self.capacity = int(min(capacity, nv))
        # all of it at once, never copied to grow (a copy of a slab of a gigabyte took
        # most of a second): the pages of rows never used are never touched, so they
        # take address space only
        self.slab = np.empty((self.capacity, nv if costs is None else 4 * nv), self.dtype)
        self._slot: OrderedDict[int, int] = OrderedDict()     # goal -> slot, oldest first
        self._free: list[int] = list(range(self.capacity - 1, -1, -1))   # 0 first
        self._rows = 0                                        # slots ever used
        self.built = 0

    @property
    def bytes(self) -> int:
        """Bytes of the tables built (the slab's rows ever used)."""
        return self._rows * int(self.slab.shape[1]) * self.slab.itemsize

    def _build(self, goals: np.ndarray, slots: np.ndarray, deadline: float) -> np.ndarray:
        """Build the tables of ``goals`` into ``slots``, the goals shared out among the
        threads in turn; per goal, whether it was built before ``deadline``."""
        parts = min(self.threads, len(goals))

        def fill(part: int) -> int:
            g, s = goals[part::parts], slots[part::parts]
            if self.costs is None:
                return _fill(self.nbrs, g, s, self.slab, self.unreachable, deadline)
            return _fill_headings(self.nbrs, self.costs, g, s, self.slab, self.unreachable,
                                  deadline)
        counts = list(self._pool.map(fill, range(parts))) if self._pool and parts > 1 \
            else [fill(0)] if parts else []
        done = np.zeros(len(goals), bool)
        for part, count in enumerate(counts):
            done[part::parts][:count] = True
        return done

    def distances(self, slots: np.ndarray, vertices: np.ndarray) -> np.ndarray:
        """``(len(slots), len(vertices))``: the distance of each vertex to each table's goal
        (heading-aware tables: from the vertex's best heading)."""
        if self.costs is None:
            return self.slab[slots][:, vertices]
        rows = self.slab[slots]
        return rows[:, (4 * vertices[:, None] + np.arange(4)).ravel()].reshape(
            len(slots), len(vertices), 4).min(axis=2)

    def slots(self, goals: np.ndarray, deadline: float = 0.0) -> np.ndarray:
        """The slot of each goal vertex (-1: no goal, or its table not built before
        ``deadline``): tables are built for the goals that have none."""
        out = np.full(len(goals), -1, np.int64)
        missing: dict[int, list[int]] = {}
        for i, g in enumerate(goals.tolist()):
            if g < 0:
                continue
            s = self._slot.get(g)
            if s is None:
                missing.setdefault(g, []).append(i)
            else:
                self._slot.move_to_end(g)
                out[i] = s
        if missing:
            in_use = {int(s) for s in out if s >= 0}
            spare = (k for k, v in list(self._slot.items()) if v not in in_use)
            new_goals, new_slots = [], []
            for g in missing:
                if self._free:
                    s = self._free.pop()
                    self._rows = max(self._rows, s + 1)
                else:                      # the least recently used table not in use
                    old = next(spare, None)
                    if old is None:
                        break
                    s = self._slot.pop(old)
                new_goals.append(g)
                new_slots.append(s)
            done = self._build(np.array(new_goals, np.int64), np.array(new_slots, np.int64),
                               deadline)
            self.built += int(done.sum())
            for g, s, ok in zip(new_goals, new_slots, done.tolist()):
                if not ok:
                    self._free.append(s)
                    continue
                self._slot[g] = s
                for i in missing[g]:
                    out[i] = s
        return out
