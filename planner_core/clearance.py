"""Robot clearance: inflating obstacles by a radius, and distances to obstacles.

Distances are Euclidean, in cells, from a cell's centre to the nearest point of a blocked
cell's square: for offsets (dx, dy) between the cells, ``hypot(max(0, |dx| - ½),
max(0, |dy| - ½))``. A cell is inflated (no path may use it) when that distance is below
the radius. Segments are checked exactly by :func:`planner_core.search.line_of_sight.
segment_clear_of`.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit


def disk_offsets(radius: float) -> np.ndarray:
    """(dy, dx) offsets of the cells within ``radius`` of a blocked cell's square."""
    k = int(math.ceil(radius + 0.5))
    d = np.arange(-k, k + 1)
    dy, dx = np.meshgrid(d, d, indexing="ij")
    dist = np.hypot(np.maximum(0, np.abs(dx) - 0.5), np.maximum(0, np.abs(dy) - 0.5))
    keep = dist < radius
    return np.stack([dy[keep], dx[keep]], axis=1).astype(np.int64)


@njit(cache=True, nogil=True)
def _inflate(blocked, offsets):
    h, w = blocked.shape
    out = blocked.copy()
    for y in range(h):
        for x in range(w):
            if not blocked[y, x]:
                continue
            # only obstacle cells with a free 8-neighbour can inflate anything new
            edge = False
            for ny in range(max(0, y - 1), min(h, y + 2)):
                for nx in range(max(0, x - 1), min(w, x + 2)):
                    if not blocked[ny, nx]:
                        edge = True
            if not edge:
                continue
            for i in range(offsets.shape[0]):
                ty, tx = y + offsets[i, 0], x + offsets[i, 1]
                if 0 <= ty < h and 0 <= tx < w:
                    out[ty, tx] = True
    return out


def inflate(blocked: np.ndarray, radius: float) -> np.ndarray:
    """Bool ``[row, col]``: ``blocked`` plus every cell whose centre is closer than
    ``radius`` (cells) to a blocked cell."""
    if radius <= 0:
        return blocked
    return _inflate(np.ascontiguousarray(blocked), disk_offsets(radius))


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
