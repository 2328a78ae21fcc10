"""``create_app``: builds the FastAPI app from settings."""
from __future__ import annotations

import logging
import threading
from contextlib import asynccontextmanager
from dataclasses import dataclass

from fastapi import FastAPI
from fastapi_offline import FastAPIOffline
from fastapi.middleware.cors import CORSMiddleware
from fastapi.openapi.utils import get_openapi
from fastapi.staticfiles import StaticFiles
from PIL import Image

from . import errors
from .jobs import Jobs
from .map_store import MapStore
from .metrics import ServiceMetrics
from .middleware import BodyLimit, PagePolicy, RequestMetrics
from .planner_pool import PlannerPool
from .routes import maps, meta, plan
from .routes.meta import STATIC
from .schemas import BatchRequest, CompareRequest, CostRequest, MapUpload, PlanRequest
from .settings import Settings
from .warmup import warm_up

log = logging.getLogger("planner")


@dataclass
class Service:
    """What the routes share (``app.state.svc``)."""
    settings: Settings
    store: MapStore
    pool: PlannerPool
    metrics: ServiceMetrics
    jobs: Jobs
    ready: threading.Event


REQUEST_MODELS = (PlanRequest, CompareRequest, BatchRequest, CostRequest, MapUpload)


def install_openapi(app: FastAPI) -> None:
    """The routes read their bodies themselves (JSON or multipart), so FastAPI does not see
    the request models: add their schemas to the spec's components."""
    def openapi():
        if app.openapi_schema is None:
            spec = get_openapi(title=app.title, version=app.version,
                               description=app.description, routes=app.routes)
            comps = spec.setdefault("components", {}).setdefault("schemas", {})
            for model in REQUEST_MODELS:
                schema = model.model_json_schema(ref_template="#/components/schemas/{model}")
                comps.update(schema.pop("$defs", {}))
                comps[model.__name__] = schema
            app.openapi_schema = spec
        return app.openapi_schema
    app.openapi = openapi


def create_app(settings: Settings | None = None) -> FastAPI:
    settings = settings or Settings()
    # Pillow's decompression-bomb guard at the service's map limit (errors, not warnings)
    Image.MAX_IMAGE_PIXELS = settings.max_cells
    store = MapStore(settings.data_dir, [settings.maps_dir, *settings.extra_maps_dirs],
                     settings.map_cache_cells, settings.max_cells)
    metrics = ServiceMetrics()
    svc = Service(settings, store, PlannerPool(settings.planner_concurrency,
                                               settings.queue_limit),
                  metrics, Jobs(store, settings, metrics), threading.Event())

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        if settings.warm_up:
            threading.Thread(target=warm_up, args=(svc.ready,), daemon=True).start()
        else:
            svc.ready.set()
        yield

    # the docs pages (/docs, /redoc) load their scripts from this service, never a CDN:
    # warehouse networks are often air-gapped
    app = FastAPIOffline(title="Grid path-planning service", version="0.1.0", lifespan=lifespan,
                  redirect_slashes=False,
                  description="Adaptive A* (Cao et al. 2026) and the classic grid planners "
                  "for mobile robots. Errors are always {\"error\": {\"code\", \"message\", "
                  "\"details\"}}.")
    app.state.svc = svc
    errors.install(app)
    for r in (plan.router, plan.alias_router, maps.router, meta.router):
        app.include_router(r)
    install_openapi(app)
    if STATIC.is_dir():
        app.mount("/static", StaticFiles(directory=STATIC), name="static")
    if settings.cors_origins:
        app.add_middleware(CORSMiddleware, allow_origins=settings.cors_origins,
                           allow_methods=["GET", "POST", "DELETE"],
                           allow_headers=["Content-Type", "X-API-Key", "Accept"])
    app.add_middleware(BodyLimit, max_bytes=settings.max_request_bytes)
    app.add_middleware(PagePolicy)
    app.add_middleware(RequestMetrics, metrics=metrics)
    return app
