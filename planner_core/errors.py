"""The one exception of the library, with Nav2-style error codes."""
from __future__ import annotations

from typing import Any

#: every code a planning call can raise, with the HTTP status the service maps it to
ERROR_STATUS: dict[str, int] = {
    "START_OUTSIDE_MAP": 422,
    "GOAL_OUTSIDE_MAP": 422,
    "START_OCCUPIED": 422,
    "GOAL_OCCUPIED": 422,
    "NO_VALID_PATH": 422,
    "TIMEOUT": 422,
    "INVALID_PLANNER": 422,
    "INVALID_MAP": 422,
    "INVALID_REQUEST": 422,
    "MAP_TOO_LARGE": 413,
}


class PlanningError(Exception):
    """A request the planner cannot answer with a path.

    ``code`` is one of :data:`ERROR_STATUS`; ``details`` is a JSON-serialisable dict.
    """

    def __init__(self, code: str, message: str, details: dict[str, Any] | None = None):
        if code not in ERROR_STATUS:
            raise ValueError(f"unknown error code {code!r}")
        super().__init__(message)
        self.code = code
        self.message = message
        self.details = details or {}

    def __repr__(self) -> str:
        return f"PlanningError({self.code!r}, {self.message!r}, {self.details!r})"
