"""planner_core: grid path planning for mobile robots, usable without the web service.

>>> from planner_core import Grid, plan
>>> res = plan(Grid(blocked), start=(0, 0), goal=(9, 9), algorithm="astar")
"""
from .algorithms import ALGORITHMS
from .errors import PlanningError
from .grid import Grid
from .planning import PlanResult, plan

__all__ = ["ALGORITHMS", "Grid", "PlanResult", "PlanningError", "plan"]
