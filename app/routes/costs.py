"""POST /v1/costs: the cost matrix of task allocation."""
from __future__ import annotations

from fastapi import APIRouter

from ..bodies import BodyRoute
from ..dependencies import KEYED, RunnerDep
from ..schemas import CostRequest, CostResponse, ErrorBody

router = APIRouter(prefix="/v1", tags=["planning"], route_class=BodyRoute, dependencies=KEYED)


@router.post("/costs", response_model=CostResponse,
             responses={c: {"model": ErrorBody} for c in (404, 408, 413, 415, 422, 503)},
             summary="Cost matrix: sources x targets", operation_id="cost_matrix")
async def costs(req: CostRequest, run: RunnerDep):
    """Optimal path cost from every source to every target (one search per source,
    stopping when all targets are settled; the rows on the bulk threads), what task
    allocation needs, in one call. A source or target that is outside the map or
    occupied gets its own error and its cells are null with a reason; the request fails
    only when it is malformed (INVALID_REQUEST), too large (PAYLOAD_TOO_LARGE: sources x
    targets past the limit) or out of budget (TIMEOUT)."""
    return await run("cost_matrix", req)
