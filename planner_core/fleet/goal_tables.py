"""Distance tables per goal, shared by every robot with that goal and bounded in bytes.

A table holds, for each vertex, the steps to the goal on the fleet's graph (a breadth-first
search from the goal; moves cost one, turns are counted by the planner that reads it). The
tables live in one slab, ``uint16 [slot, vertex]`` (``int32`` when a map has 65,535 vertices
or more); a goal's slot is made on first use and the least recently used slot is given to
the next goal once the slab is full. A planner asks for the slots of all its robots' goals
at once (:meth:`GoalTables.slots`), so a slot in use this step is never given away.
"""
from __future__ import annotations

from collections import OrderedDict

import numpy as np
from numba import njit

from ..search.moves import now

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


def entry_dtype(vertices: int) -> type:
    """The dtype of a table's entries on a graph of ``vertices``: uint16 below 65,535,
    int32 from there."""
    return np.uint16 if vertices < 65535 else np.int32


def bytes_needed(vertices: int, robots: int) -> int:
    """Bytes of one table per robot on a graph of ``vertices``."""
    return robots * vertices * np.dtype(entry_dtype(vertices)).itemsize


class GoalTables:
    """Distance tables by goal vertex in a slab of at most ``max_bytes`` (at least one table
    per robot must fit: ValueError says how many bytes that needs)."""

    def __init__(self, nbrs: np.ndarray, robots: int, max_bytes: int = DEFAULT_BYTES):
        self.nbrs = nbrs
        nv = nbrs.shape[0]
        self.dtype = entry_dtype(nv)
        self.unreachable = int(np.iinfo(self.dtype).max)
        row = bytes_needed(nv, 1)
        capacity = max(1, max_bytes // max(row, 1))
        if capacity < robots:
            raise ValueError(f"{robots} robots need {bytes_needed(nv, robots)} bytes of "
                             f"distance tables on {nv} vertices, more than the {max_bytes} "
                             "allowed")
        self.capacity = int(min(capacity, nv))
        # all of it at once, never copied to grow (a copy of a slab of a gigabyte took
        # most of a second): the pages of rows never used are never touched, so they
        # take address space only
        self.slab = np.empty((self.capacity, nv), self.dtype)
        self._slot: OrderedDict[int, int] = OrderedDict()     # goal -> slot, oldest first
        self._free: list[int] = list(range(self.capacity - 1, -1, -1))   # 0 first
        self._rows = 0                                        # slots ever used
        self.built = 0

    @property
    def bytes(self) -> int:
        """Bytes of the tables built (the slab's rows ever used)."""
        return self._rows * int(self.slab.shape[1]) * self.slab.itemsize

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
            done = _fill(self.nbrs, goals_a, slots_a, self.slab, self.unreachable, deadline)
            self.built += int(done)
            for g, s in zip(new_goals[:done], new_slots[:done]):
                self._slot[g] = s
                for i in missing[g]:
                    out[i] = s
            self._free.extend(new_slots[done:])
        return out
