"""Request and response models of the REST API. They are the OpenAPI document (/docs,
/openapi.json): the routes parse requests with them and return them.

Map contents are checked again, semantically, by ``planner_core.formats.json_maps`` and
options by ``planner_core.options``: the models give the shapes, the library the meaning.
Count limits (queries per batch, sources × targets) come from the service's settings, passed
as validation context (``{"settings": Settings}``).
"""
from __future__ import annotations

import enum
from typing import Annotated, Any, Literal, Union

from fastapi import UploadFile
from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, model_validator, with_config
from typing_extensions import NotRequired, TypedDict

from planner_core import ALGORITHMS
from planner_core.formats.image import DEFAULT_COST_SCALE, FREE_THRESH, MODES, OCCUPIED_THRESH
from planner_core.options import OPTIONS_SCHEMA

from .errors import STATUS, PayloadTooLarge

#: every error code of the service (the ``code`` of an error body)
ErrorCode = enum.Enum("ErrorCode", {c: c for c in STATUS}, type=str)


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


# Points are typed dicts: the same schema as a model, validated and serialised in
# pydantic's core without a Python object per point (a long path has many)
@with_config(ConfigDict(extra="forbid"))
class Point(TypedDict):
    """A cell: ``x`` column from the left, ``y`` row from the top, 0-based."""
    x: int
    y: int


class WorldPoint(TypedDict):
    """A world position in metres (ROS map frame: y up)."""
    x: float
    y: float


@with_config(ConfigDict(extra="forbid"))
class PointIn(TypedDict):
    """A request's point: a cell (whole numbers: ``x`` column, ``y`` row from the top) in
    frame ``cell``, metres (ROS map frame, y up) in frame ``map``. ``theta``: the heading
    wanted at a goal (radians, map frame), carried to the last pose."""
    x: float
    y: float
    theta: NotRequired[float]


class Pose(TypedDict):
    """A pose in the map frame: metres and a heading (radians, counter-clockwise from x)."""
    x: float
    y: float
    theta: float


class SnappedPoint(BaseModel):
    """A point given in metres and the cell it snapped to."""
    point: str = Field(..., description="start, goal, sources[3], robots[r1].goal, ...")
    requested: WorldPoint
    cell: Point
    distance_m: float = Field(..., description="from the requested point to the cell's centre")


Frame = Annotated[Literal["cell", "map"], Field(description="cell: points are cells; "
                                                 "map: metres in the map frame (the map "
                                                 "needs a resolution)")]


class Vda5050Parameter(Strict):
    key: str = Field(..., min_length=1, max_length=200)
    value: str | float | bool | list | dict


class Vda5050Action(Strict):
    """A VDA 5050 action to perform at a node (``actionId`` made when missing)."""
    actionType: str = Field(..., min_length=1, max_length=200, examples=["pick"])
    actionId: str | None = Field(None, min_length=1, max_length=200)
    actionDescription: str | None = Field(None, max_length=1000)
    blockingType: Literal["NONE", "SOFT", "HARD"] = "HARD"
    actionParameters: list[Vda5050Parameter] | None = Field(None, max_length=50)


class Vda5050Request(Strict):
    """Header fields of the VDA 5050 order(s) to return, and the actions at the ends.
    ``headerId`` counts up per robot and topic in the map store (every replica shares it)."""
    manufacturer: str = Field(..., min_length=1, max_length=200)
    serialNumber: str | None = Field(None, min_length=1, max_length=200,
                                     description="the AGV's (plan; a fleet uses each "
                                                 "robot's id)")
    orderId: str = Field(..., min_length=1, max_length=200)
    orderUpdateId: int = Field(0, ge=0)
    mapId: str | None = Field(None, max_length=200, description="default: the map's id")
    version: Literal["2.0.0", "2.1.0"] = "2.0.0"
    allowedDeviationXY: float | None = Field(
        None, ge=0, le=1e6, description="metres (default: half a cell); never less than "
        "how far a point snapped, nor half a robot-sized cell")
    startActions: list[Vda5050Action] = Field(default_factory=list, max_length=20,
                                              description="actions at the first node")
    goalActions: list[Vda5050Action] = Field(default_factory=list, max_length=20,
                                             description="actions at the last node (a "
                                             "drop, a charge)")


class Origin(Strict):
    """World pose of the lower-left corner of the map: metres, and ``yaw`` (radians)."""
    x: float
    y: float
    yaw: float = 0.0


class _MapBase(Strict):
    resolution: float | None = Field(None, gt=0, description="metres per cell")
    origin: Origin | None = None


class RowsMap(_MapBase):
    format: Literal["rows"]
    rows: list[str] = Field(..., description="MovingAI characters: . G S free, @ O T W blocked")


