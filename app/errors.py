"""One error shape for every non-2xx answer: ``{"error": {"code", "message", "details"}}``."""
from __future__ import annotations

import logging
import math
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

from planner_core import PlanningError
from planner_core.errors import ERROR_STATUS

log = logging.getLogger("planner")

#: codes the service adds to the library's, with their HTTP status
SERVICE_STATUS = {
    "PAYLOAD_TOO_LARGE": 413,
    "UNKNOWN_MAP": 404,
    "READ_ONLY_MAP": 409,
    "UNAUTHORIZED": 401,
    "OVERLOADED": 503,
    "NOT_FOUND": 404,
    "METHOD_NOT_ALLOWED": 405,
    "UNSUPPORTED_MEDIA_TYPE": 415,
    "INTERNAL": 500,
}
STATUS = {**ERROR_STATUS, **SERVICE_STATUS}


class ApiError(Exception):
    """An error the service answers with; ``code`` picks the HTTP status."""

    def __init__(self, code: str, message: str, details: dict[str, Any] | None = None,
                 headers: dict[str, str] | None = None):
        super().__init__(message)
        self.code, self.message, self.details = code, message, details or {}
        self.headers = headers


def json_safe(v: Any, depth: int = 0) -> Any:
    """``v`` with non-finite floats as strings and anything exotic as a short repr, so an
    error body always serialises (details echo what the client sent)."""
    if isinstance(v, float):
        return v if math.isfinite(v) else str(v)
    if v is None or isinstance(v, (str, int, bool)):
        return v
    if depth > 8:
        return repr(v)[:100]
    if isinstance(v, dict):
        return {str(k)[:100]: json_safe(x, depth + 1) for k, x in list(v.items())[:50]}
    if isinstance(v, (list, tuple)):
        return [json_safe(x, depth + 1) for x in list(v)[:50]]
    return repr(v)[:200]


def error_body(code: str, message: str, details: dict[str, Any] | None = None) -> dict:
    return {"error": {"code": code, "message": str(message)[:1000],
                      "details": json_safe(details or {})}}


def error_response(code: str, message: str, details: dict[str, Any] | None = None,
                   headers: dict[str, str] | None = None) -> JSONResponse:
    return JSONResponse(error_body(code, message, details), status_code=STATUS[code],
                        headers=headers)


def from_planning_error(e: PlanningError) -> dict:
    return error_body(e.code, e.message, e.details)


def validation_details(errors: list[dict]) -> dict:
    """Pydantic errors made JSON-safe and short."""
    out = []
    for err in errors[:20]:
        out.append({"loc": [str(p) for p in err.get("loc", ())], "msg": str(err.get("msg"))[:200],
                    "type": str(err.get("type"))})
    return {"errors": out, "count": len(errors)}


def install(app: FastAPI) -> None:
    """Route every failure to the one error shape."""

    @app.exception_handler(ApiError)
    async def _api(request: Request, e: ApiError):
        return error_response(e.code, e.message, e.details, e.headers)

    @app.exception_handler(PlanningError)
    async def _planning(request: Request, e: PlanningError):
        return error_response(e.code, e.message, e.details)

    @app.exception_handler(RequestValidationError)
    async def _validation(request: Request, e: RequestValidationError):
        return error_response("INVALID_REQUEST", "the request does not match the schema",
                              validation_details(e.errors()))

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Request, e: StarletteHTTPException):
        code = {404: "NOT_FOUND", 405: "METHOD_NOT_ALLOWED", 413: "PAYLOAD_TOO_LARGE",
                415: "UNSUPPORTED_MEDIA_TYPE"}.get(e.status_code, "INVALID_REQUEST")
        return error_response(code, str(e.detail), {"path": request.url.path[:200]})

    @app.exception_handler(Exception)
    async def _internal(request: Request, e: Exception):
        log.exception("unhandled error on %s", request.url.path)
        return error_response("INTERNAL", "internal error", {"type": type(e).__name__})
