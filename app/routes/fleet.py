"""Fleets: POST /v1/fleet/plan (conflict-free paths for many robots) and
/v1/fleet/assign (task allocation, optionally planned right away)."""
from __future__ import annotations

from fastapi import APIRouter

from ..bodies import BodyRoute
from ..dependencies import KEYED, RunnerDep
from ..schemas import (ErrorBody, FleetAssignRequest, FleetAssignResponse, FleetPlanRequest,
                       FleetPlanResponse, OrderUpdateRequest, OrderUpdateResponse)

router = APIRouter(prefix="/v1/fleet", tags=["fleet"], route_class=BodyRoute, dependencies=KEYED)

ERRORS = {c: {"model": ErrorBody} for c in (401, 404, 408, 413, 415, 422, 503)}
FLEET_ERRORS = ("Errors (422 unless noted): ROBOTS_SHARE_CELL (two robots start or end on "
                "one cell; details name both), START_OUTSIDE_MAP, GOAL_OUTSIDE_MAP, "
                "START_OCCUPIED, GOAL_OCCUPIED (details name the robot), NO_VALID_PATH (a "
                "goal is unreachable, naming the robot, or no conflict-free plan exists), "
                "TIMEOUT (time_limit_ms spent), FLEET_UNSOLVED (an incomplete solver gave "
                "up), INVALID_PLANNER, INVALID_MAP, INVALID_REQUEST, ANSWER_TOO_LARGE; "
                "TOO_MANY_ROBOTS, MAP_TOO_LARGE, PAYLOAD_TOO_LARGE (413); UNKNOWN_MAP (404); "
                "OVERLOADED (503).")


@router.post("/plan", response_model=FleetPlanResponse, responses=ERRORS,
             summary="Conflict-free paths for a fleet", operation_id="fleet_plan",
             description="Every robot's timed path (4 neighbours, one step or a wait per "
                         "time step; no shared cell, no swap, no rotating cycle; an arrived "
                         "robot stays on its goal), its waypoints and the Action Dependency "
                         "Graph that keeps robots that run late or early apart. "
                         + FLEET_ERRORS)
async def fleet_plan(req: FleetPlanRequest, run: RunnerDep):
    return await run("fleet_plan", req)


@router.post("/assign", response_model=FleetAssignResponse, responses=ERRORS,
             summary="Assign tasks to robots at least total cost",
             operation_id="fleet_assign",
             description="The assignment of tasks to robots with the least total path cost "
                         "(the cost matrix's searches, 4 neighbours; scipy's "
                         "linear_sum_assignment). Pairs with no path are never assigned; "
                         "robots or tasks left over are named. With `plan: true` the fleet "
                         "is planned to its tasks right away. " + FLEET_ERRORS)
async def fleet_assign(req: FleetAssignRequest, run: RunnerDep):
    return await run("fleet_assign", req)


@router.post("/order-update", response_model=OrderUpdateResponse, responses=ERRORS,
             summary="Release the next part of a robot's VDA 5050 order",
             operation_id="fleet_order_update",
             description="Given the order last sent to a robot, its `hold` list from the "
                         "fleet answer and every robot's progress (`lastNodeSequenceId` of "
                         "their VDA 5050 states), the order update that extends its base "
                         "over every horizon node whose holds are met: the same `orderId`, "
                         "`orderUpdateId` + 1, a new `headerId`, the previous base's last "
                         "node first (VDA 5050's stitching). `order` is null while the next "
                         "node still waits; `waiting_for` says for whom.")
async def fleet_order_update(req: OrderUpdateRequest, run: RunnerDep):
    return await run("fleet_order_update", req)
