"""The shapes of the service's answers, as typed dicts, written by
``python -m planner_client.typegen`` from the service's OpenAPI document (``/openapi.json``
has every field with its description). Do not edit by hand."""
from __future__ import annotations

from typing import Any, Literal, NotRequired, TypedDict

After = TypedDict('After', {'action': 'int', 'robot': 'str', 'done': 'int | None'})

AlgorithmInfo = TypedDict('AlgorithmInfo', {
    'id': 'str', 'name': 'str', 'description': 'str', 'optimal': 'bool',
    'any_angle': 'bool', 'suboptimality_bound': 'float | None', 'reference': 'str',
    'defaults': 'dict[str, Any]', 'fixed': 'dict[str, Any]', 'requires': 'dict[str, Any]'})

AlgorithmsResponse = TypedDict('AlgorithmsResponse', {
    'algorithms': 'list[AlgorithmInfo]', 'paper_algorithms': 'list[str]',
    'options': 'OptionVocabulary', 'fleet_algorithms': 'list[FleetAlgorithmInfo]'})

Assigned = TypedDict('Assigned', {'errand': 'str', 'robot': 'str'})

AssignmentOut = TypedDict('AssignmentOut', {
    'robot': 'str', 'task': 'str', 'cost': 'float', 'cost_m': 'NotRequired[float | None]'})

CostResponse = TypedDict('CostResponse', {
    'costs': 'list[list[float | None]]',
    'costs_m': 'NotRequired[list[list[float | None]] | None]',
    'reasons': "list[list[Literal['unreachable', 'source_outside', 'source_occupied', 'target_outside', 'target_occupied'] | None]]",
    'sources': 'list[PointIn]', 'targets': 'list[PointIn]',
    'snapped': 'NotRequired[list[SnappedPoint] | None]',
    'map_version': 'NotRequired[str | None]', 'source_errors': 'list[ErrorInfo | None]',
    'target_errors': 'list[ErrorInfo | None]', 'expanded_nodes': 'int',
    'planning_time_ms': 'float'})

Dependency = TypedDict('Dependency', {'robot': 'str', 'waypoint': 'int'})

ErrandList = TypedDict('ErrandList', {'errands': 'list[ErrandOut]'})

ErrandOut = TypedDict('ErrandOut', {
    'id': 'str', 'status': "Literal['waiting', 'assigned', 'done', 'failed']",
    'cells': 'list[dict[str, Any]]', 'next': 'int', 'priority': 'float',
    'robot': 'NotRequired[str | None]', 'step': 'NotRequired[int]',
    'reason': 'NotRequired[str]'})

ErrandsAnswer = TypedDict('ErrandsAnswer', {
    'accepted': 'list[str]', 'refused': 'list[Refused]'})

ErrorCode = Literal['START_OUTSIDE_MAP', 'GOAL_OUTSIDE_MAP', 'START_OCCUPIED', 'GOAL_OCCUPIED',
        'NO_VALID_PATH', 'TIMEOUT', 'INVALID_PLANNER', 'INVALID_MAP', 'INVALID_REQUEST',
        'MAP_TOO_LARGE', 'ROBOTS_SHARE_CELL', 'TOO_MANY_ROBOTS', 'FLEET_UNSOLVED',
        'OBSERVATION_CONFLICT', 'STEP_CONFLICT', 'PAYLOAD_TOO_LARGE', 'ANSWER_TOO_LARGE',
        'UNKNOWN_MAP', 'READ_ONLY_MAP', 'MAP_VERSION_CONFLICT', 'STORE_UNAVAILABLE',
        'UNAUTHORIZED', 'OVERLOADED', 'NOT_READY', 'NOT_FOUND', 'UNKNOWN_FLEET',
        'METHOD_NOT_ALLOWED', 'UNSUPPORTED_MEDIA_TYPE', 'REQUEST_TIMEOUT', 'STORAGE_FULL',
        'QUOTA_EXCEEDED', 'INTERNAL']

ErrorInfo = TypedDict('ErrorInfo', {
    'code': 'ErrorCode', 'message': 'str', 'details': 'NotRequired[dict[str, Any]]',
    'request_id': 'NotRequired[str | None]'})

