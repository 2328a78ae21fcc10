"""The JSON ``MapInput`` encodings of the REST API (design §4).

``{"format": "rows" | "cells" | "occupancy_grid" | "png_base64" | "movingai", ...}``, each
optionally with ``resolution`` (m/cell) and ``origin`` ``{"x", "y"}`` (m, lower-left corner).

Cost layers (step multipliers ≥ 1, Nav2 style): ``cells`` may carry ``costs`` (same shape);
``occupancy_grid`` values between 1 and the occupied threshold become
``1 + cost_scale · value / 100`` (``cost_scale`` defaults to 2, Nav2's travel-cost
multiplier; 0 makes them plain free space); ``png_base64`` with ``mode: "scale"`` does the
same with the pixel's occupancy.
"""
from __future__ import annotations

import base64
import binascii
import math
from typing import Any

import numpy as np

from ..errors import InvalidMap, MapTooLarge
from ..grid import Grid
from .image import DEFAULT_COST_SCALE, OCCUPIED_THRESH, decode_image
from .limits import DEFAULT_MAX_CELLS, check_size
from .movingai import parse_movingai, rows_to_blocked

FORMATS = ("rows", "cells", "occupancy_grid", "png_base64", "movingai")


def _bad(msg: str, **details) -> InvalidMap:
    return InvalidMap(msg, details)


def _frame(m: dict) -> tuple[float | None, tuple[float, float], float]:
    res = m.get("resolution")
    if res is not None and (isinstance(res, bool) or not isinstance(res, (int, float))
                            or not math.isfinite(res) or res <= 0):
        raise _bad("resolution must be a positive number (m/cell)", resolution=repr(res)[:40])
    origin = m.get("origin") or {"x": 0.0, "y": 0.0}
    try:
        ox, oy = float(origin["x"]), float(origin["y"])
        yaw = float(origin.get("yaw") or 0.0)
        if not (math.isfinite(ox) and math.isfinite(oy) and math.isfinite(yaw)):
            raise ValueError
    except (TypeError, KeyError, ValueError, AttributeError):
        raise _bad("origin must be {'x': metres, 'y': metres, 'yaw': radians (optional)}",
                   origin=repr(origin)[:80]) from None
    return (None if res is None else float(res)), (ox, oy), yaw


def _cells(cells: Any, max_cells: int) -> np.ndarray:
    if not isinstance(cells, list) or not cells or not all(isinstance(r, list) for r in cells):
        raise _bad("cells must be a non-empty list of rows")
    width = len(cells[0])
    check_size(width, len(cells), max_cells)
    for i, r in enumerate(cells):
        if len(r) != width:
            raise _bad(f"row {i} has {len(r)} cells, row 0 has {width}", row=i)
    try:
        a = np.array(cells, dtype=np.float64)
    except (TypeError, ValueError):
        raise _bad("cells must hold only 0 (free) and 1 (blocked)") from None
    if not np.isin(a, (0.0, 1.0)).all():
        raise _bad("cells must hold only 0 (free) and 1 (blocked)")
    return a == 1.0


def _cost_scale(m: dict) -> float:
    s = m.get("cost_scale", DEFAULT_COST_SCALE)
    if isinstance(s, bool) or not isinstance(s, (int, float)) or not (0 <= s <= 1000):
        raise _bad("cost_scale must be a number in [0, 1000]", cost_scale=repr(s)[:40])
    return float(s)


def _costs(m: dict, shape, max_cells: int) -> np.ndarray | None:
    costs = m.get("costs")
    if costs is None:
        return None
    if not isinstance(costs, list) or len(costs) != shape[0] or not all(
            isinstance(r, list) and len(r) == shape[1] for r in costs):
        raise _bad(f"costs must be {shape[0]} rows of {shape[1]} numbers, like cells")
    try:
        c = np.array(costs, dtype=np.float64)
    except (TypeError, ValueError):
        raise _bad("costs must be numbers >= 1") from None
    if not np.isfinite(c).all() or c.min() < 1:
        raise _bad("costs must be finite numbers >= 1")
    return c


