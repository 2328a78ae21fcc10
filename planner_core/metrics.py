"""Path metrics: length, turns and waypoint counts (lengths in cells)."""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np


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
        return asdict(self)


def path_length(points) -> float:
    """Sum of the Euclidean lengths (cells) of the segments of ``points`` [(x, y), ...]."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(p) < 2:
        return 0.0
    return float(np.sqrt((np.diff(p, axis=0) ** 2).sum(axis=1)).sum())


def turns_ge(points, degrees: float = 45.0) -> int:
    """Interior points where the heading changes by at least ``degrees``."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    if len(p) < 3:
        return 0
    seg = np.diff(p, axis=0)
    heading = np.arctan2(seg[:, 1], seg[:, 0])
    change = np.abs(np.diff(heading))
    change = np.minimum(change, 2 * math.pi - change)
    return int((change >= math.radians(degrees) - 1e-9).sum())
