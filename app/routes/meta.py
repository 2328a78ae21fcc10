"""The catalogue, health, readiness, metrics and the page."""
from __future__ import annotations

from pathlib import Path

from fastapi import APIRouter, Request
from fastapi.responses import FileResponse, JSONResponse, Response

from planner_core import ALGORITHMS
from planner_core.algorithms import PAPER_ALGORITHMS
from planner_core.options import HEURISTICS, OPTION_NAMES
from planner_core.smoothing import SMOOTHING

from ..deps import state

router = APIRouter(tags=["service"])
STATIC = Path(__file__).resolve().parents[2] / "static"


@router.get("/v1/algorithms", summary="The algorithm catalogue")
async def algorithms():
    """Every algorithm with what it promises (optimal, any-angle, proven bound), its
    reference and preset options, plus the option vocabulary."""
    return {"algorithms": [a.as_dict() for a in ALGORITHMS.values()],
            "paper_algorithms": list(PAPER_ALGORITHMS),
            "options": {"names": list(OPTION_NAMES), "heuristics": list(HEURISTICS),
                        "smoothing": list(SMOOTHING), "connectivity": [4, 8]}}


@router.get("/healthz", summary="Liveness")
async def healthz():
    return {"status": "ok"}


@router.get("/readyz", summary="Readiness: kernels compiled and warmed")
async def readyz(request: Request):
    svc = state(request)
    if not svc.ready.is_set():
        return JSONResponse({"status": "warming"}, status_code=503,
                            headers={"Retry-After": "1"})
    return {"status": "ready"}


@router.get("/metrics", summary="Prometheus metrics")
async def metrics(request: Request):
    m = state(request).metrics
    m.in_flight.set(state(request).pool.admitted)
    return Response(m.export(), media_type=m.content_type)


@router.get("/", include_in_schema=False)
async def page():
    return FileResponse(STATIC / "index.html")
