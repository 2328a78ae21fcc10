"""JPS+ (Rabin 2015, Harabor & Grastien 2014): Jump Point Search with every jump
precomputed, for the movement model of :mod:`.jumps` (8-connected, uniform cost, no corner
cutting).

The table holds, for each padded cell and each of the 8 directions, where a jump from that
cell ends: ``k > 0`` when it reaches a jump point ``k`` steps away, ``-k <= 0`` when it
runs ``k`` free steps into a wall. The jump points are those of :func:`.jumps.jump` without
a goal: a straight jump stops at a forced neighbour, a diagonal one where a straight jump
from it finds a jump point. The goal is found at query time: it lies on a straight ray
within the ray's reach, or, for a diagonal, the cell where the diagonal lines up with the
goal's row or column is within reach and becomes a successor (Rabin's "target jump
point"; the straight jump from it then finds the goal, or the search goes on from it as
from any node on that diagonal). Distances above ``LIMIT`` are stored as ``LIMIT``: the
cell there acts as a jump point, which only adds a node on the line.

``int16`` entries: 16 bytes per cell. The table is built once per search arrays
(:meth:`planner_core.search_grid.SearchGrid.jump_table`) in ``O(cells)``; an edit makes new search
arrays, so a changed map gets a new table.
"""
import numpy as np
from numba import njit

#: largest stored distance (int16)
LIMIT = 32767


@njit(cache=True, nogil=True, inline="always")
def slot(dx, dy):
    """The table column of direction (dx, dy)."""
    k = (dy + 1) * 3 + (dx + 1)
    return k - 1 if k > 4 else k


@njit(cache=True, nogil=True, inline="always")
def _forced(blocked, stride, p, dx, dy):
    """True when a straight move in (dx, dy) arriving at ``p`` must stop there: a cell
    beside ``p`` is free while the cell beside the one behind it is blocked."""
    if dx != 0:
        for s in (-stride, stride):
            if not blocked[p + s] and blocked[p + s - dx]:
                return True
        return False
    sy = dy * stride
    for s in (-1, 1):
        if not blocked[p + s] and blocked[p + s - sy]:
            return True
    return False


@njit(cache=True, nogil=True, inline="always")
def _onwards(d):
    """The entry of a cell one step before a cell whose entry is ``d`` (not a stop)."""
    if d > 0:
        return min(d + 1, LIMIT)
    return max(d - 1, -LIMIT)


@njit(cache=True, nogil=True)
def build(blocked, width, height):
    """The ``int16 [cells, 8]`` jump table of the padded grid ``blocked``."""
    stride = width + 2
    n = blocked.shape[0]
    table = np.zeros((n, 8), np.int16)
    # straight directions: scan each line from its far end
    for dy, dx in ((0, 1), (0, -1), (1, 0), (-1, 0)):
        k = slot(dx, dy)
        step = dx + dy * stride
        ys = range(height, 0, -1) if dy > 0 else range(1, height + 1)
        for y in ys:
            xs = range(width, 0, -1) if dx > 0 else range(1, width + 1)
            for x in xs:
                u = y * stride + x
                if blocked[u]:
                    continue
                v = u + step
                if blocked[v]:
                    table[u, k] = 0
                elif _forced(blocked, stride, v, dx, dy):
                    table[u, k] = 1
                else:
                    table[u, k] = _onwards(table[v, k])
    # diagonals: the cell one step along is computed first
    for dy in (1, -1):
        for dx in (1, -1):
            k = slot(dx, dy)
            kx, ky = slot(dx, 0), slot(0, dy)
            sy = dy * stride
            ys = range(height, 0, -1) if dy > 0 else range(1, height + 1)
            for y in ys:
                xs = range(width, 0, -1) if dx > 0 else range(1, width + 1)
                for x in xs:
                    u = y * stride + x
                    if blocked[u] or blocked[u + dx] or blocked[u + sy] or blocked[u + dx + sy]:
                        continue
                    v = u + dx + sy
                    if table[v, kx] > 0 or table[v, ky] > 0:
                        table[u, k] = 1
                    else:
                        table[u, k] = _onwards(table[v, k])
    return table


@njit(cache=True, nogil=True, inline="always")
def jump_plus(table, stride, u, dx, dy, goal):
    """The successor of ``u`` in direction (dx, dy), read from ``table``: the goal, a
    target jump point lined up with it, the next jump point, or -1."""
    d = table[u, slot(dx, dy)]
    reach = d if d > 0 else -d
    ux, uy = u % stride, u // stride
    gx, gy = goal % stride, goal // stride
    if dx == 0 or dy == 0:
        if dy == 0 and gy == uy:
            t = (gx - ux) * dx
            if 0 < t <= reach:
                return goal
        elif dx == 0 and gx == ux:
            t = (gy - uy) * dy
            if 0 < t <= reach:
                return goal
        return u + d * (dx + dy * stride) if d > 0 else -1
    ax, ay = (gx - ux) * dx, (gy - uy) * dy
    if ax > 0 and ay > 0:
        t = min(ax, ay)
        if t <= reach:
            return u + t * (dx + dy * stride)
    return u + d * (dx + dy * stride) if d > 0 else -1
