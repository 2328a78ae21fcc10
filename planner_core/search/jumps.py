"""Jump Point Search's successors (Harabor & Grastien 2011) for 8-connected uniform-cost
grids where a diagonal step needs both orthogonal neighbours free (no corner cutting).

Without corner cutting the forced-neighbour rules are not the 2011 paper's: a diagonal
move has no forced neighbours of its own (it cannot pass a corner), and a straight move
east at (x, y) is forced to turn when (x, y∓1) is free but (x-1, y∓1) is blocked — the
diagonal around that corner is illegal, so the cell beside can only be reached through
(x, y). Diagonal jumps stop where a straight jump from them finds a jump point. Jump
points joined by a parent link are always on one straight or diagonal line, so the cost
between them is their octile distance and the path expands back to cells exactly
(:func:`planner_core.search.kernel.trace_lines`). The search itself is the skeleton of
:mod:`.kernel` (open list: the radix heap, as keys g + octile never decrease).

Straight scans are block-based (Harabor & Grastien 2014): the grid is kept as row and
column bitsets (``SearchGrid.bitsets``), and the next wall or forced neighbour is found 64
cells at a time with shifts and a count of trailing or leading zeros.
"""
import numpy as np
from numba import njit
from numba.cpython.unsafe.numbers import leading_zeros, trailing_zeros

from .moves import SQRT2


@njit(cache=True, nogil=True, inline="always")
def octile(ax, ay, bx, by):
    """Octile distance (cells) between ``(ax, ay)`` and ``(bx, by)``."""
    dx = abs(ax - bx)
    dy = abs(ay - by)
    return max(dx, dy) + (SQRT2 - 1.0) * min(dx, dy)


ONE = np.uint64(1)
TOP = np.uint64(63)
ALL = np.uint64(0xFFFFFFFFFFFFFFFF)


@njit(cache=True, nogil=True)
def _first_after(bits, r, s1, s2, x):
    """Smallest p > x where line ``r`` is blocked, or a side line (``s1``, ``s2``) is free
    at p and blocked at p - 1 (a forced neighbour when moving towards larger p)."""
    nw = bits.shape[1]
    p = x + 1
    w = p >> 6
    mask = ALL << np.uint64(p & 63)
    while w < nw:
        a1 = bits[s1, w]
        a2 = bits[s2, w]
        c1 = bits[s1, w - 1] >> TOP if w > 0 else ONE
        c2 = bits[s2, w - 1] >> TOP if w > 0 else ONE
        ev = (bits[r, w] | (~a1 & ((a1 << ONE) | c1)) | (~a2 & ((a2 << ONE) | c2))) & mask
        if ev != 0:
            return (w << 6) + int(trailing_zeros(ev))
        w += 1
        mask = ALL
    return nw << 6


@njit(cache=True, nogil=True)
def _first_before(bits, r, s1, s2, x):
    """Largest p < x where line ``r`` is blocked, or a side line is free at p and blocked
    at p + 1 (a forced neighbour when moving towards smaller p)."""
    nw = bits.shape[1]
    p = x - 1
    w = p >> 6
    keep = ALL >> np.uint64(63 - (p & 63))
    while w >= 0:
        a1 = bits[s1, w]
        a2 = bits[s2, w]
        c1 = bits[s1, w + 1] << TOP if w + 1 < nw else ONE << TOP
        c2 = bits[s2, w + 1] << TOP if w + 1 < nw else ONE << TOP
        ev = (bits[r, w] | (~a1 & ((a1 >> ONE) | c1)) | (~a2 & ((a2 >> ONE) | c2))) & keep
        if ev != 0:
            return (w << 6) + 63 - int(leading_zeros(ev))
        w -= 1
        keep = ALL
    return -1


@njit(cache=True, nogil=True)
def _jump_straight(blocked, rows, cols, stride, cur, dx, dy, goal):
    """Scan from ``cur`` along (dx, 0) or (0, dy); the first jump point, or -1 at a wall."""
    x, y = cur % stride, cur // stride
    gx, gy = goal % stride, goal // stride
    if dx > 0:
        p = _first_after(rows, y, y - 1, y + 1, x)
        if gy == y and x < gx <= p:
            return goal
        q = y * stride + p
    elif dx < 0:
        p = _first_before(rows, y, y - 1, y + 1, x)
        if gy == y and p <= gx < x:
            return goal
        q = y * stride + p
    elif dy > 0:
        p = _first_after(cols, x, x - 1, x + 1, y)
        if gx == x and y < gy <= p:
            return goal
        q = p * stride + x
    else:
        p = _first_before(cols, x, x - 1, x + 1, y)
        if gx == x and p <= gy < y:
            return goal
        q = p * stride + x
    return -1 if blocked[q] else q


@njit(cache=True, nogil=True)
def jump(blocked, rows, cols, stride, cur, dx, dy, goal):
    """Jump from ``cur`` in direction (dx, dy); -1 when nothing is found."""
    if dx != 0 and dy != 0:
        sy = dy * stride
        while True:
            if blocked[cur + dx] or blocked[cur + sy] or blocked[cur + dx + sy]:
                return -1
            cur = cur + dx + sy
            if cur == goal:
                return cur
            if (_jump_straight(blocked, rows, cols, stride, cur, dx, 0, goal) >= 0
                    or _jump_straight(blocked, rows, cols, stride, cur, 0, dy, goal) >= 0):
                return cur
    return _jump_straight(blocked, rows, cols, stride, cur, dx, dy, goal)


@njit(cache=True, nogil=True)
def successor_dirs(blocked, stride, u, parent, out):
    """Directions (dx, dy) worth jumping in from ``u``, pruned by the move that reached it;
    returns how many were written to ``out``."""
    n = 0
    if parent < 0:
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                if dx == 0 and dy == 0:
                    continue
                out[n, 0] = dx
                out[n, 1] = dy
                n += 1
        return n
    ddx = u % stride - parent % stride
    ddy = u // stride - parent // stride
    dx = (ddx > 0) - (ddx < 0)
    dy = (ddy > 0) - (ddy < 0)
    if dx != 0 and dy != 0:
        free_v = not blocked[u + dy * stride]
        free_h = not blocked[u + dx]
        if free_v:
            out[n, 0], out[n, 1] = 0, dy
            n += 1
        if free_h:
            out[n, 0], out[n, 1] = dx, 0
            n += 1
        if free_v and free_h:
            out[n, 0], out[n, 1] = dx, dy
            n += 1
        return n
    # straight: onwards, plus each side that is forced (free beside, blocked behind the
    # side), with the diagonal past it
    if dx != 0:
        ahead = not blocked[u + dx]
        if ahead:
            out[n, 0], out[n, 1] = dx, 0
            n += 1
        for s in (-1, 1):
            side = u + s * stride
            if not blocked[side] and blocked[side - dx]:
                out[n, 0], out[n, 1] = 0, s
                n += 1
                if ahead:
                    out[n, 0], out[n, 1] = dx, s
                    n += 1
        return n
    sy = dy * stride
    ahead = not blocked[u + sy]
    if ahead:
        out[n, 0], out[n, 1] = 0, dy
        n += 1
    for s in (-1, 1):
        side = u + s
        if not blocked[side] and blocked[side - sy]:
            out[n, 0], out[n, 1] = s, 0
            n += 1
            if ahead:
                out[n, 0], out[n, 1] = s, dy
                n += 1
    return n
