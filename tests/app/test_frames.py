"""Metres in, poses out, ROS map files in one upload, VDA 5050 orders (validated against
the official 2.0.0 and 2.1.0 schemas in ../shared/vda5050)."""
import json
import math
from pathlib import Path

import numpy as np
import pytest

from planner_core import Grid
from planner_core.formats.ros_yaml import save_ros_map
from tests.helpers.api import ROWS, assert_error

VDA = Path(__file__).resolve().parents[2].parent / "shared" / "vda5050"
RES, ORIGIN, YAW = 0.05, (-2.0, 3.0), 0.4
MAP = {"format": "rows", "rows": ROWS, "resolution": RES,
       "origin": {"x": ORIGIN[0], "y": ORIGIN[1], "yaw": YAW}}
H = len(ROWS)


def world(x, y, r=RES, origin=ORIGIN, yaw=YAW, h=H):
    """map_server: origin + R(yaw) · ((x + 0.5) r, (h - 1 - y + 0.5) r)."""
    lx, ly = (x + 0.5) * r, (h - 1 - y + 0.5) * r
    return (origin[0] + math.cos(yaw) * lx - math.sin(yaw) * ly,
            origin[1] + math.sin(yaw) * lx + math.cos(yaw) * ly)


#: an aisle with one pocket: two robots swapping ends, one waits in the pocket
AISLE = {"format": "rows", "rows": ["@@@@@@@@@", "@.......@", "@@@@.@@@@", "@@@@@@@@@"],
         "resolution": 0.5}
AISLE_ROBOTS = [{"id": "left", "start": {"x": 1, "y": 1}, "goal": {"x": 7, "y": 1}},
                {"id": "right", "start": {"x": 7, "y": 1}, "goal": {"x": 1, "y": 1}}]


def validators():
    jsonschema = pytest.importorskip("jsonschema")
    if not VDA.is_dir():
        pytest.skip("../shared/vda5050 is not beside the repository")
    return {v: jsonschema.Draft202012Validator(json.loads(
        (VDA / f"order-{v}.schema.json").read_text())) for v in ("2.0.0", "2.1.0")}


def test_plan_in_metres_snaps_and_returns_poses(c):
    sx, sy = world(0, 0)
    gx, gy = world(9, 4)
    r = c.post("/v1/plan", json={"map": MAP, "frame": "map", "algorithm": "astar",
                                 "start": {"x": sx + 0.01, "y": sy},
                                 "goal": {"x": gx, "y": gy, "theta": 1.0}})
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["path"][0] == {"x": 0, "y": 0} and body["path"][-1] == {"x": 9, "y": 4}
    [snap] = body["snapped"]
    assert snap["point"] == "start" and snap["cell"] == {"x": 0, "y": 0}
    assert snap["distance_m"] == pytest.approx(0.01)
    poses = body["poses"]
    assert len(poses) == len(body["path"])
    for p, q, w in zip(poses, poses[1:], body["path"]):
        assert (p["x"], p["y"]) == pytest.approx(world(w["x"], w["y"]))
        assert p["theta"] == pytest.approx(math.atan2(q["y"] - p["y"], q["x"] - p["x"]))
    assert poses[-1]["theta"] == pytest.approx(1.0)
    # pytest.approx compares flat sequences only (nested ones are refused from pytest 9)
    assert [v for w in body["world_path"] for v in (w["x"], w["y"])] == pytest.approx(
        [v for p in poses for v in (p["x"], p["y"])])


def test_frame_errors(c):
    assert_error(c.post("/v1/plan", json={"map": {"format": "rows", "rows": ROWS},
                                          "frame": "map", "start": {"x": 0.1, "y": 0.1},
                                          "goal": {"x": 1.0, "y": 1.0}}), 422,
                 "INVALID_REQUEST")
    assert_error(c.post("/v1/plan", json={"map": MAP, "start": {"x": 0.5, "y": 0},
                                          "goal": {"x": 9, "y": 4}}), 422, "INVALID_REQUEST")
    r = c.post("/v1/plan", json={"map": MAP, "frame": "map", "start": {"x": 500.0, "y": 0.0},
                                 "goal": {"x": world(9, 4)[0], "y": world(9, 4)[1]}})
    assert_error(r, 422, "START_OUTSIDE_MAP")
    assert r.json()["error"]["details"]["frame"] == "map"
    # an occupied goal given in metres is reported in metres, beside its cell
    gx, gy = world(3, 1)
    r = c.post("/v1/plan", json={"map": MAP, "frame": "map", "start": {"x": world(0, 0)[0],
                                                                       "y": world(0, 0)[1]},
                                 "goal": {"x": gx, "y": gy}})
    assert_error(r, 422, "GOAL_OCCUPIED")
    err = r.json()["error"]
    assert err["details"]["goal_m"] == pytest.approx({"x": gx, "y": gy})
    assert f"({gx:g}, {gy:g}) m" in err["message"] and "(3, 1)" in err["message"]