class CellsMap(_MapBase):
    format: Literal["cells"]
    cells: list[list[int]] = Field(..., description="0 free, 1 blocked; cells[y][x]")
    costs: list[list[float]] | None = Field(None, description="step multipliers >= 1, "
                                            "same shape as cells (a cost layer)")


class OccupancyGridMap(_MapBase):
    format: Literal["occupancy_grid"]
    width: int
    height: int
    data: list[int] = Field(..., description="nav_msgs/OccupancyGrid: row-major from the "
                            "bottom row, 0..100, -1 unknown")
    occupied_thresh: float = Field(OCCUPIED_THRESH, ge=0, le=1)
    cost_scale: float = Field(DEFAULT_COST_SCALE, ge=0, le=1000, description="values 1..99 "
                              "below the occupied threshold cost 1 + cost_scale * value / 100")


class PngMap(_MapBase):
    format: Literal["png_base64"]
    data: str = Field(..., description="base64 PNG or PGM")
    negate: bool = False
    occupied_thresh: float = Field(OCCUPIED_THRESH, ge=0, le=1)
    free_thresh: float = Field(FREE_THRESH, ge=0, le=1)
    mode: Literal[MODES] = Field("trinary", description="map_server mode; scale turns grey "
                                 "levels into a cost layer, raw reads them as occupancy")
    cost_scale: float = Field(DEFAULT_COST_SCALE, ge=0, le=1000)


class MovingAIMap(_MapBase):
    format: Literal["movingai"]
    text: str


MapInput = Annotated[Union[RowsMap, CellsMap, OccupancyGridMap, PngMap, MovingAIMap],
                     Field(discriminator="format")]

EXAMPLE_MAP = {"format": "rows", "rows": ["..........", "...@@@....", "...@......",
                                          "...@..@@..", "......@..."]}
Options = Annotated[dict[str, Any], Field(default_factory=dict,
                                          json_schema_extra=OPTIONS_SCHEMA)]
AlgorithmId = Annotated[str, Field(description="an algorithm id of GET /v1/algorithms",
                                   examples=list(ALGORITHMS))]


def _absent(v: Any) -> bool:
    return v is None


def optional(description: str | None = None, **kw) -> Any:
    """A field left out of the answer when it has no value (rather than sent as null)."""
    return Field(None, description=description, exclude_if=_absent, **kw)


def _limit(info: ValidationInfo, name: str, count: int, what: str) -> None:
    """PAYLOAD_TOO_LARGE when ``count`` passes the setting ``name`` (with settings in the
    validation context)."""
    settings = (info.context or {}).get("settings")
    limit = getattr(settings, name, None)
    if limit is not None and count > limit:
        raise PayloadTooLarge(f"{count} {what} in one request; at most {limit}",
                              {"count": count, "max": limit, "setting": name})


class _MapRef(Strict):
    map: MapInput | None = Field(None, description="an inline map (give this or map_id)")
    map_id: str | None = Field(None, max_length=200,
                               description="a stored or bundled map (GET /v1/maps)")

    @model_validator(mode="after")
    def _one_map(self):
        if (self.map is None) == (self.map_id is None):
            raise ValueError("give exactly one of 'map' and 'map_id'")
        return self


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


class _UploadFields(Strict):
    """A map file, optionally with its ROS map YAML, and the frame and image options as
    form fields (which override the YAML's)."""
    map: UploadFile = Field(..., description="PNG, PGM or MovingAI .map")
    map_yaml: UploadFile | None = Field(None, description="its ROS map YAML (resolution, "
                                        "origin with yaw, negate, thresholds, mode); its "
                                        "'image' entry is ignored: the image is 'map'")
    resolution: float | None = Field(None, gt=0, description="m/cell")
    origin: str | None = Field(None, pattern=r"^\s*-?[\d.eE+-]+\s*,\s*-?[\d.eE+-]+\s*"
                               r"(,\s*-?[\d.eE+-]+\s*)?$", examples=["-15.1,-25,0"],
                               description="x,y[,yaw]: world pose (m, rad) of the map's "
                                           "lower-left corner")
    negate: bool | None = Field(None, description="map_server negate (default false)")
    occupied_thresh: float | None = Field(None, ge=0, le=1, description="default 0.65")
    free_thresh: float | None = Field(None, ge=0, le=1, description="default 0.196")
    mode: Literal[MODES] | None = Field(None, description="map_server mode (default trinary)")


