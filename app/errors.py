"""One error shape for every non-2xx answer: ``{"error": {"code", "message", "details"}}``.

The library's errors (:mod:`planner_core.errors`) and the service's own (below) each name
their code as a class attribute; :data:`STATUS` gives every code's HTTP status.
"""
from __future__ import annotations

import logging
import math
from typing import Any, ClassVar

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from planner_core.errors import ERRORS as LIBRARY_ERRORS, PlanningError

log = logging.getLogger("planner")


class ApiError(Exception):
    """An error the service answers with; subclasses name the code."""

    code: ClassVar[str] = "INTERNAL"

    def __init__(self, message: str, details: dict[str, Any] | None = None,
                 headers: dict[str, str] | None = None):
        super().__init__(message)
        self.message, self.details, self.headers = message, details or {}, headers


class PayloadTooLarge(ApiError):
    code = "PAYLOAD_TOO_LARGE"


class AnswerTooLarge(ApiError):
    """The answer would pass the service's limit on path points."""
    code = "ANSWER_TOO_LARGE"


class UnknownMap(ApiError):
    code = "UNKNOWN_MAP"


class ReadOnlyMap(ApiError):
    code = "READ_ONLY_MAP"


class Unauthorized(ApiError):
    code = "UNAUTHORIZED"


class Overloaded(ApiError):
    code = "OVERLOADED"

    def __init__(self, message: str, details: dict[str, Any] | None = None,
                 retry_after: int = 1):
        super().__init__(message, details, {"Retry-After": str(retry_after)})


class NotReady(ApiError):
    """The kernels a request needs are still compiling (the service's warm-up)."""
    code = "NOT_READY"

    def __init__(self, message: str, details: dict[str, Any] | None = None,
                 retry_after: int = 2):
        super().__init__(message, details, {"Retry-After": str(retry_after)})


class NotFound(ApiError):
    code = "NOT_FOUND"


class MethodNotAllowed(ApiError):
    code = "METHOD_NOT_ALLOWED"


class UnsupportedMediaType(ApiError):
    code = "UNSUPPORTED_MEDIA_TYPE"


class RequestTimeout(ApiError):
    """The client did not send its request body in time."""
    code = "REQUEST_TIMEOUT"


class StorageFull(ApiError):
    """A write failed for lack of space (disk full, file size limit)."""
    code = "STORAGE_FULL"


class MapVersionConflict(ApiError):
    """An edit made on a version that is no longer the latest (``if_version``)."""
    code = "MAP_VERSION_CONFLICT"


class StoreUnavailable(ApiError):
    """The shared map store cannot be reached (writes, and reads of maps not in memory)."""
    code = "STORE_UNAVAILABLE"

    def __init__(self, message: str, details: dict[str, Any] | None = None):
        super().__init__(message, details, {"Retry-After": "2"})


class QuotaExceeded(ApiError):
    """The map store's count or byte quota is reached."""
    code = "QUOTA_EXCEEDED"


class Internal(ApiError):
    code = "INTERNAL"


#: every code the service can answer with, and its HTTP status
STATUS: dict[str, int] = {
    **{code: 422 for code in LIBRARY_ERRORS},
    "MAP_TOO_LARGE": 413,
    "TOO_MANY_ROBOTS": 413,
    PayloadTooLarge.code: 413,
    AnswerTooLarge.code: 422,
    UnknownMap.code: 404,
    ReadOnlyMap.code: 409,
    MapVersionConflict.code: 409,
    StoreUnavailable.code: 503,
    Unauthorized.code: 401,
    Overloaded.code: 503,
    NotReady.code: 503,
    NotFound.code: 404,
    "UNKNOWN_FLEET": 404,
    "STEP_CONFLICT": 409,
    "OBSERVATION_CONFLICT": 422,
    MethodNotAllowed.code: 405,
    UnsupportedMediaType.code: 415,
    RequestTimeout.code: 408,
    StorageFull.code: 507,
    QuotaExceeded.code: 507,
    Internal.code: 500,
}


def json_safe(v: Any, depth: int = 0) -> Any:
    """``v`` with non-finite floats as strings and anything exotic as a short repr, so an
    error body always serialises (details echo what the client sent)."""
    if isinstance(v, float):
        return v if math.isfinite(v) else str(v)
    if v is None or isinstance(v, (bool, int)):
        return v
    if isinstance(v, str):
        return v[:1000]
    if depth > 8:
        return repr(v)[:100]
    if isinstance(v, dict):
        return {str(k)[:100]: json_safe(x, depth + 1) for k, x in list(v.items())[:50]}
    if isinstance(v, (list, tuple)):
        return [json_safe(x, depth + 1) for x in list(v)[:50]]
    return repr(v)[:200]


def error_body(code: str, message: str, details: dict[str, Any] | None = None,
               request_id: str | None = None) -> dict:
    body = {"code": code, "message": str(message)[:1000], "details": json_safe(details or {})}
    if request_id is not None:
        body["request_id"] = request_id
    return {"error": body}


def error_of(e: PlanningError | ApiError) -> dict:
    """The body of a library or service error."""
    return error_body(e.code, e.message, e.details)


def error_response(request: Request, code: str, message: str,
                   details: dict[str, Any] | None = None,
                   headers: dict[str, str] | None = None) -> JSONResponse:
    """The error answer, with the request's id, and the code noted for the metrics."""
    state = request.scope.setdefault("state", {})
    state["error_code"] = code
    return JSONResponse(error_body(code, message, details, state.get("request_id")),
                        status_code=STATUS[code], headers=headers)


def validation_details(errors: list[dict]) -> dict:
    """Pydantic errors made JSON-safe and short."""
    out = [{"loc": [str(p) for p in err.get("loc", ())], "msg": str(err.get("msg"))[:200],
            "type": str(err.get("type"))} for err in errors[:20]]
    return {"errors": out, "count": len(errors)}


def install(app: FastAPI) -> None:
    """Route every failure to the one error shape. (Anything unexpected is caught by
    :class:`app.middleware.NeverRaise`, outside the app, which also keeps the connection
    usable.)"""

    @app.exception_handler(ApiError)
    async def _api(request: Request, e: ApiError):
        return error_response(request, e.code, e.message, e.details, e.headers)

    @app.exception_handler(PlanningError)
    async def _planning(request: Request, e: PlanningError):
        return error_response(request, e.code, e.message, e.details)

    @app.exception_handler(RequestValidationError)
    async def _validation(request: Request, e: RequestValidationError):
        return error_response(request, "INVALID_REQUEST",
                              "the request does not match the schema",
                              validation_details(e.errors()))

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, e: StarletteHTTPException):
        code = {404: NotFound.code, 405: MethodNotAllowed.code, 413: PayloadTooLarge.code,
                415: UnsupportedMediaType.code}.get(e.status_code, "INVALID_REQUEST")
        return error_response(request, code, str(e.detail), {"path": request.url.path[:200]})
