"""Requests to plans: resolve the map, apply the service's limits, plan, shape the answer.
Everything here is synchronous and runs on a planner thread."""
from __future__ import annotations

import base64
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from planner_core import Grid, PlanningError, plan
from planner_core.algorithms import PAPER_ALGORITHMS
from planner_core.cost_matrix import prepare as prepare_costs
from planner_core.formats import decode_map_bytes
from planner_core.formats.json_maps import grid_from_input
from planner_core.planning import PlanResult
from planner_core.render import render_overlay

from .errors import ApiError, error_body
from .map_store import MapStore
from .metrics import ServiceMetrics
from .settings import Settings


@dataclass
class MapSource:
    """Where a request's map comes from: inline JSON, an uploaded file (bytes with image
    options), or a map id."""
    inline: dict | None = None
    map_id: str | None = None
    upload: bytes | None = None
    filename: str = ""
    upload_options: dict = field(default_factory=dict)


def resolve_map(src: MapSource, store: MapStore, settings: Settings) -> Grid:
    if src.upload is not None:
        opts = dict(src.upload_options)
        res = opts.pop("resolution", None)
        grid = decode_map_bytes(src.upload, src.filename, max_cells=settings.max_cells, **opts)
        if res is None:
            return grid
        return Grid(grid.blocked, unknown=grid.unknown, cost=grid.cost, resolution=res)
    if (src.inline is None) == (src.map_id is None):
        raise ApiError("INVALID_REQUEST", "give exactly one of 'map' and 'map_id'",
                       {"map": src.inline is not None, "map_id": src.map_id is not None})
    if src.map_id is not None:
        return store.grid(src.map_id)
    return grid_from_input(src.inline, max_cells=settings.max_cells)


def budgeted(options: dict[str, Any], settings: Settings) -> dict[str, Any]:
    """Options with the service's planning budget applied (default and maximum)."""
    if not isinstance(options, dict):
        raise ApiError("INVALID_REQUEST", "options must be an object", {})
    t = options.get("timeout_ms")
    if t is None:
        return {**options, "timeout_ms": settings.default_timeout_ms}
    if isinstance(t, (int, float)) and not isinstance(t, bool) and t > settings.max_timeout_ms:
        raise ApiError("INVALID_REQUEST", f"timeout_ms may be at most {settings.max_timeout_ms:g}",
                       {"option": "timeout_ms", "value": t, "max": settings.max_timeout_ms})
    return options


class RequestBudget:
    """One planning budget for a whole request (compare, batch): every plan in it gets what
    is left of the request's ``timeout_ms`` (or the default), so a request is bounded."""

    def __init__(self, options: dict[str, Any], settings: Settings):
        self.options = budgeted(options, settings)
        t = self.options["timeout_ms"]
        ok = isinstance(t, (int, float)) and not isinstance(t, bool) and math.isfinite(t) and t > 0
        self.end = time.perf_counter() + t / 1000.0 if ok else None   # else plan() says why

    def now(self) -> dict[str, Any] | None:
        """The options with the time that is left, or None once it is spent."""
        if self.end is None:
            return self.options
        left = (self.end - time.perf_counter()) * 1000.0
        return None if left <= 0 else {**self.options, "timeout_ms": left}

    @staticmethod
    def spent(algorithm: str | None = None) -> dict[str, Any]:
        return error_json(ApiError("TIMEOUT", "the request's planning budget was spent before "
                                   "this plan started", {"reason": "request timeout_ms"}),
                          algorithm)


def points(path) -> list[dict]:
    return [{"x": int(x), "y": int(y)} for x, y in path]


def result_json(res: PlanResult, grid: Grid) -> dict[str, Any]:
    out: dict[str, Any] = {
        "status": "ok", "algorithm": res.algorithm, "path": points(res.path),
        "metrics": res.metrics.as_dict(), "optimal": res.optimal,
        "suboptimality_bound": res.suboptimality_bound, "options": res.options.as_dict()}
    if res.grid_path is not res.path:
        out["grid_path"] = points(res.grid_path)
    if grid.resolution is not None:
        out["world_path"] = [dict(zip("xy", grid.cell_to_world(x, y))) for x, y in res.path]
    if res.requested_goal is not None:
        out["goal"] = {"x": res.goal[0], "y": res.goal[1]}
        out["requested_goal"] = {"x": res.requested_goal[0], "y": res.requested_goal[1]}
    return out


def expanded_json(mask) -> dict[str, Any]:
    h, w = mask.shape
    return {"encoding": "bitmask-base64", "width": w, "height": h, "count": int(mask.sum()),
            "data": b64(np.packbits(mask.ravel()).tobytes())}


