"""Plans as answers: a query's points as cells (and back to metres in errors), the fields of
a found path within the answer's point budget, and a failed row."""
from __future__ import annotations

import base64
from dataclasses import dataclass, field
from typing import Any

from planner_core import Grid, PlanningError
from planner_core.answers import plan_json
from planner_core.errors import GoalOutsideMap, StartOutsideMap
from planner_core.frames import Snapped, check_theta, to_cell
from planner_core.planning import PlanResult

from .budgets import AnswerBudget
from .errors import error_of
from .schemas import ErrorRow


def b64(data: bytes) -> str:
    return base64.b64encode(data).decode("ascii")


def answer(res: PlanResult, grid: Grid, compress: bool, budget: AnswerBudget,
           expanded: bool = False, query: "Points | None" = None) -> dict[str, Any]:
    """The fields of a :class:`PlanAnswer`, within the answer's point budget."""
    body = plan_json(res, grid, compress=compress, expanded=expanded, take=budget.take,
                     goal_theta=None if query is None else query.goal_theta)
    if query is not None and query.snapped:
        body["snapped"] = [s.as_dict() for s in query.snapped]
    return body


@dataclass
class Points:
    """A query's start and goal as cells, how they snapped (frame ``map``) and the goal's
    heading."""
    start: tuple[int, int]
    goal: tuple[int, int]
    snapped: list[Snapped]
    goal_theta: float | None
    frame: str
    #: the points as given (metres in frame ``map``)
    given: dict[str, dict] = field(default_factory=dict)

    @classmethod
    def of(cls, grid: Grid, start: dict, goal: dict, frame: str,
           prefix: str = "") -> "Points":
        s, ss = to_cell(grid, start["x"], start["y"], frame, prefix + "start")
        g, gs = to_cell(grid, goal["x"], goal["y"], frame, prefix + "goal")
        return cls(s, g, [x for x in (ss, gs) if x is not None and x.distance_m > 1e-9],
                   check_theta(goal.get("theta"), prefix + "goal"), frame,
                   {"start": {"x": start["x"], "y": start["y"]},
                    "goal": {"x": goal["x"], "y": goal["y"]}})


def in_metres(e: PlanningError, points: Points) -> PlanningError:
    """An error of a metre query about its start or goal, saying so in metres: the point
    as given (``details.start_m`` / ``goal_m``) beside the cell it fell in."""
    if points.frame != "map":
        return e
    which = [w for w in ("start", "goal") if w in e.details]
    if isinstance(e, (StartOutsideMap, GoalOutsideMap)):
        w = "start" if isinstance(e, StartOutsideMap) else "goal"
        cell = points.start if w == "start" else points.goal
        return type(e)(f"the {w} is outside the map (it falls in cell {cell})",
                       {**e.details, "frame": "map", f"{w}_m": points.given[w]})
    if not which:
        return e
    metres = "; ".join(f"the {w} ({points.given[w]['x']:g}, {points.given[w]['y']:g}) m "
                       f"falls in cell {points.start if w == 'start' else points.goal}"
                       for w in which)
    return type(e)(f"{e.message} ({metres})",
                   {**e.details, "frame": "map", **{f"{w}_m": points.given[w] for w in which}})


def error_row(e: PlanningError, algorithm: str | None = None) -> ErrorRow:
    return ErrorRow(algorithm=algorithm, error=error_of(e)["error"])
