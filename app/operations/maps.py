"""Map operations: store, list, describe, render and delete maps; a named map's versions,
edits and keep-out zones. The requests of operations on a path are small records of their
path parameters (and body)."""
from __future__ import annotations

from dataclasses import dataclass

from starlette.requests import Request

from planner_core.edits import MAX_EDIT_VALUES, MAX_EDIT_VERTICES

from ..bodies import count_values
from ..errors import PayloadTooLarge, UnknownMap
from ..schemas import (MapForm, MapInfo, MapList, MapPatch, MapPut, MapUpload, VersionList,
                       Zone, ZoneList)
from ..sources import MapSource
from ..uploads import upload_source
from .base import Context, Created, Png


def edit_size(request: Request, body: bytes) -> None:
    """PAYLOAD_TOO_LARGE, from the raw bytes, for an edit (a PATCH, a zone) with more
    values than its vertices may take: its parse would hold the process for long."""
    values = count_values(body)
    if values > MAX_EDIT_VALUES:
        raise PayloadTooLarge(f"an edit holds at most {MAX_EDIT_VERTICES} polygon vertices "
                              "in all: split it", {"values": values,
                                                   "max_values": MAX_EDIT_VALUES})


@dataclass
class MapRef:
    """A map id: bundled, a content id, a name (its latest version) or ``name@3``."""
    map_id: str


@dataclass
class Page:
    cursor: str | None
    limit: int


@dataclass
class Named:
    """A named map, with the body of the operation on it."""
    name: str
    body: MapPut | MapPatch | None = None


@dataclass
class ZoneRef:
    name: str
    zone: str
    body: Zone | None = None


@dataclass
class Uploaded:
    """A map form with its file read (the upload operations' prepared request)."""
    form: MapForm
    source: MapSource
    name: str | None = None


def _created(meta: dict) -> Created:
    return Created(MapInfo(**meta), f"/v1/maps/{meta['map_id']}")


def store_map(req: MapUpload, ctx: Context) -> Created:
    src = MapSource(inline=req.map.model_dump(exclude_none=True))
    meta, created = ctx.app.store.put(ctx.app.maps.resolve(src), req.name)
    return _created({**meta, "created": created})


async def read_map_upload(form: MapForm) -> Uploaded:
    return Uploaded(form, await upload_source(form), form.name)


def store_map_upload(req: Uploaded, ctx: Context) -> Created:
    meta, created = ctx.app.store.put(ctx.app.maps.resolve(req.source), req.name)
    return _created({**meta, "created": created})


def list_maps(req: Page, ctx: Context) -> MapList:
    maps, nxt = ctx.app.store.list(req.cursor, req.limit)
    return MapList(maps=maps, next_cursor=nxt)


def get_map(req: MapRef, ctx: Context) -> MapInfo:
    return MapInfo(**ctx.app.store.meta(req.map_id))


def get_map_image(req: MapRef, ctx: Context) -> Png:
    return Png(ctx.app.store.image(req.map_id))


def delete_map(req: MapRef, ctx: Context) -> None:
    ctx.app.store.delete(req.map_id)


def put_map(req: Named, ctx: Context) -> MapInfo:
    src = MapSource(inline=req.body.map.model_dump(exclude_none=True))
    return MapInfo(**ctx.app.store.put_version(req.name, ctx.app.maps.resolve(src),
                                           req.body.if_version))


async def read_put_upload(req: Named) -> Uploaded:
    form = req.body
    return Uploaded(form, await upload_source(form), req.name)


def put_map_upload(req: Uploaded, ctx: Context) -> MapInfo:
    return MapInfo(**ctx.app.store.put_version(req.name, ctx.app.maps.resolve(req.source)))


def patch_map(req: Named, ctx: Context) -> MapInfo:
    ops = [o.model_dump(exclude_none=True) for o in req.body.operations]
    return MapInfo(**ctx.app.store.patch(req.name, ops, req.body.frame, req.body.if_version))


def list_map_versions(req: Named, ctx: Context) -> VersionList:
    return VersionList(name=req.name, versions=ctx.app.store.versions(req.name))


def list_zones(req: Named, ctx: Context) -> ZoneList:
    return ZoneList(name=req.name, zones=ctx.app.store.zones(req.name))


def get_zone(req: ZoneRef, ctx: Context) -> Zone:
    zones = ctx.app.store.zones(req.name)
    if req.zone not in zones:
        raise UnknownMap("no such zone", {"name": req.name, "zone": req.zone[:100]})
    return Zone(**zones[req.zone])


def put_zone(req: ZoneRef, ctx: Context) -> MapInfo:
    spec = req.body.model_dump(exclude_none=True)
    frame = spec.pop("frame", "cell")
    return MapInfo(**ctx.app.store.put_zone(req.name, req.zone[:100], spec, frame))


def delete_zone(req: ZoneRef, ctx: Context) -> MapInfo:
    return MapInfo(**ctx.app.store.delete_zone(req.name, req.zone))
