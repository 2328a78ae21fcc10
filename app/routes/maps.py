"""/v1/maps: store, list, fetch, render and delete maps."""
from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Form, Query
from fastapi.responses import Response

from ..bodies import UPLOAD, BodyRoute, check_first
from ..dependencies import KEYED, RunnerDep
from ..operations.maps import MapRef, Named, Page, ZoneRef, edit_size
from ..store import MAX_PAGE, PAGE
from ..schemas import (ErrorBody, MapForm, MapInfo, MapList, MapPatch, MapPut, MapUpload,
                       VersionList, Zone, ZoneList)

router = APIRouter(prefix="/v1/maps", tags=["maps"], route_class=BodyRoute, dependencies=KEYED)
ERRORS = {c: {"model": ErrorBody} for c in (401, 404, 408, 409, 413, 415, 422, 503, 507)}
PNG = {200: {"content": {"image/png": {}},
             "description": "the map as a PNG"}}
CREATED = {**ERRORS, 201: {"description": "the map stored", "headers": {"Location": {
    "description": "the map: /v1/maps/{map_id}", "schema": {"type": "string"}}}}}


@router.post("/upload", status_code=201, response_model=MapInfo, responses=CREATED,
             summary="Store an uploaded map file",
             operation_id="store_map_upload")
async def create_map_upload(form: Annotated[MapForm, Form(media_type="multipart/form-data")],
                            run: RunnerDep):
    """Store an uploaded PNG, PGM or MovingAI `.map` (multipart form), optionally with its
    ROS map YAML (`map_yaml`: resolution, origin and yaw, negate, thresholds, mode; form
    fields override it); the id is derived from the content and frame."""
    return await run("store_map_upload", form)


@router.post("", status_code=201, response_model=MapInfo, responses=CREATED,
             summary="Store a map", operation_id="store_map",
             openapi_extra={UPLOAD: "/v1/maps/upload"})
async def create_map(req: MapUpload, run: RunnerDep):
    """Store a map (JSON MapInput; a multipart upload sent here is answered as
    `POST /v1/maps/upload`). Its id is derived from its content, so posting the same map
    again gives the same id (and `created: false`), and re-posting repairs a map whose
    files are incomplete. Needs X-API-Key when the service has one."""
    return await run("store_map", req)


@router.get("", response_model=MapList, summary="List maps", operation_id="list_maps")
async def list_maps(run: RunnerDep,
                    cursor: Annotated[str | None, Query(max_length=200,
                                                        description="next_cursor of the "
                                                        "previous page")] = None,
                    limit: Annotated[int, Query(ge=1, le=MAX_PAGE)] = PAGE):
    """Bundled (read-only) maps first, then stored ones, a page at a time."""
    return await run("list_maps", Page(cursor, limit))


@router.get("/{map_id}", response_model=MapInfo, responses=ERRORS,
            summary="One map's metadata", operation_id="get_map")
async def get_map(map_id: str, run: RunnerDep):
    """A bundled map, a content id, a named map (its latest version) or ``name@3``."""
    return await run("get_map", MapRef(map_id))


@router.put("/{name}", response_model=MapInfo, responses=ERRORS,
            summary="Store a named map's next version", operation_id="put_map",
            openapi_extra={UPLOAD: "/v1/maps/{name}/upload"})
async def put_map(name: str, req: MapPut, run: RunnerDep):
    """The map becomes the name's next version (the name's keep-out zones stay on top).
    With ``if_version``, only if the latest is that version (0: a new name), else 409
    MAP_VERSION_CONFLICT. Plans then take ``"map_id": name`` (the latest) or
    ``"name@version"``."""
    return await run("put_map", Named(name, req))


@router.put("/{name}/upload", response_model=MapInfo, responses=ERRORS,
            summary="Store a named map's next version (a file)",
            operation_id="put_map_upload")
async def put_map_upload(name: str,
                         form: Annotated[MapForm, Form(media_type="multipart/form-data")],
                         run: RunnerDep):
    """As ``PUT /v1/maps/{name}``, with a map file (and its ROS YAML) as a form."""
    return await run("put_map_upload", Named(name, form))


@router.patch("/{name}", response_model=MapInfo, responses=ERRORS,
              summary="Edit a named map: the next version", operation_id="patch_map")
@check_first(edit_size)
async def patch_map(name: str, req: MapPatch, run: RunnerDep):
    """Operations (block, clear, unknown, cost over a rect, circle or polygon; in cells,
    or metres with ``frame: map``) on the latest version make the next one, answered
    here. Every replica plans on it from its very next request."""
    return await run("patch_map", Named(name, req))


@router.get("/{name}/versions", response_model=VersionList, responses=ERRORS,
            summary="A named map's versions", operation_id="list_map_versions")
async def list_versions(name: str, run: RunnerDep):
    return await run("list_map_versions", Named(name))


@router.get("/{name}/zones", response_model=ZoneList, responses=ERRORS,
            summary="A named map's keep-out zones", operation_id="list_zones")
async def list_zones(name: str, run: RunnerDep):
    return await run("list_zones", Named(name))


@router.get("/{name}/zones/{zone}", response_model=Zone, responses=ERRORS,
            summary="One keep-out zone", operation_id="get_zone")
async def get_zone(name: str, zone: str, run: RunnerDep):
    return await run("get_zone", ZoneRef(name, zone))


@router.put("/{name}/zones/{zone}", response_model=MapInfo, responses=ERRORS,
            summary="Set a keep-out zone: the next version",
            operation_id="put_zone")
@check_first(edit_size)
async def put_zone(name: str, zone: str, req: Zone, run: RunnerDep):
    """A named region kept blocked (or unknown, or at a cost) in this and every later
    version, new uploads included, until it is deleted; answers the version it makes."""
    return await run("put_zone", ZoneRef(name, zone, req))


@router.delete("/{name}/zones/{zone}", response_model=MapInfo, responses=ERRORS,
               summary="Remove a keep-out zone: the next version",
               operation_id="delete_zone")
async def delete_zone(name: str, zone: str, run: RunnerDep):
    return await run("delete_zone", ZoneRef(name, zone))


@router.get("/{map_id}/image", response_class=Response, responses={**ERRORS, **PNG},
            summary="The map as a PNG", operation_id="get_map_image")
async def map_image(map_id: str, run: RunnerDep):
    """map_saver encoding: 0 occupied, 254 free, 205 unknown."""
    return await run("get_map_image", MapRef(map_id))


@router.delete("/{map_id}", status_code=204, response_class=Response, responses=ERRORS,
               summary="Delete a stored map, or a name with all "
               "its versions", operation_id="delete_map")
async def delete_map(map_id: str, run: RunnerDep):
    return await run("delete_map", MapRef(map_id))
