"""``create_app``: builds the FastAPI app from settings."""
from __future__ import annotations

import asyncio
import logging
from contextlib import asynccontextmanager

from fastapi import FastAPI
from fastapi.middleware.cors import CORSMiddleware
from fastapi.staticfiles import StaticFiles
from fastapi_offline import FastAPIOffline
from PIL import Image

from planner_core.search.workspace import POOL

from . import errors
from .dependencies import Service
from .store import MapStore, backend_for
from .metrics import ServiceMetrics
from .middleware import ServiceMiddleware
from .planner import PlanningService
from .fleet import FleetService
from .jobs import JobStore
from .routes import costs, fleet, jobs, maps, meta, plan
from .routes.meta import STATIC
from .scheduler import Scheduler
from .settings import Settings
from .warmup import Warmup

log = logging.getLogger("planner")

DESCRIPTION = ("Adaptive A* (Cao et al. 2026) and the classic grid planners for mobile "
               "robots. Errors are always {\"error\": {\"code\", \"message\", \"details\"}}.")


def create_app(settings: Settings | None = None) -> FastAPI:
    settings = settings or Settings()
    # Pillow's decompression-bomb guard at the service's map limit (errors, not warnings)
    Image.MAX_IMAGE_PIXELS = settings.max_cells
    POOL.limit = settings.workspace_pool_bytes
    log.info("stored maps in %s", settings.data_dir.resolve() if settings.store_url is None
             else settings.store_url.split("@")[-1])
    if settings.api_key is None:
        log.warning("PLANNER_API_KEY is not set: map writes are open to every client")
    store = MapStore(settings.data_dir, [settings.maps_dir, *settings.extra_maps_dirs],
                     settings.map_cache_bytes, settings.max_cells, settings.max_stored_maps,
                     settings.max_stored_bytes,
                     backend=backend_for(settings.store_url, settings.data_dir),
                     keep_versions=settings.map_versions_kept,
                     max_age_s=settings.map_version_max_age_s)
    metrics = ServiceMetrics(store)
    planner = PlanningService(store, settings, metrics, Warmup(settings.warm_up))
    svc = Service(settings, store, Scheduler(settings.planner_concurrency, settings.queue_limit),
                  metrics, planner, planner.warmup, FleetService(planner))
    svc.jobs = JobStore(svc, settings.max_jobs, settings.job_ttl_s, settings.job_workers)
    metrics.scheduler = svc.scheduler

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        svc.warmup.start()
        watcher = asyncio.create_task(metrics.watch_loop())
        yield
        watcher.cancel()
        svc.jobs.close()
        svc.scheduler.close()
        store.close()
        POOL.clear()

    # the docs pages (/docs, /redoc) load their scripts from this service, never a CDN:
    # warehouse networks are often air-gapped
    app = FastAPIOffline(title="Grid path-planning service", version="0.2.0",
                         lifespan=lifespan, redirect_slashes=False, description=DESCRIPTION)
    app.state.svc = svc
    errors.install(app)
    for r in (plan.router, plan.alias_router, costs.router, fleet.router, jobs.router,
              maps.router, meta.router):
        app.include_router(r)
    if STATIC.is_dir():
        app.mount("/static", StaticFiles(directory=STATIC), name="static")
    if settings.cors_origins:
        app.add_middleware(CORSMiddleware, allow_origins=settings.cors_origins,
                           allow_methods=["GET", "POST", "DELETE"],
                           allow_headers=["Content-Type", "X-API-Key", "Accept"])
    app.add_middleware(ServiceMiddleware, metrics=metrics,
                       max_bytes=settings.max_request_bytes,
                       body_timeout_s=settings.body_timeout_s,
                       max_buffered=settings.max_buffered_bytes)
    return app
