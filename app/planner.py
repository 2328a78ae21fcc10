"""The service's planning: resolve a request's map, apply the service's budget and answer
limits, plan with the library, and shape the answer models. Everything here is synchronous
and runs on a planner thread (or inline, for small maps)."""
from __future__ import annotations

import base64
import math
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Sequence

from planner_core import Grid, PlanningError, plan
from planner_core.answers import plan_json
from planner_core.algorithms import PAPER_ALGORITHMS
from planner_core.budget import deadline, remaining_ms
from planner_core.cost_matrix import RowMapper, cost_matrix
from planner_core.errors import GoalOutsideMap, InvalidRequest, StartOutsideMap, Timeout
from planner_core.frames import Snapped, check_theta, poses, to_cell
from planner_core.metrics import turning_points
from planner_core.vda5050 import order
from planner_core.formats import decode_map_bytes
from planner_core.formats.json_maps import grid_from_input
from planner_core.planning import PlanResult
from planner_core.render import render_overlay

from fastapi.responses import Response
from pydantic import BaseModel

from .errors import AnswerTooLarge, error_of
from .store import MapStore
from .metrics import ServiceMetrics
from .schemas import CostResponse, ErrorRow, PlanAnswer, PlanResponse, ResultsResponse
from .settings import Settings
from .warmup import Warmup

#: maps up to this many cells are planned on the event loop: a thread hand-off costs more
#: than such a plan, which stays under a few ms whatever the algorithm
INLINE_CELLS = 64 * 64


@dataclass
class MapSource:
    """Where a request's map comes from: inline JSON, a map id, or an uploaded file (bytes,
    with its image options and the frame to put it in)."""
    inline: dict | None = None
    map_id: str | None = None
    upload: bytes | None = None
    filename: str = ""
    image_options: dict = field(default_factory=dict)
    frame: dict = field(default_factory=dict)
    #: set when the map is resolved: the version planned on (``name@3``), for a named map
    version: str | None = None

    @classmethod
    def of(cls, req) -> "MapSource":
        """The map of a JSON request (``map`` or ``map_id``)."""
        inline = None if req.map is None else req.map.model_dump(exclude_none=True)
        return cls(inline=inline, map_id=req.map_id)


class AnswerBudget:
    """The path points one answer may carry (``max_answer_points``), shared by its rows."""

    def __init__(self, limit: int):
        self.left, self.limit = limit, limit
        self._lock = threading.Lock()

    def take(self, n: int) -> None:
        with self._lock:
            self.left -= n
            if self.left < 0:
                raise AnswerTooLarge(
                    f"the answer would carry more than {self.limit} path points; ask with "
                    "compress_path: true (the points where the path turns), or split it",
                    {"max_answer_points": self.limit, "points": self.limit - self.left})


def as_response(model: BaseModel) -> Response:
    """The model's JSON, serialised where it was made (a planner thread): a long answer is
    then no work for the event loop."""
    return Response(model.__pydantic_serializer__.to_json(model), media_type="application/json")


def b64(data: bytes) -> str:
    return base64.b64encode(data).decode("ascii")


def answer(res: PlanResult, grid: Grid, compress: bool, budget: AnswerBudget,
           expanded: bool = False, query: "Points | None" = None) -> dict[str, Any]:
    """The fields of a :class:`PlanAnswer`, within the answer's point budget."""
    body = plan_json(res, grid, compress=compress, expanded=expanded, take=budget.take,
                     goal_theta=None if query is None else query.goal_theta)
    if query is not None and query.snapped:
        body["snapped"] = [s.as_dict() for s in query.snapped]
    return body


