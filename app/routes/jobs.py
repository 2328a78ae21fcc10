"""Asynchronous jobs: POST /v1/jobs, GET and DELETE /v1/jobs/{id}."""
from __future__ import annotations

from fastapi import APIRouter
from fastapi.responses import Response

from ..bodies import BodyRoute
from ..dependencies import KEYED, RunnerDep
from ..operations.jobs import JobRef
from ..schemas import ErrorBody, JobInfo, JobRequest

router = APIRouter(prefix="/v1/jobs", tags=["jobs"], route_class=BodyRoute, dependencies=KEYED)
ERRORS = {c: {"model": ErrorBody} for c in (404, 408, 413, 415, 422, 503)}


@router.post("", status_code=202, response_model=JobInfo, responses={
    **ERRORS, 202: {"description": "the job, accepted", "headers": {"Location": {
        "description": "the job: /v1/jobs/{job_id}", "schema": {"type": "string"}}}}},
             summary="Start a job", operation_id="create_job")
async def create_job(req: JobRequest, run: RunnerDep):
    """Accept large work — `plan`, `batch`, `costs`, `fleet_plan`, `fleet_assign`, with
    the body that endpoint takes as `request` — and answer 202 at once, with `Location`.
    The request is checked now (INVALID_REQUEST and the endpoint's other input errors);
    planning errors come later as the job's `error`. Jobs live in this replica's memory
    (`PLANNER_MAX_JOBS`, finished ones kept `PLANNER_JOB_TTL_S`): OVERLOADED when it holds
    as many as it may."""
    return await run("create_job", req)


@router.get("/{job_id}", response_model=JobInfo, responses=ERRORS,
            summary="A job's status, progress and result", operation_id="get_job")
async def get_job(job_id: str, run: RunnerDep):
    """`status`: queued, running, done (with `result`: the endpoint's answer), failed (with
    `error`) or cancelled; `progress`: rows done of rows known (batch queries, matrix
    rows)."""
    return await run("get_job", JobRef(job_id))


@router.delete("/{job_id}", status_code=204, response_class=Response, responses=ERRORS,
               summary="Cancel a job", operation_id="cancel_job")
async def cancel_job(job_id: str, run: RunnerDep):
    """Cancel a queued or running job (a batch or matrix stops between rows; a result is
    discarded; the job stays, `cancelled`). A finished job (done, failed or cancelled) is
    removed, freeing its slot: GET then answers 404."""
    return await run("cancel_job", JobRef(job_id))