def error_json(e: PlanningError | ApiError, algorithm: str | None = None) -> dict[str, Any]:
    row = {"status": "error", **error_body(e.code, e.message, e.details)}
    if algorithm is not None:
        row["algorithm"] = algorithm
    return row


def b64(data: bytes) -> str:
    return base64.b64encode(data).decode("ascii")


#: maps up to this many cells are planned on the event loop: a thread hand-off costs more
#: than such a plan, which stays under a few ms whatever the algorithm
INLINE_CELLS = 64 * 64


class Jobs:
    def __init__(self, store: MapStore, settings: Settings, metrics: ServiceMetrics):
        self.store, self.settings, self.metrics = store, settings, metrics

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
        return resolve_map(src, self.store, self.settings)

    def store_map(self, src: MapSource, name: str | None) -> tuple[dict, bool]:
        return self.store.put(self.resolve(src), name)

    def _plan(self, grid: Grid, start, goal, algorithm: str, options: dict,
              record_expanded: bool = False) -> PlanResult:
        try:
            res = plan(grid, start, goal, algorithm, record_expanded=record_expanded,
                       **budgeted(options, self.settings))
        except PlanningError as e:
            self.metrics.plan_failed(algorithm, e.code)
            raise
        self.metrics.plan_done(res)
        return res

    def plan(self, src: MapSource, start, goal, algorithm: str, options: dict,
             render: bool, include_expanded: bool = False) -> tuple[dict, bytes | None]:
        """One plan: the JSON answer and, when rendering, the overlay PNG."""
        grid = self.resolve(src)
        res = self._plan(grid, start, goal, algorithm, options,
                         record_expanded=render or include_expanded)
        body = result_json(res, grid)
        if include_expanded:
            body["expanded"] = expanded_json(res.expanded_mask)
        if src.map_id:
            body["map_id"] = src.map_id
        png = render_overlay(grid, [res]) if render else None
        if png is not None:
            body["overlay_png"] = b64(png)
        return body, png

    def compare(self, src: MapSource, start, goal, algorithms: list[str] | None,
                options: dict, render: bool, include_expanded: bool = False) -> dict:
        budget = RequestBudget(options, self.settings)
        grid = self.resolve(src)
        rows, shown, titles = [], [], []
        for algo in algorithms or list(PAPER_ALGORITHMS):
            opts = budget.now()
            if opts is None:
                rows.append(budget.spent(algo))
                shown.append(None)
                titles.append(f"{str(algo)[:30]}: TIMEOUT")
                continue
            try:
                res = self._plan(grid, start, goal, algo, opts,
                                 record_expanded=render or include_expanded)
            except PlanningError as e:
                rows.append(error_json(e, algo))
                shown.append(None)
                titles.append(f"{str(algo)[:30]}: {e.code}")
                continue
            rows.append(result_json(res, grid))
            if include_expanded:
                rows[-1]["expanded"] = expanded_json(res.expanded_mask)
            shown.append(res)
            titles.append(f"{algo}: {res.metrics.length:.2f} cells, "
                          f"{res.metrics.expanded_nodes} expanded")
        body: dict[str, Any] = {"results": rows}
        if render:
            body["overlay_png"] = b64(render_overlay(grid, shown, titles))
        return body

    def cost_prepare(self, src: MapSource, sources, targets, options: dict):
        grid = self.resolve(src)
        return grid, *prepare_costs(grid, sources, targets, budgeted(options, self.settings))

    def cost_matrix_json(self, grid: Grid, srcs, tgts, rows: list, t0: float) -> dict:
        costs = [r[0] for r in rows]
        body = {"costs": costs, "sources": points(srcs), "targets": points(tgts),
                "expanded_nodes": sum(r[1] for r in rows),
                "planning_time_ms": (time.perf_counter() - t0) * 1000.0}
        if grid.resolution is not None and grid.cost is None:
            body["costs_m"] = [[None if c is None else c * grid.resolution for c in r]
                               for r in costs]
        return body

    def batch_query(self, grid: Grid, algorithm: str, budget: RequestBudget, q: dict) -> dict:
        opts = budget.now()
        if opts is None:
            return budget.spent()
        try:
            res = self._plan(grid, (q["start"]["x"], q["start"]["y"]),
                             (q["goal"]["x"], q["goal"]["y"]), algorithm, opts)
            return result_json(res, grid)
        except PlanningError as e:
            return error_json(e)
