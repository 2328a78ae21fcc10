"""POST /v1/fleet/plan and /v1/fleet/assign: the contract, checked with the independent
fleet checker and brute-force assignment."""
import itertools

import numpy as np
import pytest

from planner_core.fleet import validate_fleet
from planner_core.formats.movingai import rows_to_blocked
from tests.helpers.api import assert_error, client
from tests.helpers.oracle import distances

AISLE = ["#########", "#.......#", "####.####", "#########"]
MAP = {"format": "rows", "rows": [r.replace("#", "@") for r in AISLE]}
SWAP = [{"id": "left", "start": {"x": 1, "y": 1}, "goal": {"x": 7, "y": 1}},
        {"id": "right", "start": {"x": 7, "y": 1}, "goal": {"x": 1, "y": 1}}]


def _validate(body, blocked, robots):
    paths = [[(p["x"], p["y"]) for p in r["path"]] for r in body["robots"]]
    for r, p in zip(body["robots"], paths):
        assert [q["t"] for q in r["path"]] == list(range(len(p)))
        assert r["arrival"] == len(p) - 1
    rep = validate_fleet(blocked, [(r["start"]["x"], r["start"]["y"]) for r in robots],
                         [(r["goal"]["x"], r["goal"]["y"]) for r in robots], paths)
    assert rep.valid, rep.errors
    m = body["metrics"]
    assert (m["sum_of_costs"], m["sum_of_loss"], m["makespan"], m["lower_bound"]) == (
        rep.sum_of_costs, rep.sum_of_loss, rep.makespan, rep.lower_bound)
    return paths


@pytest.mark.parametrize("algorithm", ["lacam", "cbs"])
def test_fleet_plan_swaps_an_aisle(c, algorithm):
    r = c.post("/v1/fleet/plan", json={"map": {**MAP, "resolution": 0.5}, "robots": SWAP,
                                       "algorithm": algorithm,
                                       # LaCAM refines until the limit; CBS stops once optimal,
                                       # and a fresh clone compiles its kernels on this call
                                       "options": {"time_limit_ms": 300 if algorithm == "lacam"
                                                   else 60_000}})
    assert r.status_code == 200, r.text
    body = r.json()
    assert body["status"] == "ok" and body["algorithm"] == algorithm
    blocked = rows_to_blocked(MAP["rows"])
    paths = _validate(body, blocked, SWAP)
    assert not set(enumerate(paths[0])) & set(enumerate(paths[1]))
    assert body["grid"] == {"width": 9, "height": 4, "cells_per_side": 1, "cell_size_m": None}
    for rob, p in zip(body["robots"], paths):
        assert rob["waypoints"][0] == {**rob["path"][0]} and rob["waypoints"][-1]["t"] == \
            rob["arrival"]
        w = rob["world_path"][0]
        assert (w["x"], w["y"]) == pytest.approx(((p[0][0] + 0.5) * 0.5,
                                                 (4 - 1 - p[0][1] + 0.5) * 0.5))
        for deps in rob["depends_on"]:
            for d in deps:
                assert d["robot"] in {"left", "right"} and d["robot"] != rob["id"]
    if algorithm == "cbs":
        assert body["metrics"]["optimal"] is True


@pytest.mark.parametrize("algorithm", ["lacam", "prioritized"])
def test_fleet_plan_rotation_model_carries_headings(c, algorithm):
    """options.model rotation: each path step has the robot's heading, and the steps hold
    to MAPF_T (forward or a quarter turn), by the independent checker."""
    room = {"format": "rows", "rows": ["@@@@@@@@@", "@.......@", "@...@...@", "@@@@@@@@@"]}
    robots = [{**SWAP[0], "heading": 2}, {**SWAP[1], "heading": 1}]
    r = c.post("/v1/fleet/plan", json={"map": room, "robots": robots, "algorithm": algorithm,
                                       "options": {"time_limit_ms": 300,
                                                   "model": "rotation"}})
    assert r.status_code == 200, r.text
    body = r.json()
    paths = [[(p["x"], p["y"]) for p in rob["path"]] for rob in body["robots"]]
    heads = [[p["heading"] for p in rob["path"]] for rob in body["robots"]]
    rep = validate_fleet(rows_to_blocked(room["rows"]), [(1, 1), (7, 1)], [(7, 1), (1, 1)],
                         paths, headings=heads, start_headings=[2, 1])
    assert rep.valid, rep.errors
    assert body["metrics"]["sum_of_costs"] == rep.sum_of_costs > rep.lower_bound
    bad = c.post("/v1/fleet/plan", json={"map": MAP, "robots": [{**SWAP[0], "heading": 4}],
                                         "options": {"model": "rotation"}})
    assert_error(bad, 422, "INVALID_REQUEST")
    bad = c.post("/v1/fleet/plan", json={"map": MAP, "robots": SWAP,
                                         "options": {"model": "holonomic"}})
    assert_error(bad, 422, "INVALID_REQUEST")