ErrorRow = TypedDict('ErrorRow', {
    'status': "NotRequired[Literal['error']]", 'algorithm': 'NotRequired[str | None]',
    'error': 'ErrorInfo'})

ExpandedMask = TypedDict('ExpandedMask', {
    'encoding': "NotRequired[Literal['bitmask-base64']]", 'width': 'int', 'height': 'int',
    'count': 'int', 'data': 'str'})

Failed = TypedDict('Failed', {
    'errand': 'str', 'robot': 'str | None', 'step': 'int', 'reason': 'str'})

Finished = TypedDict('Finished', {'errand': 'str', 'robot': 'str', 'step': 'int'})

FleetAlgorithmInfo = TypedDict('FleetAlgorithmInfo', {
    'name': 'str', 'summary': 'str', 'complete': 'bool', 'optimal_in': 'str | None',
    'anytime': 'bool'})

FleetAssignResponse = TypedDict('FleetAssignResponse', {
    'assignments': 'list[AssignmentOut]', 'total_cost': 'float',
    'total_cost_m': 'NotRequired[float | None]', 'unassigned_robots': 'list[str]',
    'unassigned_tasks': 'list[str]', 'costs': 'list[list[float | None]]',
    'robot_errors': 'list[ErrorInfo | None]',
    'snapped': 'NotRequired[list[SnappedPoint] | None]',
    'task_errors': 'list[ErrorInfo | None]',
    'plan': 'NotRequired[FleetPlanResponse | None]'})

FleetCounts = TypedDict('FleetCounts', {
    'robots': 'int', 'waiting': 'int', 'assigned': 'int', 'done': 'int', 'failed': 'int'})

FleetGridInfo = TypedDict('FleetGridInfo', {
    'width': 'int', 'height': 'int', 'cells_per_side': 'int',
    'cell_size_m': 'NotRequired[float | None]'})

FleetInfo = TypedDict('FleetInfo', {
    'fleet_id': 'str', 'step': 'int', 'map_id': 'str', 'map_version': 'str', 'model': 'str',
    'window': 'int', 'step_ms': 'float', 'assigner': 'str', 'rollouts': 'int',
    'follow': 'bool', 'counts': 'FleetCounts',
    'robots': 'NotRequired[list[SessionRobot] | None]', 'created_at': 'float',
    'idle_expiry_s': 'float', 'state_bytes': 'int',
    'vda5050': 'NotRequired[FleetVda | None]'})

FleetList = TypedDict('FleetList', {'fleets': 'list[FleetSummary]'})

FleetMetricsOut = TypedDict('FleetMetricsOut', {
    'sum_of_costs': 'int', 'sum_of_loss': 'int', 'makespan': 'int', 'lower_bound': 'int',
    'planning_time_ms': 'float', 'first_solution_ms': 'float', 'optimal': 'bool',
    'suboptimality_bound': 'float'})

FleetPlanResponse = TypedDict('FleetPlanResponse', {
    'status': "NotRequired[Literal['ok']]", 'algorithm': 'str',
    'robots': 'list[FleetRobotPlan]', 'metrics': 'FleetMetricsOut', 'grid': 'FleetGridInfo',
    'options': 'dict[str, Any]', 'stats': 'dict[str, int]',
    'map_id': 'NotRequired[str | None]', 'map_version': 'NotRequired[str | None]',
    'snapped': 'NotRequired[list[SnappedPoint] | None]',
    'vda5050': 'NotRequired[dict[str, Any] | None]'})

FleetRobotPlan = TypedDict('FleetRobotPlan', {
    'id': 'str', 'arrival': 'int', 'path': 'NotRequired[list[TimedPoint] | None]',
    'world_path': 'NotRequired[list[TimedWorldPoint] | None]',
    'waypoints': 'list[TimedPoint]',
    'world_waypoints': 'NotRequired[list[TimedWorldPoint] | None]',
    'poses': 'NotRequired[list[TimedPose] | None]', 'depends_on': 'list[list[Dependency]]'})

