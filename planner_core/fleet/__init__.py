"""Fleet planning: conflict-free timed paths for many robots on one map, their execution
dependencies, and task allocation.

>>> from planner_core.fleet import plan_fleet
>>> fp = plan_fleet(grid, [("r1", (1, 1), (9, 9)), ("r2", (9, 9), (1, 1))])
>>> fp.paths, fp.metrics.sum_of_costs, fp.execution.depends_on

Modules: :mod:`.graph` (the graph robots move on), :mod:`.pibt`, :mod:`.lacam`,
:mod:`.scatter`, :mod:`.refine` (LNS and prioritized planning), :mod:`.spacetime`
(space-time A*), :mod:`.cbs`, :mod:`.solvers` (the catalogue), :mod:`.adg` (execution),
:mod:`.validate` (an independent checker), :mod:`.assign` (task allocation).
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
