"""FastAPI dependencies the routes declare: the service, write access."""
from __future__ import annotations

import hmac
from dataclasses import dataclass
from typing import Annotated

from fastapi import Depends, Header, Request

from .errors import Unauthorized
from .store import MapStore
from .metrics import ServiceMetrics
from .fleet import FleetService
from .jobs import JobStore
from .planner import PlanningService
from .scheduler import Scheduler
from .settings import Settings
from .warmup import Warmup


@dataclass
class Service:
    """What the routes share (``app.state.svc``)."""
    settings: Settings
    store: MapStore
    scheduler: Scheduler
    metrics: ServiceMetrics
    planner: PlanningService
    warmup: Warmup
    fleet: FleetService
    jobs: JobStore | None = None


async def get_service(request: Request) -> Service:
    return request.app.state.svc


ServiceDep = Annotated[Service, Depends(get_service)]


async def require_key(svc: ServiceDep,
                x_api_key: Annotated[str | None, Header(description="the service's API key, "
                                                        "when it has one")] = None) -> None:
    """Write endpoints: the X-API-Key header must match the configured key, if one is set
    (compared in constant time)."""
    key = svc.settings.api_key
    if key is None:
        return
    if not hmac.compare_digest((x_api_key or "").encode(), key.encode()):
        raise Unauthorized("missing or wrong X-API-Key", {})


WriteAccess = Depends(require_key)
