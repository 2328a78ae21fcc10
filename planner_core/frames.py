"""Positions in the map frame: metres in, cells for the planners, poses out.

A request in ``frame="map"`` gives points in metres (ROS map frame); each snaps to the cell
that holds it, and how far it moved is reported. Answers on a map with a resolution carry
poses (nav_msgs/Path in JSON): each waypoint in metres with the heading of the segment that
leaves it; the last one keeps the heading of its arrival, or the goal's ``theta`` when
given.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from . import numbers
from .errors import InvalidRequest
from .grid import Grid

FRAMES = ("cell", "map")
#: the largest |coordinate| of a point: cells (far beyond any map: the planners say it is
#: outside), metres (beyond any map's origin and extent), and a heading (radians)
MAX_CELL, MAX_METRES, MAX_THETA = 1e15, 1e12, 1e6


@dataclass(frozen=True)
class Snapped:
    """A point given in metres and the cell it snapped to (``distance_m`` from that cell's
    centre)."""
    name: str
    requested: tuple[float, float]
    cell: tuple[int, int]
    distance_m: float

    def as_dict(self) -> dict:
        return {"point": self.name, "requested": {"x": self.requested[0], "y": self.requested[1]},
                "cell": {"x": self.cell[0], "y": self.cell[1]}, "distance_m": self.distance_m}


def to_cell(grid: Grid, x: float, y: float, frame: str, name: str) -> tuple[tuple[int, int],
                                                                          Snapped | None]:
    """The cell of a request point ``(x, y)`` in ``frame``: whole cell numbers for
    ``cell``, metres for ``map`` (then also how it snapped). The cell may lie outside the
    map: the planners say so."""
    if frame not in FRAMES:
        raise InvalidRequest(f"frame must be one of {', '.join(FRAMES)}", {"frame": frame})
    limit = MAX_CELL if frame == "cell" else MAX_METRES
    x, y = (numbers.number(v, f"{name}.{axis}", minimum=-limit, maximum=limit,
                           refuse=_refused(name)) for v, axis in ((x, "x"), (y, "y")))
    if frame == "cell":
        if not (x.is_integer() and y.is_integer()):
            raise InvalidRequest(f"{name}: cells are whole numbers (give frame 'map' for "
                                 "metres)", {"point": name, "x": x, "y": y})
        return (int(x), int(y)), None
    if grid.resolution is None:
        raise InvalidRequest("frame 'map' needs a map with a resolution (metres per cell)",
                             {"frame": frame, "point": name})
    px, py = grid.from_world(x, y)
    cell = (int(math.floor(px)), int(math.floor(py)))
    cx, cy = grid.to_world(cell[0] + 0.5, cell[1] + 0.5)
    return cell, Snapped(name, (float(x), float(y)), cell,
                         float(math.hypot(float(cx) - x, float(cy) - y)))


def poses(grid: Grid, xy: np.ndarray, goal_theta: float | None = None) -> list[dict]:
    """``[{"x", "y", "theta"}]`` in metres and radians (map frame) of cell waypoints
    ``(n, 2)``: each heading toward the next waypoint; the last the goal's ``theta`` or the
    heading it arrived with."""
    xy = np.asarray(xy, dtype=np.float64).reshape(-1, 2)
    wx, wy = grid.to_world(xy[:, 0] + 0.5, xy[:, 1] + 0.5)
    wx, wy = np.atleast_1d(wx), np.atleast_1d(wy)
    theta = np.zeros(len(xy))
    if len(xy) > 1:
        theta[:-1] = np.arctan2(np.diff(wy), np.diff(wx))
        theta[-1] = theta[-2]
    if goal_theta is not None:
        theta[-1] = goal_theta
    theta = np.arctan2(np.sin(theta), np.cos(theta))       # within [-pi, pi]
    return [{"x": a, "y": b, "theta": c} for a, b, c in
            zip(wx.tolist(), wy.tolist(), theta.tolist())]


def check_theta(theta, name: str) -> float | None:
    """A goal's heading (radians), or None."""
    if theta is None:
        return None
    return numbers.number(theta, f"{name}.theta", minimum=-MAX_THETA, maximum=MAX_THETA,
                          refuse=_refused(name))


def _refused(point: str):
    def refuse(field: str, value, reason: str) -> InvalidRequest:
        return InvalidRequest(f"{field} {reason}", {"point": point, "field": field,
                                                    "value": numbers.shown(value),
                                                    "reason": reason})
    return refuse
