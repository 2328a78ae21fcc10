"""Fleet sessions: a live fleet that a dispatcher steps (``/v1/fleets``)."""
from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, model_validator, with_config
from typing_extensions import NotRequired, TypedDict

from planner_core.errors import TooManyRobots

from .common import PointIn, Strict, optional
from .fleet import RobotId
from .vda_state import VdaState

Heading = int


class SessionRobotIn(Strict):
    """A robot's state: a ``cell`` (x column, y row) or a ``pose`` (metres and radians in
    the map frame; it gives the heading when ``heading`` is left out), and a heading (0
    east +x, 1 south +y, 2 west, 3 north; left out, a new robot heads east and a robot of a
    step keeps its last heading)."""
    id: RobotId
    cell: PointIn | None = None
    pose: PointIn | None = None
    heading: Heading | None = Field(None, ge=0, le=3)

    @model_validator(mode="after")
    def _one_place(self):
        if (self.cell is None) == (self.pose is None):
            raise ValueError("give a robot's cell or its pose, one of them")
        return self


def _robot_limit(info: ValidationInfo, n: int) -> None:
    limit = getattr((info.context or {}).get("settings"), "max_session_robots", None)
    if limit is not None and n > limit:
        raise TooManyRobots(f"{n} robots, more than the {limit} a session may hold",
                            {"robots": n, "max_robots": limit})


class FleetVda(Strict):
    """VDA 5050 orders per step: each robot's id is its ``serialNumber``, its orders
    ``{fleet}-{robot}-{k}`` (needs a map with a resolution)."""
    manufacturer: str = Field(..., min_length=1, max_length=200)
    version: Literal["2.0.0", "2.1.0"] = "2.0.0"
    mapId: str | None = Field(None, max_length=200, description="default: the session's "
                              "map_id")
    allowedDeviationXY: float | None = Field(None, ge=0, le=1e6, description="metres "
                                             "(default and least: half a cell)")


class FleetCreate(Strict):
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{
        "map_id": "warehouse-300x200", "model": "rotation", "step_ms": 1000, "window": 3,
        "robots": [{"id": "r1", "cell": {"x": 10, "y": 10}, "heading": 0},
                   {"id": "r2", "cell": {"x": 12, "y": 10}, "heading": 2}]}]})
    map_id: str = Field(..., description="a stored map (a name follows its edits; "
                        "name@3 stays on that version), or a bundled map")
    model: Literal["rotation", "omni"] = "rotation"
    robots: list[SessionRobotIn] = Field(..., min_length=1)
    assigner: Literal["nearest"] = Field("nearest", description="nearest: free robots take "
                                         "pool errands at least total true distance, "
                                         "errands that waited 100 steps first")
    step_ms: float = Field(1000.0, gt=0, le=60_000, description="the default budget of a "
                           "step, ms")
    window: int = Field(3, ge=1, le=20, description="actions per robot in a step answer: "
                        "what it does now, then the committed window")
    vda5050: FleetVda | None = Field(None, description="answer every step with each "
                                     "robot's VDA 5050 order update too")
    rollouts: int = Field(0, ge=0, le=1000, description="the planner's rollouts per step: "
                          "0, as many as half the step's budget allows; n, exactly n within "
                          "the budget (a step's answer then depends only on the session's "
                          "state, not on the machine's speed: reproducible runs)")
    follow: bool = Field(False, description="robots follow one another, safe under delays "
                         "by execution: a step stages each robot's actions, and the "
                         "dispatcher starts an action only when POST "
                         "/v1/fleets/{id}/progress says GO (false: lockstep, robots never "
                         "follow, any robot may skip its first action)")

    @model_validator(mode="after")
    def _count(self, info: ValidationInfo):
        _robot_limit(info, len(self.robots))
        ids = [r.id for r in self.robots]
        if len(set(ids)) != len(ids):
            raise ValueError("robot ids must be unique")
        return self


class FleetCounts(BaseModel):
    robots: int
    waiting: int
    assigned: int
    done: int
    failed: int


class SessionRobot(TypedDict):
    id: str
    cell: dict
    heading: int
    errand: str | None


class FleetInfo(BaseModel):
    fleet_id: str
    step: int = Field(..., description="the next step to plan (0 first)")
    map_id: str
    map_version: str = Field(..., description="the map planned on (name@3)")
    model: str
    window: int
    step_ms: float
    assigner: str
    rollouts: int = Field(..., description="rollouts per step (0: as many as the budget "
                          "allows)")
    follow: bool = Field(..., description="robots follow one another, safe by execution "
                         "(progress calls)")
    counts: FleetCounts
    robots: list[SessionRobot] | None = optional("each robot's last observed state and "
                                                 "errand")
    created_at: float
    idle_expiry_s: float = Field(..., description="the session ends after this long "
                                 "without a change")
    state_bytes: int = Field(..., description="the bytes the session's state takes in the "
                             "session store (compressed)")
    vda5050: FleetVda | None = optional("the VDA 5050 fields it answers orders with")


class FleetSummary(BaseModel):
    fleet_id: str
    map_id: str
    robots: int
    step: int = Field(..., description="the next step to plan")
    done: int = Field(..., description="errands finished")
    errands_per_minute: float = Field(..., description="errands finished a minute since "
                                      "the session began")
    created_at: float
    last_change_s: float = Field(..., description="seconds since its last step or change")


