"""The endpoints: one method of :class:`Endpoints` per operation of the service, which
builds its request (a :class:`Call`); the clients (:mod:`.client`) send it."""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from .types import (Assignment, CostMatrix, ErrandList, ErrandsAnswer, FleetInfo, FleetList,
                    FleetPlan, Job, MapInfo, MapList, PlanResponse, ProgressAnswer, Results,
                    StepAnswer)

PointLike = tuple[float, float] | tuple[float, float, float] | dict[str, float]
FileLike = bytes | str | Path


def point(p: PointLike) -> dict[str, float]:
    """``(x, y)``, ``(x, y, theta)`` or a dict, as the API's point."""
    if isinstance(p, dict):
        return dict(p)
    out = {"x": p[0], "y": p[1]}
    if len(p) == 3:
        out["theta"] = p[2]
    return out


def _file(f: FileLike, name: str) -> tuple[str, bytes]:
    if isinstance(f, bytes):
        return name, f
    path = Path(f)
    return path.name, path.read_bytes()


def _form_point(p: PointLike) -> str:
    q = point(p)
    return ",".join(str(q[k]) for k in ("x", "y", "theta") if k in q)


def _upload(map_file: FileLike, map_yaml: FileLike | None, fields: dict) -> dict:
    """The multipart files and form fields of a map upload."""
    files = {"map": _file(map_file, "map.png")}
    if map_yaml is not None:
        files["map_yaml"] = _file(map_yaml, "map.yaml")
    data = {k: str(v).lower() if isinstance(v, bool) else str(v) for k, v in fields.items()}
    return {"files": files, "data": data}


def _map(map: dict | None, map_id: str | None) -> dict[str, Any]:
    if (map is None) == (map_id is None):
        raise ValueError("give exactly one of map and map_id")
    return {"map": map} if map is not None else {"map_id": map_id}


def operation(op_id: str):
    """Marks a method as the client's call of the OpenAPI operation ``op_id`` (a test
    checks that every operation of /openapi.json has one)."""
    def mark(fn):
        fn.operation_id = op_id
        return fn
    return mark


@dataclass
class Call:
    method: str
    path: str
    json: Any = None
    params: dict[str, Any] | None = None
    files: dict[str, tuple[str, bytes]] | None = None
    data: dict[str, str] | None = None
    headers: dict[str, str] = field(default_factory=dict)
    answer: Literal["json", "bytes", "text", "events", "none"] = "json"


