"""Access by construction: with API keys set, every operation of the OpenAPI document
answers 401 without one (before its body is read or validated: a malformed body is not
looked at), the open paths stay open, each key is a caller, and jobs belong to the key
that made them."""
import time

import pytest

from tests.helpers.api import ROWS, assert_error, client

KEYS = "k-one,k-two"
OPEN = {("GET", "/healthz"), ("GET", "/readyz"), ("GET", "/"), ("GET", "/openapi.json"),
        ("GET", "/docs"), ("GET", "/redoc")}


def operations(c):
    spec = c.get("/openapi.json").json()
    for path, ops in spec["paths"].items():
        for method in ops:
            yield method.upper(), path, ops[method]


def concrete(path: str) -> str:
    return path.replace("{map_id}", "paper-maze-60").replace("{name}", "bay") \
        .replace("{zone}", "z").replace("{job_id}", "j1")


def test_every_operation_needs_a_key_and_says_so(tmp_path):
    with client(tmp_path, api_key=KEYS) as c:
        seen = 0
        for method, path, op in operations(c):
            if (method, path) in OPEN:
                continue
            seen += 1
            assert op.get("security") == [{"ApiKey": []}], (method, path)
            for headers in ({}, {"X-API-Key": "k-three"}):
                r = c.request(method, concrete(path), content=b"{not json",
                              headers={"Content-Type": "application/json", **headers})
                assert_error(r, 401, "UNAUTHORIZED")
        assert seen >= 25
        spec = c.get("/openapi.json").json()
        assert spec["components"]["securitySchemes"]["ApiKey"] == {
            "type": "apiKey", "in": "header", "name": "X-API-Key",
            "description": "the service's API key (PLANNER_API_KEY), when it has one"}


def test_open_paths_stay_open_and_either_key_works(tmp_path):
    with client(tmp_path, api_key=KEYS) as c:
        for path in ("/healthz", "/readyz", "/", "/docs", "/openapi.json", "/static/js/main.js"):
            assert c.get(path).status_code == 200, path
        for key in ("k-one", "k-two"):
            assert c.get("/v1/algorithms", headers={"X-API-Key": key}).status_code == 200
        assert c.get("/metrics", headers={"Authorization": "Bearer k-two"}).status_code == 200
        assert_error(c.get("/metrics", headers={"Authorization": "Bearer k-3"}), 401,
                     "UNAUTHORIZED")
    with client(tmp_path, api_key=KEYS, docs_open=False) as c:
        assert_error(c.get("/openapi.json"), 401, "UNAUTHORIZED")
        assert c.get("/openapi.json", headers={"X-API-Key": "k-one"}).status_code == 200


def test_jobs_belong_to_the_key_that_made_them(tmp_path):
    body = {"kind": "plan", "request": {"map": {"format": "rows", "rows": ROWS},
                                        "start": {"x": 0, "y": 0}, "goal": {"x": 9, "y": 4}}}
    one, two = {"X-API-Key": "k-one"}, {"X-API-Key": "k-two"}
    with client(tmp_path, api_key=KEYS) as c:
        job = c.post("/v1/jobs", json=body, headers=one).json()["job_id"]
        assert c.get(f"/v1/jobs/{job}", headers=one).status_code == 200
        assert_error(c.get(f"/v1/jobs/{job}", headers=two), 404, "NOT_FOUND")
        assert_error(c.delete(f"/v1/jobs/{job}", headers=two), 404, "NOT_FOUND")
        for _ in range(600):                   # (done before the app closes)
            if c.get(f"/v1/jobs/{job}", headers=one).json()["status"] == "done":
                break
            time.sleep(0.1)
        assert c.get(f"/v1/jobs/{job}", headers=one).json()["status"] == "done"


@pytest.mark.parametrize("key", ["", "   "])
def test_an_empty_key_list_is_refused(tmp_path, key):
    from pydantic import ValidationError

    from app.settings import Settings
    with pytest.raises(ValidationError):
        Settings(data_dir=tmp_path, api_key=key)
