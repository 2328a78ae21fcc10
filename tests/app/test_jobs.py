"""Asynchronous jobs: accepted at once, polled, cancelled, bounded."""
import time

import numpy as np

from tests.helpers.api import ROWS, assert_error, client

MAP = {"format": "rows", "rows": ROWS}


def wait(c, location, statuses=("done", "failed", "cancelled"), timeout=60):
    end = time.time() + timeout
    while time.time() < end:
        body = c.get(location).json()
        if body["status"] in statuses:
            return body
        time.sleep(0.02)
    raise AssertionError(f"job still {body['status']}")


def test_batch_job_gives_the_batch_answer(c):
    queries = [{"start": {"x": 0, "y": 0}, "goal": {"x": 9, "y": 4}},
               {"start": {"x": 0, "y": 4}, "goal": {"x": 9, "y": 0}}]
    req = {"map": MAP, "algorithm": "astar", "queries": queries}
    r = c.post("/v1/jobs", json={"kind": "batch", "request": req})
    assert r.status_code == 202, r.text
    assert r.headers["location"] == f"/v1/jobs/{r.json()['job_id']}"
    body = wait(c, r.headers["location"])
    assert body["status"] == "done" and body["progress"] == {"done": 2, "total": 2}
    direct = c.post("/v1/plan/batch", json=req).json()
    assert [row["path"] for row in body["result"]["results"]] == \
        [row["path"] for row in direct["results"]]


def _timeless(v):
    """An answer without its timings (they differ between two runs of the same work)."""
    if isinstance(v, dict):
        return {k: _timeless(x) for k, x in v.items() if not k.endswith("_ms")}
    if isinstance(v, list):
        return [_timeless(x) for x in v]
    return v


def test_every_kind_answers_as_its_endpoint_does(c):
    """Each kind's job result is the answer its endpoint gives for the same request."""
    for kind, path, req in [
        ("plan", "/v1/plan", {"map": MAP, "start": {"x": 0, "y": 0}, "goal": {"x": 9, "y": 4}}),
        ("costs", "/v1/costs", {"map": MAP, "sources": [{"x": 0, "y": 0}],
                                "targets": [{"x": 9, "y": 4}]}),
        ("fleet_plan", "/v1/fleet/plan", {"map": MAP, "options": {
            "time_limit_ms": 100, "seed": 3, "refine": False}, "robots": [
            {"id": "a", "start": {"x": 0, "y": 0}, "goal": {"x": 9, "y": 4}}]}),
        ("fleet_assign", "/v1/fleet/assign", {"map": MAP, "robots": [
            {"id": "a", "start": {"x": 0, "y": 0}}], "tasks": [{"id": "t", "goal": {
                "x": 9, "y": 4}}]}),
    ]:
        r = c.post("/v1/jobs", json={"kind": kind, "request": req})
        assert r.status_code == 202, (kind, r.text)
        body = wait(c, r.headers["location"])
        assert body["status"] == "done", (kind, body)
        direct = c.post(path, json=req)
        assert direct.status_code == 200, (kind, direct.text)
        assert _timeless(body["result"]) == _timeless(direct.json()), kind


def test_job_errors(c):
    r = c.post("/v1/jobs", json={"kind": "batch", "request": {"map": MAP, "queries": []}})
    assert_error(r, 422, "INVALID_REQUEST")
    assert_error(c.post("/v1/jobs", json={"kind": "paint", "request": {}}), 422,
                 "INVALID_REQUEST")
    assert_error(c.get("/v1/jobs/j0-000"), 404, "NOT_FOUND")
    r = c.post("/v1/jobs", json={"kind": "plan", "request": {
        "map": MAP, "start": {"x": 0, "y": 0}, "goal": {"x": 3, "y": 1}}})
    body = wait(c, r.headers["location"])
    assert body["status"] == "failed" and body["error"]["code"] == "GOAL_OCCUPIED"


