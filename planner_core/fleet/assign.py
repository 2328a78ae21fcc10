"""Task allocation: the assignment of robots to tasks with the least total travel cost.

Costs come from the cost matrix (:func:`planner_core.cost_matrix.cost_matrix`, one search
per robot, 4-connected as fleets move); the assignment from scipy's
``linear_sum_assignment`` (the Hungarian method's modern form). Pairs with no path are
never assigned: they cost more than every reachable pair together, so the solver first
assigns as many reachable pairs as it can, then the cheapest such set. With more robots
than tasks (or the reverse), the ones left over are named.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..budget import Deadline
from ..cost_matrix import CostMatrix, RowMapper, cost_matrix
from ..errors import InvalidRequest
from ..grid import Grid

#: the cost-matrix options an assignment honours (fleets move on 4 neighbours)
ASSIGN_OPTIONS = ("allow_unknown", "unknown_cost", "inflation_radius", "robot_radius_m",
                  "max_expansions", "timeout_ms")


@dataclass
class Assignment:
    """``pairs``: ``(robot index, task index, cost in cells)``, by robot."""
    pairs: list[tuple[int, int, float]]
    total_cost: float
    unassigned_robots: list[int]
    unassigned_tasks: list[int]
    matrix: CostMatrix


def assign_tasks(grid: Grid, robots: Sequence, tasks: Sequence, *,
                 map_rows: RowMapper | None = None, deadline: Deadline | None = None,
                 **options: Any) -> Assignment:
    """Assign ``tasks`` (cells ``(x, y)``) to ``robots`` (their cells) at least total
    cost, the cost matrix within ``timeout_ms`` or ``deadline``."""
    from scipy.optimize import linear_sum_assignment

    unsupported = sorted(set(options) - set(ASSIGN_OPTIONS))
    if unsupported:
        raise InvalidRequest(f"an assignment cannot use {', '.join(unsupported)}",
                             {"unsupported": unsupported, "supported": list(ASSIGN_OPTIONS)})
    m = cost_matrix(grid, robots, tasks, map_rows=map_rows, deadline=deadline,
                    connectivity=4, **options)
    costs = np.array([[np.inf if c is None else c for c in row] for row in m.costs],
                     np.float64).reshape(len(robots), len(tasks))
    finite = np.isfinite(costs)
    pairs: list[tuple[int, int, float]] = []
    if finite.any():
        weights = np.where(finite, costs, costs[finite].sum() + 1.0)
        rows, cols = linear_sum_assignment(weights)
        pairs = [(int(r), int(c), float(costs[r, c])) for r, c in zip(rows, cols)
                 if finite[r, c]]
    used_r = {r for r, _, _ in pairs}
    used_t = {t for _, t, _ in pairs}
    return Assignment(pairs, float(sum(c for _, _, c in pairs)),
                      [i for i in range(len(robots)) if i not in used_r],
                      [j for j in range(len(tasks)) if j not in used_t], m)
