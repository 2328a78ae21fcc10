"""The typed client (sync and async) against a real server, every endpoint; its errors and
its Retry-After; and a client generated from /openapi.json by openapi-python-client, used
without hand fixes."""
import asyncio
import importlib
import subprocess
import sys

import httpx
import numpy as np
import pytest

from planner_client import AsyncPlannerClient, PlannerClient, PlannerError
from planner_core import Grid
from planner_core.formats.ros_yaml import save_ros_map
from tests.helpers.api import ROWS, rows_png
from tests.helpers.server import running_server

pytestmark = pytest.mark.slow
MAP = {"format": "rows", "rows": ROWS, "resolution": 0.5}
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    with running_server(tmp_path_factory.mktemp("client"), api_key="s3cret") as (base, _):
        yield base


def test_sync_client_covers_every_endpoint(server, tmp_path):
    with PlannerClient(server, api_key="s3cret") as c:
        assert c.healthz()["status"] == "ok" and c.readyz()["status"] == "ready"
        assert "planner_requests" in c.metrics() or "# HELP" in c.metrics()
        cat = c.algorithms()
        assert cat["fleet_algorithms"][0]["name"] == "lacam"
        res = c.plan(map=MAP, start=(0, 0), goal=(9, 4, 1.0), algorithm="astar")
        assert res["path"][-1] == {"x": 9, "y": 4} and res["poses"][-1]["theta"] == 1.0
        assert c.plan_png(map=MAP, start=(0, 0), goal=(9, 4))[:8] == PNG_MAGIC
        order = c.plan(map=MAP, start=(0, 0), goal=(9, 4), vda5050={
            "manufacturer": "acme", "serialNumber": "agv-1", "orderId": "o1"})["vda5050"]
        assert order["order"]["nodes"][0]["sequenceId"] == 0
        # metres in
        res = c.plan(map=MAP, start=(0.25, 2.25), goal=(4.75, 0.25), frame="map")
        assert res["path"][0] == {"x": 0, "y": 0} and res["path"][-1] == {"x": 9, "y": 4}
        assert len(c.compare(map=MAP, start=(0, 0), goal=(9, 4))["results"]) == 4
        assert len(c.batch([((0, 0), (9, 4)), ((9, 0), (0, 4))], map=MAP)["results"]) == 2
        assert c.costs([(0, 0)], [(9, 4)], map=MAP)["costs"][0][0] > 0
        fp = c.fleet_plan([("a", (0, 0), (9, 0)), ("b", (9, 0), (0, 0))], map=MAP,
                          options={"time_limit_ms": 200})
        assert {r["id"] for r in fp["robots"]} == {"a", "b"}
        a = c.fleet_assign([("a", (0, 0))], [("t", (9, 4))], map=MAP, plan=True,
                           options={"time_limit_ms": 100})
        assert a["assignments"][0]["task"] == "t" and a["plan"]["robots"][0]["id"] == "a"
        # maps, with a ROS pair uploaded in one request
        info = c.store_map({"format": "rows", "rows": ROWS}, name="bay")
        assert c.get_map(info["map_id"])["name"] == "bay"
        assert c.map_image(info["map_id"])[:8] == PNG_MAGIC
        g = Grid(np.zeros((4, 6), bool), resolution=0.1, origin=(1.0, 2.0), yaw=0.5)
        pgm, yml = save_ros_map(g, tmp_path / "ros")
        up = c.store_map_upload(pgm, map_yaml=yml, name="ros")
        assert up["origin"]["yaw"] == pytest.approx(0.5)
        res = c.plan_upload(pgm, map_yaml=yml, start=(0, 0), goal=(5, 3), algorithm="astar")
        assert res["world_path"][0]["x"] == pytest.approx(1.0 + 0.05 * np.cos(0.5)
                                                          - 3.5 * 0.1 * np.sin(0.5))
        assert c.plan_upload(rows_png(ROWS), start=(0, 0), goal=(9, 4), png=True)[:8] == \
            PNG_MAGIC
        ids = [m["map_id"] for m in c.iter_maps(limit=2)]
        assert info["map_id"] in ids and "paper-maze-60" in ids
        with pytest.raises(PlannerError) as e:       # the named map "bay" plans on it
            c.delete_map(info["map_id"])
        assert e.value.code == "READ_ONLY_MAP"
        c.delete_map("bay")
        c.delete_map(info["map_id"])
        # named maps: versions, edits, zones
        assert c.put_map("aisle", {"format": "rows", "rows": ROWS}, if_version=0)[
            "version"] == 1
        assert c.put_map_upload("aisle", rows_png(ROWS))["version"] == 2
        edited = c.patch_map("aisle", [{"op": "block", "rect": {"x0": 1, "y0": 0, "x1": 1,
                                                                 "y1": 0}}], if_version=2)
        assert edited["version"] == 3 and edited["blocked_cells"] == 9
        assert [v["version"] for v in c.map_versions("aisle")["versions"]][-1] == 3
        zoned = c.put_zone("aisle", "dock", {"op": "block", "circle": {"x": 8, "y": 0, "r": 0.5}})
        assert zoned["version"] == 4 and c.get_zone("aisle", "dock")["op"] == "block"
        assert "dock" in c.zones("aisle")["zones"]
        assert c.delete_zone("aisle", "dock")["version"] == 5
        # VDA 5050 order updates
        with pytest.raises(PlannerError) as e:
            c.fleet_order_update({}, [], {})
        assert e.value.code == "INVALID_REQUEST"
        # jobs
        job = c.create_job("batch", {"map": MAP, "queries": [
            {"start": {"x": 0, "y": 0}, "goal": {"x": 9, "y": 4}}]})
        done = c.wait_job(job["job_id"])
        assert done["status"] == "done" and done["result"]["results"][0]["status"] == "ok"
        c.cancel_job(job["job_id"])
        # errors carry code, details and the request id
        with pytest.raises(PlannerError) as e:
            c.plan(map=MAP, start=(0, 0), goal=(3, 1))
        assert e.value.code == "GOAL_OCCUPIED" and e.value.status == 422
        assert e.value.details["goal"] == {"x": 3, "y": 1} and e.value.request_id
        with pytest.raises(PlannerError) as e:
            c.get_map("m000000000000000000000000")
        assert e.value.code == "UNKNOWN_MAP"
    with PlannerClient(server) as anonymous, pytest.raises(PlannerError) as e:
        anonymous.store_map({"format": "rows", "rows": ROWS})
    assert e.value.code == "UNAUTHORIZED" and e.value.status == 401


