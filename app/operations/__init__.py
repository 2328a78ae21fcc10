"""The service's operations, in one table: routes serve them (:mod:`.runner`), and jobs run
the ones ``JOB_KINDS`` names (:mod:`app.jobs`). See :mod:`.base` for what an operation is."""
from __future__ import annotations

from ..schemas import (BatchRequest, CostRequest, FleetAssignRequest,
                       FleetPlanRequest, JOB_KINDS, PlanRequest)
from . import fleet, fleets, jobs, maps, planning
from .base import Context, Created, Operation, Png

_OPERATIONS = [
    # planning
    Operation("plan", planning.plan, inline=planning.plan_inline, request=PlanRequest),
    Operation("plan_upload", planning.plan_upload, prepare=planning.read_plan_upload),
    Operation("compare", planning.compare),
    Operation("plan_batch", planning.batch, admit="bulk", runs="orchestrate",
              request=BatchRequest),
    Operation("cost_matrix", planning.costs, admit="bulk", runs="orchestrate",
              request=CostRequest),
    # fleets
    Operation("fleet_plan", fleet.fleet_plan, admit="bulk", runs="bulk",
              request=FleetPlanRequest, budget="time_limit_ms"),
    Operation("fleet_assign", fleet.fleet_assign, admit="bulk", runs="orchestrate",
              request=FleetAssignRequest, budget="time_limit_ms"),
    Operation("fleet_order_update", fleet.order_update, admit="bulk", runs="bulk"),
    # fleet sessions: a step plans on the bulk threads; the rest is bookkeeping
    Operation("create_fleet", fleets.create_fleet),
    Operation("list_fleets", fleets.list_fleets, admit=None),
    Operation("get_fleet", fleets.get_fleet, admit=None),
    Operation("delete_fleet", fleets.delete_fleet, admit=None),
    Operation("add_errands", fleets.add_errands),
    Operation("list_errands", fleets.list_errands, admit=None),
    Operation("step_fleet", fleets.step_fleet, admit="bulk", runs="bulk",
              budget="budget_ms"),
    Operation("fleet_events", fleets.fleet_events, admit=None),
    Operation("fleet_progress", fleets.progress_fleet, admit=None),
    # maps: writes take a planner slot (they decode and edit), reads do not
    Operation("store_map", maps.store_map),
    Operation("store_map_upload", maps.store_map_upload, prepare=maps.read_map_upload),
    Operation("list_maps", maps.list_maps, admit=None),
    Operation("get_map", maps.get_map, admit=None),
    Operation("get_map_image", maps.get_map_image, admit=None),
    Operation("delete_map", maps.delete_map, admit=None),
    Operation("put_map", maps.put_map),
    Operation("put_map_upload", maps.put_map_upload, prepare=maps.read_put_upload),
    Operation("patch_map", maps.patch_map),
    Operation("list_map_versions", maps.list_map_versions, admit=None),
    Operation("list_zones", maps.list_zones, admit=None),
    Operation("get_zone", maps.get_zone, admit=None),
    Operation("put_zone", maps.put_zone),
    Operation("delete_zone", maps.delete_zone),
    # jobs
    Operation("create_job", jobs.create_job, admit=None),
    Operation("get_job", jobs.get_job, admit=None),
    Operation("cancel_job", jobs.cancel_job, admit=None),
]

#: operation id -> operation
OPERATIONS: dict[str, Operation] = {op.name: op for op in _OPERATIONS}
#: the operations a job may run, by the job kind that names them
JOBS: dict[str, Operation] = {kind: OPERATIONS[name] for kind, name in JOB_KINDS.items()}

__all__ = ["JOBS", "OPERATIONS", "Context", "Created", "Operation", "Png"]