def test_fleet_plan_waypoints_only(c):
    r = c.post("/v1/fleet/plan", json={"map": MAP, "robots": SWAP, "include_paths": False,
                                       "options": {"time_limit_ms": 300}})
    assert r.status_code == 200, r.text
    rob = r.json()["robots"][0]
    assert "path" not in rob and "world_path" not in rob and rob["waypoints"]


def test_fleet_plan_errors(tmp_path):
    with client(tmp_path, max_fleet_robots=3) as c:
        def post(robots, **kw):
            return c.post("/v1/fleet/plan", json={"map": MAP, "robots": robots, **kw})

        def robot(rid, s, g):
            return {"id": rid, "start": {"x": s[0], "y": s[1]}, "goal": {"x": g[0], "y": g[1]}}

        r = post([robot("a", (1, 1), (2, 1)), robot("b", (1, 1), (3, 1))])
        assert_error(r, 422, "ROBOTS_SHARE_CELL")
        assert r.json()["error"]["details"]["robots"] == ["a", "b"]
        r = post([robot("a", (1, 1), (3, 1)), robot("b", (2, 1), (3, 1))])
        assert_error(r, 422, "ROBOTS_SHARE_CELL")
        assert r.json()["error"]["details"]["which"] == "goal"
        r = post([robot("a", (0, 0), (3, 1))])
        assert_error(r, 422, "START_OCCUPIED")
        assert r.json()["error"]["details"]["robot"] == "a"
        assert_error(post([robot("a", (1, 1), (3, 0))]), 422, "GOAL_OCCUPIED")
        assert_error(post([robot("a", (1, 1), (30, 1))]), 422, "GOAL_OUTSIDE_MAP")
        assert_error(post([robot("a", (-1, 1), (3, 1))]), 422, "START_OUTSIDE_MAP")
        r = post([robot(f"r{i}", (1 + i, 1), (1 + i, 1)) for i in range(4)])
        assert_error(r, 413, "TOO_MANY_ROBOTS")
        assert r.json()["error"]["details"] == {"robots": 4, "max_robots": 3}
        r = c.post("/v1/fleet/assign", json={"map": MAP, "tasks": [
            {"id": "t", "goal": {"x": 1, "y": 1}}], "robots": [
            {"id": f"r{i}", "start": {"x": 1 + i, "y": 1}} for i in range(4)]})
        assert_error(r, 413, "TOO_MANY_ROBOTS")
        assert_error(post([robot("a", (1, 1), (3, 1))], algorithm="magic"), 422,
                     "INVALID_PLANNER")
        assert_error(post([robot("a", (1, 1), (3, 1))], options={"time_limit_ms": 0}), 422,
                     "INVALID_REQUEST")
        assert_error(post([robot("a", (1, 1), (3, 1))], options={"time_limit_ms": 10 ** 6}),
                     422, "INVALID_REQUEST")
        assert_error(post([robot("a", (1, 1), (3, 1))], options={"speed": 2}), 422,
                     "INVALID_REQUEST")
        assert_error(post([robot("a", (1, 1), (3, 1)), robot("a", (2, 1), (4, 1))]), 422,
                     "INVALID_REQUEST")
        assert_error(post([]), 422, "INVALID_REQUEST")
        assert_error(post([robot("a", (1, 1), (3, 1))], options={"cell_size_m": 1.0}), 422,
                     "INVALID_REQUEST")
        walled = {"format": "rows", "rows": ["...@...", "...@..."]}
        r = c.post("/v1/fleet/plan", json={"map": walled, "robots": [
            robot("a", (0, 0), (1, 0)), robot("b", (0, 1), (6, 1))]})
        assert_error(r, 422, "NO_VALID_PATH")
        assert r.json()["error"]["details"]["robot"] == "b"
        # a pocketless aisle: the swap is impossible, and lacam proves it
        closed = {"format": "rows", "rows": ["......."]}
        r = c.post("/v1/fleet/plan", json={"map": closed, "robots": [
            robot("a", (0, 0), (6, 0)), robot("b", (6, 0), (0, 0))]})
        assert_error(r, 422, "NO_VALID_PATH")
    with client(tmp_path, max_fleet_robots=3, max_cost_pairs=10 ** 6) as c:
        many = [robot(f"r{i}", (1 + i % 7, 1), (1 + i % 7, 1)) for i in range(3)]
        big = c.post("/v1/fleet/plan", json={"map": MAP, "robots": many})
        assert big.status_code == 200, big.text


