"""Fleets: /v1/fleet/plan, /v1/fleet/assign and /v1/fleet/order-update; the shapes and the
service's limits, with the library checking the meaning."""
from __future__ import annotations

from typing import Annotated, Any, ClassVar, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, model_validator
from typing_extensions import NotRequired, TypedDict

from planner_core.fleet import FLEET_ALGORITHMS, FLEET_OPTIONS_SCHEMA

from planner_core.errors import InvalidRequest, TooManyRobots

from .common import (EXAMPLE_MAP, ErrorInfo, Frame, PointIn, SnappedPoint, Strict,
                     Vda5050Request, _limit, _MapRef, needs_vda_fields, optional)

RobotId = Annotated[str, Field(min_length=1, max_length=64, description="the robot's name")]
FleetOptions = Annotated[dict[str, Any], Field(default_factory=dict,
                                               json_schema_extra=FLEET_OPTIONS_SCHEMA)]
FleetAlgorithmId = Annotated[str, Field(description="a fleet solver of GET /v1/algorithms "
                                        "(fleet_algorithms)", examples=list(FLEET_ALGORITHMS))]


class FleetRobotIn(Strict):
    id: RobotId
    start: PointIn
    goal: PointIn
    heading: int | None = Field(None, ge=0, le=3, description="the start heading in the "
                                "rotation model (options.model): 0 east (+x), 1 south (+y), "
                                "2 west, 3 north; default 0")


class FleetPlanRequest(_MapRef):
    budget_option: ClassVar[str] = "time_limit_ms"
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{
        "map": EXAMPLE_MAP, "algorithm": "lacam", "options": {"time_limit_ms": 200},
        "robots": [{"id": "r1", "start": {"x": 0, "y": 0}, "goal": {"x": 9, "y": 0}},
                   {"id": "r2", "start": {"x": 9, "y": 0}, "goal": {"x": 0, "y": 0}}]}]})
    robots: list[FleetRobotIn] = Field(..., min_length=1)
    frame: Frame = "cell"
    algorithm: FleetAlgorithmId = "lacam"
    options: FleetOptions
    include_paths: bool = Field(True, description="false: waypoints and dependencies "
                                "only (far smaller answers for large fleets)")
    output: Literal["json", "vda5050"] = Field("json", description="vda5050: add one VDA "
                                               "5050 order per robot")
    vda5050: Vda5050Request | None = None

    @model_validator(mode="after")
    def _vda(self):
        needs_vda_fields(self)
        return self


class TimedPoint(TypedDict):
    """A fleet-grid cell at step ``t`` (and, in a path of the rotation model, the robot's
    heading: 0 east, 1 south, 2 west, 3 north)."""
    x: int
    y: int
    t: int
    heading: NotRequired[int]


class TimedWorldPoint(TypedDict):
    """Metres (ROS map frame) at step ``t``."""
    x: float
    y: float
    t: int


class TimedPose(TypedDict):
    """A waypoint's pose (metres, heading toward the next waypoint, radians) and step."""
    x: float
    y: float
    theta: float
    t: int


class Dependency(TypedDict):
    """Robot ``robot`` must have reached its waypoint ``waypoint``."""
    robot: str
    waypoint: int


class FleetRobotPlan(BaseModel):
    id: str
    arrival: int = Field(..., description="the step it reaches its goal for good")
    path: list[TimedPoint] | None = optional("one cell per step from t = 0 to arrival, "
                                             "waits included (with include_paths)")
    world_path: list[TimedWorldPoint] | None = optional("the path in metres (maps with a "
                                                        "resolution, with include_paths)")
    waypoints: list[TimedPoint] = Field(..., description="the start, then the end of each "
                                        "straight run (waits and runs merged); t: planned "
                                        "step")
    world_waypoints: list[TimedWorldPoint] | None = optional("waypoints in metres")
    poses: list[TimedPose] | None = optional("waypoints as poses (maps with a resolution); "
                                             "the last takes the goal's theta when given")
    depends_on: list[list[Dependency]] = Field(..., description="per waypoint: what must "
                                               "be reached before heading to it (Action "
                                               "Dependency Graph)")


class FleetMetricsOut(BaseModel):
    sum_of_costs: int = Field(..., description="sum of arrival steps")
    sum_of_loss: int = Field(..., description="steps not spent resting on the goal")
    makespan: int
    lower_bound: int = Field(..., description="sum of each robot's own shortest distance")
    planning_time_ms: float
    first_solution_ms: float
    optimal: bool = Field(..., description="proven optimal in sum of costs")
    suboptimality_bound: float = Field(..., description="sum_of_costs / lower_bound: at most "
                                       "this many times the optimum")


