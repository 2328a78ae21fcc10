"""The OpenAPI document tells the truth: real answers of every operation — successes and
errors — validate against /openapi.json (openapi-core), and every operation in the
document is exercised here, so an endpoint whose answers drift from its declared models
fails."""
import pytest

from tests.helpers.api import ROWS, client, rows_png
from tests.helpers.openapi import validate, validator

MAP = {"format": "rows", "rows": ROWS}
Q = {"start": {"x": 0, "y": 0}, "goal": {"x": 9, "y": 4}}


def calls(mid: str):
    """(operation, method, path, request kwargs) of real requests, answers of every kind."""
    up = {"files": {"map": ("m.png", rows_png(ROWS))}}
    return [
        ("plan", "post", "/v1/plan", {"json": {"map": MAP, **Q, "algorithm": "astar"}}),
        ("plan", "post", "/v1/plan", {"json": {"map": MAP, **Q, "render": True,
                                               "include_expanded": True}}),
        ("plan", "post", "/v1/plan", {"json": {"map": {**MAP, "resolution": 0.05}, **Q,
                                               "options": {"goal_tolerance": 2},
                                               "compress_path": True}}),
        ("plan", "post", "/v1/plan", {"json": {"map": MAP, **Q}, "headers": {"accept": "image/png"}}),
        ("plan", "post", "/v1/plan", {"json": {"map": MAP, "start": {"x": 3, "y": 1},
                                               "goal": {"x": 9, "y": 4}}}),            # 422
        ("plan", "post", "/v1/plan", {"json": {"map_id": "nope", **Q}}),              # 404
        ("plan", "post", "/v1/plan", {"content": b"{}", "headers": {"content-type": "text/plain"}}),
        ("plan_alias", "post", "/plan", {"json": {"map": MAP, **Q}}),
        ("plan_upload", "post", "/v1/plan/upload", {**up, "data": {"start": "0,0", "goal": "9,4"}}),
        ("plan_upload", "post", "/v1/plan/upload", {**up, "data": {"start": "0,0", "goal": "9,4",
                                                                   "render": "true"},
                                                    "headers": {"accept": "image/png"}}),
        ("plan_upload", "post", "/v1/plan/upload", {**up, "data": {"start": "x"}}),   # 422
        ("compare", "post", "/v1/compare", {"json": {"map": MAP, **Q, "render": True,
                                                     "algorithms": ["astar", "jps", "nope"]}}),
        ("plan_batch", "post", "/v1/plan/batch", {"json": {"map": MAP, "algorithm": "astar", "queries": [
            Q, {"start": {"x": 0, "y": 0}, "goal": {"x": 3, "y": 1}}]}}),
        ("cost_matrix", "post", "/v1/costs", {"json": {"map": {**MAP, "resolution": 0.5},
                                                       "sources": [Q["start"], {"x": 3, "y": 1}],
                                                       "targets": [Q["goal"], {"x": 99, "y": 0}]}}),
        ("cost_matrix", "post", "/v1/costs", {"json": {"map": MAP, "sources": [Q["start"]],
                                                       "targets": [Q["goal"]],
                                                       "options": {"max_expansions": 1}}}),
        ("store_map", "post", "/v1/maps", {"json": {"map": MAP, "name": "doc"}}),
        ("store_map", "post", "/v1/maps", {"json": {"map": {"format": "rows", "rows": ["..", "."]}}}),
        ("store_map_upload", "post", "/v1/maps/upload", {**up, "data": {"name": "up"}}),
        ("list_maps", "get", "/v1/maps", {"params": {"limit": 2}}),
        ("get_map", "get", f"/v1/maps/{mid}", {}),
        ("get_map", "get", "/v1/maps/m000000000000000000000000", {}),
        ("get_map_image", "get", f"/v1/maps/{mid}/image", {}),
        ("get_map_image", "get", "/v1/maps/paper-maze-60/image", {}),
        ("fleet_plan", "post", "/v1/fleet/plan", {"json": {
            "map": {**MAP, "resolution": 0.5}, "robots": [
                {"id": "a", **Q}, {"id": "b", "start": Q["goal"], "goal": Q["start"]}],
            "options": {"time_limit_ms": 100}}}),
        ("fleet_plan", "post", "/v1/fleet/plan", {"json": {"map": MAP, "robots": [
            {"id": "a", **Q}, {"id": "b", **Q}]}}),                                     # 422
        ("fleet_assign", "post", "/v1/fleet/assign", {"json": {
            "map": {**MAP, "resolution": 0.5}, "plan": True, "include_paths": False,
            "robots": [{"id": "a", "start": Q["start"]}, {"id": "z", "start": {"x": 3, "y": 1}}],
            "tasks": [{"id": "t", "goal": Q["goal"]}], "options": {"time_limit_ms": 100}}}),
        ("fleet_order_update", "post", "/v1/fleet/order-update", {"json": {
            "order": {"headerId": 0, "timestamp": "2026-12-17T10:00:00.000Z",
                      "version": "2.0.0", "manufacturer": "m", "serialNumber": "a",
                      "orderId": "o", "orderUpdateId": 0, "edges": [], "nodes": [
                          {"nodeId": "n0", "sequenceId": 0, "released": True, "actions": []},
                          {"nodeId": "n1", "sequenceId": 2, "released": False,
                           "actions": []}]},
            "hold": [{"nodeSequenceId": 2, "until": [{"serialNumber": "b",
                                                      "nodeSequenceId": 4}]}],
            "progress": {"b": 4}}}),
        ("fleet_order_update", "post", "/v1/fleet/order-update", {"json": {
            "order": {}, "hold": [], "progress": {}}}),                                 # 422
        ("create_job", "post", "/v1/jobs", {"json": {"kind": "plan", "request": {
            "map": {**MAP, "resolution": 0.5}, **Q, "output": "vda5050", "vda5050": {
                "manufacturer": "m", "serialNumber": "s", "orderId": "o"}}}}),
        ("create_job", "post", "/v1/jobs", {"json": {"kind": "plan", "request": {}}}),  # 422
        ("get_job", "get", "/v1/jobs/j0-none", {}),                                       # 404
        ("cancel_job", "delete", "/v1/jobs/j0-none", {}),                                 # 404
        ("list_algorithms", "get", "/v1/algorithms", {}),
        ("healthz", "get", "/healthz", {}),
        ("readyz", "get", "/readyz", {}),
        ("metrics", "get", "/metrics", {}),
        ("put_map", "put", "/v1/maps/aisle-7", {"json": {"map": MAP}}),
        ("put_map", "put", "/v1/maps/aisle-7", {"json": {"map": MAP, "if_version": 9}}),  # 409
        ("put_map_upload", "put", "/v1/maps/aisle-7/upload", up),
        ("patch_map", "patch", "/v1/maps/aisle-7", {"json": {"operations": [
            {"op": "block", "rect": {"x0": 1, "y0": 1, "x1": 2, "y1": 2}}]}}),
        ("patch_map", "patch", "/v1/maps/aisle-7", {"json": {"operations": [
            {"op": "paint", "rect": {"x0": 1, "y0": 1, "x1": 2, "y1": 2}}]}}),          # 422
        ("put_zone", "put", "/v1/maps/aisle-7/zones/dock", {"json": {
            "op": "block", "circle": {"x": 5, "y": 2, "r": 1}}}),
        ("get_zone", "get", "/v1/maps/aisle-7/zones/dock", {}),
        ("list_zones", "get", "/v1/maps/aisle-7/zones", {}),
        ("delete_zone", "delete", "/v1/maps/aisle-7/zones/dock", {}),
        ("delete_zone", "delete", "/v1/maps/aisle-7/zones/dock", {}),                  # 404
        ("list_map_versions", "get", "/v1/maps/aisle-7/versions", {}),
        ("get_map", "get", "/v1/maps/aisle-7@1", {}),
        ("delete_map", "delete", f"/v1/maps/{mid}", {}),
        ("delete_map", "delete", "/v1/maps/paper-maze-60", {}),                        # 409
    ]