@dataclass
class Points:
    """A query's start and goal as cells, how they snapped (frame ``map``) and the goal's
    heading."""
    start: tuple[int, int]
    goal: tuple[int, int]
    snapped: list[Snapped]
    goal_theta: float | None
    frame: str
    #: the points as given (metres in frame ``map``)
    given: dict[str, dict] = field(default_factory=dict)

    @classmethod
    def of(cls, grid: Grid, start: dict, goal: dict, frame: str,
           prefix: str = "") -> "Points":
        s, ss = to_cell(grid, start["x"], start["y"], frame, prefix + "start")
        g, gs = to_cell(grid, goal["x"], goal["y"], frame, prefix + "goal")
        return cls(s, g, [x for x in (ss, gs) if x is not None and x.distance_m > 1e-9],
                   check_theta(goal.get("theta"), prefix + "goal"), frame,
                   {"start": {"x": start["x"], "y": start["y"]},
                    "goal": {"x": goal["x"], "y": goal["y"]}})


def in_metres(e: PlanningError, points: Points) -> PlanningError:
    """An error of a metre query about its start or goal, saying so in metres: the point
    as given (``details.start_m`` / ``goal_m``) beside the cell it fell in."""
    if points.frame != "map":
        return e
    which = [w for w in ("start", "goal") if w in e.details]
    if isinstance(e, (StartOutsideMap, GoalOutsideMap)):
        w = "start" if isinstance(e, StartOutsideMap) else "goal"
        cell = points.start if w == "start" else points.goal
        return type(e)(f"the {w} is outside the map (it falls in cell {cell})",
                       {**e.details, "frame": "map", f"{w}_m": points.given[w]})
    if not which:
        return e
    metres = "; ".join(f"the {w} ({points.given[w]['x']:g}, {points.given[w]['y']:g}) m "
                       f"falls in cell {points.start if w == 'start' else points.goal}"
                       for w in which)
    return type(e)(f"{e.message} ({metres})",
                   {**e.details, "frame": "map", **{f"{w}_m": points.given[w] for w in which}})


def error_row(e: PlanningError, algorithm: str | None = None) -> ErrorRow:
    return ErrorRow(algorithm=algorithm, error=error_of(e)["error"])