def test_cancel_stops_a_batch(tmp_path):
    with client(tmp_path, planner_concurrency=1) as c:
        rng = np.random.default_rng(0)
        rows = ["".join("@" if v else "." for v in r) for r in rng.random((300, 300)) < 0.2]
        rows[0] = "." * 300
        rows[-1] = "." * 300
        queries = [{"start": {"x": 0, "y": 0}, "goal": {"x": 299, "y": 299}}] * 400
        r = c.post("/v1/jobs", json={"kind": "batch", "request": {
            "map": {"format": "rows", "rows": rows}, "algorithm": "dijkstra",
            "queries": queries}})
        loc = r.headers["location"]
        wait(c, loc, statuses=("running",))
        assert c.delete(loc).status_code == 204
        body = c.get(loc).json()
        assert body["status"] == "cancelled" and "result" not in body
        time.sleep(0.5)
        later = c.get(loc).json()
        assert later["status"] == "cancelled" and later["progress"]["done"] < 400


def test_cancel_stops_a_running_fleet_solver(tmp_path):
    """A cancelled fleet job frees the job thread at the solver's next budget check: the
    next job runs long before the cancelled one's time limit (30 s)."""
    rng = np.random.default_rng(1)
    cells = rng.choice(400, 120, replace=False)
    robots = [{"id": f"r{i}", "start": {"x": int(s % 20), "y": int(s // 20)},
               "goal": {"x": int(g % 20), "y": int(g // 20)}}
              for i, (s, g) in enumerate(zip(cells, rng.permutation(cells)))]
    fleet = {"map": {"format": "rows", "rows": ["." * 20] * 20}, "algorithm": "lacam",
             "include_paths": False}
    small = {"kind": "plan", "request": {"map": MAP, "start": {"x": 0, "y": 0},
                                         "goal": {"x": 9, "y": 4}}}
    with client(tmp_path, job_workers=1) as c:
        warm = c.post("/v1/jobs", json={"kind": "fleet_plan", "request": {
            **fleet, "robots": robots[:3], "options": {"time_limit_ms": 100}}})
        assert wait(c, warm.headers["location"])["status"] == "done"
        loc = c.post("/v1/jobs", json={"kind": "fleet_plan", "request": {
            **fleet, "robots": robots, "options": {"time_limit_ms": 30_000}}}
        ).headers["location"]
        wait(c, loc, statuses=("running",))
        time.sleep(0.5)                                   # into LaCAM's refinement
        t0 = time.monotonic()
        assert c.delete(loc).status_code == 204
        nxt = c.post("/v1/jobs", json=small).headers["location"]
        assert wait(c, nxt, timeout=20)["status"] == "done"
        assert time.monotonic() - t0 < 5.0     # the bench measures the lag (~10 ms)
        assert c.get(loc).json()["status"] == "cancelled"


def test_jobs_are_bounded(tmp_path):
    with client(tmp_path, max_jobs=2) as c:
        req = {"kind": "plan", "request": {"map": MAP, "start": {"x": 0, "y": 0},
                                           "goal": {"x": 9, "y": 4}}}
        for _ in range(2):
            assert c.post("/v1/jobs", json=req).status_code == 202
        r = c.post("/v1/jobs", json=req)
        assert_error(r, 503, "OVERLOADED")
        assert r.headers["retry-after"] == "5"


def test_deleting_a_finished_job_frees_its_slot(tmp_path):
    with client(tmp_path, max_jobs=2) as c:
        req = {"kind": "plan", "request": {"map": MAP, "start": {"x": 0, "y": 0},
                                           "goal": {"x": 9, "y": 4}}}
        for _ in range(5):                     # more jobs than slots, one after another
            loc = c.post("/v1/jobs", json=req).headers["location"]
            assert wait(c, loc)["status"] == "done"
            assert c.delete(loc).status_code == 204
            assert_error(c.get(loc), 404, "NOT_FOUND")


def test_a_jobs_answer_splices_its_stored_result():
    """GET /v1/jobs/{id} sends the stored result bytes as they are (never parsed again):
    the answer is still the job's fields with the result as JSON."""
    import json
    from app.jobs import Job
    job = Job("j1-abc", "plan", None)
    assert json.loads(job.info_json()) == job.info()
    job.status, job.result = "done", json.dumps({"path": [{"x": 1, "y": 2}] * 3}).encode()
    assert json.loads(job.info_json()) == {**job.info(), "result": json.loads(job.result)}