def test_batch_compare_costs_in_metres(c):
    a, b = world(0, 0), world(9, 4)
    pa, pb = {"x": a[0], "y": a[1]}, {"x": b[0], "y": b[1]}
    r = c.post("/v1/plan/batch", json={"map": MAP, "frame": "map", "algorithm": "astar",
                                       "queries": [{"start": pa, "goal": pb}]})
    assert r.status_code == 200 and r.json()["results"][0]["path"][-1] == {"x": 9, "y": 4}
    r = c.post("/v1/compare", json={"map": MAP, "frame": "map", "start": pa, "goal": pb,
                                    "algorithms": ["astar", "dijkstra"]})
    assert [row["status"] for row in r.json()["results"]] == ["ok", "ok"]
    r = c.post("/v1/costs", json={"map": MAP, "frame": "map", "sources": [pa],
                                  "targets": [pb, {"x": b[0] + 0.02, "y": b[1]}]})
    body = r.json()
    assert body["costs"][0][0] == body["costs"][0][1] and len(body["snapped"]) == 1


def test_upload_with_its_ros_yaml(c, tmp_path):
    rng = np.random.default_rng(0)
    blocked = rng.random((40, 60)) < 0.1
    blocked[0, 0] = blocked[39, 59] = False
    g = Grid(blocked, resolution=0.03, origin=(-15.1, -25.0), yaw=0.25)
    pgm, yml = save_ros_map(g, tmp_path / "warehouse", negate=True, occupied_thresh=0.7,
                            free_thresh=0.2)
    files = {"map": ("warehouse.pgm", pgm.read_bytes()), "map_yaml": ("warehouse.yaml",
                                                                      yml.read_bytes())}
    r = c.post("/v1/plan/upload", files=files, data={"start": "0,0", "goal": "59,39",
                                                     "algorithm": "astar"})
    assert r.status_code == 200, r.text
    w0 = r.json()["world_path"][0]
    assert (w0["x"], w0["y"]) == pytest.approx(world(0, 0, 0.03, (-15.1, -25.0), 0.25, 40))
    # form fields override the YAML's
    r = c.post("/v1/plan/upload", files=files, data={"start": "0,0", "goal": "59,39",
                                                     "origin": "1,2", "resolution": "0.5"})
    w0 = r.json()["world_path"][0]
    assert (w0["x"], w0["y"]) == pytest.approx(world(0, 0, 0.5, (1.0, 2.0), 0.0, 40))
    # metres in a form
    wx, wy = world(59, 39, 0.03, (-15.1, -25.0), 0.25, 40)
    r = c.post("/v1/plan/upload", files=files, data={"start": "0,0", "goal": f"{wx},{wy},0.5",
                                                     "frame": "cell"})
    assert_error(r, 422, "INVALID_REQUEST")
    sx, sy = world(0, 0, 0.03, (-15.1, -25.0), 0.25, 40)
    r = c.post("/v1/plan/upload", files=files, data={"start": f"{sx},{sy}",
                                                     "goal": f"{wx},{wy},0.5", "frame": "map"})
    assert r.status_code == 200, r.text
    assert r.json()["poses"][-1]["theta"] == pytest.approx(0.5)
    # stored with its frame
    r = c.post("/v1/maps/upload", files=files, data={"name": "wh"})
    assert r.status_code == 201, r.text
    assert r.json()["origin"] == pytest.approx({"x": -15.1, "y": -25.0, "yaw": 0.25})
    mid = r.json()["map_id"]
    r = c.post("/v1/plan", json={"map_id": mid, "start": {"x": 0, "y": 0},
                                 "goal": {"x": 59, "y": 39}})
    w0 = r.json()["world_path"][0]
    assert (w0["x"], w0["y"]) == pytest.approx(sx_sy := (sx, sy)) and sx_sy
    # an unknown form field is refused, as an unknown JSON field is
    r = c.post("/v1/plan/upload", files=files, data={"start": "0,0", "goal": "59,39",
                                                     "colour": "red"})
    assert_error(r, 422, "INVALID_REQUEST")
    bad = {"map": files["map"], "map_yaml": ("m.yaml", b"resolution: [1, 2]\n")}
    assert_error(c.post("/v1/plan/upload", files=bad, data={"start": "0,0", "goal": "1,1"}),
                 422, "INVALID_MAP")


