"""The shapes every resource shares: points, frames, inline maps, VDA 5050 header fields,
the map reference of a request, and the error body."""
from __future__ import annotations

import enum
from typing import Annotated, Any, ClassVar, Literal, Union

from fastapi import UploadFile
from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, model_validator, with_config
from typing_extensions import NotRequired, TypedDict

from planner_core import ALGORITHMS
from planner_core.errors import InvalidRequest
from planner_core.numbers import number_text
from planner_core.formats.image import DEFAULT_COST_SCALE, FREE_THRESH, MODES, OCCUPIED_THRESH
from planner_core.options import OPTIONS_SCHEMA

from ..errors import STATUS, PayloadTooLarge

#: every error code of the service (the ``code`` of an error body)
ErrorCode = enum.Enum("ErrorCode", {c: c for c in STATUS}, type=str)


class Strict(BaseModel):
    """A request body's model: no field it does not name, and no value of another JSON
    type than its field's (strict: ``"10"`` and ``true`` are not numbers, ``1`` is not a
    flag)."""
    model_config = ConfigDict(extra="forbid", strict=True)


# Points are typed dicts: the same schema as a model, validated and serialised in
# pydantic's core without a Python object per point (a long path has many)
@with_config(ConfigDict(extra="forbid", strict=True))
class Point(TypedDict):
    """A cell: ``x`` column from the left, ``y`` row from the top, 0-based."""
    x: int
    y: int


class WorldPoint(TypedDict):
    """A world position in metres (ROS map frame: y up)."""
    x: float
    y: float


@with_config(ConfigDict(extra="forbid", strict=True))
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


def budget_cap(info: ValidationInfo, options: dict[str, Any], name: str) -> None:
    """INVALID_REQUEST when the time budget ``options[name]`` (ms) passes the service's
    ``max_timeout_ms`` (with settings in the validation context); values of the wrong type
    are left to the library's options parser."""
    settings = (info.context or {}).get("settings")
    t = options.get(name)
    if settings is not None and isinstance(t, (int, float)) and not isinstance(t, bool) \
            and t > settings.max_timeout_ms:
        raise InvalidRequest(f"{name} may be at most {settings.max_timeout_ms:g}",
                             {"option": name, "value": t, "max": settings.max_timeout_ms})


def needs_vda_fields(req) -> None:
    """INVALID_REQUEST when ``output`` is vda5050 without the ``vda5050`` fields."""
    if req.output == "vda5050" and req.vda5050 is None:
        raise InvalidRequest("output 'vda5050' needs the vda5050 fields (manufacturer, "
                             "serialNumber, orderId)", {"field": "vda5050"})


class _MapRef(Strict):
    """A request on one map. Its ``options`` (when it has them) name their time budget
    ``budget_option``, bounded by the service's maximum."""
    budget_option: ClassVar[str] = "timeout_ms"
    map: MapInput | None = Field(None, description="an inline map (give this or map_id)")
    map_id: str | None = Field(None, max_length=200,
                               description="a stored or bundled map (GET /v1/maps)")

    @model_validator(mode="after")
    def _one_map(self, info: ValidationInfo):
        if (self.map is None) == (self.map_id is None):
            raise ValueError("give exactly one of 'map' and 'map_id'")
        options = getattr(self, "options", None)
        if isinstance(options, dict):
            budget_cap(info, options, self.budget_option)
        return self


class UploadFields(Strict):
    """A map file, optionally with its ROS map YAML, and the frame and image options as
    form fields (which override the YAML's). Form fields are text: read as their types
    say (not strict)."""
    model_config = ConfigDict(extra="forbid", strict=False)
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


def form_numbers(text: str, field: str, what: str) -> list[float]:
    """A form field of two or three comma-separated numbers (``what`` says which, for the
    error; each through the one number parser), or INVALID_REQUEST naming the field."""
    parts = text.split(",")
    if len(parts) not in (2, 3):
        raise InvalidRequest(f"{field} must be {what}: two or three numbers separated by "
                             "commas", {"field": field, "value": text[:80]})
    return [number_text(v, f"{field}[{k}]") for k, v in enumerate(parts)]


def form_point(text: str, field: str) -> dict:
    """A form field ``x,y[,theta]`` as an API point."""
    values = form_numbers(text, field, "x,y[,theta]")
    return {"x": values[0], "y": values[1], **({"theta": values[2]} if len(values) == 3
                                               else {})}
