"""Request bodies: JSON parsed and validated off the event loop, after cheap checks of its
size, so that no request can hold the loop (and with it ``/healthz``) for long.

:class:`BodyRoute` is the route class of every operation with a JSON body. The route keeps
FastAPI's typed body (so the OpenAPI document is FastAPI's own), but before FastAPI's
handler runs it

1. checks the media type, case-insensitively (415 UNSUPPORTED_MEDIA_TYPE otherwise);
2. counts the objects and values of the raw bytes (``{`` and ``,``, on a worker thread,
   vectorised) and answers 413 PAYLOAD_TOO_LARGE past ``max_json_objects`` /
   ``max_json_values``: a parse of what passes takes a few tens of milliseconds at most;
3. runs the endpoint's own check of the raw body, if it has one (:func:`check_first`:
   a session step's lease and size, an edit's vertices), on a worker thread;
4. parses and validates the body against the route's model on a worker thread, with the
   settings as validation context (count limits), and hands the model to FastAPI, which
   takes a model instance as it is.

An operation may name, in its OpenAPI extension ``x-upload-operation``, the operation that
takes the same request as a multipart upload; multipart bodies sent to it are answered by
that one (``POST /v1/plan`` with a file is ``POST /v1/plan/upload``).
"""
from __future__ import annotations

import asyncio
from typing import Callable

import numpy as np
from fastapi import params
from fastapi.routing import APIRoute
from pydantic import BaseModel, ValidationError
from starlette.requests import Request

from planner_core.errors import InvalidRequest

from .errors import PayloadTooLarge, UnsupportedMediaType, validation_details

#: bodies up to this size are parsed right on the event loop: well under a millisecond,
#: less than a hand-off to a thread costs
INLINE_BYTES = 64 * 1024
#: the OpenAPI extension naming an operation's multipart twin (a path, for POST)
UPLOAD = "x-upload-operation"


def media_type(request: Request) -> str:
    return request.headers.get("content-type", "").split(";")[0].strip().lower()


def _count(body: bytes, byte: int) -> int:
    return int(np.count_nonzero(np.frombuffer(body, np.uint8) == byte))


def count_values(body: bytes) -> int:
    """The JSON values of ``body`` at most (its commas, plus one)."""
    return _count(body, ord(",")) + 1


#: a check of a request and its raw body before the body is parsed (it raises to refuse)
RawCheck = Callable[[Request, bytes], None]


def check_first(check: RawCheck) -> Callable[[Callable], Callable]:
    """Mark a route's endpoint: ``check(request, body)`` runs before its body is parsed
    (on a worker thread: it may read the store)."""
    def mark(endpoint: Callable) -> Callable:
        endpoint.check_first = check
        return endpoint
    return mark


def parse_json(model: type[BaseModel], body: bytes, settings) -> BaseModel:
    """``body`` as ``model``, or PAYLOAD_TOO_LARGE / INVALID_REQUEST."""
    if len(body) > min(settings.max_json_objects, settings.max_json_values):
        objects, values = _count(body, ord("{")), count_values(body)
    else:                       # too short to pass either limit
        objects = values = 0
    if objects > settings.max_json_objects or values > settings.max_json_values:
        raise PayloadTooLarge(
            "the JSON body has too many objects or values: send large maps as rows, "
            "png_base64 or a file upload, and split large batches",
            {"objects": objects, "max_objects": settings.max_json_objects,
             "values": values, "max_values": settings.max_json_values})
    try:
        return model.model_validate_json(body, context={"settings": settings})
    except ValidationError as e:
        raise InvalidRequest("the request does not match the schema",
                             validation_details(e.errors(include_url=False))) from None


#: operation path -> the BodyRoute that answers it (filled as routes are made)
_ROUTES: dict[str, APIRoute] = {}


def _twin(path: str) -> Callable:
    """The handler of the upload operation at ``path``."""
    return _ROUTES[path].handler


class BodyRoute(APIRoute):
    """An operation whose JSON body is checked and parsed off the event loop."""

    def get_route_handler(self) -> Callable:
        handler = self.handler = super().get_route_handler()
        _ROUTES[self.path] = self
        field = self.body_field
        model = getattr(getattr(field, "field_info", None), "annotation", None)
        if (field is None or isinstance(field.field_info, params.Form)
                or not (isinstance(model, type) and issubclass(model, BaseModel))):
            return handler          # no JSON body (a form is FastAPI's to parse)
        twin = (self.openapi_extra or {}).get(UPLOAD)
        check: RawCheck | None = getattr(self.endpoint, "check_first", None)

        async def route(request: Request):
            media = media_type(request)
            if twin is not None and media == "multipart/form-data":
                return await _twin(twin)(request)
            if media != "application/json" and not media.endswith("+json"):
                raise UnsupportedMediaType(
                    "expected application/json" + (" or multipart/form-data" if twin else ""),
                    {"content_type": request.headers.get("content-type", "")[:100]})
            body = await request.body()
            settings = request.app.state.settings
            if check is not None:
                await asyncio.to_thread(check, request, body)
            # Starlette's Request.json() returns this: FastAPI then takes the model as is
            if len(body) <= INLINE_BYTES:
                request._json = parse_json(model, body, settings)
            else:
                request._json = await asyncio.to_thread(parse_json, model, body, settings)
            return await handler(request)

        return route
