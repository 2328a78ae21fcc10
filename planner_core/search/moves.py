"""Grid moves, heuristics and the clock shared by the kernels.

Kernels work on the padded flat grid of :class:`planner_core.search_grid.SearchGrid`: index
``i = (y + 1) * stride + x + 1``, with a ring of blocked cells so no move leaves the array.
Directions 0-3 are straight (E, S, W, N), 4-7 diagonal (SE, SW, NW, NE). Which steps are
legal comes from the grid's legal-move mask (``SearchGrid.moves``): bit ``d`` of
``moves[i]`` is set when the step from ``i`` in direction ``d`` is allowed.
"""
import math
import warnings

import numpy as np
from numba import njit, objmode
from numba.core.errors import NumbaWarning

from ..clock import clock

# The clock's object-mode block takes the GIL for the moment it reads the time, inside
# kernels that otherwise run without it: that is the intent, not a lost parallelism.
warnings.filterwarnings("ignore", "Code running in object mode won't allow parallel",
                        NumbaWarning)

SQRT2 = math.sqrt(2.0)
DX = np.array([1, 0, -1, 0, 1, -1, -1, 1], np.int64)
DY = np.array([0, 1, 0, -1, 1, 1, -1, -1], np.int64)

# heuristic ids (planner_core.algorithms maps names to these)
H_ZERO, H_OCTILE, H_EUCLIDEAN, H_MANHATTAN, H_CHEBYSHEV, H_MEAN_EM = 0, 1, 2, 3, 4, 5

# kernel status codes; NEED_SPACE: an open list is full, the caller grows it and searches
# again (growing inside the loop would make every loop iteration slower)
FOUND, NO_PATH, EXPANSION_LIMIT, TIMED_OUT, NEED_SPACE = 0, 1, 2, 3, 4


@njit(cache=True, nogil=True)
def offsets(stride):
    """Flat-index offset of each of the 8 directions."""
    off = np.empty(8, np.int64)
    for d in range(8):
        off[d] = DX[d] + DY[d] * stride
    return off


@njit(cache=True, nogil=True)
def step_cost(cost, u, v, d):
    """Cost of the step ``u -> v`` in direction ``d``: length × mean multiplier."""
    length = 1.0 if d < 4 else SQRT2
    if cost.shape[0] == 0:
        return length
    return length * 0.5 * (cost[u] + cost[v])


@njit(cache=True, nogil=True)
def heuristic(kind, ax, ay, bx, by):
    """Distance estimate (cells) between ``(ax, ay)`` and ``(bx, by)``."""
    dx = abs(ax - bx)
    dy = abs(ay - by)
    if kind == H_OCTILE:
        return max(dx, dy) + (SQRT2 - 1.0) * min(dx, dy)
    if kind == H_EUCLIDEAN:
        return math.sqrt(dx * dx + dy * dy)
    if kind == H_MANHATTAN:
        return float(dx + dy)
    if kind == H_CHEBYSHEV:
        return float(max(dx, dy))
    if kind == H_MEAN_EM:
        return 0.5 * (math.sqrt(dx * dx + dy * dy) + dx + dy)
    return 0.0


@njit(cache=True, nogil=True, inline="always")
def distance(ax, ay, bx, by):
    """Euclidean distance (cells) between ``(ax, ay)`` and ``(bx, by)``."""
    dx = ax - bx
    dy = ay - by
    return math.sqrt(dx * dx + dy * dy)


@njit(cache=True, nogil=True)
def adaptive_weight(ax, ay, gx, gy, span):
    """The paper's ω(n) = ln(1 + e^(d/D)); d = Euclidean distance to the goal, D = span."""
    d = math.sqrt((ax - gx) ** 2 + (ay - gy) ** 2)
    return math.log(1.0 + math.exp(d / span))


@njit(cache=True)
def now():
    """The budget clock (:func:`planner_core.clock.clock`: seconds, +inf once the work is
    stopped), callable from kernels."""
    with objmode(t="float64"):
        t = clock()
    return t


@njit(cache=True, nogil=True)
def budget_spent(expanded, max_expansions, deadline):
    """The status that ends a search after ``expanded`` expansions (EXPANSION_LIMIT or
    TIMED_OUT), or FOUND to go on. The clock is read every 256 expansions."""
    if expanded >= max_expansions:
        return EXPANSION_LIMIT
    if deadline > 0.0 and (expanded & 255) == 0 and now() > deadline:
        return TIMED_OUT
    return FOUND


@njit(cache=True, nogil=True, inline="always")
def grid_successor(legal, off, mark, closed, u, d):
    """The cell one legal step from ``u`` in direction ``d`` (``legal``: u's move mask)
    that is not closed, or -1."""
    if not (legal >> d) & 1:
        return -1
    v = u + off[d]
    return -1 if mark[v] == closed else v


@njit(cache=True, nogil=True, inline="always")
def improve(g, mark, parent, opened, v, ng, par):
    """Open ``v`` at cost ``ng`` with parent ``par`` when it is new to the search or this
    is cheaper (beyond rounding); True when it did."""
    if mark[v] != opened or ng < g[v] - 1e-12:
        g[v] = ng
        parent[v] = par
        mark[v] = opened
        return True
    return False


@njit(cache=True, nogil=True)
def cells_of(flat, stride):
    """``(n, 2)`` cell coordinates ``(x, y)`` of padded flat indices."""
    out = np.empty((flat.shape[0], 2), np.int64)
    for i in range(flat.shape[0]):
        out[i, 0] = flat[i] % stride - 1
        out[i, 1] = flat[i] // stride - 1
    return out