def test_real_answers_of_every_operation_match_the_document(tmp_path):
    with client(tmp_path) as c:
        spec = c.get("/openapi.json").json()
        api = validator(spec)
        mid = c.post("/v1/maps", json={"map": {"format": "rows", "rows": ["...", ".@."]}}).json()["map_id"]
        seen = set()
        job = c.post("/v1/jobs", json={"kind": "batch", "request": {"map": MAP, "queries": [Q]}})
        for _ in range(500):
            if c.get(job.headers["location"]).json()["status"] == "done":
                break
        c.put("/v1/maps/fleet-bay", json={"map": {"format": "rows", "rows": ["....", "...."],
                                                  "resolution": 1.0}})
        robots = [{"id": "a", "cell": {"x": 0, "y": 0}, "heading": 0},
                  {"id": "b", "pose": {"x": 3.5, "y": 0.5, "theta": 3.1}}]
        made = c.post("/v1/fleets", json={"map_id": "fleet-bay", "robots": robots,
                                          "step_ms": 20})
        fleet = made.headers["location"]
        cells = [{"id": "a", "cell": {"x": 0, "y": 0}}, {"id": "b", "cell": {"x": 3, "y": 1}}]
        vda = c.post("/v1/fleets", json={"map_id": "fleet-bay", "robots": robots,
                                         "step_ms": 20, "vda5050": {"manufacturer": "acme"}})
        vda_fleet = vda.headers["location"]
        follow = c.post("/v1/fleets", json={"map_id": "fleet-bay", "robots": robots,
                                            "step_ms": 20, "follow": True}).headers["location"]
        state = {"headerId": 0, "timestamp": "2026-12-18T10:00:00Z", "version": "2.0.0",
                 "manufacturer": "acme", "orderId": "", "orderUpdateId": 0,
                 "lastNodeId": "", "lastNodeSequenceId": 0, "nodeStates": [],
                 "edgeStates": [], "driving": False, "actionStates": [], "errors": [],
                 "batteryState": {"batteryCharge": 50, "charging": False},
                 "operatingMode": "AUTOMATIC",
                 "safetyState": {"eStop": "NONE", "fieldViolation": False}}
        states = [{**state, "serialNumber": r["id"], "agvPosition": {
            "x": r["cell"]["x"] + 0.5, "y": 1.5 - r["cell"]["y"], "theta": 0.0,
            "mapId": "fleet-bay", "positionInitialized": True}} for r in cells]
        extra = [("create_fleet", "post", "/v1/fleets", {"json": {"map_id": "fleet-bay",
                                                                  "robots": robots[:1]}}),
                 ("create_fleet", "post", "/v1/fleets", {"json": {"map_id": "nowhere",
                                                                  "robots": robots}}),  # 404
                 ("get_fleet", "get", fleet, {}),
                 ("list_fleets", "get", "/v1/fleets", {}),
                 ("add_errands", "post", fleet + "/errands", {"json": {"errands": [
                     {"id": "e", "cells": [{"x": 2, "y": 1}]},
                     {"id": "out", "cells": [{"x": 9, "y": 9}]}]}}),
                 ("list_errands", "get", fleet + "/errands", {}),
                 ("step_fleet", "post", fleet + "/step", {"json": {"step": 0,
                                                                   "robots": cells}}),
                 ("get_fleet", "get", vda_fleet, {}),
                 ("step_fleet", "post", vda_fleet + "/step", {"json": {"step": 0,
                                                                       "states": states}}),
                 ("step_fleet", "post", follow + "/step", {"json": {"step": 0}}),
                 ("fleet_progress", "post", follow + "/progress", {"json": {"robots": [
                     {"id": "a", "done": 0}]}}),
                 ("fleet_progress", "post", follow + "/progress", {"json": {"robots": [
                     {"id": "a", "done": 99}]}}),                                       # 422
                 ("fleet_progress", "post", fleet + "/progress", {"json": {}}),          # 422
                 ("fleet_events", "get", fleet + "/events?limit=1", {}),
                 ("fleet_events", "get", "/v1/fleets/none/events", {}),                 # 404
                 ("step_fleet", "post", fleet + "/step", {"json": {"step": 5,
                                                                   "robots": cells}}),  # 409
                 ("step_fleet", "post", fleet + "/step", {"json": {"step": 1, "robots": [
                     cells[0], {**cells[1], "cell": cells[0]["cell"]}]}}),              # 422
                 ("delete_fleet", "delete", fleet, {}),
                 ("get_fleet", "get", fleet, {}),                                       # 404
                 ("get_job", "get", job.headers["location"], {}),
                 ("cancel_job", "delete", job.headers["location"], {}),
                 ("plan", "post", "/v1/plan", {"json": {
                     "map": {**MAP, "resolution": 0.5, "origin": {"x": 1, "y": 2, "yaw": 0.3}},
                     "frame": "map", "start": {"x": 1.3, "y": 4.2},
                     "goal": {"x": 4.0, "y": 3.9, "theta": 1.0}}})]
        for op, method, path, kw in calls(mid) + extra:
            r = c.request(method.upper(), path, **kw)
            assert r.status_code < 500, (op, r.text[:300])
            try:
                validate(api, r)
            except Exception as e:                 # say which call, and why
                pytest.fail(f"{op} {method} {path} -> {r.status_code}: {e!r}\n{r.text[:500]}")
            seen.add(op)
        operations = {o["operationId"] for p in spec["paths"].values() for o in p.values()}
        assert operations == seen, operations ^ seen


def test_every_error_code_is_in_the_enum_and_answers_use_it(tmp_path):
    with client(tmp_path) as c:
        spec = c.get("/openapi.json").json()
    codes = set(spec["components"]["schemas"]["ErrorCode"]["enum"])
    from app.errors import STATUS
    assert codes == set(STATUS)
    # the PNG operations declare image/png, not JSON
    image = spec["paths"]["/v1/maps/{map_id}/image"]["get"]["responses"]["200"]["content"]
    assert set(image) == {"image/png"}
    plan = spec["paths"]["/v1/plan"]["post"]["responses"]["200"]["content"]
    assert set(plan) == {"application/json", "image/png"}
