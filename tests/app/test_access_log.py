"""The access log: one JSON line per request, with the error code of every answer that is
an error, an unexpected failure (500) included."""
import dataclasses
import json
import logging

from app.operations import OPERATIONS
from tests.helpers.api import client


def test_a_failure_is_logged_with_its_code(tmp_path, monkeypatch, caplog):
    def boom(req, ctx):
        raise RuntimeError("boom")
    monkeypatch.setitem(OPERATIONS, "list_maps",
                        dataclasses.replace(OPERATIONS["list_maps"], handler=boom))
    with client(tmp_path) as c, caplog.at_level(logging.INFO, "planner.access"):
        r = c.get("/v1/maps")
        missing = c.get("/v1/maps/no-such-map")
    assert r.status_code == 500 and r.json()["error"]["code"] == "INTERNAL"
    assert missing.status_code == 404
    lines = [json.loads(rec.getMessage()) for rec in caplog.records
             if rec.name == "planner.access"]
    assert [(x["status"], x["code"]) for x in lines[-2:]] == [(500, "INTERNAL"),
                                                               (404, "UNKNOWN_MAP")]