class PlanningService:
    def __init__(self, store: MapStore, settings: Settings, metrics: ServiceMetrics,
                 warmup: Warmup):
        self.store, self.settings, self.metrics = store, settings, metrics
        #: refuses work whose kernels are still compiling (NOT_READY)
        self.warmup = warmup
        #: large images decoded at once (decoding needs a few bytes per pixel)
        self.decodes = threading.BoundedSemaphore(settings.max_concurrent_decodes)

    # ---- maps --------------------------------------------------------------------------
    def is_small(self, src: MapSource) -> bool:
        """True when the map is known, without decoding anything, to be small enough to
        plan inline."""
        if src.map_id is not None:
            g = self.store.cached(src.map_id)
            return g is not None and g.width * g.height <= INLINE_CELLS
        m = src.inline
        if m is None:
            return False
        rows = m.get("rows") or m.get("cells")
        if m.get("format") in ("rows", "cells") and isinstance(rows, list) and rows:
            return len(rows) * len(rows[0]) <= INLINE_CELLS
        return False

    def resolve(self, src: MapSource) -> Grid:
        if src.map_id is not None:
            grid, label = self.store.resolve(src.map_id)
            if label != src.map_id or "@" in label:
                src.version = label
            return grid
        if src.upload is not None:
            with self.decodes:
                grid = decode_map_bytes(src.upload, src.filename, max_cells=self.settings.max_cells,
                                        **src.image_options)
            return grid.with_frame(**src.frame) if src.frame else grid
        if src.inline.get("format") == "png_base64":
            with self.decodes:
                return grid_from_input(src.inline, max_cells=self.settings.max_cells)
        return grid_from_input(src.inline, max_cells=self.settings.max_cells)

    def store_map(self, src: MapSource, name: str | None) -> dict:
        meta, created = self.store.put(self.resolve(src), name)
        return {**meta, "created": created}

    def header_id(self, params: dict, serial: str | None) -> int:
        """The next VDA 5050 ``headerId`` of a robot's order topic, from the map store (so
        that replicas never reuse one)."""
        if not serial:
            return 0                 # vda_order refuses the order
        return self.store.backend.next_id(f"vda5050/order/{params['manufacturer']}/{serial}")

    # ---- budgets -----------------------------------------------------------------------
    def budgeted(self, options: dict[str, Any]) -> dict[str, Any]:
        """Options with the service's planning budget applied (default and maximum)."""
        if options.get("timeout_ms") is None:
            return {**options, "timeout_ms": self.settings.default_timeout_ms}
        self.check_limit(options, "timeout_ms")
        return options

    def check_limit(self, options: dict[str, Any], name: str) -> None:
        """INVALID_REQUEST when the time budget ``options[name]`` (ms) exceeds the service's
        maximum (``max_timeout_ms``); values of the wrong type are left to the options
        parser."""
        t = options.get(name)
        if isinstance(t, (int, float)) and not isinstance(t, bool) and \
                t > self.settings.max_timeout_ms:
            raise InvalidRequest(f"{name} may be at most {self.settings.max_timeout_ms:g}",
                                 {"option": name, "value": t,
                                  "max": self.settings.max_timeout_ms})

    def request_end(self, options: dict[str, Any]) -> float:
        """The perf_counter deadline of a whole request (compare, batch, costs)."""
        t = self.budgeted(options)["timeout_ms"]
        ok = isinstance(t, (int, float)) and not isinstance(t, bool) and t > 0
        return deadline(t) if ok else 0.0          # else plan() says what is wrong

    def _plan(self, grid: Grid, start, goal, algorithm: str, options: dict,
              expanded_mask: bool = False) -> PlanResult:
        try:
            self.warmup.require_algorithm(algorithm)
            res = plan(grid, start, goal, algorithm, expanded_mask=expanded_mask,
                       **self.budgeted(options))
        except PlanningError as e:
            self.metrics.plan_failed(algorithm, e.code)
            raise
        self.metrics.plan_done(res)
        return res

    @staticmethod
    def _left(options: dict, end: float) -> dict | None:
        """``options`` with what is left of the request's budget, or None once spent."""
        if not end:
            return options
        left = remaining_ms(end)
        return None if left <= 0 else {**options, "timeout_ms": left}

    @staticmethod
    def _spent() -> Timeout:
        return Timeout("the request's planning budget was spent before this plan started",
                       {"reason": "request timeout_ms"})

    # ---- answers -----------------------------------------------------------------------
    def plan(self, src: MapSource, start: dict, goal: dict, frame: str, algorithm: str,
             options: dict, render: bool, include_expanded: bool, compress: bool,
             vda5050: dict | None = None) -> tuple[PlanResponse, bytes | None]:
        """One plan: the answer and, when rendering, the overlay PNG."""
        grid = self.resolve(src)
        if vda5050 is not None:
            metric_map(grid)
        q = Points.of(grid, start, goal, frame)
        try:
            res = self._plan(grid, q.start, q.goal, algorithm, options,
                             expanded_mask=render or include_expanded)
        except PlanningError as e:
            raise in_metres(e, q) from None
        body = answer(res, grid, compress, AnswerBudget(self.settings.max_answer_points),
                      include_expanded, q)
        png = render_overlay(grid, [res]) if render else None
        if png is not None:
            body["overlay_png"] = b64(png)
        if src.map_id:
            body["map_id"] = src.map_id
        if src.version:
            body["map_version"] = src.version
        if vda5050 is not None:
            body["vda5050"] = {"order": vda_order(
                grid, poses(grid, turning_points(res.path_xy), q.goal_theta), vda5050,
                src.map_id, self.header_id(vda5050, vda5050.get("serialNumber")),
                world_point(grid, start, frame), world_point(grid, goal, frame))}
        return PlanResponse(**body), png

    def compare(self, src: MapSource, start: dict, goal: dict, frame: str,
                algorithms: list[str] | None, options: dict, render: bool,
                include_expanded: bool, compress: bool) -> ResultsResponse:
        for algo in algorithms or list(PAPER_ALGORITHMS):     # before the budget starts
            self.warmup.require_algorithm(algo)
        end = self.request_end(options)
        grid = self.resolve(src)
        q = Points.of(grid, start, goal, frame)
        limit = AnswerBudget(self.settings.max_answer_points)
        rows, shown, titles = [], [], []
        for algo in algorithms or list(PAPER_ALGORITHMS):
            opts = self._left(self.budgeted(options), end)
            try:
                if opts is None:
                    raise self._spent()
                res = self._plan(grid, q.start, q.goal, algo, opts,
                                 expanded_mask=render or include_expanded)
            except PlanningError as e:
                rows.append(error_row(in_metres(e, q), algo))
                shown.append(None)
                titles.append(f"{str(algo)[:30]}: {e.code}")
                continue
            rows.append(PlanAnswer(**answer(res, grid, compress, limit, include_expanded, q)))
            shown.append(res)
            titles.append(f"{algo}: {res.metrics.length:.2f} cells, "
                          f"{res.metrics.expanded_nodes} expanded")
        png = render_overlay(grid, shown, titles, deadline=end) if render else None
        return ResultsResponse(results=rows, overlay_png=None if png is None else b64(png),
                               map_version=src.version)

    def batch(self, src: MapSource, algorithm: str, options: dict, queries: Sequence,
              frame: str, compress: bool, map_queries) -> ResultsResponse:
        """Every query of a batch (``map_queries(fn, items)`` runs them in parallel)."""
        self.warmup.require_algorithm(algorithm)             # before the budget starts
        end = self.request_end(options)
        grid = self.resolve(src)
        base = self.budgeted(options)
        limit = AnswerBudget(self.settings.max_answer_points)

        def one(item) -> PlanAnswer | ErrorRow:
            k, query = item
            opts = self._left(base, end)
            q = None
            try:
                q = Points.of(grid, query.start, query.goal, frame, f"queries[{k}].")
                if opts is None:
                    raise self._spent()
                res = self._plan(grid, q.start, q.goal, algorithm, opts)
            except PlanningError as e:
                return error_row(e if q is None else in_metres(e, q))
            return PlanAnswer(**answer(res, grid, compress, limit, query=q))

        return ResultsResponse(results=map_queries(one, list(enumerate(queries))),
                               map_version=src.version)

    def costs(self, src: MapSource, sources, targets, frame: str, options: dict,
              map_rows: RowMapper) -> CostResponse:
        self.warmup.require("grid")
        t0 = time.perf_counter()
        grid = self.resolve(src)
        snapped: list[Snapped] = []

        def cells(points, name):
            out = []
            for k, p in enumerate(points):
                cell, snap = to_cell(grid, p["x"], p["y"], frame, f"{name}[{k}]")
                out.append(cell)
                if snap is not None and snap.distance_m > 1e-9:
                    snapped.append(snap)
            return out

        m = cost_matrix(grid, cells(sources, "sources"), cells(targets, "targets"),
                        map_rows=map_rows, **self.budgeted(options))
        body: dict[str, Any] = {
            "costs": m.costs, "reasons": m.reasons,
            "sources": list(sources), "targets": list(targets),
            "source_errors": [None if e is None else error_of(e)["error"] for e in m.source_errors],
            "target_errors": [None if e is None else error_of(e)["error"] for e in m.target_errors],
            "expanded_nodes": m.expanded_nodes,
            "planning_time_ms": (time.perf_counter() - t0) * 1000.0}
        if snapped:
            body["snapped"] = [x.as_dict() for x in snapped]
        if src.version:
            body["map_version"] = src.version
        if grid.resolution is not None and grid.cost is None:
            body["costs_m"] = [[None if c is None else c * grid.resolution for c in r]
                               for r in m.costs]
        return CostResponse(**body)


def vda_fields(req) -> dict | None:
    """The ``vda5050`` fields when the request asks for VDA 5050 output."""
    if req.output != "vda5050":
        return None
    if req.vda5050 is None:
        raise InvalidRequest("output 'vda5050' needs the vda5050 fields (manufacturer, "
                             "serialNumber, orderId)", {"field": "vda5050"})
    return req.vda5050.model_dump(exclude_none=True)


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
