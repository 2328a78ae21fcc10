"""Fleet operations: conflict-free plans, task allocation and VDA 5050 order updates. The
library plans; these shape its answers."""
from __future__ import annotations

from typing import Any

import numpy as np

from planner_core.fleet import FleetPlan, plan_fleet
from planner_core.fleet.plan import DEFAULT_TIME_LIMIT_MS
from planner_core.fleet.assign import assign_tasks
from planner_core.frames import Snapped, check_theta, poses, to_cell
from planner_core.grid import Grid
from planner_core.vda5050 import order_update as order_update_of, released_through

from ..errors import AnswerTooLarge, error_of
from ..schemas import (FleetAssignRequest, FleetAssignResponse, FleetPlanRequest,
                       FleetPlanResponse, OrderUpdateRequest, OrderUpdateResponse)
from ..sources import MapSource
from ..vda import header_id, metric_map, vda_order, vda_params, world_point
from .base import Context


#: seconds per path step this service spends after the solver: the execution graph, the
#: answer's points, their validation, JSON and transfer (above what ``planner bench
#: budgets`` measures: docs/BENCHMARKS.md)
ANSWER_S_PER_STEP = 10e-6


#: what a fleet whose answer is too large can do instead
FLEET_HINT = "ask with include_paths: false (waypoints only), or plan fewer robots at once"


def _timed(xy: np.ndarray, steps) -> list[dict]:
    return [{"x": x, "y": y, "t": t} for x, y, t in zip(xy[:, 0].tolist(), xy[:, 1].tolist(),
                                                         steps)]


class _Cells:
    """A fleet request's points as cells, how they snapped, and the goals' headings."""

    def __init__(self, grid: Grid, frame: str):
        self.grid, self.frame = grid, frame
        self.snapped: list[Snapped] = []

    def __call__(self, point: dict, name: str) -> tuple[int, int]:
        cell, snap = to_cell(self.grid, point["x"], point["y"], self.frame, name)
        if snap is not None and snap.distance_m > 1e-9:
            self.snapped.append(snap)
        return cell


def _plan(ctx: Context, grid: Grid, robots: list[tuple], algorithm: str,
          options: dict[str, Any], include_paths: bool) -> FleetPlan:
    ctx.require("grid", "fleet")
    limit = ctx.app.settings.max_answer_points
    per_point = 2 if grid.resolution is not None else 1     # cells, and metres

    def admit(points: np.ndarray, waypoints: np.ndarray) -> None:
        """Refuse at once a fleet whose answer cannot fit: the points and waypoints every
        plan of it holds at least (turns included)."""
        least = per_point * int(waypoints.sum() + (points.sum() if include_paths else 0))
        if least > limit:
            raise AnswerTooLarge(f"the answer would carry at least {least} points, more "
                                 f"than {limit}; {FLEET_HINT}",
                                 {"max_answer_points": limit, "least_points": least})
    return plan_fleet(grid, robots, algorithm, max_robots=ctx.app.settings.max_fleet_robots,
                      reserve_s_per_step=ANSWER_S_PER_STEP, admit=admit,
                      deadline=ctx.time.left(ctx.time.of(options, DEFAULT_TIME_LIMIT_MS)),
                      **options)


