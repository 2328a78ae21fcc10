"""The shapes of the service's answers, as typed dicts (the OpenAPI document at
``/openapi.json`` has every field with its description)."""
from __future__ import annotations

from typing import Any, Literal, NotRequired, TypedDict


class Point(TypedDict):
    x: int
    y: int


class WorldPoint(TypedDict):
    x: float
    y: float


class Pose(TypedDict):
    x: float
    y: float
    theta: float


class PlanMetrics(TypedDict):
    planning_time_ms: float
    length: float
    length_m: float | None
    grid_path_length: float
    expanded_nodes: int
    waypoints: int
    turns_ge_45: int


class PlanAnswer(TypedDict):
    status: Literal["ok"]
    algorithm: str
    path: list[Point]
    metrics: PlanMetrics
    optimal: bool
    suboptimality_bound: float | None
    options: dict[str, Any]
    world_path: NotRequired[list[WorldPoint]]
    poses: NotRequired[list[Pose]]
    grid_path: NotRequired[list[Point]]
    snapped: NotRequired[list[dict[str, Any]]]
    map_id: NotRequired[str]
    overlay_png: NotRequired[str]
    vda5050: NotRequired[dict[str, Any]]


class ErrorInfo(TypedDict):
    code: str
    message: str
    details: dict[str, Any]
    request_id: NotRequired[str]


class ErrorRow(TypedDict):
    status: Literal["error"]
    error: ErrorInfo
    algorithm: NotRequired[str]


class Results(TypedDict):
    results: list[PlanAnswer | ErrorRow]
    overlay_png: NotRequired[str]


class CostMatrix(TypedDict):
    costs: list[list[float | None]]
    reasons: list[list[str | None]]
    sources: list[dict[str, float]]
    targets: list[dict[str, float]]
    source_errors: list[ErrorInfo | None]
    target_errors: list[ErrorInfo | None]
    expanded_nodes: int
    planning_time_ms: float
    costs_m: NotRequired[list[list[float | None]]]


class FleetMetrics(TypedDict):
    sum_of_costs: int
    sum_of_loss: int
    makespan: int
    lower_bound: int
    planning_time_ms: float
    first_solution_ms: float
    optimal: bool
    suboptimality_bound: float


class FleetRobotPlan(TypedDict):
    id: str
    arrival: int
    waypoints: list[dict[str, int]]
    depends_on: list[list[dict[str, Any]]]
    path: NotRequired[list[dict[str, int]]]
    world_path: NotRequired[list[dict[str, float]]]
    world_waypoints: NotRequired[list[dict[str, float]]]
    poses: NotRequired[list[dict[str, float]]]


class FleetPlan(TypedDict):
    status: Literal["ok"]
    algorithm: str
    robots: list[FleetRobotPlan]
    metrics: FleetMetrics
    grid: dict[str, Any]
    options: dict[str, Any]
    stats: dict[str, int]
    vda5050: NotRequired[dict[str, Any]]


class Assignment(TypedDict):
    assignments: list[dict[str, Any]]
    total_cost: float
    unassigned_robots: list[str]
    unassigned_tasks: list[str]
    costs: list[list[float | None]]
    robot_errors: list[ErrorInfo | None]
    task_errors: list[ErrorInfo | None]
    plan: NotRequired[FleetPlan]


class MapInfo(TypedDict):
    map_id: str
    bundled: bool
    width: int
    height: int
    name: NotRequired[str | None]
    resolution: NotRequired[float | None]
    origin: NotRequired[dict[str, float] | None]


class MapList(TypedDict):
    maps: list[MapInfo]
    next_cursor: str | None


class Job(TypedDict):
    job_id: str
    kind: str
    status: Literal["queued", "running", "done", "failed", "cancelled"]
    progress: dict[str, int]
    created_at: float
    result: NotRequired[dict[str, Any]]
    error: NotRequired[ErrorInfo]