def test_plan_as_a_vda5050_order(c):
    schemas = validators()
    for version in ("2.0.0", "2.1.0"):
        r = c.post("/v1/plan", json={"map": MAP, "start": {"x": 0, "y": 0},
                                     "goal": {"x": 9, "y": 4, "theta": -0.5},
                                     "algorithm": "astar", "output": "vda5050",
                                     "vda5050": {"manufacturer": "acme", "serialNumber": "agv-7",
                                                 "orderId": "o-1", "version": version,
                                                 "mapId": "floor-1"}})
        assert r.status_code == 200, r.text
        order = r.json()["vda5050"]["order"]
        errors = list(schemas[version].iter_errors(order))
        assert not errors, errors[:3]
        nodes, edges = order["nodes"], order["edges"]
        assert [n["sequenceId"] for n in nodes] == list(range(0, 2 * len(nodes), 2))
        assert [e["sequenceId"] for e in edges] == list(range(1, 2 * len(nodes) - 1, 2))
        assert all(n["released"] and n["actions"] == [] for n in nodes)
        assert nodes[-1]["nodePosition"]["theta"] == pytest.approx(-0.5)
        assert (nodes[0]["nodePosition"]["x"], nodes[0]["nodePosition"]["y"]) == \
            pytest.approx(world(0, 0))
        for e, a, b in zip(edges, nodes, nodes[1:]):
            pa, pb = a["nodePosition"], b["nodePosition"]
            assert e["startNodeId"] == a["nodeId"] and e["endNodeId"] == b["nodeId"]
            assert e["length"] == pytest.approx(math.hypot(pb["x"] - pa["x"], pb["y"] - pa["y"]))
        assert order["version"] == version and order["serialNumber"] == "agv-7"
    assert_error(c.post("/v1/plan", json={"map": {"format": "rows", "rows": ROWS},
                                          "start": {"x": 0, "y": 0}, "goal": {"x": 9, "y": 4},
                                          "output": "vda5050", "vda5050": {
                                              "manufacturer": "a", "serialNumber": "b",
                                              "orderId": "c"}}), 422, "INVALID_REQUEST")
    assert_error(c.post("/v1/plan", json={"map": MAP, "start": {"x": 0, "y": 0},
                                          "goal": {"x": 9, "y": 4}, "output": "vda5050"}),
                 422, "INVALID_REQUEST")


def test_fleet_orders_hold_the_horizon_for_the_dependencies(c):
    schemas = validators()
    r = c.post("/v1/fleet/plan", json={"map": AISLE, "robots": AISLE_ROBOTS, "output": "vda5050",
                                       "vda5050": {"manufacturer": "acme", "orderId": "w-9",
                                                   "version": "2.1.0"},
                                       "options": {"time_limit_ms": 300}})
    assert r.status_code == 200, r.text
    body = r.json()
    orders = {o["robot"]: o for o in body["vda5050"]["orders"]}
    for rob in body["robots"]:
        o = orders[rob["id"]]
        assert not list(schemas["2.1.0"].iter_errors(o["order"]))
        assert o["order"]["serialNumber"] == rob["id"] and o["order"]["orderId"] == \
            f"w-9-{rob['id']}"
        nodes = o["order"]["nodes"]
        assert len(nodes) == len(rob["waypoints"]) == len(rob["poses"])
        first = next((k for k, d in enumerate(rob["depends_on"]) if d), len(nodes))
        assert [n["released"] for n in nodes] == [k < first for k in range(len(nodes))]
        held = {h["nodeSequenceId"]: h["until"] for h in o["hold"]}
        for k, deps in enumerate(rob["depends_on"]):
            assert held.get(2 * k, []) == [{"serialNumber": d["robot"],
                                            "nodeSequenceId": 2 * d["waypoint"]} for d in deps]
    assert any(o["hold"] for o in orders.values())   # someone waits in the pocket


