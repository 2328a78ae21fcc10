"""Planning: POST /v1/plan (and its upload twin and unversioned alias), /v1/compare,
/v1/plan/batch."""
from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Form, Header

from ..bodies import UPLOAD, BodyRoute
from ..dependencies import KEYED, RunnerDep
from ..schemas import (BatchRequest, CompareRequest, ErrorBody, PlanForm, PlanRequest,
                       PlanResponse, ResultsResponse)

router = APIRouter(prefix="/v1", tags=["planning"], route_class=BodyRoute, dependencies=KEYED)
#: the unversioned alias the product card names (``POST /plan``)
alias_router = APIRouter(tags=["planning"], route_class=BodyRoute, dependencies=KEYED)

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


@router.post("/plan/upload", response_model=PlanResponse, responses=PLAN_RESPONSES,
             summary="Plan one path on an uploaded map file", operation_id="plan_upload",
             description="Plan on an uploaded PNG, PGM or MovingAI `.map` (a multipart "
                         "form), optionally with its ROS map YAML (`map_yaml`). The image "
                         "options (`negate`, thresholds, `mode`) follow ROS map_server; "
                         "form fields override the YAML's. " + PLAN_ERRORS)
async def plan_upload(form: Annotated[PlanForm, Form(media_type="multipart/form-data")],
                      run: RunnerDep, accept: AcceptHeader = None):
    return await run("plan_upload", form, wants_png=_wants_png(accept))


async def plan(req: PlanRequest, run: RunnerDep, accept: AcceptHeader = None):
    return await run("plan", req, wants_png=_wants_png(accept))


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
async def compare(req: CompareRequest, run: RunnerDep):
    """Run several algorithms (default: the paper's rows) on one map and query. A failing
    algorithm is that row's ``status: "error"``, not the request's. ``timeout_ms`` bounds
    the whole request, the overlay included."""
    return await run("compare", req)


@router.post("/plan/batch", response_model=ResultsResponse, responses=ERRORS,
             summary="Many queries, one map", operation_id="plan_batch")
async def batch(req: BatchRequest, run: RunnerDep):
    """Plan many start-goal queries on one map in parallel (on the bulk threads, in turn
    with other requests); results in query order, each a plan or that query's error.
    ``timeout_ms`` bounds the whole batch: queries left when it is spent answer TIMEOUT."""
    return await run("plan_batch", req)
