"""/v1/maps: store, list, fetch, render and delete maps."""
from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Form, Query
from fastapi.responses import Response

from ..bodies import UPLOAD, BodyRoute
from ..dependencies import ServiceDep, WriteAccess
from ..map_store import MAX_PAGE, PAGE
from ..planner import MapSource
from ..uploads import upload_source
from ..schemas import ErrorBody, MapForm, MapInfo, MapList, MapUpload

router = APIRouter(prefix="/v1/maps", tags=["maps"], route_class=BodyRoute)
ERRORS = {c: {"model": ErrorBody} for c in (401, 404, 408, 409, 413, 415, 422, 503, 507)}
PNG = {200: {"content": {"image/png": {}},
             "description": "the map as a PNG"}}


@router.post("/upload", status_code=201, response_model=MapInfo, responses=ERRORS,
             dependencies=[WriteAccess], summary="Store an uploaded map file",
             operation_id="store_map_upload")
async def create_map_upload(form: Annotated[MapForm, Form(media_type="multipart/form-data")], svc: ServiceDep):
    """Store an uploaded PNG, PGM or MovingAI `.map` (multipart form), optionally with its
    ROS map YAML (`map_yaml`: resolution, origin and yaw, negate, thresholds, mode; form
    fields override it); the id is derived from the content and frame."""
    src = await upload_source(form)
    async with svc.scheduler.admit():
        return await svc.scheduler.run(svc.planner.store_map, src, form.name)


@router.post("", status_code=201, response_model=MapInfo, responses=ERRORS,
             dependencies=[WriteAccess], summary="Store a map", operation_id="store_map",
             openapi_extra={UPLOAD: "/v1/maps/upload"})
async def create_map(req: MapUpload, svc: ServiceDep):
    """Store a map (JSON MapInput; a multipart upload sent here is answered as
    `POST /v1/maps/upload`). Its id is derived from its content, so posting the same map
    again gives the same id (and `created: false`), and re-posting repairs a map whose
    files are incomplete. Needs X-API-Key when the service has one."""
    async with svc.scheduler.admit():
        return await svc.scheduler.run(svc.planner.store_map,
                                       MapSource(inline=req.map.model_dump(exclude_none=True)),
                                       req.name)


@router.get("", response_model=MapList, summary="List maps", operation_id="list_maps")
async def list_maps(svc: ServiceDep,
                    cursor: Annotated[str | None, Query(max_length=200,
                                                        description="next_cursor of the "
                                                        "previous page")] = None,
                    limit: Annotated[int, Query(ge=1, le=MAX_PAGE)] = PAGE):
    """Bundled (read-only) maps first, then stored ones, a page at a time."""
    maps, nxt = await svc.scheduler.run(svc.store.list, cursor, limit)
    return MapList(maps=maps, next_cursor=nxt)


@router.get("/{map_id}", response_model=MapInfo, responses=ERRORS,
            summary="One map's metadata", operation_id="get_map")
async def get_map(map_id: str, svc: ServiceDep):
    return await svc.scheduler.run(svc.store.meta, map_id)


@router.get("/{map_id}/image", response_class=Response, responses={**ERRORS, **PNG},
            summary="The map as a PNG", operation_id="get_map_image")
async def map_image(map_id: str, svc: ServiceDep):
    """map_saver encoding: 0 occupied, 254 free, 205 unknown."""
    return Response(await svc.scheduler.run(svc.store.image, map_id), media_type="image/png")


@router.delete("/{map_id}", status_code=204, response_class=Response, responses=ERRORS,
               dependencies=[WriteAccess], summary="Delete a stored map",
               operation_id="delete_map")
async def delete_map(map_id: str, svc: ServiceDep):
    await svc.scheduler.run(svc.store.delete, map_id)
    return Response(status_code=204)