def test_fleet_in_metres(c):
    grid_map = {"format": "rows", "rows": ["......", "......"], "resolution": 2.0,
                "origin": {"x": 10.0, "y": 20.0}}
    r = c.post("/v1/fleet/plan", json={"map": grid_map, "frame": "map", "robots": [
        {"id": "a", "start": {"x": 11.0, "y": 23.0}, "goal": {"x": 21.0, "y": 23.2, "theta": 3.0}}],
        "options": {"time_limit_ms": 100}})
    assert r.status_code == 200, r.text
    body = r.json()
    rob = body["robots"][0]
    assert rob["path"][0] == {"x": 0, "y": 0, "t": 0} and rob["path"][-1]["x"] == 5
    assert rob["poses"][-1]["theta"] == pytest.approx(3.0)
    assert [s["point"] for s in body["snapped"]] == ["robots[a].goal"]


def test_vda5050_ids_actions_start_and_deviation(c):
    """headerId counts up per robot; the first node is the robot's real start; the
    deviation covers the snapping and half a (robot-sized) cell; actions at the ends."""
    schemas = validators()
    sx, sy = world(0, 0)
    body = {"map": MAP, "frame": "map", "start": {"x": sx + 0.02, "y": sy - 0.015},
            "goal": {"x": world(9, 4)[0], "y": world(9, 4)[1] + 0.02}, "algorithm": "astar",
            "output": "vda5050",
            "vda5050": {"manufacturer": "acme", "serialNumber": "agv-9", "orderId": "o-9",
                        "startActions": [{"actionType": "pick", "blockingType": "HARD"}],
                        "goalActions": [{"actionType": "drop", "actionId": "d-1",
                                         "actionParameters": [{"key": "lhd", "value": "x"}]}]}}
    ids = []
    for _ in range(3):
        r = c.post("/v1/plan", json=body)
        assert r.status_code == 200, r.text
        order = r.json()["vda5050"]["order"]
        assert not list(schemas["2.0.0"].iter_errors(order))
        ids.append(order["headerId"])
    assert ids == [ids[0], ids[0] + 1, ids[0] + 2]
    nodes = order["nodes"]
    first = nodes[0]["nodePosition"]
    assert (first["x"], first["y"]) == pytest.approx((sx + 0.02, sy - 0.015))
    assert first["allowedDeviationXY"] >= max(RES / 2, 0.02)
    assert [a["actionType"] for a in nodes[0]["actions"]] == ["pick"]
    assert nodes[-1]["actions"][0]["actionId"] == "d-1"
    assert all(n["actions"] == [] for n in nodes[1:-1])
    action_ids = [a["actionId"] for n in nodes for a in n["actions"]]
    assert len(set(action_ids)) == len(action_ids)


def test_fleet_order_update_releases_the_horizon(c):
    """The robot that waits gets an update once the other has passed: same orderId,
    orderUpdateId + 1, a new headerId, the stitching node first; valid VDA 5050."""
    schemas = validators()
    r = c.post("/v1/fleet/plan", json={"map": AISLE, "robots": AISLE_ROBOTS, "output": "vda5050",
                                       "vda5050": {"manufacturer": "acme", "orderId": "w-1"},
                                       "options": {"time_limit_ms": 300, "cell_size_m": 0.5}})
    assert r.status_code == 200, r.text
    waiting = next(o for o in r.json()["vda5050"]["orders"] if o["hold"])
    order, hold = waiting["order"], waiting["hold"]
    assert all(n["nodePosition"]["allowedDeviationXY"] >= 0.25 for n in order["nodes"])
    base_end = max(n["sequenceId"] for n in order["nodes"] if n["released"])
    blocker = hold[0]["until"][0]
    # nobody moved: nothing to release, and it says what it waits for
    r = c.post("/v1/fleet/order-update", json={"order": order, "hold": hold, "progress": {}})
    assert r.status_code == 200, r.text
    assert r.json()["order"] is None and r.json()["released_through"] == base_end
    assert blocker in r.json()["waiting_for"]
    # everyone arrived: the whole route is released
    r = c.post("/v1/fleet/order-update", json={"order": order, "hold": hold, "progress": {
        b["serialNumber"]: 10 ** 6 for h in hold for b in h["until"]}})
    body = r.json()
    update = body["order"]
    assert r.status_code == 200 and update is not None, r.text
    assert not list(schemas["2.0.0"].iter_errors(update))
    assert update["orderId"] == order["orderId"]
    assert update["orderUpdateId"] == order["orderUpdateId"] + 1
    assert update["headerId"] > order["headerId"]
    assert update["nodes"][0]["sequenceId"] == base_end
    assert all(n["released"] for n in update["nodes"]) and body["waiting_for"] == []
    assert body["released_through"] == max(n["sequenceId"] for n in order["nodes"])
    assert_error(c.post("/v1/fleet/order-update", json={"order": {"nodes": "x"}, "hold": [],
                                                        "progress": {}}),
                 422, "INVALID_REQUEST")