class Endpoints:
    """One method per endpoint; ``_send`` is the transport's."""

    def _send(self, call: Call):  # pragma: no cover - the transports define it
        raise NotImplementedError

    # ---- planning ----------------------------------------------------------------------
    @operation("plan")
    def plan(self, *, start: PointLike, goal: PointLike, map: dict | None = None,
             map_id: str | None = None, algorithm: str = "adaptive_astar",
             options: dict | None = None, frame: str = "cell", render: bool = False,
             include_expanded: bool = False, compress_path: bool = False,
             vda5050: dict | None = None) -> PlanResponse:
        """POST /v1/plan (``vda5050``: the order's header fields; adds the order)."""
        body = {**_map(map, map_id), "start": point(start), "goal": point(goal),
                "algorithm": algorithm, "options": options or {}, "frame": frame,
                "render": render, "include_expanded": include_expanded,
                "compress_path": compress_path}
        if vda5050 is not None:
            body.update(output="vda5050", vda5050=vda5050)
        return self._send(Call("POST", "/v1/plan", json=body))

    @operation("plan")
    def plan_png(self, *, start: PointLike, goal: PointLike, map: dict | None = None,
                 map_id: str | None = None, algorithm: str = "adaptive_astar",
                 options: dict | None = None, frame: str = "cell") -> bytes:
        """POST /v1/plan with ``Accept: image/png``: the overlay picture."""
        body = {**_map(map, map_id), "start": point(start), "goal": point(goal),
                "algorithm": algorithm, "options": options or {}, "frame": frame}
        return self._send(Call("POST", "/v1/plan", json=body,
                                headers={"Accept": "image/png"}, answer="bytes"))

    @operation("plan_upload")
    def plan_upload(self, map_file: FileLike, *, start: PointLike, goal: PointLike,
                    map_yaml: FileLike | None = None, png: bool = False,
                    **fields: Any) -> PlanResponse | bytes:
        """POST /v1/plan/upload: a map file (and its ROS YAML); ``fields`` are the form's
        (algorithm, frame, resolution, origin="x,y,yaw", negate, mode, options=...)."""
        files = {"map": _file(map_file, "map.png")}
        if map_yaml is not None:
            files["map_yaml"] = _file(map_yaml, "map.yaml")
        data = {"start": _form_point(start), "goal": _form_point(goal)}
        for k, v in fields.items():
            data[k] = json.dumps(v) if k == "options" else (
                str(v).lower() if isinstance(v, bool) else str(v))
        return self._send(Call("POST", "/v1/plan/upload", files=files, data=data,
                                headers={"Accept": "image/png"} if png else {},
                                answer="bytes" if png else "json"))

    @operation("compare")
    def compare(self, *, start: PointLike, goal: PointLike, map: dict | None = None,
                map_id: str | None = None, algorithms: list[str] | None = None,
                options: dict | None = None, frame: str = "cell",
                render: bool = False) -> Results:
        body = {**_map(map, map_id), "start": point(start), "goal": point(goal),
                "algorithms": algorithms, "options": options or {}, "frame": frame,
                "render": render}
        return self._send(Call("POST", "/v1/compare", json=body))

    @operation("plan_batch")
    def batch(self, queries: list[tuple[PointLike, PointLike]], *, map: dict | None = None,
              map_id: str | None = None, algorithm: str = "adaptive_astar",
              options: dict | None = None, frame: str = "cell",
              compress_path: bool = False) -> Results:
        body = {**_map(map, map_id), "algorithm": algorithm, "options": options or {},
                "frame": frame, "compress_path": compress_path,
                "queries": [{"start": point(s), "goal": point(g)} for s, g in queries]}
        return self._send(Call("POST", "/v1/plan/batch", json=body))

    @operation("cost_matrix")
    def costs(self, sources: list[PointLike], targets: list[PointLike], *,
              map: dict | None = None, map_id: str | None = None,
              options: dict | None = None, frame: str = "cell") -> CostMatrix:
        body = {**_map(map, map_id), "sources": [point(p) for p in sources],
                "targets": [point(p) for p in targets], "options": options or {},
                "frame": frame}
        return self._send(Call("POST", "/v1/costs", json=body))

    # ---- fleets ------------------------------------------------------------------------
    @operation("fleet_plan")
    def fleet_plan(self, robots: list[tuple[str, PointLike, PointLike]], *,
                   map: dict | None = None, map_id: str | None = None,
                   algorithm: str = "lacam", options: dict | None = None,
                   frame: str = "cell", include_paths: bool = True,
                   vda5050: dict | None = None) -> FleetPlan:
        """POST /v1/fleet/plan; ``robots``: ``(id, start, goal)``."""
        body = {**_map(map, map_id), "algorithm": algorithm, "options": options or {},
                "frame": frame, "include_paths": include_paths,
                "robots": [{"id": r, "start": point(s), "goal": point(g)}
                           for r, s, g in robots]}
        if vda5050 is not None:
            body.update(output="vda5050", vda5050=vda5050)
        return self._send(Call("POST", "/v1/fleet/plan", json=body))

    @operation("fleet_assign")
    def fleet_assign(self, robots: list[tuple[str, PointLike]],
                     tasks: list[tuple[str, PointLike]], *, map: dict | None = None,
                     map_id: str | None = None, plan: bool = False,
                     algorithm: str = "lacam", options: dict | None = None,
                     frame: str = "cell", include_paths: bool = True) -> Assignment:
        body = {**_map(map, map_id), "plan": plan, "algorithm": algorithm,
                "options": options or {}, "frame": frame, "include_paths": include_paths,
                "robots": [{"id": r, "start": point(s)} for r, s in robots],
                "tasks": [{"id": t, "goal": point(g)} for t, g in tasks]}
        return self._send(Call("POST", "/v1/fleet/assign", json=body))

    @operation("fleet_order_update")
    def fleet_order_update(self, order: dict, hold: list[dict],
                           progress: dict[str, int]) -> dict[str, Any]:
        """POST /v1/fleet/order-update: the VDA 5050 order update releasing the horizon
        nodes of ``order`` whose ``hold`` the robots' ``progress`` (lastNodeSequenceId per
        robot) meets; ``order`` is None in the answer while the next node still waits."""
        return self._send(Call("POST", "/v1/fleet/order-update",
                                json={"order": order, "hold": hold, "progress": progress}))

    # ---- maps --------------------------------------------------------------------------
    @operation("store_map")
    def store_map(self, map: dict, name: str | None = None) -> MapInfo:
        return self._send(Call("POST", "/v1/maps", json={"map": map, "name": name}))

    @operation("store_map_upload")
    def store_map_upload(self, map_file: FileLike, *, map_yaml: FileLike | None = None,
                         **fields: Any) -> MapInfo:
        return self._send(Call("POST", "/v1/maps/upload",
                                **_upload(map_file, map_yaml, fields)))

    @operation("list_maps")
    def list_maps(self, *, cursor: str | None = None, limit: int = 100) -> MapList:
        params: dict[str, Any] = {"limit": limit}
        if cursor is not None:
            params["cursor"] = cursor
        return self._send(Call("GET", "/v1/maps", params=params))

    @operation("get_map")
    def get_map(self, map_id: str) -> MapInfo:
        return self._send(Call("GET", f"/v1/maps/{map_id}"))

    @operation("get_map_image")
    def map_image(self, map_id: str) -> bytes:
        return self._send(Call("GET", f"/v1/maps/{map_id}/image", answer="bytes"))

    @operation("delete_map")
    def delete_map(self, map_id: str) -> None:
        return self._send(Call("DELETE", f"/v1/maps/{map_id}", answer="none"))

    @operation("put_map")
    def put_map(self, name: str, map: dict, *, if_version: int | None = None) -> MapInfo:
        """PUT /v1/maps/{name}: the map's next version (``if_version``: only if the latest
        is this one; 0: the name must be new)."""
        body: dict[str, Any] = {"map": map}
        if if_version is not None:
            body["if_version"] = if_version
        return self._send(Call("PUT", f"/v1/maps/{name}", json=body))

    @operation("put_map_upload")
    def put_map_upload(self, name: str, map_file: FileLike, *,
                       map_yaml: FileLike | None = None, **fields: Any) -> MapInfo:
        """PUT /v1/maps/{name}/upload: the next version from a file (and its ROS YAML)."""
        return self._send(Call("PUT", f"/v1/maps/{name}/upload",
                                **_upload(map_file, map_yaml, fields)))

    @operation("patch_map")
    def patch_map(self, name: str, operations: list[dict], *, frame: str = "cell",
                  if_version: int | None = None) -> MapInfo:
        """PATCH /v1/maps/{name}: edits (block, clear, unknown, cost over rects, circles,
        polygons) of the latest version make the next one."""
        body: dict[str, Any] = {"operations": operations, "frame": frame}
        if if_version is not None:
            body["if_version"] = if_version
        return self._send(Call("PATCH", f"/v1/maps/{name}", json=body))

    @operation("list_map_versions")
    def map_versions(self, name: str) -> dict[str, Any]:
        return self._send(Call("GET", f"/v1/maps/{name}/versions"))

    @operation("list_zones")
    def zones(self, name: str) -> dict[str, Any]:
        return self._send(Call("GET", f"/v1/maps/{name}/zones"))

    @operation("get_zone")
    def get_zone(self, name: str, zone: str) -> dict[str, Any]:
        return self._send(Call("GET", f"/v1/maps/{name}/zones/{zone}"))

    @operation("put_zone")
    def put_zone(self, name: str, zone: str, region: dict) -> MapInfo:
        """PUT /v1/maps/{name}/zones/{zone}: a keep-out zone (``{"op", "rect" | "circle" |
        "polygon", "frame"}``) kept across versions; answers the new version."""
        return self._send(Call("PUT", f"/v1/maps/{name}/zones/{zone}", json=region))

    @operation("delete_zone")
    def delete_zone(self, name: str, zone: str) -> MapInfo:
        return self._send(Call("DELETE", f"/v1/maps/{name}/zones/{zone}"))

    # ---- fleet sessions ----------------------------------------------------------------
    @operation("create_fleet")
    def create_fleet(self, map_id: str, robots: list[dict], *, model: str = "rotation",
                     step_ms: float = 1000.0, window: int = 3,
                     assigner: str = "nearest", vda5050: dict | None = None,
                     rollouts: int = 0, follow: bool = False) -> FleetInfo:
        """POST /v1/fleets: ``robots`` ``{"id", "cell": {"x", "y"} | "pose": {"x", "y",
        "theta"}, "heading"}``; the answer's ``fleet_id`` names the session. ``vda5050``
        (``{"manufacturer", "version"?, "mapId"?}``): every step answers each robot's VDA
        5050 order update too. ``rollouts`` > 0: the planner compares exactly that many
        per step (answers that depend only on the session's state). ``follow``: robots
        follow one another, and start each staged action on :meth:`fleet_progress`'s
        GO."""
        body: dict[str, Any] = {"map_id": map_id, "robots": robots, "model": model,
                                "step_ms": step_ms, "window": window, "assigner": assigner,
                                "rollouts": rollouts, "follow": follow}
        if vda5050 is not None:
            body["vda5050"] = vda5050
        return self._send(Call("POST", "/v1/fleets", json=body))

    @operation("list_fleets")
    def list_fleets(self) -> FleetList:
        return self._send(Call("GET", "/v1/fleets"))

    @operation("get_fleet")
    def get_fleet(self, fleet_id: str) -> FleetInfo:
        return self._send(Call("GET", f"/v1/fleets/{fleet_id}"))

    @operation("delete_fleet")
    def delete_fleet(self, fleet_id: str) -> None:
        return self._send(Call("DELETE", f"/v1/fleets/{fleet_id}", answer="none"))

    @operation("add_errands")
    def add_errands(self, fleet_id: str, errands: list[dict]) -> ErrandsAnswer:
        """``errands`` ``{"id", "cells": [{"x", "y"}, ...], "priority"?, "robot"?}``."""
        return self._send(Call("POST", f"/v1/fleets/{fleet_id}/errands",
                                json={"errands": errands}))

    @operation("list_errands")
    def list_errands(self, fleet_id: str) -> ErrandList:
        return self._send(Call("GET", f"/v1/fleets/{fleet_id}/errands"))

    @operation("step_fleet")
    def step_fleet(self, fleet_id: str, step: int, robots: list[dict] | None = None, *,
                   states: list[dict] | None = None,
                   budget_ms: float | None = None) -> StepAnswer:
        """Step ``step`` from the robots' observed states (``robots``, or their VDA 5050
        ``states`` messages): every robot's actions, the errands finished and assigned,
        and with VDA 5050 each robot's order update (a retry of the last step answers the
        same)."""
        body: dict[str, Any] = {"step": step}
        if robots is not None:
            body["robots"] = robots
        if states is not None:
            body["states"] = states
        if budget_ms is not None:
            body["budget_ms"] = budget_ms
        return self._send(Call("POST", f"/v1/fleets/{fleet_id}/step", json=body))

    @operation("fleet_progress")
    def fleet_progress(self, fleet_id: str, done: dict[str, int]) -> ProgressAnswer:
        """A following session: each robot's actions finished since the session began
        (``done``, robot id -> count; robots left out finished nothing new) in, GO or STOP
        per robot out."""
        return self._send(Call("POST", f"/v1/fleets/{fleet_id}/progress", json={
            "robots": [{"id": rid, "done": int(d)} for rid, d in done.items()]}))

    @operation("fleet_events")
    def fleet_events(self, fleet_id: str, *, limit: int) -> list[dict[str, Any]]:
        """The session's next ``limit`` step events (``{"event": "step", "data": {...}}``;
        an ``end`` event when the session ends first)."""
        return self._send(Call("GET", f"/v1/fleets/{fleet_id}/events",
                                params={"limit": limit}, answer="events"))

    # ---- jobs --------------------------------------------------------------------------
    @operation("create_job")
    def create_job(self, kind: str, request: dict) -> Job:
        """POST /v1/jobs: ``kind`` plan, batch, costs, fleet_plan or fleet_assign, with the
        body that endpoint takes."""
        return self._send(Call("POST", "/v1/jobs", json={"kind": kind, "request": request}))

    @operation("get_job")
    def get_job(self, job_id: str) -> Job:
        return self._send(Call("GET", f"/v1/jobs/{job_id}"))

    @operation("cancel_job")
    def cancel_job(self, job_id: str) -> None:
        return self._send(Call("DELETE", f"/v1/jobs/{job_id}", answer="none"))

    # ---- service -----------------------------------------------------------------------
    @operation("list_algorithms")
    def algorithms(self) -> dict[str, Any]:
        return self._send(Call("GET", "/v1/algorithms"))

    @operation("healthz")
    def healthz(self) -> dict[str, str]:
        return self._send(Call("GET", "/healthz"))

    @operation("readyz")
    def readyz(self) -> dict[str, str]:
        return self._send(Call("GET", "/readyz"))

    @operation("metrics")
    def metrics(self) -> str:
        """Prometheus text."""
        return self._send(Call("GET", "/metrics", answer="text"))