def test_async_client(server):
    async def main():
        async with AsyncPlannerClient(server, api_key="s3cret") as c:
            plans = await asyncio.gather(*[
                c.plan(map=MAP, start=(0, 0), goal=(9, 4), algorithm=a)
                for a in ("astar", "jps", "dijkstra")])
            assert len({p["metrics"]["length"] for p in plans}) == 1
            fp = await c.fleet_plan([("a", (0, 0), (9, 0))], map=MAP,
                                    options={"time_limit_ms": 100})
            assert fp["robots"][0]["arrival"] == 9
            job = await c.create_job("costs", {"map": MAP, "sources": [{"x": 0, "y": 0}],
                                               "targets": [{"x": 9, "y": 4}]})
            assert (await c.wait_job(job["job_id"]))["status"] == "done"
            with pytest.raises(PlannerError) as e:
                await c.plan(map=MAP, start=(0, 0), goal=(99, 4))
            assert e.value.code == "GOAL_OUTSIDE_MAP"
            fleet = await c.create_fleet("paper-maze-60", [{"id": "r", "cell": {"x": 1,
                                                                                "y": 1}}],
                                         model="omni", step_ms=50)
            fid = fleet["fleet_id"]
            assert (await c.add_errands(fid, [{"id": "e", "cells": [{"x": 1, "y": 2}]}])
                    )["accepted"] == ["e"]
            step = await c.step_fleet(fid, 0, [{"id": "r", "cell": {"x": 1, "y": 1}}])
            assert step["assigned"] == [{"errand": "e", "robot": "r"}]
            assert (await c.list_errands(fid))["errands"][0]["status"] == "assigned"
            assert (await c.get_fleet(fid))["step"] == 1
            await c.delete_fleet(fid)
    asyncio.run(main())


def test_sync_client_drives_a_fleet_session(server):
    with PlannerClient(server, api_key="s3cret") as c:
        fid = c.create_fleet("paper-maze-60", [{"id": "r", "cell": {"x": 1, "y": 1},
                                                "heading": 0}], step_ms=50,
                           rollouts=3)["fleet_id"]
        c.add_errands(fid, [{"id": "e", "cells": [{"x": 1, "y": 2}]}])
        state, done = (1, 1, 0), []
        for t in range(12):
            step = c.step_fleet(fid, t, [{"id": "r", "cell": {"x": state[0], "y": state[1]},
                                          "heading": state[2]}])
            done += step["finished"]
            a = step["robots"][0]["actions"][0]
            x, y, h = state
            if a == "F":
                dx, dy = ((1, 0), (0, 1), (-1, 0), (0, -1))[h]
                state = (x + dx, y + dy, h)
            elif a in ("R", "C"):
                state = (x, y, (h + (1 if a == "R" else 3)) % 4)
        assert [d["errand"] for d in done] == ["e"]
        info = c.get_fleet(fid)
        assert info["counts"]["done"] == 1 and info["rollouts"] == 3
        c.delete_fleet(fid)
        with pytest.raises(PlannerError) as e:
            c.get_fleet(fid)
        assert e.value.code == "UNKNOWN_FLEET" and e.value.status == 404


