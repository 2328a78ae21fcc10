"""planner_core: grid path planning for mobile robots, usable without the web service.

>>> import numpy as np
>>> from planner_core import Grid, plan
>>> blocked = np.zeros((10, 10), bool)
>>> blocked[2:8, 5] = True
>>> res = plan(Grid(blocked), start=(0, 0), goal=(9, 9), algorithm="astar")
>>> res.path[0], res.path[-1], res.metrics.expanded_nodes > 0
((0, 0), (9, 9), True)

The first plan of a process compiles its kernels (seconds; less from numba's cache) before
its budget starts; ``warm()`` compiles them all ahead of time.
"""
from .algorithms import ALGORITHMS
from .cost_matrix import CostMatrix, cost_matrix
from .errors import (GoalOccupied, GoalOutsideMap, InvalidMap, InvalidPlanner, InvalidRequest,
                     MapTooLarge, NoValidPath, PlanningError, StartOccupied, StartOutsideMap,
                     Timeout)
from .formats import load_map_file
from .grid import Grid
from .planning import PlanResult, plan
from .warmers import warm

__all__ = ["ALGORITHMS", "CostMatrix", "GoalOccupied", "GoalOutsideMap", "Grid", "InvalidMap",
           "InvalidPlanner", "InvalidRequest", "MapTooLarge", "NoValidPath", "PlanResult",
           "PlanningError", "StartOccupied", "StartOutsideMap", "Timeout", "cost_matrix",
           "load_map_file", "plan", "warm"]
