"""``create_app``: builds the FastAPI app from settings."""
from __future__ import annotations

import asyncio
import logging
from contextlib import asynccontextmanager

from fastapi import FastAPI
from fastapi.middleware.cors import CORSMiddleware
from fastapi.staticfiles import StaticFiles
from fastapi_offline import FastAPIOffline

from . import errors
from .access import Access
from .metrics import ServiceMetrics
from .middleware import ServiceMiddleware
from .routes import costs, fleet, fleets, jobs, maps, meta, plan
from .routes.meta import STATIC
from .services import Services
from .settings import Settings

log = logging.getLogger("planner")

DESCRIPTION = ("Adaptive A* (Cao et al. 2026) and the classic grid planners for mobile "
               "robots. Errors are always {\"error\": {\"code\", \"message\", \"details\"}}.")


def create_app(settings: Settings | None = None) -> FastAPI:
    """The app for ``settings``. Its resources (:class:`Services`) are made when its
    lifespan starts and closed when it ends; nothing process-wide is changed."""
    settings = settings or Settings()
    metrics = ServiceMetrics()

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        svc = app.state.svc = Services.open(settings, metrics)
        watcher = asyncio.create_task(metrics.watch_loop())
        try:
            yield
        finally:
            watcher.cancel()
            svc.close()

    # the docs pages (/docs, /redoc) load their scripts from this service, never a CDN:
    # warehouse networks are often air-gapped
    app = FastAPIOffline(title="Grid path-planning service", version="0.2.0",
                         lifespan=lifespan, redirect_slashes=False, description=DESCRIPTION)
    app.state.settings, app.state.metrics = settings, metrics
    errors.install(app)
    for r in (plan.router, plan.alias_router, costs.router, fleet.router, fleets.router,
              jobs.router, maps.router, meta.router):
        app.include_router(r)
    if STATIC.is_dir():
        app.mount("/static", StaticFiles(directory=STATIC), name="static")
    if settings.cors_origins:
        app.add_middleware(CORSMiddleware, allow_origins=settings.cors_origins,
                           allow_methods=["GET", "POST", "DELETE"],
                           allow_headers=["Content-Type", "X-API-Key", "Accept"])
    app.add_middleware(ServiceMiddleware, metrics=metrics,
                       access=Access(settings.api_key, settings.docs_open),
                       max_bytes=settings.max_request_bytes,
                       body_timeout_s=settings.body_timeout_s,
                       max_buffered=settings.max_buffered_bytes)
    return app