def test_fleet_timeout(c):
    rows = ["." * 20 for _ in range(20)]
    rng = np.random.default_rng(1)
    cells = rng.choice(400, 120, replace=False)
    goals = rng.permutation(cells)
    robots = [{"id": f"r{i}", "start": {"x": int(s % 20), "y": int(s // 20)},
               "goal": {"x": int(g % 20), "y": int(g // 20)}} for i, (s, g) in
              enumerate(zip(cells, goals))]
    r = c.post("/v1/fleet/plan", json={"map": {"format": "rows", "rows": rows},
                                       "robots": robots, "algorithm": "cbs",
                                       "options": {"time_limit_ms": 50}})
    assert_error(r, 422, "TIMEOUT")


def test_fleet_assign_is_the_cheapest_assignment(c):
    rows = ["..........", "...@@@....", "...@......", "...@..@@..", "......@..."]
    blocked = rows_to_blocked(rows)
    robots = [{"id": "a", "start": {"x": 0, "y": 0}}, {"id": "b", "start": {"x": 9, "y": 0}},
              {"id": "c", "start": {"x": 9, "y": 4}}]
    tasks = [{"id": "t1", "goal": {"x": 0, "y": 4}}, {"id": "t2", "goal": {"x": 5, "y": 2}},
             {"id": "t3", "goal": {"x": 4, "y": 0}}, {"id": "t4", "goal": {"x": 8, "y": 2}}]
    r = c.post("/v1/fleet/assign", json={"map": {"format": "rows", "rows": rows,
                                                  "resolution": 0.1},
                                         "robots": robots, "tasks": tasks})
    assert r.status_code == 200, r.text
    body = r.json()
    cost = np.array([[distances(blocked, (rb["start"]["x"], rb["start"]["y"]),
                                connectivity=4)[t["goal"]["y"], t["goal"]["x"]]
                      for t in tasks] for rb in robots])
    best = min(sum(cost[i, p[i]] for i in range(3)) for p in itertools.permutations(range(4), 3))
    assert body["total_cost"] == pytest.approx(best)
    assert body["total_cost_m"] == pytest.approx(best * 0.1)
    assert len(body["assignments"]) == 3 and body["unassigned_robots"] == []
    assert len(body["unassigned_tasks"]) == 1
    assert np.allclose(np.array(body["costs"], float), cost)
    # plan right away: the plan takes each robot to its task
    r = c.post("/v1/fleet/assign", json={"map": {"format": "rows", "rows": rows},
                                         "robots": robots, "tasks": tasks, "plan": True,
                                         "options": {"time_limit_ms": 300}})
    assert r.status_code == 200, r.text
    body = r.json()
    goal = {a["robot"]: next(t["goal"] for t in tasks if t["id"] == a["task"])
            for a in body["assignments"]}
    plan = body["plan"]
    for rob in plan["robots"]:
        assert rob["path"][-1] == {**goal[rob["id"]], "t": rob["arrival"]}


def test_fleet_assign_leaves_unreachable_and_surplus_out(c):
    rows = ["...@...", "...@...", "...@..."]
    robots = [{"id": "a", "start": {"x": 0, "y": 0}}, {"id": "b", "start": {"x": 1, "y": 0}},
              {"id": "z", "start": {"x": 3, "y": 0}}]
    tasks = [{"id": "near", "goal": {"x": 0, "y": 2}}, {"id": "far", "goal": {"x": 6, "y": 2}}]
    r = c.post("/v1/fleet/assign", json={"map": {"format": "rows", "rows": rows},
                                         "robots": robots, "tasks": tasks})
    assert r.status_code == 200, r.text
    body = r.json()
    assert [a["task"] for a in body["assignments"]] == ["near"]
    assert set(body["unassigned_robots"]) == {"b", "z"}
    assert body["unassigned_tasks"] == ["far"]
    assert body["robot_errors"][2]["code"] == "START_OCCUPIED"
    assert body["costs"][0][1] is None and "plan" not in body
    # planning right away needs every robot on a free cell: the error names the robot
    r = c.post("/v1/fleet/assign", json={"map": {"format": "rows", "rows": rows},
                                         "robots": robots, "tasks": tasks, "plan": True})
    assert_error(r, 422, "START_OCCUPIED")
    assert r.json()["error"]["details"]["robot"] == "z"
    r = c.post("/v1/fleet/assign", json={"map": {"format": "rows", "rows": rows},
                                         "robots": robots[:2], "tasks": tasks, "plan": True,
                                         "options": {"time_limit_ms": 200}})
    assert r.status_code == 200, r.text
    plan = r.json()["plan"]
    assert [rob["path"][-1] for rob in plan["robots"]] == [
        {"x": 0, "y": 2, "t": plan["robots"][0]["arrival"]},
        {"x": 1, "y": 0, "t": plan["robots"][1]["arrival"]}]
    assert_error(c.post("/v1/fleet/assign", json={
        "map": {"format": "rows", "rows": rows}, "robots": robots[:2],
        "tasks": [tasks[0], tasks[0]]}), 422, "INVALID_REQUEST")
