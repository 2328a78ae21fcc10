"""Planning: POST /v1/plan (and its upload form), /v1/compare, /v1/plan/batch and
/v1/costs."""
from __future__ import annotations

import json
from typing import Annotated, Any, Literal, Union

from pydantic import (BaseModel, ConfigDict, Field, ValidationInfo, field_validator,
                      model_validator)

from planner_core.errors import InvalidRequest

from .common import (EXAMPLE_MAP, AlgorithmId, ErrorInfo, Frame, Options, Point, PointIn,
                     Pose, SnappedPoint, Strict, UploadFields, Vda5050Request, WorldPoint,
                     _limit, _MapRef, budget_cap, form_point, needs_vda_fields, optional)


class PlanRequest(_MapRef):
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{
        "map": EXAMPLE_MAP, "start": {"x": 0, "y": 0}, "goal": {"x": 9, "y": 4},
        "algorithm": "adaptive_astar", "options": {}, "render": False}]})
    start: PointIn
    goal: PointIn
    frame: Frame = "cell"
    algorithm: AlgorithmId = "adaptive_astar"
    options: Options
    output: Literal["json", "vda5050"] = Field("json", description="vda5050: add the VDA "
                                               "5050 order (needs vda5050 and a resolution)")
    vda5050: Vda5050Request | None = None
    render: bool = Field(False, description="add overlay_png (base64) to the answer")
    include_expanded: bool = Field(False, description="add the expanded cells as a bitmask")
    compress_path: bool = Field(False, description="send only the points where the path "
                                "turns (a straight or diagonal run is its two ends): the "
                                "same path, far fewer points")

    @model_validator(mode="after")
    def _vda(self):
        needs_vda_fields(self)
        return self


class PlanForm(UploadFields):
    """``POST /v1/plan/upload``: a map file and the query as form fields."""
    start: str = Field(..., pattern=r"^\s*-?[\d.eE+-]+\s*,\s*-?[\d.eE+-]+\s*(,\s*-?[\d.eE+-]+\s*)?$",
                       examples=["0,0"], description="x,y (cells; metres with frame=map), "
                       "and an optional heading theta (rad)")
    goal: str = Field(..., pattern=r"^\s*-?[\d.eE+-]+\s*,\s*-?[\d.eE+-]+\s*(,\s*-?[\d.eE+-]+\s*)?$",
                      examples=["9,4"], description="x,y[,theta], as start")
    frame: Literal["cell", "map"] = "cell"
    algorithm: AlgorithmId = "adaptive_astar"
    options: str = Field("{}", validate_default=True, description="JSON object of options")
    render: bool = False
    include_expanded: bool = False
    compress_path: bool = False

    @field_validator("start", "goal")
    @classmethod
    def _point(cls, text: str, info: ValidationInfo) -> dict:
        """The point as an API point (``{"x", "y"[, "theta"]}``)."""
        return form_point(text, info.field_name)

    @field_validator("options")
    @classmethod
    def _options(cls, text: str, info: ValidationInfo) -> dict:
        """The options as a dict, their time budget within the service's maximum."""
        try:
            options = json.loads(text)
        except (ValueError, RecursionError):
            options = None
        if not isinstance(options, dict):
            raise InvalidRequest("form field 'options' must be a JSON object", {})
        budget_cap(info, options, "timeout_ms")
        return options


class CompareRequest(_MapRef):
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{
        "map": EXAMPLE_MAP, "start": {"x": 0, "y": 0}, "goal": {"x": 9, "y": 4},
        "algorithms": ["astar", "dijkstra", "adaptive_astar"]}]})
    start: PointIn
    goal: PointIn
    frame: Frame = "cell"
    algorithms: list[AlgorithmId] | None = Field(None, max_length=32,
                                                 description="default: the paper's rows")
    options: Options
    render: bool = False
    include_expanded: bool = Field(False, description="add each row's expanded cells")
    compress_path: bool = False


class Query(Strict):
    start: PointIn
    goal: PointIn


class BatchRequest(_MapRef):
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{
        "map": EXAMPLE_MAP, "algorithm": "astar",
        "queries": [{"start": {"x": 0, "y": 0}, "goal": {"x": 9, "y": 4}},
                    {"start": {"x": 9, "y": 0}, "goal": {"x": 0, "y": 4}}]}]})
    algorithm: AlgorithmId = "adaptive_astar"
    options: Options
    frame: Frame = "cell"
    queries: list[Query] = Field(..., min_length=1)
    compress_path: bool = False

    @model_validator(mode="after")
    def _count(self, info: ValidationInfo):
        _limit(info, "max_batch_queries", len(self.queries), "queries")
        return self


class CostRequest(_MapRef):
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{
        "map": EXAMPLE_MAP, "sources": [{"x": 0, "y": 0}, {"x": 9, "y": 0}],
        "targets": [{"x": 9, "y": 4}, {"x": 0, "y": 4}, {"x": 5, "y": 2}]}]})
    sources: list[PointIn] = Field(..., min_length=1, description="e.g. robots")
    targets: list[PointIn] = Field(..., min_length=1, description="e.g. tasks")
    frame: Frame = "cell"
    options: Options = Field(description="connectivity, corner_cutting, allow_unknown, "
                             "unknown_cost, inflation_radius, robot_radius_m, "
                             "max_expansions, timeout_ms")

    @model_validator(mode="after")
    def _count(self, info: ValidationInfo):
        _limit(info, "max_cost_pairs", len(self.sources) * len(self.targets),
               "sources x targets")
        return self