def _answer(ctx: Context, fp: FleetPlan, grid: Grid, include_paths: bool, src: MapSource,
            thetas: list[float | None], points: _Cells,
            vda5050: dict | None, ends: list[tuple] | None = None) -> FleetPlanResponse:
    budget = ctx.answer_budget(FLEET_HINT)
    ex = fp.execution
    fg = fp.fleet
    world = grid.resolution is not None
    ids = [r.id for r in fp.robots]
    robots = []
    for i, r in enumerate(fp.robots):
        wp = ex.waypoints[i]
        wp_xy = fg.xy(wp[:, 0])
        budget.take(len(wp) * (2 if world else 1))
        row: dict[str, Any] = {
            "id": r.id, "arrival": len(fp.paths[i]) - 1,
            "waypoints": _timed(wp_xy, wp[:, 1].tolist()),
            "depends_on": [[{"robot": ids[j], "waypoint": m} for j, m in deps]
                           for deps in ex.depends_on[i]]}
        if world:
            row["world_waypoints"] = _timed(fg.world(wp_xy), wp[:, 1].tolist())
            row["poses"] = [{**p, "t": t} for p, t in zip(
                _poses(fg, wp_xy, thetas[i]), wp[:, 1].tolist())]
        if include_paths:
            cells = fp.cells(i)
            budget.take(len(cells) * (2 if world else 1))
            steps = range(len(cells))
            row["path"] = _timed(cells, steps)
            if fp.headings is not None:
                for point, h in zip(row["path"], fp.headings[i].tolist()):
                    point["heading"] = h
            if world:
                row["world_path"] = _timed(fg.world(cells), steps)
        robots.append(row)
    map_id = src.map_id
    body: dict[str, Any] = {"map_version": src.version} if src.version else {}
    if points.snapped:
        body["snapped"] = [x.as_dict() for x in points.snapped]
    if vda5050 is not None:
        body["vda5050"] = {"orders": _orders(ctx, fp, grid, robots, vda5050, map_id, ends)}
    return FleetPlanResponse(
        algorithm=fp.algorithm, robots=robots, metrics=fp.metrics.as_dict(),
        grid={"width": fg.width, "height": fg.height, "cells_per_side": fg.factor,
              "cell_size_m": None if fg.factor == 1 or grid.resolution is None
              else fg.factor * grid.resolution},
        options=fp.options.as_dict(), stats=fp.stats, map_id=map_id, **body)


def _poses(fg, xy: np.ndarray, theta: float | None) -> list[dict]:
    """Poses of fleet cells (centres of robot-sized cells included)."""
    world = fg.world(xy)
    fine = fg.grid.from_world(world[:, 0], world[:, 1])
    return poses(fg.grid, np.stack(fine, -1) - 0.5, theta)


def _orders(ctx: Context, fp: FleetPlan, grid: Grid, robots: list[dict], params: dict,
            map_id: str | None, ends: list[tuple]) -> list[dict]:
    """One VDA 5050 order per robot (``ends``: its real start and goal in metres): the
    base runs up to the first waypoint that waits on another robot; ``hold`` lists, per
    horizon node, the other robots' node sequence ids (2 x waypoint) that release it.
    Actions with an ``actionId`` get the robot's id appended (ids are unique)."""
    out = []
    cell_m = fp.fleet.factor * grid.resolution
    for row, (start, goal) in zip(robots, ends):
        deps = row["depends_on"]
        first = next((k for k, d in enumerate(deps) if d), len(deps))
        order_params = {**params, "orderId": f"{params['orderId']}-{row['id']}"}
        for key in ("startActions", "goalActions"):
            order_params[key] = [{**a, "actionId": f"{a['actionId']}-{row['id']}"}
                                 if a.get("actionId") else a for a in params.get(key, ())]
        out.append({
            "robot": row["id"],
            "order": vda_order(grid, [{k: p[k] for k in ("x", "y", "theta")}
                                      for p in row["poses"]], order_params, map_id,
                               header_id(ctx.app.store, params, row["id"], ctx.caller),
                               start, goal, serial=row["id"], released=first - 1,
                               cell_m=cell_m),
            "hold": [{"nodeSequenceId": 2 * k,
                      "until": [{"serialNumber": d["robot"],
                                 "nodeSequenceId": 2 * d["waypoint"]} for d in dk]}
                     for k, dk in enumerate(deps) if dk]})
    return out


def order_update(req: OrderUpdateRequest, ctx: Context) -> OrderUpdateResponse:
    """The order update that releases the horizon nodes whose holds ``progress`` meets."""
    prev = req.order          # checked by its model: what follows is bounded by its nodes
    seq = [n.sequenceId for n in prev.nodes]
    base_end = max((n.sequenceId for n in prev.nodes if n.released), default=seq[0])
    hold = [h.model_dump() for h in req.hold]
    through = released_through(hold, req.progress, base_end, seq)
    update = None
    if through > base_end:
        update = order_update_of(prev.model_dump(), through, header_id=header_id(
            ctx.app.store, {"manufacturer": prev.manufacturer}, prev.serialNumber,
            ctx.caller))
    waits = {h["nodeSequenceId"]: h["until"] for h in hold}
    waiting = [u for u in waits.get(through + 2, ())
               if req.progress.get(u["serialNumber"], -1) < u["nodeSequenceId"]]
    return OrderUpdateResponse(order=update, released_through=through, waiting_for=waiting)


