"""Independent references for the tests: scipy's Dijkstra (planner_bench.oracle, which
shares no code with the kernels), a path checker and an exact line-of-sight reference that
know nothing of the planner's internals."""
from __future__ import annotations

import math
from fractions import Fraction

import numpy as np

from planner_bench.oracle import DIAGONAL, STRAIGHT, distances, graph  # noqa: F401


def legal_step(blocked, a, b, connectivity=8, corner_cutting=False) -> bool:
    """The design's movement rule for one step a -> b, cells (x, y)."""
    h, w = blocked.shape
    (ax, ay), (bx, by) = a, b
    dx, dy = bx - ax, by - ay
    if not (0 <= bx < w and 0 <= by < h) or blocked[by, bx]:
        return False
    if (dx, dy) in STRAIGHT:
        return True
    if (dx, dy) in DIAGONAL and connectivity == 8:
        return corner_cutting or (not blocked[ay, bx] and not blocked[by, ax])
    return False


def step_cost(cost, a, b) -> float:
    d = math.hypot(b[0] - a[0], b[1] - a[1])
    if cost is None:
        return d
    return d * 0.5 * (cost[a[1], a[0]] + cost[b[1], b[0]])


def check_path(blocked, path, start, goal, connectivity=8, corner_cutting=False, cost=None):
    """Assert ``path`` is a legal cell path from start to goal; return its cost."""
    assert tuple(path[0]) == tuple(start), f"path starts at {path[0]}, not {start}"
    assert tuple(path[-1]) == tuple(goal), f"path ends at {path[-1]}, not {goal}"
    total = 0.0
    for a, b in zip(path, path[1:]):
        assert legal_step(blocked, tuple(a), tuple(b), connectivity, corner_cutting), \
            f"illegal step {a} -> {b}"
        total += step_cost(cost, a, b)
    for x, y in path:
        assert not blocked[y, x]
    return total


def segment_clear(blocked, a, b, corner_cutting=False) -> bool:
    """Exact line-of-sight reference in rational arithmetic, by brute force over cells.

    The segment joins the centres of cells a and b. It is clear when no blocked cell's open
    square meets it and, without corner cutting, no blocked cell touches a grid corner it
    passes through (the rule a diagonal step obeys)."""
    h, w = blocked.shape
    (ax, ay), (bx, by) = a, b
    P = (Fraction(2 * ax + 1, 2), Fraction(2 * ay + 1, 2))
    D = (Fraction(bx - ax), Fraction(by - ay))
    for cy in range(min(ay, by), max(ay, by) + 1):
        for cx in range(min(ax, bx), max(ax, bx) + 1):
            if blocked[cy, cx] and _meets_open_square(P, D, cx, cy):
                return False
    if not corner_cutting:
        for X in range(min(ax, bx) + 1, max(ax, bx) + 1):
            for Y in range(min(ay, by) + 1, max(ay, by) + 1):
                # is the lattice corner (X, Y) on the segment?
                if D[0] == 0 or D[1] == 0:
                    continue
                t = (X - P[0]) / D[0]
                if 0 < t < 1 and P[1] + t * D[1] == Y:
                    quad = [(X - 1, Y - 1), (X, Y - 1), (X - 1, Y), (X, Y)]
                    if any(blocked[qy, qx] for qx, qy in quad):
                        return False
    return True


def _meets_open_square(P, D, cx, cy) -> bool:
    """Liang-Barsky clipping of P + t·D, t in [0, 1], against (cx, cx+1) x (cy, cy+1)."""
    lo, hi = Fraction(0), Fraction(1)
    for p0, d, a, b in ((P[0], D[0], cx, cx + 1), (P[1], D[1], cy, cy + 1)):
        if d == 0:
            if not (a < p0 < b):
                return False
            continue
        t1, t2 = (a - p0) / d, (b - p0) / d
        if t1 > t2:
            t1, t2 = t2, t1
        lo, hi = max(lo, t1), min(hi, t2)
    return lo < hi


def clearance_brute(blocked, px, py) -> float:
    """Exact distance from the point (px, py) (cell units, cell (x, y) spans [x, x+1]) to the
    nearest blocked cell's square, over every blocked cell."""
    ys, xs = np.nonzero(blocked)
    if len(xs) == 0:
        return math.inf
    dx = np.maximum(0, np.maximum(xs - px, px - (xs + 1)))
    dy = np.maximum(0, np.maximum(ys - py, py - (ys + 1)))
    return float(np.sqrt(dx * dx + dy * dy).min())


def segment_clearance_brute(blocked, a, b, samples_per_cell=40) -> float:
    """Smallest clearance over points sampled densely along the segment between the
    centres of cells a and b (an upper bound of the true minimum, tight to ~1/40 cell)."""
    (ax, ay), (bx, by) = a, b
    n = max(2, int(math.hypot(bx - ax, by - ay) * samples_per_cell))
    return min(clearance_brute(blocked, ax + 0.5 + (bx - ax) * t, ay + 0.5 + (by - ay) * t)
               for t in np.linspace(0, 1, n + 1))


def inflate_brute(blocked, radius):
    """Cells whose centre is closer than radius to a blocked square, by brute force."""
    h, w = blocked.shape
    out = blocked.copy()
    for y in range(h):
        for x in range(w):
            if not out[y, x] and clearance_brute(blocked, x + 0.5, y + 0.5) < radius:
                out[y, x] = True
    return out


def random_queries(rng, rounds: int, sides: tuple[int, int], densities: tuple[float, float],
                   starts: int, goals: int, connectivity=8, corner_cutting=False):
    """Seeded random grids (``rounds`` of them, sides and obstacle densities drawn from the
    ranges) and queries on each, with the oracle's length: ``(blocked, start, goal,
    want)`` (``want`` inf when the goal cannot be reached)."""
    from tests.helpers.grids import free_cells, random_grid
    for _ in range(rounds):
        blocked = random_grid(rng, int(rng.integers(*sides)), int(rng.integers(*sides)),
                              float(rng.uniform(*densities)))
        for start in free_cells(blocked, rng, starts):
            dist = distances(blocked, start, connectivity, corner_cutting)
            for goal in free_cells(blocked, rng, goals):
                yield blocked, start, goal, dist[goal[1], goal[0]]
