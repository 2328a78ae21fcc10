"""FastAPI dependencies the routes declare: narrow, typed handles on the app's resources
(made in its lifespan, :mod:`.services`), and write access."""
from __future__ import annotations

import hmac
from typing import Annotated

from fastapi import Depends, Header, Request

from .errors import Unauthorized
from .metrics import ServiceMetrics
from .operations.runner import Runner
from .scheduler import Scheduler
from .settings import Settings
from .store import MapStore
from .warmup import Warmup


async def _settings(request: Request) -> Settings:
    return request.app.state.settings


async def _runner(request: Request) -> Runner:
    return request.app.state.svc.runner


async def _store(request: Request) -> MapStore:
    return request.app.state.svc.store


async def _scheduler(request: Request) -> Scheduler:
    return request.app.state.svc.scheduler


async def _warmup(request: Request) -> Warmup:
    return request.app.state.svc.warmup


async def _metrics(request: Request) -> ServiceMetrics:
    return request.app.state.metrics


SettingsDep = Annotated[Settings, Depends(_settings)]
#: serves the operation table (every route that does work)
RunnerDep = Annotated[Runner, Depends(_runner)]
StoreDep = Annotated[MapStore, Depends(_store)]
SchedulerDep = Annotated[Scheduler, Depends(_scheduler)]
WarmupDep = Annotated[Warmup, Depends(_warmup)]
MetricsDep = Annotated[ServiceMetrics, Depends(_metrics)]


async def require_key(settings: SettingsDep,
                      x_api_key: Annotated[str | None, Header(description="the service's API "
                                                              "key, when it has one")] = None
                      ) -> None:
    """Write endpoints: the X-API-Key header must match the configured key, if one is set
    (compared in constant time)."""
    key = settings.api_key
    if key is None:
        return
    if not hmac.compare_digest((x_api_key or "").encode(), key.encode()):
        raise Unauthorized("missing or wrong X-API-Key", {})


WriteAccess = Depends(require_key)
