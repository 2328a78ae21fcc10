"""The catalogue, health, readiness, metrics and the page."""
from __future__ import annotations

import asyncio
from pathlib import Path

from fastapi import APIRouter
from fastapi.responses import FileResponse, JSONResponse, Response

from planner_core import ALGORITHMS
from planner_core.algorithms import PAPER_ALGORITHMS
from planner_core.fleet import FLEET_ALGORITHMS
from planner_core.options import HEURISTICS, OPTION_NAMES
from planner_core.smoothing import SMOOTHING

from ..dependencies import KEYED, MetricsDep, SchedulerDep, StoreDep, WarmupDep
from ..schemas import AlgorithmsResponse, Status

router = APIRouter(tags=["service"])
STATIC = Path(__file__).resolve().parents[2] / "static"
CATALOGUE = AlgorithmsResponse(
    algorithms=[a.as_dict() for a in ALGORITHMS.values()],
    paper_algorithms=list(PAPER_ALGORITHMS),
    options={"names": list(OPTION_NAMES), "heuristics": list(HEURISTICS),
             "smoothing": list(SMOOTHING), "connectivity": [4, 8]},
    fleet_algorithms=[s.describe() for s in FLEET_ALGORITHMS.values()])


@router.get("/v1/algorithms", response_model=AlgorithmsResponse, dependencies=KEYED,
            summary="The algorithm catalogue", operation_id="list_algorithms")
async def algorithms():
    """Every algorithm with what it promises (optimal, any-angle, proven bound), its
    reference and preset options, plus the option vocabulary."""
    return CATALOGUE


@router.get("/healthz", response_model=Status, response_model_exclude_none=True,
            summary="Liveness", operation_id="healthz")
async def healthz():
    return Status(status="ok")


@router.get("/readyz", response_model=Status,
            responses={503: {"model": Status, "description": "still warming up, or the "
                             "shared map store is unreachable"}},
            summary="Readiness: kernels compiled and warmed", operation_id="readyz")
async def readyz(warmup: WarmupDep, store: StoreDep, scheduler: SchedulerDep):
    """200 once the grid kernels are compiled (the rest go on compiling in the background:
    `kernels` says which are ready) and the map store answers."""
    kernels = warmup.describe()
    if not warmup.ready.is_set():
        return JSONResponse({"status": "warming", "kernels": kernels}, status_code=503,
                            headers={"Retry-After": "1"})
    if not await scheduler.interactive.run(store.healthy):
        return JSONResponse({"status": "store_unavailable", "kernels": kernels},
                            status_code=503, headers={"Retry-After": "2"})
    return Status(status="ready", kernels=kernels)


@router.get("/metrics", response_class=Response, summary="Prometheus metrics",
            operation_id="metrics", dependencies=KEYED,
            responses={200: {"content": {"text/plain": {"schema": {"type": "string"}}},
                             "description": "Prometheus text exposition"}})
async def metrics(m: MetricsDep, scheduler: SchedulerDep):
    """Collected on a thread: a scrape reads the map store (Redis, when shared), which may
    be slow or away, and must not hold the event loop."""
    m.in_flight.set(scheduler.admitted)
    return Response(await asyncio.to_thread(m.export), media_type=m.content_type)


@router.get("/", include_in_schema=False)
async def page():
    return FileResponse(STATIC / "index.html")
