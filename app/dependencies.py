"""FastAPI dependencies the routes declare: narrow, typed handles on the app's resources
(made in its lifespan, :mod:`.services`), and the API key's declaration."""
from __future__ import annotations

from functools import partial
from typing import Annotated, Awaitable, Callable

from fastapi import Depends, Request, Security
from fastapi.responses import Response
from fastapi.security import APIKeyHeader

from .metrics import ServiceMetrics
from .scheduler import Scheduler
from .store import MapStore
from .warmup import Warmup


async def _runner(request: Request) -> Callable[..., Awaitable[Response]]:
    """The operation runner, for this request's caller (:mod:`.access`)."""
    return partial(request.app.state.svc.runner, caller=request.scope["state"].get("caller"))


async def _store(request: Request) -> MapStore:
    return request.app.state.svc.resources.store


async def _scheduler(request: Request) -> Scheduler:
    return request.app.state.svc.scheduler


async def _warmup(request: Request) -> Warmup:
    return request.app.state.svc.resources.warmup


async def _metrics(request: Request) -> ServiceMetrics:
    return request.app.state.metrics


#: serves the operation table (every route that does work): ``await run(name, request)``
RunnerDep = Annotated[Callable[..., Awaitable[Response]], Depends(_runner)]
StoreDep = Annotated[MapStore, Depends(_store)]
SchedulerDep = Annotated[Scheduler, Depends(_scheduler)]
WarmupDep = Annotated[Warmup, Depends(_warmup)]
MetricsDep = Annotated[ServiceMetrics, Depends(_metrics)]


#: the API key, as the OpenAPI document declares it on every route that needs one (the
#: check itself is the middleware's, before a body is read: :mod:`.access`)
API_KEY = APIKeyHeader(name="X-API-Key", auto_error=False, scheme_name="ApiKey",
                       description="the service's API key (PLANNER_API_KEY), when it has one")
KEYED = [Security(API_KEY)]
