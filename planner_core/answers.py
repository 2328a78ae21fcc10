"""The JSON form of a planning result, as the REST API and ``planner plan --json`` give it:
waypoints as ``{"x", "y"}`` cells, world coordinates in metres when the map has a
resolution (ROS map frame), metrics, the promise, the options in force."""
from __future__ import annotations

import base64
from typing import Any, Callable

import numpy as np

from .frames import poses
from .grid import Grid
from .metrics import turning_points
from .planning import PlanResult


def points(xy: np.ndarray) -> list[dict]:
    """``[{"x", "y"}, ...]`` of an ``(n, 2)`` array of cells."""
    return [{"x": x, "y": y} for x, y in np.asarray(xy).tolist()]


def world_points(grid: Grid, xy: np.ndarray) -> list[dict]:
    """Cell centres in metres, ROS map frame (y up); the map must have a resolution."""
    xy = np.asarray(xy)
    wx, wy = grid.to_world(xy[:, 0] + 0.5, xy[:, 1] + 0.5)
    return [{"x": x, "y": y} for x, y in zip(wx.tolist(), wy.tolist())]


def expanded_json(mask: np.ndarray) -> dict[str, Any]:
    """The expanded cells as row-major bits (``numpy.packbits``), base64."""
    h, w = mask.shape
    return {"encoding": "bitmask-base64", "width": w, "height": h, "count": int(mask.sum()),
            "data": base64.b64encode(np.packbits(mask.ravel()).tobytes()).decode("ascii")}


#: an expanded-cells mask counts as one path point per this many cells (a point is about
#: 30 bytes of JSON; the mask's base64 takes 1.33 bytes per 8 cells)
MASK_CELLS_PER_POINT = 180


def plan_json(res: PlanResult, grid: Grid, *, compress: bool = False, expanded: bool = False,
              take: Callable[[int], None] | None = None,
              goal_theta: float | None = None) -> dict[str, Any]:
    """The answer for a found path. With ``compress`` the paths keep only the points where
    they turn; ``take(n)`` is told how many path points the answer will carry before any
    is built (a service's limit; an expanded-cells mask counts as points too); on a map with a resolution the path also comes as poses
    (the last one heading ``goal_theta`` when given)."""
    path = turning_points(res.path_xy) if compress else res.path_xy
    grid_path = None
    if res.smoothed:
        grid_path = turning_points(res.grid_path_xy) if compress else res.grid_path_xy
    if take is not None:
        mask = -(-res.expanded_mask.size // MASK_CELLS_PER_POINT) if expanded else 0
        take(len(path) + (0 if grid_path is None else len(grid_path)) + mask)
    out: dict[str, Any] = {
        "status": "ok", "algorithm": res.algorithm, "path": points(path),
        "metrics": res.metrics.as_dict(), "optimal": res.optimal,
        "suboptimality_bound": res.suboptimality_bound, "options": res.options.as_dict()}
    if grid_path is not None:
        out["grid_path"] = points(grid_path)
    if grid.resolution is not None:
        out["world_path"] = world_points(grid, path)
        out["poses"] = poses(grid, path, goal_theta)
    if res.requested_start is not None:
        out["start"] = {"x": res.start[0], "y": res.start[1]}
        out["requested_start"] = {"x": res.requested_start[0], "y": res.requested_start[1]}
    if res.requested_goal is not None:
        out["goal"] = {"x": res.goal[0], "y": res.goal[1]}
        out["requested_goal"] = {"x": res.requested_goal[0], "y": res.requested_goal[1]}
    if expanded:
        out["expanded"] = expanded_json(res.expanded_mask)
    return out
