"""Robot clearance: inflating obstacles by a radius, and distances to obstacles.

Distances are Euclidean, in cells, from a cell's centre to the nearest point of a blocked
cell's square: for offsets (dx, dy) between the cells, ``hypot(max(0, |dx| - ½),
max(0, |dy| - ½))``. A cell is inflated (no path may use it) when that distance is below
the radius. Segments are checked exactly by :func:`planner_core.search.line_of_sight.
visible_kernel`.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .search.moves import now


#: largest robot clearance accepted, in cells (inflation costs O(cells x radius))
MAX_RADIUS = 64.0


def half_widths(radius: float) -> np.ndarray:
    """For each row offset ``dy`` in ``[-k, k]`` (index ``dy + k``), the largest column
    offset ``dx`` whose cell centre is closer than ``radius`` to a blocked cell's square
    at that offset (-1 where none is)."""
    k = int(math.ceil(radius + 0.5))
    out = np.full(2 * k + 1, -1, np.int64)
    for dy in range(-k, k + 1):
        gy = max(0.0, abs(dy) - 0.5)
        for dx in range(k, -1, -1):
            if math.hypot(max(0.0, dx - 0.5), gy) < radius:
                out[dy + k] = dx
                break
    return out


@njit(cache=True, nogil=True)
def _inflate(blocked, widths, deadline):
    """Dilate by the disk, as the union over row offsets of row dilations by a segment;
    each row dilation is a sliding-window count over a prefix sum. Returns the mask and
    False when the deadline (a perf_counter value, 0 = none) passed first."""
    h, w = blocked.shape
    k = (widths.shape[0] - 1) // 2
    out = blocked.copy()
    prefix = np.zeros(w + 1, np.int64)
    for sy in range(h):                      # source row
        if deadline > 0.0 and (sy & 15) == 0 and now() > deadline:
            return out, False
        for x in range(w):
            prefix[x + 1] = prefix[x] + blocked[sy, x]
        if prefix[w] == 0:
            continue
        for dy in range(-k, k + 1):
            half = widths[dy + k]
            ty = sy + dy
            if half < 0 or ty < 0 or ty >= h:
                continue
            for x in range(w):
                if not out[ty, x]:
                    lo = max(0, x - half)
                    hi = min(w, x + half + 1)
                    if prefix[hi] - prefix[lo] > 0:
                        out[ty, x] = True
    return out, True


def inflate(blocked: np.ndarray, radius: float, deadline: float = 0.0) -> np.ndarray | None:
    """Bool ``[row, col]``: ``blocked`` plus every cell whose centre is closer than
    ``radius`` (cells) to a blocked cell; None when ``deadline`` (a perf_counter value,
    0 = none) passed first."""
    if radius <= 0:
        return blocked
    out, done = _inflate(np.ascontiguousarray(blocked), half_widths(radius), deadline)
    return out if done else None


def clearance(blocked: np.ndarray, x: int, y: int, limit: float) -> float:
    """Distance (cells) from the centre of ``(x, y)`` to the nearest blocked cell, or
    ``inf`` when none is within ``limit``."""
    k = int(math.ceil(limit + 0.5))
    h, w = blocked.shape
    y0, y1, x0, x1 = max(0, y - k), min(h, y + k + 1), max(0, x - k), min(w, x + k + 1)
    ys, xs = np.nonzero(blocked[y0:y1, x0:x1])
    if len(ys) == 0:
        return math.inf
    d = np.hypot(np.maximum(0, np.abs(xs + x0 - x) - 0.5), np.maximum(0, np.abs(ys + y0 - y) - 0.5))
    best = float(d.min())
    return best if best <= limit else math.inf