class FleetGridInfo(BaseModel):
    """The grid the answer's cells are on: the map's own, or robot-sized cells."""
    width: int
    height: int
    cells_per_side: int = Field(..., description="map cells per side of a fleet cell")
    cell_size_m: float | None = None


class FleetPlanResponse(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [{
        "status": "ok", "algorithm": "lacam",
        "robots": [{"id": "r1", "arrival": 2, "path": [{"x": 0, "y": 0, "t": 0},
                                                        {"x": 1, "y": 0, "t": 1},
                                                        {"x": 2, "y": 0, "t": 2}],
                    "waypoints": [{"x": 0, "y": 0, "t": 0}, {"x": 2, "y": 0, "t": 2}],
                    "depends_on": [[], [{"robot": "r2", "waypoint": 1}]]}],
        "metrics": {"sum_of_costs": 4, "sum_of_loss": 4, "makespan": 2, "lower_bound": 4,
                    "planning_time_ms": 1.2, "first_solution_ms": 0.4, "optimal": True,
                    "suboptimality_bound": 1.0},
        "grid": {"width": 10, "height": 5, "cells_per_side": 1, "cell_size_m": None},
        "options": {"time_limit_ms": 200}, "stats": {}}]})
    status: Literal["ok"] = "ok"
    algorithm: str
    robots: list[FleetRobotPlan]
    metrics: FleetMetricsOut
    grid: FleetGridInfo
    options: dict[str, Any]
    stats: dict[str, int] = Field(..., description="solver counters (nodes, refinement "
                                  "iterations)")
    map_id: str | None = optional()
    map_version: str | None = optional("the version of a named map planned on (name@3)")
    snapped: list[SnappedPoint] | None = optional("points given in metres and the cells "
                                                  "they snapped to")
    vda5050: dict[str, Any] | None = optional(
        "with output vda5050: {\"orders\": [{\"robot\", \"order\", \"hold\"}]}: one order "
        "per robot; nodes after the first that waits on another robot are the horizon, "
        "and hold says which robots' node sequence ids release them")


class AssignRobotIn(Strict):
    id: RobotId
    start: PointIn


class TaskIn(Strict):
    id: Annotated[str, Field(min_length=1, max_length=64)]
    goal: PointIn


class FleetAssignRequest(_MapRef):
    budget_option: ClassVar[str] = "time_limit_ms"
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{
        "map": EXAMPLE_MAP, "plan": False,
        "robots": [{"id": "r1", "start": {"x": 0, "y": 0}},
                   {"id": "r2", "start": {"x": 9, "y": 0}}],
        "tasks": [{"id": "pick-7", "goal": {"x": 8, "y": 4}},
                  {"id": "pick-9", "goal": {"x": 1, "y": 4}}]}]})
    robots: list[AssignRobotIn] = Field(..., min_length=1)
    tasks: list[TaskIn] = Field(..., min_length=1)
    frame: Frame = "cell"
    options: FleetOptions = Field(description="fleet options; robot_radius_m and "
                                  "allow_unknown shape the costs too, time_limit_ms bounds "
                                  "the costs and the planning together")
    plan: bool = Field(False, description="plan the fleet to the assigned tasks right away "
                       "(robots left without a task stay where they are)")
    algorithm: FleetAlgorithmId = "lacam"
    include_paths: bool = True

    @model_validator(mode="after")
    def _count(self, info: ValidationInfo):
        _limit(info, "max_cost_pairs", len(self.robots) * len(self.tasks),
               "robots x tasks")
        limit = getattr((info.context or {}).get("settings"), "max_fleet_robots", None)
        if limit is not None and len(self.robots) > limit:
            raise TooManyRobots(f"{len(self.robots)} robots, more than the {limit} allowed",
                                {"robots": len(self.robots), "max_robots": limit})
        _unique([r.id for r in self.robots], "robots")
        _unique([t.id for t in self.tasks], "tasks")
        return self


def _unique(ids: list[str], what: str) -> None:
    seen: set[str] = set()
    for i in ids:
        if i in seen:
            raise InvalidRequest(f"two {what} have the id {i!r}", {what[:-1]: i})
        seen.add(i)


class AssignmentOut(BaseModel):
    robot: str
    task: str
    cost: float = Field(..., description="path cost, cells (4 neighbours)")
    cost_m: float | None = optional("the same in metres (maps with a resolution)")


