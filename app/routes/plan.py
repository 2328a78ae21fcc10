"""Planning: POST /v1/plan (and its upload twin and unversioned alias), /v1/compare,
/v1/plan/batch."""
from __future__ import annotations

import json
from typing import Annotated

from fastapi import APIRouter, Form, Header
from fastapi.responses import Response

from planner_core.errors import InvalidRequest

from ..bodies import UPLOAD, BodyRoute
from ..dependencies import ServiceDep
from ..planner import MapSource, as_response, vda_fields
from ..uploads import form_point, upload_source
from ..schemas import (BatchRequest, CompareRequest, ErrorBody, PlanForm, PlanRequest,
                       PlanResponse, ResultsResponse)

router = APIRouter(prefix="/v1", tags=["planning"], route_class=BodyRoute)
#: the unversioned alias the product card names (``POST /plan``)
alias_router = APIRouter(tags=["planning"], route_class=BodyRoute)

ERRORS = {c: {"model": ErrorBody} for c in (401, 404, 408, 413, 415, 422, 503)}
PLAN_ERRORS = ("Errors: START_OUTSIDE_MAP, GOAL_OUTSIDE_MAP, START_OCCUPIED, GOAL_OCCUPIED, "
               "NO_VALID_PATH, TIMEOUT, INVALID_PLANNER, INVALID_MAP, INVALID_REQUEST, "
               "ANSWER_TOO_LARGE (422); MAP_TOO_LARGE, PAYLOAD_TOO_LARGE (413); UNKNOWN_MAP "
               "(404); OVERLOADED (503).")
PLAN_RESPONSES = {**ERRORS, 200: {
    "description": "the plan; with `Accept: image/png`, the overlay picture itself",
    "content": {"image/png": {}}}}
AcceptHeader = Annotated[str | None, Header(description="image/png for the overlay itself")]


def _wants_png(accept: str | None) -> bool:
    return bool(accept) and "image/png" in accept.lower()


def _planned(svc, src: MapSource, start: dict, goal: dict, frame: str, algorithm: str,
             options: dict, render: bool, include_expanded: bool, compress: bool,
             png_only: bool, vda: dict | None) -> Response:
    """One plan as its answer: the overlay PNG itself, or the JSON (made on the planner
    thread)."""
    body, png = svc.planner.plan(src, start, goal, frame, algorithm, options, render,
                                 include_expanded, compress, vda)
    return Response(png, media_type="image/png") if png_only else as_response(body)


@router.post("/plan/upload", response_model=PlanResponse, responses=PLAN_RESPONSES,
             summary="Plan one path on an uploaded map file", operation_id="plan_upload",
             description="Plan on an uploaded PNG, PGM or MovingAI `.map` (a multipart "
                         "form), optionally with its ROS map YAML (`map_yaml`). The image "
                         "options (`negate`, thresholds, `mode`) follow ROS map_server; "
                         "form fields override the YAML's. " + PLAN_ERRORS)
async def plan_upload(form: Annotated[PlanForm, Form(media_type="multipart/form-data")], svc: ServiceDep,
                      accept: AcceptHeader = None):
    try:
        options = json.loads(form.options)
    except (ValueError, RecursionError):
        raise InvalidRequest("form field 'options' must be a JSON object", {}) from None
    if not isinstance(options, dict):
        raise InvalidRequest("form field 'options' must be a JSON object", {})
    src = await upload_source(form)
    start, goal = (form_point(f, name) for f, name in ((form.start, "start"), (form.goal, "goal")))
    png = _wants_png(accept)
    async with svc.scheduler.admit():
        return await svc.scheduler.run(
            _planned, svc, src, start, goal, form.frame, form.algorithm, options,
            form.render or png, form.include_expanded, form.compress_path, png, None)


async def plan(req: PlanRequest, svc: ServiceDep, accept: AcceptHeader = None):
    src = MapSource.of(req)
    png = _wants_png(accept)
    render = req.render or png
    vda = vda_fields(req)
    async with svc.scheduler.admit():
        return await svc.scheduler.run(
            _planned, svc, src, req.start, req.goal, req.frame, req.algorithm, req.options,
            render, req.include_expanded, req.compress_path, png, vda,
            inline=not render and svc.scheduler.idle() and svc.planner.is_small(src))


_PLAN_DOC = ("Plan a path on an inline map (``map``) or a stored one (``map_id``). A "
             "multipart upload sent here is answered as ``POST /v1/plan/upload``. " + PLAN_ERRORS)
router.add_api_route(
    "/plan", plan, methods=["POST"], response_model=PlanResponse, responses=PLAN_RESPONSES,
    summary="Plan one path", description=_PLAN_DOC, operation_id="plan",
    openapi_extra={UPLOAD: "/v1/plan/upload"})
alias_router.add_api_route(
    "/plan", plan, methods=["POST"], response_model=PlanResponse, responses=PLAN_RESPONSES,
    summary="Plan one path (alias of POST /v1/plan)", operation_id="plan_alias",
    description="The unversioned alias of `POST /v1/plan`: the same request and the same "
                "answer, following the current API version.",
    openapi_extra={UPLOAD: "/v1/plan/upload", "x-alias-of": "POST /v1/plan"})


@router.post("/compare", response_model=ResultsResponse, responses=ERRORS,
             summary="Several algorithms, one query", operation_id="compare")
async def compare(req: CompareRequest, svc: ServiceDep):
    """Run several algorithms (default: the paper's rows) on one map and query. A failing
    algorithm is that row's ``status: "error"``, not the request's. ``timeout_ms`` bounds
    the whole request, the overlay included."""
    async with svc.scheduler.admit():
        return await svc.scheduler.run(lambda: as_response(svc.planner.compare(
            MapSource.of(req), req.start, req.goal, req.frame, req.algorithms, req.options,
            req.render, req.include_expanded, req.compress_path)))


@router.post("/plan/batch", response_model=ResultsResponse, responses=ERRORS,
             summary="Many queries, one map", operation_id="plan_batch")
async def batch(req: BatchRequest, svc: ServiceDep):
    """Plan many start-goal queries on one map in parallel (on the bulk threads, in turn
    with other requests); results in query order, each a plan or that query's error.
    ``timeout_ms`` bounds the whole batch: queries left when it is spent answer TIMEOUT."""
    async with svc.scheduler.admit("bulk"):
        return await svc.scheduler.orchestrate(lambda: as_response(svc.planner.batch(
            MapSource.of(req), req.algorithm, req.options, req.queries, req.frame, req.compress_path,
            svc.scheduler.bulk.map)))
