"""Path metrics: length, turns and waypoint counts (lengths in cells)."""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit


@dataclass
class Metrics:
    """What a plan is measured by.

    ``length``, ``waypoints`` and ``turns_ge_45`` describe the final path; ``grid_path_length``
    the cell path before smoothing; lengths in cells (``length_m`` in metres when the map has
    a resolution, else None).
    """

    planning_time_ms: float
    length: float
    grid_path_length: float
    expanded_nodes: int
    waypoints: int
    turns_ge_45: int
    length_m: float | None = None

    def as_dict(self) -> dict:
        return {"planning_time_ms": self.planning_time_ms, "length": self.length,
                "length_m": self.length_m, "grid_path_length": self.grid_path_length,
                "expanded_nodes": self.expanded_nodes, "waypoints": self.waypoints,
                "turns_ge_45": self.turns_ge_45}


@njit(cache=True, nogil=True)
def _stats(xy, degrees):
    n = xy.shape[0]
    length = 0.0
    turns = 0
    limit = math.radians(degrees) - 1e-9
    prev = 0.0
    for i in range(1, n):
        dx = xy[i, 0] - xy[i - 1, 0]
        dy = xy[i, 1] - xy[i - 1, 1]
        length += math.sqrt(dx * dx + dy * dy)
        heading = math.atan2(dy, dx)
        if i >= 2:
            change = abs(heading - prev)
            if change > math.pi:
                change = 2.0 * math.pi - change
            if change >= limit:
                turns += 1
        prev = heading
    return length, turns


def path_stats(points, degrees: float = 45.0) -> tuple[float, int]:
    """``(length, turns)`` of a polyline ``points`` [(x, y), ...]: the sum of its segment
    lengths (cells) and the number of interior points where the heading changes by at
    least ``degrees``."""
    if not (isinstance(points, np.ndarray) and points.ndim == 2):
        points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    return _stats(points, float(degrees))


def path_length(points) -> float:
    """Sum of the Euclidean lengths (cells) of the segments of ``points`` [(x, y), ...]."""
    return path_stats(points)[0]


def turning_points(xy: np.ndarray) -> np.ndarray:
    """The points of a polyline ``(n, 2)`` where its direction changes, with both ends:
    the same polyline with each run of points on one straight line, in one direction,
    reduced to its ends (lossless: for a cell path, the cells in between are the run's)."""
    xy = np.asarray(xy)
    if len(xy) <= 2:
        return xy
    a, b = np.diff(xy[:-1], axis=0), np.diff(xy[1:], axis=0)
    straight = (a[:, 0] * b[:, 1] == a[:, 1] * b[:, 0]) & ((a * b).sum(axis=1) > 0)
    keep = np.ones(len(xy), bool)
    keep[1:-1] = ~straight
    return xy[keep]