class FleetAssignResponse(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [{
        "assignments": [{"robot": "r1", "task": "pick-9", "cost": 5.0},
                        {"robot": "r2", "task": "pick-7", "cost": 5.0}],
        "total_cost": 10.0, "unassigned_robots": [], "unassigned_tasks": [],
        "costs": [[12.0, 5.0], [5.0, 12.0]], "robot_errors": [None, None],
        "task_errors": [None, None]}]})
    assignments: list[AssignmentOut]
    total_cost: float
    total_cost_m: float | None = optional()
    unassigned_robots: list[str] = Field(..., description="robots left without a task")
    unassigned_tasks: list[str] = Field(..., description="tasks left without a robot")
    costs: list[list[float | None]] = Field(..., description="costs[i][j]: robot i to task j "
                                            "(null: no path)")
    robot_errors: list[ErrorInfo | None] = Field(..., description="per robot: why it cannot "
                                                 "take a task (null when it can)")
    snapped: list[SnappedPoint] | None = optional("points given in metres and the cells "
                                                  "they snapped to")
    task_errors: list[ErrorInfo | None]
    plan: FleetPlanResponse | None = optional("the fleet's plan (with plan: true)")


class HoldRelease(Strict):
    serialNumber: RobotId
    nodeSequenceId: int = Field(..., ge=0, le=2 ** 31)


class Hold(Strict):
    """A horizon node and the other robots' nodes that must be reached before it is
    released (a fleet answer's ``vda5050.orders[].hold``)."""
    nodeSequenceId: int = Field(..., ge=0, le=2 ** 31)
    until: list[HoldRelease] = Field(..., max_length=10_000)


#: VDA 5050 ids and counters as orders carry them
_ID = Field(..., min_length=1, max_length=200)
_COUNTER = Field(..., ge=0, le=2 ** 32 - 1)
_PRIOR = ConfigDict(extra="allow", strict=True)


class PriorNode(BaseModel):
    model_config = _PRIOR
    nodeId: str = _ID
    sequenceId: int = Field(..., ge=0, le=2 ** 31)
    released: bool


class PriorEdge(BaseModel):
    model_config = _PRIOR
    edgeId: str = _ID
    sequenceId: int = Field(..., ge=1, le=2 ** 31)
    released: bool
    startNodeId: str = _ID
    endNodeId: str = _ID


class PriorOrder(BaseModel):
    """A VDA 5050 order as a fleet answer (or an earlier order update) gave it: its
    fields as the standard types them (no string for a number, no number for a flag), its
    nodes at consecutive even sequence ids and its edges at odd ones between them; fields
    it does not name are kept as they are."""
    model_config = _PRIOR
    headerId: int = _COUNTER
    manufacturer: str = _ID
    serialNumber: str = _ID
    orderId: str = _ID
    orderUpdateId: int = _COUNTER
    nodes: list[PriorNode] = Field(..., min_length=1, max_length=100_000)
    edges: list[PriorEdge] = Field(..., max_length=100_000)

    @model_validator(mode="after")
    def _route(self):
        seq = [n.sequenceId for n in self.nodes]
        if seq[0] % 2 or any(b - a != 2 for a, b in zip(seq, seq[1:])):
            raise ValueError("the nodes' sequenceIds must be even and consecutive (0, 2, "
                             "4, ...), as the fleet answer gave them")
        if any(e.sequenceId % 2 == 0 or not seq[0] < e.sequenceId < seq[-1]
               for e in self.edges):
            raise ValueError("the edges' sequenceIds must be odd, between the nodes'")
        return self


class OrderUpdateRequest(Strict):
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{
        "order": {"headerId": 0, "timestamp": "2026-12-17T10:00:00.000Z", "version": "2.0.0",
                  "manufacturer": "acme", "serialNumber": "left", "orderId": "w-9-left",
                  "orderUpdateId": 0, "nodes": [
                      {"nodeId": "n0", "sequenceId": 0, "released": True, "actions": []},
                      {"nodeId": "n1", "sequenceId": 2, "released": False, "actions": []}],
                  "edges": [{"edgeId": "e0", "sequenceId": 1, "released": False,
                             "startNodeId": "n0", "endNodeId": "n1", "actions": []}]},
        "hold": [{"nodeSequenceId": 2, "until": [{"serialNumber": "right",
                                                   "nodeSequenceId": 6}]}],
        "progress": {"right": 6}}]})
    order: PriorOrder = Field(..., description="the order (or order update) last sent to "
                              "the robot, as the fleet answer gave it")
    hold: list[Hold] = Field(..., max_length=100_000, description="the robot's hold list "
                             "from the same fleet answer")
    progress: dict[str, Annotated[int, Field(ge=-1, le=2 ** 31)]] = Field(
        ..., max_length=100_000, description="each robot's lastNodeSequenceId (its VDA "
        "5050 state); a robot not named has reached nothing")


class OrderUpdateResponse(BaseModel):
    order: dict[str, Any] | None = Field(..., description="the order update to send (same "
                                         "orderId, orderUpdateId + 1, the previous base's "
                                         "last node first), or null when nothing more may "
                                         "be released yet")
    released_through: int = Field(..., description="sequence id of the last released node")
    waiting_for: list[HoldRelease] = Field(..., description="what the next node waits for "
                                           "(empty once the whole route is released)")