FleetSummary = TypedDict('FleetSummary', {
    'fleet_id': 'str', 'map_id': 'str', 'robots': 'int', 'step': 'int', 'done': 'int',
    'errands_per_minute': 'float', 'created_at': 'float', 'last_change_s': 'float'})

FleetVda = TypedDict('FleetVda', {
    'manufacturer': 'str', 'version': "NotRequired[Literal['2.0.0', '2.1.0']]",
    'mapId': 'NotRequired[str | None]', 'allowedDeviationXY': 'NotRequired[float | None]'})

HoldRelease = TypedDict('HoldRelease', {'serialNumber': 'str', 'nodeSequenceId': 'int'})

JobInfo = TypedDict('JobInfo', {
    'job_id': 'str', 'kind': 'str',
    'status': "Literal['queued', 'running', 'done', 'failed', 'cancelled']",
    'progress': 'JobProgress', 'created_at': 'float',
    'started_at': 'NotRequired[float | None]', 'finished_at': 'NotRequired[float | None]',
    'result': 'NotRequired[dict[str, Any] | None]',
    'error': 'NotRequired[ErrorInfo | None]'})

JobProgress = TypedDict('JobProgress', {'done': 'int', 'total': 'int'})

KernelGroup = TypedDict('KernelGroup', {
    'ready': 'bool', 'seconds': 'NotRequired[float | None]',
    'compiled': 'NotRequired[int | None]'})

MapInfo = TypedDict('MapInfo', {
    'map_id': 'str', 'name': 'NotRequired[str | None]', 'bundled': 'bool', 'width': 'int',
    'height': 'int', 'resolution': 'NotRequired[float | None]',
    'origin': 'NotRequired[Origin | None]', 'blocked_cells': 'NotRequired[int | None]',
    'unknown_cells': 'NotRequired[int | None]', 'cost_layer': 'NotRequired[bool | None]',
    'description': 'NotRequired[str | None]', 'created': 'NotRequired[bool | None]',
    'version': 'NotRequired[int | None]', 'latest_version': 'NotRequired[int | None]',
    'content_id': 'NotRequired[str | None]', 'zones': 'NotRequired[list[str] | None]',
    'kind': 'NotRequired[str | None]', 'created_at': 'NotRequired[str | None]'})

MapList = TypedDict('MapList', {
    'maps': 'list[MapInfo]', 'next_cursor': 'NotRequired[str | None]'})

Metrics = TypedDict('Metrics', {
    'planning_time_ms': 'float', 'length': 'float', 'length_m': 'NotRequired[float | None]',
    'grid_path_length': 'float', 'expanded_nodes': 'int', 'waypoints': 'int',
    'turns_ge_45': 'int'})

OptionVocabulary = TypedDict('OptionVocabulary', {
    'names': 'list[str]', 'heuristics': 'list[str]', 'smoothing': 'list[str]',
    'connectivity': 'list[int]'})

OrderUpdateResponse = TypedDict('OrderUpdateResponse', {
    'order': 'dict[str, Any] | None', 'released_through': 'int',
    'waiting_for': 'list[HoldRelease]'})

Origin = TypedDict('Origin', {'x': 'float', 'y': 'float', 'yaw': 'NotRequired[float]'})

PlanAnswer = TypedDict('PlanAnswer', {
    'status': "NotRequired[Literal['ok']]", 'algorithm': 'str', 'path': 'list[Point]',
    'world_path': 'NotRequired[list[WorldPoint] | None]',
    'poses': 'NotRequired[list[Pose] | None]',
    'snapped': 'NotRequired[list[SnappedPoint] | None]',
    'grid_path': 'NotRequired[list[Point] | None]', 'metrics': 'Metrics', 'optimal': 'bool',
    'suboptimality_bound': 'NotRequired[float | None]', 'options': 'dict[str, Any]',
    'goal': 'NotRequired[Point | None]', 'requested_goal': 'NotRequired[Point | None]',
    'start': 'NotRequired[Point | None]', 'requested_start': 'NotRequired[Point | None]',
    'expanded': 'NotRequired[ExpandedMask | None]'})

