"""Request parsing shared by the routes: JSON bodies against their models, multipart
uploads, the API key."""
from __future__ import annotations

import hmac
import json
from typing import Any, TypeVar

from fastapi import Request
from pydantic import BaseModel, ValidationError
from starlette.datastructures import UploadFile


from .errors import ApiError, validation_details
from .jobs import MapSource

M = TypeVar("M", bound=BaseModel)


def state(request: Request):
    return request.app.state.svc


async def json_body(request: Request, model: type[M]) -> M:
    ctype = request.headers.get("content-type", "")
    if not ctype.startswith("application/json"):
        raise ApiError("UNSUPPORTED_MEDIA_TYPE", "expected application/json or "
                       "multipart/form-data", {"content_type": ctype[:100]})
    try:
        return model.model_validate_json(await request.body())
    except ValidationError as e:
        raise ApiError("INVALID_REQUEST", "the request does not match the schema",
                       validation_details(e.errors(include_url=False))) from None


def is_multipart(request: Request) -> bool:
    return request.headers.get("content-type", "").startswith("multipart/form-data")


async def form_fields(request: Request) -> tuple[dict[str, str], UploadFile | None]:
    """Text fields and the ``map`` file of a multipart body."""
    try:
        form = await request.form(max_files=1, max_fields=32)
    except Exception as e:  # malformed multipart
        raise ApiError("INVALID_REQUEST", f"bad multipart body: {str(e)[:200]}", {}) from None
    fields, upload = {}, None
    for k, v in form.multi_items():
        if isinstance(v, UploadFile):
            if k != "map":
                raise ApiError("INVALID_REQUEST", f"unexpected file field {k[:40]!r}",
                               {"field": k[:40]})
            upload = v
        else:
            fields[k] = v
    return fields, upload


async def upload_source(upload: UploadFile | None, fields: dict[str, str]) -> MapSource:
    """The uploaded map file (PNG, PGM, MovingAI) with the form's image options; decoded
    later, on a planner thread."""
    if upload is None:
        raise ApiError("INVALID_REQUEST", "multipart body needs a file field 'map'", {})
    opts: dict[str, Any] = {}
    try:
        if "negate" in fields:
            opts["negate"] = fields["negate"].lower() in ("1", "true", "yes")
        for k in ("occupied_thresh", "free_thresh", "resolution"):
            if k in fields:
                opts[k] = float(fields[k])
    except ValueError:
        raise ApiError("INVALID_REQUEST", "image options must be numbers", {}) from None
    return MapSource(upload=await upload.read(), filename=upload.filename or "",
                     upload_options=opts)


def form_point(fields: dict[str, str], name: str) -> tuple[int, int]:
    raw = fields.get(name)
    try:
        x, y = (int(v) for v in str(raw).split(","))
    except ValueError:
        raise ApiError("INVALID_REQUEST", f"form field {name!r} must be 'x,y'",
                       {name: str(raw)[:40]}) from None
    return x, y


def form_json(fields: dict[str, str], name: str, default: Any) -> Any:
    if name not in fields:
        return default
    try:
        return json.loads(fields[name])
    except (ValueError, RecursionError):
        raise ApiError("INVALID_REQUEST", f"form field {name!r} must be JSON", {}) from None


def form_bool(fields: dict[str, str], name: str) -> bool:
    return fields.get(name, "false").lower() in ("1", "true", "yes", "on")


def require_key(request: Request) -> None:
    """Write endpoints: the X-API-Key header must match the configured key, if one is set."""
    key = state(request).settings.api_key
    if not key:
        return
    given = request.headers.get("x-api-key", "")
    if not hmac.compare_digest(given.encode(), key.encode()):
        raise ApiError("UNAUTHORIZED", "missing or wrong X-API-Key", {})
