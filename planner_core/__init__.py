"""planner_core: grid path planning for mobile robots, usable without the web service.

>>> from planner_core import Grid, plan
>>> res = plan(Grid(blocked), start=(0, 0), goal=(9, 9), algorithm="astar")
"""
from .algorithms import ALGORITHMS
from .cost_matrix import CostMatrix, cost_matrix
from .errors import (GoalOccupied, GoalOutsideMap, InvalidMap, InvalidPlanner, InvalidRequest,
                     MapTooLarge, NoValidPath, PlanningError, StartOccupied, StartOutsideMap,
                     Timeout)
from .grid import Grid
from .planning import PlanResult, plan

__all__ = ["ALGORITHMS", "CostMatrix", "GoalOccupied", "GoalOutsideMap", "Grid", "InvalidMap",
           "InvalidPlanner", "InvalidRequest", "MapTooLarge", "NoValidPath", "PlanResult",
           "PlanningError", "StartOccupied", "StartOutsideMap", "Timeout", "cost_matrix",
           "plan"]
