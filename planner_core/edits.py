"""Live map edits: operations that block, clear, mark unknown or set a step cost over a
region (a rectangle, a circle or a polygon), in cells or in metres.

A region covers the cells whose centres it contains (rectangles in cells include both
corners). Applying operations gives a new :class:`~planner_core.grid.Grid`; the search
arrays the old grid had built are carried over and recomputed only around the edited cells
(:meth:`Grid.edited`), so an edit of a few cells on a large map costs a copy, not a rebuild.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import numbers
from .errors import InvalidRequest, Timeout
from .grid import Grid
from .search.moves import now

OPS = ("block", "clear", "unknown", "cost")
SHAPES = ("rect", "circle", "polygon")
#: operations one request may hold
MAX_OPERATIONS = 1000
#: vertices one polygon may hold, and one edit in all (its parse takes ~0.1 s)
MAX_VERTICES = 1000
MAX_EDIT_VERTICES = 100_000
#: JSON values (numbers, strings) one edit's body may hold: its vertices' coordinates
#: and a few per operation (what a service can count on the raw bytes before parsing)
MAX_EDIT_VALUES = 2 * MAX_EDIT_VERTICES + 8 * MAX_OPERATIONS
#: the largest coordinate or radius of an operation, cells or metres
MAX_COORDINATE = 1e9
#: cell tests one edit may cost: each operation's bounding box (within the map) in cells,
#: times its polygon's vertices (1 for a rectangle or a circle); about a second of numpy
MAX_EDIT_WORK = 1 << 27
#: cells a polygon is tested on between two deadline checks (about 10 ms per vertex)
BAND_CELLS = 1 << 20


@dataclass(frozen=True)
class Operation:
    op: str
    shape: str
    #: rect: (x0, y0, x1, y1); circle: (x, y, r); polygon: ((x, y), ...)
    points: tuple
    value: float | None = None

    def as_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"op": self.op}
        if self.shape == "rect":
            out["rect"] = dict(zip(("x0", "y0", "x1", "y1"), self.points))
        elif self.shape == "circle":
            out["circle"] = dict(zip(("x", "y", "r"), self.points))
        else:
            out["polygon"] = [list(p) for p in self.points]
        if self.value is not None:
            out["value"] = self.value
        return out


def _bad(k: int, msg: str, **details) -> InvalidRequest:
    return InvalidRequest(f"operations[{k}]: {msg}", {"operation": k, **details})


def _number(k: int, v: Any, name: str) -> float:
    """A coordinate, radius or cost of operation ``k`` (cells or metres, at most
    :data:`MAX_COORDINATE` away from 0)."""
    return numbers.number(v, name, minimum=-MAX_COORDINATE, maximum=MAX_COORDINATE,
                          refuse=lambda f, value, reason: _bad(k, f"{f} {reason}", field=f))


def parse_operations(raw: Any) -> list[Operation]:
    """Check a request's operations (INVALID_REQUEST naming the operation otherwise)."""
    if not isinstance(raw, list) or not raw:
        raise InvalidRequest("operations must be a non-empty list", {})
    if len(raw) > MAX_OPERATIONS:
        raise InvalidRequest(f"at most {MAX_OPERATIONS} operations per edit",
                             {"count": len(raw), "max": MAX_OPERATIONS})
    out, vertices = [], 0
    for k, o in enumerate(raw):
        if not isinstance(o, dict):
            raise _bad(k, "must be an object")
        op = o.get("op")
        if op not in OPS:
            raise _bad(k, f"op must be one of {', '.join(OPS)}", op=str(op)[:40])
        shapes = [s for s in SHAPES if s in o]
        extra = set(o) - {"op", "value", *SHAPES}
        if len(shapes) != 1 or extra:
            raise _bad(k, "give exactly one of rect, circle, polygon (and op, value)",
                       fields=sorted(map(str, o))[:10])
        shape = shapes[0]
        s = o[shape]
        if shape == "rect":
            if not isinstance(s, dict) or set(s) != {"x0", "y0", "x1", "y1"}:
                raise _bad(k, "rect is {x0, y0, x1, y1}")
            pts = tuple(_number(k, s[n], n) for n in ("x0", "y0", "x1", "y1"))
        elif shape == "circle":
            if not isinstance(s, dict) or set(s) != {"x", "y", "r"}:
                raise _bad(k, "circle is {x, y, r}")
            pts = tuple(_number(k, s[n], n) for n in ("x", "y", "r"))
            if pts[2] < 0:
                raise _bad(k, "circle r must be >= 0", field="r")
        else:
            if not isinstance(s, list) or not 3 <= len(s) <= MAX_VERTICES or not all(
                    isinstance(p, list) and len(p) == 2 for p in s):
                raise _bad(k, f"polygon is a list of 3 to {MAX_VERTICES} [x, y] points")
            vertices += len(s)
            if vertices > MAX_EDIT_VERTICES:
                raise _bad(k, f"an edit holds at most {MAX_EDIT_VERTICES} polygon vertices "
                           "in all: split it")
            pts = tuple((_number(k, p[0], "x"), _number(k, p[1], "y")) for p in s)
        value = None
        if op == "cost":
            value = _number(k, o.get("value"), "value")
            if value < 1.0:
                raise _bad(k, "a cost (step multiplier) must be >= 1", field="value")
        elif "value" in o:
            raise _bad(k, "only a cost operation takes a value", field="value")
        out.append(Operation(op, shape, pts, value))
    return out


