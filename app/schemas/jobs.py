"""Asynchronous jobs: /v1/jobs."""
from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from .common import ErrorInfo, Strict, optional

#: job kind -> the operation it runs (its request is that endpoint's body)
JOB_KINDS = {"plan": "plan", "batch": "plan_batch", "costs": "cost_matrix",
             "fleet_plan": "fleet_plan", "fleet_assign": "fleet_assign"}

class JobRequest(Strict):
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{
        "kind": "batch", "request": {"map_id": "paper-maze-60", "algorithm": "astar",
                                     "queries": [{"start": {"x": 1, "y": 1},
                                                  "goal": {"x": 57, "y": 57}}]}}]})
    kind: Literal[tuple(JOB_KINDS)]
    request: dict[str, Any] = Field(..., description="the body the endpoint takes "
                                    "(POST /v1/plan, /v1/plan/batch, /v1/costs, "
                                    "/v1/fleet/plan, /v1/fleet/assign)")


class JobProgress(BaseModel):
    done: int
    total: int


class JobInfo(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [{
        "job_id": "j1-3f2a9c81d0e4", "kind": "batch", "status": "running",
        "progress": {"done": 120, "total": 1000}, "created_at": 1765600000.0,
        "started_at": 1765600000.1}]})
    job_id: str
    kind: str
    status: Literal["queued", "running", "done", "failed", "cancelled"]
    progress: JobProgress
    created_at: float = Field(..., description="Unix time, seconds")
    started_at: float | None = optional()
    finished_at: float | None = optional()
    result: dict[str, Any] | None = optional("the endpoint's answer (status done)")
    error: ErrorInfo | None = optional("why it failed (status failed)")
