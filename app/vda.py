"""VDA 5050 orders of the service's answers: the request's ``vda5050`` fields, the header
ids counted in the map store (so that replicas never reuse one), and an order through a
path's poses."""
from __future__ import annotations

import math

from planner_core import Grid
from planner_core.errors import InvalidRequest
from planner_core.vda5050 import order

from .store import MapStore
from .store.counters import counter_names


def vda_params(req) -> dict | None:
    """The ``vda5050`` fields when the request asks for VDA 5050 output (its model checked
    that they are there)."""
    return req.vda5050.model_dump(exclude_none=True) if req.output == "vda5050" else None


def header_id(store: MapStore, params: dict, serial: str | None, caller: str | None) -> int:
    """The next VDA 5050 ``headerId`` of a robot's order topic, from the map store's
    counters of ``caller`` (:mod:`app.store.counters`)."""
    if not serial:
        return 0                 # vda_order refuses the order
    return header_blocks(store, params["manufacturer"], [serial], caller, 1)[0]


def header_blocks(store: MapStore, manufacturer: str, serials: list[str],
                  caller: str | None, count: int) -> list[int]:
    """Per robot, the first of ``count`` consecutive ``headerId`` values of its order
    topic, taken from its counter (a fleet session's messages use them in turn)."""
    keys = [counter_names(caller, f"vda5050/order/{manufacturer}/{s}") for s in serials]
    scope = keys[0][0] if keys else ""
    return store.backend.next_ids(scope, [k for _, k in keys], count)


def metric_map(grid: Grid) -> None:
    """INVALID_REQUEST unless the map has a resolution (VDA 5050 orders are in metres)."""
    if grid.resolution is None:
        raise InvalidRequest("VDA 5050 orders are in metres: the map needs a resolution",
                             {"output": "vda5050"})


def world_point(grid: Grid, point: dict, frame: str) -> tuple[float, float]:
    """A request point in metres: as given in frame ``map``, a cell's centre in ``cell``."""
    if frame == "map":
        return float(point["x"]), float(point["y"])
    x, y = grid.to_world(point["x"] + 0.5, point["y"] + 0.5)
    return float(x), float(y)


def vda_order(grid: Grid, path_poses: list[dict], params: dict, map_id: str | None,
              header_id: int, start: tuple[float, float], goal: tuple[float, float],
              serial: str | None = None, released: int | None = None,
              cell_m: float | None = None) -> dict:
    """A VDA 5050 order through ``path_poses`` from a request's ``vda5050`` fields. Its
    first node is the robot's real ``start`` (metres), heading for the next; every node's
    ``allowedDeviationXY`` is at least half a cell (``cell_m``: a robot-sized one) and the
    distance from the real ``goal`` to the last node."""
    metric_map(grid)
    serial = serial or params.get("serialNumber")
    if not serial:
        raise InvalidRequest("vda5050.serialNumber is needed for a single robot's order",
                             {"field": "vda5050.serialNumber"})
    path_poses = list(path_poses)
    first = {"x": start[0], "y": start[1], "theta": path_poses[0]["theta"]}
    if len(path_poses) > 1:
        nxt = path_poses[1]
        first["theta"] = math.atan2(nxt["y"] - start[1], nxt["x"] - start[0])
    path_poses[0] = first
    end = path_poses[-1]
    least = max((cell_m or grid.resolution) / 2, math.hypot(goal[0] - end["x"],
                                                            goal[1] - end["y"]))
    deviation = max(params.get("allowedDeviationXY") or 0.0, least)
    actions = {0: params.get("startActions") or [], -1: params.get("goalActions") or []}
    return order(path_poses, manufacturer=params["manufacturer"], serial_number=serial,
                 order_id=params["orderId"], order_update_id=params.get("orderUpdateId", 0),
                 map_id=params.get("mapId") or map_id or "map", header_id=header_id,
                 version=params.get("version", "2.0.0"), allowed_deviation_xy=deviation,
                 released=released, actions=actions if len(path_poses) > 1 else
                 {0: actions[0] + actions[-1]})
