"""Who is where when: the tables the fleet solvers keep of robots' timed paths, on the hash
table of :mod:`.hashtable` (memory linear in robots x makespan).

- The **occupancy** table maps ``(t, vertex)`` (key ``t * V + v``) to the robot there, for
  paths that never share a vertex (prioritized planning, LNS, CBS's low level); a robot's
  goal is held from its arrival on (an arrived robot stays, and still blocks it).
- The **collision** table counts the robots at each ``(t, vertex)`` with the sum of their
  ids (exact for the one robot a swap test needs), for paths that may meet (scatter).

The conflict rules that read them are in :mod:`.conflicts`.
"""
from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

from . import hashtable as ht
from .hashtable import EMPTY

#: a robot's goal held "from never"
NEVER = 2 ** 62

#: ``keys``/``robots``: the hash table; ``used[0]``: slots taken; ``goal_from[v]``: the step
#: from which the robot ``goal_owner[v]`` stays on its goal ``v`` (NEVER: none)
Occupancy = namedtuple("Occupancy", ["keys", "robots", "used", "goal_from", "goal_owner"])
#: ``keys``/``count``/``ids``: robots per (t, vertex) and the sum of their ids;
#: ``goal_end[v]``: the last step of the path that ends on ``v`` (-1: none)
Collisions = namedtuple("Collisions", ["keys", "count", "ids", "goal_end"])


# -- occupancy ------------------------------------------------------------------------

@njit(cache=True, nogil=True)
def occupancy(n_vertices, entries):
    """An empty occupancy table for ``entries`` (t, vertex) pairs."""
    size = ht.size_for(entries, 1024)
    return Occupancy(np.full(size, EMPTY, np.int64), np.full(size, -1, np.int32),
                     np.zeros(1, np.int64), np.full(n_vertices, NEVER, np.int64),
                     np.full(n_vertices, -1, np.int32))


@njit(cache=True, nogil=True, inline="always")
def robot_at(table, nv, t, v):
    """The robot at vertex ``v`` at step ``t`` (on its path or arrived on its goal), or
    -1."""
    a = ht.get(table.keys, table.robots, t * nv + v)
    if a >= 0:
        return a
    if table.goal_from[v] <= t:
        return table.goal_owner[v]
    return -1


@njit(cache=True, nogil=True)
def at(table, nv, t, v):
    """:func:`robot_at`, called (not inlined) by code off the hot path."""
    return robot_at(table, nv, t, v)


@njit(cache=True, nogil=True)
def enrol(table, nv, robot, path, arrival, goal):
    """Add ``path[0..arrival]`` of ``robot`` (it then stays on ``goal``). The table must
    have room (:func:`room`)."""
    for t in range(arrival + 1):
        ht.put(table.keys, table.robots, table.used, t * nv + path[t], robot)
    table.goal_from[goal] = arrival
    table.goal_owner[goal] = robot


@njit(cache=True, nogil=True)
def withdraw(table, nv, path, arrival, goal):
    """Remove a path :func:`enrol` added."""
    for t in range(arrival + 1):
        ht.delete(table.keys, table.robots, t * nv + path[t])
    table.goal_from[goal] = NEVER
    table.goal_owner[goal] = -1


@njit(cache=True, nogil=True)
def room(table, extra):
    """True when ``extra`` more entries keep the table at most half full."""
    return 2 * (table.used[0] + extra) <= table.keys.shape[0]


@njit(cache=True, nogil=True)
def rebuilt(nv, paths, arrivals, goals, members, extra):
    """A new table with room for ``extra`` more entries, holding the paths of the robots
    flagged in ``members``."""
    live = 0
    for i in range(paths.shape[0]):
        if members[i]:
            live += arrivals[i] + 1
    out = occupancy(nv, live + extra)
    for i in range(paths.shape[0]):
        if members[i]:
            enrol(out, nv, i, paths[i], arrivals[i], goals[i])
    return out


@njit(cache=True, nogil=True)
def last_visit(table, nv, v, horizon):
    """The last step up to ``horizon`` at which a robot of ``table`` is on ``v`` (-1:
    none)."""
    for t in range(horizon, -1, -1):
        if robot_at(table, nv, t, v) >= 0:
            return t
    return -1


# -- collisions -----------------------------------------------------------------------

@njit(cache=True, nogil=True)
def collisions(size, n_vertices):
    """An empty collision table of ``size`` slots (a power of two)."""
    return Collisions(np.full(size, EMPTY, np.int64), np.zeros(size, np.int32),
                      np.zeros(size, np.int64), np.full(n_vertices, -1, np.int32))


@njit(cache=True, nogil=True)
def add_path(table, nv, robot, path, length, sign):
    """Count ``path[0..length)`` of ``robot`` in (``sign`` 1) or out (-1); slots whose count
    falls to zero stay taken until :func:`clear`."""
    keys, count, ids, goal_end = table
    for t in range(length):
        key = t * nv + path[t]
        s = ht.slot_for(keys, key)
        keys[s] = key
        count[s] += sign
        ids[s] += sign * robot
    goal_end[path[length - 1]] = length - 1 if sign > 0 else -1


@njit(cache=True, nogil=True)
def clear(table):
    table.keys[:] = EMPTY
    table.count[:] = 0
    table.ids[:] = 0
    table.goal_end[:] = -1