def test_retry_after_is_honoured():
    """A 503 with Retry-After is retried after that long (here: a transport that answers
    503 twice, then the plan)."""
    seen = []

    def handler(request):
        seen.append(request.url.path)
        if len(seen) < 3:
            return httpx.Response(503, headers={"Retry-After": "0.05"}, json={"error": {
                "code": "OVERLOADED", "message": "busy", "details": {}}})
        return httpx.Response(200, json={"status": "ok", "path": []})

    with PlannerClient("http://planner", transport=httpx.MockTransport(handler)) as c:
        assert c.plan(map=MAP, start=(0, 0), goal=(1, 1))["status"] == "ok"
    assert len(seen) == 3
    seen.clear()
    with PlannerClient("http://planner", transport=httpx.MockTransport(handler),
                       retries=1) as c, pytest.raises(PlannerError) as e:
        c.plan(map=MAP, start=(0, 0), goal=(1, 1))
    assert e.value.code == "OVERLOADED" and e.value.status == 503


def test_generated_client_works_unchanged(server, tmp_path):
    """openapi-python-client, default settings, on the live document: plan (JSON), the
    upload twin (multipart), the map list, the PNG endpoint and a fleet session's step."""
    pytest.importorskip("openapi_python_client")
    spec = tmp_path / "openapi.json"
    spec.write_bytes(httpx.get(server + "/openapi.json").content)
    out = tmp_path / "generated"
    r = subprocess.run([sys.executable, "-m", "openapi_python_client", "generate", "--path",
                        str(spec), "--output-path", str(out)], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stdout[-2000:] + r.stderr[-2000:]
    package = next(p.name for p in out.iterdir() if (p / "__init__.py").exists())
    sys.path.insert(0, str(out))
    try:
        pkg = importlib.import_module(package)
        api = lambda name: importlib.import_module(f"{package}.api.{name}")  # noqa: E731
        models = importlib.import_module(f"{package}.models")
        types = importlib.import_module(f"{package}.types")
        # the service has a key: the generated client's token goes as Authorization: Bearer
        client = pkg.AuthenticatedClient(base_url=server, token="s3cret")
        body = models.PlanRequest.from_dict({"map_id": "paper-maze-60",
                                             "start": {"x": 1, "y": 1},
                                             "goal": {"x": 57, "y": 57}, "algorithm": "astar"})
        plan = api("planning.plan").sync(client=client, body=body)
        assert plan.path[-1].x == 57 and plan.metrics.length > 0
        upload = models.PlanForm(map_=types.File(payload=__import__("io").BytesIO(
            rows_png(ROWS)), file_name="m.png"), start="0,0", goal="9,4")
        planned = api("planning.plan_upload").sync(client=client, body=upload)
        assert planned.path[-1].x == 9
        listed = api("maps.list_maps").sync_detailed(client=client)
        assert listed.status_code == 200, listed.content[:500]
        maps = listed.parsed
        assert any(m.map_id == "paper-maze-60" for m in maps.maps)
        image = api("maps.get_map_image").sync_detailed(client=client, map_id="paper-maze-60")
        assert image.status_code == 200 and image.content[:8] == PNG_MAGIC
        made = api("fleet_sessions.create_fleet").sync_detailed(
            client=client, body=models.FleetCreate.from_dict({
                "map_id": "paper-maze-60", "step_ms": 50,
                "robots": [{"id": "r", "cell": {"x": 1, "y": 1}, "heading": 0}]}))
        assert made.status_code == 201, made.content[:500]
        step = api("fleet_sessions.step_fleet").sync(
            client=client, fleet_id=made.parsed.fleet_id, body=models.StepIn.from_dict(
                {"step": 0, "robots": [{"id": "r", "cell": {"x": 1, "y": 1}}]}))
        assert step.step == 0 and step.robots[0].actions
    finally:
        sys.path.remove(str(out))