def _occupancy(m: dict, max_cells: int, res, origin) -> Grid:
    w, h, data = m.get("width"), m.get("height"), m.get("data")
    if not all(isinstance(v, int) and not isinstance(v, bool) for v in (w, h)):
        raise _bad("occupancy_grid needs integer width and height")
    check_size(w, h, max_cells)
    if not isinstance(data, list) or len(data) != w * h:
        raise _bad(f"occupancy_grid data must hold width*height = {w * h} values",
                   found=len(data) if isinstance(data, list) else None)
    try:
        a = np.array(data, dtype=np.float64)
    except (TypeError, ValueError):
        raise _bad("occupancy_grid data must be integers in -1..100") from None
    if a.ndim != 1 or not np.isin(a, np.arange(-1, 101)).all():
        raise _bad("occupancy_grid data must be integers in -1..100")
    occ = float(m.get("occupied_thresh", OCCUPIED_THRESH)) * 100.0
    # nav_msgs/OccupancyGrid rows run from the bottom of the map upwards
    a = np.flipud(a.reshape(h, w))
    unknown = a < 0
    blocked = a >= occ
    scale = _cost_scale(m)
    graded = ~blocked & (a > 0)
    cost = None
    if scale > 0 and graded.any():
        cost = np.where(graded, 1.0 + scale * a / 100.0, 1.0)
    return Grid(blocked, unknown=unknown if unknown.any() else None, cost=cost,
                resolution=res, origin=origin)


def grid_from_input(m: Any, max_cells: int = DEFAULT_MAX_CELLS) -> Grid:
    """Build a Grid from a MapInput dict."""
    if not isinstance(m, dict):
        raise _bad("map must be an object with a 'format'")
    res, origin, yaw = _frame(m)
    grid = _layers(m, max_cells, res, origin)
    return grid.with_frame(yaw=yaw) if yaw else grid


def _layers(m: dict, max_cells: int, res, origin) -> Grid:
    fmt = m.get("format")
    if fmt == "rows":
        rows = m.get("rows")
        if not isinstance(rows, list) or not all(isinstance(r, str) for r in rows):
            raise _bad("rows must be a list of strings")
        return Grid(rows_to_blocked(rows, max_cells), resolution=res, origin=origin)
    if fmt == "cells":
        blocked = _cells(m.get("cells"), max_cells)
        return Grid(blocked, cost=_costs(m, blocked.shape, max_cells), resolution=res,
                    origin=origin)
    if fmt == "occupancy_grid":
        return _occupancy(m, max_cells, res, origin)
    if fmt == "png_base64":
        data = m.get("data")
        if not isinstance(data, str):
            raise _bad("png_base64 needs a base64 string 'data'")
        if len(data) * 3 // 4 > max_cells * 8 + 1024:
            raise MapTooLarge("encoded image too large",
                                {"bytes": len(data) * 3 // 4})
        try:
            raw = base64.b64decode(data, validate=True)
        except (binascii.Error, ValueError):
            raise _bad("png_base64 data is not valid base64") from None
        opts = {k: m[k] for k in ("negate", "occupied_thresh", "free_thresh", "mode") if k in m}
        if "negate" in opts and not isinstance(opts["negate"], bool):
            raise _bad("negate must be true or false")
        opts["cost_scale"] = _cost_scale(m)
        return decode_image(raw, resolution=res, origin=origin, max_cells=max_cells, **opts)
    if fmt == "movingai":
        text = m.get("text")
        if not isinstance(text, str):
            raise _bad("movingai needs the map 'text'")
        g = parse_movingai(text, max_cells)
        return Grid(g.blocked, resolution=res, origin=origin)
    raise _bad(f"unknown map format {str(fmt)[:40]!r}", allowed=list(FORMATS))