def test_malformed_prior_orders_are_refused_before_any_work(c):
    """A prior order goes through its model (the standard's types; nodes at consecutive
    even sequence ids, edges at odd ones between them): each malformed one is a 422, and
    none spends a headerId of the robot. A node far past the others (sequenceId 10^8) is
    refused at once, not walked up to."""
    r = c.post("/v1/fleet/plan", json={"map": AISLE, "robots": AISLE_ROBOTS, "output": "vda5050",
                                       "vda5050": {"manufacturer": "acme", "orderId": "w-2"},
                                       "options": {"time_limit_ms": 300, "cell_size_m": 0.5}})
    waiting = next(o for o in r.json()["vda5050"]["orders"] if o["hold"])
    order, hold = waiting["order"], waiting["hold"]
    done = {b["serialNumber"]: 10 ** 6 for h in hold for b in h["until"]}

    def update(o):
        return c.post("/v1/fleet/order-update", json={"order": o, "hold": hold,
                                                      "progress": done})
    first = update(order).json()["order"]["headerId"]
    edge, node = order["edges"][0], order["nodes"][1]
    bad = [{k: v for k, v in order.items() if k != "edges"}, {**order, "edges": None},
           {**order, "edges": "x"}, {**order, "edges": [1, 2, 3]},
           {**order, "edges": [{"edgeId": "e0"}]},
           {**order, "edges": [{**edge, "sequenceId": str(edge["sequenceId"])}]},
           {**order, "nodes": [{**order["nodes"][0], "sequenceId": "0"}, *order["nodes"][1:]]},
           {**order, "nodes": [order["nodes"][0], {**node, "sequenceId": 10 ** 8}]},
           {**order, "orderUpdateId": "0"}, {**order, "serialNumber": "s" * 10_000}]
    for o in bad:
        assert_error(update(o), 422, "INVALID_REQUEST")
    assert update(order).json()["order"]["headerId"] == first + 1


@pytest.mark.parametrize("fields", [
    {"start": "-,-", "goal": "9,4"}, {"start": "0,0", "goal": "nan,4"},
    {"start": "0,0", "goal": "9,4", "origin": "5"}, {"start": "0,0", "goal": "9,4",
                                                     "origin": "1,inf"},
    {"start": "0,0", "goal": "1e999,4"}])
def test_upload_form_numbers_are_checked(c, fields):
    from tests.helpers.api import rows_png
    r = c.post("/v1/plan/upload", files={"map": ("m.png", rows_png(ROWS))},
               data={"resolution": "0.5", **fields})
    assert_error(r, 422, "INVALID_REQUEST")


def test_an_upload_with_a_hostile_yaml_is_refused(c):
    from tests.helpers.api import rows_png
    laughs = "a: &a [x, x, x, x, x, x, x, x]\n" + "".join(
        f"{chr(98 + k)}: &{chr(98 + k)} [" + ", ".join([f"*{chr(97 + k)}"] * 8) + "]\n"
        for k in range(8)) + "resolution: 0.05\nimage: *i\n"
    r = c.post("/v1/plan/upload", files={"map": ("m.png", rows_png(ROWS)),
                                         "map_yaml": ("m.yaml", laughs.encode())},
               data={"start": "0,0", "goal": "9,4"})
    assert_error(r, 422, "INVALID_MAP")