class PlanForm(_UploadFields):
    """``POST /v1/plan/upload``: a map file and the query as form fields."""
    start: str = Field(..., pattern=r"^\s*-?[\d.eE+-]+\s*,\s*-?[\d.eE+-]+\s*(,\s*-?[\d.eE+-]+\s*)?$",
                       examples=["0,0"], description="x,y (cells; metres with frame=map), "
                       "and an optional heading theta (rad)")
    goal: str = Field(..., pattern=r"^\s*-?[\d.eE+-]+\s*,\s*-?[\d.eE+-]+\s*(,\s*-?[\d.eE+-]+\s*)?$",
                      examples=["9,4"], description="x,y[,theta], as start")
    frame: Literal["cell", "map"] = "cell"
    algorithm: AlgorithmId = "adaptive_astar"
    options: str = Field("{}", description="JSON object of options")
    render: bool = False
    include_expanded: bool = False
    compress_path: bool = False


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


class ErrorInfo(BaseModel):
    code: ErrorCode
    message: str
    details: dict[str, Any] = {}
    request_id: str | None = optional("the request's X-Request-ID")


class ErrorBody(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [{"error": {
        "code": "GOAL_OCCUPIED", "message": "goal (2, 4) is inside an obstacle",
        "details": {"goal": {"x": 2, "y": 4}}, "request_id": "3f9c2a1b7d04-1a"}}]})
    error: ErrorInfo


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


class MapUpload(Strict):
    """POST /v1/maps with JSON: the map and an optional name."""
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{
        "map": EXAMPLE_MAP, "name": "demo"}]})
    map: MapInput
    name: str | None = Field(None, max_length=200)


class MapForm(_UploadFields):
    """``POST /v1/maps/upload``: a map file (with its YAML) and its frame as form fields."""
    name: str | None = Field(None, max_length=200)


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


class MapInfo(BaseModel):
    model_config = ConfigDict(extra="allow", json_schema_extra={"examples": [{
        "map_id": "m9458b3c6190d2fe92583237e", "name": "bay-3", "bundled": False,
        "width": 4, "height": 3, "resolution": 0.05, "origin": {"x": -1.0, "y": 2.0},
        "blocked_cells": 2, "unknown_cells": 1, "cost_layer": False, "created": True}]})
    map_id: str
    name: str | None = None
    bundled: bool
    width: int
    height: int
    resolution: float | None = None
    origin: Origin | None = None
    blocked_cells: int | None = None
    unknown_cells: int | None = None
    cost_layer: bool | None = None
    description: str | None = optional()
    created: bool | None = optional("POST /v1/maps: whether the map is new")
    version: int | None = optional("a named map's version described (or made)")
    latest_version: int | None = optional("a named map's latest version")
    content_id: str | None = optional("the content id of this version")
    zones: list[str] | None = optional("the keep-out zones applied to this version")
    kind: str | None = optional("how the version was made: put, patch, zone, zone-removed")
    created_at: str | None = optional()


class MapPut(Strict):
    """PUT /v1/maps/{name}: the map's next version."""
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{
        "map": EXAMPLE_MAP}]})
    map: MapInput
    if_version: int | None = Field(None, ge=0, description="only if the latest version "
                                   "is this one (0: the name must be new); else 409")


class MapOperation(Strict):
    """One edit: an op over one region (rect, circle or polygon; cells or metres)."""
    op: Literal["block", "clear", "unknown", "cost"]
    rect: dict[str, float] | None = Field(None, description="{x0, y0, x1, y1}: both "
                                          "corners included")
    circle: dict[str, float] | None = Field(None, description="{x, y, r}")
    polygon: list[list[float]] | None = Field(None, description="[[x, y], ...]")
    value: float | None = Field(None, ge=1, description="cost: the step multiplier")


class MapPatch(Strict):
    """PATCH /v1/maps/{name}: operations on the latest version make the next one."""
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{
        "operations": [{"op": "block", "rect": {"x0": 3, "y0": 0, "x1": 4, "y1": 1}},
                       {"op": "cost", "value": 3, "circle": {"x": 8, "y": 2, "r": 1.5}}],
        "frame": "cell", "if_version": 2}]})
    operations: list[MapOperation] = Field(..., min_length=1, max_length=1000)
    frame: Frame = "cell"
    if_version: int | None = Field(None, ge=1, description="only on this version, else 409 "
                                   "MAP_VERSION_CONFLICT (without it an edit that loses a "
                                   "race is applied again on the new latest)")


class Zone(Strict):
    """A keep-out zone: a region kept blocked (or unknown, or slow) across new versions."""
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{
        "op": "block", "rect": {"x0": 2, "y0": 1, "x1": 5, "y1": 3}}]})
    op: Literal["block", "unknown", "cost"] = "block"
    rect: dict[str, float] | None = None
    circle: dict[str, float] | None = None
    polygon: list[list[float]] | None = None
    value: float | None = Field(None, ge=1)
    frame: Frame = "cell"


