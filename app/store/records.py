"""What the store records of a map: its content id, its description, time stamps, and a
named map's keep-out zones as operations."""
from __future__ import annotations

import calendar
import hashlib
import time
from typing import Any

import numpy as np

from planner_core import Grid
from planner_core.edits import Operation, apply_operations, parse_operations


def content_id(grid: Grid) -> str:
    """Content-derived id: the same map (cells, unknowns, costs, frame) -> the same id."""
    h = hashlib.sha256(b"gridmap-v1")
    h.update(np.asarray(grid.shape, np.int64).tobytes())
    h.update(np.packbits(grid.blocked).tobytes())
    if grid.unknown is not None:
        h.update(b"u" + np.packbits(grid.unknown).tobytes())
    if grid.cost is not None:
        h.update(b"c" + grid.cost.astype(np.float64).tobytes())
    h.update(repr((grid.resolution, grid.origin)).encode())
    if grid.yaw:
        h.update(repr(grid.yaw).encode())
    return "m" + h.hexdigest()[:24]


def describe(grid: Grid) -> dict[str, Any]:
    return {"width": grid.width, "height": grid.height, "resolution": grid.resolution,
            "origin": {"x": grid.origin[0], "y": grid.origin[1], "yaw": grid.yaw},
            "blocked_cells": int(grid.blocked.sum()),
            "unknown_cells": 0 if grid.unknown is None else int(grid.unknown.sum()),
            "cost_layer": grid.cost is not None}


def now_stamp() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())


def epoch(stamp: str) -> float:
    return float(calendar.timegm(time.strptime(stamp, "%Y-%m-%dT%H:%M:%SZ")))


def zone_ops(zones: dict[str, dict]) -> tuple[list[Operation], list[str]]:
    """The zones' operations in name order, each in its own frame."""
    ops = []
    for name in sorted(zones):
        z = zones[name]
        ops.append((parse_operations([{k: v for k, v in z.items() if k != "frame"}])[0],
                    z.get("frame", "cell")))
    return ops, sorted(zones)


def with_zones(grid: Grid, zones: dict[str, dict]) -> Grid:
    for op, frame in zone_ops(zones)[0]:
        grid = apply_operations(grid, [op], frame)
    return grid
