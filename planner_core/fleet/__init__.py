"""Fleet planning: conflict-free timed paths for many robots on one map, their execution
dependencies, and task allocation.

>>> import numpy as np
>>> from planner_core import Grid
>>> from planner_core.fleet import plan_fleet
>>> grid = Grid(np.zeros((10, 10), bool))            # two robots swap ends of a row
>>> fp = plan_fleet(grid, [("r1", (1, 1), (8, 1)), ("r2", (8, 1), (1, 1))], "cbs")
>>> fp.metrics.lower_bound, fp.metrics.sum_of_costs, fp.metrics.optimal
(14, 16, True)
>>> len(fp.execution.waypoints), fp.cells(0)[0].tolist()
(2, [1, 1])

Modules: the shared primitives :mod:`.graph` (the graph robots move on and its distance
tables), :mod:`.hashtable`, :mod:`.occupancy` (who is where when), :mod:`.conflicts` (the
robot model's rules), :mod:`.paths`, :mod:`.rng`; the solvers :mod:`.pibt`,
:mod:`.lacam`, :mod:`.scatter`, :mod:`.lns`, :mod:`.prioritized`, :mod:`.spacetime`
(space-time A*), :mod:`.cbs`, and :mod:`.solvers` (the catalogue); :mod:`.adg`
(execution), :mod:`.validate` (an independent checker), :mod:`.assign` (task
allocation).
"""
from .plan import (
                   FLEET_OPTIONS_SCHEMA,
                   FleetMetrics,
                   FleetPlan,
                   FleetRobot,
                   parse_fleet_options,
                   plan_fleet,
)
from .solvers import FLEET_ALGORITHMS
from .validate import validate_fleet

__all__ = ["FLEET_ALGORITHMS", "FLEET_OPTIONS_SCHEMA", "FleetMetrics", "FleetPlan",
           "FleetRobot", "parse_fleet_options", "plan_fleet", "validate_fleet"]