def _spent() -> Timeout:
    return Timeout("the edit's time budget was spent", {"reason": "edit budget"})


def _in_polygon(px: np.ndarray, py: np.ndarray, poly: np.ndarray,
                deadline: float = 0.0) -> np.ndarray:
    """Even-odd rule, points on an edge counted in (within 1e-9); TIMEOUT past
    ``deadline`` (perf_counter, 0: none)."""
    inside = np.zeros(px.shape, bool)
    edge = np.zeros(px.shape, bool)
    n = len(poly)
    for i in range(n):
        if deadline and now() > deadline:
            raise _spent()
        (ax, ay), (bx, by) = poly[i], poly[(i + 1) % n]
        crosses = (ay > py) != (by > py)
        with np.errstate(divide="ignore", invalid="ignore"):
            xcross = ax + (py - ay) * (bx - ax) / (by - ay)
        inside ^= crosses & (px < xcross)
        cross = (bx - ax) * (py - ay) - (by - ay) * (px - ax)
        within = ((np.minimum(ax, bx) - 1e-9 <= px) & (px <= np.maximum(ax, bx) + 1e-9)
                  & (np.minimum(ay, by) - 1e-9 <= py) & (py <= np.maximum(ay, by) + 1e-9))
        edge |= within & (np.abs(cross) <= 1e-9 * max(1.0, math.hypot(bx - ax, by - ay)))
    return inside | edge