Point = TypedDict('Point', {'x': 'int', 'y': 'int'})

PointIn = TypedDict('PointIn', {'x': 'float', 'y': 'float', 'theta': 'NotRequired[float]'})

Pose = TypedDict('Pose', {'x': 'float', 'y': 'float', 'theta': 'float'})

ProgressAnswer = TypedDict('ProgressAnswer', {'step': 'int', 'robots': 'list[RobotGo]'})

Refused = TypedDict('Refused', {'id': 'str', 'error': 'dict[str, Any]'})

ResultsResponse = TypedDict('ResultsResponse', {
    'results': 'list[PlanAnswer | ErrorRow]', 'overlay_png': 'NotRequired[str | None]',
    'map_version': 'NotRequired[str | None]'})

RobotActions = TypedDict('RobotActions', {
    'id': 'str', 'actions': 'list[str]', 'first': 'NotRequired[int]',
    'after': 'NotRequired[list[After]]'})

RobotGo = TypedDict('RobotGo', {
    'id': 'str', 'go': 'bool', 'done': 'int', 'action': 'str | None'})

RobotOrder = TypedDict('RobotOrder', {'robot': 'str', 'order': 'dict[str, Any]'})

SessionRobot = TypedDict('SessionRobot', {
    'id': 'str', 'cell': 'dict[str, Any]', 'heading': 'int', 'errand': 'str | None'})

SnappedPoint = TypedDict('SnappedPoint', {
    'point': 'str', 'requested': 'WorldPoint', 'cell': 'Point', 'distance_m': 'float'})

Status = TypedDict('Status', {
    'status': "Literal['ok', 'ready', 'warming', 'store_unavailable']",
    'kernels': 'NotRequired[dict[str, KernelGroup] | None]'})

StepAnswer = TypedDict('StepAnswer', {
    'step': 'int', 'robots': 'list[RobotActions]', 'finished': 'list[Finished]',
    'assigned': 'list[Assigned]', 'failed': 'NotRequired[list[Failed]]',
    'map_version': 'str', 'late': 'bool', 'planning_ms': 'float',
    'orders': 'NotRequired[list[RobotOrder] | None]'})

TimedPoint = TypedDict('TimedPoint', {
    'x': 'int', 'y': 'int', 't': 'int', 'heading': 'NotRequired[int]'})

TimedPose = TypedDict('TimedPose', {
    'x': 'float', 'y': 'float', 'theta': 'float', 't': 'int'})

TimedWorldPoint = TypedDict('TimedWorldPoint', {'x': 'float', 'y': 'float', 't': 'int'})

VersionInfo = TypedDict('VersionInfo', {
    'version': 'int', 'map_id': 'str', 'content_id': 'str', 'kind': 'str',
    'zones': 'list[str]', 'created_at': 'str'})

VersionList = TypedDict('VersionList', {'name': 'str', 'versions': 'list[VersionInfo]'})

WorldPoint = TypedDict('WorldPoint', {'x': 'float', 'y': 'float'})

Zone = TypedDict('Zone', {
    'op': "NotRequired[Literal['block', 'unknown', 'cost']]",
    'rect': 'NotRequired[dict[str, float] | None]',
    'circle': 'NotRequired[dict[str, float] | None]',
    'polygon': 'NotRequired[list[list[float]] | None]',
    'value': 'NotRequired[float | None]', 'frame': "NotRequired[Literal['cell', 'map']]"})

ZoneList = TypedDict('ZoneList', {'name': 'str', 'zones': 'dict[str, dict[str, Any]]'})

class PlanResponse(PlanAnswer):
    map_id: NotRequired[str | None]
    map_version: NotRequired[str | None]
    overlay_png: NotRequired[str | None]
    vda5050: NotRequired[dict[str, Any] | None]

# the client's names for the answers
Results = ResultsResponse
CostMatrix = CostResponse
FleetPlan = FleetPlanResponse
Assignment = FleetAssignResponse
Job = JobInfo
OrderUpdate = OrderUpdateResponse
Catalogue = AlgorithmsResponse
