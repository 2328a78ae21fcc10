"""The library's exceptions: one class per error code, Nav2-style (the code is a class
attribute, so a search for ``GOAL_OCCUPIED`` finds where it is raised).

Every class derives from :class:`PlanningError`, which carries ``code``, ``message`` and
``details`` (a JSON-serialisable dict). The service maps codes to HTTP statuses; the library
knows nothing of HTTP.
"""
from __future__ import annotations

from typing import Any, ClassVar


class PlanningError(Exception):
    """A request the planner cannot answer with a path."""

    code: ClassVar[str] = "PLANNING_ERROR"

    def __init__(self, message: str, details: dict[str, Any] | None = None):
        super().__init__(message)
        self.message = message
        self.details = details or {}

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.message!r}, {self.details!r})"


class StartOutsideMap(PlanningError):
    code = "START_OUTSIDE_MAP"


class GoalOutsideMap(PlanningError):
    code = "GOAL_OUTSIDE_MAP"


class StartOccupied(PlanningError):
    code = "START_OCCUPIED"


class GoalOccupied(PlanningError):
    code = "GOAL_OCCUPIED"


class NoValidPath(PlanningError):
    code = "NO_VALID_PATH"


class Timeout(PlanningError):
    """The planning budget (``timeout_ms`` or ``max_expansions``) was spent."""
    code = "TIMEOUT"


class InvalidPlanner(PlanningError):
    code = "INVALID_PLANNER"


class InvalidMap(PlanningError):
    code = "INVALID_MAP"


class InvalidRequest(PlanningError):
    code = "INVALID_REQUEST"


class MapTooLarge(PlanningError):
    code = "MAP_TOO_LARGE"


class RobotsShareCell(PlanningError):
    """Two robots of a fleet start, or end, on one cell (details name both)."""
    code = "ROBOTS_SHARE_CELL"


class TooManyRobots(PlanningError):
    code = "TOO_MANY_ROBOTS"


class FleetUnsolved(PlanningError):
    """An incomplete fleet solver (pibt, prioritized) found no conflict-free plan."""
    code = "FLEET_UNSOLVED"


class ObservationConflict(InvalidRequest):
    """Observed robot states of a fleet session that cannot all be true (the session is
    left unchanged)."""
    code = "OBSERVATION_CONFLICT"


class StepConflict(PlanningError):
    """A fleet session step that is not the session's next (details: ``reason`` stale or
    ahead), or a change of the session in flight."""
    code = "STEP_CONFLICT"


#: every code the library raises, with its class
ERRORS: dict[str, type[PlanningError]] = {
    cls.code: cls for cls in (StartOutsideMap, GoalOutsideMap, StartOccupied, GoalOccupied,
                              NoValidPath, Timeout, InvalidPlanner, InvalidMap,
                              InvalidRequest, MapTooLarge, RobotsShareCell, TooManyRobots,
                              FleetUnsolved, ObservationConflict, StepConflict)}