class FleetList(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [{"fleets": [{
        "fleet_id": "923725d56dee4ac8", "map_id": "bay", "robots": 40, "step": 1200,
        "done": 310, "errands_per_minute": 15.5, "created_at": 1766390400.0,
        "last_change_s": 0.4}]}]})
    fleets: list[FleetSummary]


class ErrandIn(Strict):
    id: str = Field(..., min_length=1, max_length=64)
    cells: list[PointIn] = Field(..., min_length=1, max_length=64,
                                 description="cells to visit in order (pick, then drop)")
    priority: float = Field(0.0, ge=-1e6, le=1e6, description="higher goes first")
    robot: RobotId | None = Field(None, description="the robot that must do it")


class ErrandsIn(Strict):
    errands: list[ErrandIn] = Field(..., min_length=1, max_length=10_000)


class Refused(BaseModel):
    id: str
    error: dict


class ErrandsAnswer(BaseModel):
    accepted: list[str]
    refused: list[Refused]


class ErrandOut(TypedDict):
    id: str
    status: Literal["waiting", "assigned", "done", "failed"]
    cells: list[dict]
    next: int
    priority: float
    robot: NotRequired[str | None]
    step: NotRequired[int]
    reason: NotRequired[str]


class ErrandList(BaseModel):
    errands: list[ErrandOut]


class StepIn(Strict):
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{
        "step": 0, "budget_ms": 500,
        "robots": [{"id": "r1", "cell": {"x": 10, "y": 10}, "heading": 0},
                   {"id": "r2", "cell": {"x": 12, "y": 10}, "heading": 2}]}]})
    step: int = Field(..., ge=0, description="the step being planned (0 first)")
    robots: list[SessionRobotIn] | None = Field(None, min_length=1, description="every "
                                                "robot's observed state (or states); a "
                                                "following session may leave them out (it "
                                                "plans from its executor) or give them to "
                                                "be checked against it")
    states: list[VdaState] | None = Field(None, min_length=1, description="every robot's "
                                          "VDA 5050 state message (its serialNumber its "
                                          "id), instead of robots")
    budget_ms: float | None = Field(None, gt=0, le=60_000, description="this step's budget "
                                    "(default the session's step_ms)")

    @model_validator(mode="after")
    def _count(self, info: ValidationInfo):
        if self.robots is not None and self.states is not None:
            raise ValueError("give the robots' states as robots or as VDA 5050 states, "
                             "not both")
        _robot_limit(info, len(self.robots or self.states or ()))
        return self


class After(TypedDict):
    """A following session: the robot's action numbered ``action`` may start once robot
    ``robot`` has finished ``done`` actions (it has left the cell; null: its way out is
    not staged yet, so not before a later step)."""
    action: int
    robot: str
    done: int | None


class RobotActions(TypedDict):
    id: str
    actions: list[str]
    #: a following session: the number of ``actions[0]`` (the actions the robot had
    #: finished when they were staged)
    first: NotRequired[int]
    #: a following session: what its moves wait for (the executor's rule, for a
    #: dispatcher that runs it itself between steps)
    after: NotRequired[list[After]]


@with_config(ConfigDict(extra="forbid", strict=True))
class RobotProgress(TypedDict):
    """A robot's progress: ``done``, the actions it has finished since the session
    began."""
    id: RobotId
    done: Annotated[int, Field(ge=0, le=2 ** 53)]


class ProgressIn(Strict):
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{
        "robots": [{"id": "r1", "done": 12}, {"id": "r2", "done": 9}]}]})
    robots: list[RobotProgress] = Field(default_factory=list, description="robots whose "
                                        "progress changed (those left out, and counts "
                                        "below the known one, finished nothing new)")

    @model_validator(mode="after")
    def _count(self, info: ValidationInfo):
        _robot_limit(info, len(self.robots))
        return self


class RobotGo(TypedDict):
    id: str
    go: bool
    done: int
    action: str | None


class ProgressAnswer(BaseModel):
    step: int = Field(..., description="the last step staged (-1: none yet)")
    robots: list[RobotGo] = Field(..., description="per robot: go (start, or go on with, "
                                  "the action numbered done) or stop, and that action "
                                  "(null: none staged)")


class Finished(TypedDict):
    errand: str
    robot: str
    step: int


class Assigned(TypedDict):
    errand: str
    robot: str


class Failed(TypedDict):
    errand: str
    robot: str | None
    step: int
    reason: str


class RobotOrder(TypedDict):
    robot: str
    order: dict


class StepAnswer(BaseModel):
    step: int
    robots: list[RobotActions] = Field(..., description="per robot: actions[0] now, then "
                                       "its committed window (F R C W, or east south west "
                                       "north wait in omni)")
    finished: list[Finished]
    assigned: list[Assigned]
    failed: list[Failed] = Field(default_factory=list, description="errands that became "
                                 "unreachable (a map edit), with the robot they had")
    map_version: str
    late: bool = Field(..., description="the budget ran out: every robot waits (but those "
                       "held to a released move)")
    planning_ms: float
    orders: list[RobotOrder] | None = optional(
        "a session with vda5050: each robot's VDA 5050 order update (the stitching node, "
        "the node its first action reaches released, the rest of its window as horizon)")


__all__ = ["ErrandList", "ErrandsAnswer", "ErrandsIn", "FleetCreate", "FleetInfo", "FleetList",
           "FleetSummary", "ProgressAnswer", "ProgressIn", "StepAnswer", "StepIn"]
