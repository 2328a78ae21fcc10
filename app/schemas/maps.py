"""Maps: /v1/maps, versions, edits and keep-out zones."""
from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from .common import EXAMPLE_MAP, Frame, MapInput, Origin, Strict, UploadFields, optional


class MapUpload(Strict):
    """POST /v1/maps with JSON: the map and an optional name."""
    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [{
        "map": EXAMPLE_MAP, "name": "demo"}]})
    map: MapInput
    name: str | None = Field(None, max_length=200)


class MapForm(UploadFields):
    """``POST /v1/maps/upload``: a map file (with its YAML) and its frame as form fields."""
    name: str | None = Field(None, max_length=200)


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
