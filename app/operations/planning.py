"""Planning operations: one plan (JSON or an uploaded map), several algorithms on one
query, many queries on one map, and the cost matrix."""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

from planner_core import Grid, PlanningError, plan as plan_path
from planner_core.algorithms import ALGORITHMS, PAPER_ALGORITHMS
from planner_core.cost_matrix import cost_matrix
from planner_core.frames import Snapped, poses, to_cell
from planner_core.metrics import turning_points
from planner_core.planning import PlanResult, get_algorithm
from planner_core.render import render_overlay

from ..answers import Points, answer, b64, error_row, in_metres
from ..errors import error_of
from ..schemas import (BatchRequest, CompareRequest, CostRequest, CostResponse, PlanAnswer,
                       PlanForm, PlanRequest, PlanResponse, ResultsResponse)
from ..sources import MapSource
from ..uploads import upload_source
from ..vda import header_id, metric_map, vda_order, vda_params, world_point
from .base import Context, Png


def run_plan(ctx: Context, grid: Grid, start, goal, algorithm: str, options: dict,
             expanded_mask: bool = False) -> PlanResult:
    """One library plan within the request's budget (its ``timeout_ms`` or the service's
    default, from when its work started), counted in the metrics; its errors in the
    request's terms."""
    try:
        spec = get_algorithm(algorithm)
        ctx.require_algorithm(spec)
        res = plan_path(grid, start, goal, spec, expanded_mask=expanded_mask,
                        deadline=ctx.time.left(ctx.time.of(options)), **options)
    except PlanningError as e:
        ctx.app.metrics.plan_failed(algorithm, e.code)
        raise ctx.time.terms(e) from None
    ctx.app.metrics.plan_done(res)
    return res


def _plan(ctx: Context, src: MapSource, req, vda5050: dict | None) -> PlanResponse | Png:
    """One plan as its answer: the JSON, or the overlay itself when the client wants
    the picture."""
    render = req.render or ctx.wants_png
    grid = ctx.app.maps.resolve(src)
    if vda5050 is not None:
        metric_map(grid)
    q = Points.of(grid, req.start, req.goal, req.frame)
    try:
        res = run_plan(ctx, grid, q.start, q.goal, req.algorithm, req.options,
                       expanded_mask=render or req.include_expanded)
    except PlanningError as e:
        raise in_metres(e, q) from None
    body = answer(res, grid, req.compress_path, ctx.answer_budget(), req.include_expanded, q)
    png = render_overlay(grid, [res]) if render else None
    if ctx.wants_png:
        return Png(png)
    if png is not None:
        body["overlay_png"] = b64(png)
    if src.map_id:
        body["map_id"] = src.map_id
    if src.version:
        body["map_version"] = src.version
    if vda5050 is not None:
        body["vda5050"] = {"order": vda_order(
            grid, poses(grid, turning_points(res.path_xy), q.goal_theta), vda5050,
            src.map_id, header_id(ctx.app.store, vda5050, vda5050.get("serialNumber"),
                                  ctx.caller),
            world_point(grid, req.start, req.frame), world_point(grid, req.goal, req.frame))}
    return PlanResponse(**body)


def plan(req: PlanRequest, ctx: Context) -> PlanResponse | Png:
    return _plan(ctx, MapSource.of(req), req, vda_params(req))


def plan_inline(req: PlanRequest, ctx: Context) -> bool:
    """A small plan without an overlay runs on the event loop."""
    return not (req.render or ctx.wants_png) and ctx.app.maps.is_small(req)


@dataclass
class UploadedPlan:
    """A plan form with its map read (the upload operation's prepared request)."""
    form: PlanForm
    source: MapSource


async def read_plan_upload(form: PlanForm) -> UploadedPlan:
    return UploadedPlan(form, await upload_source(form))


def plan_upload(req: UploadedPlan, ctx: Context) -> PlanResponse | Png:
    return _plan(ctx, req.source, req.form, None)


def compare(req: CompareRequest, ctx: Context) -> ResultsResponse:
    """Several algorithms on one query; a failing algorithm is its row's error. The
    request's budget covers every row and the overlay."""
    algorithms = req.algorithms or list(PAPER_ALGORITHMS)
    for algo in algorithms:
        if algo in ALGORITHMS:
            ctx.require_algorithm(ALGORITHMS[algo])
    end = ctx.time.of(req.options)
    src = MapSource.of(req)
    grid = ctx.app.maps.resolve(src)
    q = Points.of(grid, req.start, req.goal, req.frame)
    limit = ctx.answer_budget()
    render, expanded = req.render, req.include_expanded
    rows, shown, titles = [], [], []
    for algo in algorithms:
        try:
            res = run_plan(ctx, grid, q.start, q.goal, algo, req.options,
                           expanded_mask=render or expanded)
        except PlanningError as e:
            rows.append(error_row(in_metres(e, q), algo))
            shown.append(None)
            titles.append(f"{str(algo)[:30]}: {e.code}")
            continue
        rows.append(PlanAnswer(**answer(res, grid, req.compress_path, limit, expanded, q)))
        shown.append(res)
        titles.append(f"{algo}: {res.metrics.length:.2f} cells, "
                      f"{res.metrics.expanded_nodes} expanded")
    png = render_overlay(grid, shown, titles, deadline=end.kernel) if render else None
    return ResultsResponse(results=rows, overlay_png=None if png is None else b64(png),
                           map_version=src.version)


def batch(req: BatchRequest, ctx: Context) -> ResultsResponse:
    """Every query of a batch, in parallel on the bulk threads (``ctx.map_rows``)."""
    ctx.require_algorithm(get_algorithm(req.algorithm))
    src = MapSource.of(req)
    grid = ctx.app.maps.resolve(src)
    limit = ctx.answer_budget()

    def one(item) -> PlanAnswer | Any:
        k, query = item
        q = None
        try:
            q = Points.of(grid, query.start, query.goal, req.frame, f"queries[{k}].")
            res = run_plan(ctx, grid, q.start, q.goal, req.algorithm, req.options)
        except PlanningError as e:
            return error_row(e if q is None else in_metres(e, q))
        return PlanAnswer(**answer(res, grid, req.compress_path, limit, query=q))

    return ResultsResponse(results=ctx.map_rows(one, list(enumerate(req.queries))),
                           map_version=src.version)


def costs(req: CostRequest, ctx: Context) -> CostResponse:
    """The cost matrix, its rows on the bulk threads."""
    ctx.require("grid")
    t0 = time.perf_counter()
    src = MapSource.of(req)
    grid = ctx.app.maps.resolve(src)
    snapped: list[Snapped] = []

    def cells(points, name):
        out = []
        for k, p in enumerate(points):
            cell, snap = to_cell(grid, p["x"], p["y"], req.frame, f"{name}[{k}]")
            out.append(cell)
            if snap is not None and snap.distance_m > 1e-9:
                snapped.append(snap)
        return out

    m = cost_matrix(grid, cells(req.sources, "sources"), cells(req.targets, "targets"),
                    map_rows=ctx.map_rows, deadline=ctx.time.left(ctx.time.of(req.options)),
                    **req.options)
    body: dict[str, Any] = {
        "costs": m.costs, "reasons": m.reasons,
        "sources": list(req.sources), "targets": list(req.targets),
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