def fleet_plan(req: FleetPlanRequest, ctx: Context) -> FleetPlanResponse:
    vda5050 = vda_params(req)
    src = MapSource.of(req)
    grid = ctx.app.maps.resolve(src)
    if vda5050 is not None:
        metric_map(grid)
    cells = _Cells(grid, req.frame)
    robots = [(r.id, cells(r.start, f"robots[{r.id}].start"),
               cells(r.goal, f"robots[{r.id}].goal"), r.heading or 0) for r in req.robots]
    thetas = [check_theta(r.goal.get("theta"), f"robots[{r.id}].goal") for r in req.robots]
    fp = _plan(ctx, grid, robots, req.algorithm, req.options, req.include_paths)
    ends = None if vda5050 is None else [
        (world_point(grid, r.start, req.frame), world_point(grid, r.goal, req.frame))
        for r in req.robots]
    return _answer(ctx, fp, grid, req.include_paths, src, thetas, cells, vda5050, ends)


def fleet_assign(req: FleetAssignRequest, ctx: Context) -> FleetAssignResponse:
    """The assignment of least total cost (its cost-matrix rows on the bulk threads), and
    with ``plan`` the fleet planned to it; ``time_limit_ms`` bounds both together."""
    ctx.require("grid", *(("fleet",) if req.plan else ()))
    options = req.options
    src = MapSource.of(req)
    grid = ctx.app.maps.resolve(src)
    cost_opts = {k: options[k] for k in ("robot_radius_m", "allow_unknown")
                 if options.get(k) is not None}
    cells = _Cells(grid, req.frame)
    starts = [cells(r.start, f"robots[{r.id}].start") for r in req.robots]
    goals = [cells(t.goal, f"tasks[{t.id}].goal") for t in req.tasks]
    a = assign_tasks(grid, starts, goals, map_rows=ctx.map_rows,
                     deadline=ctx.time.left(ctx.time.of(options, DEFAULT_TIME_LIMIT_MS)),
                     **cost_opts)
    res = grid.resolution
    body: dict[str, Any] = {
        "assignments": [{"robot": req.robots[r].id, "task": req.tasks[t].id, "cost": c,
                         **({"cost_m": c * res} if res is not None else {})}
                        for r, t, c in a.pairs],
        "total_cost": a.total_cost,
        "unassigned_robots": [req.robots[i].id for i in a.unassigned_robots],
        "unassigned_tasks": [req.tasks[j].id for j in a.unassigned_tasks],
        "costs": a.matrix.costs,
        "robot_errors": [None if e is None else error_of(e)["error"]
                         for e in a.matrix.source_errors],
        "task_errors": [None if e is None else error_of(e)["error"]
                        for e in a.matrix.target_errors]}
    if res is not None:
        body["total_cost_m"] = a.total_cost * res
    if cells.snapped:
        body["snapped"] = [x.as_dict() for x in cells.snapped]
    if req.plan:
        goal_of = {r: t for r, t, _ in a.pairs}
        robots = [(r.id, starts[i], goals[goal_of[i]] if i in goal_of else starts[i])
                  for i, r in enumerate(req.robots)]
        thetas = [check_theta(req.tasks[goal_of[i]].goal.get("theta"), "tasks.goal")
                  if i in goal_of else None for i in range(len(req.robots))]
        fp = _plan(ctx, grid, robots, req.algorithm, options, req.include_paths)
        body["plan"] = _answer(ctx, fp, grid, req.include_paths, src, thetas,
                               _Cells(grid, req.frame), None)
    return FleetAssignResponse(**body)