class CostResponse(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [{
        "costs": [[11.243, None]], "reasons": [[None, "target_occupied"]],
        "sources": [{"x": 0, "y": 0}], "targets": [{"x": 9, "y": 4}, {"x": 3, "y": 1}],
        "source_errors": [None], "target_errors": [None, {
            "code": "GOAL_OCCUPIED", "message": "goal (3, 1) is inside an obstacle",
            "details": {"goal": {"x": 3, "y": 1}, "index": 1, "list": "targets"}}],
        "expanded_nodes": 40, "planning_time_ms": 0.21}]})
    costs: list[list[float | None]] = Field(..., description="costs[i][j]: optimal path cost "
                                            "(cells) from sources[i] to targets[j]; null "
                                            "where reasons[i][j] says why")
    costs_m: list[list[float | None]] | None = optional(
        "the same in metres (maps with a resolution, no cost layer)")
    reasons: list[list[Literal["unreachable", "source_outside", "source_occupied",
                               "target_outside", "target_occupied"] | None]]
    sources: list[PointIn] = Field(..., description="as given")
    targets: list[PointIn]
    snapped: list[SnappedPoint] | None = optional("points given in metres and the cells "
                                                  "they snapped to")
    map_version: str | None = optional("the version of a named map used (name@3)")
    source_errors: list[ErrorInfo | None] = Field(..., description="per source: why it "
                                                  "cannot take part (null when it can)")
    target_errors: list[ErrorInfo | None]
    expanded_nodes: int
    planning_time_ms: float


class Metrics(BaseModel):
    planning_time_ms: float
    length: float = Field(..., description="final path, cells")
    length_m: float | None = Field(None, description="final path, metres (maps with resolution)")
    grid_path_length: float = Field(..., description="cell path before smoothing, cells")
    expanded_nodes: int
    waypoints: int
    turns_ge_45: int


class ExpandedMask(BaseModel):
    """Expanded cells: row-major bits (numpy packbits, most significant bit first),
    base64; bit ``y * width + x`` is cell (x, y)."""
    encoding: Literal["bitmask-base64"] = "bitmask-base64"
    width: int
    height: int
    count: int
    data: str


class PlanAnswer(BaseModel):
    """One found path (a plan, or an ``ok`` row of compare and batch)."""
    status: Literal["ok"] = "ok"
    algorithm: str
    path: list[Point] = Field(..., description="the final waypoints (with compress_path: "
                              "only where the path turns)")
    world_path: list[WorldPoint] | None = optional(
        "path in metres, ROS map frame (maps with a resolution)")
    poses: list[Pose] | None = optional(
        "the path as poses (nav_msgs/Path): metres and the heading toward the next "
        "waypoint; the last takes the goal's theta when given (maps with a resolution)")
    snapped: list[SnappedPoint] | None = optional("points given in metres and the cells "
                                                  "they snapped to")
    grid_path: list[Point] | None = optional(
        "the cell path before smoothing, present when smoothing or any-angle planning "
        "changed it")
    metrics: Metrics
    optimal: bool = Field(..., description="grid path guaranteed minimum-length")
    suboptimality_bound: float | None = Field(None, description="proven bound on grid path "
                                              "length / optimal length")
    options: dict[str, Any] = Field(..., description="the options in force")
    goal: Point | None = optional("the goal planned to, when goal_tolerance replaced a "
                                  "blocked or unreachable one")
    requested_goal: Point | None = optional()
    start: Point | None = optional("the start planned from, when start_tolerance moved a "
                                   "start that lay inside the robot clearance")
    requested_start: Point | None = optional()
    expanded: ExpandedMask | None = optional("the expanded cells (with include_expanded)")


class PlanResponse(PlanAnswer):
    model_config = ConfigDict(json_schema_extra={"examples": [{
        "status": "ok", "algorithm": "astar", "path": [{"x": 0, "y": 0}, {"x": 1, "y": 1}],
        "metrics": {"planning_time_ms": 0.05, "length": 1.414, "length_m": None,
                    "grid_path_length": 1.414, "expanded_nodes": 1, "waypoints": 2,
                    "turns_ge_45": 0},
        "optimal": True, "suboptimality_bound": 1.0, "options": {"connectivity": 8}}]})
    map_id: str | None = optional("the stored or bundled map planned on")
    map_version: str | None = optional("the version of a named map planned on (name@3)")
    overlay_png: str | None = optional("base64 PNG (with render)")
    vda5050: dict[str, Any] | None = optional("with output vda5050: {\"order\": a VDA 5050 "
                                              "order message}")


class ErrorRow(BaseModel):
    """A failed row of compare or batch: that row's error, not the request's."""
    status: Literal["error"] = "error"
    algorithm: str | None = optional()
    error: ErrorInfo


RowResult = Annotated[Union[PlanAnswer, ErrorRow], Field(discriminator="status")]


class ResultsResponse(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [{"results": [
        {"status": "ok", "algorithm": "astar", "path": [{"x": 0, "y": 0}, {"x": 1, "y": 1}],
         "metrics": {"planning_time_ms": 0.05, "length": 1.414, "length_m": None,
                     "grid_path_length": 1.414, "expanded_nodes": 1, "waypoints": 2,
                     "turns_ge_45": 0},
         "optimal": True, "suboptimality_bound": 1.0, "options": {"connectivity": 8}},
        {"status": "error", "algorithm": "nope", "error": {
            "code": "INVALID_PLANNER", "message": "unknown algorithm 'nope'",
            "details": {"algorithm": "nope"}}}]}]})
    results: list[RowResult]
    overlay_png: str | None = optional("base64 PNG of the rows side by side (with render)")
    map_version: str | None = optional("the version of a named map used (name@3)")
