"""POST /v1/plan, /v1/compare, /v1/plan/batch."""
from __future__ import annotations

import time

from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse, Response

from planner_core.cost_matrix import row as cost_row

from ..deps import (form_bool, form_fields, form_json, form_point, is_multipart, json_body,
                    state, upload_source)
from ..errors import ApiError
from ..jobs import MapSource, RequestBudget
from ..schemas import (BatchRequest, CompareRequest, CostRequest, CostResponse, ErrorBody,
                       PlanRequest, PlanResponse, ResultsResponse)

router = APIRouter(prefix="/v1", tags=["planning"])

ERRORS = {c: {"model": ErrorBody} for c in (401, 404, 413, 415, 422, 503)}


def _body(model, multipart_fields: dict | None = None) -> dict:
    content = {"application/json": {"schema": {"$ref": f"#/components/schemas/{model.__name__}"}}}
    if multipart_fields:
        content["multipart/form-data"] = {"schema": {
            "type": "object", "required": ["map", "start", "goal"],
            "properties": multipart_fields}}
    return {"requestBody": {"required": True, "content": content}}


UPLOAD_FIELDS = {
    "map": {"type": "string", "format": "binary", "description": "PNG, PGM or MovingAI .map"},
    "start": {"type": "string", "example": "0,0", "description": "x,y"},
    "goal": {"type": "string", "example": "9,4", "description": "x,y"},
    "algorithm": {"type": "string", "default": "adaptive_astar"},
    "options": {"type": "string", "description": "JSON object of options"},
    "render": {"type": "boolean"},
    "resolution": {"type": "number", "description": "m/cell"},
    "negate": {"type": "boolean"},
    "occupied_thresh": {"type": "number"}, "free_thresh": {"type": "number"},
}


def _source(req) -> MapSource:
    inline = None if req.map is None else req.map.model_dump(exclude_none=True)
    return MapSource(inline=inline, map_id=req.map_id)


def _xy(p) -> tuple[int, int]:
    return p.x, p.y


@router.post("/plan", response_model=PlanResponse, responses={
    **ERRORS, 200: {"content": {"image/png": {}},
                    "description": "the plan; with Accept: image/png the overlay itself"}},
    openapi_extra=_body(PlanRequest, UPLOAD_FIELDS), summary="Plan one path")
async def plan(request: Request):
    """Plan a path on an inline map, a stored map (``map_id``) or an uploaded file.

    Errors: START_OUTSIDE_MAP, GOAL_OUTSIDE_MAP, START_OCCUPIED, GOAL_OCCUPIED,
    NO_VALID_PATH, TIMEOUT, INVALID_PLANNER, INVALID_MAP, INVALID_REQUEST (422);
    MAP_TOO_LARGE, PAYLOAD_TOO_LARGE (413); UNKNOWN_MAP (404); OVERLOADED (503).
    """
    svc = state(request)
    want_png = "image/png" in request.headers.get("accept", "")
    async with svc.pool.admit():
        if is_multipart(request):
            fields, upload = await form_fields(request)
            src = await upload_source(upload, fields)
            args = (form_point(fields, "start"), form_point(fields, "goal"),
                    fields.get("algorithm", "adaptive_astar"), form_json(fields, "options", {}),
                    form_bool(fields, "render") or want_png,
                    form_bool(fields, "include_expanded"))
        else:
            req = await json_body(request, PlanRequest)
            src = _source(req)
            args = (_xy(req.start), _xy(req.goal), req.algorithm, req.options,
                    req.render or want_png, req.include_expanded)
        body, png = await svc.pool.run(svc.jobs.plan, src, *args,
                                       inline=not args[4] and svc.jobs.is_small(src))
    if want_png:
        return Response(png, media_type="image/png")
    return JSONResponse(body)


#: ``POST /plan``, the product card's name for the fleet's call: the same operation as
#: ``POST /v1/plan`` (it follows the current version), marked as an alias in the OpenAPI
alias_router = APIRouter(tags=["planning"])
alias_router.add_api_route(
    "/plan", plan, methods=["POST"], response_model=PlanResponse,
    responses={**ERRORS, 200: {
        "content": {"image/png": {}},
        "description": "the plan; with Accept: image/png the overlay itself"}},
    openapi_extra={**_body(PlanRequest, UPLOAD_FIELDS), "x-alias-of": "POST /v1/plan"},
    summary="Plan one path (alias of POST /v1/plan)", operation_id="plan_alias",
    description="Unversioned alias of `POST /v1/plan`: the same request, the same answer. "
                "It follows the current API version.")


@router.post("/compare", response_model=ResultsResponse, responses=ERRORS,
             openapi_extra=_body(CompareRequest), summary="Several algorithms, one query")
async def compare(request: Request):
    """Run several algorithms (default: the paper's rows) on one map and query. A failing
    algorithm is that row's ``status: "error"``, not the request's. ``timeout_ms`` bounds
    the whole request."""
    svc = state(request)
    req = await json_body(request, CompareRequest)
    async with svc.pool.admit():
        body = await svc.pool.run(svc.jobs.compare, _source(req), _xy(req.start),
                                  _xy(req.goal), req.algorithms, req.options, req.render,
                                  req.include_expanded)
    return JSONResponse(body)


@router.post("/plan/batch", response_model=ResultsResponse, responses=ERRORS,
             openapi_extra=_body(BatchRequest), summary="Many queries, one map")
async def batch(request: Request):
    """Plan many start-goal queries on one map in parallel; results in query order, each
    a plan or that query's error. ``timeout_ms`` bounds the whole batch: queries left when
    it is spent answer TIMEOUT."""
    svc = state(request)
    req = await json_body(request, BatchRequest)
    if len(req.queries) > svc.settings.max_batch_queries:
        raise ApiError("INVALID_REQUEST", f"at most {svc.settings.max_batch_queries} queries",
                       {"queries": len(req.queries), "max": svc.settings.max_batch_queries})
    async with svc.pool.admit():
        budget = RequestBudget(req.options, svc.settings)
        grid = await svc.pool.run(svc.jobs.resolve, _source(req))
        qs = [q.model_dump() for q in req.queries]
        results = await svc.pool.map(
            lambda q: svc.jobs.batch_query(grid, req.algorithm, budget, q), qs)
    return JSONResponse({"results": results})


@router.post("/costs", response_model=CostResponse, responses=ERRORS,
             openapi_extra=_body(CostRequest), summary="Cost matrix: sources x targets")
async def costs(request: Request):
    """Optimal path cost from every source to every target (one search per source,
    stopping when all targets are settled): what task allocation needs, in one call."""
    svc = state(request)
    req = await json_body(request, CostRequest)
    limit = svc.settings.max_batch_queries
    if len(req.sources) > limit or len(req.targets) > limit:
        raise ApiError("INVALID_REQUEST", f"at most {limit} sources and {limit} targets",
                       {"sources": len(req.sources), "targets": len(req.targets), "max": limit})
    t0 = time.perf_counter()
    async with svc.pool.admit():
        grid, opts, sg, srcs, tgts = await svc.pool.run(
            svc.jobs.cost_prepare, _source(req), [_xy(p) for p in req.sources],
            [_xy(p) for p in req.targets], req.options)
        deadline = 0.0 if opts.timeout_ms is None else t0 + opts.timeout_ms / 1000.0
        rows = await svc.pool.map(lambda s: cost_row(grid, sg, opts, s, tgts, deadline), srcs)
    return JSONResponse(svc.jobs.cost_matrix_json(grid, srcs, tgts, rows, t0))