class VersionInfo(BaseModel):
    version: int
    map_id: str = Field(..., description="name@version")
    content_id: str
    kind: str
    zones: list[str]
    created_at: str


class VersionList(BaseModel):
    name: str
    versions: list[VersionInfo]


class ZoneList(BaseModel):
    name: str
    zones: dict[str, dict[str, Any]]


class MapList(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [{"maps": [{
        "map_id": "paper-maze-60", "name": "maze 60x60", "bundled": True, "width": 60,
        "height": 60, "resolution": 1.0}], "next_cursor": "paper-maze-60"}]})
    maps: list[MapInfo]
    next_cursor: str | None = Field(None, description="pass as ?cursor= for the next page; "
                                    "null on the last one")


class AlgorithmInfo(BaseModel):
    id: str
    name: str
    description: str
    optimal: bool
    any_angle: bool
    suboptimality_bound: float | None
    reference: str
    defaults: dict[str, Any]
    fixed: dict[str, Any]
    requires: dict[str, Any]


class OptionVocabulary(BaseModel):
    names: list[str]
    heuristics: list[str]
    smoothing: list[str]
    connectivity: list[int]


class FleetAlgorithmInfo(BaseModel):
    name: str
    summary: str
    complete: bool = Field(..., description="finds a plan whenever one exists (given time)")
    optimal_in: str | None = Field(..., description="the sum it minimises exactly")
    anytime: bool = Field(..., description="improves its plan until time_limit_ms")


class AlgorithmsResponse(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [{
        "algorithms": [{"id": "astar", "name": "A*", "description": "…", "optimal": True,
                        "any_angle": False, "suboptimality_bound": 1.0, "reference": "…",
                        "defaults": {"connectivity": 8}, "fixed": {}, "requires": {}}],
        "paper_algorithms": ["astar", "dijkstra", "bidirectional_astar", "adaptive_astar"],
        "options": {"names": ["connectivity"], "heuristics": ["octile"],
                    "smoothing": ["none"], "connectivity": [4, 8]},
        "fleet_algorithms": [{"name": "lacam", "summary": "…", "complete": True,
                              "optimal_in": None, "anytime": True}]}]})
    algorithms: list[AlgorithmInfo]
    paper_algorithms: list[str]
    options: OptionVocabulary
    fleet_algorithms: list[FleetAlgorithmInfo] = Field(..., description="POST /v1/fleet/*; "
                                                       "the first is the default")


class KernelGroup(BaseModel):
    """One group of compiled kernels (planner_core.compiled)."""
    ready: bool
    #: seconds it took to compile or load from numba's cache, once ready
    seconds: float | None = None


class Status(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [{"status": "ok"}]})
    status: Literal["ok", "ready", "warming", "store_unavailable"]
    #: (readyz) each kernel group: grid (every A*/Dijkstra variant, cost matrices), jump
    #: (jps), jump_table (jps_plus), any_angle (theta_star), two_sided
    #: (bidirectional_astar), fleet; a request that needs a group not ready yet gets 503
    #: NOT_READY
    kernels: dict[str, KernelGroup] | None = None


class JobRequest(Strict):
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{
        "kind": "batch", "request": {"map_id": "paper-maze-60", "algorithm": "astar",
                                     "queries": [{"start": {"x": 1, "y": 1},
                                                  "goal": {"x": 57, "y": 57}}]}}]})
    kind: Literal["plan", "batch", "costs", "fleet_plan", "fleet_assign"]
    request: dict[str, Any] = Field(..., description="the body the endpoint takes "
                                    "(POST /v1/plan, /v1/plan/batch, /v1/costs, "
                                    "/v1/fleet/plan, /v1/fleet/assign)")


class JobProgress(BaseModel):
    done: int
    total: int


class JobInfo(BaseModel):
    model_config = ConfigDict(json_schema_extra={"examples": [{
        "job_id": "j1-3f2a9c81d0e4", "kind": "batch", "status": "running",
        "progress": {"done": 120, "total": 1000}, "created_at": 1765600000.0,
        "started_at": 1765600000.1}]})
    job_id: str
    kind: str
    status: Literal["queued", "running", "done", "failed", "cancelled"]
    progress: JobProgress
    created_at: float = Field(..., description="Unix time, seconds")
    started_at: float | None = optional()
    finished_at: float | None = optional()
    result: dict[str, Any] | None = optional("the endpoint's answer (status done)")
    error: ErrorInfo | None = optional("why it failed (status failed)")
