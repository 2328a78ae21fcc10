"""The catalogue, health, readiness, metrics and the OpenAPI document."""
import json

from tests.helpers.api import client, plan


def test_algorithms_catalogue(c):
    body = c.get("/v1/algorithms").json()
    ids = {a["id"]: a for a in body["algorithms"]}
    assert {"astar", "dijkstra", "bidirectional_astar", "weighted_astar", "adaptive_astar"} <= set(ids)
    assert ids["astar"]["optimal"] and not ids["adaptive_astar"]["optimal"]
    assert ids["adaptive_astar"]["defaults"]["weight"] == "adaptive"
    for a in ids.values():
        assert a["name"] and a["description"] and a["reference"]


def test_health_ready_metrics(tmp_path):
    with client(tmp_path) as c:
        assert c.get("/healthz").json() == {"status": "ok"}
        assert c.get("/readyz").status_code == 200
        plan(c, algorithm="astar")
        text = c.get("/metrics").text
        assert 'planner_plans_total{algorithm="astar",result="ok"} 1.0' in text
        assert "planner_planning_duration_seconds_bucket" in text
        assert 'route="/v1/plan"' in text


def test_readyz_waits_for_warm_up(tmp_path):
    from tests.helpers.api import Settings, TestClient, create_app
    app = create_app(Settings(data_dir=tmp_path / "d", warm_up=True))
    with TestClient(app) as c:
        svc = app.state.svc
        assert svc.resources.warmup.ready.wait(120)
        r = c.get("/readyz")
        assert r.status_code == 200 and r.json()["kernels"]["grid"]["ready"] is True


def test_openapi_documents_every_route(c):
    spec = c.get("/openapi.json").json()
    for p in ("/v1/plan", "/v1/compare", "/v1/plan/batch", "/v1/algorithms", "/v1/maps",
              "/v1/maps/{map_id}", "/v1/maps/{map_id}/image", "/healthz", "/readyz"):
        assert p in spec["paths"], p
    assert "multipart/form-data" in spec["paths"]["/v1/plan/upload"]["post"]["requestBody"]["content"]
    assert spec["paths"]["/v1/plan"]["post"]["x-upload-operation"] == "/v1/plan/upload"
    import re
    refs = set(re.findall(r"#/components/schemas/([A-Za-z0-9_]+)", json.dumps(spec)))
    assert refs <= set(spec["components"]["schemas"]), refs - set(spec["components"]["schemas"])
    assert "/v1/costs" in spec["paths"]


def test_a_group_still_compiling_answers_not_ready(tmp_path, monkeypatch):
    """While warm-up runs, /readyz says which groups are ready, and a request that needs a
    group still compiling gets 503 NOT_READY with Retry-After (never TIMEOUT)."""
    import threading
    from planner_core import compiled
    from app.warmup import Warmup
    from tests.helpers.api import Settings, TestClient, create_app
    for t in threading.enumerate():          # an earlier test's warm-up, still compiling
        if t.name == "warm-up":
            t.join(600)
    monkeypatch.setattr(Warmup, "start", lambda self: None)      # warm-up "still running"
    monkeypatch.setattr(compiled, "_seconds", {"grid": 1.0})
    app = create_app(Settings(data_dir=tmp_path / "d", warm_up=True))
    with TestClient(app) as c:
        r = c.get("/readyz")
        assert r.status_code == 503 and r.json()["status"] == "warming"
        assert r.json()["kernels"]["grid"]["ready"] and not r.json()["kernels"]["jump"]["ready"]
        app.state.svc.resources.warmup.ready.set()                          # the grid group is warm
        assert c.get("/readyz").status_code == 200
        body = {"map_id": "paper-maze-60", "start": {"x": 1, "y": 1}, "goal": {"x": 57, "y": 57}}
        assert c.post("/v1/plan", json={**body, "algorithm": "astar"}).status_code == 200
        r = c.post("/v1/plan", json={**body, "algorithm": "jps"})
        assert r.status_code == 503 and r.json()["error"]["code"] == "NOT_READY"
        assert r.headers["retry-after"] and "jump" in r.json()["error"]["details"]["pending"]
        r = c.post("/v1/fleet/plan", json={"map_id": "paper-maze-60", "robots": [
            {"id": "a", "start": {"x": 1, "y": 1}, "goal": {"x": 3, "y": 1}}]})
        assert r.status_code == 503 and r.json()["error"]["details"]["pending"] == ["fleet"]
