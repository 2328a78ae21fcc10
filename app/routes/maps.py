"""/v1/maps: store, list, fetch, render and delete maps."""
from __future__ import annotations

from fastapi import APIRouter, Request
from fastapi.responses import JSONResponse, Response

from ..deps import form_fields, is_multipart, json_body, require_key, state, upload_source
from ..jobs import MapSource
from ..schemas import ErrorBody, MapInfo, MapUpload

router = APIRouter(prefix="/v1/maps", tags=["maps"])
ERRORS = {c: {"model": ErrorBody} for c in (401, 404, 409, 413, 415, 422)}

UPLOAD = {"requestBody": {"required": True, "content": {
    "application/json": {"schema": {"$ref": "#/components/schemas/MapUpload"}},
    "multipart/form-data": {"schema": {"type": "object", "required": ["map"], "properties": {
        "map": {"type": "string", "format": "binary"}, "name": {"type": "string"},
        "resolution": {"type": "number"}, "negate": {"type": "boolean"}}}}}}}


@router.post("", status_code=201, response_model=MapInfo, responses=ERRORS,
             openapi_extra=UPLOAD, summary="Store a map")
async def create_map(request: Request):
    """Store a map (JSON MapInput or an uploaded PNG/PGM/.map); its id is derived from its
    content, so posting the same map again gives the same id. Needs X-API-Key when the
    service has one."""
    require_key(request)
    svc = state(request)
    if is_multipart(request):
        fields, upload = await form_fields(request)
        src, name = await upload_source(upload, fields), fields.get("name")
    else:
        req = await json_body(request, MapUpload)
        src, name = MapSource(inline=req.map.model_dump(exclude_none=True)), req.name
    async with svc.pool.admit():
        meta, created = await svc.pool.run(svc.jobs.store_map, src, name)
    return JSONResponse({**meta, "created": created}, status_code=201)


@router.get("", summary="List maps")
async def list_maps(request: Request):
    """Bundled (read-only) and stored maps."""
    svc = state(request)
    return {"maps": await svc.pool.run(svc.store.list)}


@router.get("/{map_id}", response_model=MapInfo, responses=ERRORS, summary="One map's metadata")
async def get_map(map_id: str, request: Request):
    svc = state(request)
    return await svc.pool.run(svc.store.meta, map_id)


@router.get("/{map_id}/image", responses={**ERRORS, 200: {"content": {"image/png": {}}}},
            summary="The map as a PNG")
async def map_image(map_id: str, request: Request):
    """map_saver encoding: 0 occupied, 254 free, 205 unknown."""
    svc = state(request)
    return Response(await svc.pool.run(svc.store.image, map_id), media_type="image/png")


@router.delete("/{map_id}", status_code=204, responses=ERRORS, summary="Delete a stored map")
async def delete_map(map_id: str, request: Request):
    require_key(request)
    svc = state(request)
    await svc.pool.run(svc.store.delete, map_id)
    return Response(status_code=204)
