"""Request and response models of the REST API (they drive the OpenAPI docs at /docs).

Map contents are checked again, semantically, by ``planner_core.formats.json_maps``:
the models give the shapes, the library the meaning (rectangular rows, value ranges).
"""
from __future__ import annotations

from typing import Annotated, Any, Literal, Union

from pydantic import BaseModel, ConfigDict, Field


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class Point(Strict):
    """A cell: ``x`` column from the left, ``y`` row from the top, 0-based."""
    x: int
    y: int


class WorldPoint(BaseModel):
    """A world position in metres (ROS map frame: y up)."""
    x: float
    y: float


class Origin(Strict):
    """World pose (m) of the lower-left corner of the map."""
    x: float
    y: float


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
    occupied_thresh: float = Field(0.65, ge=0, le=1)
    cost_scale: float = Field(2.0, ge=0, le=1000, description="values 1..99 below the "
                              "occupied threshold cost 1 + cost_scale * value / 100")


class PngMap(_MapBase):
    format: Literal["png_base64"]
    data: str = Field(..., description="base64 PNG or PGM")
    negate: bool = False
    occupied_thresh: float = Field(0.65, ge=0, le=1)
    free_thresh: float = Field(0.196, ge=0, le=1)
    mode: Literal["trinary", "scale"] = Field("trinary", description="map_server mode; "
                                              "scale turns grey levels into a cost layer")
    cost_scale: float = Field(2.0, ge=0, le=1000)


class MovingAIMap(_MapBase):
    format: Literal["movingai"]
    text: str


MapInput = Annotated[Union[RowsMap, CellsMap, OccupancyGridMap, PngMap, MovingAIMap],
                     Field(discriminator="format")]

EXAMPLE_MAP = {"format": "rows", "rows": ["..........", "...@@@....", "...@......",
                                          "...@..@@..", "......@..."]}


class _MapRef(Strict):
    map: MapInput | None = Field(None, description="an inline map (give this or map_id)")
    map_id: str | None = Field(None, description="a stored or bundled map (GET /v1/maps)")


class PlanRequest(_MapRef):
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{
        "map": EXAMPLE_MAP, "start": {"x": 0, "y": 0}, "goal": {"x": 9, "y": 4},
        "algorithm": "adaptive_astar", "options": {}, "render": False}]})
    start: Point
    goal: Point
    algorithm: str = "adaptive_astar"
    options: dict[str, Any] = Field(default_factory=dict,
                                    description="planning options (see GET /v1/algorithms)")
    render: bool = Field(False, description="add overlay_png (base64) to the answer")
    include_expanded: bool = Field(False, description="add the expanded cells as a bitmask")


class CompareRequest(_MapRef):
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{
        "map": EXAMPLE_MAP, "start": {"x": 0, "y": 0}, "goal": {"x": 9, "y": 4},
        "algorithms": ["astar", "dijkstra", "adaptive_astar"]}]})
    start: Point
    goal: Point
    algorithms: list[str] | None = Field(None, max_length=32,
                                         description="default: the paper's rows")
    options: dict[str, Any] = Field(default_factory=dict)
    render: bool = False
    include_expanded: bool = Field(False, description="add each row's expanded cells")


class Query(Strict):
    start: Point
    goal: Point


class BatchRequest(_MapRef):
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{
        "map": EXAMPLE_MAP, "algorithm": "astar",
        "queries": [{"start": {"x": 0, "y": 0}, "goal": {"x": 9, "y": 4}},
                    {"start": {"x": 9, "y": 0}, "goal": {"x": 0, "y": 4}}]}]})
    algorithm: str = "adaptive_astar"
    options: dict[str, Any] = Field(default_factory=dict)
    queries: list[Query] = Field(..., min_length=1)


class CostRequest(_MapRef):
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{
        "map": EXAMPLE_MAP, "sources": [{"x": 0, "y": 0}, {"x": 9, "y": 0}],
        "targets": [{"x": 9, "y": 4}, {"x": 0, "y": 4}, {"x": 5, "y": 2}]}]})
    sources: list[Point] = Field(..., min_length=1, description="e.g. robots")
    targets: list[Point] = Field(..., min_length=1, description="e.g. tasks")
    options: dict[str, Any] = Field(default_factory=dict, description="connectivity, "
                                    "corner_cutting, allow_unknown, unknown_cost, "
                                    "inflation_radius, robot_radius_m, max_expansions, "
                                    "timeout_ms")


class CostResponse(BaseModel):
    costs: list[list[float | None]] = Field(..., description="costs[i][j]: optimal path cost "
                                            "(cells) from sources[i] to targets[j]; null if "
                                            "unreachable")
    costs_m: list[list[float | None]] | None = Field(None, description="the same in metres "
                                                     "(maps with a resolution, no cost layer)")
    sources: list[Point]
    targets: list[Point]
    expanded_nodes: int
    planning_time_ms: float


class MapUpload(Strict):
    """POST /v1/maps with JSON: the map and an optional name."""
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{
        "map": EXAMPLE_MAP, "name": "demo"}]})
    map: MapInput
    name: str | None = Field(None, max_length=200)


class Metrics(BaseModel):
    planning_time_ms: float
    length: float = Field(..., description="final path, cells")
    length_m: float | None = Field(None, description="final path, metres (maps with resolution)")
    grid_path_length: float = Field(..., description="cell path before smoothing, cells")
    expanded_nodes: int
    waypoints: int
    turns_ge_45: int


class ErrorInfo(BaseModel):
    code: str
    message: str
    details: dict[str, Any] = {}


class ErrorBody(BaseModel):
    error: ErrorInfo


class ExpandedMask(BaseModel):
    """Expanded cells: row-major bits (numpy packbits, most significant bit first),
    base64; bit ``y * width + x`` is cell (x, y)."""
    encoding: Literal["bitmask-base64"] = "bitmask-base64"
    width: int
    height: int
    count: int
    data: str


class PlanResponse(BaseModel):
    status: Literal["ok"] = "ok"
    algorithm: str
    path: list[Point]
    world_path: list[WorldPoint] | None = None
    grid_path: list[Point] | None = Field(None, description="the cell path before smoothing, "
                                          "present when smoothing or any-angle planning "
                                          "changed it")
    metrics: Metrics
    optimal: bool = Field(..., description="grid path guaranteed minimum-length")
    suboptimality_bound: float | None = None
    options: dict[str, Any]
    map_id: str | None = None
    overlay_png: str | None = None
    expanded: ExpandedMask | None = None
    goal: Point | None = Field(None, description="the goal planned to, when goal_tolerance "
                               "replaced a blocked or unreachable one")
    requested_goal: Point | None = None


class RowResult(BaseModel):
    algorithm: str | None = None
    status: Literal["ok", "error"]
    path: list[Point] | None = None
    world_path: list[WorldPoint] | None = None
    metrics: Metrics | None = None
    optimal: bool | None = None
    expanded: ExpandedMask | None = None
    error: ErrorInfo | None = None


class ResultsResponse(BaseModel):
    results: list[RowResult]
    overlay_png: str | None = None


class MapInfo(BaseModel):
    model_config = ConfigDict(extra="allow")
    map_id: str
    name: str | None = None
    bundled: bool
    width: int
    height: int
    resolution: float | None = None
    origin: Origin | None = None