def region(grid: Grid, o: Operation, frame: str,
           deadline: float = 0.0) -> tuple[np.ndarray, tuple[int, int, int, int]] | None:
    """The cells an operation covers: a bool mask of its bounding box and the box
    ``(x0, y0, x1, y1)`` (inclusive, within the map), or None when it covers none."""
    shape = _shape(grid, o, frame)
    if shape is None:
        return None
    (bx0, by0, bx1, by1), cx, cy, r, poly = shape
    if poly is not None:              # in bands of rows, so the deadline is seen often
        band = max(1, BAND_CELLS // (bx1 - bx0 + 1))
        mask = np.concatenate([
            _in_polygon(*np.mgrid[y:min(y + band, by1 + 1), bx0:bx1 + 1][::-1]
                        .astype(np.float64), poly, deadline)
            for y in range(by0, by1 + 1, band)])
    elif o.shape == "circle":
        ys, xs = np.ogrid[by0:by1 + 1, bx0:bx1 + 1]
        mask = (xs - cx) ** 2 + (ys - cy) ** 2 <= r * r + 1e-9
    else:
        mask = np.ones((by1 - by0 + 1, bx1 - bx0 + 1), bool)
    return (mask, (bx0, by0, bx1, by1)) if mask.any() else None


def work(grid: Grid, o: Operation, frame: str) -> int:
    """The cell tests an operation costs (see :data:`MAX_EDIT_WORK`)."""
    shape = _shape(grid, o, frame)
    if shape is None:
        return 0
    (bx0, by0, bx1, by1), _, _, _, poly = shape
    return (bx1 - bx0 + 1) * (by1 - by0 + 1) * (1 if poly is None else len(poly))


def _shape(grid: Grid, o: Operation, frame: str):
    """An operation in cells: its bounding box within the map (None when it misses the
    map), a circle's centre and radius, a polygon's vertices (rectangles in metres are
    polygons)."""
    if frame == "map" and grid.resolution is None:
        raise InvalidRequest("frame 'map' needs a map with a resolution", {"frame": frame})
    cx = cy = r = 0.0
    poly = None
    if o.shape == "rect" and frame == "cell":         # cells, both corners included
        x0, y0, x1, y1 = o.points
        lo, hi = (min(x0, x1), min(y0, y1)), (max(x0, x1), max(y0, y1))
    elif o.shape == "rect":                           # metres: a polygon in cells
        x0, y0, x1, y1 = o.points
        corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
        poly = np.array([grid.from_world(x, y) for x, y in corners], np.float64) - 0.5
    elif o.shape == "circle":
        cx, cy, r = o.points
        if frame == "map":
            px, py = grid.from_world(cx, cy)
            cx, cy, r = float(px) - 0.5, float(py) - 0.5, r / grid.resolution
        lo, hi = (cx - r - 1e-9, cy - r - 1e-9), (cx + r + 1e-9, cy + r + 1e-9)
    else:
        poly = np.array(o.points, dtype=np.float64)
        if frame == "map":
            poly = np.stack(grid.from_world(poly[:, 0], poly[:, 1]), -1) - 0.5
    if poly is not None:
        lo = (poly[:, 0].min() - 1e-9, poly[:, 1].min() - 1e-9)
        hi = (poly[:, 0].max() + 1e-9, poly[:, 1].max() + 1e-9)
    if not all(math.isfinite(v) for v in (*lo, *hi, cx, cy, r)):
        return None                   # a region out at infinity covers no cell of the map
    # the box within the map (clamped before rounding: a far corner stays a small number)
    bx0 = math.ceil(min(max(lo[0], -1.0), grid.width))
    by0 = math.ceil(min(max(lo[1], -1.0), grid.height))
    bx1 = math.floor(min(max(hi[0], -1.0), grid.width))
    by1 = math.floor(min(max(hi[1], -1.0), grid.height))
    bx0, by0 = max(bx0, 0), max(by0, 0)
    bx1, by1 = min(bx1, grid.width - 1), min(by1, grid.height - 1)
    if bx0 > bx1 or by0 > by1:
        return None
    return (bx0, by0, bx1, by1), cx, cy, r, poly


def apply_operations(grid: Grid, ops: list[Operation], frame: str = "cell",
                     deadline: float = 0.0) -> Grid:
    """A new grid with ``ops`` applied in order (``grid`` is left as it was). INVALID_REQUEST
    when they would cost more than :data:`MAX_EDIT_WORK` cell tests (before any work),
    TIMEOUT past ``deadline`` (a perf_counter value, 0: none)."""
    total = sum(work(grid, o, frame) for o in ops)
    if total > MAX_EDIT_WORK:
        raise InvalidRequest(f"the edit would test {total} cells (each region's bounding "
                             f"box times its vertices), more than {MAX_EDIT_WORK}: split it "
                             "or use simpler regions", {"work": total, "max_work": MAX_EDIT_WORK})
    blocked = grid.blocked.copy()
    unknown = None if grid.unknown is None else grid.unknown.copy()
    cost = None if grid.cost is None else grid.cost.copy()
    box = None
    for o in ops:
        if deadline and now() > deadline:
            raise _spent()
        hit = region(grid, o, frame, deadline)
        if hit is None:
            continue
        mask, (x0, y0, x1, y1) = hit
        win = (slice(y0, y1 + 1), slice(x0, x1 + 1))
        if o.op == "unknown" and unknown is None:
            unknown = np.zeros(grid.shape, bool)
        if o.op == "cost" and cost is None:
            cost = np.ones(grid.shape)
        if o.op in ("block", "clear", "unknown"):
            blocked[win][mask] = o.op == "block"
            if unknown is not None:
                unknown[win][mask] = o.op == "unknown"
            if cost is not None:
                cost[win][mask] = 1.0
        else:                           # a cost over free cells: a slow zone
            blocked[win][mask] = False
            if unknown is not None:
                unknown[win][mask] = False
            cost[win][mask] = o.value
        box = (x0, y0, x1, y1) if box is None else (min(box[0], x0), min(box[1], y0),
                                                    max(box[2], x1), max(box[3], y1))
    if unknown is not None and not unknown.any():
        unknown = None
    if cost is not None and np.all(cost == 1.0):
        cost = None
    return grid.edited(blocked, unknown, cost, box)
