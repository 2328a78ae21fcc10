"""Distance tables per goal, shared by every robot with that goal and bounded in bytes.

A table holds, for each vertex, the steps to the goal on the fleet's graph (a breadth-first
search from the goal; moves cost one, turns are counted by the planner that reads it). With
move costs (a guidance, :mod:`.guidance`) it holds instead, for each state ``(vertex,
heading)`` at entry ``vertex * 4 + heading``, the cost of the cheapest way to the goal in
the rotation model (moves at their guidance cost, quarter turns at ``guidance.TURN``): a
reverse Dijkstra search from the goal over the real actions. The tables live in one slab,
``uint16 [slot, entry]`` (``int32`` when the costs could reach 65,535); a goal's slot is
made on first use and the least recently used slot is given to the next goal once the slab
is full. A planner asks for the slots of all its robots' goals
at once (:meth:`GoalTables.slots`), so a slot in use this step is never given away.
"""
from __future__ import annotations

from collections import OrderedDict

import numpy as np
from numba import njit

from ..search.moves import now
from .guidance import TURN

#: the default bound of a slab, bytes
DEFAULT_BYTES = 1 << 30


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
    the count done, as :func:`_fill`."""
    nv = nbrs.shape[0]
    ns = 4 * nv
    heap = np.empty(8 * ns + 8, np.int64)    # (cost << 32 | state), a binary min-heap
    for k in range(goals.shape[0]):
        if deadline > 0.0 and now() > deadline:
            return k
        row = slab[slots[k]]
        row[:] = unreachable
        size = 0
        for h in range(4):
            s = goals[k] * 4 + h
            row[s] = 0
            heap[size] = s
            size += 1                        # cost 0: already a heap
        pops = 0
        while size > 0:
            top = heap[0]
            size -= 1
            last = heap[size]
            i = 0                            # sift the last item down from the root
            while True:
                c = 2 * i + 1
                if c >= size:
                    break
                if c + 1 < size and heap[c + 1] < heap[c]:
                    c += 1
                if heap[c] >= last:
                    break
                heap[i] = heap[c]
                i = c
            if size > 0:
                heap[i] = last
            cost, s = top >> 32, top & 0xFFFFFFFF
            if cost > row[s]:
                continue
            pops += 1
            if deadline > 0.0 and (pops & 65535) == 65535 and now() > deadline:
                return k
            v, h = s // 4, s % 4
            for p in range(3):               # the states one action before s
                if p == 0:                   # F from the cell behind, same heading
                    u = nbrs[v, (h + 2) % 4]
                    if u < 0:
                        continue
                    q, c2 = u * 4 + h, cost + costs[u, h]
                elif p == 1:                 # R from heading h - 1
                    q, c2 = v * 4 + (h + 3) % 4, cost + TURN
                else:                        # C from heading h + 1
                    q, c2 = v * 4 + (h + 1) % 4, cost + TURN
                if c2 < row[q]:
                    row[q] = c2
                    j = size                 # sift up
                    item = (c2 << 32) | q
                    size += 1
                    while j > 0 and heap[(j - 1) // 2] > item:
                        heap[j] = heap[(j - 1) // 2]
                        j = (j - 1) // 2
                    heap[j] = item
    return goals.shape[0]


def entry_dtype(vertices: int, most: int = 1) -> type:
    """The dtype of a table's entries on a graph of ``vertices`` whose distances reach at
    most ``most`` per vertex: uint16 while ``vertices * most`` < 65,535, else int32."""
    return np.uint16 if vertices * most < 65535 else np.int32


def bytes_needed(vertices: int, robots: int, costs: np.ndarray | None = None) -> int:
    """Bytes of one table per robot on a graph of ``vertices`` (with ``costs``: of the
    heading-aware tables)."""
    per, most = _shape(vertices, costs)
    return robots * per * np.dtype(entry_dtype(vertices, most)).itemsize


def _shape(vertices: int, costs: np.ndarray | None) -> tuple[int, int]:
    """Entries per table, and the most a table's distance can grow per vertex."""
    if costs is None:
        return vertices, 1
    return 4 * vertices, 4 * (int(costs.max(initial=1)) + 2 * TURN)


class GoalTables:
    """Distance tables by goal vertex in a slab of at most ``max_bytes`` (at least one table
    per robot must fit: ValueError says how many bytes that needs). With ``costs`` (a
    guidance's ``(V, 4)`` move costs) the tables are heading-aware."""

    def __init__(self, nbrs: np.ndarray, robots: int, max_bytes: int = DEFAULT_BYTES,
                 costs: np.ndarray | None = None):
        self.nbrs = nbrs
        self.costs = costs
        nv = nbrs.shape[0]
        entries, most = _shape(nv, costs)
        self.dtype = entry_dtype(nv, most)
        self.unreachable = int(np.iinfo(self.dtype).max)
        row = bytes_needed(nv, 1, costs)
        capacity = max(1, max_bytes // max(row, 1))
        if capacity < robots:
            raise ValueError(f"{robots} robots need {bytes_needed(nv, robots, costs)} "
                             f"bytes of distance tables on {nv} vertices, more than the "
                             f"{max_bytes} allowed")
        self.capacity = int(min(capacity, nv))
        # all of it at once, never copied to grow (a copy of a slab of a gigabyte took
        # most of a second): the pages of rows never used are never touched, so they
        # take address space only
        self.slab = np.empty((self.capacity, entries), self.dtype)
        self._slot: OrderedDict[int, int] = OrderedDict()     # goal -> slot, oldest first
        self._free: list[int] = list(range(self.capacity - 1, -1, -1))   # 0 first
        self._rows = 0                                        # slots ever used
        self.built = 0

    @property
    def bytes(self) -> int:
        """Bytes of the tables built (the slab's rows ever used)."""
        return self._rows * int(self.slab.shape[1]) * self.slab.itemsize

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
            goals_a = np.array(new_goals, np.int64)
            slots_a = np.array(new_slots, np.int64)
            if self.costs is None:
                done = _fill(self.nbrs, goals_a, slots_a, self.slab, self.unreachable,
                             deadline)
            else:
                done = _fill_headings(self.nbrs, self.costs, goals_a, slots_a, self.slab,
                                      self.unreachable, deadline)
            self.built += int(done)
            for g, s in zip(new_goals[:done], new_slots[:done]):
                self._slot[g] = s
                for i in missing[g]:
                    out[i] = s
            self._free.extend(new_slots[done:])
        return out
