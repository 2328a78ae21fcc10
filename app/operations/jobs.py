"""Job operations: start a job (an operation ``JOB_KINDS`` names), read it, cancel it. The
job store (:mod:`app.jobs`) runs the operation's handler later; a job belongs to the
caller that started it."""
from __future__ import annotations

from dataclasses import dataclass

from fastapi.responses import Response

from ..schemas import JobInfo, JobRequest
from .base import Context, Created


@dataclass
class JobRef:
    job_id: str


def create_job(req: JobRequest, ctx: Context) -> Created:
    """The job, checked now (its request against its kind's model) and queued."""
    job = ctx.app.jobs.submit(req.kind, req.request, ctx.caller)
    return Created(JobInfo(**job.info()), f"/v1/jobs/{job.id}", status=202)


def get_job(req: JobRef, ctx: Context) -> Response:
    """The job's status, its result spliced in as stored (never parsed again)."""
    return Response(ctx.app.jobs.get(req.job_id, ctx.caller).info_json(),
                    media_type="application/json")


def cancel_job(req: JobRef, ctx: Context) -> None:
    ctx.app.jobs.cancel(req.job_id, ctx.caller)
